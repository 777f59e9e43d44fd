"""``cbdsl run``: a policy on the simulator, its files, its plot and its comparison run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cbdsl.cli.app import main
from cbdsl.running.loading import replace_header, replace_main
from cbdsl.syntax import parse_policy


def test_replace_main_keeps_the_header_and_definitions() -> None:
    text = "robot r\nworld w\nf = G^<Gripper>φ(open)\nmain = f\n  → f\n# end\n"
    out = replace_main(text, parse_policy(text), "H^<Base>φ(B)")
    assert out == "robot r\nworld w\nf = G^<Gripper>φ(open)\nmain = H^<Base>φ(B)\n# end\n"


def test_replace_header_swaps_robot_and_world_in_place() -> None:
    text = "# top\nrobot r  # the robot\nworld w\nmain = G^<Gripper>φ(open)\n"
    out = replace_header(text, parse_policy(text), robot="tiago")
    assert out == "# top\nrobot tiago  # the robot\nworld w\nmain = G^<Gripper>φ(open)\n"
    out = replace_header(text, parse_policy(text), robot="a/b.toml", world="open")
    assert out == '# top\nrobot "a/b.toml"  # the robot\nworld open\nmain = G^<Gripper>φ(open)\n'


@pytest.mark.parametrize("robot", ["pioneer2_edubot", "so100_rover", "tiago", "panda_rover"])
def test_one_policy_runs_on_every_robot(robot: str, tmp_path, capsys) -> None:
    """The open world keys its postures per robot, and G aims inside each gripper's limits."""
    policy = tmp_path / "p.cb"
    policy.write_text("robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(open)\n")
    status = main(
        [
            "run",
            str(policy),
            "--robot",
            robot,
            "--backend",
            "kinematic",
            "--max-time",
            "5",
            "--json",
        ]
    )
    assert status == 0
    (summary,) = json.loads(capsys.readouterr().out)
    assert summary["robot"] == robot
    assert summary["outcome"] == "converged"


def test_run_rejects_an_unknown_robot_or_world_with_choices(tmp_path, capsys) -> None:
    policy = tmp_path / "p.cb"
    policy.write_text("robot pioneer2_edubot\nworld open\nmain = G^<Gripper>φ(open)\n")
    assert main(["run", str(policy), "--robot", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert "--robot: unknown robot 'nosuch'" in err
    assert "panda_rover, pioneer2_edubot, so100_rover, tiago" in err
    assert main(["run", str(policy), "--world", "nosuch"]) == 2
    assert (
        "experiment1, experiment1_disturbed, experiment1_obstacle, experiment2, kitchen, open"
        in capsys.readouterr().err
    )


def test_run_writes_logs_and_a_plot(tmp_path, capsys) -> None:
    policy = tmp_path / "p.cb"
    policy.write_text(
        "robot pioneer2_edubot\nworld experiment1\nmain = H^<Base>φ(B) ◁ H^<Manip>φ(line)\n",
        encoding="utf-8",
    )
    code = main(
        [
            "run",
            str(policy),
            "--backend",
            "kinematic",
            "--max-time",
            "1.0",
            "--out",
            str(tmp_path / "out"),
            "--plot",
            str(tmp_path / "fig.png"),
            "--compare",
            "H^<Base>φ(B)",
            "--json",
        ]
    )
    assert code == 3  # 1 s is too short to converge: a timeout
    summaries = json.loads(capsys.readouterr().out)
    assert [s["label"] for s in summaries] == ["with composition", "main = H^<Base>φ(B)"]
    assert all(s["ticks"]["count"] >= 20 for s in summaries)
    assert all(s["outcome"] == "timeout" for s in summaries)
    assert summaries[0]["base"]["path_length_m"] > 0.05
    for folder in (tmp_path / "out", tmp_path / "out" / "compare1"):
        assert {p.name for p in folder.iterdir()} >= {
            "trajectory.csv",
            "events.jsonl",
            "summary.json",
        }
    png = (tmp_path / "fig.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_run_reports_a_bad_policy_without_a_traceback(tmp_path, capsys) -> None:
    policy = tmp_path / "bad.cb"
    policy.write_text(
        "robot pioneer2_edubot\nworld experiment1\nmain = H^<Arm>φ(B)\n", encoding="utf-8"
    )
    assert main(["run", str(policy)]) == 1
    err = capsys.readouterr().err
    assert "bad.cb:3:11: error: unknown resource 'Arm'" in err and "Traceback" not in err


def test_the_hand_returns_to_its_line_after_a_knock(tmp_path, capsys) -> None:
    """Reactive recovery: a joint knocked mid-run is brought back onto the line."""
    code = main(
        [
            "run",
            "policies/experiment1.cb",
            "--backend",
            "kinematic",
            "--max-time",
            "8",
            "--displace-joint",
            "5",
            "theta2",
            "0.3",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    (s,) = json.loads(capsys.readouterr().out)
    assert code == 3 and s["outcome"] == "timeout"  # M goes on improving: 8 s is a timeout
    assert s["events"]["perturbation"] == 1
    line = s["metrics"]["H^<Manip>φ(line)"]
    assert line["hand_error_max_after_reaching_m"] > 0.03  # the knock was real
    import csv

    import numpy as np

    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world import load_world

    rows = list(csv.DictReader((tmp_path / "trajectory.csv").open(encoding="utf-8")))
    ee = np.array([[float(r[k]) for k in ("ee_x", "ee_y", "ee_z")] for r in rows[-10:]])
    d, _ = goal_distance(load_world("experiment1").target("line"), ee)
    assert d.max() < 0.005  # back on the line within 3 s


def test_a_bad_fault_option_is_a_usage_error(capsys) -> None:
    assert main(["run", "policies/experiment1.cb", "--saturate", "1", "legs", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "bad fault option" in err and "Traceback" not in err


def test_experiment2_picks_the_cup_up(tmp_path, capsys) -> None:
    """The first half of Experiment 2: drive to the cup, reach it (⇌ retrying), grasp it."""
    policy = tmp_path / "pick.cb"
    text = Path("policies/experiment2.cb").read_text(encoding="utf-8")
    head = text[: text.index("main =")]
    policy.write_text(
        head.replace(
            "world experiment2", f'world "{Path("policies/worlds/experiment2.toml").resolve()}"'
        )
        + "main = move(pickup, stow) ⇌ reach(grasp) → grip(close)\n",
        encoding="utf-8",
    )
    code = main(
        [
            "run",
            str(policy),
            "--backend",
            "kinematic",
            "--max-time",
            "90",
            "--out",
            str(tmp_path / "out"),
            "--json",
        ]
    )
    (s,) = json.loads(capsys.readouterr().out)
    assert code == 0 and s["outcome"] == "converged", s["reason"]
    events = [json.loads(line) for line in (tmp_path / "out" / "events.jsonl").open()]
    assert [e["subject"] for e in events if e["kind"] == "grasp"] == ["cup"]
    assert s["metrics"]["H^<Manip>φ(grasp)"]["hand_error_median_after_reaching_m"] < 0.01
