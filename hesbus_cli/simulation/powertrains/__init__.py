"""The powertrains, registered in this one place by the vehicle file's ``powertrain`` type.

Each is one module; each class follows ``simulation.core.Powertrain``.  A new
powertrain is one module plus a vehicle file: add it to ``POWERTRAINS`` (or
call ``register``), and the loader, the time loop, charge sustaining, the
performance checks and every command line use it.

``POWERTRAINS`` is a mapping whose bundled entries are imported when first
looked up, so that a run imports only its own powertrain's module (a diesel bus
does not import the planetary hybrid's; start-up time).
"""

from __future__ import annotations

from collections.abc import MutableMapping


class _Later:
    """A registered class not imported yet: ``load()`` imports and returns it."""

    def __init__(self, load):
        self.load = load


class _Registry(MutableMapping):
    """type -> class, in the order registered; an entry given as ``_Later`` is imported
    when it is first looked up (iterating over the types imports nothing)."""

    def __init__(self, entries: dict):
        self._entries = dict(entries)

    def __getitem__(self, key):
        entry = self._entries[key]
        if isinstance(entry, _Later):
            entry = self._entries[key] = entry.load()
        return entry

    def __setitem__(self, key, value):
        self._entries[key] = value

    def __delitem__(self, key):
        del self._entries[key]

    def __contains__(self, key):
        return key in self._entries

    def __iter__(self):
        return iter(self._entries)

    def __len__(self):
        return len(self._entries)

    def __repr__(self):
        return f"{type(self).__name__}({list(self._entries)})"


def _conventional():
    from hesbus_cli.simulation.powertrains.conventional import Conventional
    return Conventional


def _parallel_hybrid():
    from hesbus_cli.simulation.powertrains.parallel_hybrid import ParallelHybrid
    return ParallelHybrid


def _planetary_hybrid():
    from hesbus_cli.simulation.powertrains.planetary_hybrid import PlanetaryHybrid
    return PlanetaryHybrid


def _battery_electric():
    from hesbus_cli.simulation.powertrains.battery_electric import BatteryElectric
    return BatteryElectric


# each key is its class's ``type``
POWERTRAINS: MutableMapping = _Registry({
    "conventional": _Later(_conventional),
    "parallel_hybrid": _Later(_parallel_hybrid),
    "planetary_hybrid": _Later(_planetary_hybrid),
    "battery_electric": _Later(_battery_electric),
})


def register(cls):
    """Add a powertrain class (by its ``type``); returns it, so it can decorate."""
    POWERTRAINS[cls.type] = cls
    return cls


def powertrain_of(graph):
    """The powertrain of a model graph, by its registered type."""
    return POWERTRAINS[graph.powertrain](graph)
