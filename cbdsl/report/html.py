"""``report.html``: one self-contained page to read a run (plotly, imported lazily).

:func:`write_report` writes a single HTML file that opens offline (plotly.js is
embedded, nothing is fetched) and holds, for the first run of ``runs`` (the
main run) and beside it any comparison runs:

* a 3-D replay: the world (obstacle prisms coloured by what they stop, as in
  :mod:`cbdsl.world.plot`; the targets) with the robot moving in it (base
  outline and heading, the arm's links from forward kinematics, the gripper's
  jaws, the objects), the base, hand and object paths; a slider, play/pause
  and playback speeds, and a close-up that follows the base;
* plots over time with a cursor that follows the slider: each controller's
  potential, each hand target's error against its tolerance, the arm joints
  within their limits, the base speed and (when recorded) each tick's wall time;
* the step timeline: the active step, and every event of the log by kind;
* the events as a table, and the summaries side by side.

Long runs are decimated for the replay only (see
:func:`cbdsl.report.replay.frame_ticks`); the plots show every tick. The page
states the rule it used.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from cbdsl.errors import CbdslIOError
from cbdsl.report import replay as rp
from cbdsl.report import series
from cbdsl.report.log import Event, RunLog

__all__ = [
    "REPLAY_ID",
    "TIMEPLOTS_ID",
    "build_page",
    "events_table",
    "replay_figure",
    "summary_table",
    "time_figure",
    "write_report",
]

#: The HTML ids of the replay and the time plots (the page's glue and tests use them).
REPLAY_ID = "replay"
TIMEPLOTS_ID = "timeplots"

_RUN_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b")
_OBJECT_COLOUR, _HELD_COLOUR = "#2ca02c", "#ff7f0e"
_TARGET_COLOUR, _BASE_TARGET_COLOUR = "#8e44ad", "#c0392b"
_CLOSEUP_HALF = 0.8  # [m] half-width of the close-up box around the base
_SPEEDS = (0.5, 1.0, 2.0, 4.0)

Run = tuple[str, Any, RunLog, Mapping[str, Any]]


# ----------------------------------------------------------------- the world


def _prism_mesh(footprint: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, ...]:
    """Vertices (x, y, z) and triangles (i, j, k) of a vertical prism over ``footprint``."""
    from cbdsl.sim.polygon import ccw, convex_pieces

    ring = [tuple(map(float, p)) for p in ccw([tuple(p) for p in footprint])]
    n = len(ring)
    xy = np.array(ring)
    verts = [np.column_stack([xy, np.full(n, z0)]), np.column_stack([xy, np.full(n, z1)])]
    tris = []
    for k in range(n):  # the sides
        a, b = k, (k + 1) % n
        tris += [(a, b, n + b), (a, n + b, n + a)]
    base = 2 * n
    for piece in convex_pieces(ring):  # the bottom and top faces
        p = np.array(piece, dtype=float)
        m = len(p)
        verts += [np.column_stack([p, np.full(m, z0)]), np.column_stack([p, np.full(m, z1)])]
        for k in range(1, m - 1):
            tris += [(base, base + k + 1, base + k), (base + m, base + m + k, base + m + k + 1)]
        base += 2 * m
    v = np.vstack(verts)
    t = np.array(tris)
    return v[:, 0], v[:, 1], v[:, 2], t[:, 0], t[:, 1], t[:, 2]


def _prism_edges(footprint: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """The prism's edges as one polyline with NaN breaks: (n, 3)."""
    ring = np.vstack([footprint, footprint[:1]])
    gap = np.full((1, 3), np.nan)
    parts = [np.column_stack([ring, np.full(len(ring), z)]) for z in (z0, z1)]
    for x, y in footprint:
        parts += [gap, np.array([[x, y, z0], [x, y, z1]])]
    return np.vstack([parts[0], gap, *parts[1:]])


def _world_traces(world: Any, base_height: float) -> list[Any]:
    import plotly.graph_objects as go

    from cbdsl.world.obstacles import obstacle_kind
    from cbdsl.world.plot import KIND_COLOURS, KIND_LABELS

    traces: list[Any] = []
    b = world.bounds
    traces.append(
        go.Scatter3d(
            x=[b.x[0], b.x[1], b.x[1], b.x[0], b.x[0]],
            y=[b.y[0], b.y[0], b.y[1], b.y[1], b.y[0]],
            z=[b.z[0]] * 5,
            mode="lines",
            line={"color": "black", "width": 2},
            name="world bounds",
            hoverinfo="skip",
            showlegend=False,
        )
    )
    seen: set[str] = set()
    edges = []
    for name, ob in world.obstacles.items():
        kind = obstacle_kind(ob, base_height)
        x, y, z, i, j, k = _prism_mesh(ob.footprint, ob.z_min, ob.z_max)
        traces.append(
            go.Mesh3d(
                x=x,
                y=y,
                z=z,
                i=i,
                j=j,
                k=k,
                color=KIND_COLOURS[kind],
                opacity=0.35 if kind == "arm" else 0.6,
                flatshading=True,
                name=KIND_LABELS[kind],
                legendgroup=f"obstacle-{kind}",
                showlegend=kind not in seen,
                hovertext=f"{name}: {KIND_LABELS[kind]}, z {ob.z_min:g}–{ob.z_max:g} m",
                hoverinfo="text",
            )
        )
        seen.add(kind)
        edges.append(_prism_edges(ob.footprint, ob.z_min, ob.z_max))
        edges.append(np.full((1, 3), np.nan))
    if edges:
        e = np.vstack(edges)
        traces.append(
            go.Scatter3d(
                x=e[:, 0],
                y=e[:, 1],
                z=e[:, 2],
                mode="lines",
                line={"color": "#333333", "width": 1.5},
                hoverinfo="skip",
                showlegend=False,
                name="obstacle edges",
            )
        )
    traces += _target_traces(world)
    return traces


def _target_traces(world: Any) -> list[Any]:
    import plotly.graph_objects as go

    from cbdsl.world.targets import (
        BaseTarget,
        BoxTarget,
        LineTarget,
        PointTarget,
        PostureTarget,
        SphereTarget,
    )

    base_pts, hand_pts, hand_lines = [], [], []
    for name, t in world.targets.items():
        if isinstance(t, PostureTarget):
            continue
        if isinstance(t, BaseTarget):
            x, y = t.base
            base_pts.append((x, y, 0.0, name))
            if t.heading is not None:
                hand_lines.append(
                    (
                        "base",
                        [
                            (x, y, 0.0),
                            (x + 0.35 * math.cos(t.heading), y + 0.35 * math.sin(t.heading), 0.0),
                        ],
                    )
                )
        elif isinstance(t, PointTarget):
            hand_pts.append((*t.point, name))
        elif isinstance(t, LineTarget):
            hand_lines.append(("hand", [tuple(t.line[0]), tuple(t.line[1])]))
            hand_pts.append((*np.mean(np.array(t.line), axis=0), name))
        elif isinstance(t, BoxTarget):
            hand_lines.append(("hand", _box_edges(np.array(t.box))))
            hand_pts.append((*t.centre, name))
        elif isinstance(t, SphereTarget):
            hand_pts.append((*t.centre, f"{name} (r {t.radius:g} m)"))
    traces = []
    for pts, colour, symbol, label in (
        (base_pts, _BASE_TARGET_COLOUR, "diamond", "base target"),
        (hand_pts, _TARGET_COLOUR, "x", "hand target"),
    ):
        if not pts:
            continue
        a = np.array([p[:3] for p in pts], dtype=float)
        traces.append(
            go.Scatter3d(
                x=a[:, 0],
                y=a[:, 1],
                z=a[:, 2],
                mode="markers+text",
                marker={"color": colour, "size": 5, "symbol": symbol},
                text=[p[3] for p in pts],
                textposition="top center",
                textfont={"color": colour, "size": 11},
                name=label,
                hovertemplate="%{text}: (%{x:.3f}, %{y:.3f}, %{z:.3f}) m<extra></extra>",
            )
        )
    for kind, pts in hand_lines:
        a = np.array(pts, dtype=float)
        colour = _BASE_TARGET_COLOUR if kind == "base" else _TARGET_COLOUR
        traces.append(
            go.Scatter3d(
                x=a[:, 0],
                y=a[:, 1],
                z=a[:, 2],
                mode="lines",
                line={"color": colour, "width": 4, "dash": "dash" if kind == "hand" else "solid"},
                hoverinfo="skip",
                showlegend=False,
            )
        )
    return traces


def _box_edges(box: np.ndarray) -> list[tuple[float, float, float]]:
    (x0, y0, z0), (x1, y1, z1) = box
    nan = (math.nan,) * 3
    out: list[tuple[float, float, float]] = []
    for z in (z0, z1):
        out += [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z), (x0, y0, z), nan]
    for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
        out += [(x, y, z0), (x, y, z1), nan]
    return out


# ----------------------------------------------------------------- the runs


def _path_traces(runs: Sequence[Run], tracks: list[rp.ObjectTrack]) -> list[Any]:
    import plotly.graph_objects as go

    traces = []
    for n, (label, bound, log, _) in enumerate(runs):
        colour = _RUN_COLOURS[n % len(_RUN_COLOURS)]
        q = log.q_history()
        if len(q) and bound.actuation.base is not None:
            xy = q[:, bound.actuation.base][:, :2]
            traces.append(
                go.Scatter3d(
                    x=xy[:, 0],
                    y=xy[:, 1],
                    z=np.full(len(xy), 0.005),
                    mode="lines",
                    line={"color": colour, "width": 4},
                    name=f"base path, {label}",
                    hoverinfo="skip",
                )
            )
        ee = log.ee_history()
        if len(ee) and np.isfinite(ee).any():
            traces.append(
                go.Scatter3d(
                    x=ee[:, 0],
                    y=ee[:, 1],
                    z=ee[:, 2],
                    mode="lines",
                    line={"color": colour, "width": 3, "dash": "dot"},
                    name=f"hand path, {label}",
                    hoverinfo="skip",
                )
            )
    main_log = runs[0][2]
    for track in tracks:
        p = track.positions
        if not np.isfinite(p).any():
            continue
        traces.append(
            go.Scatter3d(
                x=p[:, 0],
                y=p[:, 1],
                z=p[:, 2],
                mode="lines",
                line={"color": _OBJECT_COLOUR, "width": 3},
                name=f"path of {track.name}",
                hoverinfo="skip",
            )
        )
        marks = rp.grasp_marks(main_log, track)
        if marks:
            a = np.array([m[1] for m in marks])
            traces.append(
                go.Scatter3d(
                    x=a[:, 0],
                    y=a[:, 1],
                    z=a[:, 2],
                    mode="markers",
                    marker={
                        "color": _HELD_COLOUR,
                        "size": 6,
                        "symbol": ["circle" if m[0] == "grasp" else "square" for m in marks],
                    },
                    text=[f"{m[0]} {track.name} at {m[2]:.2f} s" for m in marks],
                    hovertemplate="%{text}<extra></extra>",
                    name=f"grasp ● / release ■ of {track.name}",
                )
            )
    return traces


def _typed(a: np.ndarray) -> dict:
    """A float array as plotly.js's typed-array spec (little-endian float32, base64)."""
    data = np.ascontiguousarray(np.asarray(a, dtype="<f4"))
    return {"dtype": "f4", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}


def _single(spec: Any) -> Any:
    """``spec`` (a figure's JSON data) with every float64 typed array made float32, to halve it."""
    if isinstance(spec, dict):
        if spec.get("dtype") == "f8" and isinstance(spec.get("bdata"), str):
            a = np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<f8")
            return {**_typed(a), **({"shape": spec["shape"]} if "shape" in spec else {})}
        return {k: _single(v) for k, v in spec.items()}
    if isinstance(spec, list):
        return [_single(v) for v in spec]
    return spec


def _polyline(segments: np.ndarray) -> np.ndarray:
    """Segments (n, 2, 3) as one polyline, NaN between segments that do not meet."""
    out: list[np.ndarray] = []
    gap = np.full(3, np.nan)
    for a, b in segments:
        if out and not np.allclose(out[-1], a, atol=1e-9):
            out += [gap, a]
        elif not out:
            out.append(a)
        out.append(b)
    return np.array(out).reshape(-1, 3)


def _nan_join(parts: Sequence[np.ndarray]) -> np.ndarray:
    gap = np.full((1, 3), np.nan)
    out: list[np.ndarray] = []
    for p in parts:
        if out:
            out.append(gap)
        out.append(np.asarray(p, dtype=float).reshape(-1, 3))
    return np.vstack(out) if out else np.zeros((0, 3))


def _robot_frame(bound: Any, tick: Any, tracks: list[rp.ObjectTrack], i: int) -> list[dict]:
    """The data of the animated traces (arm, jaws, base, objects) at tick ``i``."""
    g = rp.robot_geometry(bound, tick.q)
    arm = _polyline(g.links)
    base = _nan_join([g.footprint[-1], g.heading]) if len(g.footprint) else np.zeros((0, 3))
    obj = np.array([t.positions[i] for t in tracks]).reshape(-1, 3)
    held = [bool(t.held[i]) for t in tracks]

    def xyz(a: np.ndarray) -> dict:
        return {
            "type": "scatter3d",
            "x": _typed(a[:, 0]),
            "y": _typed(a[:, 1]),
            "z": _typed(a[:, 2]),
        }

    colours = [_HELD_COLOUR if h else _OBJECT_COLOUR for h in held]
    return [xyz(arm), xyz(g.jaws), xyz(base), {**xyz(obj), "marker": {"color": colours}}]


def _robot_traces(scene: str, legend: bool) -> list[Any]:
    """The empty animated traces for one scene (the frames fill them)."""
    import plotly.graph_objects as go

    common = {"scene": scene, "showlegend": legend, "hoverinfo": "skip"}
    return [
        go.Scatter3d(
            mode="lines+markers",
            line={"color": "#222222", "width": 9},
            marker={"size": 3, "color": "#222222"},
            name="arm links",
            legendgroup="arm",
            **common,
        ),
        go.Scatter3d(
            mode="lines+markers",
            line={"color": "#e377c2", "width": 5},
            marker={"size": 4, "color": "#e377c2"},
            name="gripper jaws",
            legendgroup="jaws",
            **common,
        ),
        go.Scatter3d(
            mode="lines",
            line={"color": "#555555", "width": 3},
            name="base outline, heading",
            legendgroup="base",
            **common,
        ),
        go.Scatter3d(
            mode="markers",
            marker={"size": 7, "color": _OBJECT_COLOUR},
            name="objects (orange: held)",
            legendgroup="objects",
            **common,
        ),
    ]


def _frame_title(label: str, bound: Any, tick: Any) -> str:
    step = bound.steps[tick.step].label if 0 <= tick.step < len(bound.steps) else "?"
    g = bound.actuation.gripper
    grip = f" · gripper {tick.q[g] * 1000:.0f} mm" if g is not None else ""
    head = f"{html.escape(label)}: t = {tick.time:.2f} s"
    return f"{head} · step {tick.step + 1}: {html.escape(step)}{grip}"


def _closeup_ranges(bound: Any, tick: Any, zmax: float) -> dict:
    x, y, _ = rp.base_pose(bound, tick.q)
    h = _CLOSEUP_HALF
    return {
        "scene2": {
            "xaxis": {"range": [x - h, x + h]},
            "yaxis": {"range": [y - h, y + h]},
            "zaxis": {"range": [0.0, zmax]},
        }
    }


def replay_figure(runs: Sequence[Run], max_frames: int = rp.MAX_FRAMES) -> dict:
    """The 3-D replay of ``runs[0]`` (with the other runs' paths) as a plotly figure dict.

    A dict rather than a ``go.Figure``: its frames are built as plain data
    (typed arrays), which plotly's validation would make many times slower.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    label, bound, log, _ = runs[0]
    world, robot = bound.world_model, bound.robot_model
    base_height = robot.base.height if robot.base else 0.0
    tracks = rp.object_tracks(bound.world_model, log)
    fig = make_subplots(
        rows=1,
        cols=2,
        specs=[[{"type": "scene"}, {"type": "scene"}]],
        column_widths=[0.58, 0.42],
        horizontal_spacing=0.01,
        subplot_titles=("the world", f"close-up: {2 * _CLOSEUP_HALF:g} m around the base"),
    )
    static = _world_traces(world, base_height) + _path_traces(runs, tracks)
    for t in static:
        fig.add_trace(t, row=1, col=1)
    for t in static:
        t2 = go.Scatter3d(t) if isinstance(t, go.Scatter3d) else go.Mesh3d(t)
        t2.update(showlegend=False)
        if isinstance(t2, go.Scatter3d) and t2.mode and "text" in t2.mode:
            t2.update(mode="markers")
        fig.add_trace(t2, row=1, col=2)
    first = len(fig.data)
    for t in _robot_traces("scene", True) + _robot_traces("scene2", False):
        fig.add_trace(t)
    animated = list(range(first, len(fig.data)))
    zmax = _closeup_zmax(bound, log)
    shown = rp.frame_ticks(len(log.ticks), max_frames)
    names = _frame_names([log.ticks[int(i)].time for i in shown])
    _replay_layout(
        fig, world, zmax, names, _playback_period(log, rp.frame_stride(len(log.ticks), max_frames))
    )
    spec = _single(json.loads(fig.to_json()))
    frames = []
    for i, name in zip(shown, names, strict=True):
        tick = log.ticks[int(i)]
        data = _robot_frame(bound, tick, tracks, int(i))
        layout = {"title": {"text": _frame_title(label, bound, tick)}}
        frames.append(
            {
                "name": name,
                "data": data + data,
                "traces": animated,
                "layout": {**layout, **_closeup_ranges(bound, tick, zmax)},
            }
        )
    if frames:
        for k, trace_index in enumerate(animated):
            spec["data"][trace_index].update(frames[0]["data"][k])
        spec["layout"].setdefault("title", {})["text"] = frames[0]["layout"]["title"]["text"]
        for axis, value in frames[0]["layout"]["scene2"].items():
            spec["layout"]["scene2"][axis]["range"] = value["range"]
    spec["frames"] = frames
    return spec


def _frame_names(times: Sequence[float]) -> list[str]:
    """Unique frame names that start with the time [s]: a tick that switches steps repeats it."""
    names: list[str] = []
    seen: set[str] = set()
    for t in times:
        name = base = f"{t:.3f}"
        n = 1
        while name in seen:
            n += 1
            name = f"{base} #{n}"
        seen.add(name)
        names.append(name)
    return names


def _closeup_zmax(bound: Any, log: RunLog) -> float:
    ee = log.ee_history()
    top = float(np.nanmax(ee[:, 2])) if len(ee) and np.isfinite(ee).any() else 0.5
    return max(0.8, round(top + 0.2, 1))


def _playback_period(log: RunLog, every: int) -> float:
    """Simulated seconds [s] between two shown frames: the stride times the control period."""
    steps = np.diff(log.times())
    period = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.05
    return period * every


def _replay_layout(fig: Any, world: Any, zmax: float, names: list[str], period: float) -> None:
    b = world.bounds
    dx, dy, dz = (b.x[1] - b.x[0]), (b.y[1] - b.y[0]), (b.z[1] - b.z[0])
    s = max(dx, dy)
    axis = {"backgroundcolor": "#f4f4f4", "gridcolor": "#dddddd", "showspikes": False}
    fig.update_layout(
        height=720,
        margin={"l": 0, "r": 0, "t": 60, "b": 130},
        legend={
            "orientation": "h",
            "x": 0.0,
            "y": -0.01,
            "yanchor": "top",
            "font": {"size": 11},
        },
        scene={
            "xaxis": {**axis, "title": "x [m]", "range": list(b.x)},
            "yaxis": {**axis, "title": "y [m]", "range": list(b.y)},
            "zaxis": {**axis, "title": "z [m]", "range": list(b.z)},
            "aspectmode": "manual",
            "aspectratio": {"x": dx / s, "y": dy / s, "z": max(dz / s, 0.15)},
            "camera": {"eye": {"x": -0.9, "y": -1.3, "z": 1.0}},
        },
        scene2={
            "xaxis": {**axis, "title": "x [m]", "autorange": False},
            "yaxis": {**axis, "title": "y [m]", "autorange": False},
            "zaxis": {**axis, "title": "z [m]", "autorange": False},
            "aspectmode": "manual",
            "aspectratio": {"x": 1, "y": 1, "z": zmax / (2 * _CLOSEUP_HALF)},
            "camera": {"eye": {"x": -1.2, "y": -1.2, "z": 0.9}},
        },
        uirevision="replay",
    )
    if not names:
        return
    fig.update_layout(
        updatemenus=[
            {
                "type": "buttons",
                "direction": "right",
                "x": 0.0,
                "y": -0.13,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 0, "r": 6},
                "showactive": True,
                "buttons": [_play_button(v, period) for v in _SPEEDS] + [_pause_button()],
            }
        ],
        sliders=[
            {
                "active": 0,
                "x": 0.33,
                "len": 0.67,
                "y": -0.13,
                "yanchor": "top",
                "pad": {"t": 0, "b": 0},
                "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 13}},
                "font": {"color": "rgba(0,0,0,0)", "size": 1},
                "ticklen": 0,
                "minorticklen": 0,
                "transition": {"duration": 0},
                "steps": [
                    {
                        "label": n.split(" ")[0],
                        "value": n,
                        "method": "animate",
                        "args": [[n], _animate_options(0)],
                    }
                    for n in names
                ],
            }
        ],
    )


def _animate_options(duration_ms: float) -> dict:
    return {
        "mode": "immediate",
        "frame": {"duration": duration_ms, "redraw": True},
        "transition": {"duration": 0},
        "fromcurrent": True,
    }


def _play_button(speed: float, period: float) -> dict:
    return {
        "label": f"▶ {speed:g}×",
        "method": "animate",
        "args": [None, _animate_options(max(1.0, 1000.0 * period / speed))],
    }


def _pause_button() -> dict:
    return {
        "label": "❚❚ pause",
        "method": "animate",
        "args": [[None], {"mode": "immediate", "frame": {"duration": 0, "redraw": False}}],
    }


# ----------------------------------------------------------------- time plots


def _event_text(e: Event, bound: Any) -> str:
    parts = [f"{e.kind} at {e.time:.3f} s"]
    if e.step is not None:
        label = bound.steps[e.step].label if 0 <= e.step < len(bound.steps) else ""
        parts.append(f"step {e.step + 1} {label}".strip())
    if e.data.get("subject"):
        parts.append(f"subject {e.data['subject']}")
    if e.detail:
        parts.append(str(e.detail))
    return html.escape(" · ".join(parts))


def time_figure(runs: Sequence[Run]) -> Any:
    """Potentials, hand errors, joints, base speed, wall time and the timeline, over time."""
    from plotly.subplots import make_subplots

    log = runs[0][2]
    rows = _time_rows(runs)
    heights = [r[2] for r in rows]
    fig = make_subplots(
        rows=len(rows),
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.035,
        row_heights=heights,
        subplot_titles=[r[0] for r in rows],
    )
    for n, (_, draw, _) in enumerate(rows, start=1):
        draw(fig, n)
    end = log.ticks[-1].time if log.ticks else 1.0
    start = log.ticks[0].time if log.ticks else 0.0
    fig.update_layout(
        height=int(sum(heights) + 120),
        margin={"l": 60, "r": 260, "t": 40, "b": 40},
        hovermode="closest",
        barmode="overlay",
        shapes=[
            {
                "type": "line",
                "xref": "x",
                "yref": "paper",
                "x0": start,
                "x1": start,
                "y0": 0,
                "y1": 1,
                "line": {"color": "#d62728", "width": 2},
            }
        ],
    )
    fig.update_xaxes(range=[start, end], showspikes=False)
    fig.update_xaxes(title_text="time [s]", row=len(rows), col=1)
    _place_legends(fig, len(rows))
    return fig


def _place_legends(fig: Any, n_rows: int) -> None:
    """One legend per row, right of the plots, at the row's top (nothing is covered)."""
    for row in range(1, n_rows + 1):
        axis = fig.layout["yaxis" if row == 1 else f"yaxis{row}"]
        key = "legend" if row == 1 else f"legend{row}"
        fig.update_layout(
            {
                key: {
                    "x": 1.01,
                    "xanchor": "left",
                    "y": axis.domain[1],
                    "yanchor": "top",
                    "font": {"size": 10},
                    "tracegroupgap": 2,
                }
            }
        )


def _legend(row: int) -> str:
    return "legend" if row == 1 else f"legend{row}"


def _time_rows(runs: Sequence[Run]) -> list[tuple[str, Any, float]]:
    """(title, draw(fig, row), height [px]) of each plot that has something to show."""
    _, bound, log, _ = runs[0]
    t = log.times()
    rows: list[tuple[str, Any, float]] = []
    pots = series.potentials(log)
    if pots:
        rows.append(("potential φ of each controller", lambda f, r: _lines(f, r, t, pots), 230))
    errors = series.hand_errors(bound, log)
    if errors:
        rows.append(
            (
                "hand error [m] against its tolerance (dashed)",
                lambda f, r: _errors(f, r, t, errors),
                230,
            )
        )
    joints = series.joint_fractions(bound, log)
    if joints:
        rows.append(
            (
                "arm joints within their limits (0: lower, 1: upper)",
                lambda f, r: _joints(f, r, t, joints),
                230,
            )
        )
    if any(series.base_speed(b, lg) is not None for _, b, lg, _ in runs):
        rows.append(("base speed [m/s]", lambda f, r: _speeds(f, r, runs), 180))
    wall = series.wall_times(log)
    if wall is not None:
        rows.append(
            ("tick wall time [ms]", lambda f, r: _lines(f, r, t, {"wall time": wall * 1000.0}), 160)
        )
    kinds = sorted({e.kind for e in log.events})
    rows.append(
        ("steps and events", lambda f, r: _timeline(f, r, runs[0]), 60 + 26 * (len(kinds) + 1))
    )
    return rows


def _lines(fig: Any, row: int, t: np.ndarray, values: Mapping[str, np.ndarray]) -> None:
    import plotly.graph_objects as go

    for name, v in values.items():
        fig.add_trace(
            go.Scattergl(x=t, y=v, mode="lines", name=name, legend=_legend(row)), row=row, col=1
        )


def _errors(fig: Any, row: int, t: np.ndarray, errors: list[series.HandError]) -> None:
    import plotly.colors
    import plotly.graph_objects as go

    palette = plotly.colors.qualitative.Plotly
    for n, e in enumerate(errors):
        colour = palette[n % len(palette)]
        name = f"{e.label} → {e.target}"
        fig.add_trace(
            go.Scattergl(
                x=t, y=e.error, mode="lines", name=name, line={"color": colour}, legend=_legend(row)
            ),
            row=row,
            col=1,
        )
        ok = np.isfinite(e.error)
        tol = np.where(ok, e.tolerance, np.nan)
        fig.add_trace(
            go.Scattergl(
                x=t,
                y=tol,
                mode="lines",
                line={"color": colour, "dash": "dash", "width": 1},
                name=f"tolerance {e.tolerance:g} m",
                legend=_legend(row),
            ),
            row=row,
            col=1,
        )
    fig.update_yaxes(type="log", row=row, col=1)


def _joints(fig: Any, row: int, t: np.ndarray, joints: list[series.JointSeries]) -> None:
    import plotly.graph_objects as go

    for j in joints:
        fig.add_trace(
            go.Scattergl(
                x=t,
                y=j.fraction,
                customdata=np.degrees(j.angle),
                mode="lines",
                name=f"{j.name} [{math.degrees(j.lower):.0f}°, {math.degrees(j.upper):.0f}°]",
                hovertemplate=f"{j.name}: %{{customdata:.1f}}° at %{{x:.2f}} s<extra></extra>",
                legend=_legend(row),
            ),
            row=row,
            col=1,
        )
    for y in (0.0, 1.0):
        fig.add_hline(y=y, line={"color": "black", "dash": "dash", "width": 1}, row=row, col=1)
    fig.update_yaxes(range=[-0.08, 1.08], row=row, col=1)


def _speeds(fig: Any, row: int, runs: Sequence[Run]) -> None:
    import plotly.graph_objects as go

    for n, (label, bound, log, _) in enumerate(runs):
        v = series.base_speed(bound, log)
        if v is None:
            continue
        fig.add_trace(
            go.Scattergl(
                x=log.times(),
                y=v,
                mode="lines",
                name=label,
                line={
                    "color": _RUN_COLOURS[n % len(_RUN_COLOURS)],
                    "dash": "solid" if n == 0 else "dot",
                },
                legend=_legend(row),
            ),
            row=row,
            col=1,
        )
    spec = runs[0][1].robot_model.base
    limit = getattr(spec, "max_linear_velocity", None) if spec is not None else None
    if limit:
        fig.add_hline(y=limit, line={"color": "black", "dash": "dash", "width": 1}, row=row, col=1)


_KIND_SYMBOLS = {
    "advance": "triangle-right",
    "converged": "star",
    "failed": "x",
    "retry": "circle-open",
    "timeout": "hourglass",
    "grasp": "circle",
    "release": "square",
}


def _timeline(fig: Any, row: int, run: Run) -> None:
    import plotly.graph_objects as go

    _, bound, log, _ = run
    spans = series.step_spans(bound, log)
    palette = ("#c6dbef", "#fdd0a2", "#c7e9c0", "#dadaeb", "#fcbba1", "#d9d9d9")
    fig.add_trace(
        go.Bar(
            orientation="h",
            y=["step"] * len(spans),
            base=[s.start for s in spans],
            x=[max(s.end - s.start, 1e-3) for s in spans],
            marker={
                "color": [palette[s.step % len(palette)] for s in spans],
                "line": {"width": 0.5},
            },
            text=[f"{s.step + 1}" for s in spans],
            textposition="inside",
            insidetextanchor="middle",
            hovertext=[
                html.escape(f"step {s.step + 1}: {s.label}, {s.start:.2f}–{s.end:.2f} s")
                for s in spans
            ],
            hoverinfo="text",
            name="active step",
            legend=_legend(row),
        ),
        row=row,
        col=1,
    )
    by_kind: dict[str, list[Event]] = {}
    for e in log.events:
        by_kind.setdefault(e.kind, []).append(e)
    for kind in sorted(by_kind):
        events = by_kind[kind]
        fig.add_trace(
            go.Scatter(
                x=[e.time for e in events],
                y=[kind] * len(events),
                mode="markers",
                marker={
                    "symbol": _KIND_SYMBOLS.get(kind, "diamond"),
                    "size": 9,
                    "line": {"width": 1},
                },
                hovertext=[_event_text(e, bound) for e in events],
                hoverinfo="text",
                name=f"{kind} ({len(events)})",
                legend=_legend(row),
            ),
            row=row,
            col=1,
        )
    order = ["step", *sorted(by_kind)]
    fig.update_yaxes(categoryorder="array", categoryarray=order[::-1], row=row, col=1)


# ----------------------------------------------------------------- tables and page


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) or "—"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return "—" if value is None else str(value)


def summary_table(runs: Sequence[Run]) -> str:
    """The runs' summaries side by side as an HTML table (one column per run)."""
    keys: list[str] = []
    for *_, s in runs:
        keys += [k for k in s if k not in keys]
    head = "".join(f"<th>{html.escape(label)}</th>" for label, *_ in runs)
    rows = []
    for k in keys:
        cells = "".join(f"<td>{html.escape(_fmt(s.get(k)))}</td>" for *_, s in runs)
        rows.append(f"<tr><th>{html.escape(k)}</th>{cells}</tr>")
    return f'<table class="summary"><tr><th></th>{head}</tr>{"".join(rows)}</table>'


def events_table(run: Run, table_id: str) -> str:
    """The run's events, in order, as an HTML table."""
    _, bound, log, _ = run
    rows = []
    for e in log.events:
        step = ""
        if e.step is not None:
            label = bound.steps[e.step].label if 0 <= e.step < len(bound.steps) else ""
            step = f"{e.step + 1}: {label}"
        extra = ", ".join(f"{k} {_fmt(v)}" for k, v in e.data.items())
        rows.append(
            f'<tr class="event" data-kind="{html.escape(e.kind)}"><td>{e.time:.3f}</td>'
            f"<td>{html.escape(e.kind)}</td><td>{html.escape(step)}</td>"
            f"<td>{html.escape(e.detail or '')}</td><td>{html.escape(extra)}</td></tr>"
        )
    head = "<tr><th>t [s]</th><th>kind</th><th>step</th><th>detail</th><th>data</th></tr>"
    return f'<table class="events" id="{table_id}">{head}{"".join(rows)}</table>'


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 16px 24px; color: #222; }
h1 { font-size: 20px; margin: 0 0 4px 0; } h2 { font-size: 16px; margin: 22px 0 6px 0; }
p.note { color: #555; font-size: 13px; margin: 4px 0; }
table { border-collapse: collapse; font-size: 12px; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: left; vertical-align: top; }
table.summary th:first-child { background: #f4f4f4; }
details { margin: 6px 0; } summary { cursor: pointer; font-weight: 600; }
.events { max-height: 420px; overflow-y: auto; display: block; }
"""


def build_page(runs: Sequence[Run], max_frames: int = rp.MAX_FRAMES) -> str:
    """The whole report as one HTML string (see the module docstring)."""
    import plotly.io as pio

    if not runs:
        raise ValueError("a report needs at least one run")
    label, bound, log, s = runs[0]
    replay = replay_figure(runs, max_frames)
    plots = time_figure(runs)
    config = {"displaylogo": False, "responsive": True}
    replay_div = pio.to_html(
        replay,
        validate=False,
        full_html=False,
        include_plotlyjs=True,
        div_id=REPLAY_ID,
        config=config,
        auto_play=False,
    )
    plots_div = pio.to_html(
        _single(json.loads(plots.to_json())),
        validate=False,
        full_html=False,
        include_plotlyjs=False,
        div_id=TIMEPLOTS_ID,
        config=config,
    )
    n = len(log.ticks)
    shown = len(rp.frame_ticks(n, max_frames))
    every = rp.frame_stride(n, max_frames)
    period = _playback_period(log, every)
    title = f"{bound.robot} in {bound.world}: {label}"
    outcome = (
        f"{s.get('outcome', log.outcome)} after {log.ticks[-1].time:.2f} s" if n else log.outcome
    )
    events = "".join(
        f"<details{' open' if k == 0 else ''}><summary>events of {html.escape(r[0])} "
        f"({len(r[2].events)})</summary>"
        f"{events_table(r, 'events' if k == 0 else f'events-{k}')}</details>"
        for k, r in enumerate(runs)
    )
    reason = f" — {html.escape(str(log.reason))}" if log.reason else ""
    body = f"""
<h1>{html.escape(title)}</h1>
<p class="note">outcome: <b>{html.escape(str(outcome))}</b>{reason}</p>
<h2>replay</h2>
<p class="note" id="decimation">The replay shows {_every(every)} ({shown} frames of {n} ticks,
one frame per {period:.3g} s simulated, and always the last tick); the plots below show every tick.
Drag the slider, or click a plot to jump there; ▶ plays at the speed shown
(1× = real time, if the browser keeps up).</p>
{replay_div}
<h2>over time</h2>
<p class="note">The red line is the replay's time.</p>
{plots_div}
<h2>events</h2>
{events}
<h2>summary</h2>
{summary_table(runs)}
"""
    glue = resources.files("cbdsl.report").joinpath("glue.js").read_text(encoding="utf-8")
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
        f'<body>{body}<script data-replay="{REPLAY_ID}" data-plots="{TIMEPLOTS_ID}">'
        f"{glue}</script></body></html>\n"
    )


def _every(k: int) -> str:
    return "every tick" if k == 1 else f"one tick in every {k}"


def write_report(runs: Sequence[Run], path: str | Path, *, max_frames: int = rp.MAX_FRAMES) -> Path:
    """Write the report of ``runs`` — (label, bound policy, RunLog, summary) each, the
    first the main run — to ``path`` as one self-contained HTML file; returns the path."""
    out = Path(path)
    page = build_page(list(runs), max_frames)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(page, encoding="utf-8")
    except OSError as exc:
        raise CbdslIOError(f"cannot write {out}: {exc}") from None
    return out
