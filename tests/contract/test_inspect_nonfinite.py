"""`hwtool inspect` on transforms that overflow float64: one clean warning line, no numpy noise."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from hwtool.compress.geom import make_geom
from hwtool.model import GenOri, Group, HRoot, Scene
from hwtool.text.writer import to_text


def _box():
    p = np.array([(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    t = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                  (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])
    return make_geom(p * 10.0, t, name="box")


def _write(tmp_path, overflowing: int, finite: bool):
    huge = GenOri(translation=(1e308, 0.0, 0.0), scale=1e308)
    kids = [Group(name=f"far{k}", transform=huge, children=[Group(name="farther", transform=huge,
                                                                   children=[_box()])])
            for k in range(overflowing)]
    if finite:
        kids.append(Group(name="near", transform=GenOri(translation=(5.0, 0.0, 0.0)), children=[_box()]))
    path = tmp_path / "inf.hwt"
    path.write_text(to_text(Scene([HRoot(name="r", children=kids)])))
    return path


def _inspect(*args):
    return subprocess.run([sys.executable, "-m", "hwtool", "inspect", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def test_overflowing_placements_are_one_warning_and_left_out_of_the_bounds(tmp_path):
    path = _write(tmp_path, overflowing=2, finite=True)
    run = _inspect("--json", path)
    assert run.returncode == 0
    assert "RuntimeWarning" not in run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "[HW-W-INSPECT-NONFINITE]" in lines[0]
    doc = json.loads(run.stdout)
    assert doc["nonfinite_placements"] == 2
    assert doc["bounds"] == {"min": [5.0, 0.0, 0.0], "max": [15.0, 10.0, 10.0]}


def test_text_view_and_only_overflowing_geometry(tmp_path):
    path = _write(tmp_path, overflowing=1, finite=False)
    run = _inspect("--stats", path)
    assert run.returncode == 0 and "RuntimeWarning" not in run.stderr
    assert run.stderr.count("[HW-W-INSPECT-NONFINITE]") == 1
    assert [ln for ln in run.stderr.splitlines() if ln.strip()] == [
        ln for ln in run.stderr.splitlines() if "[HW-W-INSPECT-NONFINITE]" in ln]
    assert "bounds" not in run.stdout and "12 triangles" in run.stdout


def test_finite_scene_has_no_warning(tmp_path):
    run = _inspect("--json", _write(tmp_path, overflowing=0, finite=True))
    assert run.returncode == 0 and run.stderr == ""
    assert json.loads(run.stdout)["nonfinite_placements"] == 0


def test_a_literal_infinite_translation(tmp_path):
    path = _write(tmp_path, overflowing=0, finite=True)
    text = path.read_text().replace("translation 5.0 0.0 0.0", "translation inf 0.0 0.0")
    assert "inf 0.0 0.0" in text
    path.write_text(text)
    run = _inspect("--json", path)
    assert run.returncode == 0 and "RuntimeWarning" not in run.stderr
    assert run.stderr.count("[HW-W-INSPECT-NONFINITE]") == 1
    doc = json.loads(run.stdout)
    assert doc["nonfinite_placements"] == 1 and doc["bounds"] is None
