"""M ascends manipulability within joint limits; G opens, grasps, and fails on an empty close."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cbdsl.binding.binder import limit_margins
from cbdsl.controllers.controller import Observation, Status
from cbdsl.controllers.gripper import GripperController
from cbdsl.controllers.manipulability import ManipulabilityController
from cbdsl.robot import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot("pioneer2_edubot")


def integrate(ctrl, q, steps: int, dt: float = 0.05):
    history = []
    for k in range(steps):
        ev = ctrl.evaluate(Observation(q=q, time=k * dt))
        history.append(ev)
        q = np.clip(q + ev.step * dt, ctrl.robot.lower, ctrl.robot.upper)
    return q, history


@pytest.mark.parametrize("resources", [("Manip",), ("Base", "Manip")])
def test_m_ascends_w_and_converges(robot, rng, resources) -> None:
    for _ in range(3):
        arm = rng.uniform(np.radians(20), np.radians(160), size=5)
        q0 = robot.configuration(base=[1.0, 2.0, 0.3], arm=arm)
        ctrl = ManipulabilityController(robot, resources, "M")
        q, hist = integrate(ctrl, q0, 400)
        w = [-ev.potential for ev in hist]
        assert w[-1] > w[0]
        assert all(b >= a - 1e-9 for a, b in itertools.pairwise(w)), "w must never drop"
        assert hist[-1].status is Status.CONVERGED
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
        # it moves only what it binds, and w does not depend on the base pose
        unbound = np.setdiff1d(np.arange(robot.nq), ctrl.outputs)
        assert all(np.all(ev.step[unbound] == 0) for ev in hist)


def test_m_gradient_is_minus_dw(robot) -> None:
    q = robot.configuration(arm=np.radians([60, 100, 120, 70, 90]))
    ctrl = ManipulabilityController(robot, ("Manip",), "M")
    ev = ctrl.evaluate(Observation(q=q))
    dofs = robot.dofs("Manip")
    for k, i in enumerate(dofs):
        e = np.zeros(robot.nq)
        e[i] = 1e-6
        fd = (ctrl.potential_at(q + e) - ctrl.potential_at(q - e)) / 2e-6
        assert ev.gradient[i] == pytest.approx(fd, rel=1e-4, abs=1e-9), k


def test_m_stops_at_a_joint_limit(robot) -> None:
    ctrl = ManipulabilityController(robot, ("Manip",), "M")
    q = robot.configuration(arm=np.radians([90, 90, 135, 90, 90]))
    for j, i in enumerate(robot.dofs("Manip")):
        for bound in (robot.lower[i], robot.upper[i]):
            qq = q.copy()
            qq[i] = bound
            ev = ctrl.evaluate(Observation(q=qq))
            pushing = ev.step[i] * (1 if bound == robot.upper[i] else -1)
            assert pushing <= 0, j


def test_g_opens_and_converges(robot) -> None:
    g = robot.gripper
    ctrl = GripperController(robot, "open", "G")
    q = robot.configuration(gripper=0.0)
    for k in range(100):
        ev = ctrl.evaluate(Observation(q=q, time=0.05 * k))
        if ev.status is Status.CONVERGED:
            break
        assert abs(ev.step[g.indices[0]]) <= g.velocity[0] + 1e-12
        q = q + ev.step * 0.05
    assert ev.status is Status.CONVERGED and q[g.indices[0]] == pytest.approx(g.upper[0], abs=1e-3)


@pytest.mark.parametrize("action", ["open", "close"])
def test_g_aims_inside_the_limits_by_its_inset(robot, action: str) -> None:
    g = robot.gripper
    lo, hi = float(g.lower[0]), float(g.upper[0])
    ctrl = GripperController(robot, action, "G", inset=0.002)
    assert ctrl.target == pytest.approx(hi - 0.002 if action == "open" else lo + 0.002)
    assert GripperController(robot, action, "G", width=0.03, inset=0.002).target == 0.03
    # the inset is what the composition's position limits leave free
    margin = limit_margins(robot.lower, robot.upper)[g.indices[0]]
    assert 0 < margin <= 0.02 * (hi - lo) + 1e-15


def test_g_close_converges_on_contact_and_fails_on_nothing(robot) -> None:
    ctrl = GripperController(robot, "close", "G")
    q = robot.configuration(gripper=0.03)
    assert ctrl.evaluate(Observation(q=q)).status is Status.RUNNING
    held = ctrl.evaluate(Observation(q=q, holding="cup"))
    assert held.status is Status.CONVERGED and held.holding
    empty = ctrl.evaluate(Observation(q=robot.configuration(gripper=0.0), closed_on_nothing=True))
    assert empty.status is Status.FAILED and empty.reason == "closed on nothing"
    relaxed = GripperController(robot, "close", "G", expect_grasp=False)
    assert (
        relaxed.evaluate(Observation(q=robot.configuration(gripper=0.0))).status is Status.CONVERGED
    )


def test_m_step_is_the_numpy_formula_at_random_and_limit_configurations(robot, rng) -> None:
    """The compiled ascent equals: drop limit-pushing components of ∇w/w, gain, uniform cap."""
    m = ManipulabilityController(robot, ("Base", "Manip"), "M")
    lo, hi = robot.lower[m.dofs], robot.upper[m.dofs]
    for trial in range(40):
        q = robot.neutral.copy()
        finite = np.where(np.isfinite(lo), lo, -3.0), np.where(np.isfinite(hi), hi, 3.0)
        q[m.dofs] = rng.uniform(*finite)
        if trial % 3 == 0:  # park some coordinates on their limits
            at = rng.uniform(size=len(m.dofs)) < 0.5
            q[m.dofs] = np.where(at & np.isfinite(lo), lo, q[m.dofs])
        w, dw = robot.manipulability_gradient(q, "ee", m.dofs)
        direction = dw / w if w > 0 else dw
        qd = q[m.dofs]
        blocked = ((qd <= lo + m.margin) & (direction < 0)) | (
            (qd >= hi - m.margin) & (direction > 0)
        )
        ascent = np.where(blocked, 0.0, direction)
        rate = m.gain * ascent
        over = np.max(np.abs(rate) / robot.velocity[m.dofs], initial=0.0)
        rate = rate / over if over > 1.0 else rate
        ev = m.evaluate(Observation(q=q))
        np.testing.assert_allclose(ev.step[m.dofs], rate, rtol=1e-12, atol=1e-15)
        assert np.count_nonzero(np.delete(ev.step, m.dofs)) == 0
        settled = float(np.linalg.norm(ascent)) < m.tolerance
        assert (ev.status is Status.CONVERGED) == settled
