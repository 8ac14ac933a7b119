"""The scenario schema: one YAML file, one complete diagram (start, goal, obstacles, run).

In the style of Drake's `examples/hardware_sim`: one dataclass per system, every
field with a one-line comment giving its unit and meaning, loaded with
`pydrake.common.yaml.yaml_load_typed` (`mmdrake.sim.loading`). The README's field
table is made from these comments (`mmdrake.sim.docs`), and a test keeps the two
equal. Units: metres, seconds, radians.

The sections follow the layers: `controller` is the paper's reactive layer (its
schemas and damping), `extensions` the mechanisms beyond the paper, each a system
wired in or left out, and `pilot` the supervisor of the paper's section 6.
`method: paper` leaves every extension and the pilot out of the diagram.
"""

import dataclasses
import math
import typing
from dataclasses import field

from mmdrake.pilot.config import PilotConfig


class ScenarioError(Exception):
    """A user mistake in a scenario: `<file>: <field>: <problem>`."""

    def __init__(self, source: str, field_path: str, problem: str):
        problem = " ".join(str(problem).split())  # one line, whatever it quotes
        self.source, self.field, self.problem = source, field_path, problem
        where = f"{source}: {field_path}" if field_path else source
        super().__init__(f"{where}: {problem}")


def _vec(*values):
    return field(default_factory=lambda: list(values))


@dataclasses.dataclass
class Sphere:
    """A sphere about the obstacle's position."""

    radius: float = 0.2  # m


@dataclasses.dataclass
class Box:
    """A box centred on the obstacle's position, axis-aligned."""

    size: list[float] = _vec(0.4, 0.4, 1.0)  # m; edge lengths [x, y, z]


@dataclasses.dataclass
class Cylinder:
    """An upright cylinder centred on the obstacle's position."""

    radius: float = 0.2  # m
    length: float = 1.0  # m; its height


@dataclasses.dataclass
class ObstaclePath:
    """A moving obstacle's centre, piecewise linear in time, held before the first
    time and after the last."""

    times: list[float] = field(default_factory=list)  # s; increasing, at least two
    positions: list[list[float]] = field(default_factory=list)  # m; the shape's centre [x, y, z] at each time


@dataclasses.dataclass
class Obstacle:
    """An obstacle, registered in SceneGraph for signed-distance queries: static,
    or moving with `velocity` or along `path` (one of the two)."""

    name: str = ""  # unique, the reports use it (default obstacle_<i>)
    shape: typing.Union[Box, Cylinder, Sphere] = field(default_factory=Box)  # `!Box {size}`, `!Cylinder {radius, length}` or `!Sphere {radius}`
    position: list[float] = _vec(0.0, 0.0, 0.5)  # m; the shape's centre, world frame (a moving one's at t = 0: with a `path`, set from it)
    color: list[float] = _vec(0.60, 0.42, 0.28, 1.0)  # RGBA in [0, 1]
    velocity: typing.Optional[list[float]] = None  # m/s; [vx, vy, vz], constant from `position` at t = 0 (moving), or not given
    path: typing.Optional[ObstaclePath] = None  # moving along a path (not with `velocity`), or not given


@dataclasses.dataclass
class Start:
    """The start configuration, by joint: all arm angles zero is the arm straight up."""

    base_x: float = 0.8  # m; the base's position (the default: the room's upper left)
    base_y: float = 4.2  # m; (base_x, base_y) is the base's centre
    steer: float = 0.0  # rad; the wheels' direction (0 along +x)
    waist: float = 0.0  # rad; the arm's turn on the base
    shoulder: float = 0.0  # rad; the upper arm's tilt (0: straight up)
    elbow: float = 0.0  # rad; the lower arm's bend
    wrist_tilt: float = 0.0  # rad; the gripper's bend
    wrist_twist: float = 0.0  # rad; the gripper's twist


@dataclasses.dataclass
class MoveToGoalConfig:
    """The move-to-goal schema (paper 4.1)."""

    gain: float = 1.0  # pseudo-force; f_c of eq. 2, the pull on the gripper tip
    steer_gain: float = 1.0  # per rad; steering pseudo-torque toward the goal (4.1)


@dataclasses.dataclass
class AvoidObstaclesConfig:
    """The avoid-static-obstacle schema (paper 4.2): joint and limb repulsion."""

    gain: float = 0.7  # pseudo-force; the repulsion at the margin (the paper's runs: 3.0)
    influence: float = 0.35  # m; the threshold within which obstacles repel (the paper's runs: 0.3)
    margin: float = 0.05  # m; where the repulsion reaches its gain
    profile: str = "linear"  # `linear` (Arkin 1989), `inverse` (Khatib-like) or `constant`
    steer_gain: float = 1.0  # per rad; steering away from obstacles (4.2)


@dataclasses.dataclass
class NoiseConfig:
    """The noise schema (paper 2.3): a random pull on the base."""

    gain: float = 0.0  # pseudo-force; 0 leaves it off (the pilot may switch it on)


@dataclasses.dataclass
class AvoidPastConfig:
    """The avoid-past schema (paper 2.3): repulsion from where the base has been."""

    gain: float = 0.0  # pseudo-force; 0 leaves it off (the pilot may switch it on)


@dataclasses.dataclass
class DampingFunction:
    """c(d), d the gripper tip's distance to the goal (paper 4.4, figure 2).

    One value and no distances: constant. Otherwise breakpoints, linear between,
    constant beyond the ends.
    """

    distances: list[float] = field(default_factory=list)  # m; breakpoints, increasing
    values: list[float] = _vec(1.0)  # damping c_i at each breakpoint (eq. 1)


@dataclasses.dataclass
class DampingConfig:
    """One damping function per commanded rate (paper 4.4)."""

    steer: DampingFunction = field(default_factory=DampingFunction)  # the wheels' direction
    drive: DampingFunction = field(default_factory=DampingFunction)  # the wheels' spin
    waist: DampingFunction = field(default_factory=DampingFunction)  # the arm's base turn
    shoulder: DampingFunction = field(default_factory=DampingFunction)  # the upper arm's tilt
    elbow: DampingFunction = field(default_factory=DampingFunction)  # upper to lower arm
    wrist_tilt: DampingFunction = field(default_factory=DampingFunction)  # the gripper's bend
    wrist_twist: DampingFunction = field(default_factory=DampingFunction)  # the gripper's twist


@dataclasses.dataclass
class ControllerConfig:
    """The paper's reactive layer: its motor schemas and artificial damping."""

    move_to_goal: MoveToGoalConfig = field(default_factory=MoveToGoalConfig)  # 4.1
    avoid_obstacles: AvoidObstaclesConfig = field(default_factory=AvoidObstaclesConfig)  # 4.2
    noise: NoiseConfig = field(default_factory=NoiseConfig)  # 2.3
    avoid_past: AvoidPastConfig = field(default_factory=AvoidPastConfig)  # 2.3
    damping: typing.Optional[DampingConfig] = None  # one function per rate (figure 2), or not given: the pilot picks them (paper 6), 1.0 in every joint without a pilot


@dataclasses.dataclass
class ExtensionsConfig:
    """Beyond the paper: each mechanism a system of its own, 0 (or false) leaves it
    out of the diagram. `method: paper` leaves them all out."""

    force_steering: float = 2.0  # 1/s; wheels steered onto the summed base pseudo-force's line, with feed-forward of its turn (0: the paper's summed steering torques)
    sliding: bool = True  # the base's pseudo-force loses its part into obstacles within the threshold (needs force steering)
    velocity_damper: float = 6.0  # 1/s; no point closes on an obstacle faster than this x (d - 0.01 m), nor on the robot itself
    avoid_self: float = 3.0  # pseudo-force; the robot's own non-adjacent parts repel within 0.03 m
    joint_limits: float = 0.5  # pseudo-torque; arm joints pushed off their limits within 0.35 rad
    circulation: float = 1.0  # tangential field round obstacles, per unit of repulsion
    circulation_sense: str = "route"  # which way round: `route` (the pilot's planned route) or `goal` (the goal's side)
    standoff: float = 1.0  # pseudo-force; a base nearer the goal than the arm's reach is pushed away
    unwind: float = 1.0  # pseudo-torque; turns the waist the long way round its limit to the goal's bearing


@dataclasses.dataclass
class StopConfig:
    """When a run ends before `duration`."""

    goal_tolerance: float = 0.02  # m; reached within this distance of the goal
    stuck_time: float = 3.0  # s; stuck after this long without progress (no pilot)
    stuck_progress: float = 0.01  # m; the progress that counts


@dataclasses.dataclass
class Room:
    """The floor, from (0, 0); drawn, not an obstacle."""

    size: list[float] = _vec(5.0, 5.0)  # m; [x, y]


@dataclasses.dataclass
class DynamicsConfig:
    """The paper's step 5 with torques (4): a discrete MultibodyPlant driven by a
    velocity-tracking torque controller instead of the kinematic integrator."""

    enabled: bool = False  # `false`: the kinematic integrator (the paper's runs), `true`: the plant's dynamics, gravity and contact
    time_step: float = 0.001  # s; the plant's discrete step (divides the control period)
    payload: float = 0.0  # kg; a mass held at the gripper, up to 2 (the A251's nominal 1); from 0.5 the pilot preshapes late


@dataclasses.dataclass
class PerceptionConfig:
    """What the schemas and the pilot know of the obstacles (issue 21)."""

    source: str = "truth"  # `truth`: SceneGraph's exact geometry, `sensors`: only what the sonar rings (base, bumper) and the depth cameras (wrist, heading) report, in a map


METHODS = ("default", "paper")
PERCEPTION_SOURCES = ("truth", "sensors")
CIRCULATION_SENSES = ("route", "goal")


@dataclasses.dataclass
class Scenario:
    """One complete run: a diagram and how long to simulate it."""

    name: str = ""  # the run's name, its output folder (default: the file's name)
    description: str = ""  # free text
    method: str = "default"  # `paper`: the paper's core alone, `default`: with the extensions and the pilot
    start: Start = field(default_factory=Start)  # the start configuration
    goal: list[float] = _vec(4.2, 0.8, 0.5)  # m; where the gripper tip must go, world frame
    obstacles: list[Obstacle] = field(default_factory=list)  # static and moving obstacles
    room: Room = field(default_factory=Room)  # the floor
    duration: float = 30.0  # s; the run's time limit
    control_period: float = 0.01  # s; the controller's and integrator's period (100 Hz)
    seed: int = 0  # seeds every random choice (the noise schema)
    controller: ControllerConfig = field(default_factory=ControllerConfig)  # the paper's layer
    extensions: ExtensionsConfig = field(default_factory=ExtensionsConfig)  # beyond the paper
    pilot: PilotConfig = field(default_factory=PilotConfig)  # section 6
    stop: StopConfig = field(default_factory=StopConfig)  # ending early
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)  # step 5 with torques
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)  # ground truth or sensors


def paper_method(s: Scenario) -> bool:
    """Whether the run is the paper's method alone (no extension, no pilot)."""
    return s.method == "paper"


def sensed(s: Scenario) -> bool:
    """Whether the schemas and the pilot see the obstacles through the sensors."""
    return s.perception.source == "sensors"


def pilot_on(s: Scenario) -> bool:
    return not paper_method(s) and s.pilot.enabled


def extensions_in_use(s: Scenario) -> ExtensionsConfig:
    """The extensions the diagram holds: as given, or none for `method: paper`."""
    if not paper_method(s):
        return s.extensions
    return ExtensionsConfig(force_steering=0.0, sliding=False, velocity_damper=0.0,
                            avoid_self=0.0, joint_limits=0.0, circulation=0.0,
                            standoff=0.0, unwind=0.0)


def is_moving(obstacle: Obstacle) -> bool:
    """Whether the obstacle moves (a velocity or a path given)."""
    return obstacle.velocity is not None or obstacle.path is not None


def static_obstacles(s: Scenario) -> list[Obstacle]:
    """The obstacles that do not move: what the pilot plans on before the run."""
    return [ob for ob in s.obstacles if not is_moving(ob)]


def moving_obstacles(s: Scenario) -> list[Obstacle]:
    return [ob for ob in s.obstacles if is_moving(ob)]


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
