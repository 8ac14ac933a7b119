"""The symbolic plant of the model, with the lengths and inertias as parameters.

Drake's `MultibodyPlant.ToSymbolic()` on models/mrv2_a251.urdf, its context set so
the joint positions, the link lengths, the inertias and gravity are symbols named as
in the paper (section 3); the quantities (poses, Jacobians, mass matrix, gravity)
come out of Drake's own algorithms and are simplified by `simplify.Simplifier`.
"""

from __future__ import annotations

import re
import time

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
from pydrake.symbolic import Expression, Variable

from mmdrake.core.robot import BASE_HEIGHT, TIP_FRAME, make_robot_plant
from mmdrake.tools.symbolic.common import AXES, WHATS, Derived, UnknownNameError, exact
from mmdrake.tools.symbolic.simplify import Simplifier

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
        self._memo: dict = {}
        self._symbols: dict[str, sp.Symbol] = {}
        self.params: dict[sp.Symbol, sp.Rational] = {}
        self.param_docs: dict[sp.Symbol, str] = {}
        self._inertia_values: dict[sp.Symbol, sp.Rational] = {}
        self._set_positions()
        self._set_lengths()
        self._set_inertias()
        self._set_gravity()
        self._simplifier = Simplifier(self.angles, self.linear_q, self.params, self._memo,
                                      self._inertia_values, inertia)

    def _set_positions(self):
        """Joint positions, in the plant's order (revolute: an angle; prismatic: a
        length), named as in the paper."""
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

    def _set_lengths(self):
        """Fixed frames: exact rotations, symbolic translations (paper 3's L4, L5, L6,
        d)."""
        numeric_context = self.plant.CreateDefaultContext()
        for i in range(self.plant.num_frames()):
            frame = self.plant.get_frame(FrameIndex(i))
            if not isinstance(frame, FixedOffsetFrame):
                continue
            X = frame.GetPoseInParentFrame(numeric_context)
            p = [Expression(v) for v in X.translation()]
            for axis, value in enumerate(X.translation()):
                if value != 0.0:
                    p[axis] = self._length(frame.name(), axis, value)
            self.splant.get_frame(FrameIndex(i)).SetPoseInParentFrame(
                self.context, RigidTransform_[Expression](self._exact_rotation(X), p))

    def _length(self, frame: str, axis: int, value: float) -> Expression:
        """A translation's symbols (LENGTH_SYMBOLS, or p_<frame>_<axis>), summed."""
        names = LENGTH_SYMBOLS.get((frame, axis), ((f"p_{frame}_{AXES[axis]}", None),))
        total, rest = Expression(0), exact(value)
        for name, part in names:
            v = rest if part is None else exact(part)
            rest -= v
            var, sym = self._new(name)
            self.params[sym] = v
            self.param_docs[sym] = LENGTH_DOCS.get(
                name, f"{frame} origin {AXES[axis]} in its parent")
            total = total + var
        return total

    def _set_inertias(self):
        """Inertias: symbols in the context; substituted when simplifying or kept."""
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
            c_e = [self._inertia_symbol(f"c{AXES[k]}_{name}", com[k]) for k in range(3)]
            mom, prod = I_cm.get_moments(), I_cm.get_products()
            I_e = [self._inertia_symbol(f"I{a}_{name}", v) for a, v in
                   zip(("xx", "yy", "zz", "xy", "xz", "yz"), [*mom, *prod], strict=True)]
            spatial = SpatialInertia_[Expression].MakeFromCentralInertia(
                m_e, np.array(c_e), RotationalInertia_[Expression](*I_e))
            self.splant.get_body(b).SetSpatialInertiaInBodyFrame(self.context, spatial)
        if self.inertia == "symbolic":
            for sym, v in self._inertia_values.items():
                self.params[sym] = v
                self.param_docs[sym] = "mass (kg), centre of mass (m) or inertia (kg m^2)"

    def _set_gravity(self):
        """Gravity: the terms are linear in it; computed with the model's g, scaled
        to g."""
        g_W = self.plant.gravity_field().gravity_vector()
        self.g_value = exact(float(np.linalg.norm(g_W)))
        self.g = sp.Symbol("g", real=True)
        self.params[self.g] = self.g_value
        self.param_docs[self.g] = LENGTH_DOCS["g"]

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
    def simplify(self, expr, form: str = "product") -> sp.Expr:
        """A Drake Expression or sympy expression (polynomial in the parameters, sin q
        and cos q) in normal form, shown in the product (the paper's printed form),
        harmonic (sums of cos/sin of angle combinations) or auto form (harmonic unless
        that needs differences of angles such as cos(q3 - q4))."""
        return self._simplifier.simplify(expr, form)

    def _derive(self, what, title, drake_matrix, labels, form, stem="ee_world",
                t0=None, scale=None, check_symmetric=False):
        A = np.asarray(drake_matrix, dtype=object)
        if A.ndim == 1:
            A = A.reshape(-1, 1)
        rows, cols = A.shape
        terms = {}
        for i in range(rows):
            for j in range(cols):
                p = self._simplifier.ring_of(A[i, j])
                if scale is not None:
                    p = p * scale
                terms[i, j] = self._simplifier.canonical_of(p)
        symmetric = check_symmetric and rows == cols and all(
            terms[i, j] == terms[j, i] for i in range(rows) for j in range(i))
        cache: dict = {}
        entries = []
        for i in range(rows):
            for j in range(cols):
                key = tuple(sorted(terms[i, j].items()))
                if key not in cache:
                    cache[key] = self._simplifier.readable(terms[i, j], form)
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
                            [f"{stem}.{a}" for a in AXES], "product", stem, t0=t0)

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
            rows = [f"v{a}" for a in AXES]
        else:
            J = self.splant.CalcJacobianSpatialVelocity(
                self.context, JacobianWrtVariable.kV, F, _expressions(p),
                W, W)
            rows = [f"w{a}" for a in AXES] + [f"v{a}" for a in AXES]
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
        ring = self._simplifier.ring
        return self._derive("gravity", "gravity generalized forces tau_g(q)",
                            tau, [f"tau_g[{s}]" for s in self.q], "auto", "tau_g",
                            t0=t0, scale=ring(self.g) * ring(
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

