"""``cbdsl run POLICY``: bind a policy, run it on a simulator, write its log and plot.

    cbdsl run policies/experiment1.cb --out out/exp1 --plot out/exp1/exp1.png \\
        --compare 'H^<Base>φ(B)'

``--compare EXPR`` runs the same policy again with ``main = EXPR`` (same
robot, world and definitions), e.g. the base controller alone: the thesis's
"base without composition". Files: ``trajectory.csv``, ``events.jsonl`` and
``summary.json`` per run in ``--out`` (the comparison runs in subfolders).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = [
    "perturbations",
    "plot_bound",
    "register",
    "replace_header",
    "replace_main",
    "replace_statement",
    "run_summary",
    "simulate",
    "summary_lines",
]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a policy on the simulator and record it")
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
        help="simulated time limit [s] (default 60)",
    )
    p.add_argument(
        "--period",
        type=float,
        default=0.05,
        metavar="S",
        help="control period [s] (default 0.05: 20 Hz)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="write the run's files")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="write a figure")
    p.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="EXPR",
        help="also run with main = EXPR (repeatable)",
    )
    p.add_argument("--json", action="store_true", help="print the summaries as JSON")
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


def perturbations(args: argparse.Namespace):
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
        events = [BaseImpulse(time=t, impulse=(px, py)) for t, px, py in args.impulse]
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


def replace_statement(text: str, statement, new: str) -> str:
    """``text`` with the source of one parsed ``statement`` replaced by ``new``."""
    from cbdsl.source import offsets

    start, end = offsets(text, statement.span)
    return f"{text[:start]}{new}{text[end:]}"


def replace_main(text: str, policy, expr: str) -> str:
    """The policy's text with its ``main = …`` statement replaced by ``main = expr``."""
    from cbdsl.syntax.ast import MainDecl

    main = next(s for s in policy.statements if isinstance(s, MainDecl))
    return replace_statement(text, main, f"main = {expr}")


def replace_header(text: str, policy, *, robot: str | None = None, world: str | None = None) -> str:
    """The policy's text with its ``robot`` and/or ``world`` declaration replaced.

    Later statements keep their lines (a header statement is one line), so
    diagnostics still point at the file as written.
    """
    from cbdsl.syntax.ast import RobotDecl, WorldDecl

    for kind, value, word in ((WorldDecl, world, "world"), (RobotDecl, robot, "robot")):
        if value is None:
            continue
        decl = next((s for s in policy.statements if isinstance(s, kind)), None)
        new = f"{word} {_name_or_path(value)}"
        text = replace_statement(text, decl, new) if decl is not None else f"{new}\n{text}"
    return text


def _check_header_options(args: argparse.Namespace) -> None:
    """``--robot``/``--world`` name things that exist, or a usage error lists what does."""
    from cbdsl.errors import CbdslError, UsageError
    from cbdsl.robot.catalog import robot_path
    from cbdsl.world.load import resolve_world

    for flag, value, resolve in (
        ("--robot", args.robot, robot_path),
        ("--world", args.world, resolve_world),
    ):
        if value is None:
            continue
        try:
            resolve(value)
        except CbdslError as exc:
            d = exc.diagnostics[0]
            raise UsageError(f"{flag}: {d.message}", choices=d.choices, hint=d.hint) from None


def _name_or_path(value: str) -> str:
    """A bare name as it is; a path as a quoted string (the notation's file reference)."""
    import re

    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", value):
        return value
    return json.dumps(value, ensure_ascii=False)


def _hand_errors(bound, log) -> dict[str, float]:
    """Distance of the hand from each arm controller's Cartesian target, over the run [m]."""
    import numpy as np

    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.controllers.harmonic_maps import ArmCSpace
    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world.targets import PostureTarget

    out: dict[str, float] = {}
    ee = log.ee_history()
    for i, step in enumerate(bound.steps):
        for c in step.controllers:
            inner = getattr(c, "inner", c)
            if not isinstance(inner, HarmonicController) or not isinstance(inner.cspace, ArmCSpace):
                continue
            target = inner.cspace.target
            if target is None or isinstance(target, PostureTarget):
                continue
            rows = np.array([t.step == i for t in log.ticks]) & np.isfinite(ee).all(axis=1)
            if not rows.any():
                continue
            d, _ = goal_distance(target, ee[rows])
            reached = np.flatnonzero(d <= inner.cspace.tolerance)
            held = d[reached[0] :] if len(reached) else d
            out[f"{inner.label}: hand error max after reaching [m]"] = float(held.max())
            out[f"{inner.label}: hand error median after reaching [m]"] = float(np.median(held))
            out[f"{inner.label}: share of ticks within tolerance after reaching"] = float(
                np.mean(held <= inner.cspace.tolerance)
            )
    return out


def simulate(
    bound,
    *,
    backend: str = "pymunk",
    max_time: float = 60.0,
    period: float = 0.05,
    seed: int = 0,
    faults=None,
):
    """Run a bound policy on a fresh ``backend`` (pymunk or kinematic); returns its RunLog.

    ``max_time`` and ``period`` are simulated seconds [s]; ``faults`` is a
    PerturbationSpec (none by default). Used by ``cbdsl run`` and the REPL's ``:run``.
    """
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import KinematicBackend, PymunkBackend
    from cbdsl.sim.adapter import spec_from

    spec = spec_from(bound.robot_model, bound.world_model, seed=seed, perturbations=faults)
    sim = (PymunkBackend if backend == "pymunk" else KinematicBackend)(spec)
    settings = SchedulerSettings(max_time=max_time, period=period)
    return Scheduler(bound, sim, settings).run(seed=seed)


def run_summary(bound, log, label: str) -> dict:
    """The summary record of one run: outcome, timing, base path and hand errors."""
    import numpy as np

    from cbdsl.report.writers import summary

    q = log.q_history()
    extra: dict[str, object] = {"label": label, "robot": bound.robot, "world": bound.world}
    if len(q) and bound.actuation.base is not None:
        extra["base_path_length_m"] = float(np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1).sum())
        extra["base_final"] = [round(float(v), 4) for v in q[-1, :3]]
    extra.update(_hand_errors(bound, log))
    return summary(log, extra)


def plot_bound(bound, logs: dict, path: Path, title: str) -> None:
    """The runs' figure (report.plots) in the bound policy's world, drawn for its robot."""
    from cbdsl.report.plots import plot_runs

    robot = bound.robot_model
    plot_runs(
        bound.world_model,
        logs,
        path,
        base_height=robot.base.height if robot.base else 0.0,
        footprint_radius=robot.base.swing_radius if robot.base else None,
        title=f"{title} in {bound.world}",
    )


def summary_lines(s: dict) -> list[str]:
    """A run's summary as the lines ``cbdsl run`` prints."""
    lines = [f"{s['label']}: {s['outcome']} after {s['duration_s']:.2f} s ({s['ticks']} ticks)"]
    if s.get("reason"):
        lines.append(f"  reason: {s['reason']}")
    for key, value in s.items():
        if key.endswith(("[m]", "reaching")) or key in ("base_final", "base_path_length_m"):
            lines.append(f"  {key}: {value if not isinstance(value, float) else round(value, 4)}")
    return lines


def run(args: argparse.Namespace) -> int:
    from cbdsl.binding.binder import bind
    from cbdsl.composition.tree import Mode
    from cbdsl.report.writers import write_run
    from cbdsl.source import read_source
    from cbdsl.syntax import parse_policy

    text = read_source(args.policy)
    mode = Mode(args.subject_to) if args.subject_to else None
    policy = parse_policy(text, file=args.policy)
    if args.robot is not None or args.world is not None:
        _check_header_options(args)
        text = replace_header(text, policy, robot=args.robot, world=args.world)
        policy = parse_policy(text, file=args.policy)
    runs = {"with composition": bind(policy, mode=mode)}
    for expr in args.compare:
        alt = replace_main(text, policy, expr)
        runs[f"main = {expr}"] = bind(parse_policy(alt, file=args.policy), mode=mode)
    logs, summaries = {}, []
    for k, (label, bound) in enumerate(runs.items()):
        log = simulate(
            bound,
            backend=args.backend,
            max_time=args.max_time,
            period=args.period,
            seed=args.seed,
            faults=perturbations(args),
        )
        logs[label] = log
        s = run_summary(bound, log, label)
        summaries.append(s)
        if args.out is not None:
            folder = args.out if k == 0 else args.out / f"compare{k}"
            write_run(
                log,
                folder,
                extra={
                    key: v
                    for key, v in s.items()
                    if key not in ("outcome", "reason", "duration_s", "ticks", "events")
                },
            )
    first = next(iter(runs.values()))
    if args.plot is not None:
        plot_bound(first, logs, args.plot, f"{Path(args.policy).name} on {first.robot}")
    if args.json:
        print(json.dumps(summaries, indent=2, ensure_ascii=False))
    else:
        for s in summaries:
            print("\n".join(summary_lines(s)))
        if args.plot is not None:
            print(f"plot: {args.plot}")
    sys.stdout.flush()
    return 0 if all(s["outcome"] != "failed" for s in summaries) else 1
