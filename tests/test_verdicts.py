"""The verdicts stage: each rule fed false inputs it must reject, and the (29) rows against the exact checker."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ppmc_verify.checker import core as checker
from ppmc_verify.certificate.format import build_certificate
from ppmc_verify.theory.conditions import check_conditions
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.lmi import certify_variants
from ppmc_verify.theory.model import build_model
from ppmc_verify.status import Status
from ppmc_verify import verdicts as V
from ppmc_verify.pipeline.check import run_check
from ppmc_verify.pipeline.lmi_rows import lmi_rows
from ppmc_verify.verdicts import ADMISSIBLE, Missing


@pytest.fixture(scope="module")
def paper():
    gs = default_gainset()
    model = build_model(gs)
    return gs, model, certify_variants(model)


def test_admissible_row_agrees_with_the_exact_checker(paper) -> None:
    gs, _, results = paper
    rows = lmi_rows(results)
    admissible = [r for r in rows if r.in_verdict]
    assert len(admissible) == 1
    # Independent evidence: export every admissible certificate and re-check it with the
    # solver-free checker from the JSON alone.
    exact_ok = []
    for v in ADMISSIBLE:
        if results[v].status is Status.HOLDS:
            cert = build_certificate(results[v], gainset=gs)
            exact_ok.append(checker.check_certificate(json.loads(cert.to_json())).success)
    assert (admissible[0].status is Status.HOLDS) == any(exact_ok)


def test_literal_variant_never_enters_the_verdict(paper) -> None:
    _, _, results = paper
    rows = lmi_rows(results)
    literal = [r for r in rows if r.detail.startswith("literal:")]
    assert literal and not literal[0].in_verdict
    # interpretation 4: P0 = F0^T T F0 is singular for every T, so the literal LMIs cannot hold
    assert literal[0].status is Status.FAILS


def test_check_joins_conditions_and_29_and_decides_both_theorems(paper) -> None:
    _, model, results = paper
    res = run_check(model)
    gains_only = check_conditions(model)
    # the gain-condition rows are unchanged by the join; one admissible (29) row enters the table's verdict
    assert res.table.rows[: len(gains_only.rows)] == gains_only.rows
    assert [v.claim for v in res.verdicts] == ["Theorem 1", "Theorem 2"]
    # the paper's configuration, pinned from the stage results: (17) margins positive, x(0) inside, (28) negative
    assert all(r.margin > 0 for r in gains_only.rows if r.equation == "(17)")
    assert all(r.margin < 0 for r in gains_only.rows if r.equation == "(28)")
    assert res.verdicts["Theorem 1"].status is Status.HOLDS
    assert res.verdicts["Theorem 2"].status is Status.FAILS
    assert not res.success


def test_check_cli_json_has_29_rows() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "ppmc_verify.cli", "check", "--json"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 1, out.stderr  # the paper's configuration: Theorem 2 fails
    data = json.loads(out.stdout)
    eqs = [c["equation"] for c in data["conditions"]]
    assert "(29)" in eqs and "(28)" in eqs and "(17)" in eqs
    assert (out.returncode == 0) == (data["verdict"] == "holds")


def test_table_headers_keep_their_units() -> None:
    # Rich parses headers as markup: "[s]" is its strikethrough tag and vanished once
    def run(*args: str) -> str:
        return subprocess.run([sys.executable, "-m", "ppmc_verify.cli", *args], capture_output=True, text=True,
                              timeout=300, env={**__import__("os").environ, "COLUMNS": "250"}).stdout

    assert "worst t [s]" in run("check", "--no-lmi")
    out = run("simulate", "--case", "I", "--controller", "baseline")
    assert "[rad]" in out and "[s]" in out


def test_version_flag() -> None:
    from ppmc_verify import __version__

    out = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "--version"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == f"ppmc-verify {__version__}"


# --------------------------------------------------------------------------- each rule against false inputs
#
# Synthetic stage results (real result types, invented numbers): every rule must refuse to say
# "holds" without its evidence, and must say "fails" only with a witness.

from dataclasses import replace as _replace
from types import SimpleNamespace

from ppmc_verify.theory.conditions import ConditionResult


@pytest.fixture(scope="module")
def cond():
    return check_conditions(build_model(default_gainset()), fixes=False)


def _with(cond, equation: str, i: int | None, status: Status, margin: float):
    rows = tuple(_replace(r, status=status, margin=margin) if (r.equation == equation and r.i == i) else r for r in cond.rows)
    return _replace(cond, rows=rows)


def test_theorem1_fails_only_on_a_failing_17_row(cond) -> None:
    assert V.theorem1(cond).status is Status.HOLDS
    bad = _with(cond, "(17)", 2, Status.FAILS, -1.0)
    v = V.theorem1(bad)
    assert v.status is Status.FAILS and "i = 2" in v.reason
    undecided = _with(cond, "(17)", 1, Status.NOT_ESTABLISHED, 0.0)
    assert V.theorem1(undecided).status is Status.NOT_ESTABLISHED


def test_theorem1_outside_C_bar_is_not_established_never_fails(cond) -> None:
    outside = _replace(cond, x0_in_C_bar=False)
    v = V.theorem1(outside)
    assert v.status is Status.NOT_ESTABLISHED and "outside" in v.reason
    assert V.theorem1(Missing("conditions stage failed: boom")).status is Status.NOT_ESTABLISHED


def test_x0_rule_is_strict_as_theorem_1_states() -> None:
    """On the boundary of C̄ (h1(0) = 0 exactly) Theorem 1's hypothesis ("positive") does not hold."""
    from ppmc_verify.theory.cbar import barrier_values, in_C_bar

    model = build_model(default_gainset())
    p1 = model.p1.p0 + model.p1.p_inf  # p1(0) of (7)
    x1 = -p1  # h1(0) = x1 + p1(0) = 0
    assert barrier_values(model, x1, 0.0)["h1(0)"] == 0.0
    assert not in_C_bar(model, x1, 0.0)
    assert in_C_bar(model, 0.0, 0.0)  # e = 0, ė = 0 is inside for the paper's p_i


def _synth(status: Status, margin: float | None = 0.5, message: str = "m"):
    return SimpleNamespace(status=status, margin=margin, message=message, success=status is Status.HOLDS)


def test_29_needs_an_admissible_variant() -> None:
    only_informational = {"literal": _synth(Status.FAILS), "common": _synth(Status.HOLDS),
                          "restricted-jr": _synth(Status.FAILS), "restricted-pd": _synth(Status.FAILS)}
    assert V.lmi_29(only_informational).status is Status.FAILS  # a common V is not a certificate of (29)
    undecided = {**only_informational, "restricted-pd": _synth(Status.NOT_ESTABLISHED)}
    assert V.lmi_29(undecided).status is Status.NOT_ESTABLISHED
    assert V.lmi_29({}).status is Status.NOT_ESTABLISHED
    ok = {**only_informational, "restricted-pd": _synth(Status.HOLDS)}
    assert V.lmi_29(ok).status is Status.HOLDS


def _outcome(status: Status, variant: str | None, check_ok: bool | None):
    check = None if check_ok is None else SimpleNamespace(success=check_ok, message="exact check")
    cert = SimpleNamespace(data={"normalised_margin": 0.01}) if variant else None
    return SimpleNamespace(status=status, message="msg", variant=variant, results={}, certificate=cert, check=check)


def test_certificate_needs_the_exact_check_and_an_admissible_variant() -> None:
    assert V.certificate(_outcome(Status.HOLDS, "restricted-jr", True)).status is Status.HOLDS
    assert V.certificate(_outcome(Status.HOLDS, "restricted-jr", False)).status is Status.NOT_ESTABLISHED
    assert V.certificate(_outcome(Status.HOLDS, "restricted-jr", None)).status is Status.NOT_ESTABLISHED
    v = V.certificate(_outcome(Status.HOLDS, "common", True))
    assert v.status is Status.NOT_ESTABLISHED and "does not establish" in v.reason
    # a PWA file: every variant's LMIs are the claim
    assert V.certificate(_outcome(Status.HOLDS, "common", True), admissible=None).status is Status.HOLDS
    assert V.certificate(_outcome(Status.FAILS, None, None)).status is Status.FAILS


def test_theorem2_needs_28_and_29(cond) -> None:
    holds29 = V.Verdict(claim="(29)", status=Status.HOLDS, reason="ok")
    no29 = V.Verdict(claim="(29)", status=Status.NOT_ESTABLISHED, reason="not solved")
    good = _with(_with(cond, "(28)", 1, Status.HOLDS, 1.0), "(28)", 2, Status.HOLDS, 1.0)
    assert V.theorem2(good, holds29).status is Status.HOLDS
    assert V.theorem2(good, no29).status is Status.NOT_ESTABLISHED
    assert V.theorem2(cond, holds29).status is Status.FAILS  # the paper's (28) margins are negative


def _run(diverged=False, violation=0.0, entry=0.01, inside=False, d_ok=True):
    import numpy as np

    t = np.linspace(0, 1, 11)
    m = SimpleNamespace(diverged=diverged, diverged_at=0.5 if diverged else None, first_entry_time=entry, starts_inside=inside,
                        violation_fraction=violation, max_violation=0.1 if violation else 0.0,
                        d_within_delta0=d_ok, d_dot_within_delta1=d_ok)
    return SimpleNamespace(metrics=m, t=t, e=np.zeros_like(t), p1=np.ones_like(t), p2=np.ones_like(t))


def test_simulation_fails_only_on_a_simulated_violation() -> None:
    good = {c: _run() for c in ("I", "II", "III")}
    assert V.simulation(good).status is Status.HOLDS
    assert V.simulation({**good, "II": _run(violation=0.01)}).status is Status.FAILS
    assert V.simulation({**good, "III": _run(diverged=True)}).status is Status.FAILS
    assert V.simulation({**good, "I": _run(entry=None)}).status is Status.FAILS
    assert V.simulation({**good, "I": Missing("run failed")}).status is Status.NOT_ESTABLISHED
    assert V.simulation(Missing("simulation stage skipped")).status is Status.NOT_ESTABLISHED
    # a validation that was asked for but produced nothing is not silently ignored
    assert V.simulation(good, Missing("validation stage failed: boom")).status is Status.NOT_ESTABLISHED
    bad_val = SimpleNamespace(status=Status.FAILS, message="a run disagrees")
    assert V.simulation(good, bad_val).status is Status.FAILS


def test_simulation_validation_needs_each_loop_judged_by_its_own_certificate() -> None:
    """Issue 12: the continuous certificate on the continuous loop and the discrete one on the sampled loop."""
    good = {c: _run() for c in ("I", "II", "III")}
    ok = SimpleNamespace(status=Status.HOLDS, message="every judged sample agrees")
    fails = SimpleNamespace(status=Status.FAILS, message="spread 3: did not converge (oscillating)")
    ne = SimpleNamespace(status=Status.NOT_ESTABLISHED, message="judged fraction 10% (minimum 50%)")
    assert V.simulation(good, ok, ok).status is Status.HOLDS
    # the sampled loop locking into an oscillation fails the claim although the continuous certificate agrees
    v = V.simulation(good, ok, fails)
    assert v.status is Status.FAILS and "oscillating" in v.reason
    assert {p.claim: p.status for p in v.parts}["validation by simulation, sampled loop, discrete-time certificate"] \
        is Status.FAILS
    assert V.simulation(good, fails, ok).status is Status.FAILS
    # too few samples judged: never "holds"
    assert V.simulation(good, ok, ne).status is Status.NOT_ESTABLISHED
    assert V.simulation(good, ne, ok).status is Status.NOT_ESTABLISHED
    # asked for, produced nothing: not established
    assert V.simulation(good, ok, Missing("sampled verdict stage failed")).status is Status.NOT_ESTABLISHED
    assert V.validation_rule([]) is Status.NOT_ESTABLISHED


def test_sampled_data_per_mode_radii_are_information_only() -> None:
    """An unstable mode is neither a proof nor a counterexample (issue 12): without the verdict stage, not established."""
    rows = (SimpleNamespace(mode="active", configuration="full", spectral_radius=1.3, stable=False, critical_period=8e-4),
            SimpleNamespace(mode="baseline", configuration="full", spectral_radius=0.9, stable=True, critical_period=2e-3))
    modes = SimpleNamespace(status=Status.FAILS, message="active unstable", rows=rows)
    v = V.sampled_data(modes)
    assert v.status is Status.NOT_ESTABLISHED
    assert [p.status for p in v.parts] == [Status.SKIPPED, Status.SKIPPED] and "active" in v.parts[0].claim
    assert V.sampled_data(None).status is Status.NOT_ESTABLISHED


def test_sampled_data_follows_the_rule_on_the_verdict_stage() -> None:
    ok_check = SimpleNamespace(success=True)
    cert = SimpleNamespace(check=ok_check, certificate={"kind": "sampled"}, counterexample=None, roa_level=1e-4,
                           message="certified")
    orbit = {"kind": "periodic orbit", "period": 6, "verified": True, "inside_envelope": True,
             "amplitude": {"e": 0.03, "omega": 33.0, "current": 10.0}}
    cx = SimpleNamespace(check=None, certificate=None, counterexample=orbit, roa_level=None, message="orbit")
    neither = SimpleNamespace(check=None, certificate=None, counterexample=None, roa_level=None, message="nothing")
    both = SimpleNamespace(check=ok_check, certificate={"kind": "sampled"}, counterexample=orbit, roa_level=1e-4,
                           message="local certificate and an orbit")
    assert V.sampled_data(None, [("own", cert)]).status is Status.HOLDS
    assert V.sampled_data(None, [("own", cx)]).status is Status.FAILS
    assert "period 6" in V.sampled_data(None, [("own", cx)]).evidence
    assert V.sampled_data(None, [("own", neither)]).status is Status.NOT_ESTABLISHED
    assert V.sampled_data(None, [("own", both)]).status is Status.FAILS
    # a certificate that did not pass the exact check does not hold it
    bad = SimpleNamespace(check=SimpleNamespace(success=False), certificate={"kind": "sampled"}, counterexample=None,
                          roa_level=1e-4, message="rejected")
    assert V.sampled_data(None, [("own", bad)]).status is Status.NOT_ESTABLISHED
    # the gain set's own options decide; the other option sets are parts
    v = V.sampled_data(None, [("own", cert), ("one-sample delay", cx)])
    assert v.status is Status.HOLDS and [p.status for p in v.parts] == [Status.HOLDS, Status.FAILS]
    assert V.sampled_data(None, V.Missing("sampled verdict stage failed: boom")).status is Status.NOT_ESTABLISHED


def test_evaluate_overall_holds_only_if_all_hold(cond) -> None:
    vs = V.evaluate(conditions=cond)
    assert [v.claim for v in vs] == list(V.CLAIMS)
    assert vs.status is not Status.HOLDS  # nothing but the conditions ran
    assert vs["Certificate"].status is Status.NOT_ESTABLISHED and vs["Simulation"].status is Status.NOT_ESTABLISHED
