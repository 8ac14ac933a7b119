"""Joint-limit avoidance (beyond the paper): arm joints pushed off their limits."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.core.robot import ARM_JOINTS, RobotModel, rotate

MARGIN = 0.35  # rad; the push acts within this distance of a limit


class AvoidJointLimits(LeafSystem):
    """Joint-limit avoidance (beyond the paper): pushes arm joints off their limits.

    Within `margin` (rad) of a limit, a pseudo-torque rising linearly from zero to
    `gain` at the limit turns the joint back. It is expressed as pseudo-wrenches, like
    every schema's output: a torque about the joint's axis on the child body and the
    opposite torque on the parent body, so J^T maps it onto that joint alone.
    .. pydrake_system::

        name: AvoidJointLimits
        input_ports:
        - position
        - gain_scale (optional)
        output_ports:
        - wrenches

    `gain_scale` (1), when connected, multiplies `gain` (the pilot's final approach).
    """

    def __init__(self, robot: RobotModel, *, gain: float, margin: float = MARGIN):
        super().__init__()
        if not margin > 0:
            raise ValueError(f"margin must be positive, got {margin}")
        plant = robot.plant
        self._gain, self._margin = float(gain), float(margin)
        self._kin = robot.kinematics
        self._joints = []
        for name in ARM_JOINTS:
            joint = plant.GetJointByName(name, robot.instance)
            self._joints.append((
                robot.q_index[name], robot.q_lower[robot.q_index[name]],
                robot.q_upper[robot.q_index[name]], joint.frame_on_child(),
                joint.revolute_axis(), int(joint.child_body().index()),
                int(joint.parent_body().index()), name))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._scale = OptionalInput(self.DeclareVectorInputPort("gain_scale", 1))
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        q = self._position_port.Eval(context)
        values = q.tolist()
        margin = self._margin
        near = [j for j in self._joints
                if values[j[0]] - j[1] < margin or j[2] - values[j[0]] < margin]
        if not near:
            output.set_value(NO_WRENCHES)
            return
        gain = self._gain
        if self._scale.has_value(context):
            gain *= self._scale.port.Eval(context)[0]
        body, torque, source = [], [], []
        for i, lo, hi, frame, axis, child, parent, name in near:
            push = 0.0
            if values[i] - lo < margin:
                push = gain * (margin - (values[i] - lo)) / margin
            elif hi - values[i] < margin:
                push = -gain * (margin - (hi - values[i])) / margin
            if push == 0.0:
                continue
            self._kin.set(q)
            a_W = rotate(frame.CalcRotationMatrixInWorld(self._kin.context), axis)
            body += [child, parent]
            torque += [push * a_W, -push * a_W]
            source += [f"joint_limit:{name}"] * 2
        n = len(body)
        if not n:
            output.set_value(NO_WRENCHES)
            return
        output.set_value(PseudoWrenches.of(
            np.array(body, dtype=np.int64), np.zeros((n, 3)), np.zeros((n, 3)),
            np.array(torque), source))
