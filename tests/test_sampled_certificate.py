"""Discrete-time certificates of the sampled loop: synthesis (lmi/discrete) and the exact checker (checker/discrete).

Adversarial first: a certificate the checker must reject -- a tampered map beyond its enclosure, a
stated radius the margins cannot absorb, a tampered V, a missing transition, a false
infeasibility claim -- next to the genuine one it must accept.
"""

from __future__ import annotations

import copy
import mpmath
from fractions import Fraction

import numpy as np
import pytest

from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.checker.discrete import sampled_map, series_enclosure
from ppmc_verify.lmi.discrete import synthesize_sampled
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.theory.implementation import at_rest_gainset, options_for
from ppmc_verify.theory.gainset import default_gainset


def _low_gain():
    """Low gains at 5 kHz: the sampled loop is close to its (stable) continuous-time loop."""
    g = at_rest_gainset(default_gainset())
    return g.with_updates(**{"controller.k1": 400.0, "controller.k2": 40.0, "controller.l1": 200.0,
                             "controller.l2": 20.0, "controller.sample_rate": 5000.0})


@pytest.fixture(scope="module")
def low_gain_cert():
    g = _low_gain()
    res = synthesize_sampled(build_sampled_pwa(g), gainset=g)
    assert res.success, res.message
    return res


def test_series_enclosure_contains_the_exponential():
    for x, j in ((Fraction(45, 1000), 0), (Fraction(6, 5), 0), (Fraction(6, 5), 1), (Fraction(6, 5), 2),
                 (Fraction(1, 10**6), 2), (Fraction(7), 0)):
        iv = series_enclosure(x, j)
        with mpmath.workdps(60):  # an independent 60-digit reference
            xm = mpmath.mpf(x.numerator) / x.denominator
            ref = {0: mpmath.exp(-xm), 1: -mpmath.expm1(-xm) / xm, 2: (xm + mpmath.expm1(-xm)) / xm**2}[j]
            lo = mpmath.mpf(iv.lo.numerator) / iv.lo.denominator
            hi = mpmath.mpf(iv.hi.numerator) / iv.hi.denominator
            assert lo <= ref <= hi
        assert iv.hi - iv.lo < Fraction(1, 10**30)
    # a false enclosure is detectable: e^{-x} for x = 1 lies in [0.3678794411714423, 0.3678794411714424]
    iv = series_enclosure(Fraction(1), 0)
    assert Fraction("0.3678794411714423") <= iv.lo and iv.hi <= Fraction("0.3678794411714424")


def test_checker_map_is_the_derived_map():
    """The checker's cells (law typed from the paper) against the map from the sympy-derived law."""
    g = at_rest_gainset(default_gainset()).with_updates(**{"implementation.velocity": "backward_difference",
                                                           "implementation.delay_samples": 0.5,
                                                           "implementation.observer_current": "commanded"})
    P = build_sampled_pwa(g)
    names, cells, _ = sampled_map(g.normalised(), P.options.to_dict())
    assert names == list(P.states)
    for c, ec in zip(P.cells, cells):
        assert np.allclose(np.array([[float(x) for x in r] for r in ec.rows]), c.E, rtol=1e-12, atol=1e-9)
        mid = np.array([[float((x.lo + x.hi) / 2) for x in r] for r in ec.Phibar])
        assert np.allclose(mid, c.Phibar, rtol=1e-11, atol=1e-11)


def test_known_stable_sampled_loop_is_certified_and_accepted(low_gain_cert):
    cert = low_gain_cert.certificate
    res = check_certificate(copy.deepcopy(cert))
    assert res.success, res.message
    assert res.kind == "sampled"
    assert low_gain_cert.roa_level > 0
    names = [c.name for c in res.checks]
    assert any(n.startswith("decrease[") for n in names) and any(n.startswith("enclosure[") for n in names)


def _entry(cert, cell=1, i=0, j=1):
    return cert["sampled"]["cells"][cell]["Phibar"][i][j]


def test_tampered_map_beyond_its_enclosure_is_rejected(low_gain_cert):
    cert = copy.deepcopy(low_gain_cert.certificate)
    x = Fraction(_entry(cert))
    cert["sampled"]["cells"][1]["Phibar"][0][1] = str(x + Fraction(1, 10**9))
    res = check_certificate(cert)
    assert not res.success and res.failing == "enclosure[Omega0/sat+]"


def test_radius_the_margins_cannot_absorb_is_rejected(low_gain_cert):
    """Phitilde moved and the radius stated honestly large: the enclosure holds, the robust LMI does not."""
    cert = copy.deepcopy(low_gain_cert.certificate)
    x = Fraction(_entry(cert, cell=0, i=1, j=1))
    cert["sampled"]["cells"][0]["Phibar"][1][1] = str(x + Fraction(1, 10**3))
    cert["sampled"]["cells"][0]["radius"] = "1/500"
    res = check_certificate(cert)
    assert not res.success
    assert res.failing.startswith("decrease[Omega0/unsat->"), res.message
    assert all(c.passed for c in res.checks if c.name.startswith("enclosure["))


def test_tampered_lyapunov_function_is_rejected(low_gain_cert):
    cert = copy.deepcopy(low_gain_cert.certificate)
    P = cert["variables"]["P0"]
    P[0][0] = str(-Fraction(P[0][0]))
    res = check_certificate(cert)
    assert not res.success and res.failing.startswith(("positivity[", "decrease["))


def test_missing_transition_and_false_infeasibility_are_rejected(low_gain_cert):
    cert = copy.deepcopy(low_gain_cert.certificate)
    tr = cert["sampled"]["transitions"]
    lmi = next(k for k, t in enumerate(tr) if t["kind"] == "lmi" and (t["from"], t["to"]) != (0, 0))
    dropped = copy.deepcopy(cert)
    del dropped["sampled"]["transitions"][lmi]
    res = check_certificate(dropped)
    assert not res.success and res.failing == "transitions listed"
    # claim a feasible transition infeasible with made-up multipliers
    t = tr[lmi]
    k1 = len(cert["sampled"]["W"][str(t["from"])]) if t["from"] != 0 else 4
    fake = copy.deepcopy(cert)
    nrow_i = len(sampled_map(cert["gainset"], cert["sampled"]["options"])[1][t["from"]].rows)
    nrow_j = len(sampled_map(cert["gainset"], cert["sampled"]["options"])[1][t["to"]].rows)
    n = len(cert["sampled"]["states"])
    fake["sampled"]["transitions"][lmi] = {"from": t["from"], "to": t["to"], "kind": "infeasible",
                                           "lambda": ["1"] * (nrow_i + 2 * n), "nu": ["1"] * nrow_j}
    res = check_certificate(fake)
    assert not res.success and res.failing.startswith("infeasible["), (k1, res.message)


def test_certificate_for_other_gains_is_rejected(low_gain_cert):
    cert = copy.deepcopy(low_gain_cert.certificate)
    cert["gainset"]["controller"]["k1"] = 4000.0  # the hash no longer matches, and the map changes
    res = check_certificate(cert)
    assert not res.success


# ---------------------------------------------------------------- the box follows the loop (issue 23)
def _sim_reach(g, opts, e0):
    """max |omega| and |d_hat| the *simulator* (not the map) reaches from rest at e(0) = e0 (an independent reference)."""
    from ppmc_verify.sampled.replay import replay_scenario
    from ppmc_verify.sim.simulate import simulate
    from ppmc_verify.theory.implementation import options_gainset

    run = simulate(options_gainset(g, opts), replay_scenario(e0, 0.0, duration=1.0), "ppmc")
    return float(np.max(np.abs(run.e_dot)))


@pytest.mark.parametrize("L, rate", [(1200.0, 2000.0), (300.0, 1300.0)])
def test_backward_difference_certificates_that_exist_are_found(L, rate):
    """Issue 23: backward-difference velocity at 2 kHz (paper's gains) and L = 300 at 1300 Hz were 'not established'
    on the fixed box (|omega| <= 312 rad/s); certificates on a box that follows the loop exist.  The trusted checker
    decides, and the box must contain what the simulator reaches from rest in the envelope."""
    g = default_gainset().with_updates(**{"controller.L": L})
    o = options_for(g, velocity="backward_difference", delay=0.0, rate=rate)
    res = synthesize_sampled(build_sampled_pwa(g, o), gainset=g, phase2=False)
    assert res.success, res.message
    assert check_certificate(copy.deepcopy(res.certificate)).success
    hw = dict(zip(res.certificate["sampled"]["states"], (float(Fraction(x)) for x in res.certificate["sampled"]["half_widths"])))
    p_inf = g.performance.p1.p_inf
    assert hw["x1"] >= 2 * p_inf * (1 - 1e-6)
    for e0 in (-p_inf, p_inf):
        assert _sim_reach(g, o, e0) < hw["x2"]
    assert res.box != "default" and res.boxes_tried[0]["box"] == "default" and res.boxes_tried[0]["status"] != "holds"


def test_scs_fallback_is_decided_by_the_exact_check(low_gain_cert):
    """A second solver's result is believed only after the trusted check (and only its 'optimal')."""
    from ppmc_verify.lmi.discrete import synthesize_on_box

    g = _low_gain()
    hw = dict(zip(low_gain_cert.certificate["sampled"]["states"], low_gain_cert.half_widths))
    res = synthesize_on_box(build_sampled_pwa(g), gainset=g, half_widths=hw, solver="SCS", phase2=False)
    if res.solver_status != "optimal":
        assert not res.success
    else:
        assert res.check is not None and res.success == res.check.success
    if res.success:
        assert res.certificate["solver"]["name"] == "SCS" and check_certificate(copy.deepcopy(res.certificate)).success
