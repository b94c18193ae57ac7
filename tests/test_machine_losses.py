"""The electric machine's loss model (maps/machine_ac187_losses.yaml): physical
everywhere, scaled like its rating, closed forms that invert it; and, against
the reference map it was fitted to (../shared/data, skipped where absent), the
fit errors the file states, the HEV's low-speed generating point and its CCBC
fuel with the reference map by path."""

import math
import re

import numpy as np
import pytest
import yaml

from conftest import ROOT, reference_file
from hesbus_cli.analyses.fuel import summary
from hesbus_cli.components.electric import MachineLossModel
from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.loader.machine_files import read_machine_map, read_machine_model
from hesbus_cli.loader.vehicle_files import read_vehicle
from hesbus_cli.simulation import run

RPM = math.pi / 30
MAP_FILE = ROOT / "maps" / "machine_ac187_losses.yaml"
STEM = "motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw"


@pytest.fixture(scope="module")
def base() -> MachineLossModel:
    return read_machine_model(MAP_FILE)


@pytest.fixture(scope="module")
def stored() -> dict:
    return yaml.safe_load(MAP_FILE.read_text())["fit"]


def _quadrants(m):
    """Speeds (rad/s) and torques of both signs over the envelope and beyond it."""
    for w in np.linspace(0.0, m.max_speed, 41):
        for f in np.linspace(-1.5, 1.5, 31):
            yield float(w), float(f * m.max_torque)


def test_loss_is_never_negative_and_zero_at_rest(base, hev):
    for m in (base, hev.components["motor_generator"].model):
        assert min(m.loss(w, t) for w, t in _quadrants(m)) >= 0.0
        assert m.loss(0.0, 0.0) == 0.0


def test_scaling_scales_the_losses(base):
    """Speed by s_n, torque by s_t, losses by s_n s_t at corresponding points (both quadrants)."""
    scaled = base.scaled(111e3, 642.0)
    s_t = 642.0 / base.max_torque
    s_n = (111e3 / 642.0) / (base.max_power / base.max_torque)
    assert scaled.max_speed == pytest.approx(base.max_speed * s_n)
    for w, t in _quadrants(base):
        assert scaled.loss(w * s_n, t * s_t) == pytest.approx(base.loss(w, t) * s_n * s_t, rel=1e-12, abs=1e-9)


def test_torque_for_power_is_the_efficient_root_in_both_quadrants(hev):
    m = hev.components["motor_generator"].model
    for w in (5.0, 30.0, 100.0, 250.0, 600.0):
        c = m.loss(w, 0.0)
        best = m.best_regen_torque(w)
        most = -(-best * w + m.loss(w, -best))          # the most a braking torque returns
        for p in (c + 1e3, c + 30e3, c + 120e3, c, 0.5 * c, -0.2 * most, -0.7 * most, -0.999 * most):
            t = m.torque_for_power(w, p)
            assert t * w + m.loss(w, t) == pytest.approx(p, rel=1e-9, abs=1e-6), (w, p)
            # nearest zero: nothing between zero and t gives the same power
            ts = np.linspace(0.0, t, 200)[1:-1] if t != 0 else []
            assert all(abs(x * w + m.loss(w, x) - p) > 1e-9 * max(1.0, abs(p)) for x in ts)
            assert (t >= 0) == (p >= c)
        assert m.torque_for_power(w, -1.01 * most) == 0.0          # out of reach


def test_best_regen_torque_returns_the_most(hev):
    m = hev.components["motor_generator"].model
    for w in (10.0, 60.0, 200.0, 500.0):
        best = m.best_regen_torque(w)
        ts = np.linspace(0.0, 3 * best, 3001)
        returned = [-(-x * w + m.loss(w, -x)) for x in ts]
        assert ts[int(np.argmax(returned))] == pytest.approx(best, rel=2e-3)


def test_array_forms_are_the_scalar_forms(hev):
    """battery_electric.py uses the array forms: the same numbers as the per-step ones."""
    m = hev.components["motor_generator"].model
    w = np.linspace(-50.0, m.max_speed * 1.1, 97)
    t = np.linspace(-1.2, 1.2, 97) * m.max_torque
    assert m.loss_array(w, t) == pytest.approx([m.loss(a, b) for a, b in zip(w, t)], rel=1e-12)
    assert m.envelope_array(w) == pytest.approx([m.envelope(a) for a in w], rel=1e-12)
    assert m.best_regen_torque_array(w) == pytest.approx([m.best_regen_torque(a) for a in w], rel=1e-12)
    p = np.linspace(1e3, 150e3, 97)
    assert m.regen_torque_for_power_array(w, p) == pytest.approx(
        [-m.torque_for_power(a, -b) for a, b in zip(w, p)], rel=1e-12, abs=1e-12)


def test_the_former_form_is_refused_with_what_to_do(tmp_path):
    from hesbus_cli.errors import InputError
    path = tmp_path / "old.yaml"
    path.write_text((ROOT / "tests" / "bad_inputs" / "maps" / "machine_model_old_form.yaml").read_text())
    with pytest.raises(InputError, match="re-run tools/fit_machine_losses.py"):
        read_machine_model(path)


# --------------------------------------------------------------------------- against the reference map
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The reference map in hesbus's measured-map format (README "Machine models")."""
    eff_src = reference_file("maps", f"{STEM}_eff.csv")
    env_src = reference_file("maps", f"{STEM}_max_torque.csv")
    d = np.genfromtxt(eff_src, delimiter=",", names=True)
    e = np.genfromtxt(env_src, delimiter=",", names=True)
    folder = tmp_path_factory.mktemp("reference_map")
    eff, env = folder / "eff.csv", folder / "max_torque.csv"
    eff.write_text("speed_rpm,torque_nm,efficiency\n" + "".join(
        f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(d["speed_rpm"], d["torque_nm"], d["efficiency"])))
    env.write_text("speed_rpm,max_torque_nm\n" + "".join(
        f"{float(a)!r},{float(b)!r}\n" for a, b in zip(e["speed_rpm"], e["max_torque_nm"])))
    return {"eff": eff, "env": env, "grid": d, "envelope": e, "map": read_machine_map(eff, env)}


def _efficiency(m, w, t):
    p = abs(w * t)
    loss = m.loss(w, t)
    return p / (p + loss) if t > 0 else (p - loss) / p


def _stats(err):
    err = np.asarray(err)
    return {"points": len(err), "mean_abs": err.mean(), "p95_abs": np.percentile(err, 95), "max_abs": err.max()}


def _assert_stats(got, want):
    assert got["points"] == want["points"]
    for k in ("mean_abs", "p95_abs", "max_abs"):
        assert got[k] == pytest.approx(want[k], abs=0.006), k


def test_stored_fit_errors_hold_against_the_reference(base, stored, reference):
    """Every grid point at speed > 0 and |T| >= 5 % of the maximum inside the envelope,
    both quadrants (the zero-speed row and zero-torque column are placeholders):
    the errors the file states, recomputed, and within 2 points mean, 5 max."""
    d, e = reference["grid"], reference["envelope"]
    n, t, eff = d["speed_rpm"], d["torque_nm"], d["efficiency"]
    t_max = float(e["max_torque_nm"].max())
    env = np.interp(n, e["speed_rpm"], e["max_torque_nm"])
    inside = (n > 0) & (np.abs(t) >= 0.05 * t_max) & (np.abs(t) <= env * 1.001)
    err = np.array([abs(_efficiency(base, a * RPM, b) - c) * 100 if a > 0 and b != 0 else np.nan
                    for a, b, c in zip(n, t, eff)])
    _assert_stats(_stats(err[inside]), stored["efficiency_error_points_pct"])
    _assert_stats(_stats(err[inside & (t > 0)]), stored["by_quadrant"]["motoring"])
    _assert_stats(_stats(err[inside & (t < 0)]), stored["by_quadrant"]["generating"])
    outside = (n > 0) & (t != 0) & (np.abs(t) > env * 1.001)
    _assert_stats(_stats(err[outside]), stored["outside_envelope_unreachable"])
    assert stored["efficiency_error_points_pct"]["mean_abs"] <= 2.0
    assert stored["efficiency_error_points_pct"]["max_abs"] <= 5.0
    # below the first measured speed, against the map as hesbus reads it
    ref = reference["map"]
    low = [abs(_efficiency(base, f * 1500 * RPM, b) - ref.efficiency(f * 1500 * RPM, b)) * 100
           for f in (1 / 3, 2 / 3) for b in np.unique(t) if b != 0]
    _assert_stats(_stats(low), stored["low_speed"]["as_read_below_1500_rpm"])


def test_hev_low_speed_generating_point(hev, stored, reference):
    """300 rpm and -642 N*m on the HEV's scaled M/G: within 5 points of the reference map
    scaled alike (the old fit gave about 11 % there, the map about 73 %)."""
    m = hev.components["motor_generator"].model
    ref = reference["map"].scaled(111e3, 642.0)
    w, t = 300 * RPM, -642.0
    model, want = _efficiency(m, w, t), ref.efficiency(w, t)
    assert abs(model - want) <= 0.05, (model, want)
    check = stored["low_speed"]["hev_300_rpm_minus_642_nm_generating"]
    assert check["model"] == pytest.approx(model, abs=6e-5)
    assert check["reference_map"] == pytest.approx(want, abs=6e-5)


def test_hev_ccbc_fuel_against_the_reference_map(stored, reference, tmp_path):
    """The HEV on the CCBC, single pass and balanced: engine and equivalent fuel with the
    fitted model within 2 % of the same bus given the reference map by path."""
    text = (ROOT / "vehicles" / "hev.yaml").read_text()
    path = tmp_path / "hev_reference_map.yaml"
    path.write_text(re.sub(r"model: machine_ac187_losses.*",
                           f"model: {reference['eff']}\n    max_torque_csv: {reference['env']}", text, count=1))
    with_map = read_vehicle(path)
    fitted = read_vehicle(ROOT / "vehicles" / "hev.yaml")
    for case, balance in (("single_pass", False), ("balanced", True)):
        a = summary(run(fitted, load_cycle("ccbc"), balance=balance))
        b = summary(run(with_map, load_cycle("ccbc"), balance=balance))
        for key in ("fuel_kg", "equivalent_fuel_kg"):
            assert a[key] == pytest.approx(b[key], rel=0.02), (case, key)
        want = stored["hev_ccbc_kg"][case]
        assert want["model"] == pytest.approx([a["fuel_kg"], a["equivalent_fuel_kg"]], abs=6e-5)
        assert want["reference_map"] == pytest.approx([b["fuel_kg"], b["equivalent_fuel_kg"]], abs=6e-5)



@pytest.mark.parametrize("machine", ["fitted_model", "reference_map"])
def test_bev_regeneration_within_the_charge_current(machine, reference, tmp_path):
    """A battery-electric bus whose battery takes less charge current than the machine
    could return (0.15 C here, about 75 A): regeneration stops at the battery's limit,
    with the fitted loss model and with a measured map given by path alike, and the
    friction brake takes the rest."""
    text = (ROOT / "vehicles" / "bev.yaml").read_text()
    text = re.sub(r"max_c_rate: \S+", "max_c_rate: 0.15", text, count=1)
    if machine == "reference_map":
        text = re.sub(r"model: machine_ac187_losses.*",
                      f"model: {reference['eff']}\n    max_torque_csv: {reference['env']}", text, count=1)
    path = tmp_path / f"bev_{machine}.yaml"
    path.write_text(text)
    g = read_vehicle(path)
    r = run(g, load_cycle("ccbc"))
    bat = g.storages[g.primary.source.storage]
    current = r.rec["i"]
    assert current.min() >= -bat.max_current * (1 + 1e-6)
    # the limit binds: the machine returns all the battery can take in some intervals
    assert current.min() <= -bat.max_current * (1 - 1e-6)
    assert (r.rec["t_brake"] < 0).any()
