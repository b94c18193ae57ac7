"""Kinematics and statics of the model graph, solved per mode.

Every element is a set of linear constraints on shaft speeds (Σ c ω = 0):

- fixed gear and gearbox (in a gear): ω_in − i ω_out = 0,
- an engaged clutch: ω_a − ω_b = 0 (the engine clutch included),
- an engaged brake: ω = 0,
- a planetary set: ω_s − (1 + k) ω_c + k ω_r = 0 (Willis, Eq. 11).

For a mode (which clutches and brakes are engaged, which gear, which sources
are on) the graph stacks the constraints and solves for their null space: its
dimension on the part of the driveline that matters is the mode's degrees of
freedom, and its vectors give each source's speed relative to the output.
By virtual work, the torques that the sources and the output load can put on
the driveline in steady state are the ones orthogonal to every allowed motion;
a source that is on but can only carry zero torque there has no torque path
(nothing reacts its torque).  No ratio is typed in by hand: 2.35 and −2.51 of
the HESV's parallel mode 1 come out of this solve.

The same solve gives each constraint's internal torque (its Lagrange
multiplier: the sun torque of a planetary set) for given source torques, and
with the speeds each set's meshing power ``T_s (ω_s − ω_c)``, of which the set
loses ``1 − η0`` (``components.planetary``).  A one-degree-of-freedom mode turns
that into an efficiency per source (``ModeReport.mesh_efficiency``: each
source's power pays the mesh losses along its own path); a two-degree-of-
freedom mode into a meshing power per unit engine torque, linear in the two
speeds (``ModeReport.split_mesh_power``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hesbus_cli.components.driveline import FixedGear, FrictionClutch, Gearbox
from hesbus_cli.components.planetary import PlanetaryGearSet, ShaftBrake, ShaftClutch

TOL = 1e-9


@dataclass
class Mode:
    name: str
    engaged: frozenset               # clutch and brake names
    sources_on: frozenset
    drives_wheels: bool = True
    gear: int | None = None          # gearbox gear index, where there is a gearbox
    notes: str = ""


@dataclass
class ModeReport:
    """What the graph derives for one mode.

    ``ratios``: ω_source / ω_output where the mode has one degree of freedom
    (without losses the output torque from a source is the same ratio times its
    torque; ``mesh_efficiency`` gives what the planetary meshes take of it).  ``speed_relations``: with two, ω_source = a·ω_output + b·ω_free,
    ω_free being the speed of the source named in ``free_speed``.
    ``torque_balance``: with two, the steady torques per unit torque of that
    source (``output``: the torque delivered to the output).
    """

    name: str
    dof: int
    ratios: dict
    speed_relations: dict
    free_speed: str | None
    torque_balance: dict
    feasible: bool
    problems: list = field(default_factory=list)
    shaft_ratios: dict = field(default_factory=dict)   # every shaft's ω / ω_output (dof 1; ω / ω_engine
                                                       # in a mode that does not drive the wheels)
    shaft_relations: dict = field(default_factory=dict)  # every shaft's (a, b) as speed_relations (dof 2)
    # dof 1: source -> its power's efficiency through the planetary meshes (1 where no set turns); in
    # a mode that drives no wheels, the driving source's transfer to the other
    mesh_efficiency: dict = field(default_factory=dict)
    # dof 2: set -> (1 - η0, c_d, c_e): its meshing power per N·m of the free source's torque, with
    # the split's torque balance, is c_d ω_output + c_e ω_free
    split_mesh_power: dict = field(default_factory=dict)

    def split_mesh_loss(self, torque, w_output, w_free):
        """Power the planetary meshes lose in a two-degree-of-freedom mode [W], the free
        source giving ``torque`` [N·m] (the others by the torque balance)."""
        return sum(loss * abs(torque * (c_d * w_output + c_e * w_free))
                   for loss, c_d, c_e in self.split_mesh_power.values())

    def as_dict(self) -> dict:
        return {"name": self.name, "dof": self.dof, "ratios": self.ratios,
                "speed_relations": {k: list(v) for k, v in self.speed_relations.items()},
                "free_speed": self.free_speed, "torque_balance": self.torque_balance,
                "mesh_efficiency": self.mesh_efficiency,
                "split_mesh_power": {k: list(v) for k, v in self.split_mesh_power.items()},
                "feasible": self.feasible, "problems": self.problems}


def _nullspace(a: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the null space (columns)."""
    if a.shape[0] == 0:
        return np.eye(a.shape[1])
    u, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > TOL * max(1.0, s.max() if len(s) else 1.0)))
    return vt[rank:].T


def named_constraints(graph, mode: Mode) -> list[tuple]:
    """(component name, Σ c ω = 0 coefficients) of every constraint the mode has."""
    out = []
    for name, c in graph.components.items():
        if isinstance(c, FixedGear):
            out.append((name, {c.input: 1.0, c.output: -c.ratio}))
        elif isinstance(c, Gearbox):
            if mode.gear is not None:
                out.append((name, {c.input: 1.0, c.output: -float(c.ratios[mode.gear])}))
        elif isinstance(c, FrictionClutch):
            if name in mode.engaged:
                out.append((name, {c.input: 1.0, c.output: -1.0}))
        elif isinstance(c, ShaftClutch):
            if name in mode.engaged:
                a, b = c.shafts
                out.append((name, {a: 1.0, b: -1.0}))
        elif isinstance(c, ShaftBrake):
            if name in mode.engaged:
                out.append((name, {c.shaft: 1.0}))
        elif isinstance(c, PlanetaryGearSet):
            out.append((name, c.willis()))
    return out


def _internal_torques(a: np.ndarray, external: np.ndarray, load_index: int | None):
    """Each constraint's internal torque (Lagrange multiplier) in steady state under the
    ``external`` torques on the shafts, with the load on shaft ``load_index`` (if any)
    whatever balances them: Σ_rows a[r, s] λ_r + external[s] (+ load) = 0 for every
    shaft, least squares (a redundant constraint shares its torque at minimum norm)."""
    cols = [a.T]
    if load_index is not None:
        e = np.zeros((a.shape[1], 1))
        e[load_index] = 1.0
        cols.append(e)
    x = np.linalg.lstsq(np.hstack(cols), -external, rcond=None)[0]
    return x[:a.shape[0]]


def _mesh_coefficients(graph, rows, names, a, sidx, external, load_index, speed):
    """set name -> (1 - η0, meshing power per unit of the external torques and of the
    ``speed`` vector's motion) of every planetary set in the rows."""
    lam = _internal_torques(a, external, load_index)
    out = {}
    for r, name in enumerate(names):
        c = graph.components[name]
        if isinstance(c, PlanetaryGearSet) and c.sun in sidx and c.carrier in sidx:
            out[name] = (1.0 - c.mesh_efficiency, float(lam[r] * (speed[sidx[c.sun]] - speed[sidx[c.carrier]])))
    return out


def _components(shafts, cons):
    """Groups of shafts that turn together-or-related (joined by some constraint)."""
    parent = {s: s for s in shafts}

    def find(s):
        while parent[s] != s:
            parent[s] = parent[parent[s]]
            s = parent[s]
        return s
    for c in cons:
        keys = list(c)
        for k in keys[1:]:
            parent[find(k)] = find(keys[0])
    groups: dict = {}
    for s in shafts:
        groups.setdefault(find(s), set()).add(s)
    return list(groups.values())


def analyse_mode(graph, mode: Mode, output_shaft: str | None = None) -> ModeReport:
    output = output_shaft or graph.wheel_shaft
    shafts = sorted(graph.shafts)
    named = named_constraints(graph, mode)
    cons = [c for _, c in named]
    problems = []
    source_shaft = {n: graph.components[n].shaft for n in sorted(mode.sources_on)}
    # the part of the driveline that matters: what the output and the running sources sit in
    groups = _components(shafts, cons)
    wanted = {output} if mode.drives_wheels else set()
    wanted |= set(source_shaft.values())
    part = set().union(*[g for g in groups if g & wanted]) if wanted else set()
    sub = sorted(part)
    sidx = {s: i for i, s in enumerate(sub)}
    kept = [(name, c) for name, c in named if set(c) <= part]
    rows = [c for _, c in kept]
    a = np.zeros((len(rows), len(sub)))
    for r, c in enumerate(rows):
        for s, v in c.items():
            a[r, sidx[s]] += v
    n = _nullspace(a)
    dof = n.shape[1]
    if mode.drives_wheels:
        for src, sh in source_shaft.items():
            if not any(sh in g and output in g for g in groups):
                problems.append(f"{src} is on but not connected to the output shaft {output!r}")
        out_row = n[sidx[output]] if output in sidx else np.zeros(dof)
        if dof == 0 or np.all(np.abs(out_row) < TOL):
            problems.append(f"the output shaft {output!r} cannot turn in this mode (locked)")
    ratios, relations, free_name, shaft_ratios, shaft_relations = {}, {}, None, {}, {}
    if mode.drives_wheels and dof >= 1 and output in sidx and np.any(np.abs(n[sidx[output]]) > TOL):
        # a basis whose first vector moves the output by 1 and the others not at all
        o = n[sidx[output]]
        j = int(np.argmax(np.abs(o)))
        b0 = n[:, j] / o[j]
        others = [n[:, k] - b0 * o[k] for k in range(dof) if k != j]
        if dof == 1:
            for src, sh in source_shaft.items():
                if sh in sidx:
                    ratios[src] = _clean(b0[sidx[sh]])
            shaft_ratios = {sh: _clean(b0[sidx[sh]]) for sh in sub}
        elif dof == 2:
            free = others[0]
            # express the free motion by the first running source that moves in it
            ref = next((s for s, sh in sorted(source_shaft.items()) if sh in sidx and abs(free[sidx[sh]]) > TOL), None)
            if ref is not None:
                free = free / free[sidx[source_shaft[ref]]]
                base = b0 - free * b0[sidx[source_shaft[ref]]]
                for src, sh in source_shaft.items():
                    if sh in sidx:
                        relations[src] = (_clean(base[sidx[sh]]), _clean(free[sidx[sh]]))
                shaft_relations = {sh: (_clean(base[sidx[sh]]), _clean(free[sidx[sh]])) for sh in sub}
                free_name = ref
    if not mode.drives_wheels and dof == 1 and source_shaft:
        # no output: speeds relative to the first running source (the engine where it runs)
        engines = [n for n in source_shaft if graph.components[n].__class__.__name__ == "Engine"]
        ref = engines[0] if engines else next(iter(source_shaft))
        v = n[:, 0]
        if abs(v[sidx[source_shaft[ref]]]) > TOL:
            for src, sh in source_shaft.items():
                ratios[src] = _clean(v[sidx[sh]] / v[sidx[source_shaft[ref]]])
            # here relative to that source: nothing turns the output
            shaft_ratios = {sh: _clean(v[sidx[sh]] / v[sidx[source_shaft[ref]]]) for sh in sub}
    # statics: torques on the running sources (and the output load) orthogonal to every motion
    bearing = [sh for sh in source_shaft.values() if sh in sidx]
    names = [src for src, sh in source_shaft.items() if sh in sidx]
    if mode.drives_wheels and output in sidx:
        bearing = bearing + [output]
        names = names + ["output"]
    balance = {}
    if bearing:
        m = np.array([[n[sidx[sh], k] for sh in bearing] for k in range(dof)]) if dof else np.zeros((0, len(bearing)))
        t_null = _nullspace(m)
        for k, src in enumerate(names):
            if src != "output" and (t_null.shape[1] == 0 or np.all(np.abs(t_null[k]) < 1e-7)):
                problems.append(f"{src} cannot carry torque in this mode: nothing reacts it "
                                "(no member is held or loaded against it)")
        if dof == 2 and "output" in names and free_name in names:
            # the split itself: the sources whose speed depends on the free speed, and
            # the output (a source tied to the output by a fixed ratio just adds to it)
            split = [k for k, src in enumerate(names)
                     if src == "output" or abs(relations.get(src, (0.0, 0.0))[1]) > TOL]
            t_split = _nullspace(m[:, split])
            if t_split.shape[1] == 1:
                v = t_split[:, 0]
                sub_names = [names[k] for k in split]
                ref_k = sub_names.index(free_name)
                if abs(v[ref_k]) > 1e-7:
                    balance = {src: _clean((-v[k] if src == "output" else v[k]) / v[ref_k])
                               for k, src in enumerate(sub_names)}
    # the planetary meshes' losses
    row_names = [name for name, _ in kept]
    mesh_eff, split_mesh = {}, {}
    has_sets = any(isinstance(graph.components[name], PlanetaryGearSet) for name in row_names)
    if has_sets and dof == 1 and shaft_ratios and mode.drives_wheels:
        speed = np.array([shaft_ratios.get(sh, 0.0) for sh in sub])
        for src, sh in source_shaft.items():
            if sh not in sidx or abs(speed[sidx[sh]]) < TOL:
                continue
            ext = np.zeros(len(sub))
            ext[sidx[sh]] = 1.0
            terms = _mesh_coefficients(graph, rows, row_names, a, sidx, ext, sidx[output], speed)
            lost = sum(loss * abs(p) for loss, p in terms.values())
            mesh_eff[src] = _clean(1.0 - lost / abs(speed[sidx[sh]]))
    elif has_sets and dof == 1 and ratios and len(ratios) == 2:
        # no output (a parking charge): one source drives the other; the efficiency of that
        # transfer, under the driving source's name (``ratios`` are relative to it)
        drive, other = sorted(ratios, key=lambda src: ratios[src] != 1.0)
        speed = np.array([shaft_ratios.get(sh, 0.0) for sh in sub])
        if abs(ratios[other]) > TOL:
            ext = np.zeros(len(sub))
            ext[sidx[source_shaft[drive]]] = 1.0
            ext[sidx[source_shaft[other]]] = -1.0 / ratios[other]
            terms = _mesh_coefficients(graph, rows, row_names, a, sidx, ext, None, speed)
            lost = sum(loss * abs(p) for loss, p in terms.values())
            mesh_eff = {drive: _clean(1.0 - lost), other: 1.0}
    if has_sets and dof == 2 and balance and free_name is not None:
        ext = np.zeros(len(sub))
        for src, t in balance.items():
            if src != "output":
                ext[sidx[source_shaft[src]]] += t
        load = sidx[output]
        along_d = np.array([shaft_relations.get(sh, (0.0, 0.0))[0] for sh in sub])
        along_e = np.array([shaft_relations.get(sh, (0.0, 0.0))[1] for sh in sub])
        t_d = _mesh_coefficients(graph, rows, row_names, a, sidx, ext, load, along_d)
        t_e = _mesh_coefficients(graph, rows, row_names, a, sidx, ext, load, along_e)
        split_mesh = {name: (t_d[name][0], t_d[name][1], t_e[name][1]) for name in t_d}
    feasible = not problems
    return ModeReport(mode.name, dof, ratios, relations, free_name, balance, feasible, problems, shaft_ratios,
                      shaft_relations, mesh_eff, split_mesh)


def _clean(x: float) -> float:
    x = float(x)
    r = round(x, 10)
    return 0.0 if r == 0 else r


def implicit_modes(graph) -> list[Mode]:
    """The modes of a chain vehicle (TV, HEV, HHV): each gear with the engine
    clutch engaged and every source on, and, for hybrids, the machine alone."""
    modes = []
    clutches = frozenset(n for n, c in graph.components.items() if isinstance(c, (FrictionClutch, ShaftClutch)))
    sources = frozenset(p.source_name for p in graph.paths.values())
    gb = next((c for c in graph.components.values() if isinstance(c, Gearbox)), None)
    gears = range(gb.n_states) if gb is not None else [None]
    for g in gears:
        label = f"gear_{g + 1}" if g is not None else "direct"
        modes.append(Mode(label, clutches, sources, True, g))
    machines = frozenset(p.source_name for p in graph.machine_paths())
    if machines:
        modes.append(Mode("machine_alone", frozenset(), machines, True, 0 if gb is not None else None))
    return modes


def check(graph) -> list[ModeReport]:
    modes = getattr(graph, "modes", None) or implicit_modes(graph)
    ref = getattr(graph, "ratio_reference_shaft", None)
    return [analyse_mode(graph, m, ref) for m in modes]
