"""Report section "Sampled data: the loop as it runs" (issue 12): verdict per option set, orbit, rates.

Presents :func:`ppmc_verify.pipeline.sampled.analyse_option_sets` results (``PipelineRun.sampled_verdicts``);
decides nothing (the verdict is :func:`ppmc_verify.verdicts.sampled_data`'s).  :func:`orbit_figure`
draws a counterexample in the phase plane and in time and is usable on its own.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ppmc_verify.numfmt import fmt

from .model import FigureBlock, Paragraph, Section, SectionContext, Table, unavailable_section

TITLE = "Sampled stability (at rest): the DSP loop's map on the asymptotic envelope (discrete-time certificate or verified counterexample)"


def orbit_figure(result: Any, name: str = "") -> tuple[str, str]:
    """(SVG, PNG) of a verified periodic orbit: e-omega phase plane and e, i over two periods."""
    return _orbit_figure(result.orbit_trace, result.options.get("rate_hz"), name)


def _orbit_outputs(tr: Any, lp_inf: Any, name: str) -> tuple[str, str]:
    from .figures import figure_outputs, new_figure

    fig = new_figure(7.0, 2.8)
    ax1, ax2 = fig.subplots(1, 2)
    e, w, i = np.array(tr["e"]), np.array(tr["omega"]), np.array(tr["current"])
    ee, ww = np.append(e, e[0]), np.append(w, w[0])
    ax1.plot(ee, ww, "-o", ms=3, lw=1)
    ax1.set_xlabel("e [rad]")
    ax1.set_ylabel("ω [rad/s]")
    ax1.set_title(f"orbit, period {len(e)}" + (f" ({name})" if name else ""), fontsize=9)
    p = len(e)
    k = np.arange(2 * p + 1)
    h = 1.0 / float(lp_inf)
    ax2.step(k * h * 1e3, np.append(np.tile(e, 2), e[0]), where="post", label="e [rad]")
    ax3 = ax2.twinx()
    ax3.step(k * h * 1e3, np.append(np.tile(i, 2), i[0]), where="post", color="C3", label="i [A]")
    ax2.set_xlabel("t [ms]")
    ax2.set_ylabel("e [rad]")
    ax3.set_ylabel("applied current [A]", color="C3")
    return figure_outputs(fig)


def _orbit_figure(tr: Any, lp_inf: Any, name: str) -> tuple[str, str]:
    from .figcache import fresh_ids, on_disk

    return on_disk("orbit", 2, fresh_ids)(_orbit_outputs)(tr, lp_inf, name)


def _attractivity(cx: dict[str, Any]) -> str:
    """'attracting', the neutral family as what it is (a family of orbits with a monodromy eigenvalue on the unit
    circle: the orbit alone is neither; the family attracts the random starts that lock into it), or 'not attracting'."""
    fam = cx.get("family")
    if cx.get("attracting"):
        return "attracting"
    if isinstance(fam, dict) and fam.get("description"):
        return str(fam["description"])
    return "not attracting"


def _row(name: str, r: Any) -> tuple[str, ...]:
    cx = r.counterexample
    if cx is not None:
        if cx["period"] is None:  # divergence / envelope violation: no period, no attractivity (sim/escape.py)
            ev = f"{cx['kind']}: {cx['message']}; replayed in simulate: {'yes' if cx['replay'].get('replayed') else 'no'}"
        else:
            ev = (f"{cx['kind']}, period {cx['period']}, |e| ≤ {fmt(cx['amplitude']['e'], 3)} rad, |ω| ≤ "
                  f"{fmt(cx['amplitude']['omega'], 3)} rad/s, |i| ≤ {fmt(cx['amplitude']['current'], 3)} A; "
                  f"{_attractivity(cx)}; "
                  f"{'inside' if cx['inside_envelope'] else 'outside' if cx['inside_envelope'] is False else 'at'} the "
                  f"envelope; replayed in simulate: {'yes' if cx['replay'].get('replayed') else 'no'}")
    elif r.roa_level is not None:
        ev = (f"certificate (exact check passed), V ≤ {fmt(r.roa_level, 3)} in the box "
              + ", ".join(f"|{k}| ≤ {fmt(v, 3)}" for k, v in (r.domain or {}).items()))
    else:
        ev = r.message
    radii = "; ".join(f"{m['mode']} {fmt(m['spectral_radius'], 4)}" for m in r.mode_radii)
    thr = "; ".join(f"{m['mode']} {fmt(m['critical_rate_hz'], 4)}" for m in r.mode_radii)
    return (name, r.verdict, ev, radii, thr)


def _evaluations_text(c: Any) -> str:
    mark = {(True, False): "C", (False, True): "R", (False, False): "–"}
    return ", ".join(f"{fmt(e['rate_hz'], 4)} {mark.get((bool(e['certified']), bool(e['refuted'])), '?')}"
                     for e in c.evaluations)


def rate_blocks(sets: Sequence[tuple[str, Any]]) -> list[Any]:
    """The critical-rate table (one row per distinct result; shared option sets named together) or a note."""
    groups: list[tuple[list[str], Any]] = []
    for n, r in sets:
        if r.critical_rate is None:
            continue
        for names, g in groups:
            if g is r:
                names.append(n)
                break
        else:
            groups.append(([n], r))
    if not groups:
        return [Paragraph(kind="note", text="Critical-rate bisection not run in this report (stage 'critical rates' "
                          "skipped; ppmc-verify certify --sampled --critical-rate computes it for one option set).")]
    rows = []
    for names, r in groups:
        c = r.critical_rate
        thr = "; ".join(f"{k} {fmt(v, 4)}" for k, v in c.spectral_threshold_hz.items())
        w = getattr(c, "width", None)
        width = "–" if w is None else f"{100 * (w - 1):.2g} %"
        if getattr(c, "reason", None):
            width += f" ({c.reason})"
        rows.append((" = ".join(names), f"{r.verdict} at {fmt(r.options.get('rate_hz'), 4)} Hz",
                     fmt(c.refuted_up_to, 4), fmt(c.certified_from, 4), width, thr, _evaluations_text(c)))
    return [Table(columns=("option set", "verdict at the gain set's rate", "refuted up to [Hz]", "certified from [Hz]",
                           "width", "per-mode spectral threshold [Hz]",
                           "evaluations (C certified, R refuted, – neither)"),
                  rows=tuple(rows),
                  caption="Critical sample rate: the highest rate with a verified counterexample and the lowest with an "
                  "exactly checked discrete-time certificate, by log-scale bisection over [f/4, 8f] until the two are "
                  "within 1 % or the reason is stated (monotonicity in the rate assumed; between the two the verdict "
                  "is not established); option sets with the same loop (e.g. nominal inertia when inertia_error = 0) "
                  "are computed once and named together; next to them the rate above which "
                  "each mode's ZOH matrix alone is Schur stable -- the per-mode heuristic, which decides nothing.")]


def sampled_verdict_section(ctx: SectionContext) -> Section:
    sid = "sampled-verdict"
    sets = getattr(ctx.run, "sampled_verdicts", None)
    if not sets:
        return unavailable_section(ctx, sid, TITLE, "sampled verdict")
    verdict = ctx.verdicts["Sampled stability (at rest)"]
    blocks: list[Any] = [Paragraph(kind="text" if verdict.holds else "warning",
                                   text=f"Verdict: {verdict.status.value} — {verdict.reason}.")]
    blocks.append(Paragraph(text=(
        "The DSP loop is written as a discrete-time piecewise-affine map on the cells {Ω0, Ω1, Ω2} × {unsaturated, "
        "saturated ±} (ZOH plant (30) with the true inertia, sampled observer, KKT law (24)), on the asymptotic "
        "envelope with the reference at rest and no load. holds: a piecewise quadratic Lyapunov function of the map "
        "passed the exact rational check (robust to the rigorous enclosure of the ZOH exponentials); fails: a verified "
        "counterexample replayed in the simulator -- a periodic orbit (exact fixed point, every point strictly inside "
        "its cell), an unstable equilibrium (ρ(Φ0) > 1 proved), a divergence (an invariant polyhedron on which a "
        "linear function grows, proved by exact LPs) or an envelope violation under a load within Assumption 1 "
        "(rigorous interval propagation); otherwise not established. The per-mode spectral radii are information, "
        "never the verdict.")))
    blocks.append(Table(columns=("implementation option set", "verdict", "evidence", "per-mode spectral radius",
                                 "per-mode threshold rate [Hz]"),
                        rows=tuple(_row(n, r) for n, r in sets), status_column=1,
                        caption=f"Sampled-data verdict per implementation option set at "
                        f"{fmt(ctx.run.gainset.controller.sample_rate)} Hz (gain set {ctx.run.gainset.name})."))
    for n, r in sets:
        if r.orbit_trace is not None:
            svg, png = orbit_figure(r, n)
            blocks.append(FigureBlock(id=f"sampled-orbit-{len(blocks)}", svg=svg, png=png,
                                      caption=f"Verified periodic orbit of the sampled loop ({n}): phase plane and two "
                                      "periods in time (applied current in red)."))
            break
    blocks.extend(rate_blocks(sets))
    return Section(id=sid, title=TITLE, blocks=tuple(blocks), status=verdict.status)


__all__ = ["sampled_verdict_section", "orbit_figure", "rate_blocks", "TITLE"]
