"""The kinds of cases, each a function ``(rng, index) → Case`` over the shipped files."""

from __future__ import annotations

import json
import math
import random
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from fuzz.mutate import (
    EXTREMES,
    mutate_bytes,
    mutate_policy,
    mutate_toml,
    mutate_urdf,
    numeric_paths,
    set_path,
)
from fuzz.toml_writer import Raw, dumps

__all__ = ["Case", "KINDS", "ROOT", "about_content"]

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Case:
    """One input: files written into an empty folder, a command line run there, stdin."""

    kind: str
    index: int
    argv: tuple[str, ...]
    files: dict[str, bytes] = field(default_factory=dict)
    stdin: str = ""
    note: str = ""

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "index": self.index,
            "argv": list(self.argv),
            "note": self.note,
            "stdin": self.stdin,
            "files": {k: v.decode("latin-1") for k, v in self.files.items()},
        }


#: Kinds whose diagnostics are about a file's content, and so must point at a line.
about_content = frozenset({"world", "robot", "urdf", "scale", "policy"})


@cache
def _shipped(relative: str) -> bytes:
    return (ROOT / relative).read_bytes()


WORLDS = tuple(
    f"policies/worlds/{n}.toml"
    for n in ("experiment1", "experiment2", "experiment1_obstacle", "experiment1_disturbed", "open")
)
ROBOTS = ("robots/pioneer2_edubot.toml", "robots/so100_rover.toml", "robots/tiago.toml")
URDF = "robots/pioneer2_edubot.urdf"
POLICIES = tuple(
    f"policies/{n}.cb"
    for n in ("experiment1", "experiment2", "experiment1_obstacle", "fetch", "hierarchy")
)

_CHECK_WORLD = 'robot pioneer2_edubot\nworld "w.toml"\nmain = H^<Base>φ(B) ◁ H^<Manip>φ(line)\n'
_CHECK_WORLD2 = (
    'robot pioneer2_edubot\nworld "w.toml"\n'
    "main = H^<Base>φ(pickup) ◁ H^<Manip>φ(stow) ⇌ H^<Manip>φ(grasp) → G^<Gripper>φ(close)\n"
)
_CHECK_ROBOT = 'robot "r.toml"\nworld experiment2\nmain = H^<Base>φ(pickup) ◁ H^<Manip>φ(stow)\n'


def _world_case(rng: random.Random, index: int) -> Case:
    source = rng.choice(WORLDS)
    text = _shipped(source)
    if rng.random() < 0.4:
        data = mutate_bytes(text, rng)
    else:
        data = mutate_toml(text.decode(), rng).encode()
    policy = _CHECK_WORLD2 if "experiment2" in source else _CHECK_WORLD
    argv = rng.choice(
        (
            ("check", "p.cb"),
            ("check", "p.cb"),
            ("world", "show", "w.toml"),
            ("world", "show", "--json", "w.toml"),
        )
    )
    return Case("world", index, argv, {"w.toml": data, "p.cb": policy.encode()}, note=source)


def _robot_files(text: bytes, source: str) -> dict[str, bytes]:
    files = {"r.toml": text}
    if "pioneer2" in source:
        files["pioneer2_edubot.urdf"] = _shipped(URDF)
    return files


def _robot_case(rng: random.Random, index: int) -> Case:
    source = rng.choice(ROBOTS)
    text = _shipped(source)
    if rng.random() < 0.4:
        data = mutate_bytes(text, rng)
    else:
        data = mutate_toml(text.decode(), rng).encode()
    files = _robot_files(data, source)
    files["p.cb"] = _CHECK_ROBOT.encode()
    argv = ("robot", "show", "r.toml") if rng.random() < 0.25 else ("check", "p.cb")
    return Case("robot", index, argv, files, note=source)


def _urdf_case(rng: random.Random, index: int) -> Case:
    text = _shipped(URDF).decode()
    for _ in range(rng.choice((1, 1, 2))):
        text = mutate_urdf(text, rng)
    files = {"r.toml": _shipped(ROBOTS[0]), "pioneer2_edubot.urdf": text.encode()}
    return Case("urdf", index, ("robot", "show", "r.toml"), files, note="mutated URDF")


def _policy_case(rng: random.Random, index: int) -> Case:
    source = rng.choice(POLICIES)
    text = _shipped(source).decode()
    data = mutate_policy(text, rng) if rng.random() < 0.7 else None
    raw = data.encode() if data is not None else mutate_bytes(text.encode(), rng)
    argv = rng.choice((("check", "p.cb"), ("check", "p.cb"), ("fmt", "p.cb"), ("parse", "p.cb")))
    return Case("policy", index, argv, {"p.cb": raw}, note=source)


# -- scale attacks ---------------------------------------------------------------------


@cache
def _sweep() -> tuple[tuple[str, tuple, int], ...]:
    """Every numeric key of a world and a robot file × every extreme value."""
    out = []
    for source in (WORLDS[1], ROBOTS[0]):
        doc = tomllib.loads(_shipped(source).decode())
        for path in numeric_paths(doc):
            for k in range(len(EXTREMES)):
                out.append((source, path, k))
    return tuple(out)


def _circle(n: int, rng: random.Random, centre=(5.0, 5.0), radius=1.5) -> list[list[float]]:
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        r = radius * (1 + 0.1 * rng.random())
        pts.append([round(centre[0] + r * math.cos(t), 9), round(centre[1] + r * math.sin(t), 9)])
    return pts


def _scale_world(rng: random.Random) -> tuple[bytes, str]:
    doc = tomllib.loads(_shipped(WORLDS[0]).decode())
    attack = rng.randrange(9)
    obstacles = doc.setdefault("obstacles", {})
    if attack == 0:
        n = rng.choice((1000, 5000, 9999, 10_000, 10_001, 20_000, 100_000))
        obstacles["blob"] = {"polygon": _circle(n, rng), "z": [0.0, 1.0]}
        note = f"polygon of {n} vertices"
    elif attack == 1:
        n = rng.choice((999, 1000, 1001, 5000))
        for i in range(n):
            x, y = 0.5 + (i % 70) * 0.13, 5.0 + (i // 70) * 0.13
            obstacles[f"o{i}"] = {"box": [[x, y], [x + 0.05, y + 0.05]], "z": [0.0, 0.3]}
        note = f"{n} obstacles"
    elif attack == 2:
        for i in range(rng.choice((11, 20))):
            obstacles[f"p{i}"] = {
                "polygon": _circle(9_000, rng, (1 + i * 0.4, 8), 0.15),
                "z": [0, 1],
            }
        note = "many large polygons"
    elif attack == 3:
        depth = rng.choice((32, 33, 100, 5000))
        doc["deep"] = Raw("[" * depth + "]" * depth)
        note = f"nesting {depth}"
    elif attack == 4:
        digits = rng.choice((100, 101, 4300, 4301, 100_000))
        doc["start"]["gripper"] = Raw("1" * digits)
        note = f"{digits} digits"
    elif attack == 5:
        doc["description"] = "#" * rng.choice((2 * 1024**2 - 4096, 2 * 1024**2 + 10))
        note = "big file"
    elif attack == 6:
        doc["targets"]["line"]["tolerance"] = rng.choice((1e300, 1e9, 10.0, 10.5, Raw("inf")))
        note = "tolerance"
    elif attack == 7:
        keys = ".".join(["a"] * rng.choice((40, 3000)))
        return (dumps(doc) + f"\n{keys} = 1\n").encode(), "dotted depth"
    else:
        doc["start"]["joints_deg"] = [0.0] * rng.choice((1, 4, 5, 64, 65, 10_000))
        note = "start joints"
    return dumps(doc).encode(), note


def _scale_robot(rng: random.Random) -> tuple[bytes, str]:
    doc = tomllib.loads(_shipped(ROBOTS[0]).decode())
    attack = rng.randrange(5)
    if attack == 0:
        cells = rng.choice(([5000, 5000], [2048, 2048], [2049, 2048], [10**31, 10**31], [2, 2]))
        doc["resources"]["Base"]["grid"] = {"cells": cells}
        note = f"base grid {cells}"
    elif attack == 1:
        cells = rng.choice(([64] * 5, [256] * 5, [10**12] * 5, [65_536] * 5))
        doc["resources"]["Manip"]["grid"] = {"cells": cells}
        note = f"arm grid {cells}"
    elif attack == 2:
        key = rng.choice(
            ("mass", "max_linear_velocity", "max_angular_velocity", "footprint_radius")
        )
        doc["base"][key] = rng.choice((1e80, 1e308, 1e6, 0.0, -1.0, Raw("nan")))
        note = f"base {key}"
    elif attack == 3:
        n = rng.choice((3, 999, 1000, 1001, 20_000))
        doc["base"].pop("footprint_radius", None)
        doc["base"]["footprint"] = [[p[0] - 5, p[1] - 5] for p in _circle(n, rng, radius=0.2)]
        note = f"footprint of {n} vertices"
    else:
        doc["resources"]["Manip"]["neutral"] = [0.5] * rng.choice((4, 6))
        note = "neutral length"
    return dumps(doc).encode(), note


def _scale_case(rng: random.Random, index: int) -> Case:
    sweep = _sweep()
    if index < len(sweep) and rng.random() < 0.6:
        source, path, k = sweep[rng.randrange(len(sweep))]
        doc = tomllib.loads(_shipped(source).decode())
        set_path(doc, path, EXTREMES[k])
        data = dumps(doc).encode()
        note = f"{source} {'.'.join(map(str, path))} = {str(EXTREMES[k])[:40]}"
        if source in ROBOTS:
            files = _robot_files(data, source)
            files["p.cb"] = _CHECK_ROBOT.encode()
            argv = ("robot", "show", "r.toml") if rng.random() < 0.3 else ("check", "p.cb")
            return Case("scale", index, argv, files, note=note)
        return Case(
            "scale",
            index,
            ("check", "p.cb"),
            {"w.toml": data, "p.cb": _CHECK_WORLD2.encode()},
            note=note,
        )
    if rng.random() < 0.5:
        data, note = _scale_world(rng)
        return Case(
            "scale",
            index,
            ("check", "p.cb"),
            {"w.toml": data, "p.cb": _CHECK_WORLD.encode()},
            note=note,
        )
    data, note = _scale_robot(rng)
    files = _robot_files(data, ROBOTS[0])
    files["p.cb"] = _CHECK_ROBOT.encode()
    argv = ("check", "p.cb") if rng.random() < 0.7 else ("robot", "show", "r.toml")
    return Case("scale", index, argv, files, note=note)


# -- the REPL and the command line -------------------------------------------------------

_REPL_LINES = (
    "main = H^<Base>φ(B",
    "main = H^<Base>φ(B) ◁ H^<Manip>φ(line)",
    "  ⇌ H^<Base>φ(A)",
    "→ G^<Gripper>φ(close)",
    "@ {timeout = 3}",
    "move(to) = H^<Base>φ(to)",
    "move(B)",
    "(((((((",
    ")))",
    "option timeout = 1e400",
    "option retries = " + "9" * 5000,
    "robot tiago",
    "world experiment2",
    "world /dev/zero",
    ":show",
    ":check",
    ":undo",
    ":reset",
    ":drop main",
    ":tree",
    ":expand",
    ":resources",
    ":targets",
    ":load /bin/ls",
    ":load fifo",
    ":load /dev/zero",
    ":load /proc/self/environ",
    ":load .",
    ":load p.cb",
    ":save out.cb",
    ":fmt",
    ":ascii on",
    ":nonsense",
    "# a comment",
    "",
    "\x00\x1b[31m",
)


def _repl_case(rng: random.Random, index: int) -> Case:
    lines = [rng.choice(_REPL_LINES) for _ in range(rng.randint(1, 12))]
    if rng.random() < 0.3:
        lines = [mutate_policy(line, rng) for line in lines]
    lines.append(":quit")
    lines.append("main = H^<Base>φ(A)")  # never reached
    argv: tuple[str, ...] = ("repl",)
    files = {"p.cb": _shipped(POLICIES[0])}
    if rng.random() < 0.3:
        files["my robot.toml"] = _shipped(ROBOTS[0])
        files["pioneer2_edubot.urdf"] = _shipped(URDF)
        argv = ("repl", "--robot", "my robot.toml", "--world", "experiment1")
    return Case("repl", index, argv, files, stdin="\n".join(lines) + "\n", note="repl script")


_GARBAGE = (
    "", "-", "--", "nan", "inf", "-inf", "1e400", "-1", "0", "9" * 500, "/dev/zero", "/dev/null",
    "/proc/self/environ", "fifo", ".", "..", "/", "p.cb", "w.toml", "~", "\x00", "é", "--json",
    "--help", "-h", "--ascii", "x" * 10_000, "experiment1", "pioneer2_edubot", "tiago",
)  # fmt: skip

_COMMANDS = (
    ("check", "p.cb"),
    ("check", "--expr", "H^<Base>φ(B)"),
    ("fmt", "p.cb"),
    ("fmt", "--check", "p.cb"),
    ("parse", "p.cb", "--json"),
    ("parse", "--expr", "H^<Base>φ ◁ H^<Manip>φ"),
    ("world", "show", "experiment1"),
    ("world", "show", "w.toml", "--base-height", "0.2"),
    ("world", "list"),
    ("robots",),
    ("robots", "--json"),
    ("robot", "show", "pioneer2_edubot"),
    ("kin", "pioneer2_edubot", "--q", "90", "90", "135", "90", "90", "--degrees"),
    ("kin", "pioneer2_edubot", "--base", "0", "0", "0", "--frame", "ee", "--json"),
)


def _cli_case(rng: random.Random, index: int) -> Case:
    argv = list(rng.choice(_COMMANDS))
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(3)
        at = rng.randrange(len(argv) + 1)
        if op == 0 and len(argv) > 1:
            argv[rng.randrange(1, len(argv))] = rng.choice(_GARBAGE)
        elif op == 1:
            argv.insert(at, rng.choice(_GARBAGE))
        elif len(argv) > 1:
            del argv[rng.randrange(1, len(argv))]
    files = {"p.cb": _shipped(POLICIES[0]), "w.toml": _shipped(WORLDS[0])}
    return Case("cli", index, tuple(argv), files, note="argv abuse")


#: Every kind, by name.
KINDS: dict[str, Callable[[random.Random, int], Case]] = {
    "world": _world_case,
    "robot": _robot_case,
    "urdf": _urdf_case,
    "policy": _policy_case,
    "scale": _scale_case,
    "repl": _repl_case,
    "cli": _cli_case,
}


def case(seed: int, kind: str, index: int) -> Case:
    """Case ``index`` of ``kind`` under ``seed``: the same inputs on every machine."""
    rng = random.Random(json.dumps([seed, kind, index]))
    return KINDS[kind](rng, index)
