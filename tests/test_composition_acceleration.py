"""The base's acceleration limits as a constraint above every controller (a velocity box).

Coordinates 0, 1, 2 are a differential base's (x, y, θ); the rest are "joints". The
base's measured velocity ``qd`` and the drive's limits make a box round its body
velocity (forward, turn) that every command's base part must stay in: what the drive
can reach within one tick (:class:`cbdsl.composition.tree.BaseAcceleration`).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_composition_tree import N, Quadratic, random_tree

from cbdsl.composition.tree import (
    BaseAcceleration,
    Concurrent,
    Leaf,
    Mode,
    NoSideslip,
    PositionLimits,
    SubjectTo,
    evaluate_tree,
)
from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

ACC = BaseAcceleration(0, 1, 2, linear=0.3, angular=1.7)
SLIP = NoSideslip(0, 1, 2)
DT = 0.05

seeds = st.integers(0, 2**32 - 1)
shapes = st.lists(st.integers(0, 2), min_size=1, max_size=6)


def _moving(rng: np.random.Generator, q: np.ndarray, speed: float) -> np.ndarray:
    """Rates of a base moving along its heading at ``speed`` [m/s], turning, joints moving."""
    qd = rng.normal(size=N)
    qd[0], qd[1] = speed * np.cos(q[2]), speed * np.sin(q[2])
    return qd


def _body(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    return ACC.rows(q) @ u


@given(seed=seeds, shape=shapes, speed=st.floats(-0.6, 0.6))
def test_every_command_is_one_the_drive_can_reach_within_the_tick(
    seed: int, shape: list[int], speed: float
) -> None:
    """Where the base's motion comes from members that write the base (a member without
    base outputs is given no share of the box, docs/semantics.md), the command's base
    part is within what the drive can reach from the measured velocity in one tick."""
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    q = rng.normal(size=N)
    qd = _moving(rng, q, speed)
    now, half = _body(q, qd), ACC.half_widths(DT)
    for mode in Mode:
        res = evaluate_tree(
            tree, Observation(q, qd=qd), mode, dt=DT, sideslip=SLIP, acceleration=ACC
        )
        writers = [m for m in res.members if np.isin([0, 1, 2], m.controller.outputs).any()]
        others = [m for m in res.members if not any(m is w for w in writers)]
        if not writers or any(np.any(_body(q, m.step)) for m in others):
            continue
        change = np.abs(_body(q, res.command) - now)
        assert np.all(change <= half * (1 + 1e-9) + 1e-12), (mode, change, half)


@given(seed=seeds, shape=shapes)
def test_a_base_that_can_stop_within_a_tick_keeps_every_guarantee(
    seed: int, shape: list[int]
) -> None:
    """Its box holds "no move", so the restriction is what it was: ◁ unchanged."""
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    q = rng.normal(size=N)
    qd = _moving(rng, q, 0.9 * ACC.linear * DT)
    qd[2] = 0.9 * ACC.angular * DT * np.sign(rng.normal())
    obs = Observation(q, qd=qd)
    proj = evaluate_tree(tree, obs, Mode.PROJECTION, dt=DT, acceleration=ACC)
    for m in proj.members:
        for d in m.dominants:
            g = proj.members[d].evaluation.gradient
            assert g @ m.step <= 1e-10 * (1 + np.linalg.norm(g) * np.linalg.norm(m.step))
    null = evaluate_tree(tree, obs, Mode.NULLSPACE, dt=DT, acceleration=ACC)
    for m in null.members:
        for d in m.dominants:
            J = null.members[d].evaluation.task_jacobian
            assert np.allclose(J @ m.step, 0.0, atol=1e-9 * (1 + np.linalg.norm(m.evaluation.step)))
    search = evaluate_tree(tree, obs, Mode.SEARCH, dt=DT, tolerance=0.0, acceleration=ACC)
    for m in search.members:
        for d in m.dominants:
            dom = search.members[d]
            change = dom.controller.potential_at(q + DT * m.step) - dom.evaluation.potential
            assert change <= 0.0


@given(seed=seeds, speed=st.floats(-0.6, 0.6))
def test_concurrency_stays_commutative_and_associative_with_the_box(
    seed: int, speed: float
) -> None:
    rng = np.random.default_rng(seed)
    a, b, c = (Leaf(Quadratic(rng, x)) for x in "abc")
    q = rng.normal(size=N)
    obs = Observation(q, qd=_moving(rng, q, speed))
    for mode in Mode:

        def run(tree, mode=mode):
            return evaluate_tree(tree, obs, mode, dt=DT, sideslip=SLIP, acceleration=ACC).command

        assert np.array_equal(run(Concurrent((a, b))), run(Concurrent((b, a))))
        left = run(Concurrent((Concurrent((a, b)), c)))
        assert np.array_equal(left, run(Concurrent((a, Concurrent((b, c))))))
        assert np.array_equal(left, run(Concurrent((c, a, b))))


@given(seed=seeds)
def test_at_rest_with_room_to_spare_the_box_changes_nothing(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, [1, 2, 0, 1])
    q = rng.normal(size=N)
    free = BaseAcceleration(0, 1, 2, linear=1e6, angular=1e6)
    for mode in Mode:
        plain = evaluate_tree(tree, Observation(q), mode, dt=DT)
        boxed = evaluate_tree(tree, Observation(q, qd=np.zeros(N)), mode, dt=DT, acceleration=free)
        assert np.allclose(plain.command, boxed.command, atol=1e-9)


class Holder(Controller):
    """A dominant that holds its goal: its task ``J q̇ = 0`` pins its subordinates."""

    def __init__(self, J: np.ndarray) -> None:
        self.J = J
        self.outputs = np.arange(3, N)
        self.label = "holder"
        self.seeks_goal = True

    def potential_at(self, q: np.ndarray) -> float:
        return 0.0

    def residual_at(self, q: np.ndarray) -> float:
        return float(np.linalg.norm(self.J @ q))

    def evaluate(self, obs: Observation) -> Evaluation:
        return Evaluation(
            potential=0.0,
            gradient=np.zeros(N),
            step=np.zeros(N),
            status=Status.CONVERGED,
            task_jacobian=self.J,
            holding=True,
        )


class Stopper(Controller):
    """A base controller that wants to stand still (blocked short of its goal)."""

    def __init__(self) -> None:
        self.outputs = np.array([0, 1, 2])
        self.label = "stopper"
        self.seeks_goal = True

    def potential_at(self, q: np.ndarray) -> float:
        return 0.0

    def evaluate(self, obs: Observation) -> Evaluation:
        return Evaluation(0.0, np.zeros(N), np.zeros(N), Status.RUNNING)


@given(seed=seeds, speed=st.floats(0.05, 0.6))
def test_a_moving_base_that_wants_to_stop_brakes_and_its_held_task_stays_pinned(
    seed: int, speed: float
) -> None:
    """The base cannot stand still in one tick. Its "no move" (the coast) brakes at the
    drive's limit, and its step is the realizable one nearest standing still; both keep
    the holding dominant's task (``J u = 0``, the joints compensating) and no sideslip."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=N)
    J = rng.normal(size=(2, N))
    qd = _moving(rng, q, speed)
    now, half = _body(q, qd), ACC.half_widths(DT)
    tree = SubjectTo(Leaf(Stopper()), Leaf(Holder(J)))
    for mode in Mode:
        obs = Observation(q, qd=qd)
        base = evaluate_tree(tree, obs, mode, dt=DT, sideslip=SLIP, acceleration=ACC).members[1]
        assert base.moving and not base.at_equilibrium
        braked = np.clip(0.0, now - half, now + half)
        assert np.allclose(_body(q, base.coast), braked, atol=1e-9)
        assert np.isclose(_body(q, base.coast)[0], speed - ACC.linear * DT, atol=1e-9)
        for u in (base.coast, base.step):
            assert np.all(np.abs(_body(q, u) - now) <= half + 1e-9)
            assert np.allclose(J @ u, 0.0, atol=1e-9)
            assert np.allclose(SLIP.rows(q) @ u, 0.0, atol=1e-12)


def test_the_coast_keeps_position_limits_where_it_can() -> None:
    """A joint at its upper limit is not pushed further by the compensating coast."""
    rng = np.random.default_rng(7)
    q = rng.normal(size=N)
    J = rng.normal(size=(1, N))
    qd = _moving(rng, q, 0.4)
    limits = PositionLimits(np.full(N, -np.inf), np.where(np.arange(N) == 3, q, np.inf), 1e-9)
    tree = SubjectTo(Leaf(Stopper()), Leaf(Holder(J)))
    res = evaluate_tree(
        tree, Observation(q, qd=qd), dt=DT, limits=limits, sideslip=SLIP, acceleration=ACC
    )
    step = res.members[1].step
    assert step[3] <= 1e-12 and np.allclose(J @ step, 0.0, atol=1e-9)
    assert np.isclose(_body(q, step)[0], 0.4 - ACC.linear * DT, atol=1e-9)


def test_without_a_measured_velocity_the_box_does_not_apply() -> None:
    rng = np.random.default_rng(3)
    tree = random_tree(rng, [1, 2, 0])
    q = rng.normal(size=N)
    for mode in Mode:
        plain = evaluate_tree(tree, Observation(q), mode, dt=DT)
        boxed = evaluate_tree(tree, Observation(q), mode, dt=DT, acceleration=ACC)
        assert np.array_equal(plain.command, boxed.command)
