#!/usr/bin/env python3
"""Fit the bundled electric-machine loss model to the 187 kW bus traction motor map.

Reference: ADVISOR ``MC_AC187`` (BAE HybriDrive for the Orion VI hybrid city
bus), ``../shared/data/maps/motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw_*``
(PROVENANCE.md §3.1).  It is the only public map here of a bus traction
machine of the paper's size (111 kW / 642 N·m): same torque class (658 N·m),
built for the same duty.  Its caveats: the efficiency table is the
Westinghouse 75 kW table on rescaled axes; the zero-speed row and zero-torque
column are a 0.7 placeholder, which the fit leaves out.

Loss model (power lost between shaft and DC bus, motoring and generating)::

    P_loss = c0 + c1·ω + c2·ω² + c3·T²

c0: constant (inverter, auxiliaries), c1·ω: iron hysteresis and bearing
friction, c2·ω²: eddy currents and windage, c3·T²: copper (I ∝ T).  All
coefficients are kept ≥ 0 (non-negative least squares), weighted so that the
residual is the efficiency error.  Motoring efficiency = P/(P + P_loss),
generating = (P − P_loss)/P.

Usage: python tools/fit_machine_losses.py [--data ../shared/data] [--out maps/...]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.optimize import nnls

ROOT = Path(__file__).resolve().parents[1]
STEM = "motor_advisor_mc_ac187_bae_hybridrive_orion6_187kw"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--out", type=Path, default=ROOT / "maps" / "machine_ac187_losses.yaml")
    args = ap.parse_args(argv)
    d = np.genfromtxt(args.data / "maps" / f"{STEM}_eff.csv", delimiter=",", names=True)
    mt = np.genfromtxt(args.data / "maps" / f"{STEM}_max_torque.csv", delimiter=",", names=True)
    n, t, eff = d["speed_rpm"], d["torque_nm"], d["efficiency"]
    w = n * math.pi / 30
    tmax = np.interp(n, mt["speed_rpm"], mt["max_torque_nm"])
    fit = (n > 0) & (t != 0) & (np.abs(t) <= tmax * 1.001)
    p = np.abs(t * w)
    loss = np.where(t > 0, p / eff - p, p * (1 - eff))
    A = np.column_stack([np.ones_like(w), w, w ** 2, t ** 2])
    # residual in loss divided by (P + loss) ~ efficiency error
    wts = 1.0 / (p[fit] + loss[fit])
    scale = np.abs(A[fit]).max(axis=0)
    c_scaled, _ = nnls((A[fit] / scale) * wts[:, None], loss[fit] * wts)
    c = c_scaled / scale
    pred_loss = A @ c
    pred = np.where(t > 0, p / (p + pred_loss), (p - pred_loss) / np.where(p > 0, p, 1))
    err = np.abs(pred - eff)[fit] * 100
    rated_t = float(mt["max_torque_nm"].max())
    rated_p = float(np.max(mt["max_torque_nm"] * mt["speed_rpm"] * math.pi / 30))
    text = f"""# Fitted loss model of an electric machine: written by tools/fit_machine_losses.py.
# Do not edit by hand; re-run the script (it reads ../shared/data) instead.
kind: machine_model
name: machine_ac187_losses
description: >-
  Loss model P_loss = c0 + c1 w + c2 w^2 + c3 T^2 of a 187 kW AC induction bus traction
  machine with its inverter, fitted to ADVISOR MC_AC187 (BAE HybriDrive, Orion VI hybrid bus).
  Scale it in a vehicle file (scaling) to another rating.
reference:
  map: ADVISOR MC_AC187 (shared/data/maps/{STEM}_*.csv)
  why: the only public map of a bus traction machine of the paper's torque class (658 vs 642 N*m)
  caveat: its efficiency table is the Westinghouse 75 kW table on rescaled axes ("best guess based on limited data")
envelope:
  max_torque_nm: {rated_t:.3f}
  max_power_kw: {rated_p / 1000:.3f}
  max_speed_rpm: {float(mt['speed_rpm'].max()):.1f}
loss_model:
  constant_w: {c[0]:.6g}
  per_rad_s_w: {c[1]:.6g}
  per_rad_s_squared_w: {c[2]:.6g}
  per_nm_squared_w: {c[3]:.6g}
fit:
  method: non-negative least squares on loss power weighted by 1/(P + loss), points with speed > 0, torque != 0, inside the torque envelope
  points: {int(fit.sum())}
  efficiency_error_points_pct: {{mean_abs: {err.mean():.2f}, p95_abs: {np.percentile(err, 95):.2f}, max_abs: {err.max():.2f}}}
  peak_efficiency_model: {pred[fit].max():.4f}
  peak_efficiency_reference: {eff[fit].max():.4f}
"""
    args.out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
