"""Schema validation of YAML documents, with errors that point at the line.

Schemas are pydantic models (``extra='forbid'``: an unknown key is an error,
with the closest valid key suggested; NaN and infinities are refused; strict
types, so that ``mass_kg: true`` is not one kilogram).  Every
validation error (up to ``errors.MAX_ERRORS``) becomes an ``InputError`` naming the file,
the key path, the line and what is expected; several are raised together as ``InputErrors``.
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from hesbus_cli.errors import InputError, InputErrors
from hesbus_cli.io.yaml_source import YamlDocument, format_key_path


class Spec(BaseModel):
    """Base of every file schema: strict keys, finite numbers."""

    # strict: a number is a number (true, "15500" or [1] are not), a flag is true/false;
    # defer_build: a schema is built when first used, so a command builds only those of the
    # files it reads (start-up time)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True,
                              defer_build=True)


def _members(annotation) -> list:
    """Every model class a (possibly tagged-union) annotation can hold."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType, typing.Annotated, list, tuple, dict):
        args = typing.get_args(annotation)
        if origin is typing.Annotated:
            args = args[:1]
        elif origin is dict:
            args = args[1:]
        return [m for a in args for m in _members(a)]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return []


def _tag_values(model) -> set:
    out = set()
    for key in ("type", "model"):
        f = model.model_fields.get(key)
        if f is not None and typing.get_origin(f.annotation) is typing.Literal:
            out |= set(typing.get_args(f.annotation))
    return out


def _model_at(cls, loc) -> type[BaseModel] | None:
    current = [cls]
    for part in loc:
        if isinstance(part, int) or not current:
            continue
        tagged = [m for m in current if part in _tag_values(m)]
        if tagged:                     # the tag pydantic puts in a tagged union's location
            current = tagged
            continue
        model = next((m for m in current if part in m.model_fields), None)
        if model is None:
            continue                   # a dict key: stay on the value's model
        current = _members(model.model_fields[part].annotation)
    return current[0] if current else None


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
    if isinstance(got, (dict, list)) and kind not in ("value_error", "union_tag_invalid"):
        # what a mapping or list holds is for the checks' own words; a wrong type says what came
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


def read_spec(path, what: str, cls: type[BaseModel], expected: str):
    """Load a YAML file that is one mapping of schema ``cls``: (document, spec)."""
    from hesbus_cli.io.yaml_source import load_yaml
    doc = load_yaml(path, what)
    if not isinstance(doc.data, dict):
        raise doc.error([], f"expected a mapping with {expected}")
    return doc, validate(cls, doc.data, doc)


def validate(cls: type[BaseModel], data: Any, doc: YamlDocument, prefix=()) -> Any:
    """Validate ``data`` (found at ``prefix`` in ``doc``) against ``cls``."""
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # A file of another kind is named by its kind alone, not by its many unknown keys.
        kind = next((e for e in errors if tuple(e["loc"]) == ("kind",)), None)
        if kind is not None:
            errors = [kind]
        else:
            # A misspelt key shows as both "unknown" and "missing": name the unknown one,
            # whose message suggests the right spelling.
            unknown = {}
            for e in errors:
                if e["type"] == "extra_forbidden":
                    unknown.setdefault(tuple(e["loc"][:-1]), []).append(str(e["loc"][-1]))
            errors = [e for e in errors if not (
                e["type"] == "missing" and difflib.get_close_matches(
                    str(e["loc"][-1]), unknown.get(tuple(e["loc"][:-1]), []), n=1, cutoff=0.5))]
        found, seen = [], set()
        for error in errors:        # every mistake of the file, in the order of its lines
            err = _input_error(error, cls, data, doc, prefix)
            if err.render() not in seen:
                seen.add(err.render())
                found.append(err)
        found.sort(key=lambda e: e.line if e.line is not None else 1 << 30)
        if len(found) == 1:
            raise found[0] from None
        raise InputErrors(found) from None


def _input_error(error: dict, cls, data, doc: YamlDocument, prefix) -> InputError:
    loc = list(prefix) + _strip_tags(data, [p for p in error["loc"] if p != "[key]"])  # a mapping's key
    message = _describe(error, cls)
    if error["type"] == "missing":
        return InputError(message, file=doc.path, where=format_key_path(loc), line=doc.line_of(loc[:-1]))
    return doc.error(loc, message)


# Defaults that are not assumptions about the bus: constants of nature, standard
# conditions, and a search's effort (which changes how long a run takes, not its result
# beyond the search's own tolerance, which files state).
NOT_ASSUMPTIONS = frozenset({"gravity_m_per_s2", "air_density_kg_per_m3", "max_iterations"})


def omitted_defaults(spec: BaseModel, prefix=()) -> list[tuple[list, Any]]:
    """(key path, value) of every number the file left out and the schema's default
    supplied: a figure of the bus that nobody wrote down (an inertia, a time constant,
    a shift time, a threshold).  Unset optional sections (``None``: not modelled, or
    derived from other keys), notes, names and constants of nature are not counted."""
    out = []
    for name in type(spec).model_fields:
        value = getattr(spec, name)
        keys = list(prefix) + [name]
        if name not in spec.model_fields_set:
            if isinstance(value, (int, float)) and not isinstance(value, bool) and name not in NOT_ASSUMPTIONS:
                out.append((keys, value))
        elif isinstance(value, BaseModel):
            out += omitted_defaults(value, keys)
        elif isinstance(value, dict):
            for k, v in value.items():
                if isinstance(v, BaseModel):
                    out += omitted_defaults(v, keys + [k])
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                if isinstance(v, BaseModel):
                    out += omitted_defaults(v, keys + [i])
    return out
