"""Hostile and broken input (CONTRACT.md): every failure is an HwError with a location."""

from __future__ import annotations

import struct
import zlib

import pytest

from hwtool.binary import layout
from hwtool.binary.reader import from_bytes
from hwtool.binary.writer import to_bytes
from hwtool.errors import FormatError, HwError, LimitError, UnsupportedError, ValidationError
from hwtool.model import Geom, Group, HRoot, Instance, Prototype, Scene
from hwtool.options import Limits
from hwtool.text.parser import from_text

GOLDENS = ["every_kind", "large_universe", "unknown_record"]


def _golden(fixtures_dir, name) -> bytes:
    return (fixtures_dir / "scenes" / f"{name}.hwb").read_bytes()


def _with_crc(body: bytes) -> bytes:
    return body + struct.pack(">I", zlib.crc32(body))


@pytest.mark.parametrize("name", GOLDENS)
def test_every_prefix_is_rejected_with_an_offset(fixtures_dir, name):
    data = _golden(fixtures_dir, name)
    for n in range(len(data)):
        with pytest.raises(HwError) as info:
            from_bytes(data[:n])
        assert info.value.where and info.value.where.startswith("byte "), (n, info.value)


@pytest.mark.parametrize("name", GOLDENS)
def test_a_trailing_byte_is_rejected(fixtures_dir, name):
    data = _golden(fixtures_dir, name)
    for extra in (b"\x00", b"\xff"):
        with pytest.raises(FormatError):
            from_bytes(data + extra)
    # also with a CRC that matches the longer file: the structure says where it ends
    body = data[:-4] + b"\x00"
    with pytest.raises(FormatError, match="after the last record") as info:
        from_bytes(_with_crc(body))
    assert info.value.where == f"byte {len(data) - 4}"


def test_every_single_bit_flip_is_detected(fixtures_dir):
    data = _golden(fixtures_dir, "large_universe")
    for bit in range(len(data) * 8):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 0x80 >> (bit % 8)
        with pytest.raises(HwError):
            from_bytes(bytes(flipped))


def test_sampled_bit_flips_in_the_big_golden_are_detected(fixtures_dir):
    data = _golden(fixtures_dir, "every_kind")
    for bit in range(0, len(data) * 8, 29):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 0x80 >> (bit % 8)
        with pytest.raises(HwError):
            from_bytes(bytes(flipped))


def test_huge_declared_node_count_is_rejected_before_allocating():
    body = layout.HEADER.pack(layout.MAGIC, 1, 0, 0xFFFFFFFF, 1) + bytes(80)
    data = _with_crc(body)
    assert len(data) == 100
    with pytest.raises(FormatError, match="cannot hold") as info:
        from_bytes(data)
    assert info.value.where == "byte 8"
    capped = _with_crc(layout.HEADER.pack(layout.MAGIC, 1, 0, 20, 1) + bytes(300))
    with pytest.raises(LimitError) as info:
        from_bytes(capped, Limits(max_nodes=10))
    assert info.value.where == "byte 8"


def test_huge_declared_string_is_rejected():
    # a Group record whose name claims 2**32-1 bytes
    payload = struct.pack(">I", 0) + struct.pack(">I", 0xFFFFFFFF)
    body = (layout.HEADER.pack(layout.MAGIC, 1, 0, 1, 1)
            + layout.RECORD.pack(Group.KIND_ID, 0, len(payload)) + payload)
    with pytest.raises(FormatError, match="exceeds") as info:
        from_bytes(_with_crc(body))
    assert info.value.where == f"byte {layout.HEADER.size + layout.RECORD.size + 4}"


def test_bad_magic_and_version():
    good = to_bytes(Scene([HRoot()]))
    with pytest.raises(FormatError, match="magic"):
        from_bytes(b"GLB\x00" + good[4:])
    with pytest.raises(UnsupportedError):
        from_bytes(_with_crc(good[:4] + b"\x00\x02" + good[6:-4]))
    with pytest.raises(FormatError):
        from_bytes(b"")


GROUP_PAYLOAD = to_bytes(Scene([Group()]))[layout.HEADER.size + layout.RECORD.size:-4]


def _record_at(i: int) -> int:
    """Offset of record i in a file of payload-identical Groups."""
    return layout.HEADER.size + i * (layout.RECORD.size + len(GROUP_PAYLOAD))


def _chain(depth: int) -> bytes:
    """A .hwb of `depth` nested Groups, written by hand (no recursion anywhere)."""
    payload = GROUP_PAYLOAD
    parts = [layout.HEADER.pack(layout.MAGIC, 1, 0, depth, 1)]
    for i in range(depth):
        parts.append(layout.RECORD.pack(Group.KIND_ID, 1 if i < depth - 1 else 0, len(payload)))
        parts.append(payload)
    return _with_crc(b"".join(parts))


def test_deep_nesting_is_read_iteratively_and_capped():
    data = _chain(50_000)  # far beyond Python's recursion limit
    scene = from_bytes(data, Limits(max_depth=100_000))
    assert to_bytes(scene) == data  # the writer walks iteratively too
    with pytest.raises(LimitError):
        from_bytes(data)  # the default cap is 10,000 levels
    with pytest.raises(LimitError) as info:
        from_bytes(data, Limits(max_depth=1000))
    assert info.value.where.startswith("byte ")


def test_deep_text_nesting_is_capped_without_recursion_error():
    text = "hwt 1.0\n" + "Group {\n" * 200_000 + "}\n" * 200_000
    with pytest.raises(LimitError):
        from_text(text)
    ok = "hwt 1.0\n" + "Group {\n" * 3000 + "}\n" * 3000
    assert len(from_text(ok).roots) == 1


def test_child_count_beyond_the_file_is_rejected():
    raw = bytearray(_chain(3)[:-4])
    at = _record_at(2) + 2  # the last group's child count
    raw[at:at + 4] = struct.pack(">I", 9)
    with pytest.raises(FormatError, match="declares 9 children") as info:
        from_bytes(_with_crc(bytes(raw)))
    assert info.value.where == f"byte {at}"
    raw[at:at + 4] = struct.pack(">I", 0)
    raw[_record_at(0) + 2:_record_at(0) + 6] = struct.pack(">I", 2)  # one child too many
    with pytest.raises(FormatError, match="more nodes"):
        from_bytes(_with_crc(bytes(raw)))


def test_leaf_kind_with_children_is_rejected():
    data = bytearray(to_bytes(Scene([Geom()]))[:-4])
    data[layout.HEADER.size + 2:layout.HEADER.size + 6] = struct.pack(">I", 1)
    with pytest.raises(FormatError, match="not a group kind"):
        from_bytes(_with_crc(bytes(data)))


def test_reference_out_of_range_is_rejected():
    proto = Prototype(name="p")
    data = bytearray(to_bytes(Scene([HRoot(children=[proto, Instance(prototype=proto)])]))[:-4])
    # the Instance's reference is the last 4 bytes of its payload: point it past the end
    data[-4:] = struct.pack(">I", 77)
    with pytest.raises(FormatError, match="refers to node 77"):
        from_bytes(_with_crc(bytes(data)))


def test_instancing_cycle_is_rejected_both_ways():
    proto = Prototype(name="p")
    inner = Instance(name="loop", prototype=proto)
    proto.children.append(inner)
    scene = Scene([HRoot(children=[proto])])
    with pytest.raises(ValidationError, match="instances itself"):
        to_bytes(scene)
    # build the bytes by hand: point a harmless reference at the enclosing prototype
    other = Prototype(name="q")
    inner.prototype = other
    scene.roots[0].children.append(other)
    data = bytearray(to_bytes(scene)[:-4])
    # records: 0 HRoot, 1 Prototype p, 2 Instance, 3 Prototype q; retarget 3 -> 1
    needle = struct.pack(">I", 3)
    at = data.rfind(needle)
    data[at:at + 4] = struct.pack(">I", 1)
    with pytest.raises(ValidationError, match="instances itself"):
        from_bytes(_with_crc(bytes(data)))
    text = ('hwt 1.0\nHRoot { Prototype @p { Instance { prototype @p } } }\n')
    with pytest.raises(ValidationError, match="instances itself"):
        from_text(text)


def test_cyclic_or_shared_tree_is_rejected_by_writers():
    from hwtool.text.writer import to_text
    a = Group(name="a")
    a.children.append(a)
    shared = Geom()
    for scene in (Scene([HRoot(children=[a])]), Scene([HRoot(children=[shared, shared])])):
        with pytest.raises(ValidationError, match="appears twice"):
            to_bytes(scene)
        with pytest.raises(ValidationError, match="appears twice"):
            to_text(scene)


def test_values_the_format_cannot_hold_are_rejected_by_the_writer():
    g = Geom()
    g.material_index = 300  # assigned after construction: not coerced
    with pytest.raises(ValidationError, match="material_index"):
        to_bytes(Scene([g]))
    g = Geom()
    g.opacity = float("nan")
    with pytest.raises(ValidationError, match="NaN"):
        to_bytes(Scene([g]))


def test_nan_in_a_file_is_rejected():
    g = Geom()
    data = bytearray(to_bytes(Scene([g]))[:-4])
    # payload: flags 4, name 4 (empty), transform 48, color 12, then opacity
    at = layout.HEADER.size + layout.RECORD.size + 4 + 4 + 48 + 12
    assert data[at:at + 4] == struct.pack(">f", 1.0)
    data[at:at + 4] = struct.pack(">f", float("nan"))
    with pytest.raises(FormatError, match="NaN"):
        from_bytes(_with_crc(bytes(data)))


GARBAGE = [
    ("", "1:1", "the header"),
    ("hwt 2.0\n", "1:5", "version"),
    ("hwt 1.0\nGroup {\n  transform translation 1 2\n}\n", "4:1", "translation value"),
    ("hwt 1.0\nGruop {}\n", "2:1", "unknown node kind"),
    ("hwt 1.0\nGeom { color 1 2 x }\n", "2:18", "3 numbers"),
    ("hwt 1.0\nGeom { opacity 1 opacity 2 }\n", "2:18", "twice"),
    ("hwt 1.0\nGeom {\n  Group {}\n}\n", "3:3", "component of Geom"),
    ("hwt 1.0\nInstance { prototype @nowhere }\n", "2:22", "undefined label"),
    ("hwt 1.0\nGroup \"unterminated {\n", "2:7", "unterminated string"),
    ("hwt 1.0\nGroup {\n", "3:1", "end of file"),
    ("hwt 1.0\nGeom { geometry { data hex { 0g } } }\n", "2:29", "hex digits"),
    ("hwt 1.0\nLight { light_type laser }\n", "2:20", "one of ambient"),
    ("hwt 1.0\nGroup { flags CULL_SEP | BOGUS }\n", "2:26", "names"),
    ("hwt 1.0\nGeom { material_index 256 }\n", "2:23", "out of range"),
    ("hwt 1.0\nHRoot { position 1 ly, 2 parsecs, 0 }\n", "2:26", "unknown length unit"),
    ("hwt 1.0\nHRoot { position 1e99 ly, 0, 0 }\n", "2:18", "bad length"),
    ("hwt 1.0\n\x01\n", "2:1", "unexpected character"),
    ("hwt 1.0\nGroup { name \"x\" }\n", "2:9", "component"),
]


@pytest.mark.parametrize("text, where, message", GARBAGE)
def test_text_garbage_gives_line_and_column(text, where, message):
    with pytest.raises(FormatError) as info:
        from_text(text)
    assert info.value.where == where, info.value
    assert message in info.value.message


def test_random_text_never_escapes_as_another_exception():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    alphabet = st.sampled_from(list('{}[]()|,@"#\n 0123456789.-+eEabcxyz') + ["Group", "Geom",
                               "hwt 1.0\n", "transform", "hex {", "points", "flags", "HRoot"])

    @settings(max_examples=300, deadline=None)
    @given(st.lists(alphabet, max_size=40).map("".join))
    def check(text):
        try:
            from_text("hwt 1.0\n" + text)
        except HwError:
            pass

    check()


def test_random_bytes_never_escape_as_another_exception(fixtures_dir):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    golden = _golden(fixtures_dir, "every_kind")

    @settings(max_examples=300, deadline=None)
    @given(st.integers(16, len(golden) - 5), st.binary(min_size=1, max_size=8))
    def check(at, junk):
        body = bytearray(golden[:-4])
        body[at:at + len(junk)] = junk
        try:
            scene = from_bytes(_with_crc(bytes(body)))
        except HwError:
            return
        assert to_bytes(scene) == _with_crc(bytes(body))  # decoded: re-encodes exactly

    check()
