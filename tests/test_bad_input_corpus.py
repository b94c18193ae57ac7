"""Every file of the malformed-input corpus under tests/bad_inputs (vehicles and
cycles through ``hesbus simulate``, cost and results files through ``hesbus cost``), through the
command line: exit code 2, one message naming the file and what is wrong, no
traceback, and no output file left behind.  A file with several mistakes reports
every one (file, line, key path, what is expected) in one run."""

import json
from pathlib import Path

import pytest

CORPUS = Path(__file__).parent / "bad_inputs"
EXPECTED = json.loads((CORPUS / "EXPECTED.json").read_text())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_input_is_refused_cleanly(cli, tmp_path, name):
    path = CORPUS / name
    out = tmp_path / "run.csv"
    if name.startswith("costs_"):
        out = tmp_path / "cost"
        args = ("cost", "--costs", path, "--results", "paper_table5", "--out", out)
    elif name.startswith("results_"):
        out = tmp_path / "cost"
        args = ("cost", "--results", path, "--out", out)
    elif name.endswith(".csv"):
        args = ("simulate", "tv", "--cycle", path, "--out", out)
    else:
        args = ("simulate", path, "--cycle", "ccbc", "--out", out)
    r = cli(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and r.stdout == ""
    # a file with several mistakes names each of them (a list of what the message holds)
    for expected in ([EXPECTED[name]] if isinstance(EXPECTED[name], str) else EXPECTED[name]):
        assert expected in r.stderr, r.stderr
    assert name in r.stderr or str(path) in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_directory_instead_of_a_file(cli, tmp_path):
    for args in (("simulate", tmp_path, "--cycle", "ccbc"), ("simulate", "tv", "--cycle", tmp_path),
                 ("cost", "--costs", tmp_path), ("cost", "--results", tmp_path)):
        r = cli(*args)
        assert r.returncode == 2 and "directory" in r.stderr and "Traceback" not in r.stderr
