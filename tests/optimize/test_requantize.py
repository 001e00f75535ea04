"""Compressed inputs quantized again when the user states coarser bits (CONTRACT.md: never
silently lossy; re-quantizing already-quantized data warns)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from hwtool.binary.writer import to_bytes
from hwtool.compress.decoder import decode
from hwtool.compress.geom import decode_geom, make_geom
from hwtool.diagnostics import Diagnostics
from hwtool.model import GenOri, Group, HRoot, Scene
from hwtool.model.walk import iter_nodes
from hwtool.optimize.requantize import requantize
from hwtool.optimize.streambits import stream_bits
from hwtool.options import ConvertOptions

from exporters.scenes import sphere


def _scene(transform=GenOri(), **bits):
    positions, triangles, normals = sphere()
    colors = np.clip(0.5 + 0.5 * normals, 0, 1)
    geom = make_geom(positions, triangles, normals=normals, colors=colors, name="ball", **bits)
    geom.transform = transform.compose(geom.transform)
    return Scene([HRoot(name="r", children=[Group(name="g", children=[geom])])])


def _geom(scene):
    return next(n for n in iter_nodes(scene.roots) if n.KIND == "Geom")


def _requantize(scene, **asked):
    diag = Diagnostics(echo=False)
    stats = requantize(scene, ConvertOptions(**asked, given_bits=frozenset(asked)), diag)
    return stats, diag


def _matched(a, b):
    """Per vertex of decoded b, the index of the nearest vertex of decoded a."""
    d = ((b.positions[:, None, :] - a.positions[None, :, :]) ** 2).sum(axis=2)
    return d.argmin(axis=1), np.sqrt(d.min(axis=1))


def test_stream_bits_reads_the_quantization_back():
    geom = _geom(_scene(position_bits=11, normal_bits=4, color_bits=5))
    assert stream_bits(decode(geom.geometry)) == {"position_bits": 11, "normal_bits": 4, "color_bits": 5}


def test_coarser_positions_re_encode_and_warn_keeping_normals_and_colors():
    scene = _scene()
    before = decode_geom(_geom(scene))
    size = len(_geom(scene).geometry.data)
    transform = _geom(scene).transform
    stats, diag = _requantize(scene, position_bits=10)
    geom = _geom(scene)
    assert geom.transform == transform                  # re-quantized in the stream's own coordinates
    after = decode_geom(geom)
    assert stream_bits(decode(geom.geometry)) == {"position_bits": 10, "normal_bits": 6, "color_bits": 8}
    assert stats["geoms_reencoded"] == 1 and len(geom.geometry.data) < size
    (issue,) = diag.warnings
    assert issue.code == "HW-W-REQUANTIZE" and "position bits 10" in issue.message
    nearest, moved = _matched(before, after)
    quantum = geom.transform.scale * 2.0 ** -9          # one 10-bit step of the normalized cube
    assert moved.max() <= quantum
    unit = lambda n: n / np.linalg.norm(n, axis=1, keepdims=True)
    cos = (unit(before.normals[nearest]) * unit(after.normals)).sum(axis=1)
    assert cos.min() > 1 - 1e-12                        # the same table normals
    np.testing.assert_array_equal(before.colors[nearest], after.colors)


def test_finer_or_equal_bits_leave_the_stream_as_it_is():
    scene = _scene(position_bits=12)
    data = to_bytes(scene)
    stats, diag = _requantize(scene, position_bits=16, normal_bits=6)
    assert stats["geoms_reencoded"] == 0 and stats["geoms_kept"] == 1
    assert not diag.warnings and to_bytes(scene) == data


def test_a_rotated_geom_keeps_its_rotation_and_places_its_vertices_alike():
    turn = GenOri(translation=(5.0, 0.0, -2.0), rotation=(0.0, np.sin(0.4), 0.0, np.cos(0.4)), scale=3.0)
    scene = _scene(turn)
    before = decode_geom(_geom(scene))
    _requantize(scene, normal_bits=3)
    geom = _geom(scene)
    after = decode_geom(geom)
    assert np.allclose(geom.transform.rotation, _scene(turn).roots[0].children[0].children[0].transform.rotation)
    assert stream_bits(decode(geom.geometry))["normal_bits"] == 3
    nearest, moved = _matched(before, after)
    assert moved.max() <= geom.transform.scale * 2.0 ** -15    # positions stay on a 16-bit grid
    spacing = np.radians(90.0 / 8)                  # 3 bits: 8 steps over a sextant's angles
    cos = (before.normals[nearest] * after.normals).sum(axis=1) / (
        np.linalg.norm(before.normals[nearest], axis=1) * np.linalg.norm(after.normals, axis=1))
    assert np.arccos(np.clip(cos, -1, 1)).max() < spacing


@pytest.mark.parametrize("args, warned", [([], False), (["-p", "16"], False), (["-p", "11"], True),
                                          (["--color-bits", "4"], True)])
def test_convert_re_encodes_a_compressed_input_only_for_stated_coarser_bits(tmp_path, args, warned):
    from hwtool.cli import main as cli_main
    src = tmp_path / "in.hwb"
    src.write_bytes(to_bytes(_scene()))
    out = tmp_path / "out.hwb"
    result = CliRunner().invoke(cli_main, ["convert", str(src), "-o", str(out), "--json", *args])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    codes = [m["code"] for m in report["issues"]["messages"]]
    assert ("HW-W-REQUANTIZE" in codes) == warned
    assert (out.read_bytes() == src.read_bytes()) == (not warned)
    if args:
        assert report["stats"]["requantized"]["geoms_reencoded"] == int(warned)


@pytest.mark.parametrize("kind", ["lines", "points"])
def test_line_and_point_streams_re_encode_too(kind):
    positions, triangles, _ = sphere()
    prims = {"lines": triangles[:, :2], "points": np.arange(len(positions))}[kind]
    geom = make_geom(positions, **{kind: prims}, colors=np.full((len(positions), 3), 0.25), name="wire")
    scene = Scene([HRoot(name="r", children=[geom])])
    before = decode_geom(geom)
    stats, _ = _requantize(scene, position_bits=8)
    after = decode_geom(_geom(scene))
    assert stats["geoms_reencoded"] == 1 and stream_bits(decode(_geom(scene).geometry))["position_bits"] == 8
    assert len(getattr(after, kind)) == len(getattr(before, kind))
    assert _matched(before, after)[1].max() <= geom.transform.scale * 2.0 ** -7
    np.testing.assert_array_equal(np.unique(after.colors, axis=0), np.unique(before.colors, axis=0))
