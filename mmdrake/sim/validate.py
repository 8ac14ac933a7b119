"""Checking a scenario's values for sense: one ScenarioError naming the field.

Positive sizes, finite numbers, a reachable goal, a start within the joint limits
and clear of the room's walls, known modes, damping that is positive.
"""

import dataclasses
import math

from mmdrake.core.robot import BASE_RADIUS, JOINTS, REACH, SHOULDER_HEIGHT
from mmdrake.sim.config import (
    CIRCULATION_SENSES,
    METHODS,
    Box,
    Cylinder,
    DampingConfig,
    Scenario,
    ScenarioError,
    point_in_obstacle,
)


def _require(ok: bool, source: str, path: str, problem: str):
    if not ok:
        raise ScenarioError(source, path, problem)


def _finite_vector(values, n: int, source: str, path: str):
    _require(len(values) == n, source, path, f"needs {n} numbers, got {len(values)}")
    for i, v in enumerate(values):
        _require(math.isfinite(v), source, f"{path}[{i}]",
                 f"must be a finite number, got {v}")


def _all_floats_finite(obj, path: str, source: str):
    """Catches NaN and infinity anywhere, also in data built in Python."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            sub = f"{path}.{f.name}" if path else f.name
            _all_floats_finite(getattr(obj, f.name), sub, source)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _all_floats_finite(v, f"{path}[{i}]", source)
    elif isinstance(obj, float):
        _require(math.isfinite(obj), source, path, f"must be a finite number, got {obj}")


def validate(s: Scenario, source: str = "<scenario>") -> None:
    """Checks the values for sense; raises ScenarioError naming the field."""
    from mmdrake.core.robot import make_robot_plant

    _all_floats_finite(s, "", source)
    _require(s.duration > 0, source, "duration", f"must be positive, got {s.duration}")
    _require(0 < s.control_period <= s.duration, source, "control_period",
             f"must be positive and at most the duration, got {s.control_period}")
    _require(s.seed >= 0, source, "seed", f"must not be negative, got {s.seed}")
    _finite_vector(s.room.size, 2, source, "room.size")
    for i, v in enumerate(s.room.size):
        _require(v > 0, source, f"room.size[{i}]", f"must be positive, got {v}")

    _finite_vector(s.goal, 3, source, "goal")
    top = SHOULDER_HEIGHT + REACH
    _require(s.goal[2] >= 0, source, "goal", f"z = {s.goal[2]} m is below the floor")
    _require(s.goal[2] <= top, source, "goal",
             f"z = {s.goal[2]} m is out of reach: the gripper tip reaches at most "
             f"{top:.3f} m (shoulder {SHOULDER_HEIGHT} m + arm {REACH:.3f} m)")

    names = set()
    for i, ob in enumerate(s.obstacles):
        p = f"obstacles[{i}]"
        if not ob.name:
            ob.name = f"obstacle_{i}"
        _require(ob.name not in names, source, f"{p}.name",
                 f"'{ob.name}' is used twice")
        names.add(ob.name)
        _finite_vector(ob.position, 3, source, f"{p}.position")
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
        _require(not point_in_obstacle(s.goal, ob), source, "goal",
                 f"lies inside obstacle '{ob.name}'")

    _, robot = make_robot_plant()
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

    _require(s.method in METHODS, source, "method",
             f"unknown method '{s.method}'; use one of {', '.join(METHODS)}")
    _check_controller(s.controller, source)
    _check_extensions(s.extensions, s.controller.avoid_obstacles.influence, source)
    p = s.pilot
    for key in ("patience", "give_up_after"):
        _require(getattr(p, key) > 0, source, f"pilot.{key}",
                 f"must be positive, got {getattr(p, key)}")

    st = s.stop
    _require(st.goal_tolerance > 0, source, "stop.goal_tolerance",
             f"must be positive, got {st.goal_tolerance}")
    _require(st.stuck_time > 0, source, "stop.stuck_time",
             f"must be positive, got {st.stuck_time}")
    _require(st.stuck_progress >= 0, source, "stop.stuck_progress",
             f"must not be negative, got {st.stuck_progress}")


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
