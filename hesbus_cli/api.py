"""hesbus's Python API: what the command line does, as functions (README, "Python API").

    import hesbus_cli as hb
    bus = hb.load_vehicle("hev", set={"components.battery.capacity_kwh": 20})
    run = hb.simulate(bus, "ccbc")
    run.summary["equivalent_fuel_l_per_100km"]   # the keys of `hesbus simulate --json`
    run.columns["soc_start"]                      # numpy arrays, the columns of `--out run.csv`

The command line (``hesbus_cli.cli``) calls these functions and adds only what is
its own: parsing, the JSON's provenance and warnings, tables, files and figures.
Mistakes in the input raise ``hesbus_cli.errors.InputError`` (exit 2 on the command
line); plausibility warnings are collected only inside
``hesbus_cli.errors.collecting_warnings()`` (library use is silent otherwise).

``hesbus_cli`` forwards these names lazily (``import hesbus_cli`` imports none of
numpy, pydantic or the models).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from hesbus_cli.errors import InputError, warn

__all__ = ["Run", "load_vehicle", "load_vehicles", "load_cycle", "simulate", "performance", "compare",
           "optimize", "sweep", "sensitivity", "parse_sets"]


def parse_sets(items) -> dict:
    """``["PATH=VALUE", ...]`` (as ``--set`` takes them, VALUE read as YAML) as an overrides mapping."""
    from hesbus_cli.loader.templates import parse_sets as parse

    return parse(items)


def _named(vehicle) -> bool:
    """A bus given by name or path (not already loaded)."""
    return isinstance(vehicle, str) or hasattr(vehicle, "__fspath__")


def _profile(profile):
    if profile is None or not isinstance(profile, str):
        return profile
    from hesbus_cli.io.profile_files import load_profile

    return load_profile(profile)[0]


def load_vehicle(vehicle, *, set: dict | None = None, profile=None, strategy: str | None = None):
    """A bus: a bundled short name (``"hev"``), a path to a vehicle file, or an already
    loaded bus (returned as it is, which ``set`` and ``profile`` cannot change).

    ``set`` maps dotted key paths of the vehicle file to values
    (``{"chassis.mass_kg": 18000}``), ``profile`` is an assumption profile (a bundled
    name, a path or a loaded profile); both are applied before the file is validated,
    so the result is checked exactly as a file would be: a misspelt path or a value of
    the wrong type raises ``InputError`` naming the path (and the closest valid names).

    ``strategy`` swaps the bus's strategy as ``--strategy`` does: ``"rule"`` (the file's
    own), a bundled name (``"ecms"``: the bus's ``<vehicle>_ecms`` file) or a path to a
    strategy file; it applies to a loaded bus too."""
    if not _named(vehicle):
        if set or profile is not None:
            raise InputError("set/profile apply to a vehicle file: give its name or path, not a loaded bus")
        graph = vehicle
    else:
        from hesbus_cli.loader.vehicle_files import load_vehicle as load

        graph = load(str(vehicle), dict(set or {}), profile=_profile(profile))
    if strategy is None:
        return graph
    from hesbus_cli.loader.strategy_files import with_strategy

    return with_strategy(graph, strategy)


def load_vehicles(vehicles, *, set: dict | None = None, profile=None,
                  strategy: str | None = None) -> list[tuple[str, object]]:
    """Several buses as (label, bus) pairs, every one loaded before any work, none twice.

    ``set`` applies to every bus given by name or path that has the section the key path
    leads into; a bus without it (``components.battery.capacity_kwh`` on the diesel
    ``tv``) is left as its file says, with the warning ``set_not_applicable``.  A path
    that fits none of the buses is an error, with the closest valid names.  ``strategy``
    as ``load_vehicle``'s, for every bus that has a strategy."""
    # (label, bus) pairs, as this function returns them, pass through
    pairs = [v for v in vehicles if isinstance(v, tuple)]
    if pairs:
        if len(pairs) != len(vehicles) or set:
            raise InputError("give buses by name, path or loaded bus, or all as (label, bus) pairs without set")
        return _no_repeats(list(vehicles))
    vehicles = list(vehicles)
    overrides = dict(set or {})
    named = [v for v in vehicles if _named(v)]
    skipped: dict = {}
    if overrides and len(named) > 1:
        from hesbus_cli.loader.vehicle_files import missing_sections

        for v in named:
            for key_path in missing_sections(str(v), overrides):
                skipped.setdefault(key_path, []).append(str(v))
        for key_path, where in skipped.items():
            if len(where) == len(named):       # fits no bus: the loader's own error, closest names
                found = []
                for v in named:
                    try:
                        load_vehicle(v, set={key_path: overrides[key_path]}, profile=profile)
                    except InputError as exc:
                        found.append(exc)
                raise next((e for e in found if "closest" in e.message), found[0])
    out = []
    for v in vehicles:
        label = str(v) if _named(v) else v.name
        own = {k: val for k, val in overrides.items() if label not in skipped.get(k, ())}
        for key_path in overrides:
            if label in skipped.get(key_path, ()):
                from hesbus_cli import bundled

                warn("set_not_applicable", f"bus {label!r} has no {key_path.rpartition('.')[0]}: "
                     "this --set leaves it as its file says", where=key_path,
                     file=bundled.resolve("vehicles", label, what="vehicle"))
        out.append((label, load_vehicle(v, set=own if _named(v) else None, profile=profile if _named(v) else None)))
    if strategy is not None:
        out = _with_strategy(out, strategy)
    return _no_repeats(out)


def _with_strategy(pairs: list, strategy: str) -> list:
    """``--strategy`` on several buses: each that has a strategy takes it; the others (a
    diesel bus) stay as they are, with the warning ``strategy_not_available``; refused
    where none has one."""
    from hesbus_cli.loader.strategy_files import RULE, check_name

    check_name(strategy)
    if strategy == RULE:
        return pairs
    if all(g.strategy is None for _, g in pairs):
        return [(label, load_vehicle(g, strategy=strategy)) for label, g in pairs]   # its own message
    out = []
    for label, g in pairs:
        if g.strategy is None:
            warn("strategy_not_available", f"bus {g.name!r} has no strategy: --strategy {strategy} leaves it "
                 "as its file says", where=f"{g.name}.strategy")
            out.append((label, g))
        else:
            out.append((label, load_vehicle(g, strategy=strategy)))
    return out


def _no_repeats(out: list) -> list:
    seen = [g.name for _, g in out]
    dup = sorted({n for n in seen if seen.count(n) > 1})
    if dup:
        raise InputError(f"vehicle {dup[0]!r} is given more than once")
    return out


def load_cycle(cycle):
    """A drive cycle: a bundled short name (``"ccbc"``), a path to a cycle CSV/YAML,
    or an already loaded cycle (returned as it is)."""
    if not isinstance(cycle, str) and not hasattr(cycle, "__fspath__"):
        return cycle
    from hesbus_cli.io.cycle_files import load_cycle as load

    return load(str(cycle))


@dataclass
class Run:
    """One run of a bus over a cycle: ``summary`` (the dict of ``hesbus simulate --json``
    without the command line's own keys: provenance, warnings), ``columns`` (the time
    series of ``--out run.csv`` as numpy arrays, named as its columns) and ``result``
    (the library's ``simulation.result.RunResult``)."""

    result: object
    summary: dict
    balance_note: str | None = None
    every_s: float | None = None      # the forward method's columns: one row per this long (None: every step)

    @cached_property
    def columns(self) -> dict:
        import numpy as np

        from hesbus_cli.analyses.fuel import resampled, time_series

        cols = {k: np.asarray(v) for k, v in time_series(self.result).items()}
        return cols if self.every_s is None else resampled(cols, self.every_s)


def simulate(vehicle, cycle, *, balance: bool | None = None, initial_soc: float | None = None,
             initial_pressure_bar: float | None = None, set: dict | None = None, profile=None,
             strategy: str | None = None, method: str = "backward", dt_s: float | None = None,
             full: bool = False) -> Run:
    """``hesbus simulate``: a bus (name, path or loaded) over a cycle (name, path or loaded).

    ``balance`` as ``--balance/--no-balance`` (default: as the vehicle file's
    ``strategy.balance`` says); a hybrid that cannot be balanced on the cycle gets its
    single pass, with ``summary["balanced"] = False`` and the reason in ``balance_note``.
    ``method="forward"`` runs the forward dynamic simulation (``simulation.forward``) at
    the step ``dt_s`` (default 10 ms), charge balanced as the backward method is (each
    step of the search a forward pass); its columns are at 1 s unless ``full``."""
    from hesbus_cli.analyses.compare import run_or_single_pass
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.analyses.plausibility import result_warnings

    check_method(method, dt_s, full)
    label = str(vehicle) if _named(vehicle) else vehicle.name
    graph = load_vehicle(vehicle, set=set, profile=profile, strategy=strategy)
    cyc = load_cycle(cycle)
    level = initial_level(graph, label, initial_soc, initial_pressure_bar)
    if graph.powertrain == "conventional" and balance:
        raise InputError(f"--balance: {label!r} is a conventional bus with no storage to balance")
    if graph.powertrain == "battery_electric" and balance:
        raise InputError(f"--balance: {label!r} is a battery-electric bus: nothing on board recharges its "
                         "battery, so no threshold can make it end where it began (drop --balance)")
    # charge balanced (and an accumulator in cyclic steady state) by either method alike
    result, note = run_or_single_pass(graph, cyc, balance=balance, initial_level=level, method=method, dt_s=dt_s)
    result_warnings(result)
    summ = summary(result)
    if graph.strategy is not None and graph.strategy.balance is not None and balance is not False:
        summ["balanced"] = note is None
        summ["balance_note"] = note
    return Run(result, summ, note, None if method != "forward" or full else 1.0)


def check_method(method: str, dt_s, full: bool = False):
    """``--method``, ``--dt`` and ``--full`` checked together before any work."""
    from hesbus_cli.simulation import METHODS

    if method not in METHODS:
        raise InputError(f"--method {method!r}: expected one of {', '.join(METHODS)}")
    if method != "forward" and (dt_s is not None or full):
        raise InputError(f"--{'dt' if dt_s is not None else 'full'}: applies to the forward method only; "
                         "add --method forward")
    if dt_s is not None:
        from hesbus_cli.simulation.forward import MAX_DT_S
        if not (0 < dt_s <= MAX_DT_S):
            raise InputError(f"--dt {dt_s:g}: the forward method's step must be above 0 and at most {MAX_DT_S:g} s "
                             "(the engine's lag and the gear shifts must be resolved)")


def initial_level(graph, vehicle: str, soc, pressure_bar):
    """``initial_soc`` / ``initial_pressure_bar`` checked against the bus before any work,
    as the level the run starts from (SOC, or pressure in Pa); None for the file's own."""
    if soc is None and pressure_bar is None:
        return None
    machines = graph.machine_paths()
    if not machines and graph.powertrain != "planetary_hybrid":
        raise InputError(f"--initial-soc/--initial-pressure-bar: {vehicle!r} has no storage")
    if graph.powertrain == "planetary_hybrid":
        if pressure_bar is not None:
            raise InputError("--initial-pressure-bar: the HESV's accumulator starts as its file says; "
                             "give --initial-soc for its battery")
        battery = next(s for s in graph.storages.values() if s.__class__.__name__ == "Battery")
        if not (battery.soc_min <= soc <= battery.soc_max):
            raise InputError(f"--initial-soc {soc:g} is outside the battery's window "
                             f"[{battery.soc_min:g}, {battery.soc_max:g}]")
        return soc
    storage = graph.storages[machines[0].source.storage]
    from hesbus_cli.components.electric import Battery
    if isinstance(storage, Battery):
        if pressure_bar is not None:
            raise InputError(f"--initial-pressure-bar: {vehicle!r} stores energy in a battery; use --initial-soc")
        if not (storage.soc_min <= soc <= storage.soc_max):
            raise InputError(f"--initial-soc {soc:g} is outside the battery's window "
                             f"[{storage.soc_min:g}, {storage.soc_max:g}]")
        return soc
    if soc is not None:
        raise InputError(f"--initial-soc: {vehicle!r} stores energy in an accumulator; use --initial-pressure-bar")
    lo, hi = storage.min_pressure / 1e5, storage.full_pressure / 1e5
    if not (lo <= pressure_bar <= hi):
        raise InputError(f"--initial-pressure-bar {pressure_bar:g} is outside the accumulator's range "
                         f"[{lo:g}, {hi:.1f}] bar")
    return pressure_bar * 1e5


def performance(vehicle, *, set: dict | None = None, profile=None, strategy: str | None = None,
                method: str = "backward", dt_s: float | None = None) -> dict:
    """``hesbus performance`` of one bus (name, path or loaded): 0-40 km/h time, maximum
    grade at 15 km/h, top speed, as the keys of its ``--json``; ``method="forward"``
    by the forward plant (``analyses.performance.forward_performance``) at the step ``dt_s``."""
    from hesbus_cli.analyses.performance import forward_performance, performance as perf

    check_method(method, dt_s)
    graph = load_vehicle(vehicle, set=set, profile=profile, strategy=strategy)
    if method == "forward":
        out = forward_performance(graph, dt_s=dt_s if dt_s is not None else 0.01).as_dict()
        out.update({"method": "forward", "dt_s": dt_s if dt_s is not None else 0.01})
        return out
    return {**perf(graph).as_dict(), "method": "backward"}


def compare(vehicles, cycle="ccbc", *, reference: str | None = None, balance: bool | None = None,
            set: dict | None = None, strategies=None) -> dict:
    """``hesbus compare``: the paper's Table 5 for the buses (names, paths or loaded)
    on a cycle, as the results document of its ``--json`` (``doc["vehicles"]``, one row
    each).  ``set`` applies to each bus as ``load_vehicles`` says.  ``strategies``
    (``["rule", "ecms", "dp"]``, as ``--strategy rule,ecms,dp``): each bus under each
    strategy it has, side by side (a row per bus and strategy)."""
    from hesbus_cli.analyses.compare import compare as run_compare

    graphs = load_vehicles(vehicles, set=set)
    doc, _ = run_compare(graphs, load_cycle(cycle), reference=reference, balance=balance,
                         strategies=strategies)
    return doc


def optimize(vehicle, cycle, *, grid: int | None = None, strategy: str | None = None, set: dict | None = None,
             compare: bool = True) -> Run:
    """``hesbus optimize``: the dynamic-programming fuel optimum of a parallel hybrid on a
    cycle, replayed through ``simulate`` (``Run.summary`` holds the keys of
    ``hesbus optimize --json``; ``Run.columns`` the replay's time series).  ``strategy``:
    a dynamic_programming strategy file (default: the bus's bundled ``<vehicle>_dp``)."""
    from hesbus_cli.analyses.optimize import optimize as opt

    doc, result = opt(load_vehicle(vehicle, set=set), load_cycle(cycle), grid=grid, strategy=strategy,
                      compare=compare)
    return Run(result, doc)


def sweep(spec, out=None, *, workers: int | None = None, dask=None, resume: bool = False):
    """``hesbus sweep``: run a study file (``kind: sweep``) into the folder ``out``."""
    from hesbus_cli.analyses.sweep import run_sweep

    return run_sweep(spec, out, workers=workers, dask=dask, resume=resume)


def sensitivity(vehicle, cycle, vary, *, balance: bool | None = None, sort: str = "fuel") -> dict:
    """``hesbus sensitivity``: one value at a time from the file's own to each end.

    ``vehicle`` a bundled name or a path, ``cycle`` a name, path or loaded cycle, ``vary``
    ``{"chassis.mass_kg": (12000, 19000), ...}``, ``["chassis.mass_kg=12000:19000", ...]``
    or (path, low, high) triples.
    Returns the study as ``hesbus sensitivity --json`` prints it (without provenance and
    warnings): ``doc["parameters"]`` sorted by their effect on ``sort``."""
    from hesbus_cli.analyses.sensitivity import parse_varies, sensitivity as study

    if not _named(vehicle):
        raise InputError("sensitivity varies a vehicle file: give its name or path, not a loaded bus")
    if isinstance(vary, dict):
        varies = [(p, lo, hi) for p, (lo, hi) in vary.items()]
    elif all(isinstance(v, tuple) for v in vary):      # (path, low, high), as parse_varies gives them
        varies = list(vary)
    else:
        varies = parse_varies(vary)
    if not varies:
        raise InputError("give at least one value to vary")
    return study(str(vehicle), load_cycle(cycle), varies, balance=balance, sort=sort)
