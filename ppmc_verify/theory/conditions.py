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
  ``G^T P_G + P_G G = -I`` (float closed form; the validated path uses the exact rational P_G and
  encloses m; the tests cross-check both with python-control's :func:`control.lyap`).

The overall verdict combines (17), sigma-sum and (28) (and any rows appended
later, e.g. the LMI rows "(29)" of the certificate stage): it is the paper's
Theorem 1/2 hypotheses as stated, plus the exact feasibility condition.

:func:`check_conditions_batch` decides (17), sigma-sum and (28) for many gain
sets at once with numpy (closed forms for the 3-term conditions, a vectorised
bracketing for the 4-term sigma-sum); it agrees with :func:`check_conditions`.

Files: the root isolation and the decision are :mod:`ppmc_verify.theory.infimum`, the
batch path :mod:`ppmc_verify.theory.conditions_batch` (both importable from here); this
module builds the paper's conditions and their rows.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.errors import SolverError
from ppmc_verify.theory.cbar import barrier_values, value_ok, x0_in_C_bar
from ppmc_verify.theory.infimum import Infimum, raw_holds, decide, exp_roots, infimum, stationary_points
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import ExpSum, Model, build_model, linear_combination
from ppmc_verify.status import Status, combine, proof_word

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


def _state_text(x: Any) -> str:
    """A state vector to 6 digits, an entry below the round-off of the vector's scale as 0 (ė(0) = -4.5e-16 is sin's
    rounding, not data)."""
    vals = [float(v) for v in x]
    floor = 64 * 2.220446049250313e-16 * max((abs(v) for v in vals), default=0.0)
    return "(" + ", ".join("0" if abs(v) < floor else f"{v:.6g}" for v in vals) + ")"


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
        return proof_word(self.status)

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
    """[lo, hi] of m from the exact rational P_G (decimal strings rounded outward); ``m`` is the float value."""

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
    return raw_holds(infimum(s.lhs - s.rhs), s.strict)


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
    return raw_holds(infimum(s.lhs), strict=False)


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
        proof = proof_word((Status.HOLDS if q > 0 else Status.FAILS) if (q > 0) == (status is Status.HOLDS)
                           else Status.NOT_ESTABLISHED)
        rows.append(
            ConditionResult(
                equation="initial", i=i, name=f"{name} > 0",
                status=status, worst_t=0.0, value=v, required=0.0, margin=v, relative_margin=None, strict=True,
                in_verdict=False, detail=f"{name} = {v:.6g} at x(0) = {_state_text(model.x0)}; {note}",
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
    """m enclosed from the exact P_G; the float m must agree with it (a cross-check)."""
    from ppmc_verify.theory.rigorous import dec, m_enclosure

    lo, hi = m_enclosure(model)
    if not (float(lo) * (1 - 1e-9) - 1e-300 <= m <= float(hi) * (1 + 1e-9) + 1e-300):
        raise SolverError(f"m cross-check: the float P_G gives m = {m!r}, the exact P_G gives m in "
                          f"[{float(lo)!r}, {float(hi)!r}]")
    return dec(lo, "down") or "0", dec(hi, "up") or "0"


# --------------------------------------------------------------------------- vectorised path
# In ppmc_verify/theory/conditions_batch.py (the batch decision for sweeps); its names stay
# importable from here.
_BATCH_NAMES = frozenset({"BATCH_KEYS", "CONFIRM_BAND", "P_G_closed_form", "batch_params", "check_conditions_batch",
                          "_PointModel"})


def __getattr__(name: str) -> Any:
    if name in _BATCH_NAMES:
        from ppmc_verify.theory import conditions_batch

        return getattr(conditions_batch, name)
    raise AttributeError(f"module 'ppmc_verify.theory.conditions' has no attribute {name!r}")
