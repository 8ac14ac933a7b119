"""Seeded random scenes for the success suite: one seed, one scene, one scenario file.

A scene is a start pose of the base (anywhere in an 8 m x 8 m room, wheels pointing
any way, the arm raised as in the paper's figures), a goal 2-5 m away in any
direction at a pickable height (0.4-0.9 m), and K obstacles of 0.1-0.25 m
(radius, or half edge of a box) placed near the straight path from the start to
the goal, never over the start footprint or the goal.

Families (what the obstacles are):
- "mixed": each obstacle a floating sphere or a floor-standing box or cylinder;
- "spheres": floating spheres only (they can pass over the base and meet the arm);
- "floor": boxes and cylinders standing on the floor (they block the base);
- "warehouse": a 40 m x 40 m hall crossed by three rows of racks with two gaps
  each, the start in one corner and the goal in the opposite one (a path of 40-50
  m), and K floor obstacles near the straight line;
- "shelf": an open shelf unit of 3 x 2 cubbies (inner 0.40 m wide, 0.40 deep,
  0.35 high) on a solid plinth, its open front toward the start (along x or y,
  whichever the start lies more along), the goal 0.12 m inside a cubby of the bottom
  row, whose floor is at 0.45-0.75 m; the goal's height is set by the cubby; K
  floor obstacles near the path, none before the shelf's front;
- "doorway": a wall 2 m high across the room (and past its sides), across the
  start-goal line's main axis, 40-60% of the way, with one door 0.9-1.2 m wide
  whose near edge is 0.3-1.5 m off the straight line; K floor obstacles near the
  path, none in the door's passage;
- "clutter": K obstacles as "mixed", strewn anywhere in the rectangle holding the
  start and the goal, grown by 1 m (the suite's --k gives K: 10 and 20).
- "people": K people (cylinders 0.25 m x 1.7 m) crossing the path at 0.2-0.6 m/s,
  timed to meet the robot (`people`), no static obstacle.
(`scene_structures` builds the shelf and the wall, all of axis-aligned boxes.)

Determinism: the start and goal come from `default_rng(seed)` alone, so every K and
every family of one seed in the 8 m room share them (the shelf changes only the
goal's height); the warehouse's from `default_rng([seed, family id, 0])`. The fixed
structure (racks, shelf, wall), then the obstacles, come from
`default_rng([seed, family id])`, drawn one after the other, so the scene with K = 3
holds the K = 1 scene's obstacle plus two more; a family's id is its place in
FAMILIES, counted from 1 (new families go at the end). A scene is plain scenario
data (`scene_data`), a checked `Scenario` (`make_scene`) or a YAML file that
`mmdrake run` replays (`write_scene`).

`reachable` (`mmdrake.tools.reachability`) classifies failures as "unreachable":
the cheap necessary conditions (the goal's height, a base position in reach
connected to the start), then a collision-free final pose found by inverse
kinematics (`mmdrake.sim.feasibility`) when obstacles are near the goal.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from mmdrake.core.robot import (
    BASE_RADIUS,
    DRIVE_SPEED_LIMIT,
    STEER_RATE_LIMIT,
    fold_line_angle,
    horizontal_reach,
)
from mmdrake.outputs.files import write_text
from mmdrake.pilot.navigator import BaseMap, Navigator
from mmdrake.sim import config as sc
from mmdrake.sim import loading
from mmdrake.tools import people as crowd
from mmdrake.tools import scene_structures as structures
from mmdrake.tools.reachability import (  # noqa: F401 - the suite's checks
    arm_reachable,
    base_reachable,
    final_pose,
    obstacles_of,
    reachable,
)

_obstacles = obstacles_of  # the scene's obstacles as dataclasses (its older name)

OPEN_FAMILIES = ("mixed", "spheres", "floor")  # the 8 m room
CONFINED_FAMILIES = ("shelf", "doorway", "clutter")  # the 8 m room too
MOVING_FAMILIES = ("people",)  # the 8 m room, people crossing (`people`)
FAMILIES = (*OPEN_FAMILIES, "warehouse", *CONFINED_FAMILIES, *MOVING_FAMILIES)
# Families whose scenes hold fixed structure: their K = 0 scenes differ.
STRUCTURED_FAMILIES = ("warehouse", "shelf", "doorway")
_OBSTACLE_KINDS = {"warehouse": "floor", "shelf": "floor", "doorway": "floor",
                   "clutter": "mixed"}
_FAMILY_ID = {name: i + 1 for i, name in enumerate(FAMILIES)}

ROOM = 8.0                      # m, square room
START_MARGIN = 1.0              # m, start base centre this far from the walls
GOAL_MARGIN = 0.5               # m, goal this far from the walls
GOAL_DISTANCE = (2.0, 5.0)      # m, horizontal distance start base -> goal
GOAL_HEIGHT = (0.4, 0.9)        # m, pickable heights
OBSTACLE_SIZE = (0.1, 0.25)     # m, radius or half edge
FLOOR_HEIGHT = (0.3, 1.2)       # m, height of a floor-standing obstacle
SPHERE_CENTRE_HEIGHT = (0.3, 1.3)  # m
PATH_SPAN = (0.15, 0.85)        # fraction of the straight path where obstacles go
PATH_OFFSET = 0.45              # m, at most this far to the side of the path
START_CLEARANCE = 0.15          # m, from the base footprint at the start
GOAL_CLEARANCE = 0.15           # m, from the goal point
PAPER_ARM = {"waist": -0.6, "shoulder": 0.15, "elbow": 0.3, "wrist_tilt": 0.3,
             "wrist_twist": 0.0}
COLORS = {"Sphere": [0.35, 0.55, 0.75, 1.0], "Box": [0.60, 0.42, 0.28, 1.0],
          "Cylinder": [0.55, 0.50, 0.35, 1.0]}
_MAX_TRIES = 200
MAX_K = 50

WAREHOUSE = 40.0                # m, square hall
WAREHOUSE_CORNER = (1.5, 6.0)   # m, start (and, mirrored, goal) x and y range
RACK_ROWS = (10.0, 20.0, 30.0)  # m, y of each row's centre line
RACK_DEPTH, RACK_HEIGHT = 1.0, 2.0  # m
RACK_GAP = 2.5                  # m, the width of a gap between racks
RACK_GAPS_APART = 8.0           # m, at least between a row's two gaps
RACK_COLOR = [0.45, 0.45, 0.50, 1.0]


def _check_args(seed, k: int, family: str):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"scene seed must be a non-negative integer, got {seed!r}")
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= MAX_K:
        raise ValueError(f"obstacle count K must be an integer in [0, {MAX_K}], got {k!r}")
    if family not in FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; use one of "
                         f"{', '.join(FAMILIES)}")


def _warehouse_start_and_goal(seed: int):
    rng = np.random.default_rng([seed, _FAMILY_ID["warehouse"], 0])
    start = rng.uniform(*WAREHOUSE_CORNER, size=2)
    steer = float(rng.uniform(-math.pi, math.pi))
    goal_xy = WAREHOUSE - rng.uniform(*WAREHOUSE_CORNER, size=2)
    return start, steer, np.array([*goal_xy, float(rng.uniform(0.5, 0.9))])


def _racks(rng) -> list[dict]:
    """The warehouse's rows of racks: each row a wall of boxes with two gaps."""
    racks = []
    for row, y in enumerate(RACK_ROWS):
        while True:
            gaps = np.sort(rng.uniform(4.0, WAREHOUSE - 4.0, size=2))
            if gaps[1] - gaps[0] >= RACK_GAPS_APART:
                break
        edges = [0.0, gaps[0] - RACK_GAP / 2, gaps[0] + RACK_GAP / 2,
                 gaps[1] - RACK_GAP / 2, gaps[1] + RACK_GAP / 2, WAREHOUSE]
        for i, (a, b) in enumerate(zip(edges[0::2], edges[1::2], strict=True)):
            racks.append({"name": f"rack_{row}_{i}",
                          "shape": {"__tag__": "Box", "size": [round(b - a, 4),
                                                               RACK_DEPTH, RACK_HEIGHT]},
                          "position": [round((a + b) / 2, 4), y, RACK_HEIGHT / 2],
                          "color": list(RACK_COLOR)})
    return racks


def _start_and_goal(seed: int):
    rng = np.random.default_rng(seed)
    start = rng.uniform(START_MARGIN, ROOM - START_MARGIN, size=2)
    steer = float(rng.uniform(-math.pi, math.pi))
    lo, hi = GOAL_MARGIN, ROOM - GOAL_MARGIN
    for _ in range(_MAX_TRIES):
        distance = rng.uniform(*GOAL_DISTANCE)
        angle = rng.uniform(-math.pi, math.pi)
        goal_xy = start + distance * np.array([math.cos(angle), math.sin(angle)])
        if lo <= goal_xy[0] <= hi and lo <= goal_xy[1] <= hi:
            break
    else:  # pragma: no cover - the room always holds a 2 m step from a start
        raise RuntimeError(f"seed {seed}: no goal fits in the room")
    z = float(rng.uniform(*GOAL_HEIGHT))
    return start, steer, np.array([goal_xy[0], goal_xy[1], z])


def _footprint_radius(ob: dict) -> float:
    """Radius of a circle holding the obstacle's horizontal footprint."""
    shape = ob["shape"]
    if shape["__tag__"] == "Box":
        return math.hypot(shape["size"][0], shape["size"][1]) / 2
    return shape["radius"]


def _draw_obstacle(rng, family: str, start, goal, area=None) -> dict:
    """One obstacle near the straight path, or anywhere in `area` ([[x0, x1],
    [y0, y1]]) when given (not yet checked against anything)."""
    kind = {"spheres": "Sphere", "floor": ("Box", "Cylinder")[rng.integers(2)],
            "mixed": ("Sphere", "Box", "Cylinder")[rng.integers(3)]}[family]
    if area is None:
        t = rng.uniform(*PATH_SPAN)
        offset = rng.uniform(-PATH_OFFSET, PATH_OFFSET)
        path = goal[:2] - start
        normal = np.array([-path[1], path[0]]) / np.linalg.norm(path)
        xy = start + t * path + offset * normal
    else:
        xy = rng.uniform(area[:, 0], area[:, 1])
    size = rng.uniform(*OBSTACLE_SIZE)
    if kind == "Sphere":
        z = rng.uniform(*SPHERE_CENTRE_HEIGHT)
        shape = {"__tag__": "Sphere", "radius": round(float(size), 4)}
    elif kind == "Box":
        other = rng.uniform(*OBSTACLE_SIZE)
        height = rng.uniform(*FLOOR_HEIGHT)
        z = height / 2
        shape = {"__tag__": "Box", "size": [round(float(2 * size), 4),
                                            round(float(2 * other), 4),
                                            round(float(height), 4)]}
    else:
        height = rng.uniform(*FLOOR_HEIGHT)
        z = height / 2
        shape = {"__tag__": "Cylinder", "radius": round(float(size), 4),
                 "length": round(float(height), 4)}
    return {"shape": shape, "position": [round(float(xy[0]), 4),
                                         round(float(xy[1]), 4), round(float(z), 4)],
            "color": list(COLORS[kind])}


def _obstacle_object(ob: dict) -> sc.Obstacle:
    shape = ob["shape"]
    kind = shape["__tag__"]
    if kind == "Sphere":
        solid = sc.Sphere(radius=shape["radius"])
    elif kind == "Box":
        solid = sc.Box(size=list(shape["size"]))
    else:
        solid = sc.Cylinder(radius=shape["radius"], length=shape["length"])
    return sc.Obstacle(name=ob.get("name", ""), shape=solid,
                       position=list(ob["position"]))


def _acceptable(ob: dict, placed: list[dict], start, goal) -> bool:
    """Not over the start footprint, not near the goal point, no overlap with `placed`."""
    xy = np.asarray(ob["position"][:2])
    r = _footprint_radius(ob)
    if np.linalg.norm(xy - start) < BASE_RADIUS + START_CLEARANCE + r:
        return False
    if sc.point_in_obstacle(goal, _obstacle_object(ob), margin=GOAL_CLEARANCE):
        return False
    for other in placed:
        gap = np.linalg.norm(xy - np.asarray(other["position"][:2]))
        if gap < r + _footprint_radius(other) + 0.05:
            return False
    return True


def _structure(family: str, rng, start, goal):
    """The family's fixed obstacles, the goal (the shelf sets its height) and the
    keep-out rectangles of its random obstacles (None: the open families' rule)."""
    if family == "warehouse":
        return _racks(rng), goal, None
    if family in ("shelf", "doorway"):
        build = structures.shelf if family == "shelf" else structures.doorway
        return build(rng, start, goal, ROOM)
    return [], goal, ([] if family == "clutter" else None)


def _place(rng, k: int, family: str, start, goal, fixed, keep_out) -> list[dict]:
    """K obstacles, drawn one after the other (so K = 3 holds the K = 1 scene's)."""
    kinds = _OBSTACLE_KINDS.get(family, family)
    area = structures.clutter_area(start, goal, ROOM) if family == "clutter" else None
    obstacles: list[dict] = []
    while len(obstacles) < k:
        for attempt in range(_MAX_TRIES):
            ob = _draw_obstacle(rng, kinds, start, goal, area)
            others = fixed + obstacles if keep_out is None else obstacles
            # Obstacles may overlap one another when the path is crowded.
            if _acceptable(ob, others if attempt < _MAX_TRIES // 2 else [],
                           start, goal) and (keep_out is None or structures.clear_of(
                               ob["position"][:2], _footprint_radius(ob), keep_out)):
                break
        else:  # pragma: no cover - the corridor is never covered by start and goal
            raise RuntimeError(f"cannot place obstacle {len(obstacles)}")
        obstacles.append({"name": f"{ob['shape']['__tag__'].lower()}_{len(obstacles)}",
                          **ob})
    return obstacles


def scene_data(seed: int, k: int, family: str = "mixed") -> dict:
    """The scene of `seed` with `k` obstacles as raw scenario data (a dict)."""
    _check_args(seed, k, family)
    seed, k = int(seed), int(k)
    hall = family == "warehouse"
    start, steer, goal = _warehouse_start_and_goal(seed) if hall else \
        _start_and_goal(seed)
    rng = np.random.default_rng([seed, _FAMILY_ID[family]])
    fixed, goal, keep_out = _structure(family, rng, start, goal)
    try:
        obstacles = (_crossing(rng, k, start, steer, goal) if family == "people"
                     else _place(rng, k, family, start, goal, fixed, keep_out))
    except RuntimeError as e:  # pragma: no cover
        raise RuntimeError(f"seed {seed}: {e}") from None
    room = WAREHOUSE if hall else ROOM
    return {
        "name": scene_name(seed, k, family),
        "description": f"mmdrake bench scene: seed {seed}, {k} obstacles, "
                       f"family {family}",
        "start": {"base_x": round(float(start[0]), 4),
                  "base_y": round(float(start[1]), 4),
                  "steer": round(steer, 4), **PAPER_ARM},
        "goal": [round(float(v), 4) for v in goal],
        "obstacles": fixed + obstacles,
        "room": {"size": [room, room]},
        "duration": 120.0 if hall else 30.0,
        "control_period": 0.01,
        "seed": seed,
    }


def _crossing(rng, k: int, start, steer: float, goal) -> list[dict]:
    """The people family's K people, timed by the steering bound to each crossing."""
    def meet_time(point) -> float:
        at = {"start": {"base_x": float(start[0]), "base_y": float(start[1]),
                        "steer": steer}, "goal": [float(point[0]), float(point[1]), 2.0]}
        return steering_time_lower_bound(at)

    return crowd.crossing_people(rng, k, start, goal, ROOM, meet_time)


def scene_name(seed: int, k: int, family: str = "mixed") -> str:
    return f"scene_{family}_s{seed}_k{k}"


def deep_merge(base: dict, overrides: dict) -> dict:
    """A copy of `base` with `overrides` merged in, mappings key by key."""
    out = copy.deepcopy(base)
    for key, value in (overrides or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) \
                and "__tag__" not in value:
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def make_scene(seed: int, k: int, family: str = "mixed",
               overrides: dict | None = None) -> sc.Scenario:
    """The checked Scenario of a scene, with optional overrides (a controller variant).

    Raises ScenarioError when the overrides do not fit the scenario schema. Goals
    the arm cannot reach are let stand (`allow_unreachable`): the suite counts them
    as unreachable, where `mmdrake run` refuses them.
    """
    data = deep_merge(scene_data(seed, k, family), overrides or {})
    return loading.scenario_from_data(data, source=scene_name(seed, k, family),
                                 allow_unreachable=True)


def scene_yaml(data: dict) -> str:
    """Scenario data as a YAML file `mmdrake run` loads (shapes as `!Tag {...}`)."""
    head = f"# {data.get('description', '')}\n# replay: mmdrake run <this file>\n"
    return head + loading.dump_tagged(data, sort_keys=False)


def write_scene(path: str | Path, seed: int, k: int, family: str = "mixed",
                overrides: dict | None = None) -> Path:
    """Writes one scene (with optional overrides) as a scenario YAML file, atomically."""
    data = deep_merge(scene_data(seed, k, family), overrides or {})
    loading.scenario_from_data(data, source=scene_name(seed, k, family),  # checked first
                          allow_unreachable=True)
    return write_text(path, scene_yaml(data))


def time_lower_bound(data: dict) -> float:
    """A lower bound on the time to goal (s): the base must cover the horizontal
    distance to the goal less the arm's reach at the goal height, at top speed."""
    start = np.array([data["start"]["base_x"], data["start"]["base_y"]])
    goal = np.asarray(data["goal"], dtype=float)
    distance = float(np.linalg.norm(goal[:2] - start)) - horizontal_reach(goal[2])
    return max(distance, 0.0) / DRIVE_SPEED_LIMIT


def steering_time_lower_bound(data: dict) -> float:
    """A lower bound on the time to goal (s) that counts the wheels' start angle
    (the synchro-drive drives along its wheels, either way, and steers at most
    STEER_RATE_LIMIT); at least `time_lower_bound`, equal to it with the wheels
    on the goal's line.

    Why it bounds: e, the unit vector from the base's start p0 toward the goal g;
    any base position p from which the arm reaches the goal has
    e . (p - p0) >= |g - p0| - reach = D (triangle inequality). The base's rate of
    progress along e is u cos(s - angle(e)) <= V cos(phi(t)), phi the angle
    between the wheels' line and e, folded into [0, pi/2], and phi(t) >=
    max(phi0 - w t, 0). So the progress by time T is at most
    the integral of V cos(max(phi0 - w t, 0)) over [0, T], which must reach D.
    """
    start = np.array([data["start"]["base_x"], data["start"]["base_y"]])
    goal = np.asarray(data["goal"], dtype=float)
    need = DRIVE_SPEED_LIMIT * time_lower_bound(data)
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    phi = abs(fold_line_angle(bearing - data["start"]["steer"]))
    v, w = DRIVE_SPEED_LIMIT, STEER_RATE_LIMIT
    turning = v * math.sin(phi) / w  # progress while the wheels come onto the line
    if need >= turning:
        return phi / w + (need - turning) / v
    return (phi - math.asin(math.sin(phi) - need * w / v)) / w


# The 8-connected grid's path is at most this much longer than the straight one.
_GRID_DETOUR = 1.0 / math.cos(math.pi / 8)


def route_time_lower_bound(data: dict, cell: float = 0.05) -> float | None:
    """A lower bound on the time to goal (s) that counts the obstacles: the base's
    shortest collision-free route to within the arm's reach of the goal (the
    navigator's cost-to-go with no clearance penalty, divided by the 8-connected
    grid's worst detour, 1.082), at top speed; at least `time_lower_bound`. None
    when no route exists."""
    start = (data["start"]["base_x"], data["start"]["base_y"])
    room = data["room"]["size"][0]
    cell = max(cell, room / 400)  # at most 400 x 400 cells
    nav = Navigator(BaseMap(obstacles_of(data), 0.0, room, cell), data["goal"],
                    penalty=0.0, slack=0.0, only_from=start)
    length = nav.cost_at(*start)
    if not np.isfinite(length):
        return None
    return max(length / _GRID_DETOUR / DRIVE_SPEED_LIMIT, time_lower_bound(data))
