"""Where the engine works over a cycle: the distribution of its working points
over brake-specific-fuel-consumption bands (the paper's Fig. 14).

Every interval of the time series falls in exactly one class:

- ``"engine off"``: the engine is not running (``engine_on`` is 0 where that
  column exists, or its speed and fuel rate are both zero);
- ``"no load"``: running but with no positive brake power (idling with the
  clutch open, overrun with the fuel cut, motored);
- a BSFC band in g/kWh, BSFC = fuel rate / brake power: ``"<200"``,
  ``"200-210"``, ..., ``"300-350"``, ``">=350"`` for the default bands, each
  band ``[lo, hi)``.

Pure numpy; the figures live in ``hesbus_cli.figures``.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np

DEFAULT_BANDS_G_PER_KWH = (200, 210, 220, 230, 250, 300, 350)
ENGINE_OFF = "engine off"
NO_LOAD = "no load"


def _fmt(x: float) -> str:
    return f"{x:g}"


def band_labels(bands_g_per_kwh=DEFAULT_BANDS_G_PER_KWH) -> list[str]:
    """The class labels in order: engine off, no load, then the BSFC bands [g/kWh]."""
    edges = [float(b) for b in bands_g_per_kwh]
    if not edges or any(b <= a for a, b in pairwise(edges)):
        raise ValueError(f"BSFC band edges must be a non-empty rising sequence, got {bands_g_per_kwh!r}")
    labels = [ENGINE_OFF, NO_LOAD, f"<{_fmt(edges[0])}"]
    labels += [f"{_fmt(a)}-{_fmt(b)}" for a, b in pairwise(edges)]
    labels.append(f">={_fmt(edges[-1])}")
    return labels


def bsfc_band_times(engine, speed_rpm, torque_nm, fuel_rate_g_per_s, dt_s,
                    bands_g_per_kwh=DEFAULT_BANDS_G_PER_KWH, *, engine_on=None) -> dict[str, float]:
    """Time [s] the engine spends in each class (see the module docstring).

    ``speed_rpm``, ``torque_nm``, ``fuel_rate_g_per_s`` (g/s), ``dt_s`` (s) and the
    optional ``engine_on`` (truthy where running) are per-interval arrays of one
    length.  ``fuel_rate_g_per_s`` may be ``None``: the fuel rate is then taken from
    ``engine.fuel_rate`` (kg/s) at each point; otherwise ``engine`` is not needed
    and may be ``None``.  Returns an ordered dict label -> seconds; the BSFC band
    edges ``bands_g_per_kwh`` are in g/kWh.
    """
    labels = band_labels(bands_g_per_kwh)
    w_rpm = np.asarray(speed_rpm, dtype=float)
    t = np.asarray(torque_nm, dtype=float)
    dt = np.asarray(dt_s, dtype=float)
    w = w_rpm * (math.pi / 30.0)
    if fuel_rate_g_per_s is None:
        if engine is None:
            raise ValueError("give either the fuel rate or the engine to compute it from")
        f = np.asarray(engine.fuel_rate(w, t), dtype=float) * 1000.0
    else:
        f = np.asarray(fuel_rate_g_per_s, dtype=float)
    arrays = {"speed_rpm": w_rpm, "torque_nm": t, "fuel_rate_g_per_s": f, "dt_s": dt}
    if engine_on is not None:
        arrays["engine_on"] = np.asarray(engine_on).astype(bool)
    n = {k: v.shape for k, v in arrays.items()}
    if len(set(n.values())) != 1 or len(dt.shape) != 1:
        raise ValueError(f"per-interval arrays of one length expected, got shapes {n}")
    if np.any(dt < 0) or not np.all(np.isfinite(dt)):
        raise ValueError("interval lengths dt_s must be finite and non-negative")

    off = (f <= 0) & (w <= 0)
    if engine_on is not None:
        off |= ~arrays["engine_on"]
    p = w * t                                    # brake power [W]
    loaded = ~off & (p > 0)
    no_load = ~off & ~loaded
    with np.errstate(divide="ignore", invalid="ignore"):
        bsfc = np.where(loaded, f * 3.6e6 / np.where(loaded, p, 1.0), np.nan)   # g/kWh
    edges = np.asarray(bands_g_per_kwh, dtype=float)
    # index 0: below the first edge ... len(edges): at or above the last
    k = np.searchsorted(edges, bsfc[loaded], side="right")
    band_t = np.bincount(k, weights=dt[loaded], minlength=len(edges) + 1)
    out = {ENGINE_OFF: float(np.sum(dt[off])), NO_LOAD: float(np.sum(dt[no_load]))}
    out.update({lab: float(x) for lab, x in zip(labels[2:], band_t)})
    return out


def bsfc_band_shares(engine, speed_rpm, torque_nm, fuel_rate_g_per_s, dt_s,
                     bands_g_per_kwh=DEFAULT_BANDS_G_PER_KWH, *, engine_on=None) -> dict[str, float]:
    """Share (0..1) of the cycle time in each class: ``"engine off"``, ``"no load"``
    and the BSFC bands [g/kWh] ``"<200"``, ``"200-210"``, ..., ``">=350"`` (band
    ``[lo, hi)``, BSFC = fuel rate / brake power).  The shares sum to 1.
    Arguments as for ``bsfc_band_times``."""
    times = bsfc_band_times(engine, speed_rpm, torque_nm, fuel_rate_g_per_s, dt_s,
                            bands_g_per_kwh, engine_on=engine_on)
    total = sum(times.values())
    if total <= 0:
        raise ValueError("the cycle has no duration")
    return {k: v / total for k, v in times.items()}


def series_band_shares(series: dict, engine=None,
                       bands_g_per_kwh=DEFAULT_BANDS_G_PER_KWH) -> dict[str, float]:
    """``bsfc_band_shares`` of a ``hesbus_cli.analyses.fuel.time_series`` dict
    (uses its ``engine_on`` column where present)."""
    dt = np.asarray(series["time_end_s"], dtype=float) - np.asarray(series["time_start_s"], dtype=float)
    return bsfc_band_shares(engine, series["engine_speed_rpm"], series["engine_torque_nm"],
                            series.get("fuel_rate_g_per_s"), dt, bands_g_per_kwh,
                            engine_on=series.get("engine_on"))
