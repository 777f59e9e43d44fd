"""The settings of one run, with the ranges a run accepts.

:class:`RunSettings` is what :func:`cbdsl.run` runs with. Every number is
checked against :data:`BOUNDS` when the model is made, and a value outside
its range raises :class:`~cbdsl.errors.UsageError` naming the range, so the
library, ``cbdsl run`` and the REPL's ``:run`` refuse the same values with the
same words (the command line names the option, e.g. ``--max-time``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, model_validator

from cbdsl.errors import UsageError

__all__ = ["BACKENDS", "BOUNDS", "Bound", "RunSettings", "check_setting", "settings_from_options"]

#: The simulator backends a run can use.
BACKENDS = ("pymunk", "kinematic")


@dataclass(frozen=True)
class Bound:
    """A numeric range: ``low`` to ``high``, each end open or closed, in ``unit``."""

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    integer: bool = False

    def holds(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def text(self) -> str:
        if self.integer and math.isinf(self.high):
            return f"a whole number ≥ {self.low:g}"
        lo, hi = "(" if self.low_open else "[", ")" if self.high_open else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"a number in {lo}{self.low:g}, {self.high:g}{hi}{unit}"


#: What each numeric setting accepts.
BOUNDS: dict[str, Bound] = {
    "max_time": Bound(0.0, 86_400.0, low_open=True, unit="s"),
    "period": Bound(1e-3, 1.0, unit="s"),
    "seed": Bound(0, math.inf, high_open=True, integer=True),
}


def check_setting(name: str, value: Any, *, flag: str | None = None) -> Any:
    """``value`` if it is in setting ``name``'s range, else a :class:`UsageError`.

    ``flag`` is how the message names the setting (default: ``name``).
    """
    bound = BOUNDS[name]
    who = flag or name
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and bound.integer:
        ok = float(value).is_integer() if isinstance(value, float) else True
    if not ok or not bound.holds(float(value)):
        raise UsageError(f"{who} must be {bound.text()} (got {value!r})")
    return int(value) if bound.integer else float(value)


class RunSettings(BaseModel):
    """How to run a bound policy: backend, seed, time limit, control period, faults."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    backend: Literal["pymunk", "kinematic"] = "pymunk"
    seed: int = 0
    max_time: float = 60.0
    """Simulated time limit [s]."""
    period: float = 0.05
    """Control period [s] (20 Hz)."""
    realtime: bool = False
    """Pace the ticks to the wall clock."""
    faults: Any = None
    """A ``cbdsl.sim.spec.PerturbationSpec`` (faults and noise), or ``None``."""

    @model_validator(mode="before")
    @classmethod
    def _in_range(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for name in BOUNDS:
            if name in data:
                data[name] = check_setting(name, data[name])
        faults = data.get("faults")
        if faults is not None:
            from cbdsl.sim.spec import PerturbationSpec

            if not isinstance(faults, PerturbationSpec):
                raise UsageError(
                    f"faults must be a PerturbationSpec or None (got {type(faults).__name__})"
                )
        backend = data.get("backend", "pymunk")
        if backend not in BACKENDS:
            raise UsageError(f"unknown backend {backend!r}", choices=BACKENDS)
        unknown = sorted(set(data) - set(cls.model_fields))
        if unknown:
            raise UsageError(f"unknown run setting {unknown[0]!r}", choices=tuple(cls.model_fields))
        return data


def settings_from_options(**values: Any) -> RunSettings:
    """:class:`RunSettings` from command-line values; errors name the option (``--max-time``)."""
    for name in BOUNDS:
        if name in values:
            values[name] = check_setting(name, values[name], flag=f"--{name.replace('_', '-')}")
    return RunSettings(**values)
