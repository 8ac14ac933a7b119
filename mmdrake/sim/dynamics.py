"""Dynamic mode (paper 4, step 5, with torques): the robot as a discrete
MultibodyPlant, driven from MoveRobot's rates by a velocity-tracking torque
controller.

    rates ─> RateReference ─ desired state ─> gain ─ + ─ actuation ─> plant ─┐
               ^       └──── feed-forward ──────────┘                    │
               │ position                  ^ state (every plant step)     │
               └──── PlantSampler (every control period) <────────────────┘
                          └─> position (what the schemas read)

`DynamicRobot` stands in the diagram where the kinematic integrator stands, with
the same ports (`rates` in, `position` out), so the reactive layer (every schema,
MoveRobot, the rate chain) is the same in both modes. The plant carries the
model's masses and inertias, gravity, an actuator on every joint whose effort the
plant clips at its limit (the model's estimates), and the obstacles as collision
geometry: point contact (Drake's compliant point contact, solved by TAMSI), the
robot's own pairs filtered as in the kinematic world (only robot.SELF_PAIRS
touch). The synchro-drive base is driven by forces on its x and y joints limited
by the wheels' traction; the wheels' heading is a joint with its own actuator.

The controller is a velocity loop with a computed-torque feed-forward:
u = K (v_d - v) + M(q) vdot_d + C(q, v_d) v_d - tau_g(q), where K is each joint's
velocity gain (1/s) times its own inertia, the diagonal of the plant's mass matrix
at the start (so an error decays at about that rate), and the feed-forward is the
plant's own inverse dynamics at the desired motion (a payload welded into the plant
is counted), computed by RateReference every control step and held. The plant
clips u at the effort limits. Between control steps only Drake's C++ systems run
(the plant, the gain, the log), and the diagram keeps no continuous state: the
simulator takes only the plant's discrete steps.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    DiscreteContactApproximation,
)
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, MatrixGain, Multiplexer

from mmdrake.core.robot import JOINTS, RobotModel, add_robot
from mmdrake.sim import config as sc
from mmdrake.sim.effort_meter import ContactMeter, effort_summary
from mmdrake.sim.rate_tracking import PlantSampler, RateReference
from mmdrake.sim.world import add_obstacles, self_pair_filter

GRAVITY = 9.81  # m/s^2
# The wheels' friction on the floor (estimate: rubber on a lab floor): the base's
# horizontal force is at most this times the robot's weight.
TRACTION_COEFFICIENT = 0.5
# Velocity gains of the controller (1/s): the rate at which a velocity error decays.
VELOCITY_GAIN = {"base_x": 20.0, "base_y": 20.0, "steer": 50.0, "waist": 50.0,
                 "shoulder": 50.0, "elbow": 50.0, "wrist_tilt": 50.0,
                 "wrist_twist": 50.0}
# The payload: a point-like mass between the fingers, this far along the gripper's
# axis from the wrist-twist joint (the tip is at 0.152 m), with a 3 cm radius.
PAYLOAD_OFFSET = 0.122  # m
PAYLOAD_RADIUS = 0.03  # m


def add_payload(plant, instance, mass: float):
    """Welds a mass of `mass` kg into the gripper (nothing when 0)."""
    if mass <= 0.0:
        return None
    gripper = plant.GetBodyByName("gripper", instance)
    inertia = SpatialInertia(mass, np.zeros(3), UnitInertia.SolidSphere(PAYLOAD_RADIUS))
    body = plant.AddRigidBody("payload", instance, inertia)
    plant.WeldFrames(gripper.body_frame(), body.body_frame(),
                     RigidTransform([0.0, 0.0, PAYLOAD_OFFSET]))
    return body


class DynamicRobot(Diagram):
    """The robot's plant and its torque controller, in the kinematic integrator's
    place.

    .. pydrake_system::

        name: DynamicRobot
        input_ports:
        - rates
        output_ports:
        - position
        - state

    `rates` (7, RATES): the commanded rates after the rate chain. `position` (nq):
    the plant's positions sampled every control period. `state` (nq + nv): the
    plant's state at every plant step.
    """

    def __init__(self, s: sc.Scenario, q0):
        super().__init__()
        d = s.dynamics
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, d.time_step)
        plant.set_name("dynamic_plant")
        scene_graph.set_name("contact_scene_graph")
        plant.set_contact_model(ContactModel.kPoint)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kTamsi)
        instance = add_robot(plant)
        add_payload(plant, instance, d.payload)
        obstacle_ids = add_obstacles(plant, s.obstacles)
        self.mass = sum(plant.get_body(b).default_mass()
                        for b in plant.GetBodyIndices(instance))
        self.traction = TRACTION_COEFFICIENT * self.mass * GRAVITY
        for name in ("base_x", "base_y"):  # the square inscribed in the friction disc
            plant.GetJointActuatorByName(f"{name}_motor", instance).set_effort_limit(
                self.traction / np.sqrt(2.0))
        # Outputs computed when read (the log and the contact meter), not at every step.
        plant.SetUseSampledOutputPorts(False)
        plant.Finalize()
        plant.SetDefaultPositions(np.asarray(q0, dtype=float))
        robot = RobotModel(plant, instance)
        geometries = robot.collision_geometries(scene_graph.model_inspector())
        scene_graph.collision_filter_manager().Apply(self_pair_filter(geometries))
        self.plant, self.robot = plant, robot
        self.time_step = d.time_step
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
        actuators.sort(key=lambda a: a.input_start())
        self.joint_names = [a.joint().name() for a in actuators]
        self.effort_limits = np.array([a.effort_limit() for a in actuators])

        sampler = builder.AddNamedSystem("plant_sampler", PlantSampler(
            robot.nq, robot.nv, s.control_period, d.time_step, q0))
        reference = builder.AddNamedSystem("rate_reference", RateReference(
            robot, s.control_period, q0))
        state = plant.get_state_output_port()
        builder.Connect(state, sampler.get_input_port())
        builder.Connect(sampler.get_output_port(), reference.GetInputPort("position"))
        self._logger = self._add_controller(builder, reference)
        names = {g: info.name for g, info in geometries.items()}
        names.update({g: ob.name for g, ob in zip(obstacle_ids, s.obstacles, strict=True)})
        self.contacts = builder.AddNamedSystem("contact_meter",
                                               ContactMeter(s.control_period, names))
        builder.Connect(plant.get_contact_results_output_port(),
                        self.contacts.get_input_port())
        builder.ExportInput(reference.GetInputPort("rates"), "rates")
        builder.ExportOutput(sampler.get_output_port(), "position")
        builder.ExportOutput(state, "state")
        builder.BuildInto(self)

    def _add_controller(self, builder, reference):
        """The velocity controller (the module's docstring): the plant's state, the
        desired state and the feed-forward in one vector, x_c = [x; x_d; u_ff], and
        u = G x_c; returns a log of x_c at every plant step, from which
        `trajectory` recovers what was asked, applied and missed."""
        plant, robot = self.plant, self.robot
        n, nu = robot.nq + robot.nv, plant.num_actuators()
        Bt = plant.MakeActuationMatrix().T  # nu x nv, a permutation here
        error = np.zeros((nu, 2 * n + nu))  # x_c -> v_d - v, in the actuators' order
        error[:, robot.nq:n] = -Bt
        error[:, n + robot.nq:2 * n] = Bt
        kd = np.zeros(robot.nv)
        for name in JOINTS:
            kd[robot.v_index[name]] = VELOCITY_GAIN[name]
        inertia = np.diag(plant.CalcMassMatrix(plant.CreateDefaultContext()))
        gain = np.diag(Bt @ (kd * inertia)) @ error
        gain[:, 2 * n:] = np.eye(nu)
        self._error, self._gain = error, gain
        both = builder.AddNamedSystem("controller_inputs", Multiplexer([n, n, nu]))
        builder.Connect(plant.get_state_output_port(), both.get_input_port(0))
        builder.Connect(reference.GetOutputPort("desired_state"), both.get_input_port(1))
        builder.Connect(reference.GetOutputPort("feedforward"), both.get_input_port(2))
        actuation = builder.AddNamedSystem("velocity_controller", MatrixGain(gain))
        builder.Connect(both.get_output_port(), actuation.get_input_port())
        # The plant clips the actuation to its actuators' effort limits.
        builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port())
        logger = LogVectorOutput(both.get_output_port(), builder, self.time_step)
        logger.set_name("controller_log")
        return logger

    def trajectory(self, root_context) -> dict[str, np.ndarray]:
        """The per-step log: `plant_t` (n) and `plant_log` (3 nu x n: the asked and
        the applied actuation, after the plant's clipping at the effort limits, and
        each actuator's joint velocity error), rows in the order of `joint_names`."""
        log = self._logger.FindLog(root_context)
        x_c = log.data()
        asked = self._gain @ x_c
        limit = self.effort_limits[:, None]
        applied = np.clip(asked, -limit, limit)
        rows = np.vstack((asked, applied, self._error @ x_c))
        return {"plant_t": log.sample_times().copy(), "plant_log": rows}

    def applied_efforts(self, traj: dict) -> np.ndarray:
        """The applied actuation (n x nu) of a `trajectory`."""
        nu = len(self.joint_names)
        return traj["plant_log"][nu:2 * nu].T

    def report(self, traj: dict) -> dict:
        """The run report's `dynamics` object, from a run's `trajectory`."""
        out = {"time_step": self.time_step, "contact_model": "point (Drake's compliant "
               "point contact, TAMSI)", "robot_mass": self.mass,
               "traction_limit": self.traction,
               "plant_steps": max(len(traj["plant_t"]) - 1, 0)}
        out.update(effort_summary(traj["plant_log"], self.time_step, self.joint_names,
                                  self.effort_limits))
        out["contact_force_peaks"] = self.contacts.summary()
        return out
