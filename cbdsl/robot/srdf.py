"""A robot's SRDF: named joint postures (group states) and disabled collision pairs.

MoveIt's Semantic Robot Description Format sits beside a URDF; example-robot-data
ships one for many robots (``panda_description/srdf/panda.srdf``). cbdsl reads two
things from it:

* ``<group_state name="…" group="…">`` with ``<joint name="…" value="…"/>``: a
  posture. One that gives a value to every joint of the robot's arm resource
  becomes a posture target of that name, usable from any world
  (:func:`arm_postures`); a world's own target of the same name wins.
* ``<disable_collisions link1="…" link2="…" reason="…"/>``: pairs of links that
  never need checking against each other. cbdsl keeps them
  (:attr:`Srdf.disabled_collisions`), but has no link-against-link check to
  apply them to: an arm's capsules are checked against the world, the floor,
  the ceiling and the robot's base body, never against each other.

The file is read as the URDF is (:mod:`cbdsl.robot.urdf_tree`): expat, no DTD (so
no entities), errors at their line. Only joint names and values are taken, and a
value must be a finite number.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from cbdsl.errors import RobotFileError
from cbdsl.robot.xml_reader import RefusedError, read_xml
from cbdsl.source import Span

if TYPE_CHECKING:
    from cbdsl.robot.description import DescriptionFile

__all__ = [
    "DisabledPair",
    "GroupState",
    "Srdf",
    "arm_postures",
    "load_srdf",
    "read_srdf",
    "robot_srdf",
]

#: The most group states and disabled pairs an SRDF may hold.
MAX_ENTRIES = 10_000


@dataclass(frozen=True)
class GroupState:
    """One ``<group_state>``: its name, group, joint values (URDF units) and its line."""

    name: str
    group: str
    values: dict[str, float]
    line: int
    column: int


@dataclass(frozen=True)
class DisabledPair:
    """One ``<disable_collisions>``: two link names, the reason given, and its line."""

    link1: str
    link2: str
    reason: str
    line: int
    column: int


@dataclass
class Srdf:
    """What cbdsl takes from an SRDF file."""

    file: str
    group_states: dict[str, GroupState] = field(default_factory=dict)
    disabled_collisions: list[DisabledPair] = field(default_factory=list)

    def span_of(self, name: str) -> Span:
        """Where group state ``name`` is written."""
        state = self.group_states[name]
        return Span.point(state.line, state.column, file=self.file)

    def error(self, message: str, line: int, column: int = 1) -> RobotFileError:
        return RobotFileError(
            message, span=Span.point(line, column, file=self.file), file=self.file
        )


def read_srdf(text: str, file: str) -> Srdf:
    """The group states and disabled pairs of the SRDF ``text``; bad XML is a located error."""
    srdf = Srdf(file)
    depth = 0
    state: GroupState | None = None

    def start(name: str, attrs: dict[str, str], line: int, col: int) -> None:
        nonlocal depth, state
        if depth == 0 and name != "robot":
            raise RefusedError(f"an SRDF's root element is <robot>, not <{name}>", line, col)
        if len(srdf.group_states) + len(srdf.disabled_collisions) > MAX_ENTRIES:
            raise RefusedError(f"more than {MAX_ENTRIES:,} group states and pairs", line, col)
        if depth == 1 and name == "group_state":
            title = attrs.get("name")
            if not title:
                raise RefusedError("a <group_state> needs a name", line, col)
            if title in srdf.group_states:
                first = srdf.group_states[title].line
                raise RefusedError(
                    f"group state {title!r} is declared twice (first on line {first})", line, col
                )
            state = GroupState(title, attrs.get("group", ""), {}, line, col)
        elif depth == 2 and state is not None and name == "joint":
            joint, raw = attrs.get("name"), attrs.get("value")
            if not joint or raw is None:
                raise RefusedError("a group state's <joint> needs a name and a value", line, col)
            try:
                value = float(raw.split()[0]) if raw.split() else math.nan
            except ValueError:
                value = math.nan
            if not math.isfinite(value) or abs(value) > 1e3:
                raise RefusedError(
                    f"joint {joint!r}: value {raw!r} is not a finite joint position", line, col
                )
            state.values[joint] = value
        elif depth == 1 and name == "disable_collisions":
            a, b = attrs.get("link1"), attrs.get("link2")
            if not a or not b:
                raise RefusedError("<disable_collisions> needs link1 and link2", line, col)
            srdf.disabled_collisions.append(DisabledPair(a, b, attrs.get("reason", ""), line, col))
        depth += 1

    def end(name: str) -> None:
        nonlocal depth, state
        depth -= 1
        if depth == 1 and name == "group_state" and state is not None:
            srdf.group_states[state.name] = state
            state = None

    read_xml(text, "SRDF", "an SRDF", start, end, srdf.error)
    return srdf


def load_srdf(path: Path) -> Srdf:
    """Read and parse the SRDF at ``path`` (an ordinary file of at most 2 MiB)."""
    from cbdsl.datafile import read_data_text

    return read_srdf(read_data_text(path, "SRDF file"), str(path))


def arm_postures(srdf: Srdf, joints: Sequence[str]) -> dict[str, tuple[float, ...]]:
    """The group states that give every one of ``joints`` a value, in that order.

    Values are the SRDF's (radians for revolute joints); joints of other groups
    (a hand's fingers) are left out. A state that misses one of ``joints`` is
    another group's and is not an arm posture.
    """
    out: dict[str, tuple[float, ...]] = {}
    for name, state in srdf.group_states.items():
        if all(j in state.values for j in joints):
            out[name] = tuple(state.values[j] for j in joints)
    return out


def robot_srdf(robot: DescriptionFile) -> Srdf | None:
    """The SRDF a robot file names (``[model] srdf``), read; ``None`` when it names none."""
    from cbdsl.robot.description import resolve_srdf_path

    path = resolve_srdf_path(robot.description.model, robot.path)
    return None if path is None else load_srdf(path)
