"""When the spec's timed faults strike, and the sensor noise on the measured state.

Faults are kept in time order (ties in the order the spec lists them) and
handed out by :meth:`FaultSchedule.due` at the first physics step whose start
time is at or past their time. Sensor noise is drawn from the run's generator
(``numpy.random.default_rng(seed)``), once per reading, in a fixed order, so
the same seed and the same calls give the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cbdsl.sim.spec import Perturbation, QLayout, SensorNoise

__all__ = ["FaultSchedule", "noise_scales"]


class FaultSchedule:
    """The timed faults of a run, consumed in time order."""

    def __init__(self, faults: Sequence[Perturbation]) -> None:
        order = sorted(range(len(faults)), key=lambda i: (faults[i].time, i))
        self._faults = [faults[i] for i in order]
        self._next = 0

    @property
    def next_time(self) -> float:
        """Time of the next fault [s] (infinity when none are left)."""
        return self._faults[self._next].time if self._next < len(self._faults) else float("inf")

    def due(self, time: float) -> list[Perturbation]:
        """The faults with ``fault.time ≤ time`` [s] not yet handed out."""
        out = []
        while self._next < len(self._faults) and self._faults[self._next].time <= time:
            out.append(self._faults[self._next])
            self._next += 1
        return out


def noise_scales(noise: SensorNoise, layout: QLayout) -> np.ndarray | None:
    """Per-entry standard deviation of the noise on ``q`` (``None`` when there is none)."""
    scale = np.zeros(layout.size)
    if layout.base is not None:
        scale[layout.base] = (noise.base_xy, noise.base_xy, noise.base_theta)
    if layout.arm is not None:
        scale[layout.arm] = noise.joints
    if layout.gripper is not None:
        scale[layout.gripper] = noise.gripper
    return scale if np.any(scale) else None
