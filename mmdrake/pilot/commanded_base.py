"""The commanded base: the pilot's planned motion in place of the base's rates."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.robot import RATES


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
