"""Render a :class:`~ppmc_verify.report.model.ReportModel` to HTML (Jinja2) and PDF (WeasyPrint).

The HTML is self-contained: CSS inline, figures and mathematics as inline SVG,
no script, no external resource -- it opens offline.  Jinja2 runs with
autoescape on, so every string from the user (gain-set name, file names,
messages quoting values) is escaped; only the SVG produced by
:mod:`ppmc_verify.report.figures` is marked safe.

The PDF is WeasyPrint's rendering of the same HTML (print stylesheet in the
template), with a URL fetcher that refuses every fetch, so rendering never
touches the network either.
"""

from __future__ import annotations

import functools
import re
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from ppmc_verify.status import Status
from .model import ReportModel


def _status_class(status: Any) -> str:
    value = status.value if isinstance(status, Status) else str(status)
    return value.replace(" ", "-")


_NUMBER = re.compile(r"^\s*[-+−]?(\d+\.?\d*|\.\d+)([eE][-+−]?\d+)?\s*(\S{0,6})?\s*$")


def _is_number_text(text: Any) -> bool:
    """One number, optionally with a short unit ("7.68484e+10", "0.0208 rad")."""
    return isinstance(text, str) and len(text) <= 32 and _NUMBER.match(text) is not None


def _is_status_word(text: str) -> bool:
    return text in {s.value for s in Status}


@functools.lru_cache(maxsize=1)
def _env() -> Environment:
    env = Environment(
        loader=PackageLoader("ppmc_verify", "report/templates"),
        autoescape=select_autoescape(enabled_extensions=("html", "j2"), default=True, default_for_string=True),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["status_class"] = _status_class
    env.filters["svg"] = lambda s: Markup(s)  # figures.py output only (never user text)
    env.tests["status_word"] = _is_status_word
    env.tests["number_text"] = _is_number_text  # a cell holding one number: never broken (report.css td.num)
    return env


def render_html(model: ReportModel, *, for_pdf: bool = False) -> str:
    """The report as one self-contained HTML document (str).

    ``for_pdf`` embeds the figures as PNG images instead of inline SVG (the
    print version handed to WeasyPrint; same figures, rasterised at 150 dpi).
    """
    return _env().get_template("report.html.j2").render(r=model, Status=Status, for_pdf=for_pdf)


def _url_fetcher() -> Any:
    """A fetcher that reads only the embedded ``data:`` images; any other URL is refused (no network, no files)."""
    import weasyprint

    urls = getattr(weasyprint, "urls", None)
    if urls is not None and hasattr(urls, "URLFetcher"):  # WeasyPrint >= 68: a class with allowed protocols
        return urls.URLFetcher(allowed_protocols=("data",))

    def fetch(url: str, *args: Any, **kwargs: Any) -> Any:  # older WeasyPrint: a function
        if url.startswith("data:"):
            return weasyprint.default_url_fetcher(url, *args, **kwargs)
        raise ValueError(f"report rendering does not fetch resources (refused {url!r})")

    return fetch


def preload_pdf() -> None:
    """Import WeasyPrint (~0.8 s) ahead of :func:`render_pdf`: given to the pipeline as ``idle`` work, it runs while
    this process waits for the stages' workers instead of adding to the end of a report that writes a PDF."""
    import weasyprint  # noqa: F401


def render_pdf(model: ReportModel, html: str | None = None) -> bytes:
    """The report as PDF bytes: WeasyPrint rendering of :func:`render_html` with ``for_pdf=True``.

    ``html`` overrides the document to render (e.g. a custom print version).
    """
    import logging

    import weasyprint

    # WeasyPrint logs CSS it does not support at WARNING; that is not the user's business.
    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    doc = weasyprint.HTML(string=html if html is not None else render_html(model, for_pdf=True), url_fetcher=_url_fetcher())
    return doc.write_pdf()


__all__ = ["render_html", "render_pdf"]
