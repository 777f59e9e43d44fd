"""``cbdsl robots``, ``cbdsl robot show`` and ``cbdsl kin``: output, JSON and errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cbdsl.cli.app import main
from cbdsl.robot import load_robot


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_robots_lists_every_robot(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "robots")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split()[:4] == ["name", "base", "resources", "DoF"]
    rows = {line.split()[0]: line for line in lines[1:]}
    assert set(rows) == {"pioneer2_edubot", "tiago", "so100_rover", "panda_rover"}
    assert "differential" in rows["tiago"] and " 11 " in rows["tiago"]
    code, out, _ = run(capsys, "robots", "--json")
    data = {row["name"]: row for row in json.loads(out)}
    assert data["pioneer2_edubot"]["dof"] == 9
    assert data["pioneer2_edubot"]["resources"] == ["Base", "Manip", "Gripper"]


def test_robot_show_prints_resources_limits_and_grids(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "robot", "show", "pioneer2_edubot")
    assert code == 0
    assert "Manip (also Manipulator): arm, σ θ, τ Θ" in out
    assert "grid 32 × 16 × 16 × 16 × 8 over [0°, 180°]" in out
    assert "grid 49 × 49 over the world's (x, y) bounds" in out
    assert "theta3" in out and "135°" in out  # its neutral
    assert "link joint5 → ee, radius 0.015 m" in out
    code, out, _ = run(capsys, "robot", "show", "tiago", "--frames")
    assert "torso_lift_joint = 0.15" in out and "hand_grasping_frame" in out
    code, out, _ = run(capsys, "robot", "show", "so100_rover", "--json")
    data = json.loads(out)
    assert data["renamed_frames"] == {"base": "arm_base"}
    manip = next(r for r in data["resources"] if r["name"] == "Manip")
    assert manip["grid_cells"] == [16, 16, 16, 16, 8]
    assert data["resources"][0]["lower"] == [None, None, None]  # the base is unbounded


def test_kin_json_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "kin", "pioneer2_edubot", "--json")
    assert code == 0
    data = json.loads(out)
    assert {"position", "rotation", "jacobian", "manipulability"} <= set(data)
    robot = load_robot("pioneer2_edubot")
    q = robot.neutral
    np.testing.assert_allclose(data["position"], robot.frame_position(q, "ee"), atol=1e-12)
    J = robot.jacobian(q, "ee", ("Base", "Manip"))
    np.testing.assert_allclose(data["jacobian"], J, atol=1e-12)
    assert np.array(data["jacobian"]).shape == (6, 8)
    assert data["columns"] == ["x", "y", "theta", "theta1", "theta2", "theta3", "theta4", "theta5"]
    assert data["manipulability"] == pytest.approx(robot.manipulability(q))


def test_kin_degrees_and_radians_agree(capsys: pytest.CaptureFixture[str]) -> None:
    angles = (10, 20, -30, 40, 0, 10, 5)
    frame = ("--frame", "arm_7_link", "--json")
    deg_q = [str(v) for v in angles]
    _, deg, _ = run(
        capsys, "kin", "tiago", "--degrees", "--base", "1", "2", "30", "--q", *deg_q, *frame
    )
    rad_q = [str(math.radians(v)) for v in angles]
    theta = str(math.radians(30))
    _, rad, _ = run(capsys, "kin", "tiago", "--base", "1", "2", theta, "--q", *rad_q, *frame)
    a, b = json.loads(deg), json.loads(rad)
    np.testing.assert_allclose(a["position"], b["position"], atol=1e-12)
    np.testing.assert_allclose(a["jacobian"], b["jacobian"], atol=1e-12)
    assert a["q"]["theta"] == pytest.approx(math.radians(30))


def test_kin_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "kin", "so100_rover", "--q", "0", "1.5", "-1.5", "0", "0")
    assert code == 0
    assert "position [m]:" in out and "rotation:" in out
    assert "shoulder_pan" in out and "manipulability" in out


def test_kin_wrong_number_of_joints(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "kin", "pioneer2_edubot", "--q", "1", "2")
    assert code == 2
    assert "--q takes 5 values" in err and "theta1, theta2, theta3, theta4, theta5" in err


def test_kin_unknown_robot_and_frame(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "kin", "pioner")
    assert code == 2 and "unknown robot 'pioner'" in err and "pioneer2_edubot" in err
    code, _, err = run(capsys, "kin", "pioneer2_edubot", "--frame", "joint9")
    assert code == 2 and "no frame 'joint9'" in err and "joint1" in err


def test_kin_rejects_non_finite_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "kin", "pioneer2_edubot", "--base", "nan", "0", "0")
    assert code == 2 and "finite" in err


def test_kin_notes_joints_outside_their_limits(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(
        capsys, "kin", "pioneer2_edubot", "--degrees", "--q", "200", "90", "90", "90", "90"
    )
    assert code == 0 and "theta1 = 200° lies outside its limits [0°, 180°]" in err


def test_a_bad_robot_file_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\n[model]\nurdf = "nowhere.urdf"\n[resources.Manip]\njoints = ["a"]\n'
    )
    code, _, err = run(capsys, "robot", "show", str(bad))
    assert code == 1
    assert "bad.toml:3:1: error: model.urdf: no such URDF file" in err
    assert "Traceback" not in err
    code, _, err = run(capsys, "robot", "show", str(tmp_path / "missing.toml"))
    assert code == 2 and "no such robot file" in err
