"""The (29) rows of ``ppmc-verify check``: the LMI synthesis results as condition-table rows.

Presentation only: the admissible row shows the verdict rule of :func:`ppmc_verify.verdicts.lmi_29`, it does
not repeat it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

from ppmc_verify.status import Status
from ppmc_verify.verdicts import ADMISSIBLE, lmi_29

if TYPE_CHECKING:
    from ppmc_verify.lmi.synthesis import SynthesisResult
    from ppmc_verify.theory.conditions import ConditionResult

VARIANT_LABELS = {
    "literal": "(29) as printed, Omega_0 in R^3",
    "restricted-pd": "(29), Omega_0 in R^2 x {0}, PD multipliers",
    "restricted-jr": "(29), Omega_0 in R^2 x {0}, J&R multipliers",
    "common": "common quadratic V (baseline)",
}

LMI_NOTES = (
    "(29) rows: each LMI variant is solved with cvxpy + Clarabel and a found certificate is re-checked exactly "
    "in rational arithmetic; only solver status 'optimal' followed by a passed exact check counts as 'holds'.",
    "(29) admissible holds when the restricted variant (Omega_0 in R^2 x {0}, interpretation 4) is certified with "
    "PD or J&R nonnegative-entry multipliers (interpretation 6); the literal and common rows are informational.",
)


def lmi_rows(results: "Mapping[str, SynthesisResult]") -> list["ConditionResult"]:
    """Table rows (equation "(29)") for the LMI results: one per variant (informational) and the admissible row.

    The admissible row's status is :func:`lmi_29`'s -- the table shows the verdict rule, it does not repeat it.
    """
    from ppmc_verify.theory.conditions import ConditionResult

    rows = [ConditionResult(equation="(29)", name=VARIANT_LABELS.get(v, v), status=r.status, value=r.margin, required=0.0,
                            margin=r.margin, strict=True, in_verdict=False, detail=f"{v}: {r.message}")
            for v, r in results.items()]
    v29 = lmi_29(results)
    margins = [results[v].margin for v in ADMISSIBLE if v in results and results[v].status is Status.HOLDS
               and results[v].margin is not None]
    rows.append(ConditionResult(equation="(29)", name="(29) admissible certificate exists", status=v29.status,
                                value=max(margins) if margins else None, required=0.0,
                                margin=max(margins) if margins else None, strict=True, in_verdict=True, detail=v29.reason))
    return rows


__all__ = ["LMI_NOTES", "lmi_rows"]
