"""The fast path: red-black SOR on a compressed layout, vectorised and parallel.

This module holds the *compact* layout, with a neighbour mask per slot, and the
pieces every sweep shares (:data:`PARALLEL_MIN_CELLS`, :func:`relax_counts`, the
update :func:`sor_step`).
Grids whose padding is cheap use the mask-free padded layout of
:mod:`cbdsl.fields.padded` instead (see :func:`cbdsl.fields.padded.suits`):
the masks cost about half of the update where the values sit in cache (the arm
grid), while on grids far larger than the cache the sweep is bound by memory
traffic and the padding's extra bytes cost more than the masks.

A cell is *red* when the sum of its coordinates is even, *black* when it is odd;
every axis neighbour of a red cell is black and vice versa, so all cells of one
colour can be updated at once (in any order, on any number of threads) and a
sweep is deterministic. This is the classical red-black ordering, which is
*consistently ordered*: SOR's optimal-ω theory applies to it.

Layout. The values of each colour are stored in their own array, line by line
along the last dimension: a line of ``L`` cells keeps its ``H = ⌈L/2⌉`` red
cells in one array and its black cells in the other, at the same slot ``i``.
Then, for a red cell in slot ``q``,

* its neighbours along dimension ``k < n−1`` are black cells at slots
  ``q ± o_k`` (``o_k = stride_k / L · H``), and
* its neighbours along the last dimension are the black cells at ``q−1`` and
  ``q`` or at ``q`` and ``q+1``, depending on the parity of the line,

so every load in the update loop is a contiguous vector load. A 16-bit mask per
slot says which of those neighbours exist (the others are the artificial
boundary and contribute the obstacle value 0); the loop uses selects, not
branches. Slots past the end of an odd line and the zero padding at both ends
of each array are fixed cells.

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

import os
from dataclasses import dataclass

# The parallel sweep enters two short parallel regions per sweep. GNU OpenMP's
# default spin-wait (300,000 spins) makes a waiting thread hold its core, and on a
# machine shared with other processes the thread it waits for then cannot run, and
# sweeps get many times slower (docs/fields.md). A short spin keeps the back-to-back regions
# fast on an idle machine and yields the core otherwise. Only a default: an
# explicit GOMP_SPINCOUNT or OMP_WAIT_POLICY is respected.
if "OMP_WAIT_POLICY" not in os.environ:
    os.environ.setdefault("GOMP_SPINCOUNT", "3000")

import numba as nb
import numpy as np

from cbdsl.fields.topology import CellStatus, advance, axis_bits

__all__ = [
    "PARALLEL_MIN_CELLS",
    "RedBlackLayout",
    "build_layout",
    "gauss_seidel",
    "pack",
    "relax_counts",
    "sor_step",
    "sweep",
    "sweep_loop",
    "unpack",
]

#: Grids at least this large sweep in parallel chunks; smaller ones in one thread.
PARALLEL_MIN_CELLS = 1 << 15

_FREE = np.uint8(CellStatus.FREE)
_OBSTACLE = np.uint8(CellStatus.OBSTACLE)

# same-line neighbour bits (slot q−1, q, q+1) sit above the 12 bits of six line dimensions
_LINE_BITS = 12


@dataclass(frozen=True)
class RedBlackLayout:
    """Geometry of the compressed layout of one grid shape (independent of the masks)."""

    shape: tuple[int, ...]
    #: slots per colour array, padding included
    slots: int
    #: zero padding at each end of a colour array (covers the largest offset)
    pad: int
    #: ``perm[colour, q]``: the flat cell index held in slot ``q``, or −1
    perm: np.ndarray
    #: ``bits[colour, q]``: which neighbours of slot ``q`` exist
    bits: np.ndarray
    #: slot offsets of the neighbours along the first ``n−1`` dimensions (at least one)
    offsets: tuple[int, ...]

    @property
    def nbytes(self) -> int:
        return int(self.perm.nbytes + self.bits.nbytes)


@nb.njit(cache=True)
def _layout(shape: np.ndarray, pad: int) -> tuple[np.ndarray, np.ndarray]:
    n = shape.size
    L = shape[n - 1]
    H = (L + 1) // 2
    size = 1
    for s in shape:
        size *= s
    nlines = size // L
    slots = nlines * H + 2 * pad
    perm = np.full((2, slots), -1, np.int64)
    bits = np.zeros((2, slots), np.uint16)
    coord = np.zeros(max(n - 1, 1), np.int64)
    for line in range(nlines):
        parity = 0
        for k in range(n - 1):
            parity += coord[k]
        parity &= 1
        line_mask = axis_bits(coord, shape, n - 1)
        for j in range(L):
            colour = (parity + j) & 1
            q = pad + line * H + j // 2
            # the same-line neighbours j−1 and j+1 sit at slots q+σ and q+σ+1
            sigma = parity - 1 if colour == 0 else -parity
            m = line_mask
            if j > 0:
                m |= 1 << (_LINE_BITS + sigma + 1)
            if j < L - 1:
                m |= 1 << (_LINE_BITS + sigma + 2)
            perm[colour, q] = line * L + j
            bits[colour, q] = m
        advance(coord, shape, n - 2)
    return perm, bits


def build_layout(shape: tuple[int, ...]) -> RedBlackLayout:
    """The compressed red-black layout of a grid of ``shape`` (1 to 7 dimensions)."""
    n = len(shape)
    L = shape[-1]
    H = (L + 1) // 2
    strides = [1] * n
    for d in range(n - 2, -1, -1):
        strides[d] = strides[d + 1] * shape[d + 1]
    offsets = tuple(strides[k] // L * H for k in range(n - 1)) or (0,)
    pad = max(offsets) + 2
    perm, bits = _layout(np.asarray(shape, np.int64), pad)
    return RedBlackLayout(
        shape=tuple(shape),
        slots=perm.shape[1],
        pad=pad,
        perm=perm,
        bits=bits,
        offsets=offsets,
    )


@nb.njit(cache=True)
def _pack_range(perm, values, counts, out_values, out_counts, lo, hi):
    for colour in range(2):
        for q in range(lo, hi):
            c = perm[colour, q]
            if c >= 0:
                out_values[colour, q] = values[c]
                out_counts[colour, q] = counts[c]
            else:
                out_values[colour, q] = 0.0
                out_counts[colour, q] = 0


@nb.njit(cache=True, parallel=True)
def _pack_parallel(perm, values, counts, out_values, out_counts, chunks):
    n = perm.shape[1]
    for t in nb.prange(chunks):
        _pack_range(
            perm, values, counts, out_values, out_counts, n * t // chunks, n * (t + 1) // chunks
        )


def pack(
    layout: RedBlackLayout, values: np.ndarray, counts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Natural-order values and relaxation counts → ``(vals[2, slots], cnt[2, slots])``."""
    out_values = np.empty((2, layout.slots))
    out_counts = np.empty((2, layout.slots), np.uint8)
    if values.size >= PARALLEL_MIN_CELLS:
        _pack_parallel(
            layout.perm, values, counts, out_values, out_counts, 32 * nb.get_num_threads()
        )
    else:
        _pack_range(layout.perm, values, counts, out_values, out_counts, 0, layout.slots)
    return out_values, out_counts


@nb.njit(cache=True)
def _unpack_range(perm, vals, out, lo, hi):
    for colour in range(2):
        for q in range(lo, hi):
            c = perm[colour, q]
            if c >= 0:
                out[c] = vals[colour, q]


@nb.njit(cache=True, parallel=True)
def _unpack_parallel(perm, vals, out, chunks):
    n = perm.shape[1]
    for t in nb.prange(chunks):
        _unpack_range(perm, vals, out, n * t // chunks, n * (t + 1) // chunks)


def unpack(layout: RedBlackLayout, vals: np.ndarray, out: np.ndarray) -> None:
    """Write the compressed values back into the natural-order array ``out``."""
    if out.size >= PARALLEL_MIN_CELLS:
        _unpack_parallel(layout.perm, vals, out, 32 * nb.get_num_threads())
    else:
        _unpack_range(layout.perm, vals, out, 0, layout.slots)


@nb.njit(cache=True)
def relax_counts(
    status: np.ndarray,
    bits: np.ndarray,
    strides: np.ndarray,
    relaxed: np.ndarray,
    neumann: bool,
) -> np.ndarray:
    """Per cell: 0 if held fixed, else the number of terms of its average.

    Dirichlet: ``2n`` (every axis neighbour, obstacles and boundary at 0).
    Neumann: ``2n`` minus the obstacle neighbours inside the grid (they are left
    out of the average; the artificial boundary still counts, at 0).
    """
    n = strides.size
    out = np.zeros(status.size, np.uint8)
    for c in range(status.size):
        if not relaxed[c]:
            continue
        cnt = 2 * n
        if neumann:
            m = bits[c]
            uc = np.uint64(c)
            for k in range(n):
                st = np.uint64(strides[k])
                if m & (1 << (2 * k)) and status[uc - st] == _OBSTACLE:
                    cnt -= 1
                if m & (1 << (2 * k + 1)) and status[uc + st] == _OBSTACLE:
                    cnt -= 1
        out[c] = cnt
    return out


@nb.njit(cache=True, inline="always", error_model="numpy")
def gauss_seidel(s, c, inv, neumann):
    """The Gauss–Seidel value of a cell whose neighbours sum to ``s``: the mean of its ``c``
    terms (Neumann), or ``s · inv`` with ``inv = 1/2n`` (Dirichlet). 0 where ``c`` is 0."""
    return s / np.float64(c + np.uint8(c == 0)) if neumann else s * inv


@nb.njit(cache=True, inline="always", error_model="numpy")
def sor_step(old, gs, s, mx, relaxed, omega, limit):
    """``(new value, residual)`` of a cell at ``old`` whose Gauss–Seidel value is ``gs``:
    SOR at ``omega``, a plain Gauss–Seidel step where the largest neighbour ``mx`` carries
    more than ``1/omega`` of the neighbour sum ``s`` (the drift limit, when ``limit``),
    never below ``gs / 2`` (the positivity floor); ``old`` and 0 where not ``relaxed``.
    Selects, not branches, so that the sweeps' loops vectorise. See the module docstring."""
    r = gs - old if relaxed else 0.0
    om = omega if (omega * mx <= s or not limit) else 1.0
    new = old + om * r
    floor = 0.5 * gs
    return (new if (new > floor or not relaxed) else floor), r


@nb.njit(cache=True, error_model="numpy")
def _colour_range(X, Y, bits, cnt, lo, hi, offs, omega, tol, inv, neumann, limit):
    """Update the slots ``lo … hi−1`` of colour array ``X`` from the other colour ``Y``."""
    unsettled = 0
    u1 = np.uint64(1)
    for qq in range(lo, hi):
        q = np.uint64(qq)
        m = bits[q]
        s = 0.0
        mx = 0.0
        for k in range(len(offs)):
            o = offs[k]
            a = Y[q - o]
            a = a if m & (1 << (2 * k)) else 0.0
            s += a
            mx = a if a > mx else mx
            a = Y[q + o]
            a = a if m & (1 << (2 * k + 1)) else 0.0
            s += a
            mx = a if a > mx else mx
        a = Y[q - u1]
        a = a if m & (1 << _LINE_BITS) else 0.0
        s += a
        mx = a if a > mx else mx
        a = Y[q]
        a = a if m & (1 << (_LINE_BITS + 1)) else 0.0
        s += a
        mx = a if a > mx else mx
        a = Y[q + u1]
        a = a if m & (1 << (_LINE_BITS + 2)) else 0.0
        s += a
        mx = a if a > mx else mx
        c = cnt[q]
        relaxed = c != 0
        gs = gauss_seidel(s, c, inv, neumann)
        X[q], r = sor_step(X[q], gs, s, mx, relaxed, omega, limit)
        unsettled += np.int64(abs(r) > tol * gs)
    return unsettled


@nb.njit(cache=True, parallel=True)
def _colour_parallel(X, Y, bits, cnt, offs, omega, tol, inv, neumann, limit, pad, chunks):
    n = X.size - 2 * pad
    part = np.zeros(chunks, np.int64)
    for t in nb.prange(chunks):
        lo = pad + n * t // chunks
        hi = pad + n * (t + 1) // chunks
        part[t] = _colour_range(X, Y, bits, cnt, lo, hi, offs, omega, tol, inv, neumann, limit)
    return part.sum()


@nb.njit(cache=True)
def _sweep_serial(vals, bits, cnt, offs, omega, tol, inv, neumann, limit, pad):
    hi = vals.shape[1] - pad
    unsettled = _colour_range(
        vals[0], vals[1], bits[0], cnt[0], pad, hi, offs, omega, tol, inv, neumann, limit
    )
    unsettled += _colour_range(
        vals[1], vals[0], bits[1], cnt[1], pad, hi, offs, omega, tol, inv, neumann, limit
    )
    return unsettled


@nb.njit(cache=True)
def _loop_serial(vals, bits, cnt, offs, omega, tol, inv, neumann, limit, pad, max_sweeps):
    for k in range(1, max_sweeps + 1):
        if _sweep_serial(vals, bits, cnt, offs, omega, tol, inv, neumann, limit, pad) == 0:
            return k, True
    return max_sweeps, False


def _offsets(layout: RedBlackLayout) -> tuple:
    return tuple(np.uint64(o) for o in layout.offsets)


def sweep(
    layout: RedBlackLayout,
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
    offs, settings, bits = _offsets(layout), (omega, tol, inv, neumann, limit), layout.bits
    if chunks <= 1:
        return int(_sweep_serial(vals, bits, cnt, offs, *settings, layout.pad))
    # one parallel region per colour: the red cells must all be done before any black one
    return sum(
        int(
            _colour_parallel(
                vals[c], vals[1 - c], bits[c], cnt[c], offs, *settings, layout.pad, chunks
            )
        )
        for c in (0, 1)
    )


def sweep_loop(
    layout: RedBlackLayout,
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
    offs = _offsets(layout)
    k, ok = _loop_serial(
        vals, layout.bits, cnt, offs, omega, tol, inv, neumann, limit, layout.pad, max_sweeps
    )
    return int(k), bool(ok)
