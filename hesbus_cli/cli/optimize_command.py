"""``hesbus optimize VEHICLE --cycle C``: the dynamic-programming fuel optimum of a hybrid
(the parallel ones over their storage's level, the HESV over SOC × accumulator pressure),
beside its rule-based strategy and its ECMS (``analyses.optimize``)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hesbus_cli.cli.plausibility import STRICT_HELP, emit_document, gate, warned


@warned
def optimize(vehicle: str = typer.Argument(..., help="bundled hybrid (hev, hhv, hesv) or path to a vehicle "
                                                     "YAML file"),
             cycle: str = typer.Option(..., "--cycle", "-c", help="bundled cycle name or path to a cycle CSV/YAML"),
             grid: Optional[int] = typer.Option(None, "--grid", min=5, max=5001,
                                                help="storage levels on the grid (default: the strategy "
                                                     "file's, 401 for the HEV's SOC, 201 for the HHV's pressure; "
                                                     "the HESV's SOC levels, 81, its pressure's in proportion, 30)"),
             strategy: Optional[str] = typer.Option(
                 None, "--strategy", help="a dynamic_programming (synergy_dynamic_programming for "
                                          "the HESV) strategy file (default: the bus's bundled <vehicle>_dp, else "
                                          "one with its own strategy's storage window)"),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
             out: Optional[Path] = typer.Option(None, "--out", help="write the optimum's time series as CSV"),
             no_compare: bool = typer.Option(False, "--no-compare", help="skip the rule-based and ECMS runs "
                                             "beside the optimum"),
             sets: Optional[list[str]] = typer.Option(
                 None, "--set", help="set a value of the vehicle file by dotted key path before it is validated, "
                                     "PATH=VALUE (VALUE read as YAML), e.g. chassis.mass_kg=18000; repeatable"),
             strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """The least fuel the bus can burn on the cycle with its storage back where it began
    (dynamic programming over the storage level, both for the HESV, and the engine's on/off
    state), and how far
    the rule-based strategy and the ECMS are from it."""
    from hesbus_cli import api
    from hesbus_cli.io.output_files import check_writable, csv_text, write_atomic

    check_writable(out, "--out file")
    overrides = api.parse_sets(sets)
    run = api.optimize(vehicle, cycle, grid=grid, strategy=strategy, set=overrides, compare=not no_compare)
    gate(strict)
    doc = dict(run.summary)
    if overrides:
        doc["set"] = overrides
    if out is not None:
        write_atomic(out, csv_text(run.columns))
    if json_out:
        emit_document(doc)
    else:
        from hesbus_cli.cli.render import optimize_table
        optimize_table(doc)


def register(app: typer.Typer) -> None:
    app.command("optimize")(optimize)
