"""``cbdsl bench``: the project's one benchmark entry point.

Each suite is a module in this package with ``run(quick: bool) -> list[BenchRecord]``;
:data:`cbdsl.bench.runner.SUITES` lists them. Records compare a measured figure
with its target and, where there is one, with a reference tool measured in the
same run.
"""

from cbdsl.bench.record import BenchRecord, median_time, time_calls
from cbdsl.bench.runner import SUITES, run_suites

__all__ = ["BenchRecord", "SUITES", "median_time", "run_suites", "time_calls"]
