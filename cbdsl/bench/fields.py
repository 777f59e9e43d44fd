"""Benchmark suite ``fields``: relaxing harmonic fields, against CG and pyamg.

Figures (medians over repeated calls on one process; the machine is shared):

* the thesis base grid (49 × 49) with box obstacles, cold, until complete — and
  scipy's conjugate gradient and pyamg's classical AMG on the *same* linear
  system (the Dirichlet problem on the reachable cells), in the same run;
* the 49 × 49 spiral maze (values down to 10⁻⁷¹³; no float64 reference can
  represent it, so there is no ratio);
* the thesis arm grid (32 × 16 × 16 × 16 × 8), cold until complete, with its
  sweeps and time per sweep (two threads, wall clock; and one thread's CPU time,
  which a busy machine does not inflate), against CG and pyamg; the time per
  sweep is compared with a *streaming floor* measured in the same run: one
  pass that moves the bytes a sweep must move at the least (read both colour
  arrays and the counts, write each colour once), with no stencil arithmetic;
* the arm field warm-started after its goal and obstacles shift by one cell
  (emulating a base move): until complete (the anytime relaxation of a re-map,
  target 30 ms) and until converged (informational), with the sweeps of each,
  against a cold relaxation of the same masks;
* the peak memory of relaxing the arm field;
* (full run only) a 7-joint grid at 10 cells per joint, 10⁷ cells.

Times include setting the masks (classification) and the relaxation, as an H
controller pays them; the references' times include their setup. scipy and
pyamg are the ``bench`` extra (``pip install 'cbdsl[bench]'``); without them the
figures are measured alone and say so in their ``note``.
"""

from __future__ import annotations

import importlib
import statistics
import time
from typing import Literal

import numba as nb
import numpy as np

from cbdsl.bench.record import BenchRecord, median_time, time_calls
from cbdsl.fields.field import HarmonicField
from cbdsl.fields.scenarios import Scenario, arm_boxes, base_boxes, spiral_maze, tiago_boxes
from cbdsl.fields.settings import RelaxSettings

__all__ = [
    "REFERENCE_PACKAGES",
    "compared_records",
    "dirichlet_system",
    "missing_references",
    "peak_rss_delta",
    "reference_times",
    "run",
]

_MIB = 1024**2

#: The reference solvers' packages: the ``bench`` extra, not a dependency of cbdsl.
REFERENCE_PACKAGES = ("scipy", "pyamg")


def missing_references() -> str | None:
    """Why the reference solvers cannot run here (a note for the records), or ``None``."""
    missing = []
    for name in REFERENCE_PACKAGES:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if not missing:
        return None
    return (
        f"no same-run reference: {' and '.join(missing)} not installed (pip install 'cbdsl[bench]')"
    )


def dirichlet_system(field: HarmonicField):  # -> (scipy.sparse.csr_matrix, np.ndarray)
    """``A v = b`` of the Dirichlet problem on the field's reachable cells.

    ``A = 2n·I − (adjacency among reachable cells)``, ``b`` = number of goal
    neighbours: symmetric positive definite, the system SOR relaxes (row-scaled).
    """
    import scipy.sparse as sp

    status = np.asarray(field.status).ravel()
    grid = field.grid
    n = grid.ndim
    free = np.flatnonzero(status == 2)
    index = np.full(status.size, -1, np.int64)
    index[free] = np.arange(free.size)
    coords = np.unravel_index(free, grid.shape)
    rows, cols = [], []
    b = np.zeros(free.size)
    for k, stride in enumerate(grid.strides):
        for side in (-1, 1):
            ck = coords[k] + side
            ok = (ck >= 0) & (ck < grid.cells[k])
            nbr = free[ok] + side * stride
            st = status[nbr]
            src = np.flatnonzero(ok)
            is_free = st == 2
            rows.append(src[is_free])
            cols.append(index[nbr[is_free]])
            np.add.at(b, src[st == 1], 1.0)
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    a = sp.csr_matrix((-np.ones(r.size), (r, c)), shape=(free.size, free.size))
    a = a + sp.identity(free.size, format="csr") * (2 * n)
    return a.tocsr(), b


_PEAK_SCRIPT = """
import sys
from cbdsl.fields.field import HarmonicField
from cbdsl.fields.scenarios import SCENARIOS, base_boxes

def status(key):
    with open('/proc/self/status', encoding='utf-8') as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    raise OSError(key)

warm = base_boxes()  # load the compiled kernels first, so only the field's arrays count
f = HarmonicField(warm.grid)
f.set_masks(warm.obstacles, warm.goals)
f.relax()
sc = SCENARIOS[sys.argv[1]]()
try:
    with open('/proc/self/clear_refs', 'w') as f:
        f.write('5')  # reset the high-water mark to the current resident size
except OSError:
    pass
before = status('VmRSS')
field = HarmonicField(sc.grid)
field.set_masks(sc.obstacles, sc.goals)
field.relax(warm=False)
print(status('VmHWM'))
print(before)
"""


def peak_rss_delta(scenario: str) -> float | None:
    """Peak resident memory a cold relaxation of ``scenario`` adds [bytes] (Linux only).

    Measured in a fresh interpreter (``VmHWM`` after the relaxation minus the
    resident size before it), so that memory an earlier field freed to the
    allocator does not hide the cost. ``None`` where ``/proc`` is missing.
    """
    import subprocess
    import sys
    from pathlib import Path

    if not Path("/proc/self/status").exists():
        return None
    root = str(Path(__file__).resolve().parents[2])
    out = subprocess.run(
        [sys.executable, "-c", _PEAK_SCRIPT, scenario],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "PYTHONPATH": root},
        check=False,
    )
    if out.returncode != 0:
        return None
    hwm, before = (int(v) for v in out.stdout.split())
    return float(hwm - before)


def _cold(
    scenario: Scenario,
    settings: RelaxSettings | None = None,
    until: Literal["converged", "complete"] = "converged",
):
    """The field and a timed call: set the masks and relax cold ``until`` (complete always)."""
    field = HarmonicField(scenario.grid, settings)

    def go() -> None:
        field.set_masks(scenario.obstacles, scenario.goals)
        report = field.relax(warm=False, until=until)
        if not (report.complete and (report.converged or until == "complete")):
            raise RuntimeError(f"{scenario.name}: {report.reason}")

    return field, go


def reference_times(
    field: HarmonicField, tol: float, repeats: int, amg: bool = True
) -> dict[str, float]:
    """Median seconds of scipy CG and pyamg (setup + solve) on the field's system.

    Empty when they are not installed (:func:`missing_references`).
    """
    if missing_references() is not None:
        return {}
    import pyamg  # optional: the bench extra
    import scipy.sparse.linalg as spla

    a, b = dirichlet_system(field)
    out = {}

    def cg() -> None:
        _, info = spla.cg(a, b, rtol=tol, maxiter=100_000)
        if info != 0:
            raise RuntimeError("scipy CG did not converge")

    def rs_amg() -> None:
        ml = pyamg.ruge_stuben_solver(a)
        ml.solve(b, tol=tol, maxiter=500)

    out["scipy CG"] = median_time(cg, repeats)
    if amg:
        out["pyamg"] = median_time(rs_amg, max(1, repeats // 2), warmup=0)
    return out


def compared_records(name: str, seconds: float, target: float | None, refs: dict[str, float]):
    """The figure, and one record a reference; without references, a note says why."""
    ms = seconds * 1e3
    note = None if refs else missing_references()
    recs = [BenchRecord.compare(name, ms, "ms", target=target, note=note)]
    for ref, t in refs.items():
        recs.append(
            BenchRecord.compare(
                f"{name} vs {ref}", ms, "ms", reference=ref, reference_value=t * 1e3
            )
        )
    return recs


def _warm(scenario: Scenario, repeats: int) -> dict[str, float]:
    """Median seconds and sweeps of warm re-relaxations after one-cell shifts, and cold.

    Each shift starts from a converged field (the base moved once the field had
    settled): ``complete`` is set_masks + ``relax(warm=True, until="complete")``
    (the anytime relaxation an H controller does on a re-map), ``converged`` is
    set_masks + ``relax(warm=True)`` (until ``tol``, the figure before the anytime
    rule). Each has its like-for-like reference: a cold relaxation of the shifted
    masks with the same stopping rule (``cold_complete``, ``cold_converged``).
    """
    moved = scenario.shifted(axis=0, by=1)
    field = HarmonicField(scenario.grid)
    field.set_masks(scenario.obstacles, scenario.goals)
    field.relax(warm=False)
    states = [moved, scenario]
    out: dict[str, list[float]] = {}
    untils: tuple[Literal["complete", "converged"], ...] = ("complete", "converged")
    for until in untils:
        times: list[float] = []
        sweeps: list[float] = []
        for i in range(repeats + 1):
            s = states[i % 2]
            t0 = time.perf_counter()
            field.set_masks(s.obstacles, s.goals)
            rep = field.relax(warm=True, until=until)
            dt = time.perf_counter() - t0
            if not rep.complete or (until == "converged" and not rep.converged):
                raise RuntimeError(f"warm relax until {until}: {rep.reason}")
            if i:  # the first shift warms the caches
                times.append(dt)
                sweeps.append(rep.sweeps)
            if field.refinable:
                field.relax(warm=True)  # converge before the next shift (not timed)
        out[f"{until}_s"] = times
        out[f"{until}_sweeps"] = sweeps
    result = {k: statistics.median(v) for k, v in out.items()}
    for until in ("complete", "converged"):
        cold_field, cold = _cold(moved, until=until)
        result[f"cold_{until}_s"] = median_time(cold, repeats)
        result[f"cold_{until}_sweeps"] = cold_field.relax(warm=False, until=until).sweeps
    return result


def run(quick: bool) -> list[BenchRecord]:
    repeats = 3 if quick else 9
    records: list[BenchRecord] = []

    base = base_boxes()
    field, go = _cold(base)
    t = median_time(go, repeats * 5)
    refs = reference_times(field, 1e-8, repeats * 3)
    records += compared_records("fields.base_49x49.cold_until_complete", t, 2.0, refs)
    records.append(
        BenchRecord.compare("fields.base_49x49.sweeps", field.relax(False).sweeps, "sweeps")
    )

    maze = spiral_maze(49)
    field, go = _cold(maze)
    records.append(
        BenchRecord.compare(
            "fields.maze_49x49.cold_until_complete", median_time(go, repeats * 5) * 1e3, "ms"
        )
    )

    arm = arm_boxes()
    field, go = _cold(arm)
    times = time_calls(go, repeats)
    t = statistics.median(times)
    report = field.relax(warm=False)
    refs = reference_times(field, 1e-8, 1 if quick else 3, amg=not quick)
    records += compared_records("fields.arm_5d.cold_until_complete", t, 150.0, refs)
    records.append(BenchRecord.compare("fields.arm_5d.sweeps", report.sweeps, "sweeps"))
    per_sweep, floor = _sweep_time(field, arm, repeats)
    records.append(
        BenchRecord.compare(
            "fields.arm_5d.per_sweep",
            per_sweep * 1e3,
            "ms",
            target=0.5,
            reference="streaming floor: the bytes of a sweep, no stencil",
            reference_value=floor * 1e3,
        )
    )
    cpu_sweep = _cpu_sweep_time(field, arm, repeats)
    records.append(
        BenchRecord.compare("fields.arm_5d.per_sweep_one_core_cpu", cpu_sweep * 1e3, "ms")
    )

    warm = _warm(arm, repeats)
    for until, timed, swept, target in (
        ("complete", "warm_after_1_cell_shift", "warm_sweeps", 30.0),
        (
            "converged",
            "warm_until_converged_after_1_cell_shift",
            "warm_until_converged_sweeps",
            None,
        ),
    ):
        records.append(
            BenchRecord.compare(
                f"fields.arm_5d.{timed}",
                warm[f"{until}_s"] * 1e3,
                "ms",
                target=target,
                reference=f"cold relax until {until}, same masks",
                reference_value=warm[f"cold_{until}_s"] * 1e3,
            )
        )
        records.append(
            BenchRecord.compare(
                f"fields.arm_5d.{swept}",
                warm[f"{until}_sweeps"],
                "sweeps",
                reference=f"cold sweeps until {until}",
                reference_value=warm[f"cold_{until}_sweeps"],
            )
        )

    peak = peak_rss_delta("arm")
    if peak is not None:
        records.append(
            BenchRecord.compare("fields.arm_5d.peak_memory", peak / _MIB, "MiB", target=1024.0)
        )
    records.append(BenchRecord.compare("fields.arm_5d.held_arrays", field.nbytes / _MIB, "MiB"))

    if not quick:
        tiago = tiago_boxes()
        tfield, tgo = _cold(tiago)
        records.append(
            BenchRecord.compare(
                "fields.tiago_7d_1e7.cold_until_complete", median_time(tgo, 2, warmup=1) * 1e3, "ms"
            )
        )
        records.append(
            BenchRecord.compare("fields.tiago_7d_1e7.sweeps", tfield.relax(False).sweeps, "sweeps")
        )
    return records


@nb.njit(cache=True, parallel=True)
def _triad(x: np.ndarray, y: np.ndarray, c: np.ndarray) -> None:
    for p in nb.prange(x.size):
        x[p] = 0.5 * x[p] + 0.5 * y[p] + c[p]


def _stream_floor(vals: np.ndarray, counts: np.ndarray, repeats: int) -> float:
    """Seconds per "sweep" of a plain triad over arrays shaped like the packed colours.

    Each colour array is read with the other and the counts and written once,
    the least traffic a red-black sweep needs. Fresh arrays of ones, so that no
    subnormal value slows the arithmetic: this measures bytes, not the field.
    """
    x = np.ones_like(vals)
    c = np.zeros_like(counts)

    def twenty() -> None:
        for _ in range(20):
            _triad(x[0], x[1], c[0])
            _triad(x[1], x[0], c[1])

    twenty()
    return median_time(twenty, repeats) / 20


def _packed(field: HarmonicField, scenario: Scenario):  # -> (module, layout, vals, counts, inv)
    """The field's values and counts packed into its layout, ready for timed sweeps."""
    geom = field._geom
    redblack = geom.kernels  # the layout's module: padded or compact
    status = np.asarray(field.status).ravel()
    cnt = (status == 2).astype(np.uint8) * (2 * scenario.grid.ndim)
    vals, counts = redblack.pack(geom.layout, np.asarray(field.values).ravel().copy(), cnt)
    return redblack, geom.layout, vals, counts, 1.0 / (2 * scenario.grid.ndim)


def _twenty_sweeps(field: HarmonicField, scenario: Scenario, chunks: int):
    redblack, layout, vals, counts, inv = _packed(field, scenario)

    def twenty() -> None:
        for _ in range(20):
            redblack.sweep(layout, vals, counts, 1.6, 1e-6, inv, False, True, chunks)

    return twenty, vals, counts


def _sweep_time(field: HarmonicField, scenario: Scenario, repeats: int) -> tuple[float, float]:
    """Seconds per red-black sweep on the field's grid (a fixed 20-sweep run, all
    threads), and the streaming floor of the same arrays (:func:`_stream_floor`)."""
    twenty, vals, counts = _twenty_sweeps(field, scenario, 32 * nb.get_num_threads())
    return median_time(twenty, repeats) / 20, _stream_floor(vals, counts, repeats)


def _cpu_sweep_time(field: HarmonicField, scenario: Scenario, repeats: int) -> float:
    """The CPU time of one single-threaded sweep (``time.thread_time``): waiting for a
    busy core does not inflate it, so it stays comparable between runs on a shared
    machine."""
    twenty, _vals, _counts = _twenty_sweeps(field, scenario, 1)
    twenty()
    cpu = []
    for _ in range(repeats):
        t0 = time.thread_time()
        twenty()
        cpu.append(time.thread_time() - t0)
    return statistics.median(cpu) / 20
