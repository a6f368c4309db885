"""The certify stage: LMI synthesis of (29), export, and the exact check of the written file.

Behind ``ppmc-verify certify``: the variants of (29) are tried in order
(:data:`AUTO_ORDER`), the first certificate found is built in the file format
(:mod:`ppmc_verify.certificate.format`) and believed only when the trusted
checker accepts the *serialised* document -- "certified" means found **and**
passed that check.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from ppmc_verify.certificate.format import Certificate, build_certificate
from ppmc_verify.checker import core as ck
from ppmc_verify.errors import InputError
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import GainSet, default_gainset


AUTO_ORDER = ("restricted-jr", "restricted-pd", "literal", "common")


PWA_AUTO_ORDER = ("nonneg", "pd", "common")


def _condition_28(gs: GainSet) -> dict[str, Any]:
    try:
        from ppmc_verify.theory.conditions import check_conditions
    except ImportError:  # pragma: no cover
        return {"evaluated": False, "note": "ppmc_verify.theory.conditions is not available; (28) not evaluated"}
    rep = check_conditions(gs, fixes=False)
    rows = [r for r in rep.rows if r.equation == "(28)"]
    sig = [r for r in rep.rows if r.equation == "(17)"]
    return {
        "evaluated": True,
        "holds": all(r.holds for r in rows),
        "m": rep.m,
        "rows": [{"i": r.i, "status": r.status.value, "margin": r.margin, "worst_t": None if r.worst_t is None or
                  math.isinf(r.worst_t) else r.worst_t} for r in rows],
        "sigma_nonnegative_(17)": all(r.holds for r in sig),
        "note": "Theorem 2 needs (28) and (29); this certificate covers (29) only. The J&R multipliers are "
        "valid only where sigma_i(t) >= 0, i.e. where (17) holds.",
    }


@dataclass(frozen=True, kw_only=True)
class CertifyOutcome:
    """Result of :func:`certify`: status HOLDS iff a certificate was found and passed the exact check."""

    status: Status
    message: str
    variant: str | None
    results: dict[str, Any] = field(default_factory=dict)
    certificate: Certificate | None = None
    check: ck.CheckResult | None = None

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS


def certify(gainset: GainSet | None = None, *, variant: str = "auto", pwa: Any = None) -> CertifyOutcome:
    """Synthesise, export and exactly check a certificate of (29) (or of a PWA system from a file)."""
    from ppmc_verify import lmi
    from ppmc_verify.theory.model import build_model

    if pwa is not None:
        allowed = ("auto",) + PWA_AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: for --pwa must be one of {', '.join(allowed)}")
        order = PWA_AUTO_ORDER if variant == "auto" else (variant,)
        results = {}
        for v in order:
            results[v] = lmi.synthesize_common(pwa, variant="common") if v == "common" else lmi.synthesize(pwa, multipliers=v)
            if results[v].success:
                break
        gs = None
    else:
        allowed = ("auto",) + AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: must be one of {', '.join(allowed)}")
        gs = gainset if gainset is not None else default_gainset()
        model = build_model(gs)
        order = AUTO_ORDER if variant == "auto" else (variant,)
        results = {v: lmi.synthesize_ppmc(model, v) for v in order}
    chosen = next((v for v in order if v in results and results[v].success), None)
    tried = {v: f"{r.status.value}: {r.message}" for v, r in results.items()}
    if chosen is None:
        msgs = "; ".join(f"{v}: {r.status.value} ({r.message})" for v, r in results.items())
        return _not_certified(msgs, results)
    cert = build_certificate(results[chosen], gainset=gs, pwa=pwa, condition_28=_condition_28(gs) if gs else None,
                             variants_tried=tried)
    check = ck.check_certificate(json.loads(cert.to_json()))  # check what is written, not what is in memory
    if not check.success:
        return CertifyOutcome(status=Status.NOT_ESTABLISHED, message=f"{chosen}: exported certificate fails the "
                              f"exact check: {check.message}", variant=chosen, results=results, certificate=cert, check=check)
    return CertifyOutcome(status=Status.HOLDS, message=f"certified ({chosen}): {results[chosen].message}",
                          variant=chosen, results=results, certificate=cert, check=check)


def _not_certified(msgs: str, results: dict[str, Any]) -> CertifyOutcome:
    status = Status.FAILS if all(r.status is Status.FAILS for r in results.values()) else Status.NOT_ESTABLISHED
    return CertifyOutcome(status=status, message=f"not certified: {msgs}", variant=None, results=results)
