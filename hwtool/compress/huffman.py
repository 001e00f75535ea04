"""Huffman tags for the three decompression tables (spec 12.8, 12.13.10;
compressed-geometry.md sections 4 and 11.3).

A table entry (a "token") says how a delta is coded: absolute or relative,
data length and right shift, i.e. `n` data bits per component.  A delta can
use any token wide enough for it, so the token set and the tags are chosen
together: the cost of a stream is sum(tag length + k * n) over its deltas.

`length_limited_code` is the optimal prefix code with lengths <= 6
(package-merge, Larmore & Hirschberg 1990), not Java 3D's merge heuristic.
`choose_tokens` starts from one token per data length that occurs, assigns
every delta to its cheapest admissible token, and greedily drops the token
whose removal saves most bits, re-deriving the optimal code each time, until
nothing saves.  A tag may have to be longer than optimal so that the 6-bit
header holds no spare bits (tag + k*n >= 6; Java 3D's decoder needs it),
which the cost accounts for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

MAX_TAG_BITS = 6


@dataclass(frozen=True)
class Token:
    """One table entry: absolute flag, data bits per component `n` and right shift."""

    absolute: bool
    n: int
    shift: int

    @property
    def data_length(self) -> int:
        return self.n + self.shift


@dataclass
class Table:
    """Tokens with their tags (tag value, tag length) for one of the three tables."""

    tokens: list[Token]
    tag_lengths: list[int]
    tags: list[int]

    def index(self) -> dict[Token, int]:
        return {t: i for i, t in enumerate(self.tokens)}


def length_limited_code(weights, limit: int = MAX_TAG_BITS) -> list[int]:
    """Optimal code lengths (each <= `limit`) for positive `weights` (package-merge).

    One symbol gets length 0 (a table with a single token, SET_TABLE address 1).
    """
    w = [float(x) for x in weights]
    n = len(w)
    if n == 0:
        return []
    if n == 1:
        return [0]
    if n > (1 << limit):
        raise ValueError(f"{n} symbols do not fit codes of {limit} bits")
    order = sorted(range(n), key=lambda i: (w[i], i))
    leaves = [(w[i], (i,)) for i in order]
    current = list(leaves)
    for _ in range(limit - 1):
        packages = [(current[k][0] + current[k + 1][0], current[k][1] + current[k + 1][1])
                    for k in range(0, len(current) - 1, 2)]
        current = sorted(leaves + packages, key=lambda item: item[0])
    lengths = [0] * n
    for _, members in current[:2 * n - 2]:
        for i in members:
            lengths[i] += 1
    return lengths


def canonical_tags(lengths: list[int]) -> list[int]:
    """Prefix-free tag values for the given lengths (canonical Huffman order)."""
    order = sorted(range(len(lengths)), key=lambda i: (lengths[i], i))
    tags = [0] * len(lengths)
    code = 0
    prev = 0
    for i in order:
        code <<= lengths[i] - prev
        prev = lengths[i]
        tags[i] = code
        code += 1
    return tags


def _min_tag(token: Token, k: int, extra_abs_bits: int) -> int:
    """Shortest tag that leaves no spare header bits (compressed-geometry.md section 4)."""
    body = k * token.n + (extra_abs_bits if token.absolute else 0)
    return max(0, MAX_TAG_BITS - body)


def _lengths_for(tokens, counts, k, extra_abs_bits):
    used = [i for i, c in enumerate(counts) if c > 0]
    lengths = [0] * len(tokens)
    if not used:
        return lengths
    code = length_limited_code([counts[i] for i in used])
    for i, length in zip(used, code):
        lengths[i] = max(length, _min_tag(tokens[i], k, extra_abs_bits))
    return lengths


def choose_tokens(need_rel: np.ndarray, need_abs: np.ndarray, *, k: int, shift: int,
                  max_n: int, extra_abs_bits: int = 0) -> tuple[Table, np.ndarray]:
    """Token set, tags and per-element token index for one table.

    `need_rel[i]` is the fewest data bits a relative token needs for element i
    (-1 when a relative delta cannot reach it), `need_abs[i]` the same for an
    absolute one (-1 when absolute is not wanted).  `k` components per element;
    `extra_abs_bits` are the sextant/octant bits of absolute normals.  Returns
    the table and an int array with each element's token index.
    """
    need_rel = np.asarray(need_rel, dtype=np.int64)
    need_abs = np.asarray(need_abs, dtype=np.int64)
    if need_rel.size == 0:
        return Table([], [], []), np.zeros(0, dtype=np.int64)
    # group the elements by (need_rel, need_abs): a bincount over a combined key
    key = (need_rel + 1) * 128 + (need_abs + 1)
    hist = np.bincount(key)
    present = np.nonzero(hist)[0]
    groups = np.stack([present // 128 - 1, present % 128 - 1], axis=1)
    group_counts = hist[present]
    lookup = np.zeros(hist.shape[0], dtype=np.int64)
    lookup[present] = np.arange(present.shape[0])
    inverse = lookup[key]
    candidates = sorted({Token(False, int(r), shift) for r, _ in groups if r >= 0}
                        | {Token(True, int(a), shift) for _, a in groups if a >= 0},
                        key=lambda t: (t.absolute, t.n))

    g_rel, g_abs = groups[:, 0], groups[:, 1]

    def evaluate(tokens):
        """(cost, lengths, group -> token, counts) after a few assign/re-code rounds."""
        absolute = np.array([t.absolute for t in tokens])
        n = np.array([t.n for t in tokens], dtype=np.int64)
        need = np.where(absolute[None, :], g_abs[:, None], g_rel[:, None])
        admissible = (need >= 0) & (n[None, :] >= need)
        if not admissible.any(axis=1).all():
            return None
        body = k * n + extra_abs_bits * absolute
        lengths = np.zeros(len(tokens), dtype=np.int64)
        best = None
        for _ in range(4):
            cost = np.where(admissible, (lengths + body)[None, :], 1 << 40)
            choice = np.argmin(cost, axis=1)
            counts = np.bincount(choice, weights=group_counts, minlength=len(tokens)).astype(np.int64)
            new_lengths = np.array(_lengths_for(tokens, counts.tolist(), k, extra_abs_bits), dtype=np.int64)
            real = int((counts * (new_lengths + body)).sum())
            if best is not None and real >= best[0]:
                break
            best = (real, new_lengths.tolist(), choice, counts.tolist())
            lengths = new_lengths
        return best

    current = [t for t in candidates]
    result = evaluate(current)
    improved = True
    while improved and len(current) > 1:
        improved = False
        best_trial = None
        for j in range(len(current)):
            trial = current[:j] + current[j + 1:]
            r = evaluate(trial)
            if r is not None and r[0] < result[0] and (best_trial is None or r[0] < best_trial[1][0]):
                best_trial = (trial, r)
        if best_trial is not None:
            current, result = best_trial
            improved = True
    _, lengths, choice, counts = result
    keep = [j for j in range(len(current)) if counts[j] > 0]
    remap = np.full(len(current), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    tokens = [current[j] for j in keep]
    lengths = [lengths[j] for j in keep]
    if len(tokens) == 1:
        lengths = [max(0, _min_tag(tokens[0], k, extra_abs_bits))]
    table = Table(tokens, lengths, canonical_tags(lengths))
    return table, remap[choice[inverse]]


def signed_bits(values: np.ndarray) -> np.ndarray:
    """Fewest two's-complement bits per row holding every entry (0 for all zeros)."""
    v = np.asarray(values, dtype=np.int64)
    rows = v.reshape(v.shape[0], int(np.prod(v.shape[1:]))) if v.ndim > 1 else v.reshape(-1, 1)
    return _bit_counts(np.ascontiguousarray(rows), True)


def unsigned_bits(values: np.ndarray) -> np.ndarray:
    """Fewest unsigned bits per row holding every entry."""
    v = np.asarray(values, dtype=np.int64)
    rows = v.reshape(v.shape[0], int(np.prod(v.shape[1:]))) if v.ndim > 1 else v.reshape(-1, 1)
    return _bit_counts(np.ascontiguousarray(rows), False)


@njit(cache=True, nogil=True)
def _bit_counts(rows, signed):
    out = np.zeros(rows.shape[0], np.int64)
    for r in range(rows.shape[0]):
        best = 0
        for c in range(rows.shape[1]):
            x = rows[r, c]
            if signed and x < 0:
                x = ~x
            bits = 0
            while x > 0:
                x >>= 1
                bits += 1
            if signed and (bits > 0 or rows[r, c] < 0):
                bits += 1
            if bits > best:
                best = bits
        out[r] = best
    return out
