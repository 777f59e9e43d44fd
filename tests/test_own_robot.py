"""A robot of one's own: a Panda from example-robot-data on a differential base.

``robots/panda_rover.toml`` is the robot of ``docs/tutorial-own-robot.md``;
``tests/data/panda_shelf.toml`` a room with a wall shelf at the arm's elbow height.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cbdsl.cli.app import main
from cbdsl.errors import BindingError, Severity

DATA = Path(__file__).parent / "data"
ROBOT = Path(__file__).parents[1] / "robots" / "panda_rover.toml"
WORLD = DATA / "panda_shelf.toml"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def policy(tmp_path: Path, main_line: str) -> Path:
    path = tmp_path / "p.cb"
    path.write_text(f'robot "{ROBOT}"\nworld "{WORLD}"\n\nmain = {main_line}\n', encoding="utf-8")
    return path


def test_a_goal_the_carried_arm_blocks_is_blamed_on_the_arm(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    path = policy(tmp_path, "H^<Base>φ(B) ◁ H^<Manip>φ(tuck)")
    with pytest.raises(BindingError) as info:
        load_policy(str(path))
    first, *notes = info.value.diagnostics
    assert first.span is not None and first.span.file == str(path)
    assert (first.span.line, first.span.column) == (4, 18)
    assert "with the arm held in posture 'tuck'" in first.message
    assert "reaches 0.48 m from the base's centre" in first.message
    assert "obstacle 'shelf' (heights 1.2–1.26 m) is 0.38 m from the target" in first.message
    assert "footprint radius" not in first.message
    assert first.hint is not None and "hold a posture" in first.hint
    assert [(n.severity, n.span.file, n.span.line) for n in notes] == [
        (Severity.NOTE, str(WORLD), 17),
        (Severity.NOTE, str(WORLD), 13),
    ]


def test_the_same_goal_binds_with_the_arm_free(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    load_policy(str(policy(tmp_path, "H^<Base>φ(B)")))


def test_kin_defaults_to_the_declared_end_effector(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    robot = tmp_path / "panda_tcp.toml"
    text = ROBOT.read_text(encoding="utf-8")
    assert 'ee = "ee"' in text
    robot.write_text(text.replace('ee = "ee"', 'ee = "panda_hand_tcp"'), encoding="utf-8")
    code, out, err = run(capsys, "kin", str(robot))
    assert code == 0, err
    assert out.splitlines()[0] == "panda_rover, frame panda_hand_tcp"
    header = next(line for line in out.splitlines() if line.split()[:1] == ["x"])
    names = header.split()
    assert names == ["x", "y", "theta", *(f"panda_joint{i}" for i in range(1, 8))]


def test_kin_lists_every_frame_for_an_unknown_one(capsys: pytest.CaptureFixture[str]) -> None:
    from cbdsl.robot import load_robot

    code, _, err = run(capsys, "kin", str(ROBOT), "--frame", "panda_hnd")
    assert code == 2
    frames = load_robot(str(ROBOT)).frame_names
    assert len(frames) > 12
    listed = next(line for line in err.splitlines() if "valid choices:" in line)
    assert listed.split("valid choices: ")[1].split(", ") == list(frames)
    assert "did you mean 'panda_hand'?" in err
