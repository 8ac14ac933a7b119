"""Checking a scenario's values for sense: one ScenarioError naming the field.

The limits of `mmdrake.sim.limits` (run length, step count, room, obstacles, seed,
tolerance), a name that is a plain file name, positive sizes, finite numbers,
every position inside the room, a goal the arm reaches from some base position
clear of the base, a start within the joint limits and clear of the walls, known
modes, damping that is positive. Runs again after command-line overrides.
"""

import dataclasses
import math

from mmdrake.core.robot import (
    BASE_RADIUS,
    JOINTS,
    MIN_CONTACT_FREE_GOAL_HEIGHT,
    REACH,
    SHOULDER_HEIGHT,
    horizontal_reach,
)
from mmdrake.sim import limits
from mmdrake.sim.config import (
    CIRCULATION_SENSES,
    METHODS,
    PERCEPTION_SOURCES,
    Box,
    Cylinder,
    DampingConfig,
    Scenario,
    ScenarioError,
    is_moving,
    pilot_on,
    point_in_obstacle,
)
from mmdrake.sim.limits import shorten
from mmdrake.sim.obstacle_motion import ObstacleTrajectory


def _require(ok: bool, source: str, path: str, problem: str):
    if not ok:
        raise ScenarioError(source, path, problem)


def _finite_vector(values, n: int, source: str, path: str):
    _require(len(values) == n, source, path, f"needs {n} numbers, got {len(values)}")
    for i, v in enumerate(values):
        _require(math.isfinite(v), source, f"{path}[{i}]",
                 f"must be a finite number, got {v}")


def _all_floats_finite(obj, path: str, source: str):
    """Catches NaN, infinity and numbers past limits.MAX_NUMBER anywhere, also in
    data built in Python."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            sub = f"{path}.{f.name}" if path else f.name
            _all_floats_finite(getattr(obj, f.name), sub, source)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _all_floats_finite(v, f"{path}[{i}]", source)
    elif isinstance(obj, float):
        _require(math.isfinite(obj), source, path, f"must be a finite number, got {obj}")
        _require(abs(obj) <= limits.MAX_NUMBER or path in limits.OWN_LIMIT_FIELDS,
                 source, path,
                 f"must be at most {limits.MAX_NUMBER:g} in magnitude, got {obj:g}")


def plain_name_problem(name: str) -> str | None:
    """Why `name` cannot be an output folder's name, or None: a plain file name."""
    if not name.strip():
        return "is empty"
    if len(name) > limits.MAX_NAME:
        return f"has {len(name)} characters; at most {limits.MAX_NAME} (limits.MAX_NAME)"
    if name in (".", "..") or any(c in name for c in "/\\"):
        return "must be a plain file name (no '/', '\\', '.' or '..'), the run's folder"
    if any(not c.isprintable() for c in name) or name != name.strip():
        return "must be printable, without control characters or surrounding spaces"
    return None


def _check_run(s: Scenario, source: str):
    """The run's length, rate, seed and name within the limits."""
    problem = plain_name_problem(s.name) if s.name else None  # "": not named yet
    _require(problem is None, source, "name", f"{shorten(s.name)} {problem}")
    _require(0 < s.duration <= limits.MAX_DURATION, source, "duration",
             f"must be positive and at most {limits.MAX_DURATION:g} s "
             f"(limits.MAX_DURATION), got {s.duration:g}")
    lo, hi = limits.MIN_CONTROL_PERIOD, limits.MAX_CONTROL_PERIOD
    _require(lo <= s.control_period <= hi, source, "control_period",
             f"must be in [{lo:g}, {hi:g}] s (limits.MIN/MAX_CONTROL_PERIOD), "
             f"got {s.control_period:g}")
    _require(s.control_period <= s.duration, source, "control_period",
             f"must be at most the duration ({s.duration:g} s), got {s.control_period:g}")
    steps = s.duration / s.control_period
    _require(steps <= limits.MAX_STEPS, source, "duration",
             f"{s.duration:g} s at {s.control_period:g} s a step is {steps:.0f} steps; "
             f"at most {limits.MAX_STEPS} (limits.MAX_STEPS)")
    _require(s.seed >= 0, source, "seed", f"must not be negative, got {shorten(s.seed)}")
    _require(s.seed <= limits.MAX_SEED, source, "seed", f"must be at most "
             f"{limits.MAX_SEED} (limits.MAX_SEED), got {shorten(s.seed)}")


def _check_room(s: Scenario, source: str):
    """The room's sides: positive, at most the limit (a lower one with the pilot)."""
    _finite_vector(s.room.size, 2, source, "room.size")
    side, why = limits.MAX_ROOM_SIDE, "limits.MAX_ROOM_SIDE"
    if pilot_on(s):
        side = limits.MAX_PILOT_ROOM_SIDE
        why = ("limits.MAX_PILOT_ROOM_SIDE: the pilot's planner grid; "
               "`pilot: {enabled: false}` allows up to "
               f"{limits.MAX_ROOM_SIDE:g} m")
    for i, v in enumerate(s.room.size):
        _require(v > 0, source, f"room.size[{i}]", f"must be positive, got {v}")
        _require(v <= side, source, f"room.size[{i}]",
                 f"must be at most {side:g} m ({why}), got {v:g}")


def _inside_room(p, s: Scenario) -> bool:
    return 0 <= p[0] <= s.room.size[0] and 0 <= p[1] <= s.room.size[1]


def _check_goal(s: Scenario, robot, source: str, allow_unreachable: bool):
    """A goal inside the room, within the arm's reach of some base position that
    fits the room, and (unless allowed) high enough to reach clear of the base."""
    _finite_vector(s.goal, 3, source, "goal")
    x, y, z = s.goal
    sx, sy = s.room.size
    top = SHOULDER_HEIGHT + REACH
    _require(_inside_room(s.goal, s), source, "goal",
             f"({x:g}, {y:g}) is outside the room [0, {sx:g}] x [0, {sy:g}] (room.size)")
    _require(z >= 0, source, "goal", f"z = {z} m is below the floor")
    _require(z <= top, source, "goal",
             f"z = {z} m is out of reach: the gripper tip reaches at most "
             f"{top:.3f} m (shoulder {SHOULDER_HEIGHT} m + arm {REACH:.3f} m)")
    if allow_unreachable:
        return
    _require(z >= MIN_CONTACT_FREE_GOAL_HEIGHT, source, "goal",
             f"z = {z:g} m is below {MIN_CONTACT_FREE_GOAL_HEIGHT} m, the lowest height "
             "the gripper tip reaches without the arm touching the base")
    # The base's centre stays BASE_RADIUS inside the walls and in its joints' range.
    (lx, hx), (ly, hy) = ((robot.q_lower[robot.q_index[n]], robot.q_upper[robot.q_index[n]])
                          for n in ("base_x", "base_y"))
    bx = min(max(x, BASE_RADIUS, lx), sx - BASE_RADIUS, hx)
    by = min(max(y, BASE_RADIUS, ly), sy - BASE_RADIUS, hy)
    reach = horizontal_reach(z)
    gap = math.hypot(x - bx, y - by)
    _require(gap <= reach, source, "goal",
             f"({x:g}, {y:g}, {z:g}) is out of reach from every base position in the "
             f"room: the arm reaches {reach:.3f} m out at that height, the nearest base "
             f"centre is {gap:.3f} m away")


def _check_obstacles(s: Scenario, source: str):
    _require(len(s.obstacles) <= limits.MAX_OBSTACLES, source, "obstacles",
             f"{len(s.obstacles)} obstacles; at most {limits.MAX_OBSTACLES} "
             "(limits.MAX_OBSTACLES)")
    given = {}
    for i, ob in enumerate(s.obstacles):
        if ob.name:
            _require(ob.name.isprintable() and ob.name == ob.name.strip()
                     and len(ob.name) <= limits.MAX_NAME, source, f"obstacles[{i}].name",
                     f"{shorten(ob.name)} must be printable, without surrounding spaces, "
                     f"at most {limits.MAX_NAME} characters")
            _require(ob.name not in given, source, f"obstacles[{i}].name",
                     f"'{ob.name}' is used twice (obstacles[{given.get(ob.name)}] and "
                     f"obstacles[{i}])")
            given[ob.name] = i
    moving = sum(is_moving(ob) for ob in s.obstacles)
    _require(moving <= limits.MAX_MOVING_OBSTACLES, source, "obstacles",
             f"{moving} moving obstacles; at most {limits.MAX_MOVING_OBSTACLES} "
             "(limits.MAX_MOVING_OBSTACLES)")
    for i, ob in enumerate(s.obstacles):
        if not ob.name:
            ob.name = f"obstacle_{i}"
            _require(ob.name not in given, source, f"obstacles[{i}].name",
                     f"not given, and its default '{ob.name}' is the name of "
                     f"obstacles[{given.get(ob.name)}]: name it")
        _check_obstacle(s, i, ob, source)


def _check_obstacle(s: Scenario, i: int, ob, source: str):
    p = f"obstacles[{i}]"
    _finite_vector(ob.position, 3, source, f"{p}.position")
    _require(_inside_room(ob.position, s), source, f"{p}.position",
             f"({ob.position[0]:g}, {ob.position[1]:g}) is outside the room "
             f"[0, {s.room.size[0]:g}] x [0, {s.room.size[1]:g}] (room.size)")
    _finite_vector(ob.color, 4, source, f"{p}.color")
    for j, c in enumerate(ob.color):
        _require(0 <= c <= 1, source, f"{p}.color[{j}]", f"must be in [0, 1], got {c}")
    shape = ob.shape
    if isinstance(shape, Box):
        _finite_vector(shape.size, 3, source, f"{p}.shape.size")
        for j, v in enumerate(shape.size):
            _require(v > 0, source, f"{p}.shape.size[{j}]",
                     f"must be positive, got {v}")
    else:
        _require(shape.radius > 0, source, f"{p}.shape.radius",
                 f"must be positive, got {shape.radius}")
        if isinstance(shape, Cylinder):
            _require(shape.length > 0, source, f"{p}.shape.length",
                     f"must be positive, got {shape.length}")
    if is_moving(ob):
        _check_motion(s, ob, p, source)
        return
    _require(not point_in_obstacle(s.goal, ob), source, "goal",
             f"lies inside obstacle '{ob.name}'")


def _check_motion(s: Scenario, ob, p: str, source: str):
    """A moving obstacle: a velocity or a path, not both; a path's times
    increasing and its points finite, within the room and limits.MAX_PATH_POINTS;
    its speed at most limits.MAX_OBSTACLE_SPEED; not in dynamic mode."""
    _require(ob.velocity is None or ob.path is None, source, f"{p}.path",
             "give a velocity or a path, not both")
    _require(not s.dynamics.enabled, source, f"{p}.{'path' if ob.path else 'velocity'}",
             "moving obstacles are not supported in dynamic mode (dynamics.enabled)")
    top = limits.MAX_OBSTACLE_SPEED
    if ob.velocity is not None:
        _finite_vector(ob.velocity, 3, source, f"{p}.velocity")
        speed = math.hypot(*ob.velocity)
        _require(speed <= top, source, f"{p}.velocity", f"{speed:g} m/s is faster than "
                 f"{top:g} m/s (limits.MAX_OBSTACLE_SPEED)")
        return
    times, points = ob.path.times, ob.path.positions
    _require(2 <= len(times) <= limits.MAX_PATH_POINTS, source, f"{p}.path.times",
             f"needs 2 to {limits.MAX_PATH_POINTS} times (limits.MAX_PATH_POINTS), "
             f"got {len(times)}")
    _require(len(points) == len(times), source, f"{p}.path.positions",
             f"needs one position a time ({len(times)}), got {len(points)}")
    for j, point in enumerate(points):
        _finite_vector(point, 3, source, f"{p}.path.positions[{j}]")
        _require(_inside_room(point, s), source, f"{p}.path.positions[{j}]",
                 f"({point[0]:g}, {point[1]:g}) is outside the room "
                 f"[0, {s.room.size[0]:g}] x [0, {s.room.size[1]:g}] (room.size)")
    for j in range(1, len(times)):
        dt = times[j] - times[j - 1]
        _require(dt > 0, source, f"{p}.path.times[{j}]",
                 f"must be after the one before ({times[j - 1]:g} s), got {times[j]:g}")
        speed = math.dist(points[j], points[j - 1]) / dt
        _require(speed <= top, source, f"{p}.path", f"{speed:g} m/s from "
                 f"{times[j - 1]:g} s to {times[j]:g} s is faster than {top:g} m/s "
                 "(limits.MAX_OBSTACLE_SPEED)")
    ob.position = ObstacleTrajectory(ob).position(0.0).tolist()  # where it starts


def _check_start(s: Scenario, robot, source: str):
    start = dataclasses.asdict(s.start)
    for name in JOINTS:
        q = robot.q_index[name]
        lo, hi = robot.q_lower[q], robot.q_upper[q]
        _require(lo <= start[name] <= hi, source, f"start.{name}",
                 f"{start[name]} is outside the joint limits [{lo:.4g}, {hi:.4g}]")
    bx, by = s.start.base_x, s.start.base_y
    _require(BASE_RADIUS <= bx <= s.room.size[0] - BASE_RADIUS
             and BASE_RADIUS <= by <= s.room.size[1] - BASE_RADIUS, source,
             "start", f"the base at ({bx}, {by}) does not fit inside the room "
             f"{s.room.size}")


def validate(s: Scenario, source: str = "<scenario>", *,
             allow_unreachable: bool = False) -> None:
    """Checks the values for sense; raises ScenarioError naming the field.

    `allow_unreachable`: a goal the arm cannot reach from any base position is
    let stand (the success suite counts such scenes)."""
    from mmdrake.core.robot import make_robot_plant

    _all_floats_finite(s, "", source)
    _, robot = make_robot_plant()
    _require(s.method in METHODS, source, "method",
             f"unknown method {shorten(s.method)}; use one of {', '.join(METHODS)}")
    _check_run(s, source)
    _check_room(s, source)
    _check_goal(s, robot, source, allow_unreachable)
    _check_obstacles(s, source)
    _check_start(s, robot, source)
    _check_controller(s.controller, source)
    _check_extensions(s.extensions, s.controller.avoid_obstacles.influence, source)
    p = s.pilot
    for key in ("patience", "give_up_after"):
        _require(getattr(p, key) > 0, source, f"pilot.{key}",
                 f"must be positive, got {getattr(p, key)}")

    st = s.stop
    _require(st.goal_tolerance >= limits.MIN_GOAL_TOLERANCE, source,
             "stop.goal_tolerance", f"must be at least {limits.MIN_GOAL_TOLERANCE:g} m "
             f"(limits.MIN_GOAL_TOLERANCE), got {st.goal_tolerance:g}")
    _require(st.stuck_time > 0, source, "stop.stuck_time",
             f"must be positive, got {st.stuck_time}")
    _require(st.stuck_progress >= 0, source, "stop.stuck_progress",
             f"must not be negative, got {st.stuck_progress}")
    _check_dynamics(s, source)
    _require(s.perception.source in PERCEPTION_SOURCES, source, "perception.source",
             f"must be one of {', '.join(PERCEPTION_SOURCES)}, got "
             f"{shorten(s.perception.source)}")


def _check_dynamics(s: Scenario, source: str):
    """The payload within its limit (on or off: the pilot's damping reads it);
    with dynamics on, a plant step that divides the control period at least
    twice, and the plant steps within their limit."""
    d = s.dynamics
    _require(isinstance(d.enabled, bool), source, "dynamics.enabled",
             f"must be true or false, got {shorten(d.enabled)}")
    _require(0.0 <= d.payload <= limits.MAX_PAYLOAD, source, "dynamics.payload",
             f"must be in [0, {limits.MAX_PAYLOAD:g}] kg (limits.MAX_PAYLOAD), "
             f"got {d.payload:g}")
    if not d.enabled:
        return
    lo = limits.MIN_TIME_STEP
    _require(lo <= d.time_step <= s.control_period / 2, source, "dynamics.time_step",
             f"must be in [{lo:g} s (limits.MIN_TIME_STEP), half the control period "
             f"({s.control_period / 2:g} s)], got {d.time_step:g}")
    ratio = s.control_period / d.time_step
    _require(abs(ratio - round(ratio)) <= 1e-9 * ratio, source, "dynamics.time_step",
             f"must divide the control period ({s.control_period:g} s) into whole "
             f"steps, got {d.time_step:g}")
    steps = s.duration / d.time_step
    _require(steps <= limits.MAX_PLANT_STEPS, source, "duration",
             f"{s.duration:g} s at a {d.time_step:g} s plant step is {steps:.0f} plant "
             f"steps; at most {limits.MAX_PLANT_STEPS} (limits.MAX_PLANT_STEPS)")


def _check_controller(c, source: str):
    """The paper's layer: gains not negative, a threshold beyond the margin, a
    known profile, damping positive (paper 4.1-4.4)."""
    from mmdrake.core.avoid_static_obstacle import RepulsionProfile
    from mmdrake.core.damping import PiecewiseLinear

    for key in ("gain", "steer_gain"):
        v = getattr(c.move_to_goal, key)
        _require(v >= 0, source, f"controller.move_to_goal.{key}",
                 f"must not be negative, got {v}")
    a = c.avoid_obstacles
    for key in ("gain", "steer_gain"):
        v = getattr(a, key)
        _require(v >= 0, source, f"controller.avoid_obstacles.{key}",
                 f"must not be negative, got {v}")
    _require(a.influence > 0, source, "controller.avoid_obstacles.influence",
             f"the threshold must be positive, got {a.influence}")
    _require(a.influence <= limits.MAX_INFLUENCE, source,
             "controller.avoid_obstacles.influence", f"must be at most "
             f"{limits.MAX_INFLUENCE:g} m (limits.MAX_INFLUENCE), got {a.influence:g}")
    _require(0 <= a.margin < a.influence, source, "controller.avoid_obstacles.margin",
             f"must be in [0, influence = {a.influence}), got {a.margin}")
    _require(a.profile in RepulsionProfile.KINDS, source,
             "controller.avoid_obstacles.profile",
             f"unknown profile '{a.profile}'; use one of "
             f"{', '.join(RepulsionProfile.KINDS)}")
    for key in ("noise", "avoid_past"):
        v = getattr(c, key).gain
        _require(v >= 0, source, f"controller.{key}.gain",
                 f"must not be negative, got {v}")
    if c.damping is None:
        return
    for f in dataclasses.fields(DampingConfig):
        fn = getattr(c.damping, f.name)
        try:
            PiecewiseLinear(fn.distances, fn.values)
        except ValueError as e:
            raise ScenarioError(source, f"controller.damping.{f.name}", str(e)) from None


def _check_extensions(e, influence: float, source: str):
    """Beyond the paper: gains not negative, a known circulation sense, sliding
    with force steering, a threshold beyond the damper's clearance."""
    from mmdrake.extensions.velocity_damper import OBSTACLE_MARGIN

    for f in dataclasses.fields(e):
        v = getattr(e, f.name)
        if isinstance(v, float):
            _require(v >= 0, source, f"extensions.{f.name}",
                     f"must be zero or more, got {v}")
    _require(e.circulation_sense in CIRCULATION_SENSES, source,
             "extensions.circulation_sense",
             f"unknown sense '{e.circulation_sense}'; use one of "
             f"{', '.join(CIRCULATION_SENSES)}")
    _require(not e.sliding or e.force_steering > 0, source, "extensions.sliding",
             "slides the force the wheels are steered onto: needs force_steering > 0")
    if e.sliding or e.velocity_damper > 0:
        _require(influence > OBSTACLE_MARGIN, source,
                 "controller.avoid_obstacles.influence",
                 f"must be more than the velocity damper's {OBSTACLE_MARGIN} m "
                 f"clearance when sliding or the damper is on, got {influence}")
