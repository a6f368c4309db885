"""`ppmc-verify report [GAINSET] [--html FILE] [--pdf FILE] [--skip STAGE ...] [--force] [--json]`: the main job.

Runs the whole pipeline and writes a self-contained HTML report and a PDF of the
same content (default names <name>-<hash>.html/.pdf/.certificate.json in reports/; when
one output is given the others go beside it with its stem: --html r2/r.html writes r2/r.pdf).  Existing
files are refused before any work unless --force.  Exit 0 when every verdict
holds, 1 when some verdict fails or is not established, 2 on bad input.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ._app import (FORCE_OPT, GAINSET_ARG, JSON_OPT, app, beside_first, claims_of, console, edge, load,
                   output_stem, print_json, progress, show_progress, stage_lines)


@app.command("report")
@edge
def report(
    gainset: Path = GAINSET_ARG,
    html: Path = typer.Option(None, "--html", help="HTML output file; default the first output given with .html, "
                              "else reports/<name>-<hash>.html (hash: the gain set's SHA-256, 8 digits).", show_default=False),
    pdf: Path = typer.Option(None, "--pdf", help="PDF output file; default the first output given with .pdf "
                             "(--html r.html: r.pdf).", show_default=False),
    cert: Path = typer.Option(None, "--cert", help="Certificate file; default the first output given with "
                              ".certificate.json.", show_default=False),
    no_pdf: bool = typer.Option(False, "--no-pdf", help="Write no PDF (HTML only)."),
    observer_discretisation: str = typer.Option(None, "--observer-discretisation",
                                                help="Override [implementation] observer_discretisation: euler, "
                                                "exact-hold or tustin (docs/simulation.md)."),
    skip: list[str] = typer.Option([], "--skip", metavar="STAGE", help="Do not run this pipeline stage (repeatable; e.g. "
                                   "critical-rates): its section and the verdicts that need it say so; '-' or '_' "
                                   "may stand for a space. Stages: conditions, "
                                   "derivation, closed loop, certificate, simulation, sampled data, sampled verdict, "
                                   "critical rates, prescribed performance, validation, implementation variants, fidelity."),
    gate: list[str] = typer.Option([], "--gate", metavar="CLAIM", help="Decide the overall verdict and the exit code "
                                   "on this claim (repeatable): design (default: Prescribed performance (DSP rate)), "
                                   "all (every claim) or a claim name."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Neither read nor write the results cache (every stage "
                                  "computed afresh; `ppmc-verify cache clear` empties it)."),
    margins: bool = typer.Option(True, "--margins/--no-margins", help="Bracket the design verdict's margins (rate, "
                                 "disturbance scale, delay; the slowest stage); --no-margins leaves them out and the "
                                 "report says so (the verdicts are unchanged)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress on stderr."),
    force: bool = FORCE_OPT,
    json_output: bool = JSON_OPT,
) -> None:
    """The whole pipeline into one verification report (HTML and PDF); exit 0 iff every gated claim holds."""
    from ppmc_verify.fileio import check_writable
    from ppmc_verify.verdicts import exit_code
    from ..report import STAGE_NAMES, build_report, write_report
    from ..report.render import preload_pdf

    from ppmc_verify.names import canonical_stage

    skip = [canonical_stage(st, STAGE_NAMES) for st in skip]  # 'critical-rates' names the stage 'critical rates'

    from ppmc_verify.verdicts import resolve_gates

    gates = resolve_gates(gate)
    gs = load(gainset)
    if observer_discretisation is not None:
        gs = gs.with_updates(**{"implementation.observer_discretisation": observer_discretisation})
    stem = output_stem(gs.name, gs.sha256())
    # every output not given goes beside the first one given, with its stem (reports/ when none is)
    out_html, out_pdf, out_cert = beside_first([html, None if no_pdf else pdf, cert],
                                               [f"{stem}.html", f"{stem}.pdf", f"{stem}.certificate.json"], Path("reports"),
                                               stem=stem)
    if no_pdf:
        out_pdf = None
    from ppmc_verify.certificate.bundle import verdicts_file_for

    out_verdicts = Path(verdicts_file_for(out_cert))  # beside the certificate: re-checkable by check-cert
    # Refuse before the long work, not after it.
    check_writable([p for p in (out_html, out_pdf, out_cert, out_verdicts) if p is not None], force=force)
    command = " ".join(["ppmc-verify", *sys.argv[1:]])
    order = [*STAGE_NAMES, "figures", "writing"]

    def finished(name: str) -> None:  # the stages run in this order: name the one that starts now
        i = order.index(name) if name in order else len(order) - 2
        advance(1, order[i + 1] if i + 1 < len(order) else None)

    lines = stage_lines(len(order), enabled=not quiet and not sys.stderr.isatty())
    bar = show_progress(json_output) and not quiet and sys.stderr.isatty()
    with progress(bar, "report", total=len(order)) as advance:
        advance(0, order[0])

        def step(name: str) -> None:
            finished(name)
            lines(name)

        model = build_report(gs, command=command, source=str(gainset) if gainset else None, progress=step,
                             certificate_file=str(out_cert), skip=tuple(skip), cache=not no_cache,
                             margins=margins, idle=(preload_pdf,) if out_pdf is not None else ())
        from dataclasses import replace

        model = replace(model, gate=gates)
        written_html, written_pdf, written_cert = write_report(model, html=out_html, pdf=out_pdf, certificate=out_cert, force=force,
                                                               verdicts=out_verdicts)
        written_verdicts = out_verdicts if model.verdicts_json is not None else None
        advance(1)
        lines("writing")
    if json_output:
        data = model.to_dict()
        data["html"] = str(written_html) if written_html else None
        data["pdf"] = str(written_pdf) if written_pdf else None
        data["certificate"] = str(written_cert) if written_cert else None
        data["verdicts_bundle"] = str(written_verdicts) if written_verdicts else None
        data["claims"] = claims_of(model.verdicts)  # "verdict" (all five claims) is at the top level already
        print_json(data)
    else:
        width = max(len(v.claim) for v in model.verdicts)
        for v in model.verdicts:
            console.print(f"{v.claim:<{width}}  {v.status.value:<16} {v.reason}", markup=False, soft_wrap=True)
        console.print(f"overall: {model.status.value} (gated by: {', '.join(model.gate)})", markup=False)
        for p in (written_html, written_pdf, written_cert, written_verdicts):
            if p is not None:
                console.print(f"wrote {p}", markup=False)
    raise typer.Exit(exit_code(model.status))
