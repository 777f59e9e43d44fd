"""The kinematic arm: joints that integrate their commanded rates within limits.

The thesis's Edubot arm was simulated kinematically beside the dynamic base
(section 5.1), and so is ours: each physics step a joint moves by its commanded
rate × dt, the rate clipped to the joint's velocity limit (× a saturation
factor) and the angle to the joint's range. There is no dynamics and no
position-feedback noise here (noise is added to the *measured* q only, by the
backend). The link capsules and the end effector come from the spec's
callables, evaluated at the identity base pose when first asked for after the
joints moved; the backend moves them with the base.

Joint values are plain Python floats: an arm has at most seven joints, and
per-step NumPy calls on such short vectors cost more than the arithmetic.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cbdsl.sim.spec import ArmSpec

__all__ = ["KinematicArm"]

_IDENTITY_POSE = np.zeros(3)


class KinematicArm:
    """Joint angles [rad], their commanded and actual rates [rad/s], and cached geometry."""

    def __init__(self, spec: ArmSpec, q0: tuple[float, ...]) -> None:
        self.spec = spec
        self.n = spec.n_joints
        self.lower = [float(v) for v in spec.lower]
        self.upper = [float(v) for v in spec.upper]
        self.max_rate = [float(v) for v in spec.velocity_limits]
        self.radii = np.array(spec.link_radii, dtype=np.float64)
        self.q = [float(v) for v in q0]
        self.rate = [0.0] * self.n
        """Commanded joint rates, already clipped to the (saturated) limits [rad/s]."""
        self.qd = [0.0] * self.n
        """Actual joint rates over the last step [rad/s] (zero at a limit)."""
        self.factor = 1.0
        self.idle = (0.0,) * self.n
        """The command that holds every joint still."""
        self._moving = False
        self._segments: np.ndarray | None = None
        self._ee: np.ndarray | None = None

    def command(self, rates: Sequence[float]) -> None:
        """Hold ``rates`` [rad/s] (one float per joint) until the next command."""
        if not any(rates):
            self.rate = list(self.idle)
            self._moving = False
            self.qd = list(self.idle)
            return
        f = self.factor
        clipped = []
        for r, m in zip(rates, self.max_rate, strict=True):
            limit = m * f
            clipped.append(limit if r > limit else -limit if r < -limit else r)
        self.rate = clipped
        self._moving = any(clipped)
        if not self._moving:
            self.qd = list(self.idle)

    def saturate(self, factor: float) -> None:
        """Scale the velocity limits to ``factor`` × nominal (re-clipping the held command)."""
        self.factor = factor
        self.command(self.rate)

    def step(self, dt: float) -> bool:
        """Advance one physics step of ``dt`` [s]; returns whether any joint moved."""
        if not self._moving:
            return False
        q, qd = self.q, self.qd
        moved = False
        for i in range(self.n):
            old = q[i]
            new = old + self.rate[i] * dt
            lo, hi = self.lower[i], self.upper[i]
            new = lo if new < lo else hi if new > hi else new
            qd[i] = (new - old) / dt
            if new != old:
                q[i] = new
                moved = True
        if moved:
            self._segments = self._ee = None
        return moved

    def displace(self, joint: int, delta: float) -> None:
        """Knock joint ``joint`` by ``delta`` [rad], clamped to its range."""
        self.q[joint] = min(max(self.q[joint] + delta, self.lower[joint]), self.upper[joint])
        self._segments = self._ee = None

    def segments(self) -> np.ndarray:
        """The links in the base frame, ``(n_links, 2, 3)`` [m]."""
        if self._segments is None:
            self._segments = np.ascontiguousarray(
                self.spec.link_segments(np.array(self.q), _IDENTITY_POSE), dtype=np.float64
            )
        return self._segments

    def ee_in_base(self) -> np.ndarray:
        """The end effector in the base frame [m]."""
        if self._ee is None:
            self._ee = np.asarray(
                self.spec.ee_position(np.array(self.q), _IDENTITY_POSE), dtype=np.float64
            )
        return self._ee
