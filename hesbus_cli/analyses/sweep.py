"""Sweeps: every vehicle of a sweep file on every cycle at the parameter values its
design picks, run in worker processes (or on a Dask cluster), one CSV row per run.

One run is ``load_vehicle(vehicle, overrides={path: value, ...})``, then
``simulation.run`` as the file asks (charge balanced where its strategy says how),
then ``analyses.fuel.summary``; the sweep's outputs are keys of that summary.

- A parameter whose sections do not exist in a vehicle file (``components.battery.*``
  on a diesel bus) is skipped for that vehicle: its design points are projected on
  the parameters it has (duplicates dropped), its rows leave the column empty and
  name the parameter in ``skipped``.  A parameter no vehicle has is a mistake in the
  sweep file (exit 2).
- A run that fails (an invalid combination, a hybrid whose charge cannot be
  balanced on the cycle) is a row with ``status: failed`` and its message in
  ``error``; it never stops the sweep.  (The balance is not silently replaced by
  a single pass, as ``simulate`` does: a sweep's row is what its file asks or a
  failure.)
- An output key a run's summary does not give (a battery figure of a diesel bus)
  is an empty cell; sweep.json lists the outputs no run gave.
- Sobol and Latin hypercube designs (``scipy.stats.qmc``) are drawn with the fixed
  seed ``SEED``, scrambled, so the same file gives the same runs.
- Rows are appended one whole line per ``write`` as runs finish, so a sweep killed
  at any moment keeps every finished row and never half of one; ``resume`` drops a
  trailing partial line and runs only the missing run ids.  A finished sweep's
  file is rewritten (atomically) in run order, so one worker, several or Dask give
  the same file.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import time
from pathlib import Path

from hesbus_cli.errors import InputError

SEED = 14                 # the Sobol and Latin hypercube designs' seed (the tracker's issue 14)
RESULTS = "results.csv"
RECORD = "sweep.json"
FIXED_COLUMNS = ("run", "run_id", "vehicle", "cycle")
STATUS_COLUMNS = ("status", "error", "skipped", "warnings")
INSTALL_DASK = "pip install 'hesbus[distributed]'"


# -- the design ----------------------------------------------------------------------

def design_points(spec) -> list[dict]:
    """The parameter values of each point of the design, in the design's order
    (a dict path -> value; one_at_a_time's points set only the parameter varied,
    the first point being the vehicle files as they stand)."""
    paths = list(spec.parameters)
    if not paths:
        return [{}]
    values = {p: spec.values(p) for p in paths}
    if spec.design == "grid":
        return [dict(zip(paths, combo)) for combo in itertools.product(*(values[p] for p in paths))]
    if spec.design == "one_at_a_time":
        return [{}] + [{p: v} for p in paths for v in values[p]]
    from scipy.stats import qmc
    import warnings

    d = len(paths)
    if spec.design == "sobol":
        sampler = qmc.Sobol(d, scramble=True, seed=SEED)
    else:
        sampler = qmc.LatinHypercube(d, seed=SEED)
    with warnings.catch_warnings():   # Sobol's balance warning for a sample count not a power of two
        warnings.simplefilter("ignore")
        unit = sampler.random(spec.samples)
    lo = [float(min(values[p])) for p in paths]
    hi = [float(max(values[p])) for p in paths]
    return [{p: lo[j] + float(u[j]) * (hi[j] - lo[j]) for j, p in enumerate(paths)} for u in unit]


def _resolve(kind: str, name: str, base: Path) -> str:
    """A bundled short name as it is, a path relative to the sweep file made absolute."""
    from hesbus_cli import bundled

    if bundled.looks_like_path(name) and not Path(name).is_absolute():
        name = str((base / name).resolve())
    bundled.resolve(kind, name, what=kind[:-1])       # refused up front when it does not exist
    return name


def _run_id(vehicle: str, cycle: str, values: dict) -> str:
    key = json.dumps([vehicle, cycle, sorted(values.items())], default=repr)
    return hashlib.sha256(key.encode()).hexdigest()[:12]


def plan(spec, spec_path: Path):
    """Every run of the sweep in order: (run, run_id, vehicle, cycle, vehicle file,
    cycle file, values, skipped); and per vehicle the parameters it skips."""
    from hesbus_cli.io.yaml_source import load_yaml
    from hesbus_cli.loader.vehicle_files import missing_sections

    base = Path(spec_path).resolve().parent
    points = design_points(spec)
    paths = list(spec.parameters)
    vfiles = {v: _resolve("vehicles", v, base) for v in spec.vehicles}
    cfiles = {c: _resolve("cycles", c, base) for c in spec.cycles}
    skipped = {}
    for v, f in vfiles.items():
        skipped[v] = missing_sections(f, paths)
    nowhere = [p for p in paths if all(p in s for s in skipped.values())]
    if nowhere:
        raise load_yaml(spec_path, "sweep").error(
            ["parameters", nowhere[0]], f"parameter {nowhere[0]!r} does not exist in any of the vehicles "
            f"({', '.join(spec.vehicles)}): its sections are not in their files")
    runs = []
    for v in spec.vehicles:
        seen = set()
        own = [p for p in paths if p not in skipped[v]]
        projected = []
        for pt in points:
            q = {p: pt[p] for p in own if p in pt}
            key = json.dumps(sorted(q.items()), default=repr)
            if key not in seen:
                seen.add(key)
                projected.append(q)
        for c in spec.cycles:
            for q in projected:
                runs.append((len(runs), _run_id(v, c, q), v, c, vfiles[v], cfiles[c], q, skipped[v]))
    return runs, skipped


# -- one run, and a chunk of runs in a worker ------------------------------------------

_CYCLES: dict = {}


def _cell(x):
    if x is None:
        return ""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return "" if math.isnan(x) else repr(x)
    if isinstance(x, (dict, list)):
        return json.dumps(x, sort_keys=True, default=str)
    return str(x)


def _one_line(text: str) -> str:
    return " | ".join(part.strip() for part in str(text).splitlines() if part.strip())


def run_one(vehicle_file: str, cycle_file: str, values: dict, outputs: list) -> dict:
    """One run's status, error, warnings and outputs (as CSV cells)."""
    from hesbus_cli.errors import collecting_warnings
    from hesbus_cli.analyses.fuel import summary
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run
    from hesbus_cli.simulation.balance import BalanceError

    out = {k: "" for k in outputs}
    with collecting_warnings() as found:
        try:
            if cycle_file not in _CYCLES:
                _CYCLES[cycle_file] = load_cycle(cycle_file)
            graph = load_vehicle(vehicle_file, overrides=dict(values))
            s = summary(run(graph, _CYCLES[cycle_file]))
            out.update({k: _cell(s.get(k)) for k in outputs})
            status, error = "ok", ""
        except BalanceError as exc:
            from hesbus_cli.analyses.compare import BALANCE_WAY_OUT

            status, error = "failed", f"charge balance not reached: {exc}; {BALANCE_WAY_OUT}"
        except Exception as exc:      # an invalid combination, a model that cannot run: the row says so
            status, error = "failed", (str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}")
    warnings = "; ".join(f"{w.code}: {w.message}" for w in found) if found else ""
    return {"status": status, "error": _one_line(error), "warnings": _one_line(warnings), **out}


def run_chunk(chunk: list, outputs: list) -> list:
    """Run a chunk of (run, run_id, vehicle, cycle, vehicle file, cycle file, values,
    skipped) in this process; returns their rows (dicts of CSV cells)."""
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    rows = []
    for run, run_id, v, c, vf, cf, values, skipped in chunk:
        row = {"run": str(run), "run_id": run_id, "vehicle": v, "cycle": c}
        row.update({p: _cell(x) for p, x in values.items()})
        res = run_one(vf, cf, values, outputs)
        row.update({"status": res.pop("status"), "error": res.pop("error"),
                    "skipped": " ".join(skipped), "warnings": res.pop("warnings")})
        row.update(res)
        rows.append(row)
    return rows


# -- the results file -------------------------------------------------------------------

def columns(spec) -> list[str]:
    return [*FIXED_COLUMNS, *spec.parameters, *STATUS_COLUMNS, *spec.outputs]


def _line(cols, row: dict) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([row.get(c, "") for c in cols])
    return buf.getvalue()


def _finished(path: Path, cols: list) -> set:
    """The run ids of the complete rows of a results file, after dropping a trailing
    partial line (a sweep killed in the middle of a write); refuses another sweep's file."""
    with open(path, "rb+") as f:
        data = f.read()
        end = data.rfind(b"\n") + 1
        if end != len(data):
            f.truncate(end)
    text = data[:end].decode()
    lines = text.splitlines()
    if not lines:
        return set()
    header = next(csv.reader([lines[0]]))
    if header != cols:
        raise InputError(f"{path}: its columns are not this sweep file's; give another --out folder "
                         "or drop --resume", file=path)
    k = cols.index("run_id")
    return {r[k] for r in csv.reader(lines[1:]) if len(r) == len(cols)}


def _sort_file(path: Path) -> None:
    """Rewrite the results in run order (atomically: a kill leaves the old file or the new)."""
    with open(path, newline="") as f:
        header = f.readline()
        lines = f.readlines()
    lines.sort(key=lambda ln: int(ln.split(",", 1)[0]))
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        f.write(header)
        f.writelines(lines)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _write_record(out_dir: Path, doc: dict) -> None:
    tmp = out_dir / (RECORD + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, default=str) + "\n")
    os.replace(tmp, out_dir / RECORD)


# -- executors ---------------------------------------------------------------------------

def _chunks(runs: list, n_workers: int) -> list:
    """Chunks of about a fortieth of the runs per worker (a worker caches the cycles it
    loads; each run reads and checks its vehicle file with its values set), at most 64
    runs, so that results arrive steadily."""
    size = max(1, min(64, math.ceil(len(runs) / (max(1, n_workers) * 40))))
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def _local(chunks, outputs, workers):
    if workers == 1:
        for ch in chunks:
            yield run_chunk(ch, outputs)
        return
    import concurrent.futures as cf
    import multiprocessing

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        ctx = multiprocessing.get_context("forkserver")
    except ValueError:
        ctx = None
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        # a few chunks per worker in flight, not the whole sweep pickled into the pool's queue
        pending = iter(chunks)
        running = {pool.submit(run_chunk, ch, outputs) for ch in itertools.islice(pending, 3 * workers)}
        while running:
            finished, running = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                for ch in itertools.islice(pending, 1):
                    running.add(pool.submit(run_chunk, ch, outputs))
                yield fut.result()
    except BaseException:
        # Ctrl-C (or an error): what has not started is dropped, the finished rows are kept
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def dask_client(address: str):
    """A ``dask.distributed`` client of a cluster (``local``: one started on this machine)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError(f"--dask needs Dask's distributed scheduler, which is not installed: "
                         f"{INSTALL_DASK}") from None
    if address == "local":
        return Client(LocalCluster(processes=True))
    return Client(address)


def _dask(chunks, outputs, address):
    from dask.distributed import as_completed

    client = dask_client(address)
    try:
        futures = client.map(run_chunk, chunks, outputs=outputs, pure=False)
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()


# -- the sweep -------------------------------------------------------------------------

def run_sweep(spec_path, out_dir, *, workers=None, dask=None, resume=False, progress=None) -> dict:
    """Run the sweep file ``spec_path`` into the folder ``out_dir`` (results.csv and
    sweep.json); ``workers`` processes on this machine (default: one per core) or the
    Dask cluster at ``dask`` (``"local"`` starts one); ``resume`` runs only the rows
    missing from an earlier run's results.csv.  ``progress(done, total, failed)``
    is called as rows arrive.  Returns the summary (counts, files, seconds)."""
    from hesbus_cli import __version__
    from hesbus_cli.io.sweep_files import load_sweep

    spec_path = Path(spec_path)
    spec = load_sweep(spec_path)
    out_dir = Path(out_dir)
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}: give at least 1")
    if dask is not None:
        dask_client_check()
    runs, skipped = plan(spec, spec_path)
    cols = columns(spec)
    results = out_dir / RESULTS
    spec_doc = spec.model_dump(mode="json", by_alias=True, exclude_none=True)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {str(out_dir)!r} is a file, expected a folder")
    done_ids: set = set()
    if resume and results.exists():
        rec = out_dir / RECORD
        if rec.exists():
            try:
                before = json.loads(rec.read_text()).get("spec")
            except ValueError:
                before = None
            if before is not None and before != spec_doc:
                raise InputError(f"{out_dir}: its sweep was run from another sweep file (sweep.json's spec "
                                 "differs); give another --out folder or drop --resume", file=spec_path)
        done_ids = _finished(results, cols)
    elif results.exists() and not resume:
        raise InputError(f"--out {str(out_dir)!r} holds a sweep's results.csv; give --resume to complete "
                         "it or another folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    todo = [r for r in runs if r[1] not in done_ids]
    record = {
        "kind": "sweep_record", "hesbus_version": __version__, "spec_file": str(spec_path),
        "spec": spec_doc, "seed": SEED if spec.design in ("sobol", "latin_hypercube") else None,
        "skipped_parameters": {v: s for v, s in skipped.items() if s},
        "runs": len(runs), "finished": len(runs) - len(todo), "ok": None, "failed": None, "complete": False,
    }
    _write_record(out_dir, record)
    n_workers = workers or os.cpu_count() or 1
    start = time.perf_counter()
    fd = os.open(results, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    failed_new = 0
    try:
        if os.fstat(fd).st_size == 0:
            os.write(fd, _line(cols, {c: c for c in cols}).encode())
        done = len(runs) - len(todo)
        if progress is not None:
            progress(done, len(runs), 0)
        chunks = _chunks(todo, 1 if dask is None and n_workers == 1 else n_workers)
        source = _dask(chunks, spec.outputs, dask) if dask is not None else _local(chunks, spec.outputs,
                                                                                   n_workers)
        for rows in source:
            for row in rows:
                os.write(fd, _line(cols, row).encode())      # one whole line per write
                failed_new += row["status"] != "ok"
            done += len(rows)
            if progress is not None:
                progress(done, len(runs), failed_new)
    finally:
        os.close(fd)
    _sort_file(results)
    ok = failed = 0
    given = set()
    with open(results, newline="") as f:
        reader = csv.DictReader(f)
        for row in reader:
            if row["status"] == "ok":
                ok += 1
                given.update(k for k in spec.outputs if row.get(k, "") != "")
            else:
                failed += 1
    record.update({"finished": ok + failed, "ok": ok, "failed": failed, "complete": ok + failed == len(runs),
                   "outputs_never_given": [k for k in spec.outputs if k not in given]})
    _write_record(out_dir, record)
    return {"runs": len(runs), "ran": len(todo), "resumed": len(runs) - len(todo), "ok": ok, "failed": failed,
            "skipped_parameters": record["skipped_parameters"],
            "outputs_never_given": record["outputs_never_given"],
            "seconds": time.perf_counter() - start,
            "results": str(results), "record": str(out_dir / RECORD)}


def dask_client_check() -> None:
    """Refuse ``--dask`` up front (exit 2, how to install it) when Dask is missing."""
    import importlib.util

    if importlib.util.find_spec("dask") is None or importlib.util.find_spec("dask.distributed") is None:
        raise InputError(f"--dask needs Dask's distributed scheduler, which is not installed: {INSTALL_DASK}")
