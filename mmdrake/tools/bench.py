"""Benchmarks: control-step cost beside Drake's floor, simulation speed, success suite.

- `step_cost`: one full control step (every schema, the damping and MoveRobot, as
  the simulator evaluates them for the integrator's update) with 0, 1, 10, 100
  obstacles, timed in one run, interleaved, beside the *floor*: the raw Drake calls
  the step cannot avoid (one pose update and signed-distance query with the same
  `max_distance`, one SetPositions, the tip pose and the same Jacobian calls).
- `sim_speed`: real-time factor of each paper scenario, without and with the HTML
  recording (`mmdrake.outputs.recording`).
- `run_suite`: seeded random scenes (`mmdrake.tools.scenes`) x obstacle counts K x scene
  families x controller variants (dicts of scenario overrides), serially, on every
  local core, or on a Dask cluster; the outcomes are the same scene for scene.
- `bench` runs all three and `write_report` writes REPORT.md, report.json and plots.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import datetime
import gc
import importlib.metadata
import math
import multiprocessing
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from mmdrake.core.robot import DRIVE_SPEED_LIMIT
from mmdrake.outputs.files import atomic_path, write_json, write_text
from mmdrake.sim.config import ScenarioError
from mmdrake.sim.session import SPEED_STAGES
from mmdrake.tools import scenes

DIAGRAMS = Path(__file__).resolve().parents[1] / "scenarios"
OBSTACLE_COUNTS = (0, 1, 10, 100)
DEFAULT_KS = (0, 1, 3, 5)
DEFAULT_FAMILIES = ("mixed",)
PATH_STRIDE = 25          # keep every 25th base position of a run for the plots
TIMING_KEYS = ("wall_time",)
CONNECT_TIMEOUT = "10s"   # to reach a Dask scheduler


class BenchError(Exception):
    """A bad benchmark request, reported as one line."""


# --------------------------------------------------------------------------- machine


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def machine_info() -> dict:
    """What ran the benchmark: CPU, cores, OS, versions, date and commit."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
            cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    try:
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
            text=True, cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip()
        if commit and dirty:
            commit += "+modified"
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu": cpu, "cores": os.cpu_count(), "load_average_1min": load,
        "platform": platform.platform(), "python": platform.python_version(),
        "versions": {n: _version(n) for n in ("mmdrake", "drake", "numpy", "dask",
                                              "distributed", "matplotlib")},
        "commit": commit,
    }


class _Progress:
    """One updating line on stderr when it is a terminal, nothing otherwise."""

    def __init__(self, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled

    def __call__(self, text: str):
        if self.enabled:
            sys.stderr.write(f"\r\033[K{text}")
            sys.stderr.flush()

    def done(self):
        if self.enabled:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


# ------------------------------------------------------------------ control-step cost


def _percentile(samples, q: float) -> float:
    return float(np.percentile(np.asarray(samples, dtype=float), q))


def step_scene(n: int, seed: int = 0) -> dict:
    """The step-cost layout: the robot in the middle of a 12 m room, one obstacle
    within the influence radius of its base (when n >= 1), the others scattered at
    least 1.5 m away (out of range, as most obstacles of a large scene are)."""
    rng = np.random.default_rng(seed)
    cx = cy = 6.0
    obstacles = []
    if n >= 1:
        obstacles.append({"name": "near", "shape": {"__tag__": "Cylinder", "radius": 0.15,
                                                    "length": 1.0},
                          "position": [cx + 0.343 + 0.15 + 0.12, cy + 0.1, 0.5]})
    kinds = ("Sphere", "Box", "Cylinder")
    while len(obstacles) < n:
        x, y = rng.uniform(0.5, 11.5, size=2)
        if math.hypot(x - cx, y - cy) < 1.5 or math.hypot(x - cx - 3, y - cy + 1) < 0.6:
            continue
        kind = kinds[len(obstacles) % 3]
        size = float(rng.uniform(0.1, 0.25))
        if kind == "Sphere":
            shape, z = {"__tag__": "Sphere", "radius": size}, float(rng.uniform(0.3, 1.3))
        elif kind == "Box":
            shape, z = {"__tag__": "Box", "size": [2 * size, 2 * size, 0.8]}, 0.4
        else:
            shape, z = {"__tag__": "Cylinder", "radius": size, "length": 0.8}, 0.4
        obstacles.append({"name": f"far_{len(obstacles)}", "shape": shape,
                          "position": [float(x), float(y), z]})
    return {"name": f"step_cost_{n}", "start": {"base_x": cx, "base_y": cy, "steer": 0.3,
                                                 **scenes.PAPER_ARM},
            "goal": [cx + 3.0, cy - 1.0, 0.6], "obstacles": obstacles,
            "room": {"size": [12.0, 12.0]}, "duration": 30.0, "control_period": 0.01}


def _jacobian_calls(built, context):
    """The (frame, points, angular?) Jacobian calls MoveRobot makes at this state."""
    from pydrake.multibody.tree import BodyIndex

    from mmdrake.core.pseudo_wrench import PseudoWrenches

    bundles = [s.GetOutputPort("wrenches").Eval(s.GetMyContextFromRoot(context))
               for s in built.schemas]
    w = PseudoWrenches.concatenate(bundles)
    calls = []
    for b in np.unique(w.body):
        mask = w.body == b
        frame = built.plant.get_body(BodyIndex(int(b))).body_frame()
        calls.append((frame, np.ascontiguousarray(w.p_BP[mask].T),
                      bool(w.torque[mask].any())))
    return calls, len(w)


def measure_step(n: int, *, rounds: int = 20, batch: int = 100,
                 overrides: dict | None = None) -> dict:
    """Median and 90th percentile of one control step and of its floor (s), n obstacles.

    Both are timed in the same process, in alternating batches; each iteration first
    moves the base by 1 um (outside the timed region) so that no cache is reused,
    as in a simulation where the positions change every period.
    """
    from pydrake.multibody.tree import JacobianWrtVariable
    from pydrake.systems.analysis import Simulator

    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.config import scenario_from_data

    s = scenario_from_data(scenes.deep_merge(step_scene(n), overrides or {}),
                           source=f"step_scene({n})")
    built = build_diagram(s)
    plant, robot = built.plant, built.robot
    influence = built.avoid.influence
    context = built.diagram.CreateDefaultContext()
    int_ctx = built.integrator.GetMyMutableContextFromRoot(context)
    mr_ctx = built.move_robot.GetMyContextFromRoot(context)
    sg_ctx = built.scene_graph.GetMyContextFromRoot(context)
    rates = built.move_robot.GetOutputPort("rates")
    query_port = built.scene_graph.get_query_output_port()
    q0 = built.start_positions()
    q1 = q0.copy()
    q1[robot.q_index["base_x"]] += 1e-6
    qs = (q0, q1)
    calls, n_wrenches = _jacobian_calls(built, context)
    in_range = sum(
        1 for p in query_port.Eval(sg_ctx).ComputeSignedDistancePairwiseClosestPoints(
            influence)
        if (p.id_A in built.obstacle_names) != (p.id_B in built.obstacle_names))
    plant_ctx = plant.CreateDefaultContext()
    kV = JacobianWrtVariable.kV
    world = plant.world_frame()
    tip = robot.tip_frame
    clock = time.perf_counter_ns

    def step(i):
        int_ctx.SetDiscreteState(qs[i & 1])
        t0 = clock()
        rates.Eval(mr_ctx)
        return clock() - t0

    def floor(i):
        q = qs[i & 1]
        int_ctx.SetDiscreteState(q)
        t0 = clock()
        query_port.Eval(sg_ctx).ComputeSignedDistancePairwiseClosestPoints(influence)
        plant.SetPositions(plant_ctx, q)
        tip.CalcPoseInWorld(plant_ctx)
        for frame, points, angular in calls:
            plant.CalcJacobianTranslationalVelocity(plant_ctx, kV, frame, points, world,
                                                    world)
            if angular:
                plant.CalcJacobianAngularVelocity(plant_ctx, kV, frame, world, world)
        return clock() - t0

    for i in range(50):  # warm up both paths
        step(i)
        floor(i)
    steps, floors = [], []
    for r in range(rounds):
        first, second = (step, floor) if r % 2 == 0 else (floor, step)
        a = [first(i) for i in range(batch)]
        b = [second(i) for i in range(batch)]
        steps += a if first is step else b
        floors += b if first is step else a

    # The whole simulator step (monitor, integrator and framework included).
    simulator = Simulator(built.diagram)
    built.monitor.reset()
    simulator.Initialize()
    h = s.control_period
    sim_steps = max(rounds * batch // 10, 50)
    t0 = time.perf_counter()
    simulator.AdvanceTo(sim_steps * h)
    sim_step = (time.perf_counter() - t0) / sim_steps
    ns = 1e-9
    step_med, floor_med = statistics.median(steps) * ns, statistics.median(floors) * ns
    return {
        "obstacles": n, "pairs_in_range": in_range, "wrenches": n_wrenches,
        "jacobian_bodies": len(calls), "samples": len(steps),
        "step_median_s": step_med, "step_p90_s": _percentile(steps, 90) * ns,
        "floor_median_s": floor_med, "floor_p90_s": _percentile(floors, 90) * ns,
        "ratio_median": step_med / floor_med if floor_med > 0 else None,
        "simulator_step_s": sim_step,
    }


def step_cost(counts=OBSTACLE_COUNTS, *, rounds: int = 20, batch: int = 100,
              variants: dict | None = None, progress=None) -> list[dict]:
    """`measure_step` for each controller variant and obstacle count."""
    variants = {"default": {}} if variants is None else variants
    out = []
    total = len(counts) * len(variants)
    for name, overrides in variants.items():
        for n in counts:
            if progress:
                progress(f"step cost: {name}, {n} obstacles ({len(out) + 1}/{total})")
            gc.collect()
            row = measure_step(n, rounds=rounds, batch=batch, overrides=overrides)
            out.append({"variant": name, **row})
    return out


# ------------------------------------------------------------------- simulation speed


def paper_scenarios() -> list[Path]:
    return sorted(DIAGRAMS.glob("fig*.yaml"))


def _simulate_once(path: Path, record: bool) -> dict:
    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.config import load_scenario
    from mmdrake.sim.session import simulate

    s = load_scenario(path)
    out = {"scenario": s.name, "recording": record}
    if not record:
        built = build_diagram(s, source=str(path))
        result = simulate(built)
        out.update(wall_s=result.report["wall_time"], total_s=result.report["wall_time"])
    else:
        from mmdrake.outputs import recording

        built = build_diagram(s, meshcat=recording.make_meshcat(), source=str(path))
        recorder = recording.Recorder(built)
        recorder.start()
        result = simulate(built)
        t0 = time.perf_counter()
        html = recorder.finish(result)
        with tempfile.TemporaryDirectory(prefix="mmdrake_bench_") as folder:
            path = recording.write_html(Path(folder) / "recording.html", html)
            size = path.stat().st_size
        export = time.perf_counter() - t0
        out.update(wall_s=result.report["wall_time"],
                   total_s=result.report["wall_time"] + export, html_bytes=size)
    out["status"] = result.status
    out["simulated_s"] = result.report["simulated_time"]
    out["steps"] = result.report["steps"]
    return out


def sim_speed(paths=None, *, repeats: int = 3, recording: bool = True,
              progress=None) -> list[dict]:
    """Real-time factor of each paper scenario (median of `repeats` runs each),
    without and (when `recording`) with the HTML recording."""
    paths = paper_scenarios() if paths is None else [Path(p) for p in paths]
    if recording:
        try:
            import mmdrake.outputs.recording  # noqa: F401
        except ImportError:  # an older tree: no HTML recording to time
            recording = False
    rows = []
    for i, path in enumerate(paths):
        if progress:
            progress(f"simulation speed: {path.stem} ({i + 1}/{len(paths)})")
        row = {"scenario": path.stem}
        for record in ((False, True) if recording else (False,)):
            runs = [_simulate_once(path, record) for _ in range(repeats)]
            wall = statistics.median(r["wall_s"] for r in runs)
            total = statistics.median(r["total_s"] for r in runs)
            sim = runs[0]["simulated_s"]
            key = "recording" if record else "plain"
            row.update({"status": runs[0]["status"], "simulated_s": sim,
                        "steps": runs[0]["steps"], f"{key}_wall_s": wall,
                        f"{key}_rtf": sim / wall if wall > 0 else None})
            if record:
                row["recording_total_s"] = total
                row["recording_rtf_with_export"] = sim / total if total > 0 else None
                row["html_bytes"] = runs[0]["html_bytes"]
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- success suite


@dataclasses.dataclass(frozen=True)
class SceneTask:
    """One run of the suite: a scene and the controller variant to run it with."""

    seed: int
    k: int
    family: str
    variant: str = "default"
    overrides: dict = dataclasses.field(default_factory=dict, compare=False, hash=False)

    def key(self) -> tuple:
        return (self.variant, self.family, self.k, self.seed)


def classify(status: str, reachable: bool) -> str | None:
    """The failure class of a run: None (reached), unreachable, stuck, timeout, error."""
    if status == "reached":
        return None
    if status == "error":
        return "error"
    if not reachable:
        return "unreachable"
    return "stuck" if status == "stuck" else "timeout"


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


# The time breakdown's terms: what each stage of MoveRobot's `drive_speeds` costs
# (the run report's `drive_time_split_s`, in the same order).
_BREAKDOWN_TEXT = {
    "force": "the base's summed pseudo-force asks for less than top speed (fields "
             "cancelling the goal's pull, the base waiting for the arm)",
    "wheels": "wheels off the force's line (turning, at most 75 deg/s)",
    "limits": "the speed limits (scaled with the arm's joint rates)",
    "damper": "the velocity damper",
}
BREAKDOWN = tuple((key, _BREAKDOWN_TEXT[key]) for key in SPEED_STAGES)


def time_breakdown(report: dict, lower: float) -> dict | None:
    """T / T_lb = path ratio + the speed lost at each of MoveRobot's stages: the
    run report's `drive_time_split_s` (the time until the goal, split) over T_lb.
    None without a time to goal or a bound."""
    if report["time_to_goal"] is None or not lower > 0:
        return None
    split = report["drive_time_split_s"]
    return {key: split[key] / lower for key, _ in BREAKDOWN}


def run_scene(task: SceneTask) -> dict:
    """Runs one scene and returns its outcome (plain data, JSON-ready).

    Never raises for a bad scene: the outcome's status is then "error".
    """
    from mmdrake.sim.session import run_scenario

    data = scenes.scene_data(task.seed, task.k, task.family)
    lower = scenes.time_lower_bound(data)
    reachable = scenes.reachable(data)
    route_lower = scenes.route_time_lower_bound(data) if reachable else None
    steer_lower = scenes.steering_time_lower_bound(data)
    out = {"variant": task.variant, "family": task.family, "k": task.k,
           "seed": task.seed, "scene": data["name"], "reachable": reachable,
           "lower_bound_s": lower, "route_lower_bound_s": route_lower,
           "steer_lower_bound_s": steer_lower}
    t0 = time.perf_counter()
    try:
        scenario = scenes.make_scene(task.seed, task.k, task.family, task.overrides)
        result = run_scenario(scenario, source=data["name"])
    except (ScenarioError, RuntimeError, ValueError) as e:
        out.update(status="error", error=str(e).splitlines()[0], collided=False,
                   self_contact=False, min_self_clearance=None,
                   failure="error", detail=None, method=None, time_to_goal=None,
                   ratio=None, route_ratio=None, steer_ratio=None,
                   min_clearance=None, closest=None,
                   final_error=None,
                   simulated_s=None, steps=0, path=[],
                   wall_time=time.perf_counter() - t0)
        return out
    r = result.report
    robot = result.built.robot
    q = result.trajectory["q"]
    xy = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]]
    keep = np.unique(np.r_[np.arange(0, len(xy), PATH_STRIDE), len(xy) - 1]) \
        if len(xy) else np.zeros(0, dtype=int)
    ttg = r["time_to_goal"]
    straight = lower * DRIVE_SPEED_LIMIT
    steer = result.trajectory["rates"][:, 0] if len(q) else np.zeros(0)
    limit = robot.rate_limits[0]
    clearance = r["min_clearance"]
    self_clearance = r["min_self_clearance"]
    out.update(
        status=r["status"], failure=classify(r["status"], reachable),
        collided=clearance is not None and clearance < 0.0,
        self_contact=self_clearance is not None and self_clearance < 0.0,
        min_self_clearance=self_clearance,
        time_to_goal=ttg, ratio=ttg / lower if ttg is not None and lower > 0 else None,
        route_ratio=(ttg / route_lower if ttg is not None and route_lower else None),
        steer_ratio=(ttg / steer_lower if ttg is not None and steer_lower > 0
                     else None),
        min_clearance=clearance, closest=r["min_clearance_between"],
        detail=r.get("failure"), method=r.get("method"),
        final_error=r["final_error"], simulated_s=r["simulated_time"], steps=r["steps"],
        path=np.round(xy[keep], 3).tolist(), wall_time=time.perf_counter() - t0,
        path_ratio=r["base_path_length"] / straight if straight > 0 else None,
        steer_saturated_s=float(np.sum(np.abs(steer) >= 0.99 * limit)
                                * scenario.control_period),
        breakdown=time_breakdown(r, lower))
    return out


def make_tasks(seeds, ks, families, variants: dict[str, dict]) -> list[SceneTask]:
    """Every (variant, family, K, seed) combination, in report order."""
    return [SceneTask(int(s), int(k), f, name, overrides)
            for name, overrides in variants.items() for f in families for k in ks
            for s in seeds]


def _canonical(t: SceneTask) -> tuple:
    """K = 0 scenes are the same in every family."""
    return (t.variant, t.family if t.k else "*", t.k, t.seed)


def _dedupe(tasks: list[SceneTask]) -> list[SceneTask]:
    """The tasks with K = 0 kept once per seed and variant (the first family's)."""
    unique: dict[tuple, SceneTask] = {}
    for t in tasks:
        unique.setdefault(_canonical(t), t)
    return list(unique.values())


def _result(future, task: SceneTask, where: str) -> dict:
    """A finished run's outcome; a crash of the worker becomes one BenchError line."""
    try:
        return future.result()
    except Exception as e:  # noqa: BLE001 - reported as one line, with the scene
        first = str(e).splitlines()[0] if str(e) else ""
        raise BenchError(f"scene {scenes.scene_name(task.seed, task.k, task.family)} "
                         f"({task.variant}) failed on {where}: {type(e).__name__}: "
                         f"{first}") from None


def _map_local(tasks, workers: int, progress):
    """Runs the tasks in this process (workers <= 1) or in `workers` spawned processes.

    Spawned, not forked: a fork would copy Meshcat's threads and Drake's state. As
    with any spawn pool, a script calling this must guard its entry point with
    `if __name__ == "__main__":`.
    """
    if workers <= 1:
        out = []
        for i, t in enumerate(tasks):
            out.append(run_scene(t))
            progress(f"suite: {i + 1}/{len(tasks)} runs")
        return out
    results = [None] * len(tasks)
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures = {pool.submit(run_scene, t): i for i, t in enumerate(tasks)}
        for done, fut in enumerate(cf.as_completed(futures), start=1):
            results[futures[fut]] = _result(fut, tasks[futures[fut]], "a local process")
            progress(f"suite: {done}/{len(tasks)} runs ({workers} processes)")
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # on Ctrl-C: do not wait
        raise
    pool.shutdown()
    return results


def _map_dask(tasks, address: str, progress):
    try:
        from dask.distributed import Client, as_completed
    except ImportError as e:  # pragma: no cover - dask is a test dependency
        raise BenchError(f"--scheduler needs dask[distributed]: {e}") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as e:
        raise BenchError(f"cannot connect to the Dask scheduler at {address}: "
                         f"{str(e).splitlines()[0] if str(e) else type(e).__name__}"
                         ) from None
    try:
        futures = client.map(run_scene, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(tasks)
        for done, fut in enumerate(as_completed(futures), start=1):
            results[index[fut.key]] = _result(fut, tasks[index[fut.key]],
                                              f"the Dask cluster at {address}")
            progress(f"suite: {done}/{len(tasks)} runs (Dask {address})")
        return results
    finally:
        client.close()


def run_suite(seeds, ks=DEFAULT_KS, families=("mixed",), variants=None, *,
              workers: int | None = None, scheduler: str | None = None,
              progress=None) -> list[dict]:
    """Runs every scene x K x family x variant; outcomes in `make_tasks` order.

    `variants` maps a name to scenario overrides (for example
    {"controller": {"avoid_obstacles": {"gain": 5.0}}}); default {"default": {}}.
    `workers` local processes (default: every core; 1 runs in this process) or
    `scheduler`, a Dask scheduler address. The outcomes do not depend on either.
    """
    variants = {"default": {}} if variants is None else dict(variants)
    progress = progress or (lambda text: None)
    tasks = make_tasks(seeds, ks, families, variants)
    unique = _dedupe(tasks)
    if scheduler:
        results = _map_dask(unique, scheduler, progress)
    else:
        results = _map_local(unique, workers or os.cpu_count() or 1, progress)
    by_key = {_canonical(t): r for t, r in zip(unique, results, strict=True)}
    out = []
    for t in tasks:
        r = dict(by_key[_canonical(t)])
        if r["family"] != t.family:
            r["family"] = t.family
            r["scene"] = scenes.scene_name(t.seed, t.k, t.family)
        out.append(r)
    return out


def comparable(outcomes: list[dict]) -> list[dict]:
    """The outcomes without the timing fields (what must match between runs)."""
    return [{k: v for k, v in o.items() if k not in TIMING_KEYS} for o in outcomes]


def _mean_breakdown(reached: list[dict]) -> dict | None:
    """Means over reached runs of T/T_lb, the path ratio and each breakdown term
    (means, unlike medians, add up: ratio = path + the terms)."""
    runs = [o for o in reached if o.get("breakdown") and o.get("path_ratio") is not None
            and o.get("ratio") is not None]
    if not runs:
        return None
    out = {"runs": len(runs),
           "ratio": statistics.fmean(o["ratio"] for o in runs),
           "path": statistics.fmean(o["path_ratio"] for o in runs)}
    for key, _ in BREAKDOWN:
        out[key] = statistics.fmean(o["breakdown"][key] for o in runs)
    return out


def summarize(outcomes: list[dict]) -> list[dict]:
    """One row per (family, K, variant): counts, rates, median T/T_lb, min clearance."""
    groups: dict[tuple, list] = {}
    for o in outcomes:
        groups.setdefault((o["variant"], o["family"], o["k"]), []).append(o)
    # Variants side by side: rows ordered by family, then K, then variant.
    order = {key: i for i, key in enumerate(dict.fromkeys(o["variant"] for o in outcomes))}
    forder = {key: i for i, key in enumerate(dict.fromkeys(o["family"] for o in outcomes))}
    rows = []
    for (variant, family, k), runs in sorted(
            groups.items(), key=lambda g: (forder[g[0][1]], g[0][2], order[g[0][0]])):
        reached = [o for o in runs if o["status"] == "reached"]
        ratios = [o["ratio"] for o in reached if o["ratio"] is not None]
        route_ratios = [o["route_ratio"] for o in reached
                        if o.get("route_ratio") is not None]
        clear = [o["min_clearance"] for o in runs if o["min_clearance"] is not None]
        self_clear = [o["min_self_clearance"] for o in runs
                      if o.get("min_self_clearance") is not None]
        fail = [o["failure"] for o in runs]
        possible = [o for o in runs if o["reachable"]]
        rows.append({
            "variant": variant, "family": family, "k": k, "scenes": len(runs),
            "reached": len(reached), "reach_rate": len(reached) / len(runs),
            "reachable_scenes": len(possible),
            "reach_rate_reachable": (sum(o["status"] == "reached" for o in possible)
                                     / len(possible)) if possible else None,
            "success": sum(not (o["collided"] or o.get("self_contact"))
                           for o in reached),
            "collisions": sum(o["collided"] for o in runs),
            "self_contacts": sum(bool(o.get("self_contact")) for o in runs),
            "stuck": fail.count("stuck"), "timeout": fail.count("timeout"),
            "unreachable": fail.count("unreachable"), "errors": fail.count("error"),
            "median_time_ratio": statistics.median(ratios) if ratios else None,
            "median_route_ratio": (statistics.median(route_ratios) if route_ratios
                                   else None),
            "median_steer_bound_ratio": _median(o.get("steer_ratio") for o in reached),
            "median_path_ratio": _median(o.get("path_ratio") for o in reached),
            "median_steer_saturated_s": _median(o.get("steer_saturated_s")
                                                for o in reached),
            "breakdown": _mean_breakdown(reached),
            "min_clearance": min(clear) if clear else None,
            "min_self_clearance": min(self_clear) if self_clear else None,
            "median_wall_s": statistics.median(o["wall_time"] for o in runs),
        })
    return rows


def envelope(outcomes: list[dict]) -> list[dict]:
    """Per (family, K) with two or more variants: the best of them scene by scene,
    over the reachable scenes. This is the virtual best (what a selector that knew
    each scene's fastest variant would get), an upper bound on what choosing among
    these variants per task can give: how many scenes some variant reaches, the
    median over those of the least T/T_lb, and how often each variant is the
    fastest (ties go to the first listed)."""
    variants = list(dict.fromkeys(o["variant"] for o in outcomes))
    if len(variants) < 2:
        return []
    cells: dict[tuple, dict] = {}
    for o in outcomes:
        if o["reachable"]:
            cells.setdefault((o["family"], o["k"]), {}).setdefault(
                o["seed"], {})[o["variant"]] = o
    rows = []
    for (family, k), by_seed in cells.items():
        best, fastest = [], dict.fromkeys(variants, 0)
        for runs in by_seed.values():
            ratios = [(runs[v]["ratio"], v) for v in variants if v in runs
                      and runs[v]["status"] == "reached" and runs[v]["ratio"] is not None]
            if ratios:
                ratio, winner = min(ratios, key=lambda rv: rv[0])
                best.append(ratio)
                fastest[winner] += 1
        rows.append({"family": family, "k": k, "variants": variants,
                     "reachable_scenes": len(by_seed), "reached": len(best),
                     "median_time_ratio": _median(best), "fastest": fastest})
    return rows


# ----------------------------------------------------------------------------- plots


def plot_step_cost(rows: list[dict], path: Path) -> Path:
    """Step cost (median, 90th percentile) and floor against the obstacle count."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    us = 1e6
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    variants = list(dict.fromkeys(r.get("variant", "default") for r in rows))
    for vi, variant in enumerate(variants):
        mine = [r for r in rows if r.get("variant", "default") == variant]
        n = [r["obstacles"] for r in mine]
        tag = f" ({variant})" if len(variants) > 1 else ""
        curves = [("step", "control step", "o-")]
        if vi == 0:
            curves.append(("floor", "floor (raw Drake calls)", "s--"))
        for key, label, style in curves:
            med = [r[f"{key}_median_s"] * us for r in mine]
            p90 = [r[f"{key}_p90_s"] * us for r in mine]
            line, = ax.plot(n, med, style, label=f"{label}{tag}, median")
            ax.fill_between(n, med, p90, color=line.get_color(), alpha=0.2,
                            label=f"{label}{tag}, median to p90")
        ax.plot(n, [r["simulator_step_s"] * us for r in mine], "^:",
                label=f"simulator step{tag} (monitor, integrator)")
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xticks(n, [str(v) for v in n])
    ax.set_xlabel("obstacles in the scene")
    ax.set_ylabel("time per step (us)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Control-step cost against obstacle count")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def _draw_scene(ax, outcome: dict):
    from matplotlib.patches import Circle, Rectangle

    data = scenes.scene_data(outcome["seed"], outcome["k"], outcome["family"])
    for ob in data["obstacles"]:
        shape, (x, y, _) = ob["shape"], ob["position"]
        color = ob["color"][:3]
        if shape["__tag__"] == "Box":
            sx, sy = shape["size"][:2]
            ax.add_patch(Rectangle((x - sx / 2, y - sy / 2), sx, sy, color=color))
        else:
            floating = shape["__tag__"] == "Sphere"
            ax.add_patch(Circle((x, y), shape["radius"], color=color,
                                alpha=0.6 if floating else 1.0))
    st = data["start"]
    ax.add_patch(Circle((st["base_x"], st["base_y"]), 0.343, fill=False, color="k",
                        lw=0.8))
    path = np.asarray(outcome["path"]) if outcome["path"] else np.zeros((0, 2))
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:blue", lw=1)
        ax.add_patch(Circle(tuple(path[-1]), 0.343, fill=False, color="tab:blue",
                            lw=0.8, ls="--"))
    g = data["goal"]
    ax.plot(g[0], g[1], "*", color="tab:green", ms=9)
    pts = np.vstack([[st["base_x"], st["base_y"]], [g[0], g[1]], path.reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - 0.7, pts.max(axis=0) + 0.7
    half = max(hi - lo) / 2
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    label = outcome["failure"] or "reached"
    if outcome["collided"]:
        label += ", collision"
    ax.set_title(f"{outcome['variant']}: {outcome['family']} s{outcome['seed']} "
                 f"K={outcome['k']}\n{label}", fontsize=7)


def plot_failures(outcomes: list[dict], path: Path, limit: int = 24) -> Path | None:
    """A grid of top views of failed or colliding runs; None when there are none."""
    groups: dict[tuple, list] = {}
    for o in outcomes:
        if o["failure"] or o["collided"]:
            groups.setdefault((o["variant"], o["family"], o["k"]), []).append(o)
    failed = []  # round robin over the groups, so every K and variant shows
    while len(failed) < limit and any(groups.values()):
        for runs in groups.values():
            if runs and len(failed) < limit:
                failed.append(runs.pop(0))
    if not failed:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(6, len(failed))
    rows = math.ceil(len(failed) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.3 * rows), squeeze=False)
    for ax, o in zip(axes.flat, failed, strict=False):
        _draw_scene(ax, o)
    for ax in list(axes.flat)[len(failed):]:
        ax.axis("off")
    fig.suptitle("Failed or colliding runs (top view): start (black), base path and "
                 "final base (blue), goal (star); spheres translucent", fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


# ------------------------------------------------------------------------- the report


@dataclasses.dataclass
class BenchOptions:
    """What `bench` runs (the CLI's options)."""

    scenes: int = 100
    seed: int = 0
    ks: tuple = DEFAULT_KS
    families: tuple = DEFAULT_FAMILIES
    variants: dict = dataclasses.field(default_factory=lambda: {"default": {}})
    workers: int | None = None
    scheduler: str | None = None
    obstacle_counts: tuple = OBSTACLE_COUNTS
    rounds: int = 30
    batch: int = 100
    repeats: int = 3
    parts: tuple = ("step", "speed", "suite")
    quick: bool = False

    @classmethod
    def quick_options(cls, **kw) -> BenchOptions:
        base = dict(scenes=4, families=("mixed",), rounds=6, batch=50, repeats=1,
                    quick=True)
        base.update({k: v for k, v in kw.items() if v is not None})
        return cls(**base)


def targets(report: dict) -> list[dict]:
    """Where the measurements stand against the issue's targets."""
    out = []
    rows = report.get("step_cost", [])
    first = rows[0].get("variant") if rows else None  # targets: the first variant
    step = {r["obstacles"]: r for r in rows if r.get("variant") == first}
    if 10 in step:
        r = step[10]
        us = r["step_median_s"] * 1e6
        out.append({"target": "control step, 10 obstacles: median < 100 us",
                    "measured": f"{us:.0f} us", "met": us < 100})
        out.append({"target": "control step, 10 obstacles: within 3x of the floor",
                    "measured": f"{r['ratio_median']:.1f}x "
                                f"(floor {r['floor_median_s'] * 1e6:.0f} us)",
                    "met": r["ratio_median"] < 3})
    if 1 in step and 100 in step:
        g = step[100]["step_median_s"] / step[1]["step_median_s"]
        out.append({"target": "step cost growth from 1 to 100 obstacles < 3x",
                    "measured": f"{g:.2f}x", "met": g < 3})
    speed = report.get("sim_speed", [])
    if speed:
        worst = min(r["plain_rtf"] for r in speed)
        out.append({"target": "paper scenarios at 100 Hz: >= 100x real time, "
                              "no recording",
                    "measured": f"{worst:.0f}x (slowest scenario)", "met": worst >= 100})
    rows = report.get("suite", {}).get("summary", [])
    for variant in dict.fromkeys(r["variant"] for r in rows):
        mine = [r for r in rows if r["variant"] == variant]
        tag = f" [{variant}]" if len(rows) != len(mine) else ""
        col = sum(r["collisions"] for r in mine)
        out.append({"target": f"success suite: zero collisions for every K{tag}",
                    "measured": f"{col} collisions", "met": col == 0})
        own = sum(r["self_contacts"] for r in mine)
        out.append({"target": f"success suite: zero self-contacts (issue 7){tag}",
                    "measured": f"{own} self-contacts", "met": own == 0})
        for k, goal in ((3, 0.98), (5, 0.95)):
            cells = [r for r in mine if r["k"] == k and r["reachable_scenes"]]
            if cells:
                hit = sum(r["reach_rate_reachable"] * r["reachable_scenes"] for r in cells)
                n = sum(r["reachable_scenes"] for r in cells)
                out.append({"target": f"reach rate at K = {k} >= {goal:.0%} of reachable "
                                      f"scenes (issue 7){tag}",
                            "measured": f"{hit / n:.1%} of {n}", "met": hit / n >= goal})
        ratios = [r["median_time_ratio"] for r in mine
                  if r["k"] == 3 and r["median_time_ratio"] is not None]
        if ratios:
            worst = max(ratios)
            out.append({"target": f"median time to goal at K = 3 within 1.6x of its "
                                  f"lower bound (issue 7){tag}",
                        "measured": f"{worst:.2f}x", "met": worst <= 1.6})
        route = [r["median_route_ratio"] for r in mine
                 if r["k"] == 3 and r.get("median_route_ratio") is not None]
        if route:
            out.append({"target": f"for reference: median time to goal at K = 3 over "
                                  f"the route bound T_route{tag}",
                        "measured": f"{max(route):.2f}x", "met": None})
        for k in (0, 3):
            steer = [r["median_steer_bound_ratio"] for r in mine if r["k"] == k
                     and r.get("median_steer_bound_ratio") is not None]
            if steer:
                out.append({"target": f"for reference: median time to goal at K = {k} "
                                      f"over the steering bound T_steer{tag}",
                            "measured": f"{max(steer):.2f}x", "met": None})
        reached = sum(r["reached"] for r in mine)
        total = sum(r["scenes"] for r in mine)
        out.append({"target": f"success suite: reach rate as high as possible, "
                              f"every failure classified{tag}",
                    "measured": f"{reached}/{total} reached; "
                                f"{sum(r['errors'] for r in mine)} unclassified errors",
                    "met": None})
    return out


def bench(opts: BenchOptions, progress=None) -> dict:
    """Runs the selected parts and returns the report (JSON-ready)."""
    progress = progress or (lambda text: None)
    report = {"machine": machine_info(), "options": {
        k: v for k, v in dataclasses.asdict(opts).items()}}
    t0 = time.perf_counter()
    if "step" in opts.parts:
        report["step_cost"] = step_cost(opts.obstacle_counts, rounds=opts.rounds,
                                        batch=opts.batch, variants=opts.variants,
                                        progress=progress)
    if "speed" in opts.parts:
        report["sim_speed"] = sim_speed(repeats=opts.repeats, progress=progress)
    if "suite" in opts.parts:
        seeds = range(opts.seed, opts.seed + opts.scenes)
        t1 = time.perf_counter()
        outcomes = run_suite(seeds, opts.ks, opts.families, opts.variants,
                             workers=opts.workers, scheduler=opts.scheduler,
                             progress=progress)
        report["suite"] = {
            "seeds": [opts.seed, opts.seed + opts.scenes - 1],
            "workers": opts.workers or os.cpu_count(), "scheduler": opts.scheduler,
            "wall_s": time.perf_counter() - t1,
            "summary": summarize(outcomes),
            "envelope": envelope(outcomes),
            "outcomes": outcomes}
    report["wall_s"] = time.perf_counter() - t0
    try:
        report["machine"]["load_average_1min_end"] = os.getloadavg()[0]
    except OSError:
        pass
    report["targets"] = targets(report)
    return report


def _f(v, fmt: str, none: str = "-") -> str:
    return none if v is None else format(v, fmt)


def _table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def markdown(report: dict, plots: dict | None = None) -> str:
    """The report as Markdown."""
    m = report["machine"]
    v = m["versions"]
    plots = plots or {}
    lines = ["# mmdrake benchmark report", "",
             f"- date: {m['date']}; command: `{report.get('command', 'mmdrake bench')}`",
             f"- machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; 1-minute "
             f"load average {_f(m['load_average_1min'], '.2f')} at the start, "
             f"{_f(m.get('load_average_1min_end'), '.2f')} at the end (other jobs "
             "slow every timing)",
             f"- versions: Python {m['python']}, drake {v['drake']}, numpy {v['numpy']}, "
             f"mmdrake {v['mmdrake']} (commit {m['commit']}), dask {v['dask']}",
             f"- total wall time: {report['wall_s']:.0f} s", ""]
    if report.get("targets"):
        lines += ["## Targets", ""]
        lines += _table(["target", "measured", "met"], [
            [t["target"], t["measured"],
             {True: "yes", False: "**no**", None: "-"}[t["met"]]]
            for t in report["targets"]])
        lines.append("")
    if report.get("step_cost"):
        lines += ["## Control-step cost", "",
                  "One control step: the integrator's `rates` input evaluated (every "
                  "schema, the damping, MoveRobot, the pose update and query). Floor: "
                  "the raw Drake calls alone (pose update + one signed-distance query "
                  "at the influence radius, SetPositions, tip pose, the same "
                  "Jacobians). Simulator step: `AdvanceTo` one period (adds the "
                  "monitor's 2 m query and log, the integrator, the framework).", ""]
        us = 1e6
        lines += _table(
            ["variant", "obstacles", "pairs in range", "Jacobian bodies",
             "step median (us)", "step p90 (us)", "floor median (us)", "floor p90 (us)",
             "step / floor", "simulator step (us)"],
            [[r.get("variant", "default"), r["obstacles"], r["pairs_in_range"],
              r["jacobian_bodies"],
              f"{r['step_median_s'] * us:.0f}", f"{r['step_p90_s'] * us:.0f}",
              f"{r['floor_median_s'] * us:.0f}", f"{r['floor_p90_s'] * us:.0f}",
              _f(r["ratio_median"], ".1f"), f"{r['simulator_step_s'] * us:.0f}"]
             for r in report["step_cost"]])
        if "step_cost" in plots:
            lines += ["", f"![step cost]({plots['step_cost']})"]
        lines.append("")
    if report.get("sim_speed"):
        lines += ["## Simulation speed (paper scenarios, 100 Hz)", "",
                  "Real-time factor = simulated time / wall time of `simulate` "
                  "(building the diagram excluded); with recording: Meshcat "
                  "recording during the run, then also its export to HTML.", ""]
        lines += _table(
            ["scenario", "status", "simulated (s)", "RTF", "RTF recording",
             "RTF recording + export", "HTML (MB)"],
            [[r["scenario"], r["status"], f"{r['simulated_s']:.2f}",
              _f(r.get("plain_rtf"), ".0f"), _f(r.get("recording_rtf"), ".0f"),
              _f(r.get("recording_rtf_with_export"), ".0f"),
              _f(r.get("html_bytes") and r["html_bytes"] / 1e6, ".1f")]
             for r in report["sim_speed"]])
        lines.append("")
    suite = report.get("suite")
    if suite:
        lines += ["## Success suite", "",
                  f"Scenes: seeds {suite['seeds'][0]}-{suite['seeds'][1]} "
                  f"(`mmdrake.tools.scenes`), run on "
                  + (f"Dask at {suite['scheduler']}" if suite["scheduler"]
                     else f"{suite['workers']} local processes")
                  + f" in {suite['wall_s']:.0f} s. T/T_lb: time to goal over its lower "
                  "bound (horizontal distance to the goal less the arm's reach at the "
                  "goal height, at the base's top speed 1.22 m/s), median over reached "
                  "runs; T/T_route: the same over a bound that counts the obstacles "
                  "(the base's shortest collision-free route to within the arm's "
                  "reach, `scenes.route_time_lower_bound`); T/T_steer: over a bound "
                  "that counts the wheels' start angle instead (the straight bound "
                  "plus the time the 75 deg/s steering needs to bring the wheels onto "
                  "the goal's line, less what the base gains on the way, "
                  "`scenes.steering_time_lower_bound`). Path ratio: the base's "
                  "path length over the straight bound's distance; steering "
                  "saturated: the time the wheels turn at their 75 deg/s limit "
                  "(both medians over reached runs). Failures: unreachable (the "
                  "goal below the lowest height the arm reaches without touching the "
                  "base, or no collision-free base path to within reach of the goal), "
                  "stuck (a local minimum: no "
                  "progress for the stuck time, or the pilot gave up), timeout. "
                  "Collision: min clearance to an obstacle < 0; self-contact: min "
                  "clearance between the robot's own non-adjacent parts < 0.", ""]
        lines += _table(
            ["variant", "family", "K", "scenes", "reached", "reach rate",
             "reach rate of reachable", "success (reached, no contact)", "collisions",
             "self-contacts", "stuck", "timeout", "unreachable", "errors",
             "median T/T_lb", "median T/T_route", "median T/T_steer",
             "median path ratio",
             "median steering saturated (s)", "min clearance (m)",
             "min self-clearance (m)"],
            [[r["variant"], r["family"], r["k"], r["scenes"], r["reached"],
              f"{100 * r['reach_rate']:.0f}%",
              _f(None if r["reach_rate_reachable"] is None
                 else 100 * r["reach_rate_reachable"], ".0f") + "%",
              r["success"], r["collisions"], r["self_contacts"], r["stuck"],
              r["timeout"], r["unreachable"], r["errors"],
              _f(r["median_time_ratio"], ".2f"), _f(r.get("median_route_ratio"), ".2f"),
              _f(r.get("median_steer_bound_ratio"), ".2f"),
              _f(r.get("median_path_ratio"), ".2f"),
              _f(r.get("median_steer_saturated_s"), ".1f"),
              _f(r["min_clearance"], ".3f"), _f(r["min_self_clearance"], ".3f")]
             for r in suite["summary"]])
        lines += _breakdown_section(suite["summary"])
        lines += _envelope_section(suite.get("envelope"))
        if "failures" in plots:
            lines += ["", f"![failed scenes]({plots['failures']})"]
        failed = [o for o in suite["outcomes"]
                  if o["failure"] or o["collided"] or o.get("self_contact")]
        if failed:
            lines += ["", f"### Failed or colliding runs ({len(failed)})", "",
                      "Replay one: `mmdrake bench --write-scene SEED K scene.yaml "
                      "--families FAMILY && mmdrake run scene.yaml`.", ""]
            lines += _table(
                ["variant", "scene", "class", "collided", "why (monitor)",
                 "final error (m)", "min clearance (m)", "closest"],
                [[o["variant"], o["scene"], o["failure"] or "reached",
                  "**yes**" if o["collided"] else "no", o.get("detail") or "-",
                  _f(o["final_error"], ".3f"), _f(o["min_clearance"], ".3f"),
                  " / ".join(o["closest"]) if o["closest"] else "-"]
                 for o in failed[:60]])
            if len(failed) > 60:
                lines.append(f"\n({len(failed) - 60} more in report.json)")
        lines.append("")
    return "\n".join(lines) + "\n"


def _breakdown_section(summary: list[dict]) -> list[str]:
    """The table of where the time goes, per cell (means over reached runs)."""
    rows = [r for r in summary if r.get("breakdown")]
    if not rows:
        return []
    lines = ["", "### Where the time goes", "",
             "Means over each cell's reached runs (means add up, medians do not): "
             "T/T_lb = path ratio (the base's path at top speed, over T_lb) + the "
             "time the base drives below top speed, split by what took the speed "
             "away, each over T_lb (MoveRobot's `drive_speeds`, "
             "`bench.time_breakdown`):", ""]
    lines += [f"- {key}: {text}" + (";" if i < len(BREAKDOWN) - 1 else ".")
              for i, (key, text) in enumerate(BREAKDOWN)]
    lines.append("")
    lines += _table(
        ["variant", "family", "K", "runs", "mean T/T_lb", "path"]
        + [key for key, _ in BREAKDOWN],
        [[r["variant"], r["family"], r["k"], r["breakdown"]["runs"],
          f"{r['breakdown']['ratio']:.2f}", f"{r['breakdown']['path']:.2f}"]
         + [f"{r['breakdown'][key]:.2f}" for key, _ in BREAKDOWN] for r in rows])
    return lines


def _envelope_section(rows: list[dict] | None) -> list[str]:
    """The table of the best variant per scene (`bench.envelope`)."""
    if not rows:
        return []
    lines = ["", "### The best of the variants, scene by scene", "",
             "For each reachable scene, the fastest variant that reached it: the "
             "virtual best, what choosing the right variant for each task would give "
             "with perfect foresight (`bench.envelope`). It bounds what selecting "
             "among these variants can gain; it is not a controller.", ""]
    lines += _table(
        ["family", "K", "reachable", "reached by some variant", "median best T/T_lb",
         "fastest (scenes)"],
        [[r["family"], r["k"], r["reachable_scenes"], r["reached"],
          _f(r["median_time_ratio"], ".2f"),
          ", ".join(f"{v} {n}" for v, n in r["fastest"].items())] for r in rows])
    return lines


def _without_paths(report: dict) -> dict:
    """The report without the runs' base paths (only the failure plot uses them)."""
    suite = report.get("suite")
    if not suite:
        return report
    outcomes = [{k: v for k, v in o.items() if k != "path"} for o in suite["outcomes"]]
    return {**report, "suite": {**suite, "outcomes": outcomes}}


def write_report(report: dict, out: Path) -> dict:
    """Writes plots, REPORT.md and report.json into `out`; returns their paths."""
    out = Path(out)
    written = {}
    plots = {}
    if report.get("step_cost"):
        plot_step_cost(report["step_cost"], out / "step_cost.png")
        plots["step_cost"] = "step_cost.png"
    if report.get("suite"):
        if plot_failures(report["suite"]["outcomes"], out / "failures.png"):
            plots["failures"] = "failures.png"
    written["markdown"] = write_text(out / "REPORT.md", markdown(report, plots))
    written["json"] = write_json(out / "report.json", _without_paths(report))
    written.update({k: out / v for k, v in plots.items()})
    return written


# -------------------------------------------------------------------------------- CLI


def _parse_variant(text: str) -> tuple[str, dict]:
    """NAME=FILE.yaml or NAME=<inline YAML mapping> -> (name, overrides)."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise BenchError(f"--variant needs NAME=FILE.yaml or NAME='{{yaml}}', "
                         f"got {text!r}")
    path = Path(value)
    try:
        is_file = path.is_file()
    except OSError:  # inline YAML longer than a file name may be
        is_file = False
    try:
        overrides = yaml.safe_load(path.read_text()) if is_file else yaml.safe_load(value)
    except (OSError, yaml.YAMLError) as e:
        raise BenchError(f"--variant {name}: cannot read overrides: "
                         f"{str(e).splitlines()[0]}") from None
    overrides = {} if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise BenchError(f"--variant {name}: overrides must be a mapping, "
                         f"got {overrides!r}")
    scenes.make_scene(0, 1, "mixed", overrides)  # ScenarioError names the bad field
    return name, overrides


def _int_at_least(minimum: int):
    """An argparse type: an integer of at least `minimum`."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {v}")
        return v
    return parse


_positive, _non_negative = _int_at_least(1), _int_at_least(0)


def _handler(args) -> int:
    try:
        return _handle(args)
    except (BenchError, ValueError, argparse.ArgumentTypeError) as e:
        print(f"mmdrake bench: error: {e}", file=sys.stderr)
        return 2


def _handle(args) -> int:
    variants = dict(_parse_variant(v) for v in args.variant) if args.variant \
        else {"default": {}}
    if args.write_scene is not None:
        seed, k, path = args.write_scene
        seed, k = _non_negative(seed), _non_negative(k)
        family = (args.families or ["mixed"])[0]
        overrides = next(iter(variants.values()))
        try:
            written = scenes.write_scene(path, seed, k, family, overrides)
        except OSError as e:
            raise BenchError(f"cannot write {path}: {e.strerror or e}") from None
        print(f"scene {scenes.scene_name(seed, k, family)}: {written}")
        return 0
    parts = tuple(args.only) if args.only else ("step", "speed", "suite")
    common = dict(scenes=args.scenes, seed=args.seed,
                  ks=tuple(args.k) if args.k else None,
                  families=tuple(args.families) if args.families else None,
                  workers=args.workers, scheduler=args.scheduler)
    if args.quick:
        opts = BenchOptions.quick_options(**common, variants=variants, parts=parts)
    else:
        opts = BenchOptions(**{k: v for k, v in common.items() if v is not None},
                            variants=variants, parts=parts)
    if any(k > scenes.MAX_K for k in opts.ks):
        raise BenchError(f"--k: at most {scenes.MAX_K} obstacles, got {max(opts.ks)}")
    out = Path(args.out) if args.out else Path("out") / "bench"
    try:  # fail before the benchmark, not after it
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BenchError(f"cannot write the report to {out}: {e.strerror or e}") from None
    progress = _Progress()
    report = bench(opts, progress=progress)
    progress.done()
    report["command"] = shlex.join(["mmdrake", *sys.argv[1:]]) \
        if sys.argv[1:2] == ["bench"] else "mmdrake bench"
    written = write_report(report, out)
    print(_console_summary(report))
    print(f"report: {written['markdown']} and {written['json']}")
    return 0


def _console_summary(report: dict) -> str:
    lines = []
    for r in report.get("step_cost", []):
        lines.append(f"step {r.get('variant', '')}, {r['obstacles']:3d} obstacles: median "
                     f"{r['step_median_s'] * 1e6:6.0f} us, p90 {r['step_p90_s'] * 1e6:6.0f}"
                     f" us, floor {r['floor_median_s'] * 1e6:5.0f} us, ratio "
                     f"{_f(r['ratio_median'], '.1f')}")
    for r in report.get("sim_speed", []):
        lines.append(f"{r['scenario']}: {r['status']}, RTF {_f(r.get('plain_rtf'), '.0f')}"
                     f"x, with recording {_f(r.get('recording_rtf'), '.0f')}x")
    for r in report.get("suite", {}).get("summary", []):
        lines.append(f"suite {r['variant']}/{r['family']} K={r['k']}: {r['reached']}/"
                     f"{r['scenes']} reached, {r['collisions']} collisions, "
                     f"{r['stuck']} stuck, {r['timeout']} timeout, {r['unreachable']} "
                     f"unreachable")
    for t in report.get("targets", []):
        mark = {True: "met", False: "NOT met", None: "-"}[t["met"]]
        lines.append(f"target: {t['target']}: {t['measured']} ({mark})")
    return "\n".join(lines)


HELP = """\
Benchmarks the controller and writes a report (REPORT.md, report.json, plots)
with the machine, versions and date:

  control-step cost  median and p90 of one control step with 0, 1, 10, 100
                     obstacles beside the floor (the raw Drake calls it needs)
  simulation speed   real-time factor of each paper scenario (scenarios/), with
                     and without the HTML recording
  success suite      N seeded random scenes x K obstacles x scene families:
                     reach rate, collisions, stuck/timeout/unreachable counts,
                     median time to goal over its lower bound, min clearance

The suite uses every local core (--workers) or a Dask cluster (--scheduler;
workers need mmdrake installed, one thread each: `dask worker ADDRESS
--nthreads 1`); the results are the same scene for scene. Timings are printed,
and they vary with the machine's load (recorded in the report).

Scene i uses seed SEED + i; one seed gives the same start and goal for every K
and family, and the obstacles of K = 1 are the first of K = 3 and K = 5.

examples:
  mmdrake bench --quick                       # CI-sized, under a minute
  mmdrake bench                               # full: 100 scenes x K 0 1 3 5
  mmdrake bench --only suite --scenes 20 --k 3 --families floor
  mmdrake bench --only suite --families spheres floor --scenes 30 \\
      --variant paper='{controller: {method: paper}}' --variant default='{}'
  mmdrake bench --scheduler tcp://10.0.0.5:8786
  mmdrake bench --write-scene 17 3 scene.yaml --families floor
  mmdrake run scene.yaml                      # replays that scene
"""


def register_cli(sub) -> None:
    """Adds `mmdrake bench` to the CLI's subparsers."""
    p = sub.add_parser("bench", help="benchmark step cost, speed and success rate",
                       description=HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="a small run for CI (4 scenes, few timing samples, one "
                        "repeat); its numbers are indicative only")
    p.add_argument("--only", nargs="+", choices=("step", "speed", "suite"),
                   help="run only these parts (default: all three)")
    p.add_argument("--scenes", type=_positive, metavar="N",
                   help="scenes per K and family (default 100; --quick 4)")
    p.add_argument("--k", type=_non_negative, nargs="+", metavar="K",
                   help="obstacle counts (default 0 1 3 5)")
    p.add_argument("--families", nargs="+", choices=scenes.FAMILIES,
                   help="scene families: mixed (spheres, boxes, cylinders), spheres "
                        "(floating), floor (boxes and cylinders on the floor); "
                        "default mixed")
    p.add_argument("--variant", action="append", metavar="NAME=OVERRIDES",
                   help="a controller variant: scenario overrides as a YAML file or "
                        "inline YAML, run over the same scenes and reported side by "
                        "side (repeatable; default one variant 'default' = {})")
    p.add_argument("--workers", type=_positive, metavar="W",
                   help="local processes for the suite (default: every core; 1 runs "
                        "serially in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the suite on the Dask cluster at this scheduler address")
    p.add_argument("--seed", type=_non_negative, default=0,
                   help="seed of the first scene (default 0)")
    p.add_argument("--out", metavar="DIR", help="report folder (default out/bench)")
    p.add_argument("--write-scene", nargs=3, metavar=("SEED", "K", "PATH"),
                   help="write the scene of SEED with K obstacles (of the first "
                        "--families, default mixed; with the first --variant's "
                        "overrides) as a scenario YAML for `mmdrake run`, and exit")
    p.set_defaults(func=_handler)
