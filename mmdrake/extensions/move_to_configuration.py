"""Move-to-configuration (beyond the paper): a pull on the arm's joints toward a
target configuration, the joint-space counterpart of move-to-goal's eq. 2.

The pilot (paper 6: the planner configures the reactive layer) can hand the arm a
configuration-space goal, such as a collision-free final pose from inverse
kinematics (`mmdrake.sim.feasibility`), where the Cartesian pull cannot find the
way into a confined place.

A pseudo-wrench bundle carries forces and torques on bodies, not joint torques, so
each joint's pseudo-torque tau_i is carried as an action-reaction pair of pure
pseudo-torques about the joint's axis a_i (world frame): +tau_i a_i on the joint's
child body and -tau_i a_i on its parent. MoveRobot's J^T f (eq. 3) maps the pair
to exactly tau_i on joint i and nothing on any other joint: the child's angular
velocity is the parent's plus a_i qdot_i, so every joint nearer the base sees both
halves and they cancel, and a pure torque has no share on the base's translation.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.core.robot import ARM_JOINTS, RobotKinematics, RobotModel

RAMP = 0.1  # rad; within this of the target the pull falls linearly to zero


class MoveToConfiguration(LeafSystem):
    """Pulls the five arm joints toward `target`.

    .. pydrake_system::

        name: MoveToConfiguration
        input_ports:
        - position
        - target
        - gain_scale (optional)
        output_ports:
        - wrenches
        - configuration_error

    `target` (5): the arm joints' target angles, in ARM_JOINTS order (rad).
    `wrenches`: with e = target - q over the arm joints, the joint pseudo-torques
    tau = gain * scale * e / max(|e|, RAMP): a pull of constant size `gain` toward
    the target, as eq. 2's on the tip, tapering to zero at it; each carried as a
    pair of pure pseudo-torques (see the module docstring). No steering.
    `configuration_error` (1): |e| (rad). `gain_scale` (1), when connected,
    multiplies `gain` (0 switches the schema off): the pilot's way to hand over
    from the Cartesian pull.
    """

    def __init__(self, robot: RobotModel, *, gain: float = 1.0):
        super().__init__()
        plant = robot.plant
        self._robot = robot
        self._kin = RobotKinematics(robot)
        self._gain = float(gain)
        self._q_arm = robot.arm_q
        joints = [plant.GetJointByName(n, robot.instance) for n in ARM_JOINTS]
        self._axes = [j.revolute_axis() for j in joints]
        self._frames = [j.frame_on_child() for j in joints]
        self._body = np.array([b for j in joints for b in (j.child_body().index(),
                                                           j.parent_body().index())],
                              dtype=np.int64)
        self._p_BP = np.zeros((2 * len(joints), 3))
        self._source = [f"configuration:{n}" for n in ARM_JOINTS for _ in (0, 1)]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._target_port = self.DeclareVectorInputPort("target", len(ARM_JOINTS))
        self._scale_port = self.DeclareVectorInputPort("gain_scale", 1)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches)
        self.DeclareVectorOutputPort("configuration_error", BasicVector(1),
                                     self._calc_error)

    def _error(self, context) -> np.ndarray:
        q = self._position_port.Eval(context)
        return self._target_port.Eval(context) - q[self._q_arm]

    def _calc_error(self, context, output):
        output.SetAtIndex(0, float(np.linalg.norm(self._error(context))))

    def joint_pseudo_torques(self, context) -> np.ndarray:
        """tau (5), the pull on each arm joint (see the class docstring)."""
        e = self._error(context)
        scale = (self._scale_port.Eval(context)[0] if self._scale_port.HasValue(context)
                 else 1.0)
        return (self._gain * scale / max(float(np.linalg.norm(e)), RAMP)) * e

    def _calc_wrenches(self, context, output):
        tau = self.joint_pseudo_torques(context)
        if not tau.any():
            output.set_value(NO_WRENCHES)
            return
        self._kin.set(self._position_port.Eval(context))
        torque = np.zeros((len(self._body), 3))
        for i, (frame, axis) in enumerate(zip(self._frames, self._axes, strict=True)):
            a_W = frame.CalcRotationMatrixInWorld(self._kin.context) @ axis
            torque[2 * i] = tau[i] * a_W
            torque[2 * i + 1] = -tau[i] * a_W
        output.set_value(PseudoWrenches(
            body=self._body, p_BP=self._p_BP, force=np.zeros_like(torque),
            torque=torque, source=self._source))


def arm_target(robot: RobotModel, q) -> np.ndarray:
    """The arm joints' angles (ARM_JOINTS order) of a full configuration q, such as
    a final pose from `mmdrake.sim.feasibility`: the schema's `target`."""
    return np.asarray(q, dtype=float)[robot.arm_q].copy()


def fixed_target_schema(robot: RobotModel, target, *, gain: float = 1.0,
                        gain_scale: float = 1.0):
    """MoveToConfiguration with a constant target and gain scale, as a diagram with
    only a `position` input and a `wrenches` output: a user schema that
    `build_diagram(scenario, extra_schemas=[lambda bc: fixed_target_schema(
    bc.robot, target)])` wires into MoveRobot as it is. (In the pilot, the target
    and the scale come from the pilot's outputs instead.)"""
    builder = DiagramBuilder()
    schema = builder.AddNamedSystem("move_to_configuration",
                                    MoveToConfiguration(robot, gain=gain))
    target_source = builder.AddNamedSystem(
        "configuration_target", ConstantVectorSource(np.asarray(target, dtype=float)))
    scale_source = builder.AddNamedSystem("configuration_gain_scale",
                                          ConstantVectorSource([float(gain_scale)]))
    builder.Connect(target_source.get_output_port(), schema.GetInputPort("target"))
    builder.Connect(scale_source.get_output_port(), schema.GetInputPort("gain_scale"))
    builder.ExportInput(schema.GetInputPort("position"), "position")
    builder.ExportOutput(schema.GetOutputPort("wrenches"), "wrenches")
    diagram = builder.Build()
    diagram.set_name("move_to_configuration")
    return diagram
