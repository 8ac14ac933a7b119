"""Fuzzing the loader: any document is a Scenario or one ScenarioError line.

Hypothesis writes scenario documents as YAML text: the schema's own fields with
values of any type, random keys and structure, extreme and non-finite numbers,
integers past a float, unicode, tags on mappings, lists and scalars, anchors and
aliases (chains of them too). Each document must load to a Scenario or raise a
ScenarioError of one line, never another exception, within 2 s (the deadline)
and without the process's memory growing past a bound. Derandomized: the same
documents on every run, so CI is deterministic.
"""

import dataclasses
import json
import resource
import typing

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmdrake.sim import config as sc
from mmdrake.sim.config import Scenario, ScenarioError
from mmdrake.sim.loading import scenario_from_text


def _fields(schema) -> list[str]:
    names = []
    for f in dataclasses.fields(schema):
        names.append(f.name)
        hint = typing.get_type_hints(schema)[f.name]
        inner = [t for t in typing.get_args(hint) if dataclasses.is_dataclass(t)]
        for t in [hint, *inner]:
            if dataclasses.is_dataclass(t):
                names += _fields(t)
    return names


FIELDS = sorted(set(_fields(Scenario) + _fields(sc.Obstacle) + _fields(sc.Box)
                    + _fields(sc.Cylinder)))
TAGS = ["!Box", "!Sphere", "!Cylinder", "!Seconds", "!!float", "!!str", "!!int",
        "!!binary", "!!timestamp", "!!set", "!!omap", "!!pairs", "!!map", "!!seq",
        "!!null", "!!bool", "!!merge", "!!python/object:os.system", "!"]
NUMBERS = ["1e9", "3e0", "-0.0", ".nan", ".inf", "-.inf", "1e400", "-1e-320", "0x1F",
           "0o17", "0755", "1_000", "12:30", "9" * 400, "1.7976931348623157e308",
           "4.9e-324", "+.5", "5.", "1E-4", "100000"]
WORDS = ["yes", "no", "on", "off", "true", "False", "null", "~", "", "paper",
         "default", "route", "goal", "linear", "..", "/abs", "a/b"]


def _quoted(text: str) -> str:
    """A YAML double-quoted string of `text` (escapes as YAML spells them)."""
    def escape(c):
        if c in '"\\':
            return "\\" + c
        if c.isprintable() and c.isascii():
            return c
        return f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"
    return '"' + "".join(map(escape, text)) + '"'


def _scalar():
    text = st.text(st.characters(blacklist_categories=["Cs"]), max_size=12)
    return st.one_of(
        st.sampled_from(NUMBERS), st.sampled_from(WORDS),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(10 ** 30), 10 ** 30).map(str),
        text.map(_quoted),
        text.map(lambda t: json.dumps(t, ensure_ascii=False)),  # raw unicode
        st.from_regex(r"[A-Za-z_\u00c0-\u024f][\w .\-/\u00c0-\u024f]{0,10}",
                      fullmatch=True).map(str.strip))


def _key():
    return st.one_of(st.sampled_from(FIELDS), st.sampled_from(FIELDS),
                     st.text(st.characters(blacklist_categories=["Cs"]), max_size=8)
                     .map(_quoted))


def _node(children):
    flow_list = st.lists(children, max_size=5).map(lambda xs: "[" + ", ".join(xs) + "]")
    flow_map = st.lists(st.tuples(_key(), children), max_size=5).map(
        lambda kv: "{" + ", ".join(f"{k}: {v}" for k, v in kv) + "}")
    tagged = st.tuples(st.sampled_from(TAGS), st.one_of(children, flow_list, flow_map)
                       ).map(" ".join)
    return st.one_of(flow_list, flow_map, tagged)


VALUES = st.recursive(_scalar(), _node, max_leaves=25)


@st.composite
def documents(draw) -> str:
    """A block mapping of top-level fields; some values anchored, later ones aliases
    of them (a chain of aliases now and then)."""
    anchors: list[str] = []
    lines = []
    for i, key in enumerate(draw(st.lists(_key(), min_size=0, max_size=8))):
        if anchors and draw(st.integers(0, 4)) == 0:
            value = "*" + draw(st.sampled_from(anchors))
        elif anchors and draw(st.integers(0, 9)) == 0:
            value = "[" + ", ".join(["*" + anchors[-1]] * draw(st.integers(2, 12))) + "]"
            value = f"&a{i} {value}"
            anchors.append(f"a{i}")
        else:
            value = draw(VALUES)
            if draw(st.integers(0, 3)) == 0:
                value = f"&a{i} {value}"
                anchors.append(f"a{i}")
        lines.append(f"{key}: {value}")
    return "\n".join(lines) + "\n"


def _plausible() -> st.SearchStrategy[str]:
    """Documents near a valid one: the fields with values of the right kind, some
    extreme, so the checks past the schema (limits, geometry, names) are reached."""
    sane = st.floats(0.01, 6.0).map(str)
    number = st.one_of(sane, sane, sane, st.floats(-10, 10).map(str),
                       st.sampled_from(NUMBERS),
                       st.floats(allow_nan=True, allow_infinity=True).map(str))
    vec = st.one_of(st.lists(sane, min_size=3, max_size=3),
                    st.lists(number, min_size=0, max_size=4)).map(
        lambda xs: "[" + ", ".join(xs) + "]")
    shape = st.one_of(
        vec.map(lambda v: f"!Box {{size: {v}}}"),
        number.map(lambda r: f"!Sphere {{radius: {r}}}"),
        st.tuples(number, number).map(lambda t: f"!Cylinder {{radius: {t[0]}, "
                                                f"length: {t[1]}}}"))
    obstacle = st.tuples(shape, vec, st.sampled_from(["", "name: a, ", "name: ../b, "])
                         ).map(lambda t: f"{{{t[2]}shape: {t[0]}, position: {t[1]}}}")
    fields = {
        "name": st.sampled_from(["t", "../x", "/abs", '"a\\0b"', '""', "ok_1"]),
        "goal": vec, "duration": number, "control_period": st.one_of(
            st.sampled_from(["0.01", "0.05", "1e-3"]), number),
        "seed": st.one_of(st.integers(0, 2**40).map(str), number),
        "method": st.sampled_from(["paper", "default", "other"]),
        "room": st.one_of(st.just("[5, 5]"), vec).map(lambda v: f"{{size: {v}}}"),
        "start": st.tuples(number, number).map(
            lambda t: f"{{base_x: {t[0]}, base_y: {t[1]}}}"),
        "obstacles": st.lists(obstacle, max_size=4).map(lambda xs: "[" + ", ".join(xs)
                                                        + "]"),
        "stop": number.map(lambda n: f"{{goal_tolerance: {n}}}"),
        "pilot": st.sampled_from(["{enabled: false}", "{patience: 0}", "{}"]),
    }
    return st.fixed_dictionaries({}, optional=fields).map(
        lambda d: "".join(f"{k}: {v}\n" for k, v in d.items()))


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@pytest.fixture(scope="module")
def memory():
    scenario_from_text("duration: 1.0\n")  # imports and the robot model, once
    before = _rss_mb()
    yield
    assert _rss_mb() - before < 400, "the loader's peak memory grew past 400 MB"


@settings(max_examples=500, deadline=2000, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(text=st.one_of(documents(), _plausible()))
def test_any_document_is_a_scenario_or_one_error_line(text, memory):
    try:
        scenario = scenario_from_text(text, "fuzz.yaml")
    except ScenarioError as e:
        message = str(e)
        assert message.startswith("fuzz.yaml") and "\n" not in message, message
        assert len(message) < 1000, message
    else:
        assert isinstance(scenario, Scenario)
