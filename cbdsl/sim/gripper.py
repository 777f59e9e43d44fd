"""The gripper and the objects it grasps, carries and lets go of.

The gripper is one finger separation [m] driven towards a target opening at
its speed. Grasping is decided geometrically, as the thesis's contact
controller needs it (section 5.2.6: "closes the gripper jaws"):

* **Grasp.** While closing, an object is caught when its centre lies within
  the gripper's reach tolerance of the end effector and the fingers pass its
  grip width (its smallest side) during the step: the opening was at least
  that wide before (the box fitted between the fingers) and would be narrower
  after. The fingers stop on the object, which is then attached to the end
  effector with the offset it had, fixed in the base frame, and carried with
  the arm and the base. Its mass is added to the base's when the spec says so.
* **Closed on nothing.** Closing to the fully-closed opening with nothing
  caught raises the ``closed_on_nothing`` flag (and an event) so that a
  gripper controller can fail; opening again clears it.
* **Release.** Opening past the grip width lets the object go where it is.
  It comes to rest straight below: on the highest obstacle top under its
  centre that is not above its bottom, else on the floor (z = 0). Objects do
  not tip, slide or collide; they are targets for the arm, not obstacles.

A held object never collides with anything: only the arm's links do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from cbdsl.sim.spec import GripperSpec, ObjectSpec, ObstacleSpec

__all__ = ["Gripper", "GripperEvent", "ObjectState", "place_object", "rest_height"]

#: Openings closer than this [m] count as equal (fully closed, on the object).
_EPS = 1e-9


def rest_height(
    obstacles: Sequence[ObstacleSpec], x: float, y: float, bottom: float = math.inf
) -> float:
    """Height [m] of the surface an object at ``(x, y)`` with its bottom at ``bottom`` lands on."""
    top = 0.0
    for o in obstacles:
        if top < o.z_max <= bottom + _EPS and o.contains_xy(x, y):
            top = o.z_max
    return top


def place_object(
    spec: ObjectSpec, position: Sequence[float], obstacles: Sequence[ObstacleSpec]
) -> np.ndarray:
    """The centre [m] of ``spec`` put at ``position``: (x, y, z) as given, or (x, y) resting."""
    x, y = float(position[0]), float(position[1])
    if len(position) == 3:
        return np.array([x, y, float(position[2])])
    return np.array([x, y, rest_height(obstacles, x, y) + 0.5 * spec.size[2]])


@dataclass
class ObjectState:
    """An object's live state: its centre [m] (world frame) and whether the gripper holds it."""

    spec: ObjectSpec
    position: np.ndarray
    held: bool = False
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """While held: centre − end effector, in the base frame [m]."""

    @property
    def name(self) -> str:
        return self.spec.name


@dataclass(frozen=True)
class GripperEvent:
    """What the gripper did in a step: ``grasp``, ``release`` or ``closed_on_nothing``."""

    kind: str
    subject: str
    detail: str = ""


class Gripper:
    """Finger opening [m], its target, and the objects in the world.

    ``ee_world`` (set by the backend) gives the end effector's world position [m]
    and ``heading`` the base's θ [rad]; they are only called when needed.
    """

    def __init__(
        self,
        spec: GripperSpec,
        objects: Sequence[ObjectState],
        obstacles: Sequence[ObstacleSpec],
        opening: float,
        ee_world: Callable[[], np.ndarray],
        heading: Callable[[], float],
    ) -> None:
        self.spec = spec
        self.obstacles = tuple(obstacles)
        self.closed, self.open = spec.opening_range
        self.opening = opening
        self.target = opening
        self.rate = 0.0
        """Actual opening rate over the last step [m/s]."""
        self.factor = 1.0
        self.closed_on_nothing = False
        self.holding: ObjectState | None = None
        self._ee_world = ee_world
        self._heading = heading
        self.objects = objects

    def command(self, target: float) -> None:
        """Drive the fingers towards ``target`` [m] (clipped to the opening range)."""
        self.target = min(max(float(target), self.closed), self.open)

    @property
    def payload(self) -> float:
        """Mass of the held object [kg] (0 when empty)."""
        return self.holding.spec.mass if self.holding is not None else 0.0

    def step(self, dt: float) -> list[GripperEvent]:
        """Move the fingers one physics step of ``dt`` [s]; grasp, release or report."""
        old = self.opening
        if old == self.target:
            self.rate = 0.0
            return []
        travel = self.spec.speed * self.factor * dt
        new = (
            max(old - travel, self.target) if self.target < old else min(old + travel, self.target)
        )
        events: list[GripperEvent] = []
        held = self.holding
        if held is not None:
            width = held.spec.grip_width
            if new > width + _EPS:
                events.append(self.release("opened"))
            else:
                new = max(new, width)
        elif new < old:
            caught = self._catch(old, new)
            if caught is not None:
                new = caught.spec.grip_width
                self._attach(caught)
                events.append(GripperEvent("grasp", caught.name))
            elif new <= self.closed + _EPS < old:
                self.closed_on_nothing = True
                events.append(GripperEvent("closed_on_nothing", "gripper"))
        if new > old:
            self.closed_on_nothing = False
        self.rate = (new - old) / dt
        self.opening = new
        return events

    def _catch(self, old: float, new: float) -> ObjectState | None:
        fits = [o for o in self.objects if new - _EPS <= o.spec.grip_width <= old + _EPS]
        if not fits:
            return None
        ee = self._ee_world()
        best, best_d = None, self.spec.reach_tolerance
        for o in fits:
            d = float(np.linalg.norm(o.position - ee))
            if d <= best_d:
                best, best_d = o, d
        return best

    def _attach(self, obj: ObjectState) -> None:
        c, s = math.cos(self._heading()), math.sin(self._heading())
        dx, dy, dz = obj.position - self._ee_world()
        obj.offset = np.array([c * dx + s * dy, -s * dx + c * dy, dz])
        obj.held = True
        self.holding = obj

    def carried_position(self, obj: ObjectState) -> np.ndarray:
        """Where a held object is now [m]: the end effector plus its base-frame offset."""
        c, s = math.cos(self._heading()), math.sin(self._heading())
        ox, oy, oz = obj.offset
        ee = self._ee_world()
        return np.array([ee[0] + c * ox - s * oy, ee[1] + s * ox + c * oy, ee[2] + oz])

    def release(self, why: str) -> GripperEvent:
        """Let the held object go where it is; it comes to rest straight below."""
        obj = self.holding
        assert obj is not None
        x, y, z = self.carried_position(obj)
        half = 0.5 * obj.spec.size[2]
        obj.position = np.array([x, y, rest_height(self.obstacles, x, y, z - half) + half])
        obj.held = False
        self.holding = None
        return GripperEvent("release", obj.name, why)
