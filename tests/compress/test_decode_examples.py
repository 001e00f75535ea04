"""The worked examples of compressed-geometry.md section 15, bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hwtool.compress.cgfile import build_cg, parse_cg
from hwtool.compress.decoder import decode, decode_bytes
from hwtool.compress.listing import assemble, disassemble
from hwtool.model import BufferType, CompressedGeometry

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"

QUAD16 = bytes.fromhex("18008010088020318 5dc708223fff80010000 65e44e00f00cc000000e8000000".replace(" ", ""))
QUAD10 = bytes.fromhex("180080100a0c20349ddc70b223fe0100197913803c02c000")

# Section 15.1 written out as a listing: every field of the table in the document.
QUAD16_LISTING = """
nop 0 implicit                                  ; B0 at bits 8-12
state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0       ; H1 00011000, B1 000
table position tag=0 rel len=2 shift=0          ; A = 0000010
table position tag=10 rel len=3 shift=1         ; A = 0000110
table position tag=11 abs len=16 shift=0        ; A = 0000111
vertex tag=11 rep=1 mbp=1 abs=32767,-32767,0
vertex tag=0 rep=3 mbp=1 d=0,-2,0               ; -32767 - 2 wraps to +32767
vertex tag=10 rep=3 mbp=1 d=2,2,0               ; 32767 + 2 wraps to -32767
vertex tag=0 rep=3 mbp=1 d=0,-2,0
nop 19
nop 26
tail 0x01                                       ; the third V_NO_OP, never executed
"""


def _cg(name):
    return parse_cg((CG / f"{name}.cg").read_bytes()).objects[0]


def test_15_1_quad_bits():
    assert len(QUAD16) == 32
    assert assemble(QUAD16_LISTING) == QUAD16
    assert _cg("quad").data == QUAD16
    d = decode_bytes(QUAD16, events=True)
    assert [e.bit for e in d.events] == [70, 93, 148, 160]
    assert [e.rep for e in d.events] == [1, 3, 3, 3]
    assert d.positions_fixed.tolist() == [[32767, -32767, 0], [32767, 32767, 0], [-32767, -32767, 0],
                                          [-32767, 32767, 0]]
    assert d.bits_used == 256
    # decode-order CCW triangles in model coordinates (centre (0.5, 0.5, 0), scale 1.99994)
    model = d.positions / 1.99993896484375 + [0.5, 0.5, 0.0]
    tris = np.round(model[d.triangles], 4).tolist()
    assert tris == [[[1, 0, 0], [1, 1, 0], [0, 0, 0]], [[0, 1, 0], [0, 0, 0], [1, 1, 0]]]


def test_15_1_quad_at_10_bits():
    lines = disassemble(QUAD10)
    assert lines[2:5] == ["table position tag=0 rel len=8 shift=6", "table position tag=10 rel len=9 shift=7",
                          "table position tag=11 abs len=16 shift=6"]
    d = decode_bytes(QUAD10)
    assert set(np.abs(d.positions_fixed[:, :2]).ravel()) == {32704}


def test_15_2_bundled_special_normals():
    cg = _cg("tetra_normals")
    assert cg.data[:20] == bytes.fromhex("19008010148020198450408238270fdfffc000c0")
    assert len(cg.data) == 64
    lines = disassemble(cg)
    assert lines[1] == "state bnv=1 bcv=0 cap=0 rnt=0 rct=0 tex=0"
    assert "table normal tag=- abs len=3 shift=0" in lines
    d = decode(cg, events=True)
    assert [e.bit for e in d.events[:2]] == [93, 169]
    assert d.events[0].normal == (7, 7, 0, 0) and d.events[1].rep == 3
    assert d.events[1].position == (-32767, -32767, 32767)     # delta (2, 0, -2) << ... wrapped
    assert np.allclose(d.normals[d.events[0].vertex], -np.ones(3) / np.sqrt(3))
    assert len(d.events) == 12 and len(d.triangles) == 4


def test_15_3_colors_with_alpha():
    cg = _cg("quad_color")
    lines = disassemble(cg)
    assert lines[1] == "state bnv=0 bcv=1 cap=1 rnt=0 rct=0 tex=0"
    assert lines[5:7] == ["table color tag=1 rel len=16 shift=7", "table color tag=0 abs len=16 shift=7"]
    d = decode(cg, events=True)
    assert [e.bit for e in d.events[:2]] == [116, 192]
    assert d.events[0].color == (0, 32640, 0, 32640)
    assert d.events[1].color == (0, 0, 32640, 32640)
    assert d.colors.shape == (4, 4)


def test_15_4_reference_with_color_override():
    d = decode(_cg("cube_facecolor"), events=True)
    vertex_cmds = [e for e in d.events if e.kind == "vertex"]
    refs = [e for e in d.events if e.kind == "ref"]
    assert len(vertex_cmds) == 8 and len(refs) == 16 and len(d.triangles) == 12
    assert (refs[0].bit, refs[0].mbp_or_index, refs[0].rep) == (433, 6, 1)
    assert (refs[1].bit, refs[1].mbp_or_index, refs[1].rep) == (482, 3, 3)
    assert refs[0].position == (32767, 32767, 32767)
    assert refs[0].color == (32640, 32640, 0, 32640)        # the SET_COLOR, not the buffered color
    assert len(_cg("cube_facecolor").data) == 112


def test_15_5_cg_container():
    want = bytes.fromhex(
        "badddfab4 00000001 00000000 00000002 00000001 00000000 00000000 00000048"
        " 00000020 00000003".replace(" ", "").replace("badddfab4", "baddfab4")) + QUAD16 + bytes.fromhex(
        "0000000000000020")
    assert len(want) == 80
    assert (CG / "quad.cg").read_bytes() == want
    cg = CompressedGeometry(buffer_type=BufferType.TRIANGLE, data=QUAD16, version=(1, 0, 2))
    assert build_cg([cg]) == want
