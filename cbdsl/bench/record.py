"""One benchmark figure, and the timing helpers every suite uses.

The machines are shared and noisy, so suites report medians (and p95 where a
tail matters) over repeated calls, never a single run.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from pydantic import BaseModel, ConfigDict

__all__ = ["BenchRecord", "median_time", "ms_record", "percentile", "time_calls"]


class BenchRecord(BaseModel):
    """A measured figure against its target and an optional same-run reference.

    ``ratio`` is ``value / reference_value``: below 1 means cbdsl is faster
    (or smaller) than the reference. ``note`` says what the figure lacks and why
    (a reference that could not run here).
    """

    model_config = ConfigDict(frozen=True)

    name: str
    value: float
    unit: str
    target: float | None = None
    reference: str | None = None
    reference_value: float | None = None
    ratio: float | None = None
    note: str | None = None

    @classmethod
    def compare(
        cls,
        name: str,
        value: float,
        unit: str,
        *,
        target: float | None = None,
        reference: str | None = None,
        reference_value: float | None = None,
        note: str | None = None,
    ) -> BenchRecord:
        ratio = value / reference_value if reference_value else None
        return cls(
            name=name,
            value=value,
            unit=unit,
            target=target,
            reference=reference,
            reference_value=reference_value,
            ratio=ratio,
            note=note,
        )

    @property
    def meets_target(self) -> bool | None:
        """Whether ``value`` is at or under ``target`` (``None`` without a target)."""
        return None if self.target is None else self.value <= self.target


def time_calls(fn: Callable[[], object], repeats: int, warmup: int = 1) -> list[float]:
    """Wall-clock seconds of ``repeats`` calls of ``fn`` after ``warmup`` calls [s]."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def median_time(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall-clock seconds of one call of ``fn`` [s]."""
    return statistics.median(time_calls(fn, repeats, warmup))


def percentile(samples: list[float], q: float) -> float:
    """The ``q``-th percentile (0–100) of ``samples``, by linear interpolation."""
    data = sorted(samples)
    if not data:
        raise ValueError("no samples")
    pos = (len(data) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(data) - 1)
    return data[lo] + (data[hi] - data[lo]) * (pos - lo)


def ms_record(
    name: str,
    fn: Callable[[], object],
    repeats: int,
    reference: tuple[str, float] | None = None,
    warmup: int = 1,
) -> BenchRecord:
    """``fn``'s median time in milliseconds, with an optional (label, seconds) reference."""
    value = 1e3 * median_time(fn, repeats, warmup=warmup)
    if reference is None:
        return BenchRecord.compare(name, value, "ms")
    label, seconds = reference
    return BenchRecord.compare(name, value, "ms", reference=label, reference_value=1e3 * seconds)
