"""The world at time t, as seen from a viewer: a `Frame` to rasterize (spec 6.4, 7.1-7.13, 8.1-8.9).

One iterative walk of the node graph (no recursion, depth and node caps) does
what a browser does each frame:

- transforms compose as float64 4x4 matrices from each HRoot down (spec 4.2);
- an elemental animation operator that is a group's first child drives it,
  with the model's semantics (`hwtool.model.animation`): PPath/RPath/PRPath/
  Scaler compose `operator_transform` into the group's transform, Colorer and
  Opacator replace the colour / opacity of the group's non-WRITE_DISABLED
  geometry, TLoop shows child `tloop_index`, LOD child `lod_child` of the
  viewer's distance (7.13, measured in the LOD's parent's units), Movie draws
  frame `movie_frame` as an image quad (7.11); Sound draws nothing;
- an EnvironmentProximitySphere first in a group scopes the group's aspects;
  `environment.py` picks the active ones (8.8);
- Link targets are read with `hwtool.api.read_scene` when the load policy is
  IMMEDIATE, or PROXIMITY and the viewer is within the link's radius (8.9);
  their HRoots are placed at the link, universe coordinates as translations
  (6.4.1); cycles and depth beyond ``limits.max_link_depth`` are refused with
  a warning; MESSAGE links need Java and are not loaded;
- Prototypes are definitions, drawn only through Instances (arguments
  substituted for parameters, model groups.py); Java, ProximitySphere,
  Collision, Material and Texture nodes draw nothing.

High-resolution roots (spec 4.1, 6.4.1): every matrix is relative to its own
HRoot.  Each root's offset from the *viewer's* root is the exact integer
difference of their universe coordinates (`UniverseCoord.offset_to`), rounded
to float64 once, and added when geometry is emitted, so geometry near the
viewer has small coordinates however far out its roots are.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..diagnostics import Diagnostics
from ..errors import LimitError
from ..model import (AvatarSoul, Colorer, ElementalOperator, EnvironmentProximitySphere, Flags, Geom,
                     Group, HRoot, Instance, Link, LOD, Material, Movie, Opacator, Prototype, Scene,
                     TeleportTarget, Text, Texture, TLoop)
from ..model import animation
from ..model.expansion import check_expansion
from ..model.enums import AvatarCenter, LoadPolicy
from ..model.node import children_of
from ..model.walk import PATH_HEAD, PATH_TAIL
from ..model.operators import TRANSFORM_OPERATORS
from ..options import ConvertOptions
from . import environment as envmod
from .camera import Camera, DEFAULT_FOV, eye_of_platform
from .flat import MAX_TEXT_CHARS, image_mesh, text_mesh
from .frame import Frame, Mesh, Surface
from .resources import Resources, decode_image
from .vertex import affine

PREVIEW_REACH = 1e30   # cm from the origin; past it float32 depth and pixel math lose everything


@dataclasses.dataclass
class Viewpoint:
    """A named place the viewer can be: a TeleportTarget or AvatarSoul (spec 8.1, 8.2)."""

    name: str
    kind: str
    root: int
    matrix: np.ndarray  # 4x4, in its root's frame
    center: AvatarCenter
    path: str

    def camera(self, fov_y: float = DEFAULT_FOV) -> Camera:
        """The camera of this platform: eye per its centre mode, looking down its -Z."""
        from ..model import GenOri
        g = GenOri.from_matrix(self.matrix, tolerance=1e-4)
        eye = eye_of_platform(g.translation, g.rotation, g.scale, self.center)
        return Camera(eye=eye, rotation=g.rotation, fov_y=fov_y, root=self.root, scale=g.scale,
                      name=self.name)


@dataclasses.dataclass(frozen=True)
class _Context:
    root: int
    scope: tuple = ()  # chain of {("material"|"texture", index): node} dicts, innermost last
    color: tuple | None = None
    opacity: float | None = None
    nesting: int = 0  # containing EnvironmentProximitySpheres around this node
    sphere: float = float("inf")  # radius of the innermost one
    aspects_active: bool = False
    substitute: tuple = ()  # ((id(parameter), argument), ...) inside an Instance
    prototypes: tuple = ()  # ids of prototypes being expanded (recursion guard)
    base_dir: Path | None = None
    links: tuple = ()  # resolved link targets on the way here (cycle guard)
    depth: int = 0
    trail: tuple | None = None  # (parent trail, label): the node path, built only when needed

    def step(self, label: str, **changes) -> "_Context":
        """The context one level down, at child `label`."""
        return dataclasses.replace(self, depth=self.depth + 1, trail=(self.trail, label), **changes)

    @property
    def path(self) -> str:
        """``/Root/Arm/Geom``, shortened in the middle when very deep (as model.walk does)."""
        labels, t = [], self.trail
        while t is not None:
            t, label = t
            labels.append(label)
        labels.reverse()
        if len(labels) > PATH_HEAD + PATH_TAIL + 1:
            skipped = len(labels) - PATH_HEAD - PATH_TAIL
            labels = labels[:PATH_HEAD] + [f"...{skipped} more..."] + labels[-PATH_TAIL:]
        return "/" + "/".join(labels)


def _translation(v) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = v
    return m


def _scale_of(m: np.ndarray) -> float:
    return float(np.linalg.norm(m[:3, 0]))


class Evaluator:
    """Evaluates one Scene at any time and viewer; caches decoded geometry and resources."""

    def __init__(self, scene: Scene, *, source: str | Path | None = None,
                 options: ConvertOptions | None = None, diag: Diagnostics | None = None):
        self.scene = scene
        self.options = options or ConvertOptions()
        check_expansion(scene.roots, self.options.limits.max_nodes)   # the walk expands every Instance
        self.diag = diag if diag is not None else Diagnostics()
        self.base_dir = Path(source).resolve().parent if source is not None else None
        self.resources = Resources(self.base_dir, self.options, self.diag)
        self._decoded: dict[int, object] = {}
        self._movie_frames: dict[tuple[int, int], object] = {}
        self._warned: set[tuple[str, str]] = set()

    # --- diagnostics once per run ---------------------------------------------------
    def _warn(self, code: str, message: str, where: str) -> None:
        if (code, where) not in self._warned:
            self._warned.add((code, where))
            self.diag.warn(code, message, where)

    # --- public ---------------------------------------------------------------------
    def viewpoints(self, t: float) -> list[Viewpoint]:
        """Every TeleportTarget and AvatarSoul with its transform at time t."""
        return self._walk(float(t), None).viewpoints

    def frame(self, t: float, viewer: Camera | None = None) -> Frame:
        """The Frame at time t for `viewer` (None: no viewer yet -- finest LODs, no proximity
        links, no active aspects; used to measure the scene for automatic framing)."""
        return self._walk(float(t), viewer).frame

    # --- the walk -------------------------------------------------------------------
    def _walk(self, t: float, viewer: Camera | None):
        roots = [r for r in self.scene.roots if isinstance(r, HRoot)]
        ref = roots[viewer.root].position if viewer is not None and viewer.root < len(roots) else \
            (roots[0].position if roots else None)
        offsets = [np.asarray(ref.offset_to(r.position), dtype=np.float64) for r in roots]
        eye = np.asarray(viewer.eye, dtype=np.float64) if viewer is not None else None
        out = _Output(Frame(), [], [], {})
        stack = []
        for i in range(len(roots) - 1, -1, -1):
            stack.append((roots[i], np.eye(4), _Context(root=i, base_dir=self.base_dir,
                                                        trail=(None, roots[i].name or "HRoot"))))
        with np.errstate(over="ignore", invalid="ignore"):   # non-finite placements: `_place` skips them
            self._drain(stack, t, eye, offsets, out)
            out.frame.environment = envmod.build(out.aspects, viewer.scale if viewer is not None else 1.0,
                                                 out.aspect_colors)
        return out

    def _drain(self, stack, t, eye, offsets, out) -> None:
        """Visit the stack's nodes and everything they push, depth first."""
        limits = self.options.limits
        visited = 0
        while stack:
            node, m, ctx = stack.pop()
            visited += 1
            if visited > limits.max_nodes:
                raise LimitError(f"more than {limits.max_nodes} nodes to evaluate (instances or links "
                                 "multiply the scene)", code="HW-E-LIMIT-NODES")
            if ctx.depth > limits.max_depth:
                self._warn("HW-W-PREVIEW-DEPTH", f"deeper than {limits.max_depth} levels; not drawn", ctx.path)
                continue
            for pid, arg in ctx.substitute:
                if id(node) == pid:
                    node = arg
                    break
            viewer_here = eye - offsets[ctx.root] if eye is not None else None
            self._visit(node, m, ctx, t, viewer_here, offsets[ctx.root], out, stack)

    def _visit(self, node, m, ctx, t, viewer_pos, offset, out, stack):
        if isinstance(node, (HRoot, Group, Instance)):
            self._group(node, m, ctx, t, viewer_pos, offset, out, stack)
        elif isinstance(node, Geom):
            self._geom(node, m, ctx, offset, out)
        elif isinstance(node, Text):
            self._text(node, m @ node.transform.to_matrix(), ctx, offset, out)
        elif isinstance(node, (TeleportTarget, AvatarSoul)):
            out.viewpoints.append(Viewpoint(node.name, node.KIND, ctx.root, m @ node.transform.to_matrix(),
                                            AvatarCenter(node.center), ctx.path))
        elif isinstance(node, Link):
            self._link(node, m, ctx, viewer_pos, stack)
        elif envmod.attribute_of(node) is not None:
            self._aspect(node, m, ctx, offset, out)

    def _group(self, node, m, ctx, t, viewer_pos, offset, out, stack):
        if isinstance(node, HRoot):
            children = list(node.children)
            ctx = dataclasses.replace(ctx, scope=())
        else:
            m = m @ node.transform.to_matrix()
            children = list(children_of(node))
            if isinstance(node, Instance):
                children, ctx = self._instance(node, ctx)
                if children is None:
                    return
        scope = {}
        for child in children:
            if isinstance(child, Material):
                scope.setdefault(("material", int(child.index)), child)
            elif isinstance(child, Texture):
                scope.setdefault(("texture", int(child.index)), child)
        if scope:
            ctx = dataclasses.replace(ctx, scope=ctx.scope + (scope,))
        shown = range(len(children))
        first = children[0] if children else None
        if isinstance(first, ElementalOperator):
            shown = range(1, len(children))
            a = animation.alpha(first, t) if not isinstance(first, LOD) else 0.0
            if isinstance(first, TRANSFORM_OPERATORS):
                if first.points:
                    m = m @ animation.operator_transform(first, a).to_matrix()
            elif isinstance(first, Colorer):
                if first.points:
                    ctx = dataclasses.replace(ctx, color=tuple(animation.value_at(first, a)))
            elif isinstance(first, Opacator):
                if first.points:
                    ctx = dataclasses.replace(ctx, opacity=float(animation.value_at(first, a)))
            elif isinstance(first, TLoop):
                index = animation.tloop_index(a, len(children))
                shown = [index] if index is not None else []
            elif isinstance(first, LOD):
                shown = self._lod(first, m, children, viewer_pos)
            elif isinstance(first, Movie):
                self._movie(first, m @ first.transform.to_matrix(), a, ctx, offset, out)
        elif isinstance(first, EnvironmentProximitySphere):
            shown = range(1, len(children))
            ctx = self._sphere(first, m, ctx, viewer_pos)
        for i in reversed(list(shown)):
            child = children[i]
            label = child.name or getattr(child, "KIND", type(child).__name__)
            stack.append((child, m, ctx.step(label)))

    def _instance(self, node: Instance, ctx):
        proto = node.prototype
        if not isinstance(proto, Prototype):
            self._warn("HW-W-INSTANCE-PROTOTYPE", "instance without a prototype; not drawn", ctx.path)
            return None, ctx
        if id(proto) in ctx.prototypes:
            self._warn("HW-W-INSTANCE-CYCLE", "instance inside its own prototype; not drawn", ctx.path)
            return None, ctx
        pairs = tuple((id(p), a) for p, a in zip(proto.parameters, node.children))
        return list(proto.children), dataclasses.replace(
            ctx, substitute=ctx.substitute + pairs, prototypes=ctx.prototypes + (id(proto),))

    def _lod(self, lod: LOD, m, children, viewer_pos):
        if viewer_pos is None:
            return [len(children) - 1] if len(children) > 1 else []
        location = (m @ lod.transform.to_matrix())[:3, 3]
        distance = float(np.linalg.norm(viewer_pos - location)) / max(_scale_of(m), 1e-300)
        index = animation.lod_child(lod.distances, distance, len(children))
        return [index] if index > 0 else []

    def _sphere(self, sphere, m, ctx, viewer_pos):
        sm = m @ sphere.transform.to_matrix()
        radius = float(sphere.radius) * _scale_of(sm)
        inside = viewer_pos is not None and float(np.linalg.norm(viewer_pos - sm[:3, 3])) <= radius
        if not inside:
            return dataclasses.replace(ctx, aspects_active=False)
        return dataclasses.replace(ctx, aspects_active=True, nesting=ctx.nesting + 1, sphere=radius)

    # --- leaves -----------------------------------------------------------------------
    def _lookup(self, ctx, kind: str, index: int):
        for scope in reversed(ctx.scope):
            node = scope.get((kind, index))
            if node is not None:
                return node
        return None

    def _surface(self, ctx, index: int) -> Surface:
        if index == 0:
            return Surface()
        mat = self._lookup(ctx, "material", index)
        if mat is None:
            self._warn("HW-W-MATERIAL-INDEX", f"material index {index} does not resolve; default used", ctx.path)
            return Surface()
        return Surface(specular=tuple(mat.specular), emissive=tuple(mat.emissive),
                       shininess=float(mat.shininess), ambient=tuple(mat.ambient), diffuse=tuple(mat.diffuse))

    def _texture(self, ctx, index: int, out) -> int:
        if index == 0:
            return -1
        node = self._lookup(ctx, "texture", index)
        if node is None:
            self._warn("HW-W-TEXTURE-INDEX", f"texture index {index} does not resolve; untextured", ctx.path)
            return -1
        image = self.resources.texture(node, ctx.base_dir, ctx.path)
        return out.texture_slot(id(node), image)

    def _place(self, mesh: Mesh, m, offset, out, path: str) -> None:
        """Add `mesh` to the frame in world space, unless it lands where nothing can be drawn
        (an infinite or 1e308 transform in a .hwb: numpy warnings and NaN pixels before)."""
        r = m[:3, :3]
        positions = affine(mesh.positions, r, m[:3, 3] + offset)
        if not (np.isfinite(m).all() and np.isfinite(positions).all()
                and (len(positions) == 0 or np.abs(positions).max() <= PREVIEW_REACH)):
            self._warn("HW-W-PREVIEW-RANGE", f"not drawn: its transform is not finite or places it beyond "
                       f"{PREVIEW_REACH:g} cm", path)
            return
        mesh.positions = positions
        if mesh.normals is not None:
            mesh.normals = affine(mesh.normals, r)
        out.frame.meshes.append(mesh)

    def _appearance(self, node, ctx):
        writable = not (node.flags & Flags.WRITE_DISABLED)
        color = ctx.color if (writable and ctx.color is not None) else tuple(node.color)
        opacity = ctx.opacity if (writable and ctx.opacity is not None) else float(node.opacity)
        return color, opacity

    def _geom(self, geom: Geom, m, ctx, offset, out):
        decoded = self._decoded.get(id(geom))
        if decoded is None:
            from ..compress.geom import decode_geom
            decoded = self._decoded[id(geom)] = decode_geom(geom)
        color, opacity = self._appearance(geom, ctx)
        texcoords = decoded.texcoords
        tex_node = self._lookup(ctx, "texture", int(geom.texture_index)) if geom.texture_index else None
        if texcoords is not None and tex_node is not None:  # the Texture's coordinate scale (spec 9.1)
            texcoords = texcoords * np.array([tex_node.scale_s, tex_node.scale_t], dtype=np.float64)
        mesh = Mesh(positions=decoded.positions, triangles=decoded.triangles, lines=decoded.lines,
                    points=decoded.points, normals=decoded.normals, colors=decoded.colors,
                    texcoords=texcoords, color=color, opacity=opacity,
                    surface=self._surface(ctx, int(geom.material_index)),
                    texture=self._texture(ctx, int(geom.texture_index), out), name=ctx.path)
        self._place(mesh, m, offset, out, ctx.path)

    def _text(self, node: Text, m, ctx, offset, out):
        if len(node.text) > MAX_TEXT_CHARS:
            self._warn("HW-W-TEXT-LONG", f"text of {len(node.text)} characters drawn cut at {MAX_TEXT_CHARS}",
                       ctx.path)
        slot = out.next_texture_slot()
        made = text_mesh(node, slot)
        if made is None:
            return
        mesh, image = made
        out.frame.textures.append(image)
        mesh.color, mesh.opacity = self._appearance(node, ctx)
        mesh.surface = self._surface(ctx, int(node.material_index))
        mesh.name = ctx.path
        self._place(mesh, m, offset, out, ctx.path)

    def _movie(self, movie: Movie, m, a, ctx, offset, out):
        index = animation.movie_frame(a, len(movie.frames))
        if index is None:
            return
        key = (id(movie), index)
        if key not in self._movie_frames:
            pixels = decode_image(movie.frames[index])
            if pixels is None:
                self._warn("HW-W-MOVIE-DECODE", f"movie frame {index} could not be decoded", ctx.path)
            self._movie_frames[key] = pixels
        pixels = self._movie_frames[key]
        if pixels is None:
            return
        from .frame import TextureImage
        slot = out.texture_slot(key, TextureImage(pixels, wrap_s=1, wrap_t=1))
        self._place(image_mesh(pixels, slot, ctx.path), m, offset, out, ctx.path)

    def _aspect(self, node, m, ctx, offset, out):
        if not ctx.aspects_active:
            return
        am = m @ node.transform.to_matrix()
        am[:3, 3] += offset
        texture = None
        if envmod.attribute_of(node) == "background_texture":
            tex_node = self._lookup(ctx, "texture", int(node.texture_index))
            texture = self.resources.texture(tex_node, ctx.base_dir, ctx.path) if tex_node is not None else None
        out.aspects.append(envmod.AspectRecord(node, am, _scale_of(m), ctx.nesting, ctx.sphere,
                                               len(out.aspects), ctx.path, texture))
        if ctx.color is not None:
            out.aspect_colors[id(node)] = ctx.color

    def _link(self, link: Link, m, ctx, viewer_pos, stack):
        lm = m @ link.transform.to_matrix()
        policy = LoadPolicy(link.load_policy)
        if policy is LoadPolicy.MESSAGE:
            self._warn("HW-W-LINK-MESSAGE", "link loads on a Java message; not loaded in a preview", ctx.path)
            return
        if policy is LoadPolicy.PROXIMITY:
            if viewer_pos is None:
                return
            radius = float(link.radius) * _scale_of(lm)
            if float(np.linalg.norm(viewer_pos - lm[:3, 3])) > radius:
                return
        path = self.resources.resolve(link.uri, ctx.base_dir, ctx.path)
        if path is None:
            return
        if path in ctx.links:
            self._warn("HW-W-LINK-CYCLE", f"link cycle back to '{path.name}'; not loaded again", ctx.path)
            return
        if len(ctx.links) >= self.options.limits.max_link_depth:
            self._warn("HW-W-LINK-DEPTH", f"links nested deeper than {self.options.limits.max_link_depth}; "
                       "not loaded", ctx.path)
            return
        scene = self.resources.linked_scene(path, ctx.path)
        if scene is None:
            return
        for root in reversed([r for r in scene.roots if isinstance(r, HRoot)]):
            rm = lm @ _translation(root.position.to_floats())
            stack.append((root, rm, ctx.step(path.name, scope=(), color=None, opacity=None, substitute=(),
                                             base_dir=path.parent, links=ctx.links + (path,))))


@dataclasses.dataclass
class _Output:
    frame: Frame
    viewpoints: list[Viewpoint]
    aspects: list
    aspect_colors: dict
    slots: dict = dataclasses.field(default_factory=dict)

    def next_texture_slot(self) -> int:
        return len(self.frame.textures)

    def texture_slot(self, key, image) -> int:
        """Index of `image` in the frame's textures (added once per key); -1 for None."""
        if image is None:
            return -1
        if key not in self.slots:
            self.slots[key] = len(self.frame.textures)
            self.frame.textures.append(image)
        return self.slots[key]
