"""The parallel hybrid: the conventional driveline plus a machine (an electric
motor/generator with its battery, or a hydraulic pump/motor with its
accumulator) on a fixed gear behind the gearbox (the HEV and the HHV).

Runs along the engine's and the machine's chains (``simulation.chain.ChainRun``)
with its strategy sharing the wheel torque; at full load the machine adds its
largest torque at the storage's highest strategy level to every gear.
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.components.hydraulic import Accumulator
from hesbus_cli.simulation.chain import ChainRun
from hesbus_cli.simulation.powertrains.conventional import Conventional, full_drive


class ParallelHybrid(Conventional):
    type = "parallel_hybrid"
    needs_strategy = True
    # what its runs ask the strategy at each step (``hybrid.decide_interval``, ``chain.ChainRun``)
    strategy_calls = ("machine_may_drive", "split_traction", "regeneration_allowed", "engine_runs")

    def __init__(self, graph):
        super().__init__(graph)
        self.balanced_storage = graph.machine_paths()[0].source.storage
        hydraulic = isinstance(graph.storages[self.balanced_storage], Accumulator)
        self.cyclic_storage = self.balanced_storage if hydraulic else None

    def cyclic_range(self, strategy) -> tuple:
        """The accumulator's initial pressures to search: empty (precharge) to the
        strategy's regeneration limit p_h."""
        acc = self.graph.storages[self.cyclic_storage]
        return acc.min_pressure, min(strategy.regeneration_off_above, acc.full_pressure)

    def start(self, cycle, strategy=None, initial_levels=None):
        level = (initial_levels or {}).get(self.balanced_storage)
        return ChainRun(self.graph, cycle, strategy=strategy, initial_level=level)

    @staticmethod
    def forward_plant():
        """Its dynamics for the forward method (``simulation.forward``), imported when asked."""
        from hesbus_cli.simulation.powertrains.parallel_forward import ParallelForward
        return ParallelForward

    def performance_levels(self) -> dict:
        """The storage levels the performance checks start from: as full as the strategy lets
        it be (``regeneration_off_above``), as ``conventional.full_drive`` holds it."""
        return {self.balanced_storage: self.graph.strategy.regeneration_off_above}

    def machine_force(self, v_mps) -> np.ndarray:
        """Largest steady drive force [N] of the machines at full storage: the
        strategy lets them assist at every speed while storage is above its
        lowest level; here the storage stands at the highest level the strategy
        allows (regeneration_off_above)."""
        graph = self.graph
        v = np.atleast_1d(np.asarray(v_mps, dtype=float))
        out = np.zeros(len(v))
        r = graph.wheels.radius_m
        for mp in graph.machine_paths():
            drive, level = full_drive(graph, mp)
            states = mp.constant_states(len(v), 0)
            w_m = mp.overall_ratio(states) * v / r
            t = np.array([drive.traction_cap(w, level, 1.0) for w in w_m.tolist()])
            out = out + mp.forward_torque(t, states) / r
        return out
