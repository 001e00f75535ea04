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


def fail(exc: HwError) -> "NoReturn":  # noqa: F821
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


def emit_json(text: str) -> None:
    """JSON reports go to stdout, alone."""
    sys.stdout.write(text)
    sys.stdout.flush()
