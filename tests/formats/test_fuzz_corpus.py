"""Replay the fuzz corpus (seeds and past findings of fuzz_formats.py) in every test run."""

from __future__ import annotations

from pathlib import Path

import pytest

from .fuzz_formats import check_one

CORPUS = sorted((Path(__file__).parent / "fuzz_corpus").iterdir())


@pytest.mark.parametrize("path", CORPUS, ids=[p.name for p in CORPUS])
def test_corpus_input_is_rejected_cleanly_or_round_trips(path):
    check_one(path.read_bytes())
