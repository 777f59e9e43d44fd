"""From a commanded planar velocity to the twist a base's wheels try to give it.

The harmonic base controller treats the base as holonomic: it asks for a
world-frame velocity ``(vx, vy)`` [m/s] (and a turn rate ω [rad/s]). A
holonomic base takes it directly; a differential-drive base cannot move
sideways, so it tracks the request by **feedback linearisation about a point a
distance d ahead of the axle** (d = ``lookahead``). That point's velocity is
``ṗ = [[cos θ, −d sin θ], [sin θ, d cos θ]] · [v, ω]``, which is invertible for
d > 0, so asking that ``ṗ`` equal the command gives

    v = cos θ · vx + sin θ · vy,        ω = (−sin θ · vx + cos θ · vy) / d.

The commanded ω is ignored by a differential base: its heading is what the law
makes it. Then the limits, in the order a motor controller applies them:

1. **Wheel speeds** ``v ∓ ω·b/2`` (b the wheel base) are saturated at the
   limit by scaling v and ω together, which keeps the path's curvature v/ω.
   A holonomic base scales its body-frame (forward, left, turn) velocity the
   same way against its three limits, keeping the direction.
2. **Acceleration**: the setpoint moves towards that target by at most
   ``a_max·dt`` (linear) and ``α_max·dt`` (angular), both scaled by one common
   factor so the direction of the change is kept.

The result is the world-frame target twist ``(vx, vy, ω)``; a backend makes the
base follow it (pymunk through a force-limited velocity servo, the kinematic
backend directly). A :class:`~cbdsl.sim.spec.Saturation` fault scales the speed
limits (not the accelerations) by its factor; a setpoint above a lowered limit
is cut to it at once, so a stalled drive (factor 0) stops.
"""

from __future__ import annotations

import math

from cbdsl.sim.spec import BaseSpecCommon, DifferentialBaseSpec, HolonomicBaseSpec

__all__ = ["Drive", "Twist", "differential_tracking"]

Twist = tuple[float, float, float]


def differential_tracking(
    vx: float, vy: float, theta: float, lookahead: float
) -> tuple[float, float]:
    """The feedback-linearising law: forward speed [m/s] and turn rate [rad/s] for a request.

    ``(vx, vy)`` [m/s] is the wanted world-frame velocity of the point
    ``lookahead`` [m] ahead of the axle; ``theta`` [rad] the heading.
    """
    c, s = math.cos(theta), math.sin(theta)
    return c * vx + s * vy, (-s * vx + c * vy) / lookahead


def _ramp(current: Twist, target: Twist, step_lin: float, step_ang: float, planar: bool) -> Twist:
    """Move ``current`` towards ``target`` within the per-step changes, keeping the direction."""
    d0, d1, d2 = target[0] - current[0], target[1] - current[1], target[2] - current[2]
    k = 1.0
    lin = math.hypot(d0, d1) if planar else abs(d0)
    if lin > step_lin:
        k = step_lin / lin
    if abs(d2) * k > step_ang:
        k = step_ang / abs(d2)
    if k >= 1.0:
        return target
    return current[0] + k * d0, current[1] + k * d1, current[2] + k * d2


class Drive:
    """A base's drive: the tracking law, the speed and acceleration limits, and the setpoint.

    The setpoint is in the base frame: ``(v, 0, ω)`` for a differential base,
    ``(forward, left, ω)`` for a holonomic one. :meth:`target` advances it by one
    physics step and returns the world-frame twist the wheels aim for.
    """

    def __init__(self, base: BaseSpecCommon) -> None:
        self.base = base
        self.factor = 1.0
        self.setpoint: Twist = (0.0, 0.0, 0.0)
        self._differential = isinstance(base, DifferentialBaseSpec)
        # the limits as plain floats: target() runs every physics step
        self._accel = (base.max_linear_acceleration, base.max_angular_acceleration)
        if isinstance(base, DifferentialBaseSpec):
            self._half_track = 0.5 * base.wheel_base
            self._lookahead = base.lookahead
            self._wheel_speed = base.max_wheel_speed
        else:
            assert isinstance(base, HolonomicBaseSpec)
            self._max_velocity = base.max_velocity

    def reset(self) -> None:
        self.factor = 1.0
        self.setpoint = (0.0, 0.0, 0.0)

    def saturate(self, factor: float) -> None:
        """Scale the speed limits to ``factor`` × nominal, cutting the setpoint to them now."""
        self.factor = factor
        self.setpoint = self._limit_speed(self.setpoint)

    def target(self, command: Twist, theta: float, dt: float, body: bool = False) -> Twist:
        """One step: the world twist (vx [m/s], vy [m/s], ω [rad/s]) for ``command`` at θ.

        ``body``: ``command`` is a differential base's own ``(v, 0, ω)``, taken as is
        (within the wheel and acceleration limits) rather than through the tracking law.
        """
        c, s = math.cos(theta), math.sin(theta)
        vx, vy = command[0], command[1]
        if body:
            wanted = self._limit_speed((command[0], 0.0, command[2]))
        elif self._differential:
            wanted = self._limit_speed((c * vx + s * vy, 0.0, (c * vy - s * vx) / self._lookahead))
        else:
            wanted = self._limit_speed((c * vx + s * vy, c * vy - s * vx, command[2]))
        current = self.setpoint
        if wanted != current:
            lin, ang = self._accel
            self.setpoint = _ramp(current, wanted, lin * dt, ang * dt, not self._differential)
        fwd, left, w = self.setpoint
        return c * fwd - s * left, s * fwd + c * left, w

    def _limit_speed(self, twist: Twist) -> Twist:
        f = self.factor
        if self._differential:
            v, _, w = twist
            half = self._half_track * w
            fastest = abs(v) + abs(half)  # the faster wheel, max(|v − half|, |v + half|)
            limit = self._wheel_speed * f
            if fastest <= limit:
                return (v, 0.0, w)
            k = limit / fastest
            return (v * k, 0.0, w * k)
        mx, my, mw = self._max_velocity
        worst = max(abs(twist[0]) / mx, abs(twist[1]) / my, abs(twist[2]) / mw)
        if worst <= f:
            return twist
        k = f / worst
        return (twist[0] * k, twist[1] * k, twist[2] * k)
