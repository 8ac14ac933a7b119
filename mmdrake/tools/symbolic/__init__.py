"""Symbolic kinematics and dynamics from the model file: the paper's `motion.m` in Drake.

Section 3 of the paper derives the mobile manipulator's transforms, Jacobians and
dynamics symbolically from a mechanism description (Mathematica) and splices them
into C. Here the engine is Drake's symbolic plant (`MultibodyPlant.ToSymbolic()`) on
the project's own model, `models/mrv2_a251.urdf`:

- the joint positions are `Variable`s, named as in the paper: x, y (base), q1
  (steering), q3 ... q7 (arm; the paper's q2 = -q1 cancels the steering, see the model);
- the link lengths and heights are symbols, not numbers: every fixed joint-origin
  translation read from the model is replaced, in the symbolic context, by a symbol
  (`FixedOffsetFrame.SetPoseInParentFrame` sets a context parameter): L4, L5 (upper
  arm, forearm), L6 (wrist-tilt axis to gripper tip), and the shoulder height split
  as the paper's rows 2 and 3 do, d2 (base height, 0.61 m) + d3 (base top to shoulder,
  0.254 m). A translation this table does not name gets a symbol `p_<frame>_<axis>`.
  Rotations within 1e-12 of axis permutations (all of this model's) are set exactly,
  without URDF's 6e-17 leftovers of rpy = pi/2;
- masses, centres of mass and central inertias are symbols in the context too
  (m_<body>, cx_<body>, Ixx_<body> ..., only the model's non-zero entries). With
  `inertia="numeric"` (default) they are replaced by the model's values as exact
  rationals before simplifying; with `inertia="symbolic"` they stay symbols. Gravity
  is the symbol g (9.81 m/s^2): the gravity terms are linear in it.

Drake gives raw expression trees; sympy shows them (Drake has no simplifier or code
printer in Python). Each entry is first made, straight from Drake's tree, a canonical
polynomial over exact rationals in the parameters, sin q and cos q (sin^2 -> 1 - cos^2),
so an entry that is zero is exactly zero and two equal entries are identical. It is
then shown in one of two forms:
- product (kinematics: poses, positions, Jacobians): each parameter monomial's
  coefficient trigsimp'd, which gives the paper's printed form
  `x + L4*cos(q3)*sin(q4) + L5*cos(q3)*sin(q4 + q5) + ...`;
- auto (dynamics: mass matrix, gravity): the harmonic form, a sum of cos/sin of integer
  combinations of the angles with polynomial coefficients (`5*L4*L5*cos(q5)`), unless
  that needs differences of angles (cos(q3 - q4)), then the product form.
With numeric inertia the mass matrix's centre-of-mass offsets are the model's numbers
(0.127 m, not L4/2), so lengths appear both as symbols and inside those numbers.
Measured on 2 cores: the end effector's position 0.35 s, its pose 1.4 s, its spatial
Jacobian 1.1 s, the mass matrix 1.7-2 s, gravity 0.01 s; with symbolic inertia the
mass matrix takes about 33 s (rational-function arithmetic: Drake divides by composite
masses).

Printers: text, LaTeX, a C function with a clear signature, the paper's spliced-C
style (`ee_world->x = ...;`), and Python source / a compiled Python function (fast
forward kinematics). `mmdrake symbolic` is the command line.

Modules: `model` (the symbolic plant and the quantities), `simplify` (Drake's trees to
exact normal forms) over `algebra` (the normal and readable forms), `printing` (the
printers), `cli` (the command), `common` (the result type, names and errors).
"""

from mmdrake.tools.symbolic.cli import register_cli
from mmdrake.tools.symbolic.common import (
    LANGS,
    WHATS,
    Derived,
    UnknownNameError,
    exact,
)
from mmdrake.tools.symbolic.model import (
    JOINT_SYMBOLS,
    LENGTH_DOCS,
    LENGTH_SYMBOLS,
    SymbolicRobot,
)
from mmdrake.tools.symbolic.printing import (
    default_function_name,
    make_function,
    render,
    to_c,
    to_c_paper,
    to_latex,
    to_python,
    to_text,
)

__all__ = [
    "JOINT_SYMBOLS", "LANGS", "LENGTH_DOCS", "LENGTH_SYMBOLS", "WHATS", "Derived",
    "SymbolicRobot", "UnknownNameError", "default_function_name", "exact",
    "make_function", "register_cli", "render", "to_c", "to_c_paper", "to_latex",
    "to_python", "to_text",
]
