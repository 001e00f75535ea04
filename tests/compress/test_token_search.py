"""The numba token search gives the tables the pure-Python search gave (recorded cases).

`data/token_search_cases.json` holds the inputs and outputs of the former pure-Python
`huffman._optimize` (commit 30cdfcf): the group statistics of every table of the
benchmark meshes (fixtures/meshes of ../shared at 16, 11 and 8 position bits, smooth
normals), of random position/normal/color statistics, and of 25 frames of the baked
skinned and morphed meshes of blender-io/24_animation_pointer.  The search must choose the
same tokens, tag lengths, tags and per-group tokens, at the same cost.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hwtool.compress.huffman import MAX_TAG_BITS, _Search, choose_segment_tables

CASES = json.loads((Path(__file__).parent / "data" / "token_search_cases.json").read_text())


@pytest.mark.parametrize("case", CASES, ids=[f"{i}-{c['src']}" for i, c in enumerate(CASES)])
def test_same_table_as_the_python_search(case):
    groups = np.array(case["groups"], dtype=np.int64).reshape(-1, 2)
    search = _Search(groups, case["k"], case["shift"], case["extra"])
    cost, table, choice = search.optimize(np.array(case["counts"]))
    assert cost == case["cost"]
    assert [[int(t.absolute), t.n, t.shift] for t in table.tokens] == case["tokens"]
    assert table.tag_lengths == case["lengths"] and table.tags == case["tags"]
    assert choice.tolist() == case["choice"]


def test_cost_is_the_bits_of_the_chosen_tokens():
    """The reported cost is what the elements cost with the table and choice returned."""
    rng = np.random.default_rng(3)
    need_rel = np.where(rng.random(5000) < 0.15, -1, np.minimum(rng.geometric(0.3, 5000), 7))
    need_abs = rng.integers(0, 7, 5000)
    [(start, table)], tok = choose_segment_tables(need_rel, need_abs, [0], k=2, shift=0, max_n=7,
                                                  extra_abs_bits=6)
    n = np.array([t.n for t in table.tokens])[tok]
    absolute = np.array([t.absolute for t in table.tokens])[tok]
    bits = (np.array(table.tag_lengths)[tok] + 2 * n + 6 * absolute).sum()
    groups = np.stack([need_rel, need_abs], axis=1)
    keys, inverse = np.unique(groups, axis=0, return_inverse=True)
    cost, _, _ = _Search(keys, 2, 0, 6).optimize(np.bincount(inverse.ravel()))
    assert start == 0 and bits == cost
    assert max(table.tag_lengths) <= MAX_TAG_BITS


def _bits(case, table, choice) -> int:
    """What the case's elements cost under `table` with tokens `choice` (asserting each fits)."""
    total = 0
    for (rel, ab), count, t in zip(np.array(case["groups"]).reshape(-1, 2), case["counts"], choice):
        if count == 0:
            continue
        token = table.tokens[t]
        assert token.n >= (ab if token.absolute else rel) >= 0
        total += count * (table.tag_lengths[t] + case["k"] * token.n + case["extra"] * token.absolute)
    return total


def _search(case):
    groups = np.array(case["groups"], dtype=np.int64).reshape(-1, 2)
    return _Search(groups, case["k"], case["shift"], case["extra"]), np.array(case["counts"])


@pytest.mark.parametrize("case", CASES, ids=[f"{i}-{c['src']}" for i, c in enumerate(CASES)])
def test_search_seeded_by_its_own_table_reports_its_bits(case):
    """The local search (`seed`): a table every element fits, at the cost it reports."""
    search, counts = _search(case)
    _, own, _ = search.optimize(counts)
    cost, table, choice = search.optimize(counts, own)
    assert cost == _bits(case, table, choice)
    assert max(table.tag_lengths) <= MAX_TAG_BITS


def test_frames_searched_from_the_frame_before():
    """24_animation_pointer's recorded frames, each search started from the table of the
    frame before (`encode_frames`): at most 0.3 % over the full searches."""
    seed, full, seeded = None, 0, 0
    for case in (c for c in CASES if c["src"] == "24_animation_pointer"):
        search, counts = _search(case)
        cost, seed, choice = search.optimize(counts, seed)
        assert cost == _bits(case, seed, choice)
        full += case["cost"]
        seeded += cost
    assert seeded <= 1.003 * full
