"""One-at-a-time sensitivity (``hesbus sensitivity``): which assumptions move a result most.

For each varied value (a dotted key path of the vehicle file and a LOW:HIGH range) the
bus is run at the file's own values (the baseline, once) and with that one value set to
LOW and to HIGH.  The outputs: the fuel (equivalent fuel for a hybrid, engine fuel for a
diesel bus, electricity per 100 km for a battery-electric one), the battery life where the
bus has a battery, and the 0-40 km/h time and maximum grade at 15 km/h.  A change is in %
of the baseline's output; a value's effect on an output is the larger |change| of its two
ends.  Every LOW and HIGH is loaded (validated) before any run.
"""

from __future__ import annotations

from hesbus_cli.errors import InputError

FUEL = "fuel"
OUTPUTS = (FUEL, "battery_life_cycles", "accel_0_40_s", "max_grade_15kmh_pct")


def parse_varies(items) -> list[tuple[str, object, object]]:
    """``["PATH=LOW:HIGH", ...]`` as (path, low, high), each end read as YAML."""
    from hesbus_cli.loader.templates import parse_value

    out = []
    for item in items or ():
        path, sep, text = item.partition("=")
        path = path.strip()
        low, colon, high = text.partition(":")
        if not sep or not path or not colon or not low.strip() or not high.strip():
            raise InputError(f"--vary {item!r}: expected PATH=LOW:HIGH, e.g. chassis.mass_kg=12000:19000")
        if any(not k for k in path.split(".")):
            raise InputError(f"--vary {item!r}: {path!r} is not a dotted key path")
        if path in [p for p, _, _ in out]:
            raise InputError(f"--vary {path!r} is given more than once")
        try:
            out.append((path, parse_value(low), parse_value(high)))
        except InputError as exc:
            raise InputError(f"--vary {item!r}: {exc.message}") from None
    if not out:
        raise InputError("give at least one --vary PATH=LOW:HIGH")
    return out


def file_value(vehicle: str, path: str):
    """The vehicle file's own value at a dotted key path (None where the file leaves it out)."""
    from hesbus_cli import bundled
    from hesbus_cli.io.yaml_source import load_yaml

    node = load_yaml(bundled.resolve("vehicles", vehicle, what="vehicle"), "vehicle").data
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def fuel_key(summary: dict) -> str:
    """The summary key the fuel output is read from: a diesel bus's engine fuel, a hybrid's
    equivalent fuel, a battery-electric bus's electricity per 100 km."""
    if summary.get("powertrain") == "conventional":
        return "fuel_l_per_100km"
    if summary.get("equivalent_fuel_l_per_100km") is not None:
        return "equivalent_fuel_l_per_100km"
    if summary.get("electricity_kwh_per_100km") is not None:
        return "electricity_kwh_per_100km"
    return "fuel_l_per_100km"


def _outputs(graph, cycle, balance) -> tuple[dict, str | None]:
    from hesbus_cli.analyses.compare import run_or_single_pass
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.analyses.performance import performance
    from hesbus_cli.analyses.plausibility import result_warnings

    if graph.powertrain == "conventional":
        balance = None
    result, note = run_or_single_pass(graph, cycle, balance=balance)
    result_warnings(result)
    s = summary(result)
    p = performance(graph).as_dict()
    return {FUEL: s[fuel_key(s)], "battery_life_cycles": s.get("battery_life_cycles"),
            "accel_0_40_s": p["accel_0_40_s"], "max_grade_15kmh_pct": p["max_grade_15kmh_pct"],
            "_fuel_key": fuel_key(s)}, note


def _balanced(graph, note):
    """True/False for a hybrid whose file says how to balance it (whether its charge balance
    was reached), None for a bus with nothing to balance."""
    from hesbus_cli.analyses.compare import can_balance

    return (note is None) if can_balance(graph) else None


def _change(value, base):
    if value is None or base is None or base == 0:
        return None
    return 100.0 * (value - base) / abs(base)


def sensitivity(vehicle: str, cycle, varies, *, balance: bool | None = None, sort: str = FUEL) -> dict:
    """The one-at-a-time study of ``vehicle`` (a bundled name or a path) on ``cycle``
    (loaded) for ``varies`` [(path, low, high)], its parameters sorted by their effect
    on ``sort`` (largest first)."""
    from hesbus_cli.loader.vehicle_files import load_vehicle

    if sort not in OUTPUTS:
        raise InputError(f"--sort {sort!r}: sort by one of {', '.join(OUTPUTS)}")
    base_graph = load_vehicle(vehicle)
    graphs = {}
    for path, low, high in varies:
        for end, value in (("LOW", low), ("HIGH", high)):
            try:
                graphs[path, end] = load_vehicle(vehicle, {path: value})
            except InputError as exc:
                raise InputError(f"--vary {path}={low}:{high}: {end} {value!r} is refused: {exc}") from None
    base, base_note = _outputs(base_graph, cycle, balance)
    key = base.pop("_fuel_key")
    outputs = [o for o in OUTPUTS if base[o] is not None]
    if sort not in outputs:
        raise InputError(f"--sort {sort}: {base_graph.name!r} has no {sort}")
    params = []
    for path, low, high in varies:
        at, notes = {}, {}
        for end in ("LOW", "HIGH"):
            at[end], notes[end] = _outputs(graphs[path, end], cycle, balance)
        results = {}
        for o in outputs:
            lo, hi = at["LOW"][o], at["HIGH"][o]
            c_lo, c_hi = _change(lo, base[o]), _change(hi, base[o])
            both = [abs(c) for c in (c_lo, c_hi) if c is not None]
            results[o] = {"at_low": lo, "at_high": hi, "change_low_pct": c_lo, "change_high_pct": c_hi,
                          "effect_pct": max(both) if both else None}
        params.append({"path": path, "file_value": file_value(vehicle, path), "low": low, "high": high,
                       "results": results,
                       "balanced_low": _balanced(graphs[path, "LOW"], notes["LOW"]),
                       "balanced_high": _balanced(graphs[path, "HIGH"], notes["HIGH"])})
    params.sort(key=lambda p: -(p["results"][sort]["effect_pct"] or 0.0))
    return {"vehicle": base_graph.name, "powertrain": base_graph.powertrain, "cycle": cycle.name,
            "fuel_output": key, "outputs": outputs, "sort": sort,
            "baseline": {o: base[o] for o in outputs},
            "baseline_balanced": _balanced(base_graph, base_note),
            "parameters": params}


def rows(doc: dict) -> list[dict]:
    """The study as flat rows (one per parameter and output), for ``sensitivity.csv``."""
    out = []
    for p in doc["parameters"]:
        for o in doc["outputs"]:
            r = p["results"][o]
            out.append({"parameter": p["path"], "file_value": p["file_value"], "low": p["low"], "high": p["high"],
                        "output": doc["fuel_output"] if o == FUEL else o, "baseline": doc["baseline"][o],
                        **r})
    return out
