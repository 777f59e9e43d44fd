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

Greedy descent moves to the largest larger axis neighbour (or, at a saddle
cell, the largest larger neighbour of all). Because every step strictly
increases ``V``, a descent cannot cycle; :func:`check_completeness` follows it
from every reachable cell (memoised, so in linear time) and reports whether it
always ends at a goal. :func:`stuck_cells` is the cheap part the relaxation uses
as its stopping criterion.
"""

from __future__ import annotations

import itertools

import numba as nb
import numpy as np
from pydantic import BaseModel, ConfigDict

from cbdsl.fields.extended import greater
from cbdsl.fields.redblack import PARALLEL_MIN_CELLS
from cbdsl.fields.topology import CellStatus

__all__ = ["CompletenessReport", "check_completeness", "neighbourhood", "stuck_cells"]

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
def _val_gt(M, E, ext, a, b):
    if ext:
        return greater(M[a], E[a], M[b], E[b])
    return M[a] > M[b]


@nb.njit(cache=True)
def _best_axis(M, E, ext, bits, strides, c):
    """The largest axis neighbour of ``c`` that is larger than ``c``, or −1."""
    n = strides.size
    m = bits[c]
    best = -1
    for k in range(n):
        st = strides[k]
        for side in range(2):
            if m & (1 << (2 * k + side)):
                j = c + st if side else c - st
                if _val_gt(M, E, ext, j, c) and (best < 0 or _val_gt(M, E, ext, j, best)):
                    best = j
    return best


@nb.njit(cache=True)
def _best_any(M, E, ext, shape, strides, steps, flat, c):
    """The largest neighbour (diagonals included) larger than ``c``, or −1."""
    n = shape.size
    best = -1
    for t in range(flat.size):
        ok = True
        rem = c
        for k in range(n):
            coord = (rem // strides[k]) % shape[k]
            x = coord + steps[t, k]
            if x < 0 or x >= shape[k]:
                ok = False
                break
        if not ok:
            continue
        j = c + flat[t]
        if _val_gt(M, E, ext, j, c) and (best < 0 or _val_gt(M, E, ext, j, best)):
            best = j
    return best


@nb.njit(cache=True)
def _any_larger_axis(M, E, ext, bits, strides, c):
    """Whether some axis neighbour of ``c`` is strictly larger (early exit)."""
    n = strides.size
    uc = np.uint64(c)
    m = bits[uc]
    for k in range(n):
        st = np.uint64(strides[k])
        if m & (1 << (2 * k)) and _val_gt(M, E, ext, uc - st, uc):
            return True
        if m & (1 << (2 * k + 1)) and _val_gt(M, E, ext, uc + st, uc):
            return True
    return False


@nb.njit(cache=True)
def _stuck_range(M, E, ext, status, bits, shape, strides, steps, flat, lo, hi):
    saddles = 0
    stuck = 0
    for c in range(lo, hi):
        if status[c] != _FREE:
            continue
        if _any_larger_axis(M, E, ext, bits, strides, c):
            continue
        if _best_any(M, E, ext, shape, strides, steps, flat, c) >= 0:
            saddles += 1
        else:
            stuck += 1
    return saddles, stuck


@nb.njit(cache=True, parallel=True)
def _stuck_parallel(M, E, ext, status, bits, shape, strides, steps, flat, chunks):
    size = status.size
    saddles = np.zeros(chunks, np.int64)
    stuck = np.zeros(chunks, np.int64)
    for t in nb.prange(chunks):
        lo = size * t // chunks
        hi = size * (t + 1) // chunks
        a, b = _stuck_range(M, E, ext, status, bits, shape, strides, steps, flat, lo, hi)
        saddles[t] = a
        stuck[t] = b
    return saddles.sum(), stuck.sum()


def _stuck(M, E, ext, status, bits, shape, strides, steps, flat) -> tuple[int, int]:
    if status.size >= PARALLEL_MIN_CELLS:
        chunks = 32 * nb.get_num_threads()
        return _stuck_parallel(M, E, ext, status, bits, shape, strides, steps, flat, chunks)
    return _stuck_range(M, E, ext, status, bits, shape, strides, steps, flat, 0, status.size)


@nb.njit(cache=True)
def _descend(M, E, ext, status, bits, shape, strides, steps, flat):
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
            nxt = _best_axis(M, E, ext, bits, strides, c)
            if nxt < 0:
                nxt = _best_any(M, E, ext, shape, strides, steps, flat, c)
            if nxt < 0:
                end_fate = 2
                end_len = 0
                # the stuck cell itself is on the path; it ends there
                top -= 1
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


def _arrays(m: np.ndarray, e: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, bool]:
    if e is None:
        return m, np.zeros(1, np.int32), False
    return m, e, True


def stuck_cells(
    m: np.ndarray,
    e: np.ndarray | None,
    status: np.ndarray,
    bits: np.ndarray,
    shape: np.ndarray,
    strides: np.ndarray,
) -> tuple[int, int]:
    """``(saddle cells, stuck cells)`` among the reachable cells of ``V = M·2^E``."""
    steps, flat = neighbourhood(shape.size, tuple(int(s) for s in strides))
    M, E, ext = _arrays(m, e)
    saddles, stuck = _stuck(M, E, ext, status, bits, shape, strides, steps, flat)
    return int(saddles), int(stuck)


def check_completeness(field: object) -> CompletenessReport:
    """The completeness oracle for a relaxed :class:`~cbdsl.fields.field.HarmonicField`."""
    m, e, status, geom = field._completeness_inputs()  # type: ignore[attr-defined]
    steps, flat = neighbourhood(geom.ndim, geom.grid.strides)
    M, E, ext = _arrays(m, e)
    saddles, stuck = _stuck(M, E, ext, status, geom.bits, geom.shape, geom.strides, steps, flat)
    reaches, longest = _descend(M, E, ext, status, geom.bits, geom.shape, geom.strides, steps, flat)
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
