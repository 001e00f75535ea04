"""Baked animation frames encoded together (`encode_frames`, scenebuild `_frame_nodes`) give
the streams of encoding each frame alone, except for the tables of frames after the first
(their token searches start from the frame before's tables): the first frame's bytes are
encode_mesh's, every frame decodes to exactly what its own encode decodes to, and the
whole is deterministic (CONTRACT)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hwtool.binary.writer import to_bytes
from hwtool.compress.decoder import decode
from hwtool.compress.encoder import encode_frames, encode_mesh
from hwtool.compress.quantize import EncodeError
from hwtool.diagnostics import Diagnostics
from hwtool.importers import gltf, scenebuild
from hwtool.model import Geom
from hwtool.model.validate import validate
from hwtool.model.walk import iter_nodes
from hwtool.options import ConvertOptions

GLTF = Path(__file__).resolve().parents[2] / "fixtures" / "gltf"


def _animation(count=6, n=80):
    """A wavy closed-ish strip deforming over `count` frames, with normals."""
    rng = np.random.default_rng(7)
    base = rng.random((n, 3))
    tris = np.array([[i, (i + 1) % n, (i + 9) % n] for i in range(n)])
    frames = [base + 0.3 * np.sin(base[:, [1, 2, 0]] * 5 + k) for k in range(count)]
    normals = [np.cos(p * 3 + k) + 0.01 for k, p in enumerate(frames)]
    return frames, tris, normals, rng


def _alone(frames, normals=None, **kw):
    return [encode_mesh(p, normals=None if normals is None else normals[k], **kw)
            for k, p in enumerate(frames)]


def _same_geometry(a, b) -> None:
    """Two Geoms' or EncodedMeshes' streams decode to the same primitives and attributes."""
    assert a.geometry.data_present == b.geometry.data_present
    assert a.geometry.buffer_type == b.geometry.buffer_type
    da, db = decode(a.geometry), decode(b.geometry)
    for name in ("positions", "normals", "colors", "texcoords", "triangles", "lines", "points"):
        x, y = getattr(da, name), getattr(db, name)
        assert (x is None) == (y is None), name
        assert x is None or np.array_equal(x, y), name


def _same(together, alone):
    """`encode_frames` against one `encode_mesh` per frame: the first frame byte for byte,
    every frame the same decoded geometry and transform."""
    assert len(together) == len(alone)
    if together:
        assert together[0].geometry.data == alone[0].geometry.data
    for x, y in zip(together, alone):
        _same_geometry(x, y)
        assert np.array_equal(x.center, y.center) and x.scale == y.scale


@pytest.mark.parametrize("walk", [False, True])
@pytest.mark.parametrize("attribute", [None, "rgb", "rgba", "uv"])
def test_frames_encode_to_the_bytes_of_single_encodes(walk, attribute):
    frames, tris, normals, rng = _animation()
    kw = {"triangles": tris}
    if attribute == "uv":
        kw["texcoords"] = rng.random((len(frames[0]), 2)) * 2 - 1
    elif attribute is not None:
        kw["colors"] = rng.random((len(frames[0]), 3 if attribute == "rgb" else 4))
    if walk:
        kw["walk_positions"] = frames[0]
    _same(encode_frames(frames, normals=normals, **kw), _alone(frames, normals, **kw))
    _same(encode_frames(frames, **kw), _alone(frames, **kw))


@pytest.mark.parametrize("kind", ["lines", "points"])
def test_line_and_point_frames(kind):
    frames, tris, normals, rng = _animation()
    kw = {"lines": tris[:, :2]} if kind == "lines" else {"points": np.arange(len(frames[0]))}
    kw["colors"] = rng.random((len(frames[0]), 3))
    _same(encode_frames(frames, normals=normals, **kw), _alone(frames, normals, **kw))


def test_held_frames_are_not_re_encoded(monkeypatch):
    """A frame equal bit for bit to the one before (weights constant for a while) reuses
    its stream; one that differs only in a zero's sign is encoded again."""
    from hwtool.compress import encoder
    frames, tris, normals, _ = _animation(count=4)
    frames = [frames[0], frames[1], frames[1].copy(), frames[2], frames[3]]
    normals = [normals[0], normals[1], normals[1].copy(), normals[2], normals[3]]
    signed = frames[3].copy()
    signed[0, 0] = 0.0
    frames[3][0, 0] = -0.0
    frames.append(signed)
    normals.append(normals[3])
    calls = []
    real = encoder._frame_result
    monkeypatch.setattr(encoder, "_frame_result", lambda *a: calls.append(1) or real(*a))
    together = encode_frames(frames, tris, normals=normals, walk_positions=frames[0])
    assert len(calls) == 5
    _same(together, _alone(frames, normals, triangles=tris, walk_positions=frames[0]))
    assert together[2].geometry is not together[1].geometry


def test_bad_frames_are_encode_errors():
    frames, tris, normals, _ = _animation()
    with pytest.raises(EncodeError) as err:
        encode_frames(frames, tris, normals=normals[:-1])
    assert err.value.code == "HW-E-ENCODE-SHAPE"
    broken = [*frames[:3], np.full_like(frames[3], np.nan), *frames[4:]]
    with pytest.raises(EncodeError) as err:
        encode_frames(broken, tris, walk_positions=frames[0])
    assert err.value.code == "HW-E-ENCODE-VALUE"
    with pytest.raises(EncodeError) as err:     # a frame with another vertex count than the walk
        encode_frames([frames[0], np.vstack([frames[1], frames[1][:1]])], tris, walk_positions=frames[0])
    assert err.value.code == "HW-E-ENCODE-SHAPE"
    assert encode_frames([], tris) == []


def _scene(path: Path, **options):
    return gltf.read(path, ConvertOptions(**options), Diagnostics(echo=False))


@pytest.mark.parametrize("fixture", ["khronos/RiggedSimple/glTF-Binary/RiggedSimple.glb",
                                     "khronos/AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
                                     "khronos/Fox/glTF-Binary/Fox.glb"])
def test_baked_scene_is_the_frame_by_frame_scene(monkeypatch, fixture):
    """The batched path (`_frame_nodes`) against the frame-by-frame one (`_mesh_nodes`
    per frame, what it falls back to when frames are not alike)."""
    batches = []
    real = scenebuild.hw.geoms
    monkeypatch.setattr(scenebuild.hw, "geoms", lambda frames, *a, **k: batches.append(len(frames))
                        or real(frames, *a, **k))
    batched = _scene(GLTF / fixture, bake_fps=8)
    assert max(batches) > 5                       # the frames were encoded together
    monkeypatch.setattr(scenebuild, "_posed_alike", lambda first, mesh: False)
    alone = _scene(GLTF / fixture, bake_fps=8)
    geoms = [(a, b) for a, b in zip(iter_nodes(alone.roots), iter_nodes(batched.roots)) if isinstance(a, Geom)]
    assert len(geoms) == len([n for n in iter_nodes(batched.roots) if isinstance(n, Geom)]) > 5
    for a, b in geoms:
        _same_geometry(a, b)
        a.geometry = b.geometry        # the tables aside, the scenes are the same, byte for byte
    assert to_bytes(alone) == to_bytes(batched)


def test_frames_that_are_not_posed_alike_are_encoded_one_by_one():
    base = scenebuild.SourcePrimitive(positions=np.eye(3), triangles=np.array([[0, 1, 2]]))
    first = scenebuild.SourceMesh(name="m", primitives=[base])
    moved = scenebuild.SourceMesh(name="m", primitives=[scenebuild.SourcePrimitive(
        positions=2 * np.eye(3), triangles=np.array([[0, 1, 2]]))])
    rewired = scenebuild.SourceMesh(name="m", primitives=[scenebuild.SourcePrimitive(
        positions=np.eye(3), triangles=np.array([[0, 2, 1]]))])
    recolored = scenebuild.SourceMesh(name="m", primitives=[scenebuild.SourcePrimitive(
        positions=np.eye(3), triangles=np.array([[0, 1, 2]]), colors=np.ones((3, 3)))])
    assert scenebuild._posed_alike(first, moved)
    assert not scenebuild._posed_alike(first, rewired)
    assert not scenebuild._posed_alike(first, recolored)
    node = scenebuild.SourceNode(name="n", baked=scenebuild.BakedFrames(np.array([0.0, 0.5, 1.0]),
                                                                        [first, rewired, moved]))
    scene = scenebuild.build_scene(scenebuild.SourceScene(name="s", roots=[node]), ConvertOptions(),
                                   Diagnostics(echo=False))
    geoms = [g for g in iter_nodes(scene.roots) if g.KIND == "Geom"]
    assert len(geoms) == 3 and geoms[1].geometry.data != geoms[0].geometry.data


def test_a_held_pose_is_one_prototype_drawn_by_each_of_its_frames(monkeypatch):
    """Frames equal to the one before (a held pose) draw one Prototype through an Instance
    each (spec 9.1): the TLoop still has a frame per time step (spec 7.10), each drawing
    what the unshared build draws there."""
    tri = np.array([[0, 1, 2]])
    meshes = [scenebuild.SourceMesh(name="m", primitives=[scenebuild.SourcePrimitive(
        positions=k * np.eye(3), triangles=tri)]) for k in (1.0, 2.0, 2.0, 2.0, 3.0)]

    def build():
        node = scenebuild.SourceNode(name="n", baked=scenebuild.BakedFrames(np.linspace(0, 1, 5), meshes))
        return scenebuild.build_scene(scenebuild.SourceScene(name="s", roots=[node]), ConvertOptions(),
                                      Diagnostics(echo=False))

    def drawn(scene):
        holder = next(n for n in iter_nodes(scene.roots) if n.KIND == "Group" and n.name == "n#frames")
        frames = holder.children[1:]
        out = []
        for frame in frames:
            (child,) = frame.children
            geom = child.prototype.children[0] if child.KIND == "Instance" else child
            out.append((child.KIND, geom.geometry.data, geom.transform))
        return out

    shared = build()
    assert validate(shared) == []
    kinds = [k for k, *_ in drawn(shared)]
    assert kinds == ["Geom", "Instance", "Instance", "Instance", "Geom"]
    protos = [n for n in shared.roots[0].children if n.KIND == "Prototype"]
    assert len(protos) == 1 and len([n for n in iter_nodes(shared.roots) if n.KIND == "Geom"]) == 3
    monkeypatch.setattr(scenebuild, "_same_geoms", lambda a, b: False)
    unshared = build()
    assert [d[1:] for d in drawn(shared)] == [d[1:] for d in drawn(unshared)]


def _reference_pose(prim, deform, weights, matrices):
    """glTF 2.0 3.7.2.2 / 3.7.3.3 written out: morph, then the weighted sum of joint matrices."""
    p, n = prim.positions.copy(), prim.normals.copy()
    for w, dp, dn in zip(weights if weights is not None else [], deform.target_positions, deform.target_normals):
        p, n = p + w * dp, n + w * dn
    if matrices is not None:
        wts = deform.weights / deform.weights.sum(axis=1, keepdims=True)
        blend = np.einsum("nk,nkij->nij", wts, matrices[deform.joints])
        p = np.einsum("nij,nj->ni", blend[:, :3, :3], p) + blend[:, :3, 3]
        n = np.einsum("nij,nj->ni", blend[:, :3, :3], n)
    return p, n / np.linalg.norm(n, axis=1, keepdims=True)


def test_posed_frames_are_the_gltf_formula_and_check_their_arrays(monkeypatch):
    """Every frame of `pose_frames` (one kernel for all frames, its halves on two threads) is
    the glTF formula at that frame's weights and joint matrices."""
    from hwtool.compress import threads
    from hwtool.errors import FormatError
    from hwtool.importers.gltf_mesh import Deform, pose_frames
    from hwtool.importers.scenebuild_source import SourcePrimitive
    monkeypatch.setattr(threads, "core_free", lambda: True)      # the two halves on two threads
    rng = np.random.default_rng(3)
    n, count = 50, 21
    prim = SourcePrimitive(positions=rng.random((n, 3)), normals=rng.random((n, 3)) + 0.1)
    deform = Deform([rng.random((n, 3)), rng.random((n, 3))], [rng.random((n, 3)), rng.random((n, 3))],
                    joints=rng.integers(0, 5, (n, 4)), weights=rng.random((n, 4)) + 0.01)
    matrices = np.tile(np.eye(4), (count, 5, 1, 1))
    matrices[:, :, :3, :] += rng.random((count, 5, 3, 4))
    weights = rng.random((count, 2)) * 2 - 1
    for w, mats in ((weights, None), (None, matrices), (weights, matrices)):
        for _ in range(2):   # the second time from the frame-invariant arrays kept on the deform
            posed = pose_frames(prim, deform, w, mats, count)
            assert len(posed) == count
            for f, frame in enumerate(posed):
                p, nrm = _reference_pose(prim, deform, None if w is None else w[f], None if mats is None else mats[f])
                assert np.allclose(frame.positions, p, rtol=0, atol=1e-12)
                assert np.allclose(frame.normals, nrm, rtol=0, atol=1e-12)
    lone = pose_frames(prim, deform, weights[:1], matrices[:1], 1)[0]
    assert np.allclose(lone.positions, _reference_pose(prim, deform, weights[0], matrices[0])[0], rtol=0, atol=1e-12)
    with pytest.raises(FormatError, match="joint"):
        pose_frames(prim, deform, None, matrices[:, :3], count)
    bad = Deform([rng.random((n, 2))], [None])
    with pytest.raises(FormatError, match="VEC3"):
        pose_frames(prim, bad, np.ones((1, 1)), None, 1)
    bad = Deform(joints=deform.joints, weights=deform.weights[:, :2])
    with pytest.raises(FormatError, match="shape"):
        pose_frames(prim, bad, None, matrices, count)
