"""Simulation over a drive cycle: one entry point for every powertrain."""

from __future__ import annotations

from hesbus_cli.errors import InputError
from hesbus_cli.simulation.balance import (BalanceError, Start, balanced_run, cyclic_accumulator, prefix_of,
                                          prefix_strategy)
from hesbus_cli.simulation.engine import simulate
from hesbus_cli.simulation.powertrains import POWERTRAINS, powertrain_of


METHODS = ("backward", "forward")


def run(graph, cycle, *, balance: bool | None = None, initial_levels: dict | None = None,
        initial_level: float | None = None, strategy=None, method: str = "backward", dt_s: float | None = None):
    """Simulate ``graph`` over ``cycle`` with its registered powertrain.

    ``strategy``: the file's when None.  ``initial_levels``: storage name → SOC
    [-] or pressure [Pa]; ``initial_level`` is the shorthand for the storage the
    strategy balances (the machine's, or the HESV's battery).  Balanced (charge
    sustaining, ``simulation.balance``) when ``balance`` is true or, if it is
    None, when the strategy asks for it; an accumulator the strategy does not
    balance runs in cyclic steady state unless ``balance`` is False or its start
    is given.  ``method``: ``backward`` (``simulation.engine``: quasi-static from
    the trace, with the forward check) or ``forward`` (``simulation.forward``: the
    driver's loop at the fixed step ``dt_s``); both search the balance the same
    way, each single pass by its own method.  A balanced run on a cycle of four hours or
    more starts its search from the balance of the cycle's first quarter (itself run
    balanced, ``balance.prefix_of``: why, and what it leaves as it was).
    """
    if method not in METHODS:
        raise InputError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    if method != "forward" and dt_s is not None:
        raise InputError(f"dt_s {dt_s:g}: a step applies to the forward method only (method='forward')")
    strategy = strategy if strategy is not None else graph.strategy
    if POWERTRAINS[graph.powertrain].needs_strategy and strategy is None:
        raise InputError(f"{graph.name}: a {graph.powertrain} needs a strategy section to be simulated")
    pt = powertrain_of(graph)
    levels = dict(initial_levels or {})
    if initial_level is not None:
        levels[pt.balanced_storage] = initial_level
    steady = balance is not False and pt.cyclic_storage is not None and pt.cyclic_storage not in levels
    if balance is None:
        balance = strategy is not None and strategy.balance is not None
    if balance and strategy is None:
        raise InputError(f"{graph.name}: a {graph.powertrain} has no strategy whose threshold could "
                         "balance its storage")
    if balance and strategy.balance is None:
        raise InputError(f"{graph.name}: the strategy has no balance section (threshold, range) "
                         "to search; add strategy.balance to the vehicle file or run with --no-balance")

    def plain(s, p0=None):
        lv = levels if p0 is None else {**levels, pt.cyclic_storage: p0}
        if method == "forward":
            from hesbus_cli.simulation.forward import DEFAULT_DT_S, simulate_forward

            # the strategy sees the whole cycle first there too (``simulate_forward`` prepares it)
            return simulate_forward(pt, cycle, dt_s=DEFAULT_DT_S if dt_s is None else dt_s, strategy=s,
                                    initial_levels=lv or None)
        # every run's strategy sees the whole cycle before the loop (``core.Strategy.prepare``)
        return simulate(pt.start(cycle, s.prepare(cycle, lv) if s is not None else None, lv))

    start = None
    prefix = prefix_of(cycle) if balance else None
    if prefix is not None:
        try:
            rp = run(graph, prefix, balance=True, initial_levels=levels or None,
                     strategy=prefix_strategy(strategy, prefix, cycle), method=method, dt_s=dt_s)
        except BalanceError:
            rp = None         # the prefix gives no start: the day is searched as it would be without
        if rp is not None:
            start = Start.of(rp, prefix, cycle, pt.cyclic_storage if steady else None)
            del rp

    if not steady:
        return balanced_run(plain, strategy, graph.name, cycle.name, start) if balance else plain(strategy)

    name = pt.cyclic_storage

    def end_of(r):
        return r, float(r.storages[name].level[-1])

    def cyclic(s, p_start, known=None):
        """``known``: the run of ``s`` from ``p_start`` where there is one (the balance's accepted run)."""
        lo, hi = pt.cyclic_range(s)
        p_in = min(hi, max(lo, p_start))
        r, record = cyclic_accumulator(lambda p0: end_of(plain(s, p0)), lo, hi, p_in,
                                       first=end_of(known) if known is not None and p_in == p_start else None)
        r.accumulator_cycle = record
        return r, record["initial_pressure_bar"] * 1e5

    if start is not None and start.cyclic_start is not None:
        p0 = start.cyclic_start   # the prefix's cyclic steady state: the rounds below judge it on the day
    else:
        r, p0 = cyclic(strategy, strategy.cyclic_start(graph.initial_levels[name]))
        if not balance:
            return r
    # both storages at once, by turns: the battery's threshold with the accumulator's start
    # held, then the accumulator's cyclic start with that threshold, until both hold
    tol = strategy.balance.soc_tolerance
    for _ in range(ROUNDS):
        b = balanced_run(lambda s: plain(s, p0), strategy, graph.name, cycle.name, start)
        found = b.strategy
        r, p0 = cyclic(found, p0, known=b)      # its first run is b's: b is not run again
        r.balance = dict(b.balance)
        r.balance["imbalance"] = float(r.level[-1] - r.level[0])
        r.balance_slope = b.balance_slope
        if abs(r.balance["imbalance"]) <= tol:
            return r
        strategy = found
        if start is not None:
            start = start.moved(b)
    raise BalanceError(f"{graph.name}: the battery and the accumulator could not both be balanced on "
                       f"{cycle.name} in {ROUNDS} rounds (battery ends {r.balance['imbalance']:+.4f} from its "
                       f"start with the accumulator in cyclic steady state from {p0 / 1e5:.1f} bar)")


ROUNDS = 4


def run_forward(graph, cycle, *, dt_s: float, strategy=None, initial_level: float | None = None):
    """The forward dynamic simulation of ``graph`` over ``cycle`` (``simulation.forward``) at the
    fixed step ``dt_s``, with the file's strategy (or ``strategy``) as it is, from the file's
    storage levels (or ``initial_level``): one pass, no charge balancing (``run(...,
    method="forward")`` searches it)."""
    return run(graph, cycle, balance=False, strategy=strategy, initial_level=initial_level, method="forward",
               dt_s=dt_s)
