"""Running a policy as a library stage: load it, run it, read its summary and trajectory.

``cbdsl.load_policy`` and ``cbdsl.run`` are this package's entry points
(``docs/api.md``); ``cbdsl run`` and the REPL's ``:run`` are thin users of it.
Importing it is light: the simulator, Pinocchio and numba load when a policy
is bound or run.
"""

from cbdsl.running.interrupt import RunInterrupted, signals_interrupt
from cbdsl.running.loading import LoadedPolicy, load_policy
from cbdsl.running.runner import Run, run, run_bound, trajectory_columns
from cbdsl.running.settings import BOUNDS, RunSettings, check_setting
from cbdsl.running.summary import RunSummary, summarize, summary_lines

__all__ = [
    "BOUNDS",
    "LoadedPolicy",
    "Run",
    "RunInterrupted",
    "RunSettings",
    "RunSummary",
    "check_setting",
    "load_policy",
    "run",
    "run_bound",
    "signals_interrupt",
    "summarize",
    "summary_lines",
    "trajectory_columns",
]
