"""A URDF's kinematic tree, read and checked before Pinocchio sees the file.

Pinocchio's URDF parser trusts its input: a joint loop (a link that is its own
ancestor) or a link with two parents crashes the process. :func:`read_tree`
reads the XML with expat (no DTD, so no entities, internal or external) and
keeps, with their lines, the links, the joints with their parent and child
links, and the mesh file names; :func:`check_tree` then refuses, at the line of
the offending element, a duplicate name, a joint naming an unknown link, a child
with two parents, a loop and a second root. :func:`check_meshes` keeps every
mesh path (``package://PKG/…``, relative or absolute) inside the robot's data
folder, although only the kinematics are ever loaded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from cbdsl.errors import RobotFileError
from cbdsl.robot.xml_reader import RefusedError, read_xml
from cbdsl.source import Span

__all__ = ["UrdfJoint", "UrdfTree", "check_meshes", "check_tree", "read_tree", "resolve_mesh"]


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>``: its name, parent and child link names, and the line it starts on."""

    name: str
    parent: str | None
    child: str | None
    line: int
    column: int


@dataclass
class UrdfTree:
    """What the checks need of a URDF: links and meshes with their lines, and the joints."""

    file: str
    links: dict[str, tuple[int, int]] = field(default_factory=dict)
    joints: list[UrdfJoint] = field(default_factory=list)
    meshes: list[tuple[str, int, int]] = field(default_factory=list)

    def error(self, message: str, line: int, column: int = 1) -> RobotFileError:
        """A :class:`RobotFileError` at ``line`` of the URDF file."""
        return RobotFileError(
            message, span=Span.point(line, column, file=self.file), file=self.file
        )


def read_tree(text: str, file: str) -> UrdfTree:
    """The links, joints and meshes of the URDF ``text``; malformed XML is a located error."""
    tree = UrdfTree(file)
    stack: list[str] = []
    joint: dict[str, str | int | None] | None = None

    def start(name: str, attrs: dict[str, str], line: int, col: int) -> None:
        nonlocal joint
        if not stack and name != "robot":
            raise RefusedError(f"a URDF's root element is <robot>, not <{name}>", line, col)
        if len(stack) == 1 and name == "link":
            link = attrs.get("name")
            if not link:
                raise RefusedError("a <link> needs a name", line, col)
            if link in tree.links:
                first = tree.links[link][0]
                raise RefusedError(
                    f"link {link!r} is declared twice (first on line {first})", line, col
                )
            tree.links[link] = (line, col)
        elif len(stack) == 1 and name == "joint":
            joint = {"name": attrs.get("name") or "", "parent": None, "child": None}
            joint["line"], joint["column"] = line, col
        elif joint is not None and len(stack) == 2 and name in ("parent", "child"):
            joint[name] = attrs.get("link")
        elif name == "mesh" and "filename" in attrs:
            tree.meshes.append((attrs["filename"], line, col))
        stack.append(name)

    def end(name: str) -> None:
        nonlocal joint
        stack.pop()
        if len(stack) == 1 and name == "joint" and joint is not None:
            tree.joints.append(
                UrdfJoint(
                    str(joint["name"]),
                    joint["parent"],  # type: ignore[arg-type]
                    joint["child"],  # type: ignore[arg-type]
                    int(joint["line"]),  # type: ignore[arg-type]
                    int(joint["column"]),  # type: ignore[arg-type]
                )
            )
            joint = None

    read_xml(text, "URDF", "a URDF", start, end, tree.error)
    if not stack and not tree.links and not tree.joints and "<robot" not in text:
        raise tree.error("URDF: no <robot> element", 1)
    return tree


def check_tree(tree: UrdfTree) -> None:
    """Refuse a URDF whose joints do not form one tree (see the module docstring)."""
    parent_of: dict[str, UrdfJoint] = {}
    names: dict[str, int] = {}
    for j in tree.joints:
        if not j.name:
            raise tree.error("URDF: a <joint> needs a name", j.line, j.column)
        if j.name in names:
            raise tree.error(
                f"URDF: joint {j.name!r} is declared twice (first on line {names[j.name]})",
                j.line,
                j.column,
            )
        names[j.name] = j.line
        for role, link in (("parent", j.parent), ("child", j.child)):
            if not link:
                raise tree.error(
                    f'URDF: joint {j.name!r} needs <{role} link="…"/>', j.line, j.column
                )
            if link not in tree.links:
                raise tree.error(
                    f"URDF: joint {j.name!r} names the {role} link {link!r}, which is not declared",
                    j.line,
                    j.column,
                )
        assert j.child is not None
        if j.child in parent_of:
            other = parent_of[j.child]
            raise tree.error(
                f"URDF: link {j.child!r} has two parents: joint {other.name!r} (line "
                f"{other.line}) and joint {j.name!r}; the joints must form a tree",
                j.line,
                j.column,
            )
        parent_of[j.child] = j
    _check_loops(tree, parent_of)
    roots = [link for link in tree.links if link not in parent_of]
    if not tree.links:
        raise tree.error("URDF: the robot has no <link>", 1)
    if len(roots) > 1:
        line, col = tree.links[roots[1]]
        raise tree.error(
            f"URDF: links {roots[0]!r} and {roots[1]!r} both have no parent joint; a URDF "
            "is one tree with one root link",
            line,
            col,
        )


def _check_loops(tree: UrdfTree, parent_of: dict[str, UrdfJoint]) -> None:
    done: set[str] = set()
    for start in tree.links:
        path: list[str] = []
        on_path: set[str] = set()
        link: str | None = start
        while link is not None and link not in done:
            if link in on_path:
                loop = path[path.index(link) :]
                joint = max((parent_of[x] for x in loop), key=lambda j: j.line)
                order = list(reversed(loop))
                chain = " → ".join((*order, order[0]))
                raise tree.error(
                    f"URDF: the joints form a loop: link {link!r} is its own ancestor "
                    f"({chain}); the joints must form a tree",
                    joint.line,
                    joint.column,
                )
            path.append(link)
            on_path.add(link)
            j = parent_of.get(link)
            link = j.parent if j is not None else None
        done.update(path)


def resolve_mesh(filename: str, urdf: Path, data_folder: Path, packages: Path) -> Path | None:
    """Where a mesh file name points, or ``None`` when it leaves ``data_folder``.

    ``package://PKG/REST`` is ``packages/PKG/REST``; a relative name is relative
    to the URDF's folder; ``file://`` and absolute names are taken as they are.
    """
    root = data_folder.resolve()
    if filename.startswith("package://"):
        target = packages / filename[len("package://") :]
    elif filename.startswith("file://"):
        target = Path(filename[len("file://") :])
    else:
        target = Path(filename) if Path(filename).is_absolute() else urdf.parent / filename
    resolved = target.resolve()
    return resolved if resolved.is_relative_to(root) else None


def check_meshes(tree: UrdfTree, urdf: Path, data_folder: Path, packages: Path) -> None:
    """Refuse a mesh path that leads out of the robot's data folder (at its line)."""
    for filename, line, col in tree.meshes:
        if resolve_mesh(filename, urdf, data_folder, packages) is None:
            raise tree.error(
                f"URDF: mesh {filename!r} lies outside the robot's data folder "
                f"{data_folder.resolve()}",
                line,
                col,
            )
