"""The formats commands, one test per exit code (CONTRACT.md), through click's CliRunner."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from hwtool.cli import main
from hwtool.errors import ExitCode


@pytest.fixture
def runner():
    return CliRunner(mix_stderr=False) if "mix_stderr" in CliRunner.__init__.__code__.co_varnames \
        else CliRunner()


@pytest.fixture
def scenes(fixtures_dir):
    return fixtures_dir / "scenes"


def test_text2bin_then_bin2text_round_trip(runner, scenes, tmp_path):
    out = tmp_path / "w.hwb"
    r = runner.invoke(main, ["text2bin", str(scenes / "every_kind.hwt"), "-o", str(out)])
    assert r.exit_code == ExitCode.OK, r.output
    assert out.read_bytes() == (scenes / "every_kind.hwb").read_bytes()
    r = runner.invoke(main, ["bin2text", str(out), "-o", "-"])
    assert r.exit_code == ExitCode.OK
    assert r.stdout.startswith("hwt 1.0\n")
    text = tmp_path / "w.hwt"
    text.write_text(r.stdout, encoding="utf-8")
    r = runner.invoke(main, ["text2bin", str(text)])  # default output: w.hwb next to it
    assert r.exit_code == ExitCode.OK
    assert out.read_bytes() == (scenes / "every_kind.hwb").read_bytes()


def test_text2bin_to_stdout(runner, scenes):
    r = runner.invoke(main, ["text2bin", str(scenes / "large_universe.hwt"), "-o", "-"])
    assert r.exit_code == ExitCode.OK
    assert r.stdout_bytes == (scenes / "large_universe.hwb").read_bytes()


@pytest.mark.parametrize("command, content", [("text2bin", "hwt 1.0\nGroup {\n"),
                                               ("bin2text", "HWB\x00 not really")])
def test_malformed_input_exits_1_with_one_line(runner, tmp_path, command, content):
    src = tmp_path / "bad.in"
    src.write_text(content)
    out = tmp_path / "out"
    r = runner.invoke(main, [command, str(src), "-o", str(out)])
    assert r.exit_code == ExitCode.INPUT_REJECTED
    assert r.stderr.startswith("error: ") and r.stderr.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("argv", [["text2bin"], ["bin2text", "a.hwb", "--bogus"],
                                  ["inspect"], ["inspect", "x.hwb", "--tree-limit", "-3"]])
def test_usage_errors_exit_2(runner, argv):
    assert runner.invoke(main, argv).exit_code == ExitCode.USAGE


@pytest.mark.parametrize("command", ["text2bin", "bin2text", "inspect"])
def test_missing_file_exits_3(runner, tmp_path, command):
    r = runner.invoke(main, [command, str(tmp_path / "missing.hwb")])
    assert r.exit_code == ExitCode.IO
    assert "no such file" in r.stderr


def test_inspect_text_shows_tree_counts_and_flags(runner, scenes):
    r = runner.invoke(main, ["inspect", str(scenes / "every_kind.hwb")])
    assert r.exit_code == ExitCode.OK
    assert "Group 'door' [STATIC_TRANSFORM | ELE_ANI_PRESENT | ELE_ANI_XFORM]" in r.stdout
    assert "counts: " in r.stdout and "Geom 6" in r.stdout
    assert "triangles" not in r.stdout  # geometry is decoded only with --stats
    r = runner.invoke(main, ["inspect", "--stats", "--tree-limit", "0", str(scenes / "every_kind.hwb")])
    assert "geometry: 16 triangles, 0 lines, 0 points" in r.stdout
    assert "Geom 'panel'" not in r.stdout


def test_inspect_json_keys_and_bounds(runner, scenes):
    r = runner.invoke(main, ["inspect", "--json", str(scenes / "large_universe.hwb")])
    assert r.exit_code == ExitCode.OK
    doc = json.loads(r.stdout)
    for key in ("schema_version", "nodes", "triangles", "points", "lines", "geometry_bytes", "bounds"):
        assert key in doc
    assert doc["nodes"] == {"Geom": 2, "HRoot": 2}
    assert doc["triangles"] == 8 and doc["geometry_bytes"] == 128
    assert doc["bits_per_triangle"] == 8 * 128 / 8      # how well it compressed: both Geoms draw triangles
    lo, hi = doc["bounds"]["min"], doc["bounds"]["max"]
    # the tetrahedron spans the normalized cube (+-0.99997) scaled by 100 around sol's origin ...
    assert lo == pytest.approx([-99.99695] * 3, abs=1e-3)
    # ... and the outpost sits 4.2465 ly (and 1.25 au) away, plus its own 10 cm + 100 cm
    ly_cm, au_cm = 946073047258080000, 14959787070000
    assert hi[0] == pytest.approx(4.2465 * ly_cm + 10 + 99.99695, rel=1e-15)
    assert hi[2] == pytest.approx(1.25 * au_cm + 99.99695, rel=1e-12)


def test_inspect_bounds_apply_transforms_and_operators(runner, tmp_path, scenes):
    src = tmp_path / "moved.hwt"
    src.write_text("""hwt 1.0
HRoot {
  Group {
    transform translation 1000.0 0.0 0.0 scale 2.0
    PPath { points [ (0.0 5.0 0.0 0.0) (1.0 50.0 0.0 0.0) ] }
    Geom {
      transform scale 10.0
      geometry {
        type triangle present normals version 1 0 2
        data hex {
          19008010 14802019 84504082 38270fdf ffc000c0 00b481ff b301ffac 01cb9a00
          e7d8c0e7 d680d58d 406bcf00 6bea4066 e62033f6 e033e010 00660000 00620000
        }
      }
    }
  }
}
""", encoding="utf-8")
    r = runner.invoke(main, ["inspect", "--json", str(src)])
    assert r.exit_code == ExitCode.OK, r.stderr
    b = json.loads(r.stdout)["bounds"]
    # at t = 0 the PPath is at its first point: offset 0; the group scales by 2
    assert b["min"][0] == pytest.approx(1000 - 20 * 0.99997, abs=1e-3)
    assert b["max"][0] == pytest.approx(1000 + 20 * 0.99997, abs=1e-3)


def test_inspect_json_several_files(runner, scenes):
    r = runner.invoke(main, ["inspect", "--json", str(scenes / "every_kind.hwb"),
                             str(scenes / "large_universe.hwt")])
    doc = json.loads(r.stdout)
    assert doc["schema_version"] == 1 and len(doc["files"]) == 2
    assert doc["files"][1]["format"] == "hwt"


def test_inspect_check_reports_each_file_and_the_worst_code(runner, scenes, tmp_path):
    bad = tmp_path / "bad.hwb"
    data = bytearray((scenes / "large_universe.hwb").read_bytes())
    data[40] ^= 1
    bad.write_bytes(bytes(data))
    good = scenes / "every_kind.hwb"
    r = runner.invoke(main, ["inspect", "--check", str(good), str(bad)])
    assert r.exit_code == ExitCode.INPUT_REJECTED
    lines = r.stdout.splitlines()
    assert lines[0] == f"OK {good}"
    assert lines[1].startswith(f"ERR {bad}: ") and "[HW-E-HWB-" in lines[1]
    r = runner.invoke(main, ["inspect", "--check", str(good), str(tmp_path / "gone.hwb")])
    assert r.exit_code == ExitCode.IO
    assert runner.invoke(main, ["inspect", "--check", str(good)]).exit_code == ExitCode.OK


def test_commands_have_help(runner):
    for command in ("text2bin", "bin2text", "inspect"):
        r = runner.invoke(main, [command, "--help"])
        assert r.exit_code == 0 and "Usage:" in r.output


def test_inspect_json_lists_failed_files(runner, scenes, tmp_path):
    r = runner.invoke(main, ["inspect", "--json", str(scenes / "every_kind.hwb"), str(tmp_path / "no.hwb")])
    assert r.exit_code == ExitCode.IO
    doc = json.loads(r.stdout)
    assert doc["files"][1]["error"]["code"] == "HW-E-IO-MISSING"
    assert doc["files"][0]["nodes"]["Geom"] == 6


def test_registry_converts_between_the_two_forms(scenes, tmp_path):
    from hwtool.api import convert, read_scene
    convert(scenes / "every_kind.hwt", tmp_path / "a.hwb")
    assert (tmp_path / "a.hwb").read_bytes() == (scenes / "every_kind.hwb").read_bytes()
    convert(tmp_path / "a.hwb", tmp_path / "a.hwt")
    assert read_scene(tmp_path / "a.hwt").roots[0].name == "world"


TETRA = """geometry {
        type triangle present normals version 1 0 2
        data hex {
          19008010 14802019 84504082 38270fdf ffc000c0 00b481ff b301ffac 01cb9a00
          e7d8c0e7 d680d58d 406bcf00 6bea4066 e62033f6 e033e010 00660000 00620000
        }
      }"""


def test_inspect_bounds_show_prototypes_only_through_instances(runner, tmp_path):
    src = tmp_path / "instanced.hwt"
    src.write_text(f"""hwt 1.0
HRoot {{
  Prototype @p {{
    transform translation 5000.0 0.0 0.0 scale 100000.0
    Geom {{ transform translation 0.0 10.0 0.0 {TETRA} }}
  }}
  Instance {{ prototype @p transform translation 0.0 0.0 -300.0 }}
}}
""", encoding="utf-8")
    r = runner.invoke(main, ["inspect", "--json", str(src)])
    assert r.exit_code == ExitCode.OK, r.stderr
    b = json.loads(r.stdout)["bounds"]
    # the prototype's own place (x = 5000) is a definition; the instance shows it at z = -300
    assert b["min"] == pytest.approx([-0.99997, 9.00003, -300.99997], abs=1e-4)
    assert b["max"] == pytest.approx([0.99997, 10.99997, -299.00003], abs=1e-4)
    r = runner.invoke(main, ["inspect", str(src)])
    assert "Instance -> Prototype ''" in r.stdout


def test_bin2text_hex_keeps_streams_as_hex_and_reads_back_the_same(runner, scenes, tmp_path):
    out = tmp_path / "hex.hwt"
    r = runner.invoke(main, ["bin2text", "--hex", str(scenes / "every_kind.hwb"), "-o", str(out)])
    assert r.exit_code == ExitCode.OK
    text = out.read_text(encoding="utf-8")
    assert "commands {" not in text and "data hex {" in text
    r = runner.invoke(main, ["text2bin", str(out), "-o", "-"])
    assert r.stdout_bytes == (scenes / "every_kind.hwb").read_bytes()


def test_bits_per_triangle_counts_only_the_triangle_streams():
    import numpy as np

    from hwtool.cli.inspect import geometry_stats
    from hwtool.compress.geom import make_geom
    from hwtool.model import HRoot, Scene
    p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tris = make_geom(p, np.array([[0, 1, 2], [0, 2, 3]]))
    wire = make_geom(p, lines=np.array([[0, 1], [1, 2], [2, 3]]))
    assert geometry_stats(Scene([HRoot(children=[wire])]))["bits_per_triangle"] is None
    both = geometry_stats(Scene([HRoot(children=[tris, wire])]))
    assert both["bits_per_triangle"] == 8 * len(tris.geometry.data) / 2
