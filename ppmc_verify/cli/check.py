"""`ppmc-verify check`: the Theorem 1/2 gain conditions as a table, and the verdicts on both theorems.

The command presents :func:`ppmc_verify.pipeline.check.run_check`: the gain conditions of
:mod:`ppmc_verify.theory.conditions` plus the LMI rows "(29)", and the Theorem 1 and
Theorem 2 verdicts of :mod:`ppmc_verify.verdicts` (the same rules as the report).
Exit code 0 when both theorems hold, 1 otherwise, 2 on bad input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ppmc_verify.status import Status
if TYPE_CHECKING:  # the stages (cvxpy, pydantic, rich) are imported only when the command runs
    from rich.console import Console

    from ppmc_verify.theory.conditions import ConditionResult, ConditionsReport
    from ppmc_verify.verdicts import Verdicts
from ._app import GAINSET_ARG, JSON_OPT, Term, app, claims_of, console, edge, kv_table, load, print_json

_STYLE = {Status.HOLDS: "green", Status.FAILS: "red", Status.NOT_ESTABLISHED: "yellow", Status.SKIPPED: "dim"}


def _num(x: float | None) -> str:
    if x is None:
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.5g}"


def _verdict_cell(row: ConditionResult) -> str:
    text = row.status.value
    if not row.in_verdict:
        text += "*"
    return f"[{_STYLE.get(row.status, '')}]{text}[/]"


def render_report(report: ConditionsReport, out: Term | Console | None = None, verdicts: Verdicts | None = None,
                  after_theorem1: str | None = None) -> None:
    """Render a :class:`ConditionsReport` (whatever rows it carries) as a table, then the verdicts (if given)."""
    out = out if isinstance(out, Term) else (Term(fixed=out) if out is not None else console)
    headers = ["condition", "equation", "i", "worst t [s]", "value", "required", "margin", "verdict", "proof"]
    rows = [[r.name or r.equation, r.equation, "-" if r.i is None else str(r.i), _num(r.worst_t), _num(r.value),
             _num(r.required), _num(r.margin), _verdict_cell(r), r.proof_word] for r in report.rows]
    kv_table(out, f"Gain conditions of Theorems 1-2 -- {report.gainset}", headers, rows,
             justify={h: "right" for h in headers[2:7]}, markup_cols=(7,))
    if any(not r.in_verdict for r in report.rows):
        out.print("* not counted in the verdict (initial-state rows: a property of x(0), not of the gains; "
                  "(29) variant rows: informational, the 'admissible' row decides)")
    out.print("worst t = inf: the infimum is the limit as t -> inf (approached, not attained)")
    out.print(f"m (smallest admissible, Theorem 2) = {report.m:.6g};  lambda_max(P_G) = {report.lambda_max_P_G:.6g}")
    # e'(0) of the paper's Case I is -3.1e-16 (pi/2 - pi/2 in floats): print round-off as 0
    scale = max(abs(float(v)) for v in report.x0) or 1.0
    x0 = [0.0 if abs(float(v)) < 1e-12 * scale else float(v) for v in report.x0]
    if report.x0_in_C_bar:
        out.print(f"x(0) = ({x0[0]:.6g}, {x0[1]:.6g}) lies in C-bar: Theorem 1 applies from the initial state.")
    else:
        out.print(
            f"[yellow]x(0) = ({x0[0]:.6g}, {x0[1]:.6g}) lies OUTSIDE C-bar: Theorem 1 does not apply from this "
            "initial state; only Theorem 2 (finite-time entry) covers it.[/]"
        )
    for r in report.rows:
        if r.status is Status.FAILS and r.in_verdict:
            label = r.equation + (f" i={r.i}" if r.i is not None else "")
            out.print(f"[red]{label}[/]: {r.detail}", markup=True, highlight=False, soft_wrap=True)
    out.print("Interpretation:")
    for note in report.interpretation:
        out.print(f"  - {note}", markup=False, soft_wrap=True)
    if verdicts is None:
        out.print("; ".join(f"{k}: {v}" for k, v in report.theorems().items()), markup=False, soft_wrap=True)
        style = "green" if report.success else "red"
        out.print(f"[bold {style}]verdict: {report.verdict}[/] -- {report.message}", soft_wrap=True)
        return
    for v in verdicts:
        out.print(f"{v.claim}: {v.status.value} -- {v.reason}", markup=False, soft_wrap=True)
        if v.claim == "Theorem 1" and after_theorem1:
            out.print(after_theorem1, markup=True, highlight=False, soft_wrap=True)
    style = "green" if verdicts.success else "red"
    out.print(f"[bold {style}]verdict: {'holds' if verdicts.success else 'fails'}[/] (both theorems must hold)", soft_wrap=True)


DESIGN_NOTE = ("check is the fast gain-condition check of the paper's theorems (continuous time, no current limit); the "
               "design verdict \"Prescribed performance (DSP rate)\" needs `ppmc-verify certify --sampled` or "
               "`ppmc-verify report`")


def _authority(gs):  # noqa: ANN001, ANN202 -- the sampled stage is imported only when the command runs
    from ppmc_verify.sampled.performance import actuator_authority

    return actuator_authority(gs)


@app.command()
@edge
def check(
    gainset: Path | None = GAINSET_ARG,
    json_output: bool = JSON_OPT,
    lmi: bool = typer.Option(True, "--lmi/--no-lmi", help="Also solve and exactly check the LMIs (29)."),
) -> None:
    """Theorem 1/2: (17), sigma1+sigma2 >= 0, initial state, (28), LMIs (29); exit 0 both theorems hold, 1 not."""
    from ppmc_verify.pipeline.check import run_check
    from ppmc_verify.verdicts import exit_code
    from ppmc_verify.theory.model import build_model

    gs = load(gainset)
    res = run_check(build_model(gs), lmi=lmi)
    auth = _authority(gs)
    if json_output:
        doc = res.to_dict()  # "verdict" (both theorems) at the top level already
        doc["claims"] = claims_of(res.verdicts)
        doc["actuator_authority"] = auth.to_dict()
        doc["design_verdict"] = DESIGN_NOTE
        print_json(doc)
    else:
        style = "green" if auth.holds else "red"
        line = (f"  [{style}]actuator authority: {'holds' if auth.holds else 'FAILS'}[/] -- {auth.message}"
                + ("" if auth.holds else " (Theorem 1's model has no current limit; the loop as it runs cannot meet "
                                         "the envelope under this load class)"))
        render_report(res.table, verdicts=res.verdicts, after_theorem1=line)
        console.print(DESIGN_NOTE, markup=False, soft_wrap=True)
    raise typer.Exit(exit_code(res.verdicts))
