"""The scenario's field table, made from the schema's own comments.

Every field of `mmdrake.sim.config` carries a one-line comment with its unit and
meaning (`name: type = default  # unit; meaning`). This module reads them from the
source and writes the README's table, so the two cannot drift apart (a test
compares them): `python -m mmdrake.sim.docs` prints it.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing

from mmdrake.sim import config as sc

_FIELD = re.compile(r"^\s+(\w+):[^#]*#\s*(.*)$")
_START, _END = "<!-- scenario-fields:start -->", "<!-- scenario-fields:end -->"
# A dataclass whose every field is one function (the damping per rate) is one row each.
_PER_RATE = sc.DampingConfig
_TAGGED = (sc.Box, sc.Cylinder, sc.Sphere)  # YAML tags name them


def field_comments(cls) -> dict[str, str]:
    """Field name -> its comment, from the dataclass's source."""
    out = {}
    for line in inspect.getsource(cls).splitlines():
        match = _FIELD.match(line)
        if match:
            out[match.group(1)] = match.group(2).strip()
    return out


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def _render(value) -> str:
    if value is None:
        return "not given"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'"{value}"' if value == "" else value
    if isinstance(value, list):
        return "[" + ", ".join(_render(v) for v in value) + "]"
    if dataclasses.is_dataclass(value):
        inner = ", ".join(f"{f.name}: {_render(getattr(value, f.name))}"
                          for f in dataclasses.fields(value))
        tag = f"!{type(value).__name__} " if type(value) in _TAGGED else ""
        return f"{tag}{{{inner}}}"
    return repr(value)


def _split(comment: str) -> tuple[str, str]:
    """(unit, meaning): the unit is the comment's part before a ';', if any."""
    unit, sep, meaning = comment.partition(";")
    return (unit.strip(), meaning.strip()) if sep else ("", comment)


def _inner(hint):
    """The dataclass a field holds, if any (through Optional and list)."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) in (list, typing.Union) and len(args) == 1:
        hint = args[0]
    return hint if dataclasses.is_dataclass(hint) else None


def rows(cls=sc.Scenario, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(field path, default, unit, meaning) for every leaf of the schema."""
    comments = field_comments(cls)
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        inner = _inner(hints[f.name])
        if inner is not None and cls is not _PER_RATE:
            sep = "[i]." if typing.get_origin(hints[f.name]) is list else "."
            if inner is _PER_RATE:
                unit, meaning = _split(comments[f.name])
                out.append((path, _render(_default(f)), unit, meaning))
                out += rows(inner, f"{path}.")
            else:
                out += rows(inner, f"{path}{sep}")
            continue
        unit, meaning = _split(comments[f.name])
        out.append((path, _render(_default(f)), unit, meaning))
    if cls is _PER_RATE:
        for f in dataclasses.fields(sc.DampingFunction):
            unit, meaning = _split(field_comments(sc.DampingFunction)[f.name])
            out.append((f"{prefix}<rate>.{f.name}", _render(_default(f)), unit, meaning))
    return out


def table() -> str:
    """The markdown table of every scenario field."""
    lines = ["| field | default | unit | meaning |", "| --- | --- | --- | --- |"]
    for path, default, unit, meaning in rows():
        lines.append(f"| `{path}` | {default} | {unit} | {meaning} |")
    return "\n".join(lines) + "\n"


def readme_table(readme_text: str) -> str | None:
    """The table between the README's markers, or None without them."""
    if _START not in readme_text or _END not in readme_text:
        return None
    return readme_text.split(_START, 1)[1].split(_END, 1)[0].lstrip("\n")


def with_table(readme_text: str) -> str:
    """The README with its table replaced by the current one."""
    head, rest = readme_text.split(_START, 1)
    _, tail = rest.split(_END, 1)
    return f"{head}{_START}\n{table()}{_END}{tail}"


if __name__ == "__main__":
    print(table(), end="")
