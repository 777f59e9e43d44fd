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

    def sense(self, objects) -> None:
        pass  # its goal follows nothing

    def stale(self, q: np.ndarray) -> bool:
        return int(q[0]) != self.shift

    def terminal(self, q: np.ndarray) -> Terminal:
        return Terminal(np.array([q[1]]), np.zeros((1, 5)), 0.1, self.zone)

    def equivalent(self, q: np.ndarray) -> np.ndarray:
        return q[self.coords]

    def coupling(self, q: np.ndarray, grad_sigma: np.ndarray) -> np.ndarray:
        return np.asarray(grad_sigma, dtype=float)

    def steer(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return np.asarray(velocity, dtype=float)


def _controller(cspace: _Map) -> HarmonicController:
    field = HarmonicField(cspace.grid)
    return HarmonicController("H", cspace, field, np.arange(5), np.ones(5), 5)


def _mapped(ctrl: HarmonicController, q: np.ndarray, ticks: int = 100) -> int:
    """Refresh at ``q`` (one tick each) until the map being made in pieces is done."""
    for tick in range(1, ticks + 1):
        ctrl.refresh(q, time=0.05 * tick)
        if not ctrl.mapping:
            return tick
    raise AssertionError("the map was not done")


def test_within_the_goals_zone_the_field_is_neither_mapped_nor_refined() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    near = np.array([0.0, 0.5, 0.0, 0.0, 0.0])
    assert ctrl.field_unread(near)
    for _ in range(3):
        ctrl.refresh(near)  # in the zone: the first map waits for a tick that reads it
    assert cspace.calls == 0 and ctrl.last_report is None
    far = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.potential_at(far)  # a far potential asked for: mapped at once
    assert cspace.calls == 1 and ctrl.last_report.complete and not ctrl.mapping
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
    moved[1] = 2.0  # leaving the zone re-maps at once (the field was mapped), at this pose
    ctrl.refresh(moved)
    assert cspace.calls == 2 and cspace.shift == 1 and not ctrl.mapping
    assert check_completeness(ctrl.field).complete
    ctrl.refresh(moved)  # the same tick's evaluation: nothing more
    assert cspace.calls == 2
    before = ctrl.last_report
    ctrl.refresh(moved + np.array([0.0, 0.1, 0.0, 0.0, 0.0]))  # the next far tick refines
    assert ctrl.mapping is False and ctrl._refining is not None
    assert ctrl.last_report is before  # nothing shown before the refinement is checked


def test_a_first_map_is_made_in_pieces_while_the_controller_waits() -> None:
    from cbdsl.controllers.controller import Observation
    from cbdsl.controllers.harmonic import MAPPING_POTENTIAL

    cspace = _Map()
    ctrl = _controller(cspace)
    assert ctrl.piecewise  # 2²⁰ cells
    ctrl.piece_budget = 8.0  # [sweeps] a small budget: several ticks
    far = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.activate(Observation(q=far, time=0.0))
    assert ctrl.mapping and cspace.calls == 1
    again = ctrl.evaluate(Observation(q=far, time=0.0))  # the same tick: no further piece
    assert again.potential == MAPPING_POTENTIAL and not np.any(again.step)
    assert again.residual_figure and again.task_jacobian.shape == (6, 5)
    ticks = 1
    while ctrl.mapping:
        ev = ctrl.evaluate(Observation(q=far, time=0.05 * ticks))
        ticks += 1
        if ctrl.mapping:
            assert ev.potential == MAPPING_POTENTIAL and not np.any(ev.step)
    assert 3 <= ticks <= 10  # a few ticks, not one
    assert ev.potential < MAPPING_POTENTIAL and np.any(ev.step)  # the field's own step
    assert ctrl.last_report.complete and check_completeness(ctrl.field).complete
    # the same masks mapped at once: the same relaxation, bit for bit
    other = _controller(_Map())
    other.piecewise = False
    other.refresh(far)
    assert not other.mapping
    assert np.array_equal(other.field.status, ctrl.field.status)
    assert other.last_report.complete


def test_a_map_asked_for_at_once_finishes_the_pieces_left() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    far = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.refresh(far, time=0.0)
    assert ctrl.mapping
    p = ctrl.potential_at(far)
    assert not ctrl.mapping and cspace.calls == 1 and np.isfinite(p)
    assert ctrl.last_report.complete


def test_refining_in_pieces_shows_only_checked_values() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    _mapped(ctrl, q)
    shown = ctrl.field.values.copy()
    first = ctrl.last_report
    assert not first.converged
    ticks = 0
    while ctrl.last_report is first:
        ticks += 1
        ctrl.refresh(q + np.array([0.0, 0.01 * ticks, 0.0, 0.0, 0.0]), time=0.05 * ticks)
        if ctrl.last_report is first:
            assert np.array_equal(ctrl.field.values, shown)  # the kept values, unchanged
    rep = ctrl.last_report
    assert ticks > 1 and rep.converged and rep.complete
    assert rep.residual <= ctrl.refine_tol
    assert check_completeness(ctrl.field).complete
    assert not np.array_equal(ctrl.field.values, shown)


def test_eager_re_mapping_maps_in_the_zone_too() -> None:
    cspace = _Map()
    ctrl = _controller(cspace)
    ctrl.lazy = False
    q = np.array([0.0, 0.5, 0.0, 0.0, 0.0])
    _mapped(ctrl, q)  # in the zone too
    q[0] = 1.0
    ctrl.refresh(q)
    assert cspace.calls == 2 and cspace.shift == 1


def test_a_re_map_to_the_same_masks_keeps_the_field_and_its_refinement() -> None:
    cspace = _Map(moves_masks=False)
    ctrl = _controller(cspace)
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    _mapped(ctrl, q)
    status = ctrl.field.status.copy()
    assert ctrl.field.refinable  # relaxed until complete only
    q[0] = 1.0  # stale, but the masks come out the same
    ctrl.refresh(q)
    assert cspace.calls == 2  # the masks were computed and compared
    assert ctrl._refining is not None  # refined, not relaxed
    assert np.array_equal(ctrl.field.status, status)
    ctrl.refresh(q)  # no longer stale: an ordinary refining tick
    assert cspace.calls == 2


def test_without_the_skip_equal_masks_are_relaxed_again() -> None:
    cspace = _Map(moves_masks=False)
    ctrl = _controller(cspace)
    ctrl.skip_unchanged = False
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    _mapped(ctrl, q)
    q[0] = 1.0
    ctrl.refresh(q)
    rep = ctrl.last_report
    assert cspace.calls == 2 and rep.warm and rep.sweeps <= 2  # a re-map until complete


def test_an_activation_re_maps_a_stale_field_in_pieces() -> None:
    from cbdsl.controllers.controller import Observation

    cspace = _Map()
    ctrl = _controller(cspace)
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    _mapped(ctrl, q)
    ctrl.halt()
    ctrl.piece_budget = 1.0  # one piece a tick
    q[0] = 1.0  # the step starts again with the base elsewhere
    ctrl.activate(Observation(q=q, time=1.0))
    assert ctrl.mapping and cspace.shift == 1
    assert ctrl.evaluate(Observation(q=q, time=1.05)).potential >= 1e3 or not ctrl.mapping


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


@pytest.mark.parametrize("piecewise", [True, False])
def test_refining_stops_at_the_controllers_tolerance(piecewise: bool) -> None:
    cspace = _Map()
    q = np.array([0.0, 2.0, 0.0, 0.0, 0.0])
    calls = {}
    for tol in (1e-4, 0.0):
        ctrl = _controller(cspace)
        ctrl.piecewise = piecewise
        ctrl.refine_tol = tol
        _mapped(ctrl, q)
        n = 0
        for _ in range(200):
            before = ctrl.last_report
            ctrl.refresh(q + np.array([0.0, 0.01 * (n + 1), 0.0, 0.0, 0.0]), time=0.05 * n)
            n += 1
            if ctrl.last_report is before and ctrl._refining is None:
                break  # nothing more to do
            assert ctrl.last_report.complete
        calls[tol] = n
        if tol:
            assert ctrl.last_report.residual <= tol < 1e-3
            assert ctrl.last_report.complete
        else:
            assert n == 200 or ctrl.last_report.converged
    assert 1 < calls[1e-4] < calls[0.0]


@pytest.mark.parametrize("bad", [-1e-3, 1.0, "1e-4", True, float("nan")])
def test_refine_tol_is_a_relative_residual_below_one(bad: object) -> None:
    from cbdsl.errors import ParameterError

    ctrl = _controller(_Map())
    with pytest.raises(ParameterError, match="refine_tol"):
        ctrl.refine_tol = bad
