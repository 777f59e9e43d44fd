"""The per-cell exponent representation: exact beyond float64's range."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.fields import extended


@given(st.lists(st.floats(-5000.0, 0.0), min_size=1, max_size=20))
def test_from_log2_and_log_values_round_trip(log2s) -> None:
    x = np.array(log2s)
    m, e = extended.from_log2(x)
    assert np.all((m >= 0.5) & (m < 1.0))
    assert np.allclose(extended.log_values(m, e), x * math.log(2.0), rtol=1e-14, atol=1e-12)


@given(
    st.floats(1e-300, 1.0),
    st.floats(1e-300, 1.0),
    st.floats(0.0, 1.0),
    st.integers(-3000, 0),
    st.integers(-3000, 0),
)
def test_blend_is_exact_at_a_common_scale(a, b, k, ea, eb) -> None:
    ma, xa = np.frexp(np.array([a]))
    mb, xb = np.frexp(np.array([b]))
    m, e = extended.blend(
        k,
        (ma, (xa + ea).astype(np.int32)),
        (mb, (xb + eb).astype(np.int32)),
    )
    # compare logs: ln(k·a·2^ea + (1−k)·b·2^eb)
    la = math.log(a) + ea * math.log(2)
    lb = math.log(b) + eb * math.log(2)
    terms = [
        t
        for t in (math.log(k) + la if k > 0 else None, math.log(1 - k) + lb if k < 1 else None)
        if t is not None
    ]
    top = max(terms)
    expected = top + math.log(sum(math.exp(t - top) for t in terms))
    assert math.isclose(extended.log_values(m, e)[0], expected, rel_tol=1e-12, abs_tol=1e-9)


def test_greater_orders_normalised_values() -> None:
    assert extended.greater(0.75, -10, 0.5, -10)
    assert extended.greater(0.5, -9, 0.99, -10)
    assert not extended.greater(0.0, 5, 0.5, -2000)
    assert extended.greater(0.5, -2000, 0.0, 0)
    assert not extended.greater(0.5, 3, 0.5, 3)


def test_to_float_underflows_to_zero() -> None:
    m, e = extended.from_log2(np.array([-2000.0, -10.0]))
    v = extended.to_float(m, e)
    assert v[0] == 0.0 and math.isclose(v[1], 2.0**-10)
