"""Report section "Prescribed performance (DSP rate)" (issue 22): the design verdict and its evidence."""

from __future__ import annotations

from typing import Any

from ppmc_verify.numfmt import fmt
from ppmc_verify.report.model import (FigureBlock, KeyValues, Paragraph, Section, SectionContext, Table,
                                      unavailable_section)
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
    sets = getattr(ctx.run, "performance_sets", None)
    if sets and len(sets) > 1:
        blocks.append(_option_set_table(sets))
    blocks.append(_bracket_table(res.margins))
    blocks.extend(_figures(res))
    return Section(id=sid, title=TITLE, blocks=tuple(blocks), status=verdict.status)


def _evidence(r: Any) -> str:
    if r.counterexample is not None:
        return f"counterexample: {r.counterexample['statement']}"
    cert = r.certificate or {}
    if r.certificate_document is not None:
        return f"sampled-performance certificate covering {cert.get('covers')}; exact check: {cert.get('check')}"
    return "neither a certificate nor a verified counterexample"


def option_set_rows(run: Any) -> tuple[dict[str, str], ...]:
    """The design verdict of each of the paper's option sets as plain data (the report's ``--json``
    ``performance_option_sets``; the same rows as the report's option-set table, the first decides the claim)."""
    sets = getattr(run, "performance_sets", None) or ()
    return tuple({"options": name, "verdict": r.status.value, "evidence": _evidence(r), "reason": r.reason}
                 for name, r in sets)


def _option_set_table(sets: Any) -> Table:
    """The design verdict for each of the paper's option sets: the first row decides the claim."""
    rows = tuple((name, r.status.value, _evidence(r), r.reason) for name, r in sets)
    return Table(columns=("option set", "verdict", "evidence", "reason"), rows=rows, status_column=1,
                 caption="The claim for the gain set's own options (first row: it decides the design verdict) and "
                 "for the paper's other option sets (backward-difference velocity, one-sample delay), each decided "
                 "the same way: holds by a re-checked certificate, fails by a verified counterexample, otherwise "
                 "not established. Margins are bracketed for the first row only.")


MARGIN_NAMES = (("sample_rate_hz", "sample rate [Hz]"), ("disturbance_scale", "disturbance scale (δ0, δ1 together)"),
                ("delay_samples", "delay τ [samples]"))


def _end(v: Any) -> str:
    return "—" if v is None else (fmt(v, 6) if isinstance(v, (int, float)) else str(v))


def _bracket_table(margins: dict[str, Any] | None) -> Any:
    """The margins as brackets: each end backed by a certificate (certified) or a verified counterexample."""
    if not margins:
        return Paragraph(kind="unavailable", text="Margins (brackets): not computed.")
    rows = []
    for key, label in MARGIN_NAMES:
        m = margins.get(key) or {}
        rows.append((label, _end(m.get("certified")), _end(m.get("refuted")), str(m.get("reason") or "")))
    return Table(columns=("margin", "certified (a checked certificate)", "refuted (a verified counterexample)",
                          "reason / width"), rows=tuple(rows),
                 caption="Brackets of the claim: at the certified end the sampled-performance certificate is re-checked "
                 "exactly; at the refuted end a counterexample is verified; — : no such end was found.",
                 status_column=None)


def _figure(fid: str, caption: str, draw: Any, *args: Any) -> Any:
    """One figure, or a sentence saying why it is not drawn (a figure never breaks the report)."""
    try:
        svg, png = draw(*args)
    except Exception as exc:  # noqa: BLE001 -- a drawing failure degrades to a sentence, never a broken report
        return Paragraph(kind="unavailable", text=f"Figure not drawn ({fid}): {type(exc).__name__}: {exc}.")
    return FigureBlock(id=fid, svg=svg, png=png, caption=caption)


def _figures(res: Any) -> list[Any]:
    from ppmc_verify.report import performance_figures as PF

    pd = getattr(res, "plot_data", None) or {}
    out: list[Any] = []
    enc = pd.get("enclosure")
    if enc:
        tN = enc["t"][-1] if enc.get("t") else float("nan")
        state = ("re-checked exactly by the checker" if enc.get("verified")
                 else "NOT verified: the propagation stopped or did not reach E")
        out.append(_figure("fig-performance-enclosure", (
            f"The transient's enclosure of e at the samples over [0, {fmt(tN, 4)}] s ({state}; the producer's float "
            "view of the exact zonotopes, for every load in W; between the samples the checker bounds e at the "
            "period's vertices) against the envelope −p1(t), p2(t) of (7); left: log time (the start), right: the "
            "second half in linear time. Red: one simulated ramp load in W (evidence only)."),
            PF.enclosure_figure, enc, pd.get("run")))
    elif "run" in pd:
        out.append(Paragraph(kind="unavailable", text="No transient enclosure to draw (the invariant set was not "
                             "certified, so no propagation into it was run)."))
    ell = pd.get("ellipse")
    if ell:
        box = enc.get("final_box") if enc else None
        out.append(_figure("fig-performance-invariant", (
            "The robust invariant ellipsoid E of the asymptotic loop projected on (e, e') (floats of the checked P), "
            "with the envelope e = −p1,∞ and e = p2,∞"
            + (f" and the box of the transient's last set at t_N (inside E: {'checked' if enc.get('verified') else 'not verified'})"
               if box else "") + f"; max |e| over E at the samples: {fmt(ell.get('e_extent'), 4)} rad."),
            PF.invariant_figure, ell, box))
    rp = pd.get("replay")
    if rp and rp.get("t"):
        out.append(_figure("fig-performance-counterexample", (
            "The counterexample's replay: e(t) simulated under its load profile in W (the scenario TOML that "
            "simulate --case replays) against the envelope −p1(t), p2(t); dashed: the simulated first exit; dotted: "
            "t*, from which the checker proves e outside the envelope whatever the controller does."),
            PF.replay_figure, rp))
    return out


__all__ = ["performance_section", "TITLE"]
