"""Golden files both ways: hand-written .hwt -> the stored .hwb, and .hwb -> canonical text."""

from __future__ import annotations

import pytest

from hwtool.binary.reader import from_bytes
from hwtool.binary.writer import to_bytes
from hwtool.model import ALL_KINDS, Flags, HRoot
from hwtool.text.parser import from_text
from hwtool.text.writer import to_text

NAMES = ["every_kind", "large_universe", "unknown_record"]


def _walk(scene):
    stack = list(reversed(scene.roots))
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(getattr(node, "children", [])))


@pytest.mark.parametrize("name", NAMES)
def test_text_compiles_to_golden_binary(fixtures_dir, name):
    text = (fixtures_dir / "scenes" / f"{name}.hwt").read_text(encoding="utf-8")
    golden = (fixtures_dir / "scenes" / f"{name}.hwb").read_bytes()
    assert to_bytes(from_text(text)) == golden


@pytest.mark.parametrize("name", NAMES)
def test_golden_binary_gives_canonical_text(fixtures_dir, name):
    golden = (fixtures_dir / "scenes" / f"{name}.hwb").read_bytes()
    canonical = to_text(from_bytes(golden))
    assert to_bytes(from_text(canonical)) == golden
    assert to_text(from_text(canonical)) == canonical
    # the hand-written file means the same scene as its canonical form
    hand = (fixtures_dir / "scenes" / f"{name}.hwt").read_text(encoding="utf-8")
    assert to_text(from_text(hand)) == canonical


def test_every_kind_fixture_covers_every_kind_and_flag(fixtures_dir):
    scene = from_bytes((fixtures_dir / "scenes" / "every_kind.hwb").read_bytes())
    nodes = list(_walk(scene))
    assert {type(n) for n in nodes} >= set(ALL_KINDS)
    seen = Flags.NONE
    for n in nodes:
        seen |= n.flags
    assert all(flag in seen for flag in Flags if flag)


def test_large_universe_roots_are_light_years_apart(fixtures_dir):
    from fractions import Fraction

    from hwtool.model.ucoord import LY_CM, ONE_CM
    scene = from_bytes((fixtures_dir / "scenes" / "large_universe.hwb").read_bytes())
    sol, proxima = scene.roots
    assert isinstance(sol, HRoot) and isinstance(proxima, HRoot)
    # exact: 4.2465 ly in raw units, never through a float
    assert proxima.position.x - sol.position.x == 42465 * LY_CM * ONE_CM // 10000
    # -1e-30 cm rounded once to the nearest 2**-128 cm
    assert proxima.position.y == round(Fraction(-1, 10 ** 30) * ONE_CM)
    assert "4.2465 ly" in to_text(scene)


def test_format_doc_lists_every_kind_as_the_model_declares_it(fixtures_dir):
    """docs/hwb-format.md must stay a complete description: its kind table matches the model."""
    from hwtool.model import CType, fields_of
    doc = (fixtures_dir.parent / "docs" / "hwb-format.md").read_text(encoding="utf-8")
    for cls in ALL_KINDS:
        comps = []
        for name, comp in fields_of(cls):
            if comp.ctype is CType.CHILDREN:
                continue
            t = comp.ctype.value
            if comp.ctype is CType.RECORDS:
                t += f"({comp.layout})"
            if comp.ctype is CType.ENUM:
                t += f"({comp.enum.__name__})"
            comps.append(f"{name}:{t}")
        group = "yes" if any(c.ctype is CType.CHILDREN for _, c in fields_of(cls)) else "no"
        assert f"| {cls.KIND_ID} | {cls.KIND} | {group} | {' '.join(comps)} |" in doc, cls.KIND


def test_every_enum_value_of_lights_and_waveforms_is_in_the_fixture(fixtures_dir):
    from hwtool.model import Light, LightType, Waveform
    nodes = list(_walk(from_bytes((fixtures_dir / "scenes" / "every_kind.hwb").read_bytes())))
    assert {n.light_type for n in nodes if isinstance(n, Light)} == set(LightType)
    assert {n.waveform for n in nodes if hasattr(n, "waveform")} == set(Waveform)


def test_unknown_record_fixture_keeps_the_record_and_its_children(fixtures_dir):
    from hwtool.binary.structure import UnknownNode
    scene = from_bytes((fixtures_dir / "scenes" / "unknown_record.hwb").read_bytes())
    unknown, after = scene.roots[0].children
    assert isinstance(unknown, UnknownNode) and unknown.kind_id == 32512
    assert unknown.payload == bytes.fromhex("0000000148656c6c6f00ff")
    assert unknown.children[0].children[0].name == "still known"
    assert after.name == "after it"


def test_format_doc_lists_every_enum_value_and_flag_bit(fixtures_dir):
    import enum

    from hwtool.model import Flags, enums
    doc = (fixtures_dir.parent / "docs" / "hwb-format.md").read_text(encoding="utf-8")
    for name in dir(enums):
        e = getattr(enums, name)
        if isinstance(e, type) and issubclass(e, enum.IntEnum) and e is not enum.IntEnum:
            line = f"- {name}: " + ", ".join(f"{m.name.lower()}={m.value}" for m in e)
            assert line in doc, name
    for flag in Flags:
        assert f"| {flag.value.bit_length() - 1} | 0x{flag.value:04x} | {flag.name} |" in doc
