"""hesbus: city-bus powertrain simulation from declarative files.

The library is organised by domain, in layers that import only from those before
them (``tests/test_layers.py``):

- ``hesbus_cli.io``: files and schemas (YAML with line numbers, cycles, costs,
  results, profiles, writing outputs),
- ``hesbus_cli.components``: physical component models (engine, gears, road load,
  machines, storages),
- ``hesbus_cli.graph``: the model graph that joins components by shafts,
- ``hesbus_cli.simulation``: the core's contracts, the one time loop with its
  forward check, charge sustaining, the audit and the registered powertrains,
- ``hesbus_cli.strategies``: the registered energy-management strategies,
- ``hesbus_cli.loader``: vehicle files built into components, graph and strategy,
- ``hesbus_cli.analyses``: summaries, performance, comparison, cost, map fits,
- ``hesbus_cli.figures`` and ``hesbus_cli.reports``: figures and the paper's reproduction,
- ``hesbus_cli.api``: the Python API (README, "Python API"), which the package forwards
  lazily: ``hesbus_cli.simulate`` imports ``hesbus_cli.api`` on first use, so
  ``import hesbus_cli`` stays light,
- ``hesbus_cli.cli``: the thin Typer command line, on top of the API.
"""

__version__ = "0.1.0"

# the Python API, forwarded on first use (``hesbus_cli.api``)
API = ("Run", "load_vehicle", "load_vehicles", "load_cycle", "simulate", "performance", "compare",
       "optimize", "sweep", "sensitivity", "parse_sets")
__all__ = ["__version__", *API]


def __getattr__(name):
    if name in API:
        import importlib

        return getattr(importlib.import_module("hesbus_cli.api"), name)
    raise AttributeError(f"module 'hesbus_cli' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *API])
