"""Length-limited Huffman codes (package-merge) and the joint token choice."""

from __future__ import annotations

import heapq
import itertools

import numpy as np
from hypothesis import given, settings, strategies as st

from hwtool.compress.huffman import (MAX_TAG_BITS, Token, canonical_tags, choose_tokens,
                                     length_limited_code, signed_bit_count, signed_bit_count2,
                                     unsigned_bit_count)


def huffman_cost(weights):
    """Cost of the unrestricted optimal (Huffman) code."""
    heap = list(weights)
    heapq.heapify(heap)
    cost = 0
    while len(heap) > 1:
        a, b = heapq.heappop(heap), heapq.heappop(heap)
        cost += a + b
        heapq.heappush(heap, a + b)
    return cost


def brute_force_cost(weights, limit):
    """Cheapest code with lengths <= limit satisfying Kraft, by exhaustive search."""
    best = None
    for lengths in itertools.product(range(1, limit + 1), repeat=len(weights)):
        if sum(2.0 ** -l for l in lengths) <= 1.0:
            c = sum(w * l for w, l in zip(weights, lengths))
            best = c if best is None or c < best else best
    return best


@given(st.lists(st.integers(1, 10_000), min_size=2, max_size=40))
@settings(max_examples=200, deadline=None)
def test_package_merge_is_valid_and_never_worse_than_huffman_when_unconstrained(weights):
    lengths = length_limited_code(weights)
    assert max(lengths) <= MAX_TAG_BITS
    assert sum(2.0 ** -l for l in lengths) <= 1.0 + 1e-12
    cost = sum(w * l for w, l in zip(weights, lengths))
    assert cost >= huffman_cost(weights)
    # a limit that is never binding gives exactly Huffman's cost
    unlimited = length_limited_code(weights, limit=len(weights))
    assert sum(w * l for w, l in zip(weights, unlimited)) == huffman_cost(weights)


@given(st.lists(st.integers(1, 1000), min_size=2, max_size=6))
@settings(max_examples=100, deadline=None)
def test_package_merge_is_optimal_under_a_small_limit(weights):
    limit = 3
    if len(weights) > 2 ** limit:
        return
    lengths = length_limited_code(weights, limit=limit)
    assert sum(w * l for w, l in zip(weights, lengths)) == brute_force_cost(weights, limit)


def test_single_symbol_gets_a_zero_length_tag():
    assert length_limited_code([17]) == [0]


def test_skewed_weights_are_cut_at_six_bits():
    weights = [2 ** k for k in range(12)]
    lengths = length_limited_code(weights)
    assert max(lengths) == 6 and sum(2.0 ** -l for l in lengths) <= 1.0


@given(st.lists(st.integers(0, 6), min_size=1, max_size=64))
def test_canonical_tags_are_prefix_free(lengths):
    if sum(2.0 ** -l for l in lengths) > 1.0:
        return
    tags = canonical_tags(lengths)
    words = [format(t, f"0{l}b") if l else "" for t, l in zip(tags, lengths)]
    for i, a in enumerate(words):
        for j, b in enumerate(words):
            if i != j and len(lengths) > 1:
                assert not b.startswith(a)


def test_bit_counts():
    values = list(range(-70000, 70000, 7)) + [-1, 0, 1, 2 ** 31, -2 ** 31, 2 ** 40 - 1, -2 ** 40]
    for x in values:
        assert signed_bit_count(x) == (0 if x == 0 else (x if x > 0 else ~x).bit_length() + 1)
        if x >= 0:
            assert unsigned_bit_count(x) == x.bit_length()
    rng = np.random.default_rng(2)
    for a, b in rng.integers(-300, 300, size=(2000, 2)).tolist() + [[0, 0], [0, -1], [-1, 1]]:
        assert signed_bit_count2(a, b) == max(signed_bit_count(a), signed_bit_count(b))


@given(st.lists(st.integers(1, 16), min_size=1, max_size=300), st.integers(0, 8))
@settings(max_examples=100, deadline=None)
def test_token_choice_is_admissible_and_beats_one_token(needs, shift):
    need = np.array(needs)
    table, tok = choose_tokens(need, np.full(len(need), -1), k=3, shift=shift, max_n=16)
    n = np.array([t.n for t in table.tokens])[tok]
    assert (n >= need).all()
    lengths = np.array(table.tag_lengths)
    assert ((lengths + 3 * np.array([t.n for t in table.tokens])) >= 6).all()
    assert sum(2.0 ** -l for l in lengths) <= 1.0 + 1e-12 and lengths.max() <= 6
    cost = (lengths[tok] + 3 * n).sum()
    single = 3 * max(max(needs), 2) * len(needs)   # one token wide enough for all (tag 0)
    assert cost <= single


def test_token_choice_mixes_absolute_and_relative():
    rng = np.random.default_rng(0)
    need_rel = np.where(rng.random(1000) < 0.1, -1, rng.integers(0, 5, 1000))
    need_abs = rng.integers(0, 7, 1000)
    table, tok = choose_tokens(need_rel, need_abs, k=2, shift=0, max_n=7, extra_abs_bits=6)
    chosen = [table.tokens[i] for i in tok]
    for t, r, a in zip(chosen, need_rel, need_abs):
        assert (t.absolute and t.n >= a) or (not t.absolute and r >= 0 and t.n >= r)
    assert any(t.absolute for t in table.tokens) and any(not t.absolute for t in table.tokens)
    assert Token(False, 3, 2).data_length == 5
