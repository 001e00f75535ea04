"""The `.hwb` binary form (docs/hwb-format.md): `writer.to_bytes`, `reader.from_bytes`.

`structure` holds what both file forms share: pre-order numbering, tree and
reference checks, and `UnknownNode` (a record of a kind this hwtool does not
know, kept verbatim); `codec` compiles one encoder/decoder per node kind.
"""
