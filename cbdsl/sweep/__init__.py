"""``cbdsl sweep``: many runs of a policy under drawn perturbations, and their statistics.

The stages, one module each: a perturbation spec of distributions
(:mod:`~cbdsl.sweep.spec`), each run's faults drawn from it by seed
(:mod:`~cbdsl.sweep.draw`), the runs planned as the cross product of robots,
worlds, modes and seeds (:mod:`~cbdsl.sweep.plan`), one run as a worker does
it (:mod:`~cbdsl.sweep.worker`), the engines that run them — a local process
pool or Dask distributed (:mod:`~cbdsl.sweep.engines`) — the sweep itself with
resume and interruption (:mod:`~cbdsl.sweep.runner`), and its results:
``sweep.csv`` (:mod:`~cbdsl.sweep.table`), ``sweep.json`` with Wilson
intervals (:mod:`~cbdsl.sweep.aggregate`), ``sweep.png``
(:mod:`~cbdsl.sweep.plot`), ``index.html`` (:mod:`~cbdsl.sweep.overview`) and
the terminal's progress bar (:mod:`~cbdsl.sweep.progress`). See
``docs/robustness.md``.
"""

from cbdsl.sweep.aggregate import aggregate, wilson
from cbdsl.sweep.draw import DrawnFaults, draw_faults
from cbdsl.sweep.engines import make_engine
from cbdsl.sweep.plan import RunTask, SweepPlan, plan_sweep
from cbdsl.sweep.runner import SweepInterrupted, SweepResult, run_sweep
from cbdsl.sweep.spec import PerturbSpec, load_perturb_spec

__all__ = [
    "DrawnFaults",
    "PerturbSpec",
    "RunTask",
    "SweepInterrupted",
    "SweepPlan",
    "SweepResult",
    "aggregate",
    "draw_faults",
    "load_perturb_spec",
    "make_engine",
    "plan_sweep",
    "run_sweep",
    "wilson",
]
