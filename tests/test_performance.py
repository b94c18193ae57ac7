"""Table 3 checks for the TV, and their physics."""

import dataclasses

import pytest

from hesbus_cli.analyses.performance import acceleration, max_grade, performance, top_speed

PAPER = {"accel_0_40_s": 8.03, "max_grade_15kmh_pct": 24.48, "top_speed_kmh": 96.69}


@pytest.fixture(scope="module")
def perf(tv):
    return performance(tv)


def test_top_speed_within_one_percent_of_paper(perf):
    assert perf.top_speed_kmh == pytest.approx(PAPER["top_speed_kmh"], rel=0.01)
    assert perf.top_speed_gear == 6


def test_max_grade_near_paper(perf):
    # Full-load torque of the scaled Cat model through 2nd gear at 2208 rpm.
    assert perf.max_grade_15kmh_pct == pytest.approx(PAPER["max_grade_15kmh_pct"], rel=0.03)
    assert perf.max_grade_gear == 2


def test_acceleration_value_and_its_parts(tv, perf):
    # hesbus includes 0.6 s AMT shifts, the Eq. (2) torque lag and the engine
    # inertia in low gears; without them it is close to the paper's 8.03 s.
    assert 11.0 < perf.accel_0_40_s < 13.5
    gb = tv.primary.gearbox
    no_shift = dataclasses.replace(tv, paths={"engine": dataclasses.replace(
        tv.primary, elements=[tv.primary.elements[0], dataclasses.replace(gb, shift_time_s=0.0),
                              tv.primary.elements[2]])})
    t_no_shift, _ = acceleration(no_shift)
    assert t_no_shift < perf.accel_0_40_s - 1.5
    ideal = dataclasses.replace(no_shift, chassis=dataclasses.replace(tv.chassis, rotating_mass_factor=1.0))
    t_ideal, _ = acceleration(ideal)
    assert t_ideal < t_no_shift
    assert t_ideal == pytest.approx(PAPER["accel_0_40_s"], rel=0.15)


def test_heavier_bus_is_slower_and_climbs_less(tv, perf):
    heavy = dataclasses.replace(tv, chassis=dataclasses.replace(tv.chassis, mass_kg=18000.0))
    assert acceleration(heavy)[0] > perf.accel_0_40_s
    assert max_grade(heavy)[0] < perf.max_grade_15kmh_pct
    assert top_speed(heavy)[0] <= perf.top_speed_kmh


def test_accel_trace_respects_limits(tv, perf):
    tr = perf.accel_trace
    eng = tv.primary.source
    assert max(tr["engine_speed_rpm"]) <= eng.speed_max * 30 / 3.141592653589793 + 1e-6
    assert tr["gear"][0] == 1 and max(tr["gear"]) == 4
    assert all(b >= a - 1e-6 for a, b in zip(tr["time_s"], tr["time_s"][1:]))


def test_clutch_slip_without_its_friction_radius_is_refused(tmp_path):
    """Eq. (12)'s z mu A p is a force; the file must say where it acts (the mean friction
    radius) before it is a torque: refused at load, naming the field."""
    from hesbus_cli import bundled
    from hesbus_cli.errors import InputError
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "tv.yaml").read_text()
    path = tmp_path / "tv_slip.yaml"
    path.write_text(text.replace("    output: gearbox_input\n", "    output: gearbox_input\n    slip: {plates: 2, "
                                 "friction_coefficient: 0.3, effective_area_m2: 0.05, engagement_pressure_pa: 2.0e5}\n", 1))
    with pytest.raises(InputError, match="mean_friction_radius_m"):
        read_vehicle(path)


def test_clutch_slip_torque_eq12_limits_the_launch(tv, tmp_path):
    from hesbus_cli import bundled
    from hesbus_cli.loader.vehicle_files import read_vehicle
    text = (bundled.folder("vehicles") / "tv.yaml").read_text()
    path = tmp_path / "tv_slip.yaml"
    path.write_text(text.replace("    output: gearbox_input\n", "    output: gearbox_input\n    slip: {plates: 2, "
                                 "friction_coefficient: 0.3, effective_area_m2: 0.05, engagement_pressure_pa: 2.0e5, "
                                 "mean_friction_radius_m: 0.16}\n", 1))
    clutch = read_vehicle(path).primary.elements[0]
    assert clutch.slip_torque == pytest.approx(2 * 0.3 * 0.05 * 2e5 * 0.16)   # Eq. (12): z mu A p r_m
    path_ = tv.primary
    very_weak = dataclasses.replace(path_.elements[0], slip_torque=150.0)
    g = dataclasses.replace(tv, paths={"engine": dataclasses.replace(path_, elements=[very_weak] + path_.elements[1:])})
    assert acceleration(g)[0] > acceleration(tv)[0]
