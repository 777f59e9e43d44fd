"""Seeded generators of worlds, targets and policies nobody tuned for.

``generate(kind, robot, seed)`` returns a :class:`Scenario`: a world file's
text (validated by the world loader), the policy's ``main`` expression, and
what the world was built to offer. The same ``(kind, robot, seed)`` gives the
same scenario on every machine.

Kinds (:data:`KINDS`):

* ``base_clutter`` — ``H^<Base>φ(B)`` among random boxes and polygons (floor
  blocks and tall ones), one or two of them across the straight way A → B;
* ``base_door`` — ``H^<Base>φ(B)`` through one doorway in a wall across the
  world, the door ``2·r + 0.28`` to ``2·r + 0.78`` m wide (r: swing radius);
* ``posture`` — ``H^<Base>φ(B) ◁ H^<Manip>φ(hold)``, the arm moving from one
  compact posture to another (every link within r + 5 cm of the base's
  centre) while the base drives, through clutter and sometimes a door;
* ``line_hold`` — Experiment 1's ``M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁
  H^<Manip>φ(line)``: the line runs parallel to A → B at a lateral offset and
  height where the hand is densely reachable with the base heading along A → B,
  from behind A to past B, so holding it all the way to B is possible
  (reachable while holding); obstacles stay clear of the band between the
  base's way and the line; sometimes a door the robot and its hand fit through;
* ``line_short`` — the same, but the line ends part-way: from B the line's end
  is farther than the arm reaches plus 0.2 m, so B is **not** reachable while
  holding; the expected end is a constrained equilibrium short of B;
* ``point_reach`` — Experiment 2's shape ``H^<Base>φ(B) ◁ H^<Manip>φ(stow) →
  H^<Manip>φ(grasp)``: drive to a pose B with the arm stowed, then reach a
  point densely reachable from that pose.

Every world is checked with :mod:`cbdsl.scenarios.shortest`: the start and B
are joined by a path that keeps ``MIN_DOOR_MARGIN / 2`` (0.14 m, less the fine
grid's 2 cm) of clearance beyond the footprint disc, so no passage on the way is narrower than the
footprint's diameter + 0.28 m (clutter next to a door cannot narrow it
further); ``shortest_m`` is the shortest collision-free length for the disc
itself.
"""

from __future__ import annotations

import math
import tempfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict

from cbdsl.errors import CbdslError
from cbdsl.geometry.polygon import distance, segment_distance
from cbdsl.scenarios.reach import ArmSamples, arm_samples
from cbdsl.scenarios.shortest import DEFAULT_CELL, clearance_grid, shortest_path
from cbdsl.world import load_world

__all__ = [
    "ATTEMPTS",
    "KINDS",
    "MIN_DOOR_MARGIN",
    "Scenario",
    "generate",
    "policy_text",
    "world_toml",
]

#: A world's bounds as written: ``[[x0, x1], [y0, y1], [z0, z1]]`` [m].
_Bounds = list[list[float]]
#: A door's gap: the two ends of the opening [m].
_Gap = tuple[np.ndarray, np.ndarray]

KINDS = ("base_clutter", "base_door", "posture", "line_hold", "line_short", "point_reach")
#: The narrowest door is the swing diameter plus this much [m].
MIN_DOOR_MARGIN = 0.28
#: Worlds drawn per scenario before giving up.
ATTEMPTS = 200
#: Tolerances written into the world: B [m], the line and the point [m].
BASE_TOL = 0.1
HAND_TOL = 0.02

_MAINS = {
    "base_clutter": "H^<Base>φ(B)",
    "base_door": "H^<Base>φ(B)",
    "posture": "H^<Base>φ(B) ◁ H^<Manip>φ(hold)",
    "line_hold": "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)",
    "line_short": "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)",
    "point_reach": "H^<Base>φ(B) ◁ H^<Manip>φ(stow) → H^<Manip>φ(grasp)",
}


class Scenario(BaseModel):
    """One generated scenario: the world's TOML text, the policy's main, and its labels."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: str
    robot: str
    seed: int
    world: str  # the world file's text
    main: str
    reachable: bool  # every goal reachable by construction (False: labelled unreachable)
    footprint_radius: float  # [m]: the disc the shortest path was computed for
    shortest_m: float  # [m]: shortest collision-free A → B path for that disc
    start: tuple[float, float]
    goal: tuple[float, float]
    hand_target: str | None = None
    door_width: float | None = None  # [m]
    note: str = ""

    @property
    def name(self) -> str:
        """A file-name-safe identifier: kind, robot and seed."""
        return f"{self.kind}-{self.robot}-{self.seed}"


def policy_text(scenario: Scenario, world_path: str | Path, mode: str = "projection") -> str:
    """The scenario's policy, naming its world by path and the subject-to mode."""
    lines = [
        f"# generated scenario {scenario.name}: {scenario.note}",
        f"robot {scenario.robot}",
        f'world "{Path(world_path).as_posix()}"',
        "",
        f"option subject_to = {mode}",
        "option timeout = 90",
        "",
        f"main = {scenario.main}",
        "",
    ]
    return "\n".join(lines)


# -- TOML --------------------------------------------------------------------------


def _num(v: float) -> str:
    return repr(round(float(v), 4))


def _value(v: str | float | list[Any] | tuple[Any, ...]) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return _num(v)


def world_toml(data: dict) -> str:
    """The TOML text of a world given as plain data (the format of docs/worlds.md)."""
    out = [f'description = "{data["description"]}"', ""]
    for table in ("bounds", "start"):
        out.append(f"[{table}]")
        out += [f"{k} = {_value(v)}" for k, v in data[table].items()]
        out.append("")
    for group in ("obstacles", "targets"):
        for name, fields in data.get(group, {}).items():
            out.append(f"[{group}.{name}]")
            out += [f"{k} = {_value(v)}" for k, v in fields.items()]
            out.append("")
    return "\n".join(out)


# -- geometry helpers ----------------------------------------------------------------


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _box(
    rng: np.random.Generator, centre: np.ndarray, size_range: tuple[float, float] = (0.2, 1.2)
) -> list[list[float]]:
    w, h = rng.uniform(*size_range, size=2)
    x, y = centre
    return [[x - w / 2, y - h / 2], [x + w / 2, y + h / 2]]


def _star(rng: np.random.Generator, centre: np.ndarray) -> list[list[float]]:
    k = int(rng.integers(3, 7))
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, k))
    while np.diff(np.r_[angles, angles[0] + 2 * math.pi]).max() > 0.9 * math.pi:
        angles = np.sort(rng.uniform(0.0, 2 * math.pi, k))
    radii = rng.uniform(0.2, 0.7, k)
    pts = np.asarray(centre) + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return pts.tolist()


def _footprint(fields: dict) -> np.ndarray:
    if "box" in fields:
        (x0, y0), (x1, y1) = fields["box"]
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.asarray(fields["polygon"], dtype=float)


def _random_obstacle(rng: np.random.Generator, centre: np.ndarray, top: float) -> dict[str, Any]:
    z_top = float(rng.uniform(0.1, 0.3)) if rng.random() < 0.4 else float(rng.uniform(0.6, top))
    shape = {"box": _box(rng, centre)} if rng.random() < 0.5 else {"polygon": _star(rng, centre)}
    return {**shape, "z": [0.0, z_top]}


def _wall_with_door(
    a: ArrayLike, b: ArrayLike, t: float, offset: float, width: float, bounds: _Bounds
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Two wall pieces across A → B at fraction ``t``, a door of ``width`` at ``offset`` [m]."""
    a, b = np.asarray(a), np.asarray(b)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    c = a + t * (b - a)
    far = math.hypot(bounds[0][1] - bounds[0][0], bounds[1][1] - bounds[1][0])
    pieces = []
    for lo, hi in ((-far, offset - width / 2), (offset + width / 2, far)):
        corners = [c + lo * n - 0.1 * d, c + hi * n - 0.1 * d, c + hi * n + 0.1 * d]
        corners.append(c + lo * n + 0.1 * d)
        pieces.append({"polygon": [p.tolist() for p in corners], "z": [0.0, bounds[2][1]]})
    return pieces[0], pieces[1]


def _clear_of(fields: dict[str, Any], points: ArrayLike, clearance: float) -> bool:
    fp = _footprint(fields)
    return bool((distance(fp, np.asarray(points, dtype=float).reshape(-1, 2)) > clearance).all())


def _clear_of_segment(fields: dict[str, Any], a: ArrayLike, b: ArrayLike, clearance: float) -> bool:
    """Whether the footprint stays more than ``clearance`` [m] from segment ab (sampled at 2 cm)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(np.linalg.norm(b - a) / 0.02) + 1)
    pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
    fp = _footprint(fields)
    if (distance(fp, pts) <= clearance).any():
        return False
    # a footprint vertex near the segment is caught by the sampled points above
    return bool((segment_distance(fp, a, b) > clearance).all())


# -- the generator -------------------------------------------------------------------


def _rng(kind: str, robot: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(kind.encode()), zlib.crc32(robot.encode())])


def _bounds(rng: np.random.Generator) -> _Bounds:
    return [[0.0, float(rng.uniform(6.0, 10.0))], [0.0, float(rng.uniform(5.0, 10.0))], [0.0, 2.0]]


def _endpoints(
    rng: np.random.Generator,
    bounds: _Bounds,
    margin: float,
    length: tuple[float, float] = (3.0, 7.0),
) -> tuple[np.ndarray, np.ndarray]:
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    for _ in range(1000):
        a = rng.uniform([x0 + margin, y0 + margin], [x1 - margin, y1 - margin])
        ang = rng.uniform(0.0, 2 * math.pi)
        L = rng.uniform(*length)
        b = a + L * np.array([math.cos(ang), math.sin(ang)])
        if x0 + margin <= b[0] <= x1 - margin and y0 + margin <= b[1] <= y1 - margin:
            return a, b
    raise CbdslError("no start and goal fit in the bounds")


def _hand_offset(rng: np.random.Generator, arm: ArmSamples) -> np.ndarray | None:
    """A base-frame hand point beside the base, densely reachable, with room to slide along x."""
    ee = arm.ee
    side = np.abs(ee[:, 1]) >= arm.swing_radius + 0.04
    ok = arm.valid & side & (ee[:, 0] > -0.05) & (ee[:, 2] >= 0.12) & (ee[:, 2] <= 1.2)
    idx = np.flatnonzero(ok)
    for k in rng.permutation(idx)[:300]:
        p = ee[k]
        if all(arm.dense_at(p + np.array([dx, 0.0, 0.0])) for dx in (-0.08, 0.0, 0.08)):
            return p.copy()
    return None


def _front_point(rng: np.random.Generator, arm: ArmSamples) -> np.ndarray | None:
    """A base-frame hand point ahead of the base, densely reachable."""
    ee = arm.ee
    ok = arm.valid & (ee[:, 0] > arm.swing_radius + 0.03) & (ee[:, 2] >= 0.1)
    for k in rng.permutation(np.flatnonzero(ok))[:300]:
        if arm.dense_at(ee[k]):
            return ee[k].copy()
    return None


def _compact_posture(rng: np.random.Generator, arm: ArmSamples) -> list[float] | None:
    idx = arm.compact()
    if not len(idx):
        return None
    return np.degrees(arm.joints[int(rng.choice(idx))]).tolist()


def _validated(
    data: dict[str, Any], radius: float, base_height: float, a: np.ndarray, b: np.ndarray
) -> tuple[str, float] | None:
    """Load the world as the CLI would; return (text, shortest length) or None if no path."""
    text = world_toml(data)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(text, encoding="utf-8")
        try:
            world = load_world(str(path))
        except CbdslError:
            return None
    grid = clearance_grid(world, base_height)
    # the narrowest passage on the way is the footprint's diameter + MIN_DOOR_MARGIN or more
    # (less one fine cell: a door of exactly that width must pass)
    if shortest_path(grid, radius + MIN_DOOR_MARGIN / 2 - DEFAULT_CELL, a, b).length is None:
        return None
    sp = shortest_path(grid, radius, a, b)
    if sp.length is None:
        return None
    return text, sp.length


def generate(kind: str, robot: str, seed: int) -> Scenario:
    """The scenario of ``kind`` for ``robot`` (a shipped robot name) with ``seed``."""
    if kind not in KINDS:
        raise CbdslError(f"unknown scenario kind {kind!r}", choices=list(KINDS))
    rng = _rng(kind, robot, seed)
    arm = arm_samples(robot)
    for _ in range(ATTEMPTS):
        made = _attempt(kind, robot, seed, rng, arm)
        if made is not None:
            return made
    raise CbdslError(f"could not generate a {kind} scenario for {robot} with seed {seed}")


def _attempt(
    kind: str, robot: str, seed: int, rng: np.random.Generator, arm: ArmSamples
) -> Scenario | None:
    r = arm.swing_radius
    bounds = _bounds(rng)
    arm_kind = kind in ("posture", "point_reach")
    line_kind = kind.startswith("line")
    radius = r
    stow = _compact_posture(rng, arm)
    start_posture = stow
    targets: dict[str, dict] = {}
    if arm_kind:
        if stow is None:
            return None
        radius = max(r, max(arm.extent(i) for i in arm.compact()) + 0.03)
    hand = _hand_offset(rng, arm) if line_kind else None
    if line_kind and hand is None:
        return None
    margin = radius + 0.25 + (abs(hand[1]) if hand is not None else 0.0)
    a, b = _endpoints(rng, bounds, margin)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    heading = math.degrees(math.atan2(d[1], d[0])) if line_kind else float(rng.uniform(-180, 180))
    b_heading = None
    note = ""
    if line_kind:
        assert hand is not None  # a line kind without its hand offset returned above
        start_posture = None  # Experiment 1 starts at the robot's neutral
        length = float(np.linalg.norm(b - a))
        rel0, rel1 = hand[0] - 0.3, length + hand[0] + 0.3
        if kind == "line_short":
            rel1 = _short_end(rng, arm, hand, length)
            if rel1 is None:
                return None
        p0 = a + rel0 * d + hand[1] * n
        p1 = a + rel1 * d + hand[1] * n
        (x0, x1), (y0, y1) = bounds[0], bounds[1]
        if not all(x0 + 0.1 < p[0] < x1 - 0.1 and y0 + 0.1 < p[1] < y1 - 0.1 for p in (p0, p1)):
            return None
        z = float(hand[2])
        targets["line"] = {"line": [[*p0, z], [*p1, z]], "tolerance": HAND_TOL}
        note = f"line {hand[1]:+.2f} m beside A→B at {z:.2f} m, hand {hand[0]:.2f} m ahead; " + (
            "reachable while holding to B" if kind == "line_hold" else "ends before B"
        )
    if kind == "point_reach":
        front = _front_point(rng, arm)
        if front is None:
            return None
        b_heading = float(rng.uniform(-180, 180))
        p = b + _rot(math.radians(b_heading)) @ front[:2]
        targets["grasp"] = {"point": [*p, float(front[2])], "tolerance": HAND_TOL}
        note = f"point {np.hypot(*front[:2]):.2f} m from B's centre at {front[2]:.2f} m"
    targets["B"] = {"base": b.tolist(), "tolerance": BASE_TOL}
    if b_heading is not None:
        targets["B"]["heading_deg"] = b_heading
    if stow is not None:
        targets["stow"] = {"joints_deg": stow}
    if kind == "posture":
        hold = _compact_posture(rng, arm)
        targets["hold"] = {"joints_deg": hold}
        note = "compact posture to compact posture while driving"
    obstacles: dict[str, dict] = {}
    door = None
    may_have_door = kind not in ("base_clutter", "point_reach")
    if kind == "base_door" or (may_have_door and rng.random() < 0.5):
        door = _door(rng, kind, a, b, radius, hand, bounds)
        obstacles["wall_1"], obstacles["wall_2"] = door[0], door[1]
        note = (note + "; " if note else "") + f"door {door[2]:.2f} m"
    gap = door[3] if door else None
    _add_obstacles(rng, kind, obstacles, a, b, d, n, radius, hand, bounds, targets, gap)
    start = {"base": a.tolist(), "heading_deg": heading}
    if start_posture is not None:
        start["posture"] = "stow"
    data = {
        "description": f"generated {kind} scenario for {robot}, seed {seed}",
        "bounds": {"x": bounds[0], "y": bounds[1], "z": bounds[2]},
        "start": start,
        "obstacles": obstacles,
        "targets": targets,
    }
    got = _validated(data, radius, arm.base_height, a, b)
    if got is None:
        return None
    text, shortest = got
    return Scenario(
        kind=kind,
        robot=robot,
        seed=seed,
        world=text,
        main=_MAINS[kind],
        reachable=kind != "line_short",
        footprint_radius=radius,
        shortest_m=shortest,
        start=(float(a[0]), float(a[1])),
        goal=(float(b[0]), float(b[1])),
        hand_target={"line_hold": "line", "line_short": "line", "point_reach": "grasp"}.get(
            kind, "hold" if kind == "posture" else None
        ),
        door_width=door[2] if door else None,
        note=note,
    )


def _short_end(
    rng: np.random.Generator, arm: ArmSamples, hand: np.ndarray, length: float
) -> float | None:
    """Where a line that ends before B ends, along A → B [m]: out of reach from B by 0.2 m."""
    reach = arm.reach()
    lat = abs(hand[1])
    need = reach + 0.2
    gap = 0.0 if need <= lat else math.sqrt(need**2 - lat**2)
    end = length - gap
    lo = hand[0] + 0.5
    if end <= lo:
        return None
    return float(rng.uniform(lo, end))


def _door(
    rng: np.random.Generator,
    kind: str,
    a: np.ndarray,
    b: np.ndarray,
    radius: float,
    hand: np.ndarray | None,
    bounds: _Bounds,
) -> tuple[dict[str, Any], dict[str, Any], float, _Gap]:
    """Two wall pieces across A → B with a door, its width [m] and the door's gap (its ends)."""
    width_min = 2 * radius + MIN_DOOR_MARGIN
    if hand is None:
        narrowest = rng.random() < 1 / 3
        width = width_min if narrowest else float(rng.uniform(width_min, width_min + 0.5))
        offset = float(rng.uniform(-0.4, 0.4))
    else:
        s = 1.0 if hand[1] > 0 else -1.0
        near, far = -radius - rng.uniform(0.14, 0.4), abs(hand[1]) + 0.08 + rng.uniform(0.14, 0.4)
        width = far - near
        offset = s * (near + far) / 2
    t = float(rng.uniform(0.35, 0.65))
    w1, w2 = _wall_with_door(a, b, t, offset, width, bounds)
    a, b = np.asarray(a), np.asarray(b)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    c = a + t * (b - a) + offset * n
    return w1, w2, width, (c - width / 2 * n, c + width / 2 * n)


def _add_obstacles(
    rng: np.random.Generator,
    kind: str,
    obstacles: dict[str, dict[str, Any]],
    a: np.ndarray,
    b: np.ndarray,
    d: np.ndarray,
    n: np.ndarray,
    radius: float,
    hand: np.ndarray | None,
    bounds: _Bounds,
    targets: dict[str, dict[str, Any]],
    gap: _Gap | None,
) -> None:
    """Random obstacles clear of A, B, the door's gap and (line kinds) the band to the line."""
    top = bounds[2][1]
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    count = int(rng.integers(2, 7))
    k = len(obstacles)
    on_way = 0 if kind.startswith("line") else int(rng.integers(1, 3))
    tries = 0
    while count > 0 and tries < 200:
        tries += 1
        if on_way > 0:
            centre = a + rng.uniform(0.3, 0.7) * (b - a) + rng.uniform(-0.3, 0.3) * n
        else:
            centre = rng.uniform([x0, y0], [x1, y1])
        ob = _random_obstacle(rng, centre, top)
        if not _clear_of(ob, [a, b], radius + 0.15):
            continue
        if gap is not None and not _clear_of_segment(ob, gap[0], gap[1], 2 * radius + 0.3):
            continue
        if kind == "point_reach" and not _clear_of(ob, [targets["grasp"]["point"][:2]], 0.3):
            continue
        if kind.startswith("line"):
            assert hand is not None  # a line kind has its hand offset
            la, lb = (np.array(p[:2]) for p in targets["line"]["line"])
            if not _clear_of_segment(ob, a - 0.5 * d, b + 0.5 * d, radius + 0.3):
                continue
            if not _clear_of_segment(ob, la, lb, 0.35):
                continue
            lat = hand[1]
            mid_a, mid_b = a + 0.5 * lat * n, b + 0.5 * lat * n
            if not _clear_of_segment(ob, mid_a, mid_b, radius + 0.3):
                continue
        k += 1
        obstacles[f"ob_{k}"] = ob
        count -= 1
        on_way = max(0, on_way - 1)
