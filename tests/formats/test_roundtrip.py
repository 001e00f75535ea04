"""The law of the two file forms (issue 2, section 3), property-tested over every kind.

text2bin(bin2text(b)) == b byte for byte; bin2text(text2bin(t)) is canonical
and idempotent; and the bytes of a scene do not depend on the process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from hypothesis import HealthCheck, given, settings

from hwtool.binary.reader import from_bytes
from hwtool.binary.structure import UnknownNode
from hwtool.binary.writer import to_bytes
from hwtool.model import ALL_KINDS, fields_of
from hwtool.text.parser import from_text
from hwtool.text.writer import to_text

from .strategies import node_of, scenes

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def text2bin(text: str) -> bytes:
    return to_bytes(from_text(text))


def bin2text(data: bytes) -> str:
    return to_text(from_bytes(data))


@SETTINGS
@given(scenes())
def test_binary_law(scene):
    data = to_bytes(scene)
    assert to_bytes(from_bytes(data)) == data
    assert text2bin(bin2text(data)) == data


@SETTINGS
@given(scenes())
def test_text_canonical_and_idempotent(scene):
    text = to_text(scene)
    canonical = bin2text(text2bin(text))
    assert canonical == text  # the writer's output is already canonical
    assert bin2text(text2bin(canonical)) == canonical


@settings(max_examples=30, deadline=None)
@given(scenes(max_nodes=3))
def test_reader_output_is_already_coerced(scene):
    """Nodes the reader makes bypass coercion; coercing them again changes nothing."""
    data = to_bytes(scene)
    decoded = from_bytes(data)
    stack = list(decoded.roots)
    while stack:
        node = stack.pop()
        before = {name: getattr(node, name) for name, _ in fields_of(node)}
        node.coerce()
        for name, value in before.items():
            assert getattr(node, name) == value, name
        stack.extend(getattr(node, "children", []))
    assert to_bytes(decoded) == data


def test_every_kind_round_trips_once():
    """A deterministic companion to the properties: one default node of each kind."""
    from hwtool.model import Group, HRoot, Scene
    nodes = [cls(name=cls.KIND) for cls in ALL_KINDS if cls is not HRoot]
    nodes.append(UnknownNode(kind_id=0xBEEF, payload=b"\x00\x01opaque",
                             children=[Group(name="under unknown")]))
    scene = Scene([HRoot(name="root", children=[Group(children=nodes)])])
    data = to_bytes(scene)
    back = from_bytes(data)
    kinds = [type(n) for n in back.roots[0].children[0].children]
    assert kinds == [type(n) for n in nodes]
    unknown = back.roots[0].children[0].children[-1]
    assert (unknown.kind_id, unknown.payload) == (0xBEEF, b"\x00\x01opaque")
    assert unknown.children[0].name == "under unknown"
    assert text2bin(bin2text(data)) == data


@settings(max_examples=25, deadline=None)
@given(node_of(UnknownNode))
def test_unknown_record_kept_verbatim(unknown):
    from hwtool.model import HRoot, Scene
    data = to_bytes(Scene([HRoot(children=[unknown])]))
    again = from_bytes(data).roots[0].children[0]
    assert isinstance(again, UnknownNode)
    assert (again.kind_id, again.payload) == (unknown.kind_id, unknown.payload)


_SCRIPT = textwrap.dedent("""
    import hashlib, sys
    sys.path.insert(0, {root!r})
    from hwtool.text.parser import read_file
    from hwtool.binary.writer import to_bytes
    from hwtool.text.writer import to_text
    scene = read_file({path!r})
    print(hashlib.sha256(to_bytes(scene)).hexdigest(), hashlib.sha256(to_text(scene).encode()).hexdigest())
""")


def test_same_bytes_in_processes_with_different_hash_seeds(fixtures_dir):
    path = fixtures_dir / "scenes" / "every_kind.hwt"
    root = str(fixtures_dir.parent)
    outputs = set()
    for seed in ("0", "12345", "random"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = subprocess.run([sys.executable, "-c", _SCRIPT.format(root=root, path=str(path))],
                             env=env, capture_output=True, text=True, check=True, timeout=120)
        outputs.add(out.stdout.strip())
    assert len(outputs) == 1
    digest = outputs.pop().split()[0]
    assert len(digest) == 64


def test_decoded_geometry_matches_a_constructed_one(fixtures_dir):
    """The reader builds CompressedGeometry without its constructor; it must hold the same."""
    from hwtool.model import CompressedGeometry, Geom
    scene = from_bytes((fixtures_dir / "scenes" / "large_universe.hwb").read_bytes())
    cg = scene.roots[0].children[0].geometry
    assert isinstance(scene.roots[0].children[0], Geom)
    made = CompressedGeometry(buffer_type=cg.buffer_type, data_present=cg.data_present,
                              data=cg.data, version=cg.version)
    assert vars(made) == vars(cg)
    assert {k: type(v) for k, v in vars(made).items()} == {k: type(v) for k, v in vars(cg).items()}


JUNK = [None, "x", -1, 2 ** 40, 1e400, float("nan"), [1, 2], (1.0,), object(), b"\xff", {"a": 1}, True,
        3.5]


def _junk_cases():
    for cls in list(ALL_KINDS) + [UnknownNode]:
        names = [n for n, _ in fields_of(cls)] + (["kind_id", "payload"] if cls is UnknownNode else [])
        for name in names:
            yield cls, name


@pytest.mark.parametrize("cls, name", list(_junk_cases()),
                         ids=[f"{c.KIND or 'unknown'}.{n}" for c, n in _junk_cases()])
def test_writers_raise_only_hwerrors_on_junk_assigned_later(cls, name):
    """Attributes assigned after construction are not coerced; writers must still fail cleanly,
    and whatever they do write must read back to the same bytes / text."""
    from hwtool.errors import HwError
    from hwtool.model import HRoot, Scene
    for junk in JUNK:
        node = UnknownNode(kind_id=9999) if cls is UnknownNode else cls()
        setattr(node, name, junk)
        scene = Scene([node] if cls is HRoot else [HRoot(children=[node])])
        for write, read in ((to_bytes, from_bytes), (to_text, from_text)):
            try:
                out = write(scene)
            except HwError:
                continue
            assert write(read(out)) == out, (name, junk)
