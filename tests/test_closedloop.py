"""The numeric closed loop against independent references.

The reference QP is (21) with alpha_i, beta_i typed from the paper's (16) and v from (22)
(not from the derivation), solved by a generic QP solver (cvxpy + Clarabel).  A batch of
states is one block-separable QP (one variable per state), so 10^4 states cost one solve.
"""

from __future__ import annotations

import json

import cvxpy as cp
import numpy as np
import pytest

from ppmc_verify import build_model, default_gainset
from ppmc_verify.theory.closedloop import closed_loop
from ppmc_verify.theory.pwa import pwa_from_dict

RNG_SEED = 20261214


# -- independent reference -------------------------------------------------------------------


def paper_qp_data(model, t, x1, x2, f, d_hat):
    """alpha_i, beta_i of (16) and v of (22), typed from the paper (independent of derivation.py)."""
    p1, dp1, ddp1 = model.p1.p(t), model.p1.dp(t), model.p1.ddp(t)
    p2, dp2, ddp2 = model.p2.p(t), model.p2.dp(t), model.p2.ddp(t)
    eps = model.eps(t)
    l1, l2, k1, k2, b = model.l1, model.l2, model.k1, model.k2, model.b
    h1, h1d = x1 + p1, x2 + dp1
    h2, h2d = p2 - x1, dp2 - x2
    alpha1 = f + (l1 + l2) * h1d + l1 * l2 * h1 + ddp1 + d_hat - eps
    alpha2 = -f + (l1 + l2) * h2d + l1 * l2 * h2 + ddp2 - d_hat - eps
    v = -(k1 * x1 + k2 * x2 + f + d_hat) / b
    return alpha1, b, alpha2, -b, v


def solve_batch_qp(alpha1, beta1, alpha2, beta2, v, u_bound=None):
    """min sum_k (u_k - v_k)^2 / (2 s_k^2) s.t. C1, C2 (and |u| <= u_bound) per k: one OSQP solve.

    A generic QP solver on the QP (21) typed from the paper.  Each block is scaled by
    s_k = max(1, |v_k|) (a positive weight does not move a block's argmin) so that tolerances
    are relative.  OSQP's solution polishing (an equality-constrained KKT solve on the active
    set it identified) gives full accuracy; an interior-point solution is only accurate to
    about sqrt(tolerance) next to a switching surface.  Polishing must succeed.
    Returns u, the normalised duals y1, y2, the status and s.
    """
    n = v.size
    s = np.maximum(1.0, np.abs(v))
    w = cp.Variable(n)  # u = v + s w
    c1 = alpha1 / (beta1 * s) + v / s + w >= 0  # (alpha1 + beta1 u)/(beta1 s) >= 0, beta1 > 0
    c2 = -(alpha2 / (beta2 * s) + v / s) - w >= 0  # (alpha2 + beta2 u)/(-beta2 s) >= 0, beta2 < 0
    cons = [c1, c2]
    if u_bound is not None:
        cons += [w >= (-u_bound - v) / s, w <= (u_bound - v) / s]
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(w)), cons)
    prob.solve(solver=cp.OSQP, eps_abs=1e-12, eps_rel=1e-12, polishing=True, max_iter=200_000)
    if prob.status != cp.OPTIMAL:
        return None, None, None, prob.status, s
    u = v + s * w.value
    if prob.solver_stats.extra_stats.info.status_polish != 1:
        # OSQP skips polishing when it detects no active constraint; accept only if none is near-active
        ww = w.value
        slack = [alpha1 / (beta1 * s) + v / s + ww, -(alpha2 / (beta2 * s) + v / s) - ww]
        if u_bound is not None:
            slack += [ww - (-u_bound - v) / s, (u_bound - v) / s - ww]
        if min(float(r.min()) for r in slack) < 1e-6:
            return None, None, None, "polish failed", s
    return u, np.asarray(c1.dual_value), np.asarray(c2.dual_value), prob.status, s


def random_gainset(rng):
    """A random valid gain set (gains over decades, performance functions, disturbance bounds)."""
    gs = default_gainset()
    pinf1, pinf2 = rng.uniform(0.02, 0.5, 2)
    ch = {
        "controller.k1": float(10 ** rng.uniform(2, 5.5)),
        "controller.k2": float(10 ** rng.uniform(1, 3.5)),
        "controller.l1": float(10 ** rng.uniform(1, 3.5)),
        "controller.l2": float(10 ** rng.uniform(1, 3.5)),
        "controller.L": float(10 ** rng.uniform(2, 4)),
        "performance.p1": {"p0": float(pinf1 * rng.uniform(1.5, 60)), "p_inf": float(pinf1), "a": float(rng.uniform(0.5, 20))},
        "performance.p2": {"p0": float(pinf2 * rng.uniform(1.5, 60)), "p_inf": float(pinf2), "a": float(rng.uniform(0.5, 20))},
        "disturbance.delta0": float(10 ** rng.uniform(0, 3)),
        "disturbance.delta1": float(10 ** rng.uniform(0, 3)),
    }
    return gs.with_updates(**ch)


def sample_states(cl, rng, n):
    """Random (t, x, f, d_hat), a third of them on the switching surfaces and next to them."""
    m = cl.model
    t = rng.uniform(0, 2.0, n)
    scale = max(m.p1.p0, m.p2.p0)
    x1 = rng.normal(0, 2 * scale, n)
    x2 = rng.normal(0, 2 * scale * max(m.p1.a, m.p2.a, 1.0), n)
    f = rng.normal(0, 1e3, n)
    d_hat = rng.normal(0, m.delta0, n)
    # surfaces: E_i^T x + sigma_i = 0 solved for x1 (or x2) -- then nudged by a relative offset
    k = n // 3
    idx = rng.choice(n, k, replace=False)
    which = rng.integers(1, 3, k)
    E = np.where(which[:, None] == 1, cl.E1, cl.E2)
    sig = np.where(which == 1, cl.sigma(1)(t[idx]), cl.sigma(2)(t[idx]))
    j = 0 if abs(cl.E1[0]) > 0 else 1
    other = 1 - j
    xs = np.stack([x1[idx], x2[idx]], axis=1)
    xs[:, j] = -(sig + E[:, other] * xs[:, other]) / E[:, j]
    nudge = rng.choice([0.0, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3], k)
    xs[:, j] *= 1 + nudge
    x1[idx], x2[idx] = xs[:, 0], xs[:, 1]
    return t, x1, x2, f, d_hat


@pytest.fixture(scope="module")
def gainsets():
    rng = np.random.default_rng(RNG_SEED)
    return [default_gainset()] + [random_gainset(rng) for _ in range(5)]


def test_law_equals_generic_qp_solve(gainsets) -> None:
    """>= 10^4 states over 6 gain sets: u* equals Clarabel's QP solution; mode equals its active set."""
    rng = np.random.default_rng(RNG_SEED + 1)
    total = compared_modes = 0
    for gs in gainsets:
        cl = closed_loop(build_model(gs))
        t, x1, x2, f, d_hat = sample_states(cl, rng, 3000)
        a1, b1, a2, b2, v = paper_qp_data(cl.model, t, x1, x2, f, d_hat)
        ok = a1 + a2 >= 0  # feasibility of the reference QP (u_lo <= u_hi)
        out = cl.law(t, x1, x2, f, d_hat)
        np.testing.assert_array_equal(out.feasible, ok)
        u_ref, y1, y2, status, s = solve_batch_qp(a1[ok], b1, a2[ok], b2, v[ok])
        assert status == cp.OPTIMAL
        # 1e-6 relative (relative to max(1, |v|): u* can cross zero)
        assert np.all(np.abs(out.u[ok] - u_ref) <= 1e-6 * s)
        # the solver's active set: active where its dual is positive, inactive where its constraint is
        # slack (both normalised, O(1)); within 1e-9 of the surface both are ~0 and either mode is right
        r1 = (a1[ok] + b1 * u_ref) / (b1 * s)
        r2 = (a2[ok] + b2 * u_ref) / (-b2 * s)
        active1, active2 = y1 > 1e-9, y2 > 1e-9
        slack1, slack2 = r1 > 1e-9, r2 > 1e-9
        assert not np.any(active1 & slack1) and not np.any(active2 & slack2)
        assert not np.any(active1 & active2)
        clear = (active1 | slack1) & (active2 | slack2)
        ref_mode = np.where(active1, 1, np.where(active2, 2, 0))
        mode = out.mode[ok]
        np.testing.assert_array_equal(mode[clear], ref_mode[clear])
        amb = ~clear
        assert np.all((mode[amb] == 0) | (mode[amb] == np.where(slack1[amb], 2, 1)))
        assert amb.sum() < 0.15 * clear.size
        total += int(ok.sum())
        compared_modes += int(clear.sum())
    assert total >= 10_000
    assert compared_modes >= 9_000


def test_infeasible_flagged_and_fallback() -> None:
    """sigma1 + sigma2 < 0 (eps large at t = 0): flagged, the reference QP is infeasible, fallback as documented."""
    gs = default_gainset().with_updates(**{"disturbance.delta0": 2e6, "disturbance.delta1": 0.0})
    cl = closed_loop(build_model(gs))
    rng = np.random.default_rng(3)
    n = 40
    t = np.zeros(n)
    x1, x2, f, d_hat = rng.normal(0, 1, n), rng.normal(0, 10, n), rng.normal(0, 100, n), rng.normal(0, 100, n)
    out = cl.law(t, x1, x2, f, d_hat)
    assert not out.feasible.any()
    for k in range(5):  # the generic solver agrees that each one is infeasible
        a1, b1, a2, b2, v = paper_qp_data(cl.model, t[k : k + 1], x1[k : k + 1], x2[k : k + 1], f[k : k + 1], d_hat[k : k + 1])
        uu = cp.Variable()
        prob = cp.Problem(cp.Minimize(cp.square(uu - v[0])), [a1[0] + b1 * uu >= 0, a2[0] + b2 * uu >= 0])
        prob.solve(solver=cp.CLARABEL)
        assert prob.status == cp.INFEASIBLE
    # midpoint minimises the larger violation max(b(u_lo - u), b(u - u_hi)); compare with a dense scan
    a1, b1, a2, b2, v = paper_qp_data(cl.model, t, x1, x2, f, d_hat)
    for k in range(3):
        lo, hi = sorted((-a1[k] / b1, a2[k] / b1))
        grid = np.linspace(lo - 10, hi + 10, 200001)
        viol = np.maximum(-(a1[k] + b1 * grid), -(a2[k] + b2 * grid))
        assert abs(out.u[k] - grid[np.argmin(viol)]) < 2 * (grid[1] - grid[0])
    assert np.all(out.mode == 0)
    np.testing.assert_allclose(cl.law(t, x1, x2, f, d_hat, fallback="baseline").u, v)
    o1 = cl.law(t, x1, x2, f, d_hat, fallback="c1")
    np.testing.assert_allclose(a1 + b1 * o1.u, 0, atol=1e-6 * np.abs(a1).max())
    assert np.all(o1.mode == 1)
    o2 = cl.law(t, x1, x2, f, d_hat, fallback="c2")
    np.testing.assert_allclose(a2 + b2 * o2.u, 0, atol=1e-6 * np.abs(a2).max())
    assert np.all(o2.mode == 2)


def test_law_with_current_bound_equals_generic_qp() -> None:
    """u_bound adds -i_max <= u <= i_max; compare with Clarabel, infeasible points flagged."""
    cl = closed_loop(build_model(default_gainset()))
    rng = np.random.default_rng(7)
    n = 4000
    t = rng.uniform(0, 2, n)
    x1, x2 = rng.normal(0, 0.5, n), rng.normal(0, 20, n)
    f, d_hat = rng.normal(0, 2e4, n), rng.normal(0, 8e3, n)
    ub = 10.0
    out = cl.law(t, x1, x2, f, d_hat, u_bound=ub)
    a1, b1, a2, b2, v = paper_qp_data(cl.model, t, x1, x2, f, d_hat)
    ok = (a1 + a2 >= 0) & (-a1 / b1 <= ub) & (a2 / b1 >= -ub)
    np.testing.assert_array_equal(out.feasible, ok)
    assert 0 < ok.sum() < n  # both cases occur
    u_ref, _, _, status, s = solve_batch_qp(a1[ok], b1, a2[ok], b2, v[ok], u_bound=ub)
    assert status == cp.OPTIMAL
    assert np.all(np.abs(out.u[ok] - u_ref) <= 1e-6 * s)
    assert np.all(np.abs(out.u) <= ub)  # the bound always wins, also in the fallback
    assert np.all(out.bound_active[ok][np.abs(u_ref) < ub * (1 - 1e-6)] == 0)


def test_pwa_round_trip_and_structure() -> None:
    cl = closed_loop(build_model(default_gainset()))
    for variant in ("literal", "restricted"):
        p = cl.pwa(variant)
        q = pwa_from_dict(json.loads(p.to_json()))
        for mp, mq in zip(p.modes, q.modes):
            for key in ("A", "F", "E"):
                np.testing.assert_array_equal(getattr(mp, key), getattr(mq, key))
            assert (mp.S is None) == (mq.S is None) and mp.name == mq.name
            assert mp.contains_origin == mq.contains_origin
            if mp.S is not None:
                np.testing.assert_array_equal(mp.S, mq.S)
        assert q.to_dict() == p.to_dict()
        assert [b.modes for b in q.boundaries] == [(0, 1), (0, 2)]
        assert (p.modes[0].S is None) == (variant == "literal")
        # continuity on each boundary: (F_0 - F_i) xbar = 0 whenever h^T xbar = 0
        for bd in p.boundaries:
            i, j = bd.modes
            dF = p.modes[i].F - p.modes[j].F
            null = np.linalg.svd(bd.h[None, :])[2][1:].T  # basis of {h^T xbar = 0}
            assert np.abs(dF @ null).max() <= 1e-9 * np.abs(dF).max()


def test_pwa_dynamics_reproduce_error_model(gainsets) -> None:
    """xbar' = M_j xbar + delta_j (from the exported PWA) equals (5) with u* substituted; third row = -/+ sigma_i'."""
    rng = np.random.default_rng(11)
    for gs in gainsets[:3]:
        cl = closed_loop(build_model(gs))
        p = pwa_from_dict(json.loads(cl.pwa("literal").to_json()))
        t, x1, x2, f, d_hat = sample_states(cl, rng, 3000)
        out = cl.law(t, x1, x2, f, d_hat)
        keep = out.feasible
        t, x1, x2, f, d_hat = (a[keep] for a in (t, x1, x2, f, d_hat))
        mode = out.mode[keep]
        u = out.u[keep]
        d = d_hat + rng.normal(0, cl.model.delta0, t.size)
        m = cl.model
        xdot_direct = np.stack([x2, f + m.b * u + d], axis=-1)  # (5)
        h = 1e-6
        for j in (0, 1, 2):
            sel = mode == j
            assert sel.sum() > 50, f"mode {j} barely sampled"
            xb = cl.xbar(j, t[sel], x1[sel], x2[sel])
            xbdot = xb @ p.modes[j].A.T + cl.delta(j, t[sel], (d - d_hat)[sel])
            scale = np.maximum(1.0, np.abs(xdot_direct[sel]).max(axis=1, keepdims=True))
            assert np.all(np.abs(xbdot[:, :2] - xdot_direct[sel]) <= 1e-9 * scale * (1 + np.abs(xb).max()))
            # third coordinate: d/dt of 0, -sigma1(t), sigma2(t), by central differences
            third = {0: lambda s: 0 * s, 1: lambda s: -m.sigma(1)(s), 2: lambda s: m.sigma(2)(s)}[j]
            fd = (third(t[sel] + h) - third(t[sel] - h)) / (2 * h)
            np.testing.assert_allclose(xbdot[:, 2], fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))
            # V's F-rows: first row of F_j xbar_j is b u* + f + d_hat (continuity of V <=> continuity of u*)
            Fx = xb @ p.modes[j].F.T
            np.testing.assert_allclose(Fx[:, 0], m.b * u[sel] + f[sel] + d_hat[sel], rtol=1e-9, atol=1e-7 * m.b)
            if j:
                # region rows E_bar_j xbar_j >= 0 where sigma_j >= 0; boundary h_j^T xbar_j = s_j
                sig_ok = m.sigma(j)(t[sel]) >= 0
                Ex = xb @ p.modes[j].E.T
                assert np.all(Ex[sig_ok] >= -1e-9 * np.abs(xb[sig_ok]).max())
                s_j = (out.s1 if j == 1 else out.s2)[keep][sel]
                np.testing.assert_allclose(xb @ p.boundaries[j - 1].h, s_j, rtol=1e-9, atol=1e-9 * np.abs(s_j).max())


def test_nondegenerate_default_and_degenerate_gains() -> None:
    cl = closed_loop(build_model(default_gainset()))
    assert not cl.degenerate and cl.degenerate_description is None
    gs = default_gainset()
    l1, l2 = gs.controller.l1, gs.controller.l2
    one = closed_loop(build_model(gs.with_updates(**{"controller.k1": l1 * l2})))
    assert one.degenerate and "k1 = l1 l2" in one.degenerate_description
    assert one.E1[0] == 0 and one.E1[1] != 0
    two = closed_loop(build_model(gs.with_updates(**{"controller.k2": l1 + l2})))
    assert two.degenerate and "k2 = l1 + l2" in two.degenerate_description and two.E1[1] == 0
    both = closed_loop(build_model(gs.with_updates(**{"controller.k1": l1 * l2, "controller.k2": l1 + l2})))
    assert both.degenerate and "time alone" in both.degenerate_description
    np.testing.assert_array_equal(both.E1, 0)
    np.testing.assert_array_equal(both.A, both.G)
    # E = 0: the mode depends on t only; still equal to the generic QP
    rng = np.random.default_rng(5)
    for cl_d in (one, two, both):
        n = 2000
        t = np.repeat(rng.uniform(0, 2, 20), n // 20)
        x1, x2 = rng.normal(0, 3, n), rng.normal(0, 50, n)
        f, d_hat = rng.normal(0, 1e3, n), rng.normal(0, 1e3, n)
        out = cl_d.law(t, x1, x2, f, d_hat)
        a1, b1, a2, b2, v = paper_qp_data(cl_d.model, t, x1, x2, f, d_hat)
        ok = out.feasible
        u_ref, _, _, status, s = solve_batch_qp(a1[ok], b1, a2[ok], b2, v[ok])
        assert status == cp.OPTIMAL
        assert np.all(np.abs(out.u[ok] - u_ref) <= 1e-6 * s)
        if cl_d is both:
            assert np.all(out.mode.reshape(20, -1) == out.mode.reshape(20, -1)[:, :1])


def test_bad_arguments_raise_input_errors() -> None:
    from ppmc_verify.errors import InputError

    cl = closed_loop(build_model(default_gainset()))
    with pytest.raises(InputError, match="variant"):
        cl.pwa("nonsense")
    with pytest.raises(InputError, match="fallback"):
        cl.law(0.0, 0.0, 0.0, 0.0, 0.0, fallback="nonsense")
    with pytest.raises(InputError, match="u_bound"):
        cl.law(0.0, 0.0, 0.0, 0.0, 0.0, u_bound=-1.0)


def test_fallback_from_gainset() -> None:
    gs = default_gainset().with_updates(**{"implementation.infeasible_fallback": "c2"})
    assert closed_loop(build_model(gs)).fallback == "c2"


def test_docs_example_is_the_export() -> None:
    """docs/pwa-format.md's example loads and equals the export of the paper's gain set."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "pwa-format.md").read_text()
    block = text.split("```json", 1)[1].split("```", 1)[0]
    doc = pwa_from_dict(json.loads(block))
    ref = closed_loop(build_model(default_gainset())).pwa("restricted")
    for a, b in zip(doc.modes, ref.modes):
        for key in ("A", "F", "E"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    for a, b in zip(doc.boundaries, ref.boundaries):
        assert a.modes == b.modes
        np.testing.assert_array_equal(a.h, b.h)


def test_degenerate_within_rounding() -> None:
    """k1 = l1 l2 typed in decimals (0.1 * 0.7 != 0.07 in floating point) is still Remark 1."""
    gs = default_gainset().with_updates(**{"controller.l1": 0.1, "controller.l2": 0.7, "controller.k1": 0.07})
    cl = closed_loop(build_model(gs))
    assert 0.1 * 0.7 != 0.07 and cl.degenerate and "within rounding" in cl.degenerate_description


def test_law_broadcasts_and_matches_elementwise() -> None:
    """Arrays broadcast (scalar t, 2-D states); each element equals the scalar call."""
    cl = closed_loop(build_model(default_gainset()))
    rng = np.random.default_rng(2)
    x1 = rng.normal(0, 1, (4, 5))
    x2 = rng.normal(0, 200, (1, 5))
    dh = rng.normal(0, 1e3, (4, 1))
    out = cl.law(0.25, x1, x2, 100.0, dh)
    assert out.u.shape == out.mode.shape == out.feasible.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            one = cl.law(0.25, x1[i, j], x2[0, j], 100.0, dh[i, 0])
            assert float(one.u) == pytest.approx(float(out.u[i, j]), rel=1e-12, abs=1e-12)
            assert int(one.mode) == int(out.mode[i, j])
    assert {0, 1, 2} >= set(np.unique(out.mode).tolist())
