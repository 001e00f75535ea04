"""A material library named again and again is read once (5,000 `mtllib a.mtl` lines, 65 KB, over
a 140 KB library took 105 s: it was parsed per line; found by hand).  What each line says is
unchanged: a broken library still warns at every line that names it."""

from __future__ import annotations

from hwtool.diagnostics import Diagnostics
from hwtool.importers import obj_mtl
from hwtool.importers.obj import to_source
from hwtool.importers.obj_parse import parse_obj
from hwtool.options import ConvertOptions

FACE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n"


def test_a_library_named_fifty_times_is_parsed_once(tmp_path, monkeypatch):
    (tmp_path / "a.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (tmp_path / "bad.mtl").write_text("newmtl x\nKd 1 oops 0\n")
    text = "mtllib a.mtl\nmtllib ./a.mtl\n" * 25 + "mtllib bad.mtl\n" * 3 + FACE
    calls = []
    real = obj_mtl.parse_mtl
    monkeypatch.setattr(obj_mtl, "parse_mtl", lambda *a: calls.append(a[2]) or real(*a))
    diag = Diagnostics(echo=False)
    source = to_source(parse_obj(text, diag, 10**6), tmp_path / "m.obj", ConvertOptions(), diag)
    assert calls == ["a.mtl", "bad.mtl"]
    assert [m.name for m in source.materials] == ["red"] and source.materials[0].base_color[:3] == (1, 0, 0)
    assert sum(i.code == "HW-W-OBJ-MTL" for i in diag.issues) == 3
