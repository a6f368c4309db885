"""Theorems 1 and 2 as one verdict table: the gain conditions plus the LMI rows of (29).

The conditions stage decides (17), sigma1 + sigma2 >= 0 and (28); the LMI stage
decides (29) under each interpretation.  This module only joins their results:

* every LMI variant gets a row (equation "(29)") so the table shows which
  interpretation succeeded and why the others failed (design.md notes 4, 6, 7);
* one further row, "(29) admissible", enters the verdict: it holds when a
  certificate was found *and* passed the exact check for Omega_0 restricted to
  R^2 x {0} (note 4) with either multiplier form (note 6).  The literal
  variant (singular P_0 in R^3) and the common quadratic baseline are shown but
  are informational: the first cannot hold for any gains, the second answers
  whether the piecewise form was needed.
"""

from __future__ import annotations

from collections.abc import Mapping

from ppmc_verify.theory.conditions import ConditionResult, ConditionsReport, check_conditions
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.lmi import SynthesisResult, certify_variants
from ppmc_verify.theory.model import Model, build_model
from ppmc_verify.status import Status

#: Variants whose certificate establishes (29) (design.md notes 4 and 6).
ADMISSIBLE = ("restricted-jr", "restricted-pd")

_LABEL = {
    "literal": "(29) as printed, Omega_0 in R^3",
    "restricted-pd": "(29), Omega_0 in R^2 x {0}, PD multipliers",
    "restricted-jr": "(29), Omega_0 in R^2 x {0}, J&R multipliers",
    "common": "common quadratic V (baseline)",
}

NOTES = (
    "(29) rows: each LMI variant is solved with cvxpy + Clarabel and a found certificate is re-checked exactly "
    "in rational arithmetic; only solver status 'optimal' followed by a passed exact check counts as 'holds'.",
    "(29) admissible holds when the restricted variant (Omega_0 in R^2 x {0}, design note 4) is certified with "
    "PD or J&R nonnegative-entry multipliers (note 6); the literal and common rows are informational.",
)


def lmi_rows(results: Mapping[str, SynthesisResult]) -> list[ConditionResult]:
    """Condition rows for the LMI results of :func:`ppmc_verify.lmi.synthesis.certify_variants`."""
    rows = []
    for variant, r in results.items():
        rows.append(
            ConditionResult(
                equation="(29)",
                name=_LABEL.get(variant, variant),
                status=r.status,
                value=r.margin,
                required=0.0,
                margin=r.margin,
                strict=True,
                in_verdict=False,
                detail=f"{variant}: {r.message}",
            )
        )
    certified = [v for v in ADMISSIBLE if v in results and results[v].status is Status.HOLDS]
    if certified:
        best = results[certified[0]]
        status, detail = Status.HOLDS, f"certified by {certified[0]} ({best.message})"
    elif any(v in results and results[v].status is Status.NOT_ESTABLISHED for v in ADMISSIBLE):
        status, detail = Status.NOT_ESTABLISHED, "no admissible variant certified; a solve gave no usable answer"
    else:
        status, detail = Status.FAILS, "no admissible variant is feasible: " + "; ".join(
            f"{v}: {results[v].message}" for v in ADMISSIBLE if v in results
        )
    margins = [results[v].margin for v in certified if results[v].margin is not None]
    rows.append(
        ConditionResult(
            equation="(29)",
            name="(29) admissible certificate exists",
            status=status,
            value=max(margins) if margins else None,
            required=0.0,
            margin=max(margins) if margins else None,
            strict=True,
            in_verdict=True,
            detail=detail,
        )
    )
    return rows


def check_theorems(model: Model | GainSet, *, lmi: bool = True) -> ConditionsReport:
    """The verdict table of Theorems 1 and 2: :func:`check_conditions` plus the (29) rows.

    Parameters
    ----------
    model
        The model (or gain set) to check.
    lmi
        Solve the LMIs (29); without it the report has the gain conditions only.
    """
    m = model if isinstance(model, Model) else build_model(model)
    report = check_conditions(m)
    if not lmi:
        return report
    return report.with_rows(lmi_rows(certify_variants(m)), notes=NOTES)
