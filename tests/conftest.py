"""Shared fixtures.  Reference data lives in ../shared/data beside the checkout
(CI copies it there); tests that need it skip, saying why, where it is absent."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Property tests (tests/test_invariants.py): a fixed, repeatable sample in CI; set
# HESBUS_HYPOTHESIS=hunt to search many more random buses and cycles.
settings.register_profile("ci", max_examples=25, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow], database=None)
settings.register_profile("hunt", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.load_profile(os.environ.get("HESBUS_HYPOTHESIS", "ci"))

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(os.environ.get("HESBUS_REFERENCE_DATA", ROOT.parent / "shared" / "data"))


def reference_file(*parts) -> Path:
    path = REFERENCE.joinpath(*parts)
    if not path.is_file():
        pytest.skip(f"reference data not found: {path} (set HESBUS_REFERENCE_DATA or place "
                    "the shared/ folder beside the checkout)")
    return path


@pytest.fixture(scope="session")
def tv():
    from hesbus_cli.loader.vehicle_files import load_vehicle
    return load_vehicle("tv")


@pytest.fixture(scope="session")
def hev():
    from hesbus_cli.loader.vehicle_files import load_vehicle
    return load_vehicle("hev")


@pytest.fixture(scope="session")
def hhv():
    from hesbus_cli.loader.vehicle_files import load_vehicle
    return load_vehicle("hhv")


@pytest.fixture(scope="session")
def hesv():
    from hesbus_cli.loader.vehicle_files import load_vehicle
    return load_vehicle("hesv")


@pytest.fixture(scope="session")
def ccbc():
    from hesbus_cli.io.cycle_files import load_cycle
    return load_cycle("ccbc")


def fuel_difference(fwd: dict, back: dict) -> float:
    """A forward run's (equivalent) fuel against a backward run's, as a fraction: + burns more."""
    return fwd["equivalent_fuel_l_per_100km"] / back["equivalent_fuel_l_per_100km"] - 1.0


def run_arrays(result) -> dict:
    """Every per-step array of a run (speeds, the steps' record, the machine's, the storage level)."""
    import numpy as np
    out = {"achieved_speed": result.achieved_speed}
    for key, value in result.steps.data.items():
        for j, a in enumerate(value if isinstance(value, list) else [value]):
            out[f"{key}[{j}]"] = np.asarray(a)
    for key, value in (getattr(result, "machine", None) or {}).items():
        out[f"machine.{key}"] = np.asarray(value)
    if result.storages:
        out["level"] = result.level
    return out


def assert_same_run(expected, got, corrections_above: int = 10):
    """Two runs the same bit for bit (their corrections, modes and every array), where the
    forward check corrected more than ``corrections_above`` times."""
    import numpy as np
    assert expected.corrected_steps > corrections_above
    assert got.corrected_steps == expected.corrected_steps
    assert got.modes == expected.modes
    want, have = run_arrays(expected), run_arrays(got)
    assert sorted(have) == sorted(want)
    for key in want:
        assert np.array_equal(have[key], want[key], equal_nan=True), key


def run_cli(*args, cwd=None, timeout=120):
    """Run the installed command line as a user would."""
    return subprocess.run([sys.executable, "-m", "hesbus_cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="session")
def measure_tool():
    """tools/measure_cycle_region.py as a module (it recomputes the figures the map files hold)."""
    sys.path.insert(0, str(ROOT / "tools"))
    import measure_cycle_region
    return measure_cycle_region


def stored_fit(name: str) -> dict:
    """The ``fit:`` section of a bundled map model file."""
    from hesbus_cli import bundled
    from hesbus_cli.io.yaml_source import load_yaml
    return load_yaml(bundled.folder("maps") / f"{name}.yaml", "map model").data["fit"]
