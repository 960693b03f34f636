"""Command line: a thin layer over the public API.

Every command takes ``--preset NAME|PATH``; bad input ends with one line on stderr and exit
code 2.  ``--json`` prints one JSON object on stdout and nothing else; warnings (``mfi: warning:
...``, e.g. for an implausible preset) and progress go to stderr.
"""

from __future__ import annotations

import difflib
import sys
from typing import Annotated

import typer

import mfi
from mfi.cli import common as _common
from mfi.cli.common import _check_attitude, app  # noqa: F401
from mfi.errors import MfiInputError

# the command modules register their commands on ``app`` in this order (``mfi --help``)
from mfi.cli import model as _model_commands  # noqa: E402,F401  isort: skip
from mfi.cli import flight as _flight_commands  # noqa: E402,F401  isort: skip
from mfi.cli import studies as _study_commands  # noqa: E402,F401  isort: skip
from mfi.cli import track as _track_commands  # noqa: E402,F401  isort: skip
from mfi.cli.model import _identify_lines  # noqa: E402,F401  isort: skip
from mfi.codehash import kernels_cold

__all__ = ["app", "main"]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mfi {mfi.__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: Annotated[bool, typer.Option(
        "--version", callback=_version, is_eager=True, help="Print the version and exit.")
        ] = False) -> None:
    """mfi: flight simulation and hover control of micromechanical flying insects."""


def _compile_notice(args: list[str]) -> None:
    """One line on stderr when the kernels of this code version are not compiled yet."""

    asks_help = not args or any(a in ("-h", "--help", "--version") for a in args)
    if not asks_help and kernels_cold():  # help and --version hash nothing
        sys.stderr.write("mfi: compiling the numerical kernels on first use (10 s to a minute, "
                         "once per installed version)\n")


#: Exit code of an interrupted command (128 + SIGINT, the shell's convention).  Typer (0.29)
#: catches a KeyboardInterrupt raised in a command and, without standalone mode, *returns* this
#: code instead of raising; no mfi command exits with it by ``typer.Exit``.
_INTERRUPTED = 130


def main(argv: list[str] | None = None) -> None:
    """Console entry point: one-line errors with exit code 2 for bad input."""
    args = sys.argv[1:] if argv is None else list(argv)
    _common._NO_PROGRESS = "--json" in args  # one JSON object on stdout, nothing moving
    _compile_notice(args)
    try:
        rc = app(args=args or ["--help"], standalone_mode=False, prog_name="mfi")
        if rc == _INTERRUPTED:  # a KeyboardInterrupt in a command, turned into a code by typer
            raise KeyboardInterrupt
        if isinstance(rc, int) and rc:  # click returns an Exit's code without standalone mode
            sys.exit(rc)
    except MfiInputError as e:
        sys.stderr.write(f"mfi: error: {e}\n")
        sys.exit(2)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        sys.stderr.write("mfi: interrupted\n")
        sys.exit(_INTERRUPTED)
    except typer.TyperException as e:  # usage errors: unknown option, bad value, ...
        sys.stderr.write(f"mfi: error: {_usage_message(e)}\n")
        sys.exit(2)


#: how alike an unknown option must be to a real one to be suggested (difflib's ratio); click's
#: own 0.6 offers --gust and --out for --bogus
_SUGGEST_CUTOFF = 0.75


def _usage_message(e) -> str:
    """One line for a usage error: what was wrong, a close option if there is one, and where
    the options are listed."""
    ctx = getattr(e, "ctx", None)
    sub = ctx is not None and ctx.info_name != "mfi"
    where = f"mfi {ctx.info_name}" if sub else "mfi"
    name = getattr(e, "option_name", None)
    if name is None or ctx is None:
        msg = e.format_message() if hasattr(e, "format_message") else str(e)
        msg = " ".join(msg.split()).removesuffix(".")  # "No such command 'fly'." + "; see"
        return f"{msg}; see '{where} --help'"
    if not sub:  # ``mfi --seed 3``: the option may belong to a command
        names = ctx.command.list_commands(ctx)
        having = [c for c in names if name in _long_options(ctx.command.get_command(ctx, c))]
        which = (f"it is an option of {', '.join(having)}, e.g. 'mfi {having[0]} {name} ...'"
                 if having else f"no command has it either (commands: {', '.join(names)})")
        return (f"mfi itself has no option {name}; options follow the command, and {which}; "
                "see 'mfi --help'")
    known = {o.lstrip("-"): o for o in _long_options(ctx.command)}
    close = difflib.get_close_matches(name.lstrip("-"), known, n=1, cutoff=_SUGGEST_CUTOFF)
    hint = f"; did you mean {known[close[0]]}?" if close else ""
    return f"{where} has no option {name}{hint} (see '{where} --help' for its options)"


def _long_options(command) -> list[str]:
    """The ``--long`` option names of a click command."""
    return [o for p in command.params for o in (*p.opts, *p.secondary_opts) if o.startswith("--")]


if __name__ == "__main__":
    main()
