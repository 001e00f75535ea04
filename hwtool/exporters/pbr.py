"""The spec-13 Material back to glTF/USD metallic-roughness: the inverse of the importers' mapping.

`hwtool.importers.scenebuild_nodes.material` maps metallic-roughness to an
OpenGL-style Material (spec 9.1, 13): ambient = diffuse = the grey
1 - 0.4 metallic, shininess = 2 / roughness^4 - 2.  Inverting those two gives
metallic and roughness back (tests/exporters/test_pbr.py checks the pair
round-trips); any other Material (hand-written, from OBJ) maps to the
nearest values in range.
"""

from __future__ import annotations

import math

import numpy as np

METAL_DIFFUSE_LOSS = 0.4   # 1 - the fraction of the base color metals keep as diffuse


def metallic_roughness(material) -> tuple[float, float]:
    """(metallic, roughness) in [0, 1] of a Material."""
    d = float(np.mean(material.diffuse))
    metallic = float(np.clip((1.0 - d) / METAL_DIFFUSE_LOSS, 0.0, 1.0))
    alpha = math.sqrt(2.0 / (max(float(material.shininess), 0.0) + 2.0))
    return metallic, float(np.clip(math.sqrt(alpha), 0.0, 1.0))
