"""The figures: PNG files from plain data (time-series dicts, shares, grids).

- ``soc_history``: battery state of charge over the cycle (paper Fig. 12);
- ``engine_operating_points``: engine working points on its BSFC map (Fig. 13);
- ``bsfc_distribution``: share of cycle time per BSFC band (Fig. 14);
- ``cost_regions``: the cheapest bus over motor/hydraulic system cost (Fig. 15);
- ``speed_trace``: target and achieved speeds of several buses;
- ``single_run``: one run's speed, engine and storage (``hesbus simulate --plot``).

Each has a ``*_figure`` twin that returns the matplotlib ``Figure`` unsaved
(the caller closes it), for a look at what is drawn.  Every figure names its
cycle; where several buses share a figure each has its colour and label.

Every function writes its PNG whole or not at all (a temporary file in the
same folder, then an atomic rename) and raises ``InputError`` when the folder
does not exist or cannot be written.  matplotlib is imported here only, with
the non-interactive Agg backend.  No function runs a simulation.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hesbus_cli.errors import InputError
from hesbus_cli.io.output_files import atomic_target

DPI = 150
BUS_LABELS = {"tv": "TV (conventional)", "hhv": "HHV (hydraulic hybrid)",
              "hev": "HEV (electric hybrid)", "hesv": "HESV (hydraulic-electric)"}
BUS_COLORS = {"tv": "tab:gray", "hhv": "tab:blue", "hev": "tab:green", "hesv": "tab:red"}
_OTHER_COLORS = ["tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
# the BSFC contours of Fig. 13 [g/kWh]: Fig. 14's band edges, with one below and one above
BSFC_LEVELS = (190, 200, 210, 220, 230, 250, 300, 350, 400)


# --- helpers ---------------------------------------------------------------

def _label(name: str) -> str:
    return BUS_LABELS.get(name.lower(), name)


def _short(name) -> str:
    """A bus's short name: TV, HHV, HEV, HESV for the bundled ones, else as given."""
    return str(name).upper() if str(name).lower() in BUS_LABELS else str(name)


def _cycle_words(cycle) -> str:
    return f"cycle {cycle}" if cycle else "the cycle"


def _built(build, *args, **kwargs):
    """``build(*args, **kwargs)``; the figures it opened are closed if it raises."""
    before = set(plt.get_fignums())
    try:
        return build(*args, **kwargs)
    except BaseException:
        for num in set(plt.get_fignums()) - before:
            plt.close(num)
        raise


def _colors(names) -> dict[str, str]:
    out, k = {}, 0
    for n in names:
        if n.lower() in BUS_COLORS:
            out[n] = BUS_COLORS[n.lower()]
        else:
            out[n] = _OTHER_COLORS[k % len(_OTHER_COLORS)]
            k += 1
    return out


def _check_folder(path) -> Path:
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write the figure: folder {str(folder)!r} does not exist", file=p)
    if p.is_dir():
        raise InputError("cannot write the figure: the path is a folder", file=p)
    return p


def _save(fig, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG, whole or not at all; always closes it."""
    try:
        with atomic_target(path) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    except OSError as exc:
        raise InputError(f"cannot write the figure: {exc.strerror or exc}", file=path) from exc
    finally:
        plt.close(fig)
    return path


def _grid(n: int) -> tuple[int, int]:
    if n <= 1:
        return 1, 1
    if n <= 3:
        return 1, n
    cols = math.ceil(math.sqrt(n))
    return math.ceil(n / cols), cols


def _arr(series: dict, key: str) -> np.ndarray:
    return np.asarray(series[key], dtype=float)


def _need(series: dict, keys, what: str):
    missing = [k for k in keys if k not in series]
    if missing:
        raise InputError(f"{what}: the time series lacks column(s) {', '.join(missing)}")


def _subplots(n: int, panel=(6.0, 4.2), **kw):
    rows, cols = _grid(n)
    fig, axes = plt.subplots(rows, cols, figsize=(panel[0] * cols, panel[1] * rows), squeeze=False, **kw)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _headroom(ax, bottom=0.0, frac=0.22):
    """Room above the data for a legend at the top."""
    lo, hi = ax.get_ylim()
    if bottom is not None:
        lo = bottom
    ax.set_ylim(lo, hi + frac * (hi - lo))

# --- Fig. 12 ---------------------------------------------------------------

def soc_history_figure(runs: dict[str, dict], cycle: str | None = None) -> Figure:
    """The figure of ``soc_history``, not saved (the caller closes it)."""
    with_soc = {n: s for n, s in runs.items() if "soc_end" in s}
    if not with_soc:
        raise InputError("SOC history: none of the runs has a battery (no 'soc_end' column)")
    for s in with_soc.values():
        _need(s, ["time_end_s"], "SOC history")
    colors = _colors(with_soc)
    fig, axes = _subplots(len(with_soc), panel=(6.5, 4.0), sharey=True)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for i, (ax, (name, s)) in enumerate(zip(axes, with_soc.items())):
        t, soc = _arr(s, "time_end_s"), 100 * _arr(s, "soc_end")
        t0 = float(s["time_start_s"][0]) if "time_start_s" in s and len(s["time_start_s"]) else None
        soc0 = float(s["soc_start"][0]) * 100 if "soc_start" in s and len(s["soc_start"]) else None
        if t0 is not None and soc0 is not None:
            t, soc = np.r_[t0, t], np.r_[soc0, soc]
        ax.plot(t, soc, color=colors[name], lw=1.4, label=_label(name))
        ax.axhline(soc[0], color="k", lw=0.8, ls=":", label=f"initial {soc[0]:.1f} %")
        ax.set_title(f"({letters[i % 26]}) {_label(name)}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("battery SOC [%]")
        ax.grid(True, alpha=0.4)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"Battery state of charge over {_cycle_words(cycle)}")
    fig.tight_layout()
    return fig


def soc_history(path, runs: dict[str, dict], cycle: str | None = None) -> Path:
    """Battery SOC [%] over time [s], one subplot per run that has ``soc_end``
    (the paper's Fig. 12: (a) HEV, (b) HESV), on the cycle named ``cycle``."""
    p = _check_folder(path)
    return _save(_built(soc_history_figure, runs, cycle), p)


# --- Fig. 13 ---------------------------------------------------------------

def _engine_for(engine, name):
    if isinstance(engine, dict):
        if name not in engine:
            raise InputError(f"engine operating points: no engine given for {name!r}")
        return engine[name]
    return engine


def _bsfc_map(ax, eng, levels):
    """The BSFC map [g/kWh] under the full-load torque; every panel with the same
    ``levels``, so that one colour bar reads for all."""
    w = np.linspace(eng.idle_speed, eng.speed_max, 160)
    t_full = np.asarray(eng.max_torque(w), dtype=float)
    t = np.linspace(0.02, 1.0, 160) * float(np.max(t_full))
    ww, tt = np.meshgrid(w, t)
    b = np.asarray(eng.bsfc_g_per_kwh(ww, tt), dtype=float)
    b = np.ma.masked_where((tt > t_full[None, :]) | ~np.isfinite(b), b)
    rpm = w * 30 / np.pi
    cf = ax.contourf(rpm, t, b, levels=list(levels), cmap="viridis_r", alpha=0.6, extend="both")
    cs = ax.contour(rpm, t, b, levels=list(levels), colors="k", linewidths=0.6, alpha=0.7)
    ax.plot(rpm, t_full, "k-", lw=1.8, label="full-load torque")
    return cf, cs, rpm, t_full


def _label_positions(ax, cs, margin=0.07):
    """One point per contour level, on its line and well inside the axes (in data
    units), the levels' labels spread across the width; levels with no line inside
    get none."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    out = []
    for i, path in enumerate(cs.get_paths()):
        v = path.vertices
        if not len(v):
            continue
        fx, fy = (v[:, 0] - x0) / (x1 - x0), (v[:, 1] - y0) / (y1 - y0)
        inside = (fx > margin) & (fx < 1 - margin) & (fy > margin) & (fy < 1 - margin)
        if not inside.any():
            continue
        target = 0.3 + 0.14 * (i % 4)            # stagger neighbouring levels' labels
        j = np.flatnonzero(inside)[np.argmin(np.abs(fx[inside] - target))]
        out.append((float(v[j, 0]), float(v[j, 1])))
    return out


def engine_operating_points_figure(engine, runs: dict[str, dict], levels=BSFC_LEVELS,
                                   cycle: str | None = None) -> Figure:
    """The figure of ``engine_operating_points``, not saved (the caller closes it)."""
    if not runs:
        raise InputError("engine operating points: no runs given")
    levels = sorted(float(v) for v in levels)
    if len(levels) < 2:
        raise InputError("engine operating points: give at least two BSFC levels")
    points, tmax = {}, 0.0
    for name, s in runs.items():
        _need(s, ["engine_speed_rpm", "engine_torque_nm"], "engine operating points")
        eng = _engine_for(engine, name)
        n, tq = _arr(s, "engine_speed_rpm"), _arr(s, "engine_torque_nm")
        on = (n > 0) & (tq > 0)
        if "engine_on" in s:
            on &= np.asarray(s["engine_on"]).astype(bool)
        points[name] = (eng, n[on], tq[on])
        w = np.linspace(eng.idle_speed, eng.speed_max, 160)
        tmax = max(tmax, float(np.max(eng.max_torque(w))), float(np.max(tq[on])) if on.any() else 0.0)
    colors = _colors(runs)
    fig, axes = _subplots(len(runs), panel=(6.0, 4.6), layout="constrained")
    cf = None
    for ax, (name, (eng, n, tq)) in zip(axes, points.items()):
        cf, cs, rpm, t_full = _bsfc_map(ax, eng, levels)
        ax.scatter(n, tq, s=7, color=colors[name], edgecolors="k", linewidths=0.2,
                   label=f"working points ({len(n)})", zorder=3)
        ax.set_xlim(rpm[0] - 50, rpm[-1] + 50)
        ax.set_ylim(0, tmax * 1.08)
        ax.clabel(cs, fmt="%g", fontsize=7, inline=True, manual=_label_positions(ax, cs))
        ax.set_title(_label(name))
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel("engine torque [N·m]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    # the same levels in every panel: one bar, its bands as wide as their BSFC span
    fig.colorbar(cf, ax=axes, label="BSFC [g/kWh]", spacing="proportional", shrink=0.9,
                 ticks=levels)
    fig.suptitle(f"Engine working points on the BSFC map, {_cycle_words(cycle)}")
    return fig


def engine_operating_points(path, engine, runs: dict[str, dict], levels=BSFC_LEVELS,
                            cycle: str | None = None) -> Path:
    """Each run's engine working points (speed [rpm], torque [N·m], where the engine
    runs with positive torque) on the engine's BSFC map [g/kWh] with its full-load
    curve (the paper's Fig. 13), over the cycle named ``cycle``.  ``engine`` is one
    ``Engine`` for all runs or a dict run name -> ``Engine``.  One colour bar for
    every panel, its bands spaced by value; the contour labels inside the axes."""
    p = _check_folder(path)
    return _save(_built(engine_operating_points_figure, engine, runs, levels, cycle), p)


# --- Fig. 14 ---------------------------------------------------------------

def bsfc_distribution_figure(shares: dict[str, dict[str, float]], cycle: str | None = None) -> Figure:
    """The figure of ``bsfc_distribution``, not saved (the caller closes it)."""
    if not shares:
        raise InputError("BSFC distribution: no shares given")
    labels: list[str] = []
    for d in shares.values():
        labels += [k for k in d if k not in labels]
    colors = _colors(shares)
    x = np.arange(len(labels))
    width = 0.8 / len(shares)
    fig, ax = plt.subplots(figsize=(10, 5))
    for i, (name, d) in enumerate(shares.items()):
        y = [100 * float(d.get(k, 0.0)) for k in labels]
        ax.bar(x - 0.4 + width * (i + 0.5), y, width, color=colors[name], label=_label(name),
               edgecolor="k", linewidth=0.4)
    ax.set_xticks(x, labels)
    ax.set_xlabel("engine state / BSFC band [g/kWh]")
    ax.set_ylabel("share of cycle time [%]")
    ax.set_title(f"Distribution of engine working points over {_cycle_words(cycle)}")
    ax.grid(True, axis="y", alpha=0.4)
    ax.set_axisbelow(True)
    ax.legend()
    fig.tight_layout()
    return fig


def bsfc_distribution(path, shares: dict[str, dict[str, float]], cycle: str | None = None) -> Path:
    """Grouped bars: share of cycle time [%] per class (engine off, no load, BSFC
    bands [g/kWh]), one bar per bus (the paper's Fig. 14).  ``shares`` is bus name
    -> ordered label -> share 0..1 (as from ``analyses.engine_operation``)."""
    p = _check_folder(path)
    return _save(_built(bsfc_distribution_figure, shares, cycle), p)


# --- Fig. 15 ---------------------------------------------------------------

def _line_in_box(a, b, c, xlim, ylim):
    """Segment of a*x + b*y + c = 0 inside the box, or None."""
    pts = []
    if abs(b) > 1e-300:
        for x in xlim:
            y = -(a * x + c) / b
            if ylim[0] - 1e-9 <= y <= ylim[1] + 1e-9:
                pts.append((x, y))
    if abs(a) > 1e-300:
        for y in ylim:
            x = -(b * y + c) / a
            if xlim[0] - 1e-9 <= x <= xlim[1] + 1e-9:
                pts.append((x, y))
    pts = sorted(set(pts))
    if len(pts) < 2 or pts[0] == pts[-1]:
        return None
    return pts[0], pts[-1]


def _span(v: np.ndarray) -> tuple[float, float]:
    if len(v) > 1:
        return float(v.min() - (v[1] - v[0]) / 2), float(v.max() + (v[-1] - v[-2]) / 2)
    return float(v.min() - 0.5), float(v.max() + 0.5)


def cost_regions_figure(x_values, y_values, cheapest, names: list[str], boundaries=(), *,
                        source: str | None = None, cycle: str | None = None, point=None,
                        point_cheapest: str | None = None) -> Figure:
    """The figure of ``cost_regions``, not saved (the caller closes it)."""
    x = np.asarray(x_values, dtype=float)
    y = np.asarray(y_values, dtype=float)
    k = np.asarray(cheapest)
    if k.shape != (len(y), len(x)):
        raise InputError(f"cost regions: 'cheapest' has shape {k.shape}, expected (len(y), len(x)) = "
                         f"{(len(y), len(x))}")
    if not names:
        raise InputError("cost regions: no bus names given")
    if k.size and (np.min(k) < 0 or np.max(k) >= len(names)):
        raise InputError(f"cost regions: 'cheapest' holds indices outside 0..{len(names) - 1}")
    if point is not None:
        point = (float(point[0]), float(point[1]))
        if not all(math.isfinite(v) for v in point):
            raise InputError(f"cost regions: the asked point {point} is not finite")
    colors = [_colors(names)[n] for n in names]
    cmap = ListedColormap(colors)
    norm = BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names))
    fig, ax = plt.subplots(figsize=(9, 6.3))
    ax.pcolormesh(x, y, k, cmap=cmap, norm=norm, shading="nearest", alpha=0.55)
    xlim, ylim = _span(x), _span(y)
    outside = point is not None and not (xlim[0] <= point[0] <= xlim[1] and ylim[0] <= point[1] <= ylim[1])
    if outside:                                  # widen the view to the asked point; the map stays where it was computed
        pad_x, pad_y = 0.1 * (xlim[1] - xlim[0]), 0.1 * (ylim[1] - ylim[0])
        xlim = (min(xlim[0], point[0] - pad_x), max(xlim[1], point[0] + pad_x))
        ylim = (min(ylim[0], point[1] - pad_y), max(ylim[1], point[1] + pad_y))
    winners = [i for i, _ in enumerate(names) if np.any(k == i)]
    handles = [Patch(facecolor=colors[i], alpha=0.55, edgecolor="k", label=f"{_label(names[i])} cheapest")
               for i in winners]
    styles = [("-", "k"), ("--", "k"), ("-.", "k"), (":", "k"), ("-", "tab:brown"), ("--", "tab:brown"),
              ("-.", "tab:brown"), (":", "tab:brown")]
    for m, (ni, nj, a, b, c) in enumerate(boundaries):
        seg = _line_in_box(float(a), float(b), float(c), xlim, ylim)
        if seg is None:
            continue
        (x0, y0), (x1, y1) = seg
        ls, lc = styles[m % len(styles)]
        ax.plot([x0, x1], [y0, y1], color=lc, lw=1.4, ls=ls)
        handles.append(Line2D([], [], color=lc, lw=1.4, ls=ls, label=f"{_short(ni)} = {_short(nj)} (equal cost)"))
    if point is not None:
        what = f"{_short(point_cheapest)} cheapest" if point_cheapest else "asked"
        where = ", outside the map" if outside else ""
        label = f"(x, y) = ({point[0]:g}, {point[1]:g}): {what}{where}"
        ax.plot(*point, marker="*", ms=16, color="gold", mec="k", mew=1.0, ls="none", zorder=5,
                gid="asked_point", label=label)
        ax.annotate(f"({point[0]:g}, {point[1]:g})", point, xytext=(8, 8), textcoords="offset points",
                    fontsize=9, zorder=5, bbox=dict(boxstyle="round,pad=0.2", fc="white", alpha=0.8))
        handles.append(Line2D([], [], marker="*", ms=12, color="gold", mec="k", ls="none", label=label))
    if len(winners) == 1:
        only = _label(names[winners[0]])
        ax.text(0.5, 0.5, f"{only} is the cheapest\neverywhere on this map", transform=ax.transAxes,
                ha="center", va="center", fontsize=13, gid="one_winner",
                bbox=dict(boxstyle="round,pad=0.4", fc="white", alpha=0.85))
    never = [_short(n) for i, n in enumerate(names) if i not in winners]
    if never:
        handles.append(Patch(facecolor="none", edgecolor="none",
                             label=f"never cheapest here: {', '.join(never)}"))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("hydraulic system cost x [thousand USD per 100 kW]")
    ax.set_ylabel("motor system cost y [thousand USD per 100 kW]")
    whose = f"from {source}" if source else "from the results given"
    ax.set_title(f"Cheapest bus by hydraulic and motor system cost\n{whose}, {_cycle_words(cycle)}")
    ax.grid(True, alpha=0.3)
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    return fig


def cost_regions(path, x_values, y_values, cheapest, names: list[str], boundaries=(), *,
                 source: str | None = None, cycle: str | None = None, point=None,
                 point_cheapest: str | None = None) -> Path:
    """Which bus is cheapest over the hydraulic (x) and motor (y) system costs
    [thousand USD per 100 kW] (the paper's Fig. 15).  ``cheapest[j, i]`` is the
    index into ``names`` of the cheapest bus at ``(x_values[i], y_values[j])``;
    ``boundaries`` are ``(name_i, name_j, a, b, c)``: the line ``a*x + b*y + c = 0``
    where buses i and j cost the same, drawn where it falls inside the plot.
    The title says whose results the costs come from (``source``, e.g. "the paper's
    Table 5") and on which ``cycle``; ``point`` = (x, y) is marked (with
    ``point_cheapest``, the bus cheapest there) and the view widened to it if it lies
    off the map; a map that one bus wins everywhere says so."""
    p = _check_folder(path)
    return _save(_built(cost_regions_figure, x_values, y_values, cheapest, names, boundaries,
                        source=source, cycle=cycle, point=point, point_cheapest=point_cheapest), p)


# --- speed traces ----------------------------------------------------------

SPEED_ERROR_SPAN_KMH = 1.0          # the deviation panels show at least +- this


def speed_trace_figure(runs: dict[str, dict], cycle_name: str) -> Figure:
    """The figure of ``speed_trace``, not saved (the caller closes it)."""
    if not runs:
        raise InputError("speed trace: no runs given")
    for s in runs.values():
        _need(s, ["time_end_s", "target_speed_kmh", "achieved_speed_kmh"], "speed trace")
    colors = _colors(runs)
    n = len(runs)
    fig, axes = plt.subplots(1 + n, 1, figsize=(11, 3.6 + 0.95 * n), sharex=True,
                             gridspec_kw={"height_ratios": [3.2] + [1.0] * n}, layout="constrained")
    ax, devs = axes[0], list(axes[1:])
    first = next(iter(runs.values()))
    ax.plot(_arr(first, "time_end_s"), _arr(first, "target_speed_kmh"), color="k", lw=1.3,
            label=f"target ({cycle_name})", gid="target")
    ax.set_ylabel("target speed [km/h]")
    ax.set_title(f"Cycle {cycle_name}: the target speed, and below each bus's deviation from it "
                 "(achieved - target)")
    ax.legend(loc="upper left", fontsize=8)
    span = SPEED_ERROR_SPAN_KMH
    worst = {}
    for name, s in runs.items():
        e = _arr(s, "achieved_speed_kmh") - _arr(s, "target_speed_kmh")
        worst[name] = float(np.max(np.abs(e))) if len(e) else 0.0
        span = max(span, 1.15 * worst[name])
    for a, (name, s) in zip(devs, runs.items()):
        t = _arr(s, "time_end_s")
        e = _arr(s, "achieved_speed_kmh") - _arr(s, "target_speed_kmh")
        a.axhline(0, color="k", lw=0.6)
        a.plot(t, e, color=colors[name], lw=1.0, label=f"{_label(name)} deviation", gid=f"deviation:{name}")
        a.set_ylim(-span, span)
        a.set_ylabel(f"{_short(name)}\n[km/h]")
        note = ("follows the target (within 0.05 km/h)" if worst[name] < 0.05
                else f"largest deviation {worst[name]:.2f} km/h")
        a.text(0.005, 0.92, f"{_label(name)}: {note}", transform=a.transAxes, ha="left", va="top",
               fontsize=8, color=colors[name], bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.8))
    devs[-1].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.4)
    fig.align_ylabels(axes)
    return fig


def speed_trace(path, runs: dict[str, dict], cycle_name: str) -> Path:
    """The cycle's target speed [km/h] over time [s] once, and below it one panel per
    bus with its deviation (achieved - target) [km/h], all on one scale, each saying
    whether the bus follows the target."""
    p = _check_folder(path)
    return _save(_built(speed_trace_figure, runs, cycle_name), p)


# --- hesbus simulate --plot -------------------------------------------------

def single_run(path, series: dict, title: str) -> Path:
    """One run: speed (target, achieved) [km/h]; engine speed [rpm] and fuel rate
    [g/s]; the storage level (SOC [%] and/or pressure [bar]) where there is one,
    else the engine torque [N·m]; all over time [s]."""
    p = _check_folder(path)
    return _save(_built(single_run_figure, series, title), p)


def single_run_figure(series: dict, title: str) -> Figure:
    """The figure of ``single_run``, not saved (the caller closes it)."""
    _need(series, ["time_end_s", "target_speed_kmh", "achieved_speed_kmh", "engine_speed_rpm",
                   "fuel_rate_g_per_s"], "single-run plot")
    t = _arr(series, "time_end_s")
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True)
    a1.plot(t, _arr(series, "target_speed_kmh"), color="k", lw=2.0, alpha=0.35, label="target")
    a1.plot(t, _arr(series, "achieved_speed_kmh"), color="tab:blue", lw=0.9, label="achieved")
    a1.set_ylabel("speed [km/h]")
    _headroom(a1)
    a1.legend(loc="upper left", fontsize=8, ncol=2)
    a1.set_title(title)

    a2.plot(t, _arr(series, "engine_speed_rpm"), color="tab:gray", lw=0.9, label="engine speed")
    a2.set_ylabel("engine speed [rpm]")
    a2b = a2.twinx()
    a2b.plot(t, _arr(series, "fuel_rate_g_per_s"), color="tab:orange", lw=0.9, label="fuel rate")
    a2b.set_ylabel("fuel rate [g/s]", color="tab:orange")
    a2b.tick_params(axis="y", colors="tab:orange")
    _headroom(a2)
    _headroom(a2b)
    h = a2.get_legend_handles_labels()[0] + a2b.get_legend_handles_labels()[0]
    a2b.legend(handles=h, loc="upper left", fontsize=8, ncol=2)      # on the top axes: not hidden

    has_soc, has_p = "soc_end" in series, "pressure_end_bar" in series
    if has_soc or has_p:
        hs = []
        if has_soc:
            hs += a3.plot(t, 100 * _arr(series, "soc_end"), color="tab:green", lw=1.1, label="battery SOC")
            a3.set_ylabel("battery SOC [%]", color="tab:green" if has_p else "k")
        ap = a3.twinx() if has_soc and has_p else a3
        if has_p:
            hs += ap.plot(t, _arr(series, "pressure_end_bar"), color="tab:purple", lw=1.1,
                          label="accumulator pressure")
            ap.set_ylabel("accumulator pressure [bar]", color="tab:purple" if has_soc else "k")
        _headroom(a3, bottom=None)
        if ap is not a3:
            _headroom(ap, bottom=None)
        ap.legend(handles=hs, loc="upper left", fontsize=8, ncol=2)
    else:
        _need(series, ["engine_torque_nm"], "single-run plot")
        a3.plot(t, _arr(series, "engine_torque_nm"), color="tab:red", lw=0.9, label="engine torque")
        a3.axhline(0, color="k", lw=0.6)
        a3.set_ylabel("engine torque [N·m]")
        _headroom(a3, bottom=None)
        a3.legend(loc="upper left", fontsize=8)
    a3.set_xlabel("time [s]")
    for ax in (a1, a2, a3):
        ax.grid(True, alpha=0.4)
    fig.align_ylabels((a1, a2, a3))
    fig.tight_layout()
    return fig


# --- sensitivity (hesbus sensitivity) --------------------------------------

SENSITIVITY_LABELS = {"fuel": "fuel", "equivalent_fuel_l_per_100km": "equivalent fuel",
                      "fuel_l_per_100km": "engine fuel", "electricity_kwh_per_100km": "electricity",
                      "battery_life_cycles": "battery life", "accel_0_40_s": "0-40 km/h time",
                      "max_grade_15kmh_pct": "maximum grade at 15 km/h"}


def sensitivity_figure(doc: dict) -> Figure:
    """A tornado chart of a sensitivity study (``analyses.sensitivity``): one panel per
    output, a bar per varied value from 0 to its change at LOW and at HIGH [% of the
    baseline], the values in the order of the study (largest effect on top)."""
    params = doc["parameters"]
    if not params:
        raise InputError("sensitivity chart: no varied values")
    outputs = doc["outputs"]
    names = [f"{p['path']}\n{p['low']} : {p['high']}" for p in params]
    y = np.arange(len(params))[::-1]
    rows, cols = (len(outputs), 1) if len(outputs) <= 2 else (math.ceil(len(outputs) / 2), 2)
    height = max(2.8, 1.4 + 0.6 * len(params))
    fig, grid = plt.subplots(rows, cols, figsize=(7.0 * cols, height * rows + 0.5), squeeze=False)
    axes = list(grid.ravel())
    for ax in axes[len(outputs):]:
        ax.set_visible(False)
    for ax, o in zip(axes, outputs):
        lo = [p["results"][o]["change_low_pct"] for p in params]
        hi = [p["results"][o]["change_high_pct"] for p in params]
        ax.barh(y, [v if v is not None else 0.0 for v in lo], color="tab:blue", label="at LOW",
                edgecolor="k", linewidth=0.4)
        ax.barh(y, [v if v is not None else 0.0 for v in hi], color="tab:orange", label="at HIGH",
                edgecolor="k", linewidth=0.4, alpha=0.85)
        ax.axvline(0.0, color="k", linewidth=0.8)
        ax.set_yticks(y, names, fontsize=8)
        label = SENSITIVITY_LABELS.get(doc["fuel_output"] if o == "fuel" else o, o)
        base = doc["baseline"][o]
        ax.set_title(f"{label} (baseline {base:.4g})", fontsize=10)
        ax.set_xlabel("change from the baseline [%]")
        ax.grid(True, axis="x", alpha=0.4)
        ax.set_axisbelow(True)
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"Sensitivity of {_short(doc['vehicle'])} on {_cycle_words(doc['cycle'])}")
    fig.tight_layout()
    return fig


def sensitivity_chart(path, doc: dict) -> Path:
    """``sensitivity_figure`` written as PNG."""
    p = _check_folder(path)
    return _save(_built(sensitivity_figure, doc), p)
