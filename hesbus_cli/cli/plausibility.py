"""Plausibility warnings on the command line.

Every command runs inside ``collecting(...)`` (the ``warned`` decorator): what the
loaders and analyses find (``errors.warn``) is printed on stderr, one
``hesbus: warning: FILE:LINE: KEY: MESSAGE [CODE]`` line each, when the command ends.
``document(doc)`` adds the ``warnings`` list to a JSON document; ``gate(strict)``,
called before anything is written, turns the warnings into exit 2 under --strict.
"""

from __future__ import annotations

import functools
import sys

import typer

from hesbus_cli.errors import PlausibilityWarning, collecting_warnings, current_warnings, warn

STRICT_HELP = "treat every plausibility warning as an error: exit 2 before anything is written"


def warned(command):
    """Collect the warnings of a command and print them on stderr when it ends."""
    @functools.wraps(command)
    def run(*args, **kwargs):
        with collecting_warnings() as sink:
            try:
                out = command(*args, **kwargs)
            except typer.Exit:
                _emit(sink)
                raise
        _emit(sink)
        return out
    return run


def _emit(found) -> None:
    for w in found:
        sys.stderr.write(f"hesbus: warning: {w.render()}\n")


def gate(strict: bool) -> None:
    """Under --strict, refuse a run that has any warning (before any output is written)."""
    from hesbus_cli.errors import StrictWarnings
    found = current_warnings()
    if strict and found:
        raise StrictWarnings(found)


def document(doc):
    """A JSON document (every command prints an object) with the run's warnings (an
    empty list when none)."""
    return {**doc, "warnings": [w.as_dict() for w in current_warnings()]}


def emit_document(doc) -> None:
    """Print a JSON document with its provenance (the version of hesbus and each file
    the command read: role, resolved path, sha256 of the bytes read) and the run's
    plausibility warnings (``document``)."""
    from hesbus_cli import __version__
    from hesbus_cli.io import provenance
    from hesbus_cli.io.output_files import json_text

    sys.stdout.write(json_text(document({**doc, "hesbus_version": __version__, "inputs": provenance.inputs()})))
    sys.stdout.flush()


def rewarn(items) -> None:
    """The warnings a results file carries (what ``hesbus compare --json`` found), again."""
    for w in items:
        warn(w.code, w.message, file=w.file, where=w.path, line=w.line)


__all__ = ["PlausibilityWarning", "STRICT_HELP", "document", "emit_document", "gate", "rewarn", "warned"]
