"""Completeness of a relaxed field, against floating point: the test oracle and stopping rule.

A field is *complete* when from every free cell connected to a goal, greedy
descent reaches a goal. In ``V = 1 − U`` (goals 1, obstacles 0) descent is a
step to a neighbour with a **strictly larger** stored value: ties are flat
spots where a robot would stop, so they count against the field.

Neighbours are the ``2n`` axis neighbours first. A cell none of whose axis
neighbours is larger is a *saddle cell* (the discrete harmonic function can
have exact saddles, like ``xy`` at the origin, thesis 4.2.1: "a search of the
neighbouring space could find a way out"); it is not stuck if one of its
``3ⁿ − 1`` neighbours, diagonals included, is larger. A cell with no larger
neighbour at all is *stuck*.

A blended field ``B = k·V_D + (1 − k)·V_N`` is compared through its parts:
the sign of ``B(a) − B(b) = k·ΔV_D + (1 − k)·ΔV_N`` is computed from the two
differences, so that where the Neumann part is exactly flat (a pocket reached
only through a goal) the Dirichlet part still orders the cells, even though
the rounded ``B`` itself would be constant there.

Greedy descent moves to the largest larger axis neighbour (or, at a saddle
cell, the largest larger neighbour of all). Because every step strictly
increases ``V``, a descent cannot cycle; :func:`check_completeness` follows it
from every reachable cell (memoised, so in linear time) and reports whether it
always ends at a goal. :func:`stuck_cells` is the cheap part the relaxation uses
as its stopping criterion.
"""

from __future__ import annotations

import itertools
import math

import numba as nb
import numpy as np
from pydantic import BaseModel, ConfigDict

from cbdsl.fields.extended import greater
from cbdsl.fields.redblack import PARALLEL_MIN_CELLS
from cbdsl.fields.topology import CellStatus

__all__ = [
    "CompletenessReport",
    "Parts",
    "blend_sign",
    "check_completeness",
    "delta_phi",
    "neighbourhood",
    "pack_parts",
    "stuck_cells",
]

_FREE = np.uint8(CellStatus.FREE)
_GOAL = np.uint8(CellStatus.GOAL)


class CompletenessReport(BaseModel):
    """Counts of cells by kind, and whether greedy descent always reaches a goal."""

    model_config = ConfigDict(frozen=True)

    cells: int
    obstacles: int
    goals: int
    #: free cells from which a goal can be reached (through free cells)
    reachable: int
    #: free cells cut off from every goal
    unreachable: int
    #: reachable cells with no strictly descending axis neighbour but a diagonal one
    saddles: int
    #: reachable cells with no strictly descending neighbour at all
    stuck: int
    #: whether greedy descent from every reachable cell ends at a goal
    descent_reaches_goal: bool
    #: the most steps any greedy descent took
    longest_descent: int

    @property
    def free(self) -> int:
        """Free cells, reachable or not."""
        return self.reachable + self.unreachable

    @property
    def complete(self) -> bool:
        """A goal exists, nothing is stuck, and every descent reaches a goal."""
        return self.goals > 0 and self.stuck == 0 and self.descent_reaches_goal


def neighbourhood(ndim: int, strides: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """All ``3ⁿ − 1`` neighbour offsets: ``(steps[k, n] in {−1, 0, 1}, flat[k])``."""
    steps = np.array(
        [s for s in itertools.product((-1, 0, 1), repeat=ndim) if any(s)], dtype=np.int64
    )
    flat = steps @ np.asarray(strides, np.int64)
    return steps, flat


@nb.njit(cache=True, inline="always")
def _part_diff(M, E, ext, p, a, b):
    """``V_p(a) − V_p(b)`` of part ``p`` as ``(d, x)`` meaning ``d·2^x``."""
    ma = M[p, a]
    mb = M[p, b]
    if not ext[p]:
        return ma - mb, 0
    if ma == 0.0 and mb == 0.0:
        return 0.0, 0
    if ma == 0.0:
        return -mb, E[p, b]
    if mb == 0.0:
        return ma, E[p, a]
    ea = E[p, a]
    eb = E[p, b]
    top = max(ea, eb)
    return math.ldexp(ma, max(ea - top, -1100)) - math.ldexp(mb, max(eb - top, -1100)), top


@nb.njit(cache=True, inline="always")
def _sign(x):
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@nb.njit(cache=True)
def blend_sign(w1, d1, x1, w2, d2, x2):
    """The sign of ``w1·d1·2^x1 + w2·d2·2^x2`` (weights ≥ 0), without underflow."""
    s1 = 0 if w1 == 0.0 else _sign(d1)
    s2 = 0 if w2 == 0.0 else _sign(d2)
    if s1 == 0:
        return s2
    if s2 == 0 or s1 == s2:
        return s1
    top = max(x1, x2)
    t1 = w1 * math.ldexp(d1, max(x1 - top, -1100))
    t2 = w2 * math.ldexp(d2, max(x2 - top, -1100))
    if t1 != 0.0 and t2 != 0.0:
        return _sign(t1 + t2)
    l1 = math.log2(w1) + math.log2(abs(d1)) + x1
    l2 = math.log2(w2) + math.log2(abs(d2)) + x2
    return s1 if l1 > l2 else (s2 if l2 > l1 else 0)


@nb.njit(cache=True, inline="always")
def _val_gt(M, E, ext, w, nparts, a, b):
    """``B(a) > B(b)`` for the field ``B = Σ w_p V_p``, exactly in sign."""
    if nparts == 1:
        if ext[0]:
            return greater(M[0, a], E[0, a], M[0, b], E[0, b])
        return M[0, a] > M[0, b]
    d1, x1 = _part_diff(M, E, ext, 0, a, b)
    d2, x2 = _part_diff(M, E, ext, 1, a, b)
    return blend_sign(w[0], d1, x1, w[1], d2, x2) > 0


@nb.njit(cache=True)
def delta_phi(M, E, ext, w, nparts, c, j):
    """``φ(j) − φ(c)`` with ``φ = −ln B``, from the parts (no rounding of ``B`` near 1)."""
    bc = 0.0
    top = -(1 << 62)
    for p in range(nparts):
        if M[p, c] != 0.0:
            e = E[p, c] if ext[p] else 0
            top = e if e > top else top
    if top == -(1 << 62):
        return math.nan
    diff = 0.0
    for p in range(nparts):
        ec = (E[p, c] if ext[p] else 0) - top
        ej = (E[p, j] if ext[p] else 0) - top
        bc += w[p] * math.ldexp(M[p, c], max(ec, -1100))
        diff += w[p] * (
            math.ldexp(M[p, j], max(min(ej, 1000), -1100)) - math.ldexp(M[p, c], max(ec, -1100))
        )
    return -math.log1p(diff / bc)


@nb.njit(cache=True)
def _best_axis(M, E, ext, w, nparts, bits, strides, c):
    """The largest axis neighbour of ``c`` that is larger than ``c``, or −1."""
    n = strides.size
    m = bits[c]
    best = -1
    for k in range(n):
        st = strides[k]
        for side in range(2):
            if m & (1 << (2 * k + side)):
                j = c + st if side else c - st
                if _val_gt(M, E, ext, w, nparts, j, c) and (
                    best < 0 or _val_gt(M, E, ext, w, nparts, j, best)
                ):
                    best = j
    return best


@nb.njit(cache=True)
def _best_any(M, E, ext, w, nparts, shape, strides, steps, flat, c):
    """The largest neighbour (diagonals included) larger than ``c``, or −1."""
    n = shape.size
    best = -1
    for t in range(flat.size):
        ok = True
        for k in range(n):
            coord = (c // strides[k]) % shape[k]
            x = coord + steps[t, k]
            if x < 0 or x >= shape[k]:
                ok = False
                break
        if not ok:
            continue
        j = c + flat[t]
        if _val_gt(M, E, ext, w, nparts, j, c) and (
            best < 0 or _val_gt(M, E, ext, w, nparts, j, best)
        ):
            best = j
    return best


@nb.njit(cache=True)
def _any_larger(M, E, ext, w, nparts, shape, strides, steps, c):
    """Whether some neighbour of ``c``, diagonals included, is strictly larger (early exit)."""
    n = shape.size
    coord = np.empty(n, np.int64)
    for k in range(n):
        coord[k] = (c // strides[k]) % shape[k]
    for t in range(steps.shape[0]):
        j = c
        ok = True
        for k in range(n):
            x = coord[k] + steps[t, k]
            if x < 0 or x >= shape[k]:
                ok = False
                break
            j += steps[t, k] * strides[k]
        if ok and _val_gt(M, E, ext, w, nparts, j, c):
            return True
    return False


@nb.njit(cache=True)
def _any_larger_axis(M, E, ext, w, nparts, bits, strides, c):
    """Whether some axis neighbour of ``c`` is strictly larger (early exit)."""
    n = strides.size
    m = bits[c]
    for k in range(n):
        st = strides[k]
        if m & (1 << (2 * k)) and _val_gt(M, E, ext, w, nparts, c - st, c):
            return True
        if m & (1 << (2 * k + 1)) and _val_gt(M, E, ext, w, nparts, c + st, c):
            return True
    return False


@nb.njit(cache=True)
def _any_larger_axis_float(V, bits, strides, cc):
    """:func:`_any_larger_axis` for one float64 part (the common case), unsigned indices."""
    n = strides.size
    c = np.uint64(cc)
    m = bits[c]
    v = V[c]
    for k in range(n):
        st = np.uint64(strides[k])
        if m & (1 << (2 * k)) and V[c - st] > v:
            return True
        if m & (1 << (2 * k + 1)) and V[c + st] > v:
            return True
    return False


@nb.njit(cache=True)
def _stuck_range(M, E, ext, w, nparts, status, bits, shape, strides, steps, flat, lo, hi):
    saddles = 0
    stuck = 0
    plain = nparts == 1 and not ext[0]
    V = M[0]
    for c in range(lo, hi):
        if status[c] != _FREE:
            continue
        if plain:
            if _any_larger_axis_float(V, bits, strides, c):
                continue
        elif _any_larger_axis(M, E, ext, w, nparts, bits, strides, c):
            continue
        if _any_larger(M, E, ext, w, nparts, shape, strides, steps, c):
            saddles += 1
        else:
            stuck += 1
    return saddles, stuck


@nb.njit(cache=True, parallel=True)
def _stuck_parallel(M, E, ext, w, nparts, status, bits, shape, strides, steps, flat, chunks):
    size = status.size
    saddles = np.zeros(chunks, np.int64)
    stuck = np.zeros(chunks, np.int64)
    for t in nb.prange(chunks):
        lo = size * t // chunks
        hi = size * (t + 1) // chunks
        a, b = _stuck_range(M, E, ext, w, nparts, status, bits, shape, strides, steps, flat, lo, hi)
        saddles[t] = a
        stuck[t] = b
    return saddles.sum(), stuck.sum()


def _stuck(parts: Parts, status, bits, shape, strides, steps, flat) -> tuple[int, int]:
    M, E, ext, w, nparts = parts
    if status.size >= PARALLEL_MIN_CELLS:
        chunks = 32 * nb.get_num_threads()
        return _stuck_parallel(
            M, E, ext, w, nparts, status, bits, shape, strides, steps, flat, chunks
        )
    return _stuck_range(
        M, E, ext, w, nparts, status, bits, shape, strides, steps, flat, 0, status.size
    )


@nb.njit(cache=True)
def _descend(M, E, ext, w, nparts, status, bits, shape, strides, steps, flat):
    """For every reachable cell: does greedy descent end at a goal? Also the longest descent."""
    size = status.size
    # 0 unknown, 1 ends at a goal, 2 ends stuck; length in steps once known
    fate = np.zeros(size, np.uint8)
    length = np.zeros(size, np.int64)
    path = np.empty(size, np.int64)
    all_reach = True
    longest = 0
    for start in range(size):
        if status[start] != _FREE or fate[start] != 0:
            continue
        top = 0
        c = start
        while True:
            if status[c] == _GOAL:
                end_fate = 1
                end_len = 0
                break
            if fate[c] != 0:
                end_fate = fate[c]
                end_len = length[c]
                break
            path[top] = c
            top += 1
            nxt = _best_axis(M, E, ext, w, nparts, bits, strides, c)
            if nxt < 0:
                nxt = _best_any(M, E, ext, w, nparts, shape, strides, steps, flat, c)
            if nxt < 0:
                end_fate = 2
                end_len = 0
                top -= 1  # the stuck cell ends its own descent
                fate[c] = 2
                length[c] = 0
                break
            c = nxt
        for i in range(top - 1, -1, -1):
            end_len += 1
            fate[path[i]] = end_fate
            length[path[i]] = end_len
        if fate[start] != 1:
            all_reach = False
        if length[start] > longest:
            longest = length[start]
    return all_reach, longest


#: A field as the kernels see it: ``(M[p, cell], E[p, cell], ext[p], w[p], parts)``.
Parts = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]


def pack_parts(parts: list[tuple[float, np.ndarray, np.ndarray | None]]) -> Parts:
    """``[(weight, M, E or None), …]`` (one or two parts) → the kernels' arrays."""
    nparts = len(parts)
    M = parts[0][1][None, :] if nparts == 1 else np.stack([p[1] for p in parts])
    ext = np.array([p[2] is not None for p in parts])
    if ext.any():
        E = np.stack([p[2] if p[2] is not None else np.zeros(p[1].size, np.int32) for p in parts])
    else:
        E = np.zeros((nparts, 1), np.int32)
    w = np.array([p[0] for p in parts], dtype=np.float64)
    return M, E, ext, w, nparts


def stuck_cells(
    parts: Parts,
    status: np.ndarray,
    bits: np.ndarray,
    shape: np.ndarray,
    strides: np.ndarray,
) -> tuple[int, int]:
    """``(saddle cells, stuck cells)`` among the reachable cells of a packed field."""
    steps, flat = neighbourhood(shape.size, tuple(int(s) for s in strides))
    saddles, stuck = _stuck(parts, status, bits, shape, strides, steps, flat)
    return int(saddles), int(stuck)


def check_completeness(field: object) -> CompletenessReport:
    """The completeness oracle for a relaxed :class:`~cbdsl.fields.field.HarmonicField`."""
    parts, status, geom = field._completeness_inputs()  # type: ignore[attr-defined]
    steps, flat = neighbourhood(geom.ndim, geom.grid.strides)
    saddles, stuck = _stuck(parts, status, geom.bits, geom.shape, geom.strides, steps, flat)
    M, E, ext, w, nparts = parts
    reaches, longest = _descend(
        M, E, ext, w, nparts, status, geom.bits, geom.shape, geom.strides, steps, flat
    )
    counts = np.bincount(status, minlength=4)
    return CompletenessReport(
        cells=int(status.size),
        obstacles=int(counts[CellStatus.OBSTACLE]),
        goals=int(counts[CellStatus.GOAL]),
        reachable=int(counts[CellStatus.FREE]),
        unreachable=int(counts[CellStatus.UNREACHABLE]),
        saddles=int(saddles),
        stuck=int(stuck),
        descent_reaches_goal=bool(reaches),
        longest_descent=int(longest),
    )
