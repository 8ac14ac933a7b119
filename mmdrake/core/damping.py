"""Artificial damping functions (paper 4.4, figure 2) and the system that evaluates them.

Each joint's damping c_i sets its speed from its pseudo-torque, qdot_i = tau_i / c_i
(eq. 1). A damping function is constant or piecewise-linear in the distance from
the end effector to the goal, held constant beyond its first and last breakpoints.
"""

from __future__ import annotations

import bisect

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.robot import RATES


class PiecewiseLinear:
    """c(d): linear between breakpoints (d_k, c_k), constant outside them."""

    def __init__(self, distances, values):
        self.distances = np.asarray(distances, dtype=float).reshape(-1)
        self.values = np.asarray(values, dtype=float).reshape(-1)
        if self.values.size == 0:
            raise ValueError("needs at least one value")
        if self.values.size == 1 and self.distances.size == 0:
            self.distances = np.zeros(1)
        if self.distances.size != self.values.size:
            raise ValueError(f"{self.distances.size} distances for "
                             f"{self.values.size} values")
        if not np.all(np.isfinite(self.values)) or np.any(self.values <= 0):
            raise ValueError(f"values must be positive and finite, got "
                             f"{self.values.tolist()}")
        if not np.all(np.isfinite(self.distances)) or np.any(self.distances < 0):
            raise ValueError("distances must be finite and not negative")
        if np.any(np.diff(self.distances) <= 0):
            raise ValueError("distances must increase strictly")
        self._xs, self._ys = self.distances.tolist(), self.values.tolist()
        self._slopes = [(self._ys[k + 1] - self._ys[k]) / (self._xs[k + 1] - self._xs[k])
                        for k in range(len(self._xs) - 1)]

    def key(self) -> tuple:
        """Equal for equal functions."""
        return (tuple(self._xs), tuple(self._ys))

    @property
    def is_constant(self) -> bool:
        return bool(np.all(self.values == self.values[0]))

    def __call__(self, distance: float) -> float:
        """c(distance), as numpy.interp computes it, in Python floats."""
        xs, ys = self._xs, self._ys
        d = float(distance)
        if d < xs[0]:
            return ys[0]
        if d > xs[-1]:
            return ys[-1]
        if d != d:
            return ys[0] if len(xs) == 1 else d
        k = bisect.bisect_right(xs, d) - 1
        if k == len(xs) - 1 or xs[k] == d:
            return ys[k]
        return self._slopes[k] * (d - xs[k]) + ys[k]


def paper_damping() -> dict[str, PiecewiseLinear]:
    """Figure 2's shape: base damping rises near the goal, arm damping falls.

    Far from the goal the base moves freely and the arm is stiff; from 1.2 m to
    0.3 m the base damping rises 5x, from 1.6 m to 0.4 m the arm's falls 20x, so
    the arm preshapes as the base arrives (the values of scenarios/fig7). The
    numbers are this project's; the paper gives only the shape.
    """
    base = PiecewiseLinear([0.3, 1.2], [5.0, 1.0])
    arm = PiecewiseLinear([0.4, 1.6], [0.5, 10.0])
    return {"steer": base, "drive": base, "waist": arm, "shoulder": arm,
            "elbow": arm, "wrist_tilt": arm, "wrist_twist": arm}


class ArtificialDamping(LeafSystem):
    """Evaluates one damping function per rate (steer, drive, five arm joints).

    .. pydrake_system::

        name: ArtificialDamping
        input_ports:
        - goal_distance
        output_ports:
        - damping

    `goal_distance` (1): from the end effector to the goal (m). `damping` (7): c_i
    for each of `RATES`, in that order (eq. 1).
    """

    def __init__(self, functions: dict[str, PiecewiseLinear]):
        super().__init__()
        missing = set(RATES) - set(functions)
        if missing:
            raise ValueError(f"no damping function for {sorted(missing)}")
        self._functions = [functions[n] for n in RATES]
        self._constant = all(f.is_constant for f in self._functions)
        self._constant_values = np.array([f.values[0] for f in self._functions])
        # Rates sharing a function (figure 2: the base's two, the arm's five) share
        # its evaluation.
        distinct: dict[tuple, int] = {}
        self._index = [distinct.setdefault(f.key(), len(distinct))
                       for f in self._functions]
        self._distinct = [None] * len(distinct)
        for f, i in zip(self._functions, self._index, strict=True):
            self._distinct[i] = f
        self._distance_port = self.DeclareVectorInputPort("goal_distance", 1)
        self.DeclareVectorOutputPort(
            "damping", BasicVector(len(RATES)), self._calc,
            {self.nothing_ticket() if self._constant else self._distance_port.ticket()})

    def functions(self) -> dict[str, PiecewiseLinear]:
        return dict(zip(RATES, self._functions, strict=True))

    def _calc(self, context, output):
        if self._constant:
            output.SetFromVector(self._constant_values)
            return
        d = self._distance_port.Eval(context)[0]
        values = [f(d) for f in self._distinct]
        output.SetFromVector([values[i] for i in self._index])
