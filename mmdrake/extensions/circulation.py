"""Circulation (beyond the paper): a tangential field that takes the base round
obstacles instead of stopping it where repulsion and attraction balance."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.avoid_static_obstacle import Proximity, RepulsionProfile
from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, wrap_angle


class Circulation(LeafSystem):
    """A force on the base along z x R, R the summed horizontal repulsion on the
    robot (which J^T carries to the base joints), so the base goes round.

    .. pydrake_system::

        name: Circulation
        input_ports:
        - position
        - proximity
        - circulation_scale (optional)
        - repulsion_scale (optional)
        - route_heading (optional)
        output_ports:
        - wrenches

    `profile` and `steer_gain` are the avoid-static-obstacle schema's, whose
    `proximity` this reads. The sense is chosen once, toward the goal's side, when
    obstacles come into range and kept until none is: one sense for all obstacles
    in range, so neighbours cannot cancel each other (discrete state, updated
    every `period`). With `sense_from_route` and `route_heading` connected (the
    pilot's navigator: x, y of its waypoint and 1), the side is the planned
    route's instead, where the shortest way round goes. `circulation_scale` (the
    pilot) multiplies the gain; a scale above 1 is the pilot's boundary following,
    which keeps the sense and, with `gain` 0, switches the field on at the scale
    itself. `repulsion_scale` (the pilot's final approach) scales it with the
    repulsion: at full strength against scaled fields it would drive the base
    round the obstacle, away from the goal.
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float,
                 profile: RepulsionProfile, steer_gain: float, period: float,
                 sense_from_route: bool = False):
        super().__init__()
        self._circulation = float(gain)
        self._profile = profile
        self._steer_gain = float(steer_gain)
        self._goal = np.asarray(goal, dtype=float)
        self._sense_from_route = bool(sense_from_route)
        self._base_body = robot.base_body
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._proximity_port = self.DeclareAbstractInputPort(
            "proximity", AbstractValue.Make(Proximity()))
        self._scale = OptionalInput(self.DeclareVectorInputPort("circulation_scale", 1))
        self._repulsion = OptionalInput(self.DeclareVectorInputPort("repulsion_scale", 1))
        self._route = OptionalInput(self.DeclareVectorInputPort("route_heading", 3))
        self._route_port = self._route.port
        self._body = bodies(self._base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._source = ("circulation",)
        self._sense = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update_sense)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _base_repulsion(self, prox) -> np.ndarray:
        """R: the horizontal sum of the repulsive forces in range, on every part of
        the robot. Through J^T it is what the obstacles push the base with (the arm
        rides on the base), so the base circulates when its arm, reaching ahead,
        meets an obstacle first."""
        return prox.horizontal_repulsion(self._profile)

    def _circulation_gain(self, context) -> tuple[float, bool]:
        """(gain, following): the gain, scaled by the pilot's input when connected;
        a scale above 1 is the pilot's boundary following, which keeps the sense
        and, with `circulation` 0 (off), switches it on at the scale itself."""
        if not self._scale.has_value(context):
            return self._circulation, False
        scale = self._scale.port.Eval(context)[0]
        following = scale > 1.0
        if self._circulation:
            return self._circulation * scale, following
        return (scale if following else 0.0), following

    def _update_sense(self, context, discrete_state):
        sense = context.get_discrete_state(self._sense).get_value()[0]
        R = self._base_repulsion(self._proximity_port.EvalAbstract(context).get_value())
        _, following = self._circulation_gain(context)
        if not R.any():
            sense = sense if following else 0.0
        elif sense == 0.0:
            q = self._position_port.Eval(context)
            g = self._goal[:2] - q[self._i_xy]
            if self._sense_from_route and self._route.has_value(context):
                wx, wy, ok = self._route_port.Eval(context)
                if ok and (wx, wy) != tuple(q[self._i_xy]):
                    g = np.array([wx, wy]) - q[self._i_xy]
            sense = 1.0 if (-R[1] * g[0] + R[0] * g[1]) >= 0.0 else -1.0
        discrete_state.set_value(self._sense, [sense])

    def _calc(self, context, output):
        gain = self._circulation_gain(context)[0]
        sense = context.get_discrete_state(self._sense).get_value()[0]
        if gain <= 0.0 or sense == 0.0:
            output.set_value(NO_WRENCHES)
            return
        rx, ry = self._base_repulsion(
            self._proximity_port.EvalAbstract(context).get_value()).tolist()
        if not (rx or ry):
            output.set_value(NO_WRENCHES)
            return
        scale = self._repulsion.value(context)
        steer_angle = self._position_port.Eval(context)[self._i_steer]
        k = float(gain * scale * sense)
        fx, fy = k * -ry, k * rx
        s = (self._steer_gain * math.hypot(fx, fy) / self._profile.gain
             * wrap_angle(math.atan2(fy, fx) - steer_angle))
        output.set_value(PseudoWrenches.of(
            self._body, self._zero_row, np.array(((fx, fy, k * 0.0),)), self._zero_row,
            self._source, float(s), {"circulation": s}))
