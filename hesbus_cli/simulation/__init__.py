"""Simulation over a drive cycle: one entry point for every powertrain."""

from __future__ import annotations


def run(graph, cycle, *, balance: bool | None = None, initial_level: float | None = None):
    """Simulate ``graph`` over ``cycle``.

    Every bus runs the one engine (``engine.simulate``) on its powertrain
    model (``engine.powertrain_run``); hybrids with the strategy from their
    file, balanced (charge sustaining, see ``analyses.balance``) when
    ``balance`` is true or, if it is None, when the file asks for it.
    """
    if graph.powertrain == "conventional":
        return single_pass(graph, cycle, None)
    strategy = graph.strategy
    if strategy is None:
        from hesbus_cli.errors import InputError
        raise InputError(f"{graph.name}: a {graph.powertrain} needs a strategy section to be simulated")
    if balance is None:
        balance = strategy.balance is not None
    if balance:
        from hesbus_cli.analyses.balance import balanced_run
        return balanced_run(graph, cycle, initial_level=initial_level)
    return single_pass(graph, cycle, strategy, initial_level)


def single_pass(graph, cycle, strategy, initial_level=None):
    """One run with a given strategy (no balancing)."""
    from hesbus_cli.simulation.engine import powertrain_run, simulate
    return simulate(powertrain_run(graph, cycle, strategy, initial_level))
