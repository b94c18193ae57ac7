"""Hand-derived figures of MODEL.md and the paper's tables."""

import math

import numpy as np
import pytest

from hesbus_cli.analyses.performance import performance


def test_psi_and_road_load_power(tv):
    ch = tv.chassis
    v60 = 60 / 3.6
    psi = ch.road_force(v60) / (ch.mass_kg * ch.gravity_m_per_s2)
    assert psi == pytest.approx(0.02014, abs=5e-6)
    assert ch.road_force(v60) * v60 / 1000 == pytest.approx(51.0, abs=0.05)
    v = 96.69 / 3.6
    assert ch.road_force(v) * v / 1000 == pytest.approx(122.9, abs=0.05)


def test_top_speed_is_engine_speed_limit(tv):
    # 3300 rpm in sixth gear (0.879 x 7.46), r = 0.51 m -> 96.76 km/h (MODEL.md)
    expected = 3300 * math.pi / 30 / (0.879 * 7.46) * 0.51 * 3.6
    assert expected == pytest.approx(96.76, abs=0.005)
    p = performance(tv)
    assert p.top_speed_kmh == pytest.approx(expected, rel=1e-4)
    assert p.top_speed_limited_by == "engine speed"
    assert p.top_speed_kmh == pytest.approx(96.69, rel=0.01)   # paper Table 3, within 1 %


def test_table4_upshifts_at_2500_rpm(tv):
    gb = tv.primary.gearbox
    r = tv.wheels.radius_m
    fd = 7.46
    for g, v_up in enumerate(gb.upshift_mps):
        rpm = v_up / r * gb.ratios[g] * fd * 30 / math.pi
        assert 2490 <= rpm <= 2505, (g, rpm)
    for g, v_dn in enumerate(gb.downshift_mps):
        rpm_before = v_dn / r * gb.ratios[g + 1] * fd * 30 / math.pi
        assert 1150 <= rpm_before <= 1250


def test_shift_schedule_hysteresis(tv):
    gb = tv.primary.gearbox
    kmh = np.array([0, 9.0, 9.6, 9.0, 8.2, 8.0, 17.1, 14.0, 13.6, 70, 36, 35])
    gears = gb.schedule(kmh / 3.6) + 1
    assert gears.tolist() == [1, 1, 2, 2, 2, 1, 3, 3, 2, 6, 6, 5]


def test_engine_scaled_to_table2(tv):
    eng = tv.primary.source
    p, w = eng.model.rated_power()
    assert p == pytest.approx(199e3, rel=1e-6)
    assert eng.speed_max * 30 / math.pi == pytest.approx(3300)
