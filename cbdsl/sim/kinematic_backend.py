"""The kinematic backend: no dynamics, the same robot; for fast tests and the REPL's dry runs.

The base integrates its velocity; everything else (drive law and limits, arm,
gripper and objects, faults, events) is :class:`~cbdsl.sim.backend.SimBackend`'s,
shared with the pymunk backend. So that the two stay comparable:

* **Velocity.** The base's twist follows the drive's target twist within the
  same traction limits as pymunk's servo: its linear change per step is at
  most μ·g·dt, its angular change μ·m·g·lever/I·dt. In free motion the drive's
  own acceleration limits are lower, so the twist *is* the target; after a
  fault's impulse (Δv = J/m, Δω = L/I) it is pulled back at the traction limit.
  As in Chipmunk, a step first moves the base with the twist the previous step
  left and then updates the twist, so in free space the backends agree to
  rounding.
* **Walls without physics: collide and slide.** A step's motion is cut into
  moves no longer than half the footprint's smallest width, so no move can
  jump a wall however thin. A move that would overlap an obstacle (or leave
  the bounds) is bisected to the last free fraction (12 halvings: within
  1/4096 of a move); the rest of it is projected onto the tangent of the
  nearest obstacle's surface and taken if free. The twist becomes the motion
  actually made, and while the base touches an obstacle the part of its twist
  pointing into it is removed (what a contact would do). The base therefore
  stops at walls and slides along them, but nothing pushes back.
* **Contacts.** The base touches an obstacle while its clearance is at most
  :data:`CONTACT_TOLERANCE`; contacts begin and end as events, like pymunk's.
  After a clearance c is found, poses that no footprint point can have moved
  more than c − tolerance from are known clear without testing them.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from cbdsl.sim.backend import Pose, SimBackend
from cbdsl.sim.drive import Twist
from cbdsl.sim.geometry import FootprintWorld

__all__ = ["CONTACT_TOLERANCE", "KinematicBackend"]

#: Clearance [m] at or under which the kinematic base counts as touching.
CONTACT_TOLERANCE = 1e-3
_BISECTIONS = 12


class KinematicBackend(SimBackend):
    """A :class:`~cbdsl.sim.protocol.Backend` whose base moves kinematically."""

    name: ClassVar[str] = "kinematic"

    def _reset_base(self) -> None:
        spec = self._spec
        base = spec.base
        assert base is not None and spec.bounds is not None
        walls = spec.base_walls
        self._world = FootprintWorld.of(base, [polygon for _, polygon in walls])
        self._wall_names = tuple(name for name, _ in walls)
        self._touching = [False] * len(self._wall_names)
        self._any_touching = False
        self._table_pose: Pose | None = None
        self._table_least = 0.0
        self._open: tuple[Pose, float] | None = None
        self._turn_reach = 0.0 if base.footprint_radius is not None else base.bounding_radius
        self._longest_move = 0.5 * base.min_width
        self._mass, self._moment = base.mass, base.moment
        self._own_mass, self._own_moment = base.mass, base.moment
        self._pose: Pose = spec.start_pose
        self._twist: Twist = (0.0, 0.0, 0.0)
        self._update_contacts()

    # ------------------------------------------------------------------ hooks

    def _step_base(self, target: Twist, dt: float) -> None:
        # Chipmunk's order, so that both backends agree in free space: move with the
        # velocity the last step left, then let the wheels change it.
        vx, vy, w = self._twist
        start = self._pose
        end, blocked = self._slide(start, (vx * dt, vy * dt, w * dt))
        if blocked:
            vx, vy, w = ((end[i] - start[i]) / dt for i in range(3))
        self._pose = end
        self._update_contacts()
        self._twist = self._held_back(self._servo((vx, vy, w), target, dt))

    def _held_back(self, twist: Twist) -> Twist:
        """``twist`` without its components into the walls the base touches (a contact).

        The touching pieces' normals are projected out in turn, a few sweeps
        (a wedge between two walls needs more than one); a velocity that still
        points into one is stopped.
        """
        if not self._any_touching:
            return twist
        vx, vy, w = twist
        table = self._world.table  # filled at the current pose by _update_contacts
        normals = [(table[j, 1], table[j, 2]) for j, t in enumerate(self._touching) if t]
        for _ in range(4):
            pushed = False
            for nx, ny in normals:
                into = vx * nx + vy * ny
                if into < -1e-12:
                    vx, vy = vx - into * nx, vy - into * ny
                    pushed = True
            if not pushed:
                return (vx, vy, w)
        return (0.0, 0.0, w)

    def _servo(self, twist: Twist, target: Twist, dt: float) -> Twist:
        """``twist`` moved towards ``target`` within one step of the wheels' traction."""
        base = self._spec.base
        assert base is not None
        vx, vy, w = twist
        dvx, dvy, dw = target[0] - vx, target[1] - vy, target[2] - w
        lin_step = base.max_force / self._mass * dt
        ang_step = base.max_torque / self._moment * dt
        dv = math.hypot(dvx, dvy)
        if dv > lin_step:
            dvx, dvy = dvx * lin_step / dv, dvy * lin_step / dv
        dw = min(max(dw, -ang_step), ang_step)
        return (vx + dvx, vy + dvy, w + dw)

    def _base_pose(self) -> Pose:
        return self._pose

    def _base_twist(self) -> Twist:
        return self._twist

    def _push_base(self, impulse: tuple[float, float], angular: float) -> None:
        vx, vy, w = self._twist
        self._twist = (
            vx + impulse[0] / self._mass,
            vy + impulse[1] / self._mass,
            w + angular / self._moment,
        )

    def _set_payload(self, mass: float) -> None:
        self._mass = self._own_mass + mass
        self._moment = self._own_moment * self._mass / self._own_mass

    # ------------------------------------------------------------------ collide and slide

    def _least_clearance(self, pose: Pose) -> float:
        """The least clearance at ``pose`` [m], leaving the full table in ``self._world.table``."""
        if pose != self._table_pose:
            least = self._world.clearances(pose)
            self._table_least, self._table_pose = least, pose
            if least > CONTACT_TOLERANCE:
                self._open = (pose, least - CONTACT_TOLERANCE)
        return self._table_least

    def _in_the_open(self, pose: Pose) -> bool:
        """Whether ``pose`` is so near the last pose found clear that it is clear too.

        No footprint point moves farther than ``|Δxy| + R·|Δθ|`` (R the footprint's
        bounding radius; 0 for a circle, which turns in place), so within the last
        clearance (less the contact tolerance) nothing can be touched.
        """
        if self._open is None:
            return False
        (x, y, th), room = self._open
        moved = math.hypot(pose[0] - x, pose[1] - y) + self._turn_reach * abs(pose[2] - th)
        return moved < room

    def _free(self, pose: Pose) -> bool:
        return self._in_the_open(pose) or self._least_clearance(pose) >= 0.0

    def _slide(self, pose: Pose, move: Twist) -> tuple[Pose, bool]:
        """Where ``move`` (dx, dy [m], dθ [rad]) takes the base; whether it was blocked."""
        pieces = max(1, math.ceil(math.hypot(move[0], move[1]) / self._longest_move))
        step = (move[0] / pieces, move[1] / pieces, move[2] / pieces)
        blocked = False
        for _ in range(pieces):
            end = _add(pose, step, 1.0)
            if self._free(end):
                pose = end
                continue
            blocked = True
            done = self._last_free(pose, step)
            pose = _add(pose, step, done)
            rest = 1.0 - done
            tx, ty = step[0] * rest, step[1] * rest
            self._least_clearance(pose)
            c = self._world.table
            j = int(np.argmin(c[:, 0]))
            nx, ny = c[j, 1], c[j, 2]
            into = tx * nx + ty * ny
            if into < 0.0:
                tx, ty = tx - into * nx, ty - into * ny
            tangent = (tx, ty, 0.0)
            pose = _add(pose, tangent, self._last_free(pose, tangent))
        return pose, blocked

    def _last_free(self, pose: Pose, move: Twist) -> float:
        """The largest fraction of ``move`` from ``pose`` that stays free, by bisection."""
        if self._free(_add(pose, move, 1.0)):
            return 1.0
        lo, hi = 0.0, 1.0
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self._free(_add(pose, move, mid)):
                lo = mid
            else:
                hi = mid
        return lo

    def _update_contacts(self) -> None:
        if not self._any_touching and self._in_the_open(self._pose):
            return
        least = self._least_clearance(self._pose)
        if least > CONTACT_TOLERANCE and not self._any_touching:
            return
        now = [c <= CONTACT_TOLERANCE for c in self._world.table[:, 0].tolist()]
        self._any_touching = any(now)
        if now == self._touching:
            return
        for j, (was, is_) in enumerate(zip(self._touching, now, strict=True)):
            if was != is_:
                self._contact(self._wall_names[j], +1 if is_ else -1)
        self._touching = now


def _add(pose: Pose, move: Twist, fraction: float) -> Pose:
    return (
        pose[0] + fraction * move[0],
        pose[1] + fraction * move[1],
        pose[2] + fraction * move[2],
    )
