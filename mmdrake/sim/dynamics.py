"""Dynamic mode (paper 4, step 5, with torques): the robot as a discrete
MultibodyPlant, driven from MoveRobot's rates by a velocity-tracking torque
controller.

    rates ─> RateReference ─> gain, InverseDynamics ─ actuation ─> plant ─┐
               ^ position        ^ state (every plant step)              │
               └──── PlantSampler (every control period) <───────────────┘
                          └─> position (what the schemas read)

`DynamicRobot` stands in the diagram where the kinematic integrator stands, with
the same ports (`rates` in, `position` out), so the reactive layer (every schema,
MoveRobot, the rate chain) is the same in both modes. The plant carries the
model's masses and inertias, gravity, an actuator on every joint whose effort the
plant clips at its limit (the model's estimates), and the obstacles as collision
geometry: point contact (Drake's compliant point contact, solved by TAMSI), the
robot's own pairs filtered as in the kinematic world (only
robot.SELF_PAIRS touch). The synchro-drive base is driven by forces on its x and
y joints limited by the wheels' traction; the wheels' heading is a joint with its
own actuator.

The controller is a velocity-tracking inverse dynamics controller built from
Drake's systems: a gain gives the desired acceleration kd (v_d - v) and Drake's
InverseDynamics turns it into tau = M(q) kd (v_d - v) + C(q, v) v - tau_g(q), the
plant itself its model (so it knows the payload): gravity is compensated exactly
and each joint's velocity error decays at the rate kd until an effort limit is
reached. It is what InverseDynamicsController computes with no position or
integral gain, without that controller's integrator: the diagram keeps no
continuous state, so the simulator only takes the plant's discrete steps. Between
control steps only Drake's C++ systems run (the plant, the controller, the log).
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
from pydrake.systems.controllers import InverseDynamics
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
        # Outputs computed when read (the log, the contact meter), not at every step.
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
        """The velocity controller (the module's docstring) and a per-step log of
        the asked and the applied actuation and each actuator's joint velocity
        error (all in the actuators' order); returns the log."""
        plant, robot = self.plant, self.robot
        n = robot.nq + robot.nv
        B = plant.MakeActuationMatrix()  # nv x nu, a permutation here
        pick = np.zeros((robot.nv, 2 * n))  # [x; x_d] -> v_d - v
        pick[:, robot.nq:n] = -np.eye(robot.nv)
        pick[:, n + robot.nq:] = np.eye(robot.nv)
        kd = np.zeros(robot.nv)
        for name in JOINTS:
            kd[robot.v_index[name]] = VELOCITY_GAIN[name]
        both = builder.AddNamedSystem("state_and_reference", Multiplexer([n, n]))
        builder.Connect(plant.get_state_output_port(), both.get_input_port(0))
        builder.Connect(reference.get_output_port(), both.get_input_port(1))
        gain = builder.AddNamedSystem("velocity_gain", MatrixGain(np.diag(kd) @ pick))
        builder.Connect(both.get_output_port(), gain.get_input_port())
        dynamics = builder.AddNamedSystem("inverse_dynamics", InverseDynamics(plant))
        builder.Connect(plant.get_state_output_port(),
                        dynamics.get_input_port_estimated_state())
        builder.Connect(gain.get_output_port(),
                        dynamics.get_input_port_desired_acceleration())
        asked = builder.AddNamedSystem("actuation", MatrixGain(B.T))
        builder.Connect(dynamics.get_output_port_generalized_force(),
                        asked.get_input_port())
        # The plant clips the actuation to its actuators' effort limits.
        builder.Connect(asked.get_output_port(), plant.get_actuation_input_port())
        error = builder.AddNamedSystem("rate_error", MatrixGain(B.T @ -pick))
        builder.Connect(both.get_output_port(), error.get_input_port())
        nu = plant.num_actuators()
        rows = builder.AddNamedSystem("effort_rows", Multiplexer([nu, nu, nu]))
        builder.Connect(asked.get_output_port(), rows.get_input_port(0))
        builder.Connect(plant.get_net_actuation_output_port(), rows.get_input_port(1))
        builder.Connect(error.get_output_port(), rows.get_input_port(2))
        logger = LogVectorOutput(rows.get_output_port(), builder, self.time_step)
        logger.set_name("effort_log")
        return logger

    def trajectory(self, root_context) -> dict[str, np.ndarray]:
        """The per-step log of `_add_log`: `plant_t` (n) and `plant_log` (3 nu x n:
        asked, applied, velocity error), rows in the order of `joint_names`."""
        log = self._logger.FindLog(root_context)
        return {"plant_t": log.sample_times().copy(), "plant_log": log.data().copy()}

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
