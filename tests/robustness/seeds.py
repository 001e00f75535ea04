"""Which inputs the sweep starts from, and the cases it makes of them.

Seeds are a deterministic sample of the project's fixtures, per file type of
every registered input format (the smallest one, plus seeded picks below a
size cap), and small plain meshes written here (the fixtures hold only one
3 MB PLY).  Knobs, for deeper local runs:

- ``HWTOOL_FUZZ_CASES`` (default 96): byte mutations per seed file; with a
  budget at least the file's size every truncation is tried.
- ``HWTOOL_FUZZ_FIXTURES`` (default 3): seed fixtures per file type.
- ``HWTOOL_FUZZ_MAX_BYTES`` (default 16 KiB): largest fixture picked.
- ``HWTOOL_FUZZ_SEED`` (default 1996): the random seed of every choice.
"""

from __future__ import annotations

import json
import os
import random
import re
import struct
from pathlib import Path

from hwtool import formats

from .harness import FIXTURES, Case
from .hostile import hostile
from .mutations import generic, sidecar

CASES = int(os.environ.get("HWTOOL_FUZZ_CASES", "96"))
PER_TYPE = int(os.environ.get("HWTOOL_FUZZ_FIXTURES", "3"))
MAX_BYTES = int(os.environ.get("HWTOOL_FUZZ_MAX_BYTES", str(16 << 10)))
SEED = int(os.environ.get("HWTOOL_FUZZ_SEED", "1996"))
SKIP_DIRS = {"fuzz"}


def _file_type(path: Path) -> str:
    """The sweep's grouping: the registered format, and for USD the flavour (.usda/.usdc/.usdz)."""
    fmt = formats.input_format(path).name
    if fmt == "usd":
        head = path.read_bytes()[:8]
        return "usdc" if head.startswith(b"PXR-USDC") else "usdz" if head.startswith(b"PK") else "usda"
    return fmt


def fixture_seeds() -> dict[str, list[Path]]:
    """file type -> the sampled fixture files (deterministic for a given seed and knobs)."""
    readable = set(formats.readable_extensions())
    by_type: dict[str, list[Path]] = {}
    for path in sorted(FIXTURES.rglob("*")):
        rel = path.relative_to(FIXTURES)
        if not path.is_file() or path.suffix.lower() not in readable or rel.parts[0] in SKIP_DIRS:
            continue
        by_type.setdefault(_file_type(path), []).append(path)
    rng = random.Random(SEED)
    picked = {}
    for kind, paths in sorted(by_type.items()):
        small = sorted((p for p in paths if p.stat().st_size <= MAX_BYTES), key=lambda p: (p.stat().st_size, p))
        if not small:
            continue
        chosen = [small[0]]
        rest = small[1:]
        rng.shuffle(rest)
        chosen += rest[:PER_TYPE - 1]
        picked[kind] = chosen
    return picked


# ---------------------------------------------------------------- generated plain meshes

CUBE_V = [(x, y, z) for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)]
CUBE_F = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
          (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def mesh_seeds() -> dict[str, bytes]:
    """Small valid .ply (ASCII with normals and colors, binary), .stl (ASCII, binary) and .off files."""
    header = ("ply\nformat {fmt} 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
              "{extra}element face 12\nproperty list uchar int vertex_indices\nend_header\n")
    extra = ("property float nx\nproperty float ny\nproperty float nz\n"
             "property uchar red\nproperty uchar green\nproperty uchar blue\n")
    rows = [f"{x:g} {y:g} {z:g} {x * .577:.3f} {y * .577:.3f} {z * .577:.3f} {int(x > 0) * 255} 128 {int(z > 0) * 255}"
            for x, y, z in CUBE_V]
    ply_ascii = header.format(fmt="ascii", extra=extra) + "\n".join(rows) + "\n" + "\n".join(
        f"3 {a} {b} {c}" for a, b, c in CUBE_F) + "\n"
    ply_binary = header.format(fmt="binary_little_endian", extra="").encode() + b"".join(
        struct.pack("<3f", *v) for v in CUBE_V) + b"".join(struct.pack("<B3i", 3, *f) for f in CUBE_F)
    facets = [(CUBE_V[a], CUBE_V[b], CUBE_V[c]) for a, b, c in CUBE_F]
    stl_ascii = "solid cube\n" + "".join(
        "facet normal 0 0 0\n outer loop\n" + "".join(f"  vertex {x:g} {y:g} {z:g}\n" for x, y, z in tri)
        + " endloop\nendfacet\n" for tri in facets) + "endsolid cube\n"
    stl_binary = b"binary cube".ljust(80, b" ") + struct.pack("<I", len(facets)) + b"".join(
        struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v) for v in tri) + b"\0\0" for tri in facets)
    off = "OFF\n8 12 0\n" + "".join(f"{x:g} {y:g} {z:g}\n" for x, y, z in CUBE_V) + "".join(
        f"3 {a} {b} {c}\n" for a, b, c in CUBE_F)
    return {"cube_ascii.ply": ply_ascii.encode(), "cube_binary.ply": ply_binary,
            "cube_ascii.stl": stl_ascii.encode(), "cube_binary.stl": stl_binary, "cube.off": off.encode()}


# ---------------------------------------------------------------- cases

def _sidecars(main: Path) -> list[str]:
    """Files next to `main` that it names (glTF buffers and images, OBJ mtllib), relative paths."""
    names: list[str] = []
    try:
        if main.suffix == ".gltf":
            doc = json.loads(main.read_text("utf-8"))
            names = [item.get("uri", "") for key in ("buffers", "images") for item in doc.get(key, [])]
        elif main.suffix == ".obj":
            names = [n for m in re.finditer(r"(?m)^mtllib\s+(.+?)\s*$", main.read_text("utf-8", "replace"))
                     for n in m.group(1).split()]
    except (ValueError, OSError):
        return []
    return [n for n in dict.fromkeys(names)
            if n and not n.startswith("data:") and (main.parent / n).is_file()][:2]


def _rng(*parts: str) -> random.Random:
    return random.Random(f"{SEED}:" + ":".join(parts))


def cases_for_file(kind: str, name: str, data: bytes, fixture: Path | None, target: str | None = None,
                   budget: int = CASES) -> list[Case]:
    """Identity, byte mutations and hostile edits of one file (main file, or a sidecar of it)."""
    suffix = Path(target or name).suffix.lower()
    rng = _rng(kind, name, target or "")
    if target is None or target == name:
        mutations = [("as is", data)] + generic(data, rng, budget) + hostile(suffix, data, rng)
    else:
        mutations = sidecar(data, rng, budget) + (hostile(suffix, data, rng) if suffix == ".mtl" else [])
    where = f"{name}" if target in (None, name) else f"{name} via {target}"
    return [Case(id=f"{kind}:{where}:{label}", format=kind, data=mutated, name=name, fixture=fixture,
                 target=target or name) for label, mutated in mutations]


def uniform_cases(kind: str, extension: str, magics: tuple[bytes, ...]) -> list[Case]:
    """The same broken inputs for every format: empty, one byte, garbage (after the magic too),
    and a directory, a device or a pipe named like an input."""
    rng = _rng(kind, "uniform")
    name = f"broken{extension}"
    out = [Case(f"{kind}:{name}:empty", kind, b"", name),
           Case(f"{kind}:{name}:one byte", kind, b"\x00", name),
           Case(f"{kind}:{name}:text garbage", kind, b"lorem ipsum { [ ( \"\n" * 3, name),
           Case(f"{kind}:{name}:binary garbage", kind, bytes(rng.randrange(256) for _ in range(512)), name),
           Case(f"{kind}:{name}:directory", kind, None, name, special="directory"),
           Case(f"{kind}:{name}:symlink to /dev/zero", kind, None, name, special="device"),
           Case(f"{kind}:{name}:fifo", kind, None, name, special="fifo")]
    for magic in magics:
        for label, tail in (("zeros", bytes(64)), ("ones", b"\xff" * 64),
                            ("garbage", bytes(rng.randrange(256) for _ in range(256)))):
            out.append(Case(f"{kind}:{name}:magic {magic!r} + {label}", kind, magic + tail, name))
    return out


def _magics(kind: str) -> tuple[bytes, ...]:
    names = {"usda": "usd", "usdc": "usd", "usdz": "usd"}
    fmt = next(f for f in formats.FORMATS if f.name == names.get(kind, kind))
    wanted = {"usda": (b"#usda 1.0\n",), "usdc": (b"PXR-USDC",), "usdz": (b"PK\x03\x04",)}
    return wanted.get(kind, fmt.magic)


def all_cases() -> dict[str, list[Case]]:
    """file type -> every case of the sweep for it."""
    out: dict[str, list[Case]] = {}
    for kind, paths in fixture_seeds().items():
        cases = []
        for path in paths:
            data = path.read_bytes()
            cases += cases_for_file(kind, path.name, data, path)
            for side in _sidecars(path):
                cases += cases_for_file(kind, path.name, (path.parent / side).read_bytes(), path, side,
                                        budget=CASES // 2)
        extension = paths[0].suffix.lower()
        cases += uniform_cases(kind, extension, _magics(kind))
        out[kind] = cases
    mesh = out.setdefault("mesh", [])
    for name, data in mesh_seeds().items():
        mesh += cases_for_file("mesh", name, data, None)
    for extension in (".stl", ".off"):
        mesh += uniform_cases("mesh", extension, (b"solid ",) if extension == ".stl" else (b"OFF\n",))
    return out
