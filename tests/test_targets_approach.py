"""Point targets with an approach axis: validated in the world file, honoured by the goal
cells, by H's exact residual, by ``hold=`` and by the check at bind."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.errors import CbdslError
from cbdsl.world.load import load_world

WORLD = """
[bounds]
x = [0.0, 4.0]
y = [0.0, 4.0]
z = [0.0, 2.0]

[start]
base = [1.0, 2.0]
posture = "stow"

[targets.stow]
joints_deg = [30.0, 0.0, 30.0, 0.0, 90.0]

[targets.B]
base = [3.0, 2.0]

[targets.side]
point = [1.45, 2.0, 0.2]
tolerance = 0.01

[targets.above]
point = [1.45, 2.0, 0.2]
tolerance = 0.01
{approach}
"""
ABOVE = "approach = [0.0, 0.0, -1.0]\napproach_tolerance_deg = 10.0"
DOWN = np.array([0.0, 0.0, -1.0])


def approach_angle(robot, q: np.ndarray, ee: str, from_frame: str, approach: np.ndarray) -> float:
    """The angle [rad] between the hand's approach axis at ``q`` (``from_frame`` → ``ee``)
    and ``approach`` (unit), from the frames' positions alone: an oracle independent of
    the residual's Jacobian."""
    d = np.asarray(robot.frame_position(q, ee), dtype=float) - np.asarray(
        robot.frame_position(q, from_frame), dtype=float
    )
    cos = float(d @ approach) / float(np.linalg.norm(d))
    return math.acos(max(-1.0, min(1.0, cos)))


def _world(tmp_path, approach: str = ABOVE) -> str:
    path = tmp_path / "w.toml"
    path.write_text(WORLD.format(approach=approach), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    ("approach", "line", "words"),
    [
        ("approach = [0.0, 0.0, 0.0]", 24, "needs a length"),
        ("approach = [0.0, 0.0, -1.0]\napproach_tolerance_deg = 120.0", 25, "less than or equal"),
        ("approach = [0.0, -1.0]", 24, "approach[2]: Field required"),
    ],
)
def test_a_bad_approach_is_a_located_error(tmp_path, approach, line, words) -> None:
    with pytest.raises(CbdslError) as info:
        load_world(_world(tmp_path, approach))
    d = info.value.diagnostics[0]
    assert words in d.message and d.span is not None and d.span.line == line


def test_a_line_takes_no_approach(tmp_path) -> None:
    text = WORLD.format(approach="") + "\n[targets.rail]\nline = [[1, 1, 0.2], [2, 1, 0.2]]\n"
    text += "approach = [0.0, 0.0, -1.0]\n"
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CbdslError) as info:
        load_world(str(path))
    assert "approach" in info.value.diagnostics[0].message


@pytest.fixture(scope="module")
def robot():
    from cbdsl.robot import load_robot

    return load_robot("pioneer2_edubot")


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_approach_residuals_jacobian_matches_finite_differences(robot, seed) -> None:
    from cbdsl.cspace.approach import approach_residual

    rng = np.random.default_rng(seed)
    q = robot.neutral.copy()
    arm = list(robot.dofs("Manip"))
    q[arm] = rng.uniform(robot.lower[arm] + 0.1, robot.upper[arm] - 0.1)
    q[:3] = rng.uniform([-1.0, -1.0, -math.pi], [1.0, 1.0, math.pi])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)

    def residual(q):
        return approach_residual(robot, q, robot.frame_kinematics(q, "ee"), "joint5", axis, 0.3)

    r, J = residual(q)
    h = 1e-6
    for k in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[k] = h
        plus, _ = residual(q + dq)
        minus, _ = residual(q - dq)
        np.testing.assert_allclose(J[:, k], (plus - minus) / (2 * h), atol=1e-6)
    assert np.linalg.norm(r / 0.3 + axis) == pytest.approx(1.0)  # a − a*, a unit


def test_goal_cells_keep_only_cells_whose_axis_is_within_the_window(tmp_path) -> None:
    from cbdsl.cspace.approach import approach_from, axis_slack
    from cbdsl.cspace.arm import ArmLookup
    from cbdsl.robot import load_robot

    robot_model = load_robot("pioneer2_edubot")
    world = load_world(_world(tmp_path))
    lookup = ArmLookup.build(robot_model)
    pose = np.array([1.0, 2.0, 0.0])
    side = lookup.goal_cells(world.target("side"), pose)
    above = lookup.goal_cells(world.target("above"), pose)
    assert above.any() and (above <= side).all() and above.sum() < side.sum()
    flat = np.flatnonzero(side)
    table = lookup.point_table
    d = table[lookup.ee_point, flat].astype(float) - table[approach_from(lookup), flat]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    angle = np.arccos(np.clip(d @ DOWN, -1.0, 1.0))  # the mount is level: manip z is world z
    window = math.radians(10.0) + axis_slack(lookup.grid)
    np.testing.assert_array_equal(above.reshape(-1)[flat], angle <= window)


def test_the_hand_reaches_the_point_from_above_where_a_point_alone_comes_in_aslant(
    tmp_path, robot
) -> None:
    """The same point: alone, the hand ends 30° off the vertical; with ``approach`` from
    above within 10°, the hand ends within 10° of it (and within 1 cm of the point)."""
    import cbdsl

    world = _world(tmp_path)
    angles = {}
    for name in ("side", "above"):
        text = f'robot pioneer2_edubot\nworld "{world}"\nmain = H^<Manip>φ({name})\n'
        run = cbdsl.run(cbdsl.load_policy(text), backend="kinematic", max_time=30.0)
        assert run.summary.outcome == "converged", run.summary.reason
        columns = run.trajectory
        q = np.array([columns[c][-1] for c in run.log.coordinates])
        assert np.linalg.norm(robot.frame_position(q, "ee") - [1.45, 2.0, 0.2]) <= 0.01
        angles[name] = math.degrees(approach_angle(robot, q, "ee", "joint5", DOWN))
    assert angles["above"] <= 10.0 < angles["side"]
    assert angles["side"] > 20.0  # aslant, not from above


def test_an_approach_the_arm_cannot_take_at_the_points_height_is_refused_at_bind(
    tmp_path,
) -> None:
    """From below (the hand pointing up) at 5 cm above the floor: the wrist would be in
    the floor, so no cell puts the hand there with that axis."""
    from cbdsl.binding.binder import bind
    from cbdsl.syntax import parse_policy

    text = WORLD.format(approach="") + (
        "\n[targets.under]\npoint = [1.45, 2.0, 0.03]\ntolerance = 0.01\n"
        "approach = [0.0, 0.0, 1.0]\napproach_tolerance_deg = 5.0\n"
    )
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    policy = f'robot pioneer2_edubot\nworld "{path}"\nmain = H^<Manip>φ(under)\n'
    with pytest.raises(CbdslError) as info:
        bind(parse_policy(policy, file="p.cb"))
    d = info.value.diagnostics[0]
    assert "coming in along (0, 0, 1) within 5°" in d.message
    assert d.span is not None and (d.span.line, d.span.column) == (3, 19)  # at the name


def test_hold_keeps_the_approach_axis_as_well_as_the_point(robot) -> None:
    """A base step carried by ``hold=`` with a held approach moves neither the hand nor
    its axis, to first order, wherever the arm can compensate (well-conditioned): 200
    seeded configurations, of which the well-conditioned ones are checked."""
    from cbdsl.controllers.constrained import HoldFrame
    from cbdsl.cspace.approach import approach_residual

    class Still:
        label = "base"
        seeks_goal = True
        outputs = np.arange(3)

    hold = HoldFrame(Still(), robot, "ee", None, approach_from="joint5")
    arm = list(robot.dofs("Manip"))
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(200):
        q = robot.neutral.copy()
        q[arm] = rng.uniform(robot.lower[arm] + 0.2, robot.upper[arm] - 0.2)
        q[:3] = rng.uniform([-1.0, -1.0, -math.pi], [1.0, 1.0, math.pi])
        step = np.zeros(robot.nq)
        step[:2] = rng.normal(size=2)  # a base translation [m/s]
        fk = robot.frame_kinematics(q, "ee")
        _, Ja = approach_residual(robot, q, fk, "joint5", np.zeros(3), 1.0)
        J = np.vstack([robot.jacobian(q, "ee")[:3], Ja])
        if np.linalg.svd(J[:, arm], compute_uv=False)[4] < 0.05:  # near a singularity
            continue
        checked += 1
        u = hold.compensate(q, step)
        assert np.linalg.norm(J @ u) <= 1e-3 * np.linalg.norm(u)
        assert np.allclose(u[:3], step[:3])  # the base's own step is kept
        # without the approach held, the same step turns the axis
        plain = HoldFrame(Still(), robot, "ee", None).compensate(q, step)
        assert np.linalg.norm(Ja @ plain) > 10 * np.linalg.norm(Ja @ u)
    assert checked >= 20


def test_the_notation_sets_the_approach_and_the_checks_locate_its_misuse(tmp_path) -> None:
    """``approach=down`` on the point gives the same target as the world file's approach;
    a misused keyword is a located error with the valid choices."""
    from cbdsl.binding.binder import bind
    from cbdsl.binding.factories import goal_of
    from cbdsl.errors import CheckError
    from cbdsl.syntax import parse_policy

    world = _world(tmp_path)
    head = f'robot pioneer2_edubot\nworld "{world}"\n'
    policy = parse_policy(head + "main = H^<Manip>φ(side, approach=down, approach_tolerance=10)\n")
    target = goal_of(policy.main.body, load_world(world))
    assert target == load_world(world).target("above")
    (h,) = bind(policy).steps[0].controllers
    assert h.cspace._approach is not None  # the arm's map honours it
    for main, at, words, choices in (  # ``at``: where the error points
        ("H^<Manip>φ(side, approach=sideways)", "sideways", "takes a direction's name", "down"),
        ("H^<Base>φ(B, approach=down)", "approach=", "applies to an arm's H", None),
        ("H^<Manip>φ(stow, approach=down)", "approach=", "applies to a point target", None),
        ("H^<Manip>φ(side, approach_tolerance=10)", "approach_", "needs an approach", None),
        ("H^<Manip>φ(side, approach=down, approach_tolerance=100)", "100", "(0, 90]", None),
    ):
        line = f"main = {main}"
        with pytest.raises(CheckError) as info:
            bind(parse_policy(head + line + "\n", file="p.cb"))
        d = info.value.diagnostics[0]
        assert words in d.message, d.message
        assert d.span is not None and (d.span.line, d.span.column) == (3, line.index(at) + 1)
        if choices:
            assert choices in d.choices
