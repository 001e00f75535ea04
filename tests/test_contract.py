"""The command-line contract: exit codes, one-line errors, JSON report shape (CONTRACT.md)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from hwtool import formats
from hwtool.cli import main
from hwtool.errors import ExitCode, FormatError, UnsupportedError
from hwtool.model.scene import Scene


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_exit_codes_are_the_published_ones():
    assert [int(c) for c in ExitCode] == [0, 1, 2, 3, 4, 5]


def test_help_lists_every_command():
    result = invoke("--help")
    assert result.exit_code == 0
    for name in ("convert", "inspect", "validate", "text2bin", "bin2text", "preview", "diff"):
        assert name in result.output


def test_missing_input_is_an_io_error(tmp_path):
    result = invoke("convert", tmp_path / "nope.glb", "-o", tmp_path / "out.hwb")
    assert result.exit_code == ExitCode.IO
    assert result.stderr.startswith("error: ") and "[HW-E-IO-MISSING]" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_missing_output_option_is_a_usage_error(tmp_path):
    assert invoke("convert", tmp_path / "a.glb").exit_code == ExitCode.USAGE


def test_unknown_output_type_is_a_usage_error_before_reading(tmp_path):
    source = tmp_path / "a.glb"
    source.write_bytes(b"glTF")
    result = invoke("convert", source, "-o", tmp_path / "out.xyz")
    assert result.exit_code == ExitCode.USAGE
    assert "HW-E-FORMAT-UNKNOWN" in result.stderr


@pytest.fixture
def fake_reader(monkeypatch):
    """Route every reader to a function the test chooses."""
    real_load = formats.load

    def install(func):
        monkeypatch.setattr(formats, "load", lambda spec: func if ":read" in spec else real_load(spec))

    return install


def test_rejected_input_exits_1_with_one_line_and_location(tmp_path, fake_reader):
    def reader(path, options, diag):
        raise FormatError("declared 4294967296 objects, 12 bytes remain", code="HW-E-COUNT", where="byte 8")

    fake_reader(reader)
    source = tmp_path / "bad.hwb"
    source.write_bytes(b"HWB\x00garbage")
    result = invoke("convert", source, "-o", tmp_path / "out.hwt")
    assert result.exit_code == ExitCode.INPUT_REJECTED
    assert result.stderr == f"error: {source}: declared 4294967296 objects, 12 bytes remain [HW-E-COUNT] at byte 8\n"
    assert not (tmp_path / "out.hwt").exists()


def test_unsupported_feature_exits_4(tmp_path, fake_reader):
    def reader(path, options, diag):
        raise UnsupportedError("KHR_materials_volume is not supported", code="HW-E-UNSUPPORTED-EXT")

    fake_reader(reader)
    source = tmp_path / "a.glb"
    source.write_bytes(b"glTF")
    assert invoke("convert", source, "-o", tmp_path / "o.hwb").exit_code == ExitCode.UNSUPPORTED


def test_a_bug_is_an_internal_error_without_traceback(tmp_path, fake_reader):
    def reader(path, options, diag):
        raise ZeroDivisionError("boom")

    fake_reader(reader)
    source = tmp_path / "a.glb"
    source.write_bytes(b"glTF")
    result = invoke("convert", source, "-o", tmp_path / "o.hwb")
    assert result.exit_code == ExitCode.INTERNAL
    assert "Traceback" not in result.stderr
    assert result.stderr.strip() == "error: internal error: ZeroDivisionError: boom [HW-E-INTERNAL]"


def test_json_report_has_the_stable_keys(tmp_path, fake_reader, monkeypatch):
    def reader(path, options, diag):
        diag.warn("HW-W-TEST", "dropped something", "node /a")
        return Scene()

    def writer(scene, path, options, diag):
        path.write_bytes(b"x")
        return {"nodes": 0}

    monkeypatch.setattr(formats, "load", lambda spec: reader if ":read" in spec else writer)
    source = tmp_path / "a.glb"
    source.write_bytes(b"glTF")
    result = invoke("convert", source, "-o", tmp_path / "o.hwb", "--json")
    assert result.exit_code == 0
    doc = json.loads(result.stdout)
    assert set(doc) >= {"schema_version", "tool", "input", "output", "stats", "issues", "timings_ms"}
    assert doc["issues"]["counts"]["warning"] == 1
    assert doc["issues"]["messages"][0] == {"code": "HW-W-TEST", "severity": "warning",
                                            "message": "dropped something", "where": "node /a"}
    assert doc["issues"]["truncated"] is False
    assert doc["stats"] == {"nodes": 0}
    assert "warning: dropped something [HW-W-TEST] at node /a" in result.stderr


def test_closed_stdout_pipe_stops_quietly(tmp_path):
    """`hwtool inspect big.hwb | head` must not end in a traceback or 'internal error'."""
    import subprocess
    import sys

    from hwtool.api import write_scene
    from hwtool.model import Group, HRoot, Scene

    big = tmp_path / "big.hwb"
    write_scene(Scene([HRoot(name="r", children=[Group(name=f"g{i}") for i in range(20000)])]), big)
    child = subprocess.Popen([sys.executable, "-m", "hwtool", "inspect", str(big)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child.stdout.readline()
    child.stdout.close()  # the reader goes away, as `head` does
    stderr = child.stderr.read().decode()
    assert child.wait(timeout=60) == ExitCode.IO
    assert stderr == ""


def test_obj_unit_option_scales_the_import(tmp_path):
    """--obj-meters-per-unit: an OBJ in centimetres comes in 100x smaller than in metres."""
    source = tmp_path / "tri.obj"
    source.write_text("v 0 0 0\nv 100 0 0\nv 0 100 0\nf 1 2 3\n")
    sizes = {}
    for unit in ("1", "0.01"):
        out = tmp_path / f"tri_{unit}.hwb"
        assert invoke("convert", source, "-o", out, "--obj-meters-per-unit", unit).exit_code == 0
        result = invoke("inspect", out, "--json")
        bounds = json.loads(result.stdout)["bounds"]
        sizes[unit] = bounds["max"][0] - bounds["min"][0]
    assert sizes["1"] == pytest.approx(10000.0, rel=1e-3)   # 100 m in cm
    assert sizes["0.01"] == pytest.approx(100.0, rel=1e-3)  # 100 cm
    assert invoke("convert", source, "-o", tmp_path / "x.hwb", "--obj-meters-per-unit", "0").exit_code == 2


def test_an_issue_is_reported_once():
    """The same issue at the same place (a prototype's content built per use) is said once, on
    stderr and in the report; the same message elsewhere is another issue."""
    import logging

    from hwtool.diagnostics import Diagnostics, log

    said = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = lambda record: said.append(record.getMessage())
    log.addHandler(handler)
    try:
        diag = Diagnostics()
        for _ in range(3):
            diag.warn("HW-W-TEST", "baked non-uniform scale of node 'leaf'", "/Tree/leaf")
        diag.warn("HW-W-TEST", "baked non-uniform scale of node 'leaf'", "/Bush/leaf")
    finally:
        log.removeHandler(handler)
    assert [i.where for i in diag.warnings] == ["/Tree/leaf", "/Bush/leaf"]
    assert len([m for m in said if "HW-W-TEST" in m]) == 2


READING_COMMANDS = ("convert", "inspect", "validate", "preview", "diff", "text2bin", "bin2text")


@pytest.mark.parametrize("name", READING_COMMANDS)
def test_every_reading_command_has_the_cap_flags(name):
    """CONTRACT.md: the global caps have documented defaults and flags to change them."""
    from hwtool.options import Limits

    text = CliRunner().invoke(main, [name, "--help"]).output
    for flag, default in (("--max-nodes", Limits.max_nodes), ("--max-depth", Limits.max_depth),
                          ("--max-vertices", Limits.max_vertices),
                          ("--max-string-bytes", Limits.max_string_bytes),
                          ("--max-link-depth", Limits.max_link_depth)):
        assert flag in text and f"default: {default}" in text


def test_cap_flags_are_honoured(tmp_path):
    from pathlib import Path

    box = Path(__file__).resolve().parent.parent / "fixtures/gltf/khronos/Box/glTF-Binary/Box.glb"
    runner = CliRunner()
    hwb, hwt = tmp_path / "box.hwb", tmp_path / "box.hwt"
    refused = runner.invoke(main, ["convert", str(box), "-o", str(hwb), "--max-vertices", "10"])
    assert refused.exit_code == 1 and "HW-E-LIMIT-VERTICES" in refused.output and not hwb.exists()
    assert runner.invoke(main, ["convert", str(box), "-o", str(hwb)]).exit_code == 0
    assert runner.invoke(main, ["bin2text", str(hwb), "-o", str(hwt)]).exit_code == 0
    for args, code in ((["inspect", str(hwb), "--max-nodes", "1"], "HW-E-LIMIT-NODES"),
                       (["validate", str(hwb), "--max-nodes", "1"], "HW-E-LIMIT-NODES"),
                       (["text2bin", str(hwt), "-o", str(tmp_path / "again.hwb"), "--max-depth", "1"],
                        "HW-E-LIMIT-DEPTH")):
        result = runner.invoke(main, args)
        assert result.exit_code == 1 and code in result.output, args
    assert not (tmp_path / "again.hwb").exists()
    assert runner.invoke(main, ["inspect", str(hwb)]).exit_code == 0


def test_the_process_exit_status_is_the_commands(tmp_path):
    """`python -m hwtool` (and the console script) ends with `os._exit` after the command
    (`cli.entry`): the status and everything written to stdout and stderr must survive it."""
    import subprocess
    import sys

    source = tmp_path / "tri.obj"
    source.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 9\n")

    def run(*args):
        return subprocess.run([sys.executable, "-m", "hwtool", *map(str, args)], capture_output=True, text=True)

    done = run("convert", source, "-o", tmp_path / "tri.hwb", "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["issues"]["counts"]["error"] == 0
    listing = run("bin2text", tmp_path / "tri.hwb", "-o", "-")
    assert listing.returncode == 0 and listing.stdout.rstrip().endswith("}")   # the whole text, flushed
    binary = subprocess.run([sys.executable, "-m", "hwtool", "convert", str(tmp_path / "tri.hwb"), "-o", "-",
                             "-f", "glb"], capture_output=True)
    assert binary.returncode == 0 and binary.stdout[:4] == b"glTF"
    assert int.from_bytes(binary.stdout[8:12], "little") == len(binary.stdout)   # every byte, flushed
    bad = run("convert", tmp_path / "bad.obj", "-o", tmp_path / "bad.hwb")
    assert bad.returncode == ExitCode.INPUT_REJECTED and bad.stderr.count("\n") == 1 and "error:" in bad.stderr
    assert run("convert", source).returncode == ExitCode.USAGE
    assert not (tmp_path / "bad.hwb").exists()
