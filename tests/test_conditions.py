"""The conditions stage against independent references.

References used here, none of them the code under test:
* dense sampling of t (log-spaced plus linear grids, ~200k points);
* exponential sums built from known roots (a polynomial in x = e^{-t});
* hand formulas for (17), (28), eps (11), P_G (the three linear equations of the
  Lyapunov identity solved by hand) and the stationary point of a 3-term sum;
* scipy.linalg.solve_continuous_lyapunov and the defining identity G^T P + P G + I = 0;
* re-deciding with a parameter just beyond a reported limit value.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, assume, example, given, settings, strategies as st

from ppmc_verify.theory.conditions import (
    BATCH_KEYS,
    ConditionResult,
    ConditionsReport,
    P_G_closed_form,
    batch_params,
    check_conditions,
    check_conditions_batch,
    decide,
    exp_roots,
    infimum,
    initial_values,
    lyapunov_P_G,
    stationary_points,
)
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import ExpSum, Performance, build_model
from ppmc_verify.status import Status

PAPER = build_model(default_gainset())

# ~200k sample times: log-spaced from 1e-7 s to 1e4 s plus a linear grid on [0, 20] s, and 0.
T_GRID = np.unique(np.concatenate([[0.0], np.logspace(-7, 4, 150_000), np.linspace(0.0, 20.0, 50_000)]))


def _slack(f: ExpSum) -> float:
    # evaluation rounding of a sum of exponentials: a few ulps of the largest term
    return 1e-12 * max(1.0, float(np.sum(np.abs(f.coefs))))


# --------------------------------------------------------------------------- root isolation

@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.floats(0.02, 0.98), min_size=1, max_size=4, unique=True),
    st.lists(st.floats(1.05, 5.0), min_size=0, max_size=1),
    st.floats(0.2, 3.0),
)
def test_exp_roots_finds_known_roots(xs: list[float], outside: list[float], lead: float) -> None:
    # f(t) = lead * prod_k (x - x_k) with x = e^{-t}: a sum of exponentials with rates 0, 1, 2, ...
    # whose roots in t > 0 are exactly -ln x_k for x_k in (0, 1); x_k > 1 gives t < 0 (excluded).
    xs_sorted = sorted(xs)
    assume(all(b - a > 0.02 for a, b in zip(xs_sorted, xs_sorted[1:])))
    poly = np.poly(xs + outside) * lead  # highest power first
    deg = len(poly) - 1
    f = ExpSum(tuple((float(c), float(deg - j)) for j, c in enumerate(poly)))
    expected = sorted(-math.log(x) for x in xs)
    got = exp_roots(f)
    assert len(got) == len(expected)
    np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-9)


def test_exp_roots_merged_and_zero_terms() -> None:
    # equal rates merge, zero coefficients vanish: 2 e^{-t} - e^{-t} - 0.5 has its root at ln 2
    f = ExpSum(((2.0, 1.0), (-1.0, 1.0), (0.0, 7.0), (-0.5, 0.0)))
    assert exp_roots(f) == pytest.approx((math.log(2.0),))
    assert exp_roots(ExpSum(((3.0, 2.0),))) == ()
    assert exp_roots(ExpSum()) == ()


_coef = st.floats(-1e3, 1e3).filter(lambda c: abs(c) > 1e-3)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(_coef, st.floats(0.05, 60.0)), min_size=1, max_size=4), st.floats(-1e3, 1e3))
def test_infimum_against_dense_sampling(terms: list[tuple[float, float]], const: float) -> None:
    f = ExpSum(tuple(terms) + ((const, 0.0),))
    inf = infimum(f)
    samples = f(T_GRID)
    tol = _slack(f)
    # the infimum is below every sampled value ...
    assert inf.value <= samples.min() + tol
    if inf.attained:
        # ... and it is a value of f (attained at the reported t): so it is the infimum
        assert float(f(inf.t)) == pytest.approx(inf.value, rel=1e-12, abs=tol)
    else:
        # ... or the limit t -> inf, which f approaches from above
        assert math.isinf(inf.t)
        assert inf.value == pytest.approx(f.limit)
        assert np.all(samples >= inf.value - tol)
    # the decision never says "holds" where a sampled t fails
    for strict in (False, True):
        status, _ = decide(f, strict=strict)
        if status is Status.HOLDS:
            assert samples.min() >= -tol
        if status is Status.FAILS:
            assert samples.min() < 0 or (not inf.attained and inf.value < 0)


def _sign_changes(f: ExpSum) -> int:
    signs = [c > 0 for c, _ in f.terms]
    return sum(a != b for a, b in zip(signs, signs[1:]))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(-6.0, 10.0)).map(lambda sc: sc[0] * 10.0 ** sc[1]),
            st.floats(-2.0, 4.0).map(lambda e: 10.0**e),
        ),
        min_size=1,
        max_size=5,
    ),
    st.floats(-1e6, 1e6),
)
@example(terms=[(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0), (1.0, 0.1)], const=-1.792843735880906e-308)  # subnormal c0
def test_wide_range_sums_against_sampling_and_descartes(terms, const) -> None:
    # coefficients 1e-6 .. 1e10 and rates 1e-2 .. 1e4, as (17)/(28) produce for stiff gains
    f = ExpSum(tuple(terms) + ((const, 0.0),))
    # Descartes' rule for exponential sums: #roots in t > 0 <= #sign changes of the coefficients by rate
    assert len(exp_roots(f)) <= _sign_changes(f)
    assert len(stationary_points(f)) <= _sign_changes(f.derivative())
    inf = infimum(f)
    samples = f(T_GRID)
    assert inf.value <= samples.min() + _slack(f)
    if inf.attained:
        assert float(f(inf.t)) == pytest.approx(inf.value, rel=1e-12, abs=_slack(f))


# --------------------------------------------------------------------------- random gain sets

_gains = st.fixed_dictionaries(
    {
        "k1": st.floats(1.0, 1e5),
        "k2": st.floats(1.0, 1e3),
        "l1": st.floats(0.5, 3e3),
        "l2": st.floats(0.5, 300.0),
        "L": st.floats(0.5, 5e3),
        "delta0": st.floats(-4.0, 4.0).map(lambda e: 10.0**e),
        "delta1": st.floats(-4.0, 4.5).map(lambda e: 10.0**e),
        "p0_1": st.floats(0.05, 10.0),
        "frac_1": st.floats(0.01, 0.95),
        "a_1": st.floats(0.1, 100.0),
        "p0_2": st.floats(0.05, 10.0),
        "frac_2": st.floats(0.01, 0.95),
        "a_2": st.floats(0.1, 100.0),
    }
)


def _model(g: dict[str, float]):
    return dataclasses.replace(
        PAPER,
        k1=g["k1"], k2=g["k2"], l1=g["l1"], l2=g["l2"], L=g["L"], delta0=g["delta0"], delta1=g["delta1"],
        p1=Performance(g["p0_1"], g["frac_1"] * g["p0_1"], g["a_1"]),
        p2=Performance(g["p0_2"], g["frac_2"] * g["p0_2"], g["a_2"]),
    )


def _hand_sides(model, row: ConditionResult, m: float) -> tuple[np.ndarray, np.ndarray]:
    """lhs and rhs of the row's inequality on T_GRID from the paper's formulas, written out."""
    t = T_GRID
    eps = (model.delta0 - model.delta1 / model.L) * np.exp(-model.L * t) + model.delta1 / model.L  # (11)

    def p(i: int, order: int) -> np.ndarray:
        perf = model.performance(i)
        base = perf.p0 * (-perf.a) ** order * np.exp(-perf.a * t)
        return base + (perf.p_inf if order == 0 else 0.0)

    def lhs17(i: int) -> np.ndarray:
        return model.l1 * model.l2 * p(i, 0) + (model.l1 + model.l2) * p(i, 1) + p(i, 2)

    if row.equation == "(17)":
        return lhs17(row.i), eps
    if row.equation == "sigma-sum":
        return lhs17(1) + lhs17(2), 2 * eps
    assert row.equation == "(28)"
    return model.k1 * p(row.i, 0) + model.k2 * p(row.i, 1) + p(row.i, 2), (1 + m) * eps


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_gains)
def test_condition_verdicts_against_dense_sampling(g: dict[str, float]) -> None:
    model = _model(g)
    rep = check_conditions(model, fixes=False)
    for row in rep.rows:
        if row.equation == "initial":
            continue
        lhs, rhs = _hand_sides(model, row, rep.m)
        diff = lhs - rhs
        tol = 1e-11 * max(1.0, float(np.max(np.abs(lhs))), float(np.max(np.abs(rhs))))
        assert row.margin <= diff.min() + tol, row
        if row.status is Status.HOLDS:
            assert diff.min() >= -tol, row
        elif row.status is Status.FAILS:
            if math.isinf(row.worst_t):
                assert row.margin < 0 and diff[-1] < tol
            else:
                # the witness: lhs - rhs < 0 at the reported worst t
                assert row.value - row.required < 0
        if not math.isinf(row.worst_t):
            assert row.value - row.required == pytest.approx(row.margin, rel=1e-9, abs=tol)


# --------------------------------------------------------------------------- hand computations


def _lambda_max_hand(l1: float, l2: float) -> float:
    # G = [[0, 1], [-a, -b]], a = l1 l2, b = l1 + l2; P = [[p, q], [q, r]].
    # G^T P + P G = -I gives: (1,1) -2 a q = -1; (2,2) 2 q - 2 b r = -1; (1,2) p - b q - a r = 0.
    a, b = l1 * l2, l1 + l2
    q = 1 / (2 * a)
    r = (q + 0.5) / b
    p = b * q + a * r
    return (p + r) / 2 + math.sqrt(((p - r) / 2) ** 2 + q * q)


def test_paper_gain_set_by_hand() -> None:
    rep = check_conditions(default_gainset())
    k1, k2, l1, l2, L, d0, d1 = 1600.0, 80.0, 2000.0, 50.0, 1200.0, 8000.0, 12000.0
    # (17), i = 1: lhs = p0 (l1 - a)(l2 - a) e^{-6t} + l1 l2 p_inf = 2 pi 1994 44 e^{-6t} + 1e4,
    # eps = 7990 e^{-1200 t} + 10.  lhs - eps rises from t = 0 (its slope there is
    # -6 * 551 262 + 1200 * 7990 > 0), peaks once and decreases to 1e4 - 10: the infimum is that
    # limit, not attained.
    for i in (1, 2):
        r17 = rep.row("(17)", i)
        assert r17.status is Status.HOLDS and math.isinf(r17.worst_t)
        assert r17.value == pytest.approx(l1 * l2 * 0.1) and r17.required == pytest.approx(d1 / L)
        assert r17.margin == pytest.approx(l1 * l2 * 0.1 - d1 / L)
    assert rep.row("sigma-sum").margin == pytest.approx(2 * (l1 * l2 * 0.1 - d1 / L))
    # Theorem 2: m = 4 lambda_max(P_G) |E_1|
    lam = _lambda_max_hand(l1, l2)
    m = 4 * lam * math.hypot(l1 * l2 - k1, l1 + l2 - k2)
    assert rep.lambda_max_P_G == pytest.approx(lam, rel=1e-10)
    assert rep.m == pytest.approx(m, rel=1e-10)
    assert m > 9e6  # the reason (28) fails
    # kappa(P_G) from the hand entries: lambda_min = trace - lambda_max
    a_, b_ = l1 * l2, l1 + l2
    q_, r_ = 1 / (2 * a_), (1 / (2 * a_) + 0.5) / b_
    p_ = b_ * q_ + a_ * r_
    assert rep.kappa_P_G == pytest.approx(lam / (p_ + r_ - lam), rel=1e-8)
    assert rep.m_level_set == pytest.approx(m * math.sqrt(lam / (p_ + r_ - lam)), rel=1e-8)
    # (28), i = 1 at t = 0: k1 p(0) + k2 p'(0) + p''(0) vs (1 + m) eps(0) = (1 + m) delta0.
    # (1 + m)(delta0 - delta1/L) e^{-1200 t} dominates: lhs - rhs increases from t = 0 and its
    # limit k1 p_inf - (1 + m) delta1 / L ~ -9.6e7 is far above the value at 0 (~ -7.7e10).
    for i, p0 in ((1, 2 * math.pi), (2, 0.4 * math.pi)):
        a, pinf = 6.0, 0.1
        lhs0 = k1 * (p0 + pinf) - k2 * a * p0 + a * a * p0
        r28 = rep.row("(28)", i)
        assert r28.status is Status.FAILS and r28.worst_t == 0.0
        assert r28.value == pytest.approx(lhs0, rel=1e-12)
        assert r28.required == pytest.approx((1 + m) * d0, rel=1e-10)
        assert r28.margin == pytest.approx(lhs0 - (1 + m) * d0, rel=1e-10)
        # lhs(0) < delta0: no m >= 0 makes (28) hold, so there is no m_max
        assert lhs0 < d0 and r28.fix is not None and r28.fix["m_max"] is None
        # and the largest common disturbance scale is the ratio at t = 0 (the binding point)
        assert r28.fix["disturbance_scale_max"] == pytest.approx(lhs0 / ((1 + m) * d0), rel=1e-9)
    assert rep.status is Status.FAILS and rep.verdict == "fails"
    assert rep.x0_in_C_bar
    th = rep.theorems()
    assert th["theorem1 (17)"] == "holds" and th["theorem1 exact (sigma-sum)"] == "holds"
    assert th["theorem2 (28)"] == "fails" and "theorem2 (29)" not in th


def test_stationary_point_by_hand() -> None:
    # (17), i = 1 with l1 = 100, l2 = 2, p1 = e^{-2.1 t} + 0.5, L = 10, delta0 = 1, delta1 = 100:
    #   lhs = p0 (l1 - a)(l2 - a) e^{-a t} + l1 l2 p_inf = -9.79 e^{-2.1 t} + 100
    #   eps = (1 - 10) e^{-10 t} + 10
    #   g = lhs - eps = -9.79 e^{-2.1 t} + 9 e^{-10 t} + 90,
    #   g' = 0  <=>  2.1 * 9.79 e^{-2.1 t} = 90 e^{-10 t}  <=>  t* = ln(90 / 20.559) / 7.9.
    model = dataclasses.replace(
        PAPER, l1=100.0, l2=2.0, L=10.0, delta0=1.0, delta1=100.0,
        p1=Performance(1.0, 0.5, 2.1), p2=Performance(1.0, 0.5, 2.1),
    )
    alpha = 1.0 * (100 - 2.1) * (2 - 2.1)
    t_star = math.log(90.0 / (2.1 * -alpha)) / (10 - 2.1)
    g = lambda t: alpha * math.exp(-2.1 * t) + 9 * math.exp(-10 * t) + 90  # noqa: E731
    assert g(t_star) < min(g(0.0), 90.0)  # an interior minimum (84.78 < 89.21, 90)
    row = check_conditions(model).row("(17)", 1)
    assert row.status is Status.HOLDS
    assert row.worst_t == pytest.approx(t_star, rel=1e-12)
    assert row.margin == pytest.approx(g(t_star), rel=1e-13)
    assert row.value == pytest.approx(alpha * math.exp(-2.1 * t_star) + 100, rel=1e-13)
    assert row.required == pytest.approx(-9 * math.exp(-10 * t_star) + 10, rel=1e-13)
    assert row.relative_margin == pytest.approx(row.margin / row.required)


def test_merged_rates_a_equals_L() -> None:
    # a = L = 3 merges the e^{-a t} and e^{-L t} terms.  l1 = 7, l2 = 2, p = e^{-3t} + 0.5:
    #   lhs = (7 - 3)(2 - 3) e^{-3t} + 14 * 0.5 = -4 e^{-3t} + 7
    #   eps = (delta0 - 6/3) e^{-3t} + 2 with delta0 = 1, delta1 = 6
    #   g = -4 e^{-3t} + e^{-3t} + 5 = -3 e^{-3t} + 5: increasing, worst t = 0, margin 2.
    model = dataclasses.replace(
        PAPER, l1=7.0, l2=2.0, L=3.0, delta0=1.0, delta1=6.0,
        p1=Performance(1.0, 0.5, 3.0), p2=Performance(1.0, 0.5, 3.0),
    )
    row = check_conditions(model, fixes=False).row("(17)", 1)
    assert row.worst_t == 0.0 and row.status is Status.HOLDS
    assert row.margin == pytest.approx(2.0)
    # delta0 = 3: g = -5 e^{-3t} + 5, margin exactly 0 at t = 0: the float decision cannot tell (within
    # rounding), the validated one proves ">= 0" (g(0) = 0 exactly, g increasing) with the enclosure [0, 0]
    model0 = dataclasses.replace(model, delta0=3.0)
    row0 = check_conditions(model0, fixes=False).row("(17)", 1)
    assert row0.worst_t == 0.0 and abs(row0.margin) < 1e-12
    assert decide(model0.sigma1, strict=False)[0] is Status.NOT_ESTABLISHED
    assert row0.status is Status.HOLDS and row0.proof == "proved" and row0.infimum_enclosure == ("0", "0")
    out = check_conditions_batch(batch_params([model, model0]), confirm_band=None)  # the float path alone
    assert out["margin_17_1"] == pytest.approx([2.0, 0.0], abs=1e-12)
    assert list(out["holds_17_1"]) == [True, False] and list(out["fails_17_1"]) == [False, False]
    # with the confirmation (default), the entry inside the safety band gets the validated answer
    out = check_conditions_batch(batch_params([model, model0]))
    assert list(out["confirmed_17_1"]) == [False, True]
    assert list(out["holds_17_1"]) == [True, True] and list(out["fails_17_1"]) == [False, False]


def test_strict_limit_not_attained() -> None:
    # f(t) = e^{-t}: inf 0 approached as t -> inf, never attained, so f > 0 holds in exact terms
    inf = infimum(ExpSum(((1.0, 1.0),)))
    assert inf.value == 0.0 and math.isinf(inf.t) and not inf.attained
    # f(t) = (e^{-t} - 1)^2 = e^{-2t} - 2 e^{-t} + 1 has inf 0 attained only at t = 0: >= holds, > does not
    f = ExpSum(((1.0, 2.0), (-2.0, 1.0), (1.0, 0.0)))
    inf = infimum(f)
    assert inf.t == 0.0 and inf.attained and inf.value == 0.0
    from ppmc_verify.theory.infimum import raw_holds  # the exact (unguarded) decision used by the bisections

    assert raw_holds(inf, strict=False) and not raw_holds(inf, strict=True)
    assert raw_holds(infimum(ExpSum(((1.0, 1.0),))), strict=True)
    # the guarded public decision does not pretend to resolve an exact 0 in floating point
    assert decide(f, strict=True)[0] is Status.NOT_ESTABLISHED


# --------------------------------------------------------------------------- Lyapunov, m


@settings(max_examples=50, deadline=None)
@given(st.floats(0.1, 5e3), st.floats(0.1, 5e3))
def test_lyap_against_scipy_and_identity(l1: float, l2: float) -> None:
    G = np.array([[0.0, 1.0], [-l1 * l2, -(l1 + l2)]])
    P = lyapunov_P_G(l1, l2)
    # scipy solves A X + X A^H = Q: with A = G^T and Q = -I this is G^T X + X G = -I
    P_scipy = scipy.linalg.solve_continuous_lyapunov(G.T, -np.eye(2))
    np.testing.assert_allclose(P, P_scipy, rtol=1e-7, atol=1e-12 * np.max(np.abs(P)))
    residual = G.T @ P + P @ G + np.eye(2)
    assert np.max(np.abs(residual)) <= 1e-9 * max(1.0, np.max(np.abs(G)) * np.max(np.abs(P)))
    assert np.all(np.linalg.eigvalsh(P) > 0)
    p11, p12, p22 = P_G_closed_form(l1, l2)
    np.testing.assert_allclose([[p11, p12], [p12, p22]], P, rtol=1e-7, atol=1e-12 * np.max(np.abs(P)))
    assert max(np.linalg.eigvalsh(P)) == pytest.approx(_lambda_max_hand(l1, l2), rel=1e-7)


def test_degenerate_remark_1() -> None:
    model = dataclasses.replace(PAPER, k1=PAPER.l1 * PAPER.l2, k2=PAPER.l1 + PAPER.l2)
    rep = check_conditions(model, fixes=False)
    assert rep.degenerate and rep.m == 0.0
    assert any("Remark 1" in note for note in rep.interpretation)


# --------------------------------------------------------------------------- limit values (fixes)


def _flip(model, key, name: str, value: float, m: float, factor: float) -> bool:
    """Decide the row with one parameter moved to value * factor."""
    if name == "disturbance_scale_max":
        mod = dataclasses.replace(model, delta0=model.delta0 * value * factor, delta1=model.delta1 * value * factor)
    elif name == "m_max":
        mod = model
    else:
        mod = dataclasses.replace(model, **{name.split("_")[0]: value * factor})
    rep = check_conditions(mod, fixes=False)
    if name == "m_max":
        # re-decide (28) with m replaced, from the hand formula of its two sides
        row = rep.row(*key)
        lhs, rhs = _hand_sides(model, row, value * factor)
        d = lhs - rhs
        return bool(d.min() > 0)
    return rep.row(*key).status is Status.HOLDS


@pytest.mark.parametrize(
    "changes",
    [
        {"delta1": 2e7},  # (17) fails in the tail: delta1 <= L l1 l2 p_inf and L >= delta1 / (l1 l2 p_inf)
        {"delta0": 8000.0 * 5e-8, "delta1": 12000.0 * 5e-8},  # (28) i = 2 fails at t = 0
        {"delta0": 8000.0 * 1e-9, "delta1": 12000.0 * 2e-6},  # (28) fails in the tail
    ],
)
def test_fix_values_flip_the_verdict(changes: dict[str, float]) -> None:
    model = dataclasses.replace(PAPER, **changes)
    rep = check_conditions(model)
    failing = [r for r in rep.rows if r.status is Status.FAILS]
    assert failing
    seen = 0
    for row in failing:
        key = (row.equation, row.i)
        for name, value in row.fix.items():
            if value is None:
                continue
            seen += 1
            below_holds = name != "L_min"
            assert _flip(model, key, name, value, rep.m, 1 - 1e-6) is below_holds, (key, name, value)
            assert _flip(model, key, name, value, rep.m, 1 + 1e-6) is (not below_holds), (key, name, value)
    assert seen >= 2


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_gains)
def test_fix_values_flip_on_random_gain_sets(g: dict[str, float]) -> None:
    model = _model(g)
    rep = check_conditions(model)
    for row in rep.rows:
        if row.status is not Status.FAILS or row.fix is None:
            continue
        for name, value in row.fix.items():
            if value is None or value == 0.0:
                continue
            below_holds = name != "L_min"
            key = (row.equation, row.i)
            assert _flip(model, key, name, value, rep.m, 1 - 1e-6) is below_holds, (key, name, value)
            assert _flip(model, key, name, value, rep.m, 1 + 1e-6) is (not below_holds), (key, name, value)


def test_fix_values_by_hand() -> None:
    # delta1 = 2e7 puts the (17) tail l1 l2 p_inf - delta1 / L below 0; the tail binds, so
    # delta1_max = L l1 l2 p_inf = 1.2e7 and L_min = delta1 / (l1 l2 p_inf) = 2000.
    rep = check_conditions(dataclasses.replace(PAPER, delta1=2e7))
    fix = rep.row("(17)", 1).fix
    assert fix["delta1_max"] == pytest.approx(1200 * 2000 * 50 * 0.1, rel=1e-10)
    assert fix["L_min"] == pytest.approx(2e7 / (2000 * 50 * 0.1), rel=1e-10)
    assert fix["delta0_max"] is None  # delta0 only acts near t = 0, the tail does not depend on it


# --------------------------------------------------------------------------- initial conditions, report


def test_initial_conditions_by_hand_and_outside_C_bar() -> None:
    # default: theta(0) = 0, theta_d(0) = 1.5 pi: x1(0) = -1.5 pi, x2(0) = 0 - theta_d'(0) = 0
    vals = initial_values(PAPER)
    p10, p20 = 2 * math.pi + 0.1, 0.4 * math.pi + 0.1
    x1 = -1.5 * math.pi
    assert vals["h1(0)"] == pytest.approx(x1 + p10)
    assert vals["h2(0)"] == pytest.approx(p20 - x1)
    assert vals["phi1(0)"] == pytest.approx(-6 * 2 * math.pi + 2000 * (x1 + p10), abs=1e-9)
    assert vals["psi1(0)"] == pytest.approx(-6 * 0.4 * math.pi + 2000 * (p20 - x1), abs=1e-9)
    base = check_conditions(PAPER, fixes=False)
    assert base.x0_in_C_bar
    # theta(0) = -3 rad: x1(0) = -3 - 1.5 pi < -p1(0), so h1(0) < 0: outside C-bar
    outside = check_conditions(default_gainset().with_updates(**{"initial.theta": -3.0}), fixes=False)
    assert not outside.x0_in_C_bar
    h1 = next(r for r in outside.rows if r.equation == "initial" and r.name.startswith("h1"))
    assert h1.status is Status.FAILS and not h1.in_verdict and "OUTSIDE C-bar" in h1.detail
    # the gain conditions do not change, and neither does the verdict (documented choice)
    assert outside.status is base.status
    assert any("outside C-bar" in n for n in outside.interpretation)


def test_json_contract_and_appended_rows() -> None:
    rep = check_conditions(PAPER, fixes=False)
    d = rep.to_dict()
    # the paper's (28) has a negative margin (the witness), so the conditions fail
    assert d["verdict"] == "fails" and any(r["equation"] == "(28)" and r["margin"] < 0 for r in d["conditions"])
    assert d["gainset"] == "paper-pmsm"
    assert d["m"] == rep.m and np.shape(d["P_G"]) == (2, 2)
    for row in d["conditions"]:
        assert {"equation", "i", "holds", "worst_t", "value", "required", "margin", "detail"} <= set(row)
        assert row["equation"] in ("(17)", "sigma-sum", "initial", "(28)")
    from ppmc_verify.cli._app import _jsonable

    json.dumps(_jsonable(d), allow_nan=False)  # inf worst t -> null
    lmi = ConditionResult(equation="(29)", status=Status.HOLDS, name="LMIs (29)", detail="certificate")
    rep2 = rep.with_rows([lmi])
    assert rep2.rows[-1] is lmi and rep2.status is rep.status
    bad = ConditionResult(equation="(29)", status=Status.NOT_ESTABLISHED, detail="solver")
    assert isinstance(rep2, ConditionsReport)
    assert rep.status is Status.FAILS and rep.with_rows([bad]).status is Status.FAILS  # a failure dominates
    holding = dataclasses.replace(rep, rows=tuple(r for r in rep.rows if r.status is Status.HOLDS))
    assert holding.with_rows([bad]).status is Status.NOT_ESTABLISHED  # an undecided row keeps 'holds' away


def test_gainset_and_model_give_the_same_report() -> None:
    assert check_conditions(default_gainset()) == check_conditions(PAPER)


# --------------------------------------------------------------------------- batch == scalar


def _random_params(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    lu = lambda lo, hi: 10.0 ** rng.uniform(np.log10(lo), np.log10(hi), n)  # noqa: E731
    p0_1, p0_2 = lu(0.05, 10), lu(0.05, 10)
    params = {
        "k1": lu(1, 1e5), "k2": lu(1, 1e3), "l1": lu(0.5, 3e3), "l2": lu(0.5, 300), "L": lu(0.5, 5e3),
        "delta0": lu(1e-4, 1e4), "delta1": lu(1e-4, 3e4),
        "p0_1": p0_1, "p_inf_1": p0_1 * rng.uniform(0.01, 0.95, n), "a_1": lu(0.1, 100),
        "p0_2": p0_2, "p_inf_2": p0_2 * rng.uniform(0.01, 0.95, n), "a_2": lu(0.1, 100),
    }
    # merged rates on purpose: a_1 = a_2 in a quarter, a_i = L in some
    q = n // 4
    params["a_2"][:q] = params["a_1"][:q]
    params["L"][q : q + q // 2] = params["a_1"][q : q + q // 2]
    params["L"][q + q // 2 : 2 * q] = params["a_2"][q + q // 2 : 2 * q]
    return params


def _models_from(params: dict[str, np.ndarray]):
    for j in range(len(params["k1"])):
        yield dataclasses.replace(
            PAPER,
            **{k: float(params[k][j]) for k in ("k1", "k2", "l1", "l2", "L", "delta0", "delta1")},
            p1=Performance(float(params["p0_1"][j]), float(params["p_inf_1"][j]), float(params["a_1"][j])),
            p2=Performance(float(params["p0_2"][j]), float(params["p_inf_2"][j]), float(params["a_2"][j])),
        )


def test_batch_equals_scalar() -> None:
    rng = np.random.default_rng(20261214)
    params = _random_params(rng, 400)
    out = check_conditions_batch(params)
    keys = {"17_1": ("(17)", 1), "17_2": ("(17)", 2), "sigma": ("sigma-sum", None), "28_1": ("(28)", 1), "28_2": ("(28)", 2)}
    counts = {"holds": 0, "fails": 0}
    for j, model in enumerate(_models_from(params)):
        rep = check_conditions(model, fixes=False)
        assert out["m"][j] == pytest.approx(rep.m, rel=1e-8)
        assert out["lambda_max_P_G"][j] == pytest.approx(rep.lambda_max_P_G, rel=1e-8)
        for name, key in keys.items():
            row = rep.row(*key)
            scale = max(1.0, abs(row.value), abs(row.required))
            assert out[f"margin_{name}"][j] == pytest.approx(row.margin, rel=1e-9, abs=1e-11 * scale), (j, name)
            assert out[f"value_{name}"][j] == pytest.approx(row.value, rel=1e-8, abs=1e-11 * scale), (j, name)
            assert out[f"required_{name}"][j] == pytest.approx(row.required, rel=1e-8, abs=1e-11 * scale), (j, name)
            tb, ts = out[f"worst_t_{name}"][j], row.worst_t
            if math.isinf(ts) or math.isinf(tb):
                assert math.isinf(ts) and math.isinf(tb), (j, name, tb, ts)
            else:
                assert tb == pytest.approx(ts, rel=1e-6, abs=1e-9), (j, name)
            assert bool(out[f"holds_{name}"][j]) == (row.status is Status.HOLDS), (j, name)
            assert bool(out[f"fails_{name}"][j]) == (row.status is Status.FAILS), (j, name)
            counts["holds" if row.holds else "fails"] += 1
        assert bool(out["holds"][j]) == (rep.status is Status.HOLDS)
    # the random family exercises both verdicts
    assert counts["holds"] > 100 and counts["fails"] > 100


def test_batch_params_and_broadcasting() -> None:
    params = batch_params([default_gainset(), PAPER])
    assert set(params) == set(BATCH_KEYS)
    out = check_conditions_batch(params)
    rep = check_conditions(PAPER, fixes=False)
    assert out["margin_28_1"] == pytest.approx([rep.row("(28)", 1).margin] * 2)
    # scalars broadcast against an array of k1
    scal = {k: v[0] for k, v in params.items()}
    scal["k1"] = np.array([800.0, 1600.0, 3200.0])
    out3 = check_conditions_batch(scal)
    assert out3["margin_17_1"].shape == (3,) and out3["P_G"].shape == (3, 2, 2)
    assert out3["m"][1] == pytest.approx(rep.m)
    with pytest.raises(KeyError):
        check_conditions_batch({"k1": 1.0})
    assert out3["relative_margin_17_1"][1] == pytest.approx(rep.row("(17)", 1).relative_margin)


@pytest.mark.parametrize(
    "key,value,needle",
    [("L", 0.0, "L[1] = 0.0"), ("k1", np.nan, "k1[1] = nan"), ("delta1", -1.0, "delta1[1] = -1.0"), ("p_inf_2", 5.0, "p0_2[1]")],
)
def test_batch_rejects_out_of_domain(key: str, value: float, needle: str) -> None:
    from ppmc_verify.errors import InputError

    params = batch_params([PAPER, PAPER])
    params[key] = params[key].copy()
    params[key][1] = value
    with pytest.raises(InputError, match=re.escape(needle)):
        check_conditions_batch(params)
