"""Deterministic byte-level mutations, the same for every format.

Each generator takes the original bytes, a seeded `random.Random` and a
budget, and yields ``(label, mutated bytes)``; labels say exactly what was
done (``cut@123``, ``flip@bit 977``) so a finding can be reproduced by hand.
"""

from __future__ import annotations

import random
import struct
from typing import Iterator

Mutation = tuple[str, bytes]

EXTREME_WORDS = (0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 0x00010000, 0)


def truncations(data: bytes, rng: random.Random, budget: int) -> Iterator[Mutation]:
    """Every prefix of a file within the budget, else both ends, a stride and random cuts."""
    n = len(data)
    if n <= budget:
        offsets = set(range(n))
    else:
        ends = {0, 1, 2, 3, 4, 8, 12, 16, 20, 24, 32, n - 1, n - 2, n - 3, n - 4, n // 2}
        stride = max(1, n // max(1, budget // 2))
        offsets = ends | set(range(0, n, stride))
        offsets |= {rng.randrange(n) for _ in range(budget // 4)}
        offsets = set(sorted(o for o in offsets if 0 <= o < n))
    for at in sorted(offsets):
        yield f"cut@{at}", data[:at]


def bit_flips(data: bytes, rng: random.Random, budget: int) -> Iterator[Mutation]:
    """Single bit flips: the first bytes (headers) and random positions."""
    if not data:
        return
    bits = len(data) * 8
    picks = set(range(min(bits, budget // 3)))
    while len(picks) < min(bits, budget):
        picks.add(rng.randrange(bits))
    for bit in sorted(picks):
        out = bytearray(data)
        out[bit // 8] ^= 0x80 >> (bit % 8)
        yield f"flip@bit {bit}", bytes(out)


def splices(data: bytes, rng: random.Random, budget: int) -> Iterator[Mutation]:
    """Byte insertions and deletions (one byte, or a short span)."""
    n = len(data)
    for k in range(budget):
        at = rng.randrange(n + 1)
        if k % 3 == 0 and n:
            span = rng.randint(1, 16)
            yield f"delete[{at}:{at + span}]", data[:at] + data[at + span:]
        elif k % 3 == 1 and n:
            at = min(at, n - 1)
            yield f"delete@{at}", data[:at] + data[at + 1:]
        else:
            byte = rng.randrange(256)
            yield f"insert@{at}={byte:#04x}", data[:at] + bytes([byte]) + data[at:]


def trailing(data: bytes) -> Iterator[Mutation]:
    for tail in (b"\x00", b"\xff", b"\n", b"}", b" garbage\n"):
        yield f"trailing {tail!r}", data + tail


def extreme_words(data: bytes, rng: random.Random, budget: int) -> Iterator[Mutation]:
    """A big-endian and a little-endian 32-bit word overwritten with a huge or zero value.

    This is what a hostile "count" or "length" field looks like in a binary
    header; random aligned positions hit the real ones often in small files.
    """
    if len(data) < 4:
        return
    for k in range(budget):
        at = rng.randrange(0, len(data) - 3) & ~3 if k % 2 else rng.randrange(0, len(data) - 3)
        value = EXTREME_WORDS[k % len(EXTREME_WORDS)]
        endian = ">" if (k // len(EXTREME_WORDS)) % 2 == 0 else "<"
        out = bytearray(data)
        out[at:at + 4] = struct.pack(endian + "I", value)
        yield f"word@{at}={endian}{value:#x}", bytes(out)


def generic(data: bytes, rng: random.Random, budget: int) -> list[Mutation]:
    """The byte mutations every format gets, about `budget` of them in all."""
    out = list(truncations(data, rng, max(8, budget * 2 // 5)))
    out += bit_flips(data, rng, max(4, budget // 4))
    out += splices(data, rng, max(3, budget // 6))
    out += extreme_words(data, rng, max(3, budget // 6))
    out += trailing(data)
    return out


def sidecar(data: bytes, rng: random.Random, budget: int) -> list[Mutation]:
    """Fewer mutations for a file the main one refers to (a .bin, a .mtl)."""
    out = list(truncations(data, rng, max(4, budget // 4)))
    out += bit_flips(data, rng, max(2, budget // 8))
    out += extreme_words(data, rng, max(2, budget // 8))
    return out
