"""Rewrite the shipped JSON Schemas in schemas/ from the models (what `hesbus schema KIND` prints).

Run after changing a file model; tests/test_file_schemas.py fails while schemas/ and
the export differ.  With --check, only say whether they differ (exit 1 if so).
"""

from __future__ import annotations

import sys
from pathlib import Path

from hesbus_cli.loader.file_schemas import KINDS, file_name, schema_text

ROOT = Path(__file__).resolve().parents[1] / "schemas"


def main(argv) -> int:
    check = "--check" in argv
    ROOT.mkdir(exist_ok=True)
    stale = []
    for kind in KINDS:
        path = ROOT / file_name(kind)
        text = schema_text(kind)
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            stale.append(path.name)
            if not check:
                path.write_text(text, encoding="utf-8")
    print(("differ: " if check else "rewrote: ") + (", ".join(stale) or "none"))
    return 1 if check and stale else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
