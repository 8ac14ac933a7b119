"""What the symbolic modules share: the result of a derivation, its names and errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import sympy as sp

WHATS = ("position", "pose", "jacobian", "translational-jacobian", "mass-matrix",
         "gravity")
LANGS = ("text", "latex", "c", "c-paper", "python")
AXES = "xyz"


class UnknownNameError(ValueError):
    """A frame, joint or option value the model does not have; lists the ones it has.
    `option` names the command-line option it came from."""

    def __init__(self, message: str, option: str = "--frame"):
        super().__init__(message)
        self.option = option


def exact(value: float) -> sp.Rational:
    """The model's number as the exact decimal it was written as (15 significant
    digits: 0.0444, not the binary double's 0.04440000000000000072...)."""
    return sp.Rational(f"{float(value):.15g}")


@dataclasses.dataclass(frozen=True)
class Derived:
    """One derived quantity: a simplified sympy matrix and what it is.

    q: position symbols in the plant's order (the inputs); params: every parameter
    symbol of the robot in a fixed order with its model value (the C and Python
    functions take them in this order); labels: a name for each entry (row-major).
    """

    what: str
    title: str
    matrix: sp.Matrix
    labels: tuple[str, ...]
    q: tuple[sp.Symbol, ...]
    joints: tuple[str, ...]
    params: tuple[tuple[sp.Symbol, sp.Rational], ...]
    seconds: float
    symmetric: bool = False
    stem: str = "ee_world"

    def entries(self) -> list[sp.Expr]:
        return list(self.matrix)

    def param_values(self) -> np.ndarray:
        return np.array([float(v) for _, v in self.params])
