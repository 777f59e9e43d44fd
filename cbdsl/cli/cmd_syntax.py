"""``cbdsl parse``, ``cbdsl fmt`` and ``cbdsl check``: the language's commands.

* ``cbdsl parse FILE [--json] [--ascii]`` or ``cbdsl parse --expr TEXT``: the
  tree, as an outline or as JSON.
* ``cbdsl fmt FILE… [--ascii] [--check | --write]`` or ``cbdsl fmt --expr
  TEXT``: the canonical text. Without ``--check`` or ``--write`` it is printed;
  ``--check`` names the files that would change and exits 1; ``--write``
  rewrites them in place.
* ``cbdsl check FILE…`` or ``cbdsl check --expr TEXT``: every problem in every
  file (syntax, names, arity, recursion, controller types, σ/τ symbols,
  header), compiler-style on stderr; exit 1 if there is an error.

``check`` goes on after a file it cannot read or check (even through a bug),
and its summary counts that file. Files are read by
:func:`cbdsl.source.read_source` (regular files up to 16 MiB, UTF-8).

Exit codes: 0 fine, 1 problems in the input, 2 usage or unreadable files, 70
an internal error in one of the checked files. These commands never import
pinocchio or numba.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]

#: The name diagnostics give to ``--expr`` text.
EXPR_SOURCE = "<expr>"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("parse", help="parse a policy (or one expression) and print its tree")
    p.add_argument("file", nargs="?", metavar="FILE", help="a policy file (.cb)")
    p.add_argument("--expr", metavar="TEXT", help="parse this composition expression instead")
    p.add_argument("--json", action="store_true", help="print the typed tree as JSON")
    p.add_argument("--ascii", action="store_true", help="write operators in ASCII in the outline")
    p.set_defaults(handler=run_parse)

    f = sub.add_parser("fmt", help="print policies (or one expression) in canonical form")
    f.add_argument("files", nargs="*", metavar="FILE", help="policy files (.cb)")
    f.add_argument("--expr", metavar="TEXT", help="format this composition expression instead")
    f.add_argument("--ascii", action="store_true", help="write <| -> <-> phi theta, not ◁ → ⇌ φ θ")
    mode = f.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 naming files that would change")
    mode.add_argument("--write", action="store_true", help="rewrite the files in place")
    f.set_defaults(handler=run_fmt)

    c = sub.add_parser("check", help="report every problem in policies (or one expression)")
    c.add_argument("files", nargs="*", metavar="FILE", help="policy files (.cb)")
    c.add_argument("--expr", metavar="TEXT", help="check this composition expression instead")
    c.set_defaults(handler=run_check)


def _source(files: list[str], expr: str | None, command: str) -> None:
    from cbdsl.errors import UsageError

    if expr is not None and files:
        raise UsageError(f"cbdsl {command}: give files or --expr, not both")
    if expr is None and not files:
        raise UsageError(f"cbdsl {command}: give a policy file or --expr TEXT")
    if expr is not None:
        try:
            expr.encode("utf-8")
        except UnicodeEncodeError:
            raise UsageError(f"cbdsl {command}: the --expr text is not valid UTF-8") from None


def _read(path: str) -> str:
    from cbdsl.source import read_source

    return read_source(path)


def _report(diagnostics: Any, text: str) -> None:
    for d in diagnostics:
        print(d.render(text), file=sys.stderr)


def run_parse(args: argparse.Namespace) -> int:
    from cbdsl.errors import CbdslSyntaxError
    from cbdsl.syntax import outline_expression, outline_policy, parse_expression, parse_policy

    _source([args.file] if args.file else [], args.expr, "parse")
    text = args.expr if args.expr is not None else _read(args.file)
    try:
        if args.expr is not None:
            tree: Any = parse_expression(text, file=EXPR_SOURCE)
            shown = outline_expression(tree, ascii=args.ascii)
        else:
            tree = parse_policy(text, file=args.file)
            shown = outline_policy(tree, ascii=args.ascii)
    except CbdslSyntaxError as exc:
        _report(exc.diagnostics, text)
        return exc.exit_code
    print(tree.model_dump_json(indent=2) if args.json else shown)
    return 0


def run_fmt(args: argparse.Namespace) -> int:
    from cbdsl.errors import CbdslError, CbdslSyntaxError, UsageError, terminal_safe
    from cbdsl.syntax import format_expression, format_policy, parse_expression, parse_policy

    _source(args.files, args.expr, "fmt")
    if args.expr is not None:
        if args.check or args.write:
            raise UsageError("cbdsl fmt: --check and --write work on files, not --expr")
        try:
            expr = parse_expression(args.expr, file=EXPR_SOURCE)
        except CbdslSyntaxError as exc:
            _report(exc.diagnostics, args.expr)
            return exc.exit_code
        print(format_expression(expr, ascii=args.ascii))
        return 0
    status = 0
    for path in args.files:
        try:
            text = _read(path)
            formatted = format_policy(parse_policy(text, file=path), ascii=args.ascii)
        except CbdslSyntaxError as exc:
            _report(exc.diagnostics, text)
            status = max(status, exc.exit_code)
            continue
        except CbdslError as exc:
            print(exc.render(), file=sys.stderr)
            status = max(status, exc.exit_code)
            continue
        if args.check:
            if formatted != text:
                print(f"would reformat {terminal_safe(path)}", file=sys.stderr)
                status = max(status, 1)
        elif args.write:
            if formatted != text:
                _write(path, formatted)
                print(f"reformatted {terminal_safe(path)}", file=sys.stderr)
        else:
            sys.stdout.write(formatted)
    return status


def _write(path: str, text: str) -> None:
    import tempfile

    from cbdsl.errors import CbdslIOError

    target = Path(path)
    try:
        fd, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as out:
            out.write(text)
        os.replace(temp, target)
    except OSError as exc:
        raise CbdslIOError(f"cannot write {path}: {exc.strerror or exc}") from None


def _diagnostics(name: str, given: str | None) -> tuple[list[Any], str]:
    """The diagnostics of one file (or ``--expr`` text) and its text; raises what stops it."""
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.errors import CbdslSyntaxError
    from cbdsl.syntax import check_expression, parse_expression, parse_policy

    text = given if given is not None else _read(name)
    try:
        if given is not None:
            return check_expression(parse_expression(text, file=name), file=name), text
        return check_with_binding(parse_policy(text, file=name)), text
    except CbdslSyntaxError as exc:
        return list(exc.diagnostics), text


def run_check(args: argparse.Namespace) -> int:
    """Check every file, whatever goes wrong with one of them, then print the summary."""
    from cbdsl.cli.app import INTERNAL_ERROR
    from cbdsl.errors import CbdslError, Severity, terminal_safe

    _source(args.files, args.expr, "check")
    sources = (
        [(EXPR_SOURCE, args.expr)] if args.expr is not None else [(f, None) for f in args.files]
    )
    status = 0
    errors = warnings = 0
    for name, given in sources:
        try:
            diagnostics, text = _diagnostics(name, given)
        except CbdslError as exc:  # unreadable, or a robot or world file that is wrong
            print(exc.render(), file=sys.stderr)
            status = max(status, exc.exit_code)
            errors += len(exc.diagnostics)
            continue
        except BrokenPipeError:
            raise
        except Exception as exc:  # a bug in cbdsl: said, and the other files still checked
            if os.environ.get("CBDSL_DEBUG"):
                raise
            print(
                f"cbdsl: internal error checking {terminal_safe(name)}: "
                f"{type(exc).__name__}: {terminal_safe(str(exc))}\n"
                "  this is a bug in cbdsl; run again with CBDSL_DEBUG=1 for a traceback",
                file=sys.stderr,
            )
            status = max(status, INTERNAL_ERROR)
            errors += 1
            continue
        _report(diagnostics, text)
        n_errors = sum(d.severity is Severity.ERROR for d in diagnostics)
        errors += n_errors
        warnings += sum(d.severity is Severity.WARNING for d in diagnostics)
        if n_errors:
            status = max(status, 1)
    if errors or warnings:
        summary = f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}"
        print(f"{summary} in {len(sources)} file{'s' * (len(sources) != 1)}", file=sys.stderr)
    return status
