"""Figures (hesbus_cli.figures.plots) and the engine working-point distribution
(hesbus_cli.analyses.engine_operation) on the four bundled buses over the CCBC."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.image import imread

from hesbus_cli.analyses.engine_operation import (
    band_labels,
    bsfc_band_shares,
    bsfc_band_times,
    series_band_shares,
)
from hesbus_cli.analyses.fuel import time_series
from hesbus_cli.errors import InputError
from hesbus_cli.figures import plots
from hesbus_cli.io.cycle_files import load_cycle
from hesbus_cli.loader.vehicle_files import load_vehicle
from hesbus_cli.simulation import run

BUSES = ("tv", "hhv", "hev", "hesv")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def ccbc():
    cycle = load_cycle("ccbc")
    runs, engines = {}, {}
    for name in BUSES:
        g = load_vehicle(name)
        runs[name] = time_series(run(g, cycle))
        engines[name] = next(c for c in g.components.values() if c.__class__.__name__ == "Engine")
    return runs, engines


@pytest.fixture(scope="module")
def shares(ccbc):
    runs, _ = ccbc
    return {n: series_band_shares(s) for n, s in runs.items()}


def assert_good_png(path):
    assert path.is_file()
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    rgb = img[..., :3].astype(float)
    assert rgb.std() > 0.05
    background = rgb[0, 0]
    differs = np.any(np.abs(rgb - background) > 0.02, axis=-1)
    assert differs.mean() > 0.02, f"{path.name} is nearly blank"
    leftovers = [p.name for p in path.parent.iterdir() if p.name.startswith(".") or p.name.endswith(".tmp")]
    assert leftovers == [], f"temporary files left: {leftovers}"


# --- engine_operation -------------------------------------------------------

def test_labels():
    assert band_labels() == ["engine off", "no load", "<200", "200-210", "210-220", "220-230",
                             "230-250", "250-300", "300-350", ">=350"]


def test_shares_sum_to_one(shares):
    for name, s in shares.items():
        assert list(s) == band_labels(), name
        assert abs(sum(s.values()) - 1.0) < 1e-9, name
        assert all(0.0 <= v <= 1.0 for v in s.values()), name


def test_engine_off_shares(shares):
    # the conventional bus's engine never stops: it idles with no load instead
    assert shares["tv"]["engine off"] == 0.0
    assert shares["tv"]["no load"] > 0.3
    # the hybrids stop the engine, and the HESV (planetary, two storages) most often
    for hybrid in ("hhv", "hev", "hesv"):
        assert shares[hybrid]["engine off"] > 0.4, hybrid
    assert shares["hesv"]["engine off"] > shares["hev"]["engine off"] > shares["tv"]["engine off"]
    # ... and runs it in its best region: more of its loaded time under 220 g/kWh than the TV
    def good(s):
        loaded = 1 - s["engine off"] - s["no load"]
        return (s["<200"] + s["200-210"] + s["210-220"]) / loaded
    assert good(shares["hesv"]) > good(shares["tv"]) + 0.2


def test_band_times_match_cycle_and_engine_fuel(ccbc):
    runs, engines = ccbc
    s = runs["hev"]
    dt = np.asarray(s["time_end_s"]) - np.asarray(s["time_start_s"])
    times = bsfc_band_times(None, s["engine_speed_rpm"], s["engine_torque_nm"], s["fuel_rate_g_per_s"], dt,
                            engine_on=s["engine_on"])
    assert sum(times.values()) == pytest.approx(float(np.sum(dt)))
    # the fuel rate computed from the engine map gives the same classes
    from_map = bsfc_band_shares(engines["hev"], s["engine_speed_rpm"], s["engine_torque_nm"], None, dt,
                                engine_on=s["engine_on"])
    given = series_band_shares(s)
    for k in given:
        assert from_map[k] == pytest.approx(given[k], abs=2e-3), k


def test_band_edges_and_classes():
    # 1 kW at 100 rad/s (10 N·m); fuel chosen for BSFC 199, 200 (lower edge: in band), 349.9, 350, 1000
    w_rpm = np.full(8, 100 * 30 / np.pi)
    torque = np.array([10, 10, 10, 10, 10, 0, -5, 0.0])
    bsfc = np.array([199, 200, 349.9, 350, 1000, 0, 0, 0.0])
    fuel = bsfc * 1.0 / 3600                                  # g/s at 1 kW
    fuel[5] = 0.3                                             # idling: fuel, no power
    w_rpm[7] = 0.0                                            # stopped, no fuel
    s = bsfc_band_shares(None, w_rpm, torque, fuel, np.ones(8))
    assert s["<200"] == s["200-210"] == s["300-350"] == pytest.approx(1 / 8)
    assert s[">=350"] == pytest.approx(2 / 8)
    assert s["no load"] == pytest.approx(2 / 8)              # idling and motored (fuel cut)
    assert s["engine off"] == pytest.approx(1 / 8)
    # an explicit engine_on flag overrides a spinning engine
    on = np.ones(8, bool)
    on[0] = False
    s2 = bsfc_band_shares(None, w_rpm, torque, fuel, np.ones(8), engine_on=on)
    assert s2["engine off"] == pytest.approx(2 / 8) and s2["<200"] == 0.0
    with pytest.raises(ValueError):
        bsfc_band_shares(None, w_rpm, torque, fuel[:3], np.ones(8))


# --- figures ------------------------------------------------------------------

def test_soc_history(ccbc, tmp_path):
    runs, _ = ccbc
    out = tmp_path / "fig12.png"
    assert plots.soc_history(out, runs) == out        # the buses without a battery are left out
    assert_good_png(out)
    with pytest.raises(InputError, match="soc_end"):
        plots.soc_history(tmp_path / "none.png", {"tv": runs["tv"]})
    assert not (tmp_path / "none.png").exists()


def test_engine_operating_points(ccbc, tmp_path):
    runs, engines = ccbc
    out = tmp_path / "fig13.png"
    plots.engine_operating_points(out, engines, runs)
    assert_good_png(out)
    one = tmp_path / "fig13_one.png"
    plots.engine_operating_points(one, engines["hev"], {"hev": runs["hev"]})
    assert_good_png(one)
    with pytest.raises(InputError, match="no engine"):
        plots.engine_operating_points(tmp_path / "x.png", {"tv": engines["tv"]}, runs)


def test_bsfc_distribution(shares, tmp_path):
    out = tmp_path / "fig14.png"
    plots.bsfc_distribution(out, shares)
    assert_good_png(out)


def test_cost_regions(tmp_path):
    x = np.linspace(0, 30, 31)
    y = np.linspace(0, 30, 41)
    xx, yy = np.meshgrid(x, y)
    costs = np.stack([np.full_like(xx, 100.0), 60 + 2 * xx, 50 + 2.5 * yy, 30 + 1.5 * xx + 1.5 * yy])
    cheapest = np.argmin(costs, axis=0)
    names = ["TV", "HHV", "HEV", "HESV"]
    bounds = [("TV", "HHV", 2, 0, -40), ("TV", "HEV", 0, 2.5, -50), ("HEV", "HESV", -1.5, 1, 20),
              ("TV", "HESV", 1, 1, 1000)]                 # the last one lies outside the plot
    out = tmp_path / "fig15.png"
    plots.cost_regions(out, x, y, cheapest, names, bounds)
    assert_good_png(out)
    with pytest.raises(InputError, match="shape"):
        plots.cost_regions(tmp_path / "bad.png", x, y, cheapest.T, names, bounds)
    assert not (tmp_path / "bad.png").exists()


def test_line_in_box():
    assert plots._line_in_box(1, 0, -5, (0, 10), (0, 10)) == ((5, 0), (5, 10))
    assert plots._line_in_box(1, 1, 1000, (0, 10), (0, 10)) is None
    seg = plots._line_in_box(1, -1, 0, (0, 10), (0, 20))
    assert seg == ((0, 0), (10, 10))


def test_speed_trace_and_single_runs(ccbc, tmp_path):
    runs, _ = ccbc
    out = tmp_path / "speed.png"
    plots.speed_trace(out, runs, "ccbc")
    assert_good_png(out)
    for name in BUSES:                   # no storage, hydraulic, electric, both
        p = tmp_path / f"run_{name}.png"
        plots.single_run(p, runs[name], f"{name} on ccbc")
        assert_good_png(p)


def test_overwrites_existing_file(ccbc, tmp_path):
    runs, _ = ccbc
    out = tmp_path / "speed.png"
    out.write_bytes(b"old")
    plots.speed_trace(out, runs, "ccbc")
    assert_good_png(out)


def test_missing_folder_raises_and_leaves_nothing(ccbc, shares, tmp_path):
    runs, engines = ccbc
    missing = tmp_path / "no" / "such" / "folder.png"
    calls = [
        lambda p: plots.soc_history(p, runs),
        lambda p: plots.engine_operating_points(p, engines, runs),
        lambda p: plots.bsfc_distribution(p, shares),
        lambda p: plots.cost_regions(p, [0, 1], [0, 1], np.zeros((2, 2), int), ["TV"]),
        lambda p: plots.speed_trace(p, runs, "ccbc"),
        lambda p: plots.single_run(p, runs["tv"], "tv"),
    ]
    for call in calls:
        with pytest.raises(InputError, match="does not exist"):
            call(missing)
    assert list(tmp_path.iterdir()) == []


def test_write_failure_leaves_nothing(ccbc, tmp_path, monkeypatch):
    runs, _ = ccbc
    out = tmp_path / "fail.png"

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    import os
    monkeypatch.setattr(os, "replace", boom)       # the rename that ends every atomic write
    with pytest.raises(InputError, match="No space left"):
        plots.single_run(out, runs["hev"], "hev")
    assert list(tmp_path.iterdir()) == []


def test_figures_are_closed(ccbc, tmp_path):
    import matplotlib.pyplot as plt

    runs, _ = ccbc
    before = len(plt.get_fignums())
    plots.single_run(tmp_path / "a.png", runs["tv"], "tv")
    with pytest.raises(InputError):
        plots.soc_history(tmp_path / "b.png", {"tv": runs["tv"]})
    assert len(plt.get_fignums()) == before


# --- what the figures say (issue 15: figures that read) -------------------------

@pytest.fixture
def close_figures():
    import matplotlib.pyplot as plt

    made = []
    yield made.append
    for fig in made:
        plt.close(fig)


def _titles(fig) -> str:
    parts = [fig._suptitle.get_text()] if fig._suptitle is not None else []
    parts += [ax.get_title() for ax in fig.axes]
    return " | ".join(parts)


def _cost_case():
    x = np.linspace(0, 30, 31)
    y = np.linspace(0, 30, 41)
    xx, yy = np.meshgrid(x, y)
    costs = np.stack([np.full_like(xx, 100.0), 60 + 2 * xx, 50 + 2.5 * yy, 30 + 1.5 * xx + 1.5 * yy])
    return x, y, np.argmin(costs, axis=0), ["tv", "hhv", "hev", "hesv"]


def test_every_figure_names_its_cycle(ccbc, shares, close_figures):
    runs, engines = ccbc
    x, y, cheapest, names = _cost_case()
    figs = [plots.soc_history_figure(runs, cycle="ccbc"),
            plots.engine_operating_points_figure(engines, runs, cycle="ccbc"),
            plots.bsfc_distribution_figure(shares, cycle="ccbc"),
            plots.cost_regions_figure(x, y, cheapest, names, source="hesbus's results", cycle="ccbc"),
            plots.speed_trace_figure(runs, "ccbc")]
    for fig in figs:
        close_figures(fig)
        assert "ccbc" in _titles(fig)


def test_speed_trace_target_once_and_each_bus_deviation(ccbc, close_figures):
    runs, _ = ccbc
    shifted = {k: dict(v) for k, v in runs.items()}
    shifted["hev"]["achieved_speed_kmh"] = np.asarray(runs["hev"]["achieved_speed_kmh"]) - 3.0
    fig = plots.speed_trace_figure(shifted, "ccbc")
    close_figures(fig)
    top, *devs = fig.axes
    assert [ln.get_gid() for ln in top.get_lines()] == ["target"]        # the target, once
    assert len(devs) == len(BUSES)
    for ax, name in zip(devs, BUSES):
        (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"deviation:{name}"]
        dev = np.asarray(line.get_ydata())
        expected = np.asarray(shifted[name]["achieved_speed_kmh"]) - np.asarray(shifted[name]["target_speed_kmh"])
        assert np.allclose(dev, expected)
        assert name.upper() in ax.get_ylabel()
        # one scale for every bus: the 3 km/h deviation fits in every panel
        assert ax.get_ylim()[1] >= 3.0 and ax.get_ylim() == devs[0].get_ylim()
    notes = {name: " ".join(t.get_text() for t in ax.texts) for ax, name in zip(devs, BUSES)}
    assert "follows the target" in notes["tv"]
    assert "largest deviation 3.00 km/h" in notes["hev"]


def test_engine_points_one_colour_bar_labels_inside(ccbc, close_figures):
    runs, engines = ccbc
    fig = plots.engine_operating_points_figure(engines, runs, cycle="ccbc")
    close_figures(fig)
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(bars) == 1 and len(panels) == len(BUSES)
    assert bars[0].get_ylabel() == "BSFC [g/kWh]"
    # the bands are spaced by value: tick positions proportional to the BSFC levels
    ticks = np.asarray(bars[0].get_yticks(), dtype=float)
    assert list(ticks) == [float(v) for v in plots.BSFC_LEVELS]
    cbar = bars[0]._colorbar
    assert cbar.spacing == "proportional"
    for ax in panels:
        labels = [t for t in ax.texts if t.get_text().replace(".", "").isdigit()]
        assert len(labels) >= 5, ax.get_title()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        for t in labels:
            x, y = t.get_position()
            assert x0 < x < x1 and y0 < y < y1, (ax.get_title(), t.get_text(), x, y)


def test_cost_regions_says_whose_results_and_marks_the_point(close_figures):
    x, y, cheapest, names = _cost_case()
    fig = plots.cost_regions_figure(x, y, cheapest, names, source="the paper's Table 5", cycle="ccbc",
                                    point=(5, 12), point_cheapest="hesv")
    close_figures(fig)
    ax = fig.axes[0]
    assert "the paper's Table 5" in ax.get_title() and "ccbc" in ax.get_title()
    (star,) = [ln for ln in ax.get_lines() if ln.get_gid() == "asked_point"]
    assert (float(star.get_xdata()[0]), float(star.get_ydata()[0])) == (5.0, 12.0)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("(5, 12)" in t and "HESV cheapest" in t for t in legend)
    assert not any(t.get_gid() == "one_winner" for t in ax.texts)
    # a point off the map widens the view to it
    fig2 = plots.cost_regions_figure(x, y, cheapest, names, source="hesbus's results", point=(50, 3))
    close_figures(fig2)
    ax2 = fig2.axes[0]
    assert ax2.get_xlim()[1] > 50 and "hesbus's results" in ax2.get_title()
    assert any("outside the map" in t.get_text() for t in ax2.get_legend().get_texts())
    # no point asked: none marked
    fig3 = plots.cost_regions_figure(x, y, cheapest, names)
    close_figures(fig3)
    assert not [ln for ln in fig3.axes[0].get_lines() if ln.get_gid() == "asked_point"]


def test_cost_regions_one_winner_says_so(close_figures):
    x, y, _, names = _cost_case()
    fig = plots.cost_regions_figure(x, y, np.full((len(y), len(x)), 3), names, source="hesbus's results")
    close_figures(fig)
    ax = fig.axes[0]
    (note,) = [t for t in ax.texts if t.get_gid() == "one_winner"]
    assert "HESV" in note.get_text() and "everywhere" in note.get_text()
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "never cheapest here: TV, HHV, HEV" in legend


def test_builders_close_their_figure_on_bad_input(ccbc):
    import matplotlib.pyplot as plt

    runs, engines = ccbc
    before = len(plt.get_fignums())
    broken = {"tv": runs["tv"], "hev": {"engine_speed_rpm": [1.0]}}
    with pytest.raises(InputError, match="lacks"):
        plots.engine_operating_points_figure(engines, broken)
    with pytest.raises(InputError, match="lacks"):
        plots.speed_trace_figure(broken, "ccbc")
    assert len(plt.get_fignums()) == before


def test_callers_pass_cycle_source_and_point(monkeypatch, tmp_path):
    """The cost command marks its (x, y) and names its results; the reproduction
    names hesbus's results and the paper's Table 5, and the cycle of each figure."""
    from typer.testing import CliRunner

    from hesbus_cli.cli.app import app

    calls = []

    def record(name):
        def fake(path, *args, **kwargs):
            calls.append((name, path.name, kwargs))
            return path
        return fake

    monkeypatch.setattr(plots, "cost_regions", record("cost_regions"))
    r = CliRunner().invoke(app, ["cost", "--results", "paper_table5", "--x", "2", "--y", "3", "--json",
                                 "--out", str(tmp_path / "cost")])
    assert r.exit_code == 0, r.output
    ((_, file, kw),) = calls
    assert file == "cost_map.png"
    assert kw["point"] == (2.0, 3.0) and kw["point_cheapest"] in ("hhv", "hev", "hesv")
    assert "paper_table5" in kw["source"] and kw["cycle"] == "ccbc"

    from hesbus_cli.reports import reproduce as repro

    calls.clear()
    for name in ("soc_history", "engine_operating_points", "bsfc_distribution", "speed_trace"):
        monkeypatch.setattr(plots, name, record(name))
    rep = repro.reproduce("ccbc", "paper_2019", None)
    out = tmp_path / "repro"
    out.mkdir()
    repro.write_reproduction(rep, out)
    by_file = {file: kw for _, file, kw in calls}
    for file in ("fig12_soc.png", "fig13_engine_points.png", "fig14_bsfc_distribution.png"):
        assert by_file[file]["cycle"] == "ccbc", file
    assert by_file["fig15_cost_regions.png"]["source"] == "hesbus's results"
    assert by_file["fig15_cost_regions_paper_table5.png"]["source"] == "the paper's Table 5"
    assert by_file["fig15_cost_regions_paper_table5.png"]["cycle"] == "ccbc"
