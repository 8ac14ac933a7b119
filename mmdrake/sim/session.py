"""Running a scenario: simulate the diagram, then report what happened (JSON-ready)."""

from __future__ import annotations

import dataclasses
import gc
import importlib.metadata
import math
import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import Simulator

from mmdrake.core.robot import DRIVE_SPEED_LIMIT, RATES
from mmdrake.sim import config as sc
from mmdrake.sim import feasibility, recording, sensing
from mmdrake.sim.builder import MobileManipulatorDiagram, build_diagram

# The run monitor's `drive_speeds` stages, in order: what each drop between them is.
SPEED_STAGES = ("force", "wheels", "limits", "damper")


@dataclasses.dataclass
class RunResult:
    """A finished run: its status, report, logged trajectory and, when recorded,
    the HTML of its Meshcat recording."""

    built: MobileManipulatorDiagram
    status: str
    report: dict
    trajectory: dict
    html: str | None = None
    step_times: np.ndarray | None = None  # s; each control step's wall time, if timed


def simulate(built: MobileManipulatorDiagram, *,
             progress: Callable[[float, float], None] | None = None,
             chunk: float = 0.5, time_steps: bool = False) -> RunResult:
    """Simulates a built diagram until the goal is reached, the robot is stuck, or
    the scenario's duration ends. `progress(t, duration)` is called as it goes.

    With `time_steps`, the simulator advances one control period at a time, to the
    middle between two updates, and `RunResult.step_times` holds the wall time (s)
    of each: one control step with everything the diagram does in it (the pilot's
    work, the integrator, the monitor). The trajectory is the same either way."""
    s = built.scenario
    monitor = built.monitor
    monitor.reset()
    # The monitor ends the run from its own event (RunMonitor), so nothing written in
    # Python runs at the simulator's other steps (the dynamic plant's).
    simulator = Simulator(built.diagram)
    sensing.warm_up_cameras(built, simulator.get_context())
    sensing.look_around(built, simulator.get_context())
    # The objects that exist now (the diagram, the pilot's maps) are moved out of
    # the cyclic collector's reach while the loop runs: a full collection would
    # otherwise scan them all inside one control step, past its deadline.
    gc.freeze()
    try:
        wall = time.perf_counter()
        simulator.Initialize()
        advance = _timed_advance(simulator, s.control_period, s.duration) \
            if time_steps else simulator.AdvanceTo
        t = 0.0
        while monitor.status is None and t < s.duration:
            t = min(s.duration, t + chunk)
            advance(t)
            if progress is not None:
                progress(simulator.get_context().get_time(), s.duration)
        wall = time.perf_counter() - wall
    finally:
        gc.unfreeze()
    status = monitor.status or "timeout"
    traj = monitor.trajectory()
    if s.dynamics.enabled:  # the plant's per-step log (mmdrake.sim.dynamics)
        traj.update(built.integrator.trajectory(simulator.get_context()))
    events = [] if built.pilot is None else built.pilot.events(
        built.pilot.GetMyContextFromRoot(simulator.get_context()))
    report = make_report(built, status, traj, wall, pilot_events=events)
    steps = np.asarray(advance.times, dtype=float) * 1e-9 if time_steps else None
    return RunResult(built=built, status=status, report=report, trajectory=traj,
                     step_times=steps)


def _timed_advance(simulator: Simulator, period: float, end: float):
    """`AdvanceTo(t)` in steps of one period, each timed. Every call but the run's
    last ends half a period past an update time (t too is moved back to one), so
    that each timed call holds exactly one control update."""
    clock = time.perf_counter_ns
    context = simulator.get_context()
    times: list[int] = []

    def advance(t: float) -> None:
        if t < end:
            t = (math.floor(t / period - 0.5) + 0.5) * period
        k = math.floor(context.get_time() / period + 0.5)
        while context.get_time() < t:
            target = min(t, (k + 0.5) * period)
            t0 = clock()
            simulator.AdvanceTo(target)
            times.append(clock() - t0)
            k += 1
            if context.get_time() < target:  # the monitor ended the run
                break

    advance.times = times
    return advance


def run_scenario(scenario: sc.Scenario, *, record: bool = False, fps: float | None = None,
                 progress=None, source: str = "<scenario>",
                 extra_schemas=(), time_steps: bool = False) -> RunResult:
    """The session: builds the diagram, records it when asked (headless Meshcat,
    `fps` frames a second), simulates it and reports. The command line, the
    benchmark and the examples all run scenarios through here."""
    meshcat = recording.make_meshcat() if record else None
    built = build_diagram(scenario, meshcat=meshcat, source=source,
                          extra_schemas=extra_schemas)
    recorder = None
    if meshcat is not None:
        recorder = recording.Recorder(built, fps or recording.DEFAULT_FPS)
        recorder.start()
    result = simulate(built, progress=progress, time_steps=time_steps)
    if recorder is not None:
        result.html = recorder.finish(result)
    return result


def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def drive_time_split(traj: dict, until: float, period: float) -> dict[str, float]:
    """The run's time before `until` (s), split: `top_speed`, the time the base's
    path takes at its top speed, plus the time lost at each of MoveRobot's
    `drive_speeds` stages (SPEED_STAGES: a weak pseudo-force, wheels off its line,
    the speed limits, the damper). Each step of the period lost (V - v) dt / V in
    all, V the top speed and v the commanded drive, so the parts add up to the
    steps' time."""
    speeds = np.asarray(traj["drive_speeds"], dtype=float).reshape(-1, 4)
    speeds = speeds[np.asarray(traj["t"]) < until - 1e-9]
    stages = np.column_stack((np.full(len(speeds), DRIVE_SPEED_LIMIT), speeds))
    drops = np.maximum(stages[:, :-1] - stages[:, 1:], 0.0)  # rounding
    out = {"top_speed": float(speeds[:, -1].sum() * period / DRIVE_SPEED_LIMIT)}
    out.update({key: float(v) for key, v in zip(
        SPEED_STAGES, drops.sum(axis=0) * period / DRIVE_SPEED_LIMIT, strict=True)})
    return out


def goal_feasible(s: sc.Scenario, status: str) -> bool:
    """Whether the goal can be reached at all: a reached run says so; otherwise a
    collision-free final pose with the tip on the goal must exist
    (`feasibility.scenario_final_configuration`)."""
    return status == "reached" or feasibility.scenario_final_configuration(s) is not None


def make_report(built: MobileManipulatorDiagram, status: str, traj: dict,
                wall_time: float, pilot_events=()) -> dict:
    """The run report: status, time to goal, clearance, path, peak speeds."""
    s = built.scenario
    robot = built.robot
    t, q, rates = traj["t"], traj["q"], traj["rates"]
    xy = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]]
    path = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))) if len(t) > 1 else 0.0
    # Realized speeds: what the integrator applied between logged steps.
    h = s.control_period
    dq = np.diff(q, axis=0) / h if len(t) > 1 else np.zeros((0, q.shape[1]))
    realized = {"drive": np.linalg.norm(np.diff(xy, axis=0), axis=1) / h if len(t) > 1
                else np.zeros(0)}
    for name in RATES:
        if name != "drive":
            realized[name] = np.abs(dq[:, robot.q_index[name]])
    peak = {n: float(realized[n].max(initial=0.0)) for n in RATES}
    limits = dict(zip(RATES, robot.rate_limits.tolist(), strict=True))
    min_clearance, part, obstacle = built.monitor.closest
    self_clearance, self_a, self_b = built.monitor.self_closest
    sim_time = float(t[-1]) if len(t) else 0.0
    ended = built.monitor.status_time if built.monitor.status_time is not None \
        else sim_time + h
    report = {
        "scenario": s.name,
        "status": status,
        "time_to_goal": float(built.monitor.status_time) if status == "reached" else None,
        "stopped_at": _finite_or_none(built.monitor.status_time),
        "simulated_time": sim_time,
        "final_error": float(traj["goal_distance"][-1]) if len(t) else None,
        "min_clearance": _finite_or_none(min_clearance),
        "min_clearance_between": [part, obstacle] if obstacle else None,
        "min_self_clearance": _finite_or_none(self_clearance),
        "min_self_clearance_between": [self_a, self_b] if self_a else None,
        "failure": built.monitor.failure if status == "stuck" else (
            "time limit reached" if status == "timeout" else None),
        "goal_feasible": goal_feasible(s, status),
        "method": built.scenario.method,
        "pilot_events": [dataclasses.asdict(e) for e in pilot_events],
        "min_clearance_by_part": {k: float(v) for k, v in sorted(
            built.monitor.part_clearance.items())},
        "base_path_length": path,
        "base_straight_line": float(np.linalg.norm(xy[-1] - xy[0])) if len(t) else 0.0,
        "drive_time_split_s": drive_time_split(traj, ended, h),
        "peak_speeds": peak,
        "speed_limits": limits,
        "peak_commanded_rates": {n: float(np.abs(rates[:, i]).max(initial=0.0))
                                 for i, n in enumerate(RATES)},
        "steps": int(len(t)),
        "control_period": h,
        "wall_time": wall_time,
        "realtime_factor": sim_time / wall_time if wall_time > 0 else None,
        "seed": s.seed,
        "drake_version": importlib.metadata.version("drake"),
    }
    if s.dynamics.enabled:
        report["dynamics"] = built.integrator.report(traj)
    if sc.moving_obstacles(s):
        report.update(moving_contact_fields(built.monitor.moving_contacts))
    if sc.sensed(s):
        report["perception"] = p = sensing.perception_report(built, report)
        if p["failure_cause"]:
            report["failure"] = (f"{report['failure'] or 'contact'}: at obstacle "
                                 f"'{report['min_clearance_between'][1]}', never sensed")
    return report


def moving_contact_fields(contacts) -> dict:
    """The report's counts of contacts with moving obstacles (each coming into
    contact once), those with the robot standing still apart."""
    return {
        "moving_obstacle_contacts": len(contacts),
        "moving_obstacle_contacts_standing": sum(1 for *_, still in contacts if still),
        "moving_obstacle_contacts_moving": sum(1 for *_, still in contacts if not still),
        "moving_obstacle_contact_log": [
            {"time": float(t), "part": part, "obstacle": obstacle, "standing_still": still}
            for t, part, obstacle, still in contacts],
    }


def summary_line(report: dict) -> str:
    """One line: name, status, time to goal, error, clearance, wall time."""
    ttg = report["time_to_goal"]
    clear = report["min_clearance"]
    return (f"{report['scenario']}: {report['status']}"
            + (f" in {ttg:.2f} s" if ttg is not None else
               f" at {report['simulated_time']:.2f} s")
            + f", final error {report['final_error'] * 1000:.1f} mm"
            + (f", min clearance {clear:.3f} m" if clear is not None else
               ", no obstacles")
            + f", base path {report['base_path_length']:.2f} m"
            + f", wall {report['wall_time']:.2f} s"
            + ("" if report["goal_feasible"] else
               "; the goal is unreachable (no collision-free final pose)"))
