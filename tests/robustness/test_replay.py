"""Replay the committed fuzz corpus: every input that once broke a reader stays fixed.

Each file in fixtures/fuzz/<format>/ (named for what it triggered) goes
through the same sandboxed worker as the sweep: it must be decoded (and
re-encode deterministically) or rejected with a clean HwError, within the
time bound and the memory cap.
"""

from __future__ import annotations

import pytest

from .harness import FIXTURES, Case, findings
from .test_sweep import RUN_KNOWN, _known, stray_output

FUZZ = FIXTURES / "fuzz"
FILES = sorted(p for p in FUZZ.rglob("*") if p.is_file() and p.suffix != ".md") if FUZZ.is_dir() else []

# corpus files whose bug is left to its owner (see test_sweep.KNOWN); hangs and
# crashes run only with HWTOOL_FUZZ_KNOWN=1 (a hang costs a whole time bound)
KNOWN_FILES: dict[str, str] = {}
KNOWN_FATAL_FILES: dict[str, str] = {}


@pytest.mark.skipif(not FILES, reason="no fuzz corpus")
def test_every_corpus_input_is_decoded_or_cleanly_rejected(worker_pool):
    cases = [Case(id=f"replay:{p.relative_to(FUZZ)}", format=p.parent.name, data=p.read_bytes(), name=p.name)
             for p in FILES if RUN_KNOWN or p.name not in KNOWN_FATAL_FILES]
    worker_pool.run(cases)
    bad = [c for c in findings(cases) if c.name not in {**KNOWN_FILES, **KNOWN_FATAL_FILES} and not _known(c.id)]
    assert not bad, "\n".join(c.describe() for c in bad)
    stray = stray_output([c for c in cases if c.name not in KNOWN_FILES])
    assert not stray, "\n".join(stray)
