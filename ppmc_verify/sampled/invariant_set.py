"""The robust invariant set of the asymptotic loop for "Prescribed performance (DSP rate)" (issue 22): synthesis
(:mod:`ppmc_verify.lmi.invariant`), the certificate document (:mod:`ppmc_verify.certificate.performance`) and the
exact check (:mod:`ppmc_verify.checker.performance_cert`), believed only when the check passes."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any


def invariant_certificate(gs_run: Any, opts: Any, T0: Fraction) -> tuple[dict[str, Any] | None, Any, str]:
    """(document, checker result, message): the robust invariant set of the asymptotic loop, believed only after
    the exact check; (None, None, why) when no candidate was found or the check refused it."""
    from ppmc_verify.certificate.performance import performance_certificate
    from ppmc_verify.checker.dispatch import check_certificate
    from ppmc_verify.lmi.invariant import synthesise

    try:
        sol = synthesise(gs_run.normalised(), opts.to_dict(), T0=T0)
    except Exception as exc:  # noqa: BLE001 - a failed synthesis is no proof, never a crash of the verdict
        return None, None, f"invariant-set synthesis failed ({type(exc).__name__}: {exc})"
    if not sol.ok:
        return None, None, sol.message
    import json

    doc = json.loads(json.dumps(performance_certificate(gs_run, opts, sol)))
    res = check_certificate(doc)
    if not res.success:
        return None, res, f"the invariant-set candidate was refused by the exact check ({res.message})"
    return doc, res, f"robust invariant set certified (|e| <= {sol.e_extent:.4g} rad at the samples)"


def certificate_T0(gs: Any) -> Fraction:
    """The time from which the invariant set's cell test is made: the settling time 5/min(a1, a2) of (7) (the
    envelope within 0.7 % of p_inf), rounded up to a millisecond."""
    return Fraction(math.ceil(5.0 / min(gs.performance.p1.a, gs.performance.p2.a) * 1000), 1000)


__all__ = ["invariant_certificate", "certificate_T0"]
