"""The `hwtool` command: a click group whose subcommands load lazily.

Each subcommand lives in its own module (``hwtool.cli.<name>``) exposing
``command``; only the one that runs is imported, which keeps cold start short.
"""

from __future__ import annotations

import importlib

import click

from .. import __version__
from .common import setup_logging

COMMANDS = {
    "convert": "Convert any supported input to any supported output.",
    "inspect": "Show what a file holds: node tree, counts, geometry statistics.",
    "validate": "Check a file against the rules of the HoloWeb spec.",
    "text2bin": "Assemble a .hwt text file into .hwb binary (lossless).",
    "bin2text": "Disassemble a .hwb binary file into .hwt text (lossless).",
    "preview": "Render a picture of the world at a time, in software.",
    "diff": "Measure how far two assets differ, geometrically and visually.",
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return list(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        try:
            module = importlib.import_module(f"hwtool.cli.{name.replace('-', '_')}")
        except ModuleNotFoundError as exc:
            if exc.name == f"hwtool.cli.{name}":
                return None
            raise
        return module.command

    def format_commands(self, ctx, formatter):
        rows = [(name, help_text) for name, help_text in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="hwtool")
@click.option("-v", "--verbose", is_flag=True, help="Log progress and details to stderr.")
@click.option("-q", "--quiet", is_flag=True, help="Log errors only.")
@click.option("--debug", is_flag=True, help="Log everything and show tracebacks of internal errors.")
@click.pass_context
def main(ctx: click.Context, verbose: bool, quiet: bool, debug: bool) -> None:
    """hwtool: author, convert, inspect and preview HoloWeb worlds (.hwb / .hwt).

    \b
      hwtool convert scene.glb -o scene.hwb
      hwtool inspect scene.hwb --json
      hwtool text2bin scene.hwt -o scene.hwb
      hwtool preview scene.hwb -o frame.png

    Exit codes: 0 ok, 1 input rejected or invalid, 2 usage error, 3 I/O error,
    4 unsupported feature, 5 internal error.
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    setup_logging(verbose=verbose, quiet=quiet, debug=debug)


def entry() -> None:
    """The console script and `python -m hwtool`: `main`, then the process ends at once.

    Tearing the interpreter down (freeing every module, object and array one by one) took
    35-50 ms after a baked conversion of 24_animation_pointer, a twentieth of the command, and
    nothing in it matters to a finished command.  So the atexit handlers run (logging, thread
    pools), stdout and stderr are flushed, and the process exits with `os._exit`.  A reader
    of stdout gone by then (`hwtool inspect big.hwb | head`) is the I/O exit code, quietly, as
    inside a command (`common.run`).

    OpenBLAS is held to one thread (unless the environment says otherwise) before numpy is
    imported: hwtool multiplies only small matrices, and OpenBLAS's idle worker spun on the
    second core for ~70 ms of a baked conversion, the core hwtool's own second thread needs."""
    import atexit
    import os
    import sys

    from ..errors import ExitCode

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code
    if code is None:
        code = 0
    elif not isinstance(code, int):   # as Python prints a non-integer exit status
        print(code, file=sys.stderr)
        code = 1
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):   # the reader went away (or stdout was closed)
        code = code or int(ExitCode.IO)
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    os._exit(code)
