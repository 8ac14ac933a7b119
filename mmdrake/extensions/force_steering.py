"""Force steering and sliding (beyond the paper): the wheels steered onto the line
of the base's summed pseudo-force, and that force slid along nearby obstacles.

The paper's steering (4.1) sums the schemas' steering pseudo-torques, each
proportional to an angle error. They can cancel with the wheels across the base's
pseudo-force, where the drive gets nothing: a dead stop. Force steering turns the
wheels toward the line of the summed base pseudo-force (its direction or the
opposite, whichever is nearer: a synchro-drive drives both ways), so steering
settles only where the drive gets the whole force.
"""

from __future__ import annotations

import math

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.avoid_static_obstacle import Proximity
from mmdrake.core.robot import RATES, RobotModel, fold_line_angle

FEEDFORWARD = 1.0  # the fraction of the force line's turn rate the wheels also turn at


class ForceSteering(LeafSystem):
    """Replaces MoveRobot's steering rate and drive speed.

    .. pydrake_system::

        name: ForceSteering
        input_ports:
        - position
        - damping
        - rates
        - base_pseudo_forces
        output_ports:
        - rates

    `base_pseudo_forces` (3): J^T f on the base's x, y and steering joints
    (MoveRobot's output of that name, or Sliding's). `rates` in: MoveRobot's; out:
    the same arm rates, the drive (the force along the wheels) / c_drive, and the
    steering rate (J^T f on the steering joint + `gain` x the wheels' angle to the
    force's line) / c_steer, plus a feed-forward: the wheels also turn at
    `feedforward` x the rate at which the force's line turns (its backward
    difference over one `period`, held as discrete state). Proportional steering
    alone lags a turning force by rate * c / k, and a lagging synchro-drive drives
    off the line it should follow.
    """

    def __init__(self, robot: RobotModel, *, gain: float, period: float,
                 feedforward: float = FEEDFORWARD):
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"period must be positive, got {period}")
        self._gain = float(gain)
        self._feedforward = float(feedforward)
        self._period = float(period)
        self._q_steer = robot.q_index["steer"]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._damping_port = self.DeclareVectorInputPort("damping", len(RATES))
        self._rates_port = self.DeclareVectorInputPort("rates", len(RATES))
        self._force_port = self.DeclareVectorInputPort("base_pseudo_forces", 3)
        # [angle of the force's line at the last control step, whether it had one]
        self._line = self.DeclareDiscreteState(2)
        if self._feedforward:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update_line)
        self.DeclareVectorOutputPort("rates", BasicVector(len(RATES)), self._calc)

    def _force_line(self, context):
        fx, fy, _ = self._force_port.Eval(context)
        return math.atan2(fy, fx) if fx or fy else None

    def _update_line(self, context, discrete_state):
        line = self._force_line(context)
        discrete_state.set_value(self._line, [0.0, 0.0] if line is None else [line, 1.0])

    def _calc(self, context, output):
        fx, fy, tau_steer = self._force_port.Eval(context).tolist()
        s = self._position_port.Eval(context)[self._q_steer]
        c = self._damping_port.Eval(context).tolist()
        rates = self._rates_port.Eval(context)
        line = math.atan2(fy, fx) if fx or fy else None
        error = 0.0 if line is None else fold_line_angle(line - s)
        rates[0] = (tau_steer + self._gain * error) / c[0]
        rates[1] = (fx * math.cos(s) + fy * math.sin(s)) / c[1]
        if self._feedforward and line is not None:
            last, had = context.get_discrete_state(self._line).get_value()
            if had:
                rates[0] += self._feedforward * fold_line_angle(line - last) / self._period
        output.SetFromVector(rates)


class Sliding(LeafSystem):
    """The base's pseudo-force without its component into nearby obstacles.

    .. pydrake_system::

        name: Sliding
        input_ports:
        - base_pseudo_forces
        - proximity
        output_ports:
        - base_pseudo_forces

    For each obstacle within `slide_range` of the base, the force's component into
    it is removed in proportion to nearness (full at `margin`, none at the range):
    the wheels steer along the obstacle rather than into it, and the velocity
    damper does not stall the base against it.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict, *,
                 slide_range: float, margin: float):
        super().__init__()
        if not slide_range > margin:
            raise ValueError(f"slide_range {slide_range} must exceed margin {margin}")
        self._range, self._margin = float(slide_range), float(margin)
        self._base_keys = {gid.get_value() for gid, info in robot_geometries.items()
                           if info.body == robot.base_body}
        self._force_port = self.DeclareVectorInputPort("base_pseudo_forces", 3)
        self._proximity_port = self.DeclareAbstractInputPort(
            "proximity", AbstractValue.Make(Proximity()))
        self.DeclareVectorOutputPort("base_pseudo_forces", BasicVector(3), self._calc)

    def slide(self, fx: float, fy: float, prox: Proximity) -> tuple[float, float]:
        base_keys = self._base_keys
        for i, key in enumerate(prox.robot_keys()):
            if key not in base_keys:
                continue
            d = prox.distance[i]
            n0, n1, _ = prox.n_away[i].tolist()
            norm = math.hypot(n0, n1)
            if norm < 1e-9:
                continue
            nx, ny = n0 / norm, n1 / norm
            into = fx * nx + fy * ny
            if into < 0:
                w = min(1.0, max(0.0, (self._range - d) / (self._range - self._margin)))
                fx, fy = fx - w * into * nx, fy - w * into * ny
        return fx, fy

    def _calc(self, context, output):
        forces = self._force_port.Eval(context)
        prox = self._proximity_port.EvalAbstract(context).get_value()
        if not prox.distance:
            output.SetFromVector(forces)
            return
        fx, fy, tau_steer = forces.tolist()
        fx, fy = self.slide(fx, fy, prox)
        output.SetFromVector([fx, fy, tau_steer])
