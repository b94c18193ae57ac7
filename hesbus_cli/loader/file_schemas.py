"""JSON Schemas of the file kinds, exported from the models the loaders validate with.

``hesbus schema KIND`` prints them; the bundled ``schemas/`` folder ships them
(``tools/export_schemas.py`` rewrites it, a test keeps it equal to the export),
and every bundled file names its kind's schema in a
``# yaml-language-server: $schema=...`` line so that an editor completes and
checks it.  A vehicle's schema covers the whole file: each component by its
``type`` and the strategy section by its registered ``type``, which the loader
validates one by one with the same models.

What JSON Schema cannot say is left to the loader: the checks across keys
(ratios falling from gear to gear, the state-of-charge window, a shaft every
component names) and against the vehicle (the strategy's powertrain).
"""

from __future__ import annotations

import json
from typing import Annotated, Optional, Union

from pydantic import Field, TypeAdapter, create_model

from hesbus_cli import bundled
from hesbus_cli.errors import InputError
from hesbus_cli.io import specs
from hesbus_cli.io.cost_files import CostSpec
from hesbus_cli.io.profile_files import ProfileSpec
from hesbus_cli.io.result_files import PerformanceResultsSpec, ResultsSpec
from hesbus_cli.io.strategy_files import StrategyFileSpec
from hesbus_cli.io.sweep_files import SweepSpec
from hesbus_cli.strategies import STRATEGIES

DIALECT = "https://json-schema.org/draft/2020-12/schema"

# file kind -> (what the file is, the bundled folder whose files it describes)
KINDS = {
    "vehicle": ("a vehicle file (kind: vehicle): chassis, components by type, modes and strategy", "vehicles"),
    "cycle": ("a drive cycle description (kind: drive_cycle): straight-line knots [time_s, speed_kmh"
              "(, grade_pct)] sampled at sample_period_s; a measured trace is a CSV with the columns "
              "time_s, speed_kmh and optionally grade_pct instead", "cycles"),
    "strategy": ("the strategy section of a vehicle file, by its type", None),
    "strategy_file": ("a strategy file (kind: strategy): a strategy section for --strategy, by its type",
                      "strategies"),
    "cost": ("a cost file (kind: costs): prices and the ownership period of Eq. (15)", "costs"),
    "results": ("a results file: fuel and battery life per bus (kind: results, what hesbus compare --json "
                "prints) or performance per bus (kind: performance_results)", "results"),
    "profile": ("an assumption profile (kind: profile): values set in every bus alike", "profiles"),
    "map": ("a map model file: an engine (kind: engine_model), an electric machine (kind: machine_model) "
            "or a hydraulic pump/motor (kind: pump_motor_model)", "maps"),
    "sweep": ("a sweep file (kind: sweep): vehicles, cycles, parameter values by dotted key path, the "
              "design and the outputs of a study", None),
}

def _union(members, tag: str):
    members = tuple(members)
    if len(members) == 1:
        return members[0]
    return Annotated[Union[members], Field(discriminator=tag)]


def strategy_type():
    """The strategy section: every registered strategy's own schema, by ``type``."""
    return _union((cls.Spec for cls in STRATEGIES.values()), "type")


def component_type():
    """A component: each component type's schema, by ``type``."""
    return _union(specs.COMPONENT_TYPES.values(), "type")


def vehicle_model():
    """The vehicle header with its components and strategy spelled out."""
    return create_model(
        "VehicleFile", __base__=specs.VehicleHeader, __doc__=None,
        components=(dict[str, component_type()], ...),
        strategy=(Optional[strategy_type()], None))


def _type_of(kind: str):
    if kind == "vehicle":
        return vehicle_model()
    if kind == "cycle":
        return specs.CycleSpec
    if kind == "strategy":
        return strategy_type()
    if kind == "strategy_file":
        return create_model("StrategyFile", __base__=StrategyFileSpec, __doc__=None,
                            strategy=(strategy_type(), ...))
    if kind == "cost":
        return CostSpec
    if kind == "results":
        return _union((ResultsSpec, PerformanceResultsSpec), "kind")
    if kind == "profile":
        return ProfileSpec
    if kind == "map":
        return _union((specs.EngineModelFile, specs.MachineModelFile, specs.PumpMotorModelFile), "kind")
    if kind == "sweep":
        return SweepSpec
    raise AssertionError(kind)


def check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise InputError(f"unknown file kind {kind!r}; kinds with a schema: {', '.join(KINDS)}")
    return kind


def json_schema(kind: str) -> dict:
    """The JSON Schema (draft 2020-12) of one file kind."""
    check_kind(kind)
    body = TypeAdapter(_type_of(kind)).json_schema(mode="validation")
    head = {"$schema": DIALECT, "title": f"hesbus {kind} file" if kind != "strategy" else "hesbus strategy section",
            "description": KINDS[kind][0]}
    if "title" in body:
        body.pop("title")
    if "description" in body:
        head["description"] += ". " + body.pop("description").strip()
    return {**head, **body}


def schema_text(kind: str) -> str:
    """The schema as the shipped ``schemas/<kind>.schema.json`` holds it."""
    return json.dumps(json_schema(kind), indent=2, ensure_ascii=False) + "\n"


def file_name(kind: str) -> str:
    return f"{kind}.schema.json"


def modeline(target: str) -> str:
    """The comment line that tells an editor (yaml-language-server) the file's schema."""
    return f"# yaml-language-server: $schema={target}"


def bundled_modeline(kind: str) -> str:
    """A bundled file's line: the shipped schema, relative to the bundled folder."""
    return modeline(f"../schemas/{file_name(kind)}")


def installed_schema(kind: str):
    """The shipped schema file of this installation (or source checkout)."""
    return bundled.folder("schemas") / file_name(check_kind(kind))
