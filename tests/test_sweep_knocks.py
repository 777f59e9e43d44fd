"""Knock recovery: which knocks struck a held goal, and whether the hand came back."""

from __future__ import annotations

import numpy as np

from cbdsl.report.series import HandError
from cbdsl.sweep.worker import knock_recovery

PERIOD = 0.1
TIMES = np.round(np.arange(0.0, 10.0, PERIOD), 6)
TOL = 0.02


def _series(error: np.ndarray) -> HandError:
    return HandError(label="H (step 1)", target="line", error=error, tolerance=TOL)


def _reached_at(t_reach: float) -> np.ndarray:
    """Far until ``t_reach``, then within tolerance."""
    far = TIMES < t_reach  # noqa: SIM300 (an array against a number)
    return np.where(far, 0.1, 0.005)


def test_a_knock_the_hand_comes_back_from() -> None:
    err = _reached_at(2.0)
    err[(TIMES >= 5.0) & (TIMES < 5.8)] = 0.08  # knocked out at 5 s, back at 5.8 s
    assert knock_recovery(TIMES, [_series(err)], [5.0], PERIOD) == (1, 1, 0.8)


def test_a_knock_the_hand_never_comes_back_from_is_struck_not_recovered() -> None:
    err = _reached_at(2.0)
    err[TIMES >= 5.0] = 0.08
    assert knock_recovery(TIMES, [_series(err)], [5.0], PERIOD) == (1, 0, None)


def test_a_knock_within_tolerance_is_recovered_at_once() -> None:
    err = _reached_at(2.0)
    assert knock_recovery(TIMES, [_series(err)], [5.0], PERIOD) == (1, 1, 0.0)


def test_a_knock_before_the_goal_was_reached_strikes_no_held_goal() -> None:
    err = _reached_at(6.0)
    assert knock_recovery(TIMES, [_series(err)], [4.0], PERIOD) == (0, 0, None)


def test_a_knock_outside_the_goals_step_is_not_counted() -> None:
    err = _reached_at(1.0)
    err[TIMES >= 4.0] = np.nan  # the step ended at 4 s
    assert knock_recovery(TIMES, [_series(err)], [6.0], PERIOD) == (0, 0, None)


def test_the_window_is_the_step_running_at_the_knock() -> None:
    err = _reached_at(1.0)
    err[(TIMES >= 4.0) & (TIMES < 5.0)] = np.nan  # another step ran in between
    err[(TIMES >= 5.0) & (TIMES < 5.5)] = 0.1  # this step again: not yet reached
    # a knock at 6 s, in the second activation, after the goal was reached again at 5.5 s
    err[(TIMES >= 6.0) & (TIMES < 6.3)] = 0.05
    assert knock_recovery(TIMES, [_series(err)], [6.0], PERIOD) == (1, 1, 0.3)
    # a knock at 5.2 s struck the second activation before its goal was reached
    assert knock_recovery(TIMES, [_series(err)], [5.2], PERIOD) == (0, 0, None)


def test_the_slowest_recovery_over_knocks_and_goals() -> None:
    a, b = _reached_at(1.0), _reached_at(1.0)
    a[(TIMES >= 3.0) & (TIMES < 3.2)] = 0.05
    b[(TIMES >= 7.0) & (TIMES < 7.6)] = 0.05
    assert knock_recovery(TIMES, [_series(a), _series(b)], [3.0, 7.0], PERIOD) == (4, 4, 0.6)
