"""A forced coast keeps its dominants' exact figures, not only their first order.

A base that cannot stop within a tick coasts; the joints that compensate its braking
and turning keep a held hand still only to first order. ``_kept_exactly`` corrects the
joint part with the dominant's exact residual. Checked on a planar base carrying a
two-link arm, at seeded random poses and base velocities.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.composition.tree import (
    BaseAcceleration,
    MemberResult,
    Mode,
    SubjectToTolerance,
    _AfterDominants,
    _kept_exactly,
    _Tick,
    dominant_figure,
)
from cbdsl.controllers.controller import Evaluation, Status

L1, L2 = 0.4, 0.3  # [m] the arm's links
DT = 0.05  # [s]


def hand(q: np.ndarray) -> np.ndarray:
    x, y, th, a, b = q
    return np.array(
        [
            x + L1 * np.cos(th + a) + L2 * np.cos(th + a + b),
            y + L1 * np.sin(th + a) + L2 * np.sin(th + a + b),
        ]
    )


def jacobian(q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    return np.column_stack([(hand(q + h * e) - hand(q - h * e)) / (2 * h) for e in np.eye(5)])


class HeldHand:
    """A dominant that holds the hand at ``goal``: its residual is the distance to it."""

    label = "H^<Arm>φ(goal)"
    outputs = np.array([3, 4])
    seeks_goal = True

    def __init__(self, goal: np.ndarray) -> None:
        self.goal = goal

    def residual_at(self, q: np.ndarray) -> float:
        return float(np.linalg.norm(hand(q) - self.goal))

    def potential_at(self, q: np.ndarray) -> float:
        return 0.5 * self.residual_at(q) ** 2


def _case(seed: int):
    rng = np.random.default_rng(seed)
    q = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi), *rng.uniform(0.3, 2.6, 2)])
    dom = HeldHand(hand(q))
    grad = jacobian(q).T @ (hand(q) - dom.goal)  # zero at the goal: use the residual's
    grad = grad + jacobian(q)[0] * 1e-3  # direction off the goal, as the controller's
    ev = Evaluation(
        0.0, grad, np.zeros(5), Status.CONVERGED, task_jacobian=jacobian(q), holding=True
    )
    d = MemberResult(dom, ev, np.zeros(5), (), 0.0, True)
    v, w = rng.uniform(0.3, 0.8), rng.uniform(-1.5, 1.5)
    base = np.array([v * np.cos(q[2]), v * np.sin(q[2]), w, 0.0, 0.0])
    # the first-order compensation: the joints cancel the hand's motion from the base
    J = jacobian(q)
    joints = -np.linalg.lstsq(J[:, 3:], J[:, :3] @ base[:3], rcond=None)[0]
    coast = base + np.array([0, 0, 0, *joints])
    acc = BaseAcceleration(0, 1, 2, linear=0.3, angular=1.0)
    tick = _Tick(
        q,
        Mode.PROJECTION,
        DT,
        1e-6,
        {},
        [],
        np.zeros((0, 5)),
        np.zeros(0),
        np.zeros((0, 5)),
        SubjectToTolerance(),
        acc.rows(q),
        (0, 1, 2),
    )
    return q, d, coast, tick


@given(st.integers(0, 2**31 - 1))
def test_a_corrected_coast_is_never_worse_and_keeps_the_base_braking(seed: int) -> None:
    q, d, coast, tick = _case(seed)
    out = _kept_exactly(coast, _AfterDominants([d], tick), tick, np.arange(5))
    assert np.array_equal(out[:3], coast[:3])  # the base's braking is not touched
    before = dominant_figure(d.controller, d.evaluation, q + DT * coast)[1]
    after = dominant_figure(d.controller, d.evaluation, q + DT * out)[1]
    assert after <= before + 1e-12


def test_over_many_poses_the_correction_brings_the_second_order_remainder_within_tolerance() -> (
    None
):
    """Where the first-order coast leaves the hand off by more than the tolerance (2e-4 m
    a tick), the corrected one is within it in most poses; near a singular pose the bound
    on one correction stops it short."""
    tol = SubjectToTolerance().residual
    worse, fixed = 0, 0
    for seed in range(300):
        q, d, coast, tick = _case(seed)
        before = dominant_figure(d.controller, d.evaluation, q + DT * coast)[1]
        if before <= tol:
            continue
        worse += 1
        out = _kept_exactly(coast, _AfterDominants([d], tick), tick, np.arange(5))
        fixed += dominant_figure(d.controller, d.evaluation, q + DT * out)[1] <= tol
    assert worse >= 30  # the case is exercised
    assert fixed >= 0.85 * worse  # measured: 257 of 297 (the rest near a singular pose)
