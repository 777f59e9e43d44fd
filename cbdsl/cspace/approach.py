"""The hand's approach axis, and what a point target's ``approach`` asks of it.

A point target may say how the hand comes in: ``approach = [0, 0, -1]`` (a
direction in the world frame, here from above) and ``approach_tolerance_deg``
(default 10°). The hand's **approach axis** is the direction of the arm's last
link, from that link's ``from`` frame to the end effector: for every shipped
arm it is the way the fingers point (the Edubot's wrist to its fingertip
point, the Panda's hand along its z axis, …). A robot whose end effector ends
no link has no approach axis, and a target with ``approach`` is refused for it.

Three places honour the axis:

* **Goal cells** (:func:`approach_cells`): of the cells whose hand is within the
  point's tolerance, those whose axis at the cell centre lies within
  ``approach_tolerance + slack`` of the approach, ``slack`` being the most the
  axis can turn within a cell: a revolute joint k turns it by at most ``h_k/2``
  from the centre, so ``Σ_k h_k/2`` (:func:`axis_slack`; a prismatic joint's
  half-width counts as if it were an angle, a larger slack that never loses a
  goal).
* **The exact residual** (:func:`approach_residual`): H's near regime closes
  ``w (a(q) − a*)`` with the position residual, where ``a`` is the unit axis and
  ``∂a/∂q = (I − a aᵀ)(J_ee − J_from)/ℓ`` (ℓ the link's length). The weight
  ``w = tolerance / (2 sin(angle tolerance / 2))`` maps the angle tolerance onto
  the position tolerance, so ``‖r‖ ≤ tolerance`` holds only with the hand both
  within its distance and within its angle (``‖a − a*‖ = 2 sin(angle/2)``).
* **The check at bind** (:func:`approach_heights`): the base can stand anywhere
  and turn, so what no base pose changes is the axis's elevation and the hand's
  height. Some cell must put the hand at the target's height (within its
  tolerance and ``r_cell``) with the axis's elevation within the angle window
  of the approach's: a necessary condition, as the reach check's is.
"""

from __future__ import annotations

import math

import numpy as np

from cbdsl.errors import BindingError
from cbdsl.fields.grid import GridSpec

__all__ = [
    "approach_cells",
    "approach_from",
    "approach_heights",
    "approach_residual",
    "approach_weight",
    "axis_slack",
]


def approach_from(lookup) -> int:
    """The point index the arm's last link into the end effector starts from."""
    for a, b in np.asarray(lookup.link_pairs):
        if int(b) == lookup.ee_point:
            return int(a)
        if int(a) == lookup.ee_point:
            return int(b)
    raise BindingError(
        f"robot {lookup.robot_name}'s end effector ends no link, so the hand has no approach "
        "axis; a target with `approach` needs a link to the end effector in the robot file"
    )


def axis_slack(grid: GridSpec) -> float:
    """``Σ_k h_k/2`` [rad]: the most the approach axis turns between a cell's centre and
    any configuration in the cell."""
    return 0.5 * float(np.sum(np.asarray(grid.spacing, dtype=float)))


def _cell_axes(lookup, flat: np.ndarray) -> np.ndarray:
    """Unit approach axes [manip-base frame] at the centres of the cells ``flat``."""
    table = lookup.point_table
    d = np.asarray(table[lookup.ee_point, flat], dtype=float) - np.asarray(
        table[approach_from(lookup), flat], dtype=float
    )
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.where(norm > 0.0, norm, 1.0)


def approach_cells(lookup, goals: np.ndarray, approach_m: np.ndarray, tolerance: float) -> None:
    """Drop from ``goals`` (bool, the grid's shape, in place) the cells whose axis lies more
    than ``tolerance`` [rad] plus :func:`axis_slack` from ``approach_m`` (unit, manip-base
    frame)."""
    flat = np.flatnonzero(goals)
    if flat.size == 0:
        return
    cos = np.clip(_cell_axes(lookup, flat) @ approach_m, -1.0, 1.0)
    window = min(math.pi, tolerance + axis_slack(lookup.grid))
    far = np.arccos(cos) > window
    goals.reshape(-1)[flat[far]] = False


def approach_weight(tolerance: float, angle_tolerance: float) -> float:
    """``w`` [m]: the weight that maps the angle tolerance [rad] onto the position one [m]."""
    return tolerance / (2.0 * math.sin(0.5 * angle_tolerance))


def approach_residual(
    robot, q: np.ndarray, ee_kinematics, from_frame: str, approach: np.ndarray, weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(w (a − a*), w ∂a/∂q)`` at ``q``: the approach part of H's exact residual.

    ``ee_kinematics`` is the end effector's :meth:`RobotModel.frame_kinematics` at ``q``
    (the caller has it already, for the point's residual).
    """
    fr = robot.frame_kinematics(q, from_frame)
    d = np.asarray(ee_kinematics.position, dtype=float) - np.asarray(fr.position, dtype=float)
    length = float(np.linalg.norm(d))
    a = d / length
    J = (np.eye(3) - np.outer(a, a)) @ (ee_kinematics.jacobian[:3] - fr.jacobian[:3]) / length
    return weight * (a - approach), weight * J


def approach_heights(
    lookup,
    height: float,
    slack: float,
    approach: np.ndarray,
    tolerance: float,
    blocked: np.ndarray | None = None,
) -> bool:
    """Whether some cell puts the hand within ``slack`` [m] (plus its ``r_cell``) of
    ``height`` [m, world, the base on the floor] with the axis's elevation within
    ``tolerance`` [rad] plus :func:`axis_slack` of ``approach``'s (unit, world frame).
    Cells in ``blocked`` (bool, the grid's shape: a link in the floor, ceiling or base
    body) do not count."""
    mount = np.asarray(lookup.mount, dtype=float)
    R, t = mount[:3, :3], mount[:3, 3]
    ee = np.asarray(lookup.ee_positions, dtype=float)
    z = ee @ R[2] + t[2]
    near = np.abs(z - height) <= slack + np.asarray(lookup.cell_reach, dtype=float)
    if blocked is not None:
        near &= ~np.asarray(blocked, dtype=bool).reshape(-1)
    flat = np.flatnonzero(near)
    if flat.size == 0:
        return False
    axes = _cell_axes(lookup, flat) @ R.T
    elevation = np.arcsin(np.clip(axes[:, 2], -1.0, 1.0))
    wanted = math.asin(max(-1.0, min(1.0, float(approach[2]))))
    window = tolerance + axis_slack(lookup.grid)
    return bool(np.any(np.abs(elevation - wanted) <= window))
