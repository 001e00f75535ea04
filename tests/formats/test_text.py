"""The .hwt form in detail: exact numbers, strings, labels, comments, loose input."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hwtool.binary.writer import to_bytes
from hwtool.model import Geom, Group, HRoot, Instance, Java, Prototype, Scene, Sound, Text, UniverseCoord
from hwtool.text.lexer import Lexer
from hwtool.text.parser import from_text
from hwtool.text.values import format_f32, format_f64, quote
from hwtool.text.writer import to_text


def f32(x: float) -> float:
    return struct.unpack(">f", struct.pack(">f", x))[0]


@pytest.mark.parametrize("value, text", [(0.1, "0.1"), (1.0, "1.0"), (-0.0, "-0.0"), (1 / 3, "0.33333334"),
                                         (16777217.0, "16777216.0"), (1e-45, "1e-45"),
                                         (3.4028234663852886e38, "3.4028235e+38"), (float("inf"), "inf")])
def test_f32_shortest_form(value, text):
    assert format_f32(value) == text
    assert f32(float(text)) == f32(value)


@settings(max_examples=500)
@given(st.floats(width=32, allow_nan=False))
def test_f32_text_is_shortest_and_exact(x):
    text = format_f32(x)
    assert f32(float(text)) == x and (text.startswith("-") == (struct.pack(">f", x)[0] >= 0x80))
    digits = len(text.replace("-", "").split("e")[0].replace(".", "").lstrip("0").rstrip("0") or "0")
    assert digits <= 9


@settings(max_examples=300)
@given(st.floats(allow_nan=False))
def test_f64_text_is_exact(x):
    assert float(format_f64(x)) == x or (x != x)


@settings(max_examples=300)
@given(st.text())
def test_strings_round_trip_through_the_lexer(s):
    tok = Lexer(quote(s)).next()
    assert tok.kind == "string" and tok.text == s
    assert "\n" not in quote(s)


def test_hand_written_forms_mean_the_canonical_ones():
    loose = """hwt 1.0  # header comment
    # components in any order, defaults left out, forward references
    HRoot {
      Java { arguments [@later] routine "go" }
      Group @later "late" { transform scale 2 rotation 0 0 0 1 }
      Geom { opacity 1 color 1 1 1 }
    }
    """
    canonical = to_text(from_text(loose))
    assert "transform translation 0.0 0.0 0.0 rotation 0.0 0.0 0.0 1.0 scale 2.0" in canonical
    assert "arguments [@late]" in canonical  # the writer relabels by name
    assert to_bytes(from_text(canonical)) == to_bytes(from_text(loose))


def test_labels_fall_back_to_indices_when_names_collide_or_look_generated():
    a, b, c = Group(name="door"), Group(name="door"), Group(name="n0")
    java = Java(arguments=[a, b, c])
    text = to_text(Scene([HRoot(children=[a, b, c, java])]))
    assert "Group @n1 \"door\"" in text and "Group @n2 \"door\"" in text and "Group @n3 \"n0\"" in text
    assert "arguments [@n1 @n2 @n3]" in text


def test_universe_coordinates_are_exact_with_units():
    raw = (1 << 200) + 1  # far beyond float precision
    scene = Scene([HRoot(position=UniverseCoord(raw, -raw, 0))])
    text = to_text(scene)
    back = from_text(text).roots[0].position
    assert (back.x, back.y, back.z) == (raw, -raw, 0)
    assert from_text("hwt 1.0\nHRoot { position 1 km, 100000 cm, 1000 m }").roots[0].position.x == \
        from_text("hwt 1.0\nHRoot { position 1000 m, 0, 0 }").roots[0].position.x


def test_instance_and_prototype_references_survive_both_forms():
    proto = Prototype(name="chair", children=[Geom(name="seat")])
    proto.parameters = [proto.children[0]]
    inst = Instance(name="c1", prototype=proto, children=[Geom(name="red")])
    scene = Scene([HRoot(children=[proto, inst])])
    back = from_text(to_text(scene))
    p2, i2 = back.roots[0].children
    assert i2.prototype is p2 and p2.parameters == [p2.children[0]]


def test_unicode_names_and_text_are_kept():
    t = Text(name="Schild 看板", text="línea 1\nline \"2\"\t\U0001F600")
    back = from_text(to_text(Scene([HRoot(children=[t])]))).roots[0].children[0]
    assert (back.name, back.text) == (t.name, t.text)


def test_geometry_hex_form_is_always_accepted():
    listing = to_text(Scene([Sound(audio=b"\x00\xff")]))
    assert "audio hex {  # 2 bytes\n" in listing
    text = ("hwt 1.0\nGeom { geometry { type line present colors | 0x80 version 1 0 2 "
            "data hex { 00 11 } } }\n")
    geom = from_text(text).roots[0]
    assert geom.geometry.data == b"\x00\x11" and int(geom.geometry.data_present) == 0x82
    assert "present colors | 0x80" in to_text(Scene([geom]))


def test_bad_command_listing_reports_the_file_line(fixtures_dir):
    text = (fixtures_dir / "scenes" / "large_universe.hwt").read_text()
    canonical = to_text(from_text(text))
    lines = canonical.splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip().startswith("vertex"))
    lines[at] = lines[at].replace("vertex", "vertx")
    from hwtool.errors import FormatError
    with pytest.raises(FormatError) as info:
        from_text("\n".join(lines) + "\n")
    assert info.value.where.startswith(f"{at + 1}:")


def test_a_unitless_last_coordinate_is_followed_by_the_next_component():
    scene = from_text("hwt 1.0\nHRoot {\n  position 0, 0, 5\n  Group {}\n}\n")
    assert scene.roots[0].position.z == 5 << 128
    assert len(scene.roots[0].children) == 1


def test_the_example_in_the_syntax_doc_parses(fixtures_dir):
    doc = (fixtures_dir.parent / "docs" / "hwt-format.md").read_text(encoding="utf-8")
    example = doc.split("```\n", 2)[1]
    assert example.startswith("hwt 1.0\n")
    scene = from_text(example)
    java = scene.roots[0].children[1]
    assert java.arguments == [scene.roots[0].children[0].children[0]]
    assert from_text(to_text(scene)) is not None


@settings(max_examples=200)
@given(st.text(alphabet=st.sampled_from("ab\n\r\t \"\\é")))
def test_multi_line_text_is_one_literal_per_line_and_exact(s):
    text = to_text(Scene([Java(source=s)]))
    assert from_text(text).roots[0].source == s
    if s.count("\n") >= 2:
        assert text.count('"') - text.count('\\"') >= 2 * 2
