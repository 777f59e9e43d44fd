"""Binding checks that need only the robot's and the world's *files*: no Pinocchio, no numba.

``cbdsl check`` runs these after the language's own passes (syntax, names,
arity, recursion): every resource against the robot file, every goal against
the world, every σ/τ symbol against the bound resources' declared spaces (in
main, and in every definition's own atoms, used by main or not), the
options, and the shape of the composition (a sequence may not nest inside ◁ or
;). It also warns about concurrent controllers writing the same actuators, a ◁
whose subordinate has no actuator dimensions left by its dominants, and a grid
over the memory budget.

What needs kinematics (whether a Cartesian goal is reachable at all, whether a
frame named by ``hold=`` exists in the URDF) is checked when the policy is
bound for a run (:mod:`cbdsl.binding.binder`), also before the first tick.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from cbdsl.binding.controller_type import AtomSite, Task, at_span, type_of
from cbdsl.binding.options import PolicyOptions, policy_options
from cbdsl.errors import CbdslError, Diagnostic, Severity
from cbdsl.robot.description import DEFAULT_SYMBOLS, DescriptionFile, ResourceSpec
from cbdsl.source import Span
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Name,
    Policy,
    RobotDecl,
    Sequence,
    String,
    SubjectTo,
    WorldDecl,
)
from cbdsl.syntax.checker import check_policy, errors_only
from cbdsl.syntax.expand import expand
from cbdsl.world.targets import PostureTarget
from cbdsl.world.world import World

__all__ = [
    "BindingContext",
    "Header",
    "binding_diagnostics",
    "check_context",
    "check_posture",
    "check_with_binding",
    "definition_diagnostics",
    "definitions_diagnostics",
    "load_context",
    "load_header",
    "resource_coordinates",
    "top_level_steps",
]

#: Default memory budget for one controller's grid arrays [bytes] (2 GiB).
GRID_BUDGET = 2 * 1024**3
#: Bytes per grid cell: the relaxed field (float64), its previous sweep and masks.
BYTES_PER_CELL = 8 + 8 + 2


@dataclass(frozen=True)
class BindingContext:
    """A policy with its robot file and world, as named in its header."""

    policy: Policy
    robot_name: str
    robot: DescriptionFile
    world: World
    main: Expr
    options: PolicyOptions


def _diag(message: str, span: Span | None, severity=Severity.ERROR, **kw) -> Diagnostic:
    return Diagnostic(severity=severity, message=message, span=span, **kw)


def _relative(ref: Name | String, policy: Policy) -> str:
    if isinstance(ref, Name):
        return ref.text
    path = Path(ref.value)
    if not path.is_absolute() and policy.file:
        path = Path(policy.file).parent / path
    return str(path)


_Decl = TypeVar("_Decl", RobotDecl, WorldDecl)


def _decl(policy: Policy, kind: type[_Decl]) -> _Decl | None:
    return next((s for s in policy.statements if isinstance(s, kind)), None)


@dataclass(frozen=True)
class Header:
    """A policy's robot file and world as its header names them (``None`` where wrong)."""

    robot_name: str
    robot: DescriptionFile | None
    world: World | None


def load_header(policy: Policy) -> tuple[Header, list[Diagnostic]]:
    """Resolve the header's robot and world files; errors point at the header."""
    from cbdsl.robot.catalog import robot_path
    from cbdsl.robot.description import load_description
    from cbdsl.world.load import load_world

    diags: list[Diagnostic] = []
    robot_decl, world_decl = _decl(policy, RobotDecl), _decl(policy, WorldDecl)
    robot = world = None
    robot_name = ""
    if robot_decl is not None:
        try:
            ref = _relative(robot_decl.target, policy)
            robot = load_description(robot_path(ref))
            robot_name = Path(robot.path).stem
        except CbdslError as exc:
            diags.extend(at_span(exc, robot_decl.target.span))
    if world_decl is not None:
        try:
            world = load_world(_relative(world_decl.target, policy), span=world_decl.target.span)
        except CbdslError as exc:
            diags.extend(at_span(exc, world_decl.target.span))
    if robot is not None and world is not None:
        try:
            world = with_robot_postures(world, robot)
        except CbdslError as exc:
            diags.extend(at_span(exc, robot_decl.target.span))  # type: ignore[union-attr]
    return Header(robot_name, robot, world), diags


def with_robot_postures(world: World, robot: DescriptionFile) -> World:
    """``world`` with the robot's SRDF group states as posture targets (the world's win).

    A group state that gives every joint of the arm resource a value becomes a
    posture of that name (:func:`cbdsl.robot.srdf.arm_postures`), placed at its
    line in the SRDF.
    """
    from cbdsl.robot.description import ARM
    from cbdsl.robot.srdf import arm_postures, robot_srdf

    srdf = robot_srdf(robot)
    arm = robot.description.resource_named(ARM)
    if srdf is None or arm is None or not arm[1].joints:
        return world  # (an arm resource without joints has no postures to cover)
    found = arm_postures(srdf, arm[1].joints)
    return world.with_postures(
        {
            name: (PostureTarget(joints_deg=[math.degrees(v) for v in values]), srdf.span_of(name))
            for name, values in found.items()
        }
    )


def load_context(policy: Policy) -> tuple[BindingContext | None, list[Diagnostic]]:
    """The header (:func:`load_header`) and the options, with main expanded.

    The context is ``None`` when any of them is wrong, or when the policy has no main
    to bind (the header and options are still checked).
    """
    header, diags = load_header(policy)
    options, option_diags = policy_options(policy)
    diags.extend(option_diags)
    if header.robot is None or header.world is None or diags or not policy.mains:
        return None, diags
    context = BindingContext(
        policy, header.robot_name, header.robot, header.world, expand(policy), options
    )
    return context, diags


# --------------------------------------------------------------------------- the tree


def top_level_steps(main: Expr) -> list[Expr]:
    """The steps of the top-level sequence (one step when ``main`` is not a sequence).

    A step's settings (``@ {…}``) are left off: these are the ◁/; trees.
    """
    steps = list(main.steps) if isinstance(main, Sequence) else [main]
    return [s.step if isinstance(s, AnnotatedStep) else s for s in steps]


def _nested_sequences(expr: Expr, inside: bool = False) -> Iterator[Sequence]:
    if isinstance(expr, Sequence):
        if inside:
            yield expr
        for s in expr.steps:
            yield from _nested_sequences(s, inside)
    elif isinstance(expr, SubjectTo):
        yield from _nested_sequences(expr.subordinate, True)
        yield from _nested_sequences(expr.dominant, True)
    elif isinstance(expr, Concurrent):
        for m in expr.members:
            yield from _nested_sequences(m, True)
    elif isinstance(expr, AnnotatedStep):
        yield from _nested_sequences(expr.step, True)


def _atoms(expr: Expr) -> Iterator[Controller]:
    if isinstance(expr, Controller):
        yield expr
    elif isinstance(expr, SubjectTo):
        yield from _atoms(expr.dominant)
        yield from _atoms(expr.subordinate)
    elif isinstance(expr, Concurrent):
        for m in expr.members:
            yield from _atoms(m)
    elif isinstance(expr, Sequence):
        for s in expr.steps:
            yield from _atoms(s)
    elif isinstance(expr, AnnotatedStep):
        yield from _atoms(expr.step)


# --------------------------------------------------------------------------- resources


def _resource_table(robot: DescriptionFile) -> dict[str, tuple[str, ResourceSpec]]:
    table = {}
    for name, spec in robot.description.resources.items():
        for alias in (name, *spec.aliases):
            table[alias] = (name, spec)
    return table


def resource_coordinates(robot: DescriptionFile, name: str) -> frozenset[str]:
    """Names of the control coordinates a resource actuates (from the file alone)."""
    spec = robot.description.resources[name]
    if spec.kind == "base":
        return frozenset({"x", "y", "theta"})
    if spec.kind == "gripper":
        return frozenset({"opening"})
    if spec.joints:
        return frozenset(spec.joints)
    return frozenset(f"{name}.{i}" for i in range(len(spec.grid.cells) if spec.grid else 1))


def _symbols(spec: ResourceSpec) -> tuple[str, str]:
    sensor, actuator = DEFAULT_SYMBOLS[spec.kind]
    return (spec.sensor or sensor, spec.actuator or actuator)


@dataclass(frozen=True)
class _Atom:
    """What the checks learn about one controller atom."""

    node: Controller
    resources: tuple[str, ...]
    outputs: frozenset[str]
    task: Task


def _check_atom(atom: Controller, ctx: BindingContext, diags: list[Diagnostic]) -> _Atom | None:
    """The atom's resources against the robot file, then its type's checks and its σ/τ.

    An atom whose type is unknown, or whose resource count its type refuses, is
    left to the language's checker, which reports it.
    """
    table = _resource_table(ctx.robot)
    canonical = tuple(ctx.robot.description.resources)
    names: list[str] = []
    for r in atom.resources:
        hit = table.get(r.text)
        if hit is None:
            diags.append(
                _diag(
                    f"unknown resource {r.text!r}; "
                    f"robot {ctx.robot_name} has: {', '.join(canonical)}",
                    r.span,
                    choices=canonical,
                )
            )
            return None
        names.append(hit[0])
    try:
        kind = type_of(atom)
    except CbdslError:
        return None
    if not kind.binds(len(names)):
        return None
    specs = tuple(ctx.robot.description.resources[n] for n in names)
    site = AtomSite(
        atom=atom,
        label=f"{atom.type.text}^<{','.join(r.text for r in atom.resources)}>",
        robot=ctx.robot,
        robot_name=ctx.robot_name,
        world=ctx.world,
        resources=tuple(names),
        specs=specs,
        outputs=frozenset().union(*(resource_coordinates(ctx.robot, n) for n in names)),
        diagnostics=diags,
    )
    task = kind.check_atom(site)
    if task is None:
        return None
    _check_signature(atom, specs, site.label, diags)
    return _Atom(atom, site.resources, site.outputs, task)


def _posture_key(target, robot: str) -> tuple[str, ...]:
    return ("joints_deg", robot) if robot in target.robots else ("joints_deg",)


def check_posture(
    name: str,
    target: PostureTarget,
    spec: ResourceSpec | None,
    robot_name: str,
    world: World,
    diags: list[Diagnostic],
    use: Span | None,
    where: tuple[str | int, ...] | None = None,
) -> None:
    """A posture has one value per joint of the arm resource it is for (at its world key)."""
    if spec is None or not spec.joints:
        return
    try:
        values = target.joints(robot_name, name=name)
    except CbdslError as exc:
        where_key = use or world.span_of(*(where or ("targets", name, "joints_deg")))
        diags.extend(at_span(exc, where_key) if where_key else exc.diagnostics)
        return
    if len(values) == len(spec.joints):
        return
    loc = where or ("targets", name, *_posture_key(target, robot_name))
    span = world.span_of(*loc)
    at_use = f" (used at line {use.line})" if use is not None and span is not None else ""
    diags.append(
        _diag(
            f"{'.'.join(map(str, loc))}: posture {name!r} has {len(values)} joint values, but "
            f"robot {robot_name}'s arm has {len(spec.joints)} joints "
            f"({', '.join(spec.joints)}){at_use}",
            span or use,
            expected=(f"{len(spec.joints)} joint angles [deg]",),
        )
    )


def _start_diagnostics(ctx: BindingContext) -> list[Diagnostic]:
    """The world's start posture (by name or joint values) fits the robot's arm."""
    out: list[Diagnostic] = []
    manip = ctx.robot.description.resource_named("arm")
    joints = manip[1].joints if manip is not None else None
    if manip is None or not joints:
        return out
    spec = manip[1]
    start = ctx.world.start
    if start.joints_deg is not None and len(start.joints_deg) != len(joints):
        out.append(
            _diag(
                f"start.joints_deg: {len(start.joints_deg)} joint values, but robot "
                f"{ctx.robot_name}'s arm has {len(joints)} joints ({', '.join(joints)})",
                ctx.world.span_of("start", "joints_deg"),
                expected=(f"{len(joints)} joint angles [deg]",),
            )
        )
    posture = ctx.world.targets.get(start.posture or "")
    if isinstance(posture, PostureTarget):
        use = ctx.world.span_of("start", "posture")
        check_posture(start.posture or "", posture, spec, ctx.robot_name, ctx.world, out, use)
    return out


def _check_signature(atom: Controller, specs, label: str, diags: list[Diagnostic]) -> None:
    """σ/τ symbols must belong to the bound resources.

    The thesis itself writes a resource's sensor symbol in τ position (the gripper's
    ``θg/θg`` in 4.1.3.2, ``θi/θi`` in 4.1.3.1) and an actuator symbol in σ
    position (``θi, Xj`` in 5.2.2), so either of a bound resource's symbols is
    accepted on either side; a symbol of a resource the atom does not bind is not.
    """
    if atom.signature is None:
        return
    valid = tuple(dict.fromkeys(sym for s in specs for sym in _symbols(s)))
    for side, symbols in (("σ", atom.signature.sigma), ("τ", atom.signature.tau)):
        for sym in symbols:
            if sym.name not in valid:
                diags.append(
                    _diag(
                        f"{label}: {side} symbol {sym.name!r} belongs to no resource "
                        "this controller binds",
                        sym.span,
                        choices=valid,
                    )
                )


# --------------------------------------------------------------------------- warnings


def _structure_warnings(
    expr: Expr, atoms: dict[int, _Atom], diags: list[Diagnostic]
) -> list[_Atom]:
    """Warnings about one ◁/; tree; returns its atoms."""
    if isinstance(expr, Controller):
        a = atoms.get(id(expr))
        return [a] if a else []
    if isinstance(expr, Concurrent):
        groups = [_structure_warnings(m, atoms, diags) for m in expr.members]
        seen: set[str] = set()
        for group in groups:
            mine = frozenset().union(*(a.outputs for a in group)) if group else frozenset()
            shared = sorted(c for c in mine if c in seen)
            if shared:
                diags.append(
                    _diag(
                        f"concurrent controllers write the same actuators ({', '.join(shared)}); "
                        "their steps add",
                        expr.span,
                        Severity.WARNING,
                    )
                )
                break
            seen |= mine
        return [a for g in groups for a in g]
    if isinstance(expr, SubjectTo):
        dom = _structure_warnings(expr.dominant, atoms, diags)
        sub = _structure_warnings(expr.subordinate, atoms, diags)
        for s in sub:
            used = sum(d.task.dims for d in dom if d.task.coords & s.outputs)
            if used >= len(s.outputs):
                diags.append(
                    _diag(
                        f"{s.node.type.text}^<{','.join(s.resources)}> has no actuator dimensions "
                        f"left by its dominants ({used} task dimensions over its {len(s.outputs)} "
                        "outputs): in nullspace mode it can never move",
                        s.node.span,
                        Severity.WARNING,
                    )
                )
        return dom + sub
    return []


def _grid_warnings(ctx: BindingContext, atoms: list[_Atom], diags: list[Diagnostic]) -> None:
    for a in atoms:
        if a.task.grid is None:
            continue
        spec = ctx.robot.description.resources[a.task.grid]
        if spec.grid is None:
            continue
        cells = math.prod(spec.grid.cells)
        need = cells * BYTES_PER_CELL
        if need > GRID_BUDGET:
            diags.append(
                _diag(
                    f"the {a.task.grid} grid {'×'.join(map(str, spec.grid.cells))} needs about "
                    f"{need / 2**20:,.0f} MiB, over the {GRID_BUDGET / 2**20:,.0f} MiB budget",
                    a.node.span,
                    Severity.WARNING,
                )
            )


# --------------------------------------------------------------------------- the pass


def binding_diagnostics(policy: Policy) -> list[Diagnostic]:
    """Everything wrong with binding ``policy`` to its robot and world file (see module)."""
    return _binding_pass(policy)[0]


def _binding_pass(policy: Policy) -> tuple[list[Diagnostic], BindingContext | None]:
    """:func:`binding_diagnostics`, and the context they were found in (``None`` if none)."""
    ctx, diags = load_context(policy)
    if ctx is None:
        return diags, None
    for seq in _nested_sequences(ctx.main):
        diags.append(
            _diag(
                "a sequence (→, ⇌) cannot stand inside ◁ or ;: it would have no defined meaning",
                seq.span,
                hint="lift the sequence to the top level of main, or into its own step",
            )
        )
    atoms: dict[int, _Atom] = {}
    for node in _atoms(ctx.main):
        bound = _check_atom(node, ctx, diags)
        if bound is not None:
            atoms[id(node)] = bound
    for step in top_level_steps(ctx.main):
        _structure_warnings(step, atoms, diags)
    _grid_warnings(ctx, list(atoms.values()), diags)
    diags.extend(_start_diagnostics(ctx))
    # every definition's own atoms, so that one main does not use yet is checked too
    seen = {(d.message, d.span) for d in diags}
    for definition in policy.definitions:
        for d in _definition_diagnostics(ctx, definition):
            if (d.message, d.span) not in seen:
                seen.add((d.message, d.span))
                diags.append(d)
    return diags, ctx


def definition_diagnostics(policy: Policy, definition: Definition) -> list[Diagnostic]:
    """The binding checks of one definition's own atoms, whether or not main uses it.

    Resources, σ/τ, argument kinds and targets are checked as for main, except
    that an argument naming one of the definition's parameters is left to the
    call (it is only known there). Nothing is reported when the header is wrong
    (:func:`load_header` says why).
    """
    return definitions_diagnostics(policy, (definition,))


def definitions_diagnostics(
    policy: Policy, definitions: tuple[Definition, ...] | None = None
) -> list[Diagnostic]:
    """:func:`definition_diagnostics` of several definitions (default: all), the header
    loaded once."""
    header, diags = load_header(policy)
    options, option_diags = policy_options(policy)
    if header.robot is None or header.world is None or diags or option_diags:
        return []
    out: list[Diagnostic] = []
    for definition in policy.definitions if definitions is None else definitions:
        ctx = BindingContext(
            policy, header.robot_name, header.robot, header.world, definition.body, options
        )
        out.extend(_definition_diagnostics(ctx, definition))
    return out


def _definition_diagnostics(ctx: BindingContext, definition: Definition) -> list[Diagnostic]:
    params = {p.text for p in definition.params}
    found: list[Diagnostic] = []
    for node in _atoms(definition.body):
        _check_atom(node, ctx, found)
    taken = {
        v.span
        for node in _atoms(definition.body)
        for v in (*node.args, *(k.value for k in node.kwargs))
        if isinstance(v, Name) and v.text in params
    }
    kept = [d for d in found if d.span not in taken]
    return sorted(kept, key=lambda d: (d.span.line, d.span.column) if d.span else (0, 0))


def check_with_binding(policy: Policy) -> list[Diagnostic]:
    """The language's checks, then (when they found no error) the binding checks."""
    return check_context(policy)[0]


def check_context(policy: Policy) -> tuple[list[Diagnostic], BindingContext | None]:
    """:func:`check_with_binding`, and the context the binding checks read.

    The context (``None`` when the language's checks or the header failed) is
    what :func:`cbdsl.binding.binder.bind` binds, so robot and world files are
    read once for checking and binding.
    """
    diags = check_policy(policy)
    if errors_only(diags):
        return _distinct(diags), None
    found, ctx = _binding_pass(policy)
    return _distinct(diags + found), ctx


def _distinct(diags: list[Diagnostic]) -> list[Diagnostic]:
    """Each diagnostic once, in order: a definition used twice is checked once per use, and
    both uses report the same problem at the same place in the definition."""
    return list(dict.fromkeys(diags))
