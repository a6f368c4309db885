"""The verification report (issue 6): the whole pipeline into one HTML and one PDF.

Public surface::

    build_report(gainset, *, duration_scale=1.0, ...) -> ReportModel
    render_html(model) -> str
    render_pdf(model) -> bytes
    write_report(model, html=..., pdf=..., force=...) -> (html_path, pdf_path)

The report presents the results of the earlier stages; it decides nothing.  A
stage that is missing or fails yields an explicit section and a *not
established* verdict (see :mod:`ppmc_verify.report.build`).
"""

from __future__ import annotations

from pathlib import Path

from .build import (
    SECTION_IDS,
    VERDICT_NAMES,
    ReportModel,
    Section,
    StageRecord,
    VerdictEntry,
    build_report,
)
from .render import render_html, render_pdf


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
) -> tuple[Path | None, Path | None, Path | None]:
    """Render and write the HTML, the PDF and the certificate as one set (all or none); an existing file needs ``force``.

    Everything is rendered first; then :func:`ppmc_verify.fileio.atomic_write_set` places the
    files (a killed or failed write leaves none of the new ones).  The certificate is written
    only when the model holds one (``model.certificate_json``).
    """
    from ppmc_verify.fileio import atomic_write_set, check_writable

    cert_path = certificate if (certificate is not None and model.certificate_json is not None) else None
    check_writable([p for p in (html, pdf, cert_path) if p is not None], force=force)
    items = []
    if html is not None:
        items.append((html, render_html(model)))
    if pdf is not None:
        items.append((pdf, render_pdf(model)))
    if cert_path is not None:
        items.append((cert_path, model.certificate_json))
    atomic_write_set(items, force=force)
    out_html = Path(html) if html is not None else None
    out_pdf = Path(pdf) if pdf is not None else None
    out_cert = Path(cert_path) if cert_path is not None else None
    return out_html, out_pdf, out_cert


__all__ = [
    "ReportModel",
    "SECTION_IDS",
    "Section",
    "StageRecord",
    "VERDICT_NAMES",
    "VerdictEntry",
    "build_report",
    "default_paths",
    "render_html",
    "render_pdf",
    "write_report",
]
