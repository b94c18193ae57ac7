#!/usr/bin/env python3
"""Speed of hesbus, printed as JSON.

- in-process time of one simulation of each bundled vehicle on the CCBC
  (median of repeated runs after a warm-up), and per time step: a single
  pass, and for hybrids whose file asks for it, the charge-balanced run;
- whole-process time of `hesbus simulate tv --cycle ccbc --json` and of
  `hesbus --help` (median of several runs, interpreter start included, the
  bytecode cached as after `pip install`);
- whole-process time of `hesbus compare` (the four buses, balancing on);
- peak resident memory of those processes;
- scaling with the length of the day (issue 10): per bus, single pass and
  balanced, the time on one CCBC and on the CCBC repeated 16 times (target:
  at most 17 times as long) with the forward check's corrections on each
  and, where the long run has more of them than the short ones would, its
  extra time per extra correction,
  and, each in a fresh process, the time and the peak resident memory of a
  run on the CCBC repeated 64 times (about 23 hours), also as the growth of
  the peak over the process before the run.  A run that fails on a long
  cycle (a balance not found) is reported with its error, not left out.

Usage: python benchmarks/bench_core.py [--repeats N] [--no-scaling]
       python benchmarks/bench_core.py --scaling-only [--cpu] [--rounds R] [BUS ...]
(``--scaling-only``: the scaling rows alone, of the buses named or every one; ``--cpu``:
their times as the process's CPU time, which other jobs on a shared machine do not
lengthen as they do the wall clock's; ``--rounds``: rounds of 5 short runs and one long
one, default repeats // 5, at least 3.)
Targets (issues 2, 3 and 6): TV on the CCBC <= 18 ms in-process (<= 14 us
per step); HEV/HHV single pass <= 46 ms, balanced HEV <= 110 ms; whole
process <= 0.5 s; `hesbus compare` of the four buses <= 1.5 s (issue 5); peak
memory <= 150 MB.  Issue 15 (a fast start): `hesbus simulate tv --cycle ccbc
--json` <= 0.2 s and `hesbus --help` <= 0.1 s as whole processes (FASTSim takes
0.6-1 s); heavy modules (matplotlib, scipy, rich's help formatter) are imported
only by the commands that need them.

Scaling measured for issue 10 (``scaling``, `--repeats 5`, CCBC x16 / CCBC, before =
commit 061a6e6 and after measured one after the other on a machine shared with other
engineers' runs; ratios of a few ms move by a few points from run to run):
                     x1 before -> after     x16 before -> after      ratio before -> after
  TV single          1.08 -> 1.05 ms        13.2 -> 12.8 ms          12.2 -> 12.2
  HHV single         18.9 -> 17.6 ms        295 -> 289 ms            15.6 -> 16.4
  HEV single         11.1 -> 9.7 ms         384 -> 291 ms            34.5 -> 30.0  (251 corrections)
  HEV balanced       99.7 -> 67.9 ms        1973 -> 1051 ms          19.8 -> 15.5
  HESV single        50.0 -> 61.7 ms        811 -> 961 ms            16.2 -> 15.6  (unchanged code)
  HESV balanced      450 -> 388 ms          12.24 -> 10.13 s         27.2 -> 26.1
  BEV single         0.59 -> 0.54 ms        11.0 -> 9.9 ms           18.7 -> 18.1  (unchanged code)
The HEV single pass stays above the target: on the long day its battery reaches its
floor and the forward check lowers 251 speeds that the single CCBC never lowers; each
correction now costs about 0.54 ms (was 0.82): about two candidate-row evaluations of
48 rows or more (numpy's per-call overhead, ~0.1 ms each) and three decisions, against
about 0.007 ms per interval run, and the ratio would reach 17 at about 0.07 ms each.
The balanced HESV runs its threshold search 11 times on the long day against 5 on the
CCBC: its end SOC is pinned at the battery's limits over most of the range and, near
the balance, jumps in steps of 0.02-0.12 SOC (discrete mode switches), so the
tolerance band takes more iterations to hit, each at linear cost (on the CCBC x64, 15
runs, 13 before: the search's path on such a staircase is partly luck).  The HEV balanced
on the CCBC x64 raises BalanceError before and after: no threshold ends within 0.005
(the end SOC jumps from +0.046 to -0.013 across machine_first_below_kmh = 17.50, and
the fallback threshold does likewise).

Third pass (branch scaling, before = commit 0424d3f, after = the branch; the x1 and x16
runs of each measured in alternation within a process, before and after in alternating
processes, CPU time of the process (wall time moved by up to a factor 2 with 3-7 other
runs on the 2 cores), medians of 3 rounds, and in brackets the median ratio of all the
rounds (6 for HHV and HEV, 2 more for the rest in a quieter hour)):
                     x1 before -> after     x16 before -> after      ratio before -> after
  TV single          2.14 -> 2.05 ms        34.4 -> 34.5 ms          16.1 -> 16.8  [17.6 -> 16.9] (code unchanged)
  HHV single         19.1 -> 30.4 ms        311 -> 377 ms            16.7 -> 15.4  [16.9 -> 15.9]
  HEV single         11.5 -> 11.3 ms        350 -> 298 ms            30.9 -> 26.3  [30.6 -> 26.5] (251 corrections)
  HEV balanced       119 -> 102 ms          1490 -> 1790 ms          13.5 -> 17.9  [15.2 -> 17.0] (same 7 and 6 runs)
  HESV single        60.3 -> 71.0 ms        979 -> 1201 ms           16.4 -> 16.9  (code unchanged)
  HESV balanced      445 -> 490 ms          13.7 -> 13.4 s           27.1 -> 26.8  (code unchanged)
  BEV single         0.70 -> 0.73 ms        10.7 -> 10.5 ms          15.9 -> 14.5  [15.9 -> 15.1] (code unchanged)
The balanced HEV's search takes the same runs before and after, and its run on the CCBC
x16 alone, measured 3 times in each of 2 alternating processes per tree, took 2.29 ->
2.20 s CPU (medians): its ratio moves with the time of the short run, 80-120 ms here.
Rows whose code did not change moved by up to 3 points between rounds: the noise of
this machine; only the HEV single pass changed beyond it.  A correction of the forward
check now makes one numpy evaluation of candidate rows where it made two (531 -> 280 on
the CCBC x16): its second pass evaluates, with its own grid and the grids the third
will ask for, the first grid of the next interval at the one to four end speeds the
third pass will likely find (``chain.ChainRun._next_interval_blocks``; the rows
``hybrid.candidate_rows_blocks`` gives are element by element those of each interval
alone, tests/test_correction_rows.py), which, the corrections coming in runs of 4 and
13 seconds where the engine alone cannot follow the trace, is the next correction's
first pass and the row the run takes after the last of a run.  Each correction still
costs about 0.45 ms against the 0.07 ms the target needs: one evaluation of a few
hundred rows (about 0.15 ms, nearly all numpy's overhead per call on some 60 small
arrays: the wheels, the gear tables, the engine's full load, the driveline's torque)
and about 0.25 ms of bookkeeping and decisions in Python.  One evaluation per
correction is the floor of evaluating rows on arrays: each pass's grid follows from the
pass before on the same interval, and the next interval's start from the last pass, so
what a single evaluation can take ahead is predicted, and only the pass after a known
one is predicted closely enough (the end speed drawn straight between the first pass's
neighbours lands within one spacing of the third pass in all 251 corrections).  What
would reach the target is a scalar twin of the precompute for one row (the wheel
demand of Eq. 13, the gear's ratios, the engine path's full load and forward torque in
plain Python, tested against the arrays as tests/test_array_twins.py does for the
drives), so that a correction evaluates only the few candidates it decides; not done:
a second definition of that physics, whose every operation must give numpy's numbers
to the bit or the golden results move.
The balanced HESV makes 14 runs on the CCBC x16 against 8 on the CCBC (11 and 5
evaluations of its threshold search, plus the accumulator's cyclic runs), and a run of
the long day costs about 16.6 short ones, so even an equal count would give 16.6: the
target asks the search to take no more runs on the long day, which its tolerance does
not allow.  0.005 SOC at the end of a day 16 times as long is a balance per CCBC 16
times as fine, on an end level that near the balance moves in steps of 0.02-0.07 SOC
(mode switches moving from one interval to the next, in every repeat at once): about
log2(16) = 4 more bisections are in the target, not in the search.  The search was not
changed: its path on the CCBC gives the golden balanced threshold (18.695850009362662
on the fifth evaluation), and a rule that only touches runs held at a limit (none on
the CCBC) would still meet the staircase at the end.
The HEV balanced on the CCBC x64 raises BalanceError, as before: the end level jumps
from +0.0463 to -0.0134 across machine_first_below_kmh = 17.500 (bracketed to 1e-4
km/h in 21 runs) and, with it at 17.505, from +0.0162 to -0.0134 across the fallback
machine_alone_below_kw = 12.5285 (22 runs); each switch happens in all 64 identical
repeats at once, so the end level moves in steps 64 times those of one CCBC (0.06 / 64,
under 0.001 SOC per CCBC) and no value of either threshold ends within 0.005.  That is
the cycle (one trace repeated to the sample), not the search; the project's policy for a
bus that cannot be balanced stands (README, "Charge balance not reached": `simulate`
and `compare` give the single pass marked "balanced": false with the warning
balance_not_reached; `simulation.run` raises).  A search over both thresholds at once
would only find a pair by luck on such a staircase and was not adopted.
The CCBC x64 on the branch (``one_run``, each in a fresh process, wall time with 4-7
runs on the 2 cores, so about 2-5 times the CPU time; peak resident memory): TV 0.23 s,
86.5 MB; HHV 3.8 s, 132 MB; HEV 4.0 s, 130 MB (1067 corrections; CPU time 0.33, 0.68
and 1.53 s on the CCBC x16, x32 and x64: linear); HESV 13.8 s, 95.7 MB; BEV
SimulationError after 222.9 km (its range from SOC 0.9, as it should); HEV balanced
BalanceError after 45 runs, 120 s, 130 MB; HESV balanced 320 s, 144 MB.

Fourth pass (branch hev-scaling, before = commit 0087fa3, after = the branch; CPU time
(time.process_time) of the x1 and x16 runs alternating in one process, 5 short runs per
long one, medians of 11 rounds (5 for the balanced run), before and after in alternating
processes, 3 of each (2 balanced), on the 2 cores shared with another engineer's jobs):
                     x1 before -> after     x16 before -> after      ratio before -> after
  HEV single         11.9-13.9 -> 11.5-11.7 ms   314-337 -> 190-193 ms   24.3-27.2 -> 16.6 (251 corrections)
  HEV balanced       116-135 -> 82-102 ms   1.61-1.85 -> 1.11-1.16 s     13.7-13.8 -> 11.3-13.4
The scalar twin the third pass named is done: ``hybrid.CandidateRow`` is the float twin
of the candidate rows (Eq. 13's wheel torque through ``quasi_static.wheel_demand_at``,
the gear by the schedule, the ``GearTables``' ratios, the engine's full load carried
forward through the elements' ratios and efficiencies), bit for bit the rows on arrays
(tests/test_array_twins.py, 300 random intervals per bus, the paper's delta too).  Alone
it did not reach the target: a correction's passes 2 and 3 fall anywhere in their grids,
so judging from the top one at a time takes some 50 candidates (a few microseconds
each), about what the one evaluation on arrays cost.  What does is that a refining pass
need not judge the candidates a falling margin rules out: where the wheel torque provably
rises with the end speed faster than the engine path's full load can
(``CandidateRow.falls``: one gear and clutch state at both ends of the pass, the bus
driving, the engine's steepest full-load slope from ``EngineModel.max_torque_slope``, the
fall over one spacing a billionth of the torques, far above rounding), the candidates the
engine path can carry are a prefix of the pass, and drawing the margin straight between
the known neighbours finds its end judging two or three (``chain.ChainRun._walk``); the
answer is the one judging every candidate would give (tests/test_correction_rows.py:
the runs on arrays and in floats agree bit for bit, and the margin is a prefix wherever
``falls`` says so).  A correction now judges 6.2 candidates of 144 and decides 3; the
grid is worked out as it is asked for (``forward_check.LazyGrid``), the two rows the run
takes after it are the twin's, and the corrected interval takes the check's own decision.
Per correction (the x16 run less a run of the achieved speed as its trace, which corrects
nothing: 0.17-0.19 s, 14.2-15.0 times the x1): about 0.1-0.2 ms (0.5-0.7 ms before; the
machine's noise is of that order), so the ratio sits at 16.6 with this load and would
move above 17 by some 0.03 ms more per correction: the floor is now the three decisions,
the corrected interval run again and the two rows written (some 30 numpy element
assignments), not the search.  The rows evaluated ahead on arrays
(``_next_interval_blocks``) stay for a strategy that weighs candidates with its step
model (the ECMS), whose engine columns the twin does not have.

Fifth pass (branch long-balance, before = commit 19ff6fa, after = the branch; CPU time
(time.process_time) of ``run(load_vehicle(bus), cycle)`` balanced, the x1 and x16 runs
alternating in one process, 5 short runs per long one, medians of 3 and of 5 rounds in
two processes per tree, before and after alternating, on the 2 shared cores):
                     x1 before -> after     x16 before -> after      ratio before -> after
  HESV balanced      227-274 -> 204-236 ms  6.18-8.61 -> 1.95-2.28 s 27.2-31.4 -> 9.6-9.7
  HEV balanced       45-51 -> 43-53 ms      0.65-0.76 -> 0.34-0.45 s 14.5-14.9 -> 7.9-8.4
A balanced run on a cycle of four hours or more starts its search from the balance of
the cycle's first quarter (``balance.prefix_of``: cut at the first standstill from a
quarter on, used where that quarter lasts an hour or more, so no bundled cycle (5-55
minutes) nor the CCBC x4 is split and their searches are those before, the balance
records identical on all 16 cycles and the x4).  The prefix is balanced first, itself
from its own first quarter where that is long enough, with the day's tolerance times its
share of the day (``prefix_strategy``: a quarter of the day may drift a quarter of what the
day may; with the day's 0.005 the HEV's x4 balance ends the x16 +0.0116 and the search
took 6 + 6 runs, ratio 18.6); the day's search then runs at the prefix's threshold and,
where that does not hold, steps by the prefix's slope, doubling at most 4 times, to a
bracket refined as before (``_search_near``); where that finds nothing, or the prefix does
not balance, the day's search runs as it would have without.  Runs on the CCBC x16:
HESV 14 runs of the day (2 cyclic + 11 evaluations + 1 cyclic) -> 14 of the x4 prefix
(2 + 12 + 0) and 1 of the day, accepted at the first evaluation (18.8220 km/h, the same
step of the end level as before's 18.8216: the same end SOC to the bit, -0.00011); HEV 6
-> 9 of the x4 and 1 of the day.  The HESV also no longer runs the balance's accepted
run again as the first of the accumulator's cyclic search after it (the same threshold
from the same start: ``cyclic_accumulator``'s ``first``), one run less on every balanced
HESV run (the CCBC 8 -> 7; a test checks it is the run a fresh one gives, to the bit);
without that the x16 ratio was 11.1.  On the CCBC x64 the HESV balanced took 42.9 s CPU
(18 runs of the day) before and 6.0 s after (14 of x4, 1 of x16, 1 of the day), the same
end SOC (-0.00044); the HEV still raises BalanceError, with the same message (no value of
either threshold ends within 0.005: the steps are the cycle's, see above), after 22.1 s
CPU (45 runs) before and 32.4 s after: its x4 and x16 prefixes fail first (41 and 45 runs
at their tighter tolerances), then the day's ordinary search as before.  A day that does
not drive like its first quarter costs more than before: the HEV on 2 x 9 different
bundled cycles back to back (6.3 h) 5.6 -> 6.0 s (8 prefix runs, then 11 on the day
against 10), on 4.8 h of them 1.8 -> 2.4 s (10 prefix runs, 6 on the day against 7); the
answers hold the tolerance on the day.

Seventh look (session 12; CPU time, ``--scaling-only --cpu --rounds 12 --repeats 10``; this
machine runs by spells in one of two speeds about 1.8 times apart - the HESV's single pass takes
35 or 60 ms by the spell, in one process - so the scaling rows now give the ratio of the
medians and that of the fastest runs, both from the fast spells where there are enough runs):
                   CCBC ms   x16 ms    ratio (medians)  ratio of fastest
  TV single        0.44      5.95      13.64            16.06      (before: 17.9-21)
  HEV single       6.84      121.8     17.81            18.85      (251 corrections)
  HEV balanced     44.5      401.9     9.03             7.78
  HHV single       12.27     196.6     16.02            16.47
  BEV single       0.36      2.86      7.99             8.45
  HESV single      37.3      613.6     16.45            16.51
  HESV balanced    245.1     2448.8    9.99             9.96
The TV's schedule of gears now runs on arrays (``Gearbox.schedule``: each shift point a
hysteresis, the gear the count of points set), two thirds of its CCBC before, and a long day is
evaluated 2048 intervals at a time (``quasi_static.evaluate_in_blocks``; its columns joined into
one block of memory): with the whole day at once, on the CCBC x16 its some 100 arrays of 168 kB
were each mapped, zeroed and unmapped by glibc (above its mmap threshold), more time than the
arithmetic; schedules of the whole day made ahead of the blocks cost as much again
(12.9-14.0 with them per block, 20-23 with them whole). The parallel hybrids' interval loop
binds its columns once per run (HEV CCBC 6.5-6.6 -> 5.6-6.1 ms, HHV 11.8-12.0 -> 10.9-11.4,
shortest of 40 runs in alternating rounds), which moves the HEV single pass's ratio up: its x16
run is its intervals (the achieved speeds as the trace, no correction: 14.4 times the CCBC) and
251 corrections of the forward check at 107 us each (``_walk``'s three passes of 2 judged
candidates and one decision each, the two rows after), which the CCBC alone never makes (its
SOC never reaches the floor); the ratio's 17 would need those at about 60 us.

Start-up measured for issue 15 (whole process, medians of 21 runs, before = commit
30a0174 and after measured in alternation; the machine shared with other engineers'
test suites, so measured twice):
                                          quiet (load 1.9)        busy (load 5.4, 2 cores)
  hesbus --help                           0.128 s -> 0.064 s      0.335 s -> 0.160 s
  hesbus simulate tv --cycle ccbc --json  0.327 s -> 0.265 s      0.833 s -> 0.704 s
The simulate target (0.2 s) was not reached then: numpy, pydantic, typer (whose parameters
go through pydantic adapters) and yaml take about 0.14 s of CPU to import, the
interpreter 0.03 s; of hesbus's 0.08 s, the schemas' classes take 0.016 s, the
registered powertrains and strategies with their components 0.024 s, and loading
the TV (its schemas built, YAML read, checks) 0.022 s.

Second pass (branch startup, before = commit 061a6e6, medians of 31 runs alternating
before/after, bytecode compiled, load 1.5-2.1 on 2 cores from other engineers' runs; the
machine about 1.7 times slower than above: `import numpy` alone 0.11 s):
  hesbus --help                           0.109 s -> 0.104 s   (cpu 0.108 -> 0.101)
  hesbus simulate tv --cycle ccbc --json  0.473 s -> 0.414 s   (cpu 0.468 -> 0.405)
A diesel bus's run imports only its own powertrain (the registry imports each on first
look-up) and no strategy; `parse_sets` no longer imports every file kind's schema (cost,
profile, results, sweep, with a model instance built at import); io/specs.py and
cli/app.py are without `from __future__ import annotations` (pydantic and Typer no
longer compile and evaluate each annotation from a string); the specs' empty defaults
are Python functions (pydantic reading `list`'s signature compiled Python's tokenizer).
The target is out of reach before any of hesbus runs: a Typer app with simulate's
options that only imports numpy, pydantic and yaml (no hesbus at all) takes 0.331 s
here (interpreter 0.015 s, numpy +0.10 s, pydantic, yaml and typer +0.14 s, Typer
building a pydantic TypeAdapter per option, which imports importlib.metadata through
pydantic's plugin loader, +0.07 s).  hesbus adds 0.08 s to that as a whole process;
in one process (medians of 21, third-party modules imported first) the command line's
modules take 0.005 s, io.specs' 40 classes 0.021 s (the 17 used only by hybrids' files
about 0.007 s of it), the other modules the run imports 0.045 s (mostly the dataclasses
of components/ and simulation/), and the run itself 0.034 s (Typer building its 12
commands and the options' adapters, which the bare app does too; 9 schemas built, three
YAML files read, the simulation, the JSON).  A cache of the loaded bus and cycle
(prototype: the pickled objects in place of the loaders; another round, load 0.7)
measured 0.356 s against 0.417 s cold and 0.317 s for the bare Typer app, still far
above 0.2 s; it was not adopted (the cycle's loader is outside the loader package, and
a cache keyed on the version alone would serve stale buses to an editable install
whose loader changed).

Sixth look (main after the merges of session 11, quiet machine, `--repeats 10`, wall time):
in-process CCBC TV 0.70 ms, HEV 7.5 ms single / 54 ms balanced, HHV 13.4 ms, HESV 65 ms
(38.6 in the scaling rows), BEV 0.61 ms; CCBC x16 / CCBC: TV 17.92, BEV 16.77, HHV 16.33,
HEV single 17.68 (251 corrections), HEV balanced 8.03, HESV single 16.17, HESV balanced
10.4.  The TV's and the HEV single pass's ratios move from 16 to 21 between runs of this
script and of a CPU-time script (20 rounds of 5 short runs and one long: TV 19.8 / 19.1 with
the garbage collector off, HEV 19.2 / 17.9): the TV's code did not change since ratios of
12-17.6 were measured, and under cProfile (its Python work dominant) its 160 short runs and
10 long ones take the same 0.52 s.  One measured cause of the rest: every array of the long
day (21 000 steps, 168 kB) is above glibc's mmap threshold, so each is mapped, zeroed page by
page and unmapped again; with MALLOC_MMAP_THRESHOLD_=67108864 MALLOC_TRIM_THRESHOLD_=268435456
the same script gave TV 11.84 and HEV 16.90 (with one of the two alone: 17.35, 35.4 - this
machine's timings of the 15 ms run vary by a factor 2).  Not changed: tuning the C
allocator from a library is a side effect on the whole process.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time


def repeated_cycle(cycle, n: int):
    """The cycle driven ``n`` times back to back: each repeat's samples after the
    first shifted by the cycle's duration (the last sample of one repeat is the
    first of the next, both standing)."""
    import numpy as np
    from hesbus_cli.io.cycle_files import Cycle

    duration_s = cycle.time_s[-1] - cycle.time_s[0]

    def joined(a, shift=0.0):
        return np.concatenate([a] + [a[1:] + i * shift for i in range(1, n)])
    return Cycle(name=f"{cycle.name}_x{n}", time_s=joined(cycle.time_s, duration_s),
                 speed_mps=joined(cycle.speed_mps), grade=joined(cycle.grade), source=cycle.source,
                 meta={**cycle.meta, "repeats": n})


def median_time(fn, n, warm=3):
    for _ in range(warm):
        fn()
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def in_process(repeats: int) -> dict:
    from hesbus_cli import bundled
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    cycle = load_cycle("ccbc")
    steps = len(cycle.time_s) - 1

    out = {}
    for name in bundled.names("vehicles"):
        graph = load_vehicle(name)
        med = median_time(lambda: run(graph, cycle, balance=False), repeats)
        row = {"single_pass_ms": round(med * 1e3, 3), "us_per_step": round(med / steps * 1e6, 3),
               "steps": steps}
        if graph.strategy is not None and graph.strategy.balance is not None:
            holder = {}

            def balanced():
                holder["r"] = run(graph, cycle, balance=True)
            row["balanced_ms"] = round(median_time(balanced, max(5, repeats // 3)) * 1e3, 3)
            row["balance_runs"] = holder["r"].balance["evaluations"]
        out[name] = row
    return out


CLOCK = time.perf_counter      # the scaling rows' clock (``--cpu``: time.process_time)


def paired_times(short, long, rounds: int, shorts: int = 5, minima=None):
    """Median times of a short and a long run measured in alternation, so that the
    machine slowing down or speeding up over the minutes affects both alike; where
    the long run raises, the short's time and the exception.  ``minima`` (a dict), where
    given, gets the shortest of each ("short", "long"): this machine runs by spells in
    one of two speeds about 1.8 times apart, and the shortest of many runs are both
    from its fast spells, where a median may compare one spell's with the other's."""
    for _ in range(3):
        short()
    try:
        long()
    except Exception as exc:
        return median_time(short, rounds * shorts, warm=0), exc
    t_short, t_long = [], []
    for _ in range(rounds):
        for _ in range(shorts):
            t0 = CLOCK()
            short()
            t_short.append(CLOCK() - t0)
        t0 = CLOCK()
        long()
        t_long.append(CLOCK() - t0)
    if minima is not None:
        minima.update(short=min(t_short), long=min(t_long))
    return statistics.median(t_short), statistics.median(t_long)


def scaling(repeats: int, long_repeats: int = 16, memory_repeats: int = 64, rounds: int | None = None,
            buses=None) -> dict:
    """Per bus: time on one CCBC and on ``long_repeats`` of it back to back, single
    pass and balanced, their ratio and the forward check's corrections on each; then
    time and peak memory of a run on ``memory_repeats`` of it (``one_run``, each in
    a fresh process, after all the timings)."""
    from hesbus_cli import bundled
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    one = load_cycle("ccbc")
    long = repeated_cycle(one, long_repeats)
    out = {"long_repeats": long_repeats, "memory_repeats": memory_repeats, "target_ratio": long_repeats + 1,
           "clock": "process_time" if CLOCK is time.process_time else "perf_counter"}
    rounds = rounds or max(3, repeats // 5)
    runs = []
    for name in buses or bundled.names("vehicles"):
        graph = load_vehicle(name)
        row = out[name] = {}
        labels = ["single_pass"]
        if graph.strategy is not None and graph.strategy.balance is not None:
            labels.append("balanced")
        for label in labels:
            runs.append((name, label))
            corrected = {}

            def once(cycle, balance=label == "balanced"):
                corrected[cycle.name] = run(graph, cycle, balance=balance).corrected_steps
            fastest = {}
            t1, t_long = paired_times(lambda: once(one), lambda: once(long), rounds, minima=fastest)
            row[f"{label}_ccbc_ms"] = round(t1 * 1e3, 3)
            row[f"{label}_ccbc_corrected_steps"] = corrected[one.name]
            if isinstance(t_long, Exception):      # a balanced run may not balance on the long cycle
                row[f"{label}_x{long_repeats}_error"] = f"{type(t_long).__name__}: {t_long}"
            else:
                row[f"{label}_x{long_repeats}_ms"] = round(t_long * 1e3, 3)
                row[f"{label}_x{long_repeats}_corrected_steps"] = corrected[long.name]
                row[f"{label}_ratio"] = round(t_long / t1, 2)
                row[f"{label}_ratio_of_fastest"] = round(fastest["long"] / fastest["short"], 2)
                extra = corrected[long.name] - long_repeats * corrected[one.name]
                if extra > 0:
                    # the long run's time beyond ``long_repeats`` short ones, per forward-check
                    # correction it has more (a hybrid whose storage reaches a limit on a long day)
                    row[f"{label}_ms_per_extra_correction"] = round((t_long - long_repeats * t1) * 1e3 / extra, 3)
    for name, label in runs:
        cmd = [sys.executable, __file__, "--one-run", name, label, str(memory_repeats)]
        done = json.loads(subprocess.run(cmd, capture_output=True, check=True, text=True).stdout)
        out[name].update({f"{label}_x{memory_repeats}_{key}": value for key, value in done.items()})
    return out


def peak_rss_mb() -> float:
    """This process's peak resident memory: VmHWM where Linux gives it (ru_maxrss
    would count the parent's memory at the fork)."""
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def one_run(name: str, label: str, n: int) -> dict:
    """One run of a bundled bus on the CCBC repeated ``n`` times, in this process:
    its time, the process's peak resident memory and how much the run raised it."""
    from hesbus_cli.io.cycle_files import load_cycle
    from hesbus_cli.loader.vehicle_files import load_vehicle
    from hesbus_cli.simulation import run

    graph = load_vehicle(name)
    cycle = repeated_cycle(load_cycle("ccbc"), n)
    run(graph, load_cycle("ccbc"), balance=False)        # imports and caches in place first
    before = peak_rss_mb()
    out = {}
    t0 = time.perf_counter()
    try:
        run(graph, cycle, balance=label == "balanced")
    except Exception as exc:
        out["error"] = f"{type(exc).__name__}: {exc}"
    peak = peak_rss_mb()
    out.update(s=round(time.perf_counter() - t0, 3), peak_rss_mb=round(peak, 1),
               run_rss_mb=round(peak - before, 1))
    return out


def whole_process(args: list[str], repeats: int) -> dict:
    cmd = [sys.executable, "-m", "hesbus_cli", *args]
    # as an installed package runs: its bytecode written once (the warm-up) and reused
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run(cmd, capture_output=True, check=True, env=env)   # warm the file cache
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, env=env)
        times.append(time.perf_counter() - t0)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"command": "hesbus " + " ".join(args), "median_s": round(statistics.median(times), 4),
            "min_s": round(min(times), 4), "peak_rss_mb": round(peak, 1)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--no-scaling", action="store_true", help="skip the long-cycle runs")
    ap.add_argument("--scaling-only", action="store_true", help="the long-cycle rows alone")
    ap.add_argument("--cpu", action="store_true", help="the scaling rows in CPU time (time.process_time)")
    ap.add_argument("--rounds", type=int, help="rounds of the scaling rows' paired runs")
    ap.add_argument("buses", nargs="*", help="--scaling-only: the bundled buses to measure (default: every one)")
    ap.add_argument("--one-run", nargs=3, metavar=("BUS", "LABEL", "REPEATS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one_run:
        print(json.dumps(one_run(a.one_run[0], a.one_run[1], int(a.one_run[2]))))
        return
    global CLOCK
    if a.cpu:
        CLOCK = time.process_time
    if a.scaling_only:
        print(json.dumps({"python": sys.version.split()[0],
                          "scaling_ccbc": scaling(a.repeats, rounds=a.rounds, buses=a.buses or None)}, indent=2))
        return
    result = {
        "python": sys.version.split()[0],
        "in_process_ccbc": in_process(a.repeats),
        "simulate_process": whole_process(["simulate", "tv", "--cycle", "ccbc", "--json"], 7),
        "help_process": whole_process(["--help"], 7),
        "simulate_hev_process": whole_process(["simulate", "hev", "--cycle", "ccbc", "--json"], 5),
        "compare_process": whole_process(["compare", "--cycle", "ccbc", "--json"], 5),
    }
    if not a.no_scaling:
        result["scaling_ccbc"] = scaling(a.repeats)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
