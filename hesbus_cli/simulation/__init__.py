"""Simulation over a drive cycle: one entry point for every powertrain."""

from __future__ import annotations


def run(graph, cycle, *, balance: bool | None = None, initial_level: float | None = None):
    """Simulate ``graph`` over ``cycle``.

    Conventional buses run ``quasi_static.simulate``; parallel hybrids run
    ``hybrid.simulate_hybrid`` with the strategy from their file, balanced
    (charge sustaining, see ``analyses.balance``) when ``balance`` is true or,
    if it is None, when the file asks for it.
    """
    if graph.powertrain == "planetary_hybrid":
        from hesbus_cli.errors import SimulationError
        raise SimulationError(f"{graph.name}: hesbus checks planetary hybrids (hesbus check) but does not "
                              "simulate them over a cycle yet; conventional and parallel_hybrid run")
    if graph.powertrain == "conventional":
        from hesbus_cli.simulation.quasi_static import simulate
        return simulate(graph, cycle)
    from hesbus_cli.simulation.hybrid import simulate_hybrid
    strategy = graph.strategy
    if balance is None:
        balance = strategy.balance is not None
    if balance:
        from hesbus_cli.analyses.balance import balanced_run
        return balanced_run(graph, cycle, initial_level=initial_level)
    return simulate_hybrid(graph, cycle, initial_level=initial_level)
