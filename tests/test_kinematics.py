"""The general model graph: modes solved from the constraints (Eq. 11, 14)."""

import json
from pathlib import Path

import pytest

from hesbus_cli.errors import InputError
from hesbus_cli.graph.kinematics import check
from hesbus_cli.loader.vehicle_files import load_vehicle, read_vehicle

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def hesv_modes():
    return {r.name: r for r in check(load_vehicle("hesv"))}


def test_parallel_mode_1_ratios_from_the_graph(hesv_modes):
    r = hesv_modes["parallel_1"]
    assert r.dof == 1 and r.feasible
    assert r.ratios["engine"] == pytest.approx(2.35)            # Section 5.3
    assert abs(r.ratios["motor_generator"]) == pytest.approx(2.51)
    assert r.ratios["motor_generator"] < 0                     # sun 1 turns backwards (MODEL.md)
    assert r.ratios["pump_motor"] == pytest.approx(1.0)


@pytest.mark.parametrize("mode,dof,feasible", [
    ("parallel_1_electric", 1, True), ("parallel_1", 1, True), ("parallel_2", 1, True),
    ("power_split", 2, True), ("regeneration_1", 1, True), ("regeneration_2", 1, True),
    ("parking_accumulator", 1, True), ("parking_battery", 2, False), ("parking_battery_clutch_3", 1, True),
])
def test_table1_modes(hesv_modes, mode, dof, feasible):
    assert hesv_modes[mode].dof == dof
    assert hesv_modes[mode].feasible is feasible


def test_parking_row_without_reaction_is_found(hesv_modes):
    problems = " ".join(hesv_modes["parking_battery"].problems)
    assert "engine cannot carry torque" in problems and "nothing reacts it" in problems


def test_the_second_parking_row_with_clutch_3_engaged_lets_the_engine_drive_the_mg(hesv_modes):
    """MODEL.md: with Clutch 3 engaged too, ring 2 held reacts the engine's torque; the brake
    open, the engine and the M/G keep parallel mode 1's relation without the wheels."""
    r, p1 = hesv_modes["parking_battery_clutch_3"], hesv_modes["parallel_1"]
    assert r.dof == 1 and r.feasible and not r.problems
    assert r.ratios["engine"] == pytest.approx(1.0)
    assert r.ratios["motor_generator"] == pytest.approx(p1.ratios["motor_generator"] / p1.ratios["engine"])
    assert r.ratios["motor_generator"] == pytest.approx(-2.51 / 2.35, rel=1e-3)


def test_parallel_mode_2_is_direct(hesv_modes):
    assert hesv_modes["parallel_2"].ratios == {"engine": 1.0, "motor_generator": 1.0}


def test_power_split_relations(hesv_modes):
    # MODEL.md: w_mg = 3.6 w_out - 2.6 w_e, T_mg = T_e / 2.6, T_out = (3.6 / 2.6) T_e
    r = hesv_modes["power_split"]
    assert r.free_speed == "engine"
    assert r.speed_relations["motor_generator"] == pytest.approx((3.6, -2.6))
    assert r.torque_balance["motor_generator"] == pytest.approx(1 / 2.6)
    assert r.torque_balance["output"] == pytest.approx(3.6 / 2.6)
    # the M/G generates (speed against its torque) while w_e > 3.6/2.6 w_out = 1.385 w_out
    w_out, w_e = 100.0, 150.0
    a, b = r.speed_relations["motor_generator"]
    assert (a * w_out + b * w_e) < 0


def test_second_topology_textbook_relations():
    g = read_vehicle(DATA / "prius_like.yaml")
    modes = {r.name: r for r in check(g)}
    split = modes["power_split"]
    assert split.dof == 2 and split.feasible
    k = 2.6
    # Willis: w_sun = (1 + k) w_carrier - k w_ring
    assert split.speed_relations["mg1"] == pytest.approx((-k, 1 + k))
    assert split.speed_relations["mg2"] == pytest.approx((2.636, 0.0))
    # torques: the sun reacts -T_e / (1 + k), the ring receives k / (1 + k) T_e (MG2 adds to it)
    assert split.torque_balance["mg1"] == pytest.approx(-1 / (1 + k))
    assert split.torque_balance["output"] == pytest.approx(k / (1 + k))
    ev = modes["electric"]
    assert ev.feasible and ev.dof == 2      # engine and generator spin freely


def test_chain_vehicles_in_the_same_graph():
    tv = {r.name: r for r in check(load_vehicle("tv"))}
    assert tv["gear_1"].ratios["engine"] == pytest.approx(6.765 * 7.46)
    assert tv["gear_6"].ratios["engine"] == pytest.approx(0.879 * 7.46)
    hev = {r.name: r for r in check(load_vehicle("hev"))}
    assert hev["gear_3"].ratios == pytest.approx({"engine": 2.26 * 7.46, "motor_generator": 7.46})
    assert hev["machine_alone"].feasible


def test_mode_naming_an_unknown_clutch(tmp_path):
    from hesbus_cli import bundled
    text = (bundled.folder("vehicles") / "hesv.yaml").read_text()
    path = tmp_path / "h.yaml"
    path.write_text(text.replace("engaged: [clutch_3, brake], sources_on: [motor_generator", "engaged: [clutch_4, brake], sources_on: [motor_generator", 1))
    with pytest.raises(InputError, match="'clutch_4' is not a clutch or brake") as exc:
        read_vehicle(path)
    assert exc.value.where == "modes.parallel_1_electric.engaged[0]"


def test_check_cli_json(cli):
    r = cli("check", "hesv", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["vehicle"] == "hesv"
    names = [m["name"] for m in d["modes"]]
    assert len(names) == 9          # Table 1's eight rows, and its second parking row with Clutch 3 engaged
    for m in d["modes"]:
        assert {"name", "dof", "ratios", "feasible", "problems"} <= set(m)
    assert cli("check", "hesv", "--strict").returncode == 1
    assert cli("check", "tv", "--strict").returncode == 0



# ---------------------------------------------------------------- planetary mesh losses
# By hand, with eta0 = 0.98 for both sets (the HESV file): in parallel mode 1 ring 2 is held,
# so the engine's torque on ring 1 / sun 2 goes through PG2 alone (sun in, carrier out), whose
# meshing power T_s (w_s - w_c) is (2.35 - 1) / 2.35 of the engine's power.  The M/G on sun 1
# (at -2.51) drives through PG1 and then PG2: each carries 3.51 / 2.51 of its power in the
# carrier's frame.  Locked modes (everything at ratio 1) turn no mesh.

def test_mesh_efficiency_of_parallel_mode_1_by_hand(hesv_modes):
    r = hesv_modes["parallel_1"]
    assert r.mesh_efficiency["engine"] == pytest.approx(1 - 0.02 * 1.35 / 2.35, rel=1e-9)
    assert r.mesh_efficiency["motor_generator"] == pytest.approx(1 - 2 * 0.02 * 3.51 / 2.51, rel=1e-9)
    assert r.mesh_efficiency["pump_motor"] == 1.0          # on the drive shaft: no set between


@pytest.mark.parametrize("mode", ["parallel_2", "regeneration_1"])
def test_locked_modes_lose_nothing_in_the_meshes(hesv_modes, mode):
    assert set(hesv_modes[mode].mesh_efficiency.values()) == {1.0}


def test_power_split_meshing_power_by_hand(hesv_modes):
    """The engine on ring 1, the M/G on sun 1, the carrier on the drive shaft: PG1's
    sun torque is -T_e / 2.6 and its sun turns at 3.6 w_d - 2.6 w_e, so the set carries
    T_e (w_e - w_d); PG2 turns unloaded (ring 2 free)."""
    r = hesv_modes["power_split"]
    loss, c_d, c_e = r.split_mesh_power["pg1"]
    assert (loss, c_d, c_e) == (pytest.approx(0.02), pytest.approx(-1.0), pytest.approx(1.0))
    assert r.split_mesh_power["pg2"][1:] == (pytest.approx(0.0, abs=1e-9), pytest.approx(0.0, abs=1e-9))
    # all the engine's power through the meshes with the bus standing: 2 % of it lost
    assert r.split_mesh_loss(500.0, 0.0, 150.0) == pytest.approx(0.02 * 500 * 150)


def test_lossless_sets_when_declared(tmp_path):
    src = (Path(__file__).parents[1] / "vehicles" / "hesv.yaml").read_text()
    lossless = src.replace("mesh_efficiency: 0.98", "mesh_efficiency: 1.0")
    assert lossless != src
    p = tmp_path / "hesv_lossless.yaml"
    p.write_text(lossless)
    modes = {r.name: r for r in check(read_vehicle(p))}
    assert set(modes["parallel_1"].mesh_efficiency.values()) == {1.0}
    assert modes["power_split"].split_mesh_loss(500.0, 0.0, 150.0) == 0.0


def test_mesh_efficiency_above_one_refused(tmp_path):
    src = (Path(__file__).parents[1] / "vehicles" / "hesv.yaml").read_text()
    p = tmp_path / "hesv_bad.yaml"
    p.write_text(src.replace("mesh_efficiency: 0.98              # assumption: as pg1",
                             "mesh_efficiency: 1.2"))
    with pytest.raises(InputError) as e:
        read_vehicle(p)
    assert "mesh_efficiency" in str(e.value)
