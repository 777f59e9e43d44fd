"""``cbdsl run POLICY``: bind a policy, run it on a simulator, write its files and plot.

    cbdsl run policies/experiment1.cb --out out/exp1 --plot out/exp1 \\
        --compare 'H^<Base>φ(B)'

A thin shell over :mod:`cbdsl.running` (``docs/api.md``). ``--compare EXPR``
runs the same policy again with ``main = EXPR`` (same robot, world and
definitions), e.g. the base controller alone: the thesis's "base without
composition". Files (``docs/run-files.md``): ``trajectory.csv`` and
``events.jsonl`` streamed as the run goes, ``summary.json`` at its end, per
run in ``--out`` (the comparison runs in ``compare1/``, ``compare2/``, …).
Destinations are checked before anything is simulated; SIGINT and SIGTERM end
the run with its files marked ``interrupted``.

Exit codes: 0 the run converged; 3 it failed or timed out; 1 bad input; 2 a
usage or I/O problem; 130 interrupted by SIGINT, 143 by SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cbdsl.running import Run, RunSettings
    from cbdsl.sim.spec import Perturbation, PerturbationSpec

__all__ = ["EXIT_FAILED", "exit_code", "perturbations", "register", "settings_from"]

#: The exit code of a run that failed or timed out.
EXIT_FAILED = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run a policy on the simulator and record it",
        epilog="exit codes: 0 converged, 3 failed or timed out, 1 bad input, 2 usage or I/O, "
        "130 SIGINT, 143 SIGTERM. The files and summary.json: docs/run-files.md.",
    )
    p.add_argument("policy", help="a .cb policy file")
    p.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="run on this robot instead of the header's (a name in robots/ or a path)",
    )
    p.add_argument(
        "--world",
        default=None,
        metavar="NAME",
        help="run in this world instead of the header's (a name or a path)",
    )
    p.add_argument("--backend", choices=("pymunk", "kinematic"), default="pymunk")
    p.add_argument(
        "--subject-to",
        choices=("projection", "search", "nullspace"),
        default=None,
        help="override the policy's subject-to mode",
    )
    p.add_argument(
        "--max-time",
        type=float,
        default=60.0,
        metavar="S",
        help="simulated time limit [s], in (0, 86400] (default 60)",
    )
    p.add_argument(
        "--period",
        type=float,
        default=0.05,
        metavar="S",
        help="control period [s], in [0.001, 1] (default 0.05: 20 Hz)",
    )
    p.add_argument("--seed", type=int, default=0, help="seeds the sensor noise (≥ 0, default 0)")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write the run's files into DIR (new or empty; see --force)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="let --out be a folder that holds files: cbdsl's own files in it are replaced",
    )
    p.add_argument(
        "--plot",
        default=None,
        metavar="PATH",
        help="write a figure: a .png/.pdf/.svg file, or an existing folder (PATH/plot.png)",
    )
    p.add_argument(
        "--realtime", action="store_true", help="pace the run to the wall clock (1 s per s)"
    )
    p.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="EXPR",
        help="also run with main = EXPR (repeatable)",
    )
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
    p.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="HTML",
        help="also write the interactive report here (--out always gets report.html)",
    )
    p.add_argument(
        "--rosbag",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the main run as a ROS 2 bag into DIR (a new or empty folder)",
    )
    faults = p.add_argument_group("faults and perturbations (seeded, deterministic)")
    faults.add_argument(
        "--impulse",
        nargs=3,
        type=float,
        action="append",
        default=[],
        metavar=("T", "PX", "PY"),
        help="shove the base at T [s] by (PX, PY) [N·s]",
    )
    faults.add_argument(
        "--displace-joint",
        nargs=3,
        action="append",
        default=[],
        metavar=("T", "JOINT", "DELTA"),
        help="knock an arm joint at T [s] by DELTA [rad]",
    )
    faults.add_argument(
        "--move-object",
        nargs=4,
        action="append",
        default=[],
        metavar=("T", "NAME", "X", "Y"),
        help="move an object at T [s] to (X, Y)",
    )
    faults.add_argument(
        "--saturate",
        nargs=3,
        action="append",
        default=[],
        metavar=("T", "WHAT", "FACTOR"),
        help="scale the limits of all|arm|base|gripper by FACTOR from T [s]",
    )
    faults.add_argument(
        "--noise",
        nargs=3,
        type=float,
        default=None,
        metavar=("XY", "THETA", "JOINTS"),
        help="Gaussian sensor noise std on base x/y [m], heading and joints [rad]",
    )
    p.set_defaults(handler=run)


def perturbations(args: argparse.Namespace) -> PerturbationSpec:
    """The run's faults from the command line, as the simulator's PerturbationSpec."""
    from pydantic import ValidationError

    from cbdsl.errors import UsageError
    from cbdsl.sim.spec import (
        BaseImpulse,
        JointDisplacement,
        ObjectMove,
        PerturbationSpec,
        Saturation,
        SensorNoise,
    )

    try:
        events: list[Perturbation] = [
            BaseImpulse(time=t, impulse=(px, py)) for t, px, py in args.impulse
        ]
        events += [
            JointDisplacement(time=float(t), joint=j, delta=float(d))
            for t, j, d in args.displace_joint
        ]
        events += [
            ObjectMove(time=float(t), object=n, position=(float(x), float(y)))
            for t, n, x, y in args.move_object
        ]
        events += [
            Saturation(time=float(t), target=w, factor=float(f)) for t, w, f in args.saturate
        ]
        noise = SensorNoise()
        if args.noise is not None:
            xy, th, joints = args.noise
            noise = SensorNoise(base_xy=xy, base_theta=th, joints=joints)
        return PerturbationSpec(noise=noise, events=tuple(events))
    except (ValidationError, ValueError) as exc:
        detail = exc.errors()[0]["msg"] if isinstance(exc, ValidationError) else str(exc)
        raise UsageError(f"bad fault option: {detail}") from None


def settings_from(args: argparse.Namespace) -> RunSettings:
    """The run's settings from the options; a value out of range is a usage error naming it."""
    from cbdsl.running.settings import settings_from_options

    return settings_from_options(
        backend=args.backend,
        seed=args.seed,
        max_time=args.max_time,
        period=args.period,
        realtime=args.realtime,
        faults=perturbations(args),
    )


def exit_code(runs: list[Run]) -> int:
    """0 when the policy's run converged, 3 when it failed or timed out, 128 + signal if cut."""
    cut = [r.log.signal for r in runs if r.outcome == "interrupted"]
    if cut:
        return 128 + (cut[0] if cut[0] is not None else signal.SIGINT)
    return 0 if runs[0].outcome == "converged" else EXIT_FAILED


def _interrupted_before(
    folder: Path | None, settings: RunSettings, policy: str, signum: int
) -> int:
    """A run cut short before it began: its summary says so. Returns the exit code."""
    from cbdsl.report.log import RunLog
    from cbdsl.report.writers import SUMMARY, write_json
    from cbdsl.running import summarize
    from cbdsl.running.interrupt import deferred

    with deferred():
        log = RunLog(coordinates=())
        log.interrupt(signum, 0.0)
        s = summarize(log, None, settings, label="with composition", policy=policy)
        if folder is not None:
            write_json(s.to_json(), folder / SUMMARY)
    print(f"cbdsl: interrupted by {s.signal} before the run began", file=sys.stderr)
    return 128 + signum


def _simulate(
    args: argparse.Namespace, settings: RunSettings, folder: Path | None, runs: list[Run]
) -> None:
    """Load the policy (and its comparisons), then run each into ``runs``; stops when one is cut."""
    import contextlib

    from cbdsl.running import load_policy, run_bound
    from cbdsl.running.destinations import claim_out_dir
    from cbdsl.running.progress import Progress, progress_wanted

    first = load_policy(args.policy, mode=args.subject_to, robot=args.robot, world=args.world)
    variants = {"with composition": first}
    for expr in args.compare:
        variants[f"main = {expr}"] = first.with_main(expr)
    for k, (label, loaded) in enumerate(variants.items()):
        out = folder if k == 0 or folder is None else folder / f"compare{k}"
        if out is not None and k > 0:
            claim_out_dir(out, force=True)
        with contextlib.ExitStack() as stack:
            listeners = []
            if progress_wanted(json=args.json):
                steps = [s.label for s in loaded.bound.steps]
                listeners.append(stack.enter_context(Progress(label, settings.max_time, steps)))
            runs.append(
                run_bound(
                    loaded.bound,
                    settings,
                    label=label,
                    policy=args.policy,
                    out=out,
                    listeners=listeners,
                    load_s=loaded.load_s,
                )
            )
        if runs[-1].outcome == "interrupted":
            break


def _extras(
    args: argparse.Namespace, folder: Path | None, runs: list[Run], report: Path | None
) -> None:
    """report.html in the output folder and at ``--report``, and the ``--rosbag`` bag."""
    if folder is None and report is None and args.rosbag is None:
        return
    from cbdsl.report.html import write_report
    from cbdsl.report.rosbag import write_rosbag

    entries = [(r.label, r.bound, r.log, r.summary.to_json()) for r in runs if r.bound]
    for path in (folder / "report.html" if folder is not None else None, report):
        if path is not None and entries:
            write_report(entries, path)
    if args.rosbag is not None and runs and runs[0].bound is not None:
        write_rosbag(runs[0].bound, runs[0].log, args.rosbag)


def _report(args: argparse.Namespace, runs: list[Run], plot: Path | None) -> None:
    from cbdsl.running import summary_lines

    if args.json:
        print(json.dumps([r.summary.to_json() for r in runs], indent=2, ensure_ascii=False))
    else:
        for r in runs:
            print("\n".join(summary_lines(r.summary)))
        if plot is not None:
            print(f"plot: {plot}")
        if args.out is not None:
            print(f"files: {args.out}")
    sys.stdout.flush()


def run(args: argparse.Namespace) -> int:
    from cbdsl.running import RunInterrupted, signals_interrupt
    from cbdsl.running.destinations import claim_out_dir, plot_destination, report_destination
    from cbdsl.running.interrupt import deferred, pending
    from cbdsl.running.loading import check_header_options

    with signals_interrupt():
        settings = settings_from(args)
        folder = claim_out_dir(args.out, force=args.force) if args.out is not None else None
        plot = plot_destination(args.plot) if args.plot is not None else None
        report = report_destination(args.report) if args.report is not None else None
        check_header_options(args.robot, args.world)
        runs: list[Run] = []
        between = None  # a signal between two runs (the finished ones keep their files)
        try:
            _simulate(args, settings, folder, runs)
        except RunInterrupted as exc:
            if not runs:
                return _interrupted_before(folder, settings, args.policy, exc.signum)
            between = exc.signum
        with deferred():
            cut = between is not None or runs[-1].outcome == "interrupted"
            if plot is not None and not cut:
                title = f"{Path(args.policy).name} on {runs[0].summary.robot}"
                runs[0].plot(plot, others=runs[1:], title=title)
            if not cut:
                _extras(args, folder, runs, report)
            _report(args, runs, None if cut else plot)
        late = pending() if between is None else between
    code = exit_code(runs)
    return 128 + late if late is not None and code < 128 else code
