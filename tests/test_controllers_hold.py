"""hold=FRAME: a base step with arm compensation keeps the frame on its manifold."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.controllers.constrained import HoldFrame, damped_pinv
from cbdsl.controllers.controller import Controller, Evaluation, Observation
from cbdsl.robot import load_robot


class BaseMover(Controller):
    """Asks the base for a fixed planar velocity."""

    def __init__(self, robot, v) -> None:
        self.label = "mover"
        self.outputs = robot.dofs("Base")
        self.n = robot.nq
        self.v = np.asarray(v, dtype=float)

    def potential_at(self, q):
        return 0.0

    def evaluate(self, obs):
        step = np.zeros(self.n)
        step[self.outputs] = self.v
        return Evaluation(0.0, np.zeros(self.n), step)


@pytest.fixture(scope="module")
def robot():
    return load_robot("pioneer2_edubot")


def line_projector(direction):
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return lambda p: np.eye(3) - np.outer(d, d)


@given(
    seed=st.integers(0, 2**32 - 1),
    v=st.tuples(*[st.floats(-0.5, 0.5)] * 2, st.floats(-0.3, 0.3)),
)
def test_compensated_step_keeps_the_frame_on_its_line(robot, seed, v) -> None:
    rng = np.random.default_rng(seed)
    arm = np.radians(rng.uniform(40, 140, size=5))
    q = robot.configuration(base=[2.0, 3.0, rng.uniform(-np.pi, np.pi)], arm=arm)
    d = rng.normal(size=3)
    hold = HoldFrame(BaseMover(robot, v), robot, "ee", line_projector(d))
    ev = hold.evaluate(Observation(q=q))
    J = robot.jacobian(q, "ee")[:3]
    P = line_projector(d)(None)
    base = robot.dofs("Base")
    assert np.allclose(ev.step[base], v)
    # the frame's velocity has no component across the line (up to the damping)
    assert np.linalg.norm(P @ J @ ev.step) <= 1e-4 * (1 + np.linalg.norm(v))


def test_point_hold_fixes_the_frame_and_integrates(robot) -> None:
    q = robot.configuration(base=[2.0, 3.0, 0.0], arm=np.radians([120, 80, 120, 90, 90]))
    hold = HoldFrame(BaseMover(robot, [0.05, 0.02, 0.0]), robot, "ee", None)
    p0 = robot.frame_position(q, "ee")
    for _ in range(20):
        q = q + 0.05 * hold.evaluate(Observation(q=q)).step
    assert np.linalg.norm(robot.frame_position(q, "ee") - p0) < 2e-3
    assert q[0] == pytest.approx(2.05) and q[1] == pytest.approx(3.02)


def test_damped_pinv_is_finite_at_a_singularity() -> None:
    A = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    X = damped_pinv(A)
    assert np.all(np.isfinite(X)) and X.shape == (2, 3)
    assert np.allclose(X @ A, [[1.0, 0.0], [0.0, 0.0]], atol=1e-5)


def test_unknown_frame_fails_at_construction(robot) -> None:
    from cbdsl.errors import BindingError

    with pytest.raises(BindingError) as info:
        HoldFrame(BaseMover(robot, [0, 0, 0]), robot, "hand", None)
    assert "no frame 'hand'" in str(info.value) and "base" in info.value.diagnostics[0].choices


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 3), n=st.integers(1, 9))
def test_compiled_damped_pinv_is_the_formula(seed: int, m: int, n: int) -> None:
    A = np.random.default_rng(seed).normal(size=(m, n))
    lam = 1e-3
    ref = A.T @ np.linalg.solve(A @ A.T + lam**2 * np.eye(m), np.eye(m))
    # with more rows than columns A Aᵀ + λ²I has condition ~1/λ²: rounding grows with it
    np.testing.assert_allclose(damped_pinv(A, lam), ref, rtol=1e-7, atol=1e-9)


def test_compensation_is_the_numpy_formula_and_keeps_every_other_field(robot) -> None:
    import dataclasses

    rng = np.random.default_rng(7)
    proj = line_projector([1.0, 0.5, 0.0])
    hold = HoldFrame(BaseMover(robot, [0.2, -0.1, 0.3]), robot, "ee", proj)
    arm = robot.dofs("Manip")
    other = np.setdiff1d(np.arange(robot.nq), arm)
    for _ in range(20):
        q = robot.neutral.copy()
        q[arm] = rng.uniform(robot.lower[arm], robot.upper[arm])
        q[2] = rng.uniform(-np.pi, np.pi)
        step = rng.normal(size=robot.nq)
        fk = robot.frame_kinematics(q, "ee")
        J, P = fk.jacobian[:3], proj(fk.position)
        drift = P @ (J[:, other] @ step[other])
        ref = step.copy()
        ref[arm] += -(P @ J[:, arm]).T @ np.linalg.solve(
            (P @ J[:, arm]) @ (P @ J[:, arm]).T + 1e-6 * np.eye(3), drift
        )
        np.testing.assert_allclose(hold.compensate(q, step), ref, atol=1e-9)
    inner = hold.inner.evaluate(Observation(q=q))
    ev = hold.evaluate(Observation(q=q))
    for f in dataclasses.fields(Evaluation):
        if f.name not in ("step", "candidates"):
            assert getattr(ev, f.name) is getattr(inner, f.name) or np.array_equal(
                getattr(ev, f.name), getattr(inner, f.name)
            ), f.name
