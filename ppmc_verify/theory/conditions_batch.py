"""The conditions stage's vectorised path: (17), sigma-sum and (28) for many gain sets at once.

The same decisions as :func:`ppmc_verify.theory.conditions.check_conditions` (the tests
compare them) for the sweeps: closed forms for the 3-term conditions, a vectorised
bracketing for the 4-term sigma-sum, and entries within :data:`CONFIRM_BAND` of the boundary
re-decided by the validated path of :mod:`ppmc_verify.theory.rigorous`.  A module of its own
so that conditions.py holds the one-gain-set decision and this file the batch one; both use
the one rounding rule (:data:`~ppmc_verify.theory.conditions.ROUNDING_FACTOR`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ppmc_verify.errors import InputError
from ppmc_verify.status import Status
from ppmc_verify.theory.infimum import MACHINE_EPS, ROUNDING_FACTOR
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import Model, Performance, build_model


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
        tol = ROUNDING_FACTOR * MACHINE_EPS * scale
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


