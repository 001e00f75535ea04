"""`hwtool validate FILE... [--json] [--strict]` on scenes saved through the format registry."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

import hwtool.model as M
from hwtool.api import write_scene
from hwtool.cli import main

from .worlds import one_root, valid_world


def run(*args):
    return CliRunner().invoke(main, ["validate", *map(str, args)])


@pytest.fixture
def files(tmp_path):
    good = tmp_path / "good.hwb"
    write_scene(valid_world(), good)
    good_text = tmp_path / "good.hwt"
    write_scene(valid_world(), good_text)
    warn = tmp_path / "warn.hwt"
    write_scene(one_root(M.Geom(opacity=1.5)), warn)
    bad = tmp_path / "bad.hwb"
    write_scene(one_root(M.Group(name="Arm", children=[M.Light(number=0)]),
                         M.Geom(name="g", material_index=7)), bad)
    garbage = tmp_path / "garbage.hwb"
    garbage.write_bytes(good.read_bytes()[:-7])  # truncated
    return {"good": good, "good_text": good_text, "warn": warn, "bad": bad, "garbage": garbage,
            "missing": tmp_path / "missing.hwb"}


def test_valid_files_exit_0(files):
    result = run(files["good"], files["good_text"])
    assert result.exit_code == 0, result.output
    assert f"{files['good']}: OK (0 errors, 0 warnings, 0 infos)" in result.output


def test_errors_exit_1_with_code_and_path(files):
    result = run(files["bad"])
    assert result.exit_code == 1
    assert f"{files['bad']}: error: material index 7 names no Material in scope " \
           f"[HW-E-MATERIAL-UNRESOLVED] at node /Root/g" in result.output
    assert "INVALID (1 errors, 1 warnings, 0 infos)" in result.output


def test_warnings_fail_only_with_strict(files):
    assert run(files["warn"]).exit_code == 0
    assert run(files["warn"], "--strict").exit_code == 1


def test_unreadable_and_missing_files(files):
    result = run(files["garbage"], files["good"])
    assert result.exit_code == 1
    assert "OK (0 errors" in result.output  # the other file is still checked
    assert run(files["missing"]).exit_code == 3


def test_json_report(files):
    result = run(files["good"], files["bad"], files["garbage"], "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert doc["schema_version"] == 1 and doc["tool"]["command"] == "validate"
    assert doc["input"] == [str(files["good"]), str(files["bad"]), str(files["garbage"])]
    good, bad, garbage = doc["files"]
    assert good == {"file": str(files["good"]), "ok": True, "counts": {"error": 0, "warning": 0, "info": 0},
                    "issues": [], "truncated": False}
    assert not bad["ok"] and bad["counts"] == {"error": 1, "warning": 1, "info": 0}
    assert {i["code"] for i in bad["issues"]} == {"HW-E-MATERIAL-UNRESOLVED", "HW-W-ASPECT-UNSCOPED"}
    assert [i["where"] for i in bad["issues"] if i["severity"] == "error"] == ["node /Root/g"]
    assert not garbage["ok"] and garbage["error"]["code"].startswith("HW-E")
    assert doc["issues"]["counts"] == {"error": 1, "warning": 1, "info": 0}
    assert doc["stats"] == {"files": 3, "valid": 1, "strict": False}


def test_help_reads_well():
    result = CliRunner().invoke(main, ["validate", "--help"])
    assert result.exit_code == 0 and "--strict" in result.output and "HW-E-" in result.output
    assert run().exit_code == 2  # FILE is required: usage error
