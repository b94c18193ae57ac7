"""Bundled cycle descriptions against their reference traces."""

import csv

import numpy as np
import pytest

from conftest import reference_file
from hesbus_cli import bundled
from hesbus_cli.analyses.cycles import cycle_stats, simplify
from hesbus_cli.io.cycle_files import load_cycle, read_cycle_csv
from hesbus_cli.io.yaml_source import load_yaml

REQUIRED = {"ccbc", "manhattan_bus", "orange_county_bus", "cbd_bus_sae_j1376"}


def test_required_cycles_are_bundled():
    assert REQUIRED <= set(bundled.names("cycles"))


def _reference_of(name):
    doc = load_yaml(bundled.resolve("cycles", name, what="cycle"), "cycle")
    return doc.data, reference_file("cycles", doc.data["reference"]["file"])


@pytest.mark.parametrize("name", bundled.names("cycles"))
def test_bundled_cycle_within_tolerance_of_reference(name):
    data, ref_path = _reference_of(name)
    ref = read_cycle_csv(ref_path)
    tol = data["tolerance_kmh"]
    assert tol <= 0.5
    knots = np.array([k[:2] for k in data["knots_time_s_speed_kmh"]])
    at_ref = np.interp(ref.time_s, knots[:, 0], knots[:, 1])
    assert np.max(np.abs(at_ref - ref.speed_kmh)) <= tol + 1e-9
    c = load_cycle(name)
    assert c.distance_m == pytest.approx(ref.distance_m, rel=0.003)
    st = cycle_stats(ref)
    assert data["reference"]["distance_km"] == pytest.approx(st["distance_km"], abs=1e-4)
    assert data["reference"]["positive_kinetic_energy_m_per_s2"] == pytest.approx(
        st["positive_kinetic_energy_m_per_s2"], abs=1e-4)


def _index():
    path = reference_file("cycles", "INDEX.csv")
    with open(path) as fh:
        return {row["cycle"]: row for row in csv.DictReader(fh)}


@pytest.mark.parametrize("name", bundled.names("cycles"))
def test_cycle_statistics_against_index(name):
    idx = _index()
    data, _ = _reference_of(name)
    row = idx[data["reference"]["file"].removesuffix(".csv")]
    st = cycle_stats(load_cycle(name))
    assert st["duration_s"] == pytest.approx(float(row["duration_s"]), abs=1e-6)
    assert st["distance_km"] == pytest.approx(float(row["distance_km"]), rel=0.003)
    assert st["max_speed_kmh"] == pytest.approx(float(row["max_speed_kmh"]), abs=0.5)
    assert st["stops"] == int(row["stops"])
    assert st["idle_fraction"] == pytest.approx(float(row["idle_fraction"]), abs=0.01)


def test_ccbc_figures():
    st = cycle_stats(load_cycle("ccbc"))
    assert st["samples"] == 1314 and st["duration_s"] == 1313
    assert st["stops"] == 14
    assert st["max_speed_kmh"] == pytest.approx(60.0)
    assert st["distance_km"] == pytest.approx(5.8976, rel=0.003)


def test_simplify_keeps_tolerance_and_stops():
    t = np.arange(0, 200.0)
    v = np.where((t > 20) & (t < 180), 30 + 5 * np.sin(t / 7), 0.0)
    idx = simplify(t, v, 0.5)
    approx = np.interp(t, t[idx], v[idx])
    assert np.max(np.abs(approx - v)) <= 0.5
    assert np.all((approx <= 0.01) == (v <= 0.01))
    assert len(idx) < len(t) / 2
