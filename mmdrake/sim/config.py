"""The scenario schema: one YAML file, one complete diagram (start, goal, obstacles, run).

In the style of Drake's `examples/hardware_sim`: dataclasses loaded with
`pydrake.common.yaml.yaml_load_typed`. Before Drake builds the dataclasses, the raw
YAML is checked against the schema here, so a mistake is reported as one line that
names the file, the field and the problem (`ScenarioError`); then the values are
checked for sense (positive sizes, finite numbers, a reachable goal, a start within
the joint limits).
"""


import copy
import dataclasses
import difflib
import math
import typing
from dataclasses import field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from mmdrake.core.robot import BASE_RADIUS, JOINTS, REACH, SHOULDER_HEIGHT


class ScenarioError(Exception):
    """A user mistake in a scenario: `<file>: <field>: <problem>`."""

    def __init__(self, source: str, field_path: str, problem: str):
        self.source, self.field, self.problem = source, field_path, problem
        where = f"{source}: {field_path}" if field_path else source
        super().__init__(f"{where}: {problem}")


def _vec(*values):
    return field(default_factory=lambda: list(values))


@dataclasses.dataclass
class Sphere:
    """A sphere of `radius` (m) about the obstacle's position."""

    radius: float = 0.2


@dataclasses.dataclass
class Box:
    """A box with edge lengths `size` = [x, y, z] (m), centred on the position."""

    size: list[float] = _vec(0.4, 0.4, 1.0)


@dataclasses.dataclass
class Cylinder:
    """An upright cylinder of `radius` and `length` (m), centred on the position."""

    radius: float = 0.2
    length: float = 1.0


@dataclasses.dataclass
class Obstacle:
    """A static obstacle, registered in SceneGraph for signed-distance queries."""

    name: str = ""
    shape: typing.Union[Box, Cylinder, Sphere] = field(default_factory=Box)
    position: list[float] = _vec(0.0, 0.0, 0.5)
    color: list[float] = _vec(0.60, 0.42, 0.28, 1.0)


@dataclasses.dataclass
class Start:
    """The start configuration, by joint (m for base_x, base_y; rad otherwise).

    All arm angles zero is the arm straight up; steer 0 points the wheels along +x.
    """

    base_x: float = 0.8
    base_y: float = 4.2
    steer: float = 0.0
    waist: float = 0.0
    shoulder: float = 0.0
    elbow: float = 0.0
    wrist_tilt: float = 0.0
    wrist_twist: float = 0.0


@dataclasses.dataclass
class MoveToGoalConfig:
    """The move-to-goal schema (paper 4.1).

    `standoff` (beyond the paper): gain of the push that keeps the base out of the
    arm's way near the goal (see schemas.MoveToGoal); 0 switches it off.
    `unwind` (beyond the paper): the pseudo-torque that turns the waist the long way
    round when the short way to the goal's bearing is past its limit; 0: off.
    """

    gain: float = 1.0
    steer_gain: float = 1.0
    standoff: float = 1.0
    standoff_slack: float = 0.05
    unwind: float = 1.0


@dataclasses.dataclass
class AvoidObstaclesConfig:
    """The avoid-static-obstacle schema (paper 4.2); see schemas.RepulsionProfile.

    `circulation` (beyond the paper): the tangential field's gain, relative to the
    base's summed repulsion; 0 switches it off. `circulation_sense`: which way it
    goes round, chosen as obstacles come into range: `route`, the side of the
    pilot's planned route (the goal's side without the pilot), or `goal`, the
    goal's side. `goal_relief` (beyond the paper,
    m): within this distance of the goal the arm's repulsion fades; 0 switches it
    off.
    """

    gain: float = 0.7
    influence: float = 0.35
    margin: float = 0.05
    profile: str = "linear"
    steer_gain: float = 1.0
    joint_repulsion: bool = True
    limb_repulsion: bool = True
    circulation: float = 1.0
    circulation_sense: str = "route"
    goal_relief: float = 0.0


@dataclasses.dataclass
class AvoidSelfConfig:
    """Self-avoidance (beyond the paper): the robot's own non-adjacent pairs repel.

    `margin` is also the clearance the velocity damper keeps between them (obstacles
    keep 0.01 m): goals near the lowest the arm reaches leave only millimetres.
    """

    enabled: bool = True
    gain: float = 3.0
    influence: float = 0.03
    margin: float = 0.003


@dataclasses.dataclass
class NoiseConfig:
    """The noise schema (paper 2.3): gain 0 switches it off (the pilot may turn it on)."""

    gain: float = 0.0
    persistence: float = 1.0


@dataclasses.dataclass
class AvoidPastConfig:
    """The avoid-past schema (paper 2.3): gain 0 switches it off."""

    gain: float = 0.0
    radius: float = 0.6
    period: float = 0.5
    memory: int = 40


@dataclasses.dataclass
class JointLimitsConfig:
    """Joint-limit avoidance (beyond the paper): gain 0 switches it off."""

    gain: float = 0.5
    margin: float = 0.35


@dataclasses.dataclass
class PilotConfig:
    """The pilot (paper section 6, future work): watches progress, reconfigures the
    schemas when it stops, and ends a hopeless run. See pilot.Pilot.

    `plan_first`: plan a route before the start. Its kind is `first_route`:
    "timed", a motion of the base planned with its speed and steering limits
    (motion_plan.plan_base_motion: `timed_margin` of clearance from every obstacle
    reaching below `timed_height`, to within the arm's reach less `timed_slack`,
    or up to `timed_low_slack` for the lowest goals (pilot.timed_slack),
    steering at most `timed_turn_rate` of the limit), which the pilot drives the
    base along while the schemas move the arm; or "grid", the navigator's
    waypoints for the move-to-waypoint schema (the kind the pilot plans later,
    when progress stops).
    """

    enabled: bool = True
    choose_damping: bool = True
    patience: float = 1.5
    final_range: float = 0.25
    final_repulsion: float = 0.1
    max_routes: int = 3
    max_unwinds: int = 2
    plan_first: bool = True
    first_route: str = "timed"
    timed_margin: float = 0.05
    timed_height: float = 1.2
    timed_slack: float = 0.05
    timed_low_slack: float = 0.15
    timed_turn_rate: float = 1.0
    route_gain: float = 1.0
    route_goal_scale: float = 0.2
    route_lookahead: float = 1.0
    route_clearance: float = 0.35
    route_progress: float = 0.05
    route_min: float = 0.3
    escape_noise: float = 1.0
    escape_avoid_past: float = 1.0
    follow_after: float = 4.0
    follow_goal_scale: float = 0.3
    follow_circulation: float = 3.0
    give_up_after: float = 15.0


@dataclasses.dataclass
class DampingFunction:
    """c(d), d the end effector's distance to the goal (paper 4.4, figure 2).

    One value and no distances: constant. Otherwise breakpoints, linear between,
    constant beyond the ends.
    """

    distances: list[float] = field(default_factory=list)
    values: list[float] = _vec(1.0)


@dataclasses.dataclass
class DampingConfig:
    """One damping function per commanded rate."""

    steer: DampingFunction = field(default_factory=DampingFunction)
    drive: DampingFunction = field(default_factory=DampingFunction)
    waist: DampingFunction = field(default_factory=DampingFunction)
    shoulder: DampingFunction = field(default_factory=DampingFunction)
    elbow: DampingFunction = field(default_factory=DampingFunction)
    wrist_tilt: DampingFunction = field(default_factory=DampingFunction)
    wrist_twist: DampingFunction = field(default_factory=DampingFunction)


@dataclasses.dataclass
class ControllerConfig:
    """The schemas and MoveRobot.

    `method: paper` runs the paper's method exactly as published: move-to-goal and
    avoid-static-obstacle only, steering by summed angle errors, no self-avoidance,
    circulation, noise, avoid-past, joint-limit avoidance or pilot, whatever those
    fields say. `method: default` uses every field as given.

    `steer_feedforward` (beyond the paper) applies to `steering: force` only: the
    wheels also turn at that fraction of the rate at which the base force's line
    turns (see move_robot.MoveRobot); 0 switches it off.
    """

    method: str = "default"
    move_to_goal: MoveToGoalConfig = field(default_factory=MoveToGoalConfig)
    avoid_obstacles: AvoidObstaclesConfig = field(default_factory=AvoidObstaclesConfig)
    avoid_self: AvoidSelfConfig = field(default_factory=AvoidSelfConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    avoid_past: AvoidPastConfig = field(default_factory=AvoidPastConfig)
    joint_limits: JointLimitsConfig = field(default_factory=JointLimitsConfig)
    pilot: PilotConfig = field(default_factory=PilotConfig)
    damping: DampingConfig = field(default_factory=DampingConfig)
    speed_limits: str = "scale"
    steering: str = "force"
    force_steer_gain: float = 2.0
    steer_feedforward: float = 1.0
    velocity_damper: float = 6.0
    slide: bool = True


METHODS = ("default", "paper")
FIRST_ROUTES = ("timed", "grid")
CIRCULATION_SENSES = ("route", "goal")


def as_published(c: ControllerConfig) -> ControllerConfig:
    """The controller with everything beyond the paper switched off (method paper)."""
    c = copy.deepcopy(c)
    c.steering = "paper"
    c.steer_feedforward = 0.0
    c.move_to_goal.standoff = 0.0
    c.move_to_goal.unwind = 0.0
    c.avoid_self.enabled = False
    c.avoid_obstacles.circulation = 0.0
    c.avoid_obstacles.goal_relief = 0.0
    c.noise.gain = 0.0
    c.avoid_past.gain = 0.0
    c.joint_limits.gain = 0.0
    c.pilot.enabled = False
    c.velocity_damper = 0.0
    c.slide = False
    return c


def effective_controller(c: ControllerConfig) -> ControllerConfig:
    """The controller a run uses: as given, or as published for `method: paper`."""
    return as_published(c) if c.method == "paper" else c


@dataclasses.dataclass
class StopConfig:
    """When a run ends before `duration`."""

    goal_tolerance: float = 0.02
    stuck_time: float = 3.0
    stuck_progress: float = 0.01


@dataclasses.dataclass
class Room:
    """The floor, from (0, 0) to `size` (m); drawn, not an obstacle."""

    size: list[float] = _vec(5.0, 5.0)


@dataclasses.dataclass
class Scenario:
    """One complete run. See the README for every field."""

    name: str = ""
    description: str = ""
    start: Start = field(default_factory=Start)
    goal: list[float] = _vec(4.2, 0.8, 0.5)
    obstacles: list[Obstacle] = field(default_factory=list)
    room: Room = field(default_factory=Room)
    duration: float = 30.0
    control_period: float = 0.01
    seed: int = 0
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    stop: StopConfig = field(default_factory=StopConfig)


class _TaggedLoader(yaml.SafeLoader):
    """Reads `!Tag {...}` as {"__tag__": "Tag", ...} for the schema check."""


def _tagged(loader, suffix, node):
    value = loader.construct_mapping(node, deep=True) if isinstance(
        node, yaml.MappingNode) else {}
    return {"__tag__": suffix, **value}


_TaggedLoader.add_multi_constructor("!", _tagged)


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def _check(value, schema, path: str, source: str):
    """Raises ScenarioError where `value` does not fit `schema`."""
    origin = typing.get_origin(schema)
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, dict):
            raise ScenarioError(source, path or "(top level)",
                                f"expected a mapping of {_type_name(schema)} fields, "
                                f"got {value!r}")
        fields = {f.name: f for f in dataclasses.fields(schema)}
        for key, item in value.items():
            if key == "__tag__":
                continue
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                hint = difflib.get_close_matches(str(key), fields, n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                raise ScenarioError(source, sub, f"unknown field{extra}; "
                                    f"known: {', '.join(fields)}")
            _check(item, typing.get_type_hints(schema)[key], sub, source)
        return
    if origin is typing.Union:
        options = {_type_name(t): t for t in typing.get_args(schema)}
        tag = value.get("__tag__") if isinstance(value, dict) else None
        if tag is None:
            raise ScenarioError(source, path, f"needs a type tag, one of "
                                f"{', '.join('!' + n for n in options)} (for example "
                                f"!{next(iter(options))} {{...}})")
        if tag not in options:
            raise ScenarioError(source, path, f"unknown type !{tag}; use one of "
                                f"{', '.join('!' + n for n in options)}")
        _check(value, options[tag], path, source)
        return
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(source, path, f"expected a list, got {value!r}")
        (item_type,) = typing.get_args(schema)
        for i, item in enumerate(value):
            _check(item, item_type, f"{path}[{i}]", source)
        return
    if schema is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(source, path, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(source, path, f"must be a finite number, got {value}")
        return
    if schema is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(source, path, f"expected an integer, got {value!r}")
        return
    if schema is bool:
        if not isinstance(value, bool):
            raise ScenarioError(source, path, f"expected true or false, got {value!r}")
        return
    if schema is str:
        if not isinstance(value, str):
            raise ScenarioError(source, path, f"expected a string, got {value!r}")
        return


def load_scenario(path: "str | Path") -> Scenario:
    """Loads and checks a scenario file; raises ScenarioError on any mistake."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, "", "no such file" if not path.exists()
                            else "not a file")
    try:
        text = path.read_text()
        raw = yaml.load(text, Loader=_TaggedLoader)
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(source, "", f"cannot read: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "(syntax)"
        raise ScenarioError(source, where, f"not valid YAML: "
                            f"{getattr(e, 'problem', e)}") from None
    return scenario_from_data(raw if raw is not None else {}, source,
                              default_name=path.stem, text=text)


def scenario_from_data(raw, source: str = "<scenario>", *, default_name: str = "",
                       text: str | None = None) -> Scenario:
    """Checks raw YAML data (a dict) against the schema and builds the Scenario."""
    _check(raw, Scenario, "", source)
    try:
        if text is None:
            text = dump_tagged(raw)
        scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(source, "", str(e).splitlines()[0]) from None
    if not scenario.name:
        scenario.name = default_name or "scenario"
    validate(scenario, source)
    return scenario


class _Tagged(dict):
    """A mapping written back to YAML with its `!Tag`."""


class _TaggedDumper(yaml.SafeDumper):
    """Writes `_Tagged` mappings as `!Tag {...}` and numeric lists in flow style."""


_TaggedDumper.add_representer(
    _Tagged, lambda d, m: d.represent_mapping(
        "!" + m["__tag__"], {k: v for k, v in m.items() if k != "__tag__"},
        flow_style=True))
_TaggedDumper.add_representer(
    list, lambda d, v: d.represent_sequence(
        "tag:yaml.org,2002:seq", v,
        flow_style=all(isinstance(x, (int, float)) for x in v)))


def _retag(raw):
    if isinstance(raw, dict):
        out = {k: _retag(v) for k, v in raw.items()}
        return _Tagged(out) if "__tag__" in raw else out
    if isinstance(raw, list):
        return [_retag(v) for v in raw]
    return raw


def dump_tagged(raw, *, sort_keys: bool = True) -> str:
    """Scenario data (shapes tagged with "__tag__") as YAML that `load_scenario`
    reads back: the inverse of the tagged loading, for data built in Python."""
    return yaml.dump(_retag(raw), Dumper=_TaggedDumper, sort_keys=sort_keys)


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


def point_in_obstacle(p, obstacle: Obstacle, margin: float = 0.0) -> bool:
    """Whether point p lies within `margin` of the obstacle's solid."""
    c = obstacle.position
    d = [p[i] - c[i] for i in range(3)]
    shape = obstacle.shape
    if isinstance(shape, Sphere):
        return math.sqrt(sum(x * x for x in d)) <= shape.radius + margin
    if isinstance(shape, Box):
        return all(abs(d[i]) <= shape.size[i] / 2 + margin for i in range(3))
    return (math.hypot(d[0], d[1]) <= shape.radius + margin
            and abs(d[2]) <= shape.length / 2 + margin)


def validate(s: Scenario, source: str = "<scenario>") -> None:
    """Checks the values for sense; raises ScenarioError naming the field."""
    from mmdrake.core.damping import PiecewiseLinear
    from mmdrake.core.move_robot import (
        OBSTACLE_DAMPER_MARGIN,
        SPEED_LIMIT_MODES,
        STEERING_MODES,
    )
    from mmdrake.core.robot import make_robot_plant
    from mmdrake.core.schemas import AVOID_PAST_IGNORED, RepulsionProfile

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

    c = s.controller
    for key in ("gain", "steer_gain", "standoff", "standoff_slack", "unwind"):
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
    _require(a.circulation_sense in CIRCULATION_SENSES, source,
             "controller.avoid_obstacles.circulation_sense",
             f"unknown sense '{a.circulation_sense}'; use one of "
             f"{', '.join(CIRCULATION_SENSES)}")
    _require(c.method in METHODS, source, "controller.method",
             f"unknown method '{c.method}'; use one of {', '.join(METHODS)}")
    _require(c.pilot.first_route in FIRST_ROUTES, source, "controller.pilot.first_route",
             f"unknown kind '{c.pilot.first_route}'; use one of {', '.join(FIRST_ROUTES)}")
    _require(0 < c.pilot.timed_turn_rate <= 1, source, "controller.pilot.timed_turn_rate",
             f"must be in (0, 1] (a fraction of the steering limit), got "
             f"{c.pilot.timed_turn_rate}")
    _require(c.steering in STEERING_MODES, source, "controller.steering",
             f"unknown mode '{c.steering}'; use one of {', '.join(STEERING_MODES)}")
    for path, value, positive in (
            ("force_steer_gain", c.force_steer_gain, False),
            ("steer_feedforward", c.steer_feedforward, False),
            ("velocity_damper", c.velocity_damper, False),
            ("avoid_obstacles.circulation", a.circulation, False),
            ("avoid_obstacles.goal_relief", a.goal_relief, False),
            ("avoid_self.gain", c.avoid_self.gain, False),
            ("avoid_self.influence", c.avoid_self.influence, True),
            ("noise.gain", c.noise.gain, False),
            ("noise.persistence", c.noise.persistence, True),
            ("avoid_past.gain", c.avoid_past.gain, False),
            ("avoid_past.radius", c.avoid_past.radius, True),
            ("avoid_past.period", c.avoid_past.period, True),
            ("joint_limits.gain", c.joint_limits.gain, False),
            ("joint_limits.margin", c.joint_limits.margin, True),
            ("pilot.patience", c.pilot.patience, True),
            ("pilot.final_range", c.pilot.final_range, False),
            ("pilot.final_repulsion", c.pilot.final_repulsion, False),
            ("pilot.timed_margin", c.pilot.timed_margin, False),
            ("pilot.timed_height", c.pilot.timed_height, True),
            ("pilot.timed_slack", c.pilot.timed_slack, False),
            ("pilot.timed_low_slack", c.pilot.timed_low_slack, False),
            ("pilot.route_gain", c.pilot.route_gain, False),
            ("pilot.route_goal_scale", c.pilot.route_goal_scale, False),
            ("pilot.route_lookahead", c.pilot.route_lookahead, True),
            ("pilot.route_clearance", c.pilot.route_clearance, True),
            ("pilot.route_progress", c.pilot.route_progress, True),
            ("pilot.route_min", c.pilot.route_min, False),
            ("pilot.max_routes", c.pilot.max_routes, False),
            ("pilot.max_unwinds", c.pilot.max_unwinds, False),
            ("pilot.escape_noise", c.pilot.escape_noise, False),
            ("pilot.escape_avoid_past", c.pilot.escape_avoid_past, False),
            ("pilot.follow_after", c.pilot.follow_after, True),
            ("pilot.follow_goal_scale", c.pilot.follow_goal_scale, False),
            ("pilot.follow_circulation", c.pilot.follow_circulation, False),
            ("pilot.give_up_after", c.pilot.give_up_after, True)):
        ok = value > 0 if positive else value >= 0
        _require(ok, source, f"controller.{path}", f"must be "
                 f"{'positive' if positive else 'zero or more'}, got {value}")
    _require(0 <= c.avoid_self.margin < c.avoid_self.influence, source,
             "controller.avoid_self.margin",
             f"must be in [0, influence = {c.avoid_self.influence}), got "
             f"{c.avoid_self.margin}")
    _require(c.avoid_past.memory > AVOID_PAST_IGNORED, source,
             "controller.avoid_past.memory",
             f"must be more than {AVOID_PAST_IGNORED} (the most recent positions "
             f"never repel), got {c.avoid_past.memory}")
    if c.slide or c.velocity_damper > 0:
        _require(a.influence > OBSTACLE_DAMPER_MARGIN, source,
                 "controller.avoid_obstacles.influence",
                 f"must be more than the velocity damper's {OBSTACLE_DAMPER_MARGIN} m "
                 f"clearance when sliding or the damper is on, got {a.influence}")
    _require(c.speed_limits in SPEED_LIMIT_MODES, source, "controller.speed_limits",
             f"unknown mode '{c.speed_limits}'; use one of {', '.join(SPEED_LIMIT_MODES)}")
    for f in dataclasses.fields(DampingConfig):
        fn = getattr(c.damping, f.name)
        try:
            PiecewiseLinear(fn.distances, fn.values)
        except ValueError as e:
            raise ScenarioError(source, f"controller.damping.{f.name}", str(e)) from None

    st = s.stop
    _require(st.goal_tolerance > 0, source, "stop.goal_tolerance",
             f"must be positive, got {st.goal_tolerance}")
    _require(st.stuck_time > 0, source, "stop.stuck_time",
             f"must be positive, got {st.stuck_time}")
    _require(st.stuck_progress >= 0, source, "stop.stuck_progress",
             f"must not be negative, got {st.stuck_progress}")
