"""Metallic-roughness <-> the spec-13 Material: metals keep their base color visible; the exporters invert it."""

from __future__ import annotations

import numpy as np
import pytest

from hwtool.exporters.pbr import metallic_roughness
from hwtool.importers.scenebuild_nodes import material
from hwtool.importers.scenebuild_source import SourceMaterial
from hwtool.model import HRoot, Scene

from . import scenes

GOLD = (1.0, 0.77, 0.34)


@pytest.mark.parametrize("metallic", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("roughness", [0.4, 0.6, 0.9])
def test_exporters_invert_the_import_mapping(metallic, roughness):
    m = material(SourceMaterial(name="m", base_color=(0.5, 0.5, 0.5, 1.0), metallic=metallic,
                                roughness=roughness), 1)
    assert metallic_roughness(m) == pytest.approx((metallic, roughness), abs=1e-6)


def test_shininess_clamp_bounds_the_smoothest_roughness():
    """Shininess stops at 128 (spec 13), i.e. roughness (2 / 130)^(1/4) = 0.352; smoother comes back as that."""
    m = material(SourceMaterial(name="m", metallic=0.0, roughness=0.1), 1)
    assert m.shininess == 128.0 and metallic_roughness(m)[1] == pytest.approx((2 / 130) ** 0.25)


def test_metal_keeps_its_base_color_as_diffuse():
    metal = material(SourceMaterial(name="gold", base_color=(*GOLD, 1.0), metallic=1.0, roughness=0.4), 1)
    assert np.allclose(metal.diffuse, 0.6) and metal.ambient == metal.diffuse   # x the Geom's base color
    assert np.allclose(np.asarray(metal.specular) / GOLD, metal.specular[0] / GOLD[0])   # F0 = base color
    plastic = material(SourceMaterial(name="p", base_color=(*GOLD, 1.0), metallic=0.0, roughness=0.4), 1)
    assert np.allclose(plastic.diffuse, 1.0) and np.allclose(plastic.specular, plastic.specular[0])
    rough = material(SourceMaterial(name="r", base_color=(*GOLD, 1.0), metallic=1.0, roughness=1.0), 1)
    assert rough.shininess == 0.0 and max(rough.specular) < 0.35   # a faint broad highlight, not a glare


def test_a_gold_sphere_renders_gold_not_black():
    """Rendered by the previewer's OpenGL lighting (headlight, global ambient 0.2): the lit sphere's
    average color has gold's hue and at least a third of its brightness."""
    from hwtool.preview.session import Previewer

    sp, st, sn = scenes.sphere(20.0, 16, 24)
    gold = material(SourceMaterial(name="gold", base_color=(*GOLD, 1.0), metallic=1.0, roughness=0.4), 1)
    ball = scenes.geom(sp, st, normals=sn, name="ball", material_index=1, color=GOLD)
    scene = Scene([HRoot(name="s", children=[gold, ball])])
    image = Previewer(scene).shot(0.0, 96, 72).result.image.astype(np.float64) / 255
    covered = np.abs(image - image[0, 0]).sum(axis=2) > 0.05
    assert covered.mean() > 0.1
    mean = image[covered].mean(axis=0)
    assert mean[0] > mean[1] > mean[2]
    assert mean[0] > GOLD[0] / 3, mean


def test_glb_export_writes_the_inverted_values(tmp_path):
    from hwtool.diagnostics import Diagnostics
    from hwtool.exporters import gltf

    from .hw_gltf_eval import Gltf

    gold = material(SourceMaterial(name="gold", base_color=(*GOLD, 1.0), metallic=1.0, roughness=0.4), 1)
    bp, bt, bn = scenes.box()
    scene = Scene([HRoot(name="s", children=[gold, scenes.geom(bp, bt, normals=bn, name="b", material_index=1,
                                                               color=GOLD)])])
    path = tmp_path / "gold.glb"
    gltf.write(scene, path, None, Diagnostics(echo=False))
    pbr = Gltf(path).json["materials"][0]["pbrMetallicRoughness"]
    assert pbr["metallicFactor"] == pytest.approx(1.0) and pbr["roughnessFactor"] == pytest.approx(0.4, abs=1e-6)
    assert pbr["baseColorFactor"][:3] == pytest.approx(list(GOLD))
