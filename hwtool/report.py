"""The versioned JSON report of every command (CONTRACT.md, "Output and exit codes").

Keys are stable: ``schema_version``, ``tool``, ``input``, ``output``, ``stats``,
``issues`` (counts per severity, a capped message list and whether it was
truncated) and ``timings_ms``.  Commands add their own keys next to these.
"""

from __future__ import annotations

import json
import time
from contextlib import contextmanager
from typing import Any, Iterator

from . import __version__
from .diagnostics import Diagnostics, Severity

SCHEMA_VERSION = 1
MAX_MESSAGES = 100


class Report:
    def __init__(self, command: str):
        self.command = command
        self.input: Any = None
        self.output: Any = None
        self.stats: dict[str, Any] = {}
        self.extra: dict[str, Any] = {}
        self.timings_ms: dict[str, float] = {}

    @contextmanager
    def timed(self, step: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.timings_ms[step] = round((time.perf_counter() - start) * 1000, 3)

    def to_json(self, diag: Diagnostics | None = None) -> dict:
        issues = diag.issues if diag else []
        doc = {
            "schema_version": SCHEMA_VERSION,
            "tool": {"name": "hwtool", "version": __version__, "command": self.command},
            "input": self.input,
            "output": self.output,
            "stats": self.stats,
            "issues": {
                "counts": {s.value: sum(1 for i in issues if i.severity is s) for s in Severity},
                "messages": [i.to_json() for i in issues[:MAX_MESSAGES]],
                "truncated": len(issues) > MAX_MESSAGES,
            },
            "timings_ms": self.timings_ms,
        }
        doc.update(self.extra)
        return doc

    def dumps(self, diag: Diagnostics | None = None) -> str:
        return json.dumps(self.to_json(diag), indent=2, sort_keys=False, allow_nan=False) + "\n"
