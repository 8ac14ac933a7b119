"""Bad scenario input: one clear line naming the file, the field and the problem."""

import subprocess
import sys
import textwrap

import pytest

from mmdrake.sim.config import AvoidObstaclesConfig, ScenarioError
from mmdrake.sim.loading import load_scenario
from mmdrake.tools.cli import main

GOOD = """\
name: t
start: {base_x: 0.8, base_y: 4.2}
goal: [4.2, 0.8, 0.5]
duration: 2.0
"""

CASES = {
    "unknown_key": (GOOD + "gaol: [1, 2, 3]\n", "gaol", "unknown field"),
    "wrong_type": (GOOD.replace("duration: 2.0", "duration: soon"), "duration",
                   "expected a number"),
    "negative_size": (GOOD + "obstacles:\n  - {name: a, shape: !Sphere {radius: -0.2},"
                      " position: [2, 2, 0.5]}\n", "obstacles[0].shape.radius",
                      "must be positive"),
    "nan": (GOOD.replace("[4.2, 0.8, 0.5]", "[4.2, .nan, 0.5]"), "goal[1]", "finite"),
    "bad_tag": (GOOD + "obstacles:\n  - {name: a, shape: !Sphear {radius: 0.2}}\n",
                "obstacles[0].shape", "unknown type"),
    "start_in_collision": (GOOD + "obstacles:\n  - {name: crate, shape: !Box {size: [0.5,"
                           " 0.5, 0.5]}, position: [1.0, 4.2, 0.25]}\n", "start",
                           "touches obstacle 'crate'"),
    "start_outside_limits": (GOOD.replace("base_y: 4.2}", "base_y: 4.2, elbow: 2.5}"),
                             "start.elbow", "outside the joint limits"),
    "unreachable_goal": (GOOD.replace("[4.2, 0.8, 0.5]", "[4.2, 0.8, 1.8]"), "goal",
                         "out of reach"),
    "zero_damping": (GOOD + "controller: {damping: {drive: {values: [0.0]}}}\n",
                     "controller.damping.drive", "positive"),
    "negative_damping": (GOOD + "controller: {damping: {elbow: {distances: [0.5, 1.0],"
                         " values: [1.0, -2.0]}}}\n", "controller.damping.elbow",
                         "positive"),
    "zero_threshold": (GOOD + "controller: {avoid_obstacles: {influence: 0.0}}\n",
                       "controller.avoid_obstacles.influence", "positive"),
    "bad_sense": (GOOD + "extensions: {circulation_sense: left}\n",
                  "extensions.circulation_sense", "unknown sense 'left'"),
    "goal_in_obstacle": (GOOD + "obstacles:\n  - {name: bin, shape: !Box {size: [0.6, 0.6,"
                         " 1.0]}, position: [4.2, 0.8, 0.5]}\n", "goal",
                         "inside obstacle 'bin'"),
    "not_yaml": ("goal: [1, 2\n", "line", "not valid YAML"),
    "threshold_inside_damper": (GOOD + "controller: {avoid_obstacles: {influence: 0.01,"
                                " margin: 0.0}}\n", "controller.avoid_obstacles.influence",
                                "more than the velocity damper's 0.01 m"),
    "bad_method": (GOOD + "method: published\n", "method", "unknown method 'published'"),
    "negative_extension": (GOOD + "extensions: {velocity_damper: -1.0}\n",
                           "extensions.velocity_damper", "must be zero or more"),
    "sliding_without_force_steering": (GOOD + "extensions: {force_steering: 0.0}\n",
                                       "extensions.sliding", "needs force_steering > 0"),
    "moved_field": (GOOD + "controller: {pilot: {patience: 2.0}}\n", "controller.pilot",
                    "unknown field"),
    "pilot_patience": (GOOD + "pilot: {patience: 0.0}\n", "pilot.patience",
                       "must be positive"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_gives_one_clear_line(case, tmp_path, capsys, monkeypatch):
    text, field, problem = CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and field in err and problem in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_missing_file(tmp_path, capsys):
    code = main(["run", str(tmp_path / "nope.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and "nope.yaml" in err and "no such file" in err


def test_no_traceback_from_the_installed_command(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text(GOOD + "obstacels: []\n")
    proc = subprocess.run([sys.executable, "-m", "mmdrake.tools.cli", "run", str(path)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "did you mean 'obstacles'" in proc.stderr


def test_good_scenario_loads_with_defaults(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(textwrap.dedent(GOOD))
    s = load_scenario(path)
    assert s.name == "t" and s.duration == 2.0 and s.control_period == 0.01
    assert s.controller.avoid_obstacles.influence == AvoidObstaclesConfig().influence


def test_error_names_file_field_problem():
    e = ScenarioError("a.yaml", "goal", "is wrong")
    assert str(e) == "a.yaml: goal: is wrong"
