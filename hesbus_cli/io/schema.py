"""Schema validation of YAML documents, with errors that point at the line.

Schemas are pydantic models (``extra='forbid'``: an unknown key is an error,
with the closest valid key suggested; NaN and infinities are refused).  The
first validation error becomes an ``InputError`` naming the file, the key path,
the line and what is expected.
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from hesbus_cli.errors import InputError
from hesbus_cli.io.yaml_source import YamlDocument, format_key_path


class Spec(BaseModel):
    """Base of every file schema: strict keys, finite numbers."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _unwrap(annotation):
    """The model class behind Optional[...] / list[...] / dict[str, ...]."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            if arg is not type(None):
                inner = _unwrap(arg)
                if inner is not None:
                    return inner
        return None
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin in (list, tuple):
        return _unwrap(typing.get_args(annotation)[0])
    if origin is dict:
        return _unwrap(typing.get_args(annotation)[1])
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def _model_at(cls, loc) -> type[BaseModel] | None:
    current = cls
    for part in loc:
        if isinstance(part, int) or current is None:
            continue
        field = current.model_fields.get(part)
        if field is None:
            continue  # a dict key: stay on the value's model
        current = _unwrap(field.annotation) or None
    return current


def _describe(error: dict, cls) -> str:
    kind = error["type"]
    loc = error["loc"]
    got = error.get("input")
    if kind == "extra_forbidden":
        parent = _model_at(cls, loc[:-1])
        valid = sorted(parent.model_fields) if parent else []
        close = difflib.get_close_matches(str(loc[-1]), valid, n=1, cutoff=0.5)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown key {loc[-1]!r}; {hint}valid keys here: {', '.join(valid)}"
    if kind == "missing":
        return "required key is missing"
    msg = error["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if got is not None and not isinstance(got, (dict, list)):
        return f"{msg} (got {got!r})"
    if isinstance(got, (dict, list)):
        return f"{msg} (got a {'mapping' if isinstance(got, dict) else 'list'})"
    return msg


def _strip_tags(data, loc):
    """Drop the tag that pydantic puts in the location of a tagged union
    (``strategy.parallel_rule_based.x`` is ``strategy.x`` in the file)."""
    out, cur = [], data
    for part in loc:
        if isinstance(cur, dict) and part not in cur and part in (cur.get("type"), cur.get("model")):
            continue
        out.append(part)
        if isinstance(cur, dict):
            cur = cur.get(part)
        elif isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            cur = cur[part]
        else:
            cur = None
    return out


def validate(cls: type[BaseModel], data: Any, doc: YamlDocument, prefix=()) -> Any:
    """Validate ``data`` (found at ``prefix`` in ``doc``) against ``cls``."""
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # A misspelt key shows as both "unknown" and "missing": name the unknown one,
        # whose message suggests the right spelling.
        error = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
        loc = list(prefix) + _strip_tags(data, list(error["loc"]))
        message = _describe(error, cls)
        if error["type"] == "missing":
            where = format_key_path(loc)
            raise InputError(message, file=doc.path, where=where,
                             line=doc.line_of(loc[:-1])) from None
        raise doc.error(loc, message) from None
