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

    def evaluate(tokens):
        """(cost, lengths, group -> token) after a few assign/re-code rounds."""
        lengths = [0] * len(tokens)
        choice = None
        best = None
        for _ in range(4):
            choice = np.full(len(groups), -1, dtype=np.int64)
            counts = [0] * len(tokens)
            total = 0
            for g, (r, a) in enumerate(groups):
                best_cost = None
                for j, tok in enumerate(tokens):
                    need = a if tok.absolute else r
                    if need < 0 or tok.n < need:
                        continue
                    cost = lengths[j] + k * tok.n + (extra_abs_bits if tok.absolute else 0)
                    if best_cost is None or cost < best_cost:
                        best_cost, choice[g] = cost, j
                if best_cost is None:
                    return None
                counts[choice[g]] += int(group_counts[g])
                total += best_cost * int(group_counts[g])
            new_lengths = _lengths_for(tokens, counts, k, extra_abs_bits)
            real = sum(counts[j] * (new_lengths[j] + k * tokens[j].n
                                    + (extra_abs_bits if tokens[j].absolute else 0))
                       for j in range(len(tokens)))
            if best is not None and real >= best[0]:
                break
            best = (real, new_lengths, choice.copy(), counts)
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
    mag = np.where(v < 0, ~v, v)
    if mag.ndim > 1:
        mag = mag.max(axis=1)
    bits = np.zeros(mag.shape, dtype=np.int64)
    nz = mag > 0
    bits[nz] = np.floor(np.log2(mag[nz])).astype(np.int64) + 2
    # log2 rounding guard near powers of two
    bits[nz] = np.where((1 << (bits[nz] - 2)) > mag[nz], bits[nz] - 1, bits[nz])
    bits[nz] = np.where((1 << (bits[nz] - 1)) <= mag[nz], bits[nz] + 1, bits[nz])
    any_neg = (v < 0) if v.ndim == 1 else (v < 0).any(axis=1)
    bits = np.where(~nz & any_neg, 1, bits)
    return bits


def unsigned_bits(values: np.ndarray) -> np.ndarray:
    """Fewest unsigned bits per row holding every entry."""
    v = np.asarray(values, dtype=np.int64)
    if v.ndim > 1:
        v = v.max(axis=1)
    out = np.zeros(v.shape, dtype=np.int64)
    nz = v > 0
    out[nz] = np.floor(np.log2(v[nz])).astype(np.int64) + 1
    out[nz] = np.where((1 << out[nz]) <= v[nz], out[nz] + 1, out[nz])
    out[nz] = np.where((1 << (out[nz] - 1)) > v[nz], out[nz] - 1, out[nz])
    return out
