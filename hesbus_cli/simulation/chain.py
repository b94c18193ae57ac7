"""Buses whose sources reach the wheels along chains of elements: the TV, HEV and HHV.

The model graph gives each source its path of elements to the wheel shaft
(``graph.model_graph.SourcePath``); the modes are the graph's implicit ones
(``graph.kinematics.implicit_modes``): each gear with the engine clutch
engaged, and, for a hybrid, the machine alone with the clutch open.

- Alone on its path, the engine supplies the whole wheel torque; its strategy
  (the gear schedule) carries no state, so stretches of intervals are
  evaluated at once on arrays (``quasi_static.evaluate``).
- A parallel hybrid's strategy (``strategies.parallel_rule_based``) shares
  the wheel torque between the engine path and the machine path interval by
  interval, within what each and the storage can give this step
  (``hybrid.decide_interval``); the engine path is then evaluated on whole
  arrays with its share.

Both run through ``engine.simulate`` with its forward check; the conventional
and parallel-hybrid powertrains (``simulation/powertrains/``) start them.  The first run
evaluates the whole cycle on arrays; after a correction of the forward check
the intervals from it on are evaluated anew in windows ahead of the one being
run (``FIRST_WINDOW``, doubling to ``WINDOW`` while no other correction
comes), not over the whole rest of the cycle, so a day-long cycle costs in
proportion to its length.  A parallel hybrid goes further: the corrected
interval and the one after it take the forward check's own candidate rows
(``hybrid.candidate_rows``), and the rest stays as it was where the gear after
the correction is the same.  The gear schedule (a hysteresis state machine)
goes on in each window from the gear of the interval before it, so the
windows give, bit for bit, what the whole cycle at once would.

A correction costs the same wherever it falls (issue 10: a storage at its floor
on a long day makes hundreds).  Where the machine may not drive, which is that case,
the forward check judges its candidates in plain floats (``_walk``:
``hybrid.CandidateRow``, the float twin of the candidate rows, bit for bit), from the
highest down; and where the margin between the wheel torque and the engine path's full
load provably falls from one candidate to the next (``CandidateRow.falls``, as between
the neighbours a refining pass spans: one gear, one clutch state), it judges only the
two or three around where the margin crosses, the others being out of reach, so that
a correction judges some six candidates of 144 and decides three; the two rows the
run takes after it are the twin's too (``_rows_after_correction``), and the corrected
interval's decision the check's own.  Elsewhere (the
machine may drive, or a strategy weighs candidates with its step model, whose engine
columns are arrays only) the check evaluates rows on arrays: its second pass evaluates
the grids its third is likely to ask for in the same call (``_candidate_rows``), and
with them the next interval's first grid from the end speeds the third will likely
find (``_next_interval_blocks``), so that a correction makes one evaluation of
candidate rows; the candidates the engine path cannot carry alone are not decided
where the machine may not drive (``hybrid.candidate_feasible``), and the ratios and
inertias of each gear are looked up (``hybrid.GearTables``).  Every row is the one the
interval alone would give and every answer the one judging all candidates would give,
so the results do not move (tests/test_correction_rows.py, tests/test_array_twins.py).
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.components.electric import ElectricMachine
from hesbus_cli.simulation.core import STANDSTILL
from hesbus_cli.simulation.drives import ElectricDrive
from hesbus_cli.simulation.forward_check import PASSES, LazyGrid, grid
from hesbus_cli.simulation.hybrid import (TOL, CandidateRow, ChainStarter, GearTables, HybridResult,
                                          candidate_feasible, candidate_rows, candidate_rows_blocks, decide_interval,
                                          decide_step, engine_path_possible, lumped_shafts, make_drive, precompute,
                                          start_step)
from hesbus_cli.simulation.parallel_step import ParallelStepModel
from hesbus_cli.simulation.quasi_static import Intervals, SimulationResult, evaluate, evaluate_in_blocks

# Intervals evaluated anew at once after a correction: FIRST_WINDOW, doubling up to WINDOW
# as the run goes on without another (what the next correction discards stays bounded).
FIRST_WINDOW = 64
WINDOW = 2048
ROWS_KEPT = 16          # candidate rows kept: the check's passes, the grids evaluated ahead, the next interval's
SPECULATED = 3          # grids of the check's next pass evaluated ahead, around the likely one
AHEAD = 4               # end speeds of a corrected interval whose next interval's first grid is evaluated ahead
AHEAD_BELOW, AHEAD_ABOVE = 1.5, 2.5     # ... within these last-pass spacings below and above the likely one


class ChainRun:
    # a parallel hybrid's forward check in plain floats where it can (``_walk``); False: on
    # arrays throughout (the tests compare the two)
    FLOAT_ROWS = True

    def __init__(self, graph, cycle, *, strategy=None, initial_level=None):
        self.graph = graph
        self.cycle = cycle
        self.t = cycle.time_s
        self.dt = np.diff(self.t)
        self.grade = 0.5 * (cycle.grade[1:] + cycle.grade[:-1])
        self.v = cycle.speed_mps.astype(float).copy()
        self.n = len(self.dt)
        machines = graph.machine_paths() if graph.powertrain != "conventional" else []
        self.hybrid = bool(machines)
        self.path = graph.engine_path if self.hybrid else graph.primary
        self.gb = self.path.gearbox_index
        if self.hybrid:
            self._init_hybrid(machines[0], strategy or graph.strategy, initial_level)
            self.candidates = 48
        else:
            self.steps = None
            self.candidates = 64

    # ------------------------------------------------------------------ engine alone
    def _run_batch(self, k):
        """Intervals k, k+1, ... window by window, to the first the path cannot deliver."""
        v, gb = self.v, self.path.gearbox_index
        if self.steps is None:
            # the whole cycle as scheduled first, in blocks (a long day's time linear in its length)
            self.steps = evaluate_in_blocks(self.graph, self.path, v[:-1], v[1:], self.dt, self.grade,
                                            self._scheduled())
            bad = np.flatnonzero(~self.steps.feasible)
            return int(bad[0]) if len(bad) else None
        size = FIRST_WINDOW
        while k < self.n:
            b = min(self.n, k + size)
            # the gear schedule is a state machine: on from the gear of interval k - 1
            gear = int(self.steps.states[gb][k - 1]) if gb is not None and k > 0 else 0
            states = self.path.states(0.5 * (v[k + 1:b + 1] + v[k:b]), gear)
            part = evaluate(self.graph, self.path, v[k:b], v[k + 1:b + 1], self.dt[k:b], self.grade[k:b],
                            states)
            self.steps.splice(k, part)
            bad = np.flatnonzero(~part.feasible)
            if len(bad):
                return k + int(bad[0])
            k, size = b, min(2 * size, WINDOW)
        return None

    def _scheduled(self):
        """The elements' states of intervals k .. b - 1 as a function of (k, b), block after
        block, each block's gears on from the last of the one before (``evaluate_in_blocks``:
        no array of the whole day made for it)."""
        v, gb, last = self.v, self.path.gearbox_index, [0]

        def states(k, b):
            out = self.path.states(0.5 * (v[k + 1:b + 1] + v[k:b]), last[0])
            if gb is not None and b > k:
                last[0] = int(out[gb][-1])
            return out
        return states

    def _feasible_batch(self, k, cand):
        path = self.path
        m = len(cand)
        prev = [s[k - 1] if k > 0 else 0 for s in self.steps.states]
        vm = 0.5 * (self.v[k] + cand)
        states = [np.full(m, s, np.intp) for s in prev]
        gb = path.gearbox_index
        if gb is not None:
            gearbox = path.elements[gb]
            states[gb] = gearbox.next_gears(int(prev[gb]), vm)
        return evaluate(self.graph, path, np.full(m, self.v[k]), cand, np.full(m, self.dt[k]),
                        np.full(m, self.grade[k]), states).feasible

    # ------------------------------------------------------------------ parallel hybrid
    COLUMNS = ("vm", "dt", "t_wheel", "w_wheel", "cap_e", "r_m", "eta_m", "w_m", "w_in")
    ENGINE_COLUMNS = ("w_e", "te0", "te_slope")     # for a strategy that weighs candidates (``needs_step_model``)

    def _init_hybrid(self, mp, strategy, initial_level):
        graph = self.graph
        self.mp = mp
        self.strategy = strategy
        self.drive = make_drive(graph, mp, strategy)
        storage = mp.source.storage
        level0 = graph.initial_levels[storage] if initial_level is None else initial_level
        self.lumped = lumped_shafts(graph, self.path, mp)
        self.state = np.empty(self.n + 1)
        self.state[0] = self.drive.state_of(level0)
        self.rec = {k: np.zeros(self.n) for k in ("t_engine_wheel", "t_machine_wheel", "t_machine", "t_brake",
                                                  "rec1", "rec2", "rec3", "rec4", "start_energy", "start_power",
                                                  "start_fuel")}
        self.engine_on = np.zeros(self.n, bool)
        self.engine_start = np.zeros(self.n, bool)
        self.starts_end = 0             # every start recorded lies below this interval
        self.starter = ChainStarter(graph, self.path, self.drive, strategy)
        self.acc_power = graph.chassis.accessory_power_w
        self.electric = isinstance(self.drive, ElectricDrive)
        self.pre = None                 # the precompute (hybrid.precompute) of intervals 0 .. pre_end - 1
        self.pre_end = 0
        self.rows_cache = []            # the forward check's latest candidate rows (``_candidate_rows``)
        # a strategy that weighs candidate controls sees them through the step model
        self.model = (ParallelStepModel(graph, self.path, mp, self.drive,
                                        strategy.equivalent_fuel_conversion_efficiency)
                      if strategy.needs_step_model else None)
        self.columns = self.COLUMNS + (self.ENGINE_COLUMNS if self.model is not None else ())
        self.cols = [[0.0] * self.n for _ in self.columns]
        self.tables = None              # hybrid.GearTables of the engine path, made at the first correction
        self.twin = None                # hybrid.CandidateRow on them (not for a strategy that weighs candidates)
        self.judged_key, self.judged, self.judge = None, {}, None      # ``_judge``
        self.decided = None             # ((interval, end speed), ``decide_step``) of the check's last feasible one

    def _precompute(self, k, size):
        """The precompute of intervals k .. k + size - 1 (fewer at the end), the gears on
        from the gear of interval k - 1."""
        v, b = self.v, min(self.n, k + size)
        gb = self.path.gearbox_index
        gear = int(self.pre.states[gb][k - 1]) if gb is not None and k > 0 else 0
        part = Intervals(precompute(self.graph, self.path, self.mp, self.lumped, v[k:b], v[k + 1:b + 1],
                                    self.dt[k:b], self.grade[k:b], start_gear=gear, model=self.model))
        if self.pre is None:
            self.pre = part
        else:
            self.pre.splice(k, part)
        for col, key in zip(self.cols, self.columns):
            col[k:b] = part.data[key].tolist()
        self.pre_end = b

    def _candidate_rows(self, i, cand):
        """``hybrid.candidate_rows`` of interval i for end speeds ``cand``, from the current
        v[i] and the gear of interval i - 1; the latest few are kept, for the forward
        check's passes and the run after its correction to share.

        Where ``cand`` refines a grid of the check's pass before (the candidates between
        two neighbours of it) and the machine may not drive, the grids of the next pass
        the check is likely to ask for are evaluated in the same call: the engine path's
        full load less the wheel torque, drawn straight between those two neighbours,
        says where in ``cand`` the deliverable speeds end, and the grids around it
        (``SPECULATED``) come along.  Each row is what it would be alone (the rows are
        evaluated element by element), so only the work changes; a grid not asked for
        is dropped with the cache.  Where those are the last pass's grids, the next
        interval's first grid comes along too (``_next_interval_blocks``)."""
        gb = self.gb
        gear_before = int(self.pre.data["states"][gb][i - 1]) if gb is not None and i > 0 else 0
        key = (i, float(self.v[i]), gear_before)
        m = len(cand)
        first, last = float(cand[0]), float(cand[-1])
        parent = None
        for e in self.rows_cache:
            if e.key == key and e.lo == first and e.hi == last and len(e.cand) == m \
                    and (e.cand is cand or bool((e.cand == cand).all())):
                return e.rows
        depth = 1
        for e in reversed(self.rows_cache):
            if e.key == key:
                c2 = e.cand
                h = int(np.searchsorted(c2, first))       # the first candidate equal to ``first``, if any
                if h + 1 < len(c2) and c2[h] == first and c2[h + 1] == last:
                    parent, depth = (e.rows, h), e.depth + 1
                    break
        grids = [np.asarray(cand, float)]
        ahead = []
        if parent is not None and depth < PASSES and m > 2:
            more, pred = self._next_grids(i, cand, *parent)
            grids += more
            if more and depth + 1 == PASSES and i + 1 < self.n:
                ahead = self._next_interval_blocks(i, gear_before, more, pred, first, last, m)
        self._make_tables()
        if len(grids) == 1:
            rows_all = candidate_rows(self.graph, self.path, self.mp, self.lumped, self.v[i], grids[0], self.dt[i],
                                      self.grade[i], gear_before, self.tables, model=self.model)
            self.rows_cache = self.rows_cache[-(ROWS_KEPT - 1):] + [_Rows(key, grids[0].copy(), rows_all, depth)]
            return rows_all
        blocks = [(self.v[i], np.concatenate(grids), self.dt[i], self.grade[i], gear_before)] + ahead
        rows_all = (candidate_rows_blocks if ahead else _rows_of_one)(self.graph, self.path, self.mp, self.lumped,
                                                                       blocks, self.tables, model=self.model)
        entries = [_Rows(key, g, rows_all, depth + (b > 0), b * m) for b, g in enumerate(grids)]
        at = len(grids) * m
        for v_s, c_s, _, _, gear_s in ahead:
            entries.append(_Rows((i + 1, v_s, gear_s), c_s, rows_all, 1, at))
            at += len(c_s)
        self.rows_cache = self.rows_cache[-(ROWS_KEPT - len(entries)):] + entries
        return entries[0].rows

    def _next_grids(self, i, cand, rows, j):
        """The grids of the check's next pass around where the deliverable end speeds of
        ``cand`` (between candidates j and j + 1 of the grid of ``rows``) likely end, and
        that end speed, the margin drawn straight between them; none (and None) where the
        machine may drive (the engine path's margin does not say then)."""
        if self.strategy.machine_may_drive(self.drive.level_of(self.state[i])):
            return [], None
        margin = rows["cap_e"][j:j + 2] - rows["t_wheel"][j:j + 2]
        lo_m, hi_m = float(margin[0]), float(margin[1])
        m = len(cand)
        if not (lo_m >= 0.0 > hi_m):
            return [], None
        share = lo_m / (lo_m - hi_m)
        at = int(share * (m - 1))
        out = []
        for q in range(max(0, at - SPECULATED // 2), min(m - 1, at + SPECULATED // 2 + 1)):
            out.append(grid(float(cand[q]), float(cand[q + 1]), m))
        return out, float(cand[0]) + share * (float(cand[-1]) - float(cand[0]))

    def _next_interval_blocks(self, i, gear_before, last_grids, pred, first, last, m) -> list:
        """Blocks (``hybrid.candidate_rows_blocks``) of interval i + 1 from the end speeds of
        interval i the check's last pass will likely find (the candidates of ``last_grids``
        nearest ``pred``, a little above and below it: the margin is not quite straight),
        each from the gear interval i ends in there: the first grid the check asks for there,
        where i + 1 falls short too, and the row the run takes where it does not
        (``_rows_after_correction``).  One evaluation then serves a correction and the start
        of the next."""
        if AHEAD <= 0:
            return []
        spacing = (last - first) / ((m - 1) * (m - 1))
        lo, hi = pred - AHEAD_BELOW * spacing, pred + AHEAD_ABOVE * spacing
        ends = set()
        for g in last_grids:            # each grid rising
            ends.update(g[int(np.searchsorted(g, lo)):int(np.searchsorted(g, hi, side="right"))].tolist())
        if not ends:
            return []
        ends = sorted(ends)[-AHEAD:]
        gb = self.gb
        v0 = float(self.v[i])
        if gb is not None:
            gearbox = self.path.elements[gb]
            gears = [gearbox.next_gear(gear_before, 0.5 * (v0 + x)) for x in ends]
        else:
            gears = [0] * len(ends)
        target = grid(0.0, float(self.v[i + 2]), self.candidates)
        return [(x, target, self.dt[i + 1], self.grade[i + 1], int(gear)) for x, gear in zip(ends, gears)]

    def _make_tables(self):
        """The engine path's ``GearTables`` and, where the forward check can judge candidates
        in plain floats, their ``CandidateRow`` (once, at the first correction)."""
        if self.tables is None:
            self.tables = GearTables(self.graph, self.path, self.mp, self.lumped)
            if self.model is None and self.FLOAT_ROWS:
                twin = CandidateRow(self.graph, self.path, self.mp, self.tables)
                self.twin = twin if twin.usable else None

    def _gear_before(self, i) -> int:
        gb = self.gb
        return int(self.pre.data["states"][gb][i - 1]) if gb is not None and i > 0 else 0

    def _judge(self, i):
        """``hybrid.CandidateRow.judge_at`` of interval i from its current start speed and the
        gear before it, and the candidates judged there so far (the check's passes share
        their ends, and the run its answer: ``_rows_after_correction``)."""
        v0, gear_before = float(self.v[i]), self._gear_before(i)
        key = (i, v0, gear_before)
        if self.judged_key != key:
            self.judged_key = key
            self.judged = {}
            self.judge = self.twin.judge_at(v0, float(self.dt[i]), float(self.grade[i]), gear_before)
        return self.judge, self.judged

    def _walk(self, i, cand) -> list:
        """``_feasible_hybrid`` where the machine may not drive, in plain floats
        (``hybrid.CandidateRow``, the float twin of the candidate rows), the answer
        ``candidate_feasible``'s element by element: candidates whose wheel torque the
        engine path's full load cannot carry (``hybrid.engine_path_possible``) are passed
        over and the others decided from the highest down, up to the first the strategy
        delivers.

        Which candidates are possible is found without judging each: where the margin
        provably falls from one candidate to the next (``CandidateRow.falls``: one gear and
        clutch state, the wheel torque rising faster than the full load can, as between the
        neighbours of a pass the check refines), the possible ones are those below one end
        speed, found by drawing the margin straight between the candidates known on either
        side of it (two or three judged of 48); otherwise (the first pass, across gears) each
        is judged from the top, and the first pass stops one or two below it.  The last
        candidate found feasible is kept with its decision, which the run takes for the
        interval where it is the answer (``_run_hybrid``: not decided twice).

        Why: on a long day the battery at its floor makes hundreds of corrections in runs
        where the engine alone cannot follow the trace; judged on arrays each pass cost some
        60 numpy calls on a few dozen elements (about 0.45 ms per correction with the
        bookkeeping of rows evaluated ahead: issue 10)."""
        judge, judged = self._judge(i)
        strategy, drive, starter, twin = self.strategy, self.drive, self.starter, self.twin
        dt = float(self.dt[i])
        m = len(cand)

        def at(j, gear=None):
            v1 = cand[j]
            got = judged.get(v1)
            if got is None:
                got = judged[v1] = judge(v1, gear)
            return got

        def margin(x):
            dem, cap = x[1], x[2]
            return (cap * (1 + 1e-9) + 2 * TOL + 1e-9 * abs(dem)) - (dem - TOL)

        out = [False] * m
        order = None
        # a pass that refines the one before has both its ends judged already (the first
        # pass, from standstill to the trace, spans gears: judged from the top)
        v_lo, v_hi = cand[0], cand[m - 1]
        lo_x, hi_x = judged.get(v_lo), judged.get(v_hi)
        if m > 2 and lo_x is not None and hi_x is not None:
            if twin.falls(lo_x, hi_x, dt, 0.5 * (v_hi - v_lo) / (m - 1)):
                # the possible candidates are 0 .. top
                if engine_path_possible(hi_x[1], hi_x[2]):
                    top = m - 1
                elif not engine_path_possible(lo_x[1], lo_x[2]):
                    return out
                else:
                    top = self._last_possible(at, margin, lo_x, hi_x, m, lo_x[0])
                order = range(top, -1, -1)
        for j in (order if order is not None else range(m - 1, -1, -1)):
            x = at(j)
            gear, dem, cap_e, vm, ww, w_in = x
            if order is None and not engine_path_possible(dem, cap_e):
                continue
            r_m = twin.mp_ratio[gear]
            res = decide_step(strategy, drive, starter, self.state[i], vm, dt, dem, ww, cap_e, r_m, twin.eta_m[gear],
                              r_m * ww, w_in, bool(self.engine_on[i - 1]) if i > 0 else True)
            if res[4]:
                self.decided = ((i, cand[j]), res)      # the run takes it where this is the answer
                out[j] = True
                break
        return out

    @staticmethod
    def _last_possible(at, margin, lo_x, hi_x, m, gear) -> int:
        """The last possible candidate where they are a prefix, candidate 0 possible and
        m - 1 not: the margin drawn straight between the nearest known on either side,
        each guess and its neighbour judged (a bisection after three guesses)."""
        lo, hi, h_lo, h_hi = 0, m - 1, margin(lo_x), margin(hi_x)
        guesses = 0
        while hi - lo > 1:
            if guesses < 3 and h_lo > h_hi:
                q = lo + int((hi - lo) * h_lo / (h_lo - h_hi))
            else:
                q = (lo + hi) // 2
            q = min(max(q, lo + 1), hi - 1)
            guesses += 1
            # the guess, then its neighbour on the side the crossing lies
            for j in (q, None):
                if j is None:
                    j = q + 1 if lo == q else q - 1
                    if not lo < j < hi:
                        break
                x = at(j, gear)
                if engine_path_possible(x[1], x[2]):
                    lo, h_lo = j, margin(x)
                else:
                    hi, h_hi = j, margin(x)
        return lo

    def _set_values(self, i, row):
        """Interval i's precompute set to one row of plain values (``hybrid.CandidateRow.row``;
        its length of interval is the interval's own already)."""
        pre = self.pre.data
        for key, val in row.items():
            if key == "states":
                for dst, src in zip(pre[key], val):
                    dst[i] = src
            elif key != "dt":
                pre[key][i] = val
        for col, key in zip(self.cols, self.columns):
            col[i] = row[key]

    def _set_row(self, i, rows, j):
        """Interval i's precompute set to row j of candidate rows."""
        pre = self.pre.data
        for key, val in rows.items():
            if key == "states":
                for dst, src in zip(pre[key], val):
                    dst[i] = src[j]
            else:
                pre[key][i] = val[j]
        for col, key in zip(self.cols, self.columns):
            col[i] = float(rows[key][j])

    def _rows_after_correction(self, k, old_end) -> int:
        """After the forward check lowered v[k + 1]: intervals k and k + 1 from the candidate
        rows (the check's own for k; for k + 1 those of the check's first pass, which the
        check needs next where k + 1 falls short too).  Returns the first interval whose
        precompute is still to be made: the earlier one stays good from k + 2 on where
        interval k + 1 keeps its gear (the gears after it follow from it)."""
        v = self.v
        self._make_tables()
        twin = self.twin
        if twin is not None:
            # both rows in plain floats (``hybrid.CandidateRow``), the numbers the arrays give;
            # interval k's as the check judged it
            judge, judged = self._judge(k)
            x = judged.get(float(v[k + 1]))
            self._set_values(k, twin.row(x if x is not None else judge(float(v[k + 1])), float(self.dt[k])))
        else:
            for e in reversed(self.rows_cache):
                if e.key[0] == k and e.key[1] == float(v[k]):
                    hit = np.flatnonzero(e.cand == v[k + 1])
                    if len(hit):
                        self._set_row(k, e.rows, int(hit[-1]))
                        break
            else:
                return k
        if k + 1 == self.n:
            return self.n
        gb = self.gb
        gear_old = int(self.pre.states[gb][k + 1]) if gb is not None else 0
        if twin is not None:
            # kept: the first candidate the check judges where interval k + 1 falls short too
            judge, judged = self._judge(k + 1)
            x = judged[float(v[k + 2])] = judge(float(v[k + 2]))
            self._set_values(k + 1, twin.row(x, float(self.dt[k + 1])))
        else:
            rows = self._candidate_rows(k + 1, grid(0.0, float(v[k + 2]), self.candidates))
            self._set_row(k + 1, rows, self.candidates - 1)
        same_gear = gb is None or int(self.pre.states[gb][k + 1]) == gear_old
        return old_end if same_gear and k + 2 < old_end else k + 2

    def _run_hybrid(self, k):
        strategy, drive, rec, state, cols = self.strategy, self.drive, self.rec, self.state, self.cols
        starter, engine_on, electric, acc_power = self.starter, self.engine_on, self.electric, self.acc_power
        model = self.model
        # v[k + 1] may have been corrected: intervals k and k + 1 (and the gears on from them) follow from it
        size = self.n if self.pre is None else FIRST_WINDOW
        self.pre_end = k if self.pre is None else self._rows_after_correction(k, self.pre_end)
        st = state[k]
        # starts of an earlier pass over these intervals are gone (looked for below the last
        # one recorded, not over the rest of a day-long cycle at each correction)
        if self.starts_end > k:
            for j in (k + np.flatnonzero(self.engine_start[k:self.starts_end])).tolist():
                self.engine_start[j] = False
                rec["start_energy"][j] = rec["start_power"][j] = rec["start_fuel"][j] = 0.0
        # the first interval is never a start: an engine running there runs already
        was_on = bool(engine_on[k - 1]) if k > 0 else None
        # interval k as the forward check decided it at the end speed it found, from the same
        # row, storage level and engine before (``_walk``): not decided twice
        decided, self.decided = self.decided, None
        if decided is not None and decided[0] != (k, float(self.v[k + 1])):
            decided = None
        # the precompute's columns (lists of floats, filled in place as the windows are made)
        c_vm, c_dt, c_dem, c_ww, c_cap, c_rm, c_eta, c_wm, c_win = cols[:9]
        r_te, r_tmw, r_tm, r_tb, r_1, r_2, r_3, r_4 = (rec[key] for key in (
            "t_engine_wheel", "t_machine_wheel", "t_machine", "t_brake", "rec1", "rec2", "rec3", "rec4"))
        for i in range(k, self.n):
            if i == self.pre_end:
                self._precompute(i, size)
                size = min(2 * size, WINDOW)
            vm_i, dt_i, dem, ww, cap_e = c_vm[i], c_dt[i], c_dem[i], c_ww[i], c_cap[i]
            r_m, eta_m, w_m, w_in = c_rm[i], c_eta[i], c_wm[i], c_win[i]
            weigh = None if model is None else (model, i, cols[9][i], cols[10][i], cols[11][i], was_on)
            if decided is not None:
                t_e, t_mw, t_m, t_b, ok, on, applied, start = decided[1]
                decided = None
            else:
                # hybrid.decide_step inline (the forward check runs it as a function)
                res = decide_interval(strategy, drive, st, vm_i, dt_i, dem, ww, cap_e, r_m, eta_m, w_m, weigh)
                on = strategy.engine_runs(res[5], drive.level_of(st), acc_power, electric)
                if on and was_on is False:
                    t_e, t_mw, t_m, t_b, ok, on, applied, start = start_step(strategy, drive, starter, res, st, vm_i,
                                                                             dt_i, dem, ww, cap_e, r_m, eta_m, w_m,
                                                                             w_in, weigh)
                else:
                    t_e, t_mw, t_m, t_b, ok, _, applied = res
                    start = None
            if not ok:
                return i
            was_on = on
            if start is None:
                # an accumulator moved as the decision found (once); a battery by the torque chosen
                st_new, r1, r2, r3, *more = applied if applied is not None else drive.apply(w_m, t_m, st, dt_i, on)
            else:
                e_start, p_start, v_after, fuel = start
                if applied is not None:
                    st_new, r1, r2, r3, *more = applied
                elif electric:
                    st_new, r1, r2, r3, *more = drive.apply(w_m, t_m, st, dt_i, on, p_start)
                else:
                    st_new, r1, r2, r3, *more = drive.apply(w_m, t_m, st, dt_i, on)
                if v_after is not None:
                    st_new = v_after          # the accumulator's gas gave up the cranking energy
                self.engine_start[i] = True
                self.starts_end = max(self.starts_end, i + 1)
                rec["start_energy"][i], rec["start_power"][i], rec["start_fuel"][i] = e_start, p_start, fuel
            r_te[i], r_tmw[i], r_tm[i], r_tb[i] = t_e, t_mw, t_m, t_b
            r_1[i], r_2[i], r_3[i] = r1, r2, r3
            r_4[i] = more[0] if more else 0.0
            engine_on[i] = on
            st = st_new
            state[i + 1] = st
        return None

    def candidate_grid(self, lo, hi, m):
        """The forward check's candidates: worked out as ``_walk`` asks for them (a hybrid's,
        ``forward_check.LazyGrid``), or an array."""
        return LazyGrid(lo, hi, m) if self.hybrid else grid(lo, hi, m)

    def _feasible_hybrid(self, i, cand):
        if self.tables is None:
            self._make_tables()
        if self.twin is not None and not self.strategy.machine_may_drive(self.drive.level_of(self.state[i])):
            return self._walk(i, cand)
        cand = np.asarray(cand, float)
        return candidate_feasible(self.graph, self.path, self.mp, self.drive, self.lumped, self.strategy,
                                  self.state[i], self.v[i], cand, self.dt[i], self.grade[i],
                                  starter=self.starter, was_on=bool(self.engine_on[i - 1]) if i > 0 else True,
                                  rows=self._candidate_rows(i, cand), model=self.model, i=i)

    # ------------------------------------------------------------------ the engine's protocol
    def run_from(self, k):
        return self._run_hybrid(k) if self.hybrid else self._run_batch(k)

    def feasible_at(self, k, cand):
        return self._feasible_hybrid(k, cand) if self.hybrid else self._feasible_batch(k, cand)

    def cannot_follow(self, k):
        extra = "" if self.hybrid else " (engine over its speed or torque limit in every gear)"
        return (f"{self.graph.name}: at t = {self.t[k]:g} s the powertrain cannot hold even a coast-down "
                f"from {self.v[k] * 3.6:.1f} km/h{extra}")

    def result(self, corrected):
        if not self.hybrid:
            modes = chain_modes(self.path, self.steps.states, self.steps.vm)
            return SimulationResult(self.graph.name, self.cycle.name, self.t, self.cycle.speed_mps, self.v,
                                    self.steps, self.graph, self.path, corrected, modes=modes)
        return self._hybrid_result(corrected)

    def _hybrid_result(self, corrected):
        graph, ep, rec, pre = self.graph, self.path, self.rec, self.pre.data
        v = self.v
        # the engine path with its share, on whole arrays
        states = pre["states"]
        steps = evaluate_in_blocks(graph, ep, v[:-1], v[1:], self.dt, self.grade, states,
                                   t_wheel_share=rec["t_engine_wheel"], engine_off=~self.engine_on,
                                   inertia_shafts=set(ep.shafts[:1]))
        # the start fuel (a declared start penalty, or cranking from fuel) burned in its interval
        steps.data["fuel_rate"] = steps.fuel_rate + rec["start_fuel"] / self.dt
        steps.data["start_fuel"] = rec["start_fuel"]
        steps.data["t_wheel"] = pre["t_wheel"]
        steps.data["j_lumped"] = pre["j_lumped"]
        steps.data["brake_torque"] = np.minimum(rec["t_brake"] + np.minimum(steps.brake_torque, 0.0), 0.0)
        machine = {"speed": pre["w_m"], "torque": rec["t_machine"], "wheel_torque": rec["t_machine_wheel"],
                   "r_m": pre["r_m"], "eta_m": pre["eta_m"], "engine_on": self.engine_on,
                   "engine_start": self.engine_start, "start_energy": rec["start_energy"],
                   "start_power": rec["start_power"], "start_fuel": rec["start_fuel"]}
        if isinstance(self.mp.source, ElectricMachine):
            machine.update(current=rec["rec1"], electric_power=rec["rec2"], terminal_power=rec["rec3"])
        else:
            machine.update(flow=rec["rec1"], displacement=rec["rec2"], gas_pressure=rec["rec3"],
                           port_pressure=rec["rec4"])
        level = np.array([self.drive.level_of(s) for s in self.state.tolist()])
        modes = chain_modes(ep, states, pre["vm"], self.engine_on)
        return HybridResult(graph.name, self.cycle.name, self.t, self.cycle.speed_mps, v, steps, graph, ep,
                            corrected, modes=modes, machine_path=self.mp, drive=self.drive,
                            strategy=self.strategy, level=level, machine=machine,
                            lumped_shafts=tuple(self.lumped))


def _rows_of_one(graph, path, mp, lumped, blocks, tables, model=None):
    """``hybrid.candidate_rows`` of the one block of ``blocks`` (no interval evaluated ahead)."""
    (v0, cand, dt, grade, gear_before), = blocks
    return candidate_rows(graph, path, mp, lumped, v0, cand, dt, grade, gear_before, tables, model=model)


class _Rows:
    """Candidate rows of one interval kept by ``ChainRun._candidate_rows``: its key
    (interval, start speed, gear before), the candidates, the forward-check pass they
    belong to, and the rows, a block of those of a call that evaluated several grids
    at once (cut out when first asked for)."""

    __slots__ = ("key", "cand", "lo", "hi", "depth", "_all", "_at", "_rows")

    def __init__(self, key, cand, rows_all, depth, at=None):
        self.key, self.cand, self.depth = key, cand, depth
        self.lo, self.hi = float(cand[0]), float(cand[-1])
        self._all, self._at = rows_all, at
        self._rows = rows_all if at is None else None

    @property
    def rows(self):
        if self._rows is None:
            a, b = self._at, self._at + len(self.cand)
            self._rows = {k: (v[a:b] if k != "states" else [st[a:b] for st in v]) for k, v in self._all.items()}
            self._all = None
        return self._rows


def chain_modes(path, states, vm, engine_on=None) -> list:
    """The implicit mode of each interval (``graph.kinematics.implicit_modes``):
    ``gear_N`` with the engine clutch engaged, ``machine_alone`` with the engine
    stopped, ``standstill``."""
    gb = path.gearbox_index
    vm = np.asarray(vm)
    if gb is not None:
        labels = [STANDSTILL, "machine_alone"] + [f"gear_{g + 1}" for g in range(path.elements[gb].n_states)]
        code = np.asarray(states[gb], np.intp) + 2
    else:
        labels = [STANDSTILL, "machine_alone", "direct"]
        code = np.full(len(vm), 2, np.intp)
    if engine_on is not None:
        code = np.where(np.asarray(engine_on, bool), code, 1)
    code = np.where(vm > 0, code, 0)
    return np.array(labels, dtype=object)[code].tolist()
