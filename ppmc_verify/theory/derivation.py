"""The derivation stage: the PPMC-QP closed loop (23)-(27) derived with sympy.

Nothing of (23)-(27) is typed in.  The stage starts from

* the error model (5): ``x1' = x2``, ``x2' = f + b u + d``;
* the observer (8): ``z' = -L (f + b u + z + L x2)``, ``d_hat = z + L x2``;
* the PP-CBFs (12) ``h1 = x1 + p1``, ``h2 = p2 - x1`` and the auxiliary
  states (13) ``phi2 = h1'' + (l1 + l2) h1' + l1 l2 h1`` (``psi2`` alike);
* the robustification of (19): ``phi2 >= 0`` is ensured by requiring it with
  ``d`` replaced by ``d_hat`` and ``eps`` subtracted (``|d - d_hat| <= eps``);
  this *gives* the constraints ``alpha_i + beta_i u >= 0`` of (16);
* the baseline (22) ``v = -(k1 x1 + k2 x2 + f + d_hat) / b`` and the QP (21),

builds the Lagrangian (23), solves the KKT system for every active set and
reads off the explicit law (24), its regions (25) (switching functions
``s_i = E_i^T x + sigma_i``), the closed loop (26) (A, G, a_i), the augmented
system (27) (A_bar, G_bar, delta_i), the continuity matrices F_0, F_i and the
region matrices E_bar_i.  Each claim the paper makes about them is then
*proved* with sympy and recorded as a named :class:`DerivationCheck`.

Interpretation used (stated in every output): l^T = [l1 l2, l1 + l2] in F_i
(interpretation 5; the paper prints l2 + l2), xbar_0 = [x1, x2, 0],
xbar_1 = [x1, x2, -sigma1], xbar_2 = [x1, x2, sigma2] as in (27).

Sign proofs work by a change of variables that is valid for every gain set
(degenerate ones of Remark 1 included): ``ddp1`` is eliminated in favour of
the switching function ``s1`` and ``ddp2`` in favour of
``Sigma = sigma1 + sigma2``; inside a region the switching functions are then
replaced by sign-constrained sympy symbols and the sign of the KKT quantity
is decided by sympy's assumption system (``is_nonnegative``), not by sampling.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from ppmc_verify.status import Status

__all__ = [
    "DerivationCheck",
    "Derivation",
    "Remark1Case",
    "derive",
    "kkt_checks",
    "LAW_ARGS",
    "LAW_OUTPUTS",
    "GAIN_ARGS",
    "INTERPRETATION",
]

INTERPRETATION = (
    "F_i uses l^T = [l1*l2, l1 + l2] (interpretation 5; the paper prints l2 + l2). "
    "Augmented coordinates of (27): xbar_0 = [x1, x2, 0], xbar_1 = [x1, x2, -sigma1], "
    "xbar_2 = [x1, x2, sigma2]. The robust constraints (16) come from (13) with d -> d_hat and -eps "
    "(|d - d_hat| <= eps, (11))."
)

# -- symbols ---------------------------------------------------------------------------------

_t = sp.Symbol("t", real=True)
k1, k2, l1, l2, b, L = sp.symbols("k1 k2 l1 l2 b L", positive=True)
x1, x2, f, d, d_hat, u, e_d, z = sp.symbols("x1 x2 f d d_hat u e_d z", real=True)
p1, dp1, ddp1, dddp1 = sp.symbols("p1 dp1 ddp1 dddp1", real=True)
p2, dp2, ddp2, dddp2 = sp.symbols("p2 dp2 ddp2 dddp2", real=True)
eps, deps = sp.symbols("epsilon depsilon", real=True)
lam1, lam2 = sp.symbols("lambda1 lambda2", real=True)
xb3 = sp.Symbol("xbar3", real=True)

_LATEX_NAMES = {
    d_hat: r"\hat{d}", e_d: "e_d", eps: r"\epsilon", deps: r"\dot{\epsilon}", lam1: r"\lambda_1",
    lam2: r"\lambda_2", xb3: r"\bar{x}_3",
    p1: "p_1", dp1: r"\dot{p}_1", ddp1: r"\ddot{p}_1", dddp1: r"\dddot{p}_1",
    p2: "p_2", dp2: r"\dot{p}_2", ddp2: r"\ddot{p}_2", dddp2: r"\dddot{p}_2",
}

#: positional arguments of every generated law function, in this order.
LAW_ARGS: tuple[str, ...] = ("x1", "x2", "f", "d_hat", "p1", "dp1", "ddp1", "p2", "dp2", "ddp2", "epsilon")
#: gain arguments appended after :data:`LAW_ARGS`.
GAIN_ARGS: tuple[str, ...] = ("k1", "k2", "l1", "l2", "b")
#: outputs, in this order, of the fused generated function ``numeric("law")``.
LAW_OUTPUTS: tuple[str, ...] = ("v", "u_lo", "u_hi", "s1", "s2", "sigma_sum", "u0", "u1", "u2")
_LAW_SYMS = (x1, x2, f, d_hat, p1, dp1, ddp1, p2, dp2, ddp2, eps)
_GAIN_SYMS = (k1, k2, l1, l2, b)


@dataclass(frozen=True, kw_only=True)
class DerivationCheck:
    """One claim about (23)-(27), proved (or refuted) with sympy.

    Attributes
    ----------
    name : short identifier, e.g. ``"kkt-stationarity-Omega1"``.
    equation : the paper's equation it concerns, e.g. ``"(24)"``.
    passed : whether sympy established the claim.
    detail : what was shown (the identity or the residual when it failed).
    """

    name: str
    equation: str
    passed: bool
    detail: str

    @property
    def status(self) -> Status:
        return Status.HOLDS if self.passed else Status.FAILS

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "equation": self.equation, "passed": self.passed, "detail": self.detail}


@dataclass(frozen=True, kw_only=True)
class Remark1Case:
    """A degenerate gain case of Remark 1 and the regions it gives."""

    name: str
    condition: str
    E1: sp.ImmutableMatrix
    E2: sp.ImmutableMatrix
    description: str


@dataclass(frozen=True, eq=False, kw_only=True)
class Derivation:
    """The symbolic KKT derivation of the PPMC-QP (21) and its closed loop.

    All matrices are ``sympy.ImmutableMatrix`` in the gain symbols
    ``k1 k2 l1 l2 b``; time functions enter through the symbols
    ``p_i, dp_i, ddp_i, dddp_i`` (p_i and its derivatives), ``epsilon``,
    ``depsilon`` and ``e_d = d - d_hat``.

    Attributes
    ----------
    alpha, beta : (alpha_1, alpha_2), (beta_1, beta_2) of (16), derived from (13).
    v : baseline (22).
    lagrangian : (23) with multipliers ``lambda1, lambda2``.
    solutions : mode -> (u, lambda1, lambda2) from the KKT system of its active set;
        mode 0: none active, 1: C1, 2: C2 (the three branches of (24)).
    constraints : (alpha_1 + beta_1 u, alpha_2 + beta_2 u), C1 and C2 of (21) read ``>= 0``.
    stationarity : dL/du of (23).
    u_lo, u_hi : the bounds of (18) on u: ``u_lo <= u <= u_hi`` is C1 and C2.
    switching : (s_1, s_2), s_i = E_i^T x + sigma_i, the constraint values at u = v (25).
    sigma : (sigma_1, sigma_2) of (25); ``sigma_sum = sigma_1 + sigma_2``.
    E1, E2 : (25), 2x1.
    A, G, a : (26); ``a = (a_0, a_1, a_2)``.
    A_bar, G_bar, delta : (27); ``delta = (delta_0, delta_1, delta_2)``.
    F0, F1, F2, E_bar1, E_bar2 : the matrices of Theorem 2.
    checks : the proofs, each a :class:`DerivationCheck`.
    remark1 : the degenerate cases of Remark 1.
    printed_differences : human-readable differences between the derived forms and the
        paper's print as typed (the typo of interpretation 5 shows up here).
    seconds : wall time of the derivation.
    """

    alpha: tuple[sp.Expr, sp.Expr]
    beta: tuple[sp.Expr, sp.Expr]
    v: sp.Expr
    lagrangian: sp.Expr
    solutions: dict[int, tuple[sp.Expr, sp.Expr, sp.Expr]]
    constraints: tuple[sp.Expr, sp.Expr]
    stationarity: sp.Expr
    u_lo: sp.Expr
    u_hi: sp.Expr
    switching: tuple[sp.Expr, sp.Expr]
    sigma: tuple[sp.Expr, sp.Expr]
    sigma_sum: sp.Expr
    E1: sp.ImmutableMatrix
    E2: sp.ImmutableMatrix
    A: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    a: tuple[sp.ImmutableMatrix, sp.ImmutableMatrix, sp.ImmutableMatrix]
    A_bar: sp.ImmutableMatrix
    G_bar: sp.ImmutableMatrix
    delta: tuple[sp.ImmutableMatrix, sp.ImmutableMatrix, sp.ImmutableMatrix]
    F0: sp.ImmutableMatrix
    F1: sp.ImmutableMatrix
    F2: sp.ImmutableMatrix
    E_bar1: sp.ImmutableMatrix
    E_bar2: sp.ImmutableMatrix
    checks: tuple[DerivationCheck, ...]
    remark1: tuple[Remark1Case, ...]
    printed_differences: tuple[str, ...]
    interpretation: str = INTERPRETATION
    seconds: float = 0.0
    _numeric: dict[str, Callable[..., Any]] = field(default_factory=dict, repr=False)

    @property
    def all_passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def status(self) -> Status:
        return Status.HOLDS if self.all_passed else Status.FAILS

    @property
    def message(self) -> str:
        failed = [c.name for c in self.checks if not c.passed]
        if not failed:
            return f"all {len(self.checks)} derivation checks hold"
        return f"{len(failed)} of {len(self.checks)} derivation checks fail: {', '.join(failed)}"

    def numeric(self, name: str) -> Callable[..., Any]:
        """A generated numpy function (sympy ``lambdify``) of the derived expression ``name``.

        Law functions (``v, u_lo, u_hi, u0, u1, u2, s1, s2, sigma1, sigma2, sigma_sum``, and
        ``law`` returning the tuple :data:`LAW_OUTPUTS`) take ``*LAW_ARGS, *GAIN_ARGS``; matrix functions (``A, G, A_bar, G_bar, F0, F1, F2,
        E1, E2, E_bar1, E_bar2``) take ``*GAIN_ARGS``.
        """
        try:
            return self._numeric[name]
        except KeyError:
            raise KeyError(f"no generated function {name!r}; have {sorted(self._numeric)}") from None

    def affine_split(self, name: str) -> "tuple[Callable[..., Any], Callable[..., Any]] | None":
        """Law expression ``name`` (``u0, u1, u2, s1, s2, sigma_sum``) split as ``c0 + c . (x1, x2, f, d_hat)``.

        (24)-(25) are affine in the state with coefficients that depend on the gains only, so a simulation can
        evaluate the time-only part ``c0`` once per integrator node (vectorised) and the rest as four products.
        Returns ``(c0, c)``: ``c0(p1, dp1, ddp1, p2, dp2, ddp2, epsilon, *GAIN_ARGS)`` (numpy) and
        ``c(*GAIN_ARGS) -> 4 coefficients``; None when the expression is not of that form (then the generated
        function :meth:`numeric` is the only evaluation).  sympy proves the split: ``expr - c0 - c.x == 0``.
        """
        key = ("affine", name)
        if key in self._numeric:
            return self._numeric[key]  # type: ignore[return-value]
        exprs = {"u0": self.solutions[0][0], "u1": self.solutions[1][0], "u2": self.solutions[2][0],
                 "s1": self.switching[0], "s2": self.switching[1], "sigma_sum": self.sigma_sum}
        expr = sp.expand(exprs[name])
        state, time_syms = _LAW_SYMS[:4], _LAW_SYMS[4:]
        coeffs = [sp.expand(sp.diff(expr, x)) for x in state]
        c0 = sp.expand(expr.subs({x: 0 for x in state}))
        split: Any = None
        if all(not (c.free_symbols & set(_LAW_SYMS)) for c in coeffs) and \
                sp.expand(expr - c0 - sum(c * x for c, x in zip(coeffs, state))) == 0:
            split = (sp.lambdify(time_syms + _GAIN_SYMS, c0, modules="numpy", cse=True),
                     sp.lambdify(_GAIN_SYMS, tuple(coeffs), modules="math"))
        self._numeric[key] = split  # type: ignore[index]
        return split

    def symbolic_forms(self) -> dict[str, str]:
        """The derived forms as strings (for ``derive --format json``)."""
        out: dict[str, str] = {
            "alpha1": str(self.alpha[0]),
            "beta1": str(self.beta[0]),
            "alpha2": str(self.alpha[1]),
            "beta2": str(self.beta[1]),
            "v": str(self.v),
            "lagrangian": str(self.lagrangian),
            "u_Omega0": str(self.solutions[0][0]),
            "u_Omega1": str(self.solutions[1][0]),
            "u_Omega2": str(self.solutions[2][0]),
            "lambda1_Omega1": str(self.solutions[1][1]),
            "lambda2_Omega2": str(self.solutions[2][2]),
            "u_lo": str(self.u_lo),
            "u_hi": str(self.u_hi),
            "s1": f"E1^T x + sigma1 = {self.switching[0]}",
            "s2": f"E2^T x + sigma2 = {self.switching[1]}",
            "sigma1": str(self.sigma[0]),
            "sigma2": str(self.sigma[1]),
            "sigma_sum": str(self.sigma_sum),
        }
        for name in ("E1", "E2", "A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E_bar1", "E_bar2"):
            out[name] = str(getattr(self, name).tolist())
        for j in range(3):
            out[f"a{j}"] = str(self.a[j].tolist())
            out[f"delta{j}"] = str(self.delta[j].tolist())
        return out

    def latex_forms(self) -> dict[str, str]:
        """The derived forms in LaTeX."""
        items: dict[str, Any] = {
            r"\alpha_1": self.alpha[0],
            r"\alpha_2": self.alpha[1],
            r"v": self.v,
            r"\mathcal{L}": self.lagrangian,
            r"u^*|_{\Omega_0}": self.solutions[0][0],
            r"u^*|_{\Omega_1}": self.solutions[1][0],
            r"u^*|_{\Omega_2}": self.solutions[2][0],
            r"\sigma_1": self.sigma[0],
            r"\sigma_2": self.sigma[1],
        }
        for name, tex in (
            ("E1", r"\mathbf{E}_1"), ("E2", r"\mathbf{E}_2"), ("A", r"\mathbf{A}"), ("G", r"\mathbf{G}"),
            ("A_bar", r"\bar{\mathbf{A}}"), ("G_bar", r"\bar{\mathbf{G}}"), ("F0", r"\mathbf{F}_0"),
            ("F1", r"\mathbf{F}_1"), ("F2", r"\mathbf{F}_2"), ("E_bar1", r"\bar{\mathbf{E}}_1"),
            ("E_bar2", r"\bar{\mathbf{E}}_2"),
        ):
            items[tex] = getattr(self, name)
        for j in range(3):
            items[rf"\mathbf{{a}}_{j}"] = self.a[j]
            items[rf"\delta_{j}"] = self.delta[j]
        return {k: sp.latex(v, symbol_names=_LATEX_NAMES) for k, v in items.items()}


# -- helpers ---------------------------------------------------------------------------------


def _is_zero(expr: Any) -> bool:
    """Exact zero test: everything here is rational in the symbols."""
    if isinstance(expr, sp.MatrixBase):
        return all(_is_zero(e) for e in expr)
    return sp.cancel(sp.expand(expr)) == 0


def _solve_linear(lhs: sp.Expr, rhs: sp.Expr, var: sp.Symbol) -> sp.Expr:
    """The solution of the equation lhs = rhs, affine in ``var`` with a nonzero coefficient."""
    e = sp.expand(lhs - rhs)
    coef = e.coeff(var)
    if coef == 0 or sp.expand(e - coef * var).has(var):
        raise ValueError(f"{lhs} = {rhs} is not affine in {var}")  # a bug, not a verdict
    return sp.cancel(-(e - coef * var) / coef)


def _simp(expr: Any) -> Any:
    """Canonical form of a rational expression (everything here is rational in the symbols)."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(_simp)
    return sp.factor_terms(sp.cancel(sp.expand(expr)))


def _time_to_symbols(expr: sp.Expr, funcs: dict[str, Any]) -> sp.Expr:
    """Replace x_i(t), p_i(t), eps(t), d(t) and their derivatives by plain symbols."""
    X1, X2, P1, P2, EPS, D = (funcs[k] for k in ("x1", "x2", "p1", "p2", "eps", "d"))
    sub = {
        P1.diff(_t, 3): dddp1, P2.diff(_t, 3): dddp2,
        P1.diff(_t, 2): ddp1, P2.diff(_t, 2): ddp2,
        P1.diff(_t): dp1, P2.diff(_t): dp2, EPS.diff(_t): deps,
    }
    expr = expr.subs(sub)
    return expr.subs({X1: x1, X2: x2, P1: p1, P2: p2, EPS: eps, D: d})


def _region_variables(s1: sp.Expr, sigma_sum: sp.Expr) -> tuple[Callable[[sp.Expr], sp.Expr], dict[int, dict[Any, Any]]]:
    """Change of variables for the sign proofs.

    ``ddp1`` is eliminated in favour of the symbol ``s1`` (the switching function) and
    ``ddp2`` in favour of ``Sigma = sigma1 + sigma2`` -- valid for every gain set, degenerate
    ones included (each is affine in p_i'' with coefficient 1).  Inside region j the pair
    (s1, Sigma) is then written with nonnegative symbols a, c:
    Omega0: s1 = a, s2 = c; Omega1: s1 = -a, Sigma = c; Omega2: s2 = -a, Sigma = c.
    """
    S1, SIGMA = sp.symbols("s1 Sigma", real=True)
    ddp1_of_s1 = _solve_linear(s1, S1, ddp1)
    ddp2_of_sigma = _solve_linear(sigma_sum.subs(ddp1, ddp1_of_s1), SIGMA, ddp2)

    def in_s(expr: sp.Expr) -> sp.Expr:
        # sequentially: Sigma contains ddp1
        return sp.cancel(sp.expand(sp.sympify(expr).subs(ddp1, ddp1_of_s1).subs(ddp2, ddp2_of_sigma)))

    a_, c_ = sp.symbols("a c", nonnegative=True)
    region_param = {0: {S1: a_, SIGMA: a_ + c_}, 1: {S1: -a_, SIGMA: c_}, 2: {S1: c_ + a_, SIGMA: c_}}
    return in_s, region_param


def _kkt_region_checks(
    mode: int, u_m: sp.Expr, l1_m: sp.Expr, l2_m: sp.Expr, *, stat: sp.Expr, cons: tuple[sp.Expr, sp.Expr],
    s1: sp.Expr, sigma_sum: sp.Expr, region_vars: Any = None,
) -> list[DerivationCheck]:
    """Prove that (u, lambda1, lambda2) satisfies the KKT conditions of (21) throughout region ``mode`` of (25)."""
    in_s, region_param = region_vars if region_vars is not None else _region_variables(s1, sigma_sum)
    par = region_param[mode]
    name = f"Omega{mode}"
    out = []
    st = stat.subs({u: u_m, lam1: l1_m, lam2: l2_m})
    out.append(DerivationCheck(
        name=f"kkt-stationarity-{name}", equation="(23),(24)", passed=_is_zero(st),
        detail=f"dL/du = 0 at the {name} solution of (24)" if _is_zero(st) else f"dL/du = {_simp(st)}",
    ))
    prim = [_simp(in_s(cons[i].subs(u, u_m)).subs(par)) for i in range(2)]
    out.append(DerivationCheck(
        name=f"kkt-primal-{name}", equation="(21),(25)", passed=all(q.is_nonnegative is True for q in prim),
        detail=f"C1, C2 at the {name} solution, throughout {name} with sigma1 + sigma2 >= 0: "
        f"{[str(q) for q in prim]} (a, c >= 0)",
    ))
    dual = [_simp(in_s(q).subs(par)) for q in (l1_m, l2_m)]
    out.append(DerivationCheck(
        name=f"kkt-dual-{name}", equation="(23),(25)", passed=all(q.is_nonnegative is True for q in dual),
        detail=f"lambda1, lambda2 throughout {name}: {[str(q) for q in dual]} (a, c >= 0, b > 0)",
    ))
    cs = [l1_m * cons[0].subs(u, u_m), l2_m * cons[1].subs(u, u_m)]
    out.append(DerivationCheck(
        name=f"kkt-complementary-{name}", equation="(23)", passed=all(_is_zero(q) for q in cs),
        detail=f"lambda_i (alpha_i + beta_i u) = 0 in {name}",
    ))
    return out


def kkt_checks(mode: int, u_candidate: sp.Expr, lambda1: sp.Expr, lambda2: sp.Expr) -> list[DerivationCheck]:
    """Prove (or refute) that a candidate (u, lambda1, lambda2) solves the KKT system of (21) on region ``mode``.

    The candidate is a sympy expression in the symbols of this module (``x1, x2, f, d_hat,
    p1, dp1, ddp1, ..., k1, k2, l1, l2, b``).  Used by :func:`derive` on its own solutions;
    public so that a wrong candidate can be shown to fail.
    """
    D = derive()
    return _kkt_region_checks(
        mode, sp.sympify(u_candidate), sp.sympify(lambda1), sp.sympify(lambda2), stat=D.stationarity,
        cons=D.constraints, s1=D.switching[0], sigma_sum=D.sigma_sum,
    )


# -- the derivation --------------------------------------------------------------------------


@functools.cache
def derive() -> Derivation:
    """Derive (23)-(27) from (5), (8), (12)-(16), (21), (22) and prove the paper's claims.

    Cached within the process (the derivation does not depend on the gain set: gains are
    symbols).  Raises nothing on a failed proof: failures are recorded in ``checks``.

    Returns
    -------
    Derivation
    """
    start = time.perf_counter()
    checks: list[DerivationCheck] = []

    def check(name: str, equation: str, ok: bool, detail: str) -> None:
        checks.append(DerivationCheck(name=name, equation=equation, passed=bool(ok), detail=detail))

    # (5) as functions of time, so (12)-(13) can be differentiated honestly.
    X1, X2 = sp.Function("x1")(_t), sp.Function("x2")(_t)
    P1, P2 = sp.Function("p1")(_t), sp.Function("p2")(_t)
    EPS, D = sp.Function("epsilon")(_t), sp.Function("d")(_t)
    funcs = {"x1": X1, "x2": X2, "p1": P1, "p2": P2, "eps": EPS, "d": D}
    xdot = {X1.diff(_t): X2, X2.diff(_t): f + b * u + D}  # (5)

    def ddt(expr: sp.Expr) -> sp.Expr:
        return expr.diff(_t).subs(xdot)

    # (12) and (13)
    h1 = X1 + P1
    h2 = P2 - X1
    h1d, h2d = ddt(h1), ddt(h2)
    h1dd, h2dd = ddt(h1d), ddt(h2d)
    phi1 = h1d + l1 * h1
    phi2 = h1dd + (l1 + l2) * h1d + l1 * l2 * h1
    psi1 = h2d + l1 * h2
    psi2 = h2dd + (l1 + l2) * h2d + l1 * l2 * h2
    # (20): the cascade h' = -l1 h + phi1, phi1' = -l2 phi1 + phi2 (u and d frozen in phi2)
    ok20 = (
        _is_zero(_time_to_symbols(h1d - (-l1 * h1 + phi1), funcs))
        and _is_zero(_time_to_symbols(ddt(phi1) - (-l2 * phi1 + phi2), funcs))
        and _is_zero(_time_to_symbols(h2d - (-l1 * h2 + psi1), funcs))
        and _is_zero(_time_to_symbols(ddt(psi1) - (-l2 * psi1 + psi2), funcs))
    )
    check("cascade-(20)", "(20)", ok20, "h_i' = -l1 h_i + phi_1, phi_1' = -l2 phi_1 + phi_2 (and psi) from (12)-(13)")

    # Robust constraints: phi2 >= d - d_hat + eps ... i.e. require phi2|_{d->d_hat} - eps >= 0 (19).
    phi2_s = sp.expand(_time_to_symbols(phi2, funcs))
    psi2_s = sp.expand(_time_to_symbols(psi2, funcs))
    c1 = sp.expand(phi2_s.subs(d, d_hat) - eps)
    c2 = sp.expand(psi2_s.subs(d, d_hat) - eps)
    beta1, beta2 = c1.coeff(u), c2.coeff(u)
    alpha1, alpha2 = sp.expand(c1 - beta1 * u), sp.expand(c2 - beta2 * u)
    # (19): with the derived constraints met, phi2 >= d - d_hat + eps (equality: phi2 - c1 = d - d_hat + eps)
    check(
        "robustification-(19)", "(19)",
        _is_zero(phi2_s - c1 - (d - d_hat + eps)) and _is_zero(psi2_s - c2 - (d_hat - d + eps)),
        "phi2 = (alpha1 + beta1 u) + (d - d_hat + eps), psi2 = (alpha2 + beta2 u) + (d_hat - d + eps)",
    )

    # observer (8) -> error dynamics (9): e_d' = -L e_d + d'
    ZF = sp.Function("z")(_t)
    zdot = -L * (f + b * u + ZF + L * X2)
    dhat_t = ZF + L * X2
    ed_t = D - dhat_t
    ed_dot = ed_t.diff(_t).subs({ZF.diff(_t): zdot}).subs(xdot)
    check("observer-(9)", "(8)-(9)", _is_zero(ed_dot - (-L * ed_t + D.diff(_t))), "e_d' + L e_d - d' = 0 from (8)")

    # baseline (22) and the QP (21); Lagrangian (23) with constraints written as g_i = -(alpha_i + beta_i u) <= 0
    v = -(k1 * x1 + k2 * x2 + f + d_hat) / b
    lag = sp.Rational(1, 2) * (u - v) ** 2 - lam1 * (alpha1 + beta1 * u) - lam2 * (alpha2 + beta2 * u)
    cons = (alpha1 + beta1 * u, alpha2 + beta2 * u)
    stat = sp.diff(lag, u)

    # sigma_i, switching functions s_i = constraint value at u = v, E_i = d s_i / d x.
    sig1 = l1 * l2 * p1 + (l1 + l2) * dp1 + ddp1 - eps
    sig2 = l1 * l2 * p2 + (l1 + l2) * dp2 + ddp2 - eps
    s1 = sp.expand(cons[0].subs(u, v))
    s2 = sp.expand(cons[1].subs(u, v))
    E1 = sp.ImmutableMatrix([sp.expand(s1.coeff(x1)), sp.expand(s1.coeff(x2))])
    E2 = sp.ImmutableMatrix([sp.expand(s2.coeff(x1)), sp.expand(s2.coeff(x2))])
    rest1 = sp.expand(s1 - E1[0] * x1 - E1[1] * x2)
    rest2 = sp.expand(s2 - E2[0] * x1 - E2[1] * x2)
    check(
        "switching-(25)", "(25)",
        _is_zero(rest1 - sig1) and _is_zero(rest2 - sig2) and _is_zero(E1 + E2),
        "alpha_i + beta_i v = E_i^T x + sigma_i with sigma_i = l1 l2 p_i + (l1+l2) p_i' + p_i'' - eps and E_2 = -E_1",
    )
    sigma_sum = sp.expand(sig1 + sig2)

    # KKT: solve each active set.
    solutions: dict[int, tuple[sp.Expr, sp.Expr, sp.Expr]] = {}
    for mode, active in ((0, ()), (1, (0,)), (2, (1,))):
        eqs = [stat] + [cons[i] for i in active] + [(lam1, lam2)[j] for j in range(2) if j not in active]
        sol = list(sp.linsolve(eqs, [u, lam1, lam2]))
        if len(sol) != 1 or any(sp.sympify(c).free_symbols & {u, lam1, lam2} for c in sol[0]):
            raise RuntimeError(f"KKT system of mode {mode} has no unique solution: {sol}")  # a bug, not a verdict
        solutions[mode] = tuple(sp.cancel(c) for c in sol[0])  # type: ignore[assignment]
    # both active: stationarity only fixes lambda1 - lambda2; the two constraints fix u twice.
    u_both = _solve_linear(cons[0], 0, u)
    both_residual = sp.expand(cons[1].subs(u, u_both))
    check(
        "both-active-only-if-sigma-sum-zero", "(21),(25)", _is_zero(both_residual - sigma_sum),
        "C1 and C2 both active requires alpha1 + alpha2 = sigma1 + sigma2 = 0: never while sigma1 + sigma2 > 0; "
        "at sigma1 + sigma2 = 0 the feasible set is the single point u_lo = u_hi",
    )

    u_lo = sp.cancel(-alpha1 / beta1)
    u_hi = sp.cancel(-alpha2 / beta2)
    check(
        "bounds-(18)", "(18)", _is_zero(beta1 - b) and _is_zero(beta2 + b),
        "beta1 = b > 0, beta2 = -b: C1 <=> u >= u_lo = -alpha1/b, C2 <=> u <= u_hi = alpha2/b",
    )
    check(
        "infeasible-iff-sigma-sum-negative", "(15),(21)", _is_zero(b * (u_hi - u_lo) - sigma_sum),
        "u_hi - u_lo = (sigma1 + sigma2)/b, b > 0: the QP (21) is infeasible iff sigma1 + sigma2 < 0 "
        "(independently of x, f, d_hat)",
    )

    # --- KKT in each region: sign proofs by a change of variables valid for all gains ---
    check(
        "s1-plus-s2-is-sigma-sum", "(25)", _is_zero(s1 + s2 - sigma_sum),
        "s1 + s2 = sigma1 + sigma2 identically in x (E_2 = -E_1)",
    )
    region_vars = _region_variables(s1, sigma_sum)
    in_s, region_param = region_vars
    for mode, (u_m, l1_m, l2_m) in solutions.items():
        checks.extend(_kkt_region_checks(
            mode, u_m, l1_m, l2_m, stat=stat, cons=cons, s1=s1, sigma_sum=sigma_sum, region_vars=region_vars,
        ))

    # cover: outside Omega0 u Omega1 u Omega2 only if s1 < 0 and s2 < 0, then Sigma = s1 + s2 < 0.
    ap, cp = sp.symbols("a_p c_p", positive=True)
    cover_ok = (-ap - cp).is_negative is True and _is_zero(s1 + s2 - sigma_sum)
    check(
        "regions-cover-R2", "(25)", cover_ok,
        "a point in none of Omega0..2 has s1 < 0 and s2 < 0, so sigma1 + sigma2 = s1 + s2 < 0; hence the regions "
        "cover R^2 whenever sigma1 + sigma2 >= 0 (and for sigma1 + sigma2 < 0 the QP is infeasible)",
    )
    # with sigma1 + sigma2 >= 0, s1 <= 0 implies s2 >= 0: the KKT regions equal (25)
    check(
        "kkt-regions-equal-(25)", "(25)",
        _simp(in_s(s2).subs(region_param[1])).is_nonnegative is True
        and _simp(in_s(s1).subs(region_param[2])).is_nonnegative is True,
        "Omega1 = {s1 <= 0} and Omega2 = {s2 <= 0} when sigma1 + sigma2 >= 0: the second inequality of (25) is implied",
    )
    check(
        "law-continuous", "(24)",
        _is_zero((solutions[1][0] - solutions[0][0]).subs(ddp1, _solve_linear(s1, 0, ddp1)))
        and _is_zero((solutions[2][0] - solutions[0][0]).subs(ddp2, _solve_linear(s2, 0, ddp2))),
        "u*|Omega_i = v on s_i = 0: the law (24) is continuous across the switching surfaces",
    )

    # --- closed loop (26) ---
    xvec = sp.Matrix([x1, x2])
    A_modes, a_modes = [], []
    for mode in range(3):
        rhs = sp.Matrix([x2, sp.expand((f + b * solutions[mode][0] + d).subs(d, d_hat + e_d))])
        Am = rhs.jacobian(xvec)
        am = sp.expand(rhs - Am * xvec)
        A_modes.append(sp.ImmutableMatrix(Am))
        a_modes.append(sp.ImmutableMatrix(am))
    A, G = A_modes[0], A_modes[1]
    check("closed-loop-G-shared-(26)", "(26)", _is_zero(A_modes[1] - A_modes[2]), "Omega1 and Omega2 have the same matrix G")
    check(
        "closed-loop-affine-(26)", "(26)",
        _is_zero(a_modes[0] - sp.Matrix([0, e_d]))
        and _is_zero(a_modes[1] - sp.Matrix([0, -sig1 + e_d]))
        and _is_zero(a_modes[2] - sp.Matrix([0, sig2 + e_d])),
        "a_0 = [0, e_d], a_1 = [0, -sigma1 + e_d], a_2 = [0, sigma2 + e_d]",
    )

    # --- augmented (27): xbar_1 = [x, -sigma1], xbar_2 = [x, sigma2]; sigma_i' from p_i''' and eps'
    dsig1 = l1 * l2 * dp1 + (l1 + l2) * ddp1 + dddp1 - deps
    dsig2 = l1 * l2 * dp2 + (l1 + l2) * ddp2 + dddp2 - deps
    xbar = sp.Matrix([x1, x2, xb3])
    aug = {}
    for mode, third, dthird, sig_sub in (
        (0, sp.Integer(0), sp.Integer(0), {}),
        (1, -sig1, -dsig1, {ddp1: _solve_linear(-sig1, xb3, ddp1)}),
        (2, sig2, dsig2, {ddp2: _solve_linear(sig2, xb3, ddp2)}),
    ):
        top = sp.expand((A_modes[mode] * xvec + a_modes[mode]).subs(sig_sub))
        # the third row is the exogenous sigma_i'(t): it enters delta_i, not the matrix
        Mm = sp.Matrix.vstack(top.jacobian(xbar), sp.zeros(1, 3))
        dm = sp.Matrix.vstack(sp.expand(top - Mm[:2, :] * xbar), sp.Matrix([dthird]))
        aug[mode] = (sp.ImmutableMatrix(Mm), sp.ImmutableMatrix(dm), third)
    A_bar, G_bar = aug[0][0], aug[1][0]
    d0, d1_, d2_ = aug[0][1], aug[1][1], aug[2][1]
    check("augmented-G_bar-shared-(27)", "(27)", _is_zero(aug[1][0] - aug[2][0]), "Omega1 and Omega2 share G_bar")
    check(
        "augmented-delta-(27)", "(27)",
        _is_zero(d0 - sp.Matrix([0, e_d, 0]))
        and _is_zero(d1_ - sp.Matrix([0, e_d, -dsig1]))
        and _is_zero(d2_ - sp.Matrix([0, e_d, dsig2])),
        "delta_0 = [0, e_d, 0], delta_1 = [0, e_d, -sigma1'], delta_2 = [0, e_d, sigma2']",
    )
    # reproduce (26) from (27) in each mode
    rep_ok = True
    for mode in range(3):
        third = aug[mode][2]
        xb = sp.Matrix([x1, x2, third])
        lhs = (aug[mode][0] * xb + aug[mode][1])[:2, :]
        rep_ok = rep_ok and _is_zero(lhs - (A_modes[mode] * xvec + a_modes[mode]))
    check("augmented-reproduces-(26)", "(26),(27)", rep_ok, "first two rows of (27) at xbar_j equal (26)")

    # --- F_j: V = xbar^T F^T T F xbar; F_j xbar_j = [b u_j + f + d_hat; x] (rows 2 of A_bar / G_bar, then x)
    I2z = sp.Matrix([[1, 0, 0], [0, 1, 0]])
    F0 = sp.ImmutableMatrix(sp.Matrix.vstack(A_bar[1:2, :], I2z))
    Fi = sp.ImmutableMatrix(sp.Matrix.vstack(G_bar[1:2, :], I2z))
    F1 = F2 = Fi
    fid_ok = True
    for mode, Fm in ((0, F0), (1, F1), (2, F2)):
        xb = sp.Matrix([x1, x2, aug[mode][2]])
        fid_ok = fid_ok and _is_zero((Fm * xb)[0] - (b * solutions[mode][0] + f + d_hat))
    check(
        "F-rows-are-control", "(36)", fid_ok,
        "first row of F_j xbar_j = b u*_j + f + d_hat (so V continuous <=> u* continuous)",
    )
    # continuity of V on the surfaces: F0 xbar = F_i xbar_i when s_i = 0 (F0's third column is 0)
    xbar1 = sp.Matrix([x1, x2, -sig1])
    xbar2 = sp.Matrix([x1, x2, sig2])
    xbar0 = sp.Matrix([x1, x2, 0])
    cont1 = sp.expand(F0 * xbar0 - F1 * xbar1)
    cont2 = sp.expand(F0 * xbar0 - F2 * xbar2)
    check(
        "V-continuous-Omega0-Omega1", "(36)",
        _is_zero(cont1 - sp.Matrix([s1, 0, 0])) and _is_zero(F0 * xbar1 - F0 * xbar0),
        "F0 xbar_0 - F1 xbar_1 = [s1, 0, 0]^T, zero on E1^T x + sigma1 = 0",
    )
    check(
        "V-continuous-Omega0-Omega2", "(36)",
        _is_zero(cont2 + sp.Matrix([s2, 0, 0])) and _is_zero(F0 * xbar2 - F0 * xbar0),
        "F0 xbar_0 - F2 xbar_2 = [-s2, 0, 0]^T, zero on E2^T x + sigma2 = 0",
    )

    # --- region matrices: E_bar_i xbar_i >= 0 <=> [-s_i >= 0 (lambda_i >= 0), sigma_i >= 0] (interpretation 6)
    E_bar1 = sp.ImmutableMatrix([[-E1[0], -E1[1], 1], [0, 0, -1]])
    E_bar2 = sp.ImmutableMatrix([[-E2[0], -E2[1], -1], [0, 0, 1]])
    check(
        "region-matrices", "(29b)",
        _is_zero(E_bar1 * xbar1 - sp.Matrix([-s1, sig1])) and _is_zero(E_bar2 * xbar2 - sp.Matrix([-s2, sig2])),
        "E_bar1 xbar_1 = [-s1, sigma1], E_bar2 xbar_2 = [-s2, sigma2]: >= 0 on Omega_i when sigma_i >= 0",
    )

    # --- the print, typed as printed, for comparison only (never used above) ---
    printed_diffs: list[str] = []

    def compare(name: str, eq: str, derived: Any, printed: Any, *, note: str = "") -> None:
        diff = _simp(derived - printed)
        same = _is_zero(diff)
        detail = f"derived equals print{(' ' + note) if note else ''}" if same else f"derived - printed = {diff}"
        check(f"matches-print-{name}", eq, same, detail)
        if not same:
            printed_diffs.append(f"{name} {eq}: derived - printed = {diff}")

    h1s, h2s = x1 + p1, p2 - x1
    h1ds, h2ds = x2 + dp1, dp2 - x2
    compare("alpha1", "(16)", alpha1, f + (l1 + l2) * h1ds + l1 * l2 * h1s + ddp1 + d_hat - eps)
    compare("alpha2", "(16)", alpha2, -f + (l1 + l2) * h2ds + l1 * l2 * h2s + ddp2 - d_hat - eps)
    compare(
        "lagrangian", "(23)", lag,
        sp.Rational(1, 2) * (u - v) ** 2
        + lam1 * (-b * u - (l1 + l2) * h1ds - l1 * l2 * h1s - ddp1 - f - d_hat + eps)
        + lam2 * (b * u - (l1 + l2) * h2ds - l1 * l2 * h2s - ddp2 + f + d_hat + eps),
    )
    compare("u-Omega1", "(24)", solutions[1][0], -(l1 * l2 * h1s + (l1 + l2) * h1ds + ddp1 + f + d_hat - eps) / b)
    compare("u-Omega2", "(24)", solutions[2][0], (l1 * l2 * h2s + (l1 + l2) * h2ds + ddp2 - f - d_hat - eps) / b)
    compare("E1", "(25)", E1, sp.Matrix([l1 * l2 - k1, l1 + l2 - k2]))
    compare("E2", "(25)", E2, sp.Matrix([k1 - l1 * l2, k2 - l1 - l2]))
    compare("A", "(26)", A, sp.Matrix([[0, 1], [-k1, -k2]]))
    compare("G", "(26)", G, sp.Matrix([[0, 1], [-l1 * l2, -l1 - l2]]))
    compare("A_bar", "(27)", A_bar, sp.Matrix([[0, 1, 0], [-k1, -k2, 0], [0, 0, 0]]))
    compare("G_bar", "(27)", G_bar, sp.Matrix([[0, 1, 0], [-l1 * l2, -l1 - l2, 1], [0, 0, 0]]))
    compare("F0", "Thm 2", F0, sp.Matrix([[-k1, -k2, 0], [1, 0, 0], [0, 1, 0]]))
    compare(
        "F_i-typo-fixed", "Thm 2 (interpretation 5)", F1, sp.Matrix([[-l1 * l2, -(l1 + l2), 1], [1, 0, 0], [0, 1, 0]]),
        note="with l^T = [l1 l2, l1 + l2]",
    )
    compare("E_bar1", "Thm 2", E_bar1, sp.Matrix([[-(l1 * l2 - k1), -(l1 + l2 - k2), 1], [0, 0, -1]]))
    compare("E_bar2", "Thm 2", E_bar2, sp.Matrix([[-(k1 - l1 * l2), -(k2 - l1 - l2), -1], [0, 0, 1]]))
    # the print as typed (l2 + l2): expected to differ; recorded as a difference, not a failed check
    F_typo = sp.Matrix([[-l1 * l2, -(l2 + l2), 1], [1, 0, 0], [0, 1, 0]])
    typo_diff = _simp(F1 - F_typo)
    cont_typo = _simp(F0 * xbar0 - F_typo * xbar1 - sp.Matrix([s1, 0, 0]))
    printed_diffs.append(
        f"F_i as printed (l^T = [l1 l2, l2 + l2]): derived - printed = {typo_diff.tolist()}; "
        f"with the printed F_i, F0 xbar_0 - F_i xbar_1 - [s1,0,0]^T = {cont_typo.tolist()} (V would be "
        "discontinuous unless l1 = l2), and F_i's first row would not be the control of (24)"
    )
    check(
        "print-typo-detected", "Thm 2 (interpretation 5)", not _is_zero(typo_diff) and _is_zero(typo_diff.subs(l1, l2)),
        f"the printed l^T = [l1 l2, l2 + l2] differs from the derived one by {typo_diff.tolist()} (zero only if l1 = l2)",
    )

    # --- Remark 1 ---
    remark = []
    for cname, cond, subs, desc in (
        (
            "k1 = l1 l2", "k1 == l1*l2", {k1: l1 * l2},
            "E_1 = [0, l1 + l2 - k2]: the switching functions depend on x2 only; the surfaces "
            "x2 = -sigma_i / E_i[2] are horizontal lines of the phase plane that move with t",
        ),
        (
            "k2 = l1 + l2", "k2 == l1 + l2", {k2: l1 + l2},
            "E_1 = [l1 l2 - k1, 0]: the switching functions depend on x1 only; the surfaces "
            "x1 = -sigma_i / E_i[1] are vertical lines of the phase plane",
        ),
        (
            "k1 = l1 l2 and k2 = l1 + l2", "k1 == l1*l2 and k2 == l1 + l2", {k1: l1 * l2, k2: l1 + l2},
            "E_1 = E_2 = 0 and A = G: s_i = sigma_i(t), so the switching depends on time alone: Omega0 = R^2 "
            "while sigma1, sigma2 >= 0, Omega_i = R^2 while sigma_i <= 0; the baseline and the constrained "
            "laws have the same closed-loop matrix and differ only by the affine term a_i",
        ),
    ):
        remark.append(
            Remark1Case(
                name=cname, condition=cond, E1=sp.ImmutableMatrix(E1.subs(subs)), E2=sp.ImmutableMatrix(E2.subs(subs)),
                description=desc,
            )
        )
    both = remark[2]
    check(
        "remark1-both-degenerate", "Remark 1",
        _is_zero(both.E1) and _is_zero(both.E2) and _is_zero((A - G).subs({k1: l1 * l2, k2: l1 + l2})),
        "k1 = l1 l2 and k2 = l1 + l2 give E_1 = E_2 = 0 and A = G",
    )

    # --- generated numeric code (sympy lambdify), used by closedloop ---
    numeric: dict[str, Callable[..., Any]] = {}
    law_exprs = {
        "v": v, "u_lo": u_lo, "u_hi": u_hi, "u0": solutions[0][0], "u1": solutions[1][0], "u2": solutions[2][0],
        "s1": s1, "s2": s2, "sigma1": sig1, "sigma2": sig2, "sigma_sum": sigma_sum,
    }
    for name, expr in law_exprs.items():
        numeric[name] = sp.lambdify(_LAW_SYMS + _GAIN_SYMS, expr, modules="numpy", cse=True)
    # all law quantities in one generated function (shared subexpressions computed once)
    numeric["law"] = sp.lambdify(
        _LAW_SYMS + _GAIN_SYMS, tuple(law_exprs[k] for k in LAW_OUTPUTS), modules="numpy", cse=True
    )
    for name, M in (
        ("A", A), ("G", G), ("A_bar", A_bar), ("G_bar", G_bar), ("F0", F0), ("F1", F1), ("F2", F2),
        ("E1", E1), ("E2", E2), ("E_bar1", E_bar1), ("E_bar2", E_bar2),
    ):
        numeric[name] = sp.lambdify(_GAIN_SYMS, M, modules="numpy")

    return Derivation(
        alpha=(alpha1, alpha2), beta=(beta1, beta2), v=v, lagrangian=lag, solutions=solutions,
        constraints=cons, stationarity=stat, u_lo=u_lo, u_hi=u_hi, switching=(s1, s2), sigma=(sig1, sig2), sigma_sum=sigma_sum,
        E1=E1, E2=E2, A=A, G=G, a=tuple(a_modes),  # type: ignore[arg-type]
        A_bar=A_bar, G_bar=G_bar, delta=(d0, d1_, d2_), F0=F0, F1=F1, F2=F2, E_bar1=E_bar1, E_bar2=E_bar2,
        checks=tuple(checks), remark1=tuple(remark), printed_differences=tuple(printed_diffs),
        seconds=time.perf_counter() - start, _numeric=numeric,
    )
