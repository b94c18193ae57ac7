"""Simulation over a drive cycle: one entry point for every powertrain."""

from __future__ import annotations


def run(graph, cycle, *, balance: bool | None = None, initial_level: float | None = None):
    """Simulate ``graph`` over ``cycle``.

    Conventional buses run ``quasi_static.simulate``; parallel hybrids run
    ``hybrid.simulate_hybrid`` with the strategy from their file, balanced
    (charge sustaining, see ``analyses.balance``) when ``balance`` is true or,
    if it is None, when the file asks for it.
    """
    if graph.powertrain == "conventional":
        from hesbus_cli.simulation.quasi_static import simulate
        return simulate(graph, cycle)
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
    """One run of a hybrid with a given strategy (no balancing)."""
    if graph.powertrain == "planetary_hybrid":
        from hesbus_cli.simulation.planetary import simulate_planetary
        return simulate_planetary(graph, cycle, strategy=strategy, initial_soc=initial_level)
    from hesbus_cli.simulation.hybrid import simulate_hybrid
    return simulate_hybrid(graph, cycle, strategy=strategy, initial_level=initial_level)
