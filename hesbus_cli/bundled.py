"""Where the bundled vehicles, cycles and maps live, and short-name lookup.

After ``pip install .`` the top-level ``vehicles/``, ``cycles/``, ``maps/``,
``costs/``, ``results/`` and ``strategies/`` folders are inside the package as ``hesbus_cli/_bundled/...``; in a source
checkout they are beside the package.  Both are searched, installed first.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from hesbus_cli.errors import InputError

_PACKAGE = Path(__file__).resolve().parent
KINDS = ("vehicles", "cycles", "maps", "costs", "results", "strategies")

# Short names that differ from the file stem.
ALIASES = {"cycles": {"ccbc": "china_city_bus_ccbc"}}


def folder(kind: str) -> Path:
    for candidate in (_PACKAGE / "_bundled" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise RuntimeError(f"bundled folder {kind!r} is missing from this installation")


def names(kind: str) -> list[str]:
    """Short names of the bundled files of one kind, sorted."""
    stems = sorted(p.stem for p in folder(kind).glob("*.yaml"))
    reverse = {v: k for k, v in ALIASES.get(kind, {}).items()}
    return sorted(reverse.get(s, s) for s in stems)


def looks_like_path(text: str) -> bool:
    return any(sep in text for sep in ("/", "\\")) or text.endswith((".yaml", ".yml", ".csv", ".json"))


def resolve(kind: str, name_or_path: str, *, what: str) -> Path:
    """A bundled short name or a path to a file; refuses anything else."""
    if looks_like_path(name_or_path):
        path = Path(name_or_path)
        if path.is_dir():
            raise InputError(f"{what} {name_or_path!r} is a directory, expected a file")
        if not path.is_file():
            noun = what if what.endswith("file") else f"{what} file"
            raise InputError(f"{noun} {name_or_path!r} does not exist")
        return path
    stem = ALIASES.get(kind, {}).get(name_or_path, name_or_path)
    path = folder(kind) / f"{stem}.yaml"
    if path.is_file():
        return path
    known = names(kind)
    close = difflib.get_close_matches(name_or_path, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise InputError(
        f"unknown {what} {name_or_path!r}{hint}; bundled {kind}: {', '.join(known)}; "
        f"or give a path to a file")
