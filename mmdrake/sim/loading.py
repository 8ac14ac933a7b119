"""Loading a scenario: the raw YAML checked against the schema, then typed.

The YAML is read by `mmdrake.sim.yaml12` (YAML 1.2, its size bounded first). Before
Drake's `yaml_load_typed` builds the dataclasses of `mmdrake.sim.config`, the data
is checked against them and against `mmdrake.sim.limits` here, so a mistake is
reported as one line that names the file, the field and the problem
(`ScenarioError`); then `mmdrake.sim.validate` checks the values for sense. Files
and data built in Python (`scenario_from_data`) take the same path.
"""

import dataclasses
import difflib
import math
import numbers
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from mmdrake.sim import limits, yaml12
from mmdrake.sim.config import Scenario, ScenarioError
from mmdrake.sim.limits import clip, shorten
from mmdrake.sim.validate import validate


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def _count(raw, source: str):
    """Raises ScenarioError when data built in Python passes the node or depth limit
    (shared and cyclic references counted as often as they are reached)."""
    count, stack = 0, [(raw, 1)]
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > limits.MAX_NODES:
            raise ScenarioError(source, "", f"more than {limits.MAX_NODES} values "
                                "(limits.MAX_NODES)")
        if depth > limits.MAX_DEPTH:
            raise ScenarioError(source, "", f"nested more than {limits.MAX_DEPTH} levels"
                                " deep (limits.MAX_DEPTH)")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for pair in value.items() for v in pair)
        elif isinstance(value, (list, tuple)):
            stack.extend((v, depth + 1) for v in value)


def _check_mapping(value, schema, path: str, source: str, tagged: bool) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(source, path or "(top level)",
                            f"expected a mapping of {_type_name(schema)} fields, "
                            f"got {shorten(value)}")
    if "__tag__" in value and not tagged:
        raise ScenarioError(source, path or "(top level)",
                            f"a tag (!{clip(value['__tag__'], 30)}) is not allowed here; "
                            "only an obstacle's shape takes one")
    fields = {f.name: f for f in dataclasses.fields(schema)}
    hints = typing.get_type_hints(schema)
    out = {}
    for key, item in value.items():
        if key == "__tag__":
            out[key] = item
            continue
        sub = f"{path}.{key}" if path else str(key)
        if key not in fields:
            hint = difflib.get_close_matches(str(key), fields, n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            raise ScenarioError(source, clip(sub), f"unknown field{extra}; "
                                f"known: {', '.join(fields)}")
        out[key] = _check(item, hints[key], sub, source)
    return out


def _check_union(value, schema, path: str, source: str) -> dict:
    options = {_type_name(t): t for t in typing.get_args(schema)}
    names = ", ".join("!" + n for n in options)
    tag = value.get("__tag__") if isinstance(value, dict) else None
    if tag is None:
        raise ScenarioError(source, path, f"needs a type tag, one of {names} on a "
                            f"mapping (for example !{next(iter(options))} {{...}})")
    if tag not in options:
        raise ScenarioError(source, path, f"unknown type !{clip(tag, 30)}; use one of "
                            f"{names}")
    return _check_mapping(value, options[tag], path, source, tagged=True)


def _check_number(value, schema, path: str, source: str):
    kind = "an integer" if schema is int else "a number"
    if isinstance(value, bool) or not isinstance(
            value, numbers.Integral if schema is int else numbers.Real):
        raise ScenarioError(source, path, f"expected {kind}, got {shorten(value)}")
    limit = limits.MAX_SEED if schema is int else limits.MAX_NUMBER
    own_limit = path in limits.OWN_LIMIT_FIELDS  # checked by validate, with its name
    try:
        number = int(value) if schema is int else float(value)
    except OverflowError:  # an integer past a float's range
        number, own_limit = limit * 2, False
    if isinstance(number, float) and not math.isfinite(number):
        raise ScenarioError(source, path, f"must be a finite number, got "
                            f"{shorten(value)}")
    if abs(number) > limit and not own_limit:
        name, shown = ("SEED", str(limit)) if schema is int else ("NUMBER", f"{limit:g}")
        raise ScenarioError(source, path, f"must be at most {shown} in magnitude "
                            f"(limits.MAX_{name}), got {shorten(value)}")
    return number


def _check(value, schema, path: str, source: str):
    """The value checked against `schema`, as plain data (floats as float, ...);
    raises ScenarioError where it does not fit."""
    if isinstance(value, yaml12.BadTag):
        raise ScenarioError(source, path, f"a tag ({value}) is not allowed; only an "
                            "obstacle's shape takes one, on a mapping: !Box {size: "
                            "[x, y, z]}, !Cylinder {radius, length}, !Sphere {radius}")
    origin = typing.get_origin(schema)
    if dataclasses.is_dataclass(schema):
        return _check_mapping(value, schema, path, source, tagged=False)
    if origin is typing.Union and type(None) in typing.get_args(schema):
        if value is None:
            return None
        (inner,) = [t for t in typing.get_args(schema) if t is not type(None)]
        return _check(value, inner, path, source)
    if origin is typing.Union:
        return _check_union(value, schema, path, source)
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(source, path, f"expected a list, got {shorten(value)}")
        (item_type,) = typing.get_args(schema)
        return [_check(item, item_type, f"{path}[{i}]", source)
                for i, item in enumerate(value)]
    if schema in (float, int):
        return _check_number(value, schema, path, source)
    if schema is bool:
        if not isinstance(value, bool):
            raise ScenarioError(source, path, f"expected true or false, got "
                                f"{shorten(value)}")
        return value
    if not isinstance(value, str):
        raise ScenarioError(source, path, f"expected a string, got {shorten(value)}")
    if len(value) > limits.MAX_STRING:
        raise ScenarioError(source, path, f"{len(value)} characters; at most "
                            f"{limits.MAX_STRING} (limits.MAX_STRING)")
    return value


def load_scenario(path: str | Path) -> Scenario:
    """Loads and checks a scenario file; raises ScenarioError on any mistake."""
    path = Path(path)
    source = str(path)
    try:
        if not path.is_file():
            raise ScenarioError(source, "", "no such file" if not path.exists()
                                else "not a file")
        size = path.stat().st_size
        if size > limits.MAX_FILE_BYTES:
            raise ScenarioError(source, "", f"{size} bytes; at most "
                                f"{limits.MAX_FILE_BYTES} (limits.MAX_FILE_BYTES)")
        with path.open("rb") as f:
            data = f.read(limits.MAX_FILE_BYTES + 1)
        text = data.decode("utf-8")
    except OSError as e:
        raise ScenarioError(source, "", f"cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise ScenarioError(source, f"line {line}", "not UTF-8 text") from None
    return scenario_from_text(text, source, default_name=path.stem)


def scenario_from_text(text: str, source: str = "<scenario>", *,
                       default_name: str = "") -> Scenario:
    """A scenario from YAML text, checked as a file is."""
    raw = yaml12.parse(text, source)
    if raw is None:
        raise ScenarioError(source, "", "the file is empty: a scenario is a mapping "
                            "of fields (see scenarios/ for examples)")
    return scenario_from_data(raw, source, default_name=default_name)


def scenario_from_data(raw, source: str = "<scenario>", *, default_name: str = "",
                       allow_unreachable: bool = False) -> Scenario:
    """Checks raw data (a dict, as YAML gives it: shapes as {"__tag__": "Box", ...})
    against the limits and the schema, and builds the Scenario.

    `allow_unreachable` lets a goal stand that the arm cannot reach from any base
    position (the success suite draws some on purpose, to count them)."""
    _count(raw, source)
    if isinstance(raw, dict) and isinstance(raw.get("obstacles"), list) and len(
            raw["obstacles"]) > limits.MAX_OBSTACLES:
        raise ScenarioError(source, "obstacles", f"{len(raw['obstacles'])} obstacles; "
                            f"at most {limits.MAX_OBSTACLES} (limits.MAX_OBSTACLES)")
    plain = _check(raw, Scenario, "", source)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=dump_tagged(plain),
                                   defaults=Scenario())
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(source, "", clip(str(e).splitlines()[0])) from None
    if not scenario.name:
        scenario.name = default_name or "scenario"
    validate(scenario, source, allow_unreachable=allow_unreachable)
    return scenario


class _Tagged(dict):
    """A mapping written back to YAML with its `!Tag`."""


class _TaggedDumper(yaml.SafeDumper):
    """Writes `_Tagged` mappings as `!Tag {...}` and numeric lists in flow style;
    shared values are written out in full (no anchors)."""

    def ignore_aliases(self, data):
        return True


_TaggedDumper.add_representer(
    _Tagged, lambda d, m: d.represent_mapping(
        "!" + m["__tag__"], {k: v for k, v in m.items() if k != "__tag__"},
        flow_style=True))
_TaggedDumper.add_representer(
    list, lambda d, v: d.represent_sequence(
        "tag:yaml.org,2002:seq", v,
        flow_style=all(isinstance(x, (int, float)) for x in v)))


def _retag(raw):
    if isinstance(raw, dict):
        out = {k: _retag(v) for k, v in raw.items()}
        return _Tagged(out) if "__tag__" in raw else out
    if isinstance(raw, list):
        return [_retag(v) for v in raw]
    return raw


def dump_tagged(raw, *, sort_keys: bool = True) -> str:
    """Scenario data (shapes tagged with "__tag__") as YAML that `load_scenario`
    reads back: the inverse of the tagged loading, for data built in Python."""
    return yaml.dump(_retag(raw), Dumper=_TaggedDumper, sort_keys=sort_keys)


