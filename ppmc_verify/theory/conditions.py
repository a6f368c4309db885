"""The conditions stage: the gain conditions of Theorems 1 and 2, decided over [0, inf).

Every "for all t >= 0" condition of the paper is an inequality between finite
sums of exponentials (the performance functions (7), the estimation-error bound
eps(t) of (11)).  Writing it as ``f(t) = lhs(t) - rhs(t) >= 0`` (or ``> 0``)
with ``f = sum_j c_j exp(-r_j t)`` (an :class:`~ppmc_verify.theory.model.ExpSum`), the
infimum of f over [0, inf) is attained at t = 0, at a stationary point of f, or
approached as t -> inf (the limit ``c_0`` of the rate-0 term).  The stationary
points are found by *root isolation*, not on a time grid (interpretation 2):

* a sum of one exponential has no root; a sum of two has at most one, in closed
  form: ``c0 e^{-r0 t} + c1 e^{-r1 t} = 0  <=>  t = ln(-c1/c0) / (r1 - r0)``;
* for more terms, ``g(t) = e^{r0 t} f(t)`` has the same roots as f and its
  derivative has one term fewer.  The (recursively isolated) roots of g' split
  [0, inf) into pieces on which g is monotone, hence has at most one root; each
  is found by bracketing (:func:`scipy.optimize.brentq`).  On the last piece the
  sign at infinity is that of g's constant term and a finite bracket end is
  known in closed form.

This is exact up to floating-point rounding of the root locations (the value of f
at a stationary point is insensitive to them to second order).  A margin within
rounding of zero (|margin| <= 64 eps_machine * sum |c_j|) is reported as
``NOT_ESTABLISHED`` rather than decided either way.

Conditions (interpretations 1–3):

* ``(17)`` for i = 1, 2: ``l1 l2 p_i + (l1 + l2) p_i' + p_i'' >= eps``, i.e. sigma_i(t) >= 0
  (Theorem 1, non-strict).  It is *sufficient* for feasibility of the QP (21).
* ``sigma-sum``: ``sigma_1(t) + sigma_2(t) >= 0``, the *exact* feasibility condition
  of (21): the upper bound on b u in (18) minus the lower bound is sigma_1 + sigma_2,
  for every state x.
* ``initial``: h1(0), h2(0) of (12) and phi1(0), psi1(0) of (13) > 0 for the gain
  set's initial state.  These rows do **not** enter the overall verdict: an x(0)
  outside C-bar makes Theorem 1 *not applicable* from that state (only Theorem 2's
  finite-time entry covers it), it is not a property of the gains.  The report says
  so plainly (``x0_in_C_bar``).
* ``(28)`` for i = 1, 2: ``k1 p_i + k2 p_i' + p_i'' > (1 + m) eps`` (Theorem 2, strict),
  with the smallest admissible ``m = 4 lambda_max(P_G) ||E_1||`` and P_G from
  ``G^T P_G + P_G G = -I`` (python-control :func:`control.lyap`).

The overall verdict combines (17), sigma-sum and (28) (and any rows appended
later, e.g. the LMI rows "(29)" of the certificate stage): it is the paper's
Theorem 1/2 hypotheses as stated, plus the exact feasibility condition.

:func:`check_conditions_batch` decides (17), sigma-sum and (28) for many gain
sets at once with numpy (closed forms for the 3-term conditions, a vectorised
bracketing for the 4-term sigma-sum); it agrees with :func:`check_conditions`.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ppmc_verify.errors import InputError, SolverError
from ppmc_verify.theory.cbar import barrier_values, value_ok, x0_in_C_bar
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import ExpSum, Model, Performance, build_model, linear_combination
from ppmc_verify.status import Status, combine

__all__ = [
    "Infimum",
    "ConditionResult",
    "ConditionsReport",
    "infimum",
    "stationary_points",
    "exp_roots",
    "decide",
    "lyapunov_P_G",
    "P_G_closed_form",
    "smallest_m",
    "initial_values",
    "condition_sides",
    "check_conditions",
    "check_conditions_batch",
    "batch_params",
    "BATCH_KEYS",
    "INTERPRETATION",
]

_EPS = float(np.finfo(float).eps)
ROUNDING_FACTOR = 64.0
"""|margin| <= ROUNDING_FACTOR * eps_machine * sum_j |c_j| is 'within rounding'."""

INTERPRETATION: tuple[str, ...] = (
    "sigma-sum (sigma1 + sigma2 >= 0) is the exact feasibility condition of the QP (21); "
    "(17) (sigma_i >= 0 for each i) is the paper's sufficient, per-constraint condition (interpretation 1).",
    "Every 'for all t >= 0' is decided exactly over [0, inf) by root isolation of sums of exponentials, "
    "not on a time grid (interpretation 2); worst t = inf means the infimum is the limit as t -> inf "
    "(approached, not attained).",
    "(17) and sigma-sum are non-strict (>=), (28) and the initial conditions are strict (>). Each verdict is "
    "validated: ball arithmetic encloses the infimum ('proved' needs its lower end >= 0, > 0 for strict; "
    "'refuted' a witness t enclosed below 0), raising the precision up to 384 bits before 'not established'.",
    "m is the smallest admissible value m = 4 lambda_max(P_G) sqrt((l1 l2 - k1)^2 + (l1 + l2 - k2)^2), "
    "P_G from G^T P_G + P_G G = -I (interpretation 3).",
    "The initial-condition rows (h1, h2, phi1, psi1 > 0 at t = 0) do not enter the verdict: x(0) outside "
    "C-bar makes Theorem 1 inapplicable from that state (only Theorem 2 covers it), not false.",
    "Limit values of single parameters (largest delta0, delta1, disturbance scale, m; smallest L) are "
    "found by monotone bisection on the exact decision (relative precision 1e-12), the others fixed.",
)


# --------------------------------------------------------------------------- root isolation


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def _shifted(f: ExpSum) -> ExpSum:
    """g(t) = e^{r0 t} f(t): same roots and signs as f, constant term c0, no underflow at large t."""
    r0 = f.terms[0][1]
    return ExpSum(tuple((c, r - r0) for c, r in f.terms))


def _upper_bracket(g: ExpSum, lo: float) -> float:
    """A finite T >= lo with sign g(T) = sign(c0), g = c0 + sum_{j>=1} c_j e^{-s_j t}, 0 < s_1 < ...

    |g(t) - c0| <= (sum_{j>=1} |c_j|) e^{-s_1 t} < |c0| once t > ln(sum |c_j| / |c0|) / s_1.
    """
    c0 = g.terms[0][0]
    s1 = g.terms[1][1]
    rest = sum(abs(c) for c, _ in g.terms[1:])
    # log of a difference, not of the ratio: rest/|c0| overflows for a subnormal c0
    T = max(lo, (math.log(rest) - math.log(abs(c0))) / s1) + 1.0 / s1
    for _ in range(200):
        if _sign(float(g(T))) == _sign(c0):
            return T
        T = 2.0 * T + 1.0 / s1  # rounding near the bound: move further out
    raise SolverError(f"no finite bracket for the last root of {g}")  # pragma: no cover


def exp_roots(f: ExpSum) -> tuple[float, ...]:
    """The sign-changing roots of f(t) = sum_j c_j exp(-r_j t) in (0, inf), ascending.

    Exact recursion (module docstring): closed form for two terms, otherwise the
    roots of (e^{r0 t} f)' split [0, inf) into monotone pieces, each bracketed and
    solved with Brent's method to relative precision ~1e-15.  A root where f touches
    zero without changing sign is returned when it falls exactly on a piece end.
    """
    terms = f.terms
    n = len(terms)
    if n <= 1:
        return ()
    if n == 2:
        (c0, r0), (c1, r1) = terms
        ratio = -c1 / c0
        if ratio <= 0.0:
            return ()
        t = math.log(ratio) / (r1 - r0)
        return (t,) if t > 0.0 and math.isfinite(t) else ()
    g = _shifted(f)
    c0 = g.terms[0][0]
    pieces = [0.0, *exp_roots(g.derivative())]
    out: list[float] = []
    for k, lo in enumerate(pieces):
        glo = float(g(lo))
        if glo == 0.0:
            if lo > 0.0:
                out.append(lo)
            continue
        if k + 1 < len(pieces):
            hi = pieces[k + 1]
            ghi = float(g(hi))
            if ghi == 0.0 or _sign(ghi) == _sign(glo):
                continue
        else:
            if _sign(c0) == _sign(glo):
                continue
            hi = _upper_bracket(g, lo)
        from scipy.optimize import brentq  # local: keeps `import ppmc_verify.cli` light

        out.append(float(brentq(g, lo, hi, xtol=1e-300, rtol=4.0 * _EPS, maxiter=400)))
    return tuple(sorted(set(out)))


def stationary_points(f: ExpSum) -> tuple[float, ...]:
    """The sign-changing roots of f' in (0, inf): the candidates for interior extrema of f."""
    return exp_roots(f.derivative())


@dataclass(frozen=True, kw_only=True)
class Infimum:
    """inf_{t >= 0} f(t) and where it is attained.

    Attributes
    ----------
    value : float
        The infimum.
    t : float
        A minimiser in [0, inf), or ``math.inf`` when the infimum is the limit as
        t -> inf and is not attained at any finite t.
    attained : bool
        False exactly when ``t`` is ``inf``.
    candidates : tuple of float
        The finite points examined: 0 and every stationary point of f.
    scale : float
        sum_j |c_j|, the size of the terms (sets the rounding tolerance).
    """

    value: float
    t: float
    attained: bool
    candidates: tuple[float, ...]
    scale: float

    @property
    def tolerance(self) -> float:
        return ROUNDING_FACTOR * _EPS * self.scale


def infimum(f: ExpSum) -> Infimum:
    """The infimum of an exponential sum over [0, inf), decided exactly (no time grid).

    The minimum of f over [0, inf] is attained at 0, at a stationary point (found by
    :func:`stationary_points`) or at infinity; when the limit is strictly below every
    finite candidate it is reported with ``t = inf, attained = False``.
    """
    scale = float(sum(abs(c) for c, _ in f.terms))
    if not f.terms or all(r == 0.0 for _, r in f.terms):
        return Infimum(value=f.limit, t=0.0, attained=True, candidates=(0.0,), scale=scale)
    cands = (0.0, *stationary_points(f))
    vals = [float(v) for v in f(np.array(cands))]
    k = int(np.argmin(vals))
    lim = f.limit
    if lim < vals[k]:
        return Infimum(value=lim, t=math.inf, attained=False, candidates=cands, scale=scale)
    return Infimum(value=vals[k], t=cands[k], attained=True, candidates=cands, scale=scale)


def _raw_holds(inf: Infimum, strict: bool) -> bool:
    """The decision in exact terms: f >= 0, or f > 0 (a non-attained infimum 0 still gives f > 0)."""
    if strict:
        return inf.value > 0.0 or (inf.value == 0.0 and not inf.attained)
    return inf.value >= 0.0


def decide(f: ExpSum, *, strict: bool) -> tuple[Status, Infimum]:
    """Decide ``f(t) >= 0`` (``> 0`` if ``strict``) for all t >= 0.

    HOLDS / FAILS when the infimum is farther than the rounding tolerance from 0,
    NOT_ESTABLISHED inside it.
    """
    inf = infimum(f)
    if inf.value > inf.tolerance:
        return Status.HOLDS, inf
    if inf.value < -inf.tolerance:
        return Status.FAILS, inf
    return Status.NOT_ESTABLISHED, inf


# --------------------------------------------------------------------------- Theorem 2's m


def lyapunov_P_G(l1: float, l2: float) -> np.ndarray:
    """P_G with G^T P_G + P_G G = -I_2, G = [[0, 1], [-l1 l2, -(l1 + l2)]] of (26).

    Closed form for the companion matrix with a = l1 l2, b = l1 + l2 (entries (1,1),
    (1,2), (2,2) of G^T P + P G = -I): p12 = 1/(2a), p22 = (1 + a)/(2ab),
    p11 = a p22 + b p12 (python-control's ``lyap`` was 0.5-1 s of import for a 2x2 equation;
    the tests compare with scipy's ``solve_continuous_lyapunov``).  The residual and
    positive definiteness are checked.
    """
    G = np.array([[0.0, 1.0], [-l1 * l2, -(l1 + l2)]])
    a, b = l1 * l2, l1 + l2
    if not (a > 0 and b > 0):
        raise SolverError(f"lyap: G is not Hurwitz (l1 l2 = {a:g}, l1 + l2 = {b:g} must be > 0)")
    p12 = 1.0 / (2.0 * a)
    p22 = (1.0 + a) / (2.0 * a * b)
    P = np.array([[a * p22 + b * p12, p12], [p12, p22]])
    residual = G.T @ P + P @ G + np.eye(2)
    if not np.all(np.isfinite(P)) or np.max(np.abs(residual)) > 1e-8 * max(1.0, float(np.max(np.abs(G))) * float(np.max(np.abs(P)))):
        raise SolverError(f"lyap: G^T P_G + P_G G + I residual {np.max(np.abs(residual)):.3g} too large")
    if np.min(np.linalg.eigvalsh(P)) <= 0.0:
        raise SolverError("lyap: P_G is not positive definite (G is not Hurwitz?)")
    return P


def smallest_m(model: Model) -> tuple[float, np.ndarray]:
    """The smallest admissible m of Theorem 2 and P_G (interpretation 3).

    m = 4 lambda_max(P_G) sqrt((l1 l2 - k1)^2 + (l1 + l2 - k2)^2).
    """
    P = lyapunov_P_G(model.l1, model.l2)
    lam = float(np.max(np.linalg.eigvalsh(P)))
    return 4.0 * lam * float(np.hypot(*model.E1)), P


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, kw_only=True)
class ConditionResult:
    """One row of the verdict table.

    Generic on purpose: later stages append their own rows (e.g. ``equation="(29)"``
    with ``worst_t=None``).

    Attributes
    ----------
    equation : str
        "(17)", "sigma-sum", "initial", "(28)", "(29)", ...
    i : int or None
        1 or 2 for per-constraint conditions.
    name : str
        A short human label, e.g. "sigma_1(t) >= 0".
    status : Status
    worst_t : float or None
        [s] where the infimum of lhs - rhs is attained; ``inf`` when it is the limit
        t -> inf (not attained); None when not applicable.
    value, required : float or None
        The left- and right-hand side at ``worst_t`` (limits when ``worst_t`` is inf).
    margin : float or None
        value - required (the infimum over t of lhs - rhs).
    relative_margin : float or None
        margin / |required| (None when required is 0).
    strict : bool
    in_verdict : bool
        Whether the row enters the overall verdict (False for the initial conditions).
    detail : str
    fix : dict or None
        For a failing row: limit values of single parameters for which it would hold
        (None for a parameter that cannot fix it alone).
    """

    equation: str
    i: int | None = None
    name: str = ""
    status: Status
    worst_t: float | None = None
    value: float | None = None
    required: float | None = None
    margin: float | None = None
    relative_margin: float | None = None
    strict: bool = False
    in_verdict: bool = True
    detail: str = ""
    fix: dict[str, float | None] | None = None
    proof: str | None = None
    """"proved" | "refuted" | "not established"; None: derived from ``status`` (exact rows, e.g. (29))."""
    infimum_enclosure: tuple[str, str] | None = None
    """[lo, hi] (decimal strings, rounded outward) enclosing inf over t of lhs - rhs, rigorously."""
    witness_t: str | None = None
    """For a refuted for-all-t row: a t [s] (decimal) where lhs - rhs is enclosed below 0."""

    @property
    def proof_word(self) -> str:
        if self.proof is not None:
            return self.proof
        return {Status.HOLDS: "proved", Status.FAILS: "refuted"}.get(self.status, "not established")

    @property
    def holds(self) -> bool:
        return self.status is Status.HOLDS

    @property
    def worst_t_is_limit(self) -> bool:
        return self.worst_t is not None and math.isinf(self.worst_t)

    def to_dict(self) -> dict[str, Any]:
        """The JSON row of docs/json-contract.md (plus extra fields); inf/NaN become null when printed."""
        return {
            "equation": self.equation,
            "i": self.i,
            "holds": self.holds,
            "worst_t": None if self.worst_t is None or math.isinf(self.worst_t) else self.worst_t,
            "value": self.value,
            "required": self.required,
            "margin": self.margin,
            "detail": self.detail,
            "status": self.status.value,
            "name": self.name,
            "worst_t_is_limit": self.worst_t_is_limit,
            "relative_margin": self.relative_margin,
            "strict": self.strict,
            "in_verdict": self.in_verdict,
            "fix": self.fix,
            "proof": self.proof_word,
            "infimum_enclosure": None if self.infimum_enclosure is None else list(self.infimum_enclosure),
            "witness_t": self.witness_t,
        }


def _summary(rows: tuple[ConditionResult, ...]) -> tuple[Status, str]:
    counted = [r for r in rows if r.in_verdict]
    status = combine([r.status for r in counted])
    bad = [r for r in counted if r.status is not Status.HOLDS]
    if status is Status.HOLDS:
        return status, f"all {len(counted)} conditions hold"
    parts = []
    for r in bad:
        label = r.equation + (f" i={r.i}" if r.i is not None else "")
        if r.margin is not None and r.worst_t is not None:
            where = "t -> inf" if math.isinf(r.worst_t) else f"t = {r.worst_t:.6g} s"
            parts.append(f"{label} {r.status.value} (margin {r.margin:.4g} at {where})")
        else:
            parts.append(f"{label} {r.status.value}")
    return status, "; ".join(parts)


@dataclass(frozen=True, kw_only=True)
class ConditionsReport:
    """The result of :func:`check_conditions` (scipy-style: status, success, message).

    Attributes
    ----------
    gainset : str
    rows : tuple of ConditionResult
    m : float
        The smallest admissible m of Theorem 2.
    lambda_max_P_G : float
    P_G : tuple of tuple of float
    x0 : tuple of float
        [rad, rad/s] the initial error state x(0) the initial rows refer to.
    x0_in_C_bar : bool
        Whether h1, h2, phi1, psi1 > 0 at t = 0 (Theorem 1 applies from x(0)).
    status : Status
        combine() of the rows with ``in_verdict``.
    message : str
    interpretation : tuple of str
    """

    gainset: str
    rows: tuple[ConditionResult, ...]
    m: float
    lambda_max_P_G: float
    P_G: tuple[tuple[float, ...], ...]
    x0: tuple[float, float]
    x0_in_C_bar: bool
    status: Status
    message: str
    interpretation: tuple[str, ...] = INTERPRETATION
    degenerate: bool = False
    kappa_P_G: float = 1.0
    """Condition number lambda_max / lambda_min of P_G (informational, see :attr:`m_level_set`)."""
    m_enclosure: tuple[str, str] | None = None
    """[lo, hi] of m from the exact rational P_G (decimal strings rounded outward); ``m`` is python-control's."""

    @property
    def m_level_set(self) -> float:
        """m if the ball of (33) is replaced by the smallest level set of V_h = h^T P_G h containing it.

        (33) gives dV_h/dt < 0 outside ||h|| <= 4 eps lambda_max(P_G); the set that trajectories
        enter and keep is the sublevel set through that ball, of radius sqrt(kappa(P_G)) times
        larger (Khalil, Thm 4.18).  Informational only: the verdict uses the paper's m (interpretation 3).
        """
        return self.m * math.sqrt(self.kappa_P_G)

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    @property
    def verdict(self) -> str:
        """The JSON contract's "holds" | "fails" (anything not established counts as not holding)."""
        return "holds" if self.success else "fails"

    def row(self, equation: str, i: int | None = None) -> ConditionResult:
        for r in self.rows:
            if r.equation == equation and r.i == i:
                return r
        raise KeyError((equation, i))

    def with_rows(self, extra: Iterable[ConditionResult], notes: Iterable[str] = ()) -> "ConditionsReport":
        """A new report with ``extra`` rows appended (e.g. "(29)" from the certificate stage)."""
        rows = self.rows + tuple(extra)
        status, message = _summary(rows)
        return dataclasses.replace(
            self, rows=rows, status=status, message=message, interpretation=self.interpretation + tuple(notes)
        )

    def theorems(self) -> dict[str, str]:
        """Per-theorem summary: Theorem 1 as stated ((17)), its exact form (sigma-sum), Theorem 2's (28).

        Values are :class:`Status` values; "(29)" is present only when LMI rows were appended.
        """
        def of(eq: str) -> str:
            rows = [r.status for r in self.rows if r.equation == eq and r.in_verdict]
            return combine(rows).value if rows else Status.SKIPPED.value

        out = {
            "theorem1 (17)": of("(17)"),
            "theorem1 exact (sigma-sum)": of("sigma-sum"),
            "theorem1 applies from x(0)": "yes" if self.x0_in_C_bar else "no (x(0) outside C-bar)",
            "theorem2 (28)": of("(28)"),
        }
        if any(r.equation == "(29)" for r in self.rows):
            out["theorem2 (29)"] = of("(29)")
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON of ``check --json`` (docs/json-contract.md, plus extra fields)."""
        return {
            "verdict": self.verdict,
            "gainset": self.gainset,
            "conditions": [r.to_dict() for r in self.rows],
            "m": self.m,
            "P_G": [list(r) for r in self.P_G],
            "lambda_max_P_G": self.lambda_max_P_G,
            "status": self.status.value,
            "message": self.message,
            "x0": list(self.x0),
            "x0_in_C_bar": self.x0_in_C_bar,
            "degenerate_remark_1": self.degenerate,
            "kappa_P_G": self.kappa_P_G,
            "m_level_set": self.m_level_set,
            "m_enclosure": None if self.m_enclosure is None else list(self.m_enclosure),
            "theorems": self.theorems(),
            "interpretation": list(self.interpretation),
        }


# --------------------------------------------------------------------------- the conditions


def _lhs17(model: Model, i: int) -> ExpSum:
    p = model.performance(i)
    return linear_combination([(model.l1 * model.l2, p.p), (model.l1 + model.l2, p.dp), (1.0, p.ddp)])


def _lhs28(model: Model, i: int) -> ExpSum:
    p = model.performance(i)
    return linear_combination([(model.k1, p.p), (model.k2, p.dp), (1.0, p.ddp)])


@dataclass(frozen=True)
class _Spec:
    equation: str
    i: int | None
    name: str
    lhs: ExpSum
    rhs: ExpSum
    strict: bool


def _spec(model: Model, key: tuple[str, int | None], m: float) -> _Spec:
    eq, i = key
    if eq == "(17)":
        assert i is not None
        return _Spec(eq, i, f"sigma_{i} >= 0 (C{i}, sufficient)", _lhs17(model, i), model.eps, False)
    if eq == "sigma-sum":
        return _Spec(
            eq, None, "sigma_1 + sigma_2 >= 0 (QP feasible, exact)",
            _lhs17(model, 1) + _lhs17(model, 2), 2.0 * model.eps, False,
        )
    if eq == "(28)":
        assert i is not None
        return _Spec(eq, i, f"k1 p_{i} + k2 p_{i}' + p_{i}'' > (1+m) eps", _lhs28(model, i), (1.0 + m) * model.eps, True)
    raise KeyError(key)  # pragma: no cover


def condition_sides(model: Model, equation: str, i: int | None = None, m: float | None = None) -> tuple[ExpSum, ExpSum]:
    """(left side, right side) of a condition as exact exponential sums in t (to draw it; the decision is :func:`check_conditions`).

    ``equation`` is "(17)", "sigma-sum" or "(28)"; (28) needs ``m`` (default: :func:`smallest_m`).
    """
    if equation == "(28)" and m is None:
        m = smallest_m(model)[0]
    s = _spec(model, (equation, i), 0.0 if m is None else m)
    return s.lhs, s.rhs


_KEYS: tuple[tuple[str, int | None], ...] = (("(17)", 1), ("(17)", 2), ("sigma-sum", None), ("(28)", 1), ("(28)", 2))


def _holds_raw(model: Model, key: tuple[str, int | None], m: float) -> bool:
    s = _spec(model, key, m)
    return _raw_holds(infimum(s.lhs - s.rhs), s.strict)


def _largest(holds: Callable[[float], bool], current: float, rtol: float = 1e-12) -> float | None:
    """Largest x in [0, current] with holds(x), for holds monotone (true on [0, x*]); current fails.

    Geometric search downward for a holding point, then bisection (geometric once
    both ends are positive).  Returns a value that holds (the conservative end).
    """
    if not holds(0.0):
        return None
    hi, lo = current, 0.0
    x = current
    for _ in range(1100):
        x *= 0.5
        if x == 0.0:
            break
        if holds(x):
            lo = x
            break
        hi = x
    while hi - lo > rtol * hi:
        mid = math.sqrt(lo * hi) if lo > 0.0 else 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _smallest(holds: Callable[[float], bool], current: float, rtol: float = 1e-12) -> float | None:
    """Smallest x >= current with holds(x), holds monotone (true on [x*, inf)); current fails."""
    lo, hi = current, None
    x = current
    for _ in range(200):
        x *= 2.0
        if holds(x):
            hi = x
            break
        lo = x
    if hi is None:
        return None
    while hi - lo > rtol * hi:
        mid = math.sqrt(lo * hi)
        if not lo < mid < hi:
            break
        if holds(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _L_can_fix(model: Model, key: tuple[str, int | None], m: float) -> bool:
    """Whether some L could make the condition hold: the L -> inf limit of lhs >= c eps.

    eps(0) = delta0 for every L and eps(t) -> 0 for t > 0 as L -> inf, so no L helps when
    lhs(0) < c delta0 or lhs < 0 somewhere on (0, inf) (c = 1, 2 or 1 + m).
    """
    s = _spec(model, key, m)
    at0 = float(s.lhs(0.0)) - float(s.rhs(0.0))
    if at0 < 0.0 or (s.strict and at0 == 0.0):
        return False
    return _raw_holds(infimum(s.lhs), strict=False)


def _fixes(model: Model, key: tuple[str, int | None], m: float) -> tuple[dict[str, float | None], str]:
    """Limit values of single parameters (monotone bisection on the exact decision).

    Monotonicity: eps(t) = delta0 e^{-Lt} + delta1 (1 - e^{-Lt}) / L is > 0, nondecreasing
    in delta0 and delta1, nonincreasing in L (d/dL of (1 - e^{-Lt})/L has the sign of
    e^{-Lt}(1 + Lt) - 1 <= 0), and the conditions are lhs >= (const) * eps.
    """
    rep = dataclasses.replace
    fix: dict[str, float | None] = {
        "delta0_max": _largest(lambda x: _holds_raw(rep(model, delta0=x), key, m), model.delta0),
        "delta1_max": _largest(lambda x: _holds_raw(rep(model, delta1=x), key, m), model.delta1)
        if model.delta1 > 0
        else None,
        "disturbance_scale_max": _largest(
            lambda s: _holds_raw(rep(model, delta0=s * model.delta0, delta1=s * model.delta1), key, m), 1.0
        ),
        "L_min": _smallest(lambda x: _holds_raw(rep(model, L=x), key, m), model.L)
        if _L_can_fix(model, key, m)
        else None,
    }
    if key[0] == "(28)":
        fix["m_max"] = _largest(lambda x: _holds_raw(model, key, x), m) if m > 0 else None
    words = []
    names = {
        "delta0_max": "delta0 <=", "delta1_max": "delta1 <=", "disturbance_scale_max": "(delta0, delta1) scaled by <=",
        "L_min": "L >=", "m_max": "m <=",
    }
    for k, v in fix.items():
        if v is not None:
            words.append(f"{names[k]} {v:.6g}")
    none = [k for k, v in fix.items() if v is None]
    text = ("would hold with " + ", ".join(words) + " (others fixed)") if words else "no single parameter of delta0, delta1, L, m fixes it"
    if none and words:
        text += "; no value of " + ", ".join(k.rsplit("_", 1)[0] for k in none) + " alone fixes it"
    if key[0] == "(28)" and fix.get("m_max") is None and m > 0:
        text += "; it fails even with m = 0"
    return fix, text


_RIG_KEY = {("(17)", 1): "17_1", ("(17)", 2): "17_2", ("sigma-sum", None): "sigma", ("(28)", 1): "28_1", ("(28)", 2): "28_2"}


def _proof_fields(p: Any) -> dict[str, Any]:
    """The JSON-facing fields of a rigorous proof (:class:`ppmc_verify.theory.rigorous.Proof`)."""
    from ppmc_verify.theory.rigorous import dec

    return {"proof": p.proof, "infimum_enclosure": (dec(p.lo, "down"), dec(p.hi, "up")),
            "witness_t": dec(p.witness_t, "near") if p.witness_t is not None else None}


def _condition_row(model: Model, key: tuple[str, int | None], m: float, with_fixes: bool) -> ConditionResult:
    """One for-all-t row: the verdict from the validated decision, the float infimum for the numbers shown."""
    from ppmc_verify.theory.rigorous import dec, prove_condition

    s = _spec(model, key, m)
    f = s.lhs - s.rhs
    float_status, inf = decide(f, strict=s.strict)
    proof = prove_condition(model, _RIG_KEY[key])
    status = proof.status
    if inf.attained:
        t = inf.t
        value, required = float(s.lhs(t)), float(s.rhs(t))
        where = f"attained at t = {t:.6g} s"
    else:
        t = math.inf
        value, required = s.lhs.limit, s.rhs.limit
        where = "the limit as t -> inf (approached, not attained)"
    margin = inf.value
    rel = margin / abs(required) if required != 0.0 else None
    rel_text = f", relative {rel:.4g}" if rel is not None else ""
    detail = (
        f"{s.name}: inf over t >= 0 of lhs - rhs = {margin:.6g}{rel_text}, {where}; "
        f"{len(inf.candidates) - 1} stationary point(s) examined"
    )
    if s.equation == "(28)":
        detail += f"; smallest admissible m = {m:.6g}"
    detail += (f"; {proof.proof} (ball arithmetic, {proof.bits} bits): inf in [{dec(proof.lo, 'down', 8)}, "
               f"{dec(proof.hi, 'up', 8)}]")
    if proof.witness_t is not None:
        detail += f", witness t = {dec(proof.witness_t, 'near', 10)} s"
    if status is Status.NOT_ESTABLISHED:
        detail += f" ({proof.reason} at the precision limit)"
    if float_status is not status and float_status is not Status.NOT_ESTABLISHED:  # pragma: no cover - float slip
        detail += f"; the float evaluation said {float_status.value}, overruled by the validated decision"
    fix = None
    if with_fixes and status is Status.FAILS:
        fix, text = _fixes(model, key, m)
        detail += f"; fails by {-margin:.6g}; {text} (float bisection, not proved)"
    return ConditionResult(
        equation=s.equation, i=s.i, name=s.name, status=status, worst_t=t, value=value, required=required,
        margin=margin, relative_margin=rel, strict=s.strict, in_verdict=True, detail=detail, fix=fix,
        **_proof_fields(proof),
    )


def initial_values(model: Model) -> dict[str, float]:
    """h1(0), h2(0) of (12) and phi1(0), psi1(0) of (13) at x(0) = model.x0.

    h1 = x1 + p1, h2 = p2 - x1, phi1 = h1' + l1 h1 = x2 + p1' + l1 h1,
    psi1 = h2' + l1 h2 = p2' - x2 + l1 h2, all at t = 0 (:func:`ppmc_verify.theory.cbar.barrier_values`).
    """
    return barrier_values(model, float(model.x0[0]), float(model.x0[1]), 0.0)


def exact_initial_values(model: Model) -> dict[str, Fraction]:
    """h1(0), h2(0), phi1(0), psi1(0) of (12)-(13) in exact rationals of model.x0 and (7)'s numbers."""
    x1, x2 = (Fraction(float(v)) for v in model.x0)
    p1, p2 = model.p1, model.p2
    h1 = x1 + Fraction(p1.p0) + Fraction(p1.p_inf)
    h2 = Fraction(p2.p0) + Fraction(p2.p_inf) - x1
    l1 = Fraction(model.l1)
    return {"h1(0)": h1, "h2(0)": h2, "phi1(0)": x2 - Fraction(p1.a) * Fraction(p1.p0) + l1 * h1,
            "psi1(0)": -Fraction(p2.a) * Fraction(p2.p0) - x2 + l1 * h2}


def _dec(q: Fraction, direction: str) -> str:
    from ppmc_verify.theory.rigorous import dec

    return dec(q, direction) or "0"


def _initial_rows(model: Model) -> tuple[ConditionResult, ...]:
    vals = initial_values(model)
    exact = exact_initial_values(model)
    inside = x0_in_C_bar(model)  # Theorem 1's hypothesis, strict (the one rule, theory/cbar.py)
    note = (
        "x(0) lies in C-bar: Theorem 1 applies from the initial state"
        if inside
        else "x(0) lies OUTSIDE C-bar: Theorem 1 does not apply from this initial state (only Theorem 2's "
        "finite-time entry covers it); not a failure of the gains, not counted in the verdict"
    )
    rows = []
    for name, v in vals.items():
        i = 1 if name in ("h1(0)", "phi1(0)") else 2
        status = Status.HOLDS if value_ok(v) else Status.FAILS
        q = exact[name]  # the same value in exact rationals of the numbers given: the proof
        # the float rule (theory/cbar.py) and the exact value can differ only within rounding of 0
        proof = ("proved" if q > 0 else "refuted") if (q > 0) == (status is Status.HOLDS) else "not established"
        rows.append(
            ConditionResult(
                equation="initial", i=i, name=f"{name} > 0",
                status=status, worst_t=0.0, value=v, required=0.0, margin=v, relative_margin=None, strict=True,
                in_verdict=False, detail=f"{name} = {v:.6g} at x(0) = ({model.x0[0]:.6g}, {model.x0[1]:.6g}); {note}",
                proof=proof, infimum_enclosure=(_dec(q, "down"), _dec(q, "up")),
            )
        )
    return tuple(rows)


def check_conditions(model: Model | GainSet, *, fixes: bool = True) -> ConditionsReport:
    """Decide the gain conditions of Theorems 1 and 2 for one gain set.

    Parameters
    ----------
    model : Model or GainSet
        The model (from :func:`~ppmc_verify.theory.model.build_model`) or a gain set.
    fixes : bool
        For failing rows, compute limit values of single parameters (delta0, delta1,
        the disturbance scale, L, and m for (28)) by monotone bisection.

    Returns
    -------
    ConditionsReport
        Rows (17) i=1,2, sigma-sum, initial (4 rows, not in the verdict), (28) i=1,2;
        the smallest admissible m and P_G.  ``status`` combines the rows in the verdict.
    """
    if isinstance(model, GainSet):
        model = build_model(model)
    m, P = smallest_m(model)
    eig = np.linalg.eigvalsh(P)
    lam = float(np.max(eig))
    kappa = float(np.max(eig) / np.min(eig))
    m_enc = _m_cross_check(model, m)
    rows: list[ConditionResult] = [_condition_row(model, k, m, fixes) for k in _KEYS[:3]]
    init = _initial_rows(model)
    rows.extend(init)
    rows.extend(_condition_row(model, k, m, fixes) for k in _KEYS[3:])
    rows_t = tuple(rows)
    status, message = _summary(rows_t)
    inside = x0_in_C_bar(model)
    notes = INTERPRETATION
    if not inside:
        notes = notes + ("x(0) is outside C-bar for this gain set: Theorem 1 does not apply from x(0); only Theorem 2 covers it.",)
    notes = notes + (
        f"Informational: the ball ||h_i|| <= 4 eps lambda_max(P_G) of (33) is where dV_h/dt < 0 may fail, not an "
        f"invariant set; the smallest level set of V_h containing it is sqrt(kappa(P_G)) = {math.sqrt(kappa):.4g} "
        f"times larger, which would need m = {m * math.sqrt(kappa):.6g} in (28). The verdict uses the paper's m.",
    )
    if model.degenerate:
        notes = notes + (
            "Remark 1: k1 = l1 l2 or k2 = l1 + l2 (a zero entry of E_1); the conditions above are still exact, "
            "but the paper's switching-surface analysis does not cover this case.",
        )
    return ConditionsReport(
        gainset=model.name, rows=rows_t, m=m, lambda_max_P_G=lam, P_G=tuple(tuple(float(v) for v in r) for r in P),
        x0=(float(model.x0[0]), float(model.x0[1])), x0_in_C_bar=inside, status=status, message=message,
        interpretation=notes, degenerate=model.degenerate, kappa_P_G=kappa, m_enclosure=m_enc,
    )


def _m_cross_check(model: Model, m: float) -> tuple[str, str]:
    """m enclosed from the exact P_G; python-control's float m must agree with it (a cross-check)."""
    from ppmc_verify.theory.rigorous import dec, m_enclosure

    lo, hi = m_enclosure(model)
    if not (float(lo) * (1 - 1e-9) - 1e-300 <= m <= float(hi) * (1 + 1e-9) + 1e-300):
        raise SolverError(f"lyap cross-check: python-control gives m = {m!r}, the exact P_G gives m in "
                          f"[{float(lo)!r}, {float(hi)!r}]")
    return dec(lo, "down") or "0", dec(hi, "up") or "0"


# --------------------------------------------------------------------------- vectorised path

BATCH_KEYS: tuple[str, ...] = (
    "k1", "k2", "l1", "l2", "L", "delta0", "delta1", "p0_1", "p_inf_1", "a_1", "p0_2", "p_inf_2", "a_2",
)
"""Input arrays of :func:`check_conditions_batch` (broadcast together)."""


def batch_params(items: Iterable[Model | GainSet]) -> dict[str, np.ndarray]:
    """The input dict of :func:`check_conditions_batch` for a list of models or gain sets."""
    ms = [build_model(x) if isinstance(x, GainSet) else x for x in items]
    get: dict[str, Callable[[Model], float]] = {
        "k1": lambda m: m.k1, "k2": lambda m: m.k2, "l1": lambda m: m.l1, "l2": lambda m: m.l2, "L": lambda m: m.L,
        "delta0": lambda m: m.delta0, "delta1": lambda m: m.delta1,
        "p0_1": lambda m: m.p1.p0, "p_inf_1": lambda m: m.p1.p_inf, "a_1": lambda m: m.p1.a,
        "p0_2": lambda m: m.p2.p0, "p_inf_2": lambda m: m.p2.p_inf, "a_2": lambda m: m.p2.a,
    }
    return {k: np.array([get[k](m) for m in ms], dtype=float) for k in BATCH_KEYS}


def P_G_closed_form(l1: ArrayLike, l2: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Entries (p11, p12, p22) of P_G solving G^T P + P G = -I, G = [[0, 1], [-a, -b]], a = l1 l2, b = l1 + l2.

    The three linear equations give p12 = 1/(2a), p22 = (1 + a)/(2ab), p11 = (1 + a)/(2b) + b/(2a).
    """
    a = np.asarray(l1, dtype=float) * np.asarray(l2, dtype=float)
    b = np.asarray(l1, dtype=float) + np.asarray(l2, dtype=float)
    return (1.0 + a) / (2.0 * b) + b / (2.0 * a), 1.0 / (2.0 * a), (1.0 + a) / (2.0 * a * b)


def _inf3(alpha: np.ndarray, a: np.ndarray, beta: np.ndarray, L: np.ndarray, gamma: np.ndarray):
    """Vectorised infimum of alpha e^{-a t} + beta e^{-L t} + gamma over [0, inf), a, L > 0.

    Candidates t = 0, the one stationary point e^{(L - a) t} = -L beta / (a alpha), and the limit;
    merged rates (a = L) have no stationary point.  Returns (value, t, attained, scale).
    """
    same = a == L
    am = np.where(same, alpha + beta, alpha)
    bm = np.where(same, 0.0, beta)
    scale = np.abs(am) + np.abs(bm) + np.abs(gamma)
    v0 = am + bm + gamma
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = -(L * bm) / (a * am)
        ts = np.log(ratio) / (L - a)
        valid = (~same) & (am != 0) & (bm != 0) & (ratio > 0) & np.isfinite(ts) & (ts > 0)
        tsv = np.where(valid, ts, 0.0)
        vs = np.where(valid, am * np.exp(-a * tsv) + bm * np.exp(-L * tsv) + gamma, np.inf)
    use_s = vs < v0
    vfin = np.where(use_s, vs, v0)
    tfin = np.where(use_s, tsv, 0.0)
    at_inf = gamma < vfin
    return np.where(at_inf, gamma, vfin), np.where(at_inf, np.inf, tfin), ~at_inf, scale


def _bisect_roots(D: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray, mask: np.ndarray, iters: int = 80):
    """Vectorised bisection for the root of D in [lo, hi] where mask (a sign change) holds."""
    lo = np.where(mask, lo, 0.0)
    hi = np.where(mask, hi, 0.0)
    slo = np.sign(D(lo))
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        smid = np.sign(D(mid))
        left = smid == slo
        lo = np.where(left, mid, lo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def _inf_sum(coefs: np.ndarray, rates: np.ndarray, const: np.ndarray):
    """Vectorised infimum over [0, inf) of const + sum_{j<3} coefs[:, j] e^{-rates[:, j] t}, rates > 0.

    Same algorithm as :func:`infimum`: equal rates merged, zero terms moved last; the
    stationary points are the roots of d(t) = sum w_j e^{-r_j t}, w_j = -r_j c_j;
    D = e^{r0 t} d has D' with two terms, whose root t1 (closed form) splits [0, inf)
    into pieces where D is monotone; each piece is bisected (80 halvings).
    """
    order = np.argsort(rates, axis=1, kind="stable")
    r = np.take_along_axis(rates, order, axis=1).copy()
    c = np.take_along_axis(coefs, order, axis=1).copy()
    for j in (2, 1):  # merge equal rates (r1 = r2 first so a triple merges fully)
        eq = r[:, j] == r[:, j - 1]
        c[:, j - 1] = np.where(eq, c[:, j - 1] + c[:, j], c[:, j - 1])
        c[:, j] = np.where(eq, 0.0, c[:, j])
    zero_last = np.argsort(c == 0.0, axis=1, kind="stable")
    r = np.take_along_axis(r, zero_last, axis=1)
    c = np.take_along_axis(c, zero_last, axis=1)
    scale = np.abs(c).sum(axis=1) + np.abs(const)

    w = -r * c
    s1 = r[:, 1] - r[:, 0]
    s2 = r[:, 2] - r[:, 0]
    w0, w1, w2 = w[:, 0], w[:, 1], w[:, 2]

    def D(t: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore", invalid="ignore"):
            return w0 + w1 * np.exp(-s1 * t) + np.where(w2 != 0.0, w2 * np.exp(-s2 * t), 0.0)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = -(s2 * w2) / (s1 * w1)
        t1 = np.log(ratio) / (s2 - s1)
        has_t1 = (w1 != 0) & (w2 != 0) & (s2 > s1) & (s1 > 0) & (ratio > 0) & np.isfinite(t1) & (t1 > 0)
        t1 = np.where(has_t1, t1, 0.0)
        # the last piece [t1, inf): D -> w0; a finite end where sign D = sign w0
        rest = np.abs(w1) + np.abs(w2)
        T = np.maximum(t1, np.log(rest / np.abs(w0)) / s1) + 1.0 / s1
        T = np.where(np.isfinite(T), T, 0.0)
    roots = []
    zeros = np.zeros_like(t1)
    # piece [0, t1]
    m_a = has_t1 & (np.sign(D(zeros)) * np.sign(D(t1)) < 0)
    roots.append((_bisect_roots(D, zeros, t1, m_a), m_a))
    # piece [t1, inf)
    live = (w0 != 0) & (w1 != 0) & (s1 > 0)
    m_b = live & (np.sign(D(t1)) * np.sign(w0) < 0)
    # rounding near the bound: make sure the far end has the sign of w0
    for _ in range(60):
        bad = m_b & (np.sign(D(T)) != np.sign(w0))
        if not bad.any():
            break
        T = np.where(bad, 2.0 * T + 1.0 / s1, T)
    roots.append((_bisect_roots(D, t1, T, m_b), m_b))

    def f(t: np.ndarray) -> np.ndarray:
        return const + (c * np.exp(-r * t[:, None])).sum(axis=1)

    v0 = f(zeros)
    best_v, best_t = v0, zeros
    for t, msk in roots:
        tv = np.where(msk, t, 0.0)
        v = np.where(msk, f(tv), np.inf)
        better = v < best_v
        best_v = np.where(better, v, best_v)
        best_t = np.where(better, tv, best_t)
    at_inf = const < best_v
    return np.where(at_inf, const, best_v), np.where(at_inf, np.inf, best_t), ~at_inf, scale


def _validate_batch(P: Mapping[str, np.ndarray]) -> None:
    """The gain-set domain rules (docs/gainset-format.md) on the arrays; the first violation is an InputError."""
    rules: list[tuple[str, Callable[[np.ndarray], np.ndarray], str]] = [
        (k, lambda v: v > 0, "must be > 0") for k in BATCH_KEYS if k != "delta1"
    ]
    rules.append(("delta1", lambda v: v >= 0, "must be >= 0"))
    for k, ok, rule in rules:
        v = P[k]
        bad = ~(np.isfinite(v) & ok(v))
        if bad.any():
            j = int(np.argmax(bad))
            raise InputError(f"check_conditions_batch: {k}[{j}] = {float(v[j])!r}: {rule} and finite")
    for i in (1, 2):
        bad = ~(P[f"p0_{i}"] > P[f"p_inf_{i}"])
        if bad.any():
            j = int(np.argmax(bad))
            raise InputError(
                f"check_conditions_batch: p0_{i}[{j}] = {float(P[f'p0_{i}'][j])!r} must be greater than "
                f"p_inf_{i}[{j}] = {float(P[f'p_inf_{i}'][j])!r} (rule p0 > p_inf > 0 of (7))"
            )


CONFIRM_BAND = 1e-9
"""A float decision with |margin| <= CONFIRM_BAND * sum_j |c_j| (or not established) is re-decided by the
validated path: the float infimum is accurate to ~1e-15 of the terms' size, so this band is wide."""


class _PointModel:
    """The attributes :func:`ppmc_verify.theory.rigorous.condition_terms` reads, for one batch entry."""

    def __init__(self, P: Mapping[str, np.ndarray], j: int) -> None:
        for k in ("k1", "k2", "l1", "l2", "L", "delta0", "delta1"):
            setattr(self, k, float(P[k][j]))
        self._perf = {i: Performance(float(P[f"p0_{i}"][j]), float(P[f"p_inf_{i}"][j]), float(P[f"a_{i}"][j]))
                      for i in (1, 2)}

    def performance(self, i: int) -> Performance:
        return self._perf[i]


def check_conditions_batch(params: Mapping[str, ArrayLike], *, confirm_band: float | None = CONFIRM_BAND
                           ) -> dict[str, np.ndarray]:
    """(17) i = 1, 2, sigma-sum and (28) i = 1, 2 for many gain sets at once (numpy).

    Parameters
    ----------
    params : mapping
        Arrays (broadcast together) under :data:`BATCH_KEYS`: ``k1 k2 l1 l2 L delta0
        delta1`` and per performance function ``p0_i p_inf_i a_i`` (i = 1, 2).
        :func:`batch_params` builds it from models or gain sets.

    Returns
    -------
    dict of str to ndarray
        For each condition key ``c`` in ``17_1 17_2 sigma 28_1 28_2``: ``margin_c``
        (inf over t of lhs - rhs), ``worst_t_c`` [s] (inf = limit), ``value_c``,
        ``required_c``, ``relative_margin_c`` (margin / |required|), ``holds_c`` and ``fails_c`` (neither: within rounding, as in
        :func:`decide`), ``confirmed_c`` (the entry was within the safety band ``confirm_band`` of the boundary
        and ``holds_c`` / ``fails_c`` are the validated decision of :mod:`ppmc_verify.theory.rigorous`); plus ``m``, ``lambda_max_P_G``, ``P_G`` (n, 2, 2) from the closed
        form, ``theorem1`` ((17) and sigma-sum hold), ``holds`` (all five hold).

    Raises
    ------
    InputError
        A value outside the gain-set domain (non-finite, a gain, L, delta0, a, p0, p_inf <= 0,
        delta1 < 0, p0 <= p_inf), naming the array, the index and the value.

    Notes
    -----
    With p_i = p0 e^{-a t} + p_inf, the (17) left side is p0 (l1 - a)(l2 - a) e^{-a t} + l1 l2 p_inf
    and the (28) left side p0 (k1 - k2 a + a^2) e^{-a t} + k1 p_inf; eps = (delta0 - delta1/L) e^{-Lt}
    + delta1/L.  Each 3-term condition has one stationary point in closed form.
    """
    missing = [k for k in BATCH_KEYS if k not in params]
    if missing:
        raise KeyError(f"check_conditions_batch: missing arrays {missing}")
    arrs = np.broadcast_arrays(*[np.asarray(params[k], dtype=float) for k in BATCH_KEYS])
    P = {k: np.ravel(v) for k, v in zip(BATCH_KEYS, arrs)}
    shape = arrs[0].shape
    _validate_batch(P)
    k1, k2, l1, l2, L, d0, d1 = (P[k] for k in ("k1", "k2", "l1", "l2", "L", "delta0", "delta1"))
    p11, p12, p22 = P_G_closed_form(l1, l2)
    lam = 0.5 * (p11 + p22) + np.sqrt((0.5 * (p11 - p22)) ** 2 + p12**2)
    m = 4.0 * lam * np.hypot(l1 * l2 - k1, l1 + l2 - k2)
    eps_e, eps_c = d0 - d1 / L, d1 / L  # eps = eps_e e^{-Lt} + eps_c
    out: dict[str, np.ndarray] = {}

    def store(name: str, value, t, attained, scale, lhs: Callable[[np.ndarray], np.ndarray], lhs_lim, rhs, rhs_lim):
        tol = ROUNDING_FACTOR * _EPS * scale
        finite = np.isfinite(t)
        tf = np.where(finite, t, 0.0)
        out[f"margin_{name}"] = value
        out[f"worst_t_{name}"] = t
        out[f"value_{name}"] = np.where(finite, lhs(tf), lhs_lim)
        out[f"required_{name}"] = np.where(finite, rhs(tf), rhs_lim)
        req = out[f"required_{name}"]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[f"relative_margin_{name}"] = np.where(req != 0.0, value / np.abs(req), np.nan)
        holds, fails = value > tol, value < -tol
        confirmed = np.zeros(value.shape, dtype=bool)
        if confirm_band is not None:
            near = ~(np.abs(value) > confirm_band * scale)  # NaN-safe: an undecided float counts as near
            for j in np.flatnonzero(near):
                from ppmc_verify.theory.rigorous import prove_condition

                p = prove_condition(_PointModel(P, int(j)), name)
                holds[j], fails[j] = p.status is Status.HOLDS, p.status is Status.FAILS
                confirmed[j] = True
        out[f"holds_{name}"] = holds
        out[f"fails_{name}"] = fails
        out[f"confirmed_{name}"] = confirmed

    lhs17 = {}
    for i in (1, 2):
        p0, pinf, a = P[f"p0_{i}"], P[f"p_inf_{i}"], P[f"a_{i}"]
        A17, C17 = p0 * (l1 - a) * (l2 - a), l1 * l2 * pinf
        lhs17[i] = (A17, a, C17)
        res = _inf3(A17, a, -eps_e, L, C17 - eps_c)
        store(
            f"17_{i}", *res,
            lambda t, A=A17, a=a, C=C17: A * np.exp(-a * t) + C, C17,
            lambda t: eps_e * np.exp(-L * t) + eps_c, eps_c,
        )
        A28, C28 = p0 * (k1 - k2 * a + a * a), k1 * pinf
        res = _inf3(A28, a, -(1.0 + m) * eps_e, L, C28 - (1.0 + m) * eps_c)
        store(
            f"28_{i}", *res,
            lambda t, A=A28, a=a, C=C28: A * np.exp(-a * t) + C, C28,
            lambda t: (1.0 + m) * (eps_e * np.exp(-L * t) + eps_c), (1.0 + m) * eps_c,
        )
    (A1, a1, C1), (A2, a2, C2) = lhs17[1], lhs17[2]
    coefs = np.stack([A1, A2, -2.0 * eps_e], axis=1)
    rates = np.stack([a1, a2, L], axis=1)
    res = _inf_sum(coefs, rates, C1 + C2 - 2.0 * eps_c)
    store(
        "sigma", *res,
        lambda t: A1 * np.exp(-a1 * t) + A2 * np.exp(-a2 * t) + C1 + C2, C1 + C2,
        lambda t: 2.0 * (eps_e * np.exp(-L * t) + eps_c), 2.0 * eps_c,
    )
    out["m"] = m
    out["lambda_max_P_G"] = lam
    out["P_G"] = np.stack([np.stack([p11, p12], -1), np.stack([p12, p22], -1)], -2)
    out["theorem1"] = out["holds_17_1"] & out["holds_17_2"] & out["holds_sigma"]
    out["holds"] = out["theorem1"] & out["holds_28_1"] & out["holds_28_2"]
    return {k: (v.reshape(shape + v.shape[1:]) if k == "P_G" else v.reshape(shape)) for k, v in out.items()}


