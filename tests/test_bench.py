"""The benchmark: serial, local-parallel and Dask suites agree; the CLI runs end to end.

Timings are printed by the benchmark, never asserted here.
"""

import json

import pytest

from mmdrake.tools.bench import cli as bench_cli
from mmdrake.tools.bench import suite, summary
from mmdrake.tools.bench.common import BenchError
from mmdrake.tools.bench.report import _envelope_section
from mmdrake.tools.bench.step_cost import step_cost
from mmdrake.tools.cli import main

SEEDS = range(3)
KS = (0, 1)
VARIANTS = {"default": {}, "short": {"duration": 1.0}}


@pytest.fixture(scope="module")
def serial():
    return suite.run_suite(SEEDS, KS, ("mixed", "floor"), VARIANTS, workers=1)


def test_suite_order_variants_and_k0_shared(serial):
    keys = [(o["variant"], o["family"], o["k"], o["seed"]) for o in serial]
    assert keys == [t.key() for t in suite.make_tasks(SEEDS, KS, ("mixed", "floor"),
                                                      VARIANTS)]
    by = {(o["variant"], o["family"], o["k"], o["seed"]): o for o in serial}
    for s in SEEDS:
        # K = 0 is run once and reported under each family, with its own name.
        a, b = by["default", "mixed", 0, s], by["default", "floor", 0, s]
        assert {**a, "family": "", "scene": ""} == {**b, "family": "", "scene": ""}
        assert b["scene"] == f"scene_floor_s{s}_k0"
        assert a["status"] == "reached" and a["ratio"] > 1.0
        # Every control step was timed (the timings are reported, never asserted).
        assert 0 < a["step_median_s"] <= a["step_p99_s"] <= a["step_max_s"]
        assert a["rtf"] > 0 and a["steps_over_period"] >= 0
        # The variant's override applies: a 1 s run cannot reach a goal 2-5 m away.
        short = by["short", "mixed", 1, s]
        assert short["status"] == "timeout" and short["simulated_s"] <= 1.0 + 1e-9


def test_parallel_runs_match_serial_scene_for_scene(serial):
    parallel = suite.run_suite(SEEDS, KS, ("mixed", "floor"), VARIANTS, workers=2)
    assert suite.comparable(parallel) == suite.comparable(serial)


def test_dask_cluster_matches_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        out = suite.run_suite(SEEDS, KS, ("mixed", "floor"), VARIANTS,
                              scheduler=cluster.scheduler_address)
    assert suite.comparable(out) == suite.comparable(serial)


def test_classify_and_summarize():
    assert suite.classify("reached", False) is None
    assert suite.classify("stuck", True) == "stuck"
    assert suite.classify("stuck", False) == "unreachable"
    assert suite.classify("timeout", True) == "timeout"

    def run(status, reachable=True, clearance=0.2, ratio=None, self_clearance=0.05):
        return {"variant": "v", "family": "mixed", "k": 3, "status": status,
                "reachable": reachable, "self_contact": self_clearance < 0,
                "min_self_clearance": self_clearance,
                "failure": suite.classify(status, reachable), "collided": clearance < 0,
                "ratio": ratio, "min_clearance": clearance, "wall_time": 0.1}

    rows = summary.summarize([run("reached", ratio=2.0, self_clearance=-0.002),
                              run("reached", ratio=4.0, clearance=-0.01),
                              run("stuck"), run("timeout"),
                              run("stuck", reachable=False)])
    (r,) = rows
    assert (r["scenes"], r["reached"], r["collisions"], r["stuck"], r["timeout"],
            r["unreachable"]) == (5, 2, 1, 1, 1, 1)
    assert r["reach_rate"] == 0.4 and r["median_time_ratio"] == 3.0
    assert r["reachable_scenes"] == 4 and r["reach_rate_reachable"] == 0.5
    assert r["min_clearance"] == -0.01
    assert r["self_contacts"] == 1 and r["min_self_clearance"] == -0.002
    assert r["success"] == 0  # both reached runs touched something


def test_envelope_takes_the_fastest_variant_per_scene():
    def run(variant, seed, status="reached", ratio=None, reachable=True, k=3):
        return {"variant": variant, "family": "floor", "k": k, "seed": seed,
                "status": status, "ratio": ratio, "reachable": reachable}

    outcomes = [run("a", 0, ratio=1.5), run("b", 0, ratio=1.2),
                run("a", 1, ratio=2.0), run("b", 1, status="stuck"),
                run("a", 2, status="timeout"), run("b", 2, status="stuck"),
                run("a", 3, ratio=1.0, reachable=False), run("b", 3, ratio=1.0,
                                                             reachable=False),
                run("a", 4, ratio=3.0), run("b", 4, ratio=3.0)]
    (row,) = summary.envelope(outcomes)
    # Scene 3 is unreachable and left out; scene 2 is reached by neither.
    assert (row["reachable_scenes"], row["reached"]) == (4, 3)
    assert row["median_time_ratio"] == 2.0  # of 1.2, 2.0 and 3.0
    assert row["fastest"] == {"a": 2, "b": 1}  # the tie on scene 4 goes to a
    assert summary.envelope([o for o in outcomes if o["variant"] == "a"]) == []
    assert "| floor | 3 | 4 | 3 | 2.00 | a 2, b 1 |" in _envelope_section([row])


def test_bench_quick_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    print(printed)  # the numbers, for the CI log
    report = json.loads((out / "report.json").read_text())
    assert (out / "REPORT.md").read_text().startswith("# mmdrake benchmark report")
    assert (out / "step_cost.png").stat().st_size > 0
    assert report["machine"]["versions"]["drake"] and report["machine"]["date"]
    steps = {r["obstacles"]: r for r in report["step_cost"]}
    assert sorted(steps) == [0, 1, 10, 100]
    # Obstacles out of the influence radius never show up in the query.
    assert steps[0]["pairs_in_range"] == 0
    assert steps[1]["pairs_in_range"] >= 1
    assert steps[1]["pairs_in_range"] == steps[10]["pairs_in_range"] \
        == steps[100]["pairs_in_range"]
    assert len(report["sim_speed"]) == 4
    assert all(r["status"] == "reached" for r in report["sim_speed"])
    assert all(r["html_bytes"] > 1e6 for r in report["sim_speed"])
    rows = report["suite"]["summary"]
    assert [r["k"] for r in rows] == [0, 1, 3, 5]
    assert sum(r["scenes"] for r in rows) == len(report["suite"]["outcomes"]) == 16
    for o in report["suite"]["outcomes"]:
        assert (o["failure"] is None) == (o["status"] == "reached")
    assert {t["target"] for t in report["targets"]} and "target:" in printed


def test_the_report_goes_to_out_bench_by_default(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--only", "suite", "--scenes", "1", "--k", "0",
                 "--workers", "1"]) == 0
    assert "out/bench/REPORT.md" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "out" / "bench").iterdir()) == [
        "REPORT.md", "report.json"]


def test_write_scene_cli(tmp_path, capsys):
    path = tmp_path / "scene.yaml"
    assert main(["bench", "--write-scene", "5", "3", str(path), "--families", "spheres"]) \
        == 0
    assert "scene_spheres_s5_k3" in capsys.readouterr().out
    assert "!Sphere" in path.read_text()


@pytest.mark.parametrize("argv, message", [
    (["--write-scene", "x", "1", "p.yaml"], "expected an integer"),
    (["--write-scene", "1", "60", "p.yaml"], "obstacle count K"),
    (["--only", "suite", "--variant", "nameonly"], "--variant needs NAME="),
    (["--only", "suite", "--variant", "v=[1, 2]"], "must be a mapping"),
    (["--only", "suite", "--variant", "v={controller: {gian: 1}}"], "controller.gian"),
    (["--only", "suite", "--k", "51"], "at most 50"),
    (["--only", "suite", "--out", "/proc/no/such"], "cannot write the report"),
])
def test_bad_input_one_line_error(argv, message, capsys, tmp_path):
    code = main(["bench", "--out", str(tmp_path / "out"), *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [["--scenes", "0"], ["--workers", "-1"], ["--k", "a"]])
def test_bad_numbers_rejected_by_the_parser(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(["bench", *argv])
    assert e.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("out", [None, "given/bench"], ids=["default-out", "given-out"])
def test_unreachable_scheduler_is_one_line_and_makes_no_folder(out, capsys, tmp_path,
                                                                monkeypatch):
    monkeypatch.setattr(suite, "CONNECT_TIMEOUT", "1s")
    monkeypatch.chdir(tmp_path)
    code = main(["bench", "--only", "suite", "--scenes", "1", "--k", "0",
                 "--scheduler", "tcp://127.0.0.1:9", *(["--out", out] if out else [])])
    err = capsys.readouterr().err
    assert code == 2 and "cannot connect to the Dask scheduler" in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # neither out/bench/ nor given/bench/


def test_a_crashed_run_is_one_bench_error():
    import concurrent.futures as cf

    future = cf.Future()
    future.set_exception(MemoryError("worker ran out of memory\nsecond line"))
    task = suite.SceneTask(4, 3, "floor", "paper")
    with pytest.raises(BenchError, match=r"scene_floor_s4_k3 \(paper\) failed on "
                       r"here: MemoryError: worker ran out of memory$"):
        suite._result(future, task, "here")


def test_step_cost_runs_each_variant_on_the_same_layout():
    # A 10 cm influence radius leaves the near obstacle (12 cm from the base) out of
    # range: the query returns nothing and the step applies no repulsion.
    rows = step_cost((1,), rounds=1, batch=5, variants={
        "default": {}, "short": {"controller": {"avoid_obstacles": {"influence": 0.1,
                                                                    "margin": 0.02}}}})
    by = {r["variant"]: r for r in rows}
    assert by["default"]["pairs_in_range"] >= 1 and by["short"]["pairs_in_range"] == 0
    assert by["default"]["wrenches"] > by["short"]["wrenches"]
    assert all(r["samples"] == 5 and r["step_median_s"] > 0 for r in rows)


def test_time_breakdown_adds_up_to_the_time_ratio(serial):
    """T / T_lb = path ratio + the speed lost at each MoveRobot stage, for every
    reached run; each term is a loss (not negative), and a run that crosses the
    room drives most of the way at top speed."""
    reached = [o for o in serial if o["status"] == "reached" and o["breakdown"]]
    assert len(reached) >= 6
    for o in reached:
        terms = [o["breakdown"][key] for key, _ in suite.BREAKDOWN]
        assert min(terms) >= 0.0
        assert o["path_ratio"] + sum(terms) == pytest.approx(o["ratio"], rel=1e-3)
    # With no obstacle, the base drives at top speed most of the way (the pilot's
    # timed motion may first turn the wheels in place: up to 1.2 s without driving).
    assert min(o["path_ratio"] / o["ratio"] for o in reached if o["k"] == 0) > 0.7
    row = summary.summarize(reached)[0]["breakdown"]
    assert row["path"] + sum(row[key] for key, _ in suite.BREAKDOWN) == pytest.approx(
        row["ratio"], rel=1e-3)


def test_time_breakdown_terms_are_the_run_reports_stages():
    from mmdrake.sim.session import SPEED_STAGES

    assert tuple(key for key, _ in suite.BREAKDOWN) == SPEED_STAGES


def test_time_breakdown_needs_a_time_to_goal():
    split = {"top_speed": 1.0, "force": 0.1, "wheels": 0.2, "limits": 0.0, "damper": 0.3}
    assert suite.time_breakdown({"time_to_goal": None, "drive_time_split_s": split},
                                1.0) is None
    assert suite.time_breakdown({"time_to_goal": 1.6, "drive_time_split_s": split},
                                0.0) is None
    assert suite.time_breakdown({"time_to_goal": 1.6, "drive_time_split_s": split},
                                2.0) == {"force": 0.05, "wheels": 0.1, "limits": 0.0,
                                         "damper": 0.15}


def test_a_long_inline_variant_is_yaml_not_a_file_name():
    """Inline overrides longer than a file name may be (255 bytes) still parse."""
    gains = ", ".join(f"{j}: {{values: [0.3]}}" for j in (
        "steer", "drive", "waist", "shoulder", "elbow", "wrist_tilt", "wrist_twist"))
    text = (f"long={{controller: {{avoid_obstacles: {{gain: 0.5, influence: 0.35, "
            f"margin: 0.05}}, damping: {{{gains}}}}}}}")
    assert len(text.partition("=")[2]) > 255
    name, overrides = bench_cli._parse_variant(text)
    assert name == "long"
    assert overrides["controller"]["avoid_obstacles"]["influence"] == 0.35
    assert overrides["controller"]["damping"]["elbow"] == {"values": [0.3]}


def test_k0_scenes_are_shared_only_by_families_without_fixed_structure():
    from mmdrake.tools.bench.suite import _dedupe, make_tasks

    tasks = make_tasks([0, 1], [0, 1], ("mixed", "shelf", "clutter", "doorway"),
                       {"default": {}})
    kept = _dedupe(tasks)
    k0 = sorted((t.family, t.seed) for t in kept if t.k == 0)
    assert k0 == [("doorway", 0), ("doorway", 1), ("mixed", 0), ("mixed", 1),
                  ("shelf", 0), ("shelf", 1)]
    assert sum(t.k == 1 for t in kept) == 8
