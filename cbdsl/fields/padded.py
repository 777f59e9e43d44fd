"""The fast path's padded layout: red-black SOR without neighbour masks.

A cell is *red* when the sum of its coordinates is even, *black* when it is odd;
every axis neighbour of a red cell is black and vice versa, so all cells of one
colour can be updated at once (in any order, on any number of threads) and a
sweep is deterministic. This is the classical red-black ordering, which is
*consistently ordered*: SOR's optimal-ω theory applies to it.

Layout. The grid is embedded in a *padded* grid whose extents along every
dimension but the first are odd and larger than the grid's (``s + 1`` for even
``s``, ``s + 2`` for odd), plus one plane more along the first. Padded cells
(*ghosts*) hold the boundary value 0 and are never relaxed. Two facts make the
update loop free of masks and branches:

* every stride ``S_k`` of the padded grid is odd, so a flat index's parity is
  the parity of its coordinate sum: the red cells are the even flat indices,
  the black cells the odd ones, and each colour is stored in its own array at
  slot ``pad + ⌊index / 2⌋``. A red cell's neighbours along dimension ``k`` are
  then the black slots ``q + h_k`` and ``q − h_k − 1`` (``h_k = (S_k − 1)/2``),
  a black cell's the red slots ``q + h_k + 1`` and ``q − h_k``: fixed offsets,
  contiguous vector loads;
* a step off the grid lands on a ghost (one step past the last index along
  dimension ``k`` is the ghost at ``s_k``; one step before the first is the
  ghost at the end of the previous row), or in the zero padding at either end
  of the colour arrays.

The padding costs memory (``×1.39`` slots for the thesis arm grid, ``×1.06``
for 49 × 49, ``×1.95`` for 10⁷ cells over seven dimensions), but the masked
loads it replaces cost about half of the update (``docs/fields.md``).

The update is SOR on ``V = 1 − U`` (goals 1, obstacles and boundary 0), with
two safeguards that leave the fixed point unchanged and keep relative precision
in small values (see ``docs/fields.md``): the over-relaxation factor is capped by
the *drift limit*: a cell whose largest neighbour carries more than ``1/ω`` of
the neighbour sum (a narrow corridor, where the potential decays fast) takes a
plain Gauss–Seidel step, which keeps SOR from amplifying relative errors along
the corridor, and a new value is never
set below half its Gauss–Seidel value, so values stay positive.

Convergence is measured without a division: a cell is *unsettled* when its
residual exceeds ``tol`` times its Gauss–Seidel value; a sweep returns how many
cells were unsettled. Numba's ``error_model='numpy'`` removes the zero-division
checks that would otherwise stop the loop from vectorising.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from cbdsl.fields.redblack import PARALLEL_MIN_CELLS, gauss_seidel, sor_step
from cbdsl.fields.topology import advance

__all__ = [
    "MAX_GROWTH",
    "PaddedLayout",
    "build_layout",
    "max_relative_residual",
    "pack",
    "padded_shape",
    "stuck_cells",
    "suits",
    "sweep",
    "sweep_loop",
    "unpack",
]


@dataclass(frozen=True)
class PaddedLayout:
    """Geometry of the padded red-black layout of one grid shape (independent of the masks)."""

    shape: tuple[int, ...]
    #: extents of the padded grid (odd beyond the first dimension)
    padded: tuple[int, ...]
    #: slots per colour array, padding included
    slots: int
    #: zero padding at each end of a colour array (covers the largest offset)
    pad: int
    #: ``where[c]``: the padded flat index of natural cell ``c`` (colour = parity)
    where: np.ndarray
    #: ``h_k = (S_k − 1) / 2`` for the odd padded strides ``S_k``
    halves: tuple[int, ...]

    @property
    def nbytes(self) -> int:
        return int(self.where.nbytes)


#: The padded layout is used while its cells are at most this multiple of the grid's
#: (arm grid 1.39, 49 × 49 1.06; 7 joints × 10 cells, 1.95, keeps the compact layout).
MAX_GROWTH = 1.5


def suits(shape: tuple[int, ...]) -> bool:
    """Whether a grid of ``shape`` sweeps on the padded layout rather than the compact one."""
    return math.prod(padded_shape(tuple(shape))) <= MAX_GROWTH * math.prod(shape)


def padded_shape(shape: tuple[int, ...]) -> tuple[int, ...]:
    """The padded extents: the first plus one, every other the next odd number above it."""
    rest = tuple(s + 1 if s % 2 == 0 else s + 2 for s in shape[1:])
    return (shape[0] + 1, *rest)


@nb.njit(cache=True)
def _where(shape: np.ndarray, pstrides: np.ndarray) -> np.ndarray:
    n = shape.size
    size = 1
    for s in shape:
        size *= s
    out = np.empty(size, np.int64)
    coord = np.zeros(n, np.int64)
    for c in range(size):
        pc = 0
        for k in range(n):
            pc += coord[k] * pstrides[k]
        out[c] = pc
        advance(coord, shape, n - 1)
    return out


def build_layout(shape: tuple[int, ...]) -> PaddedLayout:
    """The padded red-black layout of a grid of ``shape`` (1 to 7 dimensions)."""
    padded = padded_shape(tuple(shape))
    n = len(shape)
    pstrides = [1] * n
    for d in range(n - 2, -1, -1):
        pstrides[d] = pstrides[d + 1] * padded[d + 1]
    halves = tuple((st - 1) // 2 for st in pstrides)
    pad = max(halves) + 2
    total = pstrides[0] * padded[0]
    where = _where(np.asarray(shape, np.int64), np.asarray(pstrides, np.int64))
    return PaddedLayout(
        shape=tuple(shape),
        padded=padded,
        slots=(total + 1) // 2 + 2 * pad,
        pad=pad,
        where=where,
        halves=halves,
    )


@nb.njit(cache=True)
def _pack_range(where, pad, values, counts, out_values, out_counts, lo, hi):
    for c in range(lo, hi):
        pc = where[c]
        q = pad + (pc >> 1)
        out_values[pc & 1, q] = values[c]
        out_counts[pc & 1, q] = counts[c]


@nb.njit(cache=True, parallel=True)
def _pack_parallel(where, pad, values, counts, out_values, out_counts, chunks):
    n = where.size
    for t in nb.prange(chunks):
        _pack_range(
            where,
            pad,
            values,
            counts,
            out_values,
            out_counts,
            n * t // chunks,
            n * (t + 1) // chunks,
        )


def pack(
    layout: PaddedLayout, values: np.ndarray, counts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Natural-order values and relaxation counts → ``(vals[2, slots], cnt[2, slots])``.

    Ghosts and padding get the value 0 and the count 0 (held fixed).
    """
    out_values = np.zeros((2, layout.slots))
    out_counts = np.zeros((2, layout.slots), np.uint8)
    args = (layout.where, layout.pad, values, counts, out_values, out_counts)
    if values.size >= PARALLEL_MIN_CELLS:
        _pack_parallel(*args, 32 * nb.get_num_threads())
    else:
        _pack_range(*args, 0, values.size)
    return out_values, out_counts


@nb.njit(cache=True)
def _unpack_range(where, pad, vals, out, lo, hi):
    for c in range(lo, hi):
        pc = where[c]
        out[c] = vals[pc & 1, pad + (pc >> 1)]


@nb.njit(cache=True, parallel=True)
def _unpack_parallel(where, pad, vals, out, chunks):
    n = where.size
    for t in nb.prange(chunks):
        _unpack_range(where, pad, vals, out, n * t // chunks, n * (t + 1) // chunks)


def unpack(layout: PaddedLayout, vals: np.ndarray, out: np.ndarray) -> None:
    """Write the compressed values back into the natural-order array ``out``."""
    if out.size >= PARALLEL_MIN_CELLS:
        _unpack_parallel(layout.where, layout.pad, vals, out, 32 * nb.get_num_threads())
    else:
        _unpack_range(layout.where, layout.pad, vals, out, 0, out.size)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _axis_neighbours(Y, q, halves):
    """``(sum, largest)`` of the axis neighbours in ``Y`` of the slot whose shifted index
    is ``q`` (``q + h`` and ``q − h − 1`` for each half-stride ``h``)."""
    u1 = np.uint64(1)
    s = 0.0
    mx = 0.0
    for k in range(len(halves)):
        h = halves[k]
        a = Y[q + h]
        s += a
        mx = a if a > mx else mx
        a = Y[q - h - u1]
        s += a
        mx = a if a > mx else mx
    return s, mx


@nb.njit(cache=True, error_model="numpy")
def _colour_range(X, Y, cnt, lo, hi, halves, shift, omega, tol, inv, neumann, limit):
    """Update the slots ``lo … hi−1`` of colour array ``X`` from the other colour ``Y``.

    ``shift`` is 0 for red (neighbours at ``q + h`` and ``q − h − 1``), 1 for black.
    """
    unsettled = 0
    for qq in range(lo, hi):
        p = np.uint64(qq)
        s, mx = _axis_neighbours(Y, p + shift, halves)
        c = cnt[p]
        relaxed = c != 0
        gs = gauss_seidel(s, c, inv, neumann)
        X[p], r = sor_step(X[p], gs, s, mx, relaxed, omega, limit)
        unsettled += np.int64(abs(r) > tol * gs)
    return unsettled


@nb.njit(cache=True, parallel=True)
def _colour_parallel(X, Y, cnt, halves, shift, omega, tol, inv, neumann, limit, pad, chunks):
    n = X.size - 2 * pad
    part = np.zeros(chunks, np.int64)
    for t in nb.prange(chunks):
        lo = pad + n * t // chunks
        hi = pad + n * (t + 1) // chunks
        part[t] = _colour_range(X, Y, cnt, lo, hi, halves, shift, omega, tol, inv, neumann, limit)
    return part.sum()


@nb.njit(cache=True, error_model="numpy")
def _residual_range(X, Y, cnt, lo, hi, halves, shift, inv, neumann):
    """``max |GS(V) − V| / GS(V)`` over the relaxed slots ``lo … hi−1`` of colour array ``X``."""
    worst = 0.0
    u1 = np.uint64(1)
    for qq in range(lo, hi):
        p = np.uint64(qq)
        q = p + shift
        s = 0.0
        for k in range(len(halves)):
            h = halves[k]
            s += Y[q + h] + Y[q - h - u1]
        c = cnt[p]
        gs = gauss_seidel(s, c, inv, neumann)
        r = abs(gs - X[p]) / gs if c != 0 else 0.0
        worst = r if r > worst else worst
    return worst


@nb.njit(cache=True, parallel=True)
def _residual_chunks(vals, cnt, halves, inv, neumann, pad, chunks):
    n = vals.shape[1] - 2 * pad
    part = np.zeros(2 * chunks)
    for i in nb.prange(2 * chunks):
        colour = i % 2
        t = i // 2
        part[i] = _residual_range(
            vals[colour],
            vals[1 - colour],
            cnt[colour],
            pad + n * t // chunks,
            pad + n * (t + 1) // chunks,
            halves,
            np.uint64(colour),
            inv,
            neumann,
        )
    return part.max()


@nb.njit(cache=True)
def _residual_serial(vals, cnt, halves, inv, neumann, pad):
    hi = vals.shape[1] - pad
    red = _residual_range(vals[0], vals[1], cnt[0], pad, hi, halves, np.uint64(0), inv, neumann)
    black = _residual_range(vals[1], vals[0], cnt[1], pad, hi, halves, np.uint64(1), inv, neumann)
    return max(red, black)


def max_relative_residual(
    layout: PaddedLayout,
    vals: np.ndarray,
    cnt: np.ndarray,
    inv: float,
    neumann: bool,
    parallel: bool | None = None,
) -> float:
    """The largest relative residual ``|GS(V) − V| / GS(V)`` over the relaxed cells (0 if none).

    The same quantity as :func:`cbdsl.fields.relax.max_relative_residual`,
    measured on the packed arrays (no unpacking, contiguous loads). ``parallel``: on all
    cores or one (the same value; default: all for a large grid).
    """
    args = (vals, cnt, _halves(layout), inv, neumann, layout.pad)
    if parallel is None:
        parallel = layout.where.size >= PARALLEL_MIN_CELLS
    if parallel:
        return float(_residual_chunks(*args, 32 * nb.get_num_threads()))
    return float(_residual_serial(*args))


@nb.njit(cache=True)
def _sweep_serial(vals, cnt, halves, omega, tol, inv, neumann, limit, pad):
    hi = vals.shape[1] - pad
    u0 = np.uint64(0)
    u1 = np.uint64(1)
    unsettled = _colour_range(
        vals[0], vals[1], cnt[0], pad, hi, halves, u0, omega, tol, inv, neumann, limit
    )
    unsettled += _colour_range(
        vals[1], vals[0], cnt[1], pad, hi, halves, u1, omega, tol, inv, neumann, limit
    )
    return unsettled


@nb.njit(cache=True)
def _loop_serial(vals, cnt, halves, omega, tol, inv, neumann, limit, pad, max_sweeps):
    for k in range(1, max_sweeps + 1):
        if _sweep_serial(vals, cnt, halves, omega, tol, inv, neumann, limit, pad) == 0:
            return k, True
    return max_sweeps, False


def _halves(layout: PaddedLayout) -> tuple:
    return tuple(np.uint64(h) for h in layout.halves)


def sweep(
    layout: PaddedLayout,
    vals: np.ndarray,
    cnt: np.ndarray,
    omega: float,
    tol: float,
    inv: float,
    neumann: bool,
    limit: bool,
    chunks: int,
) -> int:
    """One red-black sweep (red then black) in place; returns the unsettled count."""
    halves, settings = _halves(layout), (omega, tol, inv, neumann, limit)
    if chunks <= 1:
        return int(_sweep_serial(vals, cnt, halves, *settings, layout.pad))
    # one parallel region per colour: the red cells must all be done before any black one
    return sum(
        int(
            _colour_parallel(
                vals[c], vals[1 - c], cnt[c], halves, np.uint64(c), *settings, layout.pad, chunks
            )
        )
        for c in (0, 1)
    )


def sweep_loop(
    layout: PaddedLayout,
    vals: np.ndarray,
    cnt: np.ndarray,
    omega: float,
    tol: float,
    inv: float,
    neumann: bool,
    limit: bool,
    max_sweeps: int,
) -> tuple[int, bool]:
    """Single-threaded sweeps until settled or ``max_sweeps``; ``(sweeps, settled)``."""
    k, ok = _loop_serial(
        vals, cnt, _halves(layout), omega, tol, inv, neumann, limit, layout.pad, max_sweeps
    )
    return int(k), bool(ok)


@nb.njit(cache=True, error_model="numpy")
def _flat_range(X, Y, cnt, lo, hi, halves, shift):
    """Relaxed slots ``lo … hi−1`` of ``X`` none of whose axis neighbours is larger."""
    flat = 0
    for qq in range(lo, hi):
        p = np.uint64(qq)
        _, mx = _axis_neighbours(Y, p + shift, halves)
        flat += np.int64((cnt[p] != 0) & (not mx > X[p]))
    return flat


@nb.njit(cache=True)
def _value(vals, where, pad, c):
    pc = where[c]
    return vals[pc & 1, pad + (pc >> 1)]


@nb.njit(cache=True)
def _diagonal_range(vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, lo, hi, colour):
    """``(saddles, stuck)`` among the flat slots ``lo … hi−1`` of one colour (full neighbourhood).

    A slot's padded index gives its coordinates; neighbours off the grid are skipped,
    the others are read through ``where`` (natural → padded).
    """
    n = shape.size
    X = vals[colour]
    Y = vals[1 - colour]
    u1 = np.uint64(1)
    coord = np.empty(n, np.int64)
    saddles = 0
    stuck = 0
    for qq in range(lo, hi):
        p = np.uint64(qq)
        if cnt[colour, p] == 0:
            continue
        q = p + np.uint64(colour)
        x = X[p]
        larger = False
        for k in range(len(halves)):
            h = halves[k]
            if Y[q + h] > x or Y[q - h - u1] > x:
                larger = True
                break
        if larger:
            continue
        pc = 2 * (qq - pad) + colour
        c = 0
        nat_stride = 1
        for k in range(n - 1, -1, -1):
            coord[k] = (pc // pstrides[k]) % pshape[k]
            c += coord[k] * nat_stride
            nat_stride *= shape[k]
        found = False
        for t in range(steps.shape[0]):
            j = 0
            ok = True
            st = 1
            for k in range(n - 1, -1, -1):
                y = coord[k] + steps[t, k]
                if y < 0 or y >= shape[k]:
                    ok = False
                    break
                j += y * st
                st *= shape[k]
            if ok and _value(vals, where, pad, j) > x:
                found = True
                break
        if found:
            saddles += 1
        else:
            stuck += 1
    return saddles, stuck


@nb.njit(cache=True, inline="always")
def _flat_chunk(vals, cnt, halves, pad, chunks, i):
    """Flat cells (no strictly smaller axis neighbour) in chunk ``i // 2`` of colour ``i % 2``."""
    n = vals.shape[1] - 2 * pad
    colour = i % 2
    t = i // 2
    lo = pad + n * t // chunks
    hi = pad + n * (t + 1) // chunks
    shift = np.uint64(colour)
    return _flat_range(vals[colour], vals[1 - colour], cnt[colour], lo, hi, halves, shift)


@nb.njit(cache=True, inline="always")
def _diagonal_chunk(vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, chunks, i):
    """``(saddles, stuck)`` among the flat cells of chunk ``i`` (see :func:`_flat_chunk`)."""
    n = vals.shape[1] - 2 * pad
    t = i // 2
    lo = pad + n * t // chunks
    hi = pad + n * (t + 1) // chunks
    args = (vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, lo, hi, i % 2)
    return _diagonal_range(*args)


@nb.njit(cache=True, parallel=True)
def _stuck_chunks(vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, chunks):
    flat = np.zeros(2 * chunks, np.int64)
    for i in nb.prange(2 * chunks):
        flat[i] = _flat_chunk(vals, cnt, halves, pad, chunks, i)
    found = np.zeros((2 * chunks, 2), np.int64)
    for i in nb.prange(2 * chunks):
        if flat[i]:
            a, b = _diagonal_chunk(
                vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, chunks, i
            )
            found[i, 0] = a
            found[i, 1] = b
    return found[:, 0].sum(), found[:, 1].sum()


@nb.njit(cache=True)
def _stuck_serial(vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, chunks):
    saddles = stuck = 0
    for i in range(2 * chunks):
        if _flat_chunk(vals, cnt, halves, pad, chunks, i):
            a, b = _diagonal_chunk(
                vals, cnt, where, halves, pshape, pstrides, shape, steps, pad, chunks, i
            )
            saddles += a
            stuck += b
    return saddles, stuck


def stuck_cells(
    layout: PaddedLayout,
    vals: np.ndarray,
    cnt: np.ndarray,
    steps: np.ndarray,
    parallel: bool | None = None,
) -> tuple[int, int]:
    """``(saddle cells, stuck cells)`` among the relaxed cells, on the packed arrays.

    The same counts as :func:`cbdsl.fields.completeness.stuck_cells` for one float64
    part whose relaxed cells are the reachable ones (the Dirichlet problem): a cell
    is a saddle when no axis neighbour is strictly larger but some neighbour of all
    ``3ⁿ − 1`` is, stuck when none is. Ghosts hold 0, so they are never larger than a
    relaxed cell. A vectorised pass over the packed arrays finds the cells with no
    larger axis neighbour; only the chunks holding any look at the diagonals. No
    unpacking: cheap enough to check a relaxation's completeness every few sweeps.
    ``steps`` are the neighbour offsets of :func:`cbdsl.fields.completeness.neighbourhood`;
    ``parallel``: on all cores or one (the same counts; default: all for a large grid).
    """
    pshape = np.asarray(layout.padded, np.int64)
    n = pshape.size
    pstrides = np.ones(n, np.int64)
    for d in range(n - 2, -1, -1):
        pstrides[d] = pstrides[d + 1] * pshape[d + 1]
    args = (
        vals,
        cnt,
        layout.where,
        _halves(layout),
        pshape,
        pstrides,
        np.asarray(layout.shape, np.int64),
        steps,
        layout.pad,
    )
    if parallel is None:
        parallel = layout.where.size >= PARALLEL_MIN_CELLS
    if parallel:
        saddles, stuck = _stuck_chunks(*args, 32 * nb.get_num_threads())
    else:
        saddles, stuck = _stuck_serial(*args, 1)
    return int(saddles), int(stuck)
