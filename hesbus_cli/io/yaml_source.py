"""YAML with positions: every value can be traced back to its line.

The file is parsed once into a node tree (which keeps line numbers) and the
plain Python data built from it.  ``line_of(path)`` answers the line of any
key path, so a validation error can name it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hesbus_cli.errors import InputError
from hesbus_cli.io import provenance

import re


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML, with 1e5 read as a number as YAML 1.2 does (YAML 1.1 wants 1.0e5)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


@dataclass
class YamlDocument:
    path: Path
    data: Any
    root: Any  # yaml.Node

    def node_at(self, keys) -> tuple[Any, Any]:
        """(key node, value node) at a key path; as deep as the path exists."""
        node, key_node = self.root, None
        for key in keys:
            if isinstance(node, yaml.MappingNode):
                for k, v in node.value:
                    if k.value == str(key):
                        node, key_node = v, k
                        break
                else:
                    break
            elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and 0 <= key < len(node.value):
                node, key_node = node.value[key], None
            else:
                break
        return key_node, node

    def line_of(self, keys) -> int | None:
        """Line of the key (for a mapping entry) or of the item, 1-based."""
        key_node, node = self.node_at(keys)
        target = key_node if key_node is not None else node
        return None if target is None else target.start_mark.line + 1

    def error(self, keys, message: str) -> InputError:
        keys = list(keys)
        return InputError(message, file=self.path, where=format_key_path(keys) or None,
                          line=self.line_of(keys))


def format_key_path(keys) -> str:
    out = ""
    for key in keys:
        if isinstance(key, int):
            out += f"[{key}]"
        else:
            out += ("." if out else "") + str(key)
    return out


def read_text(path: Path, what: str) -> str:
    path = Path(path)
    if path.is_dir():
        raise InputError(f"is a directory, expected a {what} file", file=path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} file does not exist", file=path) from None
    except OSError as exc:
        raise InputError(f"cannot read {what} file: {exc.strerror}", file=path) from None
    provenance.record(path, what, raw)
    if b"\x00" in raw:
        raise InputError(f"is not a text file (binary content), expected a {what} file",
                         file=path)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"is not UTF-8 text (byte {exc.start}), expected a {what} file",
                         file=path) from None


def _check_duplicates(node, doc_path: Path):
    if isinstance(node, yaml.MappingNode):
        seen = {}
        for k, v in node.value:
            key = k.value
            if key in seen:
                raise InputError(
                    f"key {key!r} appears twice (first on line {seen[key]}); keep one",
                    file=doc_path, line=k.start_mark.line + 1)
            seen[key] = k.start_mark.line + 1
            _check_duplicates(v, doc_path)
    elif isinstance(node, yaml.SequenceNode):
        for v in node.value:
            _check_duplicates(v, doc_path)


def load_yaml(path: str | Path, what: str) -> YamlDocument:
    """Parse a YAML file; syntax errors name the line and column."""
    path = Path(path)
    return parse_yaml(read_text(path, what), path, what)


def parse_value(text: str):
    """One value written as YAML (``16000``, ``1e5``, ``[1, 2]``), read as the files are."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise InputError(f"{text!r} is not a YAML value ({getattr(exc, 'problem', None) or exc})") from None


def parse_yaml(text: str, path: Path, what: str) -> YamlDocument:
    """Parse YAML text (that of the file ``path``); syntax errors name the line and column."""
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            raise InputError(f"is empty, expected a {what} in YAML", file=path)
        _check_duplicates(root, path)
        data = loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        problem = exc.problem or exc.context or "invalid YAML"
        col = f" (column {mark.column + 1})" if mark else ""
        raise InputError(f"YAML syntax error: {problem}{col}", file=path, line=line) from None
    except yaml.YAMLError as exc:
        raise InputError(f"YAML error: {exc}", file=path) from None
    except RecursionError:
        raise InputError("YAML alias refers to itself (an anchor used inside its own value)",
                         file=path) from None
    finally:
        loader.dispose()
    return YamlDocument(path=path, data=data, root=root)
