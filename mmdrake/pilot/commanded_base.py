"""The commanded base: the pilot's planned motion in place of the base's rates."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.robot import DRIVE_SPEED_LIMIT, RATES, fold_line_angle

HOLD_GAIN = 2.0  # 1/s: the drive speed per metre from the place the base is held at
HOLD_STEER_GAIN = 5.0  # 1/s: the wheels onto the line to that place


class CommandedBase(LeafSystem):
    """Replaces the steering rate and the drive speed while the pilot drives.

    .. pydrake_system::

        name: CommandedBase
        input_ports:
        - rates
        - base_command
        output_ports:
        - rates

    `base_command` (3): steering rate (rad/s), drive speed (m/s), and on (not 0)
    while the pilot drives a planned motion of the base (paper section 6); the
    arm's rates pass through, as the schemas and MoveRobot give them. Placed before
    the speed limits and the velocity damper, which bound the commanded motion
    like any other.
    """

    def __init__(self):
        super().__init__()
        self._rates_port = self.DeclareVectorInputPort("rates", len(RATES))
        self._command_port = self.DeclareVectorInputPort("base_command", 3)
        self.DeclareVectorOutputPort("rates", BasicVector(len(RATES)), self._calc)

    def _calc(self, context, output):
        command = self._command_port.Eval(context)
        if not command[2]:
            output.SetFromVector(self._rates_port.Eval(context))
            return
        rates = np.array(self._rates_port.Eval(context))
        rates[0], rates[1] = command[0], command[1]
        output.SetFromVector(rates)


def hold_command(place, x: float, y: float, steer: float,
                 top: float = DRIVE_SPEED_LIMIT) -> tuple[float, float]:
    """(steering rate, drive speed) that take a base at (x, y) with wheel angle
    `steer` to `place` (x, y) and hold it there: the wheels turned onto the line to
    it, the drive proportional to the distance (HOLD_GAIN) up to `top` (m/s),
    slowed by the cosine of the wheels' error."""
    dx, dy = place[0] - x, place[1] - y
    d = math.hypot(dx, dy)
    if d < 0.005:
        return 0.0, 0.0
    bearing = math.atan2(dy, dx)
    error = fold_line_angle(bearing - steer)
    ahead = 1.0 if math.cos(bearing - steer) >= 0.0 else -1.0
    speed = min(top, HOLD_GAIN * d) * max(math.cos(error), 0.0)
    return HOLD_STEER_GAIN * error, ahead * speed
