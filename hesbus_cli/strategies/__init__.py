"""Energy-management strategies, registered in this one place by the file's ``strategy.type``.

Each is one module whose class owns its file schema (``Spec``), its checks
against the vehicle (``build``) and its rules (``prepare``, and the rule
methods its powertrains call at each step: ``Powertrain.strategy_calls``);
``powertrains`` names the powertrain types it can drive.  A new strategy is one module: add it here, or ``register`` it.
"""

from __future__ import annotations

from hesbus_cli.strategies.dynamic_programming import DynamicProgramming
from hesbus_cli.strategies.ecms import Ecms
from hesbus_cli.strategies.parallel_rule_based import ParallelRuleBased
from hesbus_cli.strategies.regenerative_braking import RegenerativeBraking
from hesbus_cli.strategies.synergy_dynamic_programming import SynergyDynamicProgramming
from hesbus_cli.strategies.synergy_ecms import SynergyEcms
from hesbus_cli.strategies.synergy_rule_based import SynergyRuleBased

STRATEGIES: dict = {cls.type: cls for cls in (ParallelRuleBased, SynergyRuleBased, RegenerativeBraking, Ecms,
                                               DynamicProgramming, SynergyEcms, SynergyDynamicProgramming)}


def register(cls):
    """Add a strategy class (by its ``type``); returns it, so it can decorate."""
    STRATEGIES[cls.type] = cls
    return cls
