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
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import time
from fractions import Fraction

import numpy as np
import sympy as sp
from pydrake.math import RigidTransform_, RotationMatrix_
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    FrameIndex,
    JacobianWrtVariable,
    RotationalInertia_,
    SpatialInertia_,
)
from pydrake.symbolic import Expression, ExpressionKind, Variable

from mmdrake.core.robot import BASE_HEIGHT, TIP_FRAME, make_robot_plant

# The paper's names for the joint positions (section 3, mechanism description).
JOINT_SYMBOLS = {"base_x": "x", "base_y": "y", "steer": "q1", "waist": "q3",
                 "shoulder": "q4", "elbow": "q5", "wrist_tilt": "q6",
                 "wrist_twist": "q7"}

# Joint-origin translations (frame name, axis) -> the symbols whose sum they are, and
# the value of each but the last (the last takes the remainder of the model's number).
LENGTH_SYMBOLS = {
    ("waist_parent", 2): (("d2", BASE_HEIGHT), ("d3", None)),
    ("elbow_parent", 0): (("L4", None),),
    ("wrist_tilt_parent", 0): (("L5", None),),
    (TIP_FRAME, 2): (("L6", None),),
}
LENGTH_DOCS = {"L4": "upper arm, shoulder to elbow", "L5": "forearm, elbow to wrist tilt",
               "L6": "wrist tilt axis to gripper tip", "d2": "base height (floor to top)",
               "d3": "base top to shoulder axis", "g": "gravity (m/s^2)"}

WHATS = ("position", "pose", "jacobian", "translational-jacobian", "mass-matrix",
         "gravity")
LANGS = ("text", "latex", "c", "c-paper", "python")
_AXES = "xyz"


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


# --------------------------------------------------------------------------- algebra

def _canonical(items, n: int) -> dict:
    """{exponents: Fraction} with sin^2 -> 1 - cos^2 for each of the n angles (the
    exponents start with n sines, then n cosines): a normal form, so an expression
    that is zero is empty here."""
    todo = [(list(m), c) for m, c in items]
    out: dict[tuple, Fraction] = {}
    while todo:
        m, c = todo.pop()
        i = next((i for i in range(n) if m[i] >= 2), None)
        if i is not None:
            m1 = list(m)
            m1[i] -= 2
            m2 = list(m1)
            m2[n + i] += 2
            todo += [(m1, c), (m2, -c)]
            continue
        key = tuple(m)
        out[key] = out.get(key, 0) + c
    return {m: c for m, c in out.items() if c != 0}


def _fraction(c) -> Fraction:
    return Fraction(int(c.numerator), int(c.denominator))


def _monomial(gens, exps) -> sp.Expr:
    return sp.Mul(*[g**k for g, k in zip(gens, exps, strict=True) if k])


def _product_form(terms: dict, trig: dict, gens: list) -> sp.Expr:
    """Group by parameter monomial; trigsimp each coefficient (sums of angles appear
    as in the paper's printed expression)."""
    n = len(trig["S"])
    groups: dict[tuple, sp.Expr] = {}
    sc = trig["S"] + trig["C"]
    for m, c in terms.items():
        t = sp.Rational(c.numerator, c.denominator) * _monomial(sc, m[:2 * n])
        groups[m[2 * n:]] = groups.get(m[2 * n:], 0) + t
    out = []
    for key, coeff in groups.items():
        coeff = sp.trigsimp(coeff.xreplace(trig["from_sc"]))
        out.append(sp.factor_terms(coeff) * _monomial(gens, key))
    return sp.Add(*out)


_COS = {1: {1: (Fraction(1, 2), Fraction(0)), -1: (Fraction(1, 2), Fraction(0))}}
_SIN = {1: (Fraction(0), Fraction(-1, 2)), -1: (Fraction(0), Fraction(1, 2))}


def _cmul(a, b):
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def _series_mul(a: dict, b: dict) -> dict:
    out: dict = {}
    for ka, va in a.items():
        for kb, vb in b.items():
            p = _cmul(va, vb)
            o = out.get(ka + kb, (Fraction(0), Fraction(0)))
            out[ka + kb] = (o[0] + p[0], o[1] + p[1])
    return out


def _factor_series(s: int, c: int, cache={}) -> dict:  # noqa: B006 - a memo
    """sin^s cos^c of one angle as {k: complex coefficient of e^(i k q)}."""
    if (s, c) not in cache:
        out = {0: (Fraction(1), Fraction(0))}
        for _ in range(c):
            out = _series_mul(out, _COS[1])
        for _ in range(s):
            out = _series_mul(out, _SIN)
        cache[(s, c)] = out
    return cache[(s, c)]


def _harmonic_form(terms: dict, trig: dict, gens: list) -> tuple[sp.Expr, bool]:
    """Product-to-sum: a canonical sum of cos/sin of integer combinations of the angles,
    each with a polynomial coefficient in the parameters; and whether any combination
    mixes signs (q3 - q4)."""
    n = len(trig["S"])
    acc: dict[tuple, tuple] = {}
    for m, c in terms.items():
        series = {(): (Fraction(1), Fraction(0))}
        for i in range(n):
            f = _factor_series(m[i], m[n + i])
            series = {ka + (kb,): _cmul(va, vb)
                      for ka, va in series.items() for kb, vb in f.items()}
        for k, v in series.items():
            key = (k, m[2 * n:])
            o = acc.get(key, (Fraction(0), Fraction(0)))
            acc[key] = (o[0] + c * v[0], o[1] + c * v[1])
    angles = trig["angles"]
    groups: dict[sp.Expr, sp.Expr] = {}
    mixed = False
    for (k, pm), (re_, im_) in acc.items():
        nz = next((x for x in k if x), 0)
        if nz < 0 or not (re_ or im_):
            continue                              # the conjugate of a canonical k
        mixed = mixed or any(x < 0 for x in k)
        mono = _monomial(gens, pm)
        if nz == 0:
            parts = [(sp.S.One, re_)]
        else:
            arg = sp.Add(*[ki * a for ki, a in zip(k, angles, strict=True) if ki])
            parts = [(sp.cos(arg), 2 * re_), (sp.sin(arg), -2 * im_)]
        for h, coef in parts:
            if coef:
                groups[h] = groups.get(h, 0) + sp.Rational(coef.numerator,
                                                           coef.denominator) * mono
    return sp.Add(*[coef * h for h, coef in groups.items()]), mixed


# --------------------------------------------------------------------------- the robot

def _expressions(values) -> np.ndarray:
    return np.array([Expression(float(v)) for v in values], dtype=object)


class SymbolicRobot:
    """Drake's symbolic plant of the model, with lengths and inertias as parameters.

    inertia: "numeric" (the model's masses and inertias, exact) or "symbolic"
    (m_<body>, c<axis>_<body>, I<ab>_<body> kept as symbols).
    """

    def __init__(self, inertia: str = "numeric"):
        if inertia not in ("numeric", "symbolic"):
            raise UnknownNameError(f"inertia must be numeric or symbolic, not {inertia!r}",
                                   "--inertia")
        self.inertia = inertia
        self.plant, self.model = make_robot_plant()
        self.splant = self.plant.ToSymbolic()
        self.context = self.splant.CreateDefaultContext()
        numeric_context = self.plant.CreateDefaultContext()
        self._memo: dict = {}
        self._symbols: dict[str, sp.Symbol] = {}

        # Joint positions, in the plant's order (revolute: an angle; prismatic: a length).
        q_vars, self.q, self.joints, self.angles, self.linear_q = [], [], [], [], []
        by_start = {self.plant.get_joint(j).position_start(): self.plant.get_joint(j)
                    for j in self.plant.GetJointIndices()
                    if self.plant.get_joint(j).num_positions() > 0}
        for i in range(self.plant.num_positions()):
            joint = by_start[i]
            if joint.type_name() not in ("revolute", "prismatic"):
                raise NotImplementedError(f"joint {joint.name()}: {joint.type_name()} "
                                          "joints are not supported")
            var, sym = self._new(JOINT_SYMBOLS.get(joint.name(), joint.name()))
            q_vars.append(var)
            self.q.append(sym)
            self.joints.append(joint.name())
            (self.angles if joint.type_name() == "revolute" else self.linear_q).append(sym)
        self.splant.SetPositions(self.context, np.array([Expression(v) for v in q_vars]))

        # Fixed frames: exact rotations, symbolic translations (paper 3's L4, L5, L6, d).
        self.params: dict[sp.Symbol, sp.Rational] = {}
        self.param_docs: dict[sp.Symbol, str] = {}
        for i in range(self.plant.num_frames()):
            frame = self.plant.get_frame(FrameIndex(i))
            if not isinstance(frame, FixedOffsetFrame):
                continue
            X = frame.GetPoseInParentFrame(numeric_context)
            p = [Expression(v) for v in X.translation()]
            for axis, value in enumerate(X.translation()):
                if value == 0.0:
                    continue
                names = LENGTH_SYMBOLS.get((frame.name(), axis),
                                           ((f"p_{frame.name()}_{_AXES[axis]}", None),))
                total, rest = Expression(0), exact(value)
                for name, part in names:
                    v = rest if part is None else exact(part)
                    rest -= v
                    var, sym = self._new(name)
                    self.params[sym] = v
                    self.param_docs[sym] = LENGTH_DOCS.get(
                        name, f"{frame.name()} origin {_AXES[axis]} in its parent")
                    total = total + var
                p[axis] = total
            self.splant.get_frame(FrameIndex(i)).SetPoseInParentFrame(
                self.context, RigidTransform_[Expression](self._exact_rotation(X), p))

        # Inertias: symbols in the context; substituted now or kept.
        self._inertia_values: dict[sp.Symbol, sp.Rational] = {}
        for b in self.plant.GetBodyIndices(self.model.instance):
            body = self.plant.get_body(b)
            M = body.default_spatial_inertia()
            mass = M.get_mass()
            if mass == 0.0:
                continue
            com = M.get_com()
            I_cm = M.Shift(com).CalcRotationalInertia()
            name = body.name()
            m_e = self._inertia_symbol(f"m_{name}", mass)
            c_e = [self._inertia_symbol(f"c{_AXES[k]}_{name}", com[k]) for k in range(3)]
            mom, prod = I_cm.get_moments(), I_cm.get_products()
            I_e = [self._inertia_symbol(f"I{a}_{name}", v) for a, v in
                   zip(("xx", "yy", "zz", "xy", "xz", "yz"), [*mom, *prod], strict=True)]
            spatial = SpatialInertia_[Expression].MakeFromCentralInertia(
                m_e, np.array(c_e), RotationalInertia_[Expression](*I_e))
            self.splant.get_body(b).SetSpatialInertiaInBodyFrame(self.context, spatial)
        if inertia == "symbolic":
            for sym, v in self._inertia_values.items():
                self.params[sym] = v
                self.param_docs[sym] = "mass (kg), centre of mass (m) or inertia (kg m^2)"

        # Gravity: the terms are linear in it; computed with the model's g, scaled to g.
        g_W = self.plant.gravity_field().gravity_vector()
        self.g_value = exact(float(np.linalg.norm(g_W)))
        self.g = sp.Symbol("g", real=True)
        self.params[self.g] = self.g_value
        self.param_docs[self.g] = LENGTH_DOCS["g"]

        self._setup_ring()

    # ---- construction helpers
    def _new(self, name: str):
        var = Variable(name)
        sym = sp.Symbol(name, real=True)
        self._memo[var.get_id()] = sym
        self._symbols[name] = sym
        return var, sym

    def _inertia_symbol(self, name: str, value: float) -> Expression:
        if value == 0.0:
            return Expression(0.0)
        var, sym = self._new(name)
        self._inertia_values[sym] = exact(value)
        return Expression(var)

    @staticmethod
    def _exact_rotation(X) -> RotationMatrix_[Expression]:
        """The rotation with entries within 1e-12 of 0, +-1 made exact (URDF's rpy of
        pi/2 leaves 6e-17), so sin/cos products cancel exactly."""
        R = X.rotation().matrix()
        snapped = np.round(R)
        if np.allclose(R, snapped, atol=1e-12, rtol=0):
            R = snapped + 0.0
        return RotationMatrix_[Expression](np.array([[Expression(float(v)) for v in row]
                                                     for row in R]))

    def symbol(self, name: str) -> sp.Symbol:
        """The sympy symbol of a joint position or parameter by name (x, q3, L4, ...)."""
        try:
            return self._symbols[name]
        except KeyError:
            raise UnknownNameError(f"no symbol {name!r}; symbols: "
                                   + ", ".join(self._symbols), "symbol") from None

    # ---- names
    def frame_names(self) -> list[str]:
        return sorted({self.plant.get_frame(FrameIndex(i)).name()
                       for i in range(self.plant.num_frames())} - {"__model__"})

    def joint_names(self) -> list[str]:
        return [self.plant.get_joint(j).name() for j in self.plant.GetJointIndices()]

    def resolve_frame(self, name: str):
        """A frame of the symbolic plant by frame name, or by joint name (the joint's
        child frame: the point on its axis where the moved body attaches)."""
        if name in self.joint_names():
            numeric = self.plant.GetJointByName(name).frame_on_child()
        elif self.plant.HasFrameNamed(name) and name != "__model__":
            numeric = self.plant.GetFrameByName(name)
        else:
            raise UnknownNameError(
                f"no frame or joint named {name!r}; frames: "
                + ", ".join(self.frame_names()) + "; joints: "
                + ", ".join(self.joint_names()))
        return self.splant.get_frame(numeric.index())

    # ---- simplification
    def _setup_ring(self):
        """The polynomial ring the expressions are normalised in: sin q, cos q of each
        angle, the prismatic positions, the parameters (and 1/mass in symbolic mode)."""
        n = len(self.angles)
        S = [sp.Symbol(f"_s_{a.name}") for a in self.angles]
        C = [sp.Symbol(f"_c_{a.name}") for a in self.angles]
        gens = S + C + list(self.linear_q) + list(self.params)
        # Numeric inertia: only constants are ever divided by, a polynomial ring will
        # do. Symbolic: Drake divides by (composite) masses, so rational functions,
        # whose denominators cancel in the end.
        if self.inertia == "numeric":
            self._ring = sp.ring(gens, sp.QQ)[0]
        else:
            self._ring = sp.field(gens, sp.QQ)[0]
        R = self._ring
        self._n = n
        self._gens_back = gens[2 * n:]
        self._to_sc = {}
        for a, s_, c in zip(self.angles, S, C, strict=True):
            self._to_sc[sp.sin(a)], self._to_sc[sp.cos(a)] = s_, c
        self._from_sc = {v: k for k, v in self._to_sc.items()}
        self._S, self._C = S, C
        # Drake variable id -> ring element (a generator, or a number in numeric mode).
        by_name = {g.name: R.gens[k] for k, g in enumerate(gens)}
        self._var_ring, self._trig_index = {}, {}
        for var_id, sym in self._memo.items():
            if sym in self.angles:
                self._trig_index[var_id] = self.angles.index(sym)
            elif sym in self._inertia_values and self.inertia == "numeric":
                v = self._inertia_values[sym]
                self._var_ring[var_id] = R(sp.QQ(int(v.p), int(v.q)))
            else:
                self._var_ring[var_id] = by_name[sym.name]

    def _ring_of(self, e):
        """A Drake Expression as a ring element, built bottom-up (no sympy expand)."""
        R = self._ring
        if isinstance(e, float | int):
            v = exact(e)
            return R(sp.QQ(int(v.p), int(v.q)))
        kind = e.get_kind()
        _, args = e.Unapply()
        if kind == ExpressionKind.Constant:
            return self._ring_of(args[0])
        if kind == ExpressionKind.Var:
            return self._var_ring[args[0].get_id()]
        if kind == ExpressionKind.Add:
            out = R.zero
            for a in args:
                out += self._ring_of(a)
            return out
        if kind == ExpressionKind.Mul:
            out = R.one
            for a in args:
                out *= self._ring_of(a)
            return out
        if kind in (ExpressionKind.Sin, ExpressionKind.Cos):
            a = args[0]
            if a.get_kind() == ExpressionKind.Var:
                i = self._trig_index.get(a.Unapply()[1][0].get_id())
                if i is not None:
                    return R.gens[i if kind == ExpressionKind.Sin else self._n + i]
        if kind == ExpressionKind.Pow:
            k = args[1]
            k = float(k.Evaluate()) if isinstance(k, Expression) else float(k)
            if k == int(k) and k >= 0:
                return self._ring_of(args[0]) ** int(k)
            if k == -1:
                return self._inverse(args[0])
        if kind == ExpressionKind.Div:
            return self._ring_of(args[0]) * self._inverse(args[1])
        raise NotImplementedError(f"cannot normalise the term {e} (a {kind})")

    def _inverse(self, e):
        d = self._ring_of(e)
        if self.inertia == "numeric" and not d.is_ground:
            raise NotImplementedError(f"cannot normalise a division by {e}")
        return self._ring.one / d

    def _canonical_of(self, p) -> dict:
        if self.inertia == "symbolic":
            if not p.denom.is_ground:
                raise NotImplementedError(f"not a polynomial in the parameters: {p}")
            p = p.numer.quo_ground(p.denom.LC)
        return _canonical(((m, _fraction(c)) for m, c in p.terms()), self._n)

    def _terms(self, e) -> dict:
        """The canonical {exponents: Fraction} of a Drake Expression or sympy expr."""
        if isinstance(e, sp.Basic):
            e = e.xreplace(self._to_sc)
            e = e.xreplace({f: exact(f) for f in e.atoms(sp.Float)})
            if self.inertia == "numeric":
                e = e.xreplace(self._inertia_values)
            p = self._ring.from_expr(e)
        else:
            p = self._ring_of(e)
        return self._canonical_of(p)

    def _readable(self, terms: dict, form: str) -> sp.Expr:
        if not terms:
            return sp.S.Zero
        trig = {"angles": list(self.angles), "S": self._S, "C": self._C,
                "from_sc": self._from_sc}
        if form in ("harmonic", "auto"):
            expr, mixed = _harmonic_form(terms, trig, self._gens_back)
            if form == "harmonic" or not mixed:
                return expr
        return _product_form(terms, trig, self._gens_back)

    def simplify(self, expr, form: str = "product") -> sp.Expr:
        """A Drake Expression or sympy expression (polynomial in the parameters, sin q
        and cos q) in normal form, shown in the product (the paper's printed form),
        harmonic (sums of cos/sin of angle combinations) or auto form (harmonic unless
        that needs differences of angles such as cos(q3 - q4))."""
        return self._readable(self._terms(expr), form)

    def _derive(self, what, title, drake_matrix, labels, form, stem="ee_world",
                t0=None, scale=None, check_symmetric=False):
        A = np.asarray(drake_matrix, dtype=object)
        if A.ndim == 1:
            A = A.reshape(-1, 1)
        rows, cols = A.shape
        terms = {}
        for i in range(rows):
            for j in range(cols):
                p = self._ring_of(A[i, j])
                if scale is not None:
                    p = p * scale
                terms[i, j] = self._canonical_of(p)
        symmetric = check_symmetric and rows == cols and all(
            terms[i, j] == terms[j, i] for i in range(rows) for j in range(i))
        cache: dict = {}
        entries = []
        for i in range(rows):
            for j in range(cols):
                key = tuple(sorted(terms[i, j].items()))
                if key not in cache:
                    cache[key] = self._readable(terms[i, j], form)
                entries.append(cache[key])
        return Derived(what=what, title=title, matrix=sp.Matrix(rows, cols, entries),
                       labels=tuple(labels), q=tuple(self.q), joints=tuple(self.joints),
                       params=tuple(self.params.items()),
                       seconds=time.perf_counter() - t0, symmetric=symmetric, stem=stem)

    def _point(self, frame_name, offset):
        frame = self.resolve_frame(frame_name)
        offset = [exact(v) for v in (offset if offset is not None else (0, 0, 0))]
        if len(offset) != 3:
            raise UnknownNameError("the offset is 3 numbers, x y z in the frame (m)",
                                   "--offset")
        where = frame_name if not any(offset) else \
            f"point [{' '.join(str(float(v)) for v in offset)}] of {frame_name}"
        stem = "ee_world" if frame_name == TIP_FRAME and not any(offset) \
            else re.sub(r"\W", "_", frame_name) + "_world"
        return frame, np.array([float(v) for v in offset]), where, stem

    # ---- the quantities (paper 3: transforms, Jacobians, equations of motion)
    def position(self, frame: str = TIP_FRAME, offset=None) -> Derived:
        """The world position of a point (a frame's origin by default)."""
        t0 = time.perf_counter()
        F, p, where, stem = self._point(frame, offset)
        X = self.splant.CalcRelativeTransform(self.context, self.splant.world_frame(), F)
        p_W = X.multiply(_expressions(p)) if p.any() else X.translation()
        return self._derive("position", f"position of {where} in world", p_W,
                            [f"{stem}.{a}" for a in _AXES], "product", stem, t0=t0)

    def pose(self, frame: str = TIP_FRAME) -> Derived:
        """The 4x4 homogeneous transform X_WF of a frame (paper's T[0,8])."""
        t0 = time.perf_counter()
        F, _, _, stem = self._point(frame, None)
        X = self.splant.CalcRelativeTransform(self.context, self.splant.world_frame(), F)
        return self._derive("pose", f"pose X_W_{frame} (4x4, world from {frame})",
                            X.GetAsMatrix4(),
                            [f"X[{i}][{j}]" for i in range(4) for j in range(4)],
                            "product", stem, t0=t0)

    def jacobian(self, frame: str = TIP_FRAME, offset=None,
                 translational: bool = False) -> Derived:
        """The point's Jacobian w.r.t. the velocities (here = qdot): 6 x nv, rows
        angular then translational velocity in world (Drake's order; paper 4.3), or the
        3 x nv translational part."""
        t0 = time.perf_counter()
        F, p, where, stem = self._point(frame, offset)
        W = self.splant.world_frame()
        if translational:
            J = self.splant.CalcJacobianTranslationalVelocity(
                self.context, JacobianWrtVariable.kV, F, _expressions(p),
                W, W)
            rows = [f"v{a}" for a in _AXES]
        else:
            J = self.splant.CalcJacobianSpatialVelocity(
                self.context, JacobianWrtVariable.kV, F, _expressions(p),
                W, W)
            rows = [f"w{a}" for a in _AXES] + [f"v{a}" for a in _AXES]
        labels = [f"J[{r}][{q}]" for r in rows for q in self.q]
        kind = "translational Jacobian" if translational else "spatial Jacobian"
        columns = ", ".join(map(str, self.q))
        return self._derive("translational-jacobian" if translational else "jacobian",
                            f"{kind} of {where} in world, columns {columns}",
                            J, labels, "product", stem, t0=t0)

    def mass_matrix(self) -> Derived:
        """M(q) of M(q) vdot + C(q, v) v = tau_g(q) + tau (Drake's CalcMassMatrix)."""
        t0 = time.perf_counter()
        M = self.splant.CalcMassMatrix(self.context)
        n = len(self.q)
        return self._derive("mass-matrix", "mass matrix M(q)",
                            M, [f"M[{self.q[i]}][{self.q[j]}]" for i in range(n)
                                for j in range(n)],
                            "auto", "M", t0=t0, check_symmetric=True)

    def gravity(self) -> Derived:
        """tau_g(q), the generalized gravity forces on the right-hand side of the
        equations of motion (Drake's CalcGravityGeneralizedForces), in terms of g."""
        t0 = time.perf_counter()
        tau = self.splant.CalcGravityGeneralizedForces(self.context)
        return self._derive("gravity", "gravity generalized forces tau_g(q)",
                            tau, [f"tau_g[{s}]" for s in self.q], "auto", "tau_g",
                            t0=t0, scale=self._ring(self.g) * self._ring(
                                sp.QQ(int(self.g_value.q), int(self.g_value.p))))

    def derive(self, what: str, frame: str = TIP_FRAME, offset=None) -> Derived:
        """Any of WHATS by name (the command line's --what)."""
        if what == "position":
            return self.position(frame, offset)
        if what == "pose":
            if offset is not None and any(offset):
                raise UnknownNameError("applies to a point; a pose is a frame's",
                                       "--offset")
            return self.pose(frame)
        if what in ("jacobian", "translational-jacobian"):
            return self.jacobian(frame, offset, translational=what != "jacobian")
        if what == "mass-matrix":
            return self.mass_matrix()
        if what == "gravity":
            return self.gravity()
        raise UnknownNameError(f"no quantity {what!r}; choose from {', '.join(WHATS)}",
                               "--what")


# --------------------------------------------------------------------------- printers

def _sstr(e) -> str:
    # order="none" keeps sympy's canonical argument order: x first, cos(q3)*sin(q4),
    # as the paper prints it.
    return sp.sstr(e, order="none")


def _legend(d: Derived, comment: str) -> list[str]:
    qs = ", ".join(f"{s} = {j}" for s, j in zip(d.q, d.joints, strict=True))
    ps = ", ".join(f"{s} = {float(v):g}" for s, v in d.params)
    return [f"{comment} {d.title} (derived in {d.seconds:.2f} s)",
            f"{comment} positions: {qs}",
            f"{comment} parameters (model values): {ps}"]


def _listed(d: Derived):
    """(label, expr) of the entries worth printing: non-zero, upper triangle if
    symmetric."""
    rows, cols = d.matrix.shape
    for i in range(rows):
        for j in range(cols):
            e = d.matrix[i, j]
            if (e != 0 or d.what == "position") and not (d.symmetric and j < i):
                yield d.labels[i * cols + j], e


def to_text(d: Derived) -> str:
    """Readable text: one `label = expression` line per non-zero entry."""
    lines = _legend(d, "#")
    if d.matrix.shape[1] > 1 or d.what == "gravity":
        lines.append("# entries not listed are 0"
                     + ("; symmetric, upper triangle listed" if d.symmetric else ""))
    lines += [f"{label} = {_sstr(e)}" for label, e in _listed(d)]
    return "\n".join(lines) + "\n"


def to_latex(d: Derived) -> str:
    """LaTeX: an aligned list for a vector, a bmatrix for a matrix."""
    head = [line.replace("#", "%", 1) for line in _legend(d, "#")]
    if d.matrix.shape[1] == 1:
        body = ["\\begin{aligned}"]
        names = ([f"p_{{{a}}}" for a in _AXES] if d.what == "position"
                 else [f"\\tau_{{g,{sp.latex(q)}}}" for q in d.q])
        body += [f"  {n} &= {sp.latex(e, order='none')} \\\\"
                 for n, e in zip(names, d.matrix, strict=True)]
        body.append("\\end{aligned}")
    else:
        body = [sp.latex(d.matrix, order="none", mat_delim="[", mat_str="bmatrix")]
    return "\n".join(head + body) + "\n"


def _c_ident(name: str) -> str:
    name = re.sub(r"\W", "_", name)
    return name if not name[0].isdigit() else "_" + name


def default_function_name(d: Derived, frame: str | None = None) -> str:
    base = d.what.replace("-", "_")
    return _c_ident(f"mmdrake_{base}" + (f"_{frame}" if frame else ""))


def _shape_doc(d: Derived) -> str:
    rows, cols = d.matrix.shape
    return f"{rows}" if cols == 1 else f"{rows}x{cols}, row-major"


def _unpack_inputs(d, used, template: str) -> list[str]:
    """One line per used position q[i] and parameter p[i], in `template`'s syntax."""
    lines = [template.format(name=sym, src=f"q[{i}]")
             for i, sym in enumerate(d.q) if sym in used]
    lines += [template.format(name=_c_ident(str(sym)), src=f"p[{i}]")
              for i, (sym, _) in enumerate(d.params) if sym in used]
    return lines


def to_c(d: Derived, name: str | None = None) -> str:
    """A C99 function `void name(const double q[nq], const double p[np], double
    out[n])`, common subexpressions shared, plus a macro with the model's p values."""
    name = name or default_function_name(d)
    entries = d.entries()
    temps, reduced = sp.cse(entries, symbols=sp.numbered_symbols("t"), order="none")
    used = set().union(*[e.free_symbols for e in entries]) if entries else set()
    nq, npar, nout = len(d.q), len(d.params), len(entries)
    pnames = ", ".join(str(s) for s, _ in d.params)
    out = [f"/* {d.title}.",
           " * Generated by `mmdrake symbolic` from the model file (Cameron et al. 1993,",
           " * section 3: the symbolic model spliced into C).",
           f" * q[{nq}]: " + ", ".join(f"{s} ({j})" for s, j in zip(d.q, d.joints,
                                                                      strict=True)) + ".",
           f" * p[{npar}]: {pnames}; model values in {name.upper()}_P_DEFAULT.",
           f" * out[{nout}]: {d.what} ({_shape_doc(d)}).",
           " */",
           "#include <math.h>",
           "",
           f"#define {name.upper()}_P_DEFAULT {{"
           + ", ".join(repr(float(v)) for _, v in d.params) + "}",
           "",
           f"void {name}(const double q[{nq}], const double p[{npar}], double out[{nout}])",
           "{",
           "    (void)q;",
           "    (void)p;"]
    out += _unpack_inputs(d, used, "    const double {name} = {src};")
    for t, e in temps:
        out.append(f"    const double {t} = {sp.ccode(e, standard='C99', order='none')};")
    for i, e in enumerate(reduced):
        out.append(f"    out[{i}] = {sp.ccode(e, standard='C99', order='none')};")
    out.append("}")
    return "\n".join(out) + "\n"


def to_c_paper(d: Derived) -> str:
    """The paper's spliced style (section 3): `ee_world->x = x + L4*cos(q3)*...;`,
    with q and the parameters assumed in scope under their own names."""
    lines = [f"/* {d.title}; see the positions and parameters below */"]
    lines += [f"/* {line[3:]} */" for line in _legend(d, "//")[1:]]
    rows, cols = d.matrix.shape
    for k, e in enumerate(d.matrix):
        i, j = divmod(k, cols)
        if d.what == "position":
            target = f"{d.stem}->{_AXES[i]}"
        elif cols == 1:
            target = f"{d.stem}[{i}]"
        else:
            array = "J" if "jacobian" in d.what else "X" if d.what == "pose" else d.stem
            target = f"{array}[{i}][{j}]"
        lines.append(f"{target} = {sp.ccode(e, standard='C99', order='none')};")
    return "\n".join(lines) + "\n"


def to_python(d: Derived, name: str | None = None) -> str:
    """Python source of `name(q, p=None) -> numpy array`, shared subexpressions, math
    functions: fast forward kinematics (and the rest) without Drake."""
    name = name or default_function_name(d)
    entries = d.entries()
    temps, reduced = sp.cse(entries, symbols=sp.numbered_symbols("t"), order="none")
    used = set().union(*[e.free_symbols for e in entries]) if entries else set()
    rows, cols = d.matrix.shape
    lines = ["import math", "", "import numpy as np", "",
             f"{name.upper()}_P_DEFAULT = ("
             + ", ".join(repr(float(v)) for _, v in d.params) + ",)", "", "",
             f"def {name}(q, p=None):",
             f'    """{d.title}.',
             "",
             "    q: " + ", ".join(str(s) for s in d.q) + " (the plant's positions);",
             "    p: " + ", ".join(str(s) for s, _ in d.params)
             + " (default: the model's values).",
             "    Returns an array of shape " + (f"({rows},)" if cols == 1
                                                 else f"({rows}, {cols})") + ".",
             '    """',
             "    if p is None:",
             f"        p = {name.upper()}_P_DEFAULT"]
    lines += _unpack_inputs(d, used, "    {name} = {src}")
    for t, e in temps:
        lines.append(f"    {t} = {sp.pycode(e, fully_qualified_modules=True)}")
    vals = [sp.pycode(e, fully_qualified_modules=True) for e in reduced]
    if cols == 1:
        lines.append(f"    return np.array([{', '.join(vals)}])")
    else:
        rows_src = [", ".join(vals[r * cols:(r + 1) * cols]) for r in range(rows)]
        lines.append("    return np.array([")
        lines += [f"        [{r}]," for r in rows_src]
        lines.append("    ])")
    return "\n".join(lines) + "\n"


def make_function(d: Derived, name: str | None = None):
    """The generated Python function, compiled: f(q, p=None) -> numpy array."""
    name = name or default_function_name(d)
    namespace: dict = {}
    exec(compile(to_python(d, name), f"<mmdrake.tools.symbolic {name}>", "exec"), namespace)
    return namespace[name]


def render(d: Derived, lang: str, name: str | None = None) -> str:
    if lang == "text":
        return to_text(d)
    if lang == "latex":
        return to_latex(d)
    if lang == "c":
        return to_c(d, name)
    if lang == "c-paper":
        return to_c_paper(d)
    if lang == "python":
        return to_python(d, name)
    raise UnknownNameError(f"no language {lang!r}; choose from {', '.join(LANGS)}",
                           "--lang")


# --------------------------------------------------------------------------- command line

def register_cli(sub) -> None:
    """Adds `mmdrake symbolic` to the command line's subparsers."""
    p = sub.add_parser(
        "symbolic", help="derive kinematics/dynamics symbolically, print text, LaTeX, C",
        description="Derive, from models/mrv2_a251.urdf with Drake's symbolic plant, a "
        "frame's position or pose, a point's Jacobian, the mass matrix or the gravity "
        "terms, with the link lengths (L4, L5, L6, d2, d3) as symbols, simplified with "
        "sympy (paper section 3, motion.m). Positions are named as in the paper: x, y, "
        "q1 (steer), q3..q7 (waist, shoulder, elbow, wrist tilt, wrist twist).",
        epilog="examples:\n"
        "  mmdrake symbolic                      # gripper tip x, y, z as text\n"
        "  mmdrake symbolic --lang c-paper       # ee_world->x = ...; as in the paper\n"
        "  mmdrake symbolic --what jacobian --frame elbow --lang c --out J_elbow.c\n"
        "  mmdrake symbolic --what mass-matrix --inertia symbolic --lang latex\n"
        "  mmdrake symbolic --list               # frames, joints and symbols",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("--what", default="position", choices=WHATS,
                   help="what to derive (default position; jacobian is 6 x nv, angular "
                        "rows first; mass-matrix and gravity ignore --frame)")
    p.add_argument("--frame", default=TIP_FRAME,
                   help=f"a frame or joint name (a joint means its child frame, on its "
                        f"axis); default {TIP_FRAME}. --list shows them")
    p.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="the point, in the frame (m); default its origin")
    p.add_argument("--lang", default="text", choices=LANGS,
                   help="output: text, latex, c (a function), c-paper (the paper's "
                        "`ee_world->x = ...;` lines), python (a function); default text")
    p.add_argument("--inertia", default="numeric", choices=("numeric", "symbolic"),
                   help="masses and inertias as the model's numbers (default) or as "
                        "symbols m_<body>, c<axis>_<body>, I<ab>_<body>")
    p.add_argument("--name", help="function name for --lang c / python "
                                  "(default mmdrake_<what>_<frame>)")
    p.add_argument("--out", help="write to this file (atomically) instead of stdout")
    p.add_argument("--list", action="store_true",
                   help="list the frames, joints and symbols, then exit")
    p.set_defaults(func=_cli)


def _cli(args) -> int:
    from mmdrake.outputs.files import write_text
    from mmdrake.sim.config import ScenarioError

    t0 = time.perf_counter()
    robot = SymbolicRobot(inertia=args.inertia)
    if args.list:
        print("frames: " + ", ".join(robot.frame_names()))
        print("joints: " + ", ".join(robot.joint_names()))
        print("positions: " + ", ".join(f"{s} = {j}" for s, j in
                                        zip(robot.q, robot.joints, strict=True)))
        print("parameters: " + ", ".join(f"{s} = {float(v):g} ({robot.param_docs[s]})"
                                         for s, v in robot.params.items()))
        return 0
    if args.name is not None and not re.fullmatch(r"[A-Za-z_]\w*", args.name):
        raise ScenarioError("mmdrake symbolic", "--name",
                            f"{args.name!r} is not a C/Python identifier")
    if not all(math.isfinite(v) for v in args.offset or ()):
        raise ScenarioError("mmdrake symbolic", "--offset", "must be finite numbers")
    try:
        d = robot.derive(args.what, args.frame, args.offset)
    except UnknownNameError as e:
        raise ScenarioError("mmdrake symbolic", e.option, str(e)) from None
    frame = None if args.what in ("mass-matrix", "gravity") else args.frame
    text = render(d, args.lang, args.name or default_function_name(d, frame))
    if args.out:
        write_text(args.out, text)
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    print(f"mmdrake symbolic: {d.what} derived in {d.seconds:.2f} s "
          f"({time.perf_counter() - t0:.2f} s in all)", file=sys.stderr)
    return 0
