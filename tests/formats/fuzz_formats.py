"""Coverage-guided fuzzing of the .hwb and .hwt readers with atheris (CONTRACT.md).

    pip install atheris
    python tests/formats/fuzz_formats.py tests/formats/fuzz_corpus -max_total_time=60

Any exception other than an HwError is a finding (atheris saves the input as
crash-*; move it into fuzz_corpus/ so `test_fuzz_corpus.py` replays it).
The binary target recomputes the CRC-32 over the fuzzed bytes, so mutations
reach the record parser instead of stopping at the checksum; whatever
decodes must re-encode to the same bytes.  Inputs that are UTF-8 also go to
the text parser; whatever parses must give canonical, idempotent text.
"""

from __future__ import annotations

import struct
import sys
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def check_one(data: bytes) -> None:
    """The property every input must satisfy; shared with the pytest corpus replay."""
    from hwtool.binary.reader import from_bytes
    from hwtool.binary.writer import to_bytes
    from hwtool.errors import HwError
    from hwtool.text.parser import from_text
    from hwtool.text.writer import to_text

    framed = data + struct.pack(">I", zlib.crc32(data))
    try:
        scene = from_bytes(framed)
    except HwError:
        pass
    else:
        assert to_bytes(scene) == framed
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    try:
        scene = from_text(text)
    except HwError:
        return
    canonical = to_text(scene)
    assert to_text(from_text(canonical)) == canonical


def main() -> None:
    import atheris

    with atheris.instrument_imports():
        import hwtool.binary.codec  # noqa: F401
        import hwtool.binary.reader  # noqa: F401
        import hwtool.binary.structure  # noqa: F401
        import hwtool.binary.writer  # noqa: F401
        import hwtool.model.ucoord  # noqa: F401
        import hwtool.text.lexer  # noqa: F401
        import hwtool.text.parser  # noqa: F401
        import hwtool.text.values  # noqa: F401
        import hwtool.text.writer  # noqa: F401
    atheris.Setup(sys.argv, check_one)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
