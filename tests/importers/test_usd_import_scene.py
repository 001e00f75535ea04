"""USD all the way to a HoloWeb Scene (scenebuild + codec) and through the CLI."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hwtool import api
from hwtool.model.flags import Flags
from hwtool.model.node import children_of

from .scene_helpers import kinds, read, walk
from .test_usd_import import CATALOG_TRIANGLES, USD, usd_files

def named(scene, name):
    return next(n for n in walk(scene) if n.name == name)


def decoded_triangles(scene) -> int:
    """Triangles drawn at one time: Geoms outside Prototypes, plus a Prototype's once per Instance;
    of a TLoop's frames (baked deformation) only the first."""
    from hwtool.compress.geom import decode_geom

    def tris(node):
        return sum(len(decode_geom(g).triangles) for g in _geoms(node))

    total = 0
    for root in scene.roots:
        for node in children_of(root):
            if type(node).__name__ != "Prototype":
                total += tris(node)
    protos = {id(p): tris(p) for p in kinds(scene, "Prototype")}
    for inst in kinds(scene, "Instance"):
        total += protos[id(inst.prototype)]
    return total


def _geoms(node):
    stack = [node]
    while stack:
        n = stack.pop()
        if type(n).__name__ == "Geom":
            yield n
        if type(n).__name__ != "Prototype" or n is node:
            kids = children_of(n)
            if kids and type(kids[0]).__name__ == "TLoop":
                kids = kids[1:2]   # one frame shows at a time
            stack.extend(kids)


@pytest.mark.parametrize("path", usd_files(USD), ids=lambda p: str(p.relative_to(USD)))
def test_every_copied_usd_fixture_converts(path):
    scene, diag = read(path, allow_external=True)
    assert type(scene.roots[0]).__name__ == "HRoot"
    assert not diag.errors
    name = str(path.relative_to(USD))
    if name in CATALOG_TRIANGLES:
        assert decoded_triangles(scene) == CATALOG_TRIANGLES[name]


def test_box_animated_operators_and_times():
    scene, _ = read(USD / "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz")
    ops = [n for n in walk(scene) if type(n).__name__ in ("PPath", "RPath", "PRPath")]
    assert {type(o).__name__ for o in ops} == {"PPath", "RPath"}
    for op in ops:
        assert op.forward_time == pytest.approx(89 / 24)
        alphas = [p[0] for p in op.points]
        assert alphas[0] == 0.0 and alphas[-1] == 1.0 and np.all(np.diff(alphas) > 0)
    # the translation keys of node_0 end at 3.7083 s (the last time code, 89): alpha 1
    assert named(scene, "node_0").children[0] in ops


def test_rotation_turns_come_through(tmp_path):
    scene, _ = read(USD / "tinyusdz/tests/usda/timesamples-001.usda")
    rpath = kinds(scene, "RPath")
    assert len(rpath) == 1
    assert rpath[0].forward_time > 0


def test_units_metres_per_unit_and_up_axis():
    from hwtool.compress.geom import decode_geom

    folder = USD / "usd-wg/test_assets/foundation/stage_configuration"
    scene, _ = read(folder / "metersPerUnit/metersPerUnit_10.usda", allow_external=True)
    cube = next(g for g in kinds(scene, "Geom") if g.name == "cube_10")
    # a default Cube has size 2; 2 units of 10 m = 2000 cm
    assert np.allclose(np.ptp(decode_geom(cube).positions, axis=0), 2000.0, rtol=1e-3)
    scene, diag = read(folder / "upAxis/upAxis_Z.usda", allow_external=True)
    # the +Z axis cube of a Z-up file points up (+Y) in HoloWeb; 1.1 units of 1 cm
    assert np.allclose(named(scene, "Z").transform.translation, (0, 1.1, 0), atol=1e-9)
    assert np.allclose(named(scene, "Y").transform.translation, (0, 0, -1.1), atol=1e-9)
    assert "HW-W-NONUNIFORM-SCALE" in {i.code for i in diag.warnings}
    scene, _ = read(folder / "upAxis/upAxis_Y.usda", allow_external=True)
    assert np.allclose(named(scene, "Y").transform.translation, (0, 1.1, 0), atol=1e-9)


def test_point_instancer_is_one_prototype_and_four_instances():
    scene, _ = read(USD / "tinyusdz/tests/usda/pointinstancer-001.usda")
    protos, instances = kinds(scene, "Prototype"), kinds(scene, "Instance")
    assert len(protos) == 1 and len(instances) == 4
    assert all(i.prototype is protos[0] for i in instances)
    assert decoded_triangles(scene) == 48


def test_lights_go_under_an_environment_sphere_and_cameras_become_targets():
    scene, _ = read(USD / "tinyusdz/models/blendshape.usda")
    assert len(kinds(scene, "EnvironmentProximitySphere")) == 1
    lights = kinds(scene, "Light")
    assert len(lights) == 2
    assert len(kinds(scene, "TeleportTarget")) == 1 and len(kinds(scene, "AvatarSoul")) == 1


def test_lod_variant_set_becomes_an_lod_node(tmp_path):
    path = tmp_path / "lod.usda"
    path.write_text("""#usda 1.0
def Xform "thing" (
    variants = { string lod = "high" }
    prepend variantSets = "lod"
) {
    variantSet "lod" = {
        "high" {
            def Sphere "s" {
                double radius = 1
            }
        }
        "low" {
            def Cube "c" {
                double size = 2
            }
        }
    }
}
""")
    scene, _ = read(path)
    lods = kinds(scene, "LOD")
    assert len(lods) == 1
    d = list(lods[0].distances)
    assert all(a >= b for a, b in zip(d, d[1:]))
    # the LOD's group: the operator, then the levels coarsest first ("low" < "high" by name)
    group = next(n for n in walk(scene) if children_of(n) and children_of(n)[0] is lods[0])
    assert len(children_of(group)) == 3


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "hwtool", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("name, content", [
    ("syntax.usda", b"#usda 1.0\ndef Xform \"a\" {\n  float x = \n"),
    ("notzip.usdz", b"not a zip"),
    ("garbage.usdc", b"PXR-USDC" + bytes(200)),
])
def test_cli_malformed_usd_is_one_line_and_exit_1(tmp_path, name, content):
    bad = tmp_path / name
    bad.write_bytes(content)
    out = tmp_path / "out.hwb"
    result = _cli("convert", bad, "-o", out)
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "HW-E-USD" in lines[0]
    assert "Traceback" not in result.stderr and not out.exists()


def test_cli_converts_usdz_to_hwb(tmp_path):
    out = tmp_path / "box.hwb"
    result = _cli("convert", USD / "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz", "-o", out)
    assert result.returncode == 0, result.stderr
    assert "Warning:" not in result.stderr  # pxr's own stderr lines never leak
    assert decoded_triangles(api.read_scene(out)) == 254


def test_camera_becomes_a_teleport_target_at_the_camera_position():
    scene, _ = read(USD / "usd-wg/test_assets/_common/animated_cube_translation.usda")
    assert len(kinds(scene, "TeleportTarget")) == 1
    camera = named(scene, "camera")  # metersPerUnit 0.01: the file's units are centimetres
    assert np.allclose(camera.transform.translation, (50, 0, 1129.0351765518724))
    assert any(type(c).__name__ == "TeleportTarget" for c in children_of(camera))


def test_animated_triangle_quarter_turns():
    """The USDZ twin of glTF AnimatedTriangle: a turn about Z in 1 s (25 codes at 24 per second)."""
    scene, _ = read(USD / "usd-wg/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz")
    (rpath,) = kinds(scene, "RPath")
    assert rpath.forward_time == pytest.approx(1.0)
    pts = np.array(rpath.points, dtype=np.float64)
    for alpha, degrees in ((0.25, 90.0), (0.5, 180.0), (0.75, 270.0)):
        q = np.array([np.interp(alpha, pts[:, 0], pts[:, k]) for k in range(1, 5)])
        q /= np.linalg.norm(q)
        angle = math.degrees(2 * math.atan2(q[2], q[3])) % 360  # about +Z
        assert angle == pytest.approx(degrees, abs=1.0)


SHARED = Path(__file__).resolve().parents[3] / "shared" / "fixtures"


@pytest.mark.skipif(not (SHARED / "usd").is_dir(), reason="shared fixtures not present")
@pytest.mark.parametrize("path", usd_files(SHARED / "usd") if (SHARED / "usd").is_dir() else [],
                         ids=lambda p: str(p.relative_to(SHARED)))
def test_live_sweep_shared_usd_converts(path):
    scene, diag = read(path, allow_external=True)
    assert type(scene.roots[0]).__name__ == "HRoot" and not diag.errors


def test_interpolation_test_usdz_has_one_operator_per_animated_node():
    """The USDZ twin of glTF InterpolationTest: 3 translation, 3 rotation, 3 scale nodes."""
    scene, _ = read(USD / "usd-wg/test_assets/USDZ/InterpolationTest/InterpolationTest.usdz")
    ops = [n for n in walk(scene) if type(n).__name__ in ("PPath", "RPath", "PRPath", "Scaler")]
    assert sorted(type(o).__name__ for o in ops) == ["PPath"] * 3 + ["RPath"] * 3 + ["Scaler"] * 3
    assert all(o.forward_time == pytest.approx(41 / 24) for o in ops)
    for op in ops:  # each operator is the first child of its group, flagged so
        group = next(n for n in walk(scene) if children_of(n) and children_of(n)[0] is op)
        assert group.flags & Flags.ELE_ANI_XFORM and group.flags & Flags.ELE_ANI_PRESENT


@pytest.mark.parametrize("name", [
    "usd-wg/test_assets/USDZ/BoxAnimated/BoxAnimated.usdz",
    "usd-wg/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz",
    "usd-wg/test_assets/USDZ/InterpolationTest/InterpolationTest.usdz",
    "usd-wg/test_assets/_common/animated_cube_translation.usda",
    "tinyusdz/tests/usda/timesamples-002.usda",
    "tinyusdz/tests/usda/xform-timesamples-001.usda",
])
def test_world_transforms_follow_pxr_over_the_clip(name):
    """Every uniquely named Xformable prim: its HoloWeb group's world transform, evaluated by
    the spec's operator semantics at 25 times, matches pxr's ComputeLocalToWorldTransform at
    the same time (converted to cm, +Y up) within 0.1 % of the scene diagonal and 0.5 degree."""
    from pxr import Usd, UsdGeom

    from hwtool.importers.scenebuild import conversion_matrix, split_matrix

    from .gltf_helpers import rotation_angle_deg, world_transforms

    scene, _ = read(USD / name)
    stage = Usd.Stage.Open(str(USD / name))
    mpu, up = UsdGeom.GetStageMetersPerUnit(stage), UsdGeom.GetStageUpAxis(stage)
    conv = conversion_matrix(mpu, up)
    tcps = stage.GetTimeCodesPerSecond()
    prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    names = [p.GetName() for p in prims]
    prims = [p for p in prims if names.count(p.GetName()) == 1]
    samples = sorted({t for p in prims for op in UsdGeom.Xformable(p).GetOrderedXformOps()
                      for t in op.GetTimeSamples()})
    start = stage.GetStartTimeCode() if stage.HasAuthoredMetadata("startTimeCode") else samples[0]
    end = stage.GetEndTimeCode() if stage.HasAuthoredMetadata("endTimeCode") else samples[-1]
    bounds = UsdGeom.BBoxCache(Usd.TimeCode(start), ["default", "render"]).ComputeWorldBound(
        stage.GetPseudoRoot()).ComputeAlignedRange()
    diagonal = max(np.linalg.norm(np.array(bounds.GetMax()) - np.array(bounds.GetMin())), 1.0)
    diagonal *= 100 * mpu
    worst_d = worst_a = 0.0
    compared = set()
    for code in np.linspace(start, end, 25)[:-1]:  # the last instant wraps to alpha 0 (looped)
        hw = world_transforms(scene, (code - start) / tcps)
        for prim in prims:
            if prim.GetName() not in hw:
                continue
            compared.add(prim.GetName())
            src = conv @ np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(
                Usd.TimeCode(code))).T @ np.linalg.inv(conv)
            got = hw[prim.GetName()]
            worst_d = max(worst_d, float(np.linalg.norm(got[:3, 3] - src[:3, 3])))
            if not split_matrix(src).has_residual:
                worst_a = max(worst_a, rotation_angle_deg(got, src))
    assert worst_d <= 1e-3 * diagonal, (worst_d, diagonal)
    assert worst_a <= 0.5
    animated = {p.GetName() for p in prims if UsdGeom.Xformable(p).TransformMightBeTimeVarying()}
    assert animated and animated <= compared


def test_obj_and_usd_conversions_are_deterministic_across_hash_seeds(tmp_path):
    import hashlib
    import os

    from .test_obj_import import OBJ

    inputs = [OBJ / "assimp/spider/spider.obj",
              USD / "usd-wg/full_assets/Vehicles/USD_Mini_Car_Kit/assets/wheels/wheelVariants.usda"]
    for src in inputs:
        digests = set()
        for seed in ("1", "2"):
            out = tmp_path / f"{src.stem}-{seed}.hwb"
            env = {**os.environ, "PYTHONHASHSEED": seed}
            subprocess.run([sys.executable, "-m", "hwtool", "-q", "convert", str(src), "-o", str(out),
                            "--allow-external"], check=True, env=env, capture_output=True, timeout=300)
            digests.add(hashlib.sha256(out.read_bytes()).hexdigest())
        assert len(digests) == 1, src.name


FUZZ_USD = USD.parent / "fuzz" / "usd"


@pytest.mark.parametrize("name", ["crate_word_0x80000000_segfault.usdc", "crate_flip_bit_709_segfault.usdc"])
def test_cli_crate_that_crashes_usd_core_is_one_line_and_exit_1(tmp_path, name):
    """usd-core segfaults on these in-process; the child-process probe turns that into an error."""
    out = tmp_path / "out.hwb"
    result = _cli("convert", FUZZ_USD / name, "-o", out)
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "[HW-E-USD-CRASH]" in lines[0] and "SIGSEGV" in lines[0], lines
    assert not out.exists()


def test_which_files_are_probed_in_a_child(tmp_path):
    from hwtool.importers.usd_stage import needs_probe

    text = tmp_path / "plain.usda"
    text.write_text('#usda 1.0\ndef Xform "a" {}\n')
    referencing = tmp_path / "set.usda"
    referencing.write_text('#usda 1.0\ndef Xform "a" (references = @./parts/cube.usdc@</Cube>) {}\n')
    assert not needs_probe(text) and needs_probe(referencing)
    assert needs_probe(USD / "tinyusdz/models/translated-cube.usdc")   # by its magic
    assert needs_probe(USD / "tinyusdz/models/cube.usdz")


def _count_children(monkeypatch):
    from hwtool.importers import usd_stage

    started = []
    real = usd_stage.subprocess.Popen

    def popen(*args, **kwargs):
        started.append(real(*args, **kwargs))
        return started[-1]

    monkeypatch.setattr(usd_stage.subprocess, "Popen", popen)
    monkeypatch.setattr(usd_stage, "_safe_digests", {})
    return started


def test_a_crate_file_read_twice_is_probed_once_and_changed_bytes_again(tmp_path, monkeypatch):
    from hwtool.diagnostics import Diagnostics
    from hwtool.importers import usd_stage
    from hwtool.options import ConvertOptions

    started = _count_children(monkeypatch)
    crate = tmp_path / "cube.usdc"
    crate.write_bytes((USD / "tinyusdz/models/translated-cube.usdc").read_bytes())
    for _ in range(2):
        usd_stage.read(crate, ConvertOptions(), Diagnostics(echo=False))
    assert len(started) == 1 and started[0].returncode == 0
    data = bytearray(crate.read_bytes())
    data[-1] ^= 1                          # other bytes at the same path: probed again
    crate.write_bytes(bytes(data))
    try:
        usd_stage.read(crate, ConvertOptions(), Diagnostics(echo=False))
    except Exception:  # noqa: BLE001 - only whether a child ran matters here
        pass
    assert len(started) == 2


def test_a_layer_referencing_other_files_is_probed_every_time(tmp_path, monkeypatch):
    from hwtool.diagnostics import Diagnostics
    from hwtool.importers import usd_stage
    from hwtool.options import ConvertOptions

    started = _count_children(monkeypatch)
    (tmp_path / "cube.usdc").write_bytes((USD / "tinyusdz/models/translated-cube.usdc").read_bytes())
    top = tmp_path / "set.usda"
    top.write_text('#usda 1.0\ndef Xform "a" (references = @./cube.usdc@) {}\n')
    for _ in range(2):
        usd_stage.read(top, ConvertOptions(), Diagnostics(echo=False))
    assert len(started) == 2   # cube.usdc may change without set.usda changing


def test_crashing_bytes_after_clean_ones_at_the_same_path_are_still_caught(tmp_path):
    """The memo is by content: a clean read must not let a crashing file through (in a child
    Python, so a wrong skip kills that process, not pytest)."""
    crate = tmp_path / "x.usdc"
    script = (
        "import shutil, sys\n"
        "from hwtool.diagnostics import Diagnostics\n"
        "from hwtool.errors import HwError\n"
        "from hwtool.importers import usd_stage\n"
        "from hwtool.options import ConvertOptions\n"
        "for source in sys.argv[2:]:\n"
        "    shutil.copyfile(source, sys.argv[1])\n"
        "    try:\n"
        "        usd_stage.read(sys.argv[1], ConvertOptions(), Diagnostics(echo=False))\n"
        "        print('read')\n"
        "    except HwError as exc:\n"
        "        print(exc.code)\n")
    clean = USD / "tinyusdz/models/translated-cube.usdc"
    crash = FUZZ_USD / "crate_word_0x80000000_segfault.usdc"
    run = subprocess.run([sys.executable, "-c", script, str(crate), str(clean), str(clean), str(crash)],
                         capture_output=True, text=True, timeout=300, cwd=Path(__file__).parents[2])
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["read", "read", "HW-E-USD-CRASH"]


def test_a_child_past_the_time_bound_is_a_hang_error_and_is_reaped(tmp_path, monkeypatch):
    from hwtool.errors import FormatError
    from hwtool.importers import usd_stage

    started = _count_children(monkeypatch)
    monkeypatch.setattr(usd_stage, "_PROBE", "import time; time.sleep(60)")
    monkeypatch.setattr(usd_stage, "PROBE_TIMEOUT", 0.5)
    with pytest.raises(FormatError) as err:
        usd_stage.read(USD / "tinyusdz/models/translated-cube.usdc", None, None)
    assert err.value.code == "HW-E-USD-HANG"
    assert started[0].returncode is not None           # killed and waited for: no zombie


def test_a_guard_left_before_its_verdict_kills_and_reaps_the_child(monkeypatch):
    from hwtool.importers import usd_stage

    started = _count_children(monkeypatch)
    monkeypatch.setattr(usd_stage, "_PROBE", "import time; time.sleep(60)")
    with pytest.raises(KeyError):
        with usd_stage.CrateGuard(USD / "tinyusdz/models/cube.usdz"):
            raise KeyError("the parent failed before its own open")
    assert started[0].returncode is not None


def test_a_child_that_cannot_import_pxr_without_site_is_restarted_with_it(monkeypatch):
    from hwtool.errors import FormatError
    from hwtool.importers import usd_stage

    started = _count_children(monkeypatch)
    monkeypatch.setattr(usd_stage, "_pxr_home", lambda: "")   # -S alone does not find pxr here
    monkeypatch.delenv("PYTHONPATH", raising=False)
    with pytest.raises(FormatError) as err:
        usd_stage.read(FUZZ_USD / "crate_word_0x80000000_segfault.usdc", None, None)
    assert err.value.code == "HW-E-USD-CRASH"
    assert [c.returncode for c in started] == [usd_stage._NO_PXR_WITHOUT_SITE, -11]


def test_crate_files_left_unprobed_are_refused_by_the_bootstrap_check(tmp_path):
    """Every truncation of a crate file that skips the child must be one usd-core refuses in its
    bootstrap check (too small, table of contents past the end) -- opened in one child Python,
    so a wrong skip crashes that process, not pytest."""
    from hwtool.importers.usd_stage import CRATE_MAGIC, needs_probe

    data = (USD / "tinyusdz/models/translated-cube.usdc").read_bytes()
    unprobed = []
    for size in range(len(CRATE_MAGIC), len(data) + 1):
        path = tmp_path / f"t{size}.usdc"
        path.write_bytes(data[:size])
        if needs_probe(path):
            path.unlink()
        else:
            unprobed.append(path)
    assert needs_probe(USD / "tinyusdz/models/translated-cube.usdc")
    assert len(unprobed) > len(data) // 2
    script = (
        "import sys\n"
        "from pxr import Tf, Usd\n"
        "for path in sys.argv[1:]:\n"
        "    try:\n"
        "        stage = Usd.Stage.Open(path, Usd.Stage.LoadAll)\n"
        "    except Tf.ErrorException as exc:\n"
        "        text = str(exc)\n"
        "        print('refused' if 'too small' in text or 'table of contents' in text else text)\n"
        "    else:\n"
        "        print('opened', path)\n")
    run = subprocess.run([sys.executable, "-c", script, *map(str, unprobed)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-500:]
    assert set(run.stdout.split("\n")[:-1]) == {"refused"}, run.stdout[:500]


def test_a_crate_is_read_on_one_pxr_thread_as_the_child_read_it(monkeypatch):
    """On some corrupt crates the reader's course depends on how its threads interleave
    (fixtures/fuzz/usd/crate_flip_bit_17205_unbounded_allocation.usdc): the parent reads a file
    the child probed on one thread, as the child did, and restores the limit after; a plain text
    layer keeps pxr's threads."""
    from pxr import Work

    from hwtool.diagnostics import Diagnostics
    from hwtool.importers import usd, usd_stage
    from hwtool.options import ConvertOptions

    seen = []
    real_open = usd_stage.open_stage
    monkeypatch.setattr(usd, "open_stage", lambda *a: seen.append(Work.GetConcurrencyLimit()) or real_open(*a))
    before = Work.GetConcurrencyLimit()
    Work.SetConcurrencyLimit(2)        # as on a 2-core machine, whatever this one has
    try:
        for name in ("translated-cube.usdc", "translated-cube.usda"):
            usd.read(USD / "tinyusdz/models" / name, ConvertOptions(), Diagnostics(echo=False))
        assert seen == [1, 2] and Work.GetConcurrencyLimit() == 2
    finally:
        Work.SetConcurrencyLimit(before)
    assert "Work.SetConcurrencyLimit(1)" in usd_stage._PROBE


def test_the_crate_pxr_reads_unpredictably_on_threads_is_refused_every_time(tmp_path):
    """crate_flip_bit_17205: on pxr's threads the capped child usually aborted but sometimes
    passed, and the parent's uncapped open then allocated 17 GB; on one thread the child's
    allocation reaches its cap every time."""
    from hwtool.errors import FormatError
    from hwtool.importers import usd_stage

    path = FUZZ_USD / "crate_flip_bit_17205_unbounded_allocation.usdc"
    for _ in range(2):
        with pytest.raises(FormatError) as err:
            usd_stage.read(path, None, None)
        assert err.value.code in ("HW-E-USD-CRASH", "HW-E-USD")


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="Linux only (PR_SET_PDEATHSIG)")
def test_a_probe_child_dies_with_its_killed_parent(tmp_path):
    """A parent killed while its child probes (SIGKILL, a CI timeout) must not leave the child
    reading on: crate_flip_bit_17205 keeps it allocating for about 6 s."""
    import os
    import signal
    import time

    parent = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\n"
        "from hwtool.importers import usd_stage\n"
        "guard = usd_stage.CrateGuard(sys.argv[1])\n"
        "print(guard.child.pid, flush=True)\n"
        "time.sleep(60)\n"), str(FUZZ_USD / "crate_flip_bit_17205_unbounded_allocation.usdc")],
        stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    time.sleep(0.5)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 5
    state = "?"
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{child}/status") as status:
                state = next(line for line in status if line.startswith("State:")).split()[1]
        except FileNotFoundError:
            state = "gone"
        if state in ("gone", "Z", "X"):
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
    assert state in ("gone", "Z", "X"), state
