"""Starting vehicle files (``hesbus new``): a bundled bus of each powertrain kind, comments and all.

The template is the bundled bus's own file, so it is commented, it is what the
project's results come from, and it cannot fall behind the schema.  Values are
set by dotted key path (``chassis.mass_kg=16000``) with the loader's override
mechanism (the same checks as ``load_vehicle(name, overrides=...)``), then
written into the text in place, so that every comment stays; the file is
written only once it loads as a vehicle, and as exactly the data the
overrides make.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from hesbus_cli import bundled
from hesbus_cli.errors import InputError
from hesbus_cli.io.output_files import atomic_target
from hesbus_cli.io.yaml_source import load_yaml, parse_value, parse_yaml
from hesbus_cli.loader.vehicle_files import read_vehicle

# kind of bus -> (the bundled bus it starts from, what it is)
TEMPLATES = {
    "conventional": ("tv", "a diesel bus: engine, clutch, automated gearbox, final drive"),
    "parallel_hybrid": ("hev", "a parallel electric hybrid: the diesel driveline with an electric "
                               "machine and battery behind the gearbox"),
    "hydraulic_hybrid": ("hhv", "a parallel hydraulic hybrid: the diesel driveline with a hydraulic "
                                "pump/motor and accumulator behind the gearbox"),
    "planetary_hybrid": ("hesv", "the planetary synergy bus: engine, electric machine and pump/motor "
                                 "on two planetary sets, with clutches, brakes and declared modes"),
    "battery_electric": ("bev", "a battery-electric bus: one electric machine on a fixed gear"),
}


def parse_sets(items) -> dict:
    """``PATH=VALUE`` strings as an overrides mapping; each value read as YAML."""
    out = {}
    for item in items or ():
        path, sep, text = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise InputError(f"--set {item!r}: expected PATH=VALUE, e.g. chassis.mass_kg=16000")
        if any(not k for k in path.split(".")):
            raise InputError(f"--set {item!r}: {path!r} is not a dotted key path")
        try:
            out[path] = parse_value(text)
        except InputError as exc:
            raise InputError(f"--set {item!r}: {exc.message}") from None
    return out


def template_text(kind: str, schema_ref: str | None = None) -> str:
    """The bundled bus's file for ``kind``, headed by the schema line and what it is."""
    if kind not in TEMPLATES:
        raise InputError(f"unknown kind of bus {kind!r}; kinds: {', '.join(TEMPLATES)}")
    bus, what = TEMPLATES[kind]
    lines = (bundled.folder("vehicles") / f"{bus}.yaml").read_text(encoding="utf-8").splitlines(keepends=True)
    if lines and lines[0].startswith("# yaml-language-server:"):
        lines = lines[1:]
    head = []
    if schema_ref is not None:
        # the schemas of every file kind, only where a schema line is asked for (start-up time)
        from hesbus_cli.loader import file_schemas

        head.append(file_schemas.modeline(schema_ref) + "\n")
    head += [f"# Written by `hesbus new {kind}`: {what}.\n",
             f"# It starts as the bundled bus {bus!r} (its comments below are that bus's); change the\n",
             "# values, then `hesbus check` this file.  `hesbus schema vehicle` gives every key.\n",
             "#\n"]
    return "".join(head + lines)


def _flow(value) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10 ** 9, allow_unicode=True, sort_keys=False)
    text = text.strip()
    if text.endswith("\n..."):
        text = text[:-4].rstrip()
    elif text.endswith("..."):
        text = text[:-3].rstrip()
    return text


def set_in_text(text: str, keys: list, value, path: Path) -> str:
    """``text`` with the value at the key path replaced (or the last key added), comments kept."""
    node = parse_yaml(text, path, "vehicle").root
    for key in keys[:-1]:
        node = next(v for k, v in node.value if k.value == key)
    found = next((v for k, v in node.value if k.value == keys[-1]), None)
    if found is not None:
        # a block collection ends where its last value does (the comments after it stay)
        last = found
        while isinstance(last, (yaml.MappingNode, yaml.SequenceNode)) and not last.flow_style and last.value:
            last = last.value[-1][1] if isinstance(last, yaml.MappingNode) else last.value[-1]
        start, end = found.start_mark, last.end_mark
        # a block scalar runs on to the next key: keep that key on its own line, at its indentation
        tail = "\n" + " " * end.column if isinstance(last, yaml.ScalarNode) and last.style in ("|", ">") else ""
        return text[:start.index] + _flow(value) + tail + text[end.index:]
    if node.flow_style or not node.value:
        raise InputError(f"cannot add {'.'.join(keys)!r}: its section is written in flow style")
    first = node.value[0][0].start_mark
    at = first.index - first.column
    return text[:at] + " " * first.column + f"{keys[-1]}: {_flow(value)}\n" + text[at:]


def _rephrased(exc: InputError) -> InputError:
    """A loader error about the --set values, without the temporary file's name."""
    return InputError(exc.message, where="--set" + (f" {exc.where}" if exc.where else ""))


def new_vehicle(kind: str, out: Path, overrides: dict, schema_ref: str | None = None) -> str:
    """Write the starting file for ``kind`` to ``out`` (named after its stem unless
    ``name`` is set) with ``overrides`` applied; nothing is written if it does not load."""
    out = Path(out)
    values = {"name": out.stem, **overrides}
    text = template_text(kind, schema_ref)
    with atomic_target(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
        try:
            read_vehicle(tmp, values)        # the loader's overrides and checks, on the template
        except InputError as exc:
            raise _rephrased(exc) from None
        expected = load_yaml(tmp, "vehicle")
        for key_path, value in values.items():
            keys = key_path.split(".")
            text = set_in_text(text, keys, value, tmp)
            node = expected.data
            for key in keys[:-1]:
                node = node[key]
            node[keys[-1]] = value
        tmp.write_text(text, encoding="utf-8")
        if load_yaml(tmp, "vehicle").data != expected.data:
            raise AssertionError("the written file does not hold the values set")
        read_vehicle(tmp)                    # as `hesbus check` loads it
    return text
