"""The verification report: the whole pipeline into one HTML and one PDF.

Public surface::

    build_report(gainset, *, duration_scale=1.0, ...) -> ReportModel   # run the pipeline, then present it
    report_from_run(run, *, command=...) -> ReportModel                # present a PipelineRun already made
    render_html(model) -> str
    render_pdf(model) -> bytes
    write_report(model, html=..., pdf=..., certificate=..., force=...) -> (html, pdf, certificate paths)

The report is a renderer: the stages run in :mod:`ppmc_verify.pipeline.run`, the verdicts are
decided in :mod:`ppmc_verify.verdicts`, and the sections of :mod:`.sections` present both.
A stage that is skipped or fails yields an explicit section and a *not established* verdict.
"""

from __future__ import annotations

from pathlib import Path

from collections.abc import Callable, Sequence
from typing import Any

from ppmc_verify.pipeline.run import STAGE_NAMES, PipelineRun, StageRecord, run_pipeline
from ppmc_verify.certificate.bundle import verdicts_bundle, verdicts_file_for
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.verdicts import CLAIMS as VERDICT_NAMES
from ppmc_verify.verdicts import Verdict
from .model import ReportModel, Section, SectionContext
from .performance_section import option_set_rows
from .render import render_html, render_pdf
from .sections import SECTION_IDS, build_sections, versions
from .verdict_box import verdict_box


def report_from_run(run: PipelineRun, *, command: str | None = None) -> ReportModel:
    """The report of a pipeline run: the verdicts of :mod:`ppmc_verify.verdicts` and every section of :data:`SECTION_IDS`."""
    import datetime as _dt
    import sys

    generated = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    cmd = command if command is not None else "build_report(...) (library call: " + " ".join(sys.argv) + ")"
    verdicts = run.verdicts()
    ctx = SectionContext(run=run, verdicts=verdicts, command=cmd, generated=generated, versions=versions())
    gs = run.gainset
    return ReportModel(
        title=f"Verification report: {gs.name}", gainset_name=gs.name, gainset_sha256=gs.sha256(), verdict_set=verdicts,
        sections=build_sections(ctx), stages=run.records, generated=generated, command=cmd, versions=ctx.versions,
        duration_scale=run.duration_scale, certificate_json=run.certificate_json, certificate_file=run.certificate_file,
        verdicts_json=_verdicts_json(run), verdicts_file=verdicts_file_for(run.certificate_file),
        box=verdict_box(verdicts, run), performance_option_sets=option_set_rows(run),
    )


def _verdicts_json(run: PipelineRun) -> str | None:
    """The verdicts bundle of the run (None when the conditions stage gave no report)."""
    import json

    from ppmc_verify.theory.conditions import ConditionsReport

    if not isinstance(run.conditions, ConditionsReport):
        return None
    cert = None
    if run.certificate_json is not None:
        data = json.loads(run.certificate_json)
        cert = data if isinstance(data, dict) and data.get("kind") == "ppmc" else None
    return json.dumps(verdicts_bundle(run.gainset, run.conditions, cert), indent=1, allow_nan=False) + "\n"


def build_report(
    gainset: GainSet | str | None = None,
    *,
    duration_scale: float = 1.0,
    command: str | None = None,
    source: str | None = None,
    progress: Callable[[str], None] | None = None,
    certificate_file: str | None = None,
    skip: Sequence[str] = (),
    parallel: bool | None = None,
    workers: int | None = None,
    cache: bool = True,
    margins: bool = True,
    idle: Sequence[Callable[[], Any]] = (),
) -> ReportModel:
    """Run the whole pipeline on ``gainset`` (:func:`ppmc_verify.pipeline.run.run_pipeline`) and present it.

    ``gainset`` is a GainSet, a TOML path, or None for the paper's configuration;
    ``duration_scale`` in (0, 1] scales the simulated durations (recorded in the report);
    ``skip`` names stages of :data:`STAGE_NAMES` not to run (their sections and verdicts say so);
    ``workers``/``cache``/``margins``/``parallel``/``idle`` as in :func:`~ppmc_verify.pipeline.run.run_pipeline`; ``progress`` is called with
    each stage's name; ``certificate_file`` is the name the certificate will be written to.
    Never raises for a failed stage; raises :class:`~ppmc_verify.errors.InputError` for bad input.
    """
    from ppmc_verify.names import canonical_stage

    skip = tuple(canonical_stage(s, STAGE_NAMES, flag="skip") for s in skip)  # 'critical-rates' is 'critical rates'
    run = run_pipeline(gainset, duration_scale=duration_scale, source=source, progress=progress, skip=skip,
                       parallel=parallel, certificate_file=certificate_file, workers=workers, cache=cache,
                       margins=margins, idle=idle)
    from ppmc_verify.report.figcache import disk_cache

    disk_cache(cache)  # rendered figures and equations too (content-addressed: the same drawing)
    try:
        model = report_from_run(run, command=command)
    finally:
        disk_cache(True)
    if progress is not None:
        progress("figures")
    return model


def default_paths(name: str, directory: str | Path = "reports") -> tuple[Path, Path, Path]:
    """reports/<name>.html, reports/<name>.pdf and reports/<name>.certificate.json (name made file-safe)."""
    safe = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in name).strip("._") or "report"
    d = Path(directory)
    return d / f"{safe}.html", d / f"{safe}.pdf", d / f"{safe}.certificate.json"


def write_report(
    model: ReportModel,
    *,
    html: str | Path | None,
    pdf: str | Path | None,
    certificate: str | Path | None = None,
    force: bool = False,
    verdicts: str | Path | None = None,
) -> tuple[Path | None, Path | None, Path | None]:
    """Render and write the HTML, the PDF and the certificate as one set (all or none); an existing file needs ``force``.

    Everything is rendered first; then :func:`ppmc_verify.fileio.atomic_write_set` places the
    files (a killed or failed write leaves none of the new ones).  The certificate is written
    only when the model holds one (``model.certificate_json``).
    """
    from ppmc_verify.fileio import atomic_write_set, check_writable

    cert_path = certificate if (certificate is not None and model.certificate_json is not None) else None
    verdicts_path = verdicts if (verdicts is not None and model.verdicts_json is not None) else None
    check_writable([p for p in (html, pdf, cert_path, verdicts_path) if p is not None], force=force)
    items = []
    if html is not None:
        items.append((html, render_html(model)))
    if pdf is not None:
        items.append((pdf, render_pdf(model)))
    if cert_path is not None:
        items.append((cert_path, model.certificate_json))
    if verdicts_path is not None:  # the verdicts bundle, re-checkable by `ppmc-verify check-cert`
        items.append((verdicts_path, model.verdicts_json))
    atomic_write_set(items, force=force)
    out_html = Path(html) if html is not None else None
    out_pdf = Path(pdf) if pdf is not None else None
    out_cert = Path(cert_path) if cert_path is not None else None
    return out_html, out_pdf, out_cert


__all__ = [
    "ReportModel",
    "SECTION_IDS",
    "STAGE_NAMES",
    "Section",
    "StageRecord",
    "VERDICT_NAMES",
    "Verdict",
    "build_report",
    "report_from_run",
    "default_paths",
    "render_html",
    "render_pdf",
    "write_report",
]
