"""Planetary gear sets, clutches that join two shafts, and brakes that ground one.

``PlanetaryGearSet``: Willis kinematics (Eq. 11, second line)
``ω_s − (1 + k) ω_c + k ω_r = 0`` with ``k`` = ring teeth / sun teeth, and the
torque balance of the lossless set ``T_s : T_c : T_r = 1 : −(1 + k) : k``
(Eq. 11 without the inertia terms).  Member inertias (Eq. 11's J) are kept
for the dynamic case.  The meshes lose ``(1 − η0)`` of the power they carry
in the carrier's frame, ``|T_s (ω_s − ω_c)|`` (the set's meshing power; η0 its
basic efficiency with the carrier held, ``mesh_efficiency``): a locked set
carries none and loses nothing, however much power goes through it.

``ShaftClutch`` joins two shafts when engaged (ω_a = ω_b) and carries any
torque; open, it carries none (Eq. 12 gives the slip torque where the
simulation resolves slipping).  ``ShaftBrake`` holds one shaft to the housing
when engaged (ω = 0).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlanetaryGearSet:
    name: str
    sun: str
    carrier: str
    ring: str
    k: float                         # ring teeth / sun teeth
    sun_inertia_kg_m2: float = 0.0
    carrier_inertia_kg_m2: float = 0.0
    ring_inertia_kg_m2: float = 0.0
    mesh_efficiency: float = 1.0     # η0, basic (carrier-held) efficiency of the sun-planet-ring train

    def willis(self) -> dict:
        """Coefficients of Σ c ω = 0 on the member shafts."""
        out: dict = {}
        for shaft, c in ((self.sun, 1.0), (self.carrier, -(1.0 + self.k)), (self.ring, self.k)):
            out[shaft] = out.get(shaft, 0.0) + c
        return out


@dataclass
class ShaftClutch:
    name: str
    shafts: tuple                   # the two shafts it joins
    slip_torque: float | None = None   # N·m, Eq. (12) z μ A p r_m while slipping; unlimited if None


@dataclass
class ShaftBrake:
    name: str
    shaft: str                      # the shaft it holds still
