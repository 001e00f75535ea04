"""The command listing: assemble(disassemble(stream)) is the identical bits."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from hwtool.compress.cgfile import parse_cg
from hwtool.compress.decoder import decode_bytes
from hwtool.compress.listing import assemble, assemble_bits, disassemble
from hwtool.errors import FormatError

CG = Path(__file__).resolve().parents[2] / "fixtures" / "cg"
GOLDEN = sorted(p.stem for p in CG.glob("*.cg"))


def _strip(lines):
    return [line.split(";", 1)[0].strip() for line in lines]


@pytest.mark.parametrize("name", GOLDEN)
def test_golden_round_trip(name):
    data = parse_cg((CG / f"{name}.cg").read_bytes()).objects[0].data
    lines = disassemble(data)
    assert assemble(lines) == data
    if len(data) < 50_000:
        assert assemble(_strip(lines)) == data
        assert disassemble(data, comments=False) == _strip(lines)
        # the positions the listing reports are the decoder's
        d = decode_bytes(data, events=True)
        reported = [tuple(int(c) for c in m.group(1).split(","))
                    for line in lines if line.startswith("vertex")
                    for m in [re.search(r"-> \((-?\d+,-?\d+,-?\d+)\)", line)]]
        assert reported == [e.position for e in d.events if e.kind == "vertex"]


# ---- random valid listings
TABLES = ["table position tag=0 rel len=5 shift=1", "table position tag=10 abs len=16 shift=0",
          "table position tag=11 rel len=2 shift=0",
          "table normal tag=0 rel len=3 shift=0", "table normal tag=1 abs len=6 shift=0",
          "table color tag=- rel len=16 shift=8"]

comp = st.integers(-8, 7).map(lambda v: v * 2)
rep = st.integers(0, 3)


@st.composite
def command(draw, bnv, bcv, cap):
    kind = draw(st.sampled_from(["vertex", "vertex", "ref", "normal", "color", "nop", "pass", "eos",
                                 "skip8", "reserved"]))
    if kind == "vertex":
        which = draw(st.integers(0, 2))
        if which == 0:
            text = f"vertex tag=0 rep={draw(rep)} mbp={draw(st.integers(0, 1))} d=" + ",".join(
                str(draw(comp)) for _ in range(3))
        elif which == 1:
            text = f"vertex tag=10 rep={draw(rep)} mbp=1 abs=" + ",".join(
                str(draw(st.integers(-32768, 32767))) for _ in range(3))
        else:
            text = f"vertex tag=11 rep={draw(rep)} mbp=1 d=" + ",".join(str(draw(st.integers(-2, 1))) for _ in range(3))
        if bnv:
            text += " + " + draw(normal())
        if bcv:
            text += " + " + draw(color(cap))
        return text
    if kind == "ref":
        return f"ref {draw(st.integers(0, 15))} rep={draw(rep)}"
    if kind == "normal":
        return draw(normal())
    if kind == "color":
        return draw(color(cap))
    if kind == "nop":
        n = draw(st.integers(0, 31))
        fill = draw(st.integers(0, (1 << n) - 1)) if n else 0
        return f"nop {n}" + (f" fill={fill:0{n}b}" if fill else "")
    if kind == "pass":
        return f"pass 0x{draw(st.integers(0, 2**24 - 1)):06x} 0x{draw(st.integers(0, 2**32 - 1)):08x}"
    if kind == "skip8":
        return f"skip8 0x{draw(st.integers(0, 255)):02x}"
    if kind == "reserved":
        return f"reserved 0x{draw(st.sampled_from([2, 3, 4, 5, 6, 9, 10, 11, 12, 13, 14, 15])):02x}"
    return "eos"


@st.composite
def normal(draw):
    if draw(st.booleans()):
        return f"normal tag=0 duv={draw(st.integers(-4, 3))},{draw(st.integers(-4, 3))}"
    return f"normal tag=1 sex={draw(st.integers(0, 7))} oct={draw(st.integers(0, 7))} " \
           f"uv={draw(st.integers(0, 63))},{draw(st.integers(0, 63))}"


@st.composite
def color(draw, cap):
    return "color tag=- d=" + ",".join(str(draw(st.integers(-128, 127)) * 256) for _ in range(4 if cap else 3))


@st.composite
def listing(draw):
    bnv, bcv, cap = (draw(st.integers(0, 1)) for _ in range(3))
    flags = [draw(st.integers(0, 1)) for _ in range(3)]
    lines = [f"nop {draw(st.integers(0, 31))} implicit",
             f"state bnv={bnv} bcv={bcv} cap={cap} rnt={flags[0]} rct={flags[1]} tex={flags[2]}", *TABLES]
    lines += [draw(command(bnv, bcv, cap)) for _ in range(draw(st.integers(0, 25)))]
    lines.append(f"tail 0x{draw(st.integers(0, 255)):02x}")
    return lines


def _aligned(lines):
    """Make the implicit no-op's count absorb the bits left over to a whole byte."""
    _, nbits = assemble_bits(["nop 0 implicit"] + lines[1:])
    trial = [f"nop {(-nbits) % 8} implicit"] + lines[1:]
    return trial, assemble(trial)


@settings(max_examples=300, deadline=None)
@given(listing())
def test_random_listing_round_trip(lines):
    lines, data = _aligned(lines)
    again = disassemble(data)
    assert _strip(again) == lines
    assert assemble(again) == data


def test_listing_errors_name_the_line():
    with pytest.raises(FormatError) as e:
        assemble(["nop 0 implicit", "bogus 1", "tail 0x01"])
    assert e.value.where == "2:1" and e.value.code == "HW-E-CG-LISTING"
    with pytest.raises(FormatError) as e:
        assemble(["nop 0 implicit", "table position tag=0 rel len=2 shift=0", "vertex tag=0 rep=1 mbp=1 d=5,0,0",
                  "tail 0x01"])
    assert e.value.where == "3:1" and "does not fit" in e.value.message
    with pytest.raises(FormatError):
        assemble(["state bnv=0", "tail 0x01"])
    short = ["nop 0 implicit", "table position tag=00 rel len=1 shift=0"]
    with pytest.raises(FormatError) as e:        # a 5-bit subcommand leaves no spare bits after rep/mbp
        assemble(short + ["vertex tag=00 rep=3 mbp=1 d=-1,0,-1 spare=1", "tail 0x01"])
    assert "no spare bits" in e.value.message
    with pytest.raises(FormatError):
        assemble(["nop 0 implicit", "table position tag=00 rel len=1 shift=1",
                  "vertex tag=00 rep=3 mbp=1 d=0,0,0", "tail 0x01"])
    with pytest.raises(FormatError):
        assemble(["nop 0 implicit", "vertex tag=1 rep=1 mbp=1 d=0,0,0", "tail 0x01"])
    assert assemble([]) == b"" and disassemble(b"") == []
