"""The contract's promise over every reader, uniformly (CONTRACT.md "Hostile and broken input").

Every truncation, bit flip, inserted or deleted byte, trailing byte and
format-aware hostile edit (seeds.py, hostile.py) of sampled fixtures of every
registered input type is either decoded -- and then decodes its geometry,
writes .hwb, re-reads and re-writes it to the same bytes, and reads the same
way a second time -- or rejected with an HwError that has a stable code and
exit code 1, 3 or 4 and prints as one line.  Nothing else may escape, no case
may overrun its time bound (a hang) or the worker's address-space cap (a
blow-up), and no reader may print behind hwtool's back.

Deeper local runs: ``HWTOOL_FUZZ_CASES=400 HWTOOL_FUZZ_FIXTURES=6 pytest tests/robustness``;
``HWTOOL_FUZZ_EXPORT=.glb,.obj,.usda`` also writes every decoded case in those formats (the
output side: a writer may refuse with a clean HwError, nothing else).
"""

from __future__ import annotations

import collections
import os
import re

import pytest

from .harness import findings
from .seeds import all_cases

# Findings left to the owning area (reported, see the robustness report).  Hangs
# cost a whole time bound each, so they run only with HWTOOL_FUZZ_KNOWN=1.
KNOWN_HANGS: dict[str, str] = {}
RUN_KNOWN = os.environ.get("HWTOOL_FUZZ_KNOWN") == "1"
CASES = {kind: [c for c in cases if RUN_KNOWN or not any(re.fullmatch(p, c.id) for p in KNOWN_HANGS)]
         for kind, cases in all_cases().items()}

# Findings left to the owning area; the sweep still runs them so a fix shows up as a pass.
KNOWN = {
    **KNOWN_HANGS,
}


# Output on fd 2 that is not hwtool's, left to its owner: a message pxr's Python
# bindings print themselves for one corrupt crate value.
KNOWN_STRAY = re.compile(r"TypeError: No to_python \(by-value\) converter")


def _known(case_id: str) -> str | None:
    return next((why for pattern, why in KNOWN.items() if re.fullmatch(pattern, case_id)), None)


def stray_output(cases) -> list[str]:
    """Cases that printed to stderr behind hwtool's back (breaks the one-line error rule)."""
    return [f"{c.id}: {c.result['stderr'][:300]!r}" for c in cases
            if c.result.get("stderr") and not KNOWN_STRAY.search(c.result["stderr"])]


@pytest.mark.parametrize("kind", sorted(CASES))
def test_every_mutation_is_decoded_or_cleanly_rejected(worker_pool, kind):
    cases = worker_pool.run(CASES[kind])
    outcomes = collections.Counter(c.result.get("outcome") for c in cases)
    bad = [c for c in findings(cases) if not _known(c.id)]
    assert not bad, f"{len(bad)} of {len(cases)} {kind} cases broke the contract ({dict(outcomes)}):\n" + \
        "\n".join(c.describe() for c in bad[:20])
    stray = stray_output(cases)
    assert not stray, "\n".join(stray[:20])
    # the sweep reaches both sides: some mutations decode, most are rejected
    assert outcomes["rejected"] > len(cases) // 4, dict(outcomes)
    assert outcomes["decoded"] >= 1, dict(outcomes)
