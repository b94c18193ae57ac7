"""The battery-electric bus: the proof that a powertrain is one module plus a file,
checked against hand-derived figures, conservation and trends."""

import dataclasses
import json
import math

import numpy as np
import pytest

from hesbus_cli import bundled
from hesbus_cli.analyses.fuel import summary
from hesbus_cli.analyses.performance import performance
from hesbus_cli.components.electric import battery_life_cycles, severity_factor
from hesbus_cli.errors import InputError
from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle, read_vehicle
from hesbus_cli.simulation import run
from hesbus_cli.strategies import STRATEGIES, register
from hesbus_cli.strategies.regenerative_braking import RegenerativeBrakingSpec

KEYS = {"vehicle", "cycle", "distance_km", "energy_kwh_per_km", "electricity_kwh_per_100km", "soc_initial",
        "soc_final", "battery_life_cycles", "regen_energy_kwh", "max_speed_error_kmh", "energy_audit_error",
        "mode_time_s"}


@pytest.fixture(scope="module")
def bev():
    return load_vehicle("bev")


def _cycle(knots, dt=1.0):
    t = np.arange(0.0, knots[-1][0] + dt / 2, dt)
    v = np.interp(t, [k[0] for k in knots], [k[1] for k in knots]) / 3.6
    return Cycle("test", t, v, np.zeros_like(t))


def test_simulate_json_has_the_keys(cli):
    r = cli("simulate", "bev", "--cycle", "ccbc", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert KEYS <= set(s)
    assert s["energy_kwh_per_km"] == pytest.approx(s["electricity_kwh_per_100km"] / 100)
    assert 0.6 < s["energy_kwh_per_km"] < 1.6          # 12 m buses without HVAC on a slow cycle
    assert s["max_speed_error_kmh"] < 1.0 and s["soc_final"] < s["soc_initial"]


@pytest.mark.parametrize("name", bundled.names("cycles"))
def test_energy_audit_closes_on_every_bundled_cycle(bev, name):
    r = run(bev, load_cycle(name))
    assert abs(r.audit.residual_fraction) < 1e-9
    s = summary(r)
    # the battery's chemical energy = terminal energy + its own R I² loss
    assert r.audit.storage_released_kwh == pytest.approx(
        s["battery_energy_kwh"] + r.audit.terms_kwh["battery_loss"], rel=1e-9)


def test_constant_speed_by_hand(bev):
    """At a steady 36 km/h on the flat the battery gives the road load through the
    reduction and final drive, plus the machine's loss model and R I², by hand."""
    r = run(bev, _cycle([(0, 36), (100, 36)]))
    ch = bev.chassis
    v = 10.0
    f = ch.mass_kg * ch.gravity_m_per_s2 * (6.6295406e-3 + 1.96293e-4 * 36 + 4.80351e-7 * 36 ** 2)
    w_wheel = v / 0.51
    ratio, eta = 1.609 * 7.46, 0.97 * 0.96
    t_m = f * 0.51 / (ratio * eta)
    w_m = ratio * w_wheel
    model = bev.components["traction_machine"].model
    # motoring: k_c T² + k_s ω T / (1 + ω/ω_s) + k_h ω + k_e ω²
    p_el = (t_m * w_m + model.copper_motoring * t_m ** 2
            + model.load_motoring * w_m * t_m / (1 + w_m / model.load_knee_speed)
            + model.no_load_linear * w_m + model.no_load_quadratic * w_m ** 2)
    i = (600 - math.sqrt(600 ** 2 - 4 * 0.03 * p_el)) / (2 * 0.03)
    assert r.rec["p_term"] == pytest.approx(np.full(100, p_el), rel=1e-9)
    assert r.rec["i"] == pytest.approx(np.full(100, i), rel=1e-9)
    assert r.soc[-1] == pytest.approx(0.9 - i * 100 / (500 * 3600), rel=1e-9)


def test_no_regeneration_below_five_kmh(bev):
    slow = run(bev, _cycle([(0, 4.5), (10, 0)]))           # braking from 4.5 km/h
    assert np.all(slow.rec["i"] >= 0) and summary(slow)["regen_energy_kwh"] == 0
    fast = run(bev, _cycle([(0, 30), (10, 0)]))
    assert summary(fast)["regen_energy_kwh"] > 0


def test_battery_life_by_eqs_5_to_8(bev):
    r = run(bev, load_cycle("ccbc"))
    i = np.abs(r.rec["i"])
    ah_eff = float(np.sum(severity_factor(i / 500.0) * i * r.dt))
    assert summary(r)["battery_life_cycles"] == pytest.approx(battery_life_cycles(ah_eff, 500.0))
    assert summary(r)["battery_life_cycles"] == pytest.approx(20000 * 3600 * 500 / (2.3 * ah_eff))


def test_heavier_bus_uses_more_energy(bev):
    c = load_cycle("ccbc")
    heavy = dataclasses.replace(bev, chassis=dataclasses.replace(bev.chassis, mass_kg=21000.0))
    assert summary(run(heavy, c))["energy_kwh_per_km"] > summary(run(bev, c))["energy_kwh_per_km"]


def test_performance_from_the_same_physics(bev):
    p = performance(bev)
    # full torque through 12:1 at standstill: 1200 x 12.0 x 0.97 x 0.96 / 0.51 = 26.3 kN on 18 t
    assert 13.0 < p.max_grade_15kmh_pct < 15.5
    assert 5.0 < p.accel_0_40_s < 15.0
    # the machine's speed limit (8790 rpm after scaling) through 12:1 would allow 141 km/h:
    # the power limits it first
    assert p.top_speed_limited_by == "power" and 90 < p.top_speed_kmh < 141


def test_performance_and_compare_include_it(cli):
    r = cli("performance", "bev", "tv", "--json")
    assert r.returncode == 0, r.stderr
    assert [v["vehicle"] for v in json.loads(r.stdout)["vehicles"]] == ["bev", "tv"]
    r = cli("compare", "tv", "bev", "--json")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)["vehicles"][1]
    assert row["improvement_basis"].startswith("diesel equivalent")
    assert row["diesel_equivalent_l_per_100km"] == pytest.approx(row["electricity_kwh_per_100km"] / 9.9338, rel=1e-3)


@dataclasses.dataclass(frozen=True)
class FrictionOnly:
    """A throwaway strategy, registered here alone: the machine never regenerates."""
    type = "friction_only_test"
    powertrains = ("battery_electric",)

    class Spec(RegenerativeBrakingSpec):
        type: str

    balance = None

    @classmethod
    def build(cls, spec, graph, doc):
        return cls()

    def prepare(self, cycle, initial_levels=None):
        return self

    def regeneration_allowed(self, speed_mps):
        return np.zeros(np.shape(speed_mps), bool)


def test_a_strategy_is_one_module(tmp_path):
    register(FrictionOnly)
    try:
        text = (bundled.folder("vehicles") / "bev.yaml").read_text()
        path = tmp_path / "bev_friction.yaml"
        path.write_text(text.replace("type: regenerative_braking", "type: friction_only_test"))
        g = read_vehicle(path)
        assert isinstance(g.strategy, FrictionOnly)
        c = load_cycle("ccbc")
        s, base = summary(run(g, c)), summary(run(load_vehicle("bev"), c))
        assert s["regen_energy_kwh"] == 0 and base["regen_energy_kwh"] > 0
        assert s["energy_kwh_per_km"] > base["energy_kwh_per_km"]
        assert abs(s["energy_audit_error"]) < 1e-9
    finally:
        STRATEGIES.pop(FrictionOnly.type)


def test_cost_prices_its_electricity_and_battery_wear(cli):
    """The BEV's Eq. (15) line by hand from its own simulation: no engine, its packs worn
    out over five years, its electricity against the TV's diesel, its 200 kW machine."""
    sim = json.loads(cli("compare", "tv", "bev", "--json").stdout)["vehicles"]
    tv, bev = sim[0], sim[1]
    r = cli("cost", "tv", "bev", "--json")
    assert r.returncode == 0, r.stderr
    line = {v["vehicle"]: v for v in json.loads(r.stdout)["vehicles"]}["bev"]
    km = 5 * 80000
    cycles = km / sim[1]["distance_km"]
    packs = cycles / bev["battery_life_cycles"]
    e_bev = bev["electricity_kwh_per_100km"] * 0.197
    e_tv = tv["engine_fuel_l_per_100km"] * 0.93
    energy = (e_bev - min(e_bev, e_tv)) * km / 100 / 1000
    assert line["engine_kusd"] == 0
    assert line["battery_packs"] == pytest.approx(packs, rel=1e-6)
    assert line["c"] == pytest.approx(packs * 300 * 140 / 1000 + energy, rel=1e-6)
    assert line["b_y"] == pytest.approx(2.0) and line["a_x"] == 0


def test_cost_without_an_electricity_price_says_so(cli, tmp_path):
    text = (bundled.folder("costs") / "paper_2019.yaml").read_text()
    path = tmp_path / "costs.yaml"
    path.write_text("\n".join(l for l in text.splitlines() if not l.startswith("electricity_price")) + "\n")
    r = cli("cost", "tv", "bev", "--costs", path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "electricity_price_usd_per_kwh" in r.stderr and str(path) in r.stderr


def test_a_cycle_beyond_the_range_says_so(bev):
    """300 kWh at about 1.07 kWh/km from SOC 0.9 to 0.1: some 225 km; 50 CCBCs are 295 km."""
    from hesbus_cli.errors import SimulationError
    c = load_cycle("ccbc")
    n = len(c.time_s)
    reps = 50
    t = np.concatenate([c.time_s[:-1] + i * c.time_s[-1] for i in range(reps)] + [[reps * c.time_s[-1]]])
    v = np.concatenate([c.speed_mps[:-1]] * reps + [[c.speed_mps[-1]]]) * 3.6
    long = _cycle(list(zip(t[:: max(1, n // 200)], v[:: max(1, n // 200)])) + [(t[-1], v[-1])])
    with pytest.raises(SimulationError, match="longer than this bus's range"):
        run(bev, long)


def test_initial_soc_is_the_batterys(bev, cli):
    r = run(bev, load_cycle("ccbc"), initial_level=0.5)
    assert r.soc[0] == 0.5
    out = cli("simulate", "bev", "--cycle", "ccbc", "--initial-soc", "0.4", "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["soc_initial"] == 0.4


# the throwaway strategy without the one call a battery-electric bus's runs make
Incomplete = type("Incomplete", (), {**{k: v for k, v in vars(FrictionOnly).items()
                                        if k not in ("regeneration_allowed", "__dict__", "__weakref__")},
                                     "type": "incomplete_test"})


def test_a_strategy_lacking_a_call_is_refused_at_load(tmp_path):
    register(Incomplete)
    try:
        text = (bundled.folder("vehicles") / "bev.yaml").read_text()
        path = tmp_path / "bev_incomplete.yaml"
        path.write_text(text.replace("type: regenerative_braking", "type: incomplete_test"))
        with pytest.raises(InputError, match="lacks what its runs ask at each step: regeneration_allowed"):
            read_vehicle(path)
    finally:
        STRATEGIES.pop(Incomplete.type)
