"""When H re-maps its field: deferred while the exact residual governs, kept if unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.controllers.harmonic import HarmonicController, Terminal
from cbdsl.fields import HarmonicField, check_completeness
from cbdsl.fields.scenarios import arm_boxes


class _Map:
    """The arm scenario's masks, shifted along joint 1 by ``int(q[0])`` cells (a base move).

    ``q[1]`` is the distance from the goal: within ``zone`` the near regime governs.
    ``moves_masks=False`` leaves the masks where they are whatever ``q[0]`` says (a
    base that moved with nothing new in the arm's reach).
    """

    zone = 1.0
    steers_smoothly = False

    def __init__(self, moves_masks: bool = True) -> None:
        self.scenario = arm_boxes()
        self.grid = self.scenario.grid
        self.coords = np.arange(5)
        self.moves_masks = moves_masks
        self.shift: int | None = None
        self.calls = 0

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.calls += 1
        self.shift = int(q[0])
        moved = self.scenario.shifted(axis=0, by=self.shift if self.moves_masks else 0)
        return moved.obstacles, moved.goals

    def stale(self, q: np.ndarray) -> bool:
        return int(q[0]) != self.shift

    def terminal(self, q: np.ndarray) -> Terminal:
        return Terminal(np.array([q[1]]), np.zeros((1, 5)), 0.1, self.zone)


def _controller(cspace: _Map) -> HarmonicController:
    field = HarmonicField(cspace.grid)
    return HarmonicController("H", cspace, field, np.arange(5), np.ones(5), 5)


def test_within_the_goals_zone_the_field_is_neither_re_mapped_nor_refined() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    near = np.array([0.0, 0.5, 0.0, 0.0, 0.0])
    assert ctrl.field_unread(near)
    ctrl.refresh(near)  # the first map is never deferred (potential_at may read it)
    assert cspace.calls == 1 and ctrl.last_report.complete
    first = ctrl.last_report
    assert ctrl.field.refinable
    for _ in range(3):
        ctrl.refresh(near)  # in the zone: no refinement either
    assert ctrl.last_report is first and ctrl.field.refinable
    moved = near.copy()
    moved[0] = 1.0  # the base moves while the step is near: the masks go stale, no re-map
    for _ in range(3):
        ctrl.refresh(moved)
    assert cspace.calls == 1 and ctrl.last_report is first
    moved[1] = 2.0  # leaving the zone re-maps at once, at the pose of that tick
    ctrl.refresh(moved)
    assert cspace.calls == 2 and cspace.shift == 1
    assert check_completeness(ctrl.field).complete
    ctrl.refresh(moved)  # the same tick's evaluation: nothing more
    assert cspace.calls == 2
    ctrl.refresh(moved + np.array([0.0, 0.1, 0.0, 0.0, 0.0]))  # the next far tick refines
    assert ctrl.last_report.sweeps == ctrl.refine_sweeps


def test_eager_re_mapping_maps_in_the_zone_too() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    ctrl.lazy = False
    q = np.array([0.0, 0.5, 0.0, 0.0, 0.0])
    ctrl.refresh(q)
    q[0] = 1.0
    ctrl.refresh(q)
    assert cspace.calls == 2 and cspace.shift == 1


def test_a_re_map_to_the_same_masks_keeps_the_field_and_its_refinement() -> None:
    cspace = _Map(moves_masks=False)
    ctrl = _controller(cspace)
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.refresh(q)
    status = ctrl.field.status.copy()
    assert ctrl.field.refinable  # relaxed until complete only
    runs_before = ctrl.last_report
    q[0] = 1.0  # stale, but the masks come out the same
    ctrl.refresh(q)
    assert cspace.calls == 2  # the masks were computed and compared
    rep = ctrl.last_report
    assert rep is not runs_before and rep.sweeps == ctrl.refine_sweeps  # refined, not relaxed
    assert np.array_equal(ctrl.field.status, status)
    ctrl.refresh(q)  # no longer stale: an ordinary refining tick
    assert cspace.calls == 2


def test_without_the_skip_equal_masks_are_relaxed_again() -> None:
    cspace = _Map(moves_masks=False)
    ctrl = _controller(cspace)
    ctrl.skip_unchanged = False
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.refresh(q)
    q[0] = 1.0
    ctrl.refresh(q)
    rep = ctrl.last_report
    assert cspace.calls == 2 and rep.warm and rep.sweeps <= 2  # a re-map until complete


def test_the_arms_residual_is_computed_once_per_configuration() -> None:
    from cbdsl.bench.realtime import harmonic_controllers
    from cbdsl.binding.binder import bind_file
    from cbdsl.controllers.harmonic_maps import ArmCSpace
    from cbdsl.paths import data_dir

    bound = bind_file(data_dir("policies") / "experiment1.cb")
    (arm,) = [h for h in harmonic_controllers(bound) if isinstance(h.cspace, ArmCSpace)]
    q = bound.robot_model.configuration(base=(2.0, 3.0, 0.1))
    first = arm.cspace.terminal(q)
    assert arm.cspace.terminal(q.copy()) is first  # the refresh's, then the evaluation's
    moved = q.copy()
    moved[arm.cspace.coords[0]] += 0.2
    other = arm.cspace.terminal(moved)
    assert other is not first and not np.allclose(other.r, first.r)
    again = arm.cspace.terminal(q)  # computed afresh, and equal to the first
    assert again is not first
    assert np.array_equal(again.r, first.r) and np.array_equal(again.jacobian, first.jacobian)


def test_refining_stops_at_the_controllers_tolerance() -> None:
    cspace = _Map()
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    calls = {}
    for tol in (1e-4, 0.0):
        ctrl = _controller(cspace)
        ctrl.refine_tol = tol
        ctrl.refresh(q)
        n = 0
        for _ in range(100):
            before = ctrl.last_report
            ctrl.refresh(q + np.array([0.0, 0.01 * (n + 1), 0.0, 0.0, 0.0]))
            if ctrl.last_report is before:
                break  # nothing more to do
            n += 1
            assert ctrl.last_report.complete
        calls[tol] = n
        if tol:
            assert ctrl.last_report.residual <= tol < 1e-3
            assert not ctrl.last_report.converged and ctrl.field.refinable
        else:
            assert ctrl.last_report.converged
    assert 0 < calls[1e-4] < calls[0.0]


@pytest.mark.parametrize("bad", [-1e-3, 1.0, "1e-4", True, float("nan")])
def test_refine_tol_is_a_relative_residual_below_one(bad: object) -> None:
    from cbdsl.errors import ParameterError

    ctrl = _controller(_Map())
    with pytest.raises(ParameterError, match="refine_tol"):
        ctrl.refine_tol = bad
