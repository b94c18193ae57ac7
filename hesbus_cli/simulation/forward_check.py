"""The forward check shared by every simulation: where the powertrain cannot
deliver an interval of the trace, the highest end speed it can reach."""

from __future__ import annotations

import numpy as np


PASSES = 3          # passes of the forward check


def highest_reachable_speed(feasible, v_target: float, candidates: int = 48, passes: int = PASSES):
    """Largest end speed in [0, v_target] for which ``feasible(speeds)`` (a
    boolean array for an array of candidate end speeds) holds, refined over a
    few passes of evenly spaced candidates; None if even 0 is not feasible."""
    lo, hi, best = 0.0, float(v_target), None
    for _ in range(passes):
        cand = np.linspace(lo, hi, candidates)
        ok = np.flatnonzero(np.asarray(feasible(cand), dtype=bool))
        if len(ok) == 0:
            return best
        i = int(ok[-1])
        best = float(cand[i])
        if i == candidates - 1:
            return best
        lo, hi = float(cand[i]), float(cand[i + 1])
    return best


def highest_first(feasible_at_index, m: int, possible=None) -> list:
    """Feasibility of m candidates in rising order, judged from the highest down and
    stopping at the first feasible one: the others stay False.  The forward check takes
    the highest feasible candidate, so the answer is the same as judging all of them, at
    a fraction of the work where the bus falls just short of the trace.  ``possible``
    (optional: ``possible[j]`` a boolean for each j) marks the candidates that can be feasible at all
    (a necessary condition judged on whole arrays): the others are not judged."""
    out = [False] * m
    for j in range(m - 1, -1, -1):
        if possible is not None and not possible[j]:
            continue
        if feasible_at_index(j):
            out[j] = True
            break
    return out
