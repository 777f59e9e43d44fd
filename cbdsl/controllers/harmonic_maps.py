"""C-space maps for H: how the base's and the arm's grids relate to the robot and its world.

- :class:`BaseCSpace`: the base's 49 × 49 grid over the world's (x, y). The
  obstacles (grown by the footprint) and the goal cell do not depend on the
  robot's configuration, so the field is relaxed once.
- :class:`ArmCSpace`: the arm's joint grid (32 × 16 × 16 × 16 × 8 for the thesis
  arm). Its obstacle and goal cells come from the lookup tables
  (:mod:`cbdsl.cspace.arm`) *at the current base pose*, so they are re-mapped and
  the field warm-relaxed whenever the base has moved more than a threshold. Its
  potential couples to the base the way thesis 5.2.7 does it: a base move ``Δx``
  moves the hand by ``J_x Δx``, as the joint change ``J_θ⁺ J_x Δx`` would, so
  ``∂Φ/∂x = J_xᵀ (J_θ⁺)ᵀ ∇_θ φ``.
"""

from __future__ import annotations

import math

import numpy as np

from cbdsl.controllers.constrained import damped_pinv
from cbdsl.controllers.harmonic import Terminal
from cbdsl.cspace.approach import approach_from, approach_residual, approach_weight
from cbdsl.cspace.arm import ArmLookup, arm_masks
from cbdsl.cspace.base import BaseMap
from cbdsl.cspace.distance import closest_point_fn
from cbdsl.errors import CbdslError
from cbdsl.fields.field import Steps, finish
from cbdsl.fields.safe import safe_region
from cbdsl.robot.model import RobotModel
from cbdsl.world.targets import BaseTarget, LineTarget, PointTarget, PostureTarget
from cbdsl.world.world import World

__all__ = [
    "ArmCSpace",
    "BASE_TOLERANCE",
    "BaseCSpace",
    "HAND_TOLERANCE",
    "POSTURE_TOLERANCE",
    "line_projector",
    "lookahead_of",
]

#: Default goal tolerances: the base [m], the hand [m], a joint posture [rad].
BASE_TOLERANCE = 0.05
HAND_TOLERANCE = 0.01
POSTURE_TOLERANCE = math.radians(2.0)
#: The arm's masks are re-mapped when the base has moved this far [m] or turned this much [rad].
REMAP_DISTANCE = 0.05
REMAP_ANGLE = math.radians(3.0)
#: re-map a goal that follows an object once it has moved this far [m] since the map
FOLLOW_REMAP = 0.01
#: A goal-free arm field's safe region: cells at least this many cells from any obstacle.
SAFE_CLEARANCE = 2
#: What the goal cells cost to compute, in sweeps of the arm's field (a line's: 10.4 ms
#: against a sweep's 2.5 ms on the thesis arm's grid at load 3.5)
GOALS_COST = 4.0


def lookahead_of(robot: RobotModel) -> float:
    """The look-ahead distance [m] a differential base steers by (0 for a holonomic base).

    The robot file's ``base.lookahead``; the simulator's tracking law uses the same.
    """
    if robot.base is None or robot.base.type != "differential":
        return 0.0
    return float(robot.base.lookahead)


class _FlatCell:
    """The flat index of the cell holding ``x``: ``grid.cell_of`` then C-order raveling.

    The same arithmetic per coordinate, ``floor((x − lower)/h)`` clamped to the
    grid, on Python floats: a :class:`GridSpec` rebuilds its arrays on every call.
    """

    def __init__(self, grid) -> None:
        self.axes = tuple(
            zip(
                (float(v) for v in grid.lower),
                (float(v) for v in grid.spacing),
                (int(c) - 1 for c in grid.cells),
                (int(s) for s in grid.strides),
                strict=True,
            )
        )

    def __call__(self, x: np.ndarray) -> int:
        flat = 0
        for xi, (lo, h, top, stride) in zip(np.asarray(x, float).tolist(), self.axes, strict=True):
            v = (xi - lo) / h
            i = 0 if v < 0.0 else top if v >= top + 1 else math.floor(v)
            flat += i * stride
        return flat


def line_projector(target: LineTarget):
    """``p ↦`` the directions of a hand at ``p`` that ``target``'s segment constrains.

    ``I − ddᵀ`` (across the line: the hand may slide along it) while ``p``'s foot on the
    line lies between the segment's ends, more than the target's tolerance from each;
    ``I`` within the tolerance of an end or past it: there sliding on would take the
    hand off the segment along the line's extension, which ``I − ddᵀ`` does not see (a
    tick's slide that starts short of the margin stays on the segment).
    ``p = None``: the interior's ``I − ddᵀ``.
    """
    a = np.asarray(target.start, dtype=float)
    ab = np.asarray(target.end, dtype=float) - a
    denom = float(ab @ ab)
    length = math.sqrt(denom)
    d = ab / length
    margin = min(float(target.tolerance or HAND_TOLERANCE) / length, 0.5)
    across = np.eye(3) - np.outer(d, d)
    across.flags.writeable = False
    whole = np.eye(3)
    whole.flags.writeable = False

    def projector(p: np.ndarray | None) -> np.ndarray:
        if p is None:
            return across
        t = float((np.asarray(p, dtype=float) - a) @ ab) / denom
        return across if margin < t < 1.0 - margin else whole

    return projector


class BaseCSpace:
    """The base's planar grid; see the module docstring."""

    #: the far step descends the cell-averaged gradient (a differential base turns with it)
    steers_smoothly = True

    def __init__(
        self,
        robot: RobotModel,
        base_map: BaseMap,
        target: BaseTarget,
        tolerance=None,
        goals: np.ndarray | None = None,
        follow_origin: np.ndarray | None = None,
        aim: np.ndarray | None = None,
        soft: np.ndarray | None = None,
    ):
        """``goals``: the goal cells a composition gives instead of the target's; ``aim``
        (x, y) [m]: the point the near regime closes on when those cells were redirected
        away from the target's point (cbdsl.binding.harmonic: the nearest holding place),
        else the target's point; ``soft``: the cells of ``base_map``'s obstacles that only a
        composition forbids (where the hand cannot hold its dominant's goal), which a base
        that has drifted into them crosses back (HarmonicController's escape)."""
        self.grid = base_map.grid
        self._map = base_map
        self.coords = robot.dofs("Base")[:2]
        self.theta = int(robot.dofs("Base")[2])
        #: a differential base steers a point this far ahead of its axle [m] (0: holonomic)
        self.lookahead = lookahead_of(robot)
        self.target = target
        self.goal_xy = np.asarray(target.base, dtype=float)
        self.aim = self.goal_xy.copy()  # the goal's own point now (a redirect is dropped)
        #: the goal heading [rad], when the target gives one
        self.heading = target.heading
        #: the base's angular acceleration limit [rad/s²] (a turn in place brakes within it)
        self.turn_acceleration = float(robot.base.max_angular_acceleration) if robot.base else None
        #: its linear acceleration limit [m/s²] (it brakes onto its goal point within it)
        self.drive_acceleration = float(robot.base.max_linear_acceleration) if robot.base else None
        self.tolerance = float(tolerance or target.tolerance or BASE_TOLERANCE)
        self.zone = max(self.tolerance, 0.5 * float(np.linalg.norm(self.grid.spacing)))
        self._obstacles = np.asarray(base_map.obstacles)
        #: obstacle cells only the composition forbids (none: every obstacle is the world's)
        self.soft_obstacles = None if soft is None else np.asarray(soft, dtype=bool)
        #: the goal cells: the target's, or those a composition gives (cbdsl.binding.harmonic)
        self._goals = base_map.goal_mask(target, self.tolerance) if goals is None else goals
        #: the world file's target, and where the object it follows started (x, y) [m]
        self.nominal = target
        self._origin = None
        if target.follows and follow_origin is not None:
            self._origin = np.asarray(follow_origin, dtype=float)[:2]
        #: the goal point the goal cells were last made for [m]
        self._mapped_xy = self.goal_xy.copy()
        #: the point the near regime closes on [m]: the goal point, or the redirected goal
        #: cells' point (a followed goal that moves is given its own cells and point again)
        self.aim = self.goal_xy.copy() if aim is None else np.asarray(aim, dtype=float)[:2]
        n = robot.nq
        J = np.zeros((2, n))
        J[0, self.coords[0]] = J[1, self.coords[1]] = 1.0
        self._jacobian = J
        self._n = n

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle cells (fixed) and the goal cells of the goal as it stands now.

        A followed goal that has moved is given new goal cells: those of the map for
        the moved point, or none where the point now lies in an obstacle or off the
        grid (the goal is unreachable, and H fails).
        """
        if not np.array_equal(self.goal_xy, self._mapped_xy):
            self._mapped_xy = self.goal_xy.copy()
            try:
                goals = self._map.goal_mask(self.target, self.tolerance)
            except CbdslError:
                goals = np.zeros_like(self._obstacles)
            self._goals = goals & ~self._obstacles
            self.aim = self.goal_xy.copy()
        return self._obstacles, self._goals

    def stale(self, q: np.ndarray) -> bool:
        """Whether a followed goal has moved more than :data:`FOLLOW_REMAP` since its map."""
        moved = self.goal_xy - self._mapped_xy
        return math.hypot(float(moved[0]), float(moved[1])) > FOLLOW_REMAP

    def sense(self, objects: dict[str, tuple[float, float, float]]) -> None:
        """Move a goal that follows an object by the object's sensed horizontal displacement."""
        if self._origin is None or self.nominal.follows not in objects:
            return
        offset = np.asarray(objects[self.nominal.follows], dtype=float)[:2] - self._origin
        target = self.nominal.displaced(offset)
        if target.base == self.target.base:
            return
        self.target = target
        self.goal_xy = np.asarray(target.base, dtype=float)
        self.aim = self.goal_xy.copy()  # the goal's own point now (a redirect is dropped)

    def terminal(self, q: np.ndarray) -> Terminal:
        """The base origin's offset from its goal point (:attr:`aim`: the target's point, or
        the point of goal cells a composition redirected, so the near regime, which brakes
        the base onto its goal, is where the goal cells are).

        The steered point of a differential base is ``d`` ahead of the origin, but
        the goal is for the origin: steering the look-ahead point at ``−k (origin −
        B)`` brings the origin onto B (turning it towards B on the way), where
        steering the look-ahead point onto B would leave the origin ``d`` short.
        """
        heading = None
        if self.heading is not None:
            heading = math.remainder(float(q[self.theta]) - self.heading, math.tau)
        return Terminal(
            q[self.coords] - self.aim,
            self._jacobian,
            self.tolerance,
            self.zone,
            planar=True,
            heading_error=heading,
            turn_acceleration=self.turn_acceleration,
            drive_acceleration=self.drive_acceleration,
        )

    def turn(self, q: np.ndarray, rate: float) -> np.ndarray:
        out = np.zeros(self._n)
        out[self.theta] = rate
        return out

    def drive(self, q: np.ndarray, speed: float) -> np.ndarray:
        """Straight along the current heading at ``speed`` [m/s] (negative: backwards)."""
        out = np.zeros(self._n)
        theta = float(q[self.theta])
        out[self.coords[0]] = speed * math.cos(theta)
        out[self.coords[1]] = speed * math.sin(theta)
        return out

    def residual_norm(self, q: np.ndarray) -> float | None:
        term = self.terminal(q)
        r = math.sqrt(float(term.r @ term.r))
        return r if term.heading_error is None else math.hypot(r, float(term.heading_error))

    def equivalent(self, q: np.ndarray) -> np.ndarray:
        return q[self.coords]

    def coupling(self, q: np.ndarray, grad_sigma: np.ndarray) -> np.ndarray:
        out = np.zeros(self._n)
        out[self.coords] = grad_sigma
        return out

    def steer(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The base motion that moves the steered point at ``velocity`` [m/s].

        Holonomic: the origin moves so. Differential, with look-ahead ``d``
        (feedback linearisation): ``v = cos θ ṗx + sin θ ṗy``,
        ``ω = (−sin θ ṗx + cos θ ṗy)/d``, so the origin moves at
        ``(v cos θ, v sin θ)`` and turns at ``ω``: no sideways slip.
        """
        out = np.zeros(self._n)
        if self.lookahead <= 0.0:
            out[self.coords] = velocity
            return out
        th = float(q[self.theta])
        c, s = math.cos(th), math.sin(th)
        vx, vy = float(velocity[0]), float(velocity[1])
        v = c * vx + s * vy
        out[self.coords] = [v * c, v * s]
        out[self.theta] = (-s * vx + c * vy) / self.lookahead
        return out


class ArmCSpace:
    """The arm's joint grid seen from the current base pose; see the module docstring."""

    #: the far step descends the exact gradient (joints follow their rates directly)
    steers_smoothly = False

    def __init__(
        self,
        robot: RobotModel,
        world: World,
        lookup: ArmLookup,
        target,
        tolerance: float | None = None,
    ) -> None:
        self.robot = robot
        self.world = world
        self.lookup = lookup
        self.grid = lookup.grid
        self.target = target
        self.coords = robot.dofs("Manip")
        base = robot.base_resource
        self.base = np.asarray(base.indices) if base is not None else None
        self.ee = robot.manip.ee
        self._n = robot.nq
        self._pose: np.ndarray | None = None
        #: a line's constrained directions at a hand position (:func:`line_projector`)
        self._projector = None
        if isinstance(target, PostureTarget):
            self.posture = np.asarray(target.joints(robot.name), dtype=float)
            self.tolerance = float(tolerance or POSTURE_TOLERANCE)
            self.zone = max(self.tolerance, 0.5 * float(np.linalg.norm(self.grid.spacing)))
            sel = np.zeros((len(self.coords), self._n))
            sel[np.arange(len(self.coords)), self.coords] = 1.0
            self._selection = sel
        elif target is not None:
            self.tolerance = float(tolerance or target.tolerance or HAND_TOLERANCE)
            self._projector = line_projector(target) if isinstance(target, LineTarget) else None
            self._closest = closest_point_fn(target)
        #: a point's approach: (the last link's from-frame, the unit axis, the weight [m])
        self._approach: tuple[str, np.ndarray, float] | None = None
        if isinstance(target, PointTarget) and target.approach is not None:
            frame = lookup.point_names[approach_from(lookup)]
            weight = approach_weight(self.tolerance, target.approach_tolerance)
            self._approach = (frame, target.approach_axis, weight)
        #: the world file's target, and where a followed object started [m]
        self.nominal = target
        self._origin: np.ndarray | None = None
        follows = getattr(target, "follows", None)
        if follows:
            self._origin = np.asarray(world.objects[follows].centre, dtype=float)
        #: the goal point the masks were last made for [m] (a followed target moves)
        self._mapped_point: np.ndarray | None = None
        self._flat_cell = _FlatCell(self.grid)
        # what every map of this world needs (the cells the floor, ceiling and base body
        # block at any pose, the voxels in reach): made with the tables at start-up, not
        # by the first map's tick (6 and ~45 ms on the thesis arm)
        lookup.prepare(*(float(z) for z in world.bounds.z))
        #: the last configuration asked for and its residual (a tick asks twice: H's
        #: refresh, then its evaluation)
        self._last_terminal: tuple[np.ndarray, Terminal | None] | None = None

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        return q[self.base] if self.base is not None else np.zeros(3)

    # -- masks ---------------------------------------------------------------------

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return finish(self.mask_steps(q))

    def mask_steps(self, q: np.ndarray) -> Steps[tuple[np.ndarray, np.ndarray]]:
        """:meth:`masks` in two pieces: the obstacle cells, then the goal cells (announced at
        :data:`GOALS_COST`, see :data:`~cbdsl.fields.field.Steps`).

        The map is the one at ``q`` from the start (its base pose and goal point), what
        :func:`~cbdsl.cspace.arm.arm_masks` gives.
        """
        pose = self.base_pose(q)
        target = self.target
        self._pose = pose.copy()
        if isinstance(target, PointTarget):
            self._mapped_point = np.asarray(target.point, dtype=float)
        obstacles = arm_masks(self.lookup, self.world, pose, None).obstacles
        yield GOALS_COST
        if target is None:
            return obstacles, safe_region(obstacles, SAFE_CLEARANCE)
        goals = self.lookup.goal_cells(target, pose, None)
        goals &= ~obstacles
        return obstacles, goals

    def sense(self, objects: dict[str, tuple[float, float, float]]) -> None:
        """Move a goal that follows an object by the object's sensed displacement."""
        if self._origin is None:
            return
        follows = self.nominal.follows
        if follows not in objects:
            return
        offset = np.asarray(objects[follows], dtype=float) - self._origin
        target = self.nominal.displaced(offset)
        if target.point == self.target.point:
            return
        self.target = target
        self._closest = closest_point_fn(target)
        if isinstance(target, LineTarget):
            self._projector = line_projector(target)
        self._last_terminal = None

    def _goal_moved(self) -> bool:
        if self._mapped_point is None or not isinstance(self.target, PointTarget):
            return False
        moved = np.asarray(self.target.point, dtype=float) - self._mapped_point
        return float(np.linalg.norm(moved)) > FOLLOW_REMAP

    def stale(self, q: np.ndarray) -> bool:
        if self._goal_moved():
            return True
        if self._pose is None or self.base is None:
            return self._pose is None
        pose = self.base_pose(q)
        moved = float(np.hypot(*(pose[:2] - self._pose[:2])))
        turned = abs(math.remainder(float(pose[2] - self._pose[2]), math.tau))
        return moved > REMAP_DISTANCE or turned > REMAP_ANGLE

    # -- the exact goal ------------------------------------------------------------

    def _cell_reach(self, q: np.ndarray) -> float:
        return float(self.lookup.cell_reach[self._flat_cell(q[self.coords])])

    def terminal(self, q: np.ndarray) -> Terminal | None:
        """The goal's exact residual at ``q``; the same object again for an equal ``q``."""
        if self.target is None:
            return None
        last = self._last_terminal
        if last is not None and np.array_equal(last[0], q):
            return last[1]
        term = self._terminal(q)
        self._last_terminal = (np.array(q, dtype=float), term)
        return term

    def residual_norm(self, q: np.ndarray) -> float | None:
        """``‖r‖`` at ``q`` from the hand position alone (no Jacobian, unlike :meth:`terminal`)."""
        if self.target is None:
            return None
        last = self._last_terminal
        if last is not None and np.array_equal(last[0], q):
            r = last[1].r
        elif isinstance(self.target, PostureTarget):
            r = q[self.coords] - self.posture
        elif self._approach is not None:
            r = self._terminal(q).r
        else:
            p = self.robot.frame_position(q, self.ee)
            r = p - self._closest(p)
        return math.sqrt(float(r @ r))

    def _terminal(self, q: np.ndarray) -> Terminal:
        if isinstance(self.target, PostureTarget):
            return Terminal(
                q[self.coords] - self.posture, self._selection, self.tolerance, self.zone
            )
        fk = self.robot.frame_kinematics(q, self.ee)  # position and Jacobian in one pass
        p = fk.position
        # the offset from the segment's nearest point: across the line between its ends,
        # from the end past them; the Jacobian of the directions that change it
        r = p - self._closest(p)
        J = fk.jacobian[:3] if self._projector is None else self._projector(p) @ fk.jacobian[:3]
        if self._approach is not None:  # the approach axis too (cbdsl.cspace.approach)
            frame, axis, weight = self._approach
            ra, Ja = approach_residual(self.robot, q, fk, frame, axis, weight)
            r, J = np.concatenate([r, ra]), np.vstack([J, Ja])
        return Terminal(r, J, self.tolerance, self.tolerance + self._cell_reach(q))

    def steer(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        out = np.zeros(self._n)
        out[self.coords] = velocity
        return out

    def turn(self, q: np.ndarray, rate: float) -> np.ndarray:
        """An arm's map has no heading to turn in place: its targets are hand points,
        lines and postures, and H turns only towards a base goal's heading."""
        raise TypeError("an arm's C-space has no heading: only a base map turns in place")

    def equivalent(self, q: np.ndarray) -> np.ndarray:
        """The joints that, from the base pose of the last map, put the hand where ``q`` does.

        ``θ + J_θ⁺ J_x (x − x_map)`` to first order (the base coupling of thesis 5.2.7,
        which :meth:`coupling` differentiates). A posture's goal cells do not move
        with the base, so it stays ``θ``.
        """
        sigma = q[self.coords]
        if self.base is None or self._pose is None or isinstance(self.target, PostureTarget):
            return sigma
        dx = self.base_pose(q) - self._pose
        dx[2] = math.remainder(float(dx[2]), math.tau)
        if not np.any(dx):
            return sigma
        J = self.robot.jacobian(q, self.ee)[:3]
        return sigma + damped_pinv(J[:, self.coords]) @ (J[:, self.base] @ dx)

    def coupling(self, q: np.ndarray, grad_sigma: np.ndarray) -> np.ndarray:
        out = np.zeros(self._n)
        out[self.coords] = grad_sigma
        if self.base is not None:
            J = self.robot.jacobian(q, self.ee)[:3]
            Jx, Jt = J[:, self.base], J[:, self.coords]
            out[self.base] = Jx.T @ (damped_pinv(Jt).T @ grad_sigma)
        return out
