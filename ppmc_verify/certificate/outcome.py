"""The result of certifying (29): :class:`CertifyOutcome` (the certify stage's result type).

It lives with the certificate it carries, before the stages that read it: the certify stage
(:mod:`ppmc_verify.pipeline.certify`) fills it, the verdicts (:func:`ppmc_verify.verdicts.certificate`)
judge it -- neither imports the other.
"""

from __future__ import annotations

from ppmc_verify.jsoncodec import JsonResult

from dataclasses import dataclass, field
from typing import Any

from ppmc_verify.certificate.document import Certificate
from ppmc_verify.checker import core as ck
from ppmc_verify.status import Status

__all__ = ["CertifyOutcome"]


@dataclass(frozen=True, kw_only=True)
class CertifyOutcome(JsonResult):
    """Result of :func:`ppmc_verify.pipeline.certify.certify`: status HOLDS iff a certificate was found and passed the exact check."""

    status: Status
    message: str
    variant: str | None
    results: dict[str, Any] = field(default_factory=dict)
    certificate: Certificate | None = None
    check: ck.CheckResult | None = None
    conditions: Any = None
    """The conditions stage's report for the gain set (``None`` for a PWA system): the Certificate claim's
    hypotheses are read from it (:func:`ppmc_verify.verdicts.loop_hypotheses`)."""

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS
