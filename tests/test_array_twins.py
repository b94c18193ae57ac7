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


def _candidate_twin(graph):
    from hesbus_cli.simulation.hybrid import CandidateRow, GearTables, lumped_shafts
    ep, mp = graph.engine_path, graph.machine_paths()[0]
    lumped = lumped_shafts(graph, ep, mp)
    tables = GearTables(graph, ep, mp, lumped)
    return ep, mp, lumped, tables, CandidateRow(graph, ep, mp, tables)


@pytest.mark.parametrize("name, profile", [("hev", None), ("hhv", None), ("hev", "paper_idealised")])
def test_candidate_row_twin(name, profile):
    """``hybrid.CandidateRow`` (plain floats, the forward check's candidates one at a time)
    gives, to the bit, every value of the rows ``candidate_rows`` gives on arrays: moving
    and standing, uphill and down, every gear before, the clutch slipping and engaged,
    the engine over its speed; with the paper's δ as with the shafts' inertias."""
    from hesbus_cli.io.profile_files import load_profile
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation.hybrid import candidate_rows
    graph = load_vehicle(name, profile=load_profile(profile)[0] if profile else None)
    ep, mp, lumped, tables, twin = _candidate_twin(graph)
    assert twin.usable
    gears = len(ep.gearbox.ratios)
    rng = np.random.default_rng(7)
    for _ in range(300):
        v0 = float(rng.uniform(0, 25)) * (rng.random() < 0.95)
        dt = float(rng.choice([0.5, 1.0, 2.0, 5.0]))
        grade = float(rng.uniform(-0.08, 0.08)) * (rng.random() < 0.7)
        gear_before = int(rng.integers(0, gears))
        cand = np.linspace(0.0, float(rng.uniform(0, 40)), int(rng.choice([2, 48])))
        rows = candidate_rows(graph, ep, mp, lumped, v0, cand, dt, grade, gear_before, tables)
        judge = twin.judge_at(v0, dt, grade, gear_before)
        for j, v1 in enumerate(cand.tolist()):
            row = twin.row(judge(v1), dt)
            assert sorted(row) == sorted(rows)
            for key, value in row.items():
                want = [s[j] for s in rows["states"]] if key == "states" else rows[key][j]
                assert np.array_equal(value, want), (key, v0, v1, dt, grade, gear_before)


@pytest.mark.parametrize("name", ["hev", "hhv"])
def test_falling_margin_is_a_prefix(name, request):
    """Where ``CandidateRow.falls`` says the margin falls between two candidates, the
    candidates between them that the engine path can carry (``hybrid.engine_path_possible``
    on the arrays) are those below one end speed, so the check may skip the others; it says so
    for most brackets a refining pass meets (one gear, the bus driving)."""
    from hesbus_cli.simulation.hybrid import candidate_rows, engine_path_possible
    graph = request.getfixturevalue(name)
    ep, mp, lumped, tables, twin = _candidate_twin(graph)
    gears = len(ep.gearbox.ratios)
    rng = np.random.default_rng(11)
    said = 0
    for _ in range(400):
        v0 = float(rng.uniform(0.5, 22))
        dt = float(rng.choice([1.0, 2.0]))
        grade = float(rng.uniform(-0.05, 0.08))
        gear_before = int(rng.integers(0, gears))
        lo = v0 + float(rng.uniform(-0.5, 2.5))
        cand = np.linspace(max(lo, 0.0), max(lo, 0.0) + float(rng.uniform(0.001, 0.4)), 48)
        judge = twin.judge_at(v0, dt, grade, gear_before)
        c = cand.tolist()
        if not twin.falls(judge(c[0]), judge(c[-1]), dt, 0.5 * (c[-1] - c[0]) / 47):
            continue
        said += 1
        rows = candidate_rows(graph, ep, mp, lumped, v0, cand, dt, grade, gear_before, tables)
        possible = engine_path_possible(rows["t_wheel"], rows["cap_e"])
        last = int(np.flatnonzero(possible)[-1]) if possible.any() else -1
        assert possible[:last + 1].all() and not possible[last + 1:].any()
    assert said > 200


def test_full_load_slope_bounds():
    """``max_torque_slope`` bounds the full load's slope from above over the range asked,
    for the Willans engines, their scaled ratings and a tabulated curve."""
    from hesbus_cli.components.engine import MapEngineModel, ScaledEngineModel
    from hesbus_cli.loader.vehicle_files import load_vehicle
    models = [load_vehicle(n).engine_path.source.model for n in ("hev", "hhv", "tv")]
    models += [m.base for m in models if isinstance(m, ScaledEngineModel)]
    models.append(MapEngineModel("m", [600, 2400], [0, 1000], [[1, 1], [2, 2]], [600, 1000, 1400, 1800, 2400],
                                 [500, 900, 1000, 950, 700], [-50, -60, -70, -80, -100], 42.6e6, 835.0))
    rng = np.random.default_rng(2)
    for model in models:
        w_all = np.linspace(model.speed_min * 0.8, model.speed_max * 1.05, 4001)
        t_all = model.max_torque(w_all)
        for _ in range(200):
            a, b = sorted(rng.uniform(w_all[0], w_all[-1], 2).tolist())
            bound = model.max_torque_slope(a, b)
            inside = (w_all >= a) & (w_all <= b)
            if inside.sum() < 2:
                continue
            slopes = np.diff(t_all[inside]) / np.diff(w_all[inside])
            assert slopes.max() <= bound + 1e-9 * abs(bound) + 1e-9, (model.name, a, b)


def test_crank_energy_twins(hesv):
    """``starts.crank_energy_array`` and ``electric_crank_energy_array`` (the HESV's step model
    cranks every candidate speed at once) give the scalar functions' numbers to the bit, from
    rest and from a dragged engine's speed, with the crank torque within and beyond the M/G's
    envelope (short intervals)."""
    from hesbus_cli.simulation.starts import crank_energy_array, electric_crank_energy_array
    eng = hesv.engine_component()
    mg = next(c for c in hesv.components.values() if c.__class__.__name__ == "ElectricMachine")
    j = hesv.shaft_inertia.get(eng.shaft, 0.0)
    rng = np.random.default_rng(12)
    w = np.concatenate([[0.0, eng.idle_speed, eng.speed_max], rng.uniform(0.0, eng.speed_max, 200)])
    for w_before in (0.0, 80.0):
        for dt in (1.0, 0.05, 0.004):
            e = crank_energy_array(j, w, w_before)
            got = electric_crank_energy_array(mg, w, e, dt)
            for k, x in enumerate(w.tolist()):
                e_k = crank_energy(j, x, w_before)
                assert e[k] == e_k
                assert got[k] == electric_crank_energy(mg, x, e_k, dt), (x, w_before, dt)


def _bits(a) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def test_accumulator_interval_twins_are_its_rows_bit_for_bit(ccbc):
    """``ParallelStepModel.traction_interval_from`` (one interval of the ECMS's table, its
    terms as floats, ``HydraulicDrive.limits_of_interval`` and ``apply_interval_from``) gives,
    to the bit (signed zeros too), the row ``traction_from`` gives that interval: every
    traction interval of the CCBC from the accumulator full, empty, at its fill limit, a
    hair inside them and at random pressures, with 0, 1 and 2 mean-pressure corrections."""
    from hesbus_cli.loader.strategy_files import with_strategy
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation.hybrid import trace_intervals

    graph = with_strategy(load_vehicle("hhv"), "ecms")
    strategy = graph.strategy.prepare(ccbc)
    rows = strategy.table.rows
    model, _ = trace_intervals(graph, ccbc, strategy)
    drive, acc = model.drive, model.drive.acc
    rng = np.random.default_rng(11)
    edges = [acc.gas_volume_max, acc.gas_volume_min, drive.v_fill_min, acc.gas_volume_max * (1 - 1e-13),
             drive.v_fill_min * (1 + 1e-13)]
    for r in range(0, len(rows["interval"]), 2):
        for v in edges + [acc.gas_volume(p) for p in rng.uniform(100e5, 340e5, 2)]:
            terms = rows["interval"][r][10]
            assert drive.limits_of_interval(terms, v) == tuple(
                float(np.asarray(x).reshape(-1)[0]) if np.ndim(x) else float(x)
                for x in drive.limits_from(rows["w"][r:r + 1], v, tuple(x[r:r + 1] for x in rows["terms"])))
            for corrections in (0, 1, 2):
                want = model.traction_from(v, rows, r, r + 1, corrections=corrections)
                got = model.traction_interval_from(v, rows, r, corrections=corrections)
                for a, b in zip(want, got):
                    assert a.dtype == b.dtype and _bits(a[0]) == _bits(b), (r, v, corrections)


def test_pump_motor_float_and_motoring_twins(hhv):
    """``PumpMotor.speed_terms`` (floats) is ``speed_terms_array``; ``motoring_at_most`` is
    ``torque_limits_array``'s motoring torque within the one asked, and ``operate_array``'s
    flow at it wherever the unit motors."""
    pm = _drive(hhv).pm
    rng = np.random.default_rng(4)
    for w in [0.0, 1e-10, pm.max_speed, pm.max_speed * 1.01] + rng.uniform(0, pm.max_speed, 50).tolist():
        assert pm.speed_terms(w) == tuple(float(x) for x in pm.speed_terms_array(w))
        dp = rng.uniform(-10e5, 330e5, 40)
        for asked in (0.0, float(rng.uniform(1.0, 700.0))):
            t_mot, _ = pm.torque_limits_array(w, dp)
            t_want = np.minimum(asked, t_mot)
            _, q = pm.operate_array(w, t_want, dp)
            t, q_got = pm.motoring_at_most(w, dp, asked)
            motors = t_want > 0
            assert _bits(t) == _bits(t_want) and _bits(q_got[motors]) == _bits(q[motors])


def test_the_hesv_step_models_pump_motor_from_one_gas_volume(hesv):
    """``PlanetaryStepModel._pump_motor_from`` (the P/M's candidates of one ECMS step: one
    interval in floats where every working candidate turns it at one speed) gives
    ``HydraulicDrive.apply_from``'s numbers to the bit, idle candidates (no torque, at any
    speed) leaving the gas as it is; candidates at two speeds go to ``apply_from`` itself."""
    from hesbus_cli.simulation.planetary_step import PlanetaryStepModel
    model = PlanetaryStepModel(hesv, hesv.strategy)
    hyd, acc = model.hyd, model.acc
    rng = np.random.default_rng(5)
    for trial in range(80):
        v = acc.gas_volume(rng.uniform(126e5, 329e5))
        w = rng.uniform(1.0, 300.0)
        dt = float(rng.choice([0.5, 1.0, 2.0]))
        lo, hi = hyd.torque_range_array(w, v)
        t = np.concatenate([np.linspace(float(lo), float(hi), 9), rng.uniform(-400.0, 400.0, 3), [0.0, 0.0]])
        w_pm = np.full(len(t), w)
        w_pm[-2:] = (0.0, 1.7 * w)                 # idle candidates: another role's speed, or none
        if trial % 7 == 0:
            w_pm[0] = 0.5 * w                      # two working speeds
        got = model._pump_motor_from(w_pm, t, v, dt)
        want = hyd.apply_from(w_pm, t, v, dt)
        for a, b in zip(got, want):
            assert np.array_equal(a, np.broadcast_to(b, a.shape)), trial
