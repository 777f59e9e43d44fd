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

Jacobian columns for the base's world-frame ẋ and ẏ are constant, (1, 0, 0, 0, 0,
0) and (0, 1, 0, 0, 0, 0), for every frame that moves with the base, and θ̇'s is
Pinocchio's ω column; so a selection of columns is one gather and product plus at
most two unit entries (:class:`ColumnSelection`). Both conversions are small numba
kernels: they run once per controller evaluation, where numpy's per-operation
overhead would dominate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ColumnSelection", "CoordinateMap"]


@njit(cache=True)
def _to_pinocchio(q, template, joint_ctrl, joint_q, scale, offset, base_q):  # pragma: no cover
    out = template.copy()
    for i in range(joint_ctrl.shape[0]):
        out[joint_q[i]] = q[joint_ctrl[i]] * scale[i] + offset[i]
    if base_q >= 0:
        out[base_q] = q[0]
        out[base_q + 1] = q[1]
        out[base_q + 2] = np.cos(q[2])
        out[base_q + 3] = np.sin(q[2])
    return out


@njit(cache=True)
def _columns(J_pin, src, scale, unit_x, unit_y):  # pragma: no cover
    k = src.shape[0]
    out = np.empty((6, k))
    for r in range(6):
        for c in range(k):
            out[r, c] = J_pin[r, src[c]] * scale[c]
    if unit_x >= 0:
        out[0, unit_x] = 1.0
    if unit_y >= 0:
        out[1, unit_y] = 1.0
    return out


@dataclass(frozen=True, eq=False)
class ColumnSelection:
    """How to build the Jacobian columns of some control coordinates from Pinocchio's.

    Column ``c`` is Pinocchio's column ``src[c]`` times ``scale[c]``; the base's x and y
    (scale 0) get a unit entry at positions ``unit_x`` and ``unit_y`` (``-1``: not
    selected) when the frame moves with the base.
    """

    dofs: np.ndarray
    src: np.ndarray
    scale: np.ndarray
    unit_x: int
    unit_y: int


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
        """Pinocchio's configuration for control coordinates ``q`` (shape checked)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.n,):
            raise ValueError(f"expected {self.n} control coordinates, got shape {q.shape}")
        return self.to_pinocchio_unchecked(q)

    def to_pinocchio_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`to_pinocchio` for a float64 vector already known to have n entries."""
        return _to_pinocchio(
            q, self.template, self.joint_ctrl, self.joint_q, self.scale, self.offset, self.base_q
        )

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

    def select(self, dofs: np.ndarray) -> ColumnSelection:
        """The :class:`ColumnSelection` for control coordinates ``dofs`` (an index array)."""
        dofs = np.asarray(dofs, dtype=np.int64).reshape(-1)
        if dofs.size and (dofs.min() < 0 or dofs.max() >= self.n):
            raise ValueError(f"control indices must lie in 0…{self.n - 1}, not {dofs.tolist()}")
        src = np.zeros(self.n, dtype=np.int64)
        scale = np.zeros(self.n)
        src[self.joint_ctrl] = self.joint_v
        scale[self.joint_ctrl] = self.scale
        if self.base_v >= 0:
            src[2] = self.base_v + 2
            scale[2] = 1.0
        where = {int(d): c for c, d in enumerate(dofs)}
        return ColumnSelection(
            dofs=dofs,
            src=src[dofs],
            scale=scale[dofs],
            unit_x=where.get(0, -1) if self.base_v >= 0 else -1,
            unit_y=where.get(1, -1) if self.base_v >= 0 else -1,
        )

    @staticmethod
    def columns(J_pin: np.ndarray, sel: ColumnSelection, moves_with_base: bool) -> np.ndarray:
        """The 6×len(sel.dofs) control-coordinate Jacobian from Pinocchio's 6×nv one."""
        ux, uy = (sel.unit_x, sel.unit_y) if moves_with_base else (-1, -1)
        return _columns(J_pin, sel.src, sel.scale, ux, uy)
