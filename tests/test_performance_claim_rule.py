"""The claim rule of "Prescribed performance (DSP rate)" (verdicts.performance) against the evidence it is given.

Written after a defect: the stage proved the claim (invariant set + transient, exact check passed) but the rule
read a key the stage did not write, so the report said "not established" next to a reason that said "proved".
The rule must say holds exactly when a certificate that covers all t >= 0 passed the exact check, fails exactly
with a verified counterexample, and neither for a partial proof or an unchecked file.
"""

from __future__ import annotations

import pytest

from ppmc_verify.sampled.performance import ActuatorAuthority, PerformanceResult
from ppmc_verify.status import Status
from ppmc_verify.verdicts import performance

AUTH = ActuatorAuthority(holds=True, b_i_max=31250.0, worst_load=8000.0, reference_need=11.6, friction_need=334.1,
                         margin=22904.0, message="holds")


def _res(certificate=None, counterexample=None, status=Status.NOT_ESTABLISHED):
    return PerformanceResult(status=status, reason="r", authority=AUTH, horizon_s=1.0, certificate=certificate,
                             counterexample=counterexample)


@pytest.mark.parametrize("cert, want", [
    ({"covers": "all t >= 0", "valid": True}, Status.HOLDS),
    ({"covers": "all t >= 0", "valid": False}, Status.NOT_ESTABLISHED),  # the exact check did not pass
    ({"covers": "all t >= 0"}, Status.NOT_ESTABLISHED),  # no check recorded: never believed
    ({"covers": "all t >= 0", "valid": "yes"}, Status.NOT_ESTABLISHED),  # only a real True counts
    ({"covers": "asymptotic loop only (partial proof)", "valid": True}, Status.NOT_ESTABLISHED),  # no transient
    (None, Status.NOT_ESTABLISHED),
])
def test_holds_only_with_a_checked_certificate_of_the_whole_claim(cert, want) -> None:
    # the stage's own status word is not evidence: the rule reads the certificate
    assert performance(_res(cert, status=Status.HOLDS)).status is want


def test_a_verified_counterexample_fails_and_outranks_a_certificate() -> None:
    cx = {"verified": True, "t_star": 5.0, "t_exit": 1.4}
    assert performance(_res(counterexample=cx)).status is Status.FAILS
    assert performance(_res({"covers": "all t >= 0", "valid": True}, cx)).status is Status.FAILS
    assert performance(_res(counterexample={**cx, "verified": False})).status is Status.NOT_ESTABLISHED
