"""``index.html``: a sweep at a glance, linking each run's files.

One self-contained page: the groups' success rates with their Wilson
intervals, the figure (``sweep.png``, beside it), and one table row per run
with its faults and outcome; the run's id links its ``report.html`` where the
sweep wrote reports (``--reports``), else its ``summary.json``. Every value
is escaped.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cbdsl.sweep.spec import PerturbSpec

__all__ = ["overview_html", "write_overview"]

_STYLE = """
body { font-family: sans-serif; margin: 1.5em; }
table { border-collapse: collapse; font-size: 0.85em; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #eee; }
td.ok { background: #dfd; } td.bad { background: #fdd; }
"""

_RUN_COLUMNS = (
    "outcome",
    "sim_time_s",
    "base_contacts",
    "arm_contacts",
    "subject_to_violations",
    "hand_error_max_m",
    "knocks_recovered",
    "retries",
    "delivered",
)


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _groups(stats: Mapping[str, Any]) -> str:
    lines = [
        "<table><tr><th>robot</th><th>world</th><th>mode</th><th>runs</th><th>successes</th>"
        "<th>rate</th><th>Wilson 95 %</th><th>converge p50 [s]</th><th>hand error p95 [m]</th>"
        "<th>runs with contacts (base, arm)</th><th>retried (succeeded)</th></tr>"
    ]
    for g in stats.get("groups", []):
        conv = (g.get("converge_time_s") or {}).get("p50")
        hand = (g.get("hand_error_max_m") or {}).get("p95")
        low, high = g["wilson95"]
        cells = [
            g["robot"],
            g["world"],
            g["mode"],
            g["runs"],
            g["successes"],
            f"{100 * (g['success_rate'] or 0):.1f} %",
            f"{100 * low:.1f}–{100 * high:.1f} %",
            _fmt(conv),
            _fmt(hand),
            f"{g['runs_with_base_contacts']}, {g['runs_with_arm_contacts']}",
            f"{g['runs_with_retries']} ({g['retried_successes']})",
        ]
        lines.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    lines.append("</table>")
    return "\n".join(lines)


def _link(out: Path | None, run_id: str) -> str:
    name = html.escape(run_id)
    if out is None:
        return name
    folder = out / "runs" / run_id
    target = "report.html" if (folder / "report.html").exists() else "summary.json"
    href = html.escape(f"runs/{run_id}/{target}", quote=True)
    return f'<a href="{href}">{name}</a>'


def _runs(rows: Sequence[Mapping[str, Any]], fault_cols: Sequence[str], out: Path | None) -> str:
    head = ["run", "seed", *fault_cols, *_RUN_COLUMNS]
    lines = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        cls = "ok" if r.get("success") else "bad"
        cells = [f"<td>{_link(out, r['id'])}</td>", f"<td>{r['seed']}</td>"]
        cells += [f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in fault_cols]
        cells += [
            f'<td class="{cls}">{html.escape(_fmt(r.get(c)))}</td>'
            if c == "outcome"
            else f"<td>{html.escape(_fmt(r.get(c)))}</td>"
            for c in _RUN_COLUMNS
        ]
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</table>")
    return "\n".join(lines)


def overview_html(
    rows: Sequence[Mapping[str, Any]],
    stats: Mapping[str, Any],
    *,
    fault_cols: Sequence[str] = (),
    plot: str | None = None,
    out: Path | None = None,
) -> str:
    """The page's HTML; ``out`` is the sweep's folder (to find the runs' reports)."""
    title = html.escape(f"sweep of {stats.get('policy') or 'a policy'}")
    perturb = html.escape(str(stats.get("perturbations") or "no perturbations"))
    figure = ""
    if plot:
        figure = f'<p><img src="{html.escape(plot, quote=True)}" alt="sweep figure"></p>'
    done = f"{stats.get('runs_done')} of {stats.get('runs_planned')} runs complete"
    return (
        f"<!doctype html>\n<html><head><meta charset='utf-8'><title>{title}</title>"
        f"<style>{_STYLE}</style></head><body>\n<h1>{title}</h1>\n"
        f"<p>{perturb}; {html.escape(done)}.</p>\n{_groups(stats)}\n{figure}\n"
        f"<h2>Runs</h2>\n{_runs(rows, fault_cols, out)}\n</body></html>\n"
    )


def write_overview(
    path: Path,
    rows: Sequence[Mapping[str, Any]],
    stats: Mapping[str, Any],
    spec: PerturbSpec,
    *,
    plot: str | None,
) -> Path:
    """Write ``index.html`` atomically beside the runs' folder."""
    from cbdsl.report.writers import atomic_path
    from cbdsl.sweep.draw import fault_columns

    text = overview_html(rows, stats, fault_cols=fault_columns(spec), plot=plot, out=path.parent)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
