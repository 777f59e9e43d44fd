"""The shipped policies: they check cleanly and say what the thesis says."""

from __future__ import annotations

from pathlib import Path

import pytest

from cbdsl.syntax import (
    Call,
    Controller,
    SeqOp,
    SubjectTo,
    check_policy,
    expand,
    format_expression,
    parse_policy,
)

POLICIES = Path(__file__).resolve().parent.parent / "policies"


def load(name: str):
    path = POLICIES / name
    return parse_policy(path.read_text(encoding="utf-8"), file=str(path))


@pytest.mark.parametrize("path", sorted(POLICIES.glob("*.cb")), ids=lambda p: p.name)
def test_every_shipped_policy_checks_without_a_diagnostic(path: Path) -> None:
    policy = parse_policy(path.read_text(encoding="utf-8"), file=str(path))
    assert check_policy(policy) == []
    assert policy.robot.target.text in {"pioneer2_edubot", "panda_rover"}  # shipped robots


@pytest.mark.parametrize("name", ["experiment1.cb", "experiment1_obstacle.cb"])
def test_experiment_1(name: str) -> None:
    policy = load(name)
    assert policy.world.target.text == name.removesuffix(".cb")
    body = policy.main.body
    assert format_expression(body) == "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)"
    assert isinstance(body, SubjectTo) and isinstance(body.dominant, SubjectTo)
    dominant = body.dominant.dominant
    assert isinstance(dominant, Controller) and dominant.resources[0].text == "Manip"
    assert policy.option("subject_to").value.text == "projection"


def test_experiment_2_is_the_thesis_sequence() -> None:
    policy = load("experiment2.cb")
    assert policy.world.target.text == "experiment2"
    body = policy.main.body
    assert [s.name.text for s in body.steps if isinstance(s, Call)] == [
        "move", "reach", "grip", "reach", "move", "reach", "grip", "reach", "move",
    ]  # fmt: skip
    assert [link.op for link in body.links] == [
        SeqOp.RETRY, SeqOp.THEN, SeqOp.THEN, SeqOp.THEN,
        SeqOp.RETRY, SeqOp.THEN, SeqOp.THEN, SeqOp.THEN,
    ]  # fmt: skip
    expanded = expand(policy)
    # the thesis: (H^Base ◁ H^Manip) ⇌ H^Manip → G → H^Manip → (H^Base ◁ H^Manip) ⇌ …
    shapes = [
        "◁" if isinstance(s, SubjectTo) else f"{s.type.text}<{s.resources[0].text}>"
        for s in expanded.steps
    ]
    assert shapes == [
        "◁", "H<Manip>", "G<Gripper>", "H<Manip>", "◁", "H<Manip>", "G<Gripper>", "H<Manip>", "◁",
    ]  # fmt: skip
    targets = [format_expression(s) for s in expanded.steps]
    assert targets[0] == "H^<Base>φ(pickup) ◁ H^<Manip>φ(stow)"
    assert targets[1:4] == ["H^<Manip>φ(grasp)", "G^<Gripper>φ(close)", "H^<Manip>φ(carry)"]
    assert targets[4] == "H^<Base>φ(dropoff) ◁ H^<Manip>φ(carry)"
    assert targets[5:8] == ["H^<Manip>φ(release)", "G^<Gripper>φ(open)", "H^<Manip>φ(stow)"]
    assert targets[8] == "H^<Base>φ(start) ◁ H^<Manip>φ(stow)"
    assert {o.key.text for o in policy.options} == {"subject_to", "timeout", "retries"}
