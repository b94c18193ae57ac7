"""The HESV's optimising strategy (issue 12): its array step model holds the run's physics,
its ECMS sustains both storages.

- ``PlanetaryStepModel.traction``, given the control the rule-based strategy chose in
  each traction interval of its CCBC run (the mode, the machines' drive-shaft shares or
  the split's engine speed, read back from the run's record), gives the run's fuel rate,
  SOC and gas volume after the interval, and calls it feasible;
"""

from __future__ import annotations

import numpy as np
import pytest

from hesbus_cli.io.cycle_files import Cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run
from hesbus_cli.simulation.planetary_step import ROLES, PlanetaryStepModel, controls

from conftest import run_cli


@pytest.fixture(scope="module")
def hesv():
    return load_vehicle("hesv")


@pytest.fixture(scope="module")
def ccbc():
    from hesbus_cli.api import load_cycle
    return load_cycle("ccbc")


def _drive_share(model, j, src, w_shaft, t_shaft, eta, w_d):
    """The drive-shaft torque a machine's recorded shaft power stands for in mode j."""
    ratio = model.ratio[src][j]
    if not ratio or w_d <= 0:
        return 0.0
    p_shaft = t_shaft * w_shaft
    p_member = p_shaft * eta if p_shaft > 0 else p_shaft / eta
    mesh = model.mesh[src][j]
    return (p_member * mesh if p_member > 0 else p_member / mesh) / w_d


def test_step_model_holds_the_runs_step_for_the_rule_based_choice(hesv, ccbc):
    r = run(hesv, ccbc, balance=False)
    model = PlanetaryStepModel(hesv, r.strategy)
    role_of = {model.reports[x].name: x for x in ROLES}
    rec, accel = r.rec, r.series["accel"]
    checked = set()
    for k in range(len(rec["vm"])):
        role = role_of.get(r.modes[k])
        if rec["vm"][k] <= 0 or rec["t_drive_src"][k] <= 0 or rec["t_brake"][k] < 0 or role is None:
            continue
        j = ROLES.index(role)
        dem = (rec["vm"][k], accel[k], rec["t_wheel"][k])
        w_d = model.drive_shaft(dem)[0]
        if role == "power_split":
            c = controls(role, engine_speed=rec["w_e"][k])
        else:
            w_mg = rec["w_mg"][k]
            c = controls(role, _drive_share(model, j, "pump_motor", rec["w_pm"][k], rec["t_pm"][k], model.eta_pm, w_d),
                         _drive_share(model, j, "motor_generator", abs(w_mg), rec["t_mg"][k] * (1 if w_mg >= 0 else -1),
                                      model.eta_mg, w_d))
        out = model.traction(c, dem, r.soc[k], r.gas_volume[k], r.dt[k], k == 0 or rec["engine_on"][k - 1] > 0,
                             rec["w_e"][k - 1] if k else 0.0, k > 0 and r.modes[k - 1] == r.modes[k])
        assert out["ok"][0], (k, role)
        assert out["fuel_rate"][0] == pytest.approx(rec["fuel_rate"][k], rel=1e-9, abs=1e-12), (k, role)
        assert out["soc"][0] == pytest.approx(r.soc[k + 1], rel=0, abs=1e-12), (k, role)
        assert out["gas_volume"][0] == pytest.approx(r.gas_volume[k + 1], rel=1e-12), (k, role)
        checked.add(role)
        if out["starting"][0]:
            checked.add("start")
    # every traction role and an engine start were met
    assert checked >= {"electric", "electric_with_engine", "direct", "power_split", "start"}, checked
