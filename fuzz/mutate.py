"""Mutations: byte-level (any file), structural (TOML documents, URDF joint trees) and
token-level (policies). Each takes a seeded :class:`random.Random`."""

from __future__ import annotations

import copy
import random
import re
import tomllib
from typing import Any

from fuzz.toml_writer import Raw, dumps

__all__ = [
    "EXTREMES",
    "mutate_bytes",
    "mutate_policy",
    "mutate_toml",
    "mutate_urdf",
    "numeric_paths",
    "set_path",
]

#: Values a number in a data file is replaced with: the scale attacks on one key.
EXTREMES: tuple[Any, ...] = (
    Raw("nan"),
    Raw("inf"),
    Raw("-inf"),
    Raw("+nan"),
    1e308,
    -1e308,
    5e-324,
    0,
    0.0,
    -0.0,
    -1,
    -1e-9,
    2**63,
    -(2**63),
    Raw("9" * 99),
    Raw("9" * 101),
    Raw("1" + "0" * 4400),
    Raw("1e400"),
    Raw("0x" + "f" * 120),
    1e62,
    10**62,
    "",
    "x" * 5000,
    True,
    [],
    [1e308, 1e308],
    Raw("[" * 40 + "1" + "]" * 40),
    Raw("[" * 3000 + "]" * 3000),
    {"a": 1},
)

_INSERTS = (b"\x00", b"\xff", b"[", b"]", b"{", b"}", b"=", b'"', b"'", b"\n", b"#", b".", b"\\")


def mutate_bytes(data: bytes, rng: random.Random, rounds: int | None = None) -> bytes:
    """Flip, insert, delete, duplicate or splice bytes, ``rounds`` times (1–8 by default)."""
    buf = bytearray(data)
    for _ in range(rounds or rng.randint(1, 8)):
        op = rng.randrange(6)
        at = rng.randrange(len(buf) + 1) if buf else 0
        if op == 0 and buf:
            i = min(at, len(buf) - 1)
            buf[i] ^= 1 << rng.randrange(8)
        elif op == 1:
            buf[at:at] = rng.choice(_INSERTS) * rng.choice((1, 1, 2, 50))
        elif op == 2 and buf:
            del buf[at : at + rng.randint(1, 64)]
        elif op == 3 and buf:
            chunk = bytes(buf[at : at + rng.randint(1, 200)])
            buf[at:at] = chunk * rng.randint(1, 4)
        elif op == 4:
            buf[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
        elif op == 5 and buf:
            del buf[at:]  # truncate
    return bytes(buf)


def numeric_paths(doc: Any, path: tuple = ()) -> list[tuple]:
    """Every path to a number (int or float, not bool) in a parsed TOML document."""
    out: list[tuple] = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += numeric_paths(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += numeric_paths(v, (*path, i))
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        out.append(path)
    return out


def _all_paths(doc: Any, path: tuple = ()) -> list[tuple]:
    out: list[tuple] = [path] if path else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _all_paths(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _all_paths(v, (*path, i))
    return out


def set_path(doc: Any, path: tuple, value: Any) -> None:
    """Replace the value at ``path`` (which exists) in ``doc``."""
    for p in path[:-1]:
        doc = doc[p]
    doc[path[-1]] = value


def _typo(key: str, rng: random.Random) -> str:
    if len(key) < 2:
        return key + "x"
    i = rng.randrange(len(key) - 1)
    return key[:i] + key[i + 1] + key[i] + key[i + 2 :]


def mutate_toml(text: str, rng: random.Random) -> str:
    """A structural mutation of a TOML document: a value made extreme or of the wrong
    type, a key deleted, misspelt or added, a list shortened or lengthened."""
    doc = tomllib.loads(text)
    doc = copy.deepcopy(doc)
    for _ in range(rng.randint(1, 3)):
        paths = _all_paths(doc)
        if not paths:
            break
        op = rng.randrange(7)
        numbers = numeric_paths(doc)
        if op <= 2 and numbers:
            set_path(doc, rng.choice(numbers), rng.choice(EXTREMES))
            continue
        path = rng.choice(paths)
        parent: Any = doc
        for p in path[:-1]:
            parent = parent[p]
        last = path[-1]
        if op == 3:  # delete the key or element
            del parent[last]
        elif op == 4 and isinstance(parent, dict) and isinstance(last, str):
            parent[_typo(last, rng)] = parent.pop(last)  # misspelt: an unknown key
        elif op == 5 and isinstance(parent[last], list) and parent[last]:
            if rng.random() < 0.5:
                parent[last] = parent[last][:-1]
            else:
                parent[last] = parent[last] + parent[last][:1]
        else:
            parent[last] = rng.choice(EXTREMES)
    return dumps(doc)


_JOINT = re.compile(r"<joint\b.*?</joint>", re.S)


def mutate_urdf(text: str, rng: random.Random) -> str:
    """A structural mutation of a URDF: loops, two parents, missing links, extreme limits,
    DOCTYPE entities, hostile mesh paths, odd joint types, truncation."""
    links = re.findall(r'<link name="([^"]+)"', text)
    joints = _JOINT.findall(text)
    op = rng.randrange(12)
    if op == 0 and joints:  # a loop: a joint's parent becomes its own descendant
        j = rng.choice(joints)
        child = re.search(r'<child link="([^"]+)"', j)
        other = rng.choice(links)
        new = re.sub(r'<parent link="[^"]+"', f'<parent link="{other}"', j)
        if child and rng.random() < 0.3:
            new = re.sub(r'<parent link="[^"]+"', f'<parent link="{child.group(1)}"', j)
        return text.replace(j, new, 1)
    if op == 1 and links:  # a second parent for an existing link
        extra = (
            f'<joint name="extra{rng.randrange(99)}" type="fixed"><parent link="'
            f'{rng.choice(links)}"/><child link="{rng.choice(links)}"/></joint>'
        )
        return text.replace("</robot>", extra + "\n</robot>")
    if op == 2 and links:  # a link removed
        name = rng.choice(links)
        return re.sub(
            rf'<link name="{re.escape(name)}"(/>|.*?</link>)', "", text, count=1, flags=re.S
        )
    if op == 3:  # extreme numbers in limits and origins
        numbers = list(re.finditer(r'"(-?[0-9][0-9.e+-]*)(?: [^"]*)?"', text))
        if numbers:
            m = rng.choice(numbers)
            value = rng.choice(("nan", "inf", "-inf", "1e400", "1e308", "-1e308", "abc", "", "0"))
            return text[: m.start(1)] + value + text[m.end(1) :]
    if op == 4:
        entity = '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;">]>'
        return entity + text
    if op == 5:
        mesh = rng.choice(
            ("package://../../../etc/passwd", "/etc/passwd", "file:///etc/shadow", "../../x.stl")
        )
        node = f'<link name="m{rng.randrange(99)}"><visual><geometry><mesh filename="{mesh}"/>'
        node += "</geometry></visual></link>"
        return text.replace("</robot>", node + "\n</robot>")
    if op == 6 and joints:
        j = rng.choice(joints)
        kind = rng.choice(("floating", "planar", "continuous", "prismatic", "bogus", ""))
        return text.replace(j, re.sub(r'type="[^"]*"', f'type="{kind}"', j, count=1), 1)
    if op == 7:
        return text[: rng.randrange(len(text) + 1)]
    if op == 8:  # deep nesting
        depth = rng.choice((100, 5000))
        return text.replace("</robot>", "<a>" * depth + "</a>" * depth + "</robot>")
    if op == 9 and joints:  # duplicate joint
        return text.replace("</robot>", rng.choice(joints) + "\n</robot>")
    if op == 10 and links:  # a joint with itself as parent and child
        name = rng.choice(links)
        extra = (
            f'<joint name="self" type="fixed"><parent link="{name}"/><child link="{name}"/></joint>'
        )
        return text.replace("</robot>", extra + "\n</robot>")
    return mutate_bytes(text.encode(), rng).decode("utf-8", errors="replace")


_POLICY_INSERTS = (
    "(", ")", "<", ">", "[", "]", "{", "}", "◁", "⇌", "→", ";", "^", "φ", "@", "=", ",",
    "\n", "#", '"', "\\", "H^<Base>φ", "main = ", "robot ", "world ", "option ", "9" * 5000,
    "1e400", "(" * 500, "\u202e", "\x1b[2J", "\x00", "/dev/zero",
)  # fmt: skip


def mutate_policy(text: str, rng: random.Random) -> str:
    """Insert, delete or repeat tokens of a policy text."""
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(text) + 1)
        op = rng.randrange(3)
        if op == 0:
            text = text[:at] + rng.choice(_POLICY_INSERTS) + text[at:]
        elif op == 1:
            text = text[:at] + text[at + rng.randint(1, 20) :]
        else:
            text = text[:at] + text[at : at + rng.randint(1, 40)] * rng.randint(2, 5) + text[at:]
    return text
