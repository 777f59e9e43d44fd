"""``python -m fuzz [--budget N] [--seed S] [--kinds k,…] [--state FILE]``: run a campaign.

The state file keeps the next case of each kind, so a second run with the same
seed goes on where the first stopped. Failures are appended, with their inputs,
to ``failures.jsonl`` beside the state file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fuzz.generators import KINDS, ROOT
from fuzz.runner import Campaign, Worker, summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fuzz", description=__doc__.splitlines()[0])
    p.add_argument("--budget", type=int, default=1000, help="cases to run (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--kinds", default=",".join(KINDS), help=f"comma list of {', '.join(KINDS)}")
    p.add_argument("--state", type=Path, default=ROOT / "out" / "fuzz" / "state.json")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds before a hang")
    args = p.parse_args(argv)
    kinds = tuple(k for k in args.kinds.split(",") if k)
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or args.budget < 0:
        p.error(f"unknown kinds {unknown}" if unknown else "--budget must be ≥ 0")
    campaign = Campaign.load(args.seed, args.state, kinds)
    cache = args.state.parent / "cache"
    worker = Worker(timeout=args.timeout, cache_dir=cache)
    failures = args.state.parent / "failures.jsonl"
    try:
        totals = campaign.run(
            args.budget,
            worker,
            failures,
            progress=lambda c: print(summary(c.totals), file=sys.stderr, flush=True),
        )
    finally:
        worker.close()
    print(summary(totals))
    for kind in kinds:
        bad = sum(
            totals[f"{f}:{kind}"] for f in ("traceback", "internal", "signal", "hang", "unlocated")
        )
        print(f"  {kind:<7} {totals[f'inputs:{kind}']:>6} inputs, {bad} failures")
    print(f"state {args.state}; failures in {failures}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
