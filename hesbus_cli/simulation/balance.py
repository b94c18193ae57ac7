"""Charge sustaining: find the strategy threshold at which the storage ends
the cycle where it started (the paper tuned v0 by hand, Section 5.2).

A bounded root search (Illinois variant of regula falsi, falling back to
bisection) on the threshold named in the strategy's ``balance`` section,
stopping when the final SOC is within the tolerance of the initial SOC.  On a
long cycle (issue 10) the end level sits at the storage's limits over most of the
range and is a staircase near the balance: the range's far end is run only where
the file's value and the near end do not already bracket the balance, a run held
at a limit gives the secant its drift (``_secant_value``), and a run landing on
an end's step halves the bracket.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.errors import InputError, SimulationError


class BalanceError(SimulationError):
    """No threshold in the ranges the file gives ends the cycle with the storage where it began."""


def _imbalance(result):
    return float(result.level[-1] - result.level[0])


def balanced_run(run_with, strategy, vehicle: str, cycle: str):
    """The run whose storage ends where it began.

    ``run_with(strategy)`` runs one single pass with a strategy and returns its
    result (any powertrain: the search only reads the result's storage level).
    Search the strategy's balance threshold; where no value of it in its range
    balances and the file names a fallback threshold, fix the first at the value
    tried that came closest and search the fallback."""
    spec = strategy.balance
    if spec is None:
        raise InputError(f"{vehicle}: the strategy has no balance section (threshold, range) "
                         "to search; add strategy.balance to the vehicle file or run with --no-balance")
    evaluations = 0       # runs counted, not kept: each run of a day-long cycle holds tens of MB
    closest = {}          # threshold name -> (|imbalance|, value) of the closest run so far

    def make_f(base, name):
        def f(x):
            nonlocal evaluations
            evaluations += 1
            r = run_with(base.with_threshold(name, x))
            fx = _imbalance(r)
            if name not in closest or abs(fx) < closest[name][0]:
                closest[name] = (abs(fx), x)
            return fx, r
        return f

    found, ends = _search(make_f(strategy, spec.threshold), spec.threshold, spec.range,
                          strategy.threshold_value(spec.threshold), spec)
    if found is not None:
        return _tag(found[1], spec.threshold, found[0], evaluations)
    tried = f"{spec.threshold} in [{spec.range[0]:g}, {spec.range[1]:g}] " \
            f"(final minus initial level {ends[0]:+.4f} and {ends[1]:+.4f} at its ends)"
    if spec.fallback_threshold is not None:
        # the first threshold at the value that came closest (the imbalance may jump across
        # zero where a mode switch moves from one interval to another), the fallback searched
        x_best = closest[spec.threshold][1]
        base = strategy.with_threshold(spec.threshold, x_best)
        name2 = spec.fallback_threshold
        found, ends2 = _search(make_f(base, name2), name2, spec.fallback_range, base.threshold_value(name2), spec)
        if found is not None:
            r = _tag(found[1], name2, found[0], evaluations)
            r.balance["also"] = {spec.threshold: x_best}
            return r
        tried += f", then {name2} in [{spec.fallback_range[0]:g}, {spec.fallback_range[1]:g}] with " \
                 f"{spec.threshold} = {x_best:g} ({ends2[0]:+.4f} and {ends2[1]:+.4f})"
    raise BalanceError(f"{vehicle}: the storage could not be balanced within {spec.soc_tolerance:g} "
                       f"on {cycle}: tried {tried}; widen the ranges or change the other thresholds")


def _search(f, name, rng, current, spec):
    """Illinois regula falsi on f in rng; ((x, run) or None, (f(lo), f(hi))).
    A run not returned is let go once judged, before the next one.

    The secant steps take each run's ``_secant_value`` (its imbalance, or, for a
    run whose storage sat at a limit for most of the cycle, the drift before it got
    there), the acceptance its imbalance."""
    tol = spec.soc_tolerance
    lo, hi = rng
    if lo <= current <= hi:
        fc, rc = f(current)
        if abs(fc) <= tol:
            return (current, rc), (fc, fc)
        sc = _secant_value(rc, fc, tol)
        del rc
    else:
        fc = None
    flo, rlo = f(lo)
    if abs(flo) <= tol:
        return (lo, rlo), (flo, flo)
    slo = _secant_value(rlo, flo, tol)
    del rlo
    if fc is not None and flo * fc < 0:
        # the file's value and the low end bracket a root: the high end is not run (on a
        # long cycle it drains the storage to its floor, the costliest run of the search);
        # the iterations below are those that running it would have given
        a, fa, b, fb = lo, slo, current, sc
        fhi = None
    else:
        fhi, rhi = f(hi)
        if abs(fhi) <= tol:
            return (hi, rhi), (flo, fhi)
        shi = _secant_value(rhi, fhi, tol)
        del rhi
        if flo * fhi > 0:
            return None, (flo, fhi)
        a, fa, b, fb = lo, slo, hi, shi
        if fc is not None:
            if fa * sc < 0:
                b, fb = current, sc
            else:
                a, fa = current, sc
    side = 0
    flat = False
    va, vb = fa, fb           # the ends' values as run (fa may be halved): a run giving one again is on a step
    for _ in range(spec.max_iterations):
        x = (a * fb - b * fa) / (fb - fa)
        if flat or not (min(a, b) < x < max(a, b)) or abs(b - a) < 1e-6:
            x = 0.5 * (a + b)
        fx, rx = f(x)
        if abs(fx) <= tol:
            return (x, rx), (flo, fhi)
        fx = _secant_value(rx, fx, tol)
        del rx
        # the end level is a staircase near the balance on a long cycle (a mode switch moves
        # from one interval to the next): where a run lands on the same step as an end, the
        # secant through them points nowhere, and the next run halves the bracket instead
        flat = fx in (va, vb)
        if fx * fb < 0:
            a, fa, va = b, fb, vb
            side = 0
        else:
            fa = fa / 2 if side == -1 else fa
            side = -1
        b, fb, vb = x, fx, fx
        if abs(b - a) < 1e-4:
            break
    if fhi is None:
        fhi = f(hi)[0]        # for the message (and the closest run) where no balance was found
    return None, (flo, fhi)


HELD = 0.5      # a run held at a storage limit from before this share of the cycle on: ``_secant_value``


def _secant_value(result, fx: float, tol: float) -> float:
    """The value a run gives the search's secant: its imbalance ``fx``, except where its
    storage reached a limit (the SOC below which the machine stops driving, above which it
    stops regenerating) before half the cycle and stayed near it (within a quarter of
    its distance from the start), as on a long cycle far
    from the balance: its end level then says only on which side the balance lies (every
    such run ends about the same), and the secant through two of them is a blind
    bisection.  For such a run, the imbalance it drifted to by the time it first reached
    that limit, drawn on over the whole cycle: ``fx`` divided by the fraction of the cycle
    it took.  Same sign as ``fx``; equal to it for every run that ends away from a limit
    or reaches it late."""
    level = np.asarray(result.level, dtype=float)
    t = np.asarray(result.time_s, dtype=float)
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    if span <= 0.0 or abs(fx) <= tol:
        return fx
    extreme = float(level.max() if fx > 0 else level.min())
    reach = extreme - float(level[0])
    if reach == 0.0 or fx / reach < 0.75:
        return fx                    # not ending near the limit: not held there
    off = np.abs(level - extreme)
    first = int(np.argmax(off <= tol))
    frac = float(t[first] - t[0]) / span
    if frac >= HELD or float(off[first:].max()) > 0.25 * abs(reach):
        return fx                    # reached late, or not held there
    return fx / max(frac, 1.0 / (len(t) - 1))


def _tag(result, name, value, evaluations):
    result.balance = {"threshold": name, "value": value, "evaluations": evaluations,
                      "imbalance": _imbalance(result)}
    return result


def cyclic_accumulator(run_from, p_lo: float, p_hi: float, p_start: float, tol_pa: float = 1e5,
                       max_runs: int = 12, fixed_point_runs: int = 4):
    """The run whose accumulator ends within ``tol_pa`` of where it began (cyclic steady
    state: the bus drives the cycle again and again, so the accumulator's charge is not
    a saving of this cycle).  ``run_from(p0)`` runs the cycle from initial gas pressure
    p0 [Pa] and returns (result, final pressure).  A secant search on
    g(p0) = p_end − p0 from ``p_start``, kept inside [p_lo, p_hi] and falling back to
    bisection once g changes sign, then, where it finds no zero (g jumps), up to
    ``fixed_point_runs`` runs each from where the one before ended.  Returns (result,
    record): the record says where it started and ended, how many runs it took, and,
    where no initial pressure in the range ends where it began, why."""
    runs = []         # (|end - start|, start, the run where it is the closest so far else None, end)

    def g(p0):
        r, p_end = run_from(p0)
        err = abs(p_end - p0)
        best = min(runs, key=lambda x: x[0]) if runs else None
        if best is None or err < best[0]:
            # only the closest run is kept (each of a day-long cycle, or a forward one, holds tens of MB)
            if best is not None:
                runs[runs.index(best)] = (best[0], best[1], None, best[3])
            runs.append((err, p0, r, p_end))
        else:
            runs.append((err, p0, None, p_end))
        return p_end - p0

    def record(converged, note=None):
        err, p0, r, p_end = min(runs, key=lambda x: x[0])
        return r, {"initial_pressure_bar": p0 / 1e5, "final_pressure_bar": p_end / 1e5,
                   "runs": len(runs), "converged": converged, "note": note}

    a, ga = p_start, g(p_start)
    if abs(ga) <= tol_pa:
        return record(True)
    # a second point: where the accumulator ended (the next cycle's start), within bounds
    b = min(p_hi, max(p_lo, a + ga))
    if b == a:
        b = p_lo if ga < 0 else p_hi
    gb = g(b)
    bracket = None
    while len(runs) < max_runs:
        if abs(gb) <= tol_pa:
            return record(True)
        if ga * gb < 0:
            bracket = (a, ga, b, gb) if a < b else (b, gb, a, ga)
        if bracket is not None:
            lo, glo, hi, ghi = bracket
            x = lo - glo * (hi - lo) / (ghi - glo)
            if not (lo < x < hi):
                x = 0.5 * (lo + hi)
            gx = g(x)
            if abs(gx) <= tol_pa:
                return record(True)
            bracket = (lo, glo, x, gx) if glo * gx < 0 else (x, gx, hi, ghi)
            a, ga, b, gb = bracket
            if bracket[2] - bracket[0] < 1e3:
                break
            continue
        x = b - gb * (b - a) / (gb - ga) if gb != ga else (p_lo if gb < 0 else p_hi)
        x = min(p_hi, max(p_lo, x))
        if x in (a, b):
            # pinned at a bound with the same sign: no initial pressure in range balances
            break
        a, ga, b, gb = b, gb, x, g(x)
    # g jumps where a discrete event (a mode switch, an engine start and what it draws from
    # the accumulator) moves from one interval to another, and the search above may close on
    # a jump: drive the cycle again from where the closest run ended, as the bus would the
    # next time round, a few times (a fixed-point iteration), before giving up
    x = min(runs, key=lambda r: r[0])[3]
    for _ in range(fixed_point_runs):
        x = min(p_hi, max(p_lo, x))
        if any(x == r[1] for r in runs):
            break
        gx = g(x)
        if abs(gx) <= tol_pa:
            return record(True)
        x = x + gx
    sign = "above" if min(runs, key=lambda r: r[0])[3] > min(runs, key=lambda r: r[0])[1] else "below"
    return record(False, f"no initial pressure in [{p_lo / 1e5:.1f}, {p_hi / 1e5:.1f}] bar ends within "
                         f"{tol_pa / 1e5:g} bar of its start: the closest ends {sign} it "
                         f"(the cycle {'charges' if sign == 'above' else 'drains'} the accumulator more than "
                         "the strategy's thresholds let it give back)")
