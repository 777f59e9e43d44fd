"""The REPL's ``:`` commands: look at the session, check it, run it, load and save it.

Each command is a function ``(session, args) -> Reply`` in :data:`COMMANDS`,
with a one-line usage and help text (``:help`` prints them). Arguments are split
as a shell would (``shlex``); ``:run`` takes ``cbdsl run``'s options.
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from cbdsl.errors import CbdslError, CbdslIOError, UsageError, words
from cbdsl.repl.buffer import Buffer, Entry
from cbdsl.repl.lines import REPL_FILE, Reply, statement_key

if TYPE_CHECKING:
    from cbdsl.repl.session import ReplSession
    from cbdsl.robot.description import DescriptionFile
    from cbdsl.syntax.ast import Expr, Policy
    from cbdsl.world.world import World

__all__ = ["COMMANDS", "Command", "command_names", "run_command"]


@dataclass(frozen=True)
class Command:
    """One ``:name``: its usage line, help text and what it does."""

    name: str
    usage: str
    help: str
    run: Callable[[ReplSession, list[str]], Reply]


def _no_args(name: str, args: list[str]) -> None:
    if args:
        raise UsageError(f":{name} takes no arguments (got {' '.join(args)!r})")


# ------------------------------------------------------------------ looking


def _help(session: ReplSession, args: list[str]) -> Reply:
    if args:
        cmd = _find(args[0].lstrip(":"))
        return Reply(f"{cmd.usage}\n  {cmd.help}")
    lines = [
        "Type a composition (it becomes main), a statement (robot, world, option,",
        "a definition such as move(to) = H^<Base>φ(to) ◁ H^<Manip>φ, or main = …),",
        "or a command. A line ending in an operator or inside brackets goes on.",
        "",
        *(_help_line(c) for c in COMMANDS.values()),
    ]
    return Reply("\n".join(lines))


def _help_line(c: Command, width: int = 22) -> str:
    if len(c.usage) > width:
        return f"  {c.usage}\n  {'':<{width}}  {c.help}"
    return f"  {c.usage:<{width}}  {c.help}"


def _show(session: ReplSession, args: list[str]) -> Reply:
    _no_args("show", args)
    lines = session.buffer.text().splitlines()
    return Reply("\n".join(f"{i:>3}  {line}" for i, line in enumerate(lines, 1)))


def _fmt(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.syntax import format_policy

    ascii = _flag(args, "--ascii") or session.ascii
    _no_args("fmt", args)
    return Reply(format_policy(session.policy(), ascii=ascii).rstrip("\n"))


def _main_of(session: ReplSession) -> tuple[Policy, Expr]:
    from cbdsl.syntax.ast import MainDecl

    if not session.buffer.has_main:
        raise UsageError("the session has no main yet: type a composition first")
    policy = session.policy()
    return policy, next(s for s in policy.statements if isinstance(s, MainDecl)).body


def _tree(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.syntax.outline import outline_expression

    _no_args("tree", args)
    _, main = _main_of(session)
    return Reply(outline_expression(main, ascii=session.ascii).rstrip("\n"))


def _expand(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.syntax import expand, format_expression

    _no_args("expand", args)
    policy, _ = _main_of(session)
    return Reply(format_expression(expand(policy), ascii=session.ascii))


def _check(session: ReplSession, args: list[str]) -> Reply:
    _no_args("check", args)
    shown = session.problems()
    if not session.buffer.has_main:
        shown = "\n".join(t for t in (shown, "note: no main yet; binding is checked with one") if t)
    return Reply(shown or "ok: the session checks and binds", ok=not _has_errors(session))


def _has_errors(session: ReplSession) -> bool:
    from cbdsl.errors import Severity

    return any(d.severity is Severity.ERROR for d in session.diagnostics())


def _header(session: ReplSession) -> tuple[DescriptionFile, World]:
    """The session's robot file and world; raises the header's errors."""
    from cbdsl.binding.checks import load_header

    header, diags = load_header(session.policy())
    if diags:
        raise CbdslError.from_diagnostics(diags)
    # a session names both (neither can be dropped), and without errors both loaded
    assert header.robot is not None and header.world is not None
    return header.robot, header.world


def _resources(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.binding.checks import DEFAULT_SYMBOLS

    _no_args("resources", args)
    robot = _header(session)[0].description
    lines = [f"robot {robot.name}" + (f": {robot.title}" if robot.title else "")]
    for name, spec in robot.resources.items():
        sensor, actuator = DEFAULT_SYMBOLS[spec.kind]
        aliases = f" (also {', '.join(spec.aliases)})" if spec.aliases else ""
        grid = f", grid {' × '.join(map(str, spec.grid.cells))}" if spec.grid else ""
        lines.append(
            f"  {name}{aliases}: {spec.kind}, σ {spec.sensor or sensor}, "
            f"τ {spec.actuator or actuator}{grid}"
        )
    return Reply("\n".join(lines))


def _targets(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.world.describe import describe_world

    _no_args("world", args)
    robot, world = _header(session)
    base = robot.description.base
    return Reply(describe_world(world, base.height if base else 0.0))


def _robots(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.robot.catalog import robot_names

    _no_args("robots", args)
    return Reply("robots: " + ", ".join(robot_names()))


def _worlds(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.world.load import shipped_worlds

    _no_args("worlds", args)
    return Reply("worlds: " + ", ".join(shipped_worlds()))


def _controllers(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.syntax.registry import controller_type, controller_type_names

    _no_args("controllers", args)
    lines = []
    for name in controller_type_names():
        try:
            t = controller_type(name)
        except CbdslError as exc:  # an installed type that cannot be loaded
            lines.append(f"  {name}  ({exc.diagnostics[0].message})")
            continue
        if t is not None:
            lines.append(f"  {name}  {t.description} ({t.resource_count()})")
    return Reply("controller types:\n" + "\n".join(lines))


# ------------------------------------------------------------------ changing


def _undo(session: ReplSession, args: list[str]) -> Reply:
    _no_args("undo", args)
    if not session.history:
        return Reply("nothing to undo", ok=False)
    session.buffer = session.history.pop()
    return Reply("undone")


def _reset(session: ReplSession, args: list[str]) -> Reply:
    _no_args("reset", args)
    robot, world = (session.header(k).split(None, 1)[1] for k in ("robot", "world"))
    session.commit(Buffer.start(robot, world))
    return Reply(f"a fresh session on {robot} in {world}")


def _drop(session: ReplSession, args: list[str]) -> Reply:
    if len(args) != 1:
        raise UsageError(":drop takes one name: a definition, an option or main")
    name = args[0]
    keys = [k for k in (f"def:{name}", f"option:{name}", name) if session.buffer.get(k)]
    if not keys or keys[0] in ("robot", "world"):
        choices = [*session.buffer.keys("def"), *session.buffer.keys("option")]
        choices += ["main"] * session.buffer.has_main
        raise UsageError(
            f"the session sets nothing called {name!r}"
            + (f"; it has: {words(choices, 'and')}" if choices else "")
        )
    session.commit(session.buffer.without(keys[0]))
    found = session.problems()
    return Reply("\n".join(t for t in (f"dropped {name}", found) if t))


def _ascii(session: ReplSession, args: list[str]) -> Reply:
    if args not in (["on"], ["off"]):
        raise UsageError(":ascii takes on or off")
    session.ascii = args[0] == "on"
    return Reply(f"compositions are echoed in {'ASCII' if session.ascii else 'Unicode'}")


def _load(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.source import offsets, read_source
    from cbdsl.syntax import parse_policy

    if len(args) != 1:
        raise UsageError(":load takes one policy file")
    path = Path(args[0])
    text = read_source(path)
    policy = parse_policy(text, file=str(path))
    buffer = Buffer()
    for stmt in policy.statements:
        start, end = offsets(text, stmt.span)
        source = text[start:end]
        buffer = buffer.with_entry(Entry(statement_key(source) or "main", source))
    session.commit(buffer)
    found = session.problems()
    return Reply("\n".join(t for t in (f"loaded {path}", found) if t))


def _save(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.syntax import format_policy

    ascii = _flag(args, "--ascii")
    if len(args) != 1:
        raise UsageError(":save takes one file name (and --ascii)")
    text = format_policy(session.policy(), ascii=ascii)
    try:
        Path(args[0]).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise CbdslIOError(f"cannot write {args[0]}: {exc.strerror or exc}") from None
    return Reply(f"wrote {args[0]}")


def _quit(session: ReplSession, args: list[str]) -> Reply:
    return Reply(quit=True)


# ------------------------------------------------------------------ running


class _ArgParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f":run: {message}")


def _run_parser() -> argparse.ArgumentParser:
    p = _ArgParser(prog=":run", add_help=False)
    p.add_argument("--backend", choices=("pymunk", "kinematic"), default="pymunk")
    p.add_argument("--subject-to", choices=("projection", "search", "nullspace"), default=None)
    p.add_argument("--max-time", type=float, default=60.0)
    p.add_argument("--period", type=float, default=0.05)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None)
    p.add_argument("--force", action="store_true")
    p.add_argument("--plot", default=None)
    return p


def _run(session: ReplSession, args: list[str]) -> Reply:
    from cbdsl.binding.binder import bind
    from cbdsl.composition.tree import Mode
    from cbdsl.running import run_bound, summary_lines
    from cbdsl.running.destinations import claim_out_dir, plot_destination
    from cbdsl.running.settings import settings_from_options

    opts = _run_parser().parse_args(args)
    settings = settings_from_options(
        backend=opts.backend,
        seed=opts.seed,
        max_time=opts.max_time,
        period=opts.period,
        realtime=False,
    )
    folder = claim_out_dir(opts.out, force=opts.force) if opts.out is not None else None
    plot = plot_destination(opts.plot) if opts.plot is not None else None
    policy, _ = _main_of(session)
    if _has_errors(session):
        return Reply(session.problems() + "\nnot run: fix the errors first", ok=False)
    bound = bind(policy, mode=Mode(opts.subject_to) if opts.subject_to else None)
    result = run_bound(bound, settings, label="main", out=folder)
    lines = [
        f"  {e.time:7.2f} s  {e.kind}"
        + (f" (step {e.step + 1})" if e.step is not None else "")
        + (f": {e.detail}" if e.detail else "")
        for e in result.events
    ]
    lines += summary_lines(result.summary)
    if folder is not None:
        lines.append(f"files: {folder}")
    if plot is not None:
        result.plot(plot, title=f"session on {bound.robot}")
        lines.append(f"plot: {plot}")
    return Reply("\n".join(lines), ok=result.outcome == "converged")


# ------------------------------------------------------------------ the table


def _flag(args: list[str], flag: str) -> bool:
    """Whether ``flag`` is among ``args``, taking it out of them."""
    if flag in args:
        args.remove(flag)
        return True
    return False


COMMANDS: dict[str, Command] = {
    c.name: c
    for c in (
        Command("help", ":help [COMMAND]", "this list, or one command's help", _help),
        Command("show", ":show", "the session as a policy file, with line numbers", _show),
        Command("fmt", ":fmt [--ascii]", "the session in canonical form", _fmt),
        Command("tree", ":tree", "main as a tree, one node a line", _tree),
        Command("expand", ":expand", "main with its definitions inlined", _expand),
        Command("check", ":check", "every problem and warning in the session", _check),
        Command(
            "resources", ":resources", "the robot's resources (what ^<…> may name)", _resources
        ),
        Command("world", ":world", "the world: obstacles, targets (what (…) may name)", _targets),
        Command("robots", ":robots", "the robots there are (for robot NAME)", _robots),
        Command("worlds", ":worlds", "the worlds there are (for world NAME)", _worlds),
        Command("controllers", ":controllers", "the controller types", _controllers),
        Command(
            "run",
            ":run [--max-time S] [--period S] [--backend B] [--subject-to M] [--seed N]"
            " [--out D [--force]] [--plot F]",
            "bind main and run it on the simulator; prints its events and summary",
            _run,
        ),
        Command("undo", ":undo", "take the last change back", _undo),
        Command("drop", ":drop NAME", "remove a definition, an option or main", _drop),
        Command("reset", ":reset", "start again on the same robot and world", _reset),
        Command("ascii", ":ascii on|off", "echo compositions in ASCII (<| -> <-> phi)", _ascii),
        Command("load", ":load FILE", "replace the session by a policy file", _load),
        Command("save", ":save FILE [--ascii]", "write the session as a policy file", _save),
        Command("quit", ":quit", "leave (also :q, or end of input)", _quit),
    )
}
_ALIASES = {"q": "quit", "exit": "quit", "h": "help", "?": "help"}


def command_names() -> tuple[str, ...]:
    """Every ``:name`` the REPL accepts, aliases included."""
    return tuple(sorted([*COMMANDS, *_ALIASES]))


def _find(name: str) -> Command:
    cmd = COMMANDS.get(_ALIASES.get(name, name))
    if cmd is None:
        raise UsageError(
            f"unknown command ':{name}'",
            choices=tuple(f":{n}" for n in COMMANDS),
        )
    return cmd


def run_command(session: ReplSession, text: str) -> Reply:
    """Run one ``:command args…`` line; user errors come back as a failed Reply."""
    try:
        words_ = shlex.split(text[1:])
    except ValueError as exc:
        return Reply(f"error: {exc}", ok=False)
    if not words_:
        return _help(session, [])
    try:
        return _find(words_[0]).run(session, words_[1:])
    except CbdslError as exc:
        return Reply(exc.render({REPL_FILE: session.buffer.text()}), ok=False)
