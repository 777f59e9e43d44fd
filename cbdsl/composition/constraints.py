"""Search-mode subject-to: the best-ranked candidate step no dominant objects to.

In ``a ◁ b`` the dominant ``b`` acts unchanged, and the subordinate's step may
only move in directions that do not counteract any dominant (thesis 3.4,
4.3.1.1, 5.1.2). In search mode (the thesis's own method, 5.1.2) the
subordinate ranks its candidate moves best first; each is mapped into every
dominant's space and accepted if its *exact* change in every dominant's
potential is ``≤ 0``; the best accepted move wins (:func:`first_admissible`).

The projection and null-space modes are one compiled call,
:func:`cbdsl.composition.kernels.restrict_step` (the step nearest the proposed
one with ``E u = 0`` and ``G u ≤ h``); their NumPy references are test oracles
and live with the tests (``tests/constraint_oracles.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["first_admissible"]


def first_admissible(
    candidates: np.ndarray,
    changes: Sequence[Callable[[np.ndarray], float]],
    tolerance: float = 0.0,
) -> int | None:
    """The index of the first (best-ranked) candidate that no dominant objects to.

    ``candidates`` holds one step a row, best first; ``changes[d](step)`` is
    dominant ``d``'s exact potential change for that step. A candidate is
    admissible when every change is ``≤ tolerance``. ``None`` when none is.
    """
    for i, step in enumerate(np.atleast_2d(candidates)):
        if all(change(step) <= tolerance for change in changes):
            return i
    return None
