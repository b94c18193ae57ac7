"""Sweep files: a study of many runs described in one file (``kind: sweep``).

    kind: sweep
    vehicles: [tv, hev]                  # short names or paths
    cycles: [ccbc, manhattan_bus]
    parameters:                          # dotted key paths into the vehicle file
      chassis.mass_kg: [12000, 15500, 19000]                # a list of values
      components.battery.capacity_kwh: {from: 5, to: 20, step: 5}
    design: grid                         # grid | one_at_a_time | sobol | latin_hypercube
    samples: 64                          # sobol and latin_hypercube only
    outputs: [fuel_l_per_100km, equivalent_fuel_l_per_100km, battery_life_cycles]

This module is the file's schema and its reading (``hesbus schema sweep``
exports it); ``analyses.sweep`` runs it (``hesbus sweep``).  A range
``{from, to, step}`` gives the values from ``from`` up to ``to`` inclusive;
a sampled design (Sobol, Latin hypercube) takes each parameter's lowest and
highest value as its interval.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union

from pydantic import Field, model_validator

from hesbus_cli.io.schema import Spec, read_spec
from hesbus_cli.io.specs import Notes

DESIGNS = ("grid", "one_at_a_time", "sobol", "latin_hypercube")
SAMPLED = ("sobol", "latin_hypercube")
MAX_RANGE_VALUES = 10_000


class ValueRange(Spec):
    """Evenly spaced values from ``from`` to ``to`` (inclusive where a step lands on it)."""

    from_: float = Field(alias="from", description="first value")
    to: float = Field(description="last value (at or above from)")
    step: Annotated[float, Field(gt=0, description="spacing between values (> 0)")]

    @model_validator(mode="after")
    def _order(self):
        if self.to < self.from_:
            raise ValueError(f"to ({self.to:g}) must be at or above from ({self.from_:g})")
        if (self.to - self.from_) / self.step + 1 > MAX_RANGE_VALUES:
            raise ValueError(f"from {self.from_:g} to {self.to:g} in steps of {self.step:g} gives more than "
                             f"{MAX_RANGE_VALUES} values; use a larger step")
        return self

    def values(self) -> list[float]:
        n = int(math.floor((self.to - self.from_) / self.step + 1e-9)) + 1
        return [self.from_ + k * self.step for k in range(n)]


ParameterValues = Union[Annotated[list[Union[float, int, str, bool]], Field(min_length=1)], ValueRange]


class SweepSpec(Spec):
    """A study: every vehicle on every cycle at the parameter values the design picks."""

    kind: Literal["sweep"]
    name: str = ""
    description: str = ""
    vehicles: Annotated[list[str], Field(min_length=1, description="bundled short names or vehicle file paths")]
    cycles: Annotated[list[str], Field(min_length=1, description="bundled cycle names or cycle file paths")]
    parameters: dict[str, ParameterValues] = Field(
        default_factory=dict, description="dotted key path into the vehicle file (as --set) -> its values")
    design: Literal[DESIGNS] = "grid"
    samples: Optional[Annotated[int, Field(ge=1, le=1_000_000)]] = Field(
        default=None, description="number of samples (sobol and latin_hypercube only)")
    outputs: Annotated[list[str], Field(min_length=1, description="summary keys, as --json prints them")] = [
        "fuel_l_per_100km", "equivalent_fuel_l_per_100km"]
    notes: Notes = None

    @model_validator(mode="after")
    def _design(self):
        for path in self.parameters:
            parts = path.split(".")
            if len(parts) < 2 or not all(parts):
                raise ValueError(f"parameter {path!r}: a dotted key path into the vehicle file, "
                                 "such as chassis.mass_kg or components.battery.capacity_kwh")
        if self.design in SAMPLED:
            if self.samples is None:
                raise ValueError(f"design {self.design} needs samples: N")
            for path, values in self.parameters.items():
                numbers = values.values() if isinstance(values, ValueRange) else values
                if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in numbers):
                    raise ValueError(f"parameter {path!r}: a {self.design} design samples numbers "
                                     "between the lowest and highest value")
        elif self.samples is not None:
            raise ValueError(f"samples applies to the sobol and latin_hypercube designs, not {self.design}")
        return self

    def values(self, path: str) -> list:
        """The values listed or spanned for one parameter."""
        v = self.parameters[path]
        return v.values() if isinstance(v, ValueRange) else list(v)


def load_sweep(path) -> SweepSpec:
    """Read and check a sweep file (exit 2 with file, line and key path on a mistake)."""
    return read_spec(path, "sweep", SweepSpec, "kind: sweep, vehicles, cycles, parameters and outputs")[1]
