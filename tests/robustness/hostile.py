"""Format-aware hostile edits: the inputs byte noise rarely produces.

Huge declared counts and lengths, indices far out of range or past the
start, NaN and infinite coordinates, absurd face sizes, cycles, deep nesting,
references to devices and to files outside the folder, garbage with a valid
magic.  `hostile(format, name, data, rng)` yields ``(label, bytes)`` for the
main file of a fixture of that format.
"""

from __future__ import annotations

import copy
import json
import random
import re
import struct
import zlib
from typing import Iterator

from .mutations import Mutation, generic

HUGE = (2**31 - 1, 2**32, 2**53, -1)
DEEP = 5_000


# ---------------------------------------------------------------- glTF / GLB

def _gltf_edits(doc: dict) -> Iterator[tuple[str, object]]:
    """(label, edited document or raw JSON text) pairs for one glTF document."""

    def edit(label, fn):
        d = copy.deepcopy(doc)
        try:
            fn(d)
        except (KeyError, IndexError, TypeError):
            return None             # the fixture lacks what this edit needs
        return label, d

    def setter(path, value):
        def fn(d):
            target = d
            for key in path[:-1]:
                target = target[key]
            target[path[-1]] = value
        return fn

    edits = []
    for i, _ in enumerate(doc.get("accessors", [])[:2]):
        for v in HUGE:
            edits.append(edit(f"accessors[{i}].count={v}", setter(["accessors", i, "count"], v)))
        edits.append(edit(f"accessors[{i}].byteOffset=2**40", setter(["accessors", i, "byteOffset"], 2**40)))
        edits.append(edit(f"accessors[{i}].componentType=9999", setter(["accessors", i, "componentType"], 9999)))
        edits.append(edit(f"accessors[{i}].type=MAT9", setter(["accessors", i, "type"], "MAT9")))
        edits.append(edit(f"accessors[{i}].bufferView=10**6", setter(["accessors", i, "bufferView"], 10**6)))
        edits.append(edit(f"accessors[{i}].max=[nan]", setter(["accessors", i, "max"], [float("nan")] * 3)))
        edits.append(edit(f"accessors[{i}].sparse.count=2**31", setter(
            ["accessors", i, "sparse"], {"count": 2**31, "indices": {"bufferView": 0, "componentType": 5125},
                                         "values": {"bufferView": 0}})))
    for i, _ in enumerate(doc.get("bufferViews", [])[:2]):
        for key, value in (("byteLength", 2**40), ("byteOffset", 2**40), ("byteStride", 252),
                           ("byteStride", 1), ("byteLength", 0), ("buffer", 99)):
            edits.append(edit(f"bufferViews[{i}].{key}={value}", setter(["bufferViews", i, key], value)))
    for i, buf in enumerate(doc.get("buffers", [])[:1]):
        edits.append(edit("buffers[0].byteLength=2**40", setter(["buffers", i, "byteLength"], 2**40)))
        for uri in ("data:application/octet-stream;base64,@@@@", "/dev/zero", "../../../../../etc/passwd",
                    "http://example.invalid/x.bin", "missing.bin", ".", "", "%2e%2e/%2e%2e/x.bin"):
            edits.append(edit(f"buffers[0].uri={uri!r}", setter(["buffers", i, "uri"], uri)))
    for i, _ in enumerate(doc.get("images", [])[:1]):
        for uri in ("/dev/zero", "../../../../../etc/passwd", "."):
            edits.append(edit(f"images[0].uri={uri!r}", setter(["images", i, "uri"], uri)))
    meshes = doc.get("meshes", [])
    if meshes:
        prim = ["meshes", 0, "primitives", 0]
        edits.append(edit("primitive.indices=10**6", setter(prim + ["indices"], 10**6)))
        edits.append(edit("primitive.POSITION=-1", setter(prim + ["attributes", "POSITION"], -1)))
        edits.append(edit("primitive.mode=99", setter(prim + ["mode"], 99)))
        edits.append(edit("primitive.material=10**6", setter(prim + ["material"], 10**6)))
        edits.append(edit("primitive.attributes={}", setter(prim + ["attributes"], {})))
        edits.append(edit("meshes[0].primitives=[]", setter(["meshes", 0, "primitives"], [])))
    nodes = doc.get("nodes", [])
    if nodes:
        edits.append(edit("nodes[0].children=[0]", setter(["nodes", 0, "children"], [0])))
        last = len(nodes) - 1
        edits.append(edit(f"nodes[{last}].children=[0] (cycle)", setter(["nodes", last, "children"], [0])))
        edits.append(edit("nodes[0].mesh=10**9", setter(["nodes", 0, "mesh"], 10**9)))
        edits.append(edit("nodes[0].children=[-1]", setter(["nodes", 0, "children"], [-1])))
        for key, value in (("translation", [float("nan"), float("inf"), 1e308]),
                           ("rotation", [0.0, 0.0, 0.0, 0.0]), ("scale", [0.0, 0.0, 0.0]),
                           ("scale", [1e308, -1e308, 1e-320]), ("matrix", [float("nan")] * 16),
                           ("matrix", [0.0] * 16), ("rotation", [1e308, 1e308, 0.0, 0.0])):
            edits.append(edit(f"nodes[0].{key}={value[:3]}...", setter(["nodes", 0, key], value)))
    edits.append(edit("scene=10**9", setter(["scene"], 10**9)))
    if doc.get("scenes"):
        edits.append(edit("scenes[0].nodes=[10**9]", setter(["scenes", 0, "nodes"], [10**9])))
    for i, _ in enumerate(doc.get("animations", [])[:1]):
        edits.append(edit("samplers[0].input=10**6", setter(["animations", i, "samplers", 0, "input"], 10**6)))
        edits.append(edit("samplers[0].interpolation=BOGUS",
                          setter(["animations", i, "samplers", 0, "interpolation"], "BOGUS")))
        edits.append(edit("channels[0].target.node=10**9",
                          setter(["animations", i, "channels", 0, "target", "node"], 10**9)))
        edits.append(edit("channels[0].sampler=-1", setter(["animations", i, "channels", 0, "sampler"], -1)))
    edits.append(edit("extensionsRequired=[KHR_bogus]", setter(["extensionsRequired"], ["KHR_bogus"])))
    edits.append(edit("no asset", lambda d: d.pop("asset")))
    edits.append(edit("asset.version=3.0", setter(["asset", "version"], "3.0")))

    def chain(d):  # a DEEP-long parent chain of empty nodes under the first scene
        base = len(d.setdefault("nodes", []))
        d["nodes"] += [{"children": [base + k + 1]} for k in range(DEEP - 1)] + [{}]
        d.setdefault("scenes", [{"nodes": []}])[0].setdefault("nodes", []).append(base)
    edits.append(edit(f"{DEEP}-deep node chain", chain))

    def shared_child(d):  # one node under two parents (glTF forbids it)
        d["nodes"] += [{"children": [len(d["nodes"]) + 2]}, {"children": [len(d["nodes"]) + 2]}, {}]
    edits.append(edit("node under two parents", shared_child))
    yield from (e for e in edits if e is not None)
    yield "top level is a list", []
    yield "top level is a number", 5
    yield "nested extras", "{" + json.dumps(doc)[1:-1] + ', "extras": ' + "[" * DEEP + "]" * DEEP + "}"
    yield "number 1e400", json.dumps(doc).replace("1.0", "1e400", 3)


def _json_bytes(value) -> bytes:
    return value.encode() if isinstance(value, str) else json.dumps(value).encode()


def _glb(json_bytes: bytes, bin_chunk: bytes | None) -> bytes:
    json_bytes += b" " * (-len(json_bytes) % 4)
    chunks = struct.pack("<II", len(json_bytes), 0x4E4F534A) + json_bytes
    if bin_chunk is not None:
        chunks += struct.pack("<II", len(bin_chunk), 0x004E4942) + bin_chunk
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def _split_glb(data: bytes) -> tuple[dict, bytes | None]:
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + json_len])
    rest = data[20 + json_len:]
    bin_chunk = rest[8:8 + struct.unpack_from("<I", rest, 0)[0]] if len(rest) >= 8 else None
    return doc, bin_chunk


def gltf(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    doc = json.loads(data)
    for label, edited in _gltf_edits(doc):
        yield label, _json_bytes(edited)
    yield "json cut mid-string", data[:data.find(b'"', 10) + 3]
    yield "json with a BOM and NUL", b"\xef\xbb\xbf" + data + b"\x00"
    yield "not utf-8", data.replace(b'"', b'\xff"', 1)


def glb(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    doc, bin_chunk = _split_glb(data)
    for label, edited in _gltf_edits(doc):
        yield label, _glb(_json_bytes(edited), bin_chunk)
    total = len(data)
    for label, at, value in (("length=2**32-1", 8, 0xFFFFFFFF), ("length=0", 8, 0),
                             ("length=file+1", 8, total + 1), ("version=1", 4, 1),
                             ("json chunk length=2**32-1", 12, 0xFFFFFFFF), ("json chunk length=0", 12, 0),
                             ("json chunk type=BIN", 16, 0x004E4942)):
        out = bytearray(data)
        struct.pack_into("<I", out, at, value)
        yield f"glb {label}", bytes(out)
    if bin_chunk is not None:
        yield "bin chunk cut short", _glb(_json_bytes(doc), bin_chunk[: len(bin_chunk) // 2])
        yield "bin chunk empty", _glb(_json_bytes(doc), b"")
    yield "magic and garbage", b"glTF" + bytes(rng.randrange(256) for _ in range(200))
    yield "magic and zeros", b"glTF" + bytes(60)


# ---------------------------------------------------------------- OBJ / MTL

OBJ_LINES = [
    "f 1 2 99999999", "f -99999999 1 2", "f 0 1 2", "f 1 2", "f", "f 1/99999999/1 2/1/1 3/1/1",
    "f 1//99999999 2//1 3//1", "f 1/a/ 2 3", "f 1/2/3/4 2 3", "f 1 2 3.5", "f 99999999999999999999 1 2",
    "v nan nan nan", "v inf -inf 0", "v 1e400 0 0", "v 1", "v", "v 1 2 3 nan 0 0", "vt nan inf",
    "vn 1e400 0 0", "vn 0 0 0", "l 1 99999999", "l -99999999 1", "p -99999999", "p 0",
    "mtllib /dev/zero", "mtllib ../../../../../etc/passwd", "mtllib .", "usemtl " + "x" * 100_000,
    "o \udcff\udcfe", "s 99999999999999999999", "f 1 2 \\", "\x00" * 64, "g " + "a " * 50_000,
]


def obj(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    text = data.decode("utf-8", "surrogateescape")
    for line in OBJ_LINES:
        yield f"obj append {line[:40]!r}", (text + "\n" + line + "\n").encode("utf-8", "surrogateescape")
    nv = max(3, text.count("\nv "))
    yield "face with 200000 corners", (text + "\nf " + " ".join(str(1 + k % nv) for k in range(200_000))
                                       + "\n").encode("utf-8", "surrogateescape")
    yield "one line of 2 MB", (text + "\nv " + "1 " * 1_000_000 + "\n").encode("utf-8", "surrogateescape")
    yield "every index negated", re.sub(r"(?m)^f ", "f -", text).encode("utf-8", "surrogateescape")
    yield "every number nan", re.sub(r"-?\d+\.\d+", "nan", text).encode("utf-8", "surrogateescape")
    yield "utf-16 without BOM", text.encode("utf-16-le", "surrogatepass")[:20_000]


MTL_LINES = ["Kd nan nan nan", "d inf", "Ns -1e400", "Tr 1e999", "map_Kd /dev/zero",
             "map_Kd ../../../../../etc/passwd", "map_Kd .", "newmtl", "Ka 1", "map_Kd -s 1e999 x.png",
             "newmtl " + "m" * 100_000, "\xff\xfe\x00"]


def mtl(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    text = data.decode("utf-8", "surrogateescape")
    for line in MTL_LINES:
        yield f"mtl append {line[:40]!r}", (text + "\n" + line + "\n").encode("utf-8", "surrogateescape")


# ---------------------------------------------------------------- USD text

USD_MESH = ('def Mesh "fuzz_mesh" {{\n    int[] faceVertexCounts = {counts}\n'
            '    int[] faceVertexIndices = {indices}\n    point3f[] points = {points}\n}}\n')
GOOD_POINTS = "[(0, 0, 0), (1, 0, 0), (0, 1, 0)]"
USD_APPENDS = [
    ("faceVertexCounts=[1000000000]", USD_MESH.format(counts="[1000000000]", indices="[0, 1, 2]",
                                                      points=GOOD_POINTS)),
    ("faceVertexCounts=[-3]", USD_MESH.format(counts="[-3]", indices="[0, 1, 2]", points=GOOD_POINTS)),
    ("faceVertexCounts=[0, 3]", USD_MESH.format(counts="[0, 3]", indices="[0, 1, 2]", points=GOOD_POINTS)),
    ("faceVertexCounts=[3, 3]", USD_MESH.format(counts="[3, 3]", indices="[0, 1, 2]", points=GOOD_POINTS)),
    ("faceVertexIndices out of range", USD_MESH.format(counts="[3]", indices="[0, 1, 99999999]",
                                                       points=GOOD_POINTS)),
    ("faceVertexIndices negative", USD_MESH.format(counts="[3]", indices="[-1, -2, -2147483648]",
                                                   points=GOOD_POINTS)),
    ("points nan/inf", USD_MESH.format(counts="[3]", indices="[0, 1, 2]",
                                       points="[(nan, inf, -inf), (1, 0, 0), (0, 1, 0)]")),
    ("points 1e308", USD_MESH.format(counts="[3]", indices="[0, 1, 2]",
                                     points="[(1e308, -1e308, 0), (1, 0, 0), (0, 1, 0)]")),
    ("face of 100000 corners", USD_MESH.format(counts="[100000]", indices="[" + ", ".join(
        str(k % 3) for k in range(100_000)) + "]", points=GOOD_POINTS)),
    ("xformOp scale 0", 'def Xform "fz" {\n    double3 xformOp:scale = (0, 0, 0)\n'
                        '    uniform token[] xformOpOrder = ["xformOp:scale"]\n'
     + USD_MESH.format(counts="[3]", indices="[0, 1, 2]", points=GOOD_POINTS) + "}\n"),
    ("xformOp matrix nan", 'def Xform "fz" {\n    matrix4d xformOp:transform = ((nan, 0, 0, 0), '
                           '(0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, inf))\n'
                           '    uniform token[] xformOpOrder = ["xformOp:transform"]\n'
     + USD_MESH.format(counts="[3]", indices="[0, 1, 2]", points=GOOD_POINTS) + "}\n"),
    ("xformOpOrder names a missing op", 'def Xform "fz" {\n    uniform token[] xformOpOrder = '
                                        '["xformOp:translate"]\n}\n'),
    ("time samples at nan/inf", 'def Xform "fz" {\n    double3 xformOp:translate.timeSamples = '
                                '{ -1e308: (0, 0, 0), 1e308: (1, 1, 1) }\n'
                                '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'),
    ("reference to /dev/zero", 'def "fz" (references = @/dev/zero@) {}\n'),
    ("reference outside the folder", 'def "fz" (references = @../../../../../etc/hosts@) {}\n'),
    ("payload to itself", 'def "fz" (payload = @./self_missing.usda@) {}\n'),
    ("PointInstancer indices out of range", 'def PointInstancer "pi" {\n    int[] protoIndices = [0, 7, -1]\n'
                                            '    point3f[] positions = [(0, 0, 0)]\n    rel prototypes = </nowhere>\n}\n'),
    (f"{DEEP // 10}-deep prims", "".join(f'def Xform "x{k}" {{\n' for k in range(DEEP // 10))
     + "}\n" * (DEEP // 10)),
]
USD_GARBAGE = ["{", "}", "(", ")", "def", "@", '"', "[", "=", "\x00", "\xff", "over", "</>"]


def _layer_metadata(text: str, key: str, value: str) -> str:
    """The layer with `key = value` in its metadata (replaced, or added)."""
    m = re.search(rf"(?m)^\s*{key}\s*=.*$", text)
    if m:
        return text[:m.start()] + f"    {key} = {value}" + text[m.end():]
    first, _, rest = text.partition("\n")
    if rest.lstrip().startswith("("):
        return first + "\n" + rest.replace("(", f"(\n    {key} = {value}\n", 1)
    return f"{first}\n(\n    {key} = {value}\n)\n{rest}"


def usda(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    text = data.decode("utf-8", "surrogateescape")
    for label, block in USD_APPENDS:
        yield f"usda append {label}", (text + "\n" + block).encode("utf-8", "surrogateescape")
    for key, values in (("metersPerUnit", ("0", "-1", "nan", "inf", "1e308")),
                        ("upAxis", ('"W"', '""', "5")),
                        ("timeCodesPerSecond", ("0", "-24", "nan", "1e-300"))):
        for value in values:
            yield f"usda {key}={value}", _layer_metadata(text, key, value).encode("utf-8", "surrogateescape")
    for k in range(12):
        at = rng.randrange(len(text) + 1)
        token = rng.choice(USD_GARBAGE)
        yield f"usda insert {token!r}@{at}", (text[:at] + token + text[at:]).encode("utf-8", "surrogateescape")
    numbers = list(re.finditer(r"-?\d+(\.\d+)?", text))
    for k in range(min(8, len(numbers))):
        m = rng.choice(numbers)
        value = rng.choice(["nan", "inf", "-inf", "99999999999", "-2147483649", "1e999"])
        yield (f"usda number@{m.start()}={value}",
               (text[:m.start()] + value + text[m.end():]).encode("utf-8", "surrogateescape"))


# ---------------------------------------------------------------- plain meshes

def _header_count(text: str, element: str, value) -> str:
    return re.sub(rf"element {element} \d+", f"element {element} {value}", text, count=1)


def ply(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    head, sep, body = data.partition(b"end_header")
    text = head.decode("latin-1")
    for element in ("vertex", "face"):
        for value in (4294967295, 2147483647, -1, 0, 10**12):
            yield (f"ply element {element} {value}",
                   _header_count(text, element, value).encode("latin-1") + sep + body)
    yield "ply format version 9", text.replace(" 1.0", " 9.0", 1).encode("latin-1") + sep + body
    yield "ply list count uint", re.sub(r"property list uchar", "property list uint", text).encode(
        "latin-1") + sep + body
    yield "ply unknown property type", text.replace("property float", "property float128", 1).encode(
        "latin-1") + sep + body
    if b"ascii" in head:
        lines = body.decode("latin-1").split("\n")
        faces = [i for i, ln in enumerate(lines) if ln.startswith("3 ")]
        for label, line in (("face of 255 corners", "255 0 1 2"), ("face index 99999999", "3 0 1 99999999"),
                            ("face index -1", "3 -1 0 1"), ("face count -3", "-3 0 1 2")):
            if faces:
                edited = list(lines)
                edited[faces[0]] = line
                yield f"ply {label}", head + sep + "\n".join(edited).encode("latin-1")
        yield "ply vertex nan", head + sep + re.sub(r"-?\d+\.\d+", "nan", body.decode("latin-1"), count=3
                                                    ).encode("latin-1")
    else:
        out = bytearray(data)
        n = len(head) + len(sep) + 1
        out[-13:-12] = b"\xff"          # a face's corner count (uchar) -> 255
        yield "ply binary face of 255 corners", bytes(out)
        out = bytearray(data)
        struct.pack_into("<i" if b"little" in head else ">i", out, len(out) - 4, 2**31 - 1)
        yield "ply binary index 2**31-1", bytes(out)
        out = bytearray(data)
        struct.pack_into("<f" if b"little" in head else ">f", out, n, float("nan"))
        yield "ply binary vertex nan", bytes(out)


def stl(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    if data.startswith(b"solid"):
        text = data.decode("latin-1")
        yield "stl ascii vertex nan", text.replace("vertex ", "vertex nan ", 1).encode("latin-1")
        yield "stl ascii vertex 1e400", re.sub(r"vertex (\S+)", "vertex 1e400", text, count=1).encode("latin-1")
        yield "stl ascii no endsolid", text.rsplit("endsolid", 1)[0].encode("latin-1")
        yield "stl ascii facet without vertices", re.sub(r"outer loop.*?endloop", "outer loop endloop", text,
                                                         count=1, flags=re.S).encode("latin-1")
    else:
        for value in (0xFFFFFFFF, 0x7FFFFFFF, 0):
            out = bytearray(data)
            struct.pack_into("<I", out, 80, value)
            yield f"stl binary count {value:#x}", bytes(out)
        out = bytearray(data)
        struct.pack_into("<f", out, 84 + 12, float("nan"))
        yield "stl binary vertex nan", bytes(out)
        yield "stl binary header only", data[:84]
        yield "stl binary 'solid' header", b"solid" + data[5:]


def off(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    text = data.decode("latin-1")
    lines = text.split("\n")
    for label, counts in (("huge vertex count", "999999999 1 0"), ("huge face count", "8 999999999 0"),
                          ("negative counts", "-8 -1 0"), ("counts only", "8")):
        edited = list(lines)
        edited[1] = counts
        yield f"off {label}", "\n".join(edited).encode("latin-1")
    faces = [i for i, ln in enumerate(lines) if re.match(r"^[34] ", ln)]
    for label, line in (("face of 99999 corners", "99999 0 1 2"), ("face index 99999999", "3 0 1 99999999"),
                        ("face index -1", "3 -1 0 1")):
        edited = list(lines)
        if faces:
            edited[faces[0]] = line
            yield f"off {label}", "\n".join(edited).encode("latin-1")
    yield "off vertex nan", re.sub(r"-?\d+\.\d+", "nan", text, count=2).encode("latin-1")


# ---------------------------------------------------------------- HoloWeb and .cg

def _crc_framed(body: bytes) -> bytes:
    return body + struct.pack(">I", zlib.crc32(body))


def hwb(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    """Byte mutations of the body with the CRC-32 recomputed, so they reach the record parser."""
    for label, body in generic(data[:-4], rng, 60):
        yield f"crc-fixed {label}", _crc_framed(body)
    yield "magic and garbage", _crc_framed(b"HWB\x00" + bytes(rng.randrange(256) for _ in range(96)))


def hwt(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    text = data.decode("utf-8")
    numbers = list(re.finditer(r"(?<![\w.])-?\d+(\.\d+)?(e-?\d+)?", text))
    for k in range(min(16, len(numbers))):
        m = numbers[rng.randrange(len(numbers))]
        value = rng.choice(["nan", "inf", "1e999", "-0", "99999999999999999999", "0x", "1e-400"])
        yield f"hwt number@{m.start()}={value}", (text[:m.start()] + value + text[m.end():]).encode()
    yield "hwt deep nesting", (text + "Group {\n" * DEEP + "}\n" * DEEP).encode()
    yield "hwt hex of odd length", (text + "Geom { geometry { data hex { 0 } } }\n").encode()
    yield "hwt string of 1 MB", (text + 'Group "' + "x" * (1 << 20) + '" {}\n').encode()
    yield "hwt NUL", text.replace("{", "{\x00", 1).encode()


def cg(data: bytes, rng: random.Random) -> Iterator[Mutation]:
    for label, at, fmt, value in (("object count 2**31-1", 16, ">i", 2**31 - 1), ("object count -1", 16, ">i", -1),
                                  ("directory at 2**62", 24, ">q", 2**62), ("directory at -8", 24, ">q", -8),
                                  ("version 99", 4, ">i", 99), ("first size 2**31-1", 32, ">i", 2**31 - 1),
                                  ("first size -1", 32, ">i", -1), ("first descriptor 0", 36, ">i", 0),
                                  ("first descriptor -1", 36, ">i", -1)):
        out = bytearray(data)
        if at + struct.calcsize(fmt) <= len(out):
            struct.pack_into(fmt, out, at, value)
            yield f"cg {label}", bytes(out)
    yield "magic and garbage", b"\xba\xdd\xfa\xb4" + bytes(rng.randrange(256) for _ in range(120))
    yield "magic and zeros", b"\xba\xdd\xfa\xb4" + bytes(60)


BY_SUFFIX = {".gltf": gltf, ".glb": glb, ".obj": obj, ".mtl": mtl, ".usda": usda, ".ply": ply, ".stl": stl,
             ".off": off, ".hwb": hwb, ".hwt": hwt, ".cg": cg}


def hostile(suffix: str, data: bytes, rng: random.Random) -> list[Mutation]:
    """Format-aware edits of a file with this suffix (nothing for formats without any)."""
    maker = BY_SUFFIX.get(suffix)
    if maker is None and data.startswith(b"#usda"):
        maker = usda
    return list(maker(data, rng)) if maker else []
