"""Unwinding (beyond the paper): the waist turned the long way round its limit.

The base never turns, so the waist alone points the arm, and its range leaves a
blind sector behind it. When the goal's bearing lies across that sector from the
waist, the tip's pull turns the waist the short way, into its limit, where
joint-limit avoidance holds it: a dead stop. Then a pseudo-torque turns the waist
the long way round, the only way to the goal's bearing.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, arm_reach, wrap_angle

REACHING_BACK = 0.05  # m; an arm whose tip is this far behind the waist axis


def waist_detour(waist: float, bearing: float, limit: float,
                 tolerance: float = 0.2, reach: float = 1.0) -> float:
    """+1 or -1, the way the waist must turn to point the arm at `bearing` (rad,
    world frame: the base never turns) when the short way crosses the blind sector
    beyond its limits (+-`limit`); 0 when the short way is open or the waist is
    within `tolerance` of where it must go. `reach` is `robot.arm_reach`: an arm
    reaching back over the top (reach < -REACHING_BACK) points opposite to the
    waist, which must then point at the bearing + pi; an arm nearly upright keeps
    the waist's own direction, so the target does not flip as it passes upright."""
    if reach < -REACHING_BACK:
        bearing = wrap_angle(bearing + math.pi)
    target = min(max(bearing, -limit), limit)
    short = wrap_angle(bearing - waist)
    if abs(target - waist) < tolerance or (short > 0) == (target > waist):
        return 0.0
    return 1.0 if target > waist else -1.0


class Unwind(LeafSystem):
    """A waist pseudo-torque the long way round when the short way is blocked.

    .. pydrake_system::

        name: Unwind
        input_ports:
        - position
        - unwind_scale (optional)
        output_ports:
        - wrenches

    The torque, `gain` x `waist_detour` about the world's z (which the base never
    leaves), acts on the waist's child body and, opposite, on its parent, so
    J^T maps it onto the waist alone. `unwind_scale` (1), when connected, gates
    it: the pilot turns it on only once the waist is pinned at its limit (on its
    own it would also swing the arm round whenever the base passes beside the
    goal, which costs more than it saves).
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float):
        super().__init__()
        self._goal = np.asarray(goal, dtype=float).reshape(3)
        self._gain = float(gain)
        self._i_x = robot.q_index["base_x"]
        self._i_y = robot.q_index["base_y"]
        self._i_waist = robot.q_index["waist"]
        self._i_bend = [robot.q_index[n] for n in ("shoulder", "elbow", "wrist_tilt")]
        self._limit = float(robot.q_upper[self._i_waist])
        waist = robot.plant.GetJointByName("waist", robot.instance)
        self._bodies = [int(waist.child_body().index()), int(waist.parent_body().index())]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._scale = OptionalInput(self.DeclareVectorInputPort("unwind_scale", 1))
        self._body = bodies(*self._bodies)
        self._zero_rows = rows(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._source = ("unwind", "unwind")
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def torque(self, context, q) -> float:
        """The waist pseudo-torque; 0 while the short way is open or the gate is 0."""
        scale = self._scale.value(context)
        if scale == 0.0:
            return 0.0
        dx = self._goal[0] - q[self._i_x]
        dy = self._goal[1] - q[self._i_y]
        if scale == 0.0 or dx * dx + dy * dy < 1e-12:
            return 0.0
        return scale * self._gain * waist_detour(
            q[self._i_waist], math.atan2(dy, dx), self._limit,
            reach=arm_reach(*q[self._i_bend]))

    def _calc(self, context, output):
        if self._scale.value(context) == 0.0:
            output.set_value(NO_WRENCHES)
            return
        turn = self.torque(context, self._position_port.Eval(context))
        if not turn:
            output.set_value(NO_WRENCHES)
            return
        output.set_value(PseudoWrenches.of(
            self._body, self._zero_rows, self._zero_rows,
            np.array(((0.0, 0.0, turn), (0.0, 0.0, -turn))), self._source))
