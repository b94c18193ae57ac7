"""Which files a run read: each file's role, resolved path and the sha256 of its bytes.

Every input file passes through ``yaml_source.read_text``, which records it here
(the digest of the bytes it read: no second read).  The command line clears the
record when a command starts and puts it, with the version, in every JSON
document (``inputs``), so a result can be traced to the exact files behind it.
A bundled file is given by its path inside the installed package.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

# the role of a file, by what the reader calls it (``read_text``'s ``what``)
ROLES = (("vehicle", "vehicle"), ("cycle", "cycle"), ("cost", "cost"), ("profile", "profile"),
         ("results", "results"), ("strategy", "strategy"), ("engine", "map"), ("machine", "map"), ("pump/motor", "map"),
         ("map", "map"))

_read: dict[str, dict] = {}


def role_of(what: str) -> str:
    w = what.lower()
    return next((role for key, role in ROLES if w.startswith(key)), "other")


def record(path: str | Path, what: str, raw: bytes) -> None:
    """Note one file read (``raw``: the bytes read); a file read twice is listed once."""
    resolved = str(Path(path).resolve())
    _read.setdefault(resolved, {"role": role_of(what), "what": what, "path": resolved,
                                "sha256": hashlib.sha256(raw).hexdigest()})


def clear() -> None:
    _read.clear()


def inputs() -> list[dict]:
    """The files read since ``clear``, in the order they were first read."""
    return [dict(v) for v in _read.values()]
