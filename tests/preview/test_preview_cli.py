"""`hwtool preview` and `hwtool diff` through the CLI: outputs, JSON, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from hwtool.api import write_scene
from hwtool.cli import main
from hwtool.errors import ExitCode
from hwtool.model import GenOri, Group, PPath, Flags, TeleportTarget, Waveform

from preview_scenes import box_arrays, geom, placed, sphere_arrays, world


def _invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def _scene(shift=(0.0, 0.0, 0.0)):
    p, t, n = sphere_arrays(20.0)
    ball = geom((p + shift, t), normals=n, name="ball", color=(0.9, 0.4, 0.2))
    hop = PPath(points=[(0, 0, 0, 0), (0.5, 0, 30, 0), (1, 0, 0, 0)], forward_time=2.0,
                waveform=Waveform.LOOP_FORWARD)
    mover = Group(name="hopper", flags=Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM, children=[hop, ball])
    floor = placed(geom(box_arrays((150.0, 4.0, 150.0)), name="floor", color=(0.5, 0.6, 0.5)), (0, -22, 0))
    target = TeleportTarget(name="door", transform=GenOri(translation=(0.0, 10.0, 200.0)))
    return world(mover, floor, target)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("preview")
    write_scene(_scene(), d / "a.hwb")
    write_scene(_scene(shift=(6.0, 0.0, 0.0)), d / "shifted.hwb")
    good = (d / "a.hwb").read_bytes()
    (d / "broken.hwb").write_bytes(good[:len(good) // 2])  # truncated
    return d


def test_preview_writes_a_png(files, tmp_path):
    out = tmp_path / "a.png"
    r = _invoke("preview", files / "a.hwb", "-o", out, "--size", "96x72", "--samples", "1")
    assert r.exit_code == 0, r.output
    image = np.asarray(Image.open(out))
    assert image.shape == (72, 96, 3) and image.std() > 5


def test_preview_json_reports_the_camera_and_time(files, tmp_path):
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "a.png", "--size", "64x48", "--json",
                "--camera", "door", "--fov", "50")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    cam = doc["camera"]
    assert cam["position"] == [0.0, 10.0, 200.0] and cam["orientation"] == [0.0, 0.0, 0.0, 1.0]
    assert cam["fov_y_deg"] == 50.0 and 0 < cam["near"] < cam["far"]
    assert cam["root_position"].startswith("0 ")
    assert doc["render_ms"] > 0 and doc["tool"]["command"] == "preview"


def test_preview_same_input_same_bytes(files, tmp_path):
    for name in ("x.png", "y.png"):
        assert _invoke("preview", files / "a.hwb", "-o", tmp_path / name, "--size", "48x32").exit_code == 0
    assert (tmp_path / "x.png").read_bytes() == (tmp_path / "y.png").read_bytes()


def test_preview_times_write_a_numbered_sequence_that_moves(files, tmp_path):
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "f.png", "--times", "0:1:0.5", "--size", "48x36")
    assert r.exit_code == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["f_0000.png", "f_0001.png", "f_0002.png"]
    frames = [np.asarray(Image.open(tmp_path / n)) for n in names]
    assert not np.array_equal(frames[0], frames[1])


@pytest.mark.parametrize("args, count", [(("--times", "0:2:0.5"), 5), (("--turntable", "3"), 3)])
def test_preview_animate_writes_an_animated_png(files, tmp_path, args, count):
    out = tmp_path / "anim.png"
    r = _invoke("preview", files / "a.hwb", "-o", out, *args, "--animate", "--size", "40x30", "--samples", "1")
    assert r.exit_code == 0
    with Image.open(out) as im:
        assert im.n_frames == count and im.size == (40, 30)


@pytest.mark.parametrize("args, code", [
    (("--camera", "nowhere"), ExitCode.USAGE),
    (("--size", "12by7"), ExitCode.USAGE),
    (("--samples", "3"), ExitCode.USAGE),
    (("--animate",), ExitCode.USAGE),
    (("--camera", "door", "--fit"), ExitCode.USAGE),
    (("--times", "0:1:0.5", "--time", "2"), ExitCode.USAGE),
])
def test_preview_usage_errors_exit_2(files, tmp_path, args, code):
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "x.png", *args)
    assert r.exit_code == code
    assert not (tmp_path / "x.png").exists()


def test_preview_unknown_camera_names_the_known_ones(files, tmp_path):
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "x.png", "--camera", "nowhere")
    assert "door" in r.stderr and "[HW-E-PREVIEW-CAMERA]" in r.stderr
    assert r.stderr.startswith(f"error: {files / 'a.hwb'}: ")     # one line naming the file (CONTRACT)


def test_preview_input_and_io_errors(files, tmp_path):
    assert _invoke("preview", tmp_path / "none.hwb", "-o", tmp_path / "x.png").exit_code == ExitCode.IO
    assert _invoke("preview", files / "broken.hwb", "-o", tmp_path / "x.png").exit_code == ExitCode.INPUT_REJECTED
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "no" / "dir" / "x.png", "--size", "16x16")
    assert r.exit_code == ExitCode.IO


def test_diff_of_a_file_with_itself_is_zero(files):
    r = _invoke("diff", files / "a.hwb", files / "a.hwb", "--json", "--max-error", "0", "--min-psnr", "99")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert doc["geometry"]["surface"]["hausdorff"] == 0.0
    assert doc["visual"]["min_psnr_db"] == 100.0 and doc["thresholds"]["passed"]
    assert doc["geometry"]["animation_length_s"] == {"a": 2.0, "b": 2.0}
    assert len(doc["visual"]["views"]) == 6  # 3 times x 2 cameras


def test_diff_measures_a_shift_and_thresholds_exit_1(files, tmp_path):
    r = _invoke("diff", files / "a.hwb", files / "shifted.hwb", "--json")
    assert r.exit_code == 0
    surf = json.loads(r.stdout)["geometry"]["surface"]
    assert surf["hausdorff"] == pytest.approx(6.0, abs=0.3)
    assert 0 < surf["mean_distance"] < surf["hausdorff"]
    r = _invoke("diff", files / "a.hwb", files / "shifted.hwb", "--max-error", "0.001")
    assert r.exit_code == ExitCode.INPUT_REJECTED and "FAILED: --max-error" in r.stdout
    r = _invoke("diff", files / "a.hwb", files / "shifted.hwb", "--min-psnr", "60", "--image", tmp_path / "d.png")
    assert r.exit_code == ExitCode.INPUT_REJECTED and "FAILED: --min-psnr" in r.stdout
    with Image.open(tmp_path / "d.png") as sheet:
        assert sheet.size == (3 * 256 + 2 * 4, 6 * 192 + 5 * 4)


def test_diff_across_formats_sees_only_quantization(files, tmp_path):
    """The .hwb against the same surface as OBJ (metres, the importer's default): tiny Hausdorff."""
    from hwtool.preview.evaluate import Evaluator
    from hwtool.api import read_scene
    frame = Evaluator(read_scene(files / "a.hwb")).frame(0.0)
    lines, base = [], 1
    for mesh in frame.meshes:
        lines += ["v " + " ".join(repr(float(c) / 100.0) for c in p) for p in mesh.positions]
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in mesh.triangles]
        base += len(mesh.positions)
    (tmp_path / "same.obj").write_text("\n".join(lines) + "\n")
    r = _invoke("diff", files / "a.hwb", tmp_path / "same.obj", "--json", "--max-error", "0.001")
    assert r.exit_code == 0, r.stdout
    doc = json.loads(r.stdout)
    assert doc["geometry"]["surface"]["hausdorff_rel"] < 0.001
    assert "ball" in doc["geometry"]["names_only_in_a"]


def test_diff_missing_input_exits_3(files, tmp_path):
    assert _invoke("diff", files / "a.hwb", tmp_path / "none.obj").exit_code == ExitCode.IO


def test_diff_usage_error_exits_2(files):
    assert _invoke("diff", files / "a.hwb", files / "a.hwb", "--size", "big").exit_code == ExitCode.USAGE


def test_preview_times_json_lists_every_frame(files, tmp_path):
    r = _invoke("preview", files / "a.hwb", "-o", tmp_path / "f.png", "--times", "0:1:0.5", "--size", "32x24",
                "--samples", "1", "--json")
    doc = json.loads(r.stdout)
    assert [f["time"] for f in doc["frames"]] == [0.0, 0.5, 1.0]
    assert len({tuple(f["camera"]["position"]) for f in doc["frames"]}) == 1  # one steady automatic camera
    assert doc["output"] == [str(tmp_path / f"f_000{i}.png") for i in range(3)]
