"""``python3 tasks.py experiments``: every shipped policy in every subject-to mode.

Runs each policy of ``policies/`` in the three modes, and Experiment 1 on the
other shipped mobile manipulators in the policy's own mode, and prints the
table of docs/experiments.md (Markdown) or, with ``--json``, one row per run.
The pymunk backend, seed 0, ``--max-time 400`` for Experiment 2 and 120 s
otherwise: what ``cbdsl run POLICY --subject-to MODE`` does.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass

__all__ = ["MODES", "OTHER_ROBOTS", "Row", "cases", "main", "run_case"]

MODES = ("projection", "search", "nullspace")
#: Experiment 1 on these robots too, in the policy's own mode
OTHER_ROBOTS = ("so100_rover", "tiago")
#: the simulated time limit [s] of a policy that needs longer than the default
MAX_TIME = {"experiment2": 400.0}
DEFAULT_MAX_TIME = 120.0


@dataclass(frozen=True)
class Row:
    """One run of the table."""

    policy: str
    robot: str
    mode: str
    outcome: str
    reason: str | None
    simulated_s: float
    base_final: tuple[float, float] | None
    hand_share: float | None  # the worst share of ticks within tolerance after reaching
    contacts: int
    violations: int
    objects: str

    def markdown(self) -> str:
        base = (
            "—"
            if self.base_final is None
            else f"({self.base_final[0]:.2f}, {self.base_final[1]:.2f})"
        )
        hand = "—" if self.hand_share is None else f"{100 * self.hand_share:.0f} %"
        outcome = self.outcome + (f" ({self.objects})" if self.objects else "")
        return (
            f"| {self.policy} | {self.robot} | {self.mode} | {outcome} | {self.simulated_s:g} s "
            f"| {base} | {hand} | {self.contacts} | {self.violations} |"
        )


def _objects(summary) -> str:
    parts = []
    for name, ob in (summary.objects or {}).items():
        held = "held" if ob.held else "not held"
        near = ob.nearest_target
        where = f"{ob.from_nearest_target_m:.2f} m from {near}" if near else ""
        if not ob.held and ob.final_from_release_xy_m is not None:
            where += f", {ob.final_from_release_xy_m:.2f} m from where it was let go horizontally"
        parts.append(", ".join(p for p in (f"{name} {held}", where) if p))
    return "; ".join(parts)


def run_case(policy: str, robot: str | None, mode: str | None) -> Row:
    """One row: ``policy`` (a shipped name) on ``robot`` (None: the policy's) in ``mode``."""
    import cbdsl
    from cbdsl.paths import data_dir

    path = data_dir("policies") / f"{policy}.cb"
    run = cbdsl.run(
        str(path),
        robot=robot,
        mode=mode,
        max_time=MAX_TIME.get(policy, DEFAULT_MAX_TIME),
    )
    s = run.summary
    key = "share_within_tolerance_after_reaching"
    shares = [m[key] for m in s.metrics.values() if key in m]
    contacts = s.contacts.base.count + s.contacts.arm.count
    final = s.base.final if s.base else None
    return Row(
        policy=policy,
        robot=s.robot,
        mode=mode or "policy",
        outcome=s.outcome,
        reason=s.reason,
        simulated_s=round(float(s.sim_time_s), 2),
        base_final=None if final is None else (float(final[0]), float(final[1])),
        hand_share=min(shares) if shares else None,
        contacts=int(contacts),
        violations=int(s.subject_to.violations),
        objects=_objects(s),
    )


def cases() -> list[tuple[str, str | None, str | None]]:
    """``(policy, robot, mode)`` for every shipped policy × mode, and Experiment 1 elsewhere."""
    from cbdsl.paths import data_dir

    out: list[tuple[str, str | None, str | None]] = []
    for path in sorted(data_dir("policies").glob("*.cb")):
        out += [(path.stem, None, mode) for mode in MODES]
        if path.stem == "experiment1":
            out += [(path.stem, robot, None) for robot in OTHER_ROBOTS]
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python3 tasks.py experiments", description=__doc__)
    p.add_argument("--json", action="store_true", help="one JSON row per run")
    p.add_argument("--only", nargs="+", metavar="POLICY", help="only these shipped policies")
    args = p.parse_args(argv)
    print(
        "| policy | robot | mode | outcome | simulated | base final (x, y) [m] | hand "
        "| contacts | ◁ violations |",
        flush=True,
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |", flush=True)
    for policy, robot, mode in cases():
        if args.only and policy not in args.only:
            continue
        row = run_case(policy, robot, mode)
        print(json.dumps(asdict(row)) if args.json else row.markdown(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
