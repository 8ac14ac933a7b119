"""The cost of one control step beside Drake's floor.

One full control step (every schema, the damping and MoveRobot, as the simulator
evaluates them for the integrator's update) with 0, 1, 10, 100 obstacles, timed in
one run, interleaved, beside the *floor*: the raw Drake calls the step cannot avoid
(one pose update and signed-distance query with the same `max_distance`, one
SetPositions, the tip pose and the same Jacobian calls).
"""

from __future__ import annotations

import gc
import math
import statistics
import time

import numpy as np

from mmdrake.tools import scenes

OBSTACLE_COUNTS = (0, 1, 10, 100)
WARM_UP = 50  # untimed iterations of each path before the timing


def _percentile(samples, q: float) -> float:
    return float(np.percentile(np.asarray(samples, dtype=float), q))


def _far_obstacle(rng, index: int) -> dict:
    """The scattered obstacle number `index`: a sphere, a box or a cylinder in turn."""
    kind = ("Sphere", "Box", "Cylinder")[index % 3]
    size = float(rng.uniform(0.1, 0.25))
    if kind == "Sphere":
        shape, z = {"__tag__": "Sphere", "radius": size}, float(rng.uniform(0.3, 1.3))
    elif kind == "Box":
        shape, z = {"__tag__": "Box", "size": [2 * size, 2 * size, 0.8]}, 0.4
    else:
        shape, z = {"__tag__": "Cylinder", "radius": size, "length": 0.8}, 0.4
    return {"name": f"far_{index}", "shape": shape, "z": z}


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
    while len(obstacles) < n:
        x, y = rng.uniform(0.5, 11.5, size=2)
        if math.hypot(x - cx, y - cy) < 1.5 or math.hypot(x - cx - 3, y - cy + 1) < 0.6:
            continue
        far = _far_obstacle(rng, len(obstacles))
        obstacles.append({"name": far["name"], "shape": far["shape"],
                          "position": [float(x), float(y), far["z"]]})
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


def _pairs_in_range(built, query_port, sg_ctx, influence: float) -> int:
    """Robot-obstacle pairs the query returns within the influence radius."""
    pairs = query_port.Eval(sg_ctx).ComputeSignedDistancePairwiseClosestPoints(influence)
    return sum(1 for p in pairs
               if (p.id_A in built.obstacle_names) != (p.id_B in built.obstacle_names))


def _timers(built) -> dict:
    """The two timed paths, each a function of the iteration returning nanoseconds:
    `step` (the integrator's `rates` input) and `floor` (the raw Drake calls), with
    what the step works on (Jacobian calls, wrenches, pairs in range)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, robot = built.plant, built.robot
    influence = built.avoid.influence
    context = built.diagram.CreateDefaultContext()
    int_ctx = built.integrator.GetMyMutableContextFromRoot(context)
    rates = built.rates  # the integrator's input: MoveRobot and the rate chain after it
    rates_ctx = rates.get_system().GetMyContextFromRoot(context)
    sg_ctx = built.scene_graph.GetMyContextFromRoot(context)
    query_port = built.scene_graph.get_query_output_port()
    q0 = built.start_positions()
    q1 = q0.copy()
    q1[robot.q_index["base_x"]] += 1e-6
    qs = (q0, q1)
    calls, n_wrenches = _jacobian_calls(built, context)
    in_range = _pairs_in_range(built, query_port, sg_ctx, influence)
    plant_ctx = plant.CreateDefaultContext()
    kV = JacobianWrtVariable.kV
    world = plant.world_frame()
    tip = robot.tip_frame
    clock = time.perf_counter_ns

    def step(i):
        int_ctx.SetDiscreteState(qs[i & 1])
        t0 = clock()
        rates.Eval(rates_ctx)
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

    return {"step": step, "floor": floor, "calls": calls, "wrenches": n_wrenches,
            "pairs_in_range": in_range}


def _interleaved(step, floor, rounds: int, batch: int) -> tuple[list, list]:
    """Samples of both paths after a warm-up, in batches whose order alternates."""
    for i in range(WARM_UP):
        step(i)
        floor(i)
    steps, floors = [], []
    for r in range(rounds):
        first, second = (step, floor) if r % 2 == 0 else (floor, step)
        a = [first(i) for i in range(batch)]
        b = [second(i) for i in range(batch)]
        steps += a if first is step else b
        floors += b if first is step else a
    return steps, floors


def _simulator_step(built, period: float, steps: int) -> float:
    """Wall time (s) of one simulator step: monitor, integrator and framework included."""
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(built.diagram)
    built.monitor.reset()
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(steps * period)
    return (time.perf_counter() - t0) / steps


def measure_step(n: int, *, rounds: int = 20, batch: int = 100,
                 overrides: dict | None = None) -> dict:
    """Median and 90th percentile of one control step and of its floor (s), n obstacles.

    Both are timed in the same process, in alternating batches; each iteration first
    moves the base by 1 um (outside the timed region) so that no cache is reused,
    as in a simulation where the positions change every period.
    """
    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.loading import scenario_from_data

    s = scenario_from_data(scenes.deep_merge(step_scene(n), overrides or {}),
                           source=f"step_scene({n})")
    built = build_diagram(s)
    timers = _timers(built)
    steps, floors = _interleaved(timers["step"], timers["floor"], rounds, batch)
    sim_step = _simulator_step(built, s.control_period, max(rounds * batch // 10, 50))
    ns = 1e-9
    step_med, floor_med = statistics.median(steps) * ns, statistics.median(floors) * ns
    return {
        "obstacles": n, "pairs_in_range": timers["pairs_in_range"],
        "wrenches": timers["wrenches"], "jacobian_bodies": len(timers["calls"]),
        "samples": len(steps),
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
