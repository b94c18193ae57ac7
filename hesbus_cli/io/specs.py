"""Schemas of the declarative files: vehicles, components, engine models, cycles.

Every key carries its unit.  Impossible values are refused here, at load,
with the file, key path and line (see ``hesbus_cli.io.schema``).

The annotations are evaluated as the classes are made (no ``from __future__ import
annotations``): pydantic then reads them as they are instead of compiling and evaluating
each one from a string, about a quarter of the time these classes take to make (start-up).
A class named before it is defined is written as a string.
"""

from typing import Annotated, Literal, Optional, Union

from pydantic import Field, field_validator, model_validator

from hesbus_cli.io.schema import Spec

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Efficiency = Annotated[float, Field(gt=0, le=1)]
Ratio = Annotated[float, Field(gt=0, le=1000)]
Notes = Optional[str]


# Empty defaults made by Python functions, not by ``list`` and ``dict`` themselves: pydantic
# reads a default factory's signature, and a builtin's costs Python's tokenizer (its
# regular expressions compiled, about 5 ms of a command's start-up).
def _empty_list() -> list:
    return []


def _empty_mapping() -> dict:
    return {}


# --------------------------------------------------------------------------- cycles
class CycleReference(Spec):
    file: str
    samples: int = Field(ge=2)
    distance_km: Positive
    positive_kinetic_energy_m_per_s2: NonNegative
    max_speed_kmh: NonNegative


class CycleSimplified(Spec):
    knots: int = Field(ge=2)
    distance_km: Positive
    positive_kinetic_energy_m_per_s2: NonNegative
    max_deviation_kmh: NonNegative
    distance_error_pct: float


class CycleSpec(Spec):
    kind: Literal["drive_cycle"]
    name: str
    title: str = ""
    source: str = ""
    notes: Notes = None
    sample_period_s: Annotated[float, Field(gt=0, le=60)] = 1.0
    tolerance_kmh: Optional[NonNegative] = None
    reference: Optional[CycleReference] = None
    simplified: Optional[CycleSimplified] = None
    knots_time_s_speed_kmh: list[list[float]] = Field(min_length=2)

    @field_validator("knots_time_s_speed_kmh")
    @classmethod
    def _knot_shape(cls, knots):
        for i, k in enumerate(knots):
            if len(k) not in (2, 3):
                raise ValueError(f"knot {i} must be [time_s, speed_kmh] or "
                                 f"[time_s, speed_kmh, grade_pct], got {len(k)} values")
        return knots


# --------------------------------------------------------------------------- engine models
class FullLoadMinLinearQuadratic(Spec):
    """Full-load torque = min(a0 + a1 n, b0 + b1 n + b2 n²), n in rpm."""

    model: Literal["min_linear_quadratic"]
    rising_nm: list[float] = Field(min_length=2, max_length=2)
    falling_nm: list[float] = Field(min_length=3, max_length=3)
    max_error_pct: Optional[float] = None


class ClosedThrottleQuadratic(Spec):
    """Closed-throttle (motoring) torque = c0 + c1 n + c2 n², n in rpm, negative."""

    model: Literal["quadratic"]
    torque_nm: list[float] = Field(min_length=3, max_length=3)
    max_error_nm: Optional[float] = None


class EngineGeometry(Spec):
    displacement_l: Positive
    stroke_m: Positive
    strokes_per_cycle: Literal[2, 4] = 4


class FuelProperties(Spec):
    lower_heating_value_mj_per_kg: Annotated[float, Field(gt=10, lt=150)]
    density_kg_per_l: Annotated[float, Field(gt=0.3, lt=1.5)]
    name: str = "diesel"


class WillansFuelModel(Spec):
    """Extended Willans line in mean-effective-pressure form."""

    model: Literal["willans_mep"]
    friction_mep_pa: list[float] = Field(min_length=1, max_length=4)
    inverse_efficiency: list[float] = Field(min_length=1, max_length=6)
    curvature_per_pa: list[float] = Field(min_length=0, max_length=4, default_factory=_empty_list)


class EngineModelFile(Spec):
    kind: Literal["engine_model"]
    name: str
    description: str = ""
    reference: dict = Field(default_factory=_empty_mapping)
    geometry: EngineGeometry
    fuel: FuelProperties
    speed_range_rpm: list[Positive] = Field(min_length=2, max_length=2)
    full_load: FullLoadMinLinearQuadratic
    closed_throttle: ClosedThrottleQuadratic
    fuel_model: WillansFuelModel
    fit: dict = Field(default_factory=_empty_mapping)

    @model_validator(mode="after")
    def _range(self):
        if self.speed_range_rpm[1] <= self.speed_range_rpm[0]:
            raise ValueError("speed_range_rpm must be [lowest, highest] with lowest < highest")
        return self


class MachineEnvelope(Spec):
    max_torque_nm: Positive
    max_power_kw: Positive
    max_speed_rpm: Positive


class ByQuadrant(Spec):
    motoring: NonNegative          # T > 0
    generating: NonNegative        # T < 0


class MachineLosses(Spec):
    """P_loss = k_c T² + k_s ω|T| / (1 + ω/ω_s) + k_h ω + k_e ω², ω in rad/s,
    T in N·m; k_c and k_s by quadrant."""

    copper_w_per_nm_squared: ByQuadrant          # k_c
    load_share: ByQuadrant                       # k_s, of the shaft power at low speed
    load_knee_speed_rpm: Positive                # ω_s
    no_load_w_per_rad_s: NonNegative             # k_h
    no_load_w_per_rad_s_squared: NonNegative     # k_e

    @model_validator(mode="before")
    @classmethod
    def _old_form(cls, data):
        old = {"constant_w", "per_rad_s_w", "per_rad_s_squared_w", "per_nm_squared_w"}
        if isinstance(data, dict) and old & set(data):
            raise ValueError("this is the former loss model c0 + c1 w + c2 w^2 + c3 T^2 "
                             f"({', '.join(sorted(old & set(data)))}); the loss model is now "
                             "copper_w_per_nm_squared, load_share (each with motoring and generating), "
                             "load_knee_speed_rpm, no_load_w_per_rad_s and no_load_w_per_rad_s_squared: "
                             "re-run tools/fit_machine_losses.py")
        return data


class MachineModelFile(Spec):
    kind: Literal["machine_model"]
    name: str
    description: str = ""
    reference: dict = Field(default_factory=_empty_mapping)
    envelope: MachineEnvelope
    loss_model: MachineLosses
    fit: dict = Field(default_factory=_empty_mapping)


class PumpMotorCoefficients(Spec):
    coulomb_friction: NonNegative
    hydrodynamic: NonNegative
    viscous: NonNegative
    laminar_slip: NonNegative
    turbulent_slip: NonNegative


class HydraulicFluid(Spec):
    dynamic_viscosity_pa_s: Positive
    bulk_modulus_pa: Positive
    density_kg_per_m3: Positive


class PumpMotorModelFile(Spec):
    kind: Literal["pump_motor_model"]
    name: str
    description: str = ""
    reference: dict = Field(default_factory=_empty_mapping)
    displacement_cm3_per_rev: Positive
    coefficients: PumpMotorCoefficients
    fluid: HydraulicFluid
    fit: dict = Field(default_factory=_empty_mapping)   # the check against the published set (tools/measure_cycle_region.py)


# --------------------------------------------------------------------------- vehicles
class PsiRoadLoad(Spec):
    """Eq. (1): F = m g ψ, ψ = b0 + b1 u + b2 u², u in km/h."""

    model: Literal["psi_polynomial"]
    b0: Annotated[float, Field(ge=0, lt=0.5)]
    b1_per_kmh: Annotated[float, Field(ge=0, lt=0.01)]
    b2_per_kmh2: Annotated[float, Field(ge=0, lt=1e-3)]
    notes: Notes = None


class PhysicalRoadLoad(Spec):
    """F = m g f_r + ½ ρ C_d A v²."""

    model: Literal["rolling_and_aero"]
    rolling_resistance_coefficient: Annotated[float, Field(ge=0, lt=0.5)]
    drag_coefficient: Annotated[float, Field(gt=0, lt=3)]
    frontal_area_m2: Annotated[float, Field(gt=0, lt=50)]
    air_density_kg_per_m3: Annotated[float, Field(gt=0, lt=2)] = 1.2
    notes: Notes = None


RoadLoadSpec = Annotated[Union[PsiRoadLoad, PhysicalRoadLoad], Field(discriminator="model")]


class ChassisSpec(Spec):
    mass_kg: Annotated[float, Field(gt=0, le=100_000)]
    gravity_m_per_s2: Annotated[float, Field(gt=0, le=30)] = 9.81
    road_load: RoadLoadSpec
    rotating_mass_factor: Optional[Annotated[float, Field(ge=1, le=5)]] = None
    driven_axle_load_fraction: Annotated[float, Field(gt=0, le=1)] = 0.65
    adhesion_coefficient: Annotated[float, Field(gt=0, le=1.5)] = 0.7
    accessory_power_kw: Annotated[float, Field(ge=0, le=200)] = 0.0
    notes: Notes = None


class EngineScaling(Spec):
    """Linear scaling as ADVISOR and LOTUS do it: speed axis to max_speed_rpm,
    torque axis so that the peak power becomes rated_power_kw."""

    rated_power_kw: Annotated[float, Field(gt=0, le=2000)]
    max_speed_rpm: Annotated[float, Field(gt=0, le=20_000)]
    reason: Notes = None


class EngineSpec(Spec):
    type: Literal["diesel_engine"]
    shaft: str
    model: str = Field(description="bundled engine model name, a model .yaml or a fuel map .csv")
    full_load_csv: Optional[str] = None
    fuel: Optional[FuelProperties] = None
    scaling: Optional[EngineScaling] = None
    idle_speed_rpm: Optional[Positive] = None
    inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    time_constant_s: Annotated[float, Field(ge=0, le=10)] = 0.0
    start_fuel_g: Annotated[float, Field(ge=0, le=1000)] = Field(
        default=0.0, description="fuel burned at each engine start beyond the cranking energy (start "
                                 "enrichment, a warm-up pulse) [g]; 0 when omitted")
    notes: Notes = None


class ClutchFriction(Spec):
    """Eq. (12): the slipping clutch carries T = z μ A p r_m (sign of the slip).  The
    paper's z μ A p is a force (the friction surfaces' clamp force times μ); the torque
    it gives is that force at the surfaces' mean friction radius r_m, which the file
    states (about 0.15-0.18 m for a 430 mm bus clutch disc)."""

    plates: Annotated[int, Field(ge=1, le=40, description=(
        "z: friction surfaces in contact (two for a single-plate clutch, whose disc is faced on both sides)"))]
    friction_coefficient: Annotated[float, Field(gt=0, le=1)]
    effective_area_m2: Annotated[float, Field(gt=0, le=1)]
    engagement_pressure_pa: Annotated[float, Field(gt=0, le=1e8)]
    mean_friction_radius_m: Annotated[float, Field(gt=0, le=0.5, description=(
        "r_m: where the friction force acts; for an annulus from r_i to r_o, "
        "2 (r_o^3 - r_i^3) / (3 (r_o^2 - r_i^2)) at uniform pressure"))]

    def slip_torque_nm(self) -> float:
        """Eq. (12)'s torque [N·m]: z μ A p (a force [N]) at the mean friction radius."""
        return (self.plates * self.friction_coefficient * self.effective_area_m2 * self.engagement_pressure_pa
                * self.mean_friction_radius_m)


class FrictionClutchSpec(Spec):
    type: Literal["friction_clutch"]
    input: str
    output: str
    launch_engine_speed_rpm: Optional[Positive] = None
    slip: Optional[ClutchFriction] = None
    notes: Notes = None


class ShiftSchedule(Spec):
    upshift_speed_kmh: list[Positive]
    downshift_speed_kmh: list[Positive]


class GearboxSpec(Spec):
    type: Literal["gearbox"]
    input: str
    output: str
    ratios: list[Ratio] = Field(min_length=1, max_length=30)
    efficiencies: list[Efficiency]
    shift_schedule: ShiftSchedule
    shift_time_s: Annotated[float, Field(ge=0, le=10)] = 0.0
    input_inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    notes: Notes = None

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.ratios)
        if len(self.efficiencies) != n:
            raise ValueError(f"efficiencies has {len(self.efficiencies)} values for {n} ratios")
        if any(self.ratios[i + 1] >= self.ratios[i] for i in range(n - 1)):
            raise ValueError("ratios must fall from first to top gear")
        s = self.shift_schedule
        if len(s.upshift_speed_kmh) != n - 1 or len(s.downshift_speed_kmh) != n - 1:
            raise ValueError(f"shift_schedule needs {n - 1} upshift and downshift speeds for {n} gears")
        for i, (up, dn) in enumerate(zip(s.upshift_speed_kmh, s.downshift_speed_kmh)):
            if dn >= up:
                raise ValueError(f"shift {i + 1}<->{i + 2}: downshift speed {dn} must be below "
                                 f"upshift speed {up} (hysteresis)")
            if i and up <= s.upshift_speed_kmh[i - 1]:
                raise ValueError("upshift speeds must rise from gear to gear")
        return self


class FixedGearSpec(Spec):
    type: Literal["fixed_gear"]
    input: str
    output: str
    ratio: Ratio
    efficiency: Efficiency
    inertia_kg_m2: Annotated[float, Field(ge=0, le=1000)] = 0.0
    notes: Notes = None


class WheelsSpec(Spec):
    type: Literal["wheels"]
    shaft: str
    radius_m: Annotated[float, Field(gt=0.1, le=2)]
    inertia_kg_m2: Annotated[float, Field(ge=0, le=2000)] = 0.0
    notes: Notes = None


class FrictionBrakeSpec(Spec):
    type: Literal["friction_brake"]
    shaft: str
    notes: Notes = None


class MachineScaling(Spec):
    """Scale the model's torque axis to max_torque_nm and its base speed so that
    constant power begins at max_power_kw / max_torque_nm."""

    max_power_kw: Annotated[float, Field(gt=0, le=2000)]
    max_torque_nm: Annotated[float, Field(gt=0, le=20000)]
    reason: Notes = None


class ElectricMachineSpec(Spec):
    type: Literal["electric_machine"]
    shaft: str
    model: str = Field(description="bundled machine model name, a model .yaml or an efficiency map .csv")
    max_torque_csv: Optional[str] = None
    scaling: Optional[MachineScaling] = None
    storage: str
    inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    time_constant_s: Annotated[float, Field(ge=0, le=10)] = 0.0
    notes: Notes = None


class BatterySpec(Spec):
    type: Literal["battery"]
    open_circuit_voltage_v: Annotated[float, Field(gt=0, le=2000)]
    capacity_kwh: Annotated[float, Field(gt=0, le=2000)]
    internal_resistance_ohm: Annotated[float, Field(ge=0, le=10)]
    max_c_rate: Annotated[float, Field(gt=0, le=100)]
    soc_min: Annotated[float, Field(ge=0, lt=1)]
    soc_max: Annotated[float, Field(gt=0, le=1)]
    initial_soc: Annotated[float, Field(ge=0, le=1)]
    notes: Notes = None

    @model_validator(mode="after")
    def _window(self):
        if self.soc_min >= self.soc_max:
            raise ValueError("soc_min must be below soc_max")
        if not (self.soc_min <= self.initial_soc <= self.soc_max):
            raise ValueError("initial_soc must lie inside [soc_min, soc_max]")
        return self


class PumpMotorSpec(Spec):
    type: Literal["hydraulic_pump_motor"]
    shaft: str
    model: str
    displacement_cm3_per_rev: Annotated[float, Field(gt=0, le=5000)]
    max_torque_nm: Annotated[float, Field(gt=0, le=20000)]
    max_power_kw: Annotated[float, Field(gt=0, le=2000)]
    max_speed_rpm: Annotated[float, Field(gt=0, le=20000)]
    reservoir_pressure_bar: Annotated[float, Field(ge=0, le=50)] = 1.0
    storage: str
    inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    notes: Notes = None


class AccumulatorSpec(Spec):
    type: Literal["hydraulic_accumulator"]
    precharge_pressure_bar: Annotated[float, Field(gt=0, le=1000)]
    gas_volume_max_l: Annotated[float, Field(gt=0, le=10000)]
    gas_volume_min_l: Annotated[float, Field(gt=0, le=10000)]
    polytropic_index: Annotated[float, Field(gt=1, le=1.67)] = 1.4   # > 1: an isothermal gas is not modelled
    efficiency: Efficiency
    max_pressure_bar: Annotated[float, Field(gt=0, le=1000)]
    initial_pressure_bar: Annotated[float, Field(gt=0, le=1000)]
    notes: Notes = None

    @model_validator(mode="after")
    def _volumes(self):
        if self.gas_volume_min_l >= self.gas_volume_max_l:
            raise ValueError("gas_volume_min_l must be below gas_volume_max_l")
        full = self.precharge_pressure_bar * (self.gas_volume_max_l / self.gas_volume_min_l) ** self.polytropic_index
        if full > self.max_pressure_bar * (1 + 1e-9):
            raise ValueError(f"at the minimum gas volume the pressure would be {full:.1f} bar, "
                             f"above max_pressure_bar {self.max_pressure_bar:g}")
        if not (self.precharge_pressure_bar <= self.initial_pressure_bar <= full + 1e-9):
            raise ValueError(f"initial_pressure_bar must lie between the precharge "
                             f"{self.precharge_pressure_bar:g} bar and the full pressure {full:.1f} bar")
        return self


class PlanetaryGearSetSpec(Spec):
    type: Literal["planetary_gear_set"]
    sun: str
    carrier: str
    ring: str
    ring_to_sun_teeth_ratio: Annotated[float, Field(gt=1, le=20)]
    sun_inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    carrier_inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    ring_inertia_kg_m2: Annotated[float, Field(ge=0, le=100)] = 0.0
    mesh_efficiency: Efficiency = Field(
        default=0.98, description="basic efficiency with the carrier held (sun-planet and planet-ring meshes "
                                  "at about 0.99 each: Pennestri and Freudenstein, ASME J. Mech. Des. 115, "
                                  "1993); the set loses 1 - it of its meshing power |T_s (w_s - w_c)|")
    notes: Notes = None

    @model_validator(mode="after")
    def _distinct(self):
        if len({self.sun, self.carrier, self.ring}) != 3:
            raise ValueError("sun, carrier and ring must be three different shafts")
        return self


class ShaftClutchSpec(Spec):
    """Joins two shafts when engaged (a dog or multi-plate clutch between members)."""

    type: Literal["clutch"]
    shafts: list[str] = Field(min_length=2, max_length=2)
    slip: Optional["ClutchFriction"] = None
    notes: Notes = None

    @field_validator("shafts")
    @classmethod
    def _two(cls, v):
        if v[0] == v[1]:
            raise ValueError("a clutch joins two different shafts")
        return v


class ShaftBrakeSpec(Spec):
    """Holds one shaft to the housing when engaged."""

    type: Literal["brake"]
    shaft: str
    notes: Notes = None


class ModeSpec(Spec):
    engaged: list[str] = Field(default_factory=_empty_list)
    sources_on: list[str] = Field(min_length=1)
    drives_wheels: bool = True
    table1_row: Optional[int] = None
    notes: Notes = None


COMPONENT_TYPES = {
    "diesel_engine": EngineSpec,
    "friction_clutch": FrictionClutchSpec,
    "gearbox": GearboxSpec,
    "fixed_gear": FixedGearSpec,
    "wheels": WheelsSpec,
    "friction_brake": FrictionBrakeSpec,
    "electric_machine": ElectricMachineSpec,
    "battery": BatterySpec,
    "hydraulic_pump_motor": PumpMotorSpec,
    "hydraulic_accumulator": AccumulatorSpec,
    "planetary_gear_set": PlanetaryGearSetSpec,
    "clutch": ShaftClutchSpec,
    "brake": ShaftBrakeSpec,
}

POWERTRAIN_TYPES = ("conventional", "parallel_hybrid", "planetary_hybrid", "battery_electric")


class StorageThreshold(Spec):
    """A storage level: state of charge [-] or accumulator pressure [bar]."""

    soc: Optional[Annotated[float, Field(ge=0, le=1)]] = None
    pressure_bar: Optional[Annotated[float, Field(gt=0, le=1000)]] = None

    @model_validator(mode="after")
    def _one(self):
        if (self.soc is None) == (self.pressure_bar is None):
            raise ValueError("give exactly one of soc or pressure_bar")
        return self


class BalanceSpec(Spec):
    """Charge sustaining: search the threshold until the final storage level
    equals the initial one (the paper tuned v0 by hand)."""

    threshold: Literal["machine_first_below_kmh", "machine_alone_below_kw", "electric_below_kmh",
                       "parallel_2_above_kmh"]
    range: list[float] = Field(min_length=2, max_length=2)
    soc_tolerance: Annotated[float, Field(gt=0, le=0.1)] = 0.005
    max_iterations: Annotated[int, Field(ge=1, le=100)] = 40
    fallback_threshold: Optional[Literal["machine_first_below_kmh", "machine_alone_below_kw",
                                         "electric_below_kmh", "parallel_2_above_kmh"]] = None
    fallback_range: Optional[list[float]] = Field(default=None, min_length=2, max_length=2)

    @field_validator("range", "fallback_range")
    @classmethod
    def _rng(cls, r):
        if r is not None and not (0 <= r[0] < r[1]):
            raise ValueError("a range must be [low, high] with 0 <= low < high")
        return r

    @model_validator(mode="after")
    def _fallback(self):
        if (self.fallback_threshold is None) != (self.fallback_range is None):
            raise ValueError("give fallback_threshold and fallback_range together")
        if self.fallback_threshold == self.threshold:
            raise ValueError("the fallback threshold must differ from the threshold")
        return self


# the warnings of a vehicle file's own figures that the file may acknowledge (errors.WARNING_CODES)
ACKNOWLEDGEABLE = ("accessory_power_zero", "mass_out_of_range")


class VehicleHeader(Spec):
    """The vehicle file without its components (validated one by one)."""

    kind: Literal["vehicle"]
    name: str
    description: str = ""
    powertrain: Literal["conventional", "parallel_hybrid", "planetary_hybrid", "battery_electric"]
    chassis: ChassisSpec
    components: dict[str, dict]
    modes: Optional[dict[str, ModeSpec]] = None
    ratio_reference_shaft: Optional[str] = None
    strategy: Optional[dict] = None     # validated by its strategy's own schema (``strategies``)
    # plausibility warnings this file means to give (warning code -> why): a bus that
    # follows one of the paper's assumptions (no accessories) says so, and is not warned
    acknowledged: dict[Literal[ACKNOWLEDGEABLE], Annotated[str, Field(min_length=3)]] = Field(default_factory=_empty_mapping)
    notes: Notes = None

    @model_validator(mode="after")
    def _modes(self):
        if self.powertrain == "planetary_hybrid" and not self.modes:
            raise ValueError("a planetary_hybrid needs its modes (engaged clutches and brakes, sources on)")
        return self


def check_balance_thresholds(balance, names: tuple, who: str, doc):
    """The balance section's threshold and fallback must be thresholds this strategy has."""
    if balance is None:
        return
    for key in ("threshold", "fallback_threshold"):
        value = getattr(balance, key)
        if value is not None and value not in names:
            raise doc.error(["strategy", "balance", key], f"{who} balances on {' or '.join(names)}, not {value!r}")
