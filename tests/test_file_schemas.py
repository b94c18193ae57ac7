"""JSON Schemas of the file kinds (`hesbus schema`) and starting vehicle files (`hesbus new`).

The shipped schemas are the export (they cannot drift), every bundled file names
its kind's shipped schema and validates against it with the ``jsonschema``
library, and every kind of `hesbus new` file passes `hesbus check`.
"""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from hesbus_cli import bundled
from hesbus_cli.errors import InputError
from hesbus_cli.io.yaml_source import load_yaml
from hesbus_cli.loader import file_schemas
from hesbus_cli.loader.templates import TEMPLATES

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = [(kind, folder, p) for kind, (_, folder) in file_schemas.KINDS.items() if folder
           for p in sorted(bundled.folder(folder).glob("*.yaml"))]


def _validator(kind):
    schema = json.loads((bundled.folder("schemas") / file_schemas.file_name(kind)).read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("kind", list(file_schemas.KINDS))
def test_shipped_schema_is_the_export(kind):
    shipped = bundled.folder("schemas") / file_schemas.file_name(kind)
    assert shipped.read_text(encoding="utf-8") == file_schemas.schema_text(kind), \
        f"{shipped} differs from the models: run tools/export_schemas.py"


def test_schemas_folder_holds_the_kinds_and_ships_with_the_package():
    shipped = {p.name for p in bundled.folder("schemas").glob("*.json")}
    assert shipped == {file_schemas.file_name(k) for k in file_schemas.KINDS}
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '"schemas" = "hesbus_cli/_bundled/schemas"' in pyproject
    assert '"schemas"' in pyproject.split("[tool.hatch.build.targets.sdist]")[1]


def test_every_bundled_folder_has_a_schema():
    folders = {folder for _, folder in file_schemas.KINDS.values() if folder}
    assert folders == {"vehicles", "cycles", "maps", "costs", "results", "profiles", "strategies"}


@pytest.mark.parametrize("kind,folder,path", BUNDLED, ids=[f"{f}/{p.name}" for _, f, p in BUNDLED])
def test_bundled_file_names_its_schema_and_validates(kind, folder, path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first == file_schemas.bundled_modeline(kind)
    target = (path.parent / first.split("$schema=", 1)[1]).resolve()
    assert target == (bundled.folder("schemas") / file_schemas.file_name(kind)).resolve()
    errors = [f"{list(e.absolute_path)}: {e.message}" for e in _validator(kind).iter_errors(load_yaml(path, kind).data)]
    assert not errors


def test_bundled_strategies_validate_against_the_strategy_schema():
    v = _validator("strategy")
    seen = set()
    for path in bundled.folder("vehicles").glob("*.yaml"):
        strategy = load_yaml(path, "vehicle").data.get("strategy")
        if strategy:
            seen.add(strategy["type"])
            assert not list(v.iter_errors(strategy)), path
    assert seen == {"parallel_rule_based", "synergy_rule_based", "regenerative_braking"}


@pytest.mark.parametrize("where,key,value", [
    (["components", "gearbox"], "ratio", [1.0]),                    # a misspelt component key
    (["components", "gearbox"], "type", "gear_box"),                # an unknown component type
    (["strategy"], "machine_first_below_km", 20),                   # a misspelt strategy key
    (["chassis"], "mass_kg", "15500"),                              # a number as text
])
def test_vehicle_schema_checks_components_and_strategy(where, key, value):
    data = load_yaml(bundled.folder("vehicles") / "hev.yaml", "vehicle").data
    v = _validator("vehicle")
    assert not list(v.iter_errors(data))
    node = data
    for k in where:
        node = node[k]
    node[key] = value
    assert list(v.iter_errors(data))


@pytest.mark.parametrize("kind", list(file_schemas.KINDS))
def test_schema_command_prints_the_export(cli, kind):
    r = cli("schema", kind)
    assert r.returncode == 0, r.stderr
    assert r.stdout == file_schemas.schema_text(kind)
    assert json.loads(r.stdout)["$schema"] == file_schemas.DIALECT


def test_sweep_file_validates_against_its_schema_and_loads(tmp_path):
    """Issue 14's example sweep file: valid for the exported schema and for the loader, which
    spans a range's values; a file the schema refuses the loader refuses too (exit 2 there)."""
    from hesbus_cli.io.sweep_files import load_sweep

    text = ("kind: sweep\nvehicles: [tv, hev]\ncycles: [ccbc, manhattan_bus]\nparameters:\n"
            "  chassis.mass_kg: [12000, 15500, 19000]\n"
            "  components.battery.capacity_kwh: {from: 5, to: 20, step: 5}\n"
            "design: grid\noutputs: [fuel_l_per_100km, equivalent_fuel_l_per_100km, battery_life_cycles]\n")
    path = tmp_path / "study.yaml"
    path.write_text(text)
    schema = file_schemas.json_schema("sweep")
    jsonschema.validate(yaml.safe_load(text), schema)
    spec = load_sweep(path)
    assert spec.values("components.battery.capacity_kwh") == [5.0, 10.0, 15.0, 20.0]
    assert spec.values("chassis.mass_kg") == [12000, 15500, 19000]
    bad = text.replace("step: 5", "step: -5")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(yaml.safe_load(bad), schema)
    path.write_text(bad)
    with pytest.raises(InputError, match="step"):
        load_sweep(path)
    path.write_text(text.replace("design: grid", "design: sobol"))
    with pytest.raises(InputError, match="needs samples"):
        load_sweep(path)


def test_unknown_kinds_are_refused(cli):
    r = cli("schema", "vehicles")
    assert r.returncode == 2 and "unknown file kind 'vehicles'" in r.stderr and "vehicle, cycle" in r.stderr


@pytest.mark.parametrize("kind", list(TEMPLATES))
def test_new_file_of_every_kind_passes_check(cli, tmp_path, kind):
    out = tmp_path / f"my_{kind}.yaml"
    r = cli("new", kind, "--out", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = out.read_text(encoding="utf-8")
    first = text.splitlines()[0]
    # an absolute path (yaml-language-server reads relative and absolute paths) to the shipped file
    target = Path(first.split("# yaml-language-server: $schema=", 1)[1])
    assert target.is_absolute() and target == (bundled.folder("schemas") / "vehicle.schema.json").resolve()
    assert f"hesbus new {kind}" in text
    data = load_yaml(out, "vehicle").data
    assert data["name"] == f"my_{kind}"
    assert not list(_validator("vehicle").iter_errors(data))
    r = cli("check", out, "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["vehicle"] == f"my_{kind}"


def test_new_sets_values_in_place_keeping_the_comments(cli, tmp_path):
    out = tmp_path / "bus.yaml"
    r = cli("new", "hydraulic_hybrid", "--out", out, "--set", "chassis.mass_kg=16200",
            "--set", "components.accumulator.notes=my accumulator", "--set", "name=depot_7",
            "--set", "chassis.road_load={model: rolling_and_aero, rolling_resistance_coefficient: 0.008, "
                     "drag_coefficient: 0.7, frontal_area_m2: 7.5}",
            "--schema-ref", "vehicle.schema.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = out.read_text(encoding="utf-8")
    assert text.splitlines()[0] == "# yaml-language-server: $schema=vehicle.schema.json"
    data = load_yaml(out, "vehicle").data
    assert data["chassis"]["mass_kg"] == 16200 and data["name"] == "depot_7"
    assert data["chassis"]["road_load"]["model"] == "rolling_and_aero"
    assert data["components"]["accumulator"]["notes"] == "my accumulator"
    original = (bundled.folder("vehicles") / "hhv.yaml").read_text(encoding="utf-8")
    comments = [ln.strip() for ln in original.splitlines() if ln.strip().startswith("#")][1:]
    kept = [c for c in comments if c in text]
    assert len(kept) == len(comments)
    r = cli("check", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("setting,message", [
    ("chasis.mass_kg=16000", "no key 'chasis' at the top level (closest: chassis)"),
    ("chassis.mas_kg=16000", "--set chassis.mas_kg: unknown key 'mas_kg'; did you mean 'mass_kg'?"),
    ("components.motor.max_power_kw=1", "no key 'motor' at components"),
    ("chassis.mass_kg=-5", "--set chassis.mass_kg: Input should be greater than 0"),
    ("chassis.mass_kg", "expected PATH=VALUE"),
])
def test_new_with_a_bad_set_writes_nothing(cli, tmp_path, setting, message):
    out = tmp_path / "bus.yaml"
    r = cli("new", "conventional", "--out", out, "--set", setting, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert ".tmp" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_new_refuses_an_existing_file_and_other_kinds(cli, tmp_path):
    out = tmp_path / "bus.yaml"
    out.write_text("mine\n")
    r = cli("new", "conventional", "--out", out, cwd=tmp_path)
    assert r.returncode == 2 and "--force" in r.stderr and out.read_text() == "mine\n"
    r = cli("new", "conventional", "--out", out, "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = cli("new", "trolleybus", "--out", tmp_path / "t.yaml", cwd=tmp_path)
    assert r.returncode == 2 and "unknown kind of bus 'trolleybus'" in r.stderr
    r = cli("new", "conventional", "--out", tmp_path / "t.txt", cwd=tmp_path)
    assert r.returncode == 2 and ".yaml" in r.stderr
