"""The output side: scenes .hwb holds but interchange formats cannot (hwtool/exporters/placement.py).

Each `fixtures/fuzz/hwt/*_export_*.hwt` once made a glTF, USD or OBJ exporter
fail with an internal error or print numpy warnings; now every interchange
output is either written or refused with one clean error, nothing printed, no
file left.  Scenes near the limits still export.
"""

from __future__ import annotations

import warnings

import pytest

from hwtool.api import convert, read_scene, write_scene
from hwtool.errors import ExitCode, HwError

from .harness import FIXTURES

EXPORT_CASES = sorted((FIXTURES / "fuzz" / "hwt").glob("*_export_*.hwt"))
OUTPUTS = ("glb", "gltf", "usda", "obj")
TETRA = """geometry { type triangle present normals version 1 0 2 data hex {
  19008010 14802019 84504082 38270fdf ffc000c0 00b481ff b301ffac 01cb9a00
  e7d8c0e7 d680d58d 406bcf00 6bea4066 e62033f6 e033e010 00660000 00620000 } }"""


@pytest.mark.parametrize("output", OUTPUTS)
@pytest.mark.parametrize("source", EXPORT_CASES, ids=lambda p: p.stem)
def test_out_of_range_scene_is_refused_cleanly_or_written(tmp_path, source, output):
    target = tmp_path / f"out.{output}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # a numpy warning would be printed on stderr
        try:
            convert(source, target)
        except HwError as exc:
            assert exc.code in ("HW-E-EXPORT-RANGE", "HW-E-LIMIT-KEYS"), exc.one_line()
            assert exc.exit_code == ExitCode.INPUT_REJECTED
            assert exc.where and exc.where.startswith("node world/"), exc.one_line()
            assert not any(tmp_path.iterdir()), list(tmp_path.iterdir())
            return
    assert output == "obj", f"{source.name} -> {output} was written"   # OBJ shows time 0 only


def test_the_corpus_has_export_cases():
    assert len(EXPORT_CASES) >= 5


def _scene(tmp_path, body: str):
    path = tmp_path / "scene.hwt"
    path.write_text(f'hwt 1.0\nHRoot "world" {{\n{body}\n}}\n')
    return read_scene(path)


@pytest.mark.parametrize("output", OUTPUTS)
def test_large_but_representable_placement_exports(tmp_path, output):
    # 1e30 cm away and eight nested PPath groups moving 1e4 cm each: far inside float32
    nested = "".join(f'Group "g{k}" {{ PPath {{ points [ (0.0 0.0 0.0 0.0) (1.0 1e4 0.0 0.0) ] }}\n'
                     for k in range(8)) + f'Geom "tetra" {{ {TETRA} }}' + "}" * 8
    scene = _scene(tmp_path, f'Group "far" {{ transform translation 1e30 0.0 0.0 scale 1e20\n'
                             f'Geom "tetra" {{ {TETRA} }} }}\n{nested}')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_scene(scene, tmp_path / f"out.{output}")
    assert (tmp_path / f"out.{output}").stat().st_size > 0


def test_geometry_scaled_past_float32_is_refused_at_its_node(tmp_path):
    scene = _scene(tmp_path, f'Group "big" {{ transform scale 1e20\n'
                             f'Geom "tetra" {{ transform scale 7e17 {TETRA} }} }}')
    with pytest.raises(HwError) as info:
        write_scene(scene, tmp_path / "out.glb")
    assert info.value.code == "HW-E-EXPORT-RANGE"
    assert "geometry 'tetra' reaches" in info.value.message and info.value.where == "node world/big"


def test_fast_loop_in_a_long_clip_is_a_limit_error(tmp_path):
    scene = _scene(tmp_path, 'Group "blink" { Scaler { forward_time 1e-6 points [ (0.0 1.0) (1.0 2.0) ] } }\n'
                             'Group "slow" { Scaler { forward_time 10.0 waveform one_shot_forward '
                             'points [ (0.0 1.0) (1.0 2.0) ] } }')
    with pytest.raises(HwError) as info:
        write_scene(scene, tmp_path / "out.glb")
    assert info.value.code == "HW-E-LIMIT-KEYS" and info.value.where == "node world/blink"
    write_scene(scene, tmp_path / "out.obj")    # time 0 only: no keys


@pytest.mark.parametrize("source", EXPORT_CASES, ids=lambda p: p.stem)
def test_preview_skips_what_it_cannot_place_without_numpy_warnings(source):
    from hwtool.diagnostics import Diagnostics
    from hwtool.preview.session import Previewer
    diag = Diagnostics(echo=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Previewer(read_scene(source), diag=diag).shot(0.5, 32, 24)
    placed_badly = any(s in source.name for s in ("translation_1e308", "scale_inf"))
    assert placed_badly == any(i.code == "HW-W-PREVIEW-RANGE" for i in diag.issues), diag.issues


@pytest.mark.parametrize("output", ["glb", "gltf", "obj", "usda", "usdc"])
def test_a_scene_just_inside_the_export_depth_cap_is_written(tmp_path, output):
    """The writers' node walks recurse as the tree builder does: a 500-deep USD hierarchy (the
    sweep's 'usda append 500-deep prims' with HWTOOL_FUZZ_EXPORT) was a RecursionError in glTF and USD."""
    from hwtool.exporters.scenetree import MAX_EXPORT_DEPTH
    from hwtool.model import Group, HRoot, Scene

    top = Group(name="leaf")
    for k in range(MAX_EXPORT_DEPTH - 5):
        top = Group(name=f"g{k}", children=[top])
    write_scene(Scene([HRoot(name="world", children=[top])]), tmp_path / f"out.{output}")
    assert (tmp_path / f"out.{output}").stat().st_size > 0
