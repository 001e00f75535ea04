"""The sandboxed worker pool shared by the robustness tests (see harness.py)."""

from __future__ import annotations

import pytest

from .harness import WorkerPool


@pytest.fixture(scope="session")
def worker_pool(tmp_path_factory):
    pool = WorkerPool(tmp_path_factory.mktemp("robustness"), workers=2)
    yield pool
    pool.close()
