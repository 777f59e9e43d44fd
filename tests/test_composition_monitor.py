"""The run-time monitor of ◁ and the exact acceptance every mode's restriction applies."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_composition_tree import N, Quadratic, random_tree

from cbdsl.composition.monitor import check_subject_to, subject_to_nodes
from cbdsl.composition.tree import (
    Concurrent,
    Leaf,
    Mode,
    SubjectTo,
    SubjectToTolerance,
    evaluate_tree,
)
from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

seeds = st.integers(0, 2**32 - 1)
shapes = st.lists(st.integers(0, 2), min_size=1, max_size=6)
modes = st.sampled_from(list(Mode))


class Point(Controller):
    """Φ = ½‖q[:2] − c‖²; holding within ``zone`` of ``c`` (its residual is ‖q[:2] − c‖)."""

    def __init__(self, c, label: str, zone: float = 0.0, outputs=(0, 1)) -> None:
        self.c = np.asarray(c, dtype=float)
        self.zone = zone
        self.label = label
        self.outputs = np.asarray(outputs)

    def potential_at(self, q: np.ndarray) -> float:
        d = q[:2] - self.c
        return float(0.5 * d @ d)

    def residual_at(self, q: np.ndarray) -> float | None:
        return float(np.linalg.norm(q[:2] - self.c))

    def evaluate(self, obs: Observation) -> Evaluation:
        g = np.zeros(len(obs.q))
        g[:2] = obs.q[:2] - self.c
        step = np.zeros(len(obs.q))
        step[self.outputs] = -g[self.outputs]
        jac = np.zeros((2, len(obs.q)))
        jac[0, 0] = jac[1, 1] = 1.0
        return Evaluation(
            self.potential_at(obs.q),
            g,
            step,
            Status.RUNNING,
            task_jacobian=jac,
            holding=bool(np.linalg.norm(g[:2]) <= self.zone),
        )


def test_the_nodes_number_members_as_the_tick_does() -> None:
    rng = np.random.default_rng(1)
    a, b, c, d = (Leaf(Quadratic(rng, x)) for x in "abcd")
    tree = SubjectTo(Concurrent((a, b)), SubjectTo(c, d))
    res = evaluate_tree(tree, Observation(rng.normal(size=N)))
    labels = [m.controller.label for m in res.members]
    assert labels == ["d", "c", "a", "b"]
    nodes = {n.label: n for n in subject_to_nodes(tree)}
    assert nodes["c ◁ d"].dominants == (0,) and nodes["c ◁ d"].subordinates == (1,)
    outer = nodes["(a ; b) ◁ c ◁ d"]
    assert outer.dominants == (0, 1) and outer.subordinates == (2, 3)


class Circle(Point):
    """Holds ``q[:2]`` on the unit circle: residual ``|‖q[:2]‖ − 1|``, task the radial row."""

    def potential_at(self, q: np.ndarray) -> float:
        return float(0.5 * (np.linalg.norm(q[:2]) - 1.0) ** 2)

    def residual_at(self, q: np.ndarray) -> float | None:
        return float(abs(np.linalg.norm(q[:2]) - 1.0))

    def evaluate(self, obs: Observation) -> Evaluation:
        q = obs.q
        radial = np.zeros(len(q))
        radial[:2] = q[:2] / np.linalg.norm(q[:2])
        g = (np.linalg.norm(q[:2]) - 1.0) * radial
        step = np.zeros(len(q))
        step[self.outputs] = -g[self.outputs]
        return Evaluation(
            self.potential_at(q), g, step, Status.RUNNING, task_jacobian=radial[None], holding=True
        )


def _unrestricted(res, k: int):
    """The tick's members with member ``k`` given its own wish, and the command that follows."""
    members = list(res.members)
    members[k] = replace(members[k], step=members[k].evaluation.step)
    return tuple(members), sum((m.step for m in members), np.zeros_like(res.command))


@pytest.mark.parametrize("mode", list(Mode))
def test_an_unrestricted_subordinate_is_reported(mode: Mode) -> None:
    """The monitor can fail: a subordinate sent at its own wish, straight against its dominant."""
    dom = Point([0.0, 0.0], "dom", outputs=(0,))
    sub = Point([2.0, 0.0], "sub", outputs=(1, 0))
    tree = SubjectTo(Leaf(sub), Leaf(dom))
    q = np.array([1.0, 0.0, 0.0])
    res = evaluate_tree(tree, Observation(q), mode)
    assert check_subject_to(tree, res.members, q, res.command, 1.0, 0.05) == []
    members, command = _unrestricted(res, 1)
    found = check_subject_to(tree, members, q, command, 1.0, 0.05)
    assert len(found) == 1
    v = found[0]
    assert (v.dominant, v.subordinate, v.measure) == ("dom", "sub", "potential")
    assert v.excess > v.tolerance and v.value > v.without


def test_a_holding_dominant_is_judged_by_its_residual() -> None:
    dom = Point([0.0, 0.0], "dom", zone=0.5, outputs=(0,))
    sub = Point([0.0, 3.0], "sub", outputs=(1,))
    tree = SubjectTo(Leaf(sub), Leaf(dom))
    q = np.array([0.1, 0.0, 0.0])
    res = evaluate_tree(tree, Observation(q), Mode.PROJECTION)
    assert res.members[0].evaluation.holding
    # projection pins the held task: the subordinate may not move q[1] at all
    assert np.allclose(res.members[1].step, 0.0)
    assert check_subject_to(tree, res.members, q, res.command, 1.0, 0.05) == []
    members, command = _unrestricted(res, 1)
    found = check_subject_to(tree, members, q, command, 1.0, 0.05)
    assert [v.measure for v in found] == ["residual"]
    assert found[0].excess > SubjectToTolerance().residual


def test_a_second_order_leak_is_shortened_until_it_is_within_tolerance() -> None:
    """A first-order-legal step (tangent to a held circle) still leaves the circle at second
    order; the acceptance halves it until the exact residual change is within tolerance."""
    dom = Circle([0.0, 0.0], "dom", outputs=(0,))
    sub = Point([1.0, 0.5], "sub", outputs=(1,))
    tree = SubjectTo(Leaf(sub), Leaf(dom))
    q = np.array([1.0, 0.0, 0.0])  # on the residual's level set ‖q[:2]‖ = 1, moving along y
    loose = evaluate_tree(
        tree, Observation(q), Mode.PROJECTION, accept=SubjectToTolerance(residual=1.0)
    )
    tight = evaluate_tree(tree, Observation(q), Mode.PROJECTION)
    assert loose.members[1].step[1] > 0.0
    assert 0.0 < tight.members[1].step[1] < loose.members[1].step[1]
    assert check_subject_to(tree, tight.members, q, tight.command, 1.0, 0.05) == []


@given(seed=seeds, shape=shapes, mode=modes)
def test_no_mode_lets_a_subordinate_worsen_a_dominant(
    seed: int, shape: list[int], mode: Mode
) -> None:
    """Every restricted step keeps every dominant's exact potential within the tolerance,
    from where the dominants' own steps take the robot."""
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, shape)
    q = rng.normal(size=N)
    tol = SubjectToTolerance()
    res = evaluate_tree(tree, Observation(q), mode, dt=0.05, accept=tol)
    for m in res.members:
        base = q + 0.05 * sum((res.members[d].step for d in m.dominants), np.zeros(N))
        for d in m.dominants:
            dom = res.members[d].controller
            before = dom.potential_at(base)
            after = dom.potential_at(base + 0.05 * m.step)
            assert after - before <= tol.potential * max(1.0, abs(before)) + 1e-12
