"""The conventional bus: an engine, a clutch, a gearbox and a final drive to the wheels.

Runs along the engine's chain of elements (``simulation.chain.ChainRun``);
its full-load physics (for the performance checks) is the engine's full-load
torque through each gear, less the accessories' torque, with the clutch's
launch slip and its Eq. (12) slip torque, the gearbox's shift time (no drive
torque while it shifts), the engine's Eq. (2) torque lag, and the inertia of
every shaft turning with the wheels in that gear.  A parallel hybrid
(``parallel_hybrid``) adds its machines to the same physics.
"""

from __future__ import annotations

import math

import numpy as np

from hesbus_cli.simulation.chain import ChainRun
from hesbus_cli.simulation.core import DriveForce, LaunchStep
from hesbus_cli.simulation.hybrid import make_drive


class Conventional:
    type = "conventional"
    needs_strategy = False
    strategy_calls = ()                # no strategy: the gear schedule is the driveline's
    balanced_storage = None            # no storage
    cyclic_storage = None              # no accumulator to run in cyclic steady state

    def __init__(self, graph):
        self.graph = graph
        self.path = graph.primary
        gb = self.path.gearbox
        self.gears = gb.n_states if gb is not None else 1

    # ------------------------------------------------------------------ runs
    def start(self, cycle, strategy=None, initial_levels=None):
        return ChainRun(self.graph, cycle)

    # ------------------------------------------------------------------ full load
    def engine_force(self, v_mps, gear: int, *, allow_slip=True, grade=0.0):
        """Steady drive force [N] of the engine at full load in one gear; 0 where the
        engine would exceed its maximum speed (or fall below launch speed, if no slip)."""
        graph, path = self.graph, self.path
        v = np.atleast_1d(np.asarray(v_mps, dtype=float))
        states = path.constant_states(len(v), gear)
        r = graph.wheels.radius_m
        eng = path.source
        w_e = path.overall_ratio(states) * v / r
        clutch = path.clutch
        launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
        slipping = w_e < launch
        w_run = np.where(slipping, launch, w_e)
        t_e = eng.max_torque(w_run) - graph.chassis.accessory_power_w / w_run
        f = path.forward_torque(t_e, states) / r
        ok = w_e <= eng.speed_max * (1 + 1e-9)
        if not allow_slip or clutch is None:
            ok &= ~slipping
        f = np.minimum(f, graph.chassis.adhesion_limit(grade))
        return np.where(ok, f, 0.0)

    def machine_force(self, v_mps) -> np.ndarray:
        """What the machines add [N]: none on a conventional bus."""
        return np.zeros(len(np.atleast_1d(v_mps)))

    def gear_force(self, v_mps, gear: int, *, allow_slip=True, grade=0.0):
        """Engine and machines at full load in one gear, within adhesion [N]."""
        f = self.engine_force(v_mps, gear, allow_slip=allow_slip, grade=grade) + self.machine_force(v_mps)
        return np.minimum(f, self.graph.chassis.adhesion_limit(grade))

    def max_drive_force(self, speed_mps, grade: float = 0.0) -> DriveForce:
        """Best gear at a steady speed, clutch engaged (no launch slip)."""
        best, mode = 0.0, None
        for g in range(self.gears):
            if not self._gear_runs(speed_mps, g):
                continue
            f = float(self.gear_force(speed_mps, g, allow_slip=False, grade=grade)[0])
            if mode is None or f > best:
                best, mode = f, f"gear_{g + 1}"
        if mode is None:
            # no gear runs at this speed with the clutch engaged: the machines alone, if any
            f = float(np.minimum(self.machine_force(speed_mps), self.graph.chassis.adhesion_limit(grade))[0])
            if f > 0:
                return DriveForce(f, "machine_alone")
        return DriveForce(best, mode)

    def _gear_runs(self, v, g) -> bool:
        path = self.path
        w_e = float(path.overall_ratio(path.constant_states(1, g))[0]) * v / self.graph.wheels.radius_m
        eng = path.source
        clutch = path.clutch
        launch = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
        return launch <= w_e <= eng.speed_max * (1 + 1e-9)

    def speed_limit_mps(self) -> float:
        path = self.path
        ratio = min(float(path.overall_ratio(path.constant_states(1, g))[0]) for g in range(self.gears))
        return path.source.speed_max * self.graph.wheels.radius_m / ratio

    def launch(self):
        return ChainLaunch(self)

    @staticmethod
    def forward_plant():
        """Its dynamics for the forward method (``simulation.forward``), imported only when asked
        (a backward run's start-up does without them)."""
        from hesbus_cli.simulation.powertrains.chain_forward import ChainForward
        return ChainForward

    def performance_levels(self):
        """The storage levels the performance checks start from: none to set."""
        return None


class ChainLaunch:
    """Full-load launch along the engine's chain with the vehicle's shift schedule,
    shift time (no engine torque reaches the wheels), Eq. (2) engine lag and the
    machines' Eq. (3) lag (behind the gearbox they keep driving through shifts)."""

    def __init__(self, pt: Conventional):
        graph, path = pt.graph, pt.path
        self.pt, self.graph, self.path = pt, graph, path
        eng = path.source
        gb = path.gearbox
        clutch = path.clutch
        self.launch_speed = (clutch.launch_speed or eng.idle_speed) if clutch else eng.idle_speed
        self.upshift = gb.upshift_mps if gb is not None else np.array([])
        self.shift_time = gb.shift_time_s if gb is not None else 0.0
        self.machines = [(mp, *full_drive(graph, mp)) for mp in graph.machine_paths()]
        self.t_mach = [0.0] * len(self.machines)
        self.mass_cache = {}
        self.gear, self.shift_left, self.t_act = 0, 0.0, 0.0

    def step(self, v: float, dt: float) -> LaunchStep:
        graph, path = self.graph, self.path
        ch, r, eng, clutch = graph.chassis, graph.wheels.radius_m, path.source, path.clutch
        if self.shift_left <= 0 and self.gear < self.pt.gears - 1 and v > self.upshift[self.gear]:
            self.shift_left = self.shift_time
            if self.shift_left <= 0:
                self.gear += 1
        gear = self.gear
        states = path.constant_states(1, gear)
        w_in = float(path.overall_ratio(states)[0]) * v / r
        shifting = self.shift_left > 0
        slipping = w_in < self.launch_speed
        w_e = self.launch_speed if slipping or shifting else w_in
        t_cmd = 0.0 if shifting else float(eng.max_torque(np.array([w_e]))[0]) - ch.accessory_power_w / w_e
        tau = eng.time_constant_s
        self.t_act = t_cmd if tau <= 0 else self.t_act + (t_cmd - self.t_act) * min(1.0, dt / tau)
        if slipping and clutch is not None and clutch.slip_torque is not None:
            self.t_act = min(self.t_act, clutch.slip_torque)     # Eq. (12): what the slipping clutch can carry
        t_wheel = float(path.forward_torque(np.array([self.t_act]), states)[0]) if not shifting else 0.0
        for j, (mp, drive, level) in enumerate(self.machines):
            mst = mp.constant_states(1, 0)
            w_m = float(mp.overall_ratio(mst)[0]) * v / r
            cmd = drive.traction_cap(w_m, level, dt)
            tau_m = getattr(mp.source, "time_constant_s", 0.0)
            self.t_mach[j] = cmd if tau_m <= 0 else self.t_mach[j] + (cmd - self.t_mach[j]) * min(1.0, dt / tau_m)
            t_wheel += float(mp.forward_torque(np.array([self.t_mach[j]]), mst)[0])
        decoupled = 1 if (slipping or shifting) else 0
        key = (gear, decoupled)
        if key not in self.mass_cache:
            self.mass_cache[key] = float(graph.equivalent_mass(path, states, decoupled)[0])
        record = {"mode": f"gear_{gear + 1}", "gear": gear + 1, "engine_speed_rpm": w_e * 30 / math.pi,
                  "engine_torque_nm": self.t_act}
        if shifting:
            self.shift_left -= dt
            if self.shift_left <= 1e-12:
                self.gear += 1
                self.shift_left = 0.0
        return LaunchStep(t_wheel / r, self.mass_cache[key], record)


def full_drive(graph, mp):
    """A machine's drive with its storage as full as the strategy lets it be
    (regeneration_off_above), where the performance checks start."""
    drive = make_drive(graph, mp)
    level = (graph.strategy.regeneration_off_above if graph.strategy is not None
             else graph.initial_levels[mp.source.storage])
    return drive, drive.state_of(level)
