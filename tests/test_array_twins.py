"""The array twins the optimising strategies weigh candidates with give what their scalar
originals give the run (``simulation.parallel_step``: one definition of the physics)."""

from __future__ import annotations

import numpy as np
import pytest

from hesbus_cli.simulation.hybrid import make_drive
from hesbus_cli.simulation.parallel_step import ParallelStepModel
from hesbus_cli.simulation.starts import (crank_energy, electric_crank_energy, gas_volume_after_draw,
                                          hydraulic_crank_energy)


def _drive(graph):
    return make_drive(graph, graph.machine_paths()[0], graph.strategy)


def test_battery_step_twin(hev):
    drive = _drive(hev)
    m = drive.machine
    rng = np.random.default_rng(0)
    for _ in range(2000):
        w = float(rng.uniform(0, m.model.max_speed))
        t = float(rng.uniform(-1.1, 1.1)) * m.max_torque(w)
        soc, dt = float(rng.uniform(0.3, 0.9)), float(rng.choice([0.1, 1.0, 5.0]))
        off = bool(rng.integers(2))
        want = drive.apply(w, t, soc, dt, not off)[0]
        got, done, _ = drive.apply_array(w, np.array([t]), soc, dt, drive.accessory_power if off else 0.0)
        assert got[0] == pytest.approx(want, abs=1e-12) and done[0] == t
    for soc in (0.3, 0.351, 0.6, 0.849, 0.9):
        assert np.allclose(drive.battery.power_limits(soc, 1.0), drive.power_limits_array(np.array(soc), 1.0))


def test_pump_motor_and_accumulator_step_twins(hhv):
    drive = _drive(hhv)
    pm, acc = drive.pm, drive.acc
    rng = np.random.default_rng(1)
    for _ in range(2000):
        w = float(rng.uniform(0, pm.max_speed * 1.05))
        p = float(rng.uniform(acc.precharge_pressure * 1.01, acc.full_pressure))
        dp = p - pm.reservoir_pressure
        t_mot, t_pump = pm.torque_limits(w, dp)
        assert np.allclose(pm.torque_limits_array(w, dp), (t_mot, t_pump), rtol=1e-12, atol=1e-9)
        t = float(rng.uniform(-1.1 * t_pump, 1.1 * t_mot)) if rng.uniform() < 0.9 else 0.0
        x, q = pm.operate(w, t, dp)
        xa, qa = pm.operate_array(w, np.array([t]), dp)
        assert (xa[0], qa[0]) == pytest.approx((x, q), rel=1e-12, abs=1e-15)
        v, dt = acc.gas_volume(p), float(rng.choice([0.1, 1.0, 5.0]))
        want = drive.apply(w, t, v, dt, True)          # (gas volume, q, x, p, p_port, torque done)
        got, done, _ = drive.apply_array(w, np.array([t]), v, dt)
        assert got[0] == pytest.approx(want[0], rel=1e-12) and done[0] == pytest.approx(want[5], rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_start_twins(name, request):
    graph = request.getfixturevalue(name)
    drive = _drive(graph)
    model = ParallelStepModel(graph, graph.engine_path, graph.machine_paths()[0], drive)
    eng = graph.engine_path.source
    j = graph.shaft_inertia.get(eng.shaft, 0.0)
    for w in np.linspace(eng.idle_speed, eng.speed_max, 7).tolist():
        e_mech = crank_energy(j, w)
        if drive.kind == "soc":
            assert float(model.crank_power_w(w, 1.0)) == pytest.approx(
                electric_crank_energy(drive.machine, w, e_mech, 1.0), rel=1e-12)
            continue
        for p in (160e5, 250e5, 320e5):
            v = drive.acc.gas_volume(p)
            e = hydraulic_crank_energy(drive.pm, drive.acc, v, w, e_mech, 1.0)
            after = gas_volume_after_draw(drive.acc, v, e) if e is not None else None
            got = float(model.state_after_start(w, 1.0, v))
            assert got == pytest.approx(after if after is not None else v, rel=1e-12)
