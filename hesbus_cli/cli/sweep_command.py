"""``hesbus sweep SPEC.yaml --out DIR``: many runs from one sweep file (``analyses.sweep``)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer


def sweep(spec: Path = typer.Argument(..., help="sweep file (kind: sweep; hesbus schema sweep prints its schema)"),
          out: Path = typer.Option(..., "--out", help="folder for results.csv and sweep.json"),
          workers: Optional[int] = typer.Option(
              None, "--workers", help="worker processes on this machine (default: one per core)"),
          dask: Optional[str] = typer.Option(
              None, "--dask", help="run on the Dask distributed cluster at ADDRESS (local: start one here); "
                                   "needs pip install 'hesbus[distributed]'", metavar="ADDRESS"),
          resume: bool = typer.Option(False, "--resume", help="run only the rows missing from DIR/results.csv")):
    """Run every vehicle of a sweep file on every cycle at the parameter values of its design:
    one row per run in DIR/results.csv, written as runs finish (a failed run is a row with its error)."""
    try:
        result = _run(spec, out, workers, dask, resume)
    except KeyboardInterrupt:
        sys.stderr.write(f"hesbus: sweep interrupted; the finished rows are in {out / 'results.csv'}: "
                         f"hesbus sweep {spec} --out {out} --resume runs the rest\n")
        raise typer.Exit(130)
    _summary(result)


def _run(spec, out, workers, dask, resume):
    from hesbus_cli.analyses.sweep import run_sweep

    if sys.stdout.isatty():
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                                   TimeRemainingColumn)

        with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("elapsed"),
                      TimeRemainingColumn(), TextColumn("left"), TextColumn("{task.fields[failed]} failed")) as bar:
            task = bar.add_task("sweep", total=None, rate="", failed=0)
            clock = {}

            def progress(done, total, failed):
                import time

                t = time.perf_counter()
                clock.setdefault("start", (t, done))
                t0, d0 = clock["start"]
                rate = f"{(done - d0) / (t - t0):.1f} runs/s" if t > t0 and done > d0 else ""
                bar.update(task, completed=done, total=total, rate=rate, failed=failed)

            result = run_sweep(spec, out, workers=workers, dask=dask, resume=resume, progress=progress)
        return result
    return run_sweep(spec, out, workers=workers, dask=dask, resume=resume)


def _summary(result: dict) -> None:
    lines = [f"{result['runs']} runs: {result['ok']} ok, {result['failed']} failed"
             + (f" ({result['resumed']} from before, {result['ran']} run now)" if result["resumed"] else "")
             + f" in {result['seconds']:.1f} s; {result['results']}, {result['record']}"]
    for vehicle, paths in result["skipped_parameters"].items():
        lines.append(f"{vehicle}: {', '.join(paths)} skipped (not in its file)")
    if result["outputs_never_given"]:
        lines.append(f"outputs no run gave (empty columns): {', '.join(result['outputs_never_given'])}")
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep)
