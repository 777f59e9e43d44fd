"""``python -m cbdsl.scenarios``: generate scenarios, run them, print the figures as JSON.

    python -m cbdsl.scenarios --count 2 --robots pioneer2_edubot --modes projection search \\
        --backend kinematic --seed 0 --out out/scenarios

Runs every ``(seed, robot, kind, mode)`` for seeds ``S … S+N−1``, appends one
JSON row per run to ``OUT/rows.jsonl`` (with the world and policy files under
``OUT/worlds`` and ``OUT/policies``), and prints :func:`cbdsl.scenarios.suite.figures`
of this invocation's rows. ``--jobs 2`` runs two scenarios at a time;
``--from OUT/rows.jsonl`` runs nothing and prints the figures of rows already
recorded; ``--markdown`` prints them as the table of docs/scenarios.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cbdsl.scenarios.generate import KINDS

ROBOTS = ("pioneer2_edubot", "so100_rover", "tiago")
MODES = ("projection", "search", "nullspace")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 tasks.py scenarios", description=__doc__)
    p.add_argument("--count", type=int, default=1, help="seeds per robot and kind (default 1)")
    p.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=ROBOTS)
    p.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    p.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    p.add_argument("--backend", choices=("kinematic", "pymunk"), default="kinematic")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--out", type=Path, default=Path("out/scenarios"))
    p.add_argument("--jobs", type=int, default=1, help="scenarios run at a time (default 1)")
    p.add_argument(
        "--from",
        dest="rows",
        type=Path,
        default=None,
        metavar="ROWS",
        help="run nothing: the figures of the rows in a rows.jsonl file",
    )
    p.add_argument("--markdown", action="store_true", help="print a Markdown table, not JSON")
    return p


def _specs(args) -> list[tuple[str, str, int, str]]:
    return [
        (kind, robot, args.seed + i, mode)
        for i in range(args.count)
        for robot in args.robots
        for kind in args.kinds
        for mode in args.modes
    ]


def main(argv: list[str] | None = None) -> int:
    from cbdsl.scenarios.suite import figures, run_spec, table

    args = parser().parse_args(argv)
    if args.rows is not None:
        try:
            text = args.rows.read_text(encoding="utf-8")
        except OSError as exc:
            print(f"error: cannot read {args.rows}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        rows = [json.loads(line) for line in text.splitlines() if line.strip()]
        print(table(rows) if args.markdown else json.dumps(figures(rows), indent=2))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    rows_path = args.out / "rows.jsonl"
    work = [(s, args.out, args.backend) for s in _specs(args)]
    rows = []

    def keep(row: dict) -> None:
        rows.append(row)
        with rows_path.open("a", encoding="utf-8") as f:
            f.write(json.dumps(row, ensure_ascii=False) + "\n")
        print(
            f"{row['kind']} {row['robot']} seed {row['seed']} {row['mode']}: "
            f"{row.get('outcome')} ({row.get('wall_s', 0):.0f} s)",
            file=sys.stderr,
            flush=True,
        )

    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            for row in pool.imap_unordered(run_spec, work):
                keep(row)
    else:
        for item in work:
            keep(run_spec(item))
    print(table(rows) if args.markdown else json.dumps(figures(rows), indent=2, ensure_ascii=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
