"""Relaxing one boundary problem (Dirichlet or Neumann) to a relative tolerance.

:func:`solve` takes the cell classification of a field and returns ``V = 1 − U``
for one boundary condition, cold or warm-started from a previous solution:

1. Cells held fixed: goals at 1; obstacles, the artificial boundary and cells
   cut off from every goal at 0; in the Neumann problem also the cells of a
   component walled in by obstacles, whose exact Neumann potential is flat at
   the goal value 1.
2. Initial guess for every relaxed cell: ``ρⁿ^d`` with ``d`` its distance to the
   goal and ``ρₙ = n − √(n² − 1)`` the decay per cell along a corridor one cell
   wide, so early iterates already descend toward the goal. A warm start keeps
   the previous values and resets only the cells whose status changed.
3. The method: the vectorised red-black sweep (on the mask-free padded layout of
   :mod:`cbdsl.fields.padded` where its ghosts are few, else the compact layout of
   :mod:`cbdsl.fields.redblack`),
   unless the guess says values would fall below about ``2⁻³⁰⁰`` — then, and
   whenever the fast path does not settle within its budget or its values leave
   float64's comfortable range, the distance-ordered sweep with per-cell
   exponents (:mod:`cbdsl.fields.levels`).

Every loop is bounded by the sweep budget of :class:`~cbdsl.fields.settings.RelaxSettings`.
"""

from __future__ import annotations

import functools
import math
import time
import types
from collections.abc import Callable
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from cbdsl.fields import extended, levels, padded, redblack
from cbdsl.fields.grid import GridSpec
from cbdsl.fields.settings import optimal_omega
from cbdsl.fields.topology import CellStatus, neighbour_bits

_FREE = np.uint8(CellStatus.FREE)
_GOAL = np.uint8(CellStatus.GOAL)
_OBSTACLE = np.uint8(CellStatus.OBSTACLE)

__all__ = [
    "Classification",
    "Geometry",
    "LEVELS_OMEGA",
    "OMEGA_SCALE",
    "PROBE_EVERY",
    "Relaxation",
    "Solution",
    "SweepTimes",
    "WIDE_RANGE_BITS",
    "corridor_decay",
    "default_omega",
    "max_relative_residual",
    "solve",
    "sweep_adaptively",
]

#: Guessed ranges beyond ``2^-WIDE_RANGE_BITS`` take the distance-ordered wide-range path.
WIDE_RANGE_BITS = 300

#: ω of the distance-ordered sweep when the settings leave it automatic (measured).
LEVELS_OMEGA = 1.5

#: Measured correction of Young's optimal ω for the red-black sweep (see ``default_omega``).
OMEGA_SCALE = 0.92

#: A relaxation on several cores times the single-core sweep once every this many sweeps.
PROBE_EVERY = 24

# values below this leave the fast path (subnormals lose relative precision)
_FLOAT_FLOOR = 2.0**-960


def corridor_decay(n: int) -> float:
    """``ρₙ = n − √(n² − 1)``: the discrete harmonic decay per cell along a 1-cell corridor."""
    return n - math.sqrt(n * n - 1.0)


@functools.lru_cache(maxsize=8)
def _shared_bits(cells: tuple[int, ...]) -> np.ndarray:
    """The neighbour bits of a grid of ``cells`` (read-only, one array per shape)."""
    bits = neighbour_bits(np.asarray(cells, np.int64))
    bits.flags.writeable = False
    return bits


@functools.lru_cache(maxsize=8)
def _shared_times(cells: tuple[int, ...]) -> SweepTimes:
    """What the sweeps of a grid of ``cells`` have measured in this process (timing only:
    the two modes give the same values, bit for bit)."""
    return SweepTimes()


@functools.lru_cache(maxsize=8)
def _shared_layout(cells: tuple[int, ...]) -> redblack.RedBlackLayout | padded.PaddedLayout:
    """The red-black layout of a grid of ``cells`` (one per shape, its arrays read-only).

    Every H controller of an arm holds a field on the same grid (one per sequence
    step); the layout depends on the shape alone, so they share it: building it
    took a new field's first relaxation 20–30 ms, and each copy 8–16 MiB.
    """
    layout = (padded if padded.suits(cells) else redblack).build_layout(cells)
    for value in vars(layout).values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return layout


@dataclass
class Geometry:
    """The neighbour structure of one grid, shared by every mask set on it.

    The neighbour bits and the red-black layout depend on the grid's shape only
    and are shared by every geometry of that shape (read-only arrays).
    """

    grid: GridSpec
    shape: np.ndarray = field(init=False)
    strides: np.ndarray = field(init=False)
    bits: np.ndarray = field(init=False)
    _layout: redblack.RedBlackLayout | padded.PaddedLayout | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.shape = np.asarray(self.grid.cells, np.int64)
        self.strides = np.asarray(self.grid.strides, np.int64)
        self.bits = _shared_bits(tuple(int(c) for c in self.grid.cells))

    @property
    def ndim(self) -> int:
        return self.grid.ndim

    @property
    def kernels(self) -> types.ModuleType:
        """The module of the red-black layout this grid uses (same functions in both)."""
        return padded if padded.suits(self.grid.cells) else redblack

    @property
    def layout(self) -> redblack.RedBlackLayout | padded.PaddedLayout:
        """The red-black layout, built on first use."""
        if self._layout is None:
            self._layout = _shared_layout(tuple(int(c) for c in self.grid.shape))
        return self._layout

    @property
    def parallel(self) -> bool:
        return self.grid.size >= redblack.PARALLEL_MIN_CELLS

    @property
    def nbytes(self) -> int:
        lay = self._layout.nbytes if self._layout is not None else 0
        return int(self.bits.nbytes + lay)


@dataclass
class Classification:
    """The status of every cell (flat, natural order) and its distance to a goal."""

    status: np.ndarray
    dist: np.ndarray
    dmax: int
    #: for the Neumann problem: reachable cells whose component touches the grid edge
    anchored: np.ndarray | None = None


@dataclass
class Solution:
    """``V = M·2^E`` in natural order (``E`` is ``None`` on the fast path)."""

    m: np.ndarray
    e: np.ndarray | None
    sweeps: int
    method: str
    settled: bool
    #: the status array the solution was computed for (for warm starts)
    status: np.ndarray
    #: per cell: 0 if held fixed, else the number of terms of its average
    cnt: np.ndarray
    #: the largest relative residual at the end, when the solver measured it
    residual: float | None = None


@nb.njit(cache=True)
def _prepare_range(
    status,
    anchored,
    use_anchor,
    neumann,
    bits,
    strides,
    dist,
    table,
    warm_m,
    warm_status,
    has_warm,
    m,
    cnt,
    lo,
    hi,
):
    n = strides.size
    for cc in range(lo, hi):
        st = status[cc]
        if st == _FREE and (not use_anchor or anchored[cc]):
            k = 2 * n
            if neumann:
                c = np.uint64(cc)
                b = bits[c]
                for d in range(n):
                    sd = np.uint64(strides[d])
                    if b & (1 << (2 * d)) and status[c - sd] == _OBSTACLE:
                        k -= 1
                    if b & (1 << (2 * d + 1)) and status[c + sd] == _OBSTACLE:
                        k -= 1
            cnt[cc] = k
            if has_warm and warm_status[cc] == st and warm_m[cc] > 0.0:
                m[cc] = warm_m[cc]
            else:
                m[cc] = table[dist[cc]]
        else:
            cnt[cc] = 0
            # goals, and the cells of a walled-in Neumann component, sit at the goal value
            m[cc] = 1.0 if (st == _GOAL or st == _FREE) else 0.0  # noqa: SIM109


@nb.njit(cache=True, parallel=True)
def _prepare_parallel(
    status,
    anchored,
    use_anchor,
    neumann,
    bits,
    strides,
    dist,
    table,
    warm_m,
    warm_status,
    has_warm,
    m,
    cnt,
    chunks,
):
    size = status.size
    for t in nb.prange(chunks):
        _prepare_range(
            status,
            anchored,
            use_anchor,
            neumann,
            bits,
            strides,
            dist,
            table,
            warm_m,
            warm_status,
            has_warm,
            m,
            cnt,
            size * t // chunks,
            size * (t + 1) // chunks,
        )


@nb.njit(cache=True)
def _min_relaxed(m, cnt):
    low = math.inf
    for c in range(m.size):
        if cnt[c] != 0 and not m[c] >= low:
            low = m[c]
    return low


def _prepare(
    geom: Geometry,
    cls: Classification,
    neumann: bool,
    warm: Solution | None,
    wide: bool,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """``(M, E, cnt)``: starting values (warm where still valid, else the guess) and counts.

    ``cnt`` is 0 for cells held fixed, else the number of terms of the cell's
    average (see :func:`cbdsl.fields.redblack.relax_counts`).
    """
    size = cls.status.size
    use_anchor = neumann and cls.anchored is not None
    anchored_arr = cls.anchored if cls.anchored is not None else np.zeros(1, np.bool_)
    rho = corridor_decay(geom.ndim)
    table = np.ones(cls.dmax + 1) if wide else rho ** np.arange(cls.dmax + 1, dtype=np.float64)
    has_warm = warm is not None and not wide
    warm_m = warm.m if has_warm else np.zeros(1)
    warm_status = warm.status if has_warm else np.zeros(1, np.uint8)
    m = np.empty(size)
    cnt = np.empty(size, np.uint8)
    args = (
        cls.status,
        anchored_arr,
        use_anchor,
        neumann,
        geom.bits,
        geom.strides,
        cls.dist,
        table,
        warm_m,
        warm_status,
        has_warm,
        m,
        cnt,
    )
    if geom.parallel:
        _prepare_parallel(*args, _chunks())
    else:
        _prepare_range(*args, 0, size)
    if not wide:
        return m, None, cnt
    relaxed = cnt != 0
    m, e = extended.normalise(m)
    log2_guess = cls.dist[relaxed].astype(np.float64) * math.log2(rho)
    m[relaxed], e[relaxed] = extended.from_log2(log2_guess)
    if warm is not None:
        keep = relaxed & (warm.status == cls.status) & (warm.m > 0)
        wm, we = (warm.m, warm.e) if warm.e is not None else extended.normalise(warm.m)
        m[keep], e[keep] = wm[keep], we[keep]
    return m, e, cnt


def _chunks() -> int:
    """Work items per parallel loop: many more than threads, so a busy core delays little."""
    return 32 * nb.get_num_threads()


def _rb_budget(grid: GridSpec, dmax: int, max_sweeps: int) -> int:
    """Sweeps the fast path gets before the wide-range path takes over."""
    return min(max_sweeps, 200 + 20 * max(*grid.cells, dmax))


@dataclass
class SweepTimes:
    """What :func:`sweep_adaptively` has measured so far: kept between the chunks of one
    relaxation, so that a chunk of a few sweeps does not probe the other mode every time."""

    #: smoothed wall time per sweep [s], by "parallel?"
    seconds: dict[bool, float] = field(default_factory=lambda: {True: 0.0, False: math.inf})
    #: sweeps timed so far
    sweeps: int = 0


def sweep_adaptively(
    sweep: Callable[[int], int],
    chunks: int,
    budget: int,
    probe_every: int = PROBE_EVERY,
    clock: Callable[[], float] = time.perf_counter,
    times: SweepTimes | None = None,
) -> tuple[int, bool]:
    """Sweep until no cell is unsettled or ``budget`` sweeps; ``(sweeps, settled)``.

    ``sweep(chunks)`` runs one sweep on all cores (``chunks > 1``) or on one
    (``chunks = 1``) and returns its unsettled count; both give the same values bit
    for bit, so the choice only changes the time. Each sweep runs in the mode that
    was faster lately (wall clock, smoothed); every ``probe_every`` sweeps the other
    mode is timed once. Where other processes hold the cores, a parallel sweep waits
    for its slowest thread, and serial can win; idle, parallel is about twice as fast
    (docs/benchmarks.md has the figures). ``clock`` [s]; ``times``: the measurements of
    earlier calls, carried on (a fresh start by default).
    """
    times = times if times is not None else SweepTimes()
    seconds = times.seconds
    parallel = seconds[True] <= seconds[False]
    for k in range(1, budget + 1):
        n = times.sweeps + 1
        use = parallel if n % probe_every != 2 else not parallel
        t0 = clock()
        unsettled = sweep(chunks if use else 1)
        dt = clock() - t0
        times.sweeps = n
        seconds[use] = (
            dt if not math.isfinite(seconds[use]) or n == 1 else 0.5 * (seconds[use] + dt)
        )
        parallel = seconds[True] <= seconds[False]
        if unsettled == 0:
            return k, True
    return budget, False


def _fast_attempts(neumann: bool) -> tuple[bool, ...]:
    """Drift limiter settings the fast path tries, in order.

    Dirichlet: limited (narrow corridors decay exponentially). Neumann: first
    unlimited — corridors between reflecting walls carry a linear potential,
    where the limiter would needlessly fall back to Gauss–Seidel near the
    boundary — then limited, for corridors along the grid's edge, which decay.
    """
    return (False, True) if neumann else (True,)


class Relaxation:
    """One boundary problem relaxed in bounded chunks: :func:`solve`, resumable.

    :meth:`advance` sweeps at most a given number of times more and can be called
    again: the chunks together take exactly the sweeps one call with the whole
    budget takes (the same attempts, fallbacks and stopping sweep, bit for bit),
    so a caller may look at the field between chunks — to stop once it is
    complete — without changing where the relaxation ends. On the fast path the
    packed red-black arrays are kept between chunks (no re-packing);
    :meth:`solution` writes them back to natural order when asked.
    """

    def __init__(
        self,
        geom: Geometry,
        cls: Classification,
        *,
        neumann: bool,
        omega: float | None,
        tol: float,
        max_sweeps: int,
        warm: Solution | None = None,
    ) -> None:
        self.geom = geom
        self.cls = cls
        self.neumann = neumann
        self.tol = tol
        self.max_sweeps = max_sweeps
        self.sweeps = 0
        #: the relative residual reached ``tol`` (and the values are in range)
        self.settled = False
        #: nothing more to do: settled, or out of sweeps
        self.finished = False
        self._omega = omega
        self._inv = 1.0 / (2 * geom.ndim)
        guess_bits = cls.dmax * -math.log2(corridor_decay(geom.ndim))
        wide = (not neumann and guess_bits > WIDE_RANGE_BITS) or (
            warm is not None and warm.e is not None
        )
        self._warm = warm
        self._attempts = [] if wide else list(_fast_attempts(neumann))
        self._m = np.zeros(0)
        self._e: np.ndarray | None = None
        self._cnt = np.zeros(0, np.uint8)
        # fast path: the packed arrays, the drift limiter, this attempt's budget and sweeps
        self._packed: tuple[np.ndarray, np.ndarray] | None = None
        self._stale = False  # the packed arrays are ahead of the natural-order values
        self._limit = False
        self._budget = 0
        self._attempt_sweeps = 0
        self._order: np.ndarray | None = None  # wide path: the distance order
        self._residual: float | None = None  # measured since the last sweep
        # parallel or serial sweeps: measured over the chunks, and over every relaxation
        # of this grid's shape in the process (a fresh start sweeps once in each mode)
        self._times = _shared_times(tuple(int(c) for c in geom.grid.cells))
        self._next_phase()

    @property
    def method(self) -> str:
        return "distance-order" if self._order is not None else "red-black"

    def _next_phase(self) -> None:
        """Start the next fast attempt, or else the wide-range path from the guess."""
        geom, cls = self.geom, self.cls
        if self._attempts:
            self._limit = self._attempts.pop(0)
            warm = self._warm
            if not self._attempts:
                self._warm = None  # no later attempt restarts from it
            self._m, _, self._cnt = _prepare(geom, cls, self.neumann, warm, wide=False)
            self._budget = _rb_budget(geom.grid, cls.dmax, self.max_sweeps - self.sweeps)
            self._attempt_sweeps = 0
            self._packed = geom.kernels.pack(geom.layout, self._m, self._cnt)
            self._stale = False
            return
        # the wide-range path: from the warm values if they were wide, else from the guess
        self._packed = None
        warm, self._warm = self._warm, None
        self._m, self._e, self._cnt = _prepare(geom, cls, self.neumann, warm, wide=True)
        self._order = levels.distance_order(cls.dist, self._cnt != 0, cls.dmax)
        self._budget = max(self.max_sweeps - self.sweeps, 1)
        self._attempt_sweeps = 0

    def advance(self, max_sweeps: int) -> int:
        """Sweep at most ``max_sweeps`` more times (fewer once finished); the sweeps taken."""
        done = 0
        if not self.finished and max_sweeps > 0:
            self._residual = None
        while not self.finished and done < max_sweeps:
            k = min(max_sweeps - done, self._budget - self._attempt_sweeps)
            if self._order is not None:
                assert self._e is not None
                k, settled = levels.sweep_loop(
                    self._m,
                    self._e,
                    self.geom.bits,
                    self.geom.strides,
                    self._order,
                    self._cnt,
                    self._omega if self._omega is not None else LEVELS_OMEGA,
                    self.tol,
                    self._inv,
                    self.neumann,
                    True,
                    k,
                )
                self._count(k)
                done += k
                if settled or self._attempt_sweeps >= self._budget:
                    self.settled = settled
                    self.finished = True
                continue
            k, settled = self._sweep_fast(k)
            self._count(k)
            done += k
            if not settled and self._attempt_sweeps < self._budget:
                continue  # the chunk ended inside the attempt
            self._unpack()
            in_range = _min_relaxed(self._m, self._cnt) > _FLOAT_FLOOR
            if settled and in_range:
                self.settled = self.finished = True
            elif self.sweeps >= self.max_sweeps:
                self.finished = True
            else:
                self._next_phase()
        return done

    def _count(self, k: int) -> None:
        self.sweeps += k
        self._attempt_sweeps += k

    def _sweep_fast(self, budget: int) -> tuple[int, bool]:
        geom = self.geom
        rb = geom.kernels
        layout = geom.layout
        assert self._packed is not None
        vals, counts = self._packed
        self._stale = True
        omega = self._omega if self._omega is not None else default_omega(geom.grid)
        args = (omega, self.tol, self._inv, self.neumann, self._limit)
        if geom.parallel:

            def sweep(chunks: int) -> int:
                return rb.sweep(layout, vals, counts, *args, chunks)

            return sweep_adaptively(sweep, _chunks(), budget, times=self._times)
        return rb.sweep_loop(layout, vals, counts, *args, budget)

    def _unpack(self) -> None:
        if self._stale and self._packed is not None:
            self.geom.kernels.unpack(self.geom.layout, self._packed[0], self._m)
            self._stale = False

    @property
    def packed(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The fast path's packed ``(values, counts)`` now (``None`` on the wide path)."""
        return self._packed

    @property
    def nbytes(self) -> int:
        """Bytes of the packed arrays held between chunks (0 once finished or wide)."""
        return 0 if self._packed is None else int(sum(a.nbytes for a in self._packed))

    def residual(self) -> float:
        """``max |GS(V) − V| / GS(V)`` over the relaxed cells now (0 if none)."""
        if self._residual is None:
            if self._packed is not None and self.geom.kernels is padded:
                vals, counts = self._packed
                # on one core: as fast as a sweep there (2.6 ms on the thesis arm), where
                # on two a busy core held it to 24–31 ms at load 3–7
                self._residual = padded.max_relative_residual(
                    self.geom.layout, vals, counts, self._inv, self.neumann, parallel=False
                )
            else:
                sol = self.solution()
                self._residual = max_relative_residual(self.geom, self.cls, sol, self.neumann)
        return self._residual

    def solution(self) -> Solution:
        """The values now, in natural order (the relaxation may go on from them)."""
        self._unpack()
        if self.finished:
            self._packed = None  # nothing more to sweep: free the packed arrays
        return Solution(
            self._m,
            self._e,
            self.sweeps,
            self.method,
            self.settled,
            self.cls.status,
            self._cnt,
            self._residual,
        )


def solve(
    geom: Geometry,
    cls: Classification,
    *,
    neumann: bool,
    omega: float | None,
    tol: float,
    max_sweeps: int,
    warm: Solution | None = None,
) -> Solution:
    """Relax ``V`` for one boundary condition until settled or out of sweeps."""
    run = Relaxation(
        geom, cls, neumann=neumann, omega=omega, tol=tol, max_sweeps=max_sweeps, warm=warm
    )
    run.advance(max_sweeps)
    run.residual()
    return run.solution()


def default_omega(grid: GridSpec) -> float:
    """ω of the red-black sweep when the settings leave it automatic.

    Young's optimum for the empty box (:func:`~cbdsl.fields.settings.optimal_omega`)
    overshoots once obstacles and goals shorten the domain; scaling its excess over
    1 by :data:`OMEGA_SCALE` lands near the measured optimum of both thesis grids
    (``docs/fields.md``: base 1.81 against a measured 1.75–1.8, arm 1.60 against
    1.60). The Neumann problem uses the same ω.
    """
    return 1.0 + OMEGA_SCALE * (optimal_omega(grid.cells) - 1.0)


@nb.njit(cache=True, error_model="numpy")
def _residual_plain(M, cnt, bits, strides, inv, neumann, lo, hi):
    """:func:`_residual_range` for float64 values: selects, no branches in the sum."""
    n = strides.size
    worst = 0.0
    for cc in range(lo, hi):
        c = np.uint64(cc)
        m = bits[c]
        s = 0.0
        for k in range(n):
            st = np.uint64(strides[k])
            a = M[c - st] if m & (1 << (2 * k)) else 0.0
            b = M[c + st] if m & (1 << (2 * k + 1)) else 0.0
            s += a + b
        k = cnt[c]
        gs = s / np.float64(k + np.uint8(k == 0)) if neumann else s * inv
        r = abs(gs - M[c]) / gs if k != 0 else 0.0
        worst = r if r > worst else worst
    return worst


@nb.njit(cache=True)
def _residual_range(M, E, ext, cnt, bits, strides, inv, neumann, lo, hi):
    if not ext:
        return _residual_plain(M, cnt, bits, strides, inv, neumann, lo, hi)
    n = strides.size
    worst = 0.0
    for cc in range(lo, hi):
        if cnt[cc] == 0:
            continue
        c = np.uint64(cc)
        m = bits[c]
        s = 0.0
        for k in range(n):
            st = np.uint64(strides[k])
            for side in range(2):
                if m & (1 << (2 * k + side)):
                    j = c + st if side else c - st
                    a = M[j]
                    if ext and a != 0.0:
                        a = math.ldexp(a, max(min(E[j] - E[c], 1000), -1100))
                    s += a
        gs = s / cnt[c] if neumann else s * inv
        r = abs(gs - M[c]) / gs if gs > 0.0 else math.inf
        worst = r if r > worst else worst
    return worst


@nb.njit(cache=True, parallel=True)
def _residual_parallel(M, E, ext, cnt, bits, strides, inv, neumann, chunks):
    size = M.size
    part = np.zeros(chunks)
    for t in nb.prange(chunks):
        lo = size * t // chunks
        hi = size * (t + 1) // chunks
        part[t] = _residual_range(M, E, ext, cnt, bits, strides, inv, neumann, lo, hi)
    return part.max()


def max_relative_residual(
    geom: Geometry, cls: Classification, sol: Solution, neumann: bool
) -> float:
    """``max |GS(V)ᵢ − Vᵢ| / GS(V)ᵢ`` over the relaxed cells of a solution (0 if none).

    Taken from the solution when its solver measured it (the red-black path).
    """
    if sol.residual is not None:
        return sol.residual
    cnt = sol.cnt
    E = sol.e if sol.e is not None else np.zeros(1, np.int32)
    args = (sol.m, E, sol.e is not None, cnt, geom.bits, geom.strides, 1.0 / (2 * geom.ndim))
    if geom.parallel:
        return float(_residual_parallel(*args, neumann, _chunks()))
    return float(_residual_range(*args, neumann, 0, sol.m.size))
