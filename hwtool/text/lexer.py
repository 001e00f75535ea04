"""The `.hwt` tokenizer (docs/hwt-format.md, "Tokens").

A pull scanner: the parser asks for one token at a time, and for the two raw
blocks whose insides are not tokens (``hex { ... }`` and the geometry
``commands { ... }`` listing) it asks for the raw text instead.  Every token
carries its line and column (1-based) so errors say exactly where.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import FormatError, at_line

_TOKEN = re.compile(r"""
    (?P<ws>[ \t\r\n]+|\#[^\n]*)
  | (?P<number>[+-]?(?:0[xX][0-9a-fA-F]+|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf\b))
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<label>@[A-Za-z0-9_]+)
  | (?P<string>")
  | (?P<punct>[{}\[\]()|,])
""", re.VERBOSE)

_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", '"': '"', "\\": "\\", "0": "\0"}
_STRING_RUN = re.compile(r'[^"\\\n]+')


@dataclass(frozen=True)
class Token:
    kind: str    # ident, number, label, string, punct, eof
    text: str    # the source text (for strings: the decoded value)
    line: int
    col: int

    def describe(self) -> str:
        if self.kind == "eof":
            return "end of file"
        if self.kind == "string":
            return "a string"
        return f"'{self.text}'"


def syntax_error(message: str, line: int, col: int) -> FormatError:
    return FormatError(message, code="HW-E-HWT-SYNTAX", where=at_line(line, col))


class Lexer:
    def __init__(self, text: str):
        self.text = text
        self.pos = 0
        self.line = 1
        self.line_start = 0
        self._peeked: Token | None = None

    # --- position bookkeeping -------------------------------------------------
    def _advance_to(self, end: int) -> None:
        newlines = self.text.count("\n", self.pos, end)
        if newlines:
            self.line += newlines
            self.line_start = self.text.rindex("\n", self.pos, end) + 1
        self.pos = end

    def where(self, pos: int | None = None) -> tuple[int, int]:
        pos = self.pos if pos is None else pos
        return self.line, pos - self.line_start + 1

    # --- tokens -----------------------------------------------------------------
    def peek(self) -> Token:
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked

    def next(self) -> Token:
        tok = self.peek()
        self._peeked = None
        return tok

    def _scan(self) -> Token:
        text = self.text
        while True:
            if self.pos >= len(text):
                line, col = self.where()
                return Token("eof", "", line, col)
            m = _TOKEN.match(text, self.pos)
            if m is None:
                line, col = self.where()
                ch = text[self.pos]
                raise syntax_error(f"unexpected character {ch!r}", line, col)
            kind = m.lastgroup
            if kind == "ws":
                self._advance_to(m.end())
                continue
            line, col = self.where()
            if kind == "string":
                value = self._string(m.end(), line, col)
                return Token("string", value, line, col)
            self._advance_to(m.end())
            return Token(kind, m.group(), line, col)

    def _string(self, pos: int, line: int, col: int) -> str:
        text = self.text
        out: list[str] = []
        while True:
            run = _STRING_RUN.match(text, pos)
            if run:
                out.append(run.group())
                pos = run.end()
            if pos >= len(text) or text[pos] == "\n":
                raise syntax_error("unterminated string (strings end on the same line; "
                                   "write a line break as \\n)", line, col)
            ch = text[pos]
            if ch == '"':
                self._advance_to(pos + 1)
                return "".join(out)
            # a backslash escape
            esc = text[pos + 1:pos + 2]
            if esc in _ESCAPES:
                out.append(_ESCAPES[esc])
                pos += 2
                continue
            width = {"x": 2, "u": 4, "U": 8}.get(esc)
            digits = text[pos + 2:pos + 2 + width] if width else ""
            if width is None or len(digits) != width or not all(c in "0123456789abcdefABCDEF" for c in digits):
                self._advance_to(pos)
                eline, ecol = self.where()
                raise syntax_error("bad escape in string (known: \\n \\t \\r \\0 \\\" \\\\ "
                                   "\\xHH \\uHHHH \\UHHHHHHHH)", eline, ecol)
            code = int(digits, 16)
            if code > 0x10FFFF:
                self._advance_to(pos)
                eline, ecol = self.where()
                raise syntax_error(f"\\U{digits} is beyond Unicode", eline, ecol)
            out.append(chr(code))
            pos += 2 + width

    # --- raw blocks -------------------------------------------------------------
    def raw_block(self) -> tuple[str, int, int]:
        """The text up to the next '}' (which is consumed), for ``hex { ... }``.

        Returns (text, line, col) of the block's start.  ``#`` comments inside
        are dropped.
        """
        if self._peeked is not None:
            raise RuntimeError("raw_block after peek")  # a parser bug, not input
        line, col = self.where()
        text = self.text
        pos = self.pos
        parts: list[str] = []
        while True:
            close = text.find("}", pos)
            if close < 0:
                raise syntax_error("unterminated block: expected '}'", line, col)
            hash_ = text.find("#", pos, close)  # bounded: no rescans of the rest of the file
            if 0 <= hash_ < close:  # a comment: skip to the end of its line ('}' in it too)
                parts.append(text[pos:hash_])
                eol = text.find("\n", hash_)
                pos = len(text) if eol < 0 else eol
                continue
            parts.append(text[pos:close])
            self._advance_to(close + 1)
            return "".join(parts), line, col

    def raw_lines(self) -> tuple[list[tuple[str, int]], int, int]:
        """Lines up to a line holding only '}' (consumed), for a command listing.

        Returns ([(line text, line number)], line, col) of the block's start;
        the rest of the opening line must be empty or a comment.
        """
        if self._peeked is not None:
            raise RuntimeError("raw_lines after peek")  # a parser bug, not input
        line, col = self.where()
        text = self.text
        eol = text.find("\n", self.pos)
        eol = len(text) if eol < 0 else eol
        rest = text[self.pos:eol].strip()
        if rest and not rest.startswith("#"):
            raise syntax_error("a command listing starts on the line after '{'", line, col)
        lines: list[tuple[str, int]] = []
        pos, number = eol + 1, line + 1
        while pos <= len(text):
            eol = text.find("\n", pos)
            eol = len(text) if eol < 0 else eol
            content = text[pos:eol]
            if content.strip() == "}":
                self._advance_to(eol)
                return lines, line, col
            lines.append((content.rstrip(), number))
            pos, number = eol + 1, number + 1
        raise syntax_error("unterminated command listing: expected a line holding only '}'",
                           line, col)
