"""H's near regime on a base with a goal heading: a braked turn, a consistent potential."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.binding.binder import bind
from cbdsl.controllers.controller import Observation
from cbdsl.controllers.harmonic import NEAR_GAIN, TURN_BRAKING, braked_turn_rate
from cbdsl.syntax import parse_policy


@given(
    error=st.floats(-math.pi, math.pi).filter(lambda e: abs(e) > 1e-6),
    accel=st.floats(0.2, 20.0),
)
def test_the_braked_turn_never_overshoots_an_acceleration_limited_base(error, accel) -> None:
    """Commanded every 50 ms, tracked by a base whose rate changes at most ``accel`` [rad/s²]."""
    heading, rate, dt, sub = error, 0.0, 0.05, 10
    for _ in range(2000):
        command = braked_turn_rate(heading, NEAR_GAIN, accel)
        assert abs(command) <= NEAR_GAIN * abs(heading) + 1e-12
        assert command * heading <= 0
        for _ in range(sub):
            change = max(-accel * dt / sub, min(accel * dt / sub, command - rate))
            rate += change
            heading += rate * dt / sub
        assert abs(heading) <= abs(error) + 1e-9
        # no overshoot: it may cross zero by no more than the heading tolerance (0.05 rad)
        assert heading * math.copysign(1.0, error) >= -0.05
    assert abs(heading) < 0.05


def test_the_braked_rate_is_the_smaller_of_gain_and_braking() -> None:
    assert braked_turn_rate(0.5, 4.0, None) == pytest.approx(-2.0)
    assert braked_turn_rate(-0.5, 4.0, 1.0) == pytest.approx(TURN_BRAKING * math.sqrt(1.0))
    assert braked_turn_rate(0.01, 4.0, 100.0) == pytest.approx(-0.04)


@pytest.fixture(scope="module")
def base_h():
    text = "robot pioneer2_edubot\nworld experiment2\nmain = H^<Base>φ(pickup)\n"
    bound = bind(parse_policy(text, file="t.cb"))
    (ctrl,) = bound.steps[0].controllers
    return bound.robot_model, ctrl


def _at(robot, x: float, y: float, theta: float) -> np.ndarray:
    q = robot.neutral.copy()
    q[:3] = (x, y, theta)
    return q


def test_at_the_point_the_base_turns_to_the_goal_heading(base_h) -> None:
    robot, ctrl = base_h
    ctrl.activate(Observation(q=_at(robot, 2.6, 7.5, 1.0)))
    ev = ctrl.evaluate(Observation(q=_at(robot, 2.6, 7.5, 1.0)))
    assert ev.status.value == "running"
    assert ev.step[0] == ev.step[1] == 0.0 and ev.step[2] < 0  # turning in place, towards 0
    # the gradient carries the heading term, so a turn is seen as progress
    assert float(ev.gradient @ ev.step) < 0
    # and the exact potential is the one evaluate reports
    assert ctrl.potential_at(_at(robot, 2.6, 7.5, 1.0)) == pytest.approx(ev.potential)


def test_aligned_at_the_point_the_base_holds_along_its_heading(base_h) -> None:
    robot, ctrl = base_h
    q = _at(robot, 2.62, 7.49, 0.02)  # 2 cm ahead and 1 cm aside, 1.1° off
    ctrl.activate(Observation(q=q))
    ev = ctrl.evaluate(Observation(q=q))
    assert ev.status.value == "converged"
    assert ev.step[2] == 0.0  # no turn off the heading
    assert ev.step[0] < 0  # backs onto the point along its heading
    assert ev.step[1] == pytest.approx(ev.step[0] * math.tan(0.02))


def test_a_slip_during_the_turn_does_not_end_it(base_h) -> None:
    robot, ctrl = base_h
    ctrl.activate(Observation(q=_at(robot, 2.6, 7.5, 1.0)))
    ctrl.evaluate(Observation(q=_at(robot, 2.6, 7.5, 1.0)))  # at the point: turning
    slipped = ctrl.evaluate(Observation(q=_at(robot, 2.67, 7.5, 0.8)))  # 7 cm: within 2 tol
    assert slipped.step[0] == slipped.step[1] == 0.0 and slipped.step[2] < 0
    far = ctrl.evaluate(Observation(q=_at(robot, 2.72, 7.5, 0.8)))  # 12 cm: back to the point
    assert far.step[0] != 0.0 or far.step[1] != 0.0


def test_the_base_escapes_an_obstacle_cell_several_cells_deep(base_h) -> None:
    """In the middle of the inflated crate (2–3 cells from its edge) H steps out, not fails."""
    robot, ctrl = base_h
    q = _at(robot, 2.0, 4.1, math.pi / 2)
    ctrl.activate(Observation(q=q))
    grid, status = ctrl.cspace.grid, ctrl.field.status
    cell = grid.cell_of(q[:2])
    assert status[cell] == 0  # an obstacle cell
    assert status[cell[0], cell[1] - 1] == status[cell[0], cell[1] + 1] == 0  # and its neighbours
    ev = ctrl.evaluate(Observation(q=q))
    assert ev.status.value == "running" and np.any(ev.step[:3] != 0.0)
    # following the step leaves the obstacle
    for _ in range(200):
        ev = ctrl.evaluate(Observation(q=q))
        if status[grid.cell_of(q[:2])] != 0:
            break
        q = q + 0.05 * ev.step
    assert status[grid.cell_of(q[:2])] != 0


def test_a_held_pose_includes_its_heading_in_the_task(base_h) -> None:
    """A dominant base holding a pose with a heading pins the heading for its subordinates."""
    robot, ctrl = base_h
    q = _at(robot, 2.6, 7.5, 0.01)
    ctrl.activate(Observation(q=q))
    ev = ctrl.evaluate(Observation(q=q))
    J = ev.task_jacobian
    assert J.shape == (3, robot.nq)
    assert J[2, 2] == 1.0 and np.count_nonzero(J[2]) == 1  # the heading row
    assert J[0, 0] == 1.0 and J[1, 1] == 1.0


def test_a_reversing_far_step_takes_the_best_neighbour_move(base_h) -> None:
    """Where −∇φ flips from one tick to the next (a valley between cells), H steps to the
    best ranked neighbour cell instead, and keeps doing so until it has left the cell."""
    robot, ctrl = base_h
    q = _at(robot, 5.6, 2.0, 0.0)  # far from pickup, in the open
    ctrl.activate(Observation(q=q))
    first = ctrl.evaluate(Observation(q=q))
    continuous = -ctrl.field.gradient(q[:2])
    continuous /= np.linalg.norm(continuous)
    assert ctrl._discrete_cell is None
    # pretend the last tick went the other way: the step now reverses
    ctrl._last_direction = -continuous
    ev = ctrl.evaluate(Observation(q=q))
    move = ctrl.field.candidate_moves_at(q[:2])[0]
    assert move.delta < 0
    assert ctrl._discrete_cell == ctrl.cspace.grid.cell_of(q[:2])
    expected = np.asarray(move.direction, dtype=float) / np.linalg.norm(move.direction)
    assert np.allclose(ctrl._last_direction, expected)
    assert np.any(ev.step[:3] != first.step[:3]) or np.allclose(expected, continuous)
    # the next tick in the same cell stays discrete; after the cell it is continuous again
    ctrl.evaluate(Observation(q=q))
    assert ctrl._discrete_cell is not None
    h = ctrl.cspace.grid.spacing
    away = _at(robot, 5.6 + 2 * h[0], 2.0 + 2 * h[1], 0.0)
    ctrl.evaluate(Observation(q=away))
    assert ctrl._discrete_cell is None


def test_the_base_steers_by_a_gradient_continuous_across_cell_faces(base_h) -> None:
    """The exact gradient of the multilinear field jumps where the interpolation's cells meet
    (the lines through cell centres); the base's far step descends the cell-averaged one,
    which does not, and which still descends the field."""
    _robot, ctrl = base_h
    grid = ctrl.cspace.grid
    h = np.asarray(grid.spacing, dtype=float)
    rng = np.random.default_rng(3)
    jumps_exact, jumps_smooth, checked = [], [], 0
    for _ in range(200):
        cell = rng.integers(2, np.asarray(grid.cells) - 2)
        face = grid.lower[0] + (cell[0] + 0.5) * h[0]  # cell i's centre line: a dual face
        y = grid.lower[1] + (cell[1] + rng.uniform(0.1, 0.9)) * h[1]
        left, right = np.array([face - 1e-7, y]), np.array([face + 1e-7, y])
        # away from obstacles: every point the averages read is in free space
        around = [p + d for p in (left, right) for d in (0, *np.diag(h), *np.diag(-h))]
        if not np.all(np.isfinite(ctrl.field.potential(np.stack(around)))):
            continue
        gl, gr = ctrl.field.gradient(left), ctrl.field.gradient(right)
        if np.linalg.norm(gl) < 1e-6:
            continue
        sl, sr = ctrl._steering_gradient(left, gl), ctrl._steering_gradient(right, gr)
        assert float(sl @ gl) > 0.0 and float(sr @ gr) > 0.0  # both still descend φ
        jumps_exact.append(np.linalg.norm(gl - gr) / np.linalg.norm(gl))
        jumps_smooth.append(np.linalg.norm(sl - sr) / np.linalg.norm(sl))
        checked += 1
    assert checked >= 50
    assert max(jumps_smooth) < 1e-4  # continuous: no jump across the face
    assert max(jumps_exact) > 100 * max(jumps_smooth)  # where the exact gradient jumps


class _ShiftingMap:
    """The arm scenario's masks, shifted along joint 1 by ``int(q[0])`` cells (a base move)."""

    def __init__(self) -> None:
        from cbdsl.fields.scenarios import arm_boxes

        self.scenario = arm_boxes()
        self.grid = self.scenario.grid
        self.coords = np.arange(5)
        self.shift: int | None = None
        self.steers_smoothly = False

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.shift = int(q[0])
        moved = self.scenario.shifted(axis=0, by=self.shift)
        return moved.obstacles, moved.goals

    def sense(self, objects) -> None:
        pass  # its goal follows nothing

    def stale(self, q: np.ndarray) -> bool:
        return int(q[0]) != self.shift

    def terminal(self, q: np.ndarray) -> None:
        return None  # no exact goal residual: every tick reads the field


def test_a_remap_relaxes_until_complete_and_later_ticks_refine_it() -> None:
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.fields import HarmonicField, check_completeness

    cspace = _ShiftingMap()
    field = HarmonicField(cspace.grid)
    field.set_masks(cspace.scenario.obstacles, cspace.scenario.goals)
    field.relax(warm=False)
    ctrl = HarmonicController("H", cspace, field, np.arange(5), np.ones(5), 5)
    ctrl.piecewise = False  # maps at once, refining by calls of refine_sweeps
    ctrl.refine_sweeps = 8
    ctrl.refine_tol = 0.0  # refine to the field's own tolerance
    q = np.zeros(5)
    ctrl.refresh(q)  # the first map
    while field.refinable:
        ctrl.refresh(q)
    q[0] = 1.0  # the base moved one cell
    ctrl.refresh(q)
    remap = ctrl.last_report
    assert remap.complete and not remap.converged and remap.sweeps <= 2
    ticks, sweeps = 0, remap.sweeps
    ctrl.refresh(q)  # the same tick's evaluation after the re-map: nothing more
    assert ctrl.last_report is remap
    for _ in range(1000):
        if ctrl.last_report.converged:
            break
        ctrl.refresh(q)  # a tick without a base move
        rep = ctrl.last_report
        assert rep.complete and 0 < rep.sweeps <= 8  # the arm field stays complete
        assert check_completeness(field).complete
        ticks += 1
        sweeps += rep.sweeps
    assert ctrl.last_report.converged
    # the ticks together took the sweeps of one uninterrupted warm relaxation
    assert ticks == -(-(sweeps - remap.sweeps) // 8)
    whole = HarmonicField(cspace.grid)
    for i in range(2):  # the cold relaxation, then the first map's, as the controller's field
        whole.set_masks(cspace.scenario.obstacles, cspace.scenario.goals)
        whole.relax(warm=i > 0)
    moved = cspace.scenario.shifted(axis=0, by=1)
    whole.set_masks(moved.obstacles, moved.goals)
    assert whole.relax(warm=True).sweeps == sweeps
    assert np.array_equal(whole.values, field.values)
    ctrl.refresh(q)
    assert ctrl.last_report.converged  # nothing more to refine: the field is left alone


@pytest.mark.parametrize("bad", [0, -3, 2.0, "3", True])
def test_refine_sweeps_is_a_whole_number_of_at_least_one(bad: object) -> None:
    from cbdsl.controllers.harmonic import HarmonicController
    from cbdsl.errors import ParameterError
    from cbdsl.fields import HarmonicField

    cspace = _ShiftingMap()
    ctrl = HarmonicController("H", cspace, HarmonicField(cspace.grid), np.arange(5), np.ones(5), 5)
    with pytest.raises(ParameterError, match="refine_sweeps"):
        ctrl.refine_sweeps = bad
    ctrl.refine_sweeps = 3
    assert ctrl.refine_sweeps == 3


def test_a_joint_read_just_past_its_end_stop_is_at_the_grids_edge() -> None:
    """The stowed arm's joint 2 sits at its lower limit (0°): sensor noise reads it a
    little below, and the reach takes that as the edge cell rather than failing "off the
    grid"; a reading more than half a cell out is still off the grid."""
    from cbdsl.controllers.controller import Status
    from cbdsl.controllers.harmonic import HarmonicController

    text = "robot pioneer2_edubot\nworld experiment2\nmain = H^<Manip>φ(grasp)\n"
    bound = bind(parse_policy(text, file="t.cb"))
    (h,) = [c for c in bound.steps[0].controllers if isinstance(c, HarmonicController)]
    robot = bound.robot_model
    q = robot.neutral.copy()
    q[:3] = (2.6, 7.5, 0.0)
    arm = list(robot.dofs("Manip"))
    q[arm] = np.radians([30.0, 0.0, 30.0, 0.0, 90.0])
    h.activate(Observation(q=q, time=0.0))
    for tick in range(1, 50):  # the map is made in pieces, a few ticks
        if not h.mapping:
            break
        h.refresh(q, time=-0.05 * tick)
    assert not h.mapping
    lower = float(h.cspace.grid.lower[1])
    assert lower == pytest.approx(0.0, abs=1e-9)
    noisy = q.copy()
    noisy[arm[1]] = lower - 0.003  # [rad]
    ev = h.evaluate(Observation(q=noisy, time=0.05))
    assert ev.status is Status.RUNNING and np.abs(ev.step).max() > 0
    assert h.potential_at(noisy) == pytest.approx(h.potential_at(q))
    far_out = q.copy()
    far_out[arm[1]] = lower - 0.6 * float(h.cspace.grid.spacing[1])
    ev = h.evaluate(Observation(q=far_out, time=0.1))
    assert ev.status is Status.FAILED and "off the grid" in ev.reason
