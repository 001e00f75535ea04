"""The `.hwt` text form (docs/hwt-format.md): `writer.to_text`, `parser.from_text`.

`lexer` tokenizes (with line:column), `values` prints exact numbers and
strings; node structure and labels follow `hwtool.binary.structure`.
"""
