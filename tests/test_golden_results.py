"""Every bundled bus on every bundled cycle gives the results recorded in
tests/data/golden_results.json (tools/record_golden_results.py) within 1e-9
relative: refactorings and optimisations change no result."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests" / "data" / "golden_results.json").read_text())


@pytest.fixture(scope="module")
def current():
    sys.path.insert(0, str(ROOT / "tools"))
    from record_golden_results import golden
    return golden()


def test_same_cases(current):
    assert sorted(current) == sorted(GOLDEN)


@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_result_unchanged(current, case):
    want, got = GOLDEN[case], current[case]
    assert sorted(got) == sorted(want)
    for key, value in want.items():
        if isinstance(value, (int, float)) and value is not None:
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (case, key)
        else:
            assert got[key] == value, (case, key)
