"""K: keep the base at least a distance [m] from a point of the world.

``K^<Base>φ(post, distance=1.0)`` names a base target of the world (``post``)
and the distance to keep from it [m] (default 1.0). The potential is
``Φ = ½ max(0, d − r)²`` with ``r`` the base's distance to the point: zero (and
no constraint on anything it dominates) outside the circle of radius ``d``,
growing inside it. K seeks no goal; its step pushes the base outwards while it
is inside. Dominant in ``H^<Base>φ(B) ◁ K^<Base>φ(post)``, it keeps H's path out
of the circle.

This package is the worked example of cbdsl's docs/controllers.md: one
:class:`cbdsl.binding.ControllerType`, declared as the entry point ``K`` of the
group ``cbdsl.controllers`` (see pyproject.toml).
"""

from __future__ import annotations

import numpy as np

from cbdsl.binding import (
    AtomSite,
    BindEnv,
    ControllerType,
    Task,
    keyword_number,
    label_of,
    name_argument,
    number_keyword,
)
from cbdsl.controllers import Controller, Evaluation, Observation, Status
from cbdsl.errors import CbdslError
from cbdsl.syntax import ast
from cbdsl.world.targets import BaseTarget

__all__ = ["KEEP_DISTANCE", "KeepDistanceController"]

#: The distance kept when ``distance=`` is not given [m].
DEFAULT_DISTANCE = 1.0


class KeepDistanceController(Controller):
    """Φ = ½ max(0, d − r)², r the base's distance to a point; pushes the base out."""

    seeks_goal = False

    def __init__(
        self, label: str, n: int, x: int, y: int, point, distance: float, gain: float, speed: float
    ) -> None:
        """``n`` control coordinates, the base's ``x`` and ``y`` among them; ``gain`` [1/s]."""
        self.label = label
        self.outputs = np.array([x, y])
        self._n, self._xy = n, [x, y]
        self.point = np.asarray(point, dtype=float)
        self.distance, self.gain, self.speed = distance, gain, speed

    def _gap(self, q: np.ndarray) -> tuple[float, np.ndarray, float]:
        away = np.asarray(q, dtype=float)[self._xy] - self.point
        r = float(np.hypot(*away))
        return max(0.0, self.distance - r), away, r

    def potential_at(self, q: np.ndarray) -> float:
        return 0.5 * self._gap(q)[0] ** 2

    def evaluate(self, obs: Observation) -> Evaluation:
        gap, away, r = self._gap(obs.q)
        gradient = np.zeros(self._n)
        if gap > 0 and r > 0:
            gradient[self._xy] = -gap * away / r
        step = -self.gain * gradient
        size = float(np.linalg.norm(step))
        if size > self.speed:
            step *= self.speed / size
        return Evaluation(
            potential=0.5 * gap**2,
            gradient=gradient,
            step=step,
            status=Status.RUNNING if gap > 0 else Status.CONVERGED,
            task_jacobian=gradient[None, :],
        )


def _base_targets(site: AtomSite) -> tuple[str, ...]:
    names = []
    for name in site.world.names:
        try:
            if isinstance(site.world.target(name), BaseTarget):
                names.append(name)
        except CbdslError:  # a target the world itself reports
            continue
    return tuple(names)


def check(site: AtomSite) -> Task | None:
    """The base, and one argument naming a base target of the world."""
    atom = site.atom
    if site.kinds != ("base",):
        site.error(
            f"{site.label}: K keeps the base away from a point; bind it to the base",
            atom.resources[0].span,
        )
        return None
    points = _base_targets(site)
    if (
        len(atom.args) != 1
        or not isinstance(atom.args[0], ast.Name)
        or atom.args[0].text not in points
    ):
        where = atom.args[0].span if atom.args else atom.span
        site.error(
            f"{site.label}: K takes one base target to keep away from", where, choices=points
        )
    return Task(1, frozenset({"x", "y"}))


def build(atom: ast.Controller, env: BindEnv) -> Controller:
    """The controller: the point from the world, the speed from the robot's base."""
    robot = env.robot
    x, y, _theta = (int(i) for i in robot.base_resource.indices)
    distance = keyword_number(atom, "distance")
    return KeepDistanceController(
        label_of(atom),
        robot.nq,
        x,
        y,
        env.world.target(name_argument(atom, 0)).position,
        DEFAULT_DISTANCE if distance is None else distance,
        gain=2.0,
        speed=robot.base.max_linear_velocity,
    )


KEEP_DISTANCE = ControllerType(
    name="K",
    description="keep the base at least a distance [m] from a base target of the world",
    min_resources=1,
    max_resources=1,
    check=check,
    keywords={
        "distance": number_keyword("distance= takes a positive distance [m]", lambda v: v > 0)
    },
    build=build,
)
