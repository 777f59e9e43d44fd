"""Factories of the built-in controller types H, M and G."""

from __future__ import annotations

from cbdsl.binding.factories import BindEnv, attach_factory, keyword, label_of, resource_names
from cbdsl.controllers.controller import Controller
from cbdsl.syntax import ast

__all__ = ["build_g", "build_h", "build_m", "register_builtins"]


def build_m(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.controllers.manipulability import ManipulabilityController

    frame = keyword(atom, "frame")
    return ManipulabilityController(
        env.robot,
        resource_names(atom, env),
        label_of(atom),
        frame=frame.value.text if frame is not None else env.robot.manip.ee,
    )


def build_g(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.binding.binder import limit_margins
    from cbdsl.controllers.gripper import GripperController

    width = keyword(atom, "width")
    expect = keyword(atom, "expect")
    g = env.robot.gripper
    return GripperController(
        env.robot,
        atom.args[0].text,
        label_of(atom),
        width=float(width.value.value) if width is not None else None,
        expect_grasp=None if expect is None else expect.value.text == "object",
        inset=float(limit_margins(g.lower, g.upper)[0]) if g is not None else 0.0,
    )


def build_h(atom: ast.Controller, env: BindEnv) -> Controller:
    from cbdsl.binding.harmonic import build_harmonic

    return build_harmonic(atom, env)


def register_builtins() -> None:
    """Attach the factories of H, M and G (the language registers their names)."""
    attach_factory("H", build_h)
    attach_factory("M", build_m)
    attach_factory("G", build_g)
