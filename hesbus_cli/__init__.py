"""hesbus: city-bus powertrain simulation from declarative files.

The library is organised by domain:

- ``hesbus_cli.io``: reading vehicle, cycle and map files (with precise errors),
- ``hesbus_cli.components``: physical component models (engine, gears, road load),
- ``hesbus_cli.graph``: the model graph that joins components by shafts,
- ``hesbus_cli.simulation``: the quasi-static simulation with its forward check,
- ``hesbus_cli.analyses``: performance, energy audit, cycle statistics,
- ``hesbus_cli.cli``: the thin Typer command line.
"""

__version__ = "0.1.0"
