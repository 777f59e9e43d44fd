"""Run the benchmark suites and collect their records."""

from __future__ import annotations

import importlib
import platform
from collections.abc import Sequence

from cbdsl.bench.record import BenchRecord

__all__ = ["SUITES", "machine_summary", "run_suites"]

#: Suite modules, each with ``run(quick: bool) -> list[BenchRecord]``.
SUITES: tuple[str, ...] = (
    "cbdsl.bench.syntax",
    "cbdsl.bench.robot",
    "cbdsl.bench.worlds",
    "cbdsl.bench.armlut",
    "cbdsl.bench.fields",
    "cbdsl.bench.sim",
    "cbdsl.bench.composition",
    "cbdsl.bench.realtime",
    "cbdsl.bench.monitor",
)


def run_suites(quick: bool = False, only: Sequence[str] = ()) -> list[BenchRecord]:
    """Run every suite (or those whose short name is in ``only``) in one process."""
    records: list[BenchRecord] = []
    for name in SUITES:
        short = name.rsplit(".", 1)[-1]
        if only and short not in only:
            continue
        records.extend(importlib.import_module(name).run(quick))
    return records


def machine_summary() -> dict[str, str | int]:
    """The facts a figure needs beside it: CPU, core count, Python and library versions."""
    import os

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count() or 1,
        "python": platform.python_version(),
        "system": f"{platform.system()} {platform.release()}",
    }
