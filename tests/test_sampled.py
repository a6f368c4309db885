"""Sampled-data analysis: the ZOH map vs python-control, a hand-derived case, and simulated growth."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.sampled.modes import LoopSpec, critical_period, loop_matrix, loop_specs, sampled_data_analysis, spectral_radius, zoh_plant, zoh_plant_expm
from ppmc_verify.sim.scenarios import LoadProfile, Scenario
from ppmc_verify.sim.simulate import simulate

GS = default_gainset()
H = 1e-3


def test_zoh_plant_equals_python_control_c2d() -> None:
    beta, b = 45.1, 3125.0
    sysd = control.c2d(control.ss([[0, 1], [0, -beta]], [[0], [b]], np.eye(2), np.zeros((2, 1))), H, "zoh")
    for fn in (zoh_plant, zoh_plant_expm):
        Phi, Gam = fn(beta, b, H)
        np.testing.assert_allclose(Phi, sysd.A, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(Gam, np.asarray(sysd.B).ravel(), rtol=1e-11)
    # beta -> 0 limit and tiny beta h (series branch) against expm
    for beta_, h_ in ((0.0, H), (1e-4, 1e-5), (45.1, 1e-7), (45.1, 0.05)):
        for a, e in zip(zoh_plant(beta_, b, h_), zoh_plant_expm(beta_, b, h_)):
            np.testing.assert_allclose(a, e, rtol=1e-10, atol=1e-18)


def test_pmsm_nominal_loop_eigenvalues_equal_c2d_state_feedback() -> None:
    # pmsm-nominal = ZOH plant with u = -(K1 x1 + (K2 - beta) x2)/b (f compensates the nominal friction)
    for K1, K2 in ((1600.0, 80.0), (1e5, 2050.0)):
        name, spec = loop_specs(GS, K1, K2)["pmsm-nominal"]
        assert name == "pmsm-nominal"
        sysd = control.c2d(control.ss([[0, 1], [0, -spec.beta]], [[0], [spec.b]], np.eye(2), np.zeros((2, 1))), H)
        K = np.array([[K1, K2 - spec.beta]]) / spec.b
        ref = np.max(np.abs(np.linalg.eigvals(sysd.A - sysd.B @ K)))
        assert spectral_radius(spec, H) == pytest.approx(ref, rel=1e-10)


def test_double_integrator_by_hand() -> None:
    # beta = 0: characteristic polynomial z^2 - (2 - K1 h^2/2 - K2 h) z + (1 - K2 h + K1 h^2/2)
    K1, K2, b = 1e5, 2050.0, 2812.5
    spec = LoopSpec(K1=K1, K2=K2, b=b, beta=0.0, b_true=b, beta_true=0.0, L=None)
    roots = np.roots([1.0, -(2 - K1 * H**2 / 2 - K2 * H), 1 - K2 * H + K1 * H**2 / 2])
    assert spectral_radius(spec, H) == pytest.approx(np.max(np.abs(roots)), rel=1e-12)
    assert spectral_radius(spec, H) == pytest.approx(1.0513, abs=1e-3)  # the team lead's estimate


def _growth(gs, K1, K2, n0, n1, block):
    g = gs.with_updates(**{"controller.k1": K1, "controller.k2": K2, "plant.i_max": 1e12, "reference.amplitude": 0.0})
    scn = Scenario(name="free", duration=(n1 + 1) * H, load=LoadProfile(starts=(0.0,), texts=("0",)), theta0=1e-9)
    r = simulate(g, scn, "baseline")
    assert not r.metrics.diverged
    x = np.abs(r.e) + np.abs(r.e_dot) * H
    # mean per-sample growth between two blocks (robust to the phase of complex pairs)
    first, last = np.max(x[n0:n0 + block]), np.max(x[n1 - block + 1:n1 + 1])
    return (last / first) ** (1.0 / (n1 - n0 - block + 1))


@pytest.mark.parametrize("velocity, delay", [("exact", 0), ("backward_difference", 0), ("exact", 1)])
def test_spectral_radius_matches_long_simulation_growth(velocity, delay) -> None:
    # the simulator (an independent implementation of the same loop) grows / decays like rho^k
    for K1, K2, n0, n1, block in ((1e5, 2050.0, 10, 60, 8), (1600.0, 80.0, 100, 900, 60)):
        gs = GS.with_updates(**{"implementation.velocity": velocity, "implementation.delay_samples": delay})
        rho = spectral_radius(loop_specs(gs, K1, K2)["full"][1], H)
        g = _growth(gs, K1, K2, n0, n1, block)
        assert g == pytest.approx(rho, rel=0.01), (K1, K2, velocity, g, rho)


def test_critical_period_is_the_stability_edge() -> None:
    spec = loop_specs(GS, 1e5, 2050.0)["pmsm-nominal"][1]
    hc = critical_period(spec)
    assert hc is not None and 0.9e-3 < hc < 1.0e-3
    assert spectral_radius(spec, hc * 0.999) < 1.0 < spectral_radius(spec, hc * 1.001)
    assert all(spectral_radius(spec, h) < 1 for h in np.linspace(1e-6, hc * 0.999, 50))


def test_paper_gain_set_verdict() -> None:
    r = sampled_data_analysis(GS)
    assert r.row("baseline").stable and not r.row("active").stable
    assert r.status.value == "fails" and "active" in r.message
    d = r.to_dict()
    assert d["active_spectral_radius"] > 1 > d["baseline_spectral_radius"]


def test_loop_matrix_state_order() -> None:
    M = loop_matrix(loop_specs(GS, 1600, 80)["full"][1], H)
    assert M.shape == (7, 7) and math.isfinite(M.sum())


def test_predicted_critical_rate_separates_chattering_in_simulation() -> None:
    # tight envelope: the constraints are active for long stretches; the active mode chatters
    # (mode switches every sample) below the predicted critical rate and not above it
    # (exact-hold observer: its active mode has a critical rate just above 1 kHz, the point of the test)
    tight = GS.with_updates(**{"performance.p1.p_inf": 0.01, "performance.p2.p_inf": 0.01,
                               "implementation.observer_discretisation": "exact-hold"})
    hc = sampled_data_analysis(tight, critical=True).row("active").critical_period
    assert 1000 < 1 / hc < 1300
    switches = {}
    for fs in (1000, 1300):
        g = tight.with_updates(**{"controller.sample_rate": fs})
        r = simulate(g, "III", "ppmc", duration=3.0)
        assert r.metrics.active_fraction > 0.1
        switches[fs] = int(np.sum(np.diff(r.mode.astype(int)) != 0))
    assert switches[1000] > 500 and switches[1300] < 50, switches


def _zoh_double_integrator(K1: float, K2: float, h: float) -> np.ndarray:
    # closed form: Phi = [[1, h], [0, 1]], Gamma = [h^2/2, h], v = -K1 x1 - K2 x2 held over the period
    return np.array([[1 - K1 * h**2 / 2, h - K2 * h**2 / 2], [-K1 * h, 1 - K2 * h]])


def test_double_integrator_row_is_the_zoh_loop_of_26() -> None:
    r = sampled_data_analysis(GS)
    for mode, (K1, K2) in (("baseline", (1600.0, 80.0)), ("active", (1e5, 2050.0))):
        row = r.row(mode, "double-integrator")
        assert row.model == "double-integrator"
        rho = np.max(np.abs(np.linalg.eigvals(_zoh_double_integrator(K1, K2, H))))
        assert row.spectral_radius == pytest.approx(rho, rel=1e-12)
        # flip (z = -1) at h = 2/K2, z = e^{i w} with |z| = 1 at h = 2 K2/K1: the first one crossed
        assert row.critical_rate_hz == pytest.approx(1.0 / min(2.0 / K2, 2.0 * K2 / K1), rel=1e-5)
    act = r.row("active", "double-integrator")
    assert act.spectral_radius == pytest.approx(1.0512, abs=1e-4)
    assert sorted(np.round(np.linalg.eigvals(_zoh_double_integrator(1e5, 2050.0, H)).real, 4)) == [-1.0512, 0.9512]
    # it is not the pmsm-nominal row (the former 'ideal': 1.0095, 1178 Hz with the exact-hold observer)
    assert abs(r.row("active", "pmsm-nominal").spectral_radius - act.spectral_radius) > 0.03


def test_modes_json_names_and_keys() -> None:
    gs = GS.with_updates(**{"implementation.observer_discretisation": "tustin", "implementation.delay_samples": 0.5,
                            "implementation.velocity": "backward_difference"})
    modes = sampled_data_analysis(gs, critical=False).to_dict()["modes"]
    names = [m["model"] for m in modes if m["mode"] == "active"]
    assert names == ["double-integrator", "pmsm-nominal", "pmsm-true-inertia", "pmsm-true-inertia+observer(tustin)",
                     "pmsm-true-inertia+observer(tustin)+velocity(backward-difference)",
                     "pmsm-true-inertia+observer(tustin)+velocity(backward-difference)+delay(0.5)"]  # one spelling (issue 25)
    assert all({"model", "spectral_radius", "critical_rate_hz"} <= set(m) for m in modes)


def test_fractional_delay_zoh_is_the_split_integral() -> None:
    from scipy.integrate import quad
    from ppmc_verify.sampled.modes import zoh_plant_delayed

    beta, b, tau = 45.1, 3125.0, 0.3
    Phi, Gp, Gc = zoh_plant_delayed(beta, b, H, tau)
    A = np.array([[0.0, 1.0], [0.0, -beta]])
    import scipy.linalg
    e = lambda s: scipy.linalg.expm(A * s) @ np.array([0.0, b])  # noqa: E731
    ref_c = np.array([quad(lambda s: e(s)[i], 0, (1 - tau) * H, epsabs=1e-14)[0] for i in range(2)])
    ref_p = np.array([quad(lambda s: e(s)[i], (1 - tau) * H, H, epsabs=1e-14)[0] for i in range(2)])
    np.testing.assert_allclose(Gc, ref_c, rtol=1e-9)
    np.testing.assert_allclose(Gp, ref_p, rtol=1e-9)
    for t_, (zero, full) in ((0.0, (Gp, Gc)), (1.0, (Gc, Gp))):
        P, G0, G1 = zoh_plant_delayed(beta, b, H, t_)
        G = zoh_plant(beta, b, H)[1]
        np.testing.assert_allclose(G0 if t_ == 0.0 else G1, 0.0, atol=0)
        np.testing.assert_allclose(G1 if t_ == 0.0 else G0, G, rtol=1e-15)
