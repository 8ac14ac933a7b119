"""The "people" scene family (issue 21): people crossing the robot's way.

Each of K people is a cylinder of PERSON_RADIUS, PERSON_HEIGHT tall, walking a
straight line across the start-goal line at a speed drawn from PERSON_SPEED,
timed to meet the robot: it crosses the line at the instant the robot, driving
the straight line at top speed with its wheels turned first
(`scenes.steering_time_lower_bound`'s bound), would be at the crossing point,
times a factor drawn from MEET_FACTOR (the robot is slower than the bound). Its
path (`obstacles[i].path`) starts WALK_BEFORE before that point in time (or at
the room's edge), held there until then, and ends WALK_AFTER past it, held there.

The people are drawn one after the other from the family's generator, so the
scene with K = 2 holds the K = 1 scene's person. A scene's speed band
(`speed_band`) is its fastest person's: the bench reports them apart.
"""

from __future__ import annotations

import math

import numpy as np

PERSON_RADIUS = 0.25  # m
PERSON_HEIGHT = 1.7  # m
PERSON_SPEED = (0.2, 0.6)  # m/s
CROSS_AT = (0.3, 0.7)  # fraction of the start-goal line where a person crosses it
CROSS_ANGLE = (60.0, 120.0)  # deg, the walk's angle to the start-goal line
MEET_FACTOR = (1.0, 1.6)  # the crossing time over the robot's bound to the point
WALK_BEFORE = 3.0  # m, the walk starts at most this far before the crossing
WALK_AFTER = 2.5  # m, and ends this far past it
START_FREE = 1.3  # m, a walk starts this far from the base's start at least
GOAL_FREE = 1.0  # m, and ends this far from the goal
WALL_MARGIN = 0.3  # m, a person's centre stays this far inside the room
SLOW_BAND = 0.4  # m/s, the speed band's limit (the targets differ there)
MAX_TRIES = 200
COLOR = [0.80, 0.35, 0.45, 1.0]


def _inside(point, direction, length: float, room: float) -> float:
    """The largest l <= length with point + l direction in the room's margin."""
    lo, hi = WALL_MARGIN, room - WALL_MARGIN
    best = length
    for axis in range(2):
        d = direction[axis]
        if abs(d) < 1e-12:
            continue
        wall = hi if d > 0 else lo
        best = min(best, (wall - point[axis]) / d)
    return max(best, 0.0)


def crossing_people(rng, k: int, start, goal, room: float, meet_time) -> list[dict]:
    """K people as scenario obstacles (plain data, each with a `path`);
    `meet_time(point)` is the robot's bound (s) to reach `point` (x, y)."""
    start, goal = np.asarray(start, dtype=float), np.asarray(goal[:2], dtype=float)
    line = goal - start
    people = []
    for _ in range(MAX_TRIES * k):
        if len(people) == k:
            break
        person = _draw(rng, len(people), start, line, room, meet_time)
        a, b = (np.asarray(p[:2]) for p in person["path"]["positions"])
        if (np.linalg.norm(a - start) >= START_FREE
                and np.linalg.norm(b - goal) >= GOAL_FREE):
            people.append(person)
    if len(people) < k:  # pragma: no cover - some walk always fits
        raise RuntimeError(f"cannot place person {len(people)}")
    return people


def _draw(rng, i: int, start, line, room: float, meet_time) -> dict:
    """One person (not yet checked against the start and the goal)."""
    cross = start + rng.uniform(*CROSS_AT) * line
    angle = math.atan2(line[1], line[0]) + math.radians(
        rng.uniform(*CROSS_ANGLE)) * (1 if rng.integers(2) else -1)
    speed = float(rng.uniform(*PERSON_SPEED))
    meet = meet_time(cross) * float(rng.uniform(*MEET_FACTOR))
    direction = np.array([math.cos(angle), math.sin(angle)])
    before = _inside(cross, -direction, min(WALK_BEFORE, speed * meet), room)
    after = _inside(cross, direction, WALK_AFTER, room)
    a, b = cross - before * direction, cross + after * direction
    t_a, t_b = meet - before / speed, meet + after / speed
    z = PERSON_HEIGHT / 2
    return {
        "name": f"person_{i}",
        "shape": {"__tag__": "Cylinder", "radius": PERSON_RADIUS,
                  "length": PERSON_HEIGHT},
        "position": [round(float(a[0]), 4), round(float(a[1]), 4), z],
        "color": list(COLOR),
        "path": {"times": [round(t_a, 4), round(t_b, 4)],
                 "positions": [[round(float(a[0]), 4), round(float(a[1]), 4), z],
                               [round(float(b[0]), 4), round(float(b[1]), 4), z]]}}


def speed(ob: dict) -> float:
    """A person's walking speed (m/s) from its path."""
    (t_a, t_b), (a, b) = ob["path"]["times"], ob["path"]["positions"]
    return float(math.dist(a, b) / (t_b - t_a)) if t_b > t_a else 0.0


def speed_band(data: dict) -> str | None:
    """The scene's band by its fastest person: "<0.4" or "0.4-0.6" (None without)."""
    speeds = [speed(ob) for ob in data["obstacles"] if ob.get("path")]
    if not speeds:
        return None
    return f"<{SLOW_BAND:g}" if max(speeds) < SLOW_BAND else f"{SLOW_BAND:g}-0.6"
