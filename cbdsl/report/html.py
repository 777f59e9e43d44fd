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

import html
import json
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from cbdsl.errors import CbdslIOError
from cbdsl.report import replay as rp
from cbdsl.report.figdata import Run, single_precision
from cbdsl.report.timeplots import time_figure
from cbdsl.report.view3d import playback_period, replay_figure

__all__ = [
    "REPLAY_ID",
    "TIMEPLOTS_ID",
    "build_page",
    "events_table",
    "summary_table",
    "write_report",
]

#: The HTML ids of the replay and the time plots (the page's glue and tests use them).
REPLAY_ID = "replay"
TIMEPLOTS_ID = "timeplots"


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
        single_precision(json.loads(plots.to_json())),
        validate=False,
        full_html=False,
        include_plotlyjs=False,
        div_id=TIMEPLOTS_ID,
        config=config,
    )
    n = len(log.ticks)
    shown = len(rp.frame_ticks(n, max_frames))
    every = rp.frame_stride(n, max_frames)
    period = playback_period(log, every)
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
