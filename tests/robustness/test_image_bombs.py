"""Texture images past Pillow's decompression-bomb size (89M pixels) are not decoded.

Pillow only warns between 89M and 179M pixels (and then decodes them): the
warning was printed on stderr by `hwtool preview` and by the glTF exporter
re-encoding a GIF as PNG.  Both now treat such an image as unreadable, with
hwtool's own warning.  The corpus file holds the first 800 bytes of a
12000 x 12000 GIF: Pillow reads the size from its header.
"""

from __future__ import annotations

import re
import warnings

from hwtool.api import convert, read_scene
from hwtool.diagnostics import Diagnostics
from hwtool.model.walk import iter_nodes

from .harness import FIXTURES
from .test_cli_broken_input import _hwtool

BOMB = FIXTURES / "fuzz" / "hwt" / "texture_gif_144M_pixels_bomb_warning.hwt"


def _gif() -> bytes:
    return next(n.image for n in iter_nodes(read_scene(BOMB).roots) if n.KIND == "Texture")


def test_preview_does_not_decode_a_bomb():
    from hwtool.preview.resources import decode_image
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert decode_image(_gif()) is None


def test_gltf_export_drops_a_bomb_with_a_warning(tmp_path):
    diag = Diagnostics(echo=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        convert(BOMB, tmp_path / "out.glb", diag=diag)
    assert any(i.code == "HW-W-EXPORT-DROPPED" and "bomb" in i.message for i in diag.issues)


def test_preview_cli_prints_only_its_own_warning(tmp_path):
    proc = _hwtool("preview", str(BOMB), "-o", str(tmp_path / "p.png"), "--size", "32x24", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and all(re.match(r"warning: .*\[HW-W-[A-Z0-9-]+\]", ln) for ln in lines), proc.stderr
    assert any("HW-W-TEXTURE-DECODE" in ln for ln in lines)
