"""Charge sustaining: find the strategy threshold at which the storage ends
the cycle where it started (the paper tuned v0 by hand, Section 5.2).

A bounded root search (Illinois variant of regula falsi, falling back to
bisection) on the threshold named in the strategy's ``balance`` section,
stopping when the final SOC is within the tolerance of the initial SOC.  On a
long cycle (issue 10) the end level sits at the storage's limits over most of the
range and is a staircase near the balance: the range's far end is run only where
the file's value and the near end do not already bracket the balance, a run held
at a limit gives the secant its drift (``_secant_value``), and a run landing on
an end's step halves the bracket.  A day of four hours or more is searched from the
balance of its first quarter (``prefix_of``, ``Start``, ``_search_near``): every
shorter cycle exactly as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hesbus_cli.errors import InputError, SimulationError
from hesbus_cli.io.cycle_files import Cycle


class BalanceError(SimulationError):
    """No threshold in the ranges the file gives ends the cycle with the storage where it began."""


def _imbalance(result):
    return float(result.level[-1] - result.level[0])


def balanced_run(run_with, strategy, vehicle: str, cycle: str, start: "Start | None" = None):
    """The run whose storage ends where it began.

    ``run_with(strategy)`` runs one single pass with a strategy and returns its
    result (any powertrain: the search only reads the result's storage level).
    Search the strategy's balance threshold; where no value of it in its range
    balances and the file names a fallback threshold, fix the first at the value
    tried that came closest and search the fallback.  ``start``: on a long cycle,
    the balance found on its prefix (``prefix_of``, ``Start``), searched from first
    in a narrow bracket (``_search_near``); where that finds none, the search above
    runs as it would without it."""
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

    if start is not None:
        also = {}
        if start.threshold == spec.threshold:
            base, rng = strategy, spec.range
        elif start.threshold == spec.fallback_threshold and spec.threshold in start.also:
            also = {spec.threshold: start.also[spec.threshold]}
            base, rng = strategy.with_threshold(spec.threshold, also[spec.threshold]), spec.fallback_range
        else:
            base = None
        if base is not None:
            found, bracket = _search_near(make_f(base, start.threshold), rng, start.value, start.slope, spec)
            if found is not None:
                r = _tag(found[1], start.threshold, found[0], evaluations, bracket, start.slope)
                if also:
                    r.balance["also"] = also
                r.balance["prefix"] = start.record
                return r
        closest.clear()       # the search below as without the start (its fallback's first threshold too)

    found, ends, bracket = _search(make_f(strategy, spec.threshold), spec.threshold, spec.range,
                                   strategy.threshold_value(spec.threshold), spec)
    if found is not None:
        return _tag(found[1], spec.threshold, found[0], evaluations, bracket)
    tried = f"{spec.threshold} in [{spec.range[0]:g}, {spec.range[1]:g}] " \
            f"(final minus initial level {ends[0]:+.4f} and {ends[1]:+.4f} at its ends)"
    if spec.fallback_threshold is not None:
        # the first threshold at the value that came closest (the imbalance may jump across
        # zero where a mode switch moves from one interval to another), the fallback searched
        x_best = closest[spec.threshold][1]
        base = strategy.with_threshold(spec.threshold, x_best)
        name2 = spec.fallback_threshold
        found, ends2, bracket = _search(make_f(base, name2), name2, spec.fallback_range,
                                        base.threshold_value(name2), spec)
        if found is not None:
            r = _tag(found[1], name2, found[0], evaluations, bracket)
            r.balance["also"] = {spec.threshold: x_best}
            return r
        tried += f", then {name2} in [{spec.fallback_range[0]:g}, {spec.fallback_range[1]:g}] with " \
                 f"{spec.threshold} = {x_best:g} ({ends2[0]:+.4f} and {ends2[1]:+.4f})"
    raise BalanceError(f"{vehicle}: the storage could not be balanced within {spec.soc_tolerance:g} "
                       f"on {cycle}: tried {tried}; widen the ranges or change the other thresholds")


# A day of service is balanced from its first part (issue 10): the rule and its reasons.
PREFIX_SHARE = 0.25     # the prefix: the first quarter of the cycle, to a standstill
MIN_PREFIX_S = 3600.0   # ... where that quarter lasts an hour or more (the cycle four hours or more)
MAX_WIDENINGS = 4       # the narrow bracket's step doubled at most this many times (16 predicted steps)


def prefix_of(cycle):
    """The first part of ``cycle`` whose balance starts the search on it, or None.

    A charge-sustaining threshold is a property of the driving, not of the clock: the
    threshold that holds the battery over the first hours of a day of service holds it,
    to within the steps of the mode switches it moves, over the day if the day drives
    alike, and the day's end level is then about the prefix's drift times the day's
    length over the prefix's.  The search on the whole day starts there, in a bracket
    the prefix's slope predicts (``_search_near``), and the day's own runs still decide:
    the answer meets the same tolerance on the whole cycle, and where the day does not
    drive like its first part (no balance near the prefix's) the ordinary search over
    the file's range runs as it would have.  The prefix is the first quarter of the
    cycle, so its search costs a quarter of a day's run per evaluation (and is itself
    started from its own first quarter where that is long enough, a geometric sum);
    it ends at the first standstill from there on (a bus stop, before half the cycle),
    as a drive cycle does, so that no kinetic energy is left in the bus to be regenerated
    after its end.  It is used only where that quarter lasts an hour or more: an hour
    of city driving is some tens of stops, enough that its balance is the route's and
    not one stop's, and longer than every standard test cycle (the 16 bundled ones last
    5-55 minutes, London's UKBUS6 the longest), whose balance is searched exactly as
    before: a cycle under four hours is never split."""
    t = np.asarray(cycle.time_s, dtype=float)
    duration = float(t[-1] - t[0])
    if PREFIX_SHARE * duration < MIN_PREFIX_S:
        return None
    v = np.asarray(cycle.speed_mps, dtype=float)
    standing = np.flatnonzero((t >= t[0] + PREFIX_SHARE * duration) & (t <= t[0] + 0.5 * duration) & (v == 0.0))
    if not len(standing):
        return None
    k = int(standing[0]) + 1
    return Cycle(name=f"{cycle.name} (first {t[k - 1] - t[0]:.0f} s)", time_s=cycle.time_s[:k],
                 speed_mps=cycle.speed_mps[:k], grade=cycle.grade[:k], source=cycle.source,
                 meta={**cycle.meta, "prefix_of": cycle.name})


def prefix_strategy(strategy, prefix, cycle):
    """The strategy the prefix is balanced with: the day's tolerance times the prefix's share
    of the day.  The tolerance is what the day may drift in all; a prefix a quarter of the
    day long gets a quarter of it, so that its drift, were the rest of the day driven
    alike, would add up to no more than the day's (on a staircase a balance within the
    day's tolerance on a quarter would be four times too coarse to carry over)."""
    spec = strategy.balance
    share = prefix.duration_s / cycle.duration_s
    return replace(strategy, balance=spec.model_copy(update={"soc_tolerance": spec.soc_tolerance * share}))


@dataclass(frozen=True)
class Start:
    """Where the search on a long cycle starts: the balance found on its prefix."""

    threshold: str            # the threshold that balanced the prefix (the first or the fallback)
    value: float
    slope: float | None       # the day's end level per unit of the threshold: the prefix's, times the day over the prefix
    also: dict                # the first threshold's value, where the fallback balanced the prefix
    cyclic_start: float | None   # where the prefix's accumulator was in cyclic steady state [Pa], if it has one
    record: dict              # what the day's result reports of its prefix

    @classmethod
    def of(cls, prefix_result, prefix, cycle, cyclic_storage=None) -> "Start":
        b = prefix_result.balance
        slope = getattr(prefix_result, "balance_slope", None)
        scale = (cycle.time_s[-1] - cycle.time_s[0]) / (prefix.time_s[-1] - prefix.time_s[0])
        record = {"duration_s": prefix.duration_s, "soc_tolerance": prefix_result.strategy.balance.soc_tolerance,
                  "threshold": b["threshold"], "value": b["value"], "evaluations": b["evaluations"]}
        if "prefix" in b:
            record["prefix"] = b["prefix"]
        acc = getattr(prefix_result, "accumulator_cycle", None) if cyclic_storage is not None else None
        return cls(threshold=b["threshold"], value=b["value"], slope=None if slope is None else slope * scale,
                   also=dict(b.get("also", {})), record=record,
                   cyclic_start=None if acc is None else acc["initial_pressure_bar"] * 1e5)

    def moved(self, result) -> "Start":
        """The start for another round on the same cycle, from the balance ``result`` found."""
        b = result.balance
        slope = getattr(result, "balance_slope", None) or self.slope
        return Start(threshold=b["threshold"], value=b["value"], slope=slope, also=dict(b.get("also", {})),
                     cyclic_start=self.cyclic_start, record=self.record)


def _search_near(f, rng, x0, slope, spec):
    """The search from a prefix's balance ``x0``: ((x, run) or None, bracket or None).

    The run at x0 first; where it does not hold, the next where the prefix's slope,
    drawn through it, crosses zero, then steps twice as long from x0 on the same side
    (at most ``MAX_WIDENINGS`` times, inside ``rng``) until the imbalance changes sign,
    and the Illinois iterations in that bracket (``_refine``).  None where it brackets
    nothing (the day does not drive like its prefix) or the bracket holds no balance:
    the caller then searches as it would have without a start."""
    tol = spec.soc_tolerance
    lo, hi = rng
    x0 = min(hi, max(lo, x0))
    f0, r0 = f(x0)
    if abs(f0) <= tol:
        return (x0, r0), None
    s0 = _secant_value(r0, f0, tol)
    del r0
    if not slope or not math.isfinite(slope):
        return None, None
    step = -s0 / slope
    step = math.copysign(max(abs(step), 1e-4), step)
    x_prev, s_prev = x0, s0
    for _ in range(MAX_WIDENINGS + 1):
        x = min(hi, max(lo, x0 + step))
        if x == x_prev:
            return None, None             # at the range's end, still on x0's side
        fx, rx = f(x)
        if abs(fx) <= tol:
            return (x, rx), None
        sx = _secant_value(rx, fx, tol)
        del rx
        if sx * s0 < 0:
            return _refine(f, x_prev, s_prev, x, sx, spec)
        x_prev, s_prev = x, sx
        step *= 2.0
    return None, None


def _search(f, name, rng, current, spec):
    """Illinois regula falsi on f in rng; ((x, run) or None, (f(lo), f(hi)), the bracket
    (a, f(a), b, f(b)) in which x was found, None where an end or the file's value held).
    A run not returned is let go once judged, before the next one.

    The secant steps take each run's ``_secant_value`` (its imbalance, or, for a
    run whose storage sat at a limit for most of the cycle, the drift before it got
    there), the acceptance its imbalance."""
    tol = spec.soc_tolerance
    lo, hi = rng
    if lo <= current <= hi:
        fc, rc = f(current)
        if abs(fc) <= tol:
            return (current, rc), (fc, fc), None
        sc = _secant_value(rc, fc, tol)
        del rc
    else:
        fc = None
    flo, rlo = f(lo)
    if abs(flo) <= tol:
        return (lo, rlo), (flo, flo), None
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
            return (hi, rhi), (flo, fhi), None
        shi = _secant_value(rhi, fhi, tol)
        del rhi
        if flo * fhi > 0:
            return None, (flo, fhi), None
        a, fa, b, fb = lo, slo, hi, shi
        if fc is not None:
            if fa * sc < 0:
                b, fb = current, sc
            else:
                a, fa = current, sc
    found, bracket = _refine(f, a, fa, b, fb, spec)
    if found is not None:
        return found, (flo, fhi), bracket
    if fhi is None:
        fhi = f(hi)[0]        # for the message (and the closest run) where no balance was found
    return None, (flo, fhi), None


def _refine(f, a, fa, b, fb, spec):
    """The Illinois iterations in a bracket: a, b with values fa, fb of opposite signs;
    ((x, run) or None, the bracket (a, f(a), b, f(b)) as run in which x was found).

    The end level is a staircase near the balance on a long cycle (a mode switch moves
    from one interval to the next): where a run lands on the same step as an end, the
    secant through them points nowhere, and the next run halves the bracket instead."""
    tol = spec.soc_tolerance
    side = 0
    flat = False
    va, vb = fa, fb           # the ends' values as run (fa may be halved): a run giving one again is on a step
    for _ in range(spec.max_iterations):
        x = (a * fb - b * fa) / (fb - fa)
        if flat or not (min(a, b) < x < max(a, b)) or abs(b - a) < 1e-6:
            x = 0.5 * (a + b)
        fx, rx = f(x)
        if abs(fx) <= tol:
            return (x, rx), (a, va, b, vb)
        fx = _secant_value(rx, fx, tol)
        del rx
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
    return None, None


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


def _tag(result, name, value, evaluations, bracket=None, slope=None):
    """The balance found, in ``result.balance``; and, for a longer cycle whose prefix this
    cycle is (``Start.of``), the end level's slope per unit of the threshold across the
    bracket it was found in (``slope`` where it was found outside one)."""
    result.balance = {"threshold": name, "value": value, "evaluations": evaluations,
                      "imbalance": _imbalance(result)}
    if bracket is not None and bracket[2] != bracket[0]:
        slope = (bracket[3] - bracket[1]) / (bracket[2] - bracket[0])
    result.balance_slope = slope if slope else None
    return result


def cyclic_accumulator(run_from, p_lo: float, p_hi: float, p_start: float, tol_pa: float = 1e5,
                       max_runs: int = 12, fixed_point_runs: int = 4, first=None):
    """The run whose accumulator ends within ``tol_pa`` of where it began (cyclic steady
    state: the bus drives the cycle again and again, so the accumulator's charge is not
    a saving of this cycle).  ``run_from(p0)`` runs the cycle from initial gas pressure
    p0 [Pa] and returns (result, final pressure).  A secant search on
    g(p0) = p_end − p0 from ``p_start``, kept inside [p_lo, p_hi] and falling back to
    bisection once g changes sign, then, where it finds no zero (g jumps), up to
    ``fixed_point_runs`` runs each from where the one before ended.  Returns (result,
    record): the record says where it started and ended, how many runs it took, and,
    where no initial pressure in the range ends where it began, why.  ``first``: (result,
    final pressure) of the run from ``p_start``, where the caller has it (the charge
    balance's accepted run): taken as the search's first run, not run again."""
    runs = []         # (|end - start|, start, the run where it is the closest so far else None, end)

    def g(p0):
        nonlocal first
        if first is not None and p0 == p_start:
            (r, p_end), first = first, None
        else:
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
