"""Decoder semantics on hand-assembled streams (spec 12.11-12.12, compressed-geometry.md 2-10)."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.compress.decoder import decode_bytes
from hwtool.compress.listing import assemble, disassemble
from hwtool.errors import FormatError

TABLES = [
    "table position tag=0 rel len=4 shift=0",
    "table position tag=1 abs len=16 shift=0",
    "table normal tag=0 rel len=3 shift=0",
    "table normal tag=1 abs len=6 shift=0",
    "table color tag=0 rel len=4 shift=0",
    "table color tag=1 abs len=16 shift=0",
]


def stream(*lines, state="state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0", tables=TABLES) -> bytes:
    """Assemble a listing, padding the end with a no-op so it fills whole bytes."""
    body = ["nop 0 implicit", state, *tables, *lines]
    for count in range(8):
        try:
            return assemble(body + [f"nop {count}", "tail 0x01"])
        except FormatError:
            continue
    raise AssertionError("no padding fits")


def v(x, y, z, rep=3, mbp=1, extra=""):
    return f"vertex tag=1 rep={rep} mbp={mbp} abs={x},{y},{z}" + extra


def tri_positions(d):
    return d.positions_fixed[d.triangles].tolist()


def test_strip_orientation_and_fan():
    a, b, c, e = (0, 0, 0), (100, 0, 0), (0, 100, 0), (100, 100, 0)
    ccw = decode_bytes(stream(v(*a, rep=1), v(*b), v(*c), v(*e)))
    assert tri_positions(ccw) == [[list(a), list(b), list(c)], [list(e), list(c), list(b)]]
    cw = decode_bytes(stream(v(*a, rep=0), v(*b), v(*c), v(*e)))
    assert tri_positions(cw) == [[list(c), list(b), list(a)], [list(b), list(c), list(e)]]
    fan = decode_bytes(stream(v(*a, rep=1), v(*b), v(*c), v(*e, rep=2)))
    assert tri_positions(fan)[1] == [list(a), list(c), list(e)]
    # the codes of the two vertices after a restart are ignored; no restart first = ccw
    same = decode_bytes(stream(v(*a, rep=3), v(*b, rep=0), v(*c, rep=1), v(*e)))
    assert tri_positions(same) == tri_positions(ccw)


def test_positions_wrap_at_16_bits_and_deltas_follow_references():
    d = decode_bytes(stream(v(32767, 0, -32768, rep=1), "vertex tag=0 rep=3 mbp=1 d=2,-1,-1",
                            "ref 1 rep=3", "vertex tag=0 rep=3 mbp=0 d=1,1,1"), events=True)
    assert [e.position for e in d.events] == [(32767, 0, -32768), (-32767, -1, 32767),
                                             (32767, 0, -32768), (-32768, 1, -32767)]
    assert d.events[2].vertex == d.events[0].vertex          # a plain reference reuses the vertex


def test_bundled_normals_and_set_normal_override():
    n1 = " + normal tag=1 sex=0 oct=0 uv=10,20"
    n2 = " + normal tag=1 sex=1 oct=2 uv=30,4"
    d = decode_bytes(stream(v(0, 0, 0, 1, 1, n1), v(9, 0, 0, 3, 1, n2), v(0, 9, 0, 3, 1, n1),
                            "normal tag=1 sex=3 oct=5 uv=0,0", "ref 1 rep=3", "ref 1 rep=3",
                            state="state bnv=1 bcv=0 cap=0 rnt=0 rct=0 tex=0"), events=True)
    normals = [e.normal for e in d.events]
    assert normals[3] == (3, 5, 0, 0)          # the SET_NORMAL overrides the buffered normal ...
    assert normals[4] == (1, 2, 30, 4)         # ... for one reference only
    assert d.events[3].vertex != d.events[1].vertex and d.events[4].vertex == d.events[1].vertex


def test_relative_normal_wraps_into_the_next_sextant():
    d = decode_bytes(stream(v(0, 0, 0, 1, 1, " + normal tag=1 sex=0 oct=0 uv=2,30"),
                            v(5, 0, 0, 3, 1, " + normal tag=0 duv=-3,1"),
                            v(0, 5, 0, 3, 1, " + normal tag=0 duv=1,-3"),
                            state="state bnv=1 bcv=0 cap=0 rnt=0 rct=0 tex=0"), events=True)
    assert d.events[1].normal == (4, 0, 1, 31)           # u < 0: u = -u, sextant 0 -> 4
    assert d.events[2].normal == (4, 0, 2, 28)


def test_global_color_and_alpha():
    d = decode_bytes(stream("color tag=1 abs=1000,2000,3000,4000", v(0, 0, 0, 1), v(9, 0, 0), v(0, 9, 0),
                            state="state bnv=0 bcv=0 cap=1 rnt=0 rct=0 tex=0"))
    assert d.colors.shape == (3, 4) and np.all(d.colors_fixed == [1000, 2000, 3000, 4000])
    assert np.allclose(d.colors[0], np.array([1000, 2000, 3000, 4000]) / 32768)


def test_bundled_color_override_before_reference_rgb():
    c1, c2 = " + color tag=1 abs=100,200,300", " + color tag=0 d=1,1,1"
    d = decode_bytes(stream(v(0, 0, 0, 1, 1, c1), v(9, 0, 0, 3, 1, c2), v(0, 9, 0, 3, 1, c2),
                            "color tag=1 abs=5,6,7", "ref 2 rep=3",
                            state="state bnv=0 bcv=1 cap=0 rnt=0 rct=0 tex=0"), events=True)
    assert d.colors.shape[1] == 3
    assert [e.color[:3] for e in d.events] == [(100, 200, 300), (101, 201, 301), (102, 202, 302), (5, 6, 7)]


def test_rnt_and_rct_replicate_the_completing_vertex():
    n = [" + normal tag=1 sex=0 oct=0 uv=10,20", " + normal tag=1 sex=0 oct=0 uv=11,20",
         " + normal tag=1 sex=0 oct=0 uv=12,20"]
    c = [" + color tag=1 abs=10,0,0", " + color tag=1 abs=0,10,0", " + color tag=1 abs=0,0,10"]
    lines = [v(0, 0, 0, 1, 1, n[0] + c[0]), v(9, 0, 0, 3, 1, n[1] + c[1]), v(0, 9, 0, 3, 1, n[2] + c[2]),
             v(9, 9, 0, 3, 1, n[0] + c[0])]
    smooth = decode_bytes(stream(*lines, state="state bnv=1 bcv=1 cap=0 rnt=0 rct=0 tex=0"))
    assert len(smooth.positions) == 4
    flat = decode_bytes(stream(*lines, state="state bnv=1 bcv=1 cap=0 rnt=1 rct=0 tex=0"))
    for tri, completing in zip(flat.triangles, (2, 3)):
        assert {tuple(flat.normal_codes[k]) for k in tri} == {tuple(smooth.normal_codes[completing])}
    assert len({tuple(flat.colors_fixed[k]) for k in flat.triangles[0]}) == 3     # colors untouched
    np.testing.assert_array_equal(flat.positions_fixed[flat.triangles], smooth.positions_fixed[smooth.triangles])
    both = decode_bytes(stream(*lines, state="state bnv=1 bcv=1 cap=0 rnt=1 rct=1 tex=0"))
    for tri in both.triangles:
        assert len({tuple(both.colors_fixed[k]) for k in tri}) == 1
        assert len({tuple(both.normal_codes[k]) for k in tri}) == 1


def test_tex_carries_texture_coordinates():
    lines = [v(0, 0, 0, 1, 1, " + color tag=1 abs=0,16384,0"), v(9, 0, 0, 3, 1, " + color tag=0 d=5,-5,0"),
             v(0, 9, 0, 3, 1, " + color tag=0 d=1,1,0")]
    d = decode_bytes(stream(*lines, state="state bnv=0 bcv=1 cap=0 rnt=0 rct=0 tex=1"))
    assert d.colors is None
    np.testing.assert_allclose(d.texcoords, np.array([[0, 16384], [5, 16379], [6, 16380]]) / 32768)
    assert disassemble(stream(*lines, state="state bnv=0 bcv=1 cap=0 rnt=0 rct=0 tex=1"))[1].endswith("tex=1")


def test_ignored_commands_and_short_subcommands():
    base = [v(0, 0, 0, 1), v(9, 0, 0), v(0, 9, 0)]
    noisy = [base[0], "eos", "skip8 0xa5", "pass 0x123456 0x89abcdef", "reserved 0x0b",
             "nop 7 fill=1010101", base[1], "reserved 0x02", base[2]]
    assert tri_positions(decode_bytes(stream(*noisy))) == tri_positions(decode_bytes(stream(*base)))
    # a 1-bit-component position (tag 1 + 3 bits < 6): rep/mbp bits move into the header
    short = ["table position tag=01 rel len=5 shift=4", "table position tag=1 abs len=16 shift=0",
             "table position tag=00 rel len=4 shift=0"]
    lines = [v(0, 0, 0, 1), "vertex tag=01 rep=3 mbp=1 d=-16,0,-16", "vertex tag=01 rep=2 mbp=0 d=0,-16,0"]
    d = decode_bytes(stream(*lines, tables=short), events=True)
    assert [e.position for e in d.events] == [(0, 0, 0), (-16, 0, -16), (-16, -16, -16)]
    assert [(e.rep, e.mbp_or_index) for e in d.events] == [(1, 1), (3, 1), (2, 0)]


def test_points_and_lines():
    lines = [v(0, 0, 0, 1), v(9, 0, 0, 1), v(0, 9, 0, 3), v(5, 5, 5, 0), v(6, 6, 6, 3)]
    data = stream(*lines)
    p = decode_bytes(data, 0)
    assert p.positions_fixed[p.points].tolist() == [[0, 0, 0], [9, 0, 0], [0, 9, 0], [5, 5, 5], [6, 6, 6]]
    ln = decode_bytes(data, 1)
    # the restart right after a restart continues the polyline; the later one starts a new one
    assert ln.positions_fixed[ln.lines].tolist() == [[[0, 0, 0], [9, 0, 0]], [[9, 0, 0], [0, 9, 0]],
                                                     [[5, 5, 5], [6, 6, 6]]]


@pytest.mark.parametrize("lines, code, bit", [
    ([v(0, 0, 0, 1), v(1, 0, 0)], "HW-E-CG-SHORT-STRIP", 139),           # the strip's first vertex
    ([v(0, 0, 0, 1), v(1, 0, 0), v(0, 1, 0), v(1, 1, 1, rep=0)], "HW-E-CG-SHORT-STRIP", None),
    (["normal tag=0 duv=-3,-3"], "HW-E-CG-NORMAL", None),                 # both wraps negative
    (["normal tag=1 sex=0 oct=0 uv=40,40"], "HW-E-CG-NORMAL", None),      # outside the patch
    (["ref 0 rep=1"], "HW-E-CG-EMPTY-SLOT", None),
])
def test_malformed_semantics(lines, code, bit):
    with pytest.raises(FormatError) as e:
        decode_bytes(stream(*lines))
    assert e.value.code == code
    if bit is not None:
        assert e.value.where == f"bit {bit}"


def test_position_subcommand_under_3_bits_is_rejected():
    # tag 00 with 0-bit components: rep/mbp would not fit the header (Java 3D fails as well)
    head = assemble(["nop 0 implicit", "state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0",
                     "table position tag=00 rel len=1 shift=1", "nop 4", "tail 0x40"])
    with pytest.raises(FormatError) as e:
        decode_bytes(head + bytes(4))
    assert e.value.code == "HW-E-CG-SHORT-POSITION" and e.value.where == "bit 47"
    with pytest.raises(FormatError):
        disassemble(head + bytes(4))


def test_undefined_tag_and_bad_table():
    # 0xbf = SET_COLOR with tag 111111; as the last header it is never executed ...
    prefix = assemble(["nop 0 implicit", "state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0", "tail 0xbf"])
    decode_bytes(prefix)
    # ... but with more bits after it, it runs and names a color entry never set
    with pytest.raises(FormatError) as e:
        decode_bytes(prefix + b"\x00\x00\x00")
    assert (e.value.code, e.value.where) == ("HW-E-CG-UNDEFINED-TAG", "bit 13")
    # SET_TABLE header 00010 11 x names table 3
    bad = assemble(["nop 3 implicit", "tail 0x16"]) + b"\x00\x00\x00\x00"
    with pytest.raises(FormatError) as e:
        decode_bytes(bad)
    assert (e.value.code, e.value.where) == ("HW-E-CG-TABLE", "bit 0")
    # a table entry whose shift exceeds its data length fails when used
    lines = ["nop 0 implicit", "state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0",
             "table position tag=- rel len=2 shift=5", "nop 4", "tail 0x40"]
    head = assemble(lines)
    decode_bytes(head)
    with pytest.raises(FormatError) as e:
        decode_bytes(head + bytes(4))
    assert e.value.code == "HW-E-CG-TABLE-ENTRY" and e.value.where == "bit 47"
