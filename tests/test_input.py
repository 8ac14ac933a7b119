"""Every bad input of issue 18: exit 2 and one line naming the file, the field, the
value and the limit; or, where the input is valid, a correct run.

The cases are a hostile new user's: tags where YAML puts none, numbers past a
float, alias bombs, rooms, periods and obstacle counts that would take hours or
gigabytes, names that leave `out/`, goals no base position reaches, duplicate keys.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmdrake.sim import limits, session
from mmdrake.sim.config import ScenarioError
from mmdrake.sim.loading import scenario_from_data, scenario_from_text
from mmdrake.tools import cli

ROOT = Path(__file__).resolve().parents[1]

GOOD = """\
name: t
start: {base_x: 0.8, base_y: 4.2}
goal: [4.2, 0.8, 0.5]
duration: 1.0
"""
NO_PILOT = "pilot: {enabled: false}\n"


def _obstacle(shape="!Sphere {radius: 0.2}", position="[2.0, 2.0, 1.5]", name=None):
    named = f"name: {name}, " if name else ""
    return f"  - {{{named}shape: {shape}, position: {position}}}\n"


def _laughs(levels=9) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]"
              for i in range(1, levels)]
    return "\n".join(lines) + f"\ndescription: *a{levels - 1}\n"


BIG = "9" * 400
CASES = {
    # tracebacks on main at a0f9d84
    "tag_on_scalar": (GOOD + "obstacles:\n" + _obstacle("!Sphere 0.3"),
                      "obstacles[0].shape", "!Sphere on a value"),
    "tag_on_list": (GOOD + "obstacles:\n" + _obstacle("!Box [0.3, 0.3, 1.2]"),
                    "obstacles[0].shape", "!Box on a list"),
    "duration_400_digits": (GOOD.replace("duration: 1.0", f"duration: {BIG}"),
                            "duration", "at most 1e+06"),
    "gain_400_digits": (GOOD + f"controller: {{move_to_goal: {{gain: {BIG}}}}}\n",
                        "controller.move_to_goal.gain", "at most 1e+06"),
    "avoid_past_memory": (GOOD + "controller: {avoid_past: {gain: 1.0, memory: "
                          "99999999999}}\n", "controller.avoid_past.memory",
                          "unknown field"),
    "room_100_km": (GOOD + "room: {size: [100000, 100000]}\n", "room.size[0]",
                    "at most 80 m"),
    # hangs and runaway memory
    "room_1000_by_5": (GOOD + "room: {size: [1000, 5]}\n", "room.size[0]", "at most 80 m"),
    "room_1000_by_5_no_pilot": (GOOD + NO_PILOT + "room: {size: [1000, 5]}\n",
                                "room.size[0]", "at most 200 m"),
    "billion_laughs": (GOOD + _laughs(), "", "more than 200000 values"),
    "recursive_alias": (GOOD + "description: &d [*d]\n", "line", "nested more than"),
    "period_1e-9": (GOOD + "control_period: 1.0e-9\n", "control_period",
                    "[0.0001, 0.1] s"),
    "period_1e-5": (GOOD + "control_period: 1.0e-5\n", "control_period",
                    "[0.0001, 0.1] s"),
    "too_many_steps": (GOOD.replace("duration: 1.0", "duration: 500") +
                       "control_period: 0.001\n", "duration", "at most 200000"),
    "duration_1e9": (GOOD.replace("duration: 1.0", "duration: 1.0e9"), "duration",
                     "at most 1000 s (limits.MAX_DURATION), got 1e+09"),
    "duration_1e9_plain": (GOOD.replace("duration: 1.0", "duration: 1e9"), "duration",
                           "at most 1000 s (limits.MAX_DURATION)"),
    "period_1e9": (GOOD + "control_period: 1e9\n", "control_period",
                   "[0.0001, 0.1] s (limits.MIN/MAX_CONTROL_PERIOD), got 1e+09"),
    "gain_1e9": (GOOD + "controller: {move_to_goal: {gain: 1e9}}\n",
                 "controller.move_to_goal.gain", "at most 1e+06 in magnitude"),
    "duration_5000": (GOOD.replace("duration: 1.0", "duration: 5000"), "duration",
                      "at most 1000 s (limits.MAX_DURATION), got 5000"),
    "influence_100_m": (GOOD + "controller: {avoid_obstacles: {influence: 100.0}}\n",
                        "controller.avoid_obstacles.influence", "at most 2 m"),
    "10000_obstacles": (GOOD + "obstacles:\n" + _obstacle() * 10000, "obstacles",
                        "10000 obstacles; at most 1000"),
    # accepted and run wrongly
    "name_up": (GOOD.replace("name: t", "name: ../x"), "name", "plain file name"),
    "name_absolute": (GOOD.replace("name: t", "name: /abs/path"), "name",
                      "plain file name"),
    "name_nul": (GOOD.replace("name: t", 'name: "a\\0b"'), "name", "printable"),
    "name_blank": (GOOD.replace("name: t", 'name: "  "'), "name", "is empty"),
    "goal_too_low": (GOOD.replace("[4.2, 0.8, 0.5]", "[4.2, 0.8, 0.40]"), "goal",
                     "below 0.445 m"),
    "goal_past_base_range": (GOOD.replace("[4.2, 0.8, 0.5]", "[150, 2.5, 0.6]")
                             + NO_PILOT + "room: {size: [200, 5]}\n", "goal",
                             "out of reach from every base position"),
    "goal_by_the_wall_high": (GOOD.replace("[4.2, 0.8, 0.5]", "[4.2, 0.05, 1.5]"),
                              "goal", "out of reach from every base position"),
    "goal_outside_room": (GOOD.replace("[4.2, 0.8, 0.5]", "[5.5, 0.8, 0.5]"), "goal",
                          "outside the room"),
    "goal_negative": (GOOD.replace("[4.2, 0.8, 0.5]", "[-1.0, 0.8, 0.5]"), "goal",
                      "outside the room"),
    "start_negative": (GOOD.replace("base_x: 0.8", "base_x: -3.0"), "start",
                       "does not fit inside the room"),
    "obstacle_outside_room": (GOOD + "obstacles:\n" + _obstacle(position="[-3, 2, 1.5]"),
                              "obstacles[0].position", "outside the room"),
    "duplicate_key": (GOOD + "goal: [3.0, 1.0, 0.6]\n", "line 5",
                      "duplicate key 'goal' (first at line 3)"),
    "tolerance_1e-300": (GOOD + "stop: {goal_tolerance: 1.0e-300}\n",
                         "stop.goal_tolerance", "at least 0.0001 m"),
    # misleading one-liners
    "empty_file": ("", "", "the file is empty"),
    "comments_only": ("# nothing here\n", "", "the file is empty"),
    "tagged_duration": (GOOD.replace("duration: 1.0", "duration: !Seconds 3.0"),
                        "duration", "!Seconds on a value"),
    "tag_on_a_section": (GOOD + "stop: !Stop {stuck_time: 2.0}\n", "stop",
                         "only an obstacle's shape takes one"),
    "unnamed_second_obstacle": (GOOD + "obstacles:\n" + _obstacle(name="obstacle_1")
                                + _obstacle(position="[3.0, 3.0, 1.5]"),
                                "obstacles[1].name", "its default 'obstacle_1' is the "
                                "name of obstacles[0]"),
    "named_twice": (GOOD + "obstacles:\n" + _obstacle(name="crate")
                    + _obstacle(name="crate", position="[3.0, 3.0, 1.5]"),
                    "obstacles[1].name", "'crate' is used twice (obstacles[0] and"),
    "nul_byte": (GOOD.replace("name: t", "name: t\0"), "line 1", "character #x0000"),
    "yaml_1_1_yes": (GOOD + "extensions: {sliding: yes}\n", "extensions.sliding",
                     "expected true or false, got 'yes'"),
    "huge_seed": (GOOD + f"seed: {BIG}\n", "seed", "at most 4294967295"),
    "deep_nesting": (GOOD + "description: " + "[" * 100 + "]" * 100 + "\n", "",
                     "nested"),
    "long_string": (GOOD + "description: " + "x" * 20000 + "\n", "line 5",
                    "at most 10000"),
    "bad_timestamp": (GOOD + "description: !!timestamp soon\n", "line 5",
                      "cannot read !!timestamp 'soon'"),
    "bad_float": (GOOD.replace("duration: 1.0", "duration: !!float soon"), "line 4",
                  "cannot read !!float 'soon'"),
    "two_documents": (GOOD + "---\n" + GOOD, "line 5", "not valid YAML"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_input_exit_2_and_one_line(case, tmp_path, capsys, monkeypatch):
    text, field, problem = CASES[case]
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "s.yaml"
    path.write_text(text)
    # Rejected before any work: the diagram is never built.
    monkeypatch.setattr(session, "build_diagram", _never_built)
    rc = cli.main(["run", str(path), "--no-html", "--no-figures", "--no-svg", "-q"])
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    head = f"mmdrake: error: {path}: {field}" if field else f"mmdrake: error: {path}: "
    assert lines[0].startswith(head), err
    assert problem in lines[0], err
    assert len(lines[0]) < 400, err
    assert not (tmp_path / "out").exists()


def _never_built(*args, **kwargs):
    raise AssertionError("the diagram was built for a bad input")


def test_a_big_file_is_refused_before_it_is_read(tmp_path, capsys):
    path = tmp_path / "big.yaml"
    path.write_text(GOOD + "description: " + "x" * limits.MAX_FILE_BYTES + "\n")
    assert cli.main(["run", str(path)]) == 2
    assert "(limits.MAX_FILE_BYTES)" in capsys.readouterr().err


def test_not_utf8(tmp_path, capsys):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(GOOD.encode() + b"description: caf\xe9\n")
    assert cli.main(["run", str(path)]) == 2
    assert capsys.readouterr().err == f"mmdrake: error: {path}: line 5: not UTF-8 text\n"


@pytest.mark.parametrize("args, message", [
    (["--goal", "4.2", "0.8", "0.3"], "--goal 4.2 0.8 0.3: z = 0.3 m is below 0.445 m"),
    (["--goal", "9", "0.8", "0.5"], "--goal 9 0.8 0.5: (9, 0.8) is outside the room"),
    (["--duration", "1e9"], "--duration 1e+09: must be positive and at most 1000 s "
                            "(limits.MAX_DURATION), got 1e+09"),
    (["--duration", "5000"], "--duration 5000: must be positive and at most 1000 s"),
    (["--seed", BIG], "--seed 9999"),
])
def test_overrides_go_through_the_same_checks(args, message, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD)
    assert cli.main(["run", str(path), "--no-html", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mmdrake: error: {message}") and err.count("\n") == 1, err
    assert len(err) < 200


@pytest.mark.parametrize("args, message", [
    (["--variant", "x={controller: {gain: 1}}"], "--variant x: controller.gain: unknown"),
    (["--variant", "x={a: 1, a: 2}"], "--variant x: line 1: duplicate key 'a'"),
    (["--variant", "x={duration: !Seconds 3}"], "--variant x: duration: a tag"),
    (["--variant", "x=" + _laughs()], "--variant x: more than"),
    (["--write-scene", "a", "1", "p.yaml"], "--write-scene SEED K PATH: expected an "
                                            "integer"),
    (["--write-scene", "1", "99", "p.yaml"], "--write-scene SEED K PATH: obstacle count"),
    (["--write-scene", "1", "1", "/proc/no/p.yaml"], "--write-scene SEED K PATH: cannot "
                                                     "write /proc/no/p.yaml"),
    (["--variant", "x=/no/such.yaml"], "--variant x: no such file /no/such.yaml"),
    (["--only", "step", "--out", "/proc/no/such"], "--out /proc/no/such: cannot write"),
])
def test_bench_errors_name_the_option(args, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["bench", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mmdrake bench: error: {message}") and err.count("\n") == 1, err


@pytest.mark.parametrize("args, head", [
    (["run", "--goal", "3", "1"], "mmdrake run: error: argument --goal: expected 3"),
    (["run", "--goal", "nan", "1", "0.6"], "mmdrake run: error: argument --goal: must "
                                           "be a finite number, got 'nan'"),
    (["run", "--goal", "1e400", "1", "0.6"], "mmdrake run: error: argument --goal: "
                                             "must be a finite number, got '1e400'"),
    (["run", "--duration", "abc"], "mmdrake run: error: argument --duration: expected "
                                   "a number, got 'abc'"),
    (["run", "--poses", "two"], "mmdrake run: error: argument --poses: invalid int"),
    (["bench", "--scenes", "-1"], "mmdrake bench: error: argument --scenes: must be at "
                                  "least 1, got -1"),
    (["bench", "--k", "-3"], "mmdrake bench: error: argument --k: must be at least 0"),
    (["bench", "--workers", "abc"], "mmdrake bench: error: argument --workers: "
                                    "expected an integer, got 'abc'"),
    (["bench", "--families", "nosuch"], "mmdrake bench: error: argument --families: "
                                        "invalid choice: 'nosuch'"),
    (["symbolic", "--what", "nosuch"], "mmdrake symbolic: error: argument --what: "
                                       "invalid choice: 'nosuch'"),
    (["nosuch"], "mmdrake: error: argument COMMAND: invalid choice: 'nosuch'"),
    ([], "mmdrake: error: the following arguments are required: COMMAND"),
], ids=["goal_two_values", "goal_nan", "goal_1e400", "duration_abc", "poses_two",
        "bench_scenes", "bench_k", "bench_workers", "bench_families", "symbolic_what",
        "no_such_command", "no_command"])
def test_a_bad_option_is_one_line(args, head, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        cli.main(args)
    err = capsys.readouterr().err
    assert e.value.code == 2, err
    assert err.startswith(head) and err.count("\n") == 1, err
    assert "--help" in err and "usage:" not in err
    assert list(tmp_path.iterdir()) == []


def test_symbolic_out_a_folder_names_the_folder(tmp_path, capsys):
    assert cli.main(["symbolic", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"mmdrake: error: mmdrake symbolic: --out: {tmp_path} is a folder; "
                   "name a file\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("out, problem", [
    ("/dev/null/x.c", "cannot write /dev/null/x.c: /dev/null is not a folder"),
    ("/proc/no/such/x.c", "cannot write /proc/no/such/x.c: No such file"),
], ids=["under-a-device", "under-proc"])
def test_symbolic_out_that_cannot_be_written_names_it(out, problem, capsys):
    assert cli.main(["symbolic", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mmdrake: error: mmdrake symbolic: --out: {problem}"), err
    assert err.count("\n") == 1, err


# ---------------------------------------------------------------- valid input

def test_yaml_1_2_numbers_are_numbers():
    s = scenario_from_text(GOOD.replace("duration: 1.0", "duration: 3e0")
                           + "controller: {move_to_goal: {gain: 1E0}}\nseed: 0755\n")
    assert s.duration == 3.0 and s.controller.move_to_goal.gain == 1.0 and s.seed == 755


def test_yaml_1_2_exponent_runs(tmp_path, capsys):
    path = tmp_path / "e.yaml"
    path.write_text(GOOD.replace("duration: 1.0", "duration: 5e-1"))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--no-html",
                     "--no-figures", "--no-svg"]) == 0
    assert "timeout at 0.50 s" in capsys.readouterr().out


def test_python_data_is_checked_like_a_file():
    data = {"goal": (4.2, np.float64(0.8), 0.5), "duration": 1}
    assert scenario_from_data(data).goal == [4.2, 0.8, 0.5]
    loop: dict = {}
    loop["description"] = [loop]
    with pytest.raises(ScenarioError, match="nested more than"):
        scenario_from_data(loop)
    shared = ["lol"] * 10
    for _ in range(8):
        shared = [shared] * 10
    with pytest.raises(ScenarioError, match="more than 200000 values"):
        scenario_from_data({"description": shared})
    with pytest.raises(ScenarioError, match="expected a mapping"):
        scenario_from_data(None)


def test_the_bench_still_counts_goals_it_cannot_reach():
    from mmdrake.tools import scenes

    low = next(seed for seed in range(200)
               if scenes.scene_data(seed, 0)["goal"][2] < 0.445)
    assert scenes.make_scene(low, 0).goal[2] < 0.445
    with pytest.raises(ScenarioError, match="below 0.445 m"):
        scenario_from_data(scenes.scene_data(low, 0))


def test_a_big_room_runs_without_the_pilot():
    from mmdrake.sim.session import run_scenario

    s = scenario_from_text(GOOD + NO_PILOT + "room: {size: [200, 5]}\n")
    assert run_scenario(s).report["simulated_time"] == pytest.approx(1.0, abs=0.02)


def test_the_most_obstacles_load_and_run():
    """MAX_OBSTACLES in a 3 s scene run to its end (their cost: `mmdrake bench`)."""
    from mmdrake.sim.session import run_scenario

    side = int(np.ceil(np.sqrt(limits.MAX_OBSTACLES)))
    text = GOOD.replace("duration: 1.0", "duration: 3.0") + "obstacles:\n" + "".join(
        _obstacle("!Sphere {radius: 0.01}",
                  f"[{1 + 3 * (k % side) / side:.3f}, {2 + (k // side) / side:.3f}, 2.0]")
        for k in range(limits.MAX_OBSTACLES))
    report = run_scenario(scenario_from_text(text)).report
    assert report["simulated_time"] == pytest.approx(3.0, abs=0.02)


_SVG = """
import hashlib
from mmdrake.outputs.figures import diagram_svg
from mmdrake.resources import find_scenario
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import load_scenario
for name in ("pilot_timed", "fig7_distance_damping"):
    svg = diagram_svg(build_diagram(load_scenario(find_scenario(name))))
    print(name, hashlib.sha256(svg.encode()).hexdigest())
"""


def test_diagram_svg_is_the_same_in_every_process():
    from mmdrake.outputs.figures import dot_available

    if not dot_available():
        pytest.skip("Graphviz 'dot' is not installed")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    runs = [subprocess.run([sys.executable, "-c", _SVG], capture_output=True, text=True,
                           check=True, env=env).stdout for _ in range(2)]
    assert runs[0] == runs[1] and runs[0].count("\n") == 2
