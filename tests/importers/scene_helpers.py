"""Helpers the OBJ and USD end-to-end tests share: read a file through the API, find nodes."""

from __future__ import annotations

from pathlib import Path

from hwtool import api
from hwtool.diagnostics import Diagnostics
from hwtool.model.walk import iter_nodes
from hwtool.options import ConvertOptions


def read(path: Path, **options):
    diag = Diagnostics(echo=False)
    return api.read_scene(path, ConvertOptions(**options), diag), diag


def walk(scene):
    return iter_nodes(scene.roots)


def kinds(scene, kind):
    return [n for n in walk(scene) if type(n).__name__ == kind]
