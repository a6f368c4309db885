"""The report's sections, in order, and how to add one.

:data:`SECTIONS` lists every section as a :class:`SectionSpec` (id, builder); the report
renders them in this order (after the verdict box).  A builder is a function
``(SectionContext) -> Section`` that *presents* stage results and verdicts:

* it reads ``ctx.run`` (the typed stage results of :class:`~ppmc_verify.pipeline.run.PipelineRun`)
  and ``ctx.verdicts`` (:class:`~ppmc_verify.verdicts.Verdicts`);
* it decides no verdict (a section's status badge, if any, is a verdict's status) and
  computes no stage math (numbers come from the stages; formatting and drawing only);
* when its stage produced nothing it returns
  :func:`~ppmc_verify.report.model.unavailable_section` -- never an empty section.

To add a section:

1. if it needs a new stage result, add the stage to :func:`ppmc_verify.pipeline.run.run_pipeline`
   and a typed field to :class:`~ppmc_verify.pipeline.run.PipelineRun`;
2. write the builder in the report module of its topic (:mod:`.theory_sections`,
   :mod:`.sim_sections`, or a new ``report/<topic>_sections.py``), e.g.::

       def robustness_section(ctx: SectionContext) -> Section:
           res = ctx.run.robustness
           if res is None:
               return unavailable_section(ctx, "robustness", "Robustness", "robustness")
           return Section(id="robustness", title="Robustness", blocks=(Table(...),))

3. add one line ``SectionSpec("robustness", robustness_section)`` to :data:`SECTIONS` where
   it belongs in the reading order.  The tests check every section is present, in order,
   non-empty, and that ids are unique.

This module holds the registry and the sections of the whole build (gain set,
interpretations, reproducibility); the stage sections live in :mod:`.theory_sections` and
:mod:`.sim_sections` so that no file mixes topics.
"""

from __future__ import annotations

import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ppmc_verify.numfmt import fmt
from .model import KeyValues, Paragraph, Section, SectionContext, Table, matrix_text
from .sampled_section import sampled_verdict_section
from .sim_sections import assumption1_section, cases_section, fidelity_section, sampled_section
from .theory_sections import certificate_section, conditions_section, derivation_section, phase_plane_section

INTERPRETATIONS_DOC = "docs/interpretations.md"


# --------------------------------------------------------------------------- gain set


def gainset_section(ctx: SectionContext) -> Section:
    gs, m = ctx.run.gainset, ctx.run.model
    rows: list[tuple[str, str]] = []

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        else:
            rows.append((prefix, fmt(node, 8) if isinstance(node, float) else str(node)))

    walk("", gs.normalised())
    derived = (
        ("b = 1.5 n_p ψ_f / J (nominal) [rad/s² per A]", fmt(m.b, 8)),
        ("E_1 = [l1 l2 − k1, l1 + l2 − k2]", matrix_text([m.E1], 8)),
        ("ε(∞) = δ1 / L [rad/s²]", fmt(m.eps.limit, 8)),
        ("x(0) = [e(0), ė(0)] [rad, rad/s]", matrix_text([m.x0], 6, relative=True)),
    )
    return Section(id="gainset", title="Gain set", blocks=(
        KeyValues(items=(("name", gs.name), ("source", ctx.run.source), ("SHA-256 of the normalised gain set", gs.sha256()))),
        Table(columns=("key", "value"), rows=tuple(rows),
              caption="The normalised gain set (numbers evaluated, defaults filled in; keys in docs/gainset-format.md)."),
        Table(columns=("derived quantity", "value"), rows=derived, caption="Quantities the theory uses, from the gain set."),
    ))


# --------------------------------------------------------------------------- interpretations


def interpretation_notes(ctx: SectionContext) -> list[tuple[int, str, str]]:
    """The interpretations (docs/interpretations.md numbers) that applied to this build, with the choice used."""
    run = ctx.run
    out: list[tuple[int, str, str]] = []
    ok = run.ok_stages
    impl = run.gainset.implementation
    cond = run.conditions
    if cond is not None:
        ss = [r for r in cond.rows if r.equation == "sigma-sum"]
        ss_txt = f" Here σ1 + σ2 ≥ 0 {ss[0].status.value}." if ss else ""
        out.append((1, "Feasibility of the QP",
                    "Both the sufficient per-constraint condition (17) and the exact condition σ1(t) + σ2(t) ≥ 0 are reported;"
                    f" where the QP is infeasible the controller applies the documented fallback '{impl.infeasible_fallback}'." + ss_txt))
        out.append((2, "'For all t ≥ 0'",
                    "Each condition is a sum of exponentials in t, decided exactly over [0, ∞) by root isolation (not on a time grid); "
                    "the worst t (or the limit t → ∞) and the margin are reported. The figures only illustrate."))
        out.append((3, "Theorem 2's m", f"The smallest admissible m = 4 λmax(P_G) ‖E_1‖ = {fmt(cond.m, 6)} is used, "
                    "with P_G from Gᵀ P_G + P_G G = −I."))
        out.append((13, "x(0) ∈ C̄", "Theorem 1 needs h1, h2, φ1, ψ1 positive at t = 0 (the interior of C̄ of (14)); here x(0) "
                    + ("lies in C̄." if cond.x0_in_C_bar else "lies outside C̄, so Theorem 1 is not established from it.")))
    cert = run.certify
    if cert is not None:
        res = cert.results
        lit = res.get("literal")
        if lit is not None:
            sd = lit.structural_direction or {}
            why = f" — the tool found the structural direction v = [{', '.join(sd.get('v', []))}] in {sd.get('lmi')}" if sd else ""
            out.append((4, "(29a) as printed",
                        f"The literal (29) in R³ was tried: {lit.status.value}{why}. The certificate uses Ω0 restricted to x̄0 ∈ R² × {{0}}."))
        pd, jr = res.get("restricted-pd"), res.get("restricted-jr")
        parts = []
        if pd is not None:
            parts.append(f"positive-definite M_i, N_i as printed: {pd.status.value} ({pd.message})")
        if jr is not None:
            parts.append(f"Johansson–Rantzer symmetric nonnegative-entry multipliers: {jr.status.value}")
        if parts:
            out.append((6, "Region multipliers", "; ".join(parts) + ". The J&R multipliers are valid where σ_i ≥ 0, i.e. where (17) holds."))
        sc = (cert.certificate.data.get("scaling") or {}) if cert.certificate is not None else {}
        out.append((7, "Strict LMIs and numerics",
                    "Strict inequalities as explicit margins with a norm bound on the variables; power-of-two time and state scaling"
                    + (f" (time × {sc.get('time_scale')})" if sc else "")
                    + " mapped back exactly; a certificate with headroom (not the max-margin point); only solver status 'optimal' "
                    "is accepted, and the rounded certificate is re-checked exactly in rational arithmetic; infeasibility is "
                    "reported with its structural direction where one exists."))
    der = run.derivation
    if der is not None:
        diffs = der.printed_differences
        out.append((5, "Typo in F_i", "F_i uses lᵀ = [l1 l2, l1 + l2] (the paper prints l2 + l2)"
                    + (f"; the derivation detects the print's difference: {diffs[0]}" if diffs else "") + "."))
    if run.model.degenerate:
        cl = run.closed_loop
        out.append((8, "Remark 1 (degenerate gains)", "k1 = l1 l2 or k2 = l1 + l2: an entry of E_i is zero. "
                    + (str(cl.degenerate_description) if cl is not None and cl.degenerate_description else "")))
    if "sampled data" in ok or "simulation" in ok:
        out.append((9, "Sampled data", "The ZOH-discretised modes are analysed at the DSP rate (spectral radius, critical period) "
                    "and Cases I–III are simulated with the controller sampled at "
                    f"{fmt(run.gainset.controller.sample_rate)} Hz and zero-order hold."))
    if run.simulation is not None:
        out.append((10, "Assumption 1", "The lumped disturbance d (load and inertia mismatch) actually produced in each run is "
                    f"compared with δ0 = {fmt(run.gainset.disturbance.delta0)} and δ1 = {fmt(run.gainset.disturbance.delta1)} (see each case)."))
        ppc = run.ppc_derivation
        out.append((11, "The classic PPC (31)", "Re-derived with sympy from η, r, a1, a2: " + str(ppc.get("message", ""))
                    if ppc is not None else "re-derivation report not available (no PPC run produced it)"))
    if ok & {"simulation", "sampled data", "implementation variants"}:
        out.append((12, "Choices the paper leaves open",
                     f"observer fed the {impl.observer_current} current; current bound in the QP: {'yes' if impl.current_bound_in_qp else 'no'}; "
                     f"computation delay {impl.delay_samples} sample(s); velocity measurement '{impl.velocity}'"
                     + (f" ({impl.encoder_lines} lines ×4)" if impl.velocity == "encoder" else "")
                     + f"; infeasible-QP fallback '{impl.infeasible_fallback}' (gain set [implementation], defaults stated in the gain set table)."
                     + (" Each alternative is also simulated alone in Cases II and III (table in the sampled-data section)."
                        if "implementation variants" in ok else "")))
    out.sort(key=lambda r: r[0])
    return out


def interpretations_section(ctx: SectionContext) -> Section:
    rows = tuple((str(n), title, text) for n, title, text in interpretation_notes(ctx))
    return Section(id="interpretations", title="Interpretations used", blocks=(
        Paragraph(text="The paper leaves these points to the reader; each is a numbered item of the tool's documentation "
                  f"({INTERPRETATIONS_DOC}) with the choice the tool makes and why. Only the items that applied to this build "
                  "are listed, each with what was used here."),
        Table(columns=("item", "topic", "interpretation used"), rows=rows),
    ))


# --------------------------------------------------------------------------- reproducibility


def _git_dir_revision(start: "Path") -> str | None:
    """HEAD of the checkout holding ``start``, read from the .git files (no git process).

    git refuses a repository owned by another user ("dubious ownership") and may not be
    installed; a clone is still a clone.  Handles a worktree's ``.git`` file and packed refs.
    """
    from pathlib import Path

    for d in (start, *start.parents):
        g = d / ".git"
        if g.is_file():
            text = g.read_text(encoding="utf-8", errors="replace").strip()
            if not text.startswith("gitdir:"):
                return None
            g = (d / text.split(":", 1)[1].strip()).resolve()
        if not g.is_dir():
            continue
        head = (g / "HEAD").read_text(encoding="utf-8", errors="replace").strip()
        if not head.startswith("ref:"):
            return head[:12] or None
        ref = head.split(":", 1)[1].strip()
        common = g
        if (g / "commondir").is_file():
            common = (g / (g / "commondir").read_text().strip()).resolve()
        for base in (g, common):
            if (base / ref).is_file():
                return (base / ref).read_text().strip()[:12]
            packed = base / "packed-refs"
            if packed.is_file():
                for line in packed.read_text().splitlines():
                    if line.endswith(" " + ref):
                        return line.split()[0][:12]
        return None
    return None


def _source_revision() -> str:
    """The git revision of the package source when it is a checkout.

    Asked from git first (it also says whether the sources were modified), then read
    from the .git files; "not a git checkout (an installed package)" only when neither finds one.
    """
    import subprocess
    from pathlib import Path

    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, timeout=5)
        if rev.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "--",
                                    str(here.parent)], capture_output=True, text=True, timeout=5)
            return rev.stdout.strip() + (" (package sources modified since)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        found = _git_dir_revision(here)
    except OSError:
        found = None
    if found:
        return f"{found} (read from .git; git could not say whether the sources were modified)"
    return "not a git checkout (an installed package)"


def versions() -> tuple[tuple[str, str], ...]:
    """(package, version) of the tool and its dependencies."""
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for pkg in ("ppmc-verify", "numpy", "scipy", "sympy", "cvxpy", "clarabel", "control", "pydantic", "matplotlib", "jinja2", "weasyprint"):
        try:
            out.append((pkg, version(pkg)))
        except PackageNotFoundError:
            out.append((pkg, "not installed"))
    return tuple(out)


def _recheck(run: Any) -> str:
    """The one command that re-checks every verdict: check-cert on the verdicts bundle written beside the report."""
    from ppmc_verify.certificate.bundle import recheck_command, verdicts_file_for

    f = verdicts_file_for(run.certificate_file)
    if f is None:
        return "no verdicts bundle written (library call without file names); `ppmc-verify report` writes one"
    return (f"{recheck_command(f)} (the checker recomputes (17), σ1 + σ2 ≥ 0, x(0) ∈ C̄ and (28) from the gain set "
            "and checks the embedded certificate of (29); each verdict proved, refuted or not established)")


def _machine() -> str:
    """Where this build ran (the stage times below are this build's own): cores, CPU model, load average."""
    import os

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), model)
    except OSError:
        pass
    try:
        load = "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min) when written"
    except (OSError, AttributeError):
        load = "load average not available"
    return f"{os.cpu_count() or '?'} cores, {model or 'CPU model not available'}; {load}"


def reproducibility_section(ctx: SectionContext) -> Section:
    run = ctx.run
    stage_rows = tuple((s.name, s.outcome, f"{s.seconds:.2f}", s.message) for s in run.records)
    return Section(id="reproducibility", title="Reproducibility", blocks=(
        KeyValues(items=(
            ("command line", ctx.command),
            ("date (UTC)", ctx.generated),
            ("gain set", run.gainset.name),
            ("gain-set SHA-256", run.gainset.sha256()),
            ("simulation duration scale", fmt(run.duration_scale)),
            ("source revision", _source_revision()),
            ("re-check every verdict", _recheck(run)),
            ("python", sys.version.split()[0]),
            ("platform", platform.platform()),
            ("machine", _machine()),
        )),
        Table(columns=("package", "version"), rows=ctx.versions, caption="Tool and dependency versions."),
        Table(columns=("stage", "outcome", "time [s]", "message"), rows=stage_rows,
              caption="Pipeline stages of this build (measured in this run, on the machine above; "
                      "benchmarks/bench_pipeline.py measures cold and warm runs)."),
    ))


# --------------------------------------------------------------------------- the registry


@dataclass(frozen=True)
class SectionSpec:
    """One section of the report: its id (the HTML anchor) and its builder."""

    id: str
    build: Callable[[SectionContext], Section]


from ppmc_verify.report.performance_section import performance_section  # noqa: E402

SECTIONS: tuple[SectionSpec, ...] = (
    SectionSpec("gainset", gainset_section),
    SectionSpec("performance", performance_section),
    SectionSpec("interpretations", interpretations_section),
    SectionSpec("derivation", derivation_section),
    SectionSpec("conditions", conditions_section),
    SectionSpec("certificate", certificate_section),
    SectionSpec("phase-plane", phase_plane_section),
    SectionSpec("cases", cases_section),
    SectionSpec("sampled-data", sampled_section),
    SectionSpec("sampled-verdict", sampled_verdict_section),
    SectionSpec("fidelity", fidelity_section),
    SectionSpec("assumption-1", assumption1_section),
    SectionSpec("reproducibility", reproducibility_section),
)
"""Every section, in reading order (add one line here to add a section; see the module docstring)."""

SECTION_IDS = tuple(s.id for s in SECTIONS)


def build_sections(ctx: SectionContext) -> tuple[Section, ...]:
    """Every section of :data:`SECTIONS`, in order; a builder's id must match its spec."""
    out = []
    for spec in SECTIONS:
        sec = spec.build(ctx)
        if sec.id != spec.id:  # a programming error, not a stage failure
            raise ValueError(f"section builder {spec.build.__name__} returned id {sec.id!r}, registered as {spec.id!r}")
        out.append(sec)
    return tuple(out)


__all__ = ["SECTIONS", "SECTION_IDS", "SectionSpec", "build_sections", "interpretation_notes", "versions"]
