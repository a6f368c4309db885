"""The sampled-data verdict end to end: pipeline/sampled, the validation that can fail, the CLI.

Paper's gain set at 1 kHz: with exact velocity and no delay the discrete certificate holds (exact
check); with a one-sample delay the loop locks into a verified +-10 A oscillation (fails).  The
validation by simulation must hold on the first and fail on the second.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.cli import app
from ppmc_verify.errors import InputError
from ppmc_verify.sampled.analysis import analyse_sampled, sampled_verdict
from ppmc_verify.theory.implementation import options_for
from ppmc_verify.sampled.validate import validate_sampled
from ppmc_verify.sim.validate import MIN_JUDGED_FRACTION
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import default_gainset

runner = CliRunner()
KW = dict(starts=60, steps=1500)


@pytest.fixture(scope="module")
def paper():
    return default_gainset()


@pytest.fixture(scope="module")
def exact_velocity(paper):
    o = options_for(paper, velocity="exact", delay=0.0)
    return o, analyse_sampled(paper, o, **KW)


@pytest.fixture(scope="module")
def one_sample_delay(paper):
    o = options_for(paper, velocity="exact", delay=1.0)
    return o, analyse_sampled(paper, o, **KW)


def test_verdict_rule_is_fed_false_inputs():
    assert sampled_verdict(certified=False, counterexample=False) is Status.NOT_ESTABLISHED
    assert sampled_verdict(certified=True, counterexample=False) is Status.HOLDS
    assert sampled_verdict(certified=False, counterexample=True) is Status.FAILS
    assert sampled_verdict(certified=True, counterexample=True) is Status.FAILS  # a local proof does not outvote an orbit


def test_exact_velocity_holds_with_a_checked_certificate(exact_velocity):
    _, r = exact_velocity
    assert r.status is Status.HOLDS, r.message
    assert r.counterexample is None and r.roa_level > 0
    assert check_certificate(json.loads(json.dumps(r.certificate))).success
    # the per-mode radius says "unstable" (rho > 1 for the active mode) -- information only
    assert any(m["mode"] == "active" and m["spectral_radius"] > 1 for m in r.mode_radii)


def test_one_sample_delay_fails_with_a_verified_replayed_orbit(one_sample_delay):
    _, r = one_sample_delay
    assert r.status is Status.FAILS
    cx = r.counterexample
    assert cx["kind"] == "periodic orbit" and cx["verified"] and cx["attracting"]
    assert cx["period"] == len(cx["cells"]) == len(cx["states"])
    assert cx["amplitude"]["current"] == pytest.approx(10.0)  # chatters at the current limit
    assert cx["inside_envelope"] is True  # prescribed performance kept, 0.1 rad envelope
    assert cx["replay"]["replayed"] and cx["replay"]["max_relative_distance"] < 1e-5


def test_validation_holds_where_the_certificate_covers(paper, exact_velocity):
    o, r = exact_velocity
    v = validate_sampled(paper, o, r.certificate, duration=0.6, spread=4)
    assert v.status is Status.HOLDS, v.message
    assert v.judged_fraction >= MIN_JUDGED_FRACTION
    assert all(run.converged for run in v.runs)


def test_validation_fails_on_the_saturated_oscillation(paper, one_sample_delay, exact_velocity):
    o, r = one_sample_delay
    v = validate_sampled(paper, o, r.certificate, duration=0.6, spread=4)
    assert v.status is Status.FAILS and any(run.oscillating for run in v.runs)
    # samples are judged only against the certificate of the loop being simulated
    with pytest.raises(InputError, match="not the certificate of the loop"):
        validate_sampled(paper, o, exact_velocity[1].certificate, duration=0.6, spread=4)


def test_cli_certify_sampled_json_and_check_cert(tmp_path, paper, shared_analyses):
    # shared_analyses: the two certify runs below differ only in --gate (the exit code and the JSON are tested here,
    # the analyses above), so the second one reuses the session's analyses of these options
    out = tmp_path / "s.json"
    # issue 22: the exit code follows --gate; for the paper's own options both claims hold (the design verdict by
    # its sampled-performance certificate: invariant set + transient, re-checked exactly)
    # --no-margins: the brackets (minutes) are tested in test_performance_margins.py; here the exit code and the JSON
    res = runner.invoke(app, ["certify", "--sampled", "--velocity", "exact", "--delay", "0", "-o", str(out), "--json",
                              "--no-margins"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    top = json.loads(res.output)["sampled"]
    assert top["verdict"] == top["performance"]["verdict"] == "holds"
    assert top["performance"]["certificate"]["covers"] == "all t >= 0" and top["performance"]["certificate"]["valid"]
    assert top["gate"]["claims"] == ["Prescribed performance (DSP rate)"]
    res = runner.invoke(app, ["certify", "--sampled", "--velocity", "exact", "--delay", "0", "-o", str(out), "--json",
                              "--force", "--gate", "Sampled stability (at rest)", "--no-margins"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)["sampled"]["stability"]
    assert d["verdict"] == "holds" and d["counterexample"] is None
    assert set(d["certificate"]) >= {"domain", "roa_level"} and d["certificate"]["roa_level"] > 0
    assert set(d["critical_rate_hz"]) >= {"certified_from", "refuted_up_to"}
    res = runner.invoke(app, ["check-cert", str(out)], catch_exceptions=False)
    assert res.exit_code == 0 and "valid" in res.output.splitlines()[-1]
    # bound to another gain set: invalid for that use
    other = tmp_path / "other.toml"
    other.write_text(Path(__file__).resolve().parents[1].joinpath("ppmc_verify/data/paper-pmsm.toml").read_text()
                     .replace("k1 = 1600", "k1 = 1700"))
    res = runner.invoke(app, ["check-cert", str(out), "--gainset", str(other)], catch_exceptions=False)
    assert res.exit_code == 1


def test_cli_bad_sampled_options_are_one_line_exit_2():
    res = runner.invoke(app, ["certify", "--sampled", "--gate", "Theorem 9"])
    assert res.exit_code == 2 and "--gate" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["certify", "--sampled", "--velocity", "magic"])
    assert res.exit_code == 2 and "velocity" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["certify", "--delay", "1"])
    assert res.exit_code == 2 and "--sampled" in res.output


def test_an_encoder_gain_set_is_never_decided_on_the_map_without_quantisation():
    """velocity = "encoder": the sampled map is the backward difference without the quantiser, so neither its
    certificate nor its orbits decide "Sampled stability (at rest)" for the loop as simulate runs it."""
    from ppmc_verify.sampled.analysis import analyse_sampled
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.verdicts import sampled_data

    gs = default_gainset().with_updates({"implementation.velocity": "encoder",
                                         "controller.sample_rate": 2000.0})  # bd holds from 1538 Hz on the map
    res = analyse_sampled(gs, options_for(gs), starts=10, steps=300, escape=False)
    assert res.status is Status.NOT_ESTABLISHED and "quantis" in res.message, res.message
    v = sampled_data(None, [("gain set's own options", res)])
    assert v.status is Status.NOT_ESTABLISHED, v.reason
