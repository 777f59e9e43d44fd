"""A sweep's plan: the cross product of robots, worlds, modes and seeds, one task per run.

:func:`plan_sweep` checks the policy for every robot and world given (the
light checks of ``cbdsl check``: nothing is bound here) and lists the runs,
each a :class:`RunTask` that a worker can run anywhere: it carries the policy's
*text*, not its path, and its settings. Run ids name the run's folder and
order ``sweep.csv``: ``ROBOT.WORLD.MODE.sSEED`` with the seed zero-padded.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from pydantic import BaseModel, ConfigDict

from cbdsl.errors import CheckError, Severity
from cbdsl.sweep.spec import PerturbSpec

__all__ = ["POLICY_MODE", "RunTask", "SweepPlan", "label_of", "plan_sweep"]

#: The mode label of runs that keep the policy's own ``option subject_to``.
POLICY_MODE = "policy"


class RunTask(BaseModel):
    """One run of a sweep: what to run, where its files go, and its id."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str
    seed: int
    robot: str
    """The robot's label (its name, or a file's stem)."""
    world: str
    mode: str
    """``projection``, ``search``, ``nullspace`` or ``policy`` (the policy's own)."""
    robot_arg: str | None
    """What ``load_policy`` gets as ``robot`` (None: the policy's header)."""
    world_arg: str | None
    mode_arg: str | None
    policy_text: str
    policy_name: str
    spec: PerturbSpec
    backend: str
    max_time: float
    """[s]"""
    period: float
    """[s]"""
    out: str
    """The sweep's folder; the run's files go into ``out/runs/<id>/``."""
    report: bool = False
    """Write the run's ``report.html`` too."""

    @property
    def draw_key(self) -> tuple[str, str]:
        """What the faults are drawn for, besides the seed: the robot and the world."""
        return (self.robot, self.world)


class SweepPlan(BaseModel):
    """All the runs of a sweep, sorted by id, and what identifies the sweep."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    tasks: tuple[RunTask, ...]
    identity: dict[str, object]
    """What a resumed sweep must match: the policy's and spec's digests, the settings."""


def label_of(value: str) -> str:
    """A robot's or world's label for run ids: a name as it is, a file path's stem."""
    stem = Path(value).stem if ("/" in value or value.endswith(".toml")) else value
    return re.sub(r"[^A-Za-z0-9_-]", "_", stem) or "_"


def _header(text: str, file: str) -> tuple[str, str]:
    from cbdsl.syntax import ast, parse_policy

    policy = parse_policy(text, file=file)
    names = {}
    for s in policy.statements:
        if isinstance(s, ast.RobotDecl | ast.WorldDecl):
            t = s.target
            names[s.kind] = t.text if isinstance(t, ast.Name) else t.value
    return names.get("robot", "robot"), names.get("world", "world")


def _check(text: str, file: str, robot: str | None, world: str | None) -> None:
    """The policy, re-targeted, passes ``cbdsl check``'s checks; else a CheckError."""
    from cbdsl.binding.checks import check_context
    from cbdsl.running.loading import check_header_options, replace_header
    from cbdsl.syntax import parse_policy

    if robot is not None or world is not None:
        check_header_options(robot, world)
        text = replace_header(text, parse_policy(text, file=file), robot=robot, world=world)
    diags, _ = check_context(parse_policy(text, file=file))
    errors = [d for d in diags if d.severity is Severity.ERROR]
    if errors:
        raise CheckError.from_diagnostics(errors)


def _each(names: list[str] | None) -> list[str | None]:
    """The names given, or the one ``None`` (the policy's own) when none are."""
    return list(names) if names else [None]


def plan_sweep(
    policy: str | Path,
    *,
    seeds: int,
    robots: list[str] | None = None,
    worlds: list[str] | None = None,
    modes: list[str] | None = None,
    spec: PerturbSpec | None = None,
    backend: str = "pymunk",
    max_time: float = 60.0,
    period: float = 0.05,
    out: str | Path,
    report: bool = False,
    first_seed: int = 0,
) -> SweepPlan:
    """The runs of a sweep of ``policy``, checked; seeds ``first_seed … first_seed + seeds − 1``."""
    from cbdsl.source import read_source

    file = str(policy)
    text = read_source(policy)
    spec = spec or PerturbSpec()
    header_robot, header_world = _header(text, file)
    tasks = []
    for robot in _each(robots):
        for world in _each(worlds):
            _check(text, file, robot, world)
            for mode in _each(modes):
                r, w = label_of(robot or header_robot), label_of(world or header_world)
                m = mode or POLICY_MODE
                for seed in range(first_seed, first_seed + seeds):
                    tasks.append(
                        RunTask(
                            id=f"{r}.{w}.{m}.s{seed:04d}",
                            seed=seed,
                            robot=r,
                            world=w,
                            mode=m,
                            robot_arg=robot,
                            world_arg=world,
                            mode_arg=mode,
                            policy_text=text,
                            policy_name=file,
                            spec=spec,
                            backend=backend,
                            max_time=max_time,
                            period=period,
                            out=str(out),
                            report=report,
                        )
                    )
    ids = [t.id for t in tasks]
    if len(set(ids)) != len(ids):
        from cbdsl.errors import UsageError

        raise UsageError("two robots or worlds given have the same name: their runs would clash")
    identity = {
        "policy_sha256": hashlib.sha256(text.encode()).hexdigest()[:16],
        "spec": spec.model_dump(mode="json"),
        "backend": backend,
        "max_time_s": max_time,
        "period_s": period,
    }
    return SweepPlan(tasks=tuple(sorted(tasks, key=lambda t: t.id)), identity=identity)
