"""The per-kind value rules of validation (spec 4.2, 6.4.3, 7.1-7.13, 8.4-8.10, 9.1, 10.1).

`check_node` runs the rules of one node; `check_prototypes` the rules that
span the tree (Prototype / Instance).  They report through the `Checker` of
`hwtool.model.validate`, with codes from `issues.ISSUES`.
"""

from __future__ import annotations

import math

from . import quat
from .appearance import Material, Texture
from .aspects import ASPECT_KINDS, LIGHT_COUNT
from .enums import LightType, Waveform
from .flags import Flags
from .geometry import DataPresent
from .groups import HRoot, Instance, Prototype
from .node import Located, Node, children_of
from .operators import LOD, ElementalOperator, SPLINE_OPERATORS, TLoop
from .spheres import EnvironmentProximitySphere

QUAT_TOLERANCE = 1e-5  # |1 - |q||; float32 rounding of a normalized quaternion stays below 3e-7
IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"GIF87a", b"GIF89a")
AUDIO_MAGIC = (b"RIFF", b".snd", b"FORM")


def flag_bits(node) -> int:
    """A node's annotation bits as an int; 0 when a script left something else there."""
    flags = getattr(node, "flags", 0)
    return int(flags) if isinstance(flags, int) else 0


def check_node(check, node: Node, parent: Node | None) -> None:
    if isinstance(node, Located):
        _check_gen_ori(check, node)
    first = parent is not None and children_of(parent)[:1] == [node]
    if isinstance(node, ElementalOperator):
        if not first:
            check.report("HW-W-OPERATOR-NOT-FIRST", f"a {node.KIND} acts only as the first child of a group", node)
        _check_timing(check, node)
    if isinstance(node, EnvironmentProximitySphere) and not first:
        check.report("HW-W-EPS-NOT-FIRST", "an EnvironmentProximitySphere acts only as the first child of a group",
                     node)
    if isinstance(node, ASPECT_KINDS) and not _scoped(check.tree, node):
        check.report("HW-W-ASPECT-UNSCOPED", f"this {node.KIND} is not inside any group headed by an "
                     "EnvironmentProximitySphere, so it is never active (spec 8.8)", node)
    if node.flags & Flags.DB_ORG and parent is not None and not isinstance(parent, HRoot) \
            and not flag_bits(parent) & Flags.DB_ORG:
        check.report("HW-I-DB-ORG-DEPTH", "DB_ORG marks upper levels of the data base, but the parent "
                     "group is not DB_ORG", node)
    rule = _RULES.get(node.KIND)
    if rule is not None:
        rule(check, node, parent)


# --- transforms and timing ----------------------------------------------------------


def _quat_ok(q) -> bool:
    return abs(quat.norm(q) - 1.0) <= QUAT_TOLERANCE


def _check_gen_ori(check, node) -> None:
    g = node.transform
    if not _quat_ok(g.rotation):
        check.report("HW-E-QUAT-NORM", f"rotation {list(g.rotation)} has length {quat.norm(g.rotation):.9g}", node)
    if not g.scale > 0.0:
        check.report("HW-E-SCALE", f"scale {g.scale!r} is not positive", node)


def _check_timing(check, op) -> None:
    for name in ("forward_time", "backward_time", "forward_wait", "backward_wait"):
        if getattr(op, name) < 0.0:
            check.report("HW-E-ANI-TIME", f"{name} {getattr(op, name)!r} is negative", op)
    w = op.waveform
    if w.looping:
        period = {Waveform.LOOP_FORWARD: op.forward_time + op.forward_wait,
                  Waveform.LOOP_BACKWARD: op.backward_time + op.backward_wait}.get(
            w, op.forward_time + op.forward_wait + op.backward_time + op.backward_wait)
        if period <= 0.0 and not isinstance(op, LOD):
            check.report("HW-W-ANI-ZERO-PERIOD", f"a {w.name.lower()} cycle of {period!r} s", op)


def check_sequence(check, node, values, what: str, codes=("HW-E-ALPHA-EMPTY", "HW-E-ALPHA-START",
                                                          "HW-E-ALPHA-END", "HW-E-ALPHA-ORDER")) -> None:
    """0 first, 1 last, never decreasing (spec 7.1.1)."""
    empty, start, end, order = codes
    if not values:
        check.report(empty, f"no {what}", node)
        return
    if values[0] != 0.0:
        check.report(start, f"the first {what} is {values[0]!r}, not 0", node)
    if values[-1] != 1.0:
        check.report(end, f"the last {what} is {values[-1]!r}, not 1", node)
    for i in range(1, len(values)):
        if values[i] < values[i - 1]:
            check.report(order, f"{what} {i} ({values[i]!r}) is below {what} {i - 1} ({values[i - 1]!r})", node)
            break


def _check_color(check, node, color, what: str) -> None:
    if any(not 0.0 <= c <= 1.0 for c in color):
        check.report("HW-W-COLOR-RANGE", f"{what} {list(color)} is outside 0..1", node)


def _check_opacity(check, node, value, what: str = "opacity") -> None:
    if not 0.0 <= value <= 1.0:
        check.report("HW-W-OPACITY-RANGE", f"{what} {value!r} is outside 0..1", node)


# --- elemental operators ----------------------------------------------------------------


def _spline(check, op, parent) -> None:
    points = op.points
    check_sequence(check, op, [p[0] for p in points], "control alpha")
    kind = op.KIND
    for i, p in enumerate(points):
        if kind == "RPath" and not _quat_ok(p[1:5]) or kind == "PRPath" and not _quat_ok(p[4:8]):
            check.report("HW-E-QUAT-NORM", f"control point {i} has a quaternion that is not normalized", op)
            break
    for i, p in enumerate(points):
        if kind == "Scaler" and not p[1] > 0.0:
            check.report("HW-E-SCALER-VALUE", f"control point {i} has scale {p[1]!r}", op)
            break
        if kind == "Colorer" and any(not 0.0 <= c <= 1.0 for c in p[1:4]):
            check.report("HW-W-COLOR-RANGE", f"control point {i} has color {list(p[1:4])} outside 0..1", op)
            break
        if kind == "Opacator" and not 0.0 <= p[1] <= 1.0:
            check.report("HW-W-OPACITY-RANGE", f"control point {i} has opacity {p[1]!r} outside 0..1", op)
            break


def _switch_children(check, op, parent) -> int:
    others = len(children_of(parent)) - 1 if parent is not None else 0
    if parent is not None and children_of(parent)[:1] == [op] and others < 1:
        check.report("HW-W-SWITCH-EMPTY", f"the {op.KIND}'s group has no other child to show", op)
    return others


def _tloop(check, op, parent) -> None:
    _switch_children(check, op, parent)


def _lod(check, op, parent) -> None:
    others = _switch_children(check, op, parent)
    d = op.distances
    for i, x in enumerate(d):
        if x < 0.0:
            check.report("HW-E-LOD-NEGATIVE", f"distance {i} is {x!r}", op)
            break
    for i in range(1, len(d)):
        if d[i] > d[i - 1]:
            check.report("HW-E-LOD-ORDER", f"distance {i} ({d[i]!r}) exceeds distance {i - 1} ({d[i - 1]!r})", op)
            break
        if d[i] == d[i - 1]:
            check.report("HW-W-LOD-EQUAL", f"distances {i - 1} and {i} are both {d[i]!r}", op)
            break
    if parent is not None and children_of(parent)[:1] == [op] and others >= 1 and len(d) != others:
        check.report("HW-W-LOD-CHILDREN", f"{len(d)} distances for {others} levels", op)


def _movie(check, op, parent) -> None:
    if not op.frame_time > 0.0:
        check.report("HW-E-MOVIE-FRAME-TIME", f"frame_time {op.frame_time!r} is not positive", op)
    if not op.frames:
        check.report("HW-W-MOVIE-FRAMES", "a Movie without frames shows nothing", op)
    for i, frame in enumerate(op.frames):
        if not frame.startswith(IMAGE_MAGIC):
            check.report("HW-W-MOVIE-FRAMES", f"frame {i} is no PNG, JPEG or GIF file", op)
            break


def _sound(check, op, parent) -> None:
    if not op.sample_time > 0.0:
        check.report("HW-E-MOVIE-FRAME-TIME", f"sample_time {op.sample_time!r} is not positive", op)
    if not op.audio:
        check.report("HW-W-SOUND-AUDIO", "a Sound without audio data is silent", op)
    elif not op.audio.startswith(AUDIO_MAGIC):
        check.report("HW-W-SOUND-AUDIO", "the audio data is no WAV, AU or AIFF file", op)
    if not 0.0 <= op.volume <= 1.0 or op.attenuation_factor < 0.0 or op.attenuation_distance < 0.0:
        check.report("HW-W-SOUND-VOLUME", f"volume {op.volume!r}, attenuation factor {op.attenuation_factor!r}, "
                     f"distance {op.attenuation_distance!r}", op)


# --- geometry and appearance ------------------------------------------------------------


def _resolve(check, node, cls, index: int) -> bool:
    """Is there a `cls` node with this index among the children of an enclosing group?"""
    cache = check.__dict__.setdefault("_index_cache", {})
    walked = []
    found = False
    for group in check.tree.ancestors(node):
        key = (id(group), cls, index)
        if key in cache:
            found = cache[key]
            break
        walked.append(key)
        if any(isinstance(c, cls) and c.index == index for c in children_of(group)):
            found = True
            break
    for key in walked:
        cache[key] = found
    return found


def _check_indices(check, node, material: int | None, texture: int | None) -> None:
    if material and not _resolve(check, node, Material, material):
        check.report("HW-E-MATERIAL-UNRESOLVED", f"material index {material} names no Material in scope", node)
    if texture and not _resolve(check, node, Texture, texture):
        check.report("HW-E-TEXTURE-UNRESOLVED", f"texture index {texture} names no Texture in scope", node)


def _geom(check, g, parent) -> None:
    _check_color(check, g, g.color, "color")
    _check_opacity(check, g, g.opacity)
    _check_indices(check, g, g.material_index, g.texture_index)
    if g.texture_index and g.geometry.data and not g.geometry.data_present & DataPresent.TEXCOORDS:
        check.report("HW-W-TEXCOORDS-MISSING", f"texture index {g.texture_index}, but the geometry has no "
                     "texture coordinates to map it with", g)


def _text(check, t, parent) -> None:
    _check_color(check, t, t.color, "color")
    _check_opacity(check, t, t.opacity)
    _check_indices(check, t, t.material_index, None)


def _indexed(check, node, parent) -> None:
    if node.index == 0:
        check.report("HW-E-INDEX-ZERO", f"a {node.KIND} index is 1..255 (0 means none)", node)
    if parent is not None:
        twins = [c for c in children_of(parent) if type(c) is type(node) and c.index == node.index]
        if len(twins) > 1 and twins[0] is node:
            check.report("HW-E-INDEX-DUPLICATE", f"{len(twins)} {node.KIND}s with index {node.index} in one group",
                         node)


def _texture(check, t, parent) -> None:
    _indexed(check, t, parent)
    if bool(t.uri) == bool(t.image):
        check.report("HW-E-TEXTURE-SOURCE", "give either uri or image" if t.uri else "neither uri nor image", t)
    if t.image and not t.image.startswith(IMAGE_MAGIC[:2]):
        check.report("HW-W-TEXTURE-IMAGE", "the embedded image is no PNG or JPEG file", t)
    for what in ("scale_s", "scale_t"):
        value = getattr(t, what)
        if not (math.isfinite(value) and value > 0.0):
            check.report("HW-E-TEXTURE-SCALE", f"{what} {value!r} is not a positive finite number", t)


def _material(check, m, parent) -> None:
    _indexed(check, m, parent)
    for what in ("ambient", "diffuse", "specular", "emissive"):
        _check_color(check, m, getattr(m, what), what)
    if not 0.0 <= m.shininess <= 128.0:
        check.report("HW-W-SHININESS", f"shininess {m.shininess!r} is outside 0..128", m)


# --- aspects ---------------------------------------------------------------------------------


def _scoped(tree, node) -> bool:
    for group in tree.ancestors(node):
        kids = children_of(group)
        if kids and isinstance(kids[0], EnvironmentProximitySphere):
            return True
    return False


def _light(check, light, parent) -> None:
    if not 0 <= light.number < LIGHT_COUNT:
        check.report("HW-E-LIGHT-NUMBER", f"light number {light.number} is not 0..7", light)
    if light.light_type is LightType.SPOT and not 0.0 <= light.angle <= math.pi / 2:
        check.report("HW-E-LIGHT-ANGLE", f"spot angle {light.angle!r} rad is outside 0..pi/2", light)
    if light.attenuation1 < 0.0 or light.attenuation2 < 0.0:
        check.report("HW-E-LIGHT-ATTENUATION", f"attenuation {light.attenuation1!r}, {light.attenuation2!r}", light)
    if light.light_type is LightType.SPOT and not 0.0 <= light.exponent <= 128.0:
        check.report("HW-W-LIGHT-EXPONENT", f"spot exponent {light.exponent!r} is outside 0..128", light)
    _check_color(check, light, light.color, "color")


def _sky(check, sky, parent) -> None:
    _check_color(check, sky, sky.color, "color")


def _ramp(check, ramp, parent) -> None:
    check_sequence(check, ramp, [p[0] for p in ramp.ramp], "ramp t",
                   ("HW-E-RAMP", "HW-E-RAMP", "HW-E-RAMP", "HW-E-RAMP"))
    for i, p in enumerate(ramp.ramp):
        if any(not 0.0 <= c <= 1.0 for c in p[1:]):
            check.report("HW-W-COLOR-RANGE", f"ramp point {i} has color {list(p[1:])} outside 0..1", ramp)
            break


def _background_texture(check, bt, parent) -> None:
    if bt.texture_index == 0:
        check.report("HW-E-TEXTURE-UNRESOLVED", "a BackgroundTexture needs a texture index 1..255", bt)
    else:
        _check_indices(check, bt, None, bt.texture_index)


def _ranges(check, node, with_scale: bool) -> None:
    if with_scale:
        for what in ("front_scale", "rear_scale"):
            if not 0.0 <= getattr(node, what) <= 1.0:
                check.report("HW-E-FOG-SCALE", f"{what} {getattr(node, what)!r} is outside 0..1", node)
    for what in ("front_distance", "rear_distance"):
        if getattr(node, what) < 0.0:
            check.report("HW-E-DISTANCE", f"{what} {getattr(node, what)!r} is negative", node)
    if not with_scale and node.front_distance == 0.0:
        check.report("HW-E-DISTANCE", "front clip distance 0 (the eye itself)", node)
    same_frame = node.front_policy == node.rear_policy and node.front_world == node.rear_world
    if same_frame and node.rear_distance < node.front_distance:
        check.report("HW-W-RANGE-ORDER", f"rear distance {node.rear_distance!r} is in front of front distance "
                     f"{node.front_distance!r}", node)


def _fog(check, fog, parent) -> None:
    _ranges(check, fog, True)


def _clip(check, clip, parent) -> None:
    _ranges(check, clip, False)


def _fade(check, fade, parent) -> None:
    _check_color(check, fade, fade.color, "color")
    if not 0.0 <= fade.level <= 1.0:
        check.report("HW-E-FADE-LEVEL", f"level {fade.level!r} is outside 0..1", fade)


# --- spheres, links, Java ----------------------------------------------------------------


def _radius(check, node, parent) -> None:
    if not node.radius > 0.0:
        check.report("HW-E-RADIUS", f"radius {node.radius!r} is not positive", node)


def _link(check, link, parent) -> None:
    _radius(check, link, parent)
    uri = link.uri
    if not uri:
        check.report("HW-E-LINK-URI", "a Link needs a URI", link)
    elif ":" in uri or uri.startswith(("/", "\\")) or ".." in uri.replace("\\", "/").split("/"):
        check.report("HW-W-LINK-EXTERNAL", f"{uri!r} leaves the file's folder; hwtool will not follow it "
                     "without --allow-external", link)


def _java(check, java, parent) -> None:
    if not java.source and not java.bytecode:
        check.report("HW-W-JAVA-CODE", "a Java node without source or byte code does nothing", java)
    elif not java.routine:
        check.report("HW-W-JAVA-CODE", "a Java node without a routine name has no entry point", java)
    if java.bytecode and not java.bytecode.startswith(b"\xca\xfe\xba\xbe"):
        check.report("HW-W-JAVA-BYTECODE", "the byte code does not start with 0xCAFEBABE", java)


_RULES = {
    **{k.KIND: _spline for k in SPLINE_OPERATORS},
    TLoop.KIND: _tloop, LOD.KIND: _lod, "Movie": _movie, "Sound": _sound,
    "Geom": _geom, "Text": _text, "Texture": _texture, "Material": _material,
    "Light": _light, "Sky": _sky, "BackgroundRamp": _ramp, "BackgroundTexture": _background_texture,
    "Fog": _fog, "Clip": _clip, "Fade": _fade,
    "EnvironmentProximitySphere": _radius, "ProximitySphere": _radius, "Link": _link, "Java": _java,
}


# --- prototypes and instances (spec 9.1) ------------------------------------------------------


def check_prototypes(check, tree) -> None:
    prototypes = [n for n in tree.nodes if isinstance(n, Prototype) and id(n) not in check.broken]
    instances = [n for n in tree.nodes if isinstance(n, Instance) and id(n) not in check.broken]
    for proto in prototypes:
        for i, param in enumerate(proto.parameters):
            if isinstance(param, Node) and param in tree and not any(a is proto for a in tree.ancestors(param)):
                check.report("HW-E-PROTOTYPE-PARAMETER", f"parameter {i} ({param.KIND}) is not inside the Prototype",
                             proto)
        if any(isinstance(a, Instance) for a in tree.ancestors(proto)):
            check.report("HW-E-INSTANCE-NESTED-PROTOTYPE", "a Prototype inside an Instance's arguments (spec 9.1)",
                         proto)
    edges: dict[int, set[int]] = {id(p): set() for p in prototypes}
    for inst in instances:
        proto = inst.prototype
        if not isinstance(proto, Prototype):
            got = "none" if proto is None else f"a {getattr(proto, 'KIND', type(proto).__name__)}"
            check.report("HW-E-INSTANCE-PROTOTYPE", f"an Instance needs a Prototype, got {got}", inst)
            continue
        if id(proto) in check.broken:
            continue  # its parameters are reported as HW-E-COMPONENT
        args, params = children_of(inst), proto.parameters
        if len(args) != len(params):
            check.report("HW-E-INSTANCE-ARGUMENTS", f"{len(args)} arguments for {len(params)} parameters", inst)
        else:
            for i, (a, p) in enumerate(zip(args, params)):
                if type(a) is not type(p):
                    check.report("HW-E-INSTANCE-ARGUMENTS", f"argument {i} is a {getattr(a, 'KIND', '?')}, the "
                                 f"parameter a {getattr(p, 'KIND', '?')}", inst)
                    break
        for a in tree.ancestors(inst):
            if isinstance(a, Prototype) and id(proto) in edges:
                edges[id(a)].add(id(proto))
    by_id = {id(p): p for p in prototypes}
    for key in _on_cycles(edges):
        check.report("HW-E-INSTANCE-RECURSIVE", "this Prototype instances itself (directly or through others)",
                     by_id[key])


def _on_cycles(edges: dict[int, set[int]]) -> list[int]:
    """Vertices that lie on a directed cycle (iterative Tarjan SCC), in input order."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    result: set[int] = set()
    counter = 0
    for start in edges:
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1 or v in edges.get(v, ()):
                    result.update(component)
    return [v for v in edges if v in result]
