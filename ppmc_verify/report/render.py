"""Render a :class:`~ppmc_verify.report.build.ReportModel` to HTML (Jinja2) and PDF (WeasyPrint).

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
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from ..status import Status
from .build import ReportModel


def _status_class(status: Any) -> str:
    value = status.value if isinstance(status, Status) else str(status)
    return value.replace(" ", "-")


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
    return env


def render_html(model: ReportModel) -> str:
    """The report as one self-contained HTML document (str)."""
    return _env().get_template("report.html.j2").render(r=model, Status=Status)


def _refuse_fetch(url: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
    # The HTML references nothing external; refusing every fetch makes that a guarantee.
    raise ValueError(f"report rendering does not fetch resources (refused {url!r})")


def render_pdf(model: ReportModel, html: str | None = None) -> bytes:
    """The report as PDF bytes (WeasyPrint rendering of :func:`render_html`)."""
    import logging

    import weasyprint

    # WeasyPrint logs CSS it does not support at WARNING; that is not the user's business.
    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    doc = weasyprint.HTML(string=html if html is not None else render_html(model), url_fetcher=_refuse_fetch)
    return doc.write_pdf()


__all__ = ["render_html", "render_pdf"]
