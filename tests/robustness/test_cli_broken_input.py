"""`hwtool convert` and `hwtool inspect` on broken input of every format (CONTRACT.md).

Each must exit 1 (3/4 where that is the right meaning), print exactly one
stderr line ``error: ... [HW-E-...]`` with no traceback, and leave nothing
in the output folder: no out.hwb, no temporary file.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from .harness import FIXTURES, ROOT
from .seeds import mesh_seeds

FUZZ = FIXTURES / "fuzz"


def _cut(rel: str, fraction: float = 0.5) -> tuple[str, bytes]:
    data = (FIXTURES / rel).read_bytes()
    return Path(rel).name, data[: int(len(data) * fraction)]


def _append(rel: str, text: str) -> tuple[str, bytes]:
    return Path(rel).name, (FIXTURES / rel).read_bytes() + text.encode()


def broken_inputs() -> dict[str, tuple[str, bytes]]:
    """label -> (file name, bytes): mutations every reader must reject."""
    meshes = mesh_seeds()
    return {
        "hwb truncated": _cut("scenes/large_universe.hwb"),
        "hwt truncated": _cut("scenes/every_kind.hwt", 0.3),
        "cg truncated": _cut("cg/quad.cg"),
        "glb truncated": _cut("gltf/khronos/Box/glTF-Binary/Box.glb"),
        "gltf truncated": _cut("gltf/khronos/Triangle/glTF-Embedded/Triangle.gltf"),
        "obj index out of range": _append("obj/assimp/testmixed/testmixed.obj", "\nf 1 2 99999999\n"),
        "usda syntax error": _append("usd/tinyusdz/models/translated-cube.usda", '\ndef Mesh "x" {{{\n'),
        "usdc truncated": _cut("usd/tinyusdz/models/translated-cube.usdc"),
        "usdz truncated": _cut("usd/tinyusdz/models/cube.usdz"),
        "ply truncated": ("cube.ply", meshes["cube_binary.ply"][:200]),
        "stl vertex nan": ("cube.stl", meshes["cube_ascii.stl"].replace(b"vertex -1", b"vertex nan", 1)),
        "off index out of range": ("cube.off", meshes["cube.off"].replace(b"3 0 1 3", b"3 0 1 99", 1)),
    }


def _hwtool(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "hwtool", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env=env)


def _assert_one_error_line(proc: subprocess.CompletedProcess, what: str) -> None:
    lines = proc.stderr.splitlines()
    assert proc.returncode in (1, 3, 4), (what, proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, (what, proc.stderr[-2000:])
    assert len(lines) == 1, (what, proc.stderr[-2000:])
    assert lines[0].startswith("error: ") and re.search(r"\[HW-E-[A-Z0-9-]+\]", lines[0]), (what, lines)


def _run_both(label: str, name: str, data: bytes, tmp: Path) -> list[tuple[str, subprocess.CompletedProcess]]:
    src = tmp / label.replace(" ", "_") / "in"
    out = tmp / label.replace(" ", "_") / "out"
    src.mkdir(parents=True)
    out.mkdir()
    bad = src / name
    bad.write_bytes(data)
    convert = _hwtool("convert", str(bad), "-o", str(out / "out.hwb"), cwd=out)
    leftovers = sorted(p.name for p in out.iterdir())
    inspect = _hwtool("inspect", str(bad), cwd=out)
    return [(f"{label}: convert (left {leftovers})", convert, leftovers), (f"{label}: inspect", inspect, [])]


def test_broken_input_exits_with_one_error_line_and_no_output(tmp_path):
    inputs = broken_inputs()
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda item: _run_both(item[0], *item[1], tmp_path), inputs.items()))
    failures = []
    for pair in runs:
        for what, proc, leftovers in pair:
            try:
                _assert_one_error_line(proc, what)
                assert leftovers == [], f"{what}: the output folder is not empty"
            except AssertionError as exc:
                failures.append(str(exc)[:600])
    assert not failures, "\n".join(failures)


@pytest.mark.skipif(not FUZZ.is_dir(), reason="no fuzz corpus")
def test_fuzz_corpus_inputs_that_are_rejected_say_so_in_one_line(tmp_path):
    """Every committed finding through `inspect` at once: one error line per rejected file."""
    from .test_replay import KNOWN_FILES, KNOWN_FATAL_FILES
    files = sorted(p for p in FUZZ.rglob("*") if p.is_file() and p.suffix != ".md"
                   and p.name not in {**KNOWN_FILES, **KNOWN_FATAL_FILES})
    proc = _hwtool("inspect", "--tree-limit", "0", *map(str, files), cwd=tmp_path)
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr, proc.stderr[-2000:]
    for line in proc.stderr.splitlines():
        assert line.startswith(("error: ", "warning: ")) and "[HW-" in line, line
    assert proc.returncode in (0, 1, 3, 4), proc.stderr[-2000:]


@pytest.mark.parametrize("extension", [".hwb", ".hwt", ".glb", ".gltf", ".obj", ".usda", ".usdc", ".usd", ".cg"])
def test_output_into_a_missing_folder_is_an_io_error(tmp_path, extension):
    """usd-core's .usdc export goes through its own temporary file: a missing folder was
    FileNotFoundError, HW-E-INTERNAL; every writer now says HW-E-IO-WRITE, exit 3."""
    from hwtool.api import convert
    from hwtool.errors import ExitCode, HwError

    with pytest.raises(HwError) as info:
        convert(FIXTURES / "scenes" / "every_kind.hwt", tmp_path / "missing" / f"out{extension}")
    assert (info.value.code, info.value.exit_code) == ("HW-E-IO-WRITE", ExitCode.IO), info.value.one_line()
    assert not (tmp_path / "missing").exists()


def test_gltf_uri_with_a_nul_byte_is_a_missing_file(tmp_path):
    from hwtool.api import read_scene
    from hwtool.diagnostics import Diagnostics
    from hwtool.errors import HwError

    diag = Diagnostics(echo=False)
    read_scene(FUZZ / "gltf" / "image_uri_nul_byte_valueerror.gltf", diag=diag)
    assert [(i.code, i.where) for i in diag.issues if "NUL" in i.message] == [("HW-W-GLTF-IMAGE-MISSING",
                                                                               "/images/0")]
    doc = (FUZZ / "gltf" / "image_uri_nul_byte_valueerror.gltf").read_text()
    bad = tmp_path / "buffer.gltf"
    bad.write_text(re.sub(r'"uri": "data:[^"]*"', '"uri": "buffer%00.bin"', doc, count=1))
    with pytest.raises(HwError) as info:
        read_scene(bad)
    assert (info.value.code, info.value.where) == ("HW-E-GLTF-URI-MISSING", "/buffers/0")


def test_instancing_cycle_error_says_where(tmp_path):
    from hwtool.api import read_scene
    from hwtool.errors import HwError

    path = tmp_path / "cycle.hwt"
    path.write_text('hwt 1.0\nHRoot "w" {\n  Prototype @a "a" { Instance "to b" { prototype @b } }\n'
                    '  Prototype @b "b" { Instance "to a" { prototype @a } }\n}\n')
    with pytest.raises(HwError) as info:
        read_scene(path)
    assert (info.value.code, info.value.where) == ("HW-E-REF-CYCLE", "node 1")
    assert info.value.message == "Prototype 'a' instances itself"
