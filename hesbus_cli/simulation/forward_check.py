"""The forward check shared by every simulation: where the powertrain cannot
deliver an interval of the trace, the highest end speed it can reach."""

from __future__ import annotations

import numpy as np


PASSES = 3          # passes of the forward check

_STEPS = {}         # m -> np.arange(m) as floats, for ``grid``


def grid(lo: float, hi: float, m: int) -> np.ndarray:
    """``np.linspace(lo, hi, m)``, the very same numbers (numpy's own arithmetic: the
    step (hi - lo) / (m - 1) times 0 .. m - 1 plus lo, the last set to hi), without its
    general-purpose overhead: the forward check makes several such grids per correction."""
    if m < 2:
        return np.linspace(lo, hi, m)
    steps = _STEPS.get(m)
    if steps is None:
        steps = _STEPS[m] = np.arange(m, dtype=float)
    delta = float(hi) - float(lo)
    step = delta / (m - 1)
    if step == 0:
        y = steps / (m - 1) * delta
    else:
        y = steps * step
    y += lo
    y[-1] = hi
    return y


class LazyGrid:
    """``grid(lo, hi, m)`` whose candidates are worked out as they are asked for
    (``grid[j]``: j times the step plus lo, the last hi, the very numbers of ``grid``) and
    as a whole array by ``np.asarray``: for a forward check that judges a few candidates
    of a pass one at a time (``chain.ChainRun._walk``), where making the array costs more
    than the candidates it looks at."""

    __slots__ = ("lo", "hi", "m", "step", "delta")

    def __init__(self, lo: float, hi: float, m: int):
        self.lo, self.hi, self.m = float(lo), float(hi), m
        self.delta = self.hi - self.lo
        self.step = self.delta / (m - 1) if m > 1 else 0.0

    def __len__(self) -> int:
        return self.m

    def __getitem__(self, j: int) -> float:
        m = self.m
        if j < 0:
            j += m
        if j == m - 1:
            return self.hi
        if not 0 <= j < m:
            raise IndexError(j)
        if self.step == 0:
            return j / (m - 1) * self.delta + self.lo
        return j * self.step + self.lo

    def __array__(self, dtype=None, copy=None):
        out = grid(self.lo, self.hi, self.m)
        return out if dtype is None else out.astype(dtype)


def highest_reachable_speed(feasible, v_target: float, candidates: int = 48, passes: int = PASSES,
                            make_grid=grid):
    """Largest end speed in [0, v_target] for which ``feasible(speeds)`` (a
    boolean array, or list, for an array of candidate end speeds) holds, refined over a
    few passes of evenly spaced candidates; None if even 0 is not feasible.
    ``make_grid``: ``grid``, or ``LazyGrid`` for a ``feasible`` that takes its candidates
    one at a time."""
    lo, hi, best = 0.0, float(v_target), None
    for _ in range(passes):
        cand = make_grid(lo, hi, candidates)
        ok = feasible(cand)
        if not isinstance(ok, list):
            ok = np.asarray(ok, dtype=bool).tolist()
        # the highest feasible (a list's own search, from the top: a correction's passes
        # answer anywhere in the grid)
        i = len(ok) - 1 - ok[::-1].index(True) if True in ok else None
        if i is None:
            return best
        best = float(cand[i])
        if i == candidates - 1:
            return best
        lo, hi = best, float(cand[i + 1])
    return best


def highest_first(feasible_at_index, m: int, possible=None) -> list:
    """Feasibility of m candidates in rising order, judged from the highest down and
    stopping at the first feasible one: the others stay False.  The forward check takes
    the highest feasible candidate, so the answer is the same as judging all of them, at
    a fraction of the work where the bus falls just short of the trace.  ``possible``
    (optional: ``possible[j]`` a boolean for each j, or a boolean array) marks the
    candidates that can be feasible at all (a necessary condition judged on whole
    arrays): the others are not judged."""
    out = [False] * m
    if isinstance(possible, np.ndarray):
        order = np.flatnonzero(possible)[::-1].tolist()
    elif possible is not None:
        order = (j for j in range(m - 1, -1, -1) if possible[j])     # judged lazily, from the top
    else:
        order = range(m - 1, -1, -1)
    for j in order:
        if feasible_at_index(j):
            out[j] = True
            break
    return out
