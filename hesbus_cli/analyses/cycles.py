"""Drive-cycle statistics and simplification into straight-line knots.

Statistics follow the definitions of the reference cycles' INDEX.csv (see the tests):
duration = t_end − t_start; distance = trapezoidal ∫v dt; mean speed =
distance / duration; a stop = a sample at ≤ 0.01 km/h after one above it;
idle fraction = share of samples at ≤ 0.01 km/h; accelerations = Δv/Δt.
Positive kinetic energy per distance (PKE) = Σ max(0, v²ᵢ₊₁ − v²ᵢ) / distance.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.io.cycle_files import Cycle

STOP_KMH = 0.01


def cycle_stats(c: Cycle) -> dict:
    t, v = c.time_s, c.speed_mps
    kmh = v * 3.6
    dist = c.distance_m
    acc = np.diff(v) / np.diff(t)
    still = kmh <= STOP_KMH
    stops = int(np.sum(~still[:-1] & still[1:]))
    dur = c.duration_s
    return {
        "cycle": c.name,
        "samples": int(len(t)),
        "duration_s": dur,
        "distance_km": dist / 1000.0,
        "max_speed_kmh": float(kmh.max()),
        "mean_speed_kmh": dist / dur * 3.6 if dur > 0 else 0.0,
        "idle_fraction": float(np.mean(still)),
        "stops": stops,
        "max_accel_ms2": float(acc.max()),
        "max_decel_ms2": float(acc.min()),
        "positive_kinetic_energy_m_per_s2": positive_kinetic_energy(t, v),
    }


def positive_kinetic_energy(t, v) -> float:
    dist = float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))
    return float(np.sum(np.maximum(np.diff(v * v), 0.0)) / dist) if dist > 0 else 0.0


def _trapz(t, v):
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))


def simplify(t, v_kmh, tolerance_kmh: float, distance_tolerance: float = 0.001):
    """Knot indices of a piecewise-linear description of the trace.

    Ramer–Douglas–Peucker on the vertical (speed) deviation: every sample of
    the trace lies within ``tolerance_kmh`` of the straight lines between
    knots, and knots are samples of the trace, so the trace's own values hold
    at every knot.  Knots are then added where the area between trace and
    lines is largest until the distance agrees within ``distance_tolerance``.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v_kmh, dtype=float)
    n = len(t)
    keep = np.zeros(n, bool)
    keep[0] = keep[-1] = True
    # Both sides of every start and end of a standstill are knots, so stops
    # and idle time are kept exactly.
    still = v <= STOP_KMH
    change = np.flatnonzero(still[1:] != still[:-1])
    keep[change] = True
    keep[change + 1] = True
    fixed = np.flatnonzero(keep)
    stack = list(zip(fixed[:-1], fixed[1:]))
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        seg = slice(i + 1, j)
        line = v[i] + (v[j] - v[i]) * (t[seg] - t[i]) / (t[j] - t[i])
        dev = np.abs(v[seg] - line)
        k = int(np.argmax(dev))
        if dev[k] > tolerance_kmh:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    ref = _trapz(t, v)
    for _ in range(n):
        idx = np.flatnonzero(keep)
        approx = np.interp(t, t[idx], v[idx])
        err = _trapz(t, approx) - ref
        if ref == 0 or abs(err) <= distance_tolerance * ref:
            break
        # signed area error per segment; split the one that errs most in err's direction
        seg_err = np.array([_trapz(t[a:b + 1], approx[a:b + 1] - v[a:b + 1]) for a, b in zip(idx[:-1], idx[1:])])
        order = np.argsort(-seg_err * np.sign(err))
        for s in order:
            a, b = idx[s], idx[s + 1]
            if b - a >= 2:
                m = a + 1 + int(np.argmax(np.abs(v[a + 1:b] - approx[a + 1:b])))
                keep[m] = True
                break
        else:
            break
    return np.flatnonzero(keep)
