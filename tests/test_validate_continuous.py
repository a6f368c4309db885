"""Validation of the continuous-time certificate on the continuous loop: every sample judged, it can fail.

Adversarial first: certificates falsified in three ways (V sign-flipped, ultimate-bound level too small,
V scaled with the level kept) must give "fails" naming a replayable run; a run set mostly outside the
certificate's hypotheses (saturated current) must give "not established", never "holds".  Then the
genuine certificate holds.  Independent references: the traces of a direct ``simulate`` call (saturation
counted from |i_q*| > i_max, V recomputed from T by hand), not the validator's own numbers.
"""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from ppmc_verify.certificate.format import load_certificate
from ppmc_verify.sim.scenarios import BUILTIN_CASES, Scenario
from ppmc_verify.sim.simulate import model_for, simulate
from ppmc_verify.sim.validate import MIN_JUDGED_FRACTION, validate_certificate, validation_runs
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import gainset_from_dict

CERT = Path(__file__).resolve().parents[1] / "certificates" / "paper-pmsm.json"


@pytest.fixture(scope="module")
def cert():
    return load_certificate(CERT)


@pytest.fixture(scope="module")
def gs(cert):
    return gainset_from_dict(cert.data["gainset"], source="certificate gainset")


@pytest.fixture(scope="module")
def short_runs(gs):
    """Two 1-s runs: an early start (observer transient, d_hat(0) = 0) and a late start well outside the bound."""
    return [r for r in validation_runs(gs, spread_duration=1.0)
            if r[0] in ("e(0) = 0.5 p2(0), inertia error +0", "e(4 s) = 3 p2 (outside), inertia error +0")]


def _tampered(cert, how: str) -> dict:
    d = copy.deepcopy(cert.data)
    if how == "sign-flipped":
        d["variables"]["T"] = [[str(-Fraction(x)) for x in r] for r in d["variables"]["T"]]
    elif how == "level too small":
        d["ultimate_bound"]["level"] = d["ultimate_bound"]["level"] / 100.0
    elif how == "P scaled":  # every variable x100: V x100, its stored level kept
        d["variables"] = {k: [[str(100 * Fraction(x)) for x in r] for r in v] for k, v in d["variables"].items()}
    return d


def _V_by_hand(data: dict, e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
    """V = |F_0 x|_T^2 of mode Omega_0 (no constraint active), straight from T and the gains (F0 of (36))."""
    T = np.array([[float(Fraction(x)) for x in r] for r in data["variables"]["T"]])
    k1, k2 = float(data["gainset"]["controller"]["k1"]), float(data["gainset"]["controller"]["k2"])
    F0 = np.array([[-k1, -k2], [1.0, 0.0], [0.0, 1.0]])
    fx = np.column_stack([e, e_dot]) @ F0.T
    return np.einsum("ij,jk,ik->i", fx, T, fx)


@pytest.mark.parametrize("how", ["sign-flipped", "level too small", "P scaled"])
def test_a_false_certificate_fails_on_the_continuous_loop(cert, short_runs, how):
    v = validate_certificate(_tampered(cert, how), continuous=True, runs=short_runs)
    assert v.status is Status.FAILS, v.message
    bad = v.disagreements
    assert bad and all(r.continuous for r in v.runs)
    # the replayable witness is named: the run and its initial state are in the message and the rows
    assert bad[0].name in v.message and bad[0].start_time in (0.0, 4.0)
    if how == "sign-flipped":
        assert all(r.V_negative > 0 for r in bad) and "positivity" in v.message
    else:
        assert sum(r.V_increases for r in bad) > 0 and "V increased" in v.message


def test_level_too_small_is_refuted_by_the_persistent_observer_error(cert, gs, short_runs):
    # Independent reference: the run simulated directly; its final V (mode Omega_0, by hand from T) stays above the
    # falsified level, so the tampered claim "V ends below level" is false on the trace itself.
    name, g, scn = short_runs[1]
    run = simulate(g, scn, "ppmc", continuous=True, observer_init="load")
    assert np.all(run.mode[-200:] == 0)
    V_end = _V_by_hand(cert.data, run.e[-200:], run.e_dot[-200:])
    lvl = cert.data["ultimate_bound"]["level"]
    assert V_end[-1] > lvl / 100.0 and V_end.max() < lvl  # ends above the false level, stays below the true one
    v = validate_certificate(_tampered(cert, "level too small"), continuous=True, runs=[short_runs[1]])
    assert v.status is Status.FAILS and v.runs[0].converged is False


def test_mostly_outside_the_hypotheses_is_not_established(cert, gs, short_runs):
    # a 0.3 A current limit saturates the Case I load for the whole run: outside (27), which has no saturation
    base = BUILTIN_CASES["I"]
    m = model_for(gs, base)
    g = gs.with_updates(**{"plant.i_max": 0.3})
    scn = Scenario(name="saturated", duration=1.0, load=base.load, theta0=float(m.reference(0.0)),
                   omega0=float(m.reference(0.0, 1)), performance=None, description="current limit below the load")
    ref = simulate(g, scn, "ppmc", continuous=True)
    sat_ref = int(np.sum(np.abs(ref.u_cmd) > 0.3))
    assert sat_ref > 0.95 * len(ref.t)  # the independent count: saturated nearly everywhere
    runs = [short_runs[1], ("saturated", g, scn)]
    v = validate_certificate(cert, continuous=True, runs=runs)
    sat_row = v.runs[1]
    assert sat_row.outside_hypotheses >= sat_ref - 1 and sat_row.judged == 0
    assert sat_row.outside_reasons.get("current saturated", 0) >= sat_ref - 1
    assert v.judged > 0 and v.judged_fraction < MIN_JUDGED_FRACTION
    assert v.status is Status.NOT_ESTABLISHED, v.message
    assert "outside the hypotheses" in v.message and f"minimum {MIN_JUDGED_FRACTION:.0%}" in v.message


def test_the_genuine_certificate_holds_on_the_continuous_loop(cert, short_runs):
    v = validate_certificate(cert, continuous=True, runs=short_runs)
    assert v.status is Status.HOLDS, v.message
    assert v.judged_fraction >= MIN_JUDGED_FRACTION and v.judged > 100
    for r in v.runs:
        assert r.certificate == "agrees" and r.V_increases == 0 and r.converged
        assert r.judged + r.outside_hypotheses + r.below_level == r.samples
    block = json.loads(json.dumps(v.to_dict(), allow_nan=False))
    assert block["loop"] == "continuous" and block["min_judged_fraction"] == MIN_JUDGED_FRACTION
    assert {"judged", "samples_outside_hypotheses", "below_level", "judged_fraction"} <= set(block)


def test_judging_needs_no_observer_or_sigma_filter(cert, short_runs):
    # The former filter judged only where |e_d| <= eps_inf and |sigma_i'| <= 1e-2 eps_inf at both ends of an
    # interval.  The early start (observer transient, sigma_i' != 0) is judged against the time-varying level
    # instead: more samples judged than that filter admitted at all, counted here from the raw trace.
    name, g, scn = short_runs[0]
    run = simulate(g, scn, "ppmc", continuous=True)
    m = model_for(g, scn)
    eps_inf = cert.data["ultimate_bound"]["eps_inf"]
    ok = (np.abs(run.d - run.d_hat) <= eps_inf) & (np.abs(m.sigma1.derivative()(run.t)) <= 1e-2 * eps_inf) \
        & (np.abs(m.sigma2.derivative()(run.t)) <= 1e-2 * eps_inf)
    old_filter = int(np.sum(ok[:-1] & ok[1:]))
    v = validate_certificate(cert, continuous=True, runs=[short_runs[0]])
    assert v.runs[0].judged > old_filter + 50, (v.runs[0].judged, old_filter)
    assert v.status is Status.HOLDS
