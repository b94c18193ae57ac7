"""Strategy files: one vehicle's energy management in a file of its own (``kind: strategy``).

A strategy file holds what a vehicle file's ``strategy:`` section holds, under the
same key, so that ``--strategy FILE`` swaps a bus's strategy from the command line
and its mistakes are reported at the same key paths (``strategy.feedback_gain``)
with the strategy file's name and line.  The section is validated by its
registered type's own schema and checked against the vehicle (``loader``).
"""

from __future__ import annotations

from typing import Any, Literal

from hesbus_cli.io.schema import Spec
from hesbus_cli.io.specs import Notes


class StrategyFileSpec(Spec):
    """A strategy file: a name, what it is for, and the strategy section."""

    kind: Literal["strategy"]
    name: str
    description: str = ""
    vehicle: str = ""             # the bundled bus it was written for (a reminder, not a check)
    notes: Notes = None
    strategy: dict[str, Any]
