"""What every command shares: logging to stderr, error handling, exit codes.

`run` executes a command body and turns every outcome into the contract's
exit code: `HwError` -> one line on stderr and its code; any other exception
-> "internal error" and exit 5 (traceback only with ``--debug``).
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import traceback
from typing import NoReturn

import click

from ..errors import ExitCode, HwError

log = logging.getLogger("hwtool")


class _StderrFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"{record.levelname.lower()}: {record.getMessage()}"


def setup_logging(*, verbose: bool = False, quiet: bool = False, debug: bool = False) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_StderrFormatter())
    log.handlers[:] = [handler]
    log.propagate = False
    log.setLevel(logging.DEBUG if debug else logging.INFO if verbose
                 else logging.ERROR if quiet else logging.WARNING)


def debug_enabled() -> bool:
    ctx = click.get_current_context(silent=True)
    while ctx is not None:
        if isinstance(ctx.obj, dict) and "debug" in ctx.obj:
            return bool(ctx.obj["debug"])
        ctx = ctx.parent
    return False


def fail(exc: HwError) -> NoReturn:
    click.echo(exc.one_line(), err=True)
    sys.exit(int(exc.exit_code))


def run(func):
    """Decorator for command bodies: map outcomes to exit codes (CONTRACT.md)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            code = func(*args, **kwargs)
        except HwError as exc:
            fail(exc)
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit):
            raise
        except BrokenPipeError:
            # The reader of our stdout went away (`hwtool inspect big.hwb | head`):
            # nothing more can be said there; stop quietly with the I/O code.
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            sys.exit(int(ExitCode.IO))
        except KeyboardInterrupt:
            click.echo("error: interrupted", err=True)
            sys.exit(130)
        except Exception as exc:  # a bug: say so, in one line unless --debug
            if debug_enabled():
                traceback.print_exc()
            click.echo(f"error: internal error: {type(exc).__name__}: {exc} [HW-E-INTERNAL]", err=True)
            sys.exit(int(ExitCode.INTERNAL))
        sys.exit(int(code or 0))

    return wrapper


LIMIT_FLAGS = (
    ("max_nodes", "Most nodes a file may hold or expand to (nested Instances counted expanded)."),
    ("max_depth", "Deepest node nesting a file may have."),
    ("max_vertices", "Most vertices one mesh, accessor or set of baked frames may have."),
    ("max_string_bytes", "Longest string or chunk a file may declare, in bytes."),
    ("max_link_depth", "Most Links followed one inside another."),
)


def limit_options(func):
    """The --max-* flags of the global caps against hostile input (CONTRACT.md, "Hostile and
    broken input"; defaults `options.Limits`): the command body gets them as `limits`."""
    from ..options import Limits

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        values = {name: kwargs.pop(name) for name, _ in LIMIT_FLAGS}
        return func(*args, limits=Limits(**values), **kwargs)

    for name, text in reversed(LIMIT_FLAGS):
        wrapper = click.option(f"--{name.replace('_', '-')}", name, type=click.IntRange(min=1),
                               default=getattr(Limits, name), show_default=True, help=text)(wrapper)
    return wrapper


def emit_json(text: str) -> None:
    """JSON reports go to stdout, alone."""
    sys.stdout.write(text)
    sys.stdout.flush()
