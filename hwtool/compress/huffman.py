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
    lengths = _huffman_lengths(w)
    if max(lengths) <= limit:          # the unconstrained optimum already fits
        return lengths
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


def _huffman_lengths(w: list[float]) -> list[int]:
    """Code lengths of an (unlimited) Huffman code, ties broken by symbol order."""
    import heapq
    heap = [(x, i, (i,)) for i, x in enumerate(w)]
    heapq.heapify(heap)
    lengths = [0] * len(w)
    tie = len(w)
    while len(heap) > 1:
        a = heapq.heappop(heap)
        b = heapq.heappop(heap)
        for i in a[2] + b[2]:
            lengths[i] += 1
        heapq.heappush(heap, (a[0] + b[0], tie, a[2] + b[2]))
        tie += 1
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


def _group(need_rel, need_abs):
    """Elements grouped by (need_rel, need_abs): (groups (G,2), group index per element)."""
    key = (need_rel + 1) * 128 + (need_abs + 1)
    hist = np.bincount(key)
    present = np.nonzero(hist)[0]
    groups = np.stack([present // 128 - 1, present % 128 - 1], axis=1)
    lookup = np.zeros(hist.shape[0], dtype=np.int64)
    lookup[present] = np.arange(present.shape[0])
    return groups, lookup[key]


def _optimize(groups, group_counts, k, shift, extra_abs_bits):
    """(cost in bits, table, token index per group) for the groups with a non-zero count."""
    live = group_counts > 0
    g_rel, g_abs = groups[:, 0], groups[:, 1]
    candidates = sorted({Token(False, int(r), shift) for r in g_rel[live] if r >= 0}
                        | {Token(True, int(a), shift) for a in g_abs[live] if a >= 0},
                        key=lambda t: (t.absolute, t.n))

    def evaluate(tokens):
        """(cost, lengths, group -> token, counts) after a few assign/re-code rounds."""
        absolute = np.array([t.absolute for t in tokens])
        n = np.array([t.n for t in tokens], dtype=np.int64)
        need = np.where(absolute[None, :], g_abs[:, None], g_rel[:, None])
        admissible = (need >= 0) & (n[None, :] >= need)
        if not (admissible.any(axis=1) | ~live).all():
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

    current = list(candidates)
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
    cost, lengths, choice, counts = result
    keep = [j for j in range(len(current)) if counts[j] > 0]
    remap = np.full(len(current), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    tokens = [current[j] for j in keep]
    lengths = [lengths[j] for j in keep]
    if len(tokens) == 1:
        lengths = [max(0, _min_tag(tokens[0], k, extra_abs_bits))]
    table = Table(tokens, lengths, canonical_tags(lengths))
    return cost, table, np.where(live, remap[choice], -1)


def _cost_under(table: Table, groups, group_counts, k, extra_abs_bits):
    """Bits of the groups coded with an existing table, or None if some group does not fit."""
    absolute = np.array([t.absolute for t in table.tokens])
    n = np.array([t.n for t in table.tokens], dtype=np.int64)
    need = np.where(absolute[None, :], groups[:, 1:2], groups[:, 0:1])
    admissible = (need >= 0) & (n[None, :] >= need)
    live = group_counts > 0
    if not (admissible.any(axis=1) | ~live).all():
        return None
    cost = np.where(admissible, (np.array(table.tag_lengths) + k * n + extra_abs_bits * absolute)[None, :],
                    1 << 40)
    return int((cost.min(axis=1) * group_counts)[live].sum())


def _retag(table: Table, groups, group_counts, k, extra_abs_bits):
    """Cost of the groups with `table`'s tokens but tags re-derived for their counts."""
    absolute = np.array([t.absolute for t in table.tokens])
    n = np.array([t.n for t in table.tokens], dtype=np.int64)
    need = np.where(absolute[None, :], groups[:, 1:2], groups[:, 0:1])
    admissible = (need >= 0) & (n[None, :] >= need)
    body = k * n + extra_abs_bits * absolute
    cost = np.where(admissible, (np.array(table.tag_lengths) + body)[None, :], 1 << 40)
    choice = np.argmin(cost, axis=1)
    counts = np.bincount(choice, weights=group_counts, minlength=len(table.tokens)).astype(np.int64)
    lengths = np.array(_lengths_for(table.tokens, counts.tolist(), k, extra_abs_bits), dtype=np.int64)
    return int((counts * (lengths + body)).sum()), lengths


def choose_tokens(need_rel: np.ndarray, need_abs: np.ndarray, *, k: int, shift: int,
                  max_n: int, extra_abs_bits: int = 0) -> tuple[Table, np.ndarray]:
    """Token set, tags and per-element token index for one table.

    `need_rel[i]` is the fewest data bits a relative token needs for element i
    (-1 when a relative delta cannot reach it), `need_abs[i]` the same for an
    absolute one (-1 when absolute is not wanted).  `k` components per element;
    `extra_abs_bits` are the sextant/octant bits of absolute normals.  Returns
    the table and an int array with each element's token index.
    """
    segments, tok = choose_segment_tables(need_rel, need_abs, [0], k=k, shift=shift, max_n=max_n,
                                          extra_abs_bits=extra_abs_bits)
    return (segments[0][1] if segments else Table([], [], [])), tok


SET_TABLE_BITS = 23


def choose_segment_tables(need_rel, need_abs, starts, *, k: int, shift: int, max_n: int,
                          extra_abs_bits: int = 0):
    """Tables re-chosen mid-stream where that pays (spec 12.8: SET_TABLE anywhere).

    `starts` are the element indices where a new table may begin (0 first).  A
    block gets its own table when its cost with that table plus the SET_TABLE
    commands (23 bits each) beats its cost under the table in force; each
    segment's table is then re-optimized over the whole segment.  Returns
    ``([(start, Table), ...], token index per element)``, the indices counting
    through the tables' tokens concatenated in segment order.
    """
    need_rel = np.asarray(need_rel, dtype=np.int64)
    need_abs = np.asarray(need_abs, dtype=np.int64)
    if need_rel.size == 0:
        return [], np.zeros(0, dtype=np.int64)
    groups, inverse = _group(need_rel, need_abs)
    bounds = [int(s) for s in starts if 0 <= s < need_rel.size] or [0]
    bounds = sorted(set(bounds) | {0}) + [need_rel.size]
    block_of = np.searchsorted(np.array(bounds[1:]), np.arange(need_rel.size), side="right")
    hist = np.zeros((len(bounds) - 1, len(groups)), dtype=np.int64)
    np.add.at(hist, (block_of, inverse), 1)
    segment_blocks = [[0]]
    _, current, _ = _optimize(groups, hist[0], k, shift, extra_abs_bits)
    for b in range(1, len(bounds) - 1):
        kept = _cost_under(current, groups, hist[b], k, extra_abs_bits)
        if kept is not None:
            # cheap test first: the same tokens with tags re-derived for this block
            retagged, _ = _retag(current, groups, hist[b], k, extra_abs_bits)
            if kept - retagged <= SET_TABLE_BITS * len(current.tokens):
                segment_blocks[-1].append(b)
                continue
        own_cost, own, _ = _optimize(groups, hist[b], k, shift, extra_abs_bits)
        if kept is None or own_cost + SET_TABLE_BITS * len(own.tokens) < kept:
            segment_blocks.append([b])
            current = own
        else:
            segment_blocks[-1].append(b)
    if len(segment_blocks) > 1:
        # merge neighbours back where one table for both is cheaper after all
        merged = [segment_blocks[0]]
        last = _optimize(groups, hist[merged[-1]].sum(axis=0), k, shift, extra_abs_bits)
        for blocks in segment_blocks[1:]:
            b = _optimize(groups, hist[blocks].sum(axis=0), k, shift, extra_abs_bits)
            both = _optimize(groups, hist[merged[-1] + blocks].sum(axis=0), k, shift, extra_abs_bits)
            if both[0] <= last[0] + b[0] + SET_TABLE_BITS * len(b[1].tokens):
                merged[-1] = merged[-1] + blocks
                last = both
            else:
                merged.append(blocks)
                last = b
        segment_blocks = merged
    segments = []
    tok = np.zeros(need_rel.size, dtype=np.int64)
    offset = 0
    for blocks in segment_blocks:
        counts = hist[blocks].sum(axis=0)
        _, table, choice = _optimize(groups, counts, k, shift, extra_abs_bits)
        lo, hi = bounds[blocks[0]], bounds[blocks[-1] + 1]
        tok[lo:hi] = choice[inverse[lo:hi]] + offset
        offset += len(table.tokens)
        segments.append((lo, table))
    return segments, tok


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
