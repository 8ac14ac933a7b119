"""The bridge from Drake's expression trees to sympy: exact normal forms, readable.

Drake has no simplifier or code printer in Python. Each entry is made, straight from
Drake's tree, an element of a polynomial ring over exact rationals in the parameters,
sin q and cos q, then put in normal form (`algebra.canonical`), so an entry that is
zero is exactly zero and two equal entries are identical; it is shown in the product
or the harmonic form.
"""

from __future__ import annotations

import sympy as sp
from pydrake.symbolic import Expression, ExpressionKind

from mmdrake.tools.symbolic.algebra import canonical, fraction, harmonic_form, product_form
from mmdrake.tools.symbolic.common import exact


class Simplifier:
    """The polynomial ring the expressions are normalised in: sin q, cos q of each
    angle, the prismatic positions, the parameters (and 1/mass in symbolic mode).

    memo: Drake variable id -> sympy symbol of every variable in the expressions;
    inertia_values: the inertia symbols' model values, substituted when `inertia`
    is "numeric".
    """

    def __init__(self, angles, linear_q, params, memo: dict, inertia_values: dict,
                 inertia: str):
        self.inertia = inertia
        self.angles = list(angles)
        self._inertia_values = inertia_values
        n = len(self.angles)
        S = [sp.Symbol(f"_s_{a.name}") for a in self.angles]
        C = [sp.Symbol(f"_c_{a.name}") for a in self.angles]
        gens = S + C + list(linear_q) + list(params)
        # Numeric inertia: only constants are ever divided by, a polynomial ring will
        # do. Symbolic: Drake divides by (composite) masses, so rational functions,
        # whose denominators cancel in the end.
        if inertia == "numeric":
            self.ring = sp.ring(gens, sp.QQ)[0]
        else:
            self.ring = sp.field(gens, sp.QQ)[0]
        R = self.ring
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
        for var_id, sym in memo.items():
            if sym in self.angles:
                self._trig_index[var_id] = self.angles.index(sym)
            elif sym in inertia_values and inertia == "numeric":
                v = inertia_values[sym]
                self._var_ring[var_id] = R(sp.QQ(int(v.p), int(v.q)))
            else:
                self._var_ring[var_id] = by_name[sym.name]

    def ring_of(self, e):
        """A Drake Expression as a ring element, built bottom-up (no sympy expand)."""
        R = self.ring
        if isinstance(e, float | int):
            v = exact(e)
            return R(sp.QQ(int(v.p), int(v.q)))
        kind = e.get_kind()
        _, args = e.Unapply()
        if kind == ExpressionKind.Constant:
            return self.ring_of(args[0])
        if kind == ExpressionKind.Var:
            return self._var_ring[args[0].get_id()]
        if kind == ExpressionKind.Add:
            out = R.zero
            for a in args:
                out += self.ring_of(a)
            return out
        if kind == ExpressionKind.Mul:
            out = R.one
            for a in args:
                out *= self.ring_of(a)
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
                return self.ring_of(args[0]) ** int(k)
            if k == -1:
                return self._inverse(args[0])
        if kind == ExpressionKind.Div:
            return self.ring_of(args[0]) * self._inverse(args[1])
        raise NotImplementedError(f"cannot normalise the term {e} (a {kind})")

    def _inverse(self, e):
        d = self.ring_of(e)
        if self.inertia == "numeric" and not d.is_ground:
            raise NotImplementedError(f"cannot normalise a division by {e}")
        return self.ring.one / d

    def canonical_of(self, p) -> dict:
        if self.inertia == "symbolic":
            if not p.denom.is_ground:
                raise NotImplementedError(f"not a polynomial in the parameters: {p}")
            p = p.numer.quo_ground(p.denom.LC)
        return canonical(((m, fraction(c)) for m, c in p.terms()), self._n)

    def terms(self, e) -> dict:
        """The canonical {exponents: Fraction} of a Drake Expression or sympy expr."""
        if isinstance(e, sp.Basic):
            e = e.xreplace(self._to_sc)
            e = e.xreplace({f: exact(f) for f in e.atoms(sp.Float)})
            if self.inertia == "numeric":
                e = e.xreplace(self._inertia_values)
            p = self.ring.from_expr(e)
        else:
            p = self.ring_of(e)
        return self.canonical_of(p)

    def readable(self, terms: dict, form: str) -> sp.Expr:
        if not terms:
            return sp.S.Zero
        trig = {"angles": list(self.angles), "S": self._S, "C": self._C,
                "from_sc": self._from_sc}
        if form in ("harmonic", "auto"):
            expr, mixed = harmonic_form(terms, trig, self._gens_back)
            if form == "harmonic" or not mixed:
                return expr
        return product_form(terms, trig, self._gens_back)

    def simplify(self, expr, form: str = "product") -> sp.Expr:
        """A Drake Expression or sympy expression (polynomial in the parameters, sin q
        and cos q) in normal form, shown in the product (the paper's printed form),
        harmonic (sums of cos/sin of angle combinations) or auto form (harmonic unless
        that needs differences of angles such as cos(q3 - q4))."""
        return self.readable(self.terms(expr), form)
