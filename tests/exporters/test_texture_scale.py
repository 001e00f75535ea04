"""Exporters write the texture coordinates that are sampled: the stream's times the
Texture's scale_s/scale_t (spec 9.1, hwtool's texture matrix), not the stream's own."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.options import ConvertOptions

from . import scenes

SCALE = (4.0, 2.0)
QUAD_UV = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)  # scenes.showcase's "quad"


def _scaled_showcase():
    scene = scenes.showcase()
    texture = next(n for n in scene.roots[0].children if n.KIND == "Texture")
    texture.scale_s, texture.scale_t = SCALE
    return scene


def _obj_texcoords(tmp_path) -> np.ndarray:
    from hwtool.exporters import obj
    path = tmp_path / "s.obj"
    obj.write(_scaled_showcase(), path, ConvertOptions(), Diagnostics(echo=False))
    return np.array([[float(v) for v in line.split()[1:3]] for line in path.read_text().splitlines()
                     if line.startswith("vt ")])


def _usd_texcoords(tmp_path) -> np.ndarray:
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    from hwtool.exporters import usd
    path = tmp_path / "s.usda"
    usd.write(_scaled_showcase(), path, ConvertOptions(), Diagnostics(echo=False))
    rows, stage = [], Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
        if primvar and primvar.HasValue():
            rows += [tuple(v) for v in primvar.Get()]
    return np.array(rows)


def _gltf_texcoords(tmp_path) -> np.ndarray:
    from hwtool.exporters import gltf

    from .hw_gltf_eval import Gltf
    path = tmp_path / "s.glb"
    gltf.write(_scaled_showcase(), path, ConvertOptions(), Diagnostics(echo=False))
    g = Gltf(path)
    uv = np.concatenate([g.accessor(p["attributes"]["TEXCOORD_0"]) for m in g.json["meshes"]
                         for p in m["primitives"] if "TEXCOORD_0" in p["attributes"]])
    uv[:, 1] = 1.0 - uv[:, 1]  # glTF's v runs down the image
    return uv


@pytest.mark.parametrize("read", [_obj_texcoords, _usd_texcoords, _gltf_texcoords],
                         ids=["obj", "usd", "gltf"])
def test_exported_texcoords_carry_the_texture_scale(read, tmp_path):
    got = read(tmp_path)
    assert len(got) == len(QUAD_UV)
    want = QUAD_UV * SCALE
    for row in want:  # each corner is exported, scaled, within one 12-bit stream quantum
        assert np.abs(got - row).max(axis=1).min() <= max(SCALE) * 2.0 ** -12 + 1e-6
