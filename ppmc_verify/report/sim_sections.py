"""Report sections of the simulation stages: Cases I–III, certificate validation, sampled data, implementation variants.

Each builder takes a :class:`~ppmc_verify.report.model.SectionContext` and returns a
:class:`~ppmc_verify.report.model.Section`; it presents stage results and verdicts and
decides nothing.  Interpretation numbers refer to docs/interpretations.md.
"""

from __future__ import annotations

from ppmc_verify.numfmt import fmt
from ppmc_verify.pipeline.run import CONTINUOUS_CASE, CONTROLLERS, CaseRuns
from ppmc_verify.sim.simulate import envelope_clearance
from ppmc_verify.status import Status
from . import figures as F
from .model import Block, FigureBlock, Heading, Paragraph, Section, SectionContext, Table, unavailable, unavailable_section

_METRIC_COLUMNS = (
    ("violation_fraction", "violation fraction", 4),
    ("max_violation", "max violation [rad]", 4),
    ("entry_time", "entry time [s]", 4),
    ("max_abs_error_ss", "max |e| steady [rad]", 4),
    ("rms_error_ss", "RMS e steady [rad]", 4),
    ("max_current", "max |i_q*| unsaturated command [A]", 4),
    ("saturated_fraction", "saturated fraction", 3),
    ("active_fraction", "C1/C2 active fraction", 3),
    ("ill_defined_at", "PPC ill-defined at [s]", 4),
    ("max_abs_d", "max |d| [rad/s²]", 4),
    ("max_abs_d_dot", "max |ḋ| [rad/s³]", 4),
    ("diverged", "diverged", 3),
)

_FIG_NUMBER = {"I": 3, "II": 4, "III": 5}


def _case_blocks(ctx: SectionContext, cr: CaseRuns) -> list[Block]:
    blocks: list[Block] = []
    scn = cr.scenario
    scale = ctx.run.duration_scale
    dur = float(scn.duration) * scale
    desc = scn.description or ""
    if desc.startswith(f"Case {cr.case} ") or desc.startswith(f"Case {cr.case}:"):  # "Case I (...): ..." names itself
        desc = desc[len(f"Case {cr.case}"):].lstrip(" :")
    title, _, rest = desc.partition(": ") if desc.startswith("(") else ("", "", desc)
    blocks.append(Heading(text=f"Case {cr.case} {title}".strip() + f" (like Fig. {_FIG_NUMBER.get(cr.case, '?')})",
                          lead=(f"{rest}. " if rest else "") + f"Duration {fmt(dur)} s"
                          + (f" (scaled by {fmt(scale)} from {fmt(scn.duration)} s)" if scale != 1.0 else "")
                          + "; sampled-data controller at the DSP rate with ZOH; plant with the true inertia."))
    traces = []
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is None or not r.applicable:
            continue
        # the current after the saturation: the current loop's i_q when it is modelled, else the saturated command
        applied = r.i_q if r.i_q is not None else r.u_applied
        traces.append(F.Trace(controller=ctrl, t=r.t, e=r.e, omega=r.omega, u_cmd=r.u_cmd, p1=r.p1, p2=r.p2,
                              omega_ref=ctx.run.model.reference(r.t, 1), u_applied=applied))
    if traces:
        sw = next((x for x in scn.load.switch_times if 0 < x <= dur), None)
        svg, png = F.case_figure(traces, i_max=getattr(ctx.run.gainset.plant, "i_max", None), load_switch=sw)
        L = F.case_panel_letters(sw is not None)
        w = F.case_windows(traces, sw)
        steady = ("the steady state on the error's own scale (the envelope, beyond it, is stated in the panel's title)"
                  if w.steady_off_scale else "the steady state at about ±2 p∞ with the envelope")
        blocks.append(FigureBlock(id=f"fig-case-{cr.case}", svg=svg, png=png,
                                  caption=f"Case {cr.case} (like Fig. {_FIG_NUMBER.get(cr.case, '?')}): "
                                  f"({L['error-full']}) tracking error with the envelope −p1 ≤ e ≤ p2 over the whole run; "
                                  f"zoomed: ({L['transient']}) the transient, ({L['steady-state']}) {steady}"
                                  + (f", ({L['switch']}) the load switch" if sw is not None else "")
                                  + f"; ({L['velocity']}) angular velocity and reference; ({L['current-applied-transient']}, "
                                  f"{L['current-applied']}) the applied current after the saturation |i_q| ≤ i_max over its "
                                  f"transient and the whole run; ({L['current-command-transient']}, {L['current-command']}) "
                                  "the controller's unsaturated command i_q* (what 'max |i_q*|' in the table measures), likewise. "
                                  + ", ".join(F.LABELS[t.controller] for t in traces)
                                  + " drawn with their own line styles."))
    # Metrics as rows, controllers as columns: fits a printed page.
    cols = []
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is None:
            cols.append(["run failed"] + ["—"] * (len(_METRIC_COLUMNS) + 1))
        elif not r.applicable:
            cols.append(["not applicable"] + ["—"] * (len(_METRIC_COLUMNS) + 1))
        else:
            m = r.metrics
            cols.append(["ok", fmt(envelope_clearance(r), 4), *(fmt(getattr(m, k, None), d) for k, _, d in _METRIC_COLUMNS)])
    labels = ["run", "min envelope clearance [rad]", *(lab for _, lab, _ in _METRIC_COLUMNS)]
    rows = tuple((lab, *(c[j] for c in cols)) for j, lab in enumerate(labels))
    blocks.append(Table(columns=("metric", *(F.LABELS[c] for c in CONTROLLERS)), rows=rows,
                        caption=f"Case {cr.case} metrics (clearance = min over t after entry of min(e + p1, p2 − e); negative = outside; "
                        "'steady' = after the transient, t ≥ t_ss of the simulation stage)."))
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is not None and (not r.applicable or (r.message and r.message != "ok")):
            blocks.append(Paragraph(kind="note", text=f"{F.LABELS[ctrl]}: {r.message}"))
        if ctrl in cr.errors:
            blocks.append(Paragraph(kind="note", text=f"{F.LABELS[ctrl]}: run failed — {cr.errors[ctrl]}"))
    r = cr.runs.get("ppmc")
    if r is not None:
        m = r.metrics
        blocks.append(Paragraph(kind="text" if (m.d_within_delta0 and m.d_dot_within_delta1) else "warning",
                                text=f"Assumption 1 in this run (interpretation 10): max |d| = {fmt(m.max_abs_d)} vs δ0 = {fmt(m.delta0)} "
                                f"({'within' if m.d_within_delta0 else 'EXCEEDED'}); max |ḋ| = {fmt(m.max_abs_d_dot)} vs δ1 = {fmt(m.delta1)} "
                                f"({'within' if m.d_dot_within_delta1 else 'EXCEEDED'}); a-priori bounds from the load profile and "
                                f"the inertia mismatch: |d| ≤ {fmt(m.d_bound_apriori)}, |ḋ| ≤ {fmt(m.d_dot_bound_apriori)}."))
    return blocks


def _frac(j: int, o: int) -> str:
    return fmt(j / (j + o), 3) if j + o else "—"


def _validation_blocks(ctx: SectionContext) -> list[Block]:
    """Validation by simulation (issue 12): each loop judged by its own certificate, every sample judged or counted."""
    v = ctx.run.validation
    if v is None:
        return [unavailable(ctx, "validation", "Certificate validation by simulation")]
    blocks: list[Block] = [Paragraph(
        kind="text" if v.status is Status.HOLDS else "warning",
        text=f"Validation by simulation, {v.loop} judged by the continuous-time certificate (LMIs (29), V of (36)): "
        f"{v.status.value} — {v.message} (ultimate-bound level c* = {fmt(v.level)} at ε∞ = {fmt(v.eps_inf)}; judged "
        f"fraction {fmt(v.judged_fraction, 3)}, minimum {fmt(v.min_judged_fraction)}; {fmt(v.seconds, 3)} s).")]
    rows = tuple((r.name, fmt(r.e0, 4), fmt(r.x0_in_Cbar), r.theorem1, str(r.judged), str(r.outside_hypotheses),
                  str(r.below_level), _frac(r.judged, r.outside_hypotheses), str(r.V_increases), fmt(r.converged),
                  r.certificate) for r in v.runs)
    rows += (("total", "", "", "", str(v.judged), str(v.outside_hypotheses), str(v.below_level),
              f"{fmt(v.judged_fraction, 3)} (min {fmt(v.min_judged_fraction)})", str(sum(r.V_increases for r in v.runs)),
              "", v.status.value),)
    blocks.append(Table(columns=("run", "e(0) [rad]", "x(0) in C̄", "Theorem 1", "judged", "outside hypotheses",
                                 "below level", "judged fraction", "V increases", "in bound set at end", "certificate"),
                        rows=rows,
                        caption=f"{v.loop.capitalize()} runs judged by the continuous-time certificate: every sample interval "
                        "is judged (V must decrease while above the ultimate-bound level scaled by the run's own |e_d| and "
                        "|σᵢ'|), outside the certificate's hypotheses (saturated current, infeasible QP, σᵢ < 0; counted, "
                        "not judged) or below the level (the bound set). Theorem 1 only where its preconditions hold."))
    worst = [r for r in v.runs if r.outside_reasons]
    if worst:
        reasons: dict[str, int] = {}
        for r in worst:
            for k, n in r.outside_reasons.items():
                reasons[k] = reasons.get(k, 0) + n
        blocks.append(Paragraph(kind="note", text="Outside the hypotheses: " + ", ".join(
            f"{k} ({n} intervals)" for k, n in sorted(reasons.items()))))
    blocks.extend(Paragraph(kind="note", text=str(line)) for line in v.interpretation)
    sv = ctx.run.sampled_validation
    if sv is not None and hasattr(sv, "runs"):
        blocks.append(Paragraph(kind="text" if sv.status is Status.HOLDS else "warning",
                                text=f"Validation by simulation, sampled loop (the gain set's own options) judged by its own "
                                f"discrete-time certificate: {sv.status.value} — {sv.message} (judged fraction "
                                f"{fmt(sv.judged_fraction, 3)}, minimum {fmt(sv.min_judged_fraction)}; {fmt(sv.seconds, 3)} s)."))
        srows = tuple((r.name, fmt(r.x1_0, 4), fmt(r.x2_0, 4), fmt(r.in_roa), str(r.judged), str(r.outside_box),
                       _frac(r.judged, r.outside_box), str(r.V_increases), fmt(r.converged), fmt(r.oscillating), r.verdict)
                      for r in sv.runs)
        blocks.append(Table(columns=("run", "e(0) [rad]", "ė(0) [rad/s]", "in proved RoA", "judged", "outside box",
                                     "judged fraction", "V increases", "converged", "oscillating", "certificate"),
                            rows=srows,
                            caption="Sampled-loop runs judged sample by sample by the discrete-time certificate: inside its "
                            "box V must decrease; outside the box (its hypotheses) counted, not judged; a run that does not "
                            "converge or oscillates contradicts the claim."))
    elif sv is not None:
        blocks.append(Paragraph(kind="warning", text=f"Validation of the sampled loop: not available ({getattr(sv, 'reason', sv)})."))
    gap = ctx.run.model_gap
    if gap is not None:
        n_inc = sum(r.V_increases for r in gap.runs)
        blocks.append(Paragraph(kind="note", text=(
            "Information, not a verdict part — the gap between the two models: the sampled-data Cases I–III judged by the "
            f"continuous-time certificate: V increased at {n_inc} of {gap.judged} judged samples ("
            + "; ".join(f"{r.name}: {r.V_increases} of {r.judged}" for r in gap.runs)
            + "). The certificate is a claim about the continuous loop (27); the DSP loop has its own certificate above.")))
    return blocks


def cases_section(ctx: SectionContext) -> Section:
    title = "Simulation of Cases I–III (like Figs. 3–5)"
    sim = ctx.run.simulation
    if sim is None:
        return unavailable_section(ctx, "cases", title, "simulation")
    blocks: list[Block] = []
    interp: tuple[str, ...] = ()
    for cr in sim.values():
        for r in cr.runs.values():
            interp = interp or tuple(r.interpretation)
    if interp:
        blocks.append(Paragraph(kind="note", text="Simulation interpretation: " + "; ".join(s.rstrip(".; ") for s in interp) + "."))
    for cr in sim.values():
        blocks.extend(_case_blocks(ctx, cr))
    blocks.extend(_validation_blocks(ctx))
    return Section(id="cases", title=title, blocks=tuple(blocks), status=ctx.verdicts["Simulation"].status)


def _variants_blocks(ctx: SectionContext) -> list[Block]:
    """Interpretation 12 (and 9's continuous-time comparison): the PPMC under each implementation choice."""
    res = ctx.run.variants
    if res is None:
        return [unavailable(ctx, "implementation variants", "Implementation-choice runs (interpretation 12)")]
    blocks: list[Block] = []
    for case, rows in res.items():
        trows = []
        for vr in rows:
            if vr.result is None:
                trows.append((vr.label, "run failed: " + str(vr.error), *(["—"] * 6)))
                continue
            m = vr.result.metrics
            trows.append((vr.label, "diverged" if m.diverged else "ok", fmt(m.violation_fraction, 3), fmt(m.max_violation, 3),
                          fmt(m.entry_time, 3), fmt(m.max_abs_error_ss, 4), fmt(m.max_current, 4), fmt(m.active_fraction, 3)))
        blocks.append(Table(columns=("implementation (PPMC, Case " + case + ")", "run", "violation fraction", "max violation [rad]",
                                     "entry time [s]", "max |e| steady [rad]", "max |i_q*| [A]", "C1/C2 active fraction"),
                            rows=tuple(trows),
                            caption=f"Case {case} under the PPMC with each implementation choice the paper leaves open changed alone "
                            "(interpretation 12)" + (", and with the controller in continuous time (interpretation 9: isolates the "
                                                     "sampled-data effects)" if case == CONTINUOUS_CASE else "") + "."))
    return blocks


def sampled_section(ctx: SectionContext) -> Section:
    title = "Sampled-data analysis (interpretation 9)"
    res = ctx.run.sampled
    if res is None:
        return unavailable_section(ctx, "sampled-data", title, "sampled data", extra=tuple(_variants_blocks(ctx)))
    verdict = ctx.verdicts["Sampled stability (at rest)"]
    blocks: list[Block] = [Paragraph(kind="text" if verdict.holds else "warning", text=f"Verdict: {verdict.status.value} — {verdict.reason}.")]
    h = float(res.sample_period)
    rows = tuple((r.mode, f"K1 = {fmt(r.K1)}, K2 = {fmt(r.K2)}", r.model, fmt(r.spectral_radius, 5),
                  Status.HOLDS.value if r.stable else Status.FAILS.value, fmt(r.critical_period, 4),
                  fmt(1.0 / r.critical_period if r.critical_period else None, 4)) for r in res.rows)
    blocks.append(Table(columns=("mode", "gains", "model", "spectral radius", "stable (ρ < 1)", "critical period [s]", "critical rate [Hz]"),
                        rows=rows, status_column=4,
                        caption=f"ZOH-discretised closed loop of each PPMC mode at h = {fmt(h)} s ({fmt(1 / h)} Hz); models are cumulative "
                        "(double-integrator = the loop of (26) → PMSM with the nominal inertia → true inertia → observer → "
                        "velocity measurement → computation delay; docs/simulation.md)."))
    if res.continuous_stable:
        blocks.append(Paragraph(text="Continuous-time (no ZOH) stability of each mode's homogeneous loop: "
                                + ", ".join(f"{k}: {'stable' if v else 'unstable'}" for k, v in res.continuous_stable.items()) + "."))
    blocks.extend(Paragraph(kind="note", text=str(line)) for line in res.interpretation)
    sim = ctx.run.simulation
    if sim is not None:
        act = [f"Case {case}: {fmt(cr.runs['ppmc'].metrics.active_fraction, 3)}" for case, cr in sim.items()
               if "ppmc" in cr.runs and cr.runs["ppmc"].metrics.active_fraction is not None]
        if act:
            blocks.append(Paragraph(text="Fraction of samples with C1 or C2 active in the sampled-data simulation (where the active "
                                    "mode's discrete loop governs): " + "; ".join(act) + "."))
    blocks.extend(_variants_blocks(ctx))
    return Section(id="sampled-data", title=title, blocks=tuple(blocks), status=verdict.status)


def _range(v: tuple, metric: str) -> str:
    lo, hi = v
    if lo is None:
        return "never outside" if metric == "entry_time" else "n/a"
    return fmt(lo, 4) if lo == hi else f"{fmt(lo, 4)} … {fmt(hi, 4)}"


def fidelity_section(ctx: SectionContext) -> Section:
    """Observer discretisation against the continuous loop, and the sensitivity of the headline metrics."""
    title = "Simulation fidelity: the DSP choices behind the numbers"
    res = ctx.run.fidelity
    if res is None:
        return unavailable_section(ctx, "fidelity", title, "fidelity")
    blocks: list[Block] = [Paragraph(text="Every simulation number depends on implementation choices the paper leaves open "
                                     "(docs/simulation.md). This section measures them instead of asserting them.")]
    obs = res.observer
    if obs is None:
        blocks.append(Paragraph(kind="unavailable", text="The observer discretisations were not compared with the "
                                "continuous-time loop in this run (it reuses the implementation-variants stage's "
                                "continuous-time run, which did not run); ppmc-verify simulate --study fidelity makes it."))
    else:
        blocks.append(Table(
            columns=("case", "controller", "observer (8) discretised by", "max |e_s − e_c| steady [rad]",
                     "max |e_s − e_c| start-up [rad]", "max |e| steady [rad]", "continuous-time loop [rad]"),
            rows=tuple((r.case, r.controller, r.option, fmt(r.max_distance_ss, 3), fmt(r.max_distance_startup, 3),
                        fmt(r.max_abs_error_ss, 4), fmt(r.max_abs_error_ss_continuous, 4)) for r in obs.rows),
            caption="Each observer discretisation against the continuous-time loop (controller inside the integrator, "
                    "(8) integrated), all else equal: exact velocity, no delay, ideal current loop. "
                    "ppmc-verify simulate --study fidelity runs every case and both controllers."))
        blocks.append(Paragraph(text=obs.message + "."))
        blocks.extend(Paragraph(kind="note", text=line) for line in obs.interpretation)
    sens = res.sensitivity
    choices = list(sens.choices)
    blocks.append(Table(
        columns=("case", "metric (PPMC)", "default", *choices),
        rows=tuple((r.case, f"{r.label} [{r.unit}]",
                    fmt(r.default, 4) if r.default is not None else ("never outside" if r.metric == "entry_time" else "n/a"),
                    *(_range(r.ranges[c], r.metric) for c in choices)) for r in sens.rows),
        caption="Sensitivity of every headline metric to each implementation choice: the value under the gain set's "
                "choices (" + ", ".join(f"{k} = {v}" for k, v in sens.default_labels.items()) + ") and, one choice "
                "changed at a time, the range over its alternatives (" + "; ".join(f"{k}: {', '.join(v)}" for k, v in
                                                                              sens.choices.items()) + ")."))
    blocks.extend(Paragraph(kind="warning", text=n) for n in sens.notes)
    return Section(id="fidelity", title=title, blocks=tuple(blocks))


def assumption1_section(ctx: SectionContext) -> Section:
    """Assumption 1 by segment of each run, and the delta0/delta1 each case implies."""
    title = "Assumption 1 in the runs"
    res = ctx.run.fidelity
    if res is None:
        return unavailable_section(ctx, "assumption-1", title, "fidelity")
    a1 = res.assumption1
    rows = []
    for c in a1.cases:
        for sgm in c.segments:
            rows.append((c.case, sgm.segment, fmt(sgm.seconds, 4), fmt(sgm.max_abs_d, 4), fmt(sgm.max_abs_d_dot, 4),
                         fmt(sgm.max_abs_d_dot_smooth, 4), fmt(sgm.max_abs_d_dot_zoh, 4), fmt(sgm.max_abs_e_d, 4),
                         fmt(sgm.e_d_within_eps_fraction, 4)))
    blocks: list[Block] = [Table(
        columns=("case", "segment", "length [s]", "max |d| [rad/s²]", "max |ḋ| [rad/s³]", "smooth part", "ZOH current steps",
                 "max |e_d| [rad/s²]", "fraction |e_d| ≤ ε(t)"),
        rows=tuple(rows),
        caption="The lumped disturbance d, its per-sample derivative ḋ (split into the smooth part — load rate, friction "
                "mismatch — and the ZOH current steps times (b_true − b)) and the observer error e_d, per segment of the "
                "PPMC runs: start-up t < t_ss, load switch [s, s + 5/√k1) (Remark 2), steady state the rest.")]
    blocks.append(Table(
        columns=("case", "δ0 of the gain set", "max |d| perfect tracking", "δ0 a priori", "max |d| measured",
                 "δ1 of the gain set", "max |ḋ| perfect tracking", "δ1 a priori"),
        rows=tuple((c.case, fmt(c.delta0, 4), fmt(c.delta0_steady, 4), fmt(c.delta0_apriori, 4), fmt(c.delta0_measured, 4),
                    fmt(c.delta1, 4), fmt(c.delta1_steady, 4), fmt(c.delta1_apriori, 4)) for c in a1.cases if c.applicable),
        caption="The δ0, δ1 each case implies, next to the gain set's: in perfect tracking from the inverse model (analytic "
                "in the load profile and the reference), a worst-case a-priori bound (current steps excluded), and the "
                "measured max |d|."))
    blocks.extend(Paragraph(text=c.statement) for c in a1.cases)
    blocks.append(Paragraph(kind="note", text=a1.statement))
    return Section(id="assumption-1", title=title, blocks=tuple(blocks))


__all__ = ["assumption1_section", "cases_section", "fidelity_section", "sampled_section"]
