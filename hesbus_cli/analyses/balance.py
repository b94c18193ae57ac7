"""Charge sustaining: find the strategy threshold at which the storage ends
the cycle where it started (the paper tuned v0 by hand, Section 5.2).

A bounded root search (Illinois variant of regula falsi, falling back to
bisection) on the threshold named in the strategy's ``balance`` section,
stopping when the final SOC is within the tolerance of the initial SOC.
"""

from __future__ import annotations

from hesbus_cli.errors import InputError, SimulationError


def _imbalance(result):
    return float(result.level[-1] - result.level[0])


def balanced_run(graph, cycle, *, initial_level=None):
    strategy = graph.strategy
    spec = strategy.balance
    if spec is None:
        raise InputError(f"{graph.name}: the strategy has no balance section (threshold, range) "
                         "to search; add strategy.balance to the vehicle file or run with --no-balance")
    name = spec.threshold
    tol = spec.soc_tolerance
    lo, hi = spec.range
    runs = {}

    from hesbus_cli.simulation import single_pass

    def f(x):
        r = single_pass(graph, cycle, strategy.with_threshold(name, x), initial_level)
        runs[x] = r
        return _imbalance(r)

    current = strategy.threshold_value(name)
    fc = f(current) if lo <= current <= hi else None
    if fc is not None and abs(fc) <= tol:
        return _tag(runs[current], name, current, 1)
    flo, fhi = f(lo), f(hi)
    if abs(flo) <= tol:
        return _tag(runs[lo], name, lo, len(runs))
    if abs(fhi) <= tol:
        return _tag(runs[hi], name, hi, len(runs))
    if flo * fhi > 0:
        raise SimulationError(
            f"{graph.name}: no value of {name} in [{lo:g}, {hi:g}] balances the storage on {cycle.name}: "
            f"the final minus initial level is {flo:+.4f} at {lo:g} and {fhi:+.4f} at {hi:g}; "
            "widen strategy.balance.range or change the other thresholds")
    a, fa, b, fb = lo, flo, hi, fhi
    if fc is not None:
        if fa * fc < 0:
            b, fb = current, fc
        else:
            a, fa = current, fc
    side = 0
    for _ in range(spec.max_iterations):
        x = (a * fb - b * fa) / (fb - fa)
        if not (min(a, b) < x < max(a, b)) or abs(b - a) < 1e-6:
            x = 0.5 * (a + b)
        fx = f(x)
        if abs(fx) <= tol:
            return _tag(runs[x], name, x, len(runs))
        if fx * fb < 0:
            a, fa = b, fb
            side = 0
        else:
            fa = fa / 2 if side == -1 else fa
            side = -1
        b, fb = x, fx
        if abs(b - a) < 1e-4:
            break
    best = min(runs, key=lambda x: abs(_imbalance(runs[x])))
    raise SimulationError(
        f"{graph.name}: {name} could not balance the storage within {tol:g} on {cycle.name}: "
        f"the closest, {best:.3f}, leaves {_imbalance(runs[best]):+.4f} "
        "(the final level jumps across the tolerance there); change the tolerance or another threshold")


def _tag(result, name, value, evaluations):
    result.balance = {"threshold": name, "value": value, "evaluations": evaluations,
                      "imbalance": _imbalance(result)}
    return result
