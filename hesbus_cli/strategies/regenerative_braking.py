"""Braking of a battery-electric bus: the machine regenerates above a minimum speed
(5 km/h, as in the paper's strategies), as much as it and the battery can take;
the friction brake does the rest, and alone below that speed.  Traction has no
choice to make: the machine gives what the wheels ask."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import NonNegative, Notes

KMH = 1 / 3.6


# ---------------------------------------------------------------- its file schema
class RegenerativeBrakingSpec(Spec):
    """A battery-electric bus: its machine drives; braking regenerates above a speed."""

    type: Literal["regenerative_braking"]
    regeneration_min_speed_kmh: NonNegative = Field(
        default=5.0, description="below it the friction brake alone stops the bus (the paper's 5 km/h)")
    notes: Notes = None


@dataclass(frozen=True)
class RegenerativeBraking:
    type: ClassVar[str] = "regenerative_braking"
    powertrains: ClassVar[tuple] = ("battery_electric",)
    Spec: ClassVar[type] = RegenerativeBrakingSpec

    regeneration_min_speed: float      # m/s
    balance: object = None              # nothing to balance: the bus charges at the depot

    @classmethod
    def build(cls, spec: RegenerativeBrakingSpec, graph, doc) -> "RegenerativeBraking":
        return cls(regeneration_min_speed=spec.regeneration_min_speed_kmh * KMH)

    def cyclic_start(self, level: float) -> float:
        """Where a search for the accumulator's cyclic steady state starts: the vehicle's level."""
        return level

    def prepare(self, cycle, initial_levels: dict | None = None) -> "RegenerativeBraking":
        return self

    def regeneration_allowed(self, speed_mps):
        """Where the machine may brake (speed in m/s, scalar or array)."""
        return np.asarray(speed_mps) >= self.regeneration_min_speed
