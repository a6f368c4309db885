"""Certificate validation by simulation on the sampled loop (the model gap) and the Theorem 1 comparison.

The continuous loop, which the certificate certifies, is tested in test_validate_continuous.py.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from ppmc_verify.certificate.format import load_certificate
from ppmc_verify.status import Status
from ppmc_verify.sim.validate import validate_certificate

CERT = Path(__file__).resolve().parents[1] / "certificates" / "paper-pmsm.json"


@pytest.fixture(scope="module")
def cert():
    if not CERT.exists():
        pytest.skip("certificates/paper-pmsm.json not present")
    return load_certificate(CERT)


@pytest.fixture(scope="module")
def result(cert):
    return validate_certificate(cert, spread_duration=3.5)


def test_runs_cover_inside_and_outside_cbar(result) -> None:
    names = [r.name for r in result.runs]
    assert names[:3] == ["case I", "case II", "case III"]
    assert any(r.x0_in_Cbar for r in result.runs) and any(not r.x0_in_Cbar for r in result.runs)
    # Case II starts outside the envelope (and hence outside C-bar)
    assert not result.runs[1].x0_in_Cbar


def test_theorem1_agrees_where_its_preconditions_hold(result) -> None:
    covered = [r for r in result.runs if r.preconditions_hold]
    assert covered, "the nominal-inertia spread must satisfy Assumption 1 with the paper's delta"
    for r in covered:
        assert r.theorem1 == "agrees", r
        assert r.envelope_held and r.violation_fraction == 0.0
    for r in result.runs:
        if not r.preconditions_hold:
            assert r.theorem1 == "not covered"


def test_validation_block_is_json(result) -> None:
    block = result.to_dict()
    text = json.dumps(block, allow_nan=False)
    assert block["n_runs"] == len(result.runs)
    # the runs are of the sampled loop, the certificate is of the continuous one: a disagreement
    # measures the gap between the two models (not established), it is no counterexample
    assert block["status"] == ("not established" if block["n_disagreements"] else "holds")
    assert "ultimate_bound_level" in json.loads(text)


def test_paper_gainset_assumption1_fails_with_the_inertia_mismatch(result) -> None:
    # the reported d' of the paper's runs exceeds delta1: the mismatch term (b_true - b) di/dt
    case1 = result.runs[0]
    assert not case1.d_dot_within_delta1 and case1.max_abs_d_dot > 12000.0


def _wrong(cert) -> dict:
    # V = -|x|^2 with every state "outside" the bound set: V increases as the error converges
    data = copy.deepcopy(cert.data)
    data["variables"]["T"] = [["-1", "0", "0"], ["0", "-1", "0"], ["0", "0", "-1"]]
    data["ultimate_bound"]["level"] = -1e12
    return data


def test_a_wrong_certificate_fails_on_the_loop_it_certifies(cert, monkeypatch) -> None:
    # on the continuous-time loop a V increase is a counterexample to the certificate itself: "fails"
    import ppmc_verify.sim.validate as V

    full = V.validation_runs
    # one late start (sigma_i' ~ 0, so V is judged) keeps the continuous-time run short
    monkeypatch.setattr(V, "validation_runs", lambda gs, spread_duration=3.0: [
        r for r in full(gs, spread_duration=spread_duration) if r[0].startswith("e(4 s) = 3 p2")][:1])
    bad = validate_certificate(_wrong(cert), continuous=True, spread_duration=0.3)
    assert bad.status is Status.FAILS
    assert bad.disagreements and all(r.continuous for r in bad.runs)
    assert "V increased" in bad.message


def test_a_wrong_certificate_on_the_sampled_loop_is_not_established(cert) -> None:
    # the same wrong certificate judged on the DSP loop: the runs are of another model -- reported, not a refutation
    bad = validate_certificate(_wrong(cert), spread_duration=3.5)
    assert bad.status is Status.NOT_ESTABLISHED
    assert bad.disagreements and any(r.certificate == "disagrees" for r in bad.runs)
    assert "departs from the continuous-time certificate" in bad.message and "V increased" in bad.message


def test_sampled_departure_is_reported_as_the_model_gap(result) -> None:
    # the paper's DSP loop (Euler observer, Case II) leaves the certificate's decrease: pinned as a finding
    bad = [r for r in result.runs if r.certificate == "disagrees"]
    assert bad and result.status is Status.NOT_ESTABLISHED
    n_inc, n_chk = sum(r.V_increases for r in bad), sum(r.judged for r in result.runs)
    assert 0 < n_inc <= n_chk
    assert "departs from the continuous-time certificate" in result.message
    assert f"{n_inc} of {n_chk} judged samples" in result.message  # the number that explains the gap


def test_late_start_runs_exercise_the_v_check(result) -> None:
    late = [r for r in result.runs if r.name.startswith("e(4")]
    assert len(late) == 6
    assert sum(r.V_samples_checked for r in late) > 100
    for r in result.runs:
        assert r.certificate in ("agrees", "disagrees", "not covered", "skipped")
        if r.certificate == "agrees":
            assert r.V_increases == 0 and r.V_samples_checked > 0
