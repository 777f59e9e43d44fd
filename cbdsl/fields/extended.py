"""Values beyond float64's range: a mantissa array and a per-cell binary exponent.

Along a corridor one cell wide the discrete harmonic function decays by
``ρ = n − √(n² − 1)`` per cell (``2 − √3 ≈ 0.268`` in two dimensions), so the
49 × 49 spiral maze needs values near ``10⁻⁷⁰⁰``, below the smallest float64.
Where that happens a field is stored as ``V = M · 2^E``: ``M`` a float64 in
``[½, 1)`` (or exactly 0 at obstacles), ``E`` an int32 per cell. Scaling by a
power of two is exact, so the arithmetic is float64's, with an exponent range
of ±2³¹. The fast path never touches ``E``; it exists only for fields that need
it (``E is None`` everywhere else).

Comparisons and logarithms of normalised values are exact and cheap:
``M₁2^E₁ > M₂2^E₂`` is a comparison of exponents, then of mantissas.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["blend", "from_log2", "greater", "log_values", "normalise", "to_float"]

_LN2 = math.log(2.0)


def normalise(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M, E)`` with ``values = M·2^E``, ``M ∈ [½, 1)`` or 0."""
    m, e = np.frexp(values)
    return m, e.astype(np.int32)


def from_log2(log2_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M, E)`` for ``V = 2^x`` given ``x`` (finite), without forming ``V``."""
    e = np.floor(log2_values).astype(np.int64) + 1
    m, k = np.frexp(np.exp2(log2_values - e))  # renormalise where rounding reached 1
    return m, (e + k).astype(np.int32)


def to_float(m: np.ndarray, e: np.ndarray | None) -> np.ndarray:
    """``M·2^E`` as float64 (values below float64's range become 0)."""
    if e is None:
        return m
    return np.ldexp(m, e)


def log_values(m: np.ndarray, e: np.ndarray | None) -> np.ndarray:
    """``ln V`` (``−inf`` where ``V = 0``), exact for every representable ``V``."""
    with np.errstate(divide="ignore"):
        out = np.log(m)
    if e is not None:
        out = out + e * _LN2
    return out


def blend(
    k: float,
    a: tuple[np.ndarray, np.ndarray | None],
    b: tuple[np.ndarray, np.ndarray | None],
) -> tuple[np.ndarray, np.ndarray | None]:
    """``k·A + (1 − k)·B`` for two fields in either representation."""
    (ma, ea), (mb, eb) = a, b
    if ea is None and eb is None:
        return k * ma + (1.0 - k) * mb, None
    ea = np.zeros(ma.shape, np.int32) if ea is None else ea
    eb = np.zeros(mb.shape, np.int32) if eb is None else eb
    low = np.iinfo(np.int32).min
    top = np.maximum(np.where(ma != 0, ea, low), np.where(mb != 0, eb, low)).astype(np.int64)
    top[top == low] = 0
    sa = np.ldexp(ma, np.clip(ea - top, -1100, 0))
    sb = np.ldexp(mb, np.clip(eb - top, -1100, 0))
    m, e = np.frexp(k * sa + (1.0 - k) * sb)
    return m, (e + top).astype(np.int32)


@nb.njit(cache=True, inline="always")
def greater(m1: float, e1: int, m2: float, e2: int) -> bool:
    """``M₁2^E₁ > M₂2^E₂`` for normalised non-negative values."""
    if m1 == 0.0:
        return False
    if m2 == 0.0:
        return True
    if e1 != e2:
        return e1 > e2
    return m1 > m2
