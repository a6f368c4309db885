"""Controllers: observer (8)/(9), baseline (22), the re-derived PPC (31)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ppmc_verify.sim.controllers import Baseline, DiscreteObserver, Ppc, observer_rhs
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model
from ppmc_verify.theory.ppc_derivation import ppc_derivation_report, ppc_functions

L, B_GAIN, W = 1200.0, 2812.5, 2 * math.pi


def _e_d_exact(t):
    # (9) with d = sin(W t), d_hat(0) = 0: e_d' = -L e_d + W cos(W t), e_d(0) = 0
    return W * (L * np.cos(W * t) + W * np.sin(W * t) - L * np.exp(-L * t)) / (L**2 + W**2)


def test_continuous_observer_error_follows_9_in_open_loop() -> None:
    # open loop, f = 0, u = 1e-3 A, d = sin(W t): x2' = b u + d (small u: z ~ L x2 must not swamp e_d)
    u = 1e-3

    def rhs(t, y):
        x2, z = y
        return [B_GAIN * u + math.sin(W * t), observer_rhs(L, z, x2, 0.0, B_GAIN, u)]

    x20 = 0.5
    sol = solve_ivp(rhs, (0, 0.5), [x20, -L * x20], rtol=1e-12, atol=1e-12, dense_output=True, method="DOP853")
    t = np.linspace(0, 0.5, 401)
    x2, z = sol.sol(t)
    e_d = np.sin(W * t) - (z + L * x2)
    np.testing.assert_allclose(e_d, _e_d_exact(t), atol=1e-7)


def test_discrete_observer_is_the_exact_sampled_filter_and_tracks_9() -> None:
    h, u = 1e-3, -0.2
    t = np.arange(0, 0.5 + h / 2, h)
    x2 = 0.1 + B_GAIN * u * t + (1 - np.cos(W * t)) / W  # exact open-loop velocity, f = 0
    obs = DiscreteObserver(L, h, B_GAIN)
    dh = []
    for xk in x2:
        dh.append(obs.update(float(xk), 0.0))
        obs.hold(u)
    dh = np.array(dh)
    # independent reference: the filter d_hat' = L (d - d_hat) driven by the period means of d
    phi = math.exp(-L * h)
    means = (np.cos(W * t[:-1]) - np.cos(W * t[1:])) / (W * h)
    ref = [0.0]
    for m in means:
        ref.append(phi * ref[-1] + (1 - phi) * m)
    np.testing.assert_allclose(dh, ref, atol=1e-9)
    # and it follows the continuous error dynamics (9) up to the sampling lag O(h max|d'|)
    e_d = np.sin(W * t) - dh
    assert np.max(np.abs(e_d - _e_d_exact(t))[t > 0.01]) < 2 * h * W


def test_discretisation_choice_bias() -> None:
    # constant d: the used discretisation is unbiased, exact ZOH of (8) with x2 held is biased by Lh/(1-e^-Lh)
    h, d, u = 1e-3, 500.0, 0.0
    obs = DiscreteObserver(L, h, B_GAIN)
    x2, z_held = 0.0, 0.0
    phi = math.exp(-L * h)
    for _ in range(200):
        obs.update(x2, 0.0)
        obs.hold(u)
        x2_next = x2 + h * d
        z_held = phi * z_held - (1 - phi) * (0.0 + B_GAIN * u + L * x2)  # ZOH of z' = -L z - L(f + b u + L x2)
        x2 = x2_next
    assert obs.update(x2, 0.0) == pytest.approx(d, rel=1e-9)
    held_estimate = z_held + L * x2
    assert held_estimate / d == pytest.approx(L * h / (1 - phi), rel=1e-6)


def test_baseline_is_22() -> None:
    m = build_model(default_gainset())
    u, mode, ok = Baseline(m).command(0.0, 0.1, -0.2, 3.0, 40.0)
    assert u == pytest.approx(-(1600 * 0.1 + 80 * -0.2 + 3.0 + 40.0) / 2812.5)
    assert mode == 0 and ok


def _perf(t):
    p1 = 2 * math.pi * math.exp(-6 * t) + 0.1
    p2 = 0.4 * math.pi * math.exp(-6 * t) + 0.1
    return (p1, -6 * (p1 - 0.1), 36 * (p1 - 0.1), p2, -6 * (p2 - 0.1), 36 * (p2 - 0.1))


def test_ppc_derivative_formulas_equal_finite_differences() -> None:
    fn = ppc_functions("math")
    x1 = lambda t: 0.05 * math.sin(3 * t) - 0.02  # noqa: E731 - a smooth test trajectory inside the envelope
    dx1 = lambda t: 0.15 * math.cos(3 * t)  # noqa: E731
    dt = 1e-6
    for t in (0.0 + 1e-3, 0.1, 0.4, 1.0, 3.0):
        def val(name, tt):
            return fn[name](x1(tt), dx1(tt), *_perf(tt), 0.0, 0.0, B_GAIN, 65.0, 65.0)

        for name, der in (("r", "r_dot"), ("a1", "a1_dot"), ("a2", "a2_dot"), ("eta", "eta_dot")):
            fd = (val(name, t + dt) - val(name, t - dt)) / (2 * dt)
            assert val(der, t) == pytest.approx(fd, rel=1e-5, abs=1e-6), (name, t)


def _eta_ddot_check(law: str) -> float:
    # along x2' = f + b u + d_hat the law must give eta'' = -k S - lambda eta'
    fn = ppc_functions("math")
    k = lam = 65.0
    f, dh = 3.0, -200.0
    t0, x10, x20 = 0.05, 0.3, -3.0
    u = fn[law](x10, x20, *_perf(t0), f, dh, B_GAIN, k, lam)
    acc = f + B_GAIN * u + dh
    eta = lambda tt: fn["eta"](x10 + x20 * (tt - t0) + 0.5 * acc * (tt - t0) ** 2, 0, *_perf(tt), 0, 0, 1, 1, 1)  # noqa: E731
    dt = 1e-4
    eta_dd = (eta(t0 + dt) - 2 * eta(t0) + eta(t0 - dt)) / dt**2
    eta_d = fn["eta_dot"](x10, x20, *_perf(t0), 0, 0, 1, 1, 1)
    S = eta_d + k * eta(t0)
    return abs(eta_dd - (-k * S - lam * eta_d)) / max(1.0, abs(eta_dd))


def test_derived_ppc_gives_its_target_closed_loop_and_print_does_not() -> None:
    assert _eta_ddot_check("u") < 1e-4
    assert _eta_ddot_check("u_printed") > 1e-2


def test_ppc_derivation_report_names_the_typo() -> None:
    rep = ppc_derivation_report()
    assert all(rep["checks"].values())
    assert not rep["agrees"] and rep["difference_is_a1_a2_typo"]


def test_ppc_holds_last_command_outside_envelope() -> None:
    m = build_model(default_gainset())
    ppc = Ppc(m, k=65, lam=65)
    u1, mode1, ok1 = ppc.command(0.5, 0.0, 0.0, 0.0, 0.0)
    u2, mode2, ok2 = ppc.command(0.6, 5.0, 0.0, 0.0, 0.0)  # far outside (-p1, p2)
    assert ok1 and mode1 == 0 and not ok2 and mode2 == -1
    assert u2 == u1 and ppc.ill_defined_at == 0.6


def test_identity_tester_detects_nonzero() -> None:
    import sympy as sp

    from ppmc_verify.theory.ppc_derivation import _identically_zero

    x1, P1, P2 = (sp.Symbol(n, real=True) for n in ("x1", "P1", "P2"))
    eta = sp.log((1 + x1 / P1) / (1 - x1 / P2))
    assert _identically_zero(eta - eta + (x1**2 - 1) - (x1 - 1) * (x1 + 1))
    assert not _identically_zero(x1 * (P1 - P2) / (P1 * P2) + 1e-30 * 0 + x1**2 / P1 - x1**2 / P1 + x1 / P2)
