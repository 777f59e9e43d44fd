"""Run generated scenarios and measure whether ``◁``'s promises hold on them.

:func:`run_scenario` writes the scenario's world and policy, binds the policy
with a subject-to mode, runs it (:func:`cbdsl.running.run_bound`) and returns one
row of figures (:func:`measure`). :func:`figures` aggregates rows per robot ×
mode × kind against the acceptance bar (:data:`BAR`).

The figures, precisely (docs/scenarios.md repeats them):

* ``violations`` / ``worst_excess``: the run-time monitor's ``subject_to_violation``
  events (``cbdsl.composition.monitor``), their count and largest excess.
* ``hand_share``: over every arm H controller with a target (line, point or
  posture), the share of its step's ticks, from the first tick within tolerance
  on, that are within tolerance (the hand's distance from a Cartesian target
  [m], or the Euclidean joint error from a posture [rad]); the minimum over the
  targets. ``None`` when no target was ever reached (``hand_reached`` False).
* ``contacts``: ``contact_begin`` (the base) plus ``arm_collision_begin`` events.
* ``reversals_v`` / ``reversals_w``: sign changes of the base's measured forward
  speed ``v = (Δx cos θ + Δy sin θ)/dt`` and turn rate ``ω = wrap(Δθ)/dt``,
  ignoring ticks inside a dead band (|v| < :data:`DEAD_V`, |ω| < :data:`DEAD_W`)
  and comparing each remaining tick's sign with the last remaining one's.
  ``chatter``: reversals (of either signal) that follow the previous reversal of
  the same signal within :data:`CHATTER_WINDOW`; the bar is none.
* ``path_ratio``: the base's path length over the shortest collision-free path
  (:mod:`cbdsl.scenarios.shortest`) from the start to B when it ended at B, or,
  when it was not expected to reach B (``line_short``), to where it ended.
* ``at_goal``: the base ended within B's tolerance; ``goal_ok``: a reachable
  scenario converged with the base at B and every hand target within tolerance
  at the last tick (a scenario whose policy a bind-time check rejects, outcome
  ``error``, counts as not converged); ``equilibrium_ok``: an unreachable-while-holding scenario
  converged short of B with the hand on its line, and ``explained``: its
  summary or events say "equilibrium".
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cbdsl.scenarios.generate import BASE_TOL, Scenario, policy_text

if TYPE_CHECKING:
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.controllers.harmonic_maps import ArmCSpace
    from cbdsl.report.log import RunLog

__all__ = [
    "BAR",
    "CHATTER_WINDOW",
    "DEAD_V",
    "DEAD_W",
    "HAND_SHARE_BAR",
    "PATH_RATIO_BAR",
    "figures",
    "hand_figures",
    "max_time_for",
    "measure",
    "missed_bars",
    "reproduce_command",
    "reversals",
    "run_scenario",
    "run_spec",
    "table",
]

#: Dead bands of the reversal count: forward speed [m/s], turn rate [rad/s].
DEAD_V = 0.02
DEAD_W = 0.1
#: A reversal within this long [s] of the previous one (same signal) is chatter.
CHATTER_WINDOW = 1.0
#: The acceptance bar, per run.
#: the least share of ticks within tolerance after first reaching a hand target
HAND_SHARE_BAR = 0.99
#: the longest base path, over the shortest collision-free one
PATH_RATIO_BAR = 1.3

BAR = {
    "violations": "0",
    "hand_share": f">= {HAND_SHARE_BAR} after first reaching",
    "contacts": "0",
    "chatter": "0",
    "path_ratio": f"<= {PATH_RATIO_BAR}",
    "goal_ok": "every reachable goal converged",
}


def max_time_for(kind: str) -> float:
    """Simulated time limit [s] of a kind's run."""
    return 120.0 if kind == "point_reach" else 60.0


def reversals(q: np.ndarray, dt: float) -> dict[str, int]:
    """Sign changes of the base's forward speed and turn rate, and how many are chatter."""
    out = {"reversals_v": 0, "reversals_w": 0, "chatter": 0}
    if len(q) < 3:
        return out
    dx, dth = np.diff(q[:, :2], axis=0), np.diff(q[:, 2])
    th = q[:-1, 2]
    v = (dx[:, 0] * np.cos(th) + dx[:, 1] * np.sin(th)) / dt
    w = np.array([math.remainder(a, math.tau) for a in dth]) / dt
    for key, sig, band in (("reversals_v", v, DEAD_V), ("reversals_w", w, DEAD_W)):
        keep = np.flatnonzero(np.abs(sig) >= band)
        signs = np.sign(sig[keep])
        flips = keep[1:][signs[1:] != signs[:-1]]
        out[key] = len(flips)
        out["chatter"] += int((np.diff(flips) * dt < CHATTER_WINDOW).sum())
    return out


def _arm_targets(bound: BoundPolicy) -> Iterator[tuple[int, ArmCSpace]]:
    """The step index and C-space of every harmonic arm controller with a target."""
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.controllers.harmonic_maps import ArmCSpace

    for i, step in enumerate(bound.steps):
        for c in step.controllers:
            inner = getattr(c, "inner", c)
            if not isinstance(inner, HarmonicController):
                continue
            cs = inner.cspace
            if isinstance(cs, ArmCSpace) and cs.target is not None:
                yield i, cs


def hand_figures(bound: BoundPolicy, log: RunLog) -> dict[str, Any]:
    """Per arm target: reached, share within tolerance after reaching, error at its last tick."""
    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world.targets import PostureTarget

    steps = np.array([t.step for t in log.ticks])
    ee, q = log.ee_history(), log.q_history()
    shares, finals, reached_all = [], [], True
    for i, cs in _arm_targets(bound):
        rows = steps == i
        if not rows.any():
            reached_all = False
            continue
        if isinstance(cs.target, PostureTarget):
            d = np.linalg.norm(q[rows][:, cs.coords] - cs.posture, axis=1)
        else:
            d, _ = goal_distance(cs.target, ee[rows])
        within = d <= cs.tolerance
        first = np.flatnonzero(within)
        finals.append(bool(within[-1]))
        if not len(first):
            reached_all = False
            continue
        shares.append(float(within[first[0] :].mean()))
    return {
        "hand_targets": len(finals),
        "hand_reached": reached_all if finals else None,
        "hand_share": min(shares) if shares else None,
        "hand_final_ok": all(finals) if finals else None,
    }


def _path_length(q: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1).sum()) if len(q) > 1 else 0.0


def measure(
    scenario: Scenario, bound: BoundPolicy, log: RunLog, summary: dict[str, Any], period: float
) -> dict[str, Any]:
    """One run's figures (module docstring)."""
    from cbdsl.scenarios.shortest import clearance_grid, shortest_path

    q = log.q_history()
    st = summary.get("subject_to") or {}
    worst = st.get("worst") or {}
    events = summary.get("events", {})
    final = q[-1, :2] if len(q) else np.array(scenario.start)
    at_goal = bool(np.linalg.norm(final - np.array(scenario.goal)) <= BASE_TOL)
    row: dict = {
        "outcome": summary["outcome"],
        "reason": summary.get("reason"),
        "duration_s": summary["sim_time_s"],
        "violations": int(st.get("violations", 0)),
        "worst_excess": worst.get("excess"),
        "worst_measure": worst.get("measure"),
        "contacts_base": int(events.get("contact_begin", 0)),
        "contacts_arm": int(events.get("arm_collision_begin", 0)),
        "base_final": [round(float(v), 4) for v in q[-1, :3]] if len(q) else None,
        "path_m": _path_length(q),
        "shortest_m": scenario.shortest_m,
        "at_goal": at_goal,
    }
    row["contacts"] = row["contacts_base"] + row["contacts_arm"]
    row.update(reversals(q, period))
    row.update(hand_figures(bound, log))
    if scenario.reachable:
        row["path_ratio"] = row["path_m"] / scenario.shortest_m if at_goal else None
        hand_ok = row["hand_final_ok"] is not False
        row["goal_ok"] = summary["outcome"] == "converged" and at_goal and hand_ok
        row["equilibrium_ok"] = None
        row["explained"] = None
    else:
        world = bound.world_model
        grid = clearance_grid(world, bound.robot_model.base.height)
        sp = shortest_path(grid, scenario.footprint_radius, scenario.start, final)
        row["path_ratio"] = row["path_m"] / sp.length if sp.length else None
        row["goal_ok"] = None
        row["equilibrium_ok"] = (
            summary["outcome"] == "converged" and not at_goal and bool(row["hand_final_ok"])
        )
        texts = [summary.get("reason") or ""] + [e.detail or "" for e in log.events]
        texts += summary.get("notes", [])
        row["explained"] = any("equilibrium" in t for t in texts)
    statuses = {m.label: m.status for m in log.ticks[-1].members} if log.ticks else {}
    row["final_status"] = statuses
    return row


def reproduce_command(row: dict) -> str:
    """The one-line command that re-runs one row's scenario."""
    return (
        f"python3 tasks.py scenarios --count 1 --kinds {row['kind']} --robots {row['robot']} "
        f"--modes {row['mode']} --backend {row['backend']} --seed {row['seed']}"
    )


def run_scenario(
    scenario: Scenario,
    mode: str,
    out: Path,
    backend: str = "kinematic",
    period: float = 0.05,
    max_time: float | None = None,
) -> dict:
    """Write, bind and run one scenario in ``mode``; its row of figures.

    Files under ``out``: ``worlds/NAME.toml``, ``policies/NAME-MODE.cb`` and the
    run's ``trajectory.csv``, ``events.jsonl`` and ``summary.json`` in
    ``runs/NAME-MODE-BACKEND/`` (``cbdsl.report.writers``).
    """
    from cbdsl.binding.binder import bind
    from cbdsl.composition.tree import Mode
    from cbdsl.errors import CbdslError
    from cbdsl.running import RunSettings, run_bound
    from cbdsl.running.destinations import claim_out_dir
    from cbdsl.syntax import parse_policy

    out.mkdir(parents=True, exist_ok=True)
    world_path = (out / "worlds" / f"{scenario.name}.toml").resolve()
    world_path.parent.mkdir(parents=True, exist_ok=True)
    world_path.write_text(scenario.world, encoding="utf-8")
    policy_path = out / "policies" / f"{scenario.name}-{mode}.cb"
    policy_path.parent.mkdir(parents=True, exist_ok=True)
    text = policy_text(scenario, world_path, mode)
    policy_path.write_text(text, encoding="utf-8")
    row: dict = {
        "kind": scenario.kind,
        "robot": scenario.robot,
        "seed": scenario.seed,
        "mode": mode,
        "backend": backend,
        "reachable": scenario.reachable,
        "door_width": scenario.door_width,
        "note": scenario.note,
        "policy": str(policy_path),
    }
    limit = max_time if max_time is not None else max_time_for(scenario.kind)
    run_dir = out / "runs" / f"{scenario.name}-{mode}-{backend}"
    t0 = time.perf_counter()
    try:
        bound = bind(parse_policy(text, file=str(policy_path)), mode=Mode(mode))
        settings = RunSettings(backend=backend, max_time=limit, period=period, seed=scenario.seed)
        folder = claim_out_dir(run_dir, force=True)
        done = run_bound(bound, settings, label=scenario.name, out=folder)
    except CbdslError as exc:
        row.update({"outcome": "error", "reason": str(exc).splitlines()[0]})
        row["wall_s"] = time.perf_counter() - t0
        return row
    log = done.log
    row.update(measure(scenario, bound, log, done.summary.to_json(), period))
    row["run"] = str(run_dir)
    row["wall_s"] = time.perf_counter() - t0
    row["reproduce"] = reproduce_command(row)
    return row


def run_spec(item: tuple[tuple[str, str, int, str], Path, str]) -> dict[str, Any]:
    """Generate and run ``((kind, robot, seed, mode), out, backend)``: one row.

    A module-level function, so that a process pool (``--jobs``) can pickle it.
    """
    from cbdsl.scenarios.generate import generate

    (kind, robot, seed, mode), out, backend = item
    return run_scenario(generate(kind, robot, seed), mode, out, backend=backend)


def missed_bars(row: dict[str, Any]) -> list[str]:
    """The bars of :data:`BAR` that one row misses (empty: it meets every one).

    The path bar applies where a path ratio means something: a reachable scenario
    that ended at B, or one not expected to reach B. An unreachable scenario must end
    at a constrained equilibrium that its summary or events explain.
    """
    if row.get("outcome") == "error":
        return ["error"]
    missed = []
    if row["violations"]:
        missed.append("violations")
    if row.get("hand_reached") is False or (
        row.get("hand_share") is not None and row["hand_share"] < HAND_SHARE_BAR
    ):
        missed.append("hand_share")
    if row["contacts"]:
        missed.append("contacts")
    if row["chatter"]:
        missed.append("chatter")
    if row.get("path_ratio") is not None and row["path_ratio"] > PATH_RATIO_BAR:
        missed.append("path_ratio")
    if row["reachable"] and not row.get("goal_ok"):
        missed.append("goal_ok")
    if not row["reachable"] and not (row.get("equilibrium_ok") and row.get("explained")):
        missed.append("equilibrium")
    return missed


def _share(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return round(sum(vals) / len(vals), 3) if vals else None


def figures(rows: list[dict]) -> dict:
    """The acceptance figures, per robot × mode × kind × backend and overall."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        key = f"{r['robot']} {r['mode']} {r['kind']} {r.get('backend', 'kinematic')}"
        groups.setdefault(key, []).append(r)
    every = _group(rows)
    per_group = {key: _group(groups[key]) for key in sorted(groups)}
    return {"bar": BAR, "runs": len(rows), "groups": per_group, "all": every}


def _group(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("outcome") != "error"]
    reach = [r for r in ok if r["reachable"]]
    n_bind_errors = sum(r.get("outcome") == "error" and r["reachable"] for r in rows)
    unreach = [r for r in ok if not r["reachable"]]
    hand = [r["hand_share"] for r in ok if r.get("hand_share") is not None]
    # a path ratio means something only where the base ended at B, or short of it by design
    ratios = [
        r["path_ratio"]
        for r in ok
        if r.get("path_ratio") is not None and (r["at_goal"] or not r["reachable"])
    ]
    return {
        "runs": len(rows),
        "errors": len(rows) - len(ok),
        "zero_violations": _share([r["violations"] == 0 for r in ok]),
        "worst_excess": max((r["worst_excess"] or 0.0 for r in ok), default=None),
        "hand_share_min": min(hand) if hand else None,
        "hand_ok": _share([h >= HAND_SHARE_BAR for h in hand]),
        "hand_never_reached": sum(r.get("hand_reached") is False for r in ok),
        "zero_contacts": _share([r["contacts"] == 0 for r in ok]),
        "no_chatter": _share([r["chatter"] == 0 for r in ok]),
        "path_ratio_max": round(max(ratios), 3) if ratios else None,
        "path_ok": _share([x <= PATH_RATIO_BAR for x in ratios]),
        # a reachable scenario that does not bind (a check rejects it) has not converged
        "goal_ok": _share([r["goal_ok"] for r in reach] + [False] * n_bind_errors),
        "equilibrium_ok": _share([r["equilibrium_ok"] for r in unreach]),
        "explained": _share([r["explained"] for r in unreach]),
        "every_bar": _share([not missed_bars(r) for r in rows]),
        "outcomes": {o: sum(r.get("outcome") == o for r in rows) for o in _outcomes(rows)},
    }


def _outcomes(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({r.get("outcome", "?") for r in rows})


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


def _num(x: float | None, digits: int = 2) -> str:
    return "—" if x is None else f"{x:.{digits}g}" if abs(x) < 0.01 else f"{x:.{digits}f}"


def table(rows: list[dict]) -> str:
    """The figures per robot × mode × kind × backend as Markdown: shares of runs meeting the bar."""
    head = (
        "| robot | mode | kind | backend | runs | 0 violations | worst excess | hand ≥ 99 % "
        "| min hand share | 0 contacts | no chatter | path ≤ 1.3 | max path ratio "
        "| goal converged | equilibrium (explained) | every bar |"
    )
    lines = [head, "|" + " --- |" * 16]
    f = figures(rows)
    for key, g in f["groups"].items():
        robot, mode, kind, backend = key.split(" ")
        eq = "—"
        if g["equilibrium_ok"] is not None:
            eq = f"{_pct(g['equilibrium_ok'])} ({_pct(g['explained'])})"
        runs = f"{g['runs']}" + (f" ({g['errors']} errors)" if g["errors"] else "")
        lines.append(
            f"| {robot} | {mode} | {kind} | {backend} | {runs} | {_pct(g['zero_violations'])} "
            f"| {_num(g['worst_excess'])} | {_pct(g['hand_ok'])} | {_num(g['hand_share_min'])} "
            f"| {_pct(g['zero_contacts'])} | {_pct(g['no_chatter'])} | {_pct(g['path_ok'])} "
            f"| {_num(g['path_ratio_max'])} | {_pct(g['goal_ok'])} | {eq} "
            f"| {_pct(g['every_bar'])} |"
        )
    return "\n".join(lines)
