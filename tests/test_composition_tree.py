"""Composition of ◁ and ; as a theory, on random quadratic potentials."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.composition.tree import (
    Concurrent,
    Leaf,
    Mode,
    PositionLimits,
    SubjectTo,
    evaluate_tree,
)
from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

N = 6  # control coordinates


class Quadratic(Controller):
    """Φ(q) = ½ (q − c)ᵀ A (q − c), stepping down its gradient on its outputs only."""

    def __init__(self, rng: np.random.Generator, label: str, zero: bool = False) -> None:
        M = rng.normal(size=(N, N))
        self.A = np.zeros((N, N)) if zero else M @ M.T / N + 0.05 * np.eye(N)
        self.c = rng.normal(size=N)
        self.outputs = np.flatnonzero(rng.random(N) < 0.6)
        if len(self.outputs) == 0:
            self.outputs = np.array([int(rng.integers(N))])
        self.label = label
        self.seeks_goal = bool(rng.random() < 0.5)

    def potential_at(self, q: np.ndarray) -> float:
        d = q - self.c
        return float(0.5 * d @ self.A @ d)

    def evaluate(self, obs: Observation) -> Evaluation:
        q = obs.q
        g = self.A @ (q - self.c)
        step = np.zeros(N)
        step[self.outputs] = -g[self.outputs]
        cand = np.array(
            [step, 0.5 * step, *np.eye(N)[self.outputs] * -np.sign(g[self.outputs])[:, None]]
        )
        status = Status.CONVERGED if np.linalg.norm(step) < 1e-9 else Status.RUNNING
        return Evaluation(
            potential=self.potential_at(q),
            gradient=g,
            step=step,
            status=status,
            task_jacobian=self.A[self.outputs],
            candidates=cand,
        )


def random_tree(rng: np.random.Generator, draw_ops: list[int], zero_p: float = 0.0):
    """A random ◁/; tree over fresh quadratic controllers, shaped by ``draw_ops``."""
    count = [0]

    def leaf():
        count[0] += 1
        return Leaf(Quadratic(rng, f"c{count[0]}", zero=rng.random() < zero_p))

    def build(depth: int):
        op = draw_ops[depth % len(draw_ops)] if depth < 4 else 0
        if op == 0:
            return leaf()
        if op == 1:
            return SubjectTo(build(depth + 1), build(depth + 2))
        return Concurrent((build(depth + 1), build(depth + 2)))

    return build(0)


seeds = st.integers(0, 2**32 - 1)
shapes = st.lists(st.integers(0, 2), min_size=1, max_size=6)


@given(seed=seeds, shape=shapes)
def test_projection_subordinates_never_counteract_dominants(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    res = evaluate_tree(tree, Observation(rng.normal(size=N)), Mode.PROJECTION)
    for m in res.members:
        for d in m.dominants:
            g = res.members[d].evaluation.gradient
            assert g @ m.step <= 1e-10 * (1 + np.linalg.norm(g) * np.linalg.norm(m.step))


@given(seed=seeds, shape=shapes)
def test_search_subordinates_never_increase_dominants_exactly(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    q = rng.normal(size=N)
    res = evaluate_tree(tree, Observation(q), Mode.SEARCH, dt=0.05, tolerance=0.0)
    for m in res.members:
        for d in m.dominants:
            dom = res.members[d]
            change = dom.controller.potential_at(q + 0.05 * m.step) - dom.evaluation.potential
            assert change <= 0.0


@given(seed=seeds, shape=shapes)
def test_nullspace_subordinates_stay_in_dominants_nullspace(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    res = evaluate_tree(tree, Observation(rng.normal(size=N)), Mode.NULLSPACE)
    for m in res.members:
        for d in m.dominants:
            J = res.members[d].evaluation.task_jacobian
            assert np.allclose(J @ m.step, 0.0, atol=1e-9 * (1 + np.linalg.norm(m.evaluation.step)))


@given(seed=seeds)
def test_concurrency_is_commutative_and_associative_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b, c = (Leaf(Quadratic(rng, x)) for x in "abc")
    q = rng.normal(size=N)
    for mode in Mode:
        ab = evaluate_tree(Concurrent((a, b)), Observation(q), mode).command
        ba = evaluate_tree(Concurrent((b, a)), Observation(q), mode).command
        assert np.array_equal(ab, ba)
        left = evaluate_tree(Concurrent((Concurrent((a, b)), c)), Observation(q), mode).command
        right = evaluate_tree(Concurrent((a, Concurrent((b, c)))), Observation(q), mode).command
        flat = evaluate_tree(Concurrent((c, a, b)), Observation(q), mode).command
        assert np.array_equal(left, right) and np.array_equal(left, flat)


@given(seed=seeds)
def test_zero_gradient_dominant_leaves_subordinate_alone(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = Leaf(Quadratic(rng, "a"))
    b = Leaf(Quadratic(rng, "b", zero=True))
    q = rng.normal(size=N)
    for mode in (Mode.PROJECTION, Mode.NULLSPACE):
        alone = evaluate_tree(a, Observation(q), mode).command
        assert np.allclose(evaluate_tree(SubjectTo(a, b), Observation(q), mode).command, alone)


@given(seed=seeds, shape=shapes)
def test_subject_to_never_changes_the_dominant(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    a, b = random_tree(rng, shape), random_tree(rng, shape[::-1])
    q = rng.normal(size=N)
    for mode in Mode:
        alone = evaluate_tree(b, Observation(q), mode)
        composed = evaluate_tree(SubjectTo(a, b), Observation(q), mode)
        for x, y in zip(alone.members, composed.members, strict=False):
            assert x.controller is y.controller and np.array_equal(x.step, y.step)


@given(seed=seeds, shape=shapes)
def test_converged_only_when_every_member_is_settled(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape, zero_p=0.3)
    res = evaluate_tree(tree, Observation(rng.normal(size=N)), Mode.PROJECTION, tolerance=1e-6)
    for m in res.members:
        if m.evaluation.status is not Status.CONVERGED:
            # its own step buys nothing, or the whole command does not improve it
            net = float(-(m.evaluation.gradient @ res.command))
            assert m.at_equilibrium == ((m.improvement <= 1e-6 or net <= 1e-6) and not m.stalled)
        assert not (m.stalled and m.dominants)
    assert (res.status is Status.CONVERGED) == all(m.at_equilibrium for m in res.members)


def test_a_blocked_subordinate_converges_but_a_stuck_dominant_stalls() -> None:
    class Flat(Controller):
        label, outputs, seeks_goal = "flat", np.arange(N), True

        def potential_at(self, q):
            return 1.0

        def evaluate(self, obs):
            return Evaluation(1.0, np.zeros(N), np.zeros(N))

    class Wall(Controller):
        label, outputs, seeks_goal = "wall", np.array([0]), True

        def potential_at(self, q):
            return 0.0

        def evaluate(self, obs):
            g = np.zeros(N)
            g[0] = -1.0
            return Evaluation(0.0, g, np.zeros(N), Status.CONVERGED)

    class Pusher(Controller):
        label, outputs, seeks_goal = "push", np.array([0]), True

        def potential_at(self, q):
            return 0.0

        def evaluate(self, obs):
            u = np.zeros(N)
            u[0] = -1.0
            return Evaluation(1.0, -u, u)

    lone = evaluate_tree(Leaf(Flat()), Observation(np.zeros(N)))
    assert lone.members[0].stalled and lone.status is Status.RUNNING
    blocked = evaluate_tree(SubjectTo(Leaf(Pusher()), Leaf(Wall())), Observation(np.zeros(N)))
    sub = blocked.members[1]
    assert np.allclose(sub.step, 0.0) and sub.at_equilibrium and not sub.stalled
    assert blocked.status is Status.CONVERGED


def test_concurrent_members_that_undo_each_other_are_at_equilibrium() -> None:
    """``a ; b`` where b pulls coordinate 0 up and a, holding its goal, pulls it back as
    hard: b's own step improves it, the command does not, so neither moves the robot and
    the composite has reached the equilibrium its priorities define."""

    class Pull(Controller):
        label, outputs, seeks_goal = "pull", np.array([0]), False

        def __init__(self, sign: float, status: Status) -> None:
            self.sign, self.status = sign, status

        def potential_at(self, q):
            return -self.sign * float(q[0])

        def evaluate(self, obs):
            g = np.zeros(N)
            g[0] = -self.sign
            return Evaluation(self.potential_at(obs.q), g, -g, self.status)

    tree = Concurrent((Leaf(Pull(-1.0, Status.CONVERGED)), Leaf(Pull(1.0, Status.RUNNING))))
    res = evaluate_tree(tree, Observation(np.zeros(N)), Mode.PROJECTION, tolerance=1e-6)
    b = res.members[1]
    assert b.improvement == 1.0 and np.allclose(res.command, 0.0)
    assert b.at_equilibrium and res.status is Status.CONVERGED
    # alone, the same pull is not at equilibrium
    alone = evaluate_tree(Leaf(Pull(1.0, Status.RUNNING)), Observation(np.zeros(N)))
    assert not alone.members[0].at_equilibrium and alone.status is Status.RUNNING


def test_holding_dominant_pins_its_task() -> None:
    """At a dominant's minimum its gradient is zero; holding keeps a subordinate off its task."""

    class Holder(Controller):
        label, outputs, seeks_goal = "hold", np.array([0]), True

        def potential_at(self, q):
            return float(0.5 * q[0] ** 2)

        def evaluate(self, obs):
            J = np.zeros((1, N))
            J[0, 0] = 1.0
            return Evaluation(
                0.0, np.zeros(N), np.zeros(N), Status.CONVERGED, task_jacobian=J, holding=True
            )

    class Pusher(Controller):
        label, outputs, seeks_goal = "push", np.arange(N), False

        def potential_at(self, q):
            return 0.0

        def evaluate(self, obs):
            return Evaluation(0.0, -np.ones(N), np.ones(N))

    res = evaluate_tree(SubjectTo(Leaf(Pusher()), Leaf(Holder())), Observation(np.zeros(N)))
    sub = res.members[1]
    assert sub.step[0] == 0.0 and np.allclose(sub.step[1:], 1.0)


def test_a_failed_member_fails_the_composite_with_its_reason() -> None:
    class Broken(Controller):
        label, outputs = "H^<Base>φ(B)", np.array([0])

        def potential_at(self, q):
            return 1.0

        def evaluate(self, obs):
            return Evaluation(1.0, np.zeros(N), np.zeros(N), Status.FAILED, "goal unreachable")

    rng = np.random.default_rng(1)
    res = evaluate_tree(
        SubjectTo(Leaf(Quadratic(rng, "a")), Leaf(Broken())), Observation(np.zeros(N))
    )
    assert res.status is Status.FAILED and res.reason == "H^<Base>φ(B): goal unreachable"


@given(seed=seeds, shape=shapes)
def test_no_step_pushes_past_a_position_limit(seed: int, shape: list[int]) -> None:
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    q = rng.normal(size=N)
    lower, upper = q - rng.uniform(0.1, 2, N), q + rng.uniform(0.1, 2, N)
    where = rng.integers(0, 3, size=N)  # 0 free, 1 at the lower limit, 2 at the upper
    lower[where == 1] = q[where == 1]
    upper[where == 2] = q[where == 2]
    limits = PositionLimits(lower, upper, margin=1e-9)
    for mode in Mode:
        res = evaluate_tree(tree, Observation(q), mode, limits=limits)
        for m in res.members:
            assert np.all(m.step[q >= upper - 1e-9] <= 1e-12)
            assert np.all(m.step[q <= lower + 1e-9] >= -1e-12)
        if mode is Mode.PROJECTION:
            for m in res.members:
                for d in m.dominants:
                    g = res.members[d].evaluation.gradient
                    assert g @ m.step <= 1e-10 * (1 + np.linalg.norm(g) * np.linalg.norm(m.step))
