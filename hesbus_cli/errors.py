"""Errors (and plausibility warnings) that reach the user.

``InputError`` is raised for anything wrong with what the user gave: a file,
a key, a value, a command-line argument.  The command line turns it into one
message on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass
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


MAX_ERRORS = 20


class InputErrors(InputError):
    """Several mistakes of one run (a file with more than one), each an ``InputError``,
    reported together (at most ``MAX_ERRORS``), one per line."""

    def __init__(self, errors: list[InputError]):
        flat = []
        for e in errors:
            flat.extend(e.errors if isinstance(e, InputErrors) else [e])
        self.errors = flat[:MAX_ERRORS]
        self.more = len(flat) - len(self.errors)
        first = self.errors[0]
        super().__init__(first.message, file=first.file, where=first.where, line=first.line)

    def render(self) -> str:
        if len(getattr(self, "errors", [])) <= 1 and not getattr(self, "more", 0):
            return super().render()
        lines = [f"{len(self.errors) + self.more} mistakes:"]
        lines += [f"  {e.render()}" for e in self.errors]
        if self.more:
            lines.append(f"  ... and {self.more} more (the first {MAX_ERRORS} are shown)")
        return "\n".join(lines)


class ErrorCollector:
    """Gathers the ``InputError`` of each independent check, so that a file with
    several mistakes reports them all in one run: ``with errs.check(): ...`` for
    each part, then ``errs.raise_any()``."""

    def __init__(self):
        self.errors: list[InputError] = []

    class _Check:
        def __init__(self, owner):
            self.owner = owner

        def __enter__(self):
            return self

        def __exit__(self, kind, exc, tb):
            if isinstance(exc, InputError):
                self.owner.errors.append(exc)
                return True
            return False

    def check(self) -> "_Check":
        return ErrorCollector._Check(self)

    def raise_any(self) -> None:
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise InputErrors(self.errors)


# --- plausibility warnings ------------------------------------------------------------------
# Inputs that are possible but unlikely for a city bus, and results that should not be
# trusted blindly.  Code that finds one calls ``warn``; the command line collects them
# (``collecting_warnings``), prints them on stderr, lists them in every JSON document and,
# under --strict, refuses the run.  Outside a collection (library use) ``warn`` does nothing.


# the stable codes (README, "Plausibility warnings")
WARNING_CODES = ("mass_out_of_range", "accessory_power_zero", "default_applied",
                 "cycle_step_long", "speed_not_followed", "storage_end_differs", "balance_not_reached",
                 "set_not_applicable", "strategy_not_available")


@dataclass(frozen=True)
class PlausibilityWarning:
    code: str
    message: str
    file: str | None = None
    where: str | None = None       # key path in the file, or the result's key
    line: int | None = None

    def as_dict(self) -> dict:
        return {"code": self.code, "path": self.where, "message": self.message,
                "file": self.file, "line": self.line}

    def render(self) -> str:
        return InputError(f"{self.message} [{self.code}]", file=self.file, where=self.where,
                          line=self.line).render()


_WARNINGS: contextvars.ContextVar = contextvars.ContextVar("hesbus_warnings", default=None)


def warn(code: str, message: str, *, file=None, where: str | None = None, line: int | None = None) -> None:
    assert code in WARNING_CODES, code
    sink = _WARNINGS.get()
    if sink is None:
        return
    w = PlausibilityWarning(code, message, str(file) if file is not None else None, where, line)
    if w not in sink:          # the same file loaded twice warns once
        sink.append(w)


@contextlib.contextmanager
def collecting_warnings():
    """Collect the warnings of the code run inside; yields the list they go to."""
    sink: list[PlausibilityWarning] = []
    token = _WARNINGS.set(sink)
    try:
        yield sink
    finally:
        _WARNINGS.reset(token)


def current_warnings() -> list:
    """The warnings collected so far by the innermost ``collecting_warnings`` ([] outside one)."""
    sink = _WARNINGS.get()
    return list(sink) if sink is not None else []


class StrictWarnings(InputError):
    """--strict: the run's plausibility warnings refused as bad input (exit 2)."""

    def __init__(self, found: list):
        self.found = list(found)
        n = len(self.found)
        super().__init__(f"--strict: {n} warning{'s' if n != 1 else ''} (nothing written):\n"
                         + "\n".join(f"  {w.render()}" for w in self.found))
