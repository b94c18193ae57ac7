"""``hesbus schema`` and ``hesbus new``: the JSON Schemas of the file kinds, and starting vehicle files."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from hesbus_cli.errors import InputError

SCHEMA_KINDS = "vehicle, cycle, strategy, strategy_file, cost, results, profile, map or sweep"
NEW_KINDS = "conventional, parallel_hybrid, hydraulic_hybrid, planetary_hybrid or battery_electric"


def schema(kind: str = typer.Argument(..., help=f"file kind: {SCHEMA_KINDS}")):
    """Print the JSON Schema of a file kind (what the loader validates; editors complete and check with it)."""
    from hesbus_cli.loader.file_schemas import schema_text

    sys.stdout.write(schema_text(kind))
    sys.stdout.flush()


def new(kind: str = typer.Argument(..., help=f"kind of bus: {NEW_KINDS}"),
        out: Path = typer.Option(..., "--out", help="vehicle file to write (.yaml)"),
        sets: Optional[list[str]] = typer.Option(
            None, "--set", help="set a value by dotted key path, PATH=VALUE (VALUE read as YAML), "
                                "e.g. chassis.mass_kg=16000; repeatable"),
        force: bool = typer.Option(False, "--force", help="overwrite an existing file"),
        schema_ref: Optional[str] = typer.Option(
            None, "--schema-ref", help="what the file's yaml-language-server $schema line points at "
                                       "(default: this installation's schemas/vehicle.schema.json)")):
    """Write a commented starting vehicle file of one kind that `hesbus check` accepts."""
    from hesbus_cli.io.output_files import check_writable
    from hesbus_cli.loader.file_schemas import installed_schema
    from hesbus_cli.loader.templates import TEMPLATES, new_vehicle, parse_sets

    if kind not in TEMPLATES:
        raise InputError(f"unknown kind of bus {kind!r}; kinds: {', '.join(TEMPLATES)}")
    check_writable(out, "--out file")
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise InputError(f"--out {str(out)!r}: a vehicle file is YAML; give a .yaml file name")
    if out.exists() and not force:
        raise InputError(f"--out {str(out)!r} exists; give --force to overwrite it")
    overrides = parse_sets(sets)
    ref = schema_ref if schema_ref is not None else str(installed_schema("vehicle").resolve())
    new_vehicle(kind, out, overrides, schema_ref=ref)
    sys.stdout.write(f"{out}: a {kind} bus from the bundled {TEMPLATES[kind][0]!r}"
                     + (f", with {', '.join(overrides)} set" if overrides else "")
                     + f"; hesbus check {out}\n")


def register(app: typer.Typer) -> None:
    app.command("schema")(schema)
    app.command("new")(new)
