"""Hybrid components against hand-derived values (MODEL.md) and their physics."""

import math

import numpy as np
import pytest

from conftest import reference_file
from hesbus_cli import bundled
from hesbus_cli.components.electric import battery_life_cycles, severity_factor
from hesbus_cli.loader.vehicle_files import read_machine_model

RPM = math.pi / 30


def test_accumulator_model_md(hhv):
    acc = hhv.storages["accumulator"]
    assert acc.pressure(0.0635) / 1e5 == pytest.approx(329.9, abs=0.05)
    assert acc.stored_energy(0.0635) / 1e6 == pytest.approx(1.268, abs=0.001)
    assert acc.stored_energy(0.0635) / 3.6e6 == pytest.approx(0.352, abs=0.0005)
    assert acc.stored_energy(0.127) == pytest.approx(0.0, abs=1e-9)
    # p V^n constant along the whole stroke
    for v in np.linspace(0.0635, 0.127, 7):
        assert acc.pressure(v) * v ** 1.4 == pytest.approx(125e5 * 0.127 ** 1.4, rel=1e-12)
        assert acc.gas_volume(acc.pressure(v)) == pytest.approx(v, rel=1e-12)


def test_battery_model_md(hev):
    b = hev.storages["battery"]
    assert b.capacity_ah == pytest.approx(16.67, abs=0.005)
    assert b.max_current == pytest.approx(166.7, abs=0.05)
    # terminal power and current: V_oc I - R I^2 = P
    for p in (-60e3, 0.0, 50e3, 90e3):
        i = b.current(p)
        assert b.open_circuit_voltage * i - b.internal_resistance * i * i == pytest.approx(p, rel=1e-9, abs=1e-6)


def test_battery_life_model_md():
    # MODEL.md: L = 20000*3600*Q/(2.3*Ah_eff); the HEV's 22 591 cycles mean Ah_eff ~ 23 095 A s
    q = 10_000 / 600
    assert battery_life_cycles(23_095, q) == pytest.approx(22_591, rel=5e-4)
    assert severity_factor(0.0) == 1.0
    assert severity_factor(25.0) == pytest.approx(2.6)           # 1.6/625*625 + 1
    assert severity_factor(10.0) == pytest.approx(1 + 1.6 * 100 / 625)


def test_machine_rating_model_md(hev):
    mg = hev.components["motor_generator"]
    assert mg.model.max_torque == pytest.approx(642)
    assert mg.model.max_power == pytest.approx(111e3)
    assert mg.base_speed / RPM == pytest.approx(1651, abs=1)
    assert mg.max_torque(1000 * RPM) == pytest.approx(642)
    assert mg.max_torque(3000 * RPM) == pytest.approx(111e3 / (3000 * RPM))


def test_machine_fit_against_reference_map():
    ref = reference_file("maps", "motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw_eff.csv")
    fl = reference_file("maps", "motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw_max_torque.csv")
    d = np.genfromtxt(ref, delimiter=",", names=True)
    mt = np.genfromtxt(fl, delimiter=",", names=True)
    model = read_machine_model(bundled.folder("maps") / "machine_ac187_losses.yaml")
    from hesbus_cli.components.electric import ElectricMachine
    m = ElectricMachine("m", "s", model, "b")
    errs = []
    for n, t, e in zip(d["speed_rpm"], d["torque_nm"], d["efficiency"]):
        if n <= 0 or t == 0 or abs(t) > np.interp(n, mt["speed_rpm"], mt["max_torque_nm"]) * 1.001:
            continue
        w = n * RPM
        p_el = m.electric_power(w, t)
        eta = t * w / p_el if t > 0 else p_el / (t * w)
        errs.append(abs(eta - e))
    errs = np.array(errs)
    assert errs.mean() < 0.03 and errs.max() < 0.09


def test_machine_scaling_keeps_efficiency_at_corresponding_points(hev):
    from hesbus_cli.components.electric import ElectricMachine
    base = read_machine_model(bundled.folder("maps") / "machine_ac187_losses.yaml")
    scaled = hev.components["motor_generator"].model
    a = ElectricMachine("a", "s", base, "b")
    b = ElectricMachine("b", "s", scaled, "b")
    s_t = scaled.max_torque / base.max_torque
    s_n = (scaled.max_power / scaled.max_torque) / (base.max_power / base.max_torque)
    for n, frac in [(1000, 0.5), (2500, 0.9), (6000, 0.3)]:
        w, t = n * RPM, frac * base.max_torque
        eta_a = t * w / a.electric_power(w, t)
        eta_b = t * s_t * w * s_n / b.electric_power(w * s_n, t * s_t)
        assert eta_b == pytest.approx(eta_a, rel=1e-12)


def test_machine_torque_for_power_inverts_electric_power(hev):
    mg = hev.components["motor_generator"]
    for w in (50.0, 150.0, 400.0):
        for p in (-40e3, 20e3, 80e3):
            t = mg.torque_for_power(w, p)
            if t != 0:
                assert mg.electric_power(w, t) == pytest.approx(p, rel=1e-9)


def test_pump_motor_eq9_and_losses(hhv):
    pm = hhv.components["pump_motor"]
    d = pm.displacement_m3_per_rad
    assert d * 2 * math.pi * 1e6 == pytest.approx(135)
    dp = 250e5
    w = 1500 * RPM
    t_mot, t_pump = pm.torque_limits(w, dp)
    ideal = d * dp    # Eq. (9) with eta = 1
    assert t_mot < ideal < t_pump
    # efficiency inside (0, 1), best near full displacement, worse at small displacement
    effs = [pm.efficiency(x, w, dp, True) for x in (0.1, 0.3, 0.6, 1.0)]
    assert all(0 < e < 1 for e in effs) and effs[0] < effs[1] < effs[3]
    assert 0.8 < effs[3] < 0.95
    # operate() inverts the torque relation
    x, q = pm.operate(w, 300.0, dp)
    assert x * d * dp - pm._torque_loss(x, w, dp) == pytest.approx(300.0, rel=1e-9)
    assert q > x * d * w      # motoring draws more than the ideal flow
    x, q = pm.operate(w, -300.0, dp)
    assert x * d * dp + pm._torque_loss(x, w, dp) == pytest.approx(300.0, rel=1e-9)
    assert -q < x * d * w     # pumping delivers less than the ideal flow


def test_pump_motor_rating_and_speed_limit(hhv):
    pm = hhv.components["pump_motor"]
    acc = hhv.storages["accumulator"]
    port = acc.full_pressure * math.sqrt(acc.efficiency) - pm.reservoir_pressure
    t_mot, _ = pm.torque_limits(1000 * RPM, port)
    assert t_mot == pytest.approx(642, rel=0.02)
    assert pm.torque_limits(3700 * RPM, port) == (0.0, 0.0)
    assert pm.max_power / pm.max_torque / RPM == pytest.approx(3302, abs=2)


def test_measured_machine_map_by_path(tmp_path):
    from hesbus_cli.errors import InputError
    from hesbus_cli.loader.machine_files import read_machine_map
    eff = tmp_path / "eff.csv"
    rows = ["speed_rpm,torque_nm,efficiency"]
    for n in (0, 1000, 2000, 4000):
        for t in (-400, -200, 0, 200, 400):
            rows.append(f"{n},{t},{0.9 if t else 0.8}")
    eff.write_text("\n".join(rows) + "\n")
    env = tmp_path / "env.csv"
    env.write_text("speed_rpm,max_torque_nm\n0,400\n2000,400\n4000,200\n")
    m = read_machine_map(eff, env)
    from hesbus_cli.components.electric import ElectricMachine
    em = ElectricMachine("m", "s", m, "b")
    w = 1500 * RPM
    assert em.electric_power(w, 300) == pytest.approx(300 * w / 0.9)
    assert em.electric_power(w, -300) == pytest.approx(-300 * w * 0.9)
    assert em.max_torque(3000 * RPM) == pytest.approx(300)
    t = em.torque_for_power(w, 30e3)
    assert em.electric_power(w, t) == pytest.approx(30e3, rel=1e-6)
    scaled = m.scaled(111e3, 642.0)
    assert scaled.max_torque == pytest.approx(642) and scaled.max_power == pytest.approx(111e3, rel=1e-9)
    eff.write_text("speed_rpm,torque_nm,efficiency\n0,0,0.9\n0,1,1.2\n1,0,0.9\n1,1,0.9\n")
    with pytest.raises(InputError, match=r"efficiency must be in \(0, 1\]"):
        read_machine_map(eff, env)


def test_accumulator_fills_to_the_strategy_limit_within_a_step(hhv):
    """Pumping from just below p_h: the unit pumps at the torque asked until the gas
    reaches p_h and stops; the step's mean torque is that fraction of it, and the gas
    gains what the port passed.  Above p_h nothing goes in (and no torque comes out)."""
    from hesbus_cli.simulation.hybrid import make_drive
    mp = hhv.machine_paths()[0]
    drive = make_drive(hhv, mp, hhv.strategy)
    acc = drive.acc
    p_h = hhv.strategy.regeneration_off_above
    v_fill = acc.gas_volume(p_h)
    w = 200.0
    full_step = drive.apply(w, -400.0, acc.gas_volume(0.9 * p_h), 1.0, True)
    assert full_step[5] == -400.0 and full_step[0] > v_fill
    v0 = acc.gas_volume(0.998 * p_h)
    v1, q, x, p_gas, p_port, t_done = drive.apply(w, -400.0, v0, 1.0, True)
    assert v1 == pytest.approx(v_fill, rel=1e-12)
    assert -400.0 < t_done < 0
    _, q_full = drive.pm.operate(w, -400.0, p_port - drive.pm.reservoir_pressure)
    assert t_done == pytest.approx(-400.0 * q / q_full, rel=1e-9)
    gained = acc.stored_energy(v1) - acc.stored_energy(v0)
    assert gained == pytest.approx(-q * p_gas * 1.0, rel=1e-9)
    above = drive.apply(w, -400.0, acc.gas_volume(1.002 * p_h), 1.0, True)
    assert above[5] == 0.0 and above[0] == acc.gas_volume(1.002 * p_h)
    assert drive.regen_cap(w, acc.gas_volume(1.002 * p_h), 1.0) == 0.0


def test_hhv_reaches_p_h_and_stops_there(hhv):
    """A run that starts near p_h fills the accumulator to p_h exactly, never past it."""
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.simulation import run
    p_h = hhv.strategy.regeneration_off_above
    r = run(hhv, load_cycle("udds_hdv"), balance=False, initial_level=0.97 * p_h)
    assert r.level.max() == pytest.approx(p_h, rel=1e-9)


def test_battery_discharge_limit_never_past_its_largest_power():
    """V_oc I - R I^2 peaks at I = V_oc / 2R (600 V, 0.3 ohm: 1000 A, 300 kW): a current limit
    above it must not lower the power the battery gives, and power rises with the limit up to it."""
    from hesbus_cli.components.electric import Battery
    def limit(i_max):
        return Battery("b", 600.0, 1000.0, 0.3, i_max, 0.1, 0.9).power_limits(0.5, 1.0)[0]
    assert limit(500.0) == pytest.approx(600 * 500 - 0.3 * 500 ** 2)
    assert limit(1000.0) == pytest.approx(600 ** 2 / (4 * 0.3))
    assert limit(3000.0) == limit(1000.0)
    powers = [limit(i) for i in (100.0, 400.0, 800.0, 1000.0, 2000.0)]
    assert powers == sorted(powers)
