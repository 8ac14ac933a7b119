"""The diagram builder: figure 1 of the paper wired in Drake, one step per system.

    integrator (q) ─┬─> MultibodyPositionToGeometryPose ─> SceneGraph ─> Meshcat
                    ├─> motor schemas (move-to-goal, avoid-static-obstacle, ...)
                    │        └─ wrenches_i ─┐         goal_distance ─> damping ─┐
                    └───────────────────────┴─> MoveRobot ─rates─> [extensions] ┘
                                  SpeedLimits ─> [VelocityDamper] ─> integrator

`build_diagram` adds the systems in the order data flows. With `method: paper`
the diagram holds the paper's core alone: no extension, no pilot.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
    SceneGraph,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort

from mmdrake.core.damping import ArtificialDamping
from mmdrake.core.robot import RobotModel
from mmdrake.sim import config as sc
from mmdrake.sim import wiring
from mmdrake.sim.monitor import RunMonitor
from mmdrake.sim.validate import validate
from mmdrake.sim.world import add_world, check_start_free


@dataclasses.dataclass
class BuildContext:
    """What a schema factory gets to build a schema for this diagram."""

    scenario: sc.Scenario
    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel
    robot_geometries: dict
    obstacle_names: dict


SchemaFactory = Callable[[BuildContext], LeafSystem]


@dataclasses.dataclass
class MobileManipulatorDiagram:
    """The built diagram and handles to its parts (`systems`: every one by name)."""

    diagram: Diagram
    scenario: sc.Scenario
    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel
    systems: dict[str, LeafSystem]
    schemas: list
    rates: OutputPort
    robot_geometries: dict
    obstacle_names: dict
    meshcat: Meshcat | None = None
    visualizer: MeshcatVisualizer | None = None

    integrator = property(lambda self: self.systems["integrator"])
    move_to_goal = property(lambda self: self.systems["move_to_goal"])
    avoid = property(lambda self: self.systems["avoid_static_obstacle"])
    damping = property(lambda self: self.systems["artificial_damping"])
    move_robot = property(lambda self: self.systems["move_robot"])
    monitor = property(lambda self: self.systems["run_monitor"])
    pilot = property(lambda self: self.systems.get("pilot"))

    def start_positions(self) -> np.ndarray:
        return self.robot.positions_from_dict(dataclasses.asdict(self.scenario.start))

    def release(self):
        """Frees the diagram (its plant, SceneGraph and contexts) once nothing more
        is read from it; the handles are unusable after.

        pydrake 1.51 keeps a diagram that holds Python systems alive forever
        (RobotLocomotion/drake#22515): each Python system is owned from C++ and
        reaches its diagram through its attributes. Dropping every subsystem's
        attributes breaks the loop, so a process that runs many scenarios (the
        benchmark's suite) keeps only the systems' small remains, not every plant,
        SceneGraph and log."""
        pending = [self.diagram]
        while pending:
            system = pending.pop()
            if isinstance(system, Diagram):
                pending.extend(system.GetSystems())
            attributes = getattr(system, "__dict__", None)
            if attributes is not None:
                attributes.clear()
        self.systems.clear()
        self.schemas.clear()


def build_diagram(scenario: sc.Scenario, *, meshcat: Meshcat | None = None,
                  extra_schemas: Sequence[SchemaFactory] = (),
                  source: str = "<scenario>") -> MobileManipulatorDiagram:
    """Builds the complete diagram of one scenario.

    `extra_schemas` are factories of user schemas: LeafSystems with an output port
    `wrenches` (PseudoWrenches) and inputs named `position` and/or `query`.
    Raises ScenarioError when the start pose is in collision, or the scenario (made
    in Python, say) passes a limit of `mmdrake.sim.limits`.
    """
    s = scenario
    validate(s, source, allow_unreachable=True)
    builder = DiagramBuilder()
    world = add_world(builder, s)
    w = wiring.Wiring(builder, s, world)
    w.add_integrator()
    w.add_goal_schemas()
    w.add_obstacle_schemas()
    w.add_posture_and_escape_schemas()
    bc = BuildContext(s, world.plant, world.scene_graph, world.robot,
                      world.robot_geometries, world.obstacle_names)
    for factory in extra_schemas:
        w.add_user_schema(factory(bc))
    functions = w.choose_damping()
    w.add_pilot()
    w.add_damping(ArtificialDamping(functions))
    w.add_move_robot()
    w.add_rate_chain()
    w.add_monitor(RunMonitor(
        world.robot, world.robot_geometries, world.obstacle_names, s.control_period,
        s.stop, influence=s.controller.avoid_obstacles.influence,
        pilot=sc.pilot_on(s),
        moving=frozenset(ob.name for ob in sc.moving_obstacles(s))))
    w.settle_optional_inputs()
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, world.scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix="scene"))
    diagram = builder.Build()
    diagram.set_name(f"mmdrake:{s.name}")
    built = MobileManipulatorDiagram(
        diagram=diagram, scenario=s, plant=world.plant, scene_graph=world.scene_graph,
        robot=world.robot, systems=w.systems, schemas=w.schemas, rates=w.rates,
        robot_geometries=world.robot_geometries, obstacle_names=world.obstacle_names,
        meshcat=meshcat, visualizer=visualizer)
    check_start_free(built, source)
    return built
