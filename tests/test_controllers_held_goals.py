"""Issue #11's fixes to a base held to an arm's goal, and to a line's ends.

- the base's near regime closes on the redirected goal (the nearest holding place),
  not on a B that no holding place reaches;
- the base brakes onto its goal point within its drive's acceleration;
- a base that drifts out of its holding region escapes back into it;
- a line target's residual, and the ``hold=`` projector, see the segment's ends.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.binding.binder import bind
from cbdsl.controllers.controller import Observation
from cbdsl.controllers.harmonic import DRIVE_BRAKING, braked_speed
from cbdsl.controllers.harmonic_maps import HAND_TOLERANCE, line_projector
from cbdsl.syntax import parse_policy
from cbdsl.world.targets import LineTarget

_coord = st.floats(-3.0, 3.0)
_point = st.tuples(_coord, _coord, _coord)


@given(start=_point, end=_point, p=_point)
def test_a_lines_projector_frees_the_direction_along_it_only_between_its_ends(
    start, end, p
) -> None:
    a, b, x = (np.array(v, dtype=float) for v in (start, end, p))
    if np.linalg.norm(b - a) < 1e-3:
        return
    P = line_projector(LineTarget(line=[list(start), list(end)]))
    d = (b - a) / np.linalg.norm(b - a)
    t = float((x - a) @ (b - a)) / float((b - a) @ (b - a))
    across = np.eye(3) - np.outer(d, d)
    # free along the line only more than the tolerance (default 1 cm) from either end
    margin = min(HAND_TOLERANCE / float(np.linalg.norm(b - a)), 0.5)
    interior = margin < t < 1.0 - margin
    expected = across if interior else np.eye(3)
    assert np.allclose(P(x), expected)
    assert np.allclose(P(None), across)
    # where P frees d, moving along the line keeps the closest point's offset: interior only
    if interior:
        assert np.allclose(P(x) @ d, 0.0, atol=1e-12)
    else:
        assert np.allclose(P(x) @ d, d)


@given(distance=st.floats(0.0, 5.0), accel=st.floats(0.05, 5.0))
def test_a_base_at_its_braked_speed_stops_within_the_distance(distance, accel) -> None:
    """From ``braked_speed(d)``, braking at ``a`` stops within ``DRIVE_BRAKING² d``."""
    v = braked_speed(distance, accel)
    assert v == pytest.approx(DRIVE_BRAKING * math.sqrt(2.0 * accel * distance))
    assert v * v / (2.0 * accel) <= DRIVE_BRAKING**2 * distance + 1e-12
    assert braked_speed(distance, None) == math.inf
    assert braked_speed(-1.0, accel) == 0.0


@pytest.fixture(scope="module")
def figure_5_5():
    """Figure 5.5's world: B lies 0.78 m beyond every place that holds the line."""
    from cbdsl.controllers.constrained import HoldFrame

    text = (
        "robot pioneer2_edubot\nworld experiment1_obstacle\n"
        "main = H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)\n"
    )
    bound = bind(parse_policy(text, file="o.cb"))
    (base,) = [c for c in bound.steps[0].controllers if isinstance(c, HoldFrame)]
    return bound.robot_model, base.inner


def _at(robot, x: float, y: float, theta: float) -> np.ndarray:
    q = robot.neutral.copy()
    q[:3] = (x, y, theta)
    return q


def test_the_near_regime_closes_on_the_redirected_goal(figure_5_5) -> None:
    """The aim is a goal cell's centre, 0.78 m from B; the near regime is round it, and
    standing at B (no holding place) the base is in its far regime, not at its goal."""
    robot, ctrl = figure_5_5
    cs = ctrl.cspace
    aim = np.asarray(cs.aim)
    assert np.linalg.norm(aim - np.asarray(cs.goal_xy)) == pytest.approx(0.78, abs=0.01)
    _, goals = cs.masks(robot.neutral)
    assert goals[cs.grid.cell_of(aim)]
    q = _at(robot, aim[0] + 0.01, aim[1], 0.0)
    ctrl.activate(Observation(q=q))
    ev = ctrl.evaluate(Observation(q=q))
    assert ev.holding and ev.status.value == "converged"
    assert np.allclose(cs.terminal(q).r, [0.01, 0.0])
    at_b = _at(robot, *cs.goal_xy, 0.0)
    assert not ctrl.evaluate(Observation(q=at_b)).holding


def test_the_far_step_slows_to_what_the_drive_can_stop_from(figure_5_5) -> None:
    """Just outside the near zone the far step is no faster than braking allows (the cap
    is the braked speed of the way left to the zone plus that of the zone's radius)."""
    robot, ctrl = figure_5_5
    cs = ctrl.cspace
    aim = np.asarray(cs.aim)
    accel = float(robot.base.max_linear_acceleration)
    for gap in (0.05, 0.2, 0.5):
        q = _at(robot, aim[0] - cs.zone - gap, aim[1], 0.0)
        ctrl.activate(Observation(q=q))
        ev = ctrl.evaluate(Observation(q=q))
        assert not ev.holding
        # the steered point's speed: forward v, and ω times the look-ahead sideways
        v = math.hypot(ev.step[0], ev.step[1])
        speed = math.hypot(v, ev.step[2] * cs.lookahead)
        assert 0.0 < speed <= braked_speed(gap, accel) + braked_speed(cs.zone, accel) + 1e-9


def test_a_base_outside_its_holding_region_escapes_back_into_it(figure_5_5) -> None:
    """South of the block, where the hand cannot hold the line (soft obstacles of the
    composed map, many cells deep), H steps back towards the region instead of failing."""
    robot, ctrl = figure_5_5
    cs = ctrl.cspace
    grid, status = cs.grid, None
    q = _at(robot, 5.0, 1.2, 0.0)
    cell = grid.cell_of(q[:2])
    assert cs.soft_obstacles is not None and cs.soft_obstacles[cell]
    ctrl.activate(Observation(q=q))
    status = ctrl.field.status
    assert status[cell] == 0
    for _ in range(1200):
        ev = ctrl.evaluate(Observation(q=q))
        assert ev.status.value != "failed", ev.reason
        if status[grid.cell_of(q[:2])] != 0:
            break
        q = q + 0.05 * ev.step
    assert status[grid.cell_of(q[:2])] != 0
    assert not cs.soft_obstacles[grid.cell_of(q[:2])]
