"""Several buses on one cycle, side by side: the paper's Table 5 for any set.

The comparison is a results document (``kind: results``, see
``hesbus_cli.io.result_files``): what ``hesbus compare --json`` prints can be
read back by ``hesbus cost --results``.
"""

from __future__ import annotations

from pathlib import Path

from hesbus_cli.errors import InputError, warn


IMPROVEMENT_BASES = (("equivalent_fuel_l_per_100km", "equivalent fuel"),
                     ("diesel_equivalent_l_per_100km", "diesel equivalent of the battery energy by energy content"),
                     ("engine_fuel_l_per_100km", "engine fuel"))


def _fuel_for_improvement(row: dict) -> tuple[float, str]:
    """The fuel a row's improvement is computed on, and its name: equivalent fuel where
    the bus has one (Table 5), a battery-electric bus's diesel equivalent, else engine fuel."""
    for key, basis in IMPROVEMENT_BASES:
        if row.get(key) is not None:
            return row[key], basis
    raise KeyError("engine_fuel_l_per_100km")


def result_row(label: str, graph, result) -> dict:
    """One bus's line of Table 5 from a simulation result."""
    from hesbus_cli.analyses.fuel import summary

    from hesbus_cli import bundled

    s = summary(result)
    bal = s.get("balance") or {}
    return {
        "vehicle": graph.name,
        # a path as an absolute one, so that the results file can be read from anywhere
        "vehicle_file": str(Path(label).resolve()) if bundled.looks_like_path(label) else label,
        "powertrain": graph.powertrain,
        "engine_fuel_l_per_100km": s["fuel_l_per_100km"],
        "equivalent_fuel_l_per_100km": s.get("equivalent_fuel_l_per_100km"),
        "electricity_kwh_per_100km": s.get("electricity_kwh_per_100km"),
        "diesel_equivalent_l_per_100km": s.get("diesel_equivalent_l_per_100km"),
        "improvement_basis": None,
        "battery_life_cycles": s.get("battery_life_cycles"),
        "fuel_economy_improvement_pct": None,
        "distance_km": s["distance_km"],
        "max_speed_error_kmh": s["max_speed_error_kmh"],
        "balance_threshold": bal.get("threshold"),
        "balance_value": bal.get("value"),
        "balanced": None,
        "balance_note": None,
    }


def improvements(rows: list[dict], reference: str | None) -> str:
    """Fill in each row's fuel economy improvement over the reference bus [%]
    (equivalent fuel where a bus has one, as Table 5; the first bus by default,
    and ``compare`` has checked a named one); returns the reference's name."""
    names = [r["vehicle"] for r in rows]
    ref = reference if reference is not None else names[0]
    base = _fuel_for_improvement(rows[names.index(ref)])[0]
    for r in rows:
        fuel, r["improvement_basis"] = _fuel_for_improvement(r)
        r["fuel_economy_improvement_pct"] = None if r["vehicle"] == ref else 100.0 * (base - fuel) / base
    return ref


BALANCE_WAY_OUT = ("run with --no-balance for a plain single pass, widen the ranges of the vehicle file's "
                   "strategy.balance, or choose another strategy")


def can_balance(graph) -> bool:
    """Whether a bus's file says how to balance its charge (a hybrid with a balance section)."""
    return graph.powertrain != "conventional" and graph.strategy is not None and graph.strategy.balance is not None


def run_or_single_pass(graph, cycle, *, balance: bool | None = None, **kwargs):
    """The one policy for a hybrid that cannot be charge balanced on a cycle, in every
    command (``simulate``, ``compare``, ``cost``, ``reproduce``): its single pass with
    the file's thresholds, and the reason.  Returns (result, None) where the run did
    as asked, (single pass, reason) where the balance was not reached."""
    from hesbus_cli.simulation import run
    from hesbus_cli.simulation.balance import BalanceError

    try:
        return run(graph, cycle, balance=balance, **kwargs), None
    except BalanceError as exc:
        note = str(exc)
        # a plausibility warning (``errors.warn``): on stderr, in the JSON's warnings, --strict refuses it
        warn("balance_not_reached", f"{note}; the result is a single pass (its equivalent fuel counts the "
             f"storage's change, balanced: false); {BALANCE_WAY_OUT}", where=f"{graph.name}.strategy.balance")
        return run(graph, cycle, balance=False, **kwargs), note


def strategy_variants(vehicles: list[tuple[str, object]], strategies) -> list[tuple[str, object, str | None]]:
    """(label, graph, strategy name) for each bus under each of ``strategies`` it has
    (``rule``: its file's own; ``ecms``, ``dp``: its bundled ``<vehicle>_ecms`` or
    ``<vehicle>_dp`` file; or a strategy file's path).  A bus without one of them (the
    diesel bus has no strategy) is left out of that
    one, with the warning ``strategy_not_available``."""
    from hesbus_cli import bundled
    from hesbus_cli.loader.strategy_files import RULE, check_name, with_strategy

    if not strategies:
        return [(label, g, None) for label, g in vehicles]
    for name in strategies:
        check_name(name)              # a typo is refused, not taken for a strategy some bus lacks
    out = []
    for label, g in vehicles:
        for name in strategies:
            if name == RULE or g.strategy is None:
                if g.strategy is None and name != strategies[0]:
                    continue        # a bus with no strategy: one row, under the first asked
                out.append((label, g, name if g.strategy is not None else None))
                continue
            if not bundled.looks_like_path(name) and f"{g.name}_{name}" not in bundled.names("strategies") \
                    and name not in bundled.names("strategies"):
                warn("strategy_not_available", f"bus {g.name!r} has no bundled {name} strategy "
                     f"(strategies/{g.name}_{name}.yaml): its row under {name} is left out",
                     where=f"{g.name}.strategy")
                continue
            out.append((label, with_strategy(g, name), name))
    return out


def compare(vehicles: list[tuple[str, object]], cycle, *, reference: str | None = None,
            balance: bool | None = None, strategies=None) -> dict:
    """Run every (label, graph) on ``cycle`` and tabulate (balanced as each file asks,
    or as ``balance`` says for all hybrids).  A hybrid that cannot be balanced on the
    cycle gets its single pass, with ``balanced: false`` and the reason in
    ``balance_note`` (its equivalent fuel counts the storage's change).  With
    ``strategies`` each bus is run under each of them it has (``strategy_variants``), a
    row each, the improvement measured from the reference bus's first one."""
    from hesbus_cli.analyses.cycles import cycle_stats
    from hesbus_cli.analyses.plausibility import result_warnings

    names = [g.name for _, g in vehicles]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"vehicle {dup[0]!r} is given more than once")
    if reference is not None and reference not in names:
        raise InputError(f"--reference {reference!r} is not among the buses compared ({', '.join(names)})")
    distance_km = cycle_stats(cycle)["distance_km"]
    if distance_km <= 0:
        raise InputError(f"cycle {cycle.name!r} covers no distance: fuel per 100 km has no meaning on it")
    rows = []
    results = {}
    for label, g, strategy_name in strategy_variants(vehicles, strategies):
        # balanced where the file says how (a balance section) unless --no-balance;
        # --balance cannot balance a hybrid whose file gives no threshold to search
        can = can_balance(g)
        asked = can and balance is not False
        # --no-balance: plain single passes; otherwise as the file asks (an accumulator in
        # cyclic steady state, the SOC balanced where the strategy says how)
        wanted = False if balance is False else (balance if can else None)
        # one bus that cannot sustain its charge on this cycle does not stop the table:
        # its row is the single pass with its file's thresholds, and says so
        res, note = run_or_single_pass(g, cycle, balance=wanted)
        result_warnings(res)
        results[g.name if strategy_name in (None, "rule") else f"{g.name}:{strategy_name}"] = res
        row = result_row(label, g, res)
        if strategies:
            row["strategy"] = strategy_name
        if asked:
            row["balanced"] = note is None
            row["balance_note"] = note
        rows.append(row)
    ref = improvements(rows, reference)
    doc = {
        "kind": "results",
        "name": f"hesbus compare on {cycle.name}",
        "source": ("hesbus simulate, single passes" if balance is False else
                   "hesbus simulate, hybrids charge balanced where their files say how"
                   + ("; not reached for " + ", ".join(r["vehicle"] for r in rows if r["balanced"] is False)
                      if any(r["balanced"] is False for r in rows) else "")),
        "cycle": cycle.name,
        "cycle_distance_km": distance_km,
        "reference": ref,
        "vehicles": rows,
    }
    return doc, results
