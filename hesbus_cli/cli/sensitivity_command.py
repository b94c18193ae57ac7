"""``hesbus sensitivity VEHICLE --cycle C --vary PATH=LOW:HIGH``: which assumptions move a result most
(``analyses.sensitivity``)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from hesbus_cli.cli.plausibility import STRICT_HELP, emit_document, gate, warned

FILES = ("sensitivity.csv", "sensitivity.png")


@warned
def sensitivity(vehicle: str = typer.Argument(..., help="bundled vehicle name (tv, hhv, hev, hesv, bev) "
                                                        "or path to a vehicle YAML file"),
                cycle: str = typer.Option(..., "--cycle", "-c", help="bundled cycle name or path to a cycle CSV/YAML"),
                vary: list[str] = typer.Option(
                    ..., "--vary", help="a value of the vehicle file by dotted key path and the range to run it "
                                        "over, PATH=LOW:HIGH (each read as YAML), e.g. chassis.mass_kg=12000:19000; "
                                        "repeatable"),
                out: Optional[Path] = typer.Option(
                    None, "--out", help="folder to write sensitivity.csv and sensitivity.png (tornado chart)"),
                sort: str = typer.Option("fuel", "--sort", help="output the table is sorted by: fuel, "
                                         "battery_life_cycles, accel_0_40_s or max_grade_15kmh_pct"),
                balance: Optional[bool] = typer.Option(
                    None, "--balance/--no-balance", help="hybrids: charge balancing (default: as the file says)"),
                json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
                strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """One value at a time from the file's own to LOW and to HIGH: the change of fuel (equivalent
    fuel for hybrids), battery life, 0-40 km/h time and maximum grade, sorted by effect."""
    from hesbus_cli import api
    from hesbus_cli.analyses.sensitivity import parse_varies, rows
    from hesbus_cli.io.output_files import check_out_folder, csv_text, make_folder, rows_to_columns, write_atomic

    out_dir = check_out_folder(out, "--out folder", FILES)
    doc = api.sensitivity(vehicle, cycle, parse_varies(vary), balance=balance, sort=sort)
    gate(strict)
    if out_dir is not None:
        from hesbus_cli.figures.plots import sensitivity_chart

        make_folder(out_dir)
        write_atomic(out_dir / "sensitivity.csv", csv_text(rows_to_columns(rows(doc))))
        sensitivity_chart(out_dir / "sensitivity.png", doc)
    if json_out:
        emit_document(doc)
    else:
        _table(doc)


def _num(x, fmt="{:.4g}") -> str:
    return "-" if x is None else fmt.format(x)


def _pct(x) -> str:
    return "-" if x is None else f"{x:+.1f}"


def _table(doc: dict) -> None:
    from hesbus_cli.figures.plots import SENSITIVITY_LABELS

    outputs = doc["outputs"]
    names = [SENSITIVITY_LABELS.get(doc["fuel_output"] if o == "fuel" else o, o) for o in outputs]
    lines = [f"{doc['vehicle']} on {doc['cycle']}: one value at a time, change in % of the baseline "
             f"at LOW / HIGH, sorted by the effect on {names[outputs.index(doc['sort'])]}",
             "baseline: " + ", ".join(f"{n} {_num(doc['baseline'][o])}" for n, o in zip(names, outputs))]
    head = ["parameter", "file", "LOW:HIGH"] + names
    body = []
    for p in doc["parameters"]:
        cells = [p["path"], _num(p["file_value"], "{}") if p["file_value"] is not None else "(default)",
                 f"{p['low']}:{p['high']}"]
        for o in outputs:
            r = p["results"][o]
            cells.append(f"{_pct(r['change_low_pct'])} / {_pct(r['change_high_pct'])}")
        body.append(cells)
    widths = [max(len(str(c)) for c in col) for col in zip(head, *body)]
    for row in [head, *body]:
        lines.append("  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip())
    not_bal = [p["path"] for p in doc["parameters"] if False in (p["balanced_low"], p["balanced_high"])]
    if doc["baseline_balanced"] is False or not_bal:
        lines.append("charge balance not reached (single passes) for: "
                     + ", ".join((["the baseline"] if doc["baseline_balanced"] is False else []) + not_bal))
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()


def register(app: typer.Typer) -> None:
    app.command("sensitivity")(sensitivity)
