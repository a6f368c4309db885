"""Claims that state their hypotheses (issue 20): a failed hypothesis shows in the verdict.

Two measured cases on gain sets the tool was never tuned on, each checked against an independent
hand evaluation of the paper's formulas (numpy on a dense grid, or the closed form at t = 0):

* (17) failing on a transient interval (σ_2 < 0 for a few ms) while the LMIs (29) are certified:
  the certificate of (29) stays valid for the PWA system (27), but the claim about the loop rests
  on (17) for the Johansson–Rantzer multipliers (docs/interpretations.md, item 6), so the
  Certificate claim must not say "holds".
* h1(0) < 0 (e(0) outside the envelope): Theorem 1's conclusion (the envelope for all t ≥ 0)
  fails at t = 0 with that witness.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppmc_verify import verdicts as V
from ppmc_verify.status import Status
from ppmc_verify.theory.conditions import check_conditions
from ppmc_verify.theory.gainset import default_gainset

# p2 decays faster than the observer bound ε (a2 = 3000/s > L = 1200/s) and δ0 is large:
# σ_2 = l1 l2 p2 + (l1 + l2) ṗ2 + p̈2 - ε dips below 0 for t ≈ 0.6 … 3.5 ms, positive before and after.
TRANSIENT_17 = {"performance.p2.a": 3000.0, "disturbance.delta0": 5.0e5}
OUTSIDE_ENVELOPE = {"initial.theta": -3.0}  # e(0) = θ(0) - θ_d(0) = -3 - 1.5π < -p1(0) = -(2π + 0.1)


def _sigma(gs, i: int, t: np.ndarray) -> np.ndarray:
    """σ_i(t) of (25) by hand from the gain set's numbers (independent of the conditions stage)."""
    c, d = gs.controller, gs.disturbance
    p = gs.performance.p1 if i == 1 else gs.performance.p2
    ex = np.exp(-p.a * t)
    pv, dp, ddp = p.p0 * ex + p.p_inf, -p.a * p.p0 * ex, p.a ** 2 * p.p0 * ex
    eps = (d.delta0 - d.delta1 / c.L) * np.exp(-c.L * t) + d.delta1 / c.L
    return c.l1 * c.l2 * pv + (c.l1 + c.l2) * dp + ddp - eps


@pytest.fixture(scope="module")
def transient():
    from ppmc_verify.pipeline.certify import certify

    gs = default_gainset().with_updates(TRANSIENT_17)
    cond = check_conditions(gs, fixes=False)
    return gs, cond, certify(gs)


def test_the_transient_case_is_what_it_claims_to_be(transient) -> None:
    gs, cond, outcome = transient
    t = np.linspace(0.0, 0.05, 200_001)
    s2 = _sigma(gs, 2, t)
    neg = t[s2 < 0]
    assert s2[0] > 0 and s2[-1] > 0 and neg.size  # negative on an interior interval only
    assert 3e-4 < neg.min() < neg.max() < 5e-3
    assert _sigma(gs, 1, t).min() > 0
    # the LMIs (29) do not involve p_i, δ0, δ1, L: the paper's gains k, l stay certified
    assert outcome.status is Status.HOLDS and outcome.check is not None and outcome.check.success


def test_certificate_claim_names_a_failed_17(transient) -> None:
    gs, cond, outcome = transient
    v = V.evaluate(conditions=cond, certify=outcome)["Certificate"]
    assert v.status is not Status.HOLDS
    assert v.status is Status.NOT_ESTABLISHED  # a failed hypothesis is no witness against the conclusion
    assert "(17)" in v.reason and "i = 2" in v.reason
    parts = {p.claim: p for p in v.parts}
    hyp = parts["hypothesis (17), i = 2"]
    assert hyp.status is Status.FAILS
    # the certificate itself is still valid for the PWA system (27): its exact check holds
    assert parts["exact check of the written certificate"].status is Status.HOLDS
    assert "(27)" in v.reason
    # the stated witness time is one where σ_2 < 0 by the hand evaluation
    row = next(r for r in cond.rows if r.equation == "(17)" and r.i == 2)
    t_w = float(row.witness_t)
    assert _sigma(gs, 2, np.array([t_w]))[0] < 0
    assert f"{t_w * 1e3:.4g} ms" in v.reason
    # the certify command's own call (no conditions argument): the outcome carries the conditions stage
    assert V.certificate(outcome).status is Status.NOT_ESTABLISHED
    # Theorem 2 rests on the same certificate: never "holds" when its hypothesis fails
    assert V.evaluate(conditions=cond, certify=outcome)["Theorem 2"].status is not Status.HOLDS


def test_certificate_claim_still_holds_when_17_holds() -> None:
    """The paper's gain set: (17) holds, the certificate claim holds (behaviour unchanged)."""
    from ppmc_verify.pipeline.certify import certify

    gs = default_gainset()
    cond = check_conditions(gs, fixes=False)
    out = certify(gs, variant="restricted-jr")
    v = V.evaluate(conditions=cond, certify=out)["Certificate"]
    assert v.status is Status.HOLDS
    assert {p.claim: p.status for p in v.parts}["hypothesis (17), i = 2"] is Status.HOLDS


def test_theorem1_fails_at_t0_when_e0_is_outside_the_envelope() -> None:
    gs = default_gainset().with_updates(OUTSIDE_ENVELOPE)
    cond = check_conditions(gs, fixes=False)
    h1_hand = gs.initial.theta - gs.reference.amplitude * math.cos(0.0) + gs.performance.p1.p0 + gs.performance.p1.p_inf
    assert h1_hand < 0
    v = V.theorem1(cond)
    assert v.status is Status.FAILS
    assert "t = 0" in v.reason and "h1(0)" in v.reason
    assert f"{h1_hand:.4g}" in v.evidence
    # (17) itself holds for these gains: the failure is the conclusion at t = 0, not a condition
    assert all(r.status is Status.HOLDS for r in cond.rows if r.equation == "(17)")


def test_theorem1_outside_C_bar_but_inside_the_envelope_stays_not_established() -> None:
    """φ1(0) < 0 with h1(0), h2(0) > 0: x(0) ∉ C̄, but e(0) is inside the envelope: no witness, not established."""
    gs = default_gainset().with_updates({"initial.omega": -4000.0})
    cond = check_conditions(gs, fixes=False)
    vals = {r.name.split(" ")[0]: r.value for r in cond.rows if r.equation == "initial"}
    assert vals["h1(0)"] > 0 and vals["h2(0)"] > 0 and vals["phi1(0)"] < 0
    assert V.theorem1(cond).status is Status.NOT_ESTABLISHED


def test_check_command_decides_the_same(tmp_path) -> None:
    """`ppmc-verify check` (run_check) on the outside-the-envelope gain set says fails with t = 0."""
    from ppmc_verify.pipeline.check import run_check

    res = run_check(default_gainset().with_updates(OUTSIDE_ENVELOPE), lmi=False)
    assert res.verdicts["Theorem 1"].status is Status.FAILS
