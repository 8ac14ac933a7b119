"""The steps of `build_diagram`: each adds one system, or one group, and wires it.

The paper's core (mmdrake.core) is always there; each extension
(mmdrake.extensions) is added only when its gain is not 0, and none with
`method: paper`; the pilot (mmdrake.pilot) only when enabled.
"""

from __future__ import annotations

import dataclasses
import math

from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from mmdrake.core.avoid_past import AvoidPast
from mmdrake.core.avoid_static_obstacle import AvoidStaticObstacles, RepulsionProfile
from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.integrator import SynchroDriveIntegrator
from mmdrake.core.move_robot import MoveRobot, SpeedLimits
from mmdrake.core.move_to_goal import MoveToGoal
from mmdrake.core.noise import Noise
from mmdrake.core.optional_input import optional_inputs
from mmdrake.core.robot import RATES
from mmdrake.extensions.avoid_moving_obstacle import GAIN as MOVING_GAIN
from mmdrake.extensions.avoid_moving_obstacle import AvoidMovingObstacle
from mmdrake.extensions.avoid_self import AvoidSelf
from mmdrake.extensions.circulation import Circulation
from mmdrake.extensions.force_steering import ForceSteering, Sliding
from mmdrake.extensions.joint_limits import MARGIN as JOINT_LIMIT_MARGIN
from mmdrake.extensions.joint_limits import AvoidJointLimits
from mmdrake.extensions.move_to_configuration import MoveToConfiguration, arm_target
from mmdrake.extensions.standoff import Standoff
from mmdrake.extensions.unwind import Unwind
from mmdrake.extensions.velocity_damper import OBSTACLE_MARGIN, VelocityDamper
from mmdrake.perception.obstacle_map import DAMPER_MARGIN as SENSED_MARGIN
from mmdrake.pilot.carry import tuck_spans
from mmdrake.pilot.commanded_base import CommandedBase
from mmdrake.pilot.confinement import approach_directions, is_confined
from mmdrake.pilot.damping_choice import choose_damping
from mmdrake.pilot.final_pose import CONFIGURE_GAIN
from mmdrake.pilot.motion_plan import needs_carry, plan_to_reach
from mmdrake.pilot.move_to_waypoint import MoveToWaypoint
from mmdrake.pilot.state import FinalPose, PilotEvent
from mmdrake.pilot.supervisor import Pilot
from mmdrake.pilot.tuck import walls
from mmdrake.sim import config as sc
from mmdrake.sim import sensing
from mmdrake.sim.carried import FINAL_CLEARANCE, FINAL_SEEDS, carried_plan, folded
from mmdrake.sim.dynamics import DynamicRobot
from mmdrake.sim.fallback_pose import fallback_pose
from mmdrake.sim.feasibility import ReachProblem
from mmdrake.sim.world import World


def damping_functions(config: sc.DampingConfig) -> dict[str, PiecewiseLinear]:
    return {name: PiecewiseLinear(getattr(config, name).distances,
                                  getattr(config, name).values) for name in RATES}


class Wiring:
    """Holds the builder and the ports the next steps connect to."""

    def __init__(self, builder: DiagramBuilder, s: sc.Scenario, world: World):
        self.builder, self.s, self.world = builder, s, world
        self.robot = world.robot
        self.ext = sc.extensions_in_use(s)
        self.pilot_on = sc.pilot_on(s)
        self.sensed = sc.sensed(s)
        self.systems: dict[str, LeafSystem] = {}
        if world.moving is not None:
            self.systems["moving_obstacles"] = world.moving
        self.schemas: list[LeafSystem] = []
        self.rates = None
        self.position = None
        self.query = world.scene_graph.get_query_output_port()
        self.pilot_events: list[PilotEvent] = []

    def add(self, system: LeafSystem, name: str, **inputs) -> LeafSystem:
        """Adds `system` named `name`, connecting each keyword input port to a port."""
        system = self.builder.AddSystem(system)
        system.set_name(name)
        self.systems[name] = system
        for port, source in inputs.items():
            self.builder.Connect(source, system.GetInputPort(port))
        return system

    def out(self, name: str, port: str):
        return self.systems[name].GetOutputPort(port)

    def add_schema(self, system: LeafSystem, name: str, **inputs) -> LeafSystem:
        self.schemas.append(self.add(system, name, **inputs))
        return system

    def add_integrator(self):
        """The kinematic integrator holds the positions (in dynamic mode the plant
        does, mmdrake.sim.dynamics); SceneGraph's poses follow."""
        s, plant = self.s, self.world.plant
        q0 = self.robot.positions_from_dict(dataclasses.asdict(s.start))
        integrator = self.add(DynamicRobot(s, q0) if s.dynamics.enabled else
                              SynchroDriveIntegrator(self.robot, s.control_period, q0),
                              "integrator")
        self.position = integrator.GetOutputPort("position")
        to_pose = self.add(MultibodyPositionToGeometryPose(plant), "position_to_pose")
        self.builder.Connect(self.position, to_pose.get_input_port())
        self.builder.Connect(to_pose.get_output_port(),
                             self.world.scene_graph.get_source_pose_port(plant.get_source_id()))

    def add_goal_schemas(self):
        """Move-to-goal (4.1), then what acts with it near the goal: the standoff
        and the unwinding (extensions). The schemas' wrenches sum in the order
        they are added."""
        s, c, robot = self.s, self.s.controller, self.robot
        self.add_schema(MoveToGoal(
            robot, s.goal, gain=c.move_to_goal.gain,
            steer_gain=c.move_to_goal.steer_gain, tolerance=s.stop.goal_tolerance),
            "move_to_goal", position=self.position)
        if self.ext.standoff > 0:
            self.add_schema(Standoff(robot, s.goal, gain=self.ext.standoff), "standoff",
                            position=self.position)
        if self.ext.unwind > 0:
            self.add_schema(Unwind(robot, s.goal, gain=self.ext.unwind), "unwind",
                            position=self.position)

    def add_obstacle_schemas(self):
        """Avoid-static-obstacle (4.2), then the fields read from its proximity:
        circulation and self-avoidance (extensions)."""
        s, robot, ext, world = self.s, self.robot, self.ext, self.world
        a = s.controller.avoid_obstacles
        profile = RepulsionProfile(a.profile, gain=a.gain, influence=a.influence,
                                   margin=a.margin)
        names = sensing.add_sensing(self, profile) if self.sensed else world.obstacle_names
        avoid = self.add_schema(AvoidStaticObstacles(
            robot, world.robot_geometries, names, profile=profile,
            steer_gain=a.steer_gain), "avoid_static_obstacle", query=self.query,
            position=self.position)
        if self.sensed:
            sensing.connect_sensed(self)
        proximity = avoid.GetOutputPort("proximity")
        if ext.circulation > 0 or self.pilot_on:
            self.add_schema(Circulation(
                robot, s.goal, gain=ext.circulation, profile=profile,
                steer_gain=a.steer_gain, period=s.control_period,
                sense_from_route=self.pilot_on and ext.circulation_sense == "route"),
                "circulation", position=self.position, proximity=proximity)
        if ext.avoid_self > 0:
            self.add_schema(AvoidSelf(world.robot_geometries, gain=ext.avoid_self),
                            "avoid_self", query=self.query, proximity=proximity)
        self.add_moving_obstacle_schema()

    def add_moving_obstacle_schema(self):
        """Avoid-moving-obstacle (an extension), with moving obstacles only."""
        moving = self.world.moving
        if moving is None or sc.paper_method(self.s):
            return
        self.add_schema(AvoidMovingObstacle(
            self.robot, self.world.robot_geometries, moving.index,
            self.world.obstacle_names, gain=MOVING_GAIN), "avoid_moving_obstacle",
            query=self.query, obstacle_velocities=moving.GetOutputPort("velocities"))

    def add_posture_and_escape_schemas(self):
        """Joint-limit avoidance (an extension), then noise and avoid-past (2.3)
        when they have a gain, or the pilot may switch them on."""
        s, robot = self.s, self.robot
        if self.ext.joint_limits > 0:
            self.add_schema(AvoidJointLimits(robot, gain=self.ext.joint_limits),
                            "avoid_joint_limits", position=self.position)
        c = s.controller
        steer = c.move_to_goal.steer_gain
        if c.noise.gain > 0 or self.pilot_on:
            self.add_schema(Noise(robot, gain=c.noise.gain, seed=s.seed, steer_gain=steer),
                            "noise", position=self.position)
        if c.avoid_past.gain > 0 or self.pilot_on:
            self.add_schema(AvoidPast(robot, gain=c.avoid_past.gain, steer_gain=steer),
                            "avoid_past", position=self.position)

    def add_user_schema(self, schema: LeafSystem):
        """A user's schema: inputs named `position` and/or `query`."""
        sources = {"position": self.position, "query": self.query}
        self.builder.AddSystem(schema)
        for i in range(schema.num_input_ports()):
            port = schema.get_input_port(i)
            if port.get_name() not in sources:
                raise ValueError(f"schema {schema.get_name()}: no source for input "
                                 f"port '{port.get_name()}'; known: {sorted(sources)}")
            self.builder.Connect(sources[port.get_name()], port)
        self.schemas.append(schema)

    def choose_damping(self) -> dict[str, PiecewiseLinear]:
        """The scenario's damping; not given, the pilot's choice (paper 6), or 1.0
        in every joint without a pilot (paper 4.4's constant, equal damping)."""
        given = self.s.controller.damping
        functions = None if given is None else damping_functions(given)
        if not self.pilot_on:
            return functions or damping_functions(sc.DampingConfig())
        functions, reason = choose_damping(functions, self.s.dynamics.payload)
        self.pilot_events.append(PilotEvent(0.0, "damping", reason))
        return functions

    def add_damping(self, damping: LeafSystem):
        """Artificial damping, a function of the tip's distance to the goal (4.4)."""
        self.add(damping, "artificial_damping",
                 goal_distance=self.out("move_to_goal", "goal_distance"))

    def add_pilot(self):
        """The pilot (paper 6): plans the base's motion and switches the escapes."""
        if not self.pilot_on:
            return
        s, robot = self.s, self.robot
        waist = robot.q_upper[robot.q_index["waist"]] - JOINT_LIMIT_MARGIN
        room = max(s.room.size)
        start = (s.start.base_x, s.start.base_y, s.start.steer)
        known, config = sensing.known_before_start(self)
        final = self.final_pose()
        carried = (final is None and config.plan_first
                   and needs_carry(known, room, s.goal, start, waist))
        plan = None
        if carried:
            final, plan = carried_plan(robot, s, known, room, start, waist,
                                       self.pilot_events, self.sensed)
            carried = plan is not None
        target = None if final is None else (*final.approach, final.radius)
        fps = walls(known) if final is None else []
        gaps = None if final is not None else tuck_spans(fps, known, s.goal, waist)
        pilot = self.add(Pilot(
            config, robot, s.goal, progress=s.stop.stuck_progress,
            navigator=sensing.navigator(self, known, room, waist),
            motion_plan=lambda: plan or plan_to_reach(
                known, room, s.goal, start, waist, base_target=target, carried=False),
            initial_events=tuple(self.pilot_events), waist_margin=JOINT_LIMIT_MARGIN,
            final=final, gaps=gaps, fallback=None if self.sensed or final is not None
            else fallback_pose(robot, s, known, gaps)),
            "pilot", goal_distance=self.out("move_to_goal", "goal_distance"),
            position=self.position)
        steer = s.controller.move_to_goal.steer_gain
        self.add_schema(MoveToWaypoint(robot, steer_gain=steer), "move_to_waypoint",
                        position=self.position, waypoint=pilot.GetOutputPort("waypoint"))
        if config.plan_first or final is not None or pilot.fallback is not None:
            self.add_schema(MoveToConfiguration(robot, gain=CONFIGURE_GAIN),
                            "move_to_configuration", position=self.position,
                            target=pilot.GetOutputPort("configuration"),
                            gain_scale=pilot.GetOutputPort("configuration_gain"))
        if "avoid_moving_obstacle" in self.systems:
            self.builder.Connect(self.out("avoid_moving_obstacle", "threat"),
                                 pilot.GetInputPort("threat"))
        for output, name, port in (
                ("noise_gain", "noise", "extra_gain"),
                ("avoid_past_gain", "avoid_past", "extra_gain"),
                ("goal_scale", "move_to_goal", "gain_scale"),
                ("circulation_scale", "circulation", "circulation_scale"),
                ("repulsion_scale", "avoid_static_obstacle", "repulsion_scale"),
                ("repulsion_scale", "circulation", "repulsion_scale"),
                ("repulsion_scale", "avoid_self", "repulsion_scale"),
                ("repulsion_scale", "avoid_joint_limits", "gain_scale"),
                ("unwind", "unwind", "unwind_scale"),
                ("route_heading", "circulation", "route_heading")):
            if name in self.systems:
                self.builder.Connect(pilot.GetOutputPort(output),
                                     self.systems[name].GetInputPort(port))

    def final_pose(self) -> FinalPose | None:
        """For a confined goal (`confinement.is_confined`, decided once: the
        obstacles are static), a collision-free final pose by inverse kinematics
        (`feasibility.ReachProblem`), solved here, before the run, from up to
        FINAL_SEEDS seeds: the first whose approach is clear, else the one whose
        way back is longest; else None."""
        s = self.s
        static = sc.static_obstacles(s)
        influence = s.controller.avoid_obstacles.influence
        if (not self.pilot_on or self.sensed
                or not is_confined(static, s.goal, influence)):
            return None
        problem = ReachProblem(static, s.room.size)
        idx = self.robot.q_index
        best = None
        for seed in range(FINAL_SEEDS):
            q = problem.solve(s.goal, start=(s.start.base_x, s.start.base_y),
                              clearance=FINAL_CLEARANCE, seed=seed)
            if q is None:
                continue
            base = (float(q[idx["base_x"]]), float(q[idx["base_y"]]))
            arm = arm_target(self.robot, q)
            carry = folded(arm)
            approach, clear = problem.approach(
                q, approach_directions(static, s.goal, influence, base),
                carry=carry, clearance=FINAL_CLEARANCE)
            back = math.hypot(approach[0] - base[0], approach[1] - base[1])
            if best is None or back > best[0] + 1e-9 or clear:
                best = (back, FinalPose(base, tuple(arm.tolist()), approach,
                                        tuple(carry.tolist())))
            if clear:
                break
        if best is None:
            self.pilot_events.append(PilotEvent(0.0, "no final pose", "the goal is "
                                                "confined; inverse kinematics found no "
                                                "collision-free pose"))
            return None
        final = best[1]
        self.pilot_events.append(PilotEvent(
            0.0, "final pose", f"the goal is confined (obstacles in range on several "
            f"sides): a collision-free pose by inverse kinematics, the base at "
            f"({final.base[0]:.2f}, {final.base[1]:.2f}), its approach from "
            f"({final.approach[0]:.2f}, {final.approach[1]:.2f})"))
        return final

    def add_move_robot(self):
        """MoveRobot sums the schemas' pseudo-wrenches into rates (eqs. 1-3)."""
        move_robot = self.add(MoveRobot(self.robot, len(self.schemas)), "move_robot",
                              position=self.position,
                              damping=self.out("artificial_damping", "damping"))
        for i, schema in enumerate(self.schemas):
            self.builder.Connect(schema.GetOutputPort("wrenches"),
                                 move_robot.GetInputPort(f"wrenches_{i}"))
        self.rates = move_robot.GetOutputPort("rates")
        self.base_force = move_robot.GetOutputPort("base_pseudo_forces")

    def add_rate_chain(self):
        """MoveRobot's rates through the extensions that reshape them, the speed
        limits and the velocity damper, into the integrator."""
        s, ext, robot, world = self.s, self.ext, self.robot, self.world
        proximity = self.out("avoid_static_obstacle", "proximity")
        if ext.sliding:
            self.base_force = self.add(Sliding(
                robot, world.robot_geometries,
                slide_range=s.controller.avoid_obstacles.influence, margin=OBSTACLE_MARGIN),
                "sliding", base_pseudo_forces=self.base_force,
                proximity=proximity).GetOutputPort("base_pseudo_forces")
        if ext.force_steering > 0:
            self.rates = self.add(ForceSteering(
                robot, gain=ext.force_steering, period=s.control_period),
                "force_steering", position=self.position,
                damping=self.out("artificial_damping", "damping"), rates=self.rates,
                base_pseudo_forces=self.base_force).GetOutputPort("rates")
        command = self.out("pilot", "base_command") if self.pilot_on else None
        if command is not None:
            self.rates = self.add(CommandedBase(), "commanded_base", rates=self.rates,
                                  base_command=command).GetOutputPort("rates")
        self.requested = self.rates
        self.rates = self.add(SpeedLimits(robot), "speed_limits",
                              rates=self.rates).GetOutputPort("rates")
        self.limited = self.rates
        if ext.velocity_damper > 0:
            moving = world.moving
            damper = self.add(VelocityDamper(
                robot, world.robot_geometries, rate=ext.velocity_damper,
                margin=SENSED_MARGIN if self.sensed else OBSTACLE_MARGIN,
                moving_index=None if moving is None else moving.index),
                "velocity_damper", position=self.position, rates=self.rates,
                proximity=proximity)
            if moving is not None:
                self.builder.Connect(moving.GetOutputPort("velocities"),
                                     damper.GetInputPort("obstacle_velocities"))
            if command is not None:
                self.builder.Connect(command, damper.GetInputPort("base_command"))
            self.rates = damper.GetOutputPort("rates")
        self.builder.Connect(self.rates, self.systems["integrator"].GetInputPort("rates"))

    def add_monitor(self, monitor: LeafSystem):
        """The run monitor logs every control step and decides when the run ends."""
        inputs = dict(
            position=self.position, rates=self.rates, requested_rates=self.requested,
            limited_rates=self.limited, base_pseudo_forces=self.base_force,
            damping=self.out("artificial_damping", "damping"),
            tip_position=self.out("move_to_goal", "tip_position"),
            goal_distance=self.out("move_to_goal", "goal_distance"),
            proximity=sensing.monitor_proximity(self), query=self.query)
        if self.pilot_on:
            inputs.update(pilot_failed=self.out("pilot", "failed"),
                          base_command=self.out("pilot", "base_command"))
        self.add(monitor, "run_monitor", **inputs)

    def settle_optional_inputs(self):
        """Tells every system's optional inputs whether they are connected, so that a
        control step need not ask (mmdrake.core.optional_input)."""
        for system in self.systems.values():
            for optional in optional_inputs(system):
                optional.connected = self.builder.IsConnectedOrExported(optional.port)
