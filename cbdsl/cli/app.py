"""Argument parsing, dispatch and the error boundary of the ``cbdsl`` command.

Each subcommand lives in its own module under :mod:`cbdsl.cli` and provides
``register(subparsers)``, which adds its parser and sets ``handler`` to a
function ``(args) -> int``. Handlers import what they need lazily.

Exit codes: 0 success, 1 a problem in the user's input (policy, robot or world
file), 2 a usage or I/O problem, 3 a run that failed or timed out (``cbdsl
run``: 0 means it converged), 70 an internal error (a bug in cbdsl; set
``CBDSL_DEBUG=1`` to see its traceback), 130 interrupted by SIGINT (Ctrl-C),
143 by SIGTERM (``cbdsl run`` writes its files, marked ``interrupted``, first).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

#: The modules that register subcommands, in the order ``cbdsl --help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "cbdsl.cli.cmd_syntax",
    "cbdsl.cli.cmd_robot",
    "cbdsl.cli.cmd_world",
    "cbdsl.cli.cmd_armlut",
    "cbdsl.cli.cmd_cache",
    "cbdsl.cli.cmd_fields",
    "cbdsl.cli.cmd_run",
    "cbdsl.cli.cmd_sweep",
    "cbdsl.cli.cmd_repl",
    "cbdsl.cli.cmd_bench",
)

INTERNAL_ERROR = 70


class _Parser(argparse.ArgumentParser):
    """argparse with our usage-error format (``cbdsl: error: …``, exit code 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="cbdsl",
        description="Compose reactive robot controllers by the control basis method.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``cbdsl`` command; returns the exit code (the console script exits with it)."""
    from cbdsl.errors import CbdslError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CbdslError as exc:
        sys.stdout.flush()
        print(exc.render(), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        sys.stdout.flush()
        print("cbdsl: interrupted", file=sys.stderr)
        return int(getattr(exc, "exit_code", 130))
    except BrokenPipeError:
        # the reader went away (``cbdsl parse … | head``); not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:
        if os.environ.get("CBDSL_DEBUG"):
            raise
        sys.stdout.flush()
        from cbdsl.errors import terminal_safe

        print(
            f"cbdsl: internal error: {type(exc).__name__}: {terminal_safe(str(exc))}\n"
            "  this is a bug in cbdsl; run again with CBDSL_DEBUG=1 for a traceback",
            file=sys.stderr,
        )
        return INTERNAL_ERROR


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
