"""The 3-D replay of a run as a plotly figure (frames, a slider, play/pause and speeds).

Two scenes: the whole world, and a close-up that follows the base. Static
traces draw the world (obstacle prisms coloured by what they stop, as in
:mod:`cbdsl.world.plot`; the targets), each run's base and hand paths, and the
objects' paths with their grasps and releases. Four animated traces per scene
draw the main run's robot at each shown tick: the arm's links (forward
kinematics), the gripper's jaws, the base's outline and heading, and the
objects (orange while held). Which ticks are shown is
:func:`cbdsl.report.replay.frame_ticks`.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from cbdsl.report import replay as rp
from cbdsl.report.figdata import RUN_COLOURS, Run, single_precision, typed_array
from cbdsl.report.log import RunLog

__all__ = ["playback_period", "replay_figure"]

_OBJECT_COLOUR, _HELD_COLOUR = "#2ca02c", "#ff7f0e"
_TARGET_COLOUR, _BASE_TARGET_COLOUR = "#8e44ad", "#c0392b"
_CLOSEUP_HALF = 0.8  # [m] half-width of the close-up box around the base
_SPEEDS = (0.5, 1.0, 2.0, 4.0)


# ----------------------------------------------------------------- the world


def _prism_mesh(footprint: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, ...]:
    """Vertices (x, y, z) and triangles (i, j, k) of a vertical prism over ``footprint``."""
    from cbdsl.geometry.polygon import ccw, convex_pieces

    ring = list(ccw([(p[0], p[1]) for p in footprint]))  # float (x, y) tuples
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

    # markers (x, y, z [m], label) and polylines ("base" or "hand", their (x, y, z) [m])
    base_pts: list[tuple[Any, ...]] = []
    hand_pts: list[tuple[Any, ...]] = []
    hand_lines: list[tuple[str, Sequence[tuple[float, ...]]]] = []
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
        (hand_pts, _TARGET_COLOUR, "diamond-open", "hand target"),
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
                marker={"color": colour, "size": 6, "symbol": symbol},
                text=[p[3] for p in pts],
                textposition="top center",
                textfont={"color": colour, "size": 11},
                name=label,
                hovertemplate="%{text}: (%{x:.3f}, %{y:.3f}, %{z:.3f}) m<extra></extra>",
            )
        )
    for kind, line in hand_lines:
        a = np.array(line, dtype=float)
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
        colour = RUN_COLOURS[n % len(RUN_COLOURS)]
        q = log.q_history()
        if len(q) and bound.actuation.base is not None:
            xy = q[:, bound.actuation.base][:, :2]
            traces.append(
                go.Scatter3d(
                    x=xy[:, 0],
                    y=xy[:, 1],
                    z=np.full(len(xy), 0.01 if n == 0 else 0.005),  # the main run on top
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
            "x": typed_array(a[:, 0]),
            "y": typed_array(a[:, 1]),
            "z": typed_array(a[:, 2]),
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
        fig, world, zmax, names, playback_period(log, rp.frame_stride(len(log.ticks), max_frames))
    )
    spec = single_precision(json.loads(fig.to_json()))
    frames: list[dict[str, Any]] = []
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


def playback_period(log: RunLog, every: int) -> float:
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
