"""One simulation core (issue 10): Eq. (13) written once (``quasi_static.wheel_demand``)
and one energy audit (``audit.energy_audit``) for every bus."""

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run
from hesbus_cli.simulation.quasi_static import wheel_demand
from hesbus_cli.units import J_PER_KWH

BUSES = ("tv", "hev", "hhv", "hesv", "bev")
# what every bus's audit reports, and what a bus with an engine adds
COMMON = {"accessories", "driveline_inertia", "friction_brake", "road_load", "potential_energy", "kinetic_energy"}
ENGINE = {"engine_loss", "engine_start"}


@pytest.fixture(scope="module")
def runs(ccbc):
    return {bus: run(load_vehicle(bus), ccbc, balance=False) for bus in BUSES}


@pytest.mark.parametrize("bus", BUSES)
def test_one_audit_the_same_terms_and_vehicle_side_for_every_bus(runs, bus):
    r = runs[bus]
    a = r.audit
    has_engine = r.fuel_properties is not None
    assert COMMON <= set(a.terms_kwh)
    assert (ENGINE <= set(a.terms_kwh)) == has_engine
    assert abs(a.residual_fraction) < 1e-9
    s, g = r.series, r.graph
    ch = g.chassis
    dt = s["dt"]
    # the vehicle side from the achieved trace, whatever the powertrain
    assert a.terms_kwh["road_load"] * J_PER_KWH == pytest.approx(float(np.sum(s["f_road"] * s["vm"] * dt)))
    v = r.achieved_speed
    m_kin = ch.mass_kg + g.shaft_inertia.get(g.wheel_shaft, 0.0) / g.wheels.radius_m ** 2
    assert a.terms_kwh["kinetic_energy"] * J_PER_KWH == pytest.approx(0.5 * m_kin * (v[-1] ** 2 - v[0] ** 2),
                                                                      abs=1e-6)
    if has_engine:
        assert a.fuel_energy_kwh == pytest.approx(r.fuel_kg * r.fuel_properties[0] / J_PER_KWH, rel=1e-12)


def test_hesv_wheel_torque_is_eq13_of_the_achieved_trace():
    """The HESV's per-interval demand is ``wheel_demand`` (with its final-drive input shaft
    lumped with the wheels) of the speeds it achieved, bit for bit, on a cycle where the
    forward check corrects it (windows of demand ahead of the loop)."""
    r = run(load_vehicle("hesv"), load_cycle("manhattan_bus"), balance=False)
    assert r.corrected_steps > 0
    g = r.graph
    fd = next(c for c in g.components.values() if getattr(c, "output", None) == g.wheel_shaft)
    v = r.achieved_speed
    d = wheel_demand(g, v[:-1], v[1:], r.dt, r.series["grade"], g.shaft_inertia.get(fd.input, 0.0) * fd.ratio ** 2)
    for key in ("vm", "t_wheel", "f_road", "f_grade"):
        assert np.array_equal(r.series[key], d[key]), key
