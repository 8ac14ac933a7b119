"""The examples: the paper's runs built in Python, and a user-written schema."""

from __future__ import annotations

import dataclasses
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmdrake.core.pseudo_wrench import PseudoWrenches
from mmdrake.core.robot import BASE_RADIUS
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def paper_examples():
    return _load("paper_runs")


@pytest.fixture(scope="module")
def custom_schema():
    return _load("custom_schema")


def _differences(a, b, path=""):
    """Field paths where two dataclass trees differ."""
    if dataclasses.is_dataclass(a) and type(a) is type(b):
        out = []
        for f in dataclasses.fields(a):
            out += _differences(getattr(a, f.name), getattr(b, f.name),
                                f"{path}.{f.name}" if path else f.name)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


@pytest.mark.parametrize("key", ["fig4", "fig5", "fig6", "fig7"])
def test_python_scenarios_equal_the_scenario_files(paper_examples, key):
    (path,) = (ROOT / "scenarios").glob(f"{key}_*.yaml")
    built_in_python = paper_examples.RUNS[key]()
    from_file = load_scenario(path)
    assert _differences(built_in_python, from_file) == [], \
        f"examples/paper_runs.py and {path.name} differ: update one to match the other"


def test_paper_run_writes_figures(paper_examples, tmp_path):
    s = paper_examples.fig5_one_obstacle()
    s.duration = 2.0
    result, folder = paper_examples.run(s, tmp_path)
    assert result.report["simulated_time"] == pytest.approx(2.0, abs=0.02)
    names = {p.name for p in folder.iterdir()}
    assert {"report.json", "top_view.png", "front_view.png", "damping.png",
            "time_plots.png"} <= names


def test_custom_schema_is_a_leaf_system_with_a_wrench_output(custom_schema):
    s = custom_schema.along_the_wall()
    built = build_diagram(s, extra_schemas=[custom_schema.avoid_walls])
    (schema,) = [x for x in built.schemas if isinstance(x, custom_schema.AvoidWalls)]
    assert schema.get_name() == "avoid_walls"
    # Its output feeds one of MoveRobot's wrenches_k inputs, next to the paper's.
    feeds = [built.move_robot.get_input_port(int(i)).get_name()
             for (dst, i), (src, _) in built.diagram.connection_map().items()
             if dst is built.move_robot and src is schema]
    assert len(feeds) == 1 and feeds[0].startswith("wrenches_")
    # At the start the base is 0.207 m from the top wall and 0.357 m from the left
    # one (both within 0.4 m): pushed down and right, linearly in the gap.
    context = built.diagram.CreateDefaultContext()
    wrenches = schema.GetOutputPort("wrenches").Eval(
        schema.GetMyContextFromRoot(context))
    assert isinstance(wrenches, PseudoWrenches) and len(wrenches) == 1
    (w,) = list(wrenches)
    assert w.body == built.robot.base_body and w.source == "walls"
    gain, influence = 2.0, 0.4
    top_gap = 5.0 - s.start.base_y - BASE_RADIUS
    left_gap = s.start.base_x - BASE_RADIUS
    assert w.force == pytest.approx([gain * (influence - left_gap) / influence,
                                     -gain * (influence - top_gap) / influence, 0.0])


def test_custom_schema_keeps_the_base_off_the_wall(custom_schema):
    s = custom_schema.along_the_wall()
    without = custom_schema.run(s, with_schema=False)
    with_it = custom_schema.run(s, with_schema=True)
    gap_without = custom_schema.min_wall_gap(without)
    gap_with = custom_schema.min_wall_gap(with_it)
    # Nothing else knows about the wall: without the schema the base drives into it.
    assert gap_without < 0.0
    assert gap_with > 0.15
    assert with_it.status == "reached"
    # The schema changed the path, not just the numbers.
    qa, qb = without.trajectory["q"], with_it.trajectory["q"]
    n = min(len(qa), len(qb))
    assert np.max(np.abs(qa[:n] - qb[:n])) > 0.05


def test_examples_run_as_scripts(tmp_path):
    proc = subprocess.run([sys.executable, str(EXAMPLES / "custom_schema.py"),
                           "--out", str(tmp_path), "--duration", "1.5"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "with_avoid_walls" in proc.stdout
    assert (tmp_path / "along_the_wall_with_avoid_walls" / "top_view.png").is_file()
    bad = subprocess.run([sys.executable, str(EXAMPLES / "paper_runs.py"), "fig9"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "unknown run 'fig9'" in bad.stderr
