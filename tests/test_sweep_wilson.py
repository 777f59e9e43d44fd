"""The Wilson score interval of cbdsl.sweep.aggregate against scipy's, and its properties."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import binomtest

from cbdsl.sweep.aggregate import wilson


@st.composite
def _counts(draw) -> tuple[int, int]:
    n = draw(st.integers(min_value=1, max_value=5000))
    return draw(st.integers(min_value=0, max_value=n)), n


@given(_counts())
def test_wilson_matches_scipy(counts: tuple[int, int]) -> None:
    k, n = counts
    ours = wilson(k, n)
    theirs = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert ours == pytest.approx((theirs.low, theirs.high), abs=1e-9)


@given(_counts())
def test_wilson_holds_the_estimate_inside_unit_interval(counts: tuple[int, int]) -> None:
    k, n = counts
    low, high = wilson(k, n)
    assert 0.0 <= low <= k / n <= high <= 1.0


@given(_counts())
def test_wilson_is_symmetric_in_successes_and_failures(counts: tuple[int, int]) -> None:
    k, n = counts
    low, high = wilson(k, n)
    flow, fhigh = wilson(n - k, n)
    assert (low, high) == pytest.approx((1.0 - fhigh, 1.0 - flow), abs=1e-12)


def test_wilson_narrows_with_more_runs() -> None:
    widths = [wilson(n // 2, n)[1] - wilson(n // 2, n)[0] for n in (10, 100, 1000)]
    assert widths[0] > widths[1] > widths[2]


def test_wilson_knows_nothing_of_no_runs_and_refuses_impossible_counts() -> None:
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson(3, 2)
    with pytest.raises(ValueError):
        wilson(-1, 2)
