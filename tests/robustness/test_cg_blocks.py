"""`.cg` directory entries name back-to-back blocks (compressed-geometry.md section 13).

Entries that share or overlap a block were each copied: 14,000 entries naming one
250 KB block asked for 3.5 GB (MemoryError in the sweep's worker).  They are now
refused at the entry, before anything is copied.
"""

from __future__ import annotations

import struct

import pytest

from hwtool.compress.cgfile import build_cg, parse_cg
from hwtool.errors import FormatError
from hwtool.model import BufferType, CompressedGeometry

from .harness import FIXTURES


def _objects(n: int) -> list[CompressedGeometry]:
    return [CompressedGeometry(buffer_type=BufferType.TRIANGLE, data=bytes([k]) * 16) for k in range(n)]


def test_corpus_file_is_refused_at_its_second_entry():
    data = (FIXTURES / "fuzz" / "cg" / "one_block_14000_entries_memoryerror.cg").read_bytes()
    with pytest.raises(FormatError) as info:
        parse_cg(data)
    assert info.value.code == "HW-E-CG-OFFSET" and "overlaps" in info.value.message
    directory = struct.unpack_from(">q", data, 24)[0]
    assert info.value.where == f"byte {directory + 8}"


@pytest.mark.parametrize("entries", [(0, 0), (1, 0), (0, 0, 1)], ids=["shared", "backwards", "shared first"])
def test_entries_out_of_block_order_are_refused(entries):
    good = build_cg(_objects(2))
    directory = struct.unpack_from(">q", good, 24)[0]
    offsets = struct.unpack_from(">2q", good, directory)
    blocks = good[:directory]
    bad = bytearray(blocks + b"".join(struct.pack(">q", offsets[i]) for i in entries))
    struct.pack_into(">i", bad, 16, len(entries))
    with pytest.raises(FormatError) as info:
        parse_cg(bytes(bad))
    assert info.value.code == "HW-E-CG-OFFSET"


def test_back_to_back_blocks_still_parse():
    objects = _objects(3)
    assert [o.data for o in parse_cg(build_cg(objects)).objects] == [o.data for o in objects]
