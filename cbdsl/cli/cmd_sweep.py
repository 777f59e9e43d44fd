"""``cbdsl sweep POLICY --seeds N --out DIR``: many runs under drawn faults, and their statistics.

    cbdsl sweep policies/experiment1.cb --seeds 50 \\
        --perturb policies/perturb/experiment1.toml --jobs 2 --out out/sweep1

A thin shell over :mod:`cbdsl.sweep` (``docs/robustness.md``). The runs are
the cross product of ``--robot``, ``--world`` and ``--subject-to`` (each
repeatable; none: the policy's own) and the seeds; each run's files go into
``DIR/runs/<id>/``, one row per run into ``DIR/sweep.csv``, the statistics into
``DIR/sweep.json``, the figure into ``DIR/sweep.png`` and an overview into
``DIR/index.html``. SIGINT and SIGTERM end the sweep keeping every finished
run; ``--resume`` continues it.

Exit codes: 0 the sweep is complete; 1 bad input; 2 a usage or I/O problem;
130 interrupted by SIGINT, 143 by SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys

__all__ = ["register", "resume_command"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a policy over many seeds under drawn perturbations; success statistics",
        epilog="exit codes: 0 complete, 1 bad input, 2 usage or I/O, 130 SIGINT, 143 SIGTERM. "
        "The files and the perturbation spec: docs/robustness.md.",
    )
    p.add_argument("policy", help="a .cb policy file")
    p.add_argument("--seeds", type=int, required=True, metavar="N", help="runs per combination")
    p.add_argument(
        "--first-seed", type=int, default=0, metavar="S", help="the first seed (default 0)"
    )
    p.add_argument(
        "--robot",
        action="append",
        default=[],
        metavar="NAME",
        help="run on this robot (repeatable; default: the policy's)",
    )
    p.add_argument(
        "--world",
        action="append",
        default=[],
        metavar="NAME",
        help="run in this world (repeatable; default: the policy's)",
    )
    p.add_argument(
        "--subject-to",
        action="append",
        default=[],
        choices=("projection", "search", "nullspace"),
        help="run in this subject-to mode (repeatable; default: the policy's)",
    )
    p.add_argument(
        "--perturb",
        default=None,
        metavar="SPEC.toml",
        help="the perturbations' distributions (policies/perturb/*.toml; default: none)",
    )
    p.add_argument("--backend", choices=("pymunk", "kinematic"), default="pymunk")
    p.add_argument(
        "--max-time",
        type=float,
        default=60.0,
        metavar="S",
        help="simulated time limit of each run [s] (default 60)",
    )
    p.add_argument(
        "--period", type=float, default=0.05, metavar="S", help="control period [s] (default 0.05)"
    )
    p.add_argument(
        "--jobs", type=int, default=None, metavar="J", help="worker processes (default: cores)"
    )
    p.add_argument("--engine", choices=("local", "dask"), default="local")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="with --engine dask: a running scheduler, tcp://HOST:PORT (default: a LocalCluster)",
    )
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    p.add_argument("--reports", action="store_true", help="also write each run's report.html")
    p.add_argument("--json", action="store_true", help="print sweep.json instead of a summary")
    p.add_argument("--out", required=True, metavar="DIR", help="the sweep's folder")
    p.set_defaults(handler=run)


def resume_command(args: argparse.Namespace) -> str:
    """The command line that resumes the sweep ``args`` describe."""
    words = ["cbdsl", "sweep", args.policy, "--seeds", str(args.seeds)]
    if args.first_seed:
        words += ["--first-seed", str(args.first_seed)]
    for flag, values in (("--robot", args.robot), ("--world", args.world)):
        for v in values:
            words += [flag, v]
    for m in args.subject_to:
        words += ["--subject-to", m]
    if args.perturb is not None:
        words += ["--perturb", args.perturb]
    words += ["--backend", args.backend, "--max-time", f"{args.max_time:g}"]
    words += ["--period", f"{args.period:g}", "--engine", args.engine]
    if args.jobs is not None:
        words += ["--jobs", str(args.jobs)]
    if args.scheduler is not None:
        words += ["--scheduler", args.scheduler]
    if args.reports:
        words.append("--reports")
    return shlex.join([*words, "--out", args.out, "--resume"])


def _check(args: argparse.Namespace) -> None:
    from cbdsl.errors import UsageError
    from cbdsl.running.settings import check_setting

    if args.seeds < 1:
        raise UsageError(f"--seeds must be a whole number ≥ 1 (got {args.seeds})")
    check_setting("seed", args.first_seed, flag="--first-seed")
    check_setting("max_time", args.max_time, flag="--max-time")
    check_setting("period", args.period, flag="--period")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be a whole number ≥ 1 (got {args.jobs})")
    if args.scheduler is not None and args.engine != "dask":
        raise UsageError("--scheduler needs --engine dask")
    for flag, values in (("--robot", args.robot), ("--world", args.world)):
        if len(set(values)) != len(values):
            raise UsageError(f"{flag} names the same value twice")


def _lines(stats: dict) -> list[str]:
    out = []
    for g in stats["groups"]:
        low, high = g["wilson95"]
        line = (
            f"{g['robot']} {g['world']} {g['mode']}: {g['successes']} of {g['runs']} succeeded "
            f"({100 * g['success_rate']:.1f} %, Wilson 95 % {100 * low:.1f}–{100 * high:.1f} %)"
        )
        conv = g["converge_time_s"]
        if conv:
            line += f"; converged in {conv['p50']:.1f} s (median), {conv['p95']:.1f} s (p95)"
        out.append(line)
        extra = [
            f"runs with contacts: base {g['runs_with_base_contacts']}, "
            f"arm {g['runs_with_arm_contacts']}"
        ]
        if g["knocks_hit"]:
            extra.append(f"knocks recovered {g['knocks_recovered']} of {g['knocks_hit']}")
        if g["runs_with_retries"]:
            extra.append(
                f"runs with ⇌ retries {g['runs_with_retries']} ({g['retried_successes']} succeeded)"
            )
        hand = g["hand_error_max_m"]
        if hand:
            extra.append(f"worst hand error after reaching p95 {hand['p95']:.3f} m")
        out.append("  " + "; ".join(extra))
    return out


def run(args: argparse.Namespace) -> int:
    import contextlib

    from cbdsl.running import signals_interrupt
    from cbdsl.running.progress import progress_wanted
    from cbdsl.sweep import SweepInterrupted, load_perturb_spec, make_engine, plan_sweep, run_sweep
    from cbdsl.sweep.progress import SweepProgress

    with signals_interrupt():
        _check(args)
        spec = load_perturb_spec(args.perturb) if args.perturb is not None else None
        plan = plan_sweep(
            args.policy,
            seeds=args.seeds,
            first_seed=args.first_seed,
            robots=args.robot,
            worlds=args.world,
            modes=args.subject_to,
            spec=spec,
            backend=args.backend,
            max_time=args.max_time,
            period=args.period,
            out=args.out,
            report=args.reports,
        )
        with contextlib.ExitStack() as stack:
            bar: list[SweepProgress] = []

            def started(total: int, done: int, successes: int) -> None:
                if done:
                    print(f"resuming: {done} of {total} runs complete", file=sys.stderr)
                if progress_wanted(json=args.json):
                    bar.append(stack.enter_context(SweepProgress(total, done, successes)))

            try:
                result = run_sweep(
                    plan,
                    args.out,
                    lambda: make_engine(args.engine, args.jobs, args.scheduler),
                    resume=args.resume,
                    on_start=started,
                    on_row=lambda row: bar[0].add(row) if bar else None,
                )
            except SweepInterrupted as exc:
                stack.close()
                print(
                    f"cbdsl: sweep interrupted: {exc.done} of {exc.planned} runs complete "
                    f"(kept in {args.out}/sweep.csv)\n"
                    f"  resume with: {resume_command(args)}",
                    file=sys.stderr,
                )
                return exc.exit_code
    if args.json:
        print(json.dumps(result.stats, indent=2, ensure_ascii=False))
    else:
        print("\n".join(_lines(result.stats)))
        print(f"files: {args.out} (sweep.csv, sweep.json, sweep.png, index.html, runs/)")
    return 0
