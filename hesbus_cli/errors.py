"""Errors that reach the user.

``InputError`` is raised for anything wrong with what the user gave: a file,
a key, a value, a command-line argument.  The command line turns it into one
message on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad input: names the file, the place in it and what is expected."""

    def __init__(self, message: str, *, file: str | Path | None = None,
                 where: str | None = None, line: int | None = None):
        self.message = message
        self.file = str(file) if file is not None else None
        self.where = where
        self.line = line
        super().__init__(self.render())

    def render(self) -> str:
        head = []
        if self.file:
            head.append(self.file + (f":{self.line}" if self.line else ""))
        if self.where:
            head.append(self.where)
        prefix = ": ".join(head)
        return f"{prefix}: {self.message}" if prefix else self.message


class SimulationError(Exception):
    """The model cannot be run as described (for example no feasible gear)."""
