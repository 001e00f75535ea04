"""The command listing of a compressed-geometry stream: disassembler and assembler
(spec 12.9-12.10; compressed-geometry.md sections 2-5).

`disassemble(cg)` gives one line per command with its fields as they are on the
wire (tags as bit strings, component values after the shift), and comments
(after `;`) with decoded values; `assemble(lines)` rebuilds the identical bits,
header forwarding, padding and ignored bits included.  The `.hwt` text form
embeds the listing.  Grammar (one command per line, `key=value` fields):

    nop 0 implicit                          the body of the implicit first V_NO_OP
    state bnv=0 bcv=0 cap=0 rnt=0 rct=0 tex=0
    table position tag=10 rel len=3 shift=1   (tag=- : 0-bit tag; tag=none : address 0)
    vertex tag=11 rep=1 mbp=1 abs=32767,-32767,0 [+ normal ...] [+ color ...]
    normal tag=- sex=7 oct=7 uv=0,0         absolute (u, v after the shift)
    normal tag=01 duv=1,-2                  relative
    color tag=1 d=0,-32640,32640,0          (abs=... when the tag's entry is absolute)
    ref 6 rep=1                             mesh buffer reference, index 0 = newest
    nop 19 [fill=0101...]                   V_NO_OP with its count (and fill bits if not 0)
    pass 0x123456 0x89abcdef | eos | skip8 0x00 | reserved 0x02
    tail 0x01                               the last header, never executed

`spare=bits` on a normal or color keeps header bits a subcommand under 6 bits leaves
unused (a short position's free header bits hold rep/mbp instead).  A subcommand's tag
names the table entry that its header's 6 bits (the tag and the data after it) select, as
the decoder looks it up: where a longer tag set later took some slots of a shorter tag's
range, the shorter tag's data must select one of the slots it still holds.
Errors in a listing are FormatError with line:column.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import FormatError, at_bit, at_line
from ..model.geometry import CompressedGeometry
from . import tables as tb

REP_NAMES = ("restart-cw", "restart-ccw", "replace-middle", "replace-oldest")
PIECE_TABLE = {"vertex": tb.POSITION, "normal": tb.NORMAL, "color": tb.COLOR}


@dataclass
class Piece:
    """One header/body unit of the physical stream (a command, or a bundled subcommand)."""

    header: str           # header bits ('' for the implicit first no-op)
    body: str             # body bits


_BIN_FORMATS = [f"0{n}b" for n in range(65)]
_BIN6 = [format(h, "06b") for h in range(64)]
_REP_MBP = {(str(rep), str(mbp)): format(rep, "02b") + str(mbp) for rep in range(4) for mbp in range(2)}


def _bin(value: int, n: int) -> str:
    """The low n bits of value as '0'/'1' text, MSB first."""
    return format(value & ((1 << n) - 1), _BIN_FORMATS[n]) if n > 0 else ""


def _tag_text(tag_bits: str) -> str:
    return tag_bits if tag_bits else "-"


class _State:
    """What the disassembler and the assembler track to know field widths."""

    def __init__(self):
        self.tables = tb.new_tables()
        self.bnv = self.bcv = self.cap = 0
        self.rows = [[(0, 0, 0, 0, 0)] * 64 for _ in range(3)]

    def set_table(self, header: int, body: int) -> int:
        """SET_TABLE on the table state; -1 for the invalid table 3."""
        table = tb.apply_set_table(self.tables, header, body)
        if table >= 0:
            self.rows[table] = [(int(e[tb.DEFINED]), int(e[tb.TAG_LENGTH]), int(e[tb.DATA_LENGTH] - e[tb.SHIFT]),
                                 int(e[tb.SHIFT]), int(e[tb.ABSOLUTE])) for e in self.tables[table]]
        return table

    def entry(self, table: int, h6: int):
        """(defined, tag length, component bits, shift, absolute) of a table entry."""
        return self.rows[table][h6]


# ----------------------------------------------------------------- disassembler

class _BitText:
    """The stream as '0'/'1' text, read MSB first: a field is one slice and one int(), and a
    subcommand's bits are one slice (`bits.BitReader`'s byte arithmetic per field was most of
    the disassembler's time).  Reads past the end raise FormatError as it does."""

    def __init__(self, data: bytes):
        self.bits = format(int.from_bytes(data, "big"), f"0{8 * len(data)}b") if data else ""
        self.end = len(self.bits)
        self.pos = 0

    @property
    def remaining(self) -> int:
        return self.end - self.pos

    def text(self, nbits: int, what: str) -> str:
        """The next `nbits` bits as text."""
        pos = self.pos
        if pos + nbits > self.end:
            raise FormatError(f"stream truncated inside {what} (needs {nbits} bits, {self.end - pos} left)",
                              code="HW-E-CG-TRUNCATED", where=at_bit(pos))
        self.pos = pos + nbits
        return self.bits[pos:pos + nbits]

    def read(self, nbits: int, what: str = "field") -> int:
        """The next `nbits` bits as an unsigned int."""
        return int(self.text(nbits, what) or "0", 2)


def disassemble(cg: CompressedGeometry | bytes, comments: bool = True) -> list[str]:
    """The command listing of a stream (raises FormatError like the decoder).

    `comments=False` leaves out the `; ...` notes (replacement-code names and the
    positions vertices and references produce), about half the text."""
    data = cg.data if isinstance(cg, CompressedGeometry) else bytes(cg)
    return _Disassembler(data, comments).run()


class _Disassembler:
    def __init__(self, data: bytes, comments: bool = True):
        self.comments = comments
        self.r = _BitText(data)
        self.st = _State()
        self.pos = [0, 0, 0]
        self.buffer = [[0, 0, 0] for _ in range(16)]   # pushed positions, for the comments
        self.top = 15
        self.lines: list[str] = []

    def run(self) -> list[str]:
        r = self.r
        if r.remaining == 0:
            return []
        header = r.read(8, "header")
        header_at = 0
        count = r.read(5, "V_NO_OP count")
        fill = r.read(count, "V_NO_OP fill")
        self.lines.append(f"nop {count} implicit" + (f" fill={_bin(fill, count)}" if fill else ""))
        while r.remaining > 0:
            header, header_at = self.command(header, header_at)
        self.lines.append(f"tail 0x{header:02x}")
        return self.lines

    def _fail(self, message: str, code: str, bit: int):
        raise FormatError(message, code=code, where=at_bit(bit))

    def subcommand(self, kind: str, h6: int, header_at: int):
        """Read the body of a position/normal/color subcommand; returns (text, rm)."""
        defined, tl, n, sh, ab = self.st.rows[PIECE_TABLE[kind]][h6]
        if not defined:
            self._fail("subcommand uses a Huffman table entry that was never set", "HW-E-CG-UNDEFINED-TAG",
                       header_at)
        if n < 0:
            self._fail("Huffman table entry shifts by more than its data length", "HW-E-CG-TABLE-ENTRY",
                       header_at)
        if kind == "vertex":
            comps = 3
        elif kind == "color":
            comps = 4 if self.st.cap else 3
        else:
            comps = 2
        extra = 6 if (kind == "normal" and ab) else 0
        length = tl + extra + comps * n
        r = self.r
        rm = None
        spare = ""
        if kind == "vertex":
            if length < 3:
                self._fail("position subcommand shorter than 3 bits (no room for rep/mbp; Java 3D fails "
                           "on it too)", "HW-E-CG-SHORT-POSITION", header_at)
            if length >= 6:
                rm = r.read(3, "vertex rep/mbp")
            else:
                free = 6 - length
                rm = ((h6 & ((1 << free) - 1)) << (3 - free)) | r.read(3 - free, "vertex rep/mbp")
        elif length < 6 and h6 & ((1 << (6 - length)) - 1):
            spare = _bin(h6 & ((1 << (6 - length)) - 1), 6 - length)
        # the subcommand's bits as text: its fields are slices
        bits = _BIN6[h6] + r.text(length - 6, f"{kind} data") if length >= 6 else _BIN6[h6][:length]
        tag = bits[:tl] or "-"
        if kind == "vertex":
            text = f"vertex tag={tag} rep={rm >> 1} mbp={rm & 1} "
        else:
            text = f"{kind} tag={tag} "
        if extra:
            so = int(bits[tl:tl + 6], 2)
            at = tl + 6
            u = int(bits[at:at + n] or "0", 2) << sh
            v = int(bits[at + n:at + 2 * n] or "0", 2) << sh
            text += f"sex={so >> 3} oct={so & 7} uv={u},{v}"
        else:
            values = []
            if n:
                sign = 1 << (n - 1)
                for at in range(tl, length, n):
                    x = int(bits[at:at + n], 2)
                    values.append((x - 2 * sign if x & sign else x) << sh)
            else:
                values = [0] * comps
            key = ("abs" if ab else "d") if kind != "normal" else "duv"
            text += f"{key}={','.join(map(str, values))}"
            if kind == "vertex":
                pos = self.pos
                for k in range(3):
                    pos[k] = (((values[k] if ab else pos[k] + values[k]) + 32768) & 0xFFFF) - 32768
        if spare:
            text += f" spare={spare}"
        return text, rm

    def command(self, header: int, header_at: int):
        r = self.r
        top = header >> 6
        if top == 1:
            pieces = ["vertex"] + (["normal"] if self.st.bnv else []) + (["color"] if self.st.bcv else [])
            texts = []
            h = header & 63
            h_at = header_at
            rm = 0
            for i, kind in enumerate(pieces):
                nxt_len = 6 if i + 1 < len(pieces) else 8
                nxt_at = r.pos
                nxt = r.read(nxt_len, "header")
                text, got_rm = self.subcommand(kind, h, h_at)
                if kind == "vertex":
                    rm = got_rm
                texts.append(text)
                h, h_at = nxt, nxt_at
            if rm & 1:
                self.top = (self.top + 1) & 15
                self.buffer[self.top] = list(self.pos)
            comment = f"  ; {REP_NAMES[rm >> 1]} -> ({self.pos[0]},{self.pos[1]},{self.pos[2]})" \
                if self.comments else ""
            self.lines.append(" + ".join(texts) + comment)
            return h, h_at
        nxt_at = r.pos
        nxt = r.read(8, "header")
        if top in (2, 3):
            kind = "normal" if top == 3 else "color"
            text, _ = self.subcommand(kind, header & 63, header_at)
            self.lines.append(text)
        elif header >> 5 == 1:
            index = (header >> 1) & 15
            rep = ((header & 1) << 1) | r.read(1, "reference rep")
            self.pos = list(self.buffer[(self.top - index) & 15])
            comment = f"  ; {REP_NAMES[rep]} -> ({self.pos[0]},{self.pos[1]},{self.pos[2]})" \
                if self.comments else ""
            self.lines.append(f"ref {index} rep={rep}" + comment)
        elif header >> 3 == 3:
            b = r.read(3, "SET_STATE body")
            self.st.bnv, self.st.bcv, self.st.cap = header & 1, (b >> 2) & 1, (b >> 1) & 1
            self.lines.append(f"state bnv={header & 1} bcv={(b >> 2) & 1} cap={(b >> 1) & 1} "
                              f"rnt={(header >> 2) & 1} rct={(header >> 1) & 1} tex={b & 1}")
        elif header >> 3 == 2:
            body = r.read(tb.SET_TABLE_BODY_BITS, "SET_TABLE body")
            if self.st.set_table(header, body) < 0:
                self._fail("SET_TABLE names table 3 (only 0 position, 1 color, 2 normal exist)",
                           "HW-E-CG-TABLE", header_at)
            t = tb.SetTable.from_fields(header, body)
            tag = "none" if t.zero_address else _tag_text(_bin(t.tag, t.tag_length))
            self.lines.append(f"table {tb.TABLE_NAMES[t.table]} tag={tag} {'abs' if t.absolute else 'rel'} "
                              f"len={t.data_length} shift={t.shift}")
        elif header == 0x01:
            count = r.read(5, "V_NO_OP count")
            fill = r.read(count, "V_NO_OP fill")
            self.lines.append(f"nop {count}" + (f" fill={_bin(fill, count)}" if fill else ""))
        elif header == 0x08:
            a, b = r.read(24, "PASS_THROUGH"), r.read(32, "PASS_THROUGH")
            self.lines.append(f"pass 0x{a:06x} 0x{b:08x}")
        elif header == 0x00:
            self.lines.append("eos")
        elif header == 0x07:
            self.lines.append(f"skip8 0x{r.read(8, 'SKIP_8 body'):02x}")
        else:
            self.lines.append(f"reserved 0x{header:02x}")
        return nxt, nxt_at


# ----------------------------------------------------------------- assembler

def assemble(lines) -> bytes:
    """The stream bytes of a listing (inverse of `disassemble`, bit for bit)."""
    lines = lines.splitlines() if isinstance(lines, str) else list(lines)
    data, nbits = assemble_bits(lines)
    if nbits % 8:
        raise FormatError(f"the stream would end inside a byte ({nbits} bits); pad it with a no-op",
                          code="HW-E-CG-LISTING", where=at_line(max(1, len(lines)), 1))
    return data


def assemble_bits(lines) -> tuple[bytes, int]:
    """(bytes zero-padded to a whole byte, exact bit length) of a listing."""
    if isinstance(lines, str):
        lines = lines.splitlines()
    return _Assembler().run(list(lines))


class _Assembler:
    def __init__(self):
        self.st = _State()
        self.pieces: list[Piece] = []
        self.line_no = 0

    def fail(self, message: str, column: int = 1):
        raise FormatError(message, code="HW-E-CG-LISTING", where=at_line(self.line_no, column))

    def run(self, lines: list[str]) -> bytes:
        entries = []
        for no, raw in enumerate(lines, 1):
            text = raw.split(";", 1)[0].strip()
            if text:
                entries.append((no, text))
        if not entries:
            return b"", 0
        self.line_no, first = entries[0]
        words = first.split()
        if words[:1] != ["nop"] or "implicit" not in words:
            self.fail("a listing starts with the implicit no-op: 'nop N implicit'")
        count, fill = self.nop_fields(words[1:])
        self.pieces.append(Piece("", _bin(count, 5) + fill))
        tail = None
        for no, text in entries[1:]:
            self.line_no = no
            if tail is not None:
                self.fail("nothing may follow the 'tail' line")
            if text.startswith("tail"):
                tail = self.int_word(text.split()[1:], "tail header", 0, 255)
                continue
            self.command(text)
        if tail is None:
            self.fail("a listing ends with 'tail 0xHH' (the last, never executed header)")
        self.pieces.append(Piece(_bin(tail, 8), ""))
        # physical order: each header before the body of the piece before it (section 2)
        pieces = self.pieces
        bits = "".join([pieces[i + 1].header + pieces[i].body for i in range(len(pieces) - 1)])
        nbits = len(bits)
        if not nbits:
            return b"", 0
        pad = (-nbits) % 8
        return (int(bits, 2) << pad).to_bytes((nbits + pad) // 8, "big"), nbits

    # -- small field parsers
    def kv(self, words: list[str]) -> dict[str, str]:
        out = {}
        for word in words:
            key, sep, value = word.partition("=")
            if sep:
                out[key] = value
            else:
                out[word] = ""
        return out

    def number(self, text: str, what: str, lo: int, hi: int) -> int:
        try:
            value = int(text, 0)
        except ValueError:
            self.fail(f"{what}: '{text}' is not a number")
        if not lo <= value <= hi:
            self.fail(f"{what} {value} is outside {lo}..{hi}")
        return value

    def int_word(self, words: list[str], what: str, lo: int, hi: int) -> int:
        if not words:
            self.fail(f"missing {what}")
        return self.number(words[0], what, lo, hi)

    def bits_value(self, text: str, what: str, width: int | None = None) -> str:
        if text and set(text) - {"0", "1"} or (width is not None and len(text) != width):
            self.fail(f"{what} must be {width if width is not None else 'a string of'} bits of 0/1, got '{text}'")
        return text

    def nop_fields(self, words: list[str]) -> tuple[int, str]:
        count = self.int_word(words, "no-op count", 0, 31)
        fields = self.kv(words[1:])
        fill = self.bits_value(fields.get("fill", "0" * count), "fill", count)
        return count, fill

    def values(self, text: str, what: str, count: int) -> list[int]:
        parts = text.split(",")
        if len(parts) != count:
            self.fail(f"{what} needs {count} values, got {len(parts)}")
        try:
            out = [int(p, 0) for p in parts]
        except ValueError:
            out = []
        if len(out) != count or min(out) < -(1 << 20) or max(out) > 1 << 20:
            return [self.number(p, what, -(1 << 20), 1 << 20) for p in parts]   # fails on the bad one
        return out

    # -- commands
    def command(self, text: str):
        words = text.split()
        op = words[0]
        if op == "vertex":
            self.vertex(text)
        elif op in ("normal", "color"):
            header, body = self.subcommand(op, self.kv(words[1:]))
            prefix = "11" if op == "normal" else "10"
            self.pieces.append(Piece(prefix + header, body))
        elif op == "ref":
            index = self.int_word(words[1:], "reference index", 0, 15)
            rep = self.number(self.kv(words[2:]).get("rep", ""), "rep", 0, 3)
            self.pieces.append(Piece("001" + _bin(index, 4) + _bin(rep >> 1, 1), _bin(rep & 1, 1)))
        elif op == "state":
            f = self.kv(words[1:])
            bits = {k: self.number(f.get(k, "0"), k, 0, 1) for k in ("bnv", "bcv", "cap", "rnt", "rct", "tex")}
            self.st.bnv, self.st.bcv, self.st.cap = bits["bnv"], bits["bcv"], bits["cap"]
            self.pieces.append(Piece(f"00011{bits['rnt']}{bits['rct']}{bits['bnv']}",
                                     f"{bits['bcv']}{bits['cap']}{bits['tex']}"))
        elif op == "table":
            self.table(words[1:])
        elif op == "nop":
            count, fill = self.nop_fields(words[1:])
            self.pieces.append(Piece("00000001", _bin(count, 5) + fill))
        elif op == "pass":
            if len(words) != 3:
                self.fail("pass needs two values: 24 and 32 bits")
            a = self.number(words[1], "pass-through", 0, (1 << 24) - 1)
            b = self.number(words[2], "pass-through", 0, (1 << 32) - 1)
            self.pieces.append(Piece("00001000", _bin(a, 24) + _bin(b, 32)))
        elif op == "eos":
            self.pieces.append(Piece("00000000", ""))
        elif op == "skip8":
            self.pieces.append(Piece("00000111", _bin(self.int_word(words[1:], "skip8 byte", 0, 255), 8)))
        elif op == "reserved":
            code = self.int_word(words[1:], "reserved opcode", 0, 255)
            if code not in (2, 3, 4, 5, 6) and not 9 <= code <= 15:
                self.fail(f"0x{code:02x} is not a reserved opcode")
            self.pieces.append(Piece(_bin(code, 8), ""))
        else:
            self.fail(f"unknown command '{op}'")

    def table(self, words: list[str]):
        if not words or words[0] not in tb.TABLE_NAMES:
            self.fail("table needs position, color or normal")
        f = self.kv(words[1:])
        tag = f.get("tag", "")
        zero = tag == "none"
        tag_bits = "" if tag in ("-", "none") else self.bits_value(tag, "tag")
        if len(tag_bits) > 6:
            self.fail("tags are at most 6 bits")
        if ("abs" in f) == ("rel" in f):
            self.fail("table needs exactly one of abs / rel")
        try:
            cmd = tb.SetTable(tb.TABLE_NAMES.index(words[0]), len(tag_bits), int(tag_bits or "0", 2),
                              self.number(f.get("len", ""), "len", 0, 16), "abs" in f,
                              self.number(f.get("shift", ""), "shift", 0, 15), zero_address=zero)
            header, body = cmd.fields()
        except ValueError as e:
            self.fail(str(e))
        self.st.set_table(header, body)
        self.pieces.append(Piece(_bin(header, 8), _bin(body, tb.SET_TABLE_BODY_BITS)))

    def vertex(self, text: str):
        parts = [p.split() for p in text.split(" + ")]
        want = ["vertex"] + (["normal"] if self.st.bnv else []) + (["color"] if self.st.bcv else [])
        if [p[0] for p in parts] != want:
            self.fail("with the current state a vertex is: " + " + ".join(want))
        for k, part in enumerate(parts):
            header, body = self.subcommand(part[0], self.kv(part[1:]))
            self.pieces.append(Piece(("01" + header) if k == 0 else header, body))

    def subcommand(self, kind: str, f: dict[str, str]) -> tuple[str, str]:
        """(header bits without opcode, body bits) of a position/normal/color subcommand."""
        tag = f.get("tag", "")
        tag_bits = "" if tag == "-" else tag if not tag.strip("01") else self.bits_value(tag, "tag")
        if len(tag_bits) > 6:
            self.fail("tags are at most 6 bits")
        # The decoder finds the entry by the header's 6 bits, the tag and the data after it: a
        # longer tag set later may hold the tag's first slots and the entry only the rest (a
        # zero-length tag's entry under a 1-bit one), so the entry is the first slot of the tag's
        # range that still holds it, and the header built below must select it (`_selected`).
        rows = self.st.rows[PIECE_TABLE[kind]]
        index = int(tag_bits or "0", 2) << (6 - len(tag_bits))
        if not (rows[index][0] and rows[index][1] == len(tag_bits)):
            index = next((i for i in range(index, index + (1 << (6 - len(tag_bits))))
                          if rows[i][0] and rows[i][1] == len(tag_bits)), None)
        if index is None:
            self.fail(f"no {tb.TABLE_NAMES[PIECE_TABLE[kind]]} table entry has tag '{tag}'")
        defined, tl, n, sh, ab = rows[index]
        if n < 0:
            self.fail("the tag's table entry shifts by more than its data length")
        s = tag_bits
        if kind == "normal" and ab:
            sex = self.number(f.get("sex", ""), "sextant", 0, 7)
            octant = self.number(f.get("oct", ""), "octant", 0, 7)
            u, v = self.values(f.get("uv", ""), "uv", 2)
            s += _bin(sex, 3) + _bin(octant, 3)
            for value in (u, v):
                if value < 0 or value >> sh >= (1 << n) or (value >> sh) << sh != value:
                    self.fail(f"u/v {value} does not fit {n} bits shifted by {sh}")
                s += _bin(value >> sh, n)
        else:
            comps = 3 if kind == "vertex" else 2 if kind == "normal" else 4 if self.st.cap else 3
            key = "duv" if kind == "normal" else ("abs" if ab else "d")
            if key not in f:
                self.fail(f"this {kind} tag's entry is {'absolute' if ab else 'relative'}: use {key}=")
            packed = 0           # the components' n-bit fields, one after the other
            half = (1 << (n - 1)) if n else 0
            for value in self.values(f[key], key, comps):
                q = value >> sh
                if q << sh != value or not (-half <= q < half if n else q == 0):
                    self.fail(f"value {value} does not fit {n} signed bits shifted by {sh}")
                packed = (packed << n) | (q & ((1 << n) - 1))
            s += _bin(packed, comps * n)
        spare = f.get("spare", "")
        if spare:
            self.bits_value(spare, "spare")
        if kind == "vertex":
            rm = _REP_MBP.get((f.get("rep"), f.get("mbp")))
            if rm is None:      # not a plain 0..3 and 0..1: the number checks say what is wrong
                rm = _bin(self.number(f.get("rep", ""), "rep", 0, 3), 2) + \
                    _bin(self.number(f.get("mbp", ""), "mbp", 0, 1), 1)
            if spare:
                self.fail("no spare bits in a vertex: rep/mbp fill the header")
            if len(s) < 3:
                self.fail("position subcommand shorter than 3 bits (no room for rep/mbp)")
            if len(s) >= 6:
                return self._selected(rows, index, s[:6], rm + s[6:], tag)
            combined = s + rm          # rep/mbp start in the header bits S leaves free
            return self._selected(rows, index, combined[:6], combined[6:], tag)
        if len(s) >= 6:
            if spare:
                self.fail("spare bits exist only for subcommands shorter than 6 bits")
            return self._selected(rows, index, s[:6], s[6:], tag)
        if spare and len(spare) != 6 - len(s):
            self.fail(f"spare needs {6 - len(s)} bits")
        return self._selected(rows, index, s + (spare or "0" * (6 - len(s))), "", tag)

    def _selected(self, rows, index: int, header: str, body: str, tag: str) -> tuple[str, str]:
        """(header, body), when the header's 6 bits select the table entry the fields were laid
        out for (slot `index`'s); else the listing names a tag the data would leave."""
        if rows[int(header, 2)] != rows[index]:
            self.fail(f"the data after tag '{tag}' selects another table entry (header bits {header})")
        return header, body
