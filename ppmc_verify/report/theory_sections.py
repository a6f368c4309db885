"""Report sections of the theory stages: derivation, conditions over t, certificate, phase plane.

Each builder takes a :class:`~ppmc_verify.report.model.SectionContext` and returns a
:class:`~ppmc_verify.report.model.Section`; it presents stage results and verdicts and
decides nothing.  Interpretation numbers refer to docs/interpretations.md.
"""

from __future__ import annotations

import hashlib
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.numfmt import fmt
from ppmc_verify.status import Status
from . import figures as F
from .model import (
    Block,
    FigureBlock,
    KeyValues,
    MathBlock,
    MathLine,
    MathMatrix,
    Paragraph,
    Section,
    SectionContext,
    Table,
    matrix_text,
    unavailable,
    unavailable_section,
)

# --------------------------------------------------------------------------- derivation

_TEX_NAMES = {
    "dp1": r"\dot{p}_1", "ddp1": r"\ddot{p}_1", "dddp1": r"\dddot{p}_1",
    "dp2": r"\dot{p}_2", "ddp2": r"\ddot{p}_2", "dddp2": r"\dddot{p}_2",
    "d_hat": r"\hat{d}", "epsilon": r"\epsilon", "depsilon": r"\dot{\epsilon}",
    "lambda1": r"\lambda_1", "lambda2": r"\lambda_2", "xbar3": r"\bar{x}_3", "e_d": "e_d",
}


def _verdict_and_message(verdict: str, message: str) -> str:
    # the checker's message usually starts with its verdict ("valid: ..."): say it once
    return message if message.strip().lower().startswith(str(verdict).lower()) else f"{verdict} — {message}"


def _tex(expr: Any) -> str:
    """sympy -> LaTeX with the paper's symbols (dot accents, hats)."""
    import sympy as sp

    names = {sym: _TEX_NAMES[sym.name] for sym in getattr(expr, "free_symbols", ()) if sym.name in _TEX_NAMES}
    return sp.latex(expr, symbol_names=names)


def _math_line(label: str, lhs_tex: str, expr: Any, note: str = "") -> MathLine:
    try:
        svg, fb = F.math_svg(f"{lhs_tex} = {_tex(expr)}", 10.5), ""
    except Exception:  # mathtext is a LaTeX subset; say so rather than drop the formula
        from markupsafe import escape

        svg = f'<code class="math-fallback">{escape(f"{lhs_tex} = {expr}")}</code>'
        fb = "(shown as text: not expressible in mathtext)"
    return MathLine(label=label, svg=svg, note=" ".join(x for x in (note, fb) if x))


def _math_matrix(label: str, name_tex: str, M: Any) -> MathLine:
    cells = [[_tex(M[r, c]) for c in range(M.shape[1])] for r in range(M.shape[0])]
    try:
        svg, fb = F.matrix_svg(name_tex, cells, 10.0), ""
    except Exception:  # mathtext is a LaTeX subset; show the matrix as text rather than drop it
        from markupsafe import escape

        svg = f'<code class="math-fallback">{escape(name_tex)} = {escape(str(M.tolist()))}</code>'
        fb = "(shown as text: not expressible in mathtext)"
    return MathLine(label=label, svg=svg, note=fb)


def derivation_section(ctx: SectionContext) -> Section:
    title = "Derivation of the closed loop (KKT of the QP (21))"
    der = ctx.run.derivation
    if der is None:
        return unavailable_section(ctx, "derivation", title, "derivation")
    blocks: list[Block] = [Paragraph(text="Derived with sympy from the error model (5), the observer (8), the PP-CBFs (12)–(16) "
                                     "and the QP (21) — not transcribed from the paper. " + der.message
                                     + f" (derivation time {fmt(der.seconds, 3)} s).")]
    if der.interpretation:
        blocks.append(Paragraph(kind="note", text="Interpretation: " + str(der.interpretation)))
    sol = der.solutions
    lines: list[MathLine | MathMatrix] = [
        _math_line("(16)", r"\alpha_1", der.alpha[0], "β₁ = " + str(der.beta[0])),
        _math_line("(16)", r"\alpha_2", der.alpha[1], "β₂ = " + str(der.beta[1])),
        _math_line("(22)", "v", der.v),
        _math_line("(23)", r"\mathcal{L}", der.lagrangian),
        _math_line("(24), Ω0", r"u^*|_{\Omega_0}", sol[0][0]),
        _math_line("(24), Ω1", r"u^*|_{\Omega_1}", sol[1][0], "λ₁ = " + str(sol[1][1])),
        _math_line("(24), Ω2", r"u^*|_{\Omega_2}", sol[2][0], "λ₂ = " + str(sol[2][2])),
        _math_line("(25)", r"\sigma_1", der.sigma[0]),
        _math_line("(25)", r"\sigma_2", der.sigma[1]),
    ]
    blocks.append(MathBlock(caption="The derived law and its ingredients (symbols: p_i and derivatives, ε of (11), d̂ of (8)).",
                            items=tuple(lines)))
    mats: list[MathLine | MathMatrix] = []
    for name, tex, label in (
        ("E1", r"\mathbf{E}_1", "(25)"), ("E2", r"\mathbf{E}_2", "(25)"), ("A", r"\mathbf{A}", "(26)"), ("G", r"\mathbf{G}", "(26)"),
        ("A_bar", r"\bar{\mathbf{A}}", "(27)"), ("G_bar", r"\bar{\mathbf{G}}", "(27)"), ("F0", r"\mathbf{F}_0", "Thm 2"),
        ("F1", r"\mathbf{F}_1", "Thm 2 (interpretation 5)"), ("F2", r"\mathbf{F}_2", "Thm 2 (interpretation 5)"),
        ("E_bar1", r"\bar{\mathbf{E}}_1", "(29b)"), ("E_bar2", r"\bar{\mathbf{E}}_2", "(29b)"),
    ):
        mats.append(_math_matrix(label, tex, getattr(der, name)))
    for j in range(3):
        mats.append(_math_matrix("(26)", rf"\mathbf{{a}}_{j}", der.a[j]))
    for j in range(3):
        mats.append(_math_matrix("(27)", rf"\delta_{j}", der.delta[j]))
    blocks.append(MathBlock(caption="Closed loop (26), augmented system (27) and the matrices of Theorem 2, symbolic.", items=tuple(mats)))
    cl = ctx.run.closed_loop
    if cl is not None:
        rows = tuple((name, matrix_text(getattr(cl, name)))
                     for name in ("A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E1", "E2", "E_bar1", "E_bar2"))
        blocks.append(Table(columns=("matrix", "value for this gain set (rows separated by ';')"), rows=rows,
                            caption="The same matrices evaluated at the gain set (closed-loop stage, generated from the derivation)."))
        if cl.degenerate:
            blocks.append(Paragraph(kind="warning", text="Remark 1 (degenerate gains, interpretation 8): " + str(cl.degenerate_description)))
    else:
        blocks.append(unavailable(ctx, "closed loop", "Numeric matrices"))
    checks = tuple((c.name, c.equation, c.status.value, c.detail) for c in der.checks)
    blocks.append(Table(columns=("proof", "equation", "verdict", "what was shown"), rows=checks, status_column=2,
                        caption=f"The claims about (23)–(27) proved with sympy ({len(checks)} checks)."))
    if der.printed_differences:
        blocks.append(Table(columns=("difference between the derived forms and the paper's print",),
                            rows=tuple((d,) for d in der.printed_differences)))
    if der.remark1:
        blocks.append(Table(columns=("Remark 1 case", "E_1", "regions"),
                            rows=tuple((c.name, str(list(c.E1)), c.description) for c in der.remark1),
                            caption="Degenerate gains of Remark 1 (k1 = l1 l2 or k2 = l1 + l2) and the regions they give."))
    return Section(id="derivation", title=title, blocks=tuple(blocks), status=der.status)


# --------------------------------------------------------------------------- conditions


def _worst_t(cond: Any, eq: str, i: int | None) -> float | None:
    for r in cond.rows:
        if r.equation == eq and r.i == i:
            return None if r.worst_t is None else float(r.worst_t)
    return None


def proof_text(r: Any) -> str:
    """"proved", "refuted (witness t = … s)" or "not established", with the infimum's enclosure."""
    word = r.proof_word
    if word == "refuted" and r.witness_t is not None:
        word = f"refuted (witness t = {r.witness_t} s)"
    if r.infimum_enclosure is not None:
        word += f"; inf ∈ [{r.infimum_enclosure[0]}, {r.infimum_enclosure[1]}]"
    return word


def conditions_section(ctx: SectionContext) -> Section:
    title = "Conditions over t (Theorems 1 and 2)"
    cond = ctx.run.conditions
    if cond is None:
        return unavailable_section(ctx, "conditions", title, "conditions")
    from ppmc_verify.theory.conditions import condition_sides

    model = ctx.run.model
    t = F._time_grid([model.p1.a, model.p2.a, model.L])
    p17, p28 = [], []
    for i in (1, 2):
        lhs, rhs = condition_sides(model, "(17)", i)
        p17.append(F.ConditionCurves(
            label=r"(17): $l_1 l_2 p_i + (l_1+l_2)\dot p_i + \ddot p_i \geq \epsilon(t)$, i = 1, 2",
            t=t, lhs=lhs(t), rhs=rhs(t), lhs_label=f"left side, i = {i}", rhs_label=r"$\epsilon(t)$ (11)",
            worst_t=_worst_t(cond, "(17)", i)))
        lhs, rhs = condition_sides(model, "(28)", i, cond.m)
        p28.append(F.ConditionCurves(
            label=f"(28): $k_1 p_i + k_2 \\dot p_i + \\ddot p_i > (1+m)\\epsilon(t)$, i = 1, 2, m = {cond.m:.4g}",
            t=t, lhs=lhs(t), rhs=rhs(t), lhs_label=f"left side, i = {i}",
            rhs_label=r"$(1+m)\,\epsilon(t)$", worst_t=_worst_t(cond, "(28)", i)))
    lhs, rhs = condition_sides(model, "sigma-sum")
    psum = [F.ConditionCurves(
        label=r"exact QP feasibility (interpretation 1): $\sigma_1(t) + \sigma_2(t) \geq 0$",
        t=t, lhs=lhs(t) - rhs(t), rhs=np.zeros_like(t), lhs_label=r"$\sigma_1+\sigma_2$", rhs_label="0",
        worst_t=_worst_t(cond, "sigma-sum", None))]
    svg, png = F.conditions_figure([p17, psum, p28])
    rows = tuple((r.equation, fmt(r.i), r.status.value, fmt(r.worst_t), fmt(r.value, 6), fmt(r.required, 6), fmt(r.margin, 6),
                  fmt(r.relative_margin, 4), f"{proof_text(r)}. {r.detail}") for r in cond.rows)
    blocks: list[Block] = [
        Table(columns=("condition", "i", "verdict", "worst t [s]", "value", "required", "margin", "relative margin",
                       "proof; detail"),
              rows=rows, status_column=2,
              caption="Each 'for all t ≥ 0' condition decided exactly on [0, ∞) (interpretation 2): 'proved' means the "
              "infimum of lhs − rhs is enclosed at or above 0 by ball arithmetic, 'refuted' gives a t where lhs − rhs is "
              "enclosed below 0; the enclosure is shown. The initial-state rows are Theorem 1's hypothesis x(0) ∈ C̄ "
              "(interpretation 13), decided in exact rationals."),
        KeyValues(items=(("m (smallest admissible, interpretation 3)", fmt(cond.m, 8)),
                         ("P_G (Gᵀ P_G + P_G G = −I)", matrix_text(cond.P_G, 6)))),
        FigureBlock(id="fig-conditions", svg=svg, png=png,
                    caption="Both sides of (17), σ1 + σ2 and (28) against t (log time axis; the plotted samples only illustrate — "
                    "the verdicts are decided exactly over [0, ∞) by the conditions stage)."),
    ]
    return Section(id="conditions", title=title, blocks=tuple(blocks))


# --------------------------------------------------------------------------- certificate


def certificate_section(ctx: SectionContext) -> Section:
    title = "Certificate for (29)"
    out = ctx.run.certify
    verdict = ctx.verdicts["Certificate"]
    if out is None:
        return unavailable_section(ctx, "certificate", title, "certificate")
    blocks: list[Block] = [Paragraph(text=str(out.message))]
    rows = []
    for v, r in out.results.items():
        reason = r.message
        sd = r.structural_direction
        if sd:
            reason += f" — structural direction v = [{', '.join(sd.get('v', []))}] in {sd.get('lmi')} (found as {sd.get('found_as')})"
        rows.append((v, r.multipliers, r.status.value, fmt(r.margin, 4), reason))
    blocks.append(Table(columns=("variant", "multipliers", "verdict", "normalised margin", "outcome"), rows=tuple(rows), status_column=2,
                        caption="Every variant of (29) tried (interpretations 4, 6, 7): literal as printed, Ω0 restricted to R²×{0} "
                        "with positive-definite or Johansson–Rantzer multipliers, and one common quadratic V as the baseline."))
    cert = out.certificate
    if cert is not None:
        d = cert.data
        text = ctx.run.certificate_json or cert.to_json()
        common = out.results.get("common")
        needed = ("not needed: a common quadratic V also certifies this gain set" if common is not None and common.success
                  else "needed: no common quadratic V was found")
        sc = d.get("scaling") or {}
        blocks.append(KeyValues(items=(
            ("variant", f"{d.get('variant')} ({d.get('multipliers')} multipliers)"),
            ("interpretation", str(d.get("interpretation", ""))),
            ("piecewise form", needed),
            ("scaling", f"{sc.get('kind', '')}: time × {sc.get('time_scale')}, state diag({', '.join(sc.get('state', []))}), "
                        f"F rows diag({', '.join(sc.get('F_rows', []))})" if sc else "none"),
            ("solver", ", ".join(f"{k} {fmt(v, 3) + ' s' if k == 'time' and isinstance(v, (int, float)) else v}"
                                 for k, v in (d.get("solver") or {}).items() if k in ("name", "version", "status", "time", "via"))),
            ("normalised margin (scaled problem)", fmt(d.get("normalised_margin"), 4)),
            ("certificate file", ctx.run.certificate_file or "not written (library call without a file name)"),
            ("certificate SHA-256 (of the file's bytes)", hashlib.sha256(text.encode("utf-8")).hexdigest()),
            ("gain-set SHA-256 in the certificate", str(d.get("gainset_sha256"))),
        )))
        eigs = ctx.run.lmi_eigenvalues
        if eigs is None:
            blocks.append(Paragraph(kind="warning", text="Eigenvalues of the LMI blocks could not be computed."))
            eigs = {}
        margins = d.get("margins") or {}
        erows = []
        for n in dict.fromkeys([*margins.keys(), *eigs.keys()]):
            mg = margins.get(n)
            mgf = float(Fraction(mg)) if mg is not None else None
            ev = eigs.get(n)
            erows.append((n, str(mg) if mg is not None else "—", fmt(mgf, 4), fmt(ev, 6),
                          fmt(ev / mgf, 4) if (ev is not None and mgf) else "—"))
        blocks.append(Table(columns=("LMI block", "stated margin (exact)", "margin", "λmin of the block", "λmin / margin"), rows=tuple(erows),
                            caption="Eigenvalue margins of every LMI, original coordinates: each block must be ≥ its stated margin × I "
                            "(strict inequalities as margins, interpretation 7)."))
        chk = out.check
        if chk is not None:
            blocks.append(Paragraph(kind="text" if chk.success else "warning",
                                    text="Exact check of the written certificate (checker, rational arithmetic, no solver): "
                                    + _verdict_and_message(chk.verdict, chk.message)))
            blocks.append(Table(columns=("check", "verdict", "detail"), status_column=1,
                                rows=tuple((c.name, Status.HOLDS.value if c.passed else Status.FAILS.value, c.detail) for c in chk.checks)))
            for note in chk.notes:
                blocks.append(Paragraph(kind="note", text="Checker: " + str(note)))
        ub = d.get("ultimate_bound") or {}
        if "e_bound_rad" in ub:
            blocks.append(KeyValues(items=(
                ("ultimate bound on |e| (certificate)", f"{fmt(ub['e_bound_rad'], 4)} rad for ε∞ = {fmt(ub.get('eps_inf'))} rad/s²"),
                ("Appendix's own bound (39)", f"{fmt(ub.get('appendix_e_bound_rad'), 4)} rad"),
                ("sublevel set", f"V ≤ {fmt(ub.get('level'), 4)}"),
                ("method", str(ub.get("method", ""))),
            )))
        elif ub:
            blocks.append(Paragraph(kind="warning", text=f"Ultimate bound: {ub.get('error', ub)}"))
        c28 = d.get("condition_28") or {}
        if c28.get("evaluated"):
            blocks.append(Paragraph(kind="note", text=f"The certificate covers (29) only; condition (28) "
                                    f"{'holds' if c28.get('holds') else 'does NOT hold'} (m = {fmt(c28.get('m'))}). {c28.get('note', '')}"))
    elif out.check is not None:
        blocks.append(Paragraph(kind="warning", text="Exact check: " + _verdict_and_message(out.check.verdict, out.check.message)))
    return Section(id="certificate", title=title, blocks=tuple(blocks), status=verdict.status)


# --------------------------------------------------------------------------- phase plane


def phase_plane_section(ctx: SectionContext) -> Section:
    model = ctx.run.model
    pp = ctx.run.portrait
    s1, s2 = float(model.sigma1.limit), float(model.sigma2.limit)
    E1 = np.asarray(model.E1, dtype=float)
    notes: list[Block] = []
    if pp.trajectories_note:
        notes.append(Paragraph(kind="unavailable" if ctx.run.closed_loop is None else "warning", text=pp.trajectories_note[0].upper()
                               + pp.trajectories_note[1:] + "."))
    if pp.level_grid is None:
        notes.append(Paragraph(kind="unavailable", text="No level sets of V: " + (pp.level_note or "no certificate is available") + "."))
    data = F.PhasePlaneData(E1=E1, E2=-E1, sigma1=s1, sigma2=s2, p1=model.p1.p_inf, p2=model.p2.p_inf, x1_range=pp.x1_range,
                            x2_range=pp.x2_range, trajectories=pp.trajectories, level_grid=pp.level_grid,
                            level_values=pp.level_values,
                            level_label="level sets of the certificate's V (36)" if pp.level_grid is not None else "",
                            bound_level=pp.bound_level)
    svg, png = F.phase_plane_figure(data)
    fig = FigureBlock(id="fig-phase-plane", svg=svg, png=png,
                      caption="Phase plane of the error state with constant performance functions (t → ∞: p_i = p_i,∞, ε = δ1/L), "
                      f"like Fig. 6: regions Ω0, Ω1, Ω2 of (25), the switching surfaces E_iᵀx + σ_i = 0 (σ1 = {fmt(s1)}, σ2 = {fmt(s2)}), "
                      "the envelope −p1 ≤ x1 ≤ p2"
                      + (", trajectories of the derived closed loop with e_d = 0" if pp.trajectories else "")
                      + (", level sets of the certificate's V" if pp.level_values else "")
                      + (f", shaded: the certificate's ultimate-bound set V ≤ c* = {fmt(pp.bound_level, 4)} (for |e_d| ≤ ε∞)"
                         if pp.bound_level else "")
                      + ".")
    return Section(id="phase-plane", title="Phase plane (like Fig. 6)", blocks=(fig, *notes))


__all__ = ["certificate_section", "conditions_section", "derivation_section", "phase_plane_section"]
