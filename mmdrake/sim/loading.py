"""Loading a scenario: the raw YAML checked against the schema, then typed.

Before Drake's `yaml_load_typed` builds the dataclasses of `mmdrake.sim.config`,
the raw YAML is checked against them here, so a mistake is reported as one line
that names the file, the field and the problem (`ScenarioError`); then
`mmdrake.sim.validate` checks the values for sense.
"""

import dataclasses
import difflib
import math
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from mmdrake.sim.config import Scenario, ScenarioError
from mmdrake.sim.validate import validate


class _TaggedLoader(yaml.SafeLoader):
    """Reads `!Tag {...}` as {"__tag__": "Tag", ...} for the schema check."""


def _tagged(loader, suffix, node):
    value = loader.construct_mapping(node, deep=True) if isinstance(
        node, yaml.MappingNode) else {}
    return {"__tag__": suffix, **value}


_TaggedLoader.add_multi_constructor("!", _tagged)


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def _check(value, schema, path: str, source: str):
    """Raises ScenarioError where `value` does not fit `schema`."""
    origin = typing.get_origin(schema)
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, dict):
            raise ScenarioError(source, path or "(top level)",
                                f"expected a mapping of {_type_name(schema)} fields, "
                                f"got {value!r}")
        fields = {f.name: f for f in dataclasses.fields(schema)}
        for key, item in value.items():
            if key == "__tag__":
                continue
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                hint = difflib.get_close_matches(str(key), fields, n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                raise ScenarioError(source, sub, f"unknown field{extra}; "
                                    f"known: {', '.join(fields)}")
            _check(item, typing.get_type_hints(schema)[key], sub, source)
        return
    if origin is typing.Union and type(None) in typing.get_args(schema):
        if value is None:
            return
        (inner,) = [t for t in typing.get_args(schema) if t is not type(None)]
        _check(value, inner, path, source)
        return
    if origin is typing.Union:
        options = {_type_name(t): t for t in typing.get_args(schema)}
        tag = value.get("__tag__") if isinstance(value, dict) else None
        if tag is None:
            raise ScenarioError(source, path, f"needs a type tag, one of "
                                f"{', '.join('!' + n for n in options)} (for example "
                                f"!{next(iter(options))} {{...}})")
        if tag not in options:
            raise ScenarioError(source, path, f"unknown type !{tag}; use one of "
                                f"{', '.join('!' + n for n in options)}")
        _check(value, options[tag], path, source)
        return
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(source, path, f"expected a list, got {value!r}")
        (item_type,) = typing.get_args(schema)
        for i, item in enumerate(value):
            _check(item, item_type, f"{path}[{i}]", source)
        return
    if schema is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(source, path, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(source, path, f"must be a finite number, got {value}")
        return
    if schema is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(source, path, f"expected an integer, got {value!r}")
        return
    if schema is bool:
        if not isinstance(value, bool):
            raise ScenarioError(source, path, f"expected true or false, got {value!r}")
        return
    if schema is str:
        if not isinstance(value, str):
            raise ScenarioError(source, path, f"expected a string, got {value!r}")
        return


def load_scenario(path: str | Path) -> Scenario:
    """Loads and checks a scenario file; raises ScenarioError on any mistake."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, "", "no such file" if not path.exists()
                            else "not a file")
    try:
        text = path.read_text()
        raw = yaml.load(text, Loader=_TaggedLoader)
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(source, "", f"cannot read: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "(syntax)"
        raise ScenarioError(source, where, f"not valid YAML: "
                            f"{getattr(e, 'problem', e)}") from None
    return scenario_from_data(raw if raw is not None else {}, source,
                              default_name=path.stem, text=text)


def scenario_from_data(raw, source: str = "<scenario>", *, default_name: str = "",
                       text: str | None = None) -> Scenario:
    """Checks raw YAML data (a dict) against the schema and builds the Scenario."""
    _check(raw, Scenario, "", source)
    try:
        if text is None:
            text = dump_tagged(raw)
        scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(source, "", str(e).splitlines()[0]) from None
    if not scenario.name:
        scenario.name = default_name or "scenario"
    validate(scenario, source)
    return scenario


class _Tagged(dict):
    """A mapping written back to YAML with its `!Tag`."""


class _TaggedDumper(yaml.SafeDumper):
    """Writes `_Tagged` mappings as `!Tag {...}` and numeric lists in flow style."""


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


