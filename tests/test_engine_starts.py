"""Engine starts cost what they cost (issue 11, ``simulation.starts``): ½ J ω² from the
source that cranks the engine, plus a declared start fuel; counted, reported and audited."""

import dataclasses
import json
import re

import numpy as np
import pytest

from hesbus_cli import bundled
from hesbus_cli.analyses.fuel import summary, time_series
from hesbus_cli.errors import InputError
from hesbus_cli.io.cycle_files import Cycle, load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle, read_vehicle
from hesbus_cli.simulation import run

from conftest import run_cli

HYBRIDS = ("hev", "hhv", "hesv")


@pytest.fixture(scope="module")
def buses():
    return {b: load_vehicle(b) for b in ("tv", "bev") + HYBRIDS}


def with_start_fuel(bus, grams, tmp_path):
    """The bundled vehicle file with ``start_fuel_g`` on its engine component."""
    text = (bundled.resolve("vehicles", bus, what="vehicle")).read_text()
    # the bundled files state it (0: the paper counts none); replace that value
    text, n = re.subn(r"^    start_fuel_g: .*$", f"    start_fuel_g: {grams}", text, flags=re.M)
    assert n == 1
    path = tmp_path / f"{bus}.yaml"
    path.write_text(text)
    return read_vehicle(path)


def with_engine_inertia(graph, j):
    shaft = graph.engine_component().shaft
    return dataclasses.replace(graph, shaft_inertia={**graph.shaft_inertia, shaft: j})


def launch_cycle():
    """Stand 3 s, 0.5 m/s² to 6 m/s, cruise 6 s, brake at 1 m/s², stand 3 s (1 s steps)."""
    v = [0.0] * 4 + [0.5 * k for k in range(1, 13)] + [6.0] * 6 + [6.0 - k for k in range(1, 7)] + [0.0] * 3
    t = np.arange(len(v), dtype=float)
    return Cycle(name="launch", time_s=t, speed_mps=np.array(v), grade=np.zeros(len(v)))


def engine_drives(graph):
    """The parallel strategy with the engine driving whenever there is traction (v0 = 0, no P0)."""
    return dataclasses.replace(graph.strategy, machine_first_below=0.0, machine_alone_below=0.0)


def transitions(on):
    on = np.asarray(on, bool)
    return int(np.count_nonzero(on[1:] & ~on[:-1]))


# ------------------------------------------------------------------ a hand-derived start
def test_one_start_draws_half_j_omega_squared_over_the_mg_efficiency_from_the_battery(buses):
    g = buses["hev"]
    cycle = launch_cycle()
    s = engine_drives(g)
    r = run(g, cycle, balance=False, strategy=s)
    free = run(with_engine_inertia(g, 0.0), cycle, balance=False, strategy=s)
    m = r.machine
    assert transitions(m["engine_on"]) == 1 and int(m["engine_start"].sum()) == 1
    k = int(np.flatnonzero(m["engine_start"])[0])
    assert not m["engine_on"][k - 1] and m["engine_on"][k] and r.series["engine_start"][k]
    assert m["torque"][k] == 0.0                        # the engine drives: the M/G only cranks
    # by hand: the crankshaft's 1.2 kg m² from rest to the engine's speed in the interval
    j = g.shaft_inertia[g.engine_component().shaft]
    assert j == 1.2
    w = float(r.steps.engine_speed[k])
    launch = g.engine_path.clutch.launch_speed or g.engine_component().idle_speed
    assert w == pytest.approx(launch)                  # the clutch slips at launch
    e_mech = 0.5 * j * w * w
    dt = float(r.dt[k])
    mg = g.components["motor_generator"]
    t_crank = e_mech / (w * dt)                        # the mean cranking torque over the interval
    eta = t_crank * w / mg.electric_power(w, t_crank)  # the M/G's motoring efficiency there
    assert 0.5 < eta < 1.0
    e_el = e_mech / eta
    assert m["start_energy"][k] == pytest.approx(e_el, rel=1e-12)
    assert r.series["engine_start_energy"][k] == pytest.approx(e_el, rel=1e-12)
    # the battery's terminals gave exactly that much more than without start costs ...
    b = r.drive.battery
    terminal = {name: float(np.sum(x.machine["terminal_power"] * x.dt)) for name, x in (("r", r), ("free", free))}
    assert terminal["r"] - terminal["free"] == pytest.approx(e_el, rel=1e-9)
    # ... and its charge (at OCV) that and its R I² more: the SOC moved by the cranking current
    i_c = b.current(e_el / dt)
    drop = (free.level[-1] - r.level[-1]) * b.open_circuit_voltage * b.capacity_ah * 3600.0
    assert drop == pytest.approx(b.open_circuit_voltage * i_c * dt, rel=1e-6)
    assert drop > e_el
    assert free.audit.terms_kwh["engine_start"] == 0.0
    assert r.audit.terms_kwh["engine_start"] == pytest.approx(e_el / 3.6e6, rel=1e-12)
    for x in (r, free):
        assert abs(x.audit.residual_fraction) < 1e-9
    out = summary(r)
    assert out["engine_starts"] == 1 and out["engine_start_energy_kwh"] == pytest.approx(e_el / 3.6e6)
    assert time_series(r)["engine_start"].tolist().count(1) == 1


def test_the_accumulator_gives_up_the_cranking_energy_in_the_hhv(buses):
    g = buses["hhv"]
    # the P/M kept from traction (p1 above the accumulator): the engine drives, the P/M cranks
    s = dataclasses.replace(g.strategy, machine_off_below=300e5)
    r = run(g, launch_cycle(), balance=False, strategy=s, initial_level=250e5)
    m = r.machine
    assert transitions(m["engine_on"]) == 1 and int(m["engine_start"].sum()) == 1
    k = int(np.flatnonzero(m["engine_start"])[0])
    assert m["torque"][k] == 0.0 and m["start_fuel"][k] == 0.0
    acc = r.drive.acc
    e = acc.stored_energy(acc.gas_volume(r.level[k])) - acc.stored_energy(acc.gas_volume(r.level[k + 1]))
    assert e == pytest.approx(m["start_energy"][k], rel=1e-9)
    j = g.shaft_inertia[g.engine_component().shaft]
    assert j == 1.5
    e_mech = 0.5 * j * float(r.steps.engine_speed[k]) ** 2
    assert e_mech < e < e_mech / 0.5                  # through the P/M and the port, at a loss
    assert abs(r.audit.residual_fraction) < 1e-9


def test_an_empty_accumulator_leaves_the_start_to_the_engines_own_fuel(buses):
    g = buses["hhv"]
    acc = g.storages["accumulator"]
    r = run(g, launch_cycle(), balance=False, initial_level=acc.min_pressure)
    m = r.machine
    k = int(np.flatnonzero(m["engine_start"])[0])
    assert r.level[k] == pytest.approx(acc.min_pressure)
    e_mech = 0.5 * g.shaft_inertia[g.engine_component().shaft] * float(r.steps.engine_speed[k]) ** 2
    lhv = g.engine_component().model.lhv_j_per_kg
    eta = g.strategy.equivalent_fuel_conversion_efficiency
    assert m["start_fuel"][k] == pytest.approx(e_mech / (lhv * eta), rel=1e-12)
    assert r.level[k + 1] == r.level[k]               # nothing drawn from the gas
    assert m["start_energy"][k] == pytest.approx(m["start_fuel"][k] * lhv, rel=1e-12)
    assert r.steps.fuel_rate[k] * r.dt[k] >= m["start_fuel"][k]
    assert abs(r.audit.residual_fraction) < 1e-9


def test_a_run_that_starts_with_the_engine_running_is_not_charged_a_start_at_t0(buses):
    g = buses["hev"]
    t = np.arange(21, dtype=float)
    v = np.array([12.0] * 11 + [12.0 - 1.2 * k for k in range(1, 11)])
    r = run(g, Cycle("cruising", t, v, np.zeros(len(t))), balance=False, strategy=engine_drives(g))
    assert r.machine["engine_on"][0] and not r.machine["engine_start"][0]
    assert summary(r)["engine_starts"] == 0


# ------------------------------------------------------------------ every bus, every cycle
@pytest.mark.parametrize("bus", HYBRIDS)
def test_starts_are_the_off_on_transitions_and_the_audit_closes_on_every_bundled_cycle(buses, bus):
    g = buses[bus]
    for name in bundled.names("cycles"):
        r = run(g, load_cycle(name), balance=False)
        s = r.series
        n = transitions(s["engine_on"])
        assert int(np.count_nonzero(s["engine_start"])) == n, name
        assert not s["engine_start"][0]
        assert np.all(s["engine_on"][s["engine_start"]])
        out = summary(r)
        assert out["engine_starts"] == n
        assert out["engine_start_energy_kwh"] == pytest.approx(r.audit.terms_kwh["engine_start"], rel=1e-12)
        assert (out["engine_start_energy_kwh"] > 0) == (n > 0), name
        assert abs(r.audit.residual_fraction) < 1e-9, name
        for trace in r.storages.values():
            c = trace.component
            if trace.kind == "battery":
                assert trace.level.min() >= c.soc_min - 1e-9 and trace.level.max() <= c.soc_max + 1e-9, name
                assert np.abs(trace.current_a).max() <= c.max_current * (1 + 1e-6), name
                # cranking on top of the machine stays within what the battery could give that step
                for k in np.flatnonzero(s["engine_start"]).tolist():
                    p_dis = c.power_limits(float(trace.level[k]), float(s["dt"][k]))[0]
                    assert trace.terminal_power_w[k] <= p_dis * (1 + 1e-6) + 1e-6, (name, k)
            else:
                assert trace.level.min() >= c.min_pressure * (1 - 1e-9), name


def test_the_tv_runs_its_engine_the_whole_cycle_and_the_bev_has_none(buses, ccbc):
    tv = summary(run(buses["tv"], ccbc))
    assert tv["engine_starts"] == 0 and tv["engine_start_energy_kwh"] == 0.0
    assert tv["energy_audit"]["engine_start_kwh"] == 0.0
    bev = summary(run(buses["bev"], ccbc))
    assert "engine_starts" not in bev


def test_simulate_json_reports_the_starts():
    r = run_cli("simulate", "hev", "--cycle", "ccbc", "--json", "--no-balance")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["engine_starts"] > 0 and data["engine_start_energy_kwh"] > 0
    assert data["energy_audit"]["engine_start_kwh"] == pytest.approx(data["engine_start_energy_kwh"])


# ------------------------------------------------------------------ start fuel and the trend
@pytest.mark.parametrize("bus", HYBRIDS)
def test_a_declared_start_fuel_is_burned_at_every_start(buses, bus, ccbc, tmp_path):
    base = run(buses[bus], ccbc, balance=False)
    g = with_start_fuel(bus, 2.5, tmp_path)
    assert g.engine_component().start_fuel_kg == 0.0025
    r = run(g, ccbc, balance=False)
    n = summary(r)["engine_starts"]
    assert n == summary(base)["engine_starts"] > 0
    # the start fuel changes no decision: exactly n × 2.5 g more, and its energy in the audit
    assert r.fuel_kg - base.fuel_kg == pytest.approx(n * 0.0025, rel=1e-9)
    lhv = g.engine_component().model.lhv_j_per_kg
    assert (r.audit.terms_kwh["engine_start"] - base.audit.terms_kwh["engine_start"]) * 3.6e6 == \
        pytest.approx(n * 0.0025 * lhv, rel=1e-9)
    assert abs(r.audit.residual_fraction) < 1e-9


def test_start_fuel_defaults_to_zero_and_must_not_be_negative(buses, tmp_path):
    assert all(buses[b].engine_component().start_fuel_kg == 0.0 for b in ("tv",) + HYBRIDS)
    with pytest.raises(InputError, match="start_fuel_g"):
        with_start_fuel("hev", -1.0, tmp_path)


@pytest.mark.parametrize("bus", HYBRIDS)
def test_a_larger_engine_inertia_never_burns_less_equivalent_fuel_on_the_ccbc(buses, bus, ccbc):
    g = buses[bus]
    j = g.shaft_inertia[g.engine_component().shaft]
    fuel = [summary(run(with_engine_inertia(g, j * f), ccbc, balance=False))["equivalent_fuel_kg"]
            for f in (0.0, 0.5, 1.0, 2.0, 4.0)]
    assert all(b > a for a, b in zip(fuel, fuel[1:])), fuel


def test_a_battery_at_its_limit_cranks_by_giving_up_traction_to_the_engine(buses):
    """The M/G at the battery's discharge limit when the engine must start: the cranking
    power is kept back from its traction and the engine gives the rest."""
    from hesbus_cli.simulation.hybrid import ChainStarter, decide_step, make_drive

    g = buses["hev"]
    mp, ep = g.machine_paths()[0], g.engine_path
    s = dataclasses.replace(g.strategy, machine_first_below=float("inf"))     # the M/G first at every speed
    drive = make_drive(g, mp, s)
    starter = ChainStarter(g, ep, drive, s)
    r_m = float(mp.overall_ratio(mp.constant_states(1, 0))[0])
    eta_m = float(np.prod([e.efficiency for e in mp.elements]))
    v = 60 / 3.6
    ww = v / g.wheels.radius_m
    w_in = float(ep.ratio_to_wheel(ep.states(np.array([v]), 5))[0][0]) * ww
    soc, dt, demand = 0.6, 1.0, 6000.0
    args = (s, drive, starter, soc, v, dt, demand, ww, 20000.0, r_m, eta_m, r_m * ww, w_in)
    running = decide_step(*args, True)
    starting = decide_step(*args, False)
    assert running[7] is None and starting[7] is not None and running[4] and starting[4]
    p_dis = drive.battery.power_limits(soc, dt)[0]
    mg = drive.machine
    assert mg.electric_power(r_m * ww, running[2]) == pytest.approx(p_dis, rel=1e-6)   # at the limit
    e_start, p_start, _, fuel = starting[7]
    assert p_start > 0 and fuel == 0.0 and e_start == pytest.approx(p_start * dt)
    assert starting[2] < running[2]                                   # the M/G gives less ...
    assert starting[0] + starting[1] == pytest.approx(demand)        # ... and the engine the rest
    assert mg.electric_power(r_m * ww, starting[2]) + p_start <= p_dis * (1 + 1e-9)
