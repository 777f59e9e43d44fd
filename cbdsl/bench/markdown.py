"""Benchmark records as a Markdown table, for docs/benchmarks.md."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from cbdsl.bench.record import BenchRecord

__all__ = ["markdown_report"]


def _num(v: float | None) -> str:
    return "" if v is None else f"{v:.4g}"


def markdown_report(records: Sequence[BenchRecord], machine: Mapping[str, object]) -> str:
    """The machine line and one table row per record (figure, target, met, reference, ratio)."""
    lines = [
        "Machine: " + ", ".join(f"{k} {v}" for k, v in machine.items()),
        "",
        "| figure | value | unit | target | met | same-run reference | reference value | ratio |",
        "| --- | ---: | --- | ---: | --- | --- | ---: | ---: |",
    ]
    for r in records:
        met = {True: "yes", False: "**no**", None: ""}[r.meets_target]
        lines.append(
            f"| {r.name} | {_num(r.value)} | {r.unit} | {_num(r.target)} | {met} | "
            f"{r.reference or r.note or ''} | {_num(r.reference_value)} | {_num(r.ratio)} |"
        )
    return "\n".join(lines) + "\n"
