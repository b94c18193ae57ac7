"""hesbus command line.  Thin: parse, call the library (``hesbus_cli.api`` for
simulate, performance, compare and cost's buses), render.

Exit codes (a contract for scripts): 0 done, 2 bad input (one message, no
traceback), 1 anything else.

The annotations are evaluated as the commands are defined (no ``from __future__ import
annotations``), so that Typer does not evaluate each from a string at every start.
"""

import functools
import os
import sys
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperGroup

from hesbus_cli.cli.plausibility import STRICT_HELP, emit_document, gate, warned
from hesbus_cli import __version__
from hesbus_cli.errors import InputError, SimulationError


class _CyclesGroup(TyperGroup):
    """``hesbus cycles [FILE ...]``: names that are not a subcommand are cycle files
    (a group's own argument would swallow the subcommand's name)."""

    def parse_args(self, ctx, args):
        positional = [a for a in args if not a.startswith("-")]
        if positional and positional[0] not in self.commands:
            ctx.meta["hesbus_cycle_files"] = positional
            args = [a for a in args if a.startswith("-")]
        return super().parse_args(ctx, args)


# rich_markup_mode=None: plain help that folds long option names instead of cutting them,
# and `hesbus --help` without importing rich's help formatter
app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="Simulate city-bus powertrains from declarative vehicle and cycle files.")
cycles_app = typer.Typer(help="Drive cycles: the statistics of every bundled cycle, or of each FILE given "
                              "(a bundled name or a cycle CSV/YAML of your own), and making new descriptions.",
                         subcommand_metavar="[FILE ...] | simplify TRACE.csv --out NAME.yaml",
                         invoke_without_command=True, cls=_CyclesGroup, rich_markup_mode=None)
app.add_typer(cycles_app, name="cycles")


def _show_version(value: bool) -> None:
    if value:
        _print(f"hesbus {__version__}\n")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", is_eager=True, callback=_show_version,
                                       help="print hesbus's version and exit")):
    # each command lists the files it read from here on (`inputs` in its JSON)
    from hesbus_cli.io import provenance
    provenance.clear()

VEHICLE_HELP = "bundled vehicle name (tv, hhv, hev, hesv) or path to a vehicle YAML file"
CYCLE_HELP = "bundled cycle name (ccbc, manhattan_bus, ...) or path to a cycle CSV/YAML"
PAPER_BUSES = ("tv", "hhv", "hev", "hesv")
SET_HELP = ("set a value of the vehicle file by dotted key path before it is validated, PATH=VALUE "
            "(VALUE read as YAML), e.g. components.battery.capacity_kwh=20; repeatable")
STRATEGY_HELP = ("swap the bus's strategy: rule (its file's own), ecms (its bundled <vehicle>_ecms file), "
                 "dp (its bundled <vehicle>_dp: the dynamic-programming optimum), or a strategy file's path")
METHOD_HELP = ("backward (the default: quasi-static from the trace, with a forward check) or forward (a PI "
               "driver, the engine's lag, clutch slip and gear shifts (the HESV's planetary sets by "
               "Eq. (11)'s dynamics) integrated at a fixed step)")
DT_HELP = "forward method: the integration step [s] (default 0.01, at most 0.1)"
SET_MANY_HELP = SET_HELP + ("; with several buses it applies to each that has the section the path "
                            "leads into (the others are left as their files say, warning set_not_applicable)")


def _sets(items) -> dict:
    from hesbus_cli.api import parse_sets
    return parse_sets(items)


def _print(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


@app.command()
@warned
def simulate(vehicle: str = typer.Argument(..., help=VEHICLE_HELP),
             cycle: str = typer.Option(..., "--cycle", "-c", help=CYCLE_HELP),
             json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
             out: Optional[Path] = typer.Option(None, "--out", help="write the time series as CSV"),
             balance: Optional[bool] = typer.Option(
                 None, "--balance/--no-balance",
                 help="hybrids: search the strategy threshold until the storage ends where it "
                      "started, by either method (default: as the vehicle file's strategy.balance "
                      "says; a forward run then takes one forward pass per step of the search)"),
             initial_soc: Optional[float] = typer.Option(None, help="hybrids: initial state of charge [0-1]"),
             initial_pressure_bar: Optional[float] = typer.Option(
                 None, help="hydraulic hybrids: initial accumulator pressure [bar]"),
             plot: Optional[Path] = typer.Option(None, "--plot", help="write a figure of the run as PNG"),
             profile: Optional[str] = typer.Option(None, "--profile", help="assumption profile applied to every bus alike: a bundled name (paper_idealised) or a path"),
             sets: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
             strategy: Optional[str] = typer.Option(None, "--strategy", help=STRATEGY_HELP),
             method: str = typer.Option("backward", "--method", help=METHOD_HELP),
             dt: Optional[float] = typer.Option(None, "--dt", help=DT_HELP),
             full: bool = typer.Option(False, "--full", help="forward method: the time series at every "
                                                               "step, not at 1 s"),
             strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """Fuel consumption of a vehicle over a drive cycle, with energy audit."""
    from hesbus_cli import api
    from hesbus_cli.io.output_files import check_writable, csv_text, write_atomic

    check_writable(out, "--out file")
    check_writable(plot, "--plot file")
    if plot is not None and plot.suffix.lower() != ".png":
        raise InputError(f"--plot {str(plot)!r}: the figure is written as PNG; give a .png file name")
    api.check_method(method, dt, full)
    prof = _profile(profile)
    overrides = _sets(sets)
    run = api.simulate(vehicle, cycle, balance=balance, initial_soc=initial_soc,
                       initial_pressure_bar=initial_pressure_bar, set=overrides, profile=prof,
                       strategy=strategy, method=method, dt_s=dt, full=full)
    gate(strict)
    summ = dict(run.summary)
    if strategy is not None:
        summ["strategy"] = strategy
    if prof is not None:
        summ["profile"] = prof.name
    if overrides:
        summ["set"] = overrides
    if out is not None:
        write_atomic(out, csv_text(run.columns))
    if plot is not None:
        from hesbus_cli.figures.plots import single_run
        single_run(plot, run.columns, f"{run.result.graph.name} on {run.result.cycle}: "
                                      f"{summ['fuel_l_per_100km']:.2f} L/100 km")
    if json_out:
        emit_document(summ)
    else:
        from hesbus_cli.cli.render import simulation_table
        simulation_table(summ)


@app.command()
@warned
def performance(vehicles: list[str] = typer.Argument(..., help=VEHICLE_HELP + "; several for a Table 3"),
                json_out: bool = typer.Option(False, "--json", help="print JSON: one object for one "
                                              "vehicle, {\"vehicles\": [...]} for several"),
                out: Optional[Path] = typer.Option(None, "--out", help="write the table as CSV"),
                profile: Optional[str] = typer.Option(None, "--profile", help="assumption profile applied to every bus alike: a bundled name (paper_idealised) or a path"),
                sets: Optional[list[str]] = typer.Option(None, "--set", help=SET_MANY_HELP),
                strategy: Optional[str] = typer.Option(None, "--strategy", help=STRATEGY_HELP),
                method: str = typer.Option("backward", "--method", help=METHOD_HELP),
                dt: Optional[float] = typer.Option(None, "--dt", help=DT_HELP),
                strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """Table 3 checks: 0-40 km/h time, maximum grade at 15 km/h, top speed."""
    from hesbus_cli import api
    from hesbus_cli.io.output_files import check_writable, csv_text, rows_to_columns, write_atomic

    api.check_method(method, dt)
    check_writable(out, "--out file")
    prof = _profile(profile)
    graphs = api.load_vehicles(vehicles, set=_sets(sets), profile=prof, strategy=strategy)
    gate(strict)
    rows = [api.performance(g, method=method, dt_s=dt) for _, g in graphs]
    if prof is not None:
        for r in rows:
            r["profile"] = prof.name
    if out is not None:
        write_atomic(out, csv_text(rows_to_columns(rows)))
    if json_out:
        emit_document(rows[0] if len(rows) == 1 else {"vehicles": rows})
    else:
        from hesbus_cli.cli.render import performance_table, performance_tables
        if len(rows) == 1:
            performance_table(rows[0])
        else:
            performance_tables(rows)


def _profile(name):
    """The assumption profile a command was given, loaded (and checked) before any work."""
    if name is None:
        return None
    from hesbus_cli.io.profile_files import load_profile
    return load_profile(name)[0]


@app.command()
@warned
def compare(vehicles: Optional[list[str]] = typer.Argument(
                None, help=VEHICLE_HELP + " (default: tv hhv hev hesv)"),
            cycle: str = typer.Option("ccbc", "--cycle", "-c", help=CYCLE_HELP),
            reference: Optional[str] = typer.Option(
                None, help="bus the fuel economy improvement is measured from (default: the first)"),
            balance: Optional[bool] = typer.Option(
                None, "--balance/--no-balance", help="hybrids: charge balancing (default: as each file says)"),
            json_out: bool = typer.Option(False, "--json", help="print a results document as JSON "
                                          "(hesbus cost --results reads it)"),
            out: Optional[Path] = typer.Option(None, "--out", help="write the table as CSV"),
            sets: Optional[list[str]] = typer.Option(None, "--set", help=SET_MANY_HELP),
            strategy: Optional[str] = typer.Option(
                None, "--strategy", help=STRATEGY_HELP + "; several, comma-separated (rule,ecms,dp), for each "
                                         "bus under each side by side"),
            strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """The paper's Table 5 for any buses on any cycle: engine and equivalent fuel, battery life, improvement."""
    from hesbus_cli import api
    from hesbus_cli.io.output_files import check_writable, csv_text, rows_to_columns, write_atomic

    check_writable(out, "--out file")
    graphs = api.load_vehicles(vehicles or list(PAPER_BUSES), set=_sets(sets))
    strategies = [x.strip() for x in strategy.split(",") if x.strip()] if strategy else None
    doc = api.compare(graphs, api.load_cycle(cycle), reference=reference, balance=balance, strategies=strategies)
    gate(strict)
    if out is not None:
        write_atomic(out, csv_text(rows_to_columns(doc["vehicles"])))
    if json_out:
        emit_document(doc)
    else:
        from hesbus_cli.cli.render import compare_table
        compare_table(doc)


COST_FILES = ("cost_lines.csv", "cost_boundaries.csv", "cost_map.csv", "cost_map.png")


@app.command()
@warned
def cost(vehicles: Optional[list[str]] = typer.Argument(
             None, help=VEHICLE_HELP + " (default: tv hhv hev hesv, or every bus of --results)"),
         costs: str = typer.Option("paper_2019", "--costs", help="cost file: bundled name or path"),
         results: Optional[str] = typer.Option(
             None, "--results", help="results file (bundled name such as paper_table5, or a path, e.g. "
                                     "what hesbus compare --json wrote) instead of a fresh simulation"),
         cycle: Optional[str] = typer.Option(None, "--cycle", "-c",
                                             help=CYCLE_HELP + " (a fresh simulation; default ccbc)"),
         x: Optional[float] = typer.Option(None, "--x", help="hydraulic system cost [thousand USD per 100 kW]"),
         y: Optional[float] = typer.Option(None, "--y", help="motor system cost [thousand USD per 100 kW]"),
         json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
         out: Optional[Path] = typer.Option(
             None, "--out", help="folder to write cost_lines.csv, cost_boundaries.csv, cost_map.csv "
                                 "and cost_map.png (Fig. 15)"),
         sets: Optional[list[str]] = typer.Option(None, "--set", help=SET_MANY_HELP),
         strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """Five-year ownership cost, z = a x + b y + c per bus (Eq. 15), and the map of the cheapest."""
    from hesbus_cli.analyses import cost as cost_model
    from hesbus_cli import bundled
    from hesbus_cli.io.output_files import (check_out_folder, csv_text, make_folder, rows_to_columns, write_atomic)
    from hesbus_cli.io.cost_files import load_costs
    from hesbus_cli.api import load_vehicles as load_all

    if (x is None) != (y is None):
        raise InputError("--x and --y go together: give both or neither")
    for name, val in (("--x", x), ("--y", y)):
        if val is not None and not (0 <= val < 1e6):
            raise InputError(f"{name} must be a cost of at least 0 thousand USD per 100 kW, got {val:g}")
    out_dir = check_out_folder(out, "--out folder", COST_FILES)
    if results is not None and cycle is not None:
        raise InputError("--cycle is for a fresh simulation; a results file names its own cycle")
    overrides = _sets(sets)
    load_vehicles = functools.partial(load_all, set=overrides)
    costs_file = bundled.resolve("costs", costs, what="cost file")
    spec = load_costs(str(costs_file))
    if results is not None:
        from hesbus_cli.io.result_files import load_results
        results_file = bundled.resolve("results", results, what="results file")
        res = load_results(str(results_file))
        from hesbus_cli.cli.plausibility import rewarn
        rewarn(res.warnings)
        if vehicles:
            graphs = load_vehicles(vehicles)
        else:
            try:
                graphs = load_vehicles([r.vehicle_file or r.vehicle for r in res.vehicles])
            except InputError as exc:
                raise InputError(f"a bus of the results: {exc}", file=results_file, where="vehicles") from None
    else:
        from hesbus_cli.api import compare as run_compare
        from hesbus_cli.io.result_files import ResultsSpec
        graphs = load_vehicles(vehicles or list(PAPER_BUSES))
        doc = run_compare(graphs, cycle or "ccbc")
        res = ResultsSpec.model_validate(doc, strict=False)
        results_file = None
    lines = cost_model.cost_lines([cost_model.bus_parts(g) for _, g in graphs], res, spec,
                                  costs_file=costs_file, results_file=results_file)
    cmap = cost_model.cost_map(lines, spec)
    report = cost_model.cost_report(lines, spec, x, y, cmap=cmap)
    report["cycle"] = res.cycle
    report["results"] = results or "fresh simulation"
    report["not_balanced"] = [r.vehicle for r in res.vehicles if r.balanced is False]
    gate(strict)
    if out_dir is not None:
        from hesbus_cli.figures.plots import cost_regions
        make_folder(out_dir)
        write_atomic(out_dir / "cost_lines.csv", csv_text(rows_to_columns(report["vehicles"])))
        write_atomic(out_dir / "cost_boundaries.csv", csv_text(rows_to_columns(report["boundaries"])))
        write_atomic(out_dir / "cost_map.csv", csv_text(cmap.columns(spec.system_power_unit_kw)))
        at = report.get("at")
        cost_regions(out_dir / "cost_map.png", cmap.xs, cmap.ys, cmap.cheapest, cmap.names, cmap.boundary_lines(),
                     source=(f"the results file {results}" if results is not None
                             else "hesbus's results (a fresh simulation)"),
                     cycle=res.cycle, point=(at["x"], at["y"]) if at else None,
                     point_cheapest=at["cheapest"] if at else None)
    if json_out:
        emit_document(report)
    else:
        from hesbus_cli.cli.render import cost_table
        cost_table(report)


@app.command()
@warned
def reproduce(out: Path = typer.Option(Path("hesbus_reproduction"), "--out",
                                       help="folder for the tables (CSV), figures (PNG) and report.md"),
              cycle: str = typer.Option("ccbc", "--cycle", "-c", help=CYCLE_HELP),
              costs: str = typer.Option("paper_2019", "--costs", help="cost file: bundled name or path"),
              profile: str = typer.Option("paper_idealised", "--profile",
                                          help="assumption profile for the second Table 3 (bundled name or path)"),
              json_out: bool = typer.Option(False, "--json", help="print the tables as JSON"),
              strict: bool = typer.Option(False, "--strict", help=STRICT_HELP)):
    """The paper's Table 3, Table 5, Eq. (15) and Figs. 12-15 with hesbus's models, beside the paper's values."""
    from hesbus_cli.reports.reproduce import reproduce as run_reproduce
    from hesbus_cli.reports.reproduce import write_reproduction
    from hesbus_cli.io.output_files import check_out_folder, make_folder

    from hesbus_cli.reports.reproduce import OUTPUT_FILES

    folder = check_out_folder(out, "--out folder", OUTPUT_FILES)
    rep = run_reproduce(cycle, costs, _profile(profile))
    gate(strict)
    written = write_reproduction(rep, make_folder(folder))
    if json_out:
        emit_document({"cycle": rep.cycle, "folder": str(folder), "files": [p.name for p in written],
                          "table3": rep.table3, "table3_profile": rep.table3_profile,
                          "profile": rep.profile_name, "engine_sensitivity": rep.engine_sensitivity,
                          "table5": rep.table5, "eq15": rep.eq15, "claims": rep.claims,
                          "explanations": rep.explanations,
                          "map_share_cheapest": rep.cost_hesbus["map_share_cheapest"],
                          "map_share_cheapest_paper_table5": rep.cost_paper_inputs["map_share_cheapest"]})
    else:
        from hesbus_cli.cli.render import reproduction_tables
        reproduction_tables(rep, [str(p) for p in written])


@app.command("check")
@warned
def check_vehicle(vehicle: str = typer.Argument(..., help=VEHICLE_HELP),
                  json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
                  strict: bool = typer.Option(False, "--strict", help="exit 2 on any plausibility warning "
                                              "(before any output), exit 1 if any mode is infeasible")):
    """Validate a vehicle file and solve each mode: degrees of freedom, source ratios, torque paths."""
    from hesbus_cli.graph.kinematics import check
    from hesbus_cli.loader.vehicle_files import load_vehicle

    graph = load_vehicle(vehicle)
    gate(strict)
    reports = check(graph)
    data = {"vehicle": graph.name, "powertrain": graph.powertrain,
            "output_shaft": graph.ratio_reference_shaft or graph.wheel_shaft,
            "modes": [r.as_dict() for r in reports],
            "feasible_modes": sum(r.feasible for r in reports)}
    if json_out:
        emit_document(data)
    else:
        from hesbus_cli.cli.render import check_table
        check_table(data)
    if strict and data["feasible_modes"] < len(reports):
        raise typer.Exit(1)


@app.command("maps")
@warned
def maps(json_out: bool = typer.Option(False, "--json", help="print one JSON object, the models under \"maps\"")):
    """Every bundled map model (engines, machines, pump/motors) with its reference and fit errors."""
    from hesbus_cli.analyses.maps import map_model_rows

    rows = map_model_rows()
    if json_out:
        emit_document({"maps": rows})
    else:
        from hesbus_cli.cli.render import maps_table
        maps_table(rows)


@cycles_app.callback()
@warned
def cycles(ctx: typer.Context,
           json_out: bool = typer.Option(False, "--json", help="print one JSON object, the cycles under \"cycles\"")):
    """Every bundled cycle, or each cycle FILE given (hesbus cycles FILE ... [--json]), with duration,
    distance, speeds, idle share and stops."""
    if ctx.invoked_subcommand is not None:
        return
    from hesbus_cli import bundled
    from hesbus_cli.analyses.cycles import cycle_stats
    from hesbus_cli.io.cycle_files import load_cycle

    files = ctx.meta.get("hesbus_cycle_files")
    rows = []
    for name in files or bundled.names("cycles"):
        c = load_cycle(name)
        st = cycle_stats(c)
        st["title"] = c.meta.get("title", "")
        rows.append(st)
    if json_out:
        emit_document({"cycles": rows})
    else:
        from hesbus_cli.cli.render import cycles_table
        cycles_table(rows, "drive cycles" if files else "bundled drive cycles")


@cycles_app.command("simplify")
@warned
def cycles_simplify(reference: Path = typer.Argument(..., help="reference trace CSV (time_s,speed_kmh)"),
                    out: Path = typer.Option(..., "--out", help="cycle description YAML to write"),
                    name: Optional[str] = typer.Option(None, help="short name (default: file stem)"),
                    title: str = typer.Option("", help="the standard or route it describes"),
                    source: str = typer.Option("", help="where the reference trace comes from"),
                    tolerance_kmh: float = typer.Option(0.5, help="largest speed deviation allowed"),
                    json_out: bool = typer.Option(False, "--json", help="print the figures as JSON")):
    """Describe a reference trace as straight-line knots within a tolerance."""
    import numpy as np

    from hesbus_cli.analyses.cycles import cycle_stats, positive_kinetic_energy, simplify
    from hesbus_cli.io.output_files import check_writable, write_atomic
    from hesbus_cli.io.cycle_files import cycle_description_yaml, read_cycle_csv, sample_times

    if not (0 < tolerance_kmh <= 5):
        raise InputError(f"--tolerance-kmh must be in (0, 5], got {tolerance_kmh:g}")
    check_writable(out, "--out file")
    ref = read_cycle_csv(reference)
    if np.any(ref.grade != 0):
        raise InputError("simplify describes speed only; this trace has a non-zero grade_pct",
                         file=reference)
    t, v = ref.time_s, ref.speed_kmh
    idx = simplify(t, v, tolerance_kmh)
    period = float(np.median(np.diff(t)))
    ts = sample_times(t[idx][0], t[idx][-1], period)
    vs = np.interp(ts, t[idx], v[idx]) / 3.6
    dev = float(np.max(np.abs(np.interp(t, t[idx], v[idx]) - v)))
    st_ref = cycle_stats(ref)
    dist = float(np.sum(0.5 * (vs[1:] + vs[:-1]) * np.diff(ts))) / 1000
    simp = {"distance_km": dist, "positive_kinetic_energy_m_per_s2": positive_kinetic_energy(ts, vs),
            "max_deviation_kmh": dev,
            "distance_error_pct": 100 * (dist - st_ref["distance_km"]) / st_ref["distance_km"]}
    text = cycle_description_yaml(name or reference.stem, title, source, tolerance_kmh, period,
                                  reference.name, st_ref, simp, t[idx], v[idx])
    write_atomic(out, text)
    figures = {"cycle": name or reference.stem, "knots": int(len(idx)), "reference_samples": int(len(t)),
               "reference_distance_km": st_ref["distance_km"], **simp}
    if json_out:
        emit_document(figures)
    else:
        _print(f"{out}: {len(idx)} knots for {len(t)} samples; distance {dist:.4f} km "
               f"(reference {st_ref['distance_km']:.4f} km, {simp['distance_error_pct']:+.3f} %), "
               f"largest deviation {dev:.3f} km/h\n")


from hesbus_cli.cli import file_commands  # noqa: E402  (schema, new)

file_commands.register(app)
from hesbus_cli.cli import sweep_command  # noqa: E402  (sweep)
sweep_command.register(app)
from hesbus_cli.cli import sensitivity_command  # noqa: E402  (sensitivity)
sensitivity_command.register(app)
from hesbus_cli.cli import optimize_command  # noqa: E402  (optimize)
optimize_command.register(app)


def main() -> None:
    # The command line process loads no pydantic plugins (their discovery scans
    # every installed package's metadata, about 20 ms); library users keep theirs.
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    # nor starts OpenBLAS's thread pool when numpy is imported (a thread per core, about
    # 0.1 s of the start on a busy machine): a run's arrays are far too small for threads
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # Typer (standalone) handles usage errors (exit 2) and --help itself;
    # hesbus's own errors come out here.
    try:
        app()
    except InputError as exc:
        sys.stderr.write(f"hesbus: error: {exc}\n")
        sys.exit(2)
    except SimulationError as exc:
        sys.stderr.write(f"hesbus: simulation failed: {exc}\n")
        sys.exit(1)
    except BrokenPipeError:
        sys.exit(1)
    except Exception as exc:  # anything else is a bug: say so briefly
        if os.environ.get("HESBUS_DEBUG"):
            raise
        sys.stderr.write(f"hesbus: internal error: {type(exc).__name__}: {exc} "
                         "(set HESBUS_DEBUG=1 for the traceback)\n")
        sys.exit(1)
