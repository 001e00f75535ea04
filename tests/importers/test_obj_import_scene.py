"""OBJ all the way to a HoloWeb Scene (scenebuild + codec) and through the CLI.

These check what a user gets: Geoms whose decoded triangles match the CATALOG
counts, group names, Material/Texture nodes the Geom indices resolve to,
centimetres, and one-line errors with exit code 1 for malformed files.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hwtool import api
from hwtool.errors import FormatError

from .scene_helpers import kinds, read
from .test_obj_import import CATALOG_TRIANGLES, OBJ

def decoded_triangles(scene) -> int:
    from hwtool.compress.geom import decode_geom
    return sum(len(decode_geom(g).triangles) for g in kinds(scene, "Geom"))


@pytest.mark.parametrize("name", sorted(CATALOG_TRIANGLES))
def test_every_obj_fixture_converts_with_catalog_triangles(name):
    scene, diag = read(OBJ / name)
    assert len(scene.roots) == 1 and type(scene.roots[0]).__name__ == "HRoot"
    assert decoded_triangles(scene) == CATALOG_TRIANGLES[name]
    assert not diag.errors


def test_group_names_and_materials_resolve():
    scene, _ = read(OBJ / "tinyobjloader/cornell_box/cornell_box.obj")
    names = {n.name for n in kinds(scene, "Group")}
    assert {"floor", "ceiling", "light"} <= names
    materials = {m.index: m for m in kinds(scene, "Material")}
    geoms = kinds(scene, "Geom")
    assert geoms and all(g.material_index in materials for g in geoms)
    assert {materials[g.material_index].name for g in geoms} >= {"white", "red", "green", "light"}
    red = next(g for g in geoms if materials[g.material_index].name == "red")
    assert tuple(round(c, 6) for c in red.color) == (1.0, 0.0, 0.0)


def test_textures_are_embedded_with_their_bytes():
    scene, _ = read(OBJ / "assimp/spider/spider.obj")
    textures = kinds(scene, "Texture")
    images = {t.image for t in textures}
    assert (OBJ / "assimp/spider/SpiderTex.jpg").read_bytes() in images
    by_index = {t.index for t in textures}
    assert any(g.texture_index in by_index for g in kinds(scene, "Geom"))


def test_metres_become_centimetres_and_the_option_changes_it():
    from hwtool.compress.geom import decode_geom

    def extent(scene):
        pts = np.concatenate([decode_geom(g).positions for g in kinds(scene, "Geom")])
        return np.ptp(pts, axis=0)

    scene, _ = read(OBJ / "tinyobjloader/cube/cube.obj")  # a cube of side 2 (OBJ units)
    assert np.allclose(extent(scene), 200.0, rtol=1e-3)
    scene, _ = read(OBJ / "tinyobjloader/cube/cube.obj", obj_meters_per_unit=0.01)
    assert np.allclose(extent(scene), 2.0, rtol=1e-3)


def test_lines_and_points_become_line_and_point_geoms():
    from hwtool.compress.geom import decode_geom

    scene, _ = read(OBJ / "assimp/testmixed/testmixed.obj")
    decoded = [decode_geom(g) for g in kinds(scene, "Geom")]
    assert sum(len(d.triangles) for d in decoded) == 12
    assert sum(len(d.lines) for d in decoded) == 18
    assert sum(len(d.points) for d in decoded) == 8


def test_malformed_obj_raises_formaterror_through_the_api(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    with pytest.raises(FormatError) as info:
        read(bad)
    assert info.value.file == str(bad) and info.value.where == "3:1"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "hwtool", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_cli_malformed_obj_is_one_line_and_exit_1(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 zz 0\n")
    out = tmp_path / "out.hwb"
    result = _cli("convert", bad, "-o", out)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "HW-E-OBJ-NUMBER" in lines[0]
    assert "Traceback" not in result.stderr and not out.exists()


def test_cli_converts_an_obj_to_hwb(tmp_path):
    out = tmp_path / "spider.hwb"
    result = _cli("convert", OBJ / "assimp/spider/spider.obj", "-o", out)
    assert result.returncode == 0, result.stderr
    scene = api.read_scene(out)
    assert decoded_triangles(scene) == 1368


SHARED_OBJ = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "obj"
SHARED_ONLY = {"common-3d-test-models/spot/spot_triangulated.obj": 5856}  # not copied (size)


@pytest.mark.skipif(not SHARED_OBJ.is_dir(), reason="shared fixtures not present")
@pytest.mark.parametrize("path", sorted(SHARED_OBJ.rglob("*.obj")) if SHARED_OBJ.is_dir() else [],
                         ids=lambda p: str(p.relative_to(SHARED_OBJ)))
def test_live_sweep_shared_obj_converts(path):
    scene, diag = read(path)
    assert not diag.errors
    name = str(path.relative_to(SHARED_OBJ))
    assert decoded_triangles(scene) == {**CATALOG_TRIANGLES, **SHARED_ONLY}[name]
