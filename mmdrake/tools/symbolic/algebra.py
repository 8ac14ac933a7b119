"""The algebra of the simplifier, on {exponents: Fraction} term dicts.

A term's exponents are n sines, then n cosines of the angles, then the remaining
generators (prismatic positions, parameters). `canonical` is the normal form
(sin^2 -> 1 - cos^2); `product_form` and `harmonic_form` turn a normal form back into
a readable sympy expression.
"""

from __future__ import annotations

from fractions import Fraction

import sympy as sp


def canonical(items, n: int) -> dict:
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


def fraction(c) -> Fraction:
    return Fraction(int(c.numerator), int(c.denominator))


def _monomial(gens, exps) -> sp.Expr:
    return sp.Mul(*[g**k for g, k in zip(gens, exps, strict=True) if k])


def product_form(terms: dict, trig: dict, gens: list) -> sp.Expr:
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


def harmonic_form(terms: dict, trig: dict, gens: list) -> tuple[sp.Expr, bool]:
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
