"""The seeded success suite: random scenes (`mmdrake.tools.scenes`) x obstacle counts K
x scene families x controller variants (dicts of scenario overrides), run serially,
on every local core or on a Dask cluster; the outcomes are the same scene for scene.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
import time

import numpy as np

from mmdrake.core.robot import DRIVE_SPEED_LIMIT
from mmdrake.sim.config import ScenarioError
from mmdrake.sim.session import SPEED_STAGES
from mmdrake.tools import people as crowd
from mmdrake.tools import scenes
from mmdrake.tools.bench.common import BenchError

DEFAULT_KS = (0, 1, 3, 5)
DEFAULT_FAMILIES = ("mixed",)
PATH_STRIDE = 25          # keep every 25th base position of a run for the plots
TIMING_KEYS = ("wall_time", "sim_wall_s", "rtf", "step_median_s", "step_p99_s",
               "step_max_s", "steps_over_period")
CONNECT_TIMEOUT = "10s"   # to reach a Dask scheduler
# Runs a worker process makes before it is replaced: pydrake keeps part of every
# diagram with Python systems alive (about 1 MB a run after `release()`), so a
# long suite would otherwise grow each worker without bound.
RUNS_PER_PROCESS = 100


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


def _error_fields(error: Exception, t0: float) -> dict:
    """The outcome's fields for a scene that could not be built or run."""
    return dict(status="error", error=str(error).splitlines()[0], collided=False,
                self_contact=False, min_self_clearance=None,
                failure="error", detail=None, method=None, time_to_goal=None,
                ratio=None, route_ratio=None, steer_ratio=None,
                min_clearance=None, closest=None, unsensed=None, sensing_failure=None,
                final_error=None,
                simulated_s=None, steps=0, path=[],
                wall_time=time.perf_counter() - t0, sim_wall_s=None, rtf=None,
                step_median_s=None, step_p99_s=None, step_max_s=None,
                steps_over_period=None)


def _step_fields(result, period: float) -> dict:
    """The run's control-step wall times (`simulate(time_steps=True)`) and its
    real-time factor (simulated time over the wall time of `simulate`)."""
    steps = result.step_times
    wall = result.report["wall_time"]
    out = dict(sim_wall_s=wall, rtf=result.report["realtime_factor"],
               step_median_s=None, step_p99_s=None, step_max_s=None,
               steps_over_period=0)
    if steps is not None and len(steps):
        out.update(step_median_s=float(np.median(steps)),
                   step_p99_s=float(np.percentile(steps, 99)),
                   step_max_s=float(steps.max()),
                   steps_over_period=int(np.sum(steps > period)))
    return out


def _run_fields(result, scenario, out: dict, t0: float) -> dict:
    """The outcome's fields for a finished run, from its report and trajectory."""
    r = result.report
    robot = result.built.robot
    q = result.trajectory["q"]
    xy = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]]
    keep = np.unique(np.r_[np.arange(0, len(xy), PATH_STRIDE), len(xy) - 1]) \
        if len(xy) else np.zeros(0, dtype=int)
    lower, route_lower = out["lower_bound_s"], out["route_lower_bound_s"]
    steer_lower = out["steer_lower_bound_s"]
    ttg = r["time_to_goal"]
    straight = lower * DRIVE_SPEED_LIMIT
    steer = result.trajectory["rates"][:, 0] if len(q) else np.zeros(0)
    limit = robot.rate_limits[0]
    clearance = r["min_clearance"]
    self_clearance = r["min_self_clearance"]
    return dict(
        status=r["status"], failure=classify(r["status"], out["reachable"]),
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
        breakdown=time_breakdown(r, lower),
        moving_contacts_moving=r.get("moving_obstacle_contacts_moving"),
        moving_contacts_standing=r.get("moving_obstacle_contacts_standing"),
        # Sensed mode: the obstacles no sensor returned, and `unsensed_obstacle`
        # when the run failed at one of them (None with ground truth).
        unsensed=(r.get("perception") or {}).get("unsensed_obstacles"),
        sensing_failure=(r.get("perception") or {}).get("failure_cause"),
        **_step_fields(result, scenario.control_period))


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
           "steer_lower_bound_s": steer_lower,
           "speed_band": crowd.speed_band(data)}
    t0 = time.perf_counter()
    try:
        scenario = scenes.make_scene(task.seed, task.k, task.family, task.overrides)
        result = run_scenario(scenario, source=data["name"], time_steps=True)
    except (ScenarioError, RuntimeError, ValueError) as e:
        out.update(_error_fields(e, t0))
        return out
    out.update(_run_fields(result, scenario, out, t0))
    result.built.release()
    return out


def make_tasks(seeds, ks, families, variants: dict[str, dict]) -> list[SceneTask]:
    """Every (variant, family, K, seed) combination, in report order."""
    return [SceneTask(int(s), int(k), f, name, overrides)
            for name, overrides in variants.items() for f in families for k in ks
            for s in seeds]


def _canonical(t: SceneTask) -> tuple:
    """K = 0 scenes are the same in every family without fixed structure."""
    shared = not t.k and t.family not in scenes.STRUCTURED_FAMILIES
    return (t.variant, "*" if shared else t.family, t.k, t.seed)


def _dedupe(tasks: list[SceneTask]) -> list[SceneTask]:
    """The tasks with K = 0 kept once per seed and variant (the first family's),
    but for the families with fixed structure."""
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
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                  max_tasks_per_child=RUNS_PER_PROCESS)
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
    """Runs the tasks on the Dask cluster whose scheduler is at `address`."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError as e:  # pragma: no cover - dask is a test dependency
        raise BenchError(f"--scheduler needs dask[distributed]: {e}") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as e:
        raise BenchError(f"--scheduler {address}: cannot connect to the Dask "
                         f"scheduler at {address}: "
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


def run_suite(seeds, ks=DEFAULT_KS, families=DEFAULT_FAMILIES, variants=None, *,
              workers: int | None = None, scheduler: str | None = None,
              progress=None) -> list[dict]:
    """Runs every scene x K x family x variant; outcomes in `make_tasks` order.

    `variants` maps a name to scenario overrides (for example
    {"controller": {"avoid_obstacles": {"gain": 3.0}}}); default {"default": {}}.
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
