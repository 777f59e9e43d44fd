"""The suite's figures: reversals and chatter, aggregation, and one real run measured end to end."""

from __future__ import annotations

import json
import math

import numpy as np

from cbdsl.scenarios.__main__ import main
from cbdsl.scenarios.generate import generate
from cbdsl.scenarios.suite import (
    CHATTER_WINDOW,
    DEAD_W,
    figures,
    missed_bars,
    reproduce_command,
    reversals,
    table,
)

DT = 0.05


def _drive(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Integrate a unicycle from the origin: one (x, y, θ) row per tick."""
    q = np.zeros((len(v) + 1, 3))
    for k in range(len(v)):
        x, y, th = q[k]
        q[k + 1] = (x + v[k] * math.cos(th) * DT, y + v[k] * math.sin(th) * DT, th + w[k] * DT)
    return q


def test_a_straight_drive_and_one_wide_turn_reverse_nothing() -> None:
    n = 200
    assert reversals(_drive(np.full(n, 0.5), np.zeros(n)), DT) == {
        "reversals_v": 0,
        "reversals_w": 0,
        "chatter": 0,
    }
    left_then_right = np.r_[np.full(60, 0.5), np.full(60, -0.5)]
    r = reversals(_drive(np.full(120, 0.4), left_then_right), DT)
    assert r["reversals_w"] == 1 and r["chatter"] == 0


def test_turn_rate_flipping_faster_than_the_window_is_chatter() -> None:
    period = int(0.4 / DT)  # a sign flip every 0.2 s
    w = np.where((np.arange(200) // (period // 2)) % 2 == 0, 0.5, -0.5)
    r = reversals(_drive(np.full(200, 0.3), w), DT)
    assert r["reversals_w"] >= 40
    assert r["chatter"] == r["reversals_w"] - 1
    slow = np.where((np.arange(200) // int(2 * CHATTER_WINDOW / DT)) % 2 == 0, 0.5, -0.5)
    assert reversals(_drive(np.full(200, 0.3), slow), DT)["chatter"] == 0


def test_the_dead_band_hides_jitter_and_a_backing_up_base_counts_once() -> None:
    rng = np.random.default_rng(3)
    jitter = rng.uniform(-0.5, 0.5, 300) * DEAD_W
    assert reversals(_drive(np.full(300, 0.3), jitter), DT)["reversals_w"] == 0
    back = np.r_[np.full(50, 0.3), np.full(50, -0.3)]
    r = reversals(_drive(back, np.zeros(100)), DT)
    assert r["reversals_v"] == 1 and r["chatter"] == 0


def _row(**kw) -> dict:
    base = {
        "kind": "line_hold",
        "robot": "r",
        "mode": "projection",
        "backend": "kinematic",
        "outcome": "converged",
        "reachable": True,
        "violations": 0,
        "worst_excess": None,
        "hand_share": 1.0,
        "hand_reached": True,
        "contacts": 0,
        "chatter": 0,
        "path_ratio": 1.1,
        "at_goal": True,
        "goal_ok": True,
        "equilibrium_ok": None,
        "explained": None,
    }
    return {**base, **kw}


def test_figures_group_per_robot_mode_kind_and_count_against_the_bar() -> None:
    rows = [
        _row(),
        _row(violations=3, worst_excess=0.4, hand_share=0.5, chatter=2, path_ratio=1.5),
        _row(mode="search", reachable=False, goal_ok=None, equilibrium_ok=False, explained=False),
        _row(outcome="error"),
        _row(path_ratio=0.0, at_goal=False, goal_ok=False),
    ]
    f = figures(rows)
    g = f["groups"]["r projection line_hold kinematic"]
    assert g["runs"] == 4 and g["errors"] == 1
    assert g["zero_violations"] == round(2 / 3, 3) and g["worst_excess"] == 0.4
    assert g["hand_share_min"] == 0.5 and g["hand_ok"] == round(2 / 3, 3)
    # the base that stopped short has no path ratio; the run that did not bind did not converge
    assert g["path_ok"] == 0.5 and g["path_ratio_max"] == 1.5
    assert g["goal_ok"] == 0.5
    s = f["groups"]["r search line_hold kinematic"]
    assert s["goal_ok"] is None and s["equilibrium_ok"] == 0.0 and s["explained"] == 0.0
    assert f["all"]["runs"] == 5
    assert "| r | projection | line_hold | kinematic | 4 (1 errors) |" in table(rows)
    # every bar: only the first row of this group meets them all (the last stopped short)
    assert g["every_bar"] == 0.25 and s["every_bar"] == 0.0
    json.dumps(f)


def test_missed_bars_names_each_bar_a_row_misses() -> None:
    assert missed_bars(_row()) == []
    bad = _row(violations=1, hand_share=0.5, contacts=2, chatter=1, path_ratio=1.4, goal_ok=False)
    assert missed_bars(bad) == [
        "violations",
        "hand_share",
        "contacts",
        "chatter",
        "path_ratio",
        "goal_ok",
    ]
    assert missed_bars(_row(hand_reached=False, hand_share=None)) == ["hand_share"]
    short = _row(reachable=False, goal_ok=None, equilibrium_ok=True, explained=False)
    assert missed_bars(short) == ["equilibrium"]
    assert missed_bars(_row(outcome="error")) == ["error"]


def test_the_command_runs_a_base_scenario_and_measures_it_end_to_end(tmp_path, capsys) -> None:
    seed = 0
    sc = generate("base_door", "pioneer2_edubot", seed)
    argv = ["--count", "1", "--robots", sc.robot, "--kinds", sc.kind, "--modes", "projection"]
    assert main([*argv, "--seed", str(seed), "--out", str(tmp_path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    (line,) = (tmp_path / "rows.jsonl").read_text(encoding="utf-8").splitlines()
    row = json.loads(line)
    assert printed["runs"] == 1
    assert f"{sc.robot} projection {sc.kind} kinematic" in printed["groups"]
    assert (tmp_path / "worlds" / f"{sc.name}.toml").read_text(encoding="utf-8") == sc.world
    assert row["outcome"] in ("converged", "failed", "timeout", "running")
    assert row["violations"] == 0  # no ◁ in a base-only policy: nothing to violate
    assert row["hand_targets"] == 0 and row["hand_share"] is None
    assert row["contacts"] == row["contacts_base"] + row["contacts_arm"]
    assert row["shortest_m"] == sc.shortest_m
    # the base cannot beat the shortest path of its own footprint by more than the grid's slack
    if row["at_goal"]:
        assert row["path_ratio"] >= 0.97
    assert row["goal_ok"] == (row["outcome"] == "converged" and row["at_goal"])
    assert reproduce_command(row).endswith(f"--seed {seed}")
    run = tmp_path / "runs" / f"{sc.name}-projection-kinematic"
    ticks = (run / "trajectory.csv").read_text(encoding="utf-8").splitlines()
    assert len(ticks) - 1 == round(row["duration_s"] / 0.05) + 1


def test_two_jobs_run_in_a_process_pool_and_record_every_row(tmp_path, capsys) -> None:
    argv = ["--count", "1", "--robots", "pioneer2_edubot", "--kinds", "base_clutter"]
    argv += ["--modes", "projection", "search", "--jobs", "2", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["runs"] == 2
    rows = [json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert sorted(r["mode"] for r in rows) == ["projection", "search"]
    # no ◁ in a base-only policy: the mode changes nothing
    assert rows[0]["path_m"] == rows[1]["path_m"]
