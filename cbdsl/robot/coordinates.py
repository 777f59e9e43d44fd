"""Control coordinates ↔ Pinocchio's configuration and velocity vectors.

The rest of cbdsl sees one vector ``q`` in *control coordinates*: the base pose
(x [m], y [m], θ [rad]) when there is a mobile base, then the arm joints in chain
order, then the gripper opening [m]. Pinocchio's reduced model orders joints its
own way and represents a planar root joint as (x, y, cos θ, sin θ) with a velocity
(vx, vy, ω) in the base's own frame. :class:`CoordinateMap` converts both ways and
maps Pinocchio Jacobian columns to control coordinates, where the base columns are
with respect to world-frame (ẋ, ẏ, θ̇).

A joint-driven coordinate is affine in the joint position: ``q_pin = q·scale +
offset`` (scale 1, offset 0 for arm joints; the gripper opening [m] may drive a
revolute jaw). A coordinate without a joint (a gripper with no URDF joint) has no
kinematic effect: its Jacobian column is zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["CoordinateMap"]


@dataclass(frozen=True, eq=False)
class CoordinateMap:
    """How the control vector maps onto a Pinocchio model (see the module docstring).

    ``joint_ctrl[i]`` is a control index driven by the Pinocchio joint with
    configuration index ``joint_q[i]`` and velocity index ``joint_v[i]``;
    ``base_q``/``base_v`` are the planar root's indices (``-1`` without a base).
    ``template`` is the Pinocchio configuration every conversion starts from;
    ``units`` is each coordinate's unit, ``"m"`` or ``"rad"``.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    base_q: int
    base_v: int
    joint_ctrl: np.ndarray
    joint_q: np.ndarray
    joint_v: np.ndarray
    scale: np.ndarray
    offset: np.ndarray
    template: np.ndarray
    nv: int

    @property
    def n(self) -> int:
        """Number of control coordinates."""
        return len(self.names)

    @property
    def has_base(self) -> bool:
        return self.base_q >= 0

    def to_pinocchio(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pinocchio's configuration for control coordinates ``q``."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"expected {self.n} control coordinates, got shape {q.shape}")
        out = self.template.copy()
        out[self.joint_q] = q[self.joint_ctrl] * self.scale + self.offset
        if self.base_q >= 0:
            b = self.base_q
            out[b] = q[0]
            out[b + 1] = q[1]
            out[b + 2] = np.cos(q[2])
            out[b + 3] = np.sin(q[2])
        return out

    def from_pinocchio(self, q_pin: np.ndarray, gripper_default: float = 0.0) -> np.ndarray:
        """Control coordinates of a Pinocchio configuration.

        Coordinates without a joint (a jointless gripper) get ``gripper_default``.
        """
        q_pin = np.asarray(q_pin, dtype=float)
        out = np.full(self.n, gripper_default)
        out[self.joint_ctrl] = (q_pin[self.joint_q] - self.offset) / self.scale
        if self.base_q >= 0:
            b = self.base_q
            out[0], out[1] = q_pin[b], q_pin[b + 1]
            out[2] = np.arctan2(q_pin[b + 3], q_pin[b + 2])
        return out

    def jacobian(self, J_pin: np.ndarray, theta: float) -> np.ndarray:
        """The 6×n control-coordinate Jacobian from Pinocchio's 6×nv one.

        ``theta`` is the base heading [rad]: Pinocchio's planar columns are for the
        base-frame velocity (vx, vy); world (ẋ, ẏ) is that rotated by θ.
        """
        out = np.zeros((6, self.n))
        out[:, self.joint_ctrl] = J_pin[:, self.joint_v] * self.scale
        if self.base_v >= 0:
            c, s = np.cos(theta), np.sin(theta)
            jx = J_pin[:, self.base_v]
            jy = J_pin[:, self.base_v + 1]
            out[:, 0] = c * jx - s * jy
            out[:, 1] = s * jx + c * jy
            out[:, 2] = J_pin[:, self.base_v + 2]
        return out
