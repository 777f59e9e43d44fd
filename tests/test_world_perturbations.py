"""A world's [perturbations]: parsed, checked at their keys, merged with a run's, and struck."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from cbdsl.errors import BindingError, WorldFileError
from cbdsl.robot import load_robot
from cbdsl.sim import KinematicBackend
from cbdsl.sim.adapter import spec_from
from cbdsl.sim.spec import JointDisplacement, ObjectMove, PerturbationSpec, SensorNoise
from cbdsl.world import load_world

BASE = """
description = "a room with a cup"
[start]
base = [2.0, 2.0]
[objects.cup]
shape = "cylinder"
radius = 0.02
height = 0.1
mass = 0.1
at = [3.0, 2.0, 0.0]
"""


def _world(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "w.toml"
    path.write_text(textwrap.dedent(BASE) + textwrap.dedent(extra))
    return path


def test_the_disturbed_experiment_world_carries_its_faults() -> None:
    w = load_world("experiment1_disturbed")
    kinds = [e.kind for e in w.perturbations.events]
    assert kinds == ["joint_displacement", "base_impulse"]
    assert w.perturbations.noise.base_xy == 0.001
    assert load_world("experiment1").perturbations == PerturbationSpec()


def test_events_of_every_kind_parse(tmp_path: Path) -> None:
    w = load_world(
        _world(
            tmp_path,
            """
            [perturbations.noise]
            joints = 0.01
            [[perturbations.events]]
            kind = "object_move"
            time = 3.0
            object = "cup"
            position = [4.0, 2.0]
            [[perturbations.events]]
            kind = "saturation"
            time = 1.0
            target = "arm"
            factor = 0.5
            [[perturbations.events]]
            kind = "base_impulse"
            time = 2.0
            impulse = [1.0, 0.0]
            """,
        )
    )
    assert [e.time for e in w.perturbations.events] == [3.0, 1.0, 2.0]
    assert isinstance(w.perturbations.events[0], ObjectMove)
    lines = w.perturbations.describe()
    assert lines[0] == "sensor noise (std): joints 0.01 rad"
    assert [line.split(":")[0] for line in lines[1:]] == ["at 1 s", "at 2 s", "at 3 s"]


@pytest.mark.parametrize(
    ("extra", "line", "words"),
    [
        (
            '[[perturbations.events]]\nkind = "object_move"\ntime = 1.0\nobject = "mug"\n'
            "position = [4.0, 2.0]\n",
            14,
            "object_move names 'mug', but the world's objects are: cup",
        ),
        (
            '[[perturbations.events]]\nkind = "object_move"\ntime = 1.0\nobject = "cup"\n'
            "position = [40.0, 2.0]\n",
            15,
            "outside the world's bounds",
        ),
        (
            '[[perturbations.events]]\nkind = "saturation"\ntime = 1.0\ntarget = "arm"\n'
            "factor = 2.0\n",
            15,
            "less than or equal to 1",
        ),
        ("[perturbations.noise]\nbase_xy = -1.0\n", 12, "greater than or equal to 0"),
        ("[perturbations.noise]\nwobble = 1.0\n", 12, "wobble"),
        ('[[perturbations.events]]\nkind = "earthquake"\ntime = 1.0\n', 12, "earthquake"),
    ],
)
def test_bad_perturbations_are_errors_at_their_key(
    tmp_path: Path, extra: str, line: int, words: str
) -> None:
    path = _world(tmp_path, extra)
    with pytest.raises(WorldFileError) as caught:
        load_world(path)
    rendered = caught.value.render()
    assert words in rendered
    spans = [d.span for d in caught.value.diagnostics if d.span is not None]
    assert spans and spans[0].file == str(path) and spans[0].line == line


def test_a_run_adds_its_faults_to_the_worlds(tmp_path: Path) -> None:
    robot = load_robot("pioneer2_edubot")
    world = load_world("experiment1_disturbed")
    own = spec_from(robot, world).perturbations
    assert own == world.perturbations
    extra = PerturbationSpec(events=(JointDisplacement(time=1.0, joint="theta1", delta=0.1),))
    merged = spec_from(robot, world, perturbations=extra).perturbations
    assert merged.noise == world.perturbations.noise  # the run set no noise of its own
    assert [e.time for e in merged.events] == [8.0, 14.0, 1.0]
    noisy = PerturbationSpec(noise=SensorNoise(joints=0.05))
    assert spec_from(robot, world, perturbations=noisy).perturbations.noise.joints == 0.05


def test_a_worlds_joint_must_be_the_robots(tmp_path: Path) -> None:
    path = _world(
        tmp_path,
        '[[perturbations.events]]\nkind = "joint_displacement"\ntime = 1.0\n'
        'joint = "elbow"\ndelta = 0.1\n',
    )
    with pytest.raises(BindingError) as caught:
        spec_from(load_robot("pioneer2_edubot"), load_world(path))
    d = caught.value.diagnostics[0]
    assert "joint_displacement names 'elbow'" in d.message
    assert d.choices == ("theta1", "theta2", "theta3", "theta4", "theta5")
    assert d.span is not None and d.span.line == 14


def test_the_worlds_faults_strike_in_a_run() -> None:
    robot = load_robot("pioneer2_edubot")
    backend = KinematicBackend(spec_from(robot, load_world("experiment1_disturbed")))
    backend.reset(0)
    before = backend.advance(7.9).q_true.copy()
    after = backend.advance(0.2)  # to t = 8.1 s: the knock, not yet the shove
    struck = [e for e in backend.events() if e.kind.value == "perturbation"]
    assert [e.subject for e in struck] == ["joint_displacement"]
    j = robot.coordinate_names.index("theta2")
    assert after.q_true[j] - before[j] == pytest.approx(0.3, abs=1e-9)
