"""Writing output files whole or not at all, and checking paths before work starts.

Shared by the command line, the reproduction and the figures: every output goes
to a temporary file beside its target and is renamed over it once complete."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from hesbus_cli.errors import InputError


def check_writable(path: str | Path | None, what: str = "output file") -> Path | None:
    """Refuse an output path that cannot be written, before any simulation."""
    if path is None:
        return None
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {str(path)!r} is a directory; give a file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {str(path)!r}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InputError(f"cannot write {what} {str(path)!r}: permission denied")
    return path


def check_out_folder(path: str | Path | None, what: str = "output folder", names=()) -> Path | None:
    """An output folder that exists, or can be made (its parent exists), and can be
    written, with each of the file ``names`` it will hold writable; nothing is made
    here (``make_folder`` does it when there is something to write)."""
    if path is None:
        return None
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {str(path)!r} is a file; give a folder")
    for name in names:
        if path.is_dir():
            check_writable(path / name, f"{what} file")
    target = path if path.exists() else (path.parent if str(path.parent) else Path("."))
    if not target.is_dir():
        raise InputError(f"cannot make {what} {str(path)!r}: folder {str(target)!r} does not exist")
    if not os.access(target, os.W_OK):
        raise InputError(f"cannot write {what} {str(path)!r}: permission denied")
    return path


def make_folder(path: Path) -> Path:
    path.mkdir(exist_ok=True)
    return path


def rows_to_columns(rows: list[dict]) -> dict:
    """Columns (for ``csv_text``) from a list of flat mappings, keys in first-seen order;
    nested values are left out."""
    keys: list = []
    for r in rows:
        for k, v in r.items():
            if k not in keys and not isinstance(v, (dict, list, tuple)):
                keys.append(k)
    return {k: [r.get(k) for r in rows] for k in keys}


@contextmanager
def atomic_target(path):
    """A temporary path beside ``path`` to write to; renamed over ``path`` (with an
    ordinary new file's mode, not mkstemp's 0600) when the block ends, removed if it fails."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_atomic(path: Path, text: str) -> None:
    """Write text whole or not at all."""
    with atomic_target(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def csv_text(columns: dict) -> str:
    """CSV from a mapping column name -> sequence (all the same length)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    w.writerow(names)
    cols = [list(columns[n]) for n in names]
    for row in zip(*cols):
        w.writerow([_fmt(x) for x in row])
    return buf.getvalue()


def _fmt(x):
    if isinstance(x, float):
        return f"{x:.6g}" if math.isfinite(x) else ""
    return x


def _clean(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item"):
        return _clean(obj.item())
    return obj


def json_text(obj) -> str:
    return json.dumps(_clean(obj), indent=2, ensure_ascii=False) + "\n"
