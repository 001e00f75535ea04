"""Differential test against Java 3D's decoder: random valid streams (every command
kind, bundled and standalone normals/colors, references, wraps) decode identically.

Live: runs the harness once on a multi-object .cg; skips when Java 3D is absent.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from hwtool.compress.cgfile import build_cg
from hwtool.compress.decoder import decode_bytes
from hwtool.errors import FormatError
from hwtool.model import BufferType, CompressedGeometry, DataPresent

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"
_spec = importlib.util.spec_from_file_location("make_goldens", CG / "make_goldens.py")
GEN = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(GEN)

TABLES = ["table position tag=0 rel len=5 shift=0", "table position tag=10 rel len=9 shift=2",
          "table position tag=11 abs len=16 shift=0",
          "table normal tag=0 rel len=3 shift=0", "table normal tag=1 abs len=6 shift=0",
          "table color tag=0 rel len=5 shift=0", "table color tag=1 abs len=16 shift=0"]


ALT_TABLES = ["table position tag=- rel len=12 shift=3", "table normal tag=- abs len=6 shift=2",
              "table color tag=- rel len=8 shift=0"]
# subcommands shorter than 6 bits (rep/mbp or ignored bits in the header); no short RGBA
# colors: Java 3D's decoder drops their alpha (docs/compressed-geometry-notes.md)
SHORT_TABLES = ["table position tag=- rel len=1 shift=0", "table normal tag=- rel len=2 shift=0",
                "table color tag=0 rel len=1 shift=0", "table color tag=1 rel len=8 shift=0"]
TABLE_SETS = [TABLES, ALT_TABLES, SHORT_TABLES]


def random_listing(rng: np.random.Generator):
    """A random listing; state and tables may change mid-stream."""
    st = {"bnv": int(rng.integers(2)), "bcv": int(rng.integers(2))}
    st["cap"] = int(st["bcv"] and rng.integers(2))
    mode = [0]              # which TABLE_SETS entry is in force
    lines = [f"state bnv={st['bnv']} bcv={st['bcv']} cap={st['cap']} rnt=0 rct=0 tex=0", *TABLES]
    seen = {"bnv": st["bnv"], "bcv": st["bcv"], "cap": st["cap"]}
    pushes = 0

    def normal():
        if mode[0] == 1:
            return f"normal tag=- sex={rng.integers(6)} oct={rng.integers(8)} uv={4 * rng.integers(8)},{4 * rng.integers(8)}"
        if mode[0] == 2:
            spare = f" spare={rng.integers(4):02b}"
            return f"normal tag=- duv={rng.integers(-2, 2)},{rng.integers(-2, 2)}" + spare
        if rng.random() < 0.5:
            return f"normal tag=0 duv={rng.integers(-4, 4)},{rng.integers(-4, 4)}"
        if rng.random() < 0.2:
            return f"normal tag=1 sex={rng.integers(6, 8)} oct={rng.integers(8)} uv=0,0"
        u = int(rng.integers(0, 64))           # 6-bit absolute u, v: 0..63 with u + v <= 64
        return f"normal tag=1 sex={rng.integers(6)} oct={rng.integers(8)} uv={u},{rng.integers(0, min(64, 65 - u))}"

    def color():
        k = 4 if st["cap"] else 3
        if mode[0] == 1:
            return "color tag=- d=" + ",".join(str(rng.integers(-128, 128)) for _ in range(k))
        if mode[0] == 2:
            if k == 3 and rng.random() < 0.7:
                return "color tag=0 d=" + ",".join(str(rng.integers(-1, 1)) for _ in range(k)) + \
                    f" spare={rng.integers(4):02b}"
            return "color tag=1 d=" + ",".join(str(rng.integers(-128, 128)) for _ in range(k))
        if rng.random() < 0.5:
            return "color tag=0 d=" + ",".join(str(rng.integers(-16, 16)) for _ in range(k))
        return "color tag=1 abs=" + ",".join(str(rng.integers(0, 32768)) for _ in range(k))

    def position(rep, mbp):
        if mode[0] == 1:
            return f"vertex tag=- rep={rep} mbp={mbp} d=" + ",".join(str(8 * rng.integers(-256, 256)) for _ in range(3))
        if mode[0] == 2:
            return f"vertex tag=- rep={rep} mbp={mbp} d=" + ",".join(str(rng.integers(-1, 1)) for _ in range(3))
        kind = rng.integers(3)
        if kind == 0:
            return f"vertex tag=11 rep={rep} mbp={mbp} abs=" + ",".join(str(rng.integers(-32768, 32768)) for _ in range(3))
        if kind == 1:
            return f"vertex tag=0 rep={rep} mbp={mbp} d=" + ",".join(str(rng.integers(-16, 16)) for _ in range(3))
        return f"vertex tag=10 rep={rep} mbp={mbp} d=" + ",".join(str(4 * rng.integers(-64, 64)) for _ in range(3))

    for _ in range(int(rng.integers(1, 6))):
        if rng.random() < 0.25:                        # change the state between strips
            st = {"bnv": int(rng.integers(2)), "bcv": int(rng.integers(2))}
            st["cap"] = int(st["bcv"] and rng.integers(2))
            for k in st:
                seen[k] |= st[k]
            lines.append(f"state bnv={st['bnv']} bcv={st['bcv']} cap={st['cap']} rnt=0 rct=0 tex=0")
        if rng.random() < 0.25:                        # redefine the tables
            mode[0] = int(rng.integers(3))
            lines.extend(TABLE_SETS[mode[0]])
        for i in range(int(rng.integers(3, 8))):
            if i == 0:
                rep = int(rng.integers(2))          # a restart
            elif i < 3:
                rep = int(rng.integers(4))          # ignored after a restart: any code
            else:
                rep = int(rng.integers(2, 4))
            if pushes and rng.random() < 0.3:
                if rng.random() < 0.3:
                    lines.append(normal() if rng.random() < 0.5 else color())
                lines.append(f"ref {rng.integers(min(pushes, 16))} rep={rep}")
                continue
            mbp = int(rng.random() < 0.8)
            pushes += mbp
            text = position(rep, mbp)
            if st["bnv"]:
                text += " + " + normal()
            if st["bcv"]:
                text += " + " + color()
            lines.append(text)
            extra = rng.random()
            if extra < 0.05:
                lines.append(["eos", "skip8 0x5a", "pass 0xabcdef 0x01234567", "reserved 0x0c", "nop 9 fill=100000001"]
                             [int(rng.integers(5))])
            elif extra < 0.08 and not st["bnv"]:
                lines.append(normal())
    present = (DataPresent.NORMALS if seen["bnv"] else 0) | (DataPresent.COLORS if seen["bcv"] else 0) | \
              (DataPresent.ALPHA if seen["cap"] else 0)
    return lines, DataPresent(present)


def valid_streams(count: int, seed: int = 1996):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        lines, present = random_listing(rng)
        data = GEN.assemble_padded(lines)
        try:
            decode_bytes(data)
        except FormatError:
            continue            # e.g. a relative normal that leaves the patch: not a valid stream
        buffer_type = BufferType.TRIANGLE if rng.random() < 0.7 else BufferType(int(rng.integers(2)))
        try:
            decode_bytes(data, buffer_type)
        except FormatError:
            continue
        out.append(CompressedGeometry(buffer_type=buffer_type, data=data, data_present=present))
    return out


def test_generated_streams_are_valid_and_varied():
    streams = valid_streams(30)
    kinds = set()
    for cg in streams:
        d = decode_bytes(cg.data, events=True)
        kinds |= {e.kind for e in d.events}
    assert kinds == {"vertex", "ref"}
    assert {int(cg.buffer_type) for cg in streams} == {0, 1, 2}


def _split_objects(text: str) -> list[str]:
    parts, current = [], None
    for line in text.splitlines():
        if line.startswith("# object "):
            current = []
            parts.append(current)
        if current is not None:
            current.append(line)
    return ["\n".join(p) for p in parts]


def test_live_java3d_decodes_random_streams_like_hwtool(java3d, tmp_path):
    streams = valid_streams(120)
    path = tmp_path / "random.cg"
    path.write_bytes(build_cg(streams))
    obj, vlog = tmp_path / "random.obj", tmp_path / "random.vlog"
    java3d("decompress", path, obj, "--fixed", "--vertex-log", vlog)
    logs = _split_objects(vlog.read_text())
    objs = _split_objects("\n".join(line for line in obj.read_text().splitlines()
                                    if not line.startswith("# object") or " header " in line))
    assert len(logs) == len(objs) == len(streams)
    crosschecked = 0
    for k, (cg, log, body) in enumerate(zip(streams, logs, objs)):
        info = next(line for line in body.splitlines() if line.startswith("# decoded_vertices"))
        has_n, has_c, alpha = " normals true" in info, " colors true" in info, " alpha" in info
        # the harness's decode-order triangles are Java 3D's own strip conversion
        assert "MISMATCH" not in info, f"object {k}: {info}"
        crosschecked += "crosscheck ok" in info
        rows = [line.split() for line in log.splitlines() if line and not line.startswith("#")]
        ncolor = (4 if alpha else 3) if has_c else 0
        golden = GEN.split_vertex_rows(rows, has_n, ncolor)
        d = decode_bytes(cg.data, cg.buffer_type)
        order = d.vertex_order
        np.testing.assert_array_equal(d.replacement_codes, golden["codes"], err_msg=f"object {k}")
        np.testing.assert_array_equal(d.positions_fixed[order], golden["pos"], err_msg=f"object {k}")
        if has_n:
            np.testing.assert_array_equal(d.normals[order].astype(np.float32), golden["normals"], err_msg=f"object {k}")
        if has_c:
            np.testing.assert_array_equal(d.colors_fixed[order][:, :ncolor], golden["colors"], err_msg=f"object {k}")
        verts = np.array([line.split()[1:4] for line in body.splitlines() if line.startswith("v ")],
                         dtype=np.int32).reshape(-1, 3)
        if cg.buffer_type == BufferType.TRIANGLE:
            np.testing.assert_array_equal(d.positions_fixed[d.triangles], verts.reshape(-1, 3, 3), err_msg=f"object {k}")
            continue
        # point and line buffers: one v per decoded vertex, then p / l elements (1-based, file-wide)
        base = min(int(t) for line in body.splitlines() if line[:2] in ("p ", "l ") for t in line.split()[1:]) \
            if any(line[:2] in ("p ", "l ") for line in body.splitlines()) else 1
        if cg.buffer_type == BufferType.POINT:
            idx = [int(line.split()[1]) - base for line in body.splitlines() if line.startswith("p ")]
            np.testing.assert_array_equal(d.positions_fixed[d.points], verts[idx], err_msg=f"object {k}")
        else:
            seg = [(int(a) - base, int(b) - base) for line in body.splitlines() if line.startswith("l ")
                   for a, b in zip(line.split()[1:-1], line.split()[2:])]
            np.testing.assert_array_equal(d.positions_fixed[d.lines], verts[np.array(seg, int).reshape(-1, 2)],
                                          err_msg=f"object {k}")
    assert crosschecked >= len(streams) // 2
