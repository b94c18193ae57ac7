"""The vehicle body: mass, road load (Eq. 1 and Eq. 13), adhesion."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class PsiRoadLoad:
    """Eq. (1): F = m g ψ(u), ψ = b0 + b1 u + b2 u², u in km/h.

    On a grade (Eq. 13) the rolling part ``b0 + b1 u`` acts on the normal
    force (× cos α); the speed-squared (aerodynamic) part does not.
    """

    b0: float
    b1_per_kmh: float
    b2_per_kmh2: float

    def force(self, mass, g, v_mps, cos_alpha=1.0):
        u = v_mps * 3.6
        return mass * g * ((self.b0 + self.b1_per_kmh * u) * cos_alpha + self.b2_per_kmh2 * u * u)

    def rises_with_speed(self) -> bool:
        """Whether the force never falls as the speed rises (from standstill up)."""
        return self.b1_per_kmh >= 0.0 and self.b2_per_kmh2 >= 0.0


@dataclass
class RollingAeroRoadLoad:
    """F = m g f_r cos α + ½ ρ C_d A v²."""

    rolling_resistance_coefficient: float
    drag_coefficient: float
    frontal_area_m2: float
    air_density_kg_per_m3: float = 1.2

    def force(self, mass, g, v_mps, cos_alpha=1.0):
        return (mass * g * self.rolling_resistance_coefficient * cos_alpha
                + 0.5 * self.air_density_kg_per_m3 * self.drag_coefficient
                * self.frontal_area_m2 * v_mps * v_mps)

    def rises_with_speed(self) -> bool:
        """Whether the force never falls as the speed rises (from standstill up)."""
        return self.air_density_kg_per_m3 * self.drag_coefficient * self.frontal_area_m2 >= 0.0


@dataclass
class Chassis:
    mass_kg: float
    gravity_m_per_s2: float
    road_load: object
    rotating_mass_factor: float | None
    driven_axle_load_fraction: float
    adhesion_coefficient: float
    accessory_power_w: float

    def cos_grade(self, grade):
        """cos α for a grade given as rise over run.  A plain float stays one (numpy's ``** 2``
        is the product and its square root correctly rounded, as ``math.sqrt``: the same
        number), for the forward check's rows one at a time (``hybrid.CandidateRow``)."""
        if isinstance(grade, float):
            return 1.0 / math.sqrt(1.0 + grade * grade)
        return 1.0 / np.sqrt(1.0 + np.asarray(grade) ** 2)

    def road_force(self, v_mps, grade=0.0):
        """Rolling + aerodynamic resistance [N] at speed and grade (rise/run)."""
        return self.road_load.force(self.mass_kg, self.gravity_m_per_s2, v_mps, self.cos_grade(grade))

    def grade_force(self, grade):
        """m g sin α [N] for a grade given as rise over run (a plain float stays one, as in
        ``cos_grade``)."""
        if isinstance(grade, float):
            return self.mass_kg * self.gravity_m_per_s2 * grade / math.sqrt(1.0 + grade * grade)
        grade = np.asarray(grade, dtype=float)
        return self.mass_kg * self.gravity_m_per_s2 * grade / np.sqrt(1.0 + grade ** 2)

    def adhesion_limit(self, grade=0.0):
        cos_a = 1.0 / np.sqrt(1.0 + np.asarray(grade) ** 2)
        return (self.adhesion_coefficient * self.driven_axle_load_fraction
                * self.mass_kg * self.gravity_m_per_s2 * cos_a)
