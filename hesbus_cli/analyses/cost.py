"""Five-year ownership cost of a bus, in the paper's form z = a·x + b·y + c (Eq. 15).

The cost is built from the bus's parts and its simulated (or published)
results, never typed in:

- a·x: the hydraulic system (pump/motors and accumulators) at x thousand USD
  per 100 kW of the pump/motors' rated power, so a = P_pm / 100 kW;
- b·y: the motor system (electric machines, without battery) at y thousand
  USD per 100 kW, so b = P_mg / 100 kW;
- c: the engine at its price for its rated power, the battery packs worn out
  over the period (cycles driven / battery life in cycles, each pack its
  energy times the cell price), and the fuel over the period.  The fuel is
  costed relative to a reference bus (the one that burns least, by default),
  as the paper does: a cost common to every bus cannot change which is
  cheapest.  With ``fuel_reference: none`` the whole fuel bill is in c.  A
  difference no larger than the results' ``fuel_resolution_l_per_100km`` (the
  precision a published table was printed to) is not one the data can show,
  and is not counted.

All amounts are in thousand USD, as Eq. (15).

The map of Fig. 15 follows in closed form: buses i and j cost the same on the
line (a_i − a_j)·x + (b_i − b_j)·y + (c_i − c_j) = 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from hesbus_cli.errors import InputError

KUSD = 1000.0


@dataclass(frozen=True)
class BusParts:
    """What a bus is made of, as far as its price goes."""

    vehicle: str
    engine_rated_power_kw: float
    hydraulic_power_kw: float      # sum of the pump/motors' rated power
    motor_power_kw: float          # sum of the electric machines' rated power
    battery_energy_kwh: float      # 0 without a battery


@dataclass(frozen=True)
class CostLine:
    vehicle: str
    a_x: float                     # thousand USD per (thousand USD per 100 kW) of x
    b_y: float
    c: float                       # thousand USD
    engine_kusd: float
    battery_kusd: float
    battery_packs: float
    fuel_kusd: float
    fuel_l_per_100km: float
    fuel_reference_l_per_100km: float
    cycles_driven: float
    electricity_kwh_per_100km: float          # at the battery terminals; 0 for a bus without one
    energy_usd_per_100km: float               # fuel and electricity at the cost file's prices
    energy_reference_usd_per_100km: float
    parts: BusParts

    def total(self, x: float, y: float) -> float:
        return self.a_x * x + self.b_y * y + self.c

    def as_dict(self) -> dict:
        d = asdict(self)
        d.pop("parts")
        d.update({f"{k}": v for k, v in asdict(self.parts).items() if k != "vehicle"})
        d["equation"] = self.equation()
        return d

    def equation(self) -> str:
        return "z = " + equation_text(self.a_x, self.b_y, self.c)


def equation_text(a: float, b: float, c: float) -> str:
    """``a·x + b·y + c`` as Eq. (15) prints it, zero terms left out."""
    terms = [f"{a:.3g}x"] if a else []
    if b:
        terms.append(f"{b:.3g}y")
    terms.append(f"{c:.2f}")
    return " + ".join(terms).replace("+ -", "- ")


def bus_parts(graph) -> BusParts:
    """Rated powers and battery energy of a vehicle's components."""
    from hesbus_cli.components.electric import Battery, ElectricMachine
    from hesbus_cli.components.engine import Engine
    from hesbus_cli.components.hydraulic import PumpMotor

    comps = list(graph.components.values())
    engines = [c for c in comps if isinstance(c, Engine)]
    engine_kw = sum(e.model.rated_power()[0] for e in engines) / 1000.0
    hyd = sum(c.max_power for c in comps if isinstance(c, PumpMotor)) / 1000.0
    mot = sum(c.model.max_power for c in comps if isinstance(c, ElectricMachine)) / 1000.0
    batt = sum(s.energy_j for s in graph.storages.values() if isinstance(s, Battery)) / 3.6e6
    return BusParts(graph.name, engine_kw, hyd, mot, batt)


DEFAULT_COSTS = "paper_2019"   # the bundled cost file the commands use unless given --costs


def engine_price_usd(costs, rated_power_kw: float, file=None) -> float:
    """Linear between the cost file's ratings (1 % beyond the ends is the same rating);
    nothing for a bus without an engine."""
    if rated_power_kw == 0:
        return 0.0
    pts = costs.engine_prices
    kws = [p.rated_power_kw for p in pts]
    usd = [p.price_usd for p in pts]
    lo, hi = kws[0] * 0.99, kws[-1] * 1.01
    if not (lo <= rated_power_kw <= hi):
        from hesbus_cli import bundled
        default = bundled.folder("costs") / f"{DEFAULT_COSTS}.yaml"
        raise InputError(f"no price for a {rated_power_kw:.1f} kW engine: the ratings cover "
                         f"{kws[0]:g}-{kws[-1]:g} kW; copy the bundled cost file {default.name} ({default}), "
                         f"add a price for a {rated_power_kw:.0f} kW engine under engine_prices and pass "
                         "the copy with --costs FILE", file=file, where="engine_prices")
    return float(np.interp(rated_power_kw, kws, usd))


def fuel_of(result, basis: str) -> float:
    """The fuel a bus is costed by [L/100 km]: its equivalent fuel where it has one."""
    if basis == "equivalent" and result.equivalent_fuel_l_per_100km is not None:
        return result.equivalent_fuel_l_per_100km
    return result.engine_fuel_l_per_100km


def cost_lines(parts: list[BusParts], results, costs, *, costs_file=None, results_file=None) -> list[CostLine]:
    """One cost line per bus.  ``results`` is a ``ResultsSpec`` (or the same shape)
    with a row for every bus in ``parts``; the file names are for messages."""
    names = [r.vehicle for r in results.vehicles]
    several = sorted({n for n in names if names.count(n) > 1})
    if several:
        raise InputError(f"the results hold {several[0]!r} under several strategies "
                         f"({', '.join(str(r.strategy) for r in results.vehicles if r.vehicle == several[0])}); "
                         "a cost compares one row per bus: run hesbus compare with one --strategy",
                         file=results_file, where="vehicles")
    rows = {r.vehicle: r for r in results.vehicles}
    missing = [p.vehicle for p in parts if p.vehicle not in rows]
    if missing:
        raise InputError(f"no row for {', '.join(missing)}; the results have {', '.join(rows)}",
                         file=results_file, where="vehicles")
    period_km = costs.period_years * costs.distance_km_per_year
    cycles = period_km / results.cycle_distance_km
    fuels = {p.vehicle: fuel_of(rows[p.vehicle], costs.fuel_basis) for p in parts}
    kwh = {p.vehicle: rows[p.vehicle].electricity_kwh_per_100km or 0.0 for p in parts}
    if any(kwh.values()) and costs.electricity_price_usd_per_kwh is None:
        bus = next(v for v, e in kwh.items() if e)
        raise InputError(f"{bus} runs on electricity: the cost file needs electricity_price_usd_per_kwh",
                         file=costs_file, where="electricity_price_usd_per_kwh")
    e_price = costs.electricity_price_usd_per_kwh or 0.0
    # what each bus's energy costs per 100 km: its fuel, and its electricity at the terminals
    money = {v: fuels[v] * costs.fuel_price_usd_per_l + kwh[v] * e_price for v in fuels}
    ref = costs.fuel_reference
    if ref == "lowest":
        ref_bus = min(money, key=money.get)
    elif ref == "none":
        ref_bus = None
    elif ref in fuels:
        ref_bus = ref
    else:
        raise InputError(f"{ref!r} is none of the buses costed ({', '.join(fuels)}); "
                         "give one of them, 'lowest' or 'none'", file=costs_file, where="fuel_reference")
    ref_fuel = fuels[ref_bus] if ref_bus is not None else 0.0
    ref_money = money[ref_bus] if ref_bus is not None else 0.0
    unit = costs.system_power_unit_kw
    resolution = getattr(results, "fuel_resolution_l_per_100km", 0.0) or 0.0
    out = []
    for p in parts:
        row = rows[p.vehicle]
        engine = engine_price_usd(costs, p.engine_rated_power_kw, costs_file) / KUSD
        packs = 0.0
        if p.battery_energy_kwh > 0:
            if row.battery_life_cycles is None:
                raise InputError(f"{p.vehicle} has a battery, so its row needs battery_life_cycles",
                                 file=results_file, where=f"vehicles.{p.vehicle}")
            packs = cycles / row.battery_life_cycles
            if costs.battery_packs == "whole":
                packs = float(math.ceil(packs - 1e-9))
        battery = packs * p.battery_energy_kwh * costs.battery_cell_price_usd_per_kwh / KUSD
        diff = money[p.vehicle] - ref_money
        if (ref_bus is not None and not kwh[p.vehicle] and not kwh[ref_bus]
                and abs(fuels[p.vehicle] - ref_fuel) <= resolution * (1 + 1e-9)):
            diff = 0.0          # within the results' rounding: no difference the data can show
        fuel = diff * period_km / 100.0 / KUSD
        out.append(CostLine(p.vehicle, p.hydraulic_power_kw / unit, p.motor_power_kw / unit,
                            engine + battery + fuel, engine, battery, packs, fuel, fuels[p.vehicle],
                            ref_fuel, cycles, kwh[p.vehicle], money[p.vehicle], ref_money, p))
    return out


@dataclass(frozen=True)
class Boundary:
    """Where two buses cost the same: a·x + b·y + c = 0 (bus_1 cheaper where < 0)."""

    bus_1: str
    bus_2: str
    a: float
    b: float
    c: float

    def y_at(self, x):
        """The line as y(x); None where it is parallel to the y axis."""
        return None if self.b == 0 else (-self.c - self.a * np.asarray(x)) / self.b

    def as_dict(self) -> dict:
        d = asdict(self)
        d["line"] = self.text()
        return d

    def text(self) -> str:
        if self.b == 0 and self.a == 0:
            return "never equal" if self.c else "always equal"
        if self.b == 0:
            return f"x = {-self.c / self.a:.4g}"
        if self.a == 0:
            return f"y = {-self.c / self.b:.4g}"
        return f"y = {-self.a / self.b:.4g} x + {-self.c / self.b:.4g}".replace("+ -", "- ")


def boundaries(lines: list[CostLine]) -> list[Boundary]:
    """Every pair's line of equal cost, in closed form."""
    out = []
    for i, p in enumerate(lines):
        for q in lines[i + 1:]:
            out.append(Boundary(p.vehicle, q.vehicle, p.a_x - q.a_x, p.b_y - q.b_y, p.c - q.c))
    return out


def cheapest_grid(lines: list[CostLine], xs, ys) -> np.ndarray:
    """Index of the cheapest bus at each (y, x) of the grid (shape len(ys) × len(xs));
    on a tie the first listed wins."""
    x, y = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float))
    z = np.stack([ln.a_x * x + ln.b_y * y + ln.c for ln in lines])
    return np.argmin(z, axis=0)


def map_axes(costs):
    m = costs.map
    return (np.linspace(0.0, m.x_max_thousand_usd_per_100kw, m.points),
            np.linspace(0.0, m.y_max_thousand_usd_per_100kw, m.points))


@dataclass(frozen=True)
class CostMap:
    """The map of Fig. 15 over a cost file's axes: the cheapest bus at each (y, x),
    and the equal-cost lines that bound a cheapest region somewhere on it
    (neighbouring grid cells with those two buses cheapest)."""

    lines: list
    xs: np.ndarray
    ys: np.ndarray
    cheapest: np.ndarray          # shape len(ys) x len(xs), indices into lines
    bounding: list                # Boundary

    @property
    def names(self) -> list:
        return [ln.vehicle for ln in self.lines]

    def share(self) -> dict:
        return {ln.vehicle: float(np.mean(self.cheapest == i)) for i, ln in enumerate(self.lines)}

    def boundary_lines(self) -> list:
        """(bus_1, bus_2, a, b, c) of each bounding line, for the figure."""
        return [(b.bus_1, b.bus_2, b.a, b.b, b.c) for b in self.bounding]

    def columns(self, unit_kw: float) -> dict:
        """Long-form CSV columns: x, y, each bus's total, the cheapest."""
        x, y = np.meshgrid(self.xs, self.ys)
        unit = f"{unit_kw:g}kw"
        cols = {f"x_thousand_usd_per_{unit}": x.ravel(), f"y_thousand_usd_per_{unit}": y.ravel()}
        for ln in self.lines:
            cols[f"{ln.vehicle}_cost_thousand_usd"] = (ln.a_x * x + ln.b_y * y + ln.c).ravel()
        cols["cheapest"] = [self.lines[i].vehicle for i in self.cheapest.ravel()]
        return cols


def cost_map(lines: list[CostLine], costs) -> CostMap:
    xs, ys = map_axes(costs)
    grid = cheapest_grid(lines, xs, ys)
    pairs = set()
    for a, b in ((grid[:, :-1], grid[:, 1:]), (grid[:-1, :], grid[1:, :])):
        diff = a != b
        pairs |= {tuple(sorted(p)) for p in zip(a[diff].tolist(), b[diff].tolist())}
    names = [ln.vehicle for ln in lines]
    bounding = [bd for bd in boundaries(lines)
                if tuple(sorted((names.index(bd.bus_1), names.index(bd.bus_2)))) in pairs]
    return CostMap(lines, xs, ys, grid, bounding)


def cost_report(lines: list[CostLine], costs, x: float | None = None, y: float | None = None,
                cmap: CostMap | None = None) -> dict:
    """Everything ``hesbus cost`` prints: the lines, the boundaries, the share of the
    map each bus wins, and the totals at (x, y) when given."""
    cmap = cmap or cost_map(lines, costs)
    active = {(b.bus_1, b.bus_2) for b in cmap.bounding}
    rep = {
        "costs": costs.name,
        "period_years": costs.period_years,
        "distance_km": costs.period_years * costs.distance_km_per_year,
        "fuel_reference": costs.fuel_reference,
        "fuel_basis": costs.fuel_basis,
        "unit": "thousand USD; x, y in thousand USD per "
                f"{costs.system_power_unit_kw:g} kW",
        "vehicles": [ln.as_dict() for ln in lines],
        "boundaries": [{**b.as_dict(), "on_map": (b.bus_1, b.bus_2) in active} for b in boundaries(lines)],
        "map_share_cheapest": cmap.share(),
    }
    if x is not None and y is not None:
        totals = {ln.vehicle: ln.total(x, y) for ln in lines}
        rep["at"] = {"x": x, "y": y, "totals_kusd": totals, "cheapest": min(totals, key=totals.get)}
    return rep
