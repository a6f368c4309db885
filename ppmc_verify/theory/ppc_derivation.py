"""Symbolic re-derivation of the classic PPC (31) (interpretation 11).

The paper prints (31) with S = eta' + k eta, the transformed error
eta = ln((1 + x1/p1) / (1 - x1/p2)) and the shorthands r, a1, a2.  Nothing of
(31) is typed in here as the law: sympy derives

1. ``r = d eta / d x1`` and checks the printed r;
2. ``eta' = r (x2 - a1 x1 + a2 x1^2)`` with the printed a1, a2 (checked as an
   identity: partial eta / partial t = r (-a1 x1 + a2 x1^2));
3. the control u that makes, with the certainty-equivalent x2' = f + b u + d_hat,
   the closed loop ``eta'' = -k S - lambda eta'`` (the target that (31) is built for:
   then eta'' + (k + lambda) eta' + k^2 eta = 0, a double pole at -k for k = lambda);
4. the total time derivatives r', a1', a2', eta' (along x1' = x2) used by the law.

The printed (31) is then transcribed *only as a comparison object* and the
difference with the derived law is simplified and reported by
:func:`ppc_derivation_report`.  (Result: the term ``-2 a1 x1 x2`` of the print
must be ``-2 a2 x1 x2``; everything else agrees.)

Numerical functions are produced with ``sympy.lambdify`` in terms of the
values p_i, p_i', p_i'' at the current time, for ``math`` (scalar, fast) and
``numpy`` (vectorised) evaluation.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable

import sympy as sp

ARGS = ("x1", "x2", "P1", "DP1", "DDP1", "P2", "DP2", "DDP2", "f", "d_hat", "b", "k", "lam")


@dataclass(frozen=True)
class PpcDerivation:
    """The symbolic objects of the re-derivation (sympy expressions in the ARGS symbols)."""

    eta: sp.Expr
    r: sp.Expr
    a1: sp.Expr
    a2: sp.Expr
    eta_dot: sp.Expr
    r_dot: sp.Expr
    a1_dot: sp.Expr
    a2_dot: sp.Expr
    u_derived: sp.Expr
    u_printed: sp.Expr
    difference: sp.Expr
    checks: dict[str, bool]
    symbols: tuple[sp.Symbol, ...]


def _random_points(n: int = 5, seed: int = 7):
    """Exact rational sample points inside the domain (p_i > 0, -p1 < x1 < p2)."""
    import random

    rng = random.Random(seed)
    pts = []
    for _ in range(n):
        P1 = sp.Rational(rng.randint(20, 90), 13)
        P2 = sp.Rational(rng.randint(20, 90), 17)
        x1 = (P2 + P1) * sp.Rational(rng.randint(1, 99), 100) - P1
        vals = {"x1": x1, "P1": P1, "P2": P2}
        for name in ("x2", "DP1", "DDP1", "DP2", "DDP2", "f", "d_hat", "k", "lam"):
            vals[name] = sp.Rational(rng.randint(-97, 97), rng.randint(1, 29))
        vals["b"] = sp.Rational(rng.randint(1, 97), rng.randint(1, 29))
        pts.append(vals)
    return pts


def _identically_zero(expr: sp.Expr, n: int = 5) -> bool:
    """Exact evaluation at random rational points (Schwartz-Zippel style identity test).

    The expressions are rational functions of the symbols plus log terms that appear with
    the same argument on both sides; exact substitution cancels them without the (slow)
    symbolic simplification of the whole expression.
    """
    for vals in _random_points(n):
        sub = {sp.Symbol(k, real=True): v for k, v in vals.items()}
        val = sp.nsimplify(sp.expand(expr.xreplace(sub)))
        if val != 0:
            return False
    return True


@functools.lru_cache(maxsize=1)
def derive_ppc() -> PpcDerivation:
    """Re-derive (31) with sympy (cached; a few seconds on first call)."""
    t = sp.Symbol("t", real=True)
    x1, x2, f, dh, b, k, lam, u = sp.symbols("x1 x2 f d_hat b k lam u", real=True)
    P1, DP1, DDP1, P2, DP2, DDP2 = sp.symbols("P1 DP1 DDP1 P2 DP2 DDP2", real=True)
    p1 = sp.Function("p1")(t)
    p2 = sp.Function("p2")(t)
    X1 = sp.Function("X1")(t)  # x1 as a function of time, X1' = x2

    def values(expr: sp.Expr) -> sp.Expr:
        # replace p_i(t) and derivatives by their values; second derivatives first
        expr = expr.subs(
            {sp.Derivative(p1, (t, 2)): DDP1, sp.Derivative(p2, (t, 2)): DDP2}
        ).subs({sp.Derivative(p1, t): DP1, sp.Derivative(p2, t): DP2})
        return expr.subs({p1: P1, p2: P2})

    def total(expr: sp.Expr) -> sp.Expr:
        """d/dt along x1' = x2 of an expression in (t, x1)."""
        e = expr.subs(x1, X1)
        de = sp.diff(e, t).subs(sp.Derivative(X1, t), x2).subs(X1, x1)
        return de

    eta = sp.log((1 + x1 / p1) / (1 - x1 / p2))
    r_print = (p1 + p2) / ((p1 + x1) * (p2 - x1))
    a1_print = (p1**2 * sp.diff(p2, t) + p2**2 * sp.diff(p1, t)) / (p1 * p2 * (p1 + p2))
    a2_print = (p2 * sp.diff(p1, t) - p1 * sp.diff(p2, t)) / (p1 * p2 * (p1 + p2))

    checks: dict[str, bool] = {}
    r = sp.diff(eta, x1)
    checks["r = d eta/d x1 (printed r)"] = sp.simplify(r - r_print) == 0
    checks["d eta/d t = r (-a1 x1 + a2 x1^2) (printed a1, a2)"] = _identically_zero(
        values(sp.diff(eta, t) - r_print * (-a1_print * x1 + a2_print * x1**2)))
    eta_dot = total(eta)
    w = x2 - a1_print * x1 + a2_print * x1**2
    checks["eta' = r (x2 - a1 x1 + a2 x1^2)"] = _identically_zero(values(eta_dot - r_print * w))

    # second derivative with x2' = f + b u + d_hat (certainty equivalence)
    x2dot = f + b * u + dh
    eta_ddot = sp.diff(eta_dot, t) + sp.diff(eta_dot, x1) * x2 + sp.diff(eta_dot, x2) * x2dot
    S = eta_dot + k * eta
    # eta'' is affine in u (x2' = f + b u + d_hat enters once): solve the linear equation directly
    residual = eta_ddot + k * S + lam * eta_dot
    A1 = sp.diff(residual, u)
    if sp.diff(A1, u) != 0:  # pragma: no cover - structural
        raise RuntimeError("PPC derivation: eta'' is not affine in u")
    u_derived = -residual.subs(u, 0) / A1

    r_dot = total(r_print)
    a1_dot = sp.diff(a1_print, t)
    a2_dot = sp.diff(a2_print, t)
    u_printed = (1 / b) * (
        -(1 / r_print) * (k * S + lam * eta_dot + r_dot * w)
        - f - dh + a1_dot * x1 + a1_print * x2 - a2_dot * x1**2 - 2 * a1_print * x1 * x2
    )
    # the difference printed - derived; candidate closed form 2 (a2 - a1) x1 x2 / b, confirmed by the
    # exact identity test (a full symbolic simplification takes minutes)
    raw_diff = values(u_printed - u_derived)
    candidate = values(2 * (a2_print - a1_print) * x1 * x2 / b)
    if _identically_zero(raw_diff):
        difference = sp.Integer(0)
    elif _identically_zero(raw_diff - candidate):
        difference = sp.factor(candidate)
    else:  # pragma: no cover - would mean a different discrepancy
        difference = raw_diff
    syms = (x1, x2, P1, DP1, DDP1, P2, DP2, DDP2, f, dh, b, k, lam)
    return PpcDerivation(
        eta=values(eta),
        r=values(r_print),
        a1=values(a1_print),
        a2=values(a2_print),
        eta_dot=values(r_print * w),
        r_dot=values(r_dot),
        a1_dot=values(a1_dot),
        a2_dot=values(a2_dot),
        u_derived=values(u_derived),
        u_printed=values(u_printed),
        difference=difference,
        checks=checks,
        symbols=syms,
    )


@functools.lru_cache(maxsize=4)
def ppc_functions(module: str = "math") -> dict[str, Callable[..., Any]]:
    """Lambdified functions of ARGS: ``u``, ``u_printed``, ``eta``, ``eta_dot``, ``r``, ``r_dot``,
    ``a1``, ``a1_dot``, ``a2``, ``a2_dot`` (``module`` = "math" or "numpy")."""
    dv = derive_ppc()
    out = {}
    for name, expr in (
        ("u", dv.u_derived), ("u_printed", dv.u_printed), ("eta", dv.eta), ("eta_dot", dv.eta_dot),
        ("r", dv.r), ("r_dot", dv.r_dot), ("a1", dv.a1), ("a1_dot", dv.a1_dot), ("a2", dv.a2),
        ("a2_dot", dv.a2_dot),
    ):
        out[name] = sp.lambdify(dv.symbols, expr, modules=module, cse=True)
    return out


def ppc_derivation_report() -> dict[str, Any]:
    """What the re-derivation found: identity checks and the difference derived - printed.

    Returns a JSON-able dict: ``checks`` (name -> bool), ``difference`` (u_printed -
    u_derived, simplified, as text), ``agrees`` (bool) and a one-line ``message``.
    """
    dv = derive_ppc()
    diff = dv.difference
    x1, x2 = dv.symbols[0], dv.symbols[1]
    a1, a2 = dv.a1, dv.a2
    b = dv.symbols[10]
    typo = diff != 0 and _identically_zero(diff - 2 * (a2 - a1) * x1 * x2 / b)
    if diff == 0:
        msg = "the derived law equals the printed (31)"
    elif typo:
        msg = ("the printed (31) differs from the derivation only in one term: '-2 a1 x1 x2' must read "
               "'-2 a2 x1 x2' (the x1^2 term of eta' = r (x2 - a1 x1 + a2 x1^2) differentiates to "
               "2 a2 x1 x2); the simulator uses the derived law")
    else:
        msg = f"the printed (31) differs from the derivation by {sp.sstr(diff)}; the simulator uses the derived law"
    return {
        "checks": {k: bool(v) for k, v in dv.checks.items()},
        "difference": sp.sstr(diff),
        "difference_is_a1_a2_typo": bool(typo),
        "agrees": bool(diff == 0),
        "target": "eta'' = -k S - lambda eta' with S = eta' + k eta (certainty equivalence, x2' = f + b u + d_hat)",
        "message": msg,
    }


__all__ = ["derive_ppc", "ppc_functions", "ppc_derivation_report", "PpcDerivation", "ARGS"]
