"""MTL material libraries of an OBJ file: parsing, and loading them (with their images) as
SourceMaterials and SourceTextures (spec 9.1 materials and textures).

Why apart from `obj`: a material library is a file of its own, with its own
statements and its own failure rule -- a missing or broken `.mtl` or image is a
warning and the faces go on in default grey, never an error -- and every file it
names resolves only inside the input's folder unless `--allow-external`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..diagnostics import Diagnostics
from ..errors import FormatError, at_line
from .obj_parse import ObjData, decode_text, is_float, logical_lines, parse_floats


@dataclasses.dataclass
class MtlMaterial:
    name: str
    diffuse: tuple[float, float, float] = (0.8, 0.8, 0.8)
    ambient: tuple[float, float, float] | None = None
    specular: tuple[float, float, float] | None = None
    emissive: tuple[float, float, float] | None = None
    shininess: float | None = None
    opacity: float = 1.0
    diffuse_map: str | None = None  # the file name as written, options removed


_MAP_OPTION_ARGS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
                    "-imfchan": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1}


def _map_file(args: list[str]) -> str | None:
    """The file name of a `map_*` statement after its options (names may contain spaces)."""
    i = 0
    while i < len(args) - 1 and args[i].lower() in _MAP_OPTION_ARGS:
        option = args[i].lower()
        want = _MAP_OPTION_ARGS[option]
        i += 1
        taken = 0
        while taken < want and i < len(args) - 1 and (
                is_float(args[i]) or args[i].lower() in ("on", "off")
                or option in ("-imfchan", "-type")):
            i += 1
            taken += 1
    rest = " ".join(args[i:])
    return rest or None


def parse_mtl(text: str, diag: Diagnostics, source: str) -> dict[str, MtlMaterial]:
    """Materials of an MTL file by name; statements it cannot use are counted in one info."""
    materials: dict[str, MtlMaterial] = {}
    mat: MtlMaterial | None = None
    d_seen = False
    unused: dict[str, int] = {}

    def rgb(args: list[str], line: int):
        if not args or args[0] in ("spectral", "xyz"):
            unused["spectral/xyz colour"] = unused.get("spectral/xyz colour", 0) + 1
            return None
        values = parse_floats(args[:3], line, "colour")
        while len(values) < 3:
            values.append(values[-1])
        return tuple(float(v) for v in values[:3])

    for line, content in logical_lines(text):
        tokens = content.split()
        key, args = tokens[0], tokens[1:]
        low = key.lower()
        if low == "newmtl":
            mat = MtlMaterial(" ".join(args))
            materials[mat.name] = mat
            d_seen = False
            continue
        if mat is None:
            unused[key] = unused.get(key, 0) + 1
            continue
        if low == "kd":
            mat.diffuse = rgb(args, line) or mat.diffuse
        elif low == "ka":
            mat.ambient = rgb(args, line)
        elif low == "ks":
            mat.specular = rgb(args, line)
        elif low == "ke":
            mat.emissive = rgb(args, line)
        elif low == "ns" and args:
            mat.shininess = parse_floats(args[:1], line, "Ns")[0]
        elif low == "d" and args:
            values = [a for a in args if a != "-halo"]
            mat.opacity = min(max(parse_floats(values[:1], line, "d")[0], 0.0), 1.0)
            d_seen = True
        elif low == "tr" and args and not d_seen:
            tr = min(max(parse_floats(args[:1], line, "Tr")[0], 0.0), 1.0)
            if tr == 1.0:
                # Meshlab and others write `Tr 1` meaning opaque; a fully invisible material
                # is never what such a file means.
                diag.warn("HW-W-OBJ-TR", f"material '{mat.name}': 'Tr 1' read as opaque, not as "
                          "fully transparent", where=f"{source}:{line}")
            else:
                mat.opacity = 1.0 - tr
        elif low == "map_kd":
            mat.diffuse_map = _map_file(args)
        else:
            unused[key] = unused.get(key, 0) + 1
    if unused:
        listed = ", ".join(f"{k} x{v}" for k, v in sorted(unused.items()))
        diag.info("HW-I-OBJ-MTL-UNUSED", f"{source}: statements without a HoloWeb equivalent "
                  f"ignored: {listed}")
    return materials


# ---------------------------------------------------------------------------------------------
# references (.mtl, images): inside the input's folder unless allowed


def resolve_reference(name: str, relative_to: Path, root: Path, allow_external: bool
                      ) -> tuple[Path | None, str | None]:
    """(path, None) for a readable reference, or (None, why not) -- never raises.

    Backslashes are read as separators (Windows exporters write `.\\tex.jpg`).
    """
    text = name.strip().strip('"').replace("\\", "/")
    if not text:
        return None, "empty file name"
    candidate = (relative_to / text) if not Path(text).is_absolute() else Path(text)
    try:
        resolved = candidate.resolve()
    except (OSError, RuntimeError, ValueError) as exc:  # ValueError: a NUL byte in the name
        return None, f"cannot resolve ({exc})"
    if not allow_external and not resolved.is_relative_to(root.resolve()):
        return None, "outside the input's folder (use --allow-external to read it)"
    if not resolved.is_file():
        return None, "no such file"
    return resolved, None


def _material_of(mtl: MtlMaterial, texture: int | None):
    from .scenebuild_source import SourceMaterial

    opacity = float(mtl.opacity)
    shininess = mtl.shininess if mtl.shininess is not None else 0.0
    extras = {"obj": {k: v for k, v in (("ambient", mtl.ambient), ("specular", mtl.specular),
                                         ("shininess", mtl.shininess)) if v is not None}}
    return SourceMaterial(
        name=mtl.name, base_color=(*mtl.diffuse, opacity), emissive=mtl.emissive or (0.0, 0.0, 0.0),
        metallic=0.0,
        # the inverse of scenebuild's roughness -> exponent map (2 / r^4 - 2), so Ns survives
        roughness=float((2.0 / (min(max(shininess, 0.0), 128.0) + 2.0)) ** 0.25),
        alpha_mode="BLEND" if opacity < 1.0 else "OPAQUE", texture=texture, extras=extras)


def _read_library(mtl_path: Path, found: dict, diag: Diagnostics) -> str | None:
    """Parse one .mtl into `found` (first definition of a name wins); why not, or None."""
    try:
        text = decode_text(mtl_path.read_bytes())
        materials = parse_mtl(text, diag, mtl_path.name)
    except FormatError as exc:
        return exc.message + (f" at {exc.where}" if exc.where else "")
    except OSError as exc:
        return exc.strerror or str(exc)
    for key, value in materials.items():
        found.setdefault(key, value)
    return None


def load_materials(data: ObjData, path: Path, options, diag: Diagnostics):
    """Materials and textures of the `mtllib`s, by name; problems are warnings."""
    from .scenebuild_source import SourceTexture

    root = path.parent
    found: dict[str, MtlMaterial] = {}
    # each file is read once however often it is named: 5,000 `mtllib a.mtl` lines (65 KB) over a
    # 140 KB library parsed it 5,000 times, 105 s
    tried: dict[Path, str | None] = {}

    def load(name: str) -> str | None:
        """Read one .mtl into `found` (first definition of a name wins); why not, or None."""
        mtl_path, why = resolve_reference(name, root, root, options.allow_external)
        if mtl_path is None:
            return why
        if mtl_path not in tried:
            tried[mtl_path] = _read_library(mtl_path, found, diag)
        return tried[mtl_path]

    for name, line in data.mtllibs:
        why = load(name)
        # `mtllib a.mtl b.mtl` names several files; a single name may contain spaces
        parts = name.split() if why is not None and len(name.split()) > 1 else []
        failures = [(name, why)] if why is not None and not parts else []
        for part in parts:
            part_why = load(part)
            if part_why is not None:
                failures.append((part, part_why))
        for lib, reason in failures:
            diag.warn("HW-W-OBJ-MTL", f"material library '{lib}' not loaded ({reason}); "
                      "its materials become default grey", where=at_line(line, 1))
    textures: list = []
    texture_by_file: dict[Path, int] = {}
    sources = []
    for mtl in found.values():
        texture = None
        if mtl.diffuse_map:
            img_path, why = resolve_reference(mtl.diffuse_map, root, root, options.allow_external)
            if img_path is None:
                diag.warn("HW-W-OBJ-TEXTURE", f"material '{mtl.name}': texture "
                          f"'{mtl.diffuse_map}' not loaded: {why}")
            elif img_path in texture_by_file:
                texture = texture_by_file[img_path]
            else:
                try:
                    blob = img_path.read_bytes()
                except OSError as exc:
                    diag.warn("HW-W-OBJ-TEXTURE", f"material '{mtl.name}': texture "
                              f"'{mtl.diffuse_map}' not readable: {exc.strerror or exc}")
                else:
                    texture = texture_by_file[img_path] = len(textures)
                    textures.append(SourceTexture(name=img_path.name, data=blob,
                                                  mime_type=_mime(img_path), uri=mtl.diffuse_map))
        sources.append(_material_of(mtl, texture))
    return {m.name: i for i, m in enumerate(sources)}, sources, textures


def _mime(path: Path) -> str:
    return {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".bmp": "image/bmp",
            ".tga": "image/x-tga", ".gif": "image/gif"}.get(path.suffix.lower(), "")
