"""Vehicle files: YAML → validated specs → components → the model graph."""

from __future__ import annotations

import dataclasses
import difflib
import math
from pathlib import Path

import numpy as np

from hesbus_cli import bundled
from hesbus_cli.components.chassis import Chassis, PsiRoadLoad, RollingAeroRoadLoad
from hesbus_cli.components.driveline import FixedGear, FrictionBrake, FrictionClutch, Gearbox, Wheels
from hesbus_cli.components.electric import Battery, ElectricMachine
from hesbus_cli.components.engine import Engine, ScaledEngineModel
from hesbus_cli.components.hydraulic import Accumulator, PumpMotor
from hesbus_cli.components.planetary import PlanetaryGearSet, ShaftBrake, ShaftClutch
from hesbus_cli.errors import ErrorCollector, InputError, warn
from hesbus_cli.graph.model_graph import ModelGraph, TopologyError, build_graph
from hesbus_cli.io import specs
from hesbus_cli.loader.engine_files import read_engine_map, read_engine_model
from hesbus_cli.loader.machine_files import read_machine_map, read_machine_model, read_pump_motor_model
from hesbus_cli.simulation.powertrains import POWERTRAINS
from hesbus_cli.io.schema import omitted_defaults, validate
from hesbus_cli.io.yaml_source import YamlDocument, format_key_path, load_yaml

RPM = math.pi / 30.0


def load_vehicle(name_or_path: str, overrides: dict | None = None, profile=None) -> ModelGraph:
    """A bundled vehicle by short name (``tv``) or a vehicle file by path; ``profile``
    (an ``io.profile_files.ProfileSpec``) and then ``overrides`` (dotted key path ->
    value) replace values of the file before it is validated."""
    path = bundled.resolve("vehicles", name_or_path, what="vehicle")
    return read_vehicle(path, overrides, profile)


def missing_sections(name_or_path: str, overrides: dict) -> list[str]:
    """The override key paths whose section (every key but the last) the vehicle file
    lacks: ``components.battery.capacity_kwh`` on a bus with no ``battery``.  The
    command line leaves such a bus as its file says where several buses share the
    overrides (``hesbus compare tv hev --set components.battery.capacity_kwh=20``)."""
    data = load_yaml(bundled.resolve("vehicles", name_or_path, what="vehicle"), "vehicle").data
    out = []
    for key_path in overrides:
        node = data
        for key in key_path.split(".")[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            out.append(key_path)
    return out


def read_vehicle(path: str | Path, overrides: dict | None = None, profile=None) -> ModelGraph:
    doc = load_yaml(path, "vehicle")
    if not isinstance(doc.data, dict):
        raise doc.error([], "expected a mapping (kind: vehicle, name, powertrain, chassis, components)")
    if profile is not None:
        _apply_profile(doc, profile)
    for key_path, value in (overrides or {}).items():
        _override(doc, key_path, value)
    data = doc.data
    # every mistake of the file's header, components and strategy section at once
    errs = ErrorCollector()
    header, hdata = None, data
    if "powertrain" in data and data["powertrain"] not in specs.POWERTRAIN_TYPES:
        errs.errors.append(doc.error(["powertrain"], f"unknown powertrain type {data['powertrain']!r}; "
                                     f"valid: {', '.join(specs.POWERTRAIN_TYPES)}"))
        hdata = dict(data, powertrain="conventional")   # the rest of the header checked as it stands
    with errs.check():
        header = validate(specs.VehicleHeader, hdata, doc)
    raw_components = header.components if header is not None else data.get("components")
    components = {}
    initial = {}
    for cname, raw in (raw_components.items() if isinstance(raw_components, dict) else ()):
        with errs.check():
            comp = _component(cname, raw, doc)
            if isinstance(comp, tuple):      # a storage and its initial level
                comp, initial[cname] = comp
            components[cname] = comp
    if errs.errors:
        with errs.check():
            _strategy_schema(data.get("strategy"), doc)
    errs.raise_any()
    chassis = _chassis(header.chassis)
    try:
        graph = build_graph(header.name, header.powertrain, chassis, components, header.description,
                            initial_levels=initial)
    except TopologyError as exc:
        keys = ["components"] + ([exc.component] if exc.component else []) + ([exc.key] if exc.key else [])
        raise doc.error(keys if exc.component else ["components"], str(exc)) from None
    _check_vehicle(graph, doc)
    if header.ratio_reference_shaft is not None and header.ratio_reference_shaft not in graph.shafts:
        raise doc.error(["ratio_reference_shaft"], f"no shaft {header.ratio_reference_shaft!r} in this "
                        f"vehicle (shafts: {', '.join(sorted(graph.shafts))})")
    if header.modes or header.ratio_reference_shaft is not None:
        # the declared modes and the shaft their ratios refer to, checked against the graph
        graph = dataclasses.replace(graph, modes=_modes(header, graph, doc) if header.modes else [],
                                    ratio_reference_shaft=header.ratio_reference_shaft)
    has_engine = graph.engine_component() is not None
    if header.powertrain == "battery_electric":
        machines = graph.machine_paths()
        if has_engine:
            raise doc.error(["powertrain"], "this vehicle has an engine: a battery_electric bus has none")
        if len(machines) != 1 or not isinstance(machines[0].source, ElectricMachine):
            raise doc.error(["components"], "a battery_electric bus needs one electric_machine on a chain of "
                            "fixed gears to the wheels, with a battery as its storage")
    elif not has_engine:
        raise doc.error(["components"], f"a {header.powertrain} bus needs an engine (a diesel_engine component)")
    if header.powertrain == "parallel_hybrid" and not graph.machine_paths():
        raise doc.error(["components"], "a parallel_hybrid needs an electric_machine or hydraulic_pump_motor")
    if header.powertrain == "conventional" and graph.machine_paths():
        raise doc.error(["powertrain"], "this vehicle has a machine: its powertrain is parallel_hybrid")
    strategy = _strategy(header, graph, doc)
    _plausibility(header, doc)
    return dataclasses.replace(graph, strategy=strategy) if strategy is not None else graph


def _strategy_schema(raw, doc: YamlDocument):
    """The strategy section's own schema alone (its mistakes beside the rest of the file's)."""
    cls = _strategies().get(raw.get("type")) if isinstance(raw, dict) else None
    if cls is not None:
        validate(cls.Spec, raw, doc, prefix=["strategy"])


MASS_RANGE_KG = (3_000.0, 40_000.0)   # a minibus to an articulated bus, laden


def _plausibility(header, doc: YamlDocument):
    """Warnings (``errors.warn``) for a file that is possible but unlikely for a city bus,
    and for every figure of the bus the file left to a default."""
    ack = header.acknowledged
    chassis = header.chassis

    def at(keys, code, message):
        if code not in ack:
            warn(code, message, file=doc.path, where=format_key_path(keys), line=doc.line_of(keys))

    lo, hi = MASS_RANGE_KG
    if not (lo <= chassis.mass_kg <= hi):
        at(["chassis", "mass_kg"], "mass_out_of_range",
           f"a city bus weighs {lo / 1000:g}-{hi / 1000:g} t, this one {chassis.mass_kg:g} kg "
           f"({chassis.mass_kg / 1000:g} t); is mass_kg in another unit? (acknowledged.mass_out_of_range "
           "in the file says it is meant)")
    if chassis.accessory_power_kw == 0:
        at(["chassis", "accessory_power_kw"], "accessory_power_zero",
           "accessory power 0 kW: a real bus draws 5-15 kW (air conditioning, compressor, "
           "steering, lights); give it, or say why in acknowledged.accessory_power_zero")
    found = omitted_defaults(header, ())
    for cname, raw in header.components.items():
        found += omitted_defaults(specs.COMPONENT_TYPES[raw["type"]].model_validate(raw), ["components", cname])
    raw = header.strategy
    if isinstance(raw, dict) and raw.get("type") in _strategies():
        found += omitted_defaults(_strategies()[raw["type"]].Spec.model_validate(raw), ["strategy"])
    for keys, value in found:
        where = format_key_path(keys)
        warn("default_applied", f"{keys[-1]} is not given: the default {value:g} is used; "
             f"state it in the file", file=doc.path, where=where, line=doc.line_of(keys[:-1]))


def _strategies() -> dict:
    """The registered strategies, imported only for a file with a strategy section (a diesel
    bus's load imports none of them: start-up time)."""
    from hesbus_cli.strategies import STRATEGIES

    return STRATEGIES


def _strategy(header, graph: ModelGraph, doc: YamlDocument):
    """The strategy section, validated by its registered type's own schema and rules."""
    if header.strategy is None:
        # loads for `hesbus check`; simulating it asks for one (``simulation.run``)
        return None
    return build_strategy(header.strategy, header.powertrain, graph, doc)


def build_strategy(raw, powertrain_type: str, graph: ModelGraph, doc: YamlDocument):
    """A strategy section (of a vehicle file or a strategy file, ``doc``), validated by its
    registered type's own schema and rules against this vehicle."""
    powertrain = POWERTRAINS[powertrain_type]
    if not powertrain.needs_strategy:
        raise doc.error(["strategy"], f"a {powertrain_type} bus has no strategy section")
    if not isinstance(raw, dict):
        raise doc.error(["strategy"], "expected a mapping with a 'type'")
    strategies = _strategies()
    kind = raw.get("type")
    cls = strategies.get(kind)
    if cls is None:
        valid = ", ".join(repr(t) for t in strategies)
        what = "missing 'type'" if kind is None else f"unknown strategy type {kind!r}"
        raise doc.error(["strategy"] + (["type"] if kind is not None else []), f"{what}; valid types: {valid}")
    if powertrain_type not in cls.powertrains:
        raise doc.error(["strategy", "type"], f"{kind} drives a {' or '.join(cls.powertrains)}, "
                        f"not a {powertrain_type}")
    missing = [m for m in powertrain.strategy_calls if not callable(getattr(cls, m, None))]
    if missing:
        raise doc.error(["strategy", "type"], f"{kind} claims to drive a {powertrain_type} but lacks what "
                        f"its runs ask at each step: {', '.join(missing)}")
    return cls.build(validate(cls.Spec, raw, doc, prefix=["strategy"]), graph, doc)


def _modes(header, graph: ModelGraph, doc: YamlDocument) -> list:
    from hesbus_cli.graph.kinematics import Mode

    switches = sorted(n for n, c in graph.components.items()
                      if isinstance(c, (ShaftClutch, ShaftBrake, FrictionClutch)))
    sources = graph.source_names()
    out = []
    for name, m in header.modes.items():
        for i, e in enumerate(m.engaged):
            if e not in switches:
                raise doc.error(["modes", name, "engaged", i], f"{e!r} is not a clutch or brake of this "
                                f"vehicle (clutches and brakes: {', '.join(switches)})")
        for i, src in enumerate(m.sources_on):
            if src not in sources:
                raise doc.error(["modes", name, "sources_on", i], f"{src!r} is not a power source of this "
                                f"vehicle (sources: {', '.join(sources)})")
        out.append(Mode(name, frozenset(m.engaged), frozenset(m.sources_on), m.drives_wheels, None, m.notes or ""))
    return out


def _apply_profile(doc: YamlDocument, profile):
    """An assumption profile's values: the chassis's, and by type every component's."""
    for key, value in profile.chassis.items():
        _override(doc, f"chassis.{key}", value)
    for name, comp in (doc.data.get("components") or {}).items():
        if isinstance(comp, dict):
            for key, value in profile.components.get(comp.get("type"), {}).items():
                _override(doc, f"components.{name}.{key}", value)


def _override(doc: YamlDocument, key_path: str, value):
    """Set one value of the file by its dotted key path.  The sections on the way must
    exist (a misspelt one is refused with the closest names); the last key may be one
    the file leaves out, which the schema then checks like any key of the file."""
    keys = key_path.split(".")
    node = doc.data
    for depth, key in enumerate(keys):
        last = depth == len(keys) - 1
        if not isinstance(node, dict) or (key not in node and not last):
            here = keys[:depth]
            valid = sorted(node) if isinstance(node, dict) else []
            close = difflib.get_close_matches(key, valid, n=3)
            hint = f" (closest: {', '.join('.'.join(here + [c]) for c in close)})" if close else ""
            raise InputError(f"override {key_path!r}: no key {key!r} at "
                             f"{'.'.join(here) or 'the top level'}{hint}", file=doc.path)
        if depth == len(keys) - 1:
            node[key] = value
        else:
            node = node[key]


def _chassis(c: specs.ChassisSpec) -> Chassis:
    rl = c.road_load
    if isinstance(rl, specs.PsiRoadLoad):
        road = PsiRoadLoad(rl.b0, rl.b1_per_kmh, rl.b2_per_kmh2)
    else:
        road = RollingAeroRoadLoad(rl.rolling_resistance_coefficient, rl.drag_coefficient,
                                   rl.frontal_area_m2, rl.air_density_kg_per_m3)
    return Chassis(mass_kg=c.mass_kg, gravity_m_per_s2=c.gravity_m_per_s2, road_load=road,
                   rotating_mass_factor=c.rotating_mass_factor,
                   driven_axle_load_fraction=c.driven_axle_load_fraction,
                   adhesion_coefficient=c.adhesion_coefficient,
                   accessory_power_w=c.accessory_power_kw * 1000.0)


def _component(cname: str, raw, doc: YamlDocument):
    where = ["components", cname]
    if not isinstance(raw, dict):
        raise doc.error(where, "expected a mapping with a 'type' key")
    ctype = raw.get("type")
    if ctype not in specs.COMPONENT_TYPES:
        valid = sorted(specs.COMPONENT_TYPES)
        close = difflib.get_close_matches(str(ctype), valid, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        what = "missing 'type'" if ctype is None else f"unknown component type {ctype!r}{hint}"
        raise doc.error(where + (["type"] if ctype is not None else []), f"{what}; valid types: {', '.join(valid)}")
    spec = validate(specs.COMPONENT_TYPES[ctype], raw, doc, prefix=where)
    if isinstance(spec, specs.EngineSpec):
        return _engine(cname, spec, doc)
    if isinstance(spec, specs.GearboxSpec):
        s = spec.shift_schedule
        return Gearbox(cname, spec.input, spec.output, np.array(spec.ratios), np.array(spec.efficiencies),
                       np.array(s.upshift_speed_kmh) / 3.6, np.array(s.downshift_speed_kmh) / 3.6,
                       spec.shift_time_s, spec.input_inertia_kg_m2)
    if isinstance(spec, specs.FixedGearSpec):
        return FixedGear(cname, spec.input, spec.output, spec.ratio, spec.efficiency, spec.inertia_kg_m2)
    if isinstance(spec, specs.FrictionClutchSpec):
        launch = spec.launch_engine_speed_rpm * RPM if spec.launch_engine_speed_rpm else None
        slip = spec.slip.slip_torque_nm() if spec.slip is not None else None
        return FrictionClutch(cname, spec.input, spec.output, launch, slip)
    if isinstance(spec, specs.WheelsSpec):
        return Wheels(cname, spec.shaft, spec.radius_m, spec.inertia_kg_m2)
    if isinstance(spec, specs.FrictionBrakeSpec):
        return FrictionBrake(cname, spec.shaft)
    if isinstance(spec, specs.ElectricMachineSpec):
        path = _find_file(spec.model, doc, where + ["model"])
        if path.suffix.lower() == ".csv":
            if spec.max_torque_csv is None:
                raise doc.error(where, "an efficiency map CSV needs max_torque_csv "
                                "(speed_rpm,max_torque_nm) beside it")
            model = read_machine_map(path, _find_file(spec.max_torque_csv, doc, where + ["max_torque_csv"]))
        else:
            model = read_machine_model(path)
        if spec.scaling is not None:
            model = model.scaled(spec.scaling.max_power_kw * 1000.0, spec.scaling.max_torque_nm)
        return ElectricMachine(cname, spec.shaft, model, spec.storage, spec.inertia_kg_m2, spec.time_constant_s)
    if isinstance(spec, specs.BatterySpec):
        ah = spec.capacity_kwh * 1000.0 / spec.open_circuit_voltage_v
        return Battery(cname, spec.open_circuit_voltage_v, ah, spec.internal_resistance_ohm,
                       spec.max_c_rate * ah, spec.soc_min, spec.soc_max), spec.initial_soc
    if isinstance(spec, specs.PumpMotorSpec):
        losses = read_pump_motor_model(_find_file(spec.model, doc, where + ["model"]))
        return PumpMotor(cname, spec.shaft, spec.displacement_cm3_per_rev * 1e-6 / (2 * math.pi), losses,
                         spec.max_speed_rpm * RPM, spec.max_torque_nm, spec.max_power_kw * 1000.0,
                         spec.storage, spec.reservoir_pressure_bar * 1e5, spec.inertia_kg_m2)
    if isinstance(spec, specs.PlanetaryGearSetSpec):
        return PlanetaryGearSet(cname, spec.sun, spec.carrier, spec.ring, spec.ring_to_sun_teeth_ratio,
                                spec.sun_inertia_kg_m2, spec.carrier_inertia_kg_m2, spec.ring_inertia_kg_m2,
                                spec.mesh_efficiency)
    if isinstance(spec, specs.ShaftClutchSpec):
        slip = spec.slip.slip_torque_nm() if spec.slip is not None else None
        return ShaftClutch(cname, tuple(spec.shafts), slip)
    if isinstance(spec, specs.ShaftBrakeSpec):
        return ShaftBrake(cname, spec.shaft)
    if isinstance(spec, specs.AccumulatorSpec):
        return Accumulator(cname, spec.precharge_pressure_bar * 1e5, spec.gas_volume_max_l / 1000.0,
                           spec.gas_volume_min_l / 1000.0, spec.polytropic_index, spec.efficiency,
                           spec.max_pressure_bar * 1e5), spec.initial_pressure_bar * 1e5
    raise AssertionError(ctype)


def _find_file(ref: str, doc: YamlDocument, keys, kind="maps") -> Path:
    """A bundled map name, or a path relative to the vehicle file."""
    if not bundled.looks_like_path(ref):
        try:
            return bundled.resolve(kind, ref, what="engine model")
        except InputError as exc:
            raise doc.error(keys, exc.message) from None
    path = Path(ref)
    if not path.is_absolute():
        path = doc.path.parent / path
    if path.is_dir():
        raise doc.error(keys, f"{ref!r} is a directory, expected a file")
    if not path.is_file():
        raise doc.error(keys, f"file {ref!r} does not exist (looked for {path})")
    return path


def _engine(cname: str, spec: specs.EngineSpec, doc: YamlDocument) -> Engine:
    where = ["components", cname]
    path = _find_file(spec.model, doc, where + ["model"])
    if path.suffix.lower() == ".csv":
        if spec.full_load_csv is None or spec.fuel is None:
            raise doc.error(where, "a fuel map CSV needs full_load_csv and fuel "
                            "(lower_heating_value_mj_per_kg, density_kg_per_l) beside it")
        fl = _find_file(spec.full_load_csv, doc, where + ["full_load_csv"])
        base = read_engine_map(path, fl, spec.fuel.lower_heating_value_mj_per_kg * 1e6,
                               spec.fuel.density_kg_per_l * 1000)
    else:
        base = read_engine_model(path)
    model = base
    note = f"model {base.name}"
    if spec.scaling is not None:
        model = ScaledEngineModel.to_rating(base, spec.scaling.rated_power_kw * 1000.0,
                                            spec.scaling.max_speed_rpm * RPM)
        note += (f" scaled to {spec.scaling.rated_power_kw:g} kW / {spec.scaling.max_speed_rpm:g} rpm "
                 f"(speed ×{model.s_n:.4f}, torque ×{model.s_t:.4f})")
    lo, hi = model.speed_min, model.speed_max
    idle = spec.idle_speed_rpm * RPM if spec.idle_speed_rpm else lo
    if not (lo - 1e-6 <= idle <= hi):
        raise doc.error(where + ["idle_speed_rpm"],
                        f"idle speed must lie in the engine model's speed range "
                        f"{lo / RPM:.0f}–{hi / RPM:.0f} rpm (after scaling)")
    return Engine(cname, spec.shaft, model, idle, spec.inertia_kg_m2, spec.time_constant_s, note,
                  start_fuel_kg=spec.start_fuel_g / 1000.0)


def _check_vehicle(graph: ModelGraph, doc: YamlDocument):
    for name, path in graph.paths.items():
        clutch = path.clutch
        if clutch is not None and clutch.launch_speed is not None:
            eng = path.source
            if not (eng.idle_speed <= clutch.launch_speed <= eng.speed_max):
                raise doc.error(["components", clutch.name, "launch_engine_speed_rpm"],
                                "launch speed must lie between the engine's idle and maximum speed")
