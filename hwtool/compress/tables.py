"""The three 64-entry Huffman tables as the decoder keeps them, and SET_TABLE
(spec 12.8, 12.12.1 "set table"; compressed-geometry.md section 4).

The 6 low bits of a command header (or a 6-bit sub-header) index a table
directly; SET_TABLE fills every entry that shares a tag prefix.  The table state
is one int64 array of shape (3, 64, 5) -- [tag_length, data_length, shift,
absolute, defined] -- so the numba decoder kernel and Python share it; the
functions that change or read it are written so numba can compile them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

POSITION, COLOR, NORMAL = 0, 1, 2
TABLE_NAMES = ("position", "color", "normal")

# columns of the table state
TAG_LENGTH, DATA_LENGTH, SHIFT, ABSOLUTE, DEFINED = range(5)

SET_TABLE_OPCODE = 0b00010
SET_TABLE_BODY_BITS = 15


def new_tables() -> np.ndarray:
    """All entries zero and undefined: there is no default table (section 4)."""
    return np.zeros((3, 64, 5), dtype=np.int64)


def tag_of_address(address):
    """(tag_length, tag) of a 7-bit SET_TABLE address: a marker 1 followed by the tag.

    Address 0 and 1 both mean tag length 0 (all 64 entries), as in Java 3D.
    """
    tag_length = 0
    for bit in range(6, 0, -1):
        if (address >> bit) & 1:
            tag_length = bit
            break
    return tag_length, address & ((1 << tag_length) - 1)


def address_of_tag(tag_length: int, tag: int) -> int:
    return (1 << tag_length) | tag


def apply_set_table(tables, header, body):
    """Execute SET_TABLE (8-bit header, 15-bit body) on `tables`; returns the table
    number, or -1 for the invalid table 3 (Java 3D throws)."""
    table = (header >> 1) & 3
    if table == 3:
        return -1
    address = ((header & 1) << 6) | ((body >> 9) & 63)
    data_length = (body >> 5) & 15
    absolute = (body >> 4) & 1
    shift = body & 15
    if data_length == 0 and table != NORMAL:
        data_length = 16
    tag_length = 0  # tag_of_address, inlined so numba compiles this alone
    for bit in range(6, 0, -1):
        if (address >> bit) & 1:
            tag_length = bit
            break
    first = (address & ((1 << tag_length) - 1)) << (6 - tag_length)
    for i in range(first, first + (1 << (6 - tag_length))):
        tables[table, i, TAG_LENGTH] = tag_length
        tables[table, i, DATA_LENGTH] = data_length
        tables[table, i, SHIFT] = shift
        tables[table, i, ABSOLUTE] = absolute
        tables[table, i, DEFINED] = 1
    return table


@dataclass(frozen=True)
class SetTable:
    """One SET_TABLE command in readable form (for the encoder and the listing)."""

    table: int
    tag_length: int
    tag: int
    data_length: int
    absolute: bool
    shift: int
    # the raw address when it is the non-canonical 0 (same meaning as 1)
    zero_address: bool = False

    def fields(self) -> tuple[int, int]:
        """(8-bit header, 15-bit body) of this command."""
        if not 0 <= self.table <= 2:
            raise ValueError("table must be 0 (position), 1 (color) or 2 (normal)")
        if not 0 <= self.tag_length <= 6 or not 0 <= self.tag < (1 << self.tag_length):
            raise ValueError("tag must fit its length (0..6 bits)")
        if not 0 <= self.shift <= 15:
            raise ValueError("shift must be 0..15")
        if self.table == NORMAL:
            if not 0 <= self.data_length <= 15:
                raise ValueError("normal data length must be 0..15")
            length_field = self.data_length
        else:
            if not 1 <= self.data_length <= 16:
                raise ValueError("position/color data length must be 1..16")
            length_field = self.data_length & 15
        address = 0 if self.zero_address else address_of_tag(self.tag_length, self.tag)
        if self.zero_address and self.tag_length:
            raise ValueError("address 0 means tag length 0")
        header = (SET_TABLE_OPCODE << 3) | (self.table << 1) | (address >> 6)
        body = ((address & 63) << 9) | (length_field << 5) | (int(self.absolute) << 4) | self.shift
        return header, body

    @classmethod
    def from_fields(cls, header: int, body: int) -> "SetTable":
        table = (header >> 1) & 3
        address = ((header & 1) << 6) | ((body >> 9) & 63)
        data_length = (body >> 5) & 15
        if data_length == 0 and table != NORMAL:
            data_length = 16
        tag_length, tag = tag_of_address(address)
        return cls(table, tag_length, tag, data_length, bool((body >> 4) & 1), body & 15,
                   zero_address=address == 0)

