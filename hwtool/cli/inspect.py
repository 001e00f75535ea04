"""`hwtool inspect FILE... [--json] [--check] [--stats]`: what a file holds.

Any registered input format is read through `hwtool.api.read_scene`.  The
default text view is the node tree (kind, name, flags) and the count of nodes
per kind; it does not decode geometry, so it starts fast.  `--stats` (and
`--json`, always) also decodes every Geom's geometry for triangle, line and
point counts and the world-space bounds.  `--check` prints ``OK FILE`` or
``ERR FILE: error`` per file after reading it and decoding all of its
geometry, the CI smoke test of usdcat's ``--loadOnly``.

JSON keys (stable; one document for one file, or ``{"schema_version", "tool",
"files": [...]}`` for several files or a failed one, where a failed file is
``{"input", "error": {"code", "message", "where"}}``): the report keys of `hwtool.report`
plus ``format``, ``bytes``, ``nodes`` (count per kind; unknown records as
``unknown:<id>``), ``node_count``, ``roots`` (HRoot positions, exact text),
``triangles``, ``lines``, ``points`` (summed over the file's Geom nodes, not
multiplied by instancing), ``geometry_bytes`` (all compressed geometry,
Geom and Collision), ``bits_per_triangle`` (how well it compressed: the bytes of
the Geoms drawing triangles, in bits, over their triangles; null without
triangles), ``bounds`` and ``nonfinite_placements``.

``bounds`` is the axis-aligned box, in centimetres, of every Geom's decoded
vertices at time 0, as ``{"min": [x, y, z], "max": [x, y, z]}`` (null when
there is no geometry).  Its frame is the first HRoot's: every other HRoot is
placed by the exact difference of the universe coordinates, rounded once to
float64 (spec 4.1, 6.4.1).  Transforms compose from the roots down (spec
4.2), transform operators that are a group's first child apply at their
alpha at t = 0 (spec 7.1, 7.3), Prototypes count only where an Instance
shows them (their parameters replaced by the instance's children, spec 9.1),
and every child of a TLoop or LOD group counts (the box holds every frame
and level).  A Geom placement whose world coordinates are not finite in
float64 (transforms near 1e308 overflow when composed) is left out of the
box and counted in ``nonfinite_placements``; the text view then prints one
``HW-W-INSPECT-NONFINITE`` warning line for the file.

Exit code: 0 when every file was read; otherwise the highest exit code of
the failing files (1 rejected input, 3 missing or unreadable file).
"""

from __future__ import annotations

from pathlib import Path

import click

from .common import emit_json, limit_options, run

TREE_LIMIT = 500


def _kind_name(node) -> str:
    kind = getattr(node, "KIND", "")
    return kind or f"unknown:{getattr(node, 'kind_id', '?')}"


def _walk(scene):
    """(node, depth) in file order, iteratively."""
    stack = [(r, 0) for r in reversed(scene.roots)]
    while stack:
        node, depth = stack.pop()
        yield node, depth
        kids = getattr(node, "children", None) or []
        stack.extend((k, depth + 1) for k in reversed(kids))


def counts(scene) -> dict:
    """Node counts per kind (sorted by kind) and geometry bytes."""
    per_kind: dict[str, int] = {}
    geometry_bytes = 0
    total = 0
    for node, _ in _walk(scene):
        total += 1
        kind = _kind_name(node)
        per_kind[kind] = per_kind.get(kind, 0) + 1
        cg = getattr(node, "geometry", None)
        if cg is not None and hasattr(cg, "data"):
            geometry_bytes += len(cg.data)
    return {"nodes": dict(sorted(per_kind.items())), "node_count": total,
            "geometry_bytes": geometry_bytes}


def geometry_stats(scene, limits=None) -> dict:
    """Triangles, lines, points of every Geom, and the world bounds at time 0 (see module doc).

    `limits` (an `options.Limits`, default `Limits()`): the bounds walk places every Instance's
    Geoms, so Instances expanding past `limits.max_nodes` are HW-E-LIMIT-NODES first."""
    import numpy as np

    from ..model import Geom, HRoot
    from ..model.expansion import check_expansion
    from ..options import Limits

    check_expansion(scene.roots, (limits or Limits()).max_nodes)
    decoded: dict[tuple, tuple] = {}     # stream content -> (DecodedGeometry or None,)
    by_object: dict[int, tuple] = {}     # id(CompressedGeometry) -> the same

    def decode(geom):
        # Streams are decoded once per distinct content (files repeat shared geometry), and
        # the Geom's transform composes into the walk's matrix, as decode_geom would apply it.
        cg = geom.geometry
        hit = by_object.get(id(cg))
        if hit is None:
            key = (bytes(cg.data), int(cg.buffer_type), int(cg.data_present), tuple(cg.version))
            if key not in decoded:
                decoded[key] = (cg.decode() if cg.data else None,)
            hit = by_object[id(cg)] = decoded[key]
        return hit[0]

    triangles = lines = points = triangle_bytes = 0
    for node, _ in _walk(scene):
        if isinstance(node, Geom):
            d = decode(node)
            if d is not None:
                triangles += len(d.triangles)
                lines += len(d.lines)
                points += len(d.points)
                if len(d.triangles):
                    triangle_bytes += len(node.geometry.data)

    hroots = [r for r in scene.roots if isinstance(r, HRoot)]
    origin = hroots[0].position if hroots else None
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    placed: dict[int, tuple] = {}  # id(decoded stream) -> (decoded, world matrices of its Geoms)
    # (node, matrix of its parent frame, parameter substitutions, instancing depth)
    stack = []
    for root in reversed(scene.roots):
        m = np.eye(4)
        if isinstance(root, HRoot) and origin is not None:
            m[:3, 3] = origin.offset_to(root.position)
        stack.append((root, m, {}, 0))
    with np.errstate(over="ignore", invalid="ignore"):  # overflowing transforms: counted below
        _place(stack, decode, placed)
    nonfinite = 0
    for d, matrices in placed.values():
        pts = d.positions
        step = max(1, 1_000_000 // len(pts))
        for start in range(0, len(matrices), step):
            w = np.stack(matrices[start:start + step])
            with np.errstate(over="ignore", invalid="ignore"):
                p = np.einsum("kij,nj->kni", w[:, :3, :3], pts) + w[:, None, :3, 3]
            finite = np.isfinite(p).all(axis=(1, 2))
            nonfinite += int((~finite).sum())
            if finite.any():
                p = p[finite]
                lo = np.minimum(lo, p.min(axis=(0, 1)))
                hi = np.maximum(hi, p.max(axis=(0, 1)))
    bounds = None
    if np.all(np.isfinite(lo)):
        bounds = {"min": [float(v) for v in lo], "max": [float(v) for v in hi]}
    return {"triangles": triangles, "lines": lines, "points": points,
            "bits_per_triangle": 8.0 * triangle_bytes / triangles if triangles else None,
            "bounds": bounds, "nonfinite_placements": nonfinite}


def _place(stack: list, decode, placed: dict) -> None:
    """Walk (node, parent matrix, parameter substitutions, instancing depth) entries; collect each
    decoded stream's world matrices in `placed` (spec 4.2, 7.3, 9.1)."""
    from ..model import Geom, HRoot, Instance, Prototype
    from ..model import animation
    from ..model.operators import TRANSFORM_OPERATORS

    while stack:
        node, m, subst, depth = stack.pop()
        node = subst.get(id(node), node)
        if isinstance(node, Prototype):
            continue  # a definition: shown only through Instances
        if isinstance(node, Geom):
            d = decode(node)
            if d is not None and len(d.positions):
                placed.setdefault(id(d), (d, []))[1].append(m @ node.transform.to_matrix())
            continue
        kids = list(getattr(node, "children", None) or [])
        if not kids and not isinstance(node, Instance):
            continue
        if not isinstance(node, HRoot) and hasattr(node, "transform"):
            m = m @ node.transform.to_matrix()
        if isinstance(node, Instance):
            proto = node.prototype
            if not isinstance(proto, Prototype) or depth > 64:
                continue
            subst = dict(subst)
            subst.update({id(p): a for p, a in zip(proto.parameters, node.children)})
            kids = list(proto.children)
            depth += 1
        if kids and isinstance(kids[0], TRANSFORM_OPERATORS):
            op = kids.pop(0)
            if op.points:
                m = m @ animation.operator_transform(op, animation.alpha(op, 0.0)).to_matrix()
        for kid in reversed(kids):
            stack.append((kid, m, subst, depth))


def _flags_text(node) -> str:
    flags = getattr(node, "flags", 0)
    if not flags:
        return ""
    from ..text.values import flags_text
    return f" [{flags_text(flags, type(flags))}]"


def _tree_lines(scene, limit: int) -> list[str]:
    lines = []
    for i, (node, depth) in enumerate(_walk(scene)):
        if i >= limit:
            lines.append(f"  ... (tree cut at {limit} nodes; --tree-limit N shows more)")
            break
        name = f" {node.name!r}" if getattr(node, "name", "") else ""
        extra = ""
        if _kind_name(node) == "HRoot":
            from ..text.values import ucoord_text
            extra = f" at {ucoord_text(node.position)}"
        cg = getattr(node, "geometry", None)
        if cg is not None and hasattr(cg, "data"):
            extra = f" ({cg.buffer_type.name.lower()}, {len(cg.data)} bytes)"
        proto = getattr(node, "prototype", None)
        if proto is not None:
            extra = f" -> {_kind_name(proto)} {getattr(proto, 'name', '')!r}"
        lines.append(f"{'  ' * (depth + 1)}{_kind_name(node)}{name}{_flags_text(node)}{extra}")
    return lines


def _inspect_one(path: Path, with_stats: bool, options=None) -> dict:
    """What `inspect` prints for one file; `options` (ConvertOptions) carries the reader's and
    the stats walk's `limits`."""
    from ..api import read_scene
    from ..formats import input_format
    from ..options import ConvertOptions

    options = options or ConvertOptions()
    scene = read_scene(path, options)
    info = {"format": input_format(path).name, "bytes": path.stat().st_size}
    info.update(counts(scene))
    from ..text.values import ucoord_text
    info["roots"] = [ucoord_text(r.position) for r in scene.roots if _kind_name(r) == "HRoot"]
    if with_stats:
        try:
            info.update(geometry_stats(scene, options.limits))
            if info["nonfinite_placements"]:
                from ..diagnostics import Diagnostics
                Diagnostics().warn("HW-W-INSPECT-NONFINITE",
                                   f"{path}: {info['nonfinite_placements']} Geom placement(s) are not "
                                   "finite in float64 at t = 0 (a transform is infinite or overflows); left out "
                                   "of the bounds")
        except Exception as exc:  # noqa: BLE001 - name the file, keep HwErrors as they are
            from ..errors import HwError
            if isinstance(exc, HwError):
                raise exc.with_file(str(path))
            raise
    info["_scene"] = scene
    return info


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path, dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print a JSON document on stdout (includes --stats).")
@click.option("--check", is_flag=True, help="Only read each file (and decode its geometry); print OK or ERR.")
@click.option("--stats", is_flag=True, help="Decode geometry: triangle/line/point counts and world bounds.")
@click.option("--tree-limit", type=click.IntRange(min=0), default=TREE_LIMIT, show_default=True,
              help="Print at most this many nodes of the tree (0: no tree).")
@limit_options
@run
def command(files, as_json, check, stats, tree_limit, limits):
    """Show what FILES hold: the node tree, counts per kind, geometry statistics.

    \b
      hwtool inspect world.hwb
      hwtool inspect world.hwb --json
      hwtool inspect --check *.hwb

    Bounds are in cm in the first HRoot's frame at time 0.  Exit code: 0 when
    every file was read, else the highest of the failures (1 rejected input,
    3 missing or unreadable file).
    """
    from ..errors import HwError
    from ..options import ConvertOptions
    from ..report import Report

    worst = 0
    documents = []
    for path in files:
        report = Report("inspect")
        report.input = str(path)
        try:
            with report.timed("total"):
                info = _inspect_one(path, with_stats=check or stats or as_json,
                                    options=ConvertOptions(limits=limits))
        except HwError as exc:
            worst = max(worst, int(exc.exit_code))
            if as_json and not check:
                documents.append({"input": str(path), "error": {"code": exc.code, "message": exc.message,
                                                                "where": exc.where}})
            if check:
                where = f" at {exc.where}" if exc.where else ""
                click.echo(f"ERR {path}: {exc.message} [{exc.code}]{where}")
            else:
                click.echo(exc.one_line(), err=True)
            continue
        scene = info.pop("_scene")
        if check:
            click.echo(f"OK {path}")
        elif as_json:
            report.extra.update(info)
            documents.append(report.to_json())
        else:
            _print_text(path, info, scene, tree_limit)
    if as_json and not check:
        import json
        if len(files) == 1 and "error" not in documents[0]:
            doc = documents[0]
        else:
            from .. import __version__
            from ..report import SCHEMA_VERSION
            doc = {"schema_version": SCHEMA_VERSION,
                   "tool": {"name": "hwtool", "version": __version__, "command": "inspect"},
                   "files": documents}
        emit_json(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return worst


def _print_text(path: Path, info: dict, scene, tree_limit: int) -> None:
    click.echo(f"{path}: {info['format']}, {info['bytes']} bytes, {info['node_count']} nodes, "
               f"{info['geometry_bytes']} bytes of compressed geometry")
    if tree_limit:
        for line in _tree_lines(scene, tree_limit):
            click.echo(line)
    click.echo("  counts: " + ", ".join(f"{k} {v}" for k, v in info["nodes"].items()))
    if "triangles" in info:
        per_triangle = info["bits_per_triangle"]
        click.echo(f"  geometry: {info['triangles']} triangles, {info['lines']} lines, "
                   f"{info['points']} points" + (f"; {per_triangle:.2f} bits per triangle in the "
                                                 f"triangle streams" if per_triangle else ""))
        b = info["bounds"]
        if b is not None:
            lo = ", ".join(f"{v:g}" for v in b["min"])
            hi = ", ".join(f"{v:g}" for v in b["max"])
            click.echo(f"  bounds (cm, first HRoot's frame, t=0): min ({lo}) max ({hi})")
