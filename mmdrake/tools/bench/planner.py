"""The pilot's planner against the room's size: one scene scaled into rooms of 8, 20,
40 and 80 m, each plan timed.

A scene is a success-suite scene of the floor family (boxes and cylinders standing
on the floor, which block the base), with every horizontal length (positions,
footprints) times the room's side over 8 m and the heights kept: the same layout,
its path that many times longer. Per room: the timed motion's search
(`motion_plan.plan_to_reach`, run to its end) and the navigator's cost-to-go
(`navigator.route_navigator`), median and max over the scenes, beside the planned
motions' length and the search's expansions. The target (issue 19): an 80 m room
plans in under 10x the time of the 8 m room, its path 10x as long.
"""

from __future__ import annotations

import copy
import statistics
import time

from mmdrake.tools import scenes

PART = "planner"  # the part's name in `mmdrake bench --only`
ROOMS = (8.0, 20.0, 40.0, 80.0)  # m: the rooms' sides
PLAN_SCENES = 8  # scenes per room (seeds 0 on)
PLAN_K = 3  # obstacles per scene
REPEATS = 3  # runs of each plan, the least time kept
WAIST_LIMIT = 2.7  # rad: the waist's limit the pilot plans with (less its margin)


def scaled_scene(data: dict, factor: float) -> dict:
    """`data` with every horizontal length times `factor`, heights kept."""
    out = copy.deepcopy(data)
    start = out["start"]
    start["base_x"], start["base_y"] = start["base_x"] * factor, start["base_y"] * factor
    out["goal"] = [data["goal"][0] * factor, data["goal"][1] * factor, data["goal"][2]]
    for ob in out["obstacles"]:
        x, y, z = ob["position"]
        ob["position"] = [x * factor, y * factor, z]
        shape = ob["shape"]
        if "size" in shape:
            shape["size"] = [shape["size"][0] * factor, shape["size"][1] * factor,
                             shape["size"][2]]
        elif "length" in shape:
            shape["radius"] = shape["radius"] * factor
    out["room"] = {"size": [scenes.ROOM * factor] * 2}
    return out


def time_plans(data: dict, room: float, repeats: int = REPEATS) -> dict:
    """One scene's timed motion and navigator in a room of side `room`: the least
    wall time (s) of `repeats` runs of each (the machine's load adds, never takes)."""
    from mmdrake.pilot.motion_plan import plan_to_reach
    from mmdrake.pilot.navigator import route_navigator

    obstacles = scenes._obstacles(data)
    s = data["start"]
    start = (s["base_x"], s["base_y"], s["steer"])
    plan_s = navigator_s = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_to_reach(obstacles, room, data["goal"], start, WAIST_LIMIT)
        plan.advance()
        t1 = time.perf_counter()
        route_navigator(obstacles, room, data["goal"], WAIST_LIMIT).advance()
        t2 = time.perf_counter()
        plan_s, navigator_s = min(plan_s, t1 - t0), min(navigator_s, t2 - t1)
    motion = plan.motion
    return {"plan_s": plan_s, "navigator_s": navigator_s, "found": motion is not None,
            "length_m": None if motion is None else float(motion.arc[-1]),
            "expansions": plan.expansions, "windows": plan.windows}


def _stats(rows: list[dict], key: str) -> tuple[float, float]:
    values = [r[key] for r in rows if r[key] is not None]
    return (statistics.median(values), max(values)) if values else (None, None)


def plan_cost(rooms=ROOMS, *, n_scenes: int = PLAN_SCENES, k: int = PLAN_K,
              repeats: int = REPEATS, progress=None) -> list[dict]:
    """Per room: median and max plan time, navigator time, path length, expansions."""
    out = []
    for room in rooms:
        if progress:
            progress(f"planner: {room:g} m rooms")
        factor = room / scenes.ROOM
        runs = [time_plans(scaled_scene(scenes.scene_data(seed, k, "floor"), factor), room,
                           repeats) for seed in range(n_scenes)]
        plan_med, plan_max = _stats(runs, "plan_s")
        nav_med, nav_max = _stats(runs, "navigator_s")
        length, _ = _stats(runs, "length_m")
        expansions, _ = _stats(runs, "expansions")
        found = sum(r["found"] for r in runs)
        out.append({"room_m": room, "scenes": n_scenes, "found": found,
                    "plan_median_s": plan_med, "plan_max_s": plan_max,
                    "navigator_median_s": nav_med, "navigator_max_s": nav_max,
                    "length_median_m": length, "expansions_median": expansions,
                    "runs": runs})
    return out


def targets(rows: list[dict]) -> list[dict]:
    """The issue's planner target: 80 m under 10x the 8 m room's median plan time."""
    by_room = {r["room_m"]: r for r in rows}
    if 8.0 not in by_room or 80.0 not in by_room:
        return []
    ratio = by_room[80.0]["plan_median_s"] / by_room[8.0]["plan_median_s"]
    length = by_room[80.0]["length_median_m"] / by_room[8.0]["length_median_m"]
    return [{"target": "planner: an 80 m room plans in under 10x the 8 m room's time "
                       "(the same scenes scaled)",
             "measured": f"{ratio:.1f}x (path {length:.1f}x)", "met": ratio < 10}]


def section(rows: list[dict]) -> list[str]:
    """The planner's section of the report (Markdown lines)."""
    ms = 1e3
    lines = ["## Planner against the room's size", "",
             f"Success-suite floor scenes (K = {PLAN_K}, seeds 0 on) scaled into each "
             "room; per plan the least time of its repeated runs: the timed motion's "
             "search (`plan_to_reach`, to its end) and the navigator's cost-to-go over "
             "the whole room (which the pilot spreads over its checks).", "",
             "| room | found | plan median | plan max | navigator median | navigator max "
             "| path median | expansions median |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['room_m']:g} m | {r['found']}/{r['scenes']} | "
                     f"{r['plan_median_s'] * ms:.0f} ms | {r['plan_max_s'] * ms:.0f} ms | "
                     f"{r['navigator_median_s'] * ms:.0f} ms | "
                     f"{r['navigator_max_s'] * ms:.0f} ms | "
                     f"{_m(r['length_median_m'])} | {r['expansions_median']:.0f} |")
    return lines


def _m(v) -> str:
    return "-" if v is None else f"{v:.1f} m"
