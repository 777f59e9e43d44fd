"""``cbdsl bench [--quick] [--json] [--only SUITE …] [--list]``: run the benchmark suites.

Every suite runs on a plain install; a figure whose same-run reference needs the
``bench`` extra (scipy, pyamg) is measured alone and carries a note saying so.
``--list`` names the suites (importing each, so a suite that cannot load says so).
"""

from __future__ import annotations

import argparse
import importlib
import json

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run the benchmarks and print their figures")
    p.add_argument("--quick", action="store_true", help="fewer repeats and smaller cases")
    p.add_argument("--json", action="store_true", help="print a JSON list of records")
    p.add_argument(
        "--markdown", action="store_true", help="print a Markdown table with the machine"
    )
    p.add_argument("--only", nargs="+", default=(), metavar="SUITE", help="run only these suites")
    p.add_argument("--list", action="store_true", help="name the suites and exit")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from cbdsl.bench.runner import SUITES, run_suites
    from cbdsl.errors import UsageError

    known = [s.rsplit(".", 1)[-1] for s in SUITES]
    unknown = [s for s in args.only if s not in known]
    if unknown:
        raise UsageError(f"unknown benchmark suite {unknown[0]!r}", choices=known)
    if args.list:
        for name, short in zip(SUITES, known, strict=True):
            doc = (importlib.import_module(name).__doc__ or "").strip().splitlines()
            print(f"{short:<12} {doc[0] if doc else ''}")
        return 0
    records = run_suites(quick=args.quick, only=args.only)
    if args.json:
        print(json.dumps([r.model_dump() for r in records], indent=2))
        return 0
    if args.markdown:
        from cbdsl.bench.markdown import markdown_report
        from cbdsl.bench.runner import machine_summary

        print(markdown_report(records, machine_summary()), end="")
        return 0
    for r in records:
        target = "" if r.target is None else f"  target {r.target:g} {r.unit}"
        ref = ""
        if r.reference is not None and r.ratio is not None:
            ref = f"  vs {r.reference}: {r.reference_value:.4g} {r.unit} (ratio {r.ratio:.3g})"
        flag = {True: "ok  ", False: "MISS", None: "    "}[r.meets_target]
        note = f"  ({r.note})" if r.note else ""
        print(f"{flag} {r.name:<48} {r.value:>12.4g} {r.unit}{target}{ref}{note}")
    return 0
