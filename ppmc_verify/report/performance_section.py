"""Report section "Prescribed performance (DSP rate)" (issue 22): the design verdict and its evidence."""

from __future__ import annotations

from typing import Any

from ppmc_verify.numfmt import fmt
from ppmc_verify.report.model import KeyValues, Paragraph, Section, SectionContext, Table, unavailable_section
from ppmc_verify.verdicts import PERFORMANCE

TITLE = "Prescribed performance at the DSP rate: the envelope for all t under every admissible load"


def performance_section(ctx: SectionContext) -> Section:
    sid = "performance"
    res: Any = getattr(ctx.run, "performance", None)
    if res is None:
        return unavailable_section(ctx, sid, TITLE, "prescribed performance")
    verdict = ctx.verdicts[PERFORMANCE]
    a = res.authority
    blocks: list[Any] = [
        Paragraph(kind="text" if verdict.holds else "warning", text=f"Verdict: {verdict.status.value} — {verdict.reason}."),
        Paragraph(text=(
            "The claim: for the sampled loop exactly as the simulator runs it (ZOH, current saturation, the observer as "
            "discretised, inertia mismatch, friction, the velocity and delay options), with the gain set's reference, "
            "envelope (7) and initial state, for every load T_L in W = {|T_L| ≤ J_true δ0, |dT_L/dt| ≤ J_true δ1, "
            "T_L(0) = 0}, the error stays strictly inside (−p1(t), p2(t)) for all t ≥ 0. fails: a verified "
            "counterexample (first the actuator authority: a ramp load under which, whatever the controller does with "
            "|i_q| ≤ i_max, the error is proved outside the envelope); holds: a sampled-performance certificate "
            "re-checked exactly; otherwise not established (docs/prescribed-performance.md).")),
        Table(columns=("quantity", "value"), rows=(
            ("actuator authority", "holds" if a.holds else "fails"),
            ("b_true i_max [rad/s²]", fmt(a.b_i_max, 6)),
            ("worst admissible load acceleration δ0 [rad/s²]", fmt(a.worst_load, 6)),
            ("reference need |A|Ω² [rad/s²]", fmt(a.reference_need, 4)),
            ("friction need β_true |A| Ω [rad/s²]", fmt(a.friction_need, 4)),
            ("margin [rad/s²]", fmt(a.margin, 6)),
            ("falsification horizon [s]", fmt(res.horizon_s, 4)),
        ), caption="Actuator authority of the true plant against the load class W.", status_column=None),
    ]
    cx = res.counterexample
    if cx is not None:
        blocks.append(KeyValues(items=(
            ("counterexample", cx["statement"]),
            ("load profile [t, T_L] (exact knots, held after the last)",
             ", ".join(f"[{t}, {T}]" for t, T in cx["load_profile_exact"])),
            ("proved outside from t* [s]", str(cx["t_star_exact"])),
            ("simulated first exit t_exit [s], e_exit [rad]", f"{fmt(cx['t_exit'], 6)}, {fmt(cx['e_exit'], 6)}"),
            ("exact checks", "; ".join(cx["check"])),
        )))
    elif res.search is not None:
        s = res.search
        blocks.append(Paragraph(kind="note", text=(
            f"Falsification (evidence only): {s['runs']} loads in W ({s['profiles']}) over {fmt(s['horizon_s'], 4)} s; "
            f"closest approach max(e/p2, −e/p1) = {fmt(s['closest_approach'], 3)}.")))
    return Section(id=sid, title=TITLE, blocks=tuple(blocks), status=verdict.status)


__all__ = ["performance_section", "TITLE"]
