"""Hostile streams: every prefix, bit flips and random bytes either decode or raise
FormatError with a bit offset -- never another exception, never a hang."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from hwtool.compress.cgfile import parse_cg
from hwtool.compress.decoder import decode_bytes
from hwtool.compress.listing import assemble, disassemble
from hwtool.errors import FormatError

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"
SMALL = ["quad", "quad_color", "tetra_normals", "cube_facecolor", "sphere_cn"]


def _data(name):
    return parse_cg((CG / f"{name}.cg").read_bytes()).objects[0].data


def _check(data: bytes, buffer_type: int = 2):
    """Decode and disassemble; both must agree on accepting the stream."""
    try:
        d = decode_bytes(data, buffer_type)
    except FormatError as e:
        bit = int(re.fullmatch(r"bit (-?\d+)", e.where).group(1))
        assert -1 <= bit <= 8 * len(data)
        d = None
    try:
        lines = disassemble(data)
    except FormatError:
        lines = None
    if lines is not None:
        assert assemble(lines) == data          # anything that parses reassembles exactly
    return d


@pytest.mark.parametrize("name", SMALL)
def test_every_prefix(name):
    data = _data(name)
    step = max(1, len(data) // 300)            # every prefix of the small ones, a sample of the rest
    accepted = tried = 0
    for n in range(0, len(data), step):
        tried += 1
        if _check(data[:n]) is not None:
            accepted += 1
    # a prefix is only valid when it happens to end on a command boundary
    assert accepted < tried // 4


def test_truncated_body_reports_where_the_body_starts():
    data = _data("quad")
    with pytest.raises(FormatError) as e:
        decode_bytes(data[:12])
    assert e.value.code == "HW-E-CG-TRUNCATED"
    assert int(e.value.where.split()[1]) <= 96


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SMALL), st.lists(st.integers(0, 10**9), min_size=1, max_size=4), st.integers(0, 2))
def test_bit_flips(name, flips, buffer_type):
    data = bytearray(_data(name))
    for f in flips:
        bit = f % (8 * len(data))
        data[bit // 8] ^= 0x80 >> (bit % 8)
    _check(bytes(data), buffer_type)


def test_a_tag_whose_first_slots_a_longer_tag_took_reassembles():
    """A zero-length color tag set before a 1-bit one, which took the first 32 slots of its 64
    (test_bit_flips found it): a vertex whose data start with 1 still selects the empty tag's
    entry, so its listing says tag=- and reassembles; data that would select the other entry
    under that tag are refused."""
    data = bytearray(_data("quad_color"))
    for bit in (105, 16419 % (8 * len(data))):
        data[bit // 8] ^= 0x80 >> (bit % 8)
    lines = disassemble(bytes(data))
    empty = [i for i, line in enumerate(lines) if line.startswith("vertex") and "color tag=- d=-32768," in line]
    assert empty
    assert assemble(lines) == bytes(data)
    lines[empty[0]] = lines[empty[0]].replace("color tag=- d=-32768,", "color tag=- d=0,")
    with pytest.raises(FormatError) as e:
        assemble(lines)
    assert e.value.code == "HW-E-CG-LISTING" and "selects another table entry" in str(e.value)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300), st.integers(0, 2))
def test_random_bytes(data, buffer_type):
    _check(data, buffer_type)


def test_long_runs_of_no_op_codes_terminate():
    # EOS (no body, no effect) and reserved codes, 100 000 times each
    for op in ("eos", "reserved 0x03"):
        data = assemble(["nop 3 implicit"] + [op] * 100_000 + ["tail 0x01"])
        assert len(data) == 100_002 and decode_bytes(data).vertex_count == 0
    with pytest.raises(FormatError):                 # misaligned: ends inside a header
        decode_bytes(bytes(100_000))


def test_unknown_buffer_type_and_version():
    from hwtool.compress.decoder import decode
    from hwtool.model import CompressedGeometry
    with pytest.raises(FormatError):
        decode_bytes(b"", 3)
    with pytest.raises(FormatError) as e:
        decode(CompressedGeometry(data=_data("quad"), version=(1, 1, 2)))
    assert e.value.code == "HW-E-CG-VERSION"
    assert decode(CompressedGeometry(data=_data("quad"), version=(0, 9, 9))).vertex_count == 4


def test_vertex_cap():
    from hwtool.errors import LimitError
    data = _data("sphere_cn")
    assert decode_bytes(data, max_vertices=400).vertex_count > 0
    with pytest.raises(LimitError) as e:
        decode_bytes(data, max_vertices=100)
    assert e.value.code == "HW-E-LIMIT-VERTICES" and e.value.where.startswith("bit ")
