"""Drive cycles: a speed trace over time, with an optional road grade.

Two file forms:

- CSV given by path: ``time_s,speed_kmh[,grade_pct]`` (a measured or standard
  trace, sample by sample);
- the project's own YAML description: knots ``[time_s, speed_kmh]`` (or
  ``[time_s, speed_kmh, grade_pct]``) joined by straight lines and sampled at
  ``sample_period_s`` (see ``hesbus cycles simplify``).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hesbus_cli.errors import MAX_ERRORS, InputError, InputErrors, warn
from hesbus_cli.io.yaml_source import read_text

CSV_COLUMNS = ("time_s", "speed_kmh", "grade_pct")
REQUIRED_COLUMNS = ("time_s", "speed_kmh")
MAX_SPEED_KMH = 400.0
MAX_GRADE_PCT = 60.0
MAX_DURATION_S = 7 * 24 * 3600.0


@dataclass(frozen=True)
class Cycle:
    """A drive cycle sampled at its own time steps.  SI inside."""

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    grade: np.ndarray  # rise over run [-] at each sample
    source: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed_mps * 3.6

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def distance_m(self) -> float:
        return float(np.sum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1]) * np.diff(self.time_s)))


def _check_trace(t, v_kmh, g_pct, file, where_of_row, errors=()):
    """Physical checks shared by both file forms; ``where_of_row(i)`` names row i.  Every
    bad row is reported (up to ``errors.MAX_ERRORS``, with ``errors``, the mistakes found
    before), one mistake per row."""
    n = len(t)
    if n < 2 and not errors:
        raise InputError(f"a cycle needs at least two samples, found {n}", file=file)
    found = list(errors)
    for i in range(n):
        problem = None
        if not math.isfinite(t[i]):
            problem = f"time_s is not a finite number ({t[i]})"
        elif not math.isfinite(v_kmh[i]) or v_kmh[i] < 0:
            problem = f"speed_kmh must be a finite number >= 0, got {v_kmh[i]}"
        elif v_kmh[i] > MAX_SPEED_KMH:
            problem = f"speed_kmh {v_kmh[i]} is above {MAX_SPEED_KMH:g} km/h; is the column in another unit?"
        elif not math.isfinite(g_pct[i]) or abs(g_pct[i]) > MAX_GRADE_PCT:
            problem = f"grade_pct must be finite and within ±{MAX_GRADE_PCT:g} %, got {g_pct[i]}"
        elif i and t[i] <= t[i - 1]:
            what = "repeats" if t[i] == t[i - 1] else "goes backwards"
            problem = f"time_s {what} ({t[i - 1]:g} then {t[i]:g}); time must increase"
        if problem is not None:
            found.append(InputError(problem, file=file, **where_of_row(i)))
    if not found and t[-1] - t[0] > MAX_DURATION_S:
        raise InputError(f"the cycle lasts {t[-1] - t[0]:g} s, more than a week; "
                         "is time_s in another unit?", file=file)
    found.sort(key=lambda e: e.line or 0)
    if len(found) == 1:
        raise found[0]
    if found:
        raise InputErrors(found)


# a step this much longer than the trace's typical step, and over LONG_STEP_S, is
# most likely a logger's dropout (the bus is taken to change speed evenly across it)
LONG_STEP_FACTOR = 5.0
LONG_STEP_S = 10.0


def _warn_long_steps(t, file, line_no):
    dt = np.diff(np.asarray(t, dtype=float))
    typical = float(np.median(dt))
    long = np.flatnonzero((dt > LONG_STEP_S) & (dt > LONG_STEP_FACTOR * typical))
    for i in long[:MAX_ERRORS]:
        warn("cycle_step_long", f"a step of {dt[i]:g} s from {t[i]:g} s to {t[i + 1]:g} s, against the "
             f"trace's typical {typical:g} s: a gap in the recording? (it is taken as one even "
             "change of speed)", file=file, where="time_s", line=line_no[i + 1])
    if len(long) > MAX_ERRORS:
        warn("cycle_step_long", f"and {len(long) - MAX_ERRORS} more steps over {LONG_STEP_S:g} s",
             file=file, where="time_s")


def read_cycle_csv(path: str | Path, name: str | None = None) -> Cycle:
    path = Path(path)
    text = read_text(path, "cycle CSV")
    lines = text.splitlines()
    rows = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise InputError("is empty; expected a header 'time_s,speed_kmh[,grade_pct]' and rows",
                         file=path)
    header_line, header = rows[0]
    for sep, sep_name in ((";", "semicolons"), ("\t", "tabs")):
        if sep in header and "," not in header:
            raise InputError(f"the columns are separated by {sep_name}; hesbus reads comma-separated values "
                             "with a point as the decimal mark (header 'time_s,speed_kmh[,grade_pct]'): "
                             "save the file with ',' as the separator", file=path, line=header_line)
    columns = [c.strip() for c in header.split(",")]
    for c in columns:
        if c not in CSV_COLUMNS:
            close = difflib.get_close_matches(c, CSV_COLUMNS, n=1, cutoff=0.4)
            hint = f" (did you mean {close[0]!r}? convert the values to that unit)" if close else ""
            raise InputError(f"unknown column {c!r}{hint}; expected columns "
                             f"time_s, speed_kmh and optionally grade_pct", file=path, line=header_line)
    for c in REQUIRED_COLUMNS:
        if c not in columns:
            raise InputError(f"missing column {c!r}; expected header 'time_s,speed_kmh[,grade_pct]'",
                             file=path, line=header_line)
    if len(set(columns)) != len(columns):
        raise InputError("a column appears twice in the header", file=path, line=header_line)
    it, iv = columns.index("time_s"), columns.index("speed_kmh")
    ig = columns.index("grade_pct") if "grade_pct" in columns else None
    t, v, g, line_no = [], [], [], []
    bad = []
    for ln, row in rows[1:]:
        cells = [c.strip() for c in row.split(",")]
        if len(cells) != len(columns):
            bad.append(InputError(f"expected {len(columns)} values ({', '.join(columns)}), found {len(cells)}",
                                  file=path, line=ln))
            continue
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            word = next(c for c in cells if not _is_float(c))
            bad.append(InputError(f"{word!r} is not a number", file=path, line=ln))
            continue
        t.append(vals[it])
        v.append(vals[iv])
        g.append(vals[ig] if ig is not None else 0.0)
        line_no.append(ln)
    _check_trace(t, v, g, path, lambda i: {"line": line_no[i]}, bad)
    _warn_long_steps(t, path, line_no)
    return Cycle(name=name or path.stem, time_s=np.array(t), speed_mps=np.array(v) / 3.6,
                 grade=np.array(g) / 100.0, source=f"CSV trace {path}")


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def read_cycle_yaml(path: str | Path, name: str | None = None) -> Cycle:
    from hesbus_cli.io.schema import read_spec
    from hesbus_cli.io.specs import CycleSpec

    doc, spec = read_spec(path, "cycle description", CycleSpec, "kind: drive_cycle and knots")
    knots = spec.knots_time_s_speed_kmh
    t = [k[0] for k in knots]
    v = [k[1] for k in knots]
    g = [k[2] if len(k) > 2 else 0.0 for k in knots]
    _check_trace(t, v, g, doc.path,
                 lambda i: {"where": f"knots_time_s_speed_kmh[{i}]",
                            "line": doc.line_of(["knots_time_s_speed_kmh", i])})
    tk, vk, gk = np.array(t), np.array(v), np.array(g)
    ts = sample_times(tk[0], tk[-1], spec.sample_period_s)
    return Cycle(name=name or spec.name, time_s=ts, speed_mps=np.interp(ts, tk, vk) / 3.6,
                 grade=np.interp(ts, tk, gk) / 100.0, source=spec.source,
                 meta={"title": spec.title, "tolerance_kmh": spec.tolerance_kmh,
                       "knots": len(knots)})


def sample_times(t0: float, t1: float, period: float) -> np.ndarray:
    n = int(math.floor((t1 - t0) / period + 1e-9))
    ts = t0 + period * np.arange(n + 1)
    if t1 - ts[-1] > 1e-9:
        ts = np.append(ts, t1)
    return ts


def read_cycle(path: str | Path, name: str | None = None) -> Cycle:
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return read_cycle_csv(path, name)
    if path.suffix.lower() in (".yaml", ".yml"):
        return read_cycle_yaml(path, name)
    raise InputError("unknown cycle file type; expected .csv (time_s,speed_kmh) or .yaml", file=path)


def load_cycle(name_or_path: str) -> Cycle:
    """A bundled cycle by short name (``ccbc``) or a cycle file by path."""
    from hesbus_cli import bundled

    path = bundled.resolve("cycles", name_or_path, what="cycle")
    short = name_or_path if not bundled.looks_like_path(name_or_path) else None
    return read_cycle(path, name=short)


def cycle_description_yaml(name: str, title: str, source: str, tolerance_kmh: float,
                           sample_period_s: float, reference_file: str, reference: dict,
                           simplified: dict, knots_t, knots_v, notes: str | None = None) -> str:
    """The text of a bundled cycle description (see ``hesbus cycles simplify``)."""
    def q(text):
        return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = [
        "# Drive cycle description written by `hesbus cycles simplify`: straight lines",
        "# between knots; every sample of the reference trace lies within tolerance_kmh.",
        "kind: drive_cycle",
        f"name: {name}",
        f"title: {q(title)}",
        f"source: {q(source)}",
    ]
    if notes:
        lines.append(f"notes: {q(notes)}")
    lines += [
        f"sample_period_s: {sample_period_s:g}",
        f"tolerance_kmh: {tolerance_kmh:g}",
        "reference:",
        f"  file: {q(reference_file)}",
        f"  samples: {reference['samples']}",
        f"  distance_km: {reference['distance_km']:.5f}",
        f"  positive_kinetic_energy_m_per_s2: {reference['positive_kinetic_energy_m_per_s2']:.5f}",
        f"  max_speed_kmh: {reference['max_speed_kmh']:.3f}",
        "simplified:",
        f"  knots: {len(knots_t)}",
        f"  distance_km: {simplified['distance_km']:.5f}",
        f"  positive_kinetic_energy_m_per_s2: {simplified['positive_kinetic_energy_m_per_s2']:.5f}",
        f"  max_deviation_kmh: {simplified['max_deviation_kmh']:.4f}",
        f"  distance_error_pct: {simplified['distance_error_pct']:.4f}",
        "knots_time_s_speed_kmh:",
    ]
    lines += [f"  - [{t:.10g}, {v:.6g}]" for t, v in zip(knots_t, knots_v)]
    return "\n".join(lines) + "\n"
