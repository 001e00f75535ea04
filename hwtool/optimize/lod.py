"""`hwtool convert --lod` / `--lod-error`: an LOD chain for every triangle mesh (spec 7.13).

Each eligible Geom is replaced, in place, by a Group of the same name whose
first child is an LOD operator and whose other children are the levels,
coarsest first (spec 7.13: the distances decrease, and the index of the first
distance below the viewer's distance picks the child, so the nearest viewers
see the last child).  The full mesh is the original Geom, kept bit for bit;
the simplified levels are re-encoded on the grids level 0 uses (`streambits`: its own
position, normal, color and texture coordinate bits, or coarser ones the user stated),
so a level is never finer than the mesh it simplifies.

Distances (`lodchain.switch_distances`) are derived from each level's
measured symmetric Hausdorff error at the reference view (60 degrees vertical
field of view, 1080 pixels, 1 pixel of error); they are in the group's units,
which are the Geom's model units, and the LOD operator sits at the centre of
the mesh's bounding box, as the model measures LOD distance from the
operator's location (`hwtool.model.operators.LOD`).

A Geom inside a Prototype is processed once however many Instances use it.
Not processed (with an info line saying why): Geoms that are Prototype
parameters or Instance arguments (their kind is part of the instancing
contract), Geoms that are already levels of an LOD, point/line geometry,
and meshes with lines or points mixed in.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Diagnostics
from ..model import LOD, BufferType, Flags, GenOri, Geom, Group, Instance, Prototype, Scene, children_of
from ..options import ConvertOptions
from .lodchain import REFERENCE, Level, chain_by_error, chain_by_fractions, drop_dominated, switch_distances
from .simplify import weld
from .streambits import reencode_bits, stream_bits, stream_texcoord_bits

MIN_TRIANGLES = 16  # smaller meshes gain nothing from an LOD chain


def build_lods(scene: Scene, options: ConvertOptions, diag: Diagnostics) -> dict:
    """Replace every eligible Geom by an LOD group (spec 7.13); returns the report's `lod` stats."""
    excluded = _instancing_nodes(scene)
    meshes = []
    seen: set[int] = set()
    stack = [(root, root.name or "/") for root in reversed(scene.roots)]
    while stack:
        group, path = stack.pop()
        if id(group) in seen:
            continue
        seen.add(id(group))
        kids = children_of(group)
        if kids and isinstance(kids[0], LOD):
            continue  # already a chain: its children are levels
        for i, child in enumerate(kids):
            child_path = f"{path}/{child.name or type(child).KIND}"
            if isinstance(child, Geom) and not isinstance(group, Instance):
                if id(child) in excluded:
                    diag.info("HW-I-LOD-SKIPPED", "not simplified: the Geom is a prototype parameter",
                              child_path)
                    continue
                replaced = _lod_group(child, child_path, options, diag, meshes)
                if replaced is not None:
                    kids[i] = replaced
            elif children_of(child) or isinstance(child, Prototype):
                stack.append((child, child_path))
    return {"reference": {**REFERENCE.to_json(),
                          "rule": "switch where the level's error projects to <= pixels at that view"},
            "criterion": ({"fractions": list(options.lod)} if options.lod
                          else {"max_error_fraction_of_diagonal": options.lod_error}),
            "units": "geom model units (the LOD group's units)",
            "meshes": meshes}


def _instancing_nodes(scene: Scene) -> set[int]:
    """ids of nodes that are Prototype parameters (kept as they are)."""
    out: set[int] = set()
    stack = list(scene.roots)
    seen: set[int] = set()
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, Prototype):
            out.update(id(p) for p in node.parameters)
        stack.extend(children_of(node))
    return out


def _lod_group(geom: Geom, path: str, options: ConvertOptions, diag: Diagnostics,
               meshes: list) -> Group | None:
    from ..compress.geom import decode_geom, make_geom

    if geom.geometry.buffer_type != BufferType.TRIANGLE:
        return None
    decoded = decode_geom(geom)
    if len(decoded.lines) or len(decoded.points):
        diag.info("HW-I-LOD-SKIPPED", "not simplified: the Geom mixes lines or points with triangles", path)
        return None
    triangles = np.asarray(decoded.triangles, dtype=np.int64)
    if len(triangles) < MIN_TRIANGLES:
        return None
    positions, triangles, normals, colors, texcoords = weld(
        decoded.positions, triangles, decoded.normals, decoded.colors, decoded.texcoords)
    lo, hi = positions[triangles.ravel()].min(axis=0), positions[triangles.ravel()].max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if options.lod:
        levels = chain_by_fractions(positions, triangles, options.lod)
    else:
        levels = chain_by_error(positions, triangles, options.lod_error * diagonal)
    levels, dropped = drop_dominated(levels)
    for level in dropped:
        diag.info("HW-I-LOD-LEVEL-DROPPED", f"LOD level keeping {level.fraction:g} of the triangles "
                  f"({level.triangles}) dropped: a coarser level is as accurate", path)
    if len(levels) < 2:
        diag.info("HW-I-LOD-SKIPPED", "not simplified: no coarser level is more than the full mesh", path)
        return None
    distances = switch_distances(levels, diagonal)
    texcoord_bits = stream_texcoord_bits(decoded.texcoords) if decoded.texcoords is not None else 12
    bits = reencode_bits(stream_bits(decoded), options)
    name = geom.name
    level_nodes = []
    for k, level in enumerate(levels):
        if level.fraction >= 1.0 and level.triangles == len(triangles):
            level_nodes.append(geom)
            continue
        mesh = level.mesh
        level_nodes.append(make_geom(
            mesh.positions, mesh.triangles, normals=mesh.take(normals),
            colors=mesh.take(colors), texcoords=mesh.take(texcoords),
            name=f"{name}.lod{k}" if name else f"lod{k}", color=geom.color, opacity=geom.opacity,
            material_index=geom.material_index, texture_index=geom.texture_index,
            position_bits=bits["position_bits"], normal_bits=bits.get("normal_bits", 6),
            color_bits=bits.get("color_bits", 8), texcoord_bits=texcoord_bits))
        level_nodes[-1].flags = geom.flags
    operator = LOD(name=f"{name}.lod" if name else "lod",
                   transform=GenOri(translation=tuple(float(v) for v in (lo + hi) / 2)),
                   distances=tuple(distances))
    meshes.append(_report(path, levels, distances, diagonal))
    return Group(name=name, flags=Flags.ELE_ANI_PRESENT, children=[operator] + level_nodes[::-1])


def _report(path: str, levels: list[Level], distances: list[float], diagonal: float) -> dict:
    # distances are for children coarsest first; level k (finest first) is child len-k,
    # shown beyond distances[len-k] (the finest, child len, beyond 0)
    switch = [0.0] + distances[1:][::-1]
    return {"path": path, "diagonal": diagonal, "cull_distance": distances[0],
            "levels": [{"fraction": lv.fraction, "triangles": lv.triangles, "error": lv.error,
                        "error_fraction_of_diagonal": lv.error / diagonal if diagonal else 0.0,
                        "shown_beyond": switch[k]}
                       for k, lv in enumerate(levels)]}
