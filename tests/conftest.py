"""Shared test fixtures: paths to the project's fixtures and to the peers."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "fixtures"
SHARED = ROOT.parent / "shared"


def java3d_harness() -> Path | None:
    """The Java 3D peer's run.sh, when Java and the harness are here."""
    candidates = [os.environ.get("HWTOOL_JAVA3D"), SHARED / "peers" / "java3d" / "run.sh"]
    if shutil.which("java") is None:
        return None
    for c in candidates:
        if c and Path(c).is_file():
            return Path(c)
    return None


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return FIXTURES


@pytest.fixture(scope="session")
def java3d():
    """A callable running the Java 3D harness: java3d("info", path) -> CompletedProcess."""
    harness = java3d_harness()
    if harness is None:
        pytest.skip("Java 3D peer harness not available")

    def run(*args, check=True):
        return subprocess.run(["bash", str(harness), *map(str, args)], capture_output=True,
                              text=True, check=check, timeout=600)

    probe = run("version", check=False)
    if probe.returncode != 0:
        pytest.skip(f"Java 3D peer harness does not run: {probe.stderr.strip()[:200]}")
    return run
