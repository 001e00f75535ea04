"""Bit-level input and output for compressed geometry (compressed-geometry.md section 1).

Streams are read and written MSB first, byte by byte (big-endian bit order).
`BitReader` is the careful reader used by the listing and the `.cg` tools (the
decoder's hot loop has its own numba reader in `decode_kernel`); every read past
the end raises `FormatError` with the bit offset.  `BitWriter` is the writer the
encoder and the assembler use; `pack_fields` packs many fields at once with numpy
for encoders that collect (value, length) arrays.
"""

from __future__ import annotations

import numpy as np

from ..errors import FormatError, at_bit

MAX_FIELD_BITS = 64


def sign_extend(value: int, nbits: int) -> int:
    """The two's-complement value of the low `nbits` bits of `value` (0 bits -> 0)."""
    if nbits <= 0:
        return 0
    value &= (1 << nbits) - 1
    sign = 1 << (nbits - 1)
    return (value ^ sign) - sign


def fits_signed(value: int, nbits: int) -> bool:
    """Whether `value` survives a round trip through `nbits` two's-complement bits."""
    if nbits <= 0:
        return value == 0
    return -(1 << (nbits - 1)) <= value < (1 << (nbits - 1))


class BitReader:
    """MSB-first reader over `data[start_bit:end_bit]` that never reads past the end."""

    def __init__(self, data: bytes, start_bit: int = 0, end_bit: int | None = None):
        self.data = bytes(data)
        self.end = 8 * len(self.data) if end_bit is None else end_bit
        if not 0 <= start_bit <= self.end <= 8 * len(self.data):
            raise FormatError("bit range outside the data", code="HW-E-CG-RANGE",
                              where=at_bit(start_bit))
        self.pos = start_bit

    @property
    def remaining(self) -> int:
        return self.end - self.pos

    def read(self, nbits: int, what: str = "field") -> int:
        """The next `nbits` bits as an unsigned int; FormatError when they run past the end."""
        if nbits < 0 or nbits > MAX_FIELD_BITS:
            raise FormatError(f"bad field width {nbits}", code="HW-E-CG-FIELD", where=at_bit(self.pos))
        if nbits == 0:
            return 0
        if self.pos + nbits > self.end:
            raise FormatError(f"stream truncated inside {what} (needs {nbits} bits, "
                              f"{self.remaining} left)", code="HW-E-CG-TRUNCATED", where=at_bit(self.pos))
        first = self.pos >> 3
        last = (self.pos + nbits + 7) >> 3
        chunk = int.from_bytes(self.data[first:last], "big")
        shift = 8 * last - self.pos - nbits
        self.pos += nbits
        return (chunk >> shift) & ((1 << nbits) - 1)

    def read_signed(self, nbits: int, what: str = "field") -> int:
        return sign_extend(self.read(nbits, what), nbits)


class BitWriter:
    """MSB-first writer; `getvalue()` pads the last byte with zero bits."""

    def __init__(self):
        self._bytes = bytearray()
        self._acc = 0
        self._nacc = 0

    def __len__(self) -> int:
        """Bits written so far."""
        return 8 * len(self._bytes) + self._nacc

    @property
    def bit_length(self) -> int:
        return len(self)

    def write(self, value: int, nbits: int) -> None:
        """Append the low `nbits` bits of `value` (negative values in two's complement)."""
        if nbits < 0 or nbits > MAX_FIELD_BITS:
            raise ValueError(f"bad field width {nbits}")
        if nbits == 0:
            return
        self._acc = (self._acc << nbits) | (value & ((1 << nbits) - 1))
        self._nacc += nbits
        if self._nacc >= 64:
            whole = self._nacc // 8
            rest = self._nacc - 8 * whole
            self._bytes += (self._acc >> rest).to_bytes(whole, "big")
            self._acc &= (1 << rest) - 1
            self._nacc = rest

    def write_bitstring(self, bits: str) -> None:
        """Append a string of '0'/'1' characters (for listings and tests)."""
        if bits:
            self.write(int(bits, 2), len(bits))

    def getvalue(self) -> bytes:
        out = bytearray(self._bytes)
        if self._nacc:
            pad = (-self._nacc) % 8
            out += (self._acc << pad).to_bytes((self._nacc + pad) // 8, "big")
        return bytes(out)


def pack_fields(values, lengths) -> tuple[bytes, int]:
    """Pack fields MSB first: field i is the low `lengths[i]` bits of `values[i]`.

    Vectorized (numpy), for encoders that build a whole stream as arrays.
    Returns (bytes zero-padded to a whole byte, number of bits).
    """
    values = np.asarray(values, dtype=np.int64).astype(np.uint64)
    lengths = np.asarray(lengths, dtype=np.int64)
    if values.shape != lengths.shape or values.ndim != 1:
        raise ValueError("values and lengths must be 1-D arrays of the same length")
    if lengths.size and (lengths.min() < 0 or lengths.max() > MAX_FIELD_BITS):
        raise ValueError("field lengths must be 0..64")
    total = int(lengths.sum())
    if total == 0:
        return b"", 0
    keep = lengths > 0
    values, lengths = values[keep], lengths[keep]
    starts = np.cumsum(lengths) - lengths
    owner = np.repeat(np.arange(lengths.size), lengths)
    shift = (lengths[owner] - 1 - (np.arange(total) - starts[owner])).astype(np.uint64)
    bits = ((values[owner] >> shift) & np.uint64(1)).astype(np.uint8)
    return np.packbits(bits).tobytes(), total
