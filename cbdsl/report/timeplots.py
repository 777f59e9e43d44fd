"""The report's plots over time, one row each, sharing the time axis and a cursor.

Rows: each controller's potential; each hand target's error against its
tolerance; the arm joints within their limits; the base speed (every run);
each tick's wall time (when the log has it); and the timeline: the active
step as bars and every event of the log by kind. Each row has its own legend,
right of the plots. ``shapes[0]`` is the time cursor the page moves.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cbdsl.report import series
from cbdsl.report.figdata import RUN_COLOURS, Run
from cbdsl.report.log import Event

__all__ = ["time_figure"]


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
    # the time cursor: the page's glue moves shapes[0], so it goes first
    fig.layout.shapes = (
        {
            "type": "line",
            "xref": "x",
            "yref": "paper",
            "x0": start,
            "x1": start,
            "y0": 0,
            "y1": 1,
            "line": {"color": "#d62728", "width": 2},
        },
        *fig.layout.shapes,
    )
    fig.update_layout(
        height=int(sum(heights) + 120),
        margin={"l": 60, "r": 260, "t": 40, "b": 40},
        hovermode="closest",
        barmode="overlay",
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
    errors = series.hand_errors(bound, log)
    joints = series.joint_fractions(bound, log)
    for title, present, draw in (
        (
            "potential φ of each controller (axis to the 99th percentile; double-click: all)",
            pots,
            lambda f, r: _potentials(f, r, t, pots),
        ),
        (
            "hand error [m] against its tolerance (dashed)",
            errors,
            lambda f, r: _errors(f, r, t, errors),
        ),
        (
            "arm joints within their limits (0: lower, 1: upper)",
            joints,
            lambda f, r: _joints(f, r, t, joints),
        ),
    ):
        if present:
            rows.append((title, draw, 230))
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


def _potentials(fig: Any, row: int, t: np.ndarray, values: Mapping[str, np.ndarray]) -> None:
    """The potentials, the axis up to the largest 99th percentile (a few spikes go above)."""
    _lines(fig, row, t, values)
    finite = [v[np.isfinite(v)] for v in values.values()]
    finite = [v for v in finite if len(v)]
    if finite:
        top = max(float(np.percentile(v, 99)) for v in finite)
        low = min(0.0, min(float(v.min()) for v in finite))
        if top > low:
            fig.update_yaxes(range=[low, low + 1.1 * (top - low)], row=row, col=1)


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
                    "color": RUN_COLOURS[n % len(RUN_COLOURS)],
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
        fig.add_hline(
            y=limit,
            line={"color": "black", "dash": "dash", "width": 1},
            annotation_text=f"limit {limit:g} m/s",
            annotation_position="top left",
            row=row,
            col=1,
        )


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
