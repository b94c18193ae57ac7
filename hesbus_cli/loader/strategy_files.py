"""``--strategy NAME|FILE``: a bus's strategy swapped for another one, from a strategy file.

- ``rule``: the strategy of the vehicle file itself;
- a bundled short name: ``ecms`` is the bundled ``<vehicle>_ecms`` file of this
  bus (``strategies/hev_ecms.yaml``), any other the bundled file of that name;
- a path: a strategy file (``kind: strategy``).

The file's section is validated by its type's own schema and checked against
this vehicle (its machine names, its storage kind, the powertrain the type can
drive), exactly as a vehicle file's section is.
"""

from __future__ import annotations

import dataclasses
import difflib
from pathlib import Path

from hesbus_cli import bundled
from hesbus_cli.errors import InputError
from hesbus_cli.graph.model_graph import ModelGraph
from hesbus_cli.io.schema import validate
from hesbus_cli.io.strategy_files import StrategyFileSpec
from hesbus_cli.io.yaml_source import load_yaml
from hesbus_cli.loader.vehicle_files import build_strategy
from hesbus_cli.simulation.powertrains import POWERTRAINS

RULE = "rule"           # the vehicle file's own strategy


def strategy_path(name_or_path: str, graph: ModelGraph) -> Path | None:
    """The strategy file ``--strategy`` names for this bus (None for ``rule``)."""
    if name_or_path == RULE:
        return None
    if not bundled.looks_like_path(name_or_path):
        own = f"{graph.name}_{name_or_path}"
        if own in bundled.names("strategies"):
            return bundled.resolve("strategies", own, what="strategy")
    return bundled.resolve("strategies", name_or_path, what="strategy")


def load_strategy(name_or_path: str, graph: ModelGraph):
    """The strategy ``--strategy`` names, built for this vehicle; None for ``rule``
    (the vehicle file's own)."""
    path = strategy_path(name_or_path, graph)
    if path is None:
        return graph.strategy
    doc = load_yaml(path, "strategy file")
    if not isinstance(doc.data, dict):
        raise doc.error([], "expected a mapping (kind: strategy, name, strategy)")
    spec = validate(StrategyFileSpec, doc.data, doc)
    return build_strategy(spec.strategy, graph.powertrain, graph, doc)


def known_names() -> list[str]:
    """What ``--strategy`` takes by name: ``rule``, each kind the bundled files give some bus
    (``ecms``, ``dp``: ``<vehicle>_<kind>``) and each bundled file's own name."""
    names = bundled.names("strategies")
    kinds = sorted({n.split("_", 1)[1] for n in names if "_" in n})
    return [RULE, *kinds, *names]


def check_name(name_or_path: str) -> None:
    """A ``--strategy`` value is a known name or a path (a typo is refused, not taken for a
    strategy some bus lacks)."""
    if bundled.looks_like_path(name_or_path):
        bundled.resolve("strategies", name_or_path, what="strategy")
        return
    known = known_names()
    if name_or_path not in known:
        close = difflib.get_close_matches(name_or_path, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InputError(f"unknown strategy {name_or_path!r}{hint}; --strategy takes {', '.join(known)}, "
                         "or a path to a strategy file")


def with_strategy(graph: ModelGraph, name_or_path: str | None) -> ModelGraph:
    """The vehicle with the strategy ``--strategy`` names (itself where None or ``rule``)."""
    if name_or_path is None or name_or_path == RULE:
        return graph
    if graph.strategy is None and not POWERTRAINS[graph.powertrain].needs_strategy:
        raise InputError(f"--strategy {name_or_path}: {graph.name!r} is a {graph.powertrain} bus, with no "
                         "strategy to swap (--strategy applies to hybrids)")
    check_name(name_or_path)
    return dataclasses.replace(graph, strategy=load_strategy(name_or_path, graph))
