"""Results files: what buses burn on a cycle, and how they perform.

A results file (``kind: results``) holds, per bus, the figures a cost needs
from a simulation: fuel per 100 km and battery life in cycles, on one cycle
of a given distance.  ``hesbus compare --json`` prints one, so a comparison
can be kept and costed later, or a published table (the paper's Table 5,
bundled as ``paper_table5``) costed as it stands.  A performance results
file (``kind: performance_results``) holds Table 3's figures.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from hesbus_cli import bundled
from hesbus_cli.errors import WARNING_CODES
from hesbus_cli.io.schema import Spec, read_spec
from hesbus_cli.io.specs import NonNegative, Notes, Positive


class BusResult(Spec):
    vehicle: str
    vehicle_file: str | None = None
    powertrain: str | None = None
    # the strategy of this row, where a comparison ran several (``hesbus compare --strategy rule,ecms``)
    strategy: str | None = None
    engine_fuel_l_per_100km: NonNegative
    # below zero where a cycle downhill leaves the storages fuller than they began
    equivalent_fuel_l_per_100km: float | None = None
    electricity_kwh_per_100km: float | None = None
    diesel_equivalent_l_per_100km: float | None = None
    improvement_basis: str | None = None
    battery_life_cycles: Positive | None = None
    fuel_economy_improvement_pct: float | None = None
    distance_km: Positive | None = None
    max_speed_error_kmh: NonNegative | None = None
    balance_threshold: str | None = None
    balance_value: float | None = None
    balanced: bool | None = None
    balance_note: str | None = None
    notes: Notes = None


class ResultWarning(Spec):
    """A plausibility warning of the run that made the results (``hesbus compare --json``)."""

    code: Literal[WARNING_CODES]
    path: str | None = None
    message: str
    file: str | None = None
    line: int | None = None


class ResultsSpec(Spec):
    kind: Literal["results"]
    name: str = ""
    source: str = ""
    notes: Notes = None
    cycle: str
    cycle_distance_km: Annotated[float, Field(gt=0, le=1e4)]
    reference: str | None = None
    # the precision the fuel figures were given to: a published table rounded to 0.1 L/100 km
    # cannot tell apart two buses 0.1 apart, so a cost counts no such difference
    fuel_resolution_l_per_100km: Annotated[float, Field(ge=0, le=5)] = 0.0
    vehicles: list[BusResult] = Field(min_length=1)
    # what `hesbus compare --json` adds: the version and the files behind the figures, and its warnings
    hesbus_version: str | None = None
    inputs: list[dict[str, str]] | None = None
    warnings: list[ResultWarning] = Field(default_factory=list)

    @model_validator(mode="after")
    def _distinct_vehicles(self):
        names = [(v.vehicle, v.strategy) for v in self.vehicles]
        dup = sorted({n for n in names if names.count(n) > 1}, key=str)
        if dup:
            who = dup[0][0] if dup[0][1] is None else f"{dup[0][0]} under strategy {dup[0][1]}"
            raise ValueError(f"vehicle {who!r} appears more than once")
        return self


class BusPerformance(Spec):
    vehicle: str
    accel_0_40_s: Positive
    max_grade_15kmh_pct: NonNegative
    top_speed_kmh: Positive


class PerformanceResultsSpec(Spec):
    kind: Literal["performance_results"]
    name: str = ""
    source: str = ""
    notes: Notes = None
    vehicles: list[BusPerformance] = Field(min_length=1)


def load_results(name_or_path: str) -> ResultsSpec:
    path = bundled.resolve("results", name_or_path, what="results file")
    _, spec = read_spec(path, "results file", ResultsSpec,
                        "kind: results, cycle, cycle_distance_km and a list of vehicles")
    return spec


def load_performance_results(name_or_path: str) -> PerformanceResultsSpec:
    path = bundled.resolve("results", name_or_path, what="performance results file")
    _, spec = read_spec(path, "performance results file", PerformanceResultsSpec,
                        "kind: performance_results and a list of vehicles")
    return spec
