"""The report's data model: sections made of blocks, and the verdicts they present.

A :class:`ReportModel` is a tree of small frozen dataclasses rendered by
:mod:`ppmc_verify.report.render` to HTML and PDF; nothing here knows about HTML and
nothing here decides a verdict -- :attr:`ReportModel.verdicts` is the
:class:`~ppmc_verify.verdicts.Verdicts` of :mod:`ppmc_verify.verdicts`, taken as is.

Blocks a section may hold (the ``block`` field tells the template which one):
:class:`Paragraph`, :class:`Heading`, :class:`Table`, :class:`FigureBlock`, :class:`MathBlock`, :class:`KeyValues`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from ppmc_verify.pipeline.run import StageRecord
from ppmc_verify.status import Status
from ppmc_verify.verdicts import Verdict, Verdicts


@dataclass(frozen=True, kw_only=True)
class Paragraph:
    """Text; ``kind`` selects the style: plain text, a note, a warning or an unavailability notice."""

    text: str
    kind: Literal["text", "note", "warning", "unavailable"] = "text"
    block: str = "paragraph"


@dataclass(frozen=True, kw_only=True)
class Heading:
    """A sub-heading inside a section; in print it stays on the page of what follows it (its lead and figure)."""

    text: str
    lead: str = ""
    """A sentence printed under the heading, kept with it."""
    block: str = "heading"


@dataclass(frozen=True, kw_only=True)
class Table:
    """A table of strings; ``status_column`` marks a column holding verdict words (styled)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    status_column: int | None = None
    block: str = "table"


@dataclass(frozen=True, kw_only=True)
class FigureBlock:
    """A figure as inline SVG produced by :mod:`.figures` (trusted markup, never user text)."""

    id: str
    svg: str
    caption: str
    png: str = ""
    """The same figure as base64 PNG, used by the PDF (empty: the PDF uses the SVG)."""
    block: str = "figure"


@dataclass(frozen=True, kw_only=True)
class MathLine:
    """One displayed formula: a label and its rendered SVG (matplotlib mathtext)."""

    label: str
    svg: str
    note: str = ""


@dataclass(frozen=True, kw_only=True)
class MathMatrix:
    """A displayed matrix ``name = [cells]``; every cell a rendered SVG."""

    label: str
    name_svg: str
    cells: tuple[tuple[str, ...], ...]
    note: str = ""


@dataclass(frozen=True, kw_only=True)
class MathBlock:
    """A sequence of displayed formulas and matrices."""

    items: tuple[MathLine | MathMatrix, ...]
    caption: str = ""
    block: str = "math"


@dataclass(frozen=True, kw_only=True)
class KeyValues:
    """A definition list of (key, value) pairs."""

    items: tuple[tuple[str, str], ...]
    block: str = "keyvalues"


Block = Paragraph | Heading | Table | FigureBlock | MathBlock | KeyValues


@dataclass(frozen=True, kw_only=True)
class Section:
    """A report section; ``available`` false when its stage is missing or failed (the text says why)."""

    id: str
    title: str
    blocks: tuple[Block, ...]
    available: bool = True
    status: Status | None = None


@dataclass(frozen=True, kw_only=True)
class ReportModel:
    """The whole verification report, ready to render (HTML and PDF show the same content)."""

    title: str
    gainset_name: str
    gainset_sha256: str
    verdict_set: Verdicts
    sections: tuple[Section, ...]
    stages: tuple[StageRecord, ...]
    generated: str
    command: str
    versions: tuple[tuple[str, str], ...]
    duration_scale: float = 1.0
    certificate_json: str | None = field(default=None, repr=False)
    """The certificate file's text (written next to the report by the CLI), None without a certificate."""
    certificate_file: str | None = None
    verdicts_json: str | None = field(default=None, repr=False)
    """The verdicts bundle's text (:mod:`ppmc_verify.certificate.bundle`, re-checkable by ``check-cert``), written beside."""
    verdicts_file: str | None = None
    gate: tuple[str, ...] = ("Prescribed performance (DSP rate)",)
    """The claims the overall verdict (and the exit code) is decided on (``--gate``; default the design verdict)."""
    box: tuple[Any, ...] = ()
    """The verdict box's rows (:func:`~ppmc_verify.report.verdict_box.verdict_box`); empty: built from the verdicts."""
    performance_option_sets: tuple[dict[str, str], ...] = ()
    """The design verdict per option set (:func:`~ppmc_verify.report.performance_section.option_set_rows`)."""

    @property
    def box_rows(self) -> tuple[Any, ...]:
        """The rows of the verdict box, one per verdict in order."""
        if self.box:
            return self.box
        from .verdict_box import verdict_box

        return verdict_box(self.verdicts)

    @property
    def verdicts(self) -> tuple[Verdict, ...]:
        """The verdicts in :data:`ppmc_verify.verdicts.CLAIMS` order (the design verdict first)."""
        return self.verdict_set.items

    @property
    def status(self) -> Status:
        """HOLDS only if every gated verdict holds (:attr:`gate`)."""
        return self.verdict_set.gated(self.gate).status

    @property
    def status_all(self) -> Status:
        """HOLDS only if every verdict holds (``--gate all``)."""
        return self.verdict_set.status

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    def verdict(self, claim: str) -> Verdict:
        return self.verdict_set[claim]

    def section(self, id: str) -> Section:
        for s in self.sections:
            if s.id == id:
                return s
        raise KeyError(id)

    def to_dict(self) -> dict[str, Any]:
        """Verdicts and stage records as plain data (for ``--json``)."""
        return {
            "gainset": self.gainset_name,
            "gainset_sha256": self.gainset_sha256,
            "verdict": self.status.value,
            "gate": list(self.gate),
            "verdicts": [v.to_dict() for v in self.verdicts],
            "stages": [{"name": s.name, "outcome": s.outcome, "seconds": s.seconds, "message": s.message} for s in self.stages],
            "duration_scale": self.duration_scale,
            "certificate_file": self.certificate_file if self.certificate_json is not None else None,
            "verdicts_file": self.verdicts_file if self.verdicts_json is not None else None,
            "performance_option_sets": [dict(r) for r in self.performance_option_sets],
        }


__all__ = ["Block", "FigureBlock", "Heading", "KeyValues", "MathBlock", "MathLine", "MathMatrix", "Paragraph", "ReportModel", "Section",
           "StageRecord", "Table"]


# --------------------------------------------------------------------------- what a section builder gets


@dataclass(frozen=True, kw_only=True)
class SectionContext:
    """Everything a section builder may read: the stage results, the verdicts, the build's metadata.

    A builder presents these; it computes no stage math and decides no verdict (it reads
    ``verdicts`` for that).
    """

    run: Any
    """The :class:`~ppmc_verify.pipeline.run.PipelineRun` (typed stage results and stage records)."""
    verdicts: Verdicts
    command: str
    generated: str
    versions: tuple[tuple[str, str], ...]


def unavailable(ctx: SectionContext, stage: str, what: str) -> Paragraph:
    """The notice for a stage without a result: what is missing and why (the stage record's message)."""
    rec = ctx.run.record(stage)
    word = {"skipped": "skipped", "failed": "failed"}.get(rec.outcome, rec.outcome)
    return Paragraph(kind="unavailable", text=f"{what}: stage '{stage}' {word}: {rec.message}. Nothing here is established.")


def unavailable_section(ctx: SectionContext, id: str, title: str, stage: str, extra: tuple[Block, ...] = ()) -> Section:
    """A section whose stage produced nothing: stated, never silently empty."""
    return Section(id=id, title=title, available=False, status=Status.NOT_ESTABLISHED,
                   blocks=(unavailable(ctx, stage, "This section"), *extra))


def matrix_text(M: Any, digits: int = 8, *, relative: bool = False) -> str:
    """A numeric matrix as one line, rows separated by ';'.

    An entry below the round-off of the matrix's scale (64 ulp of its largest entry) prints as 0:
    x(0) = [-3π/2, -4.5e-16] is [-4.71239, 0], the second entry being sin(3π/2)'s rounding, not data.
    With ``relative`` an entry below ``digits`` significant digits of the largest one prints as 0 too
    (a state vector, whose entries share one scale).
    """
    import numpy as np

    from ppmc_verify.numfmt import fmt

    A = np.atleast_2d(np.asarray(M, dtype=float))
    finite = np.abs(A[np.isfinite(A)])
    scale = float(finite.max()) if finite.size else 0.0
    floor = max(64 * np.finfo(float).eps * scale, 0.5 * 10.0 ** (-digits) * scale if relative else 0.0)

    def one(v: float) -> str:
        return "0" if (math.isfinite(v) and abs(v) < floor) else fmt(v, digits)

    return "[" + "; ".join(", ".join(one(float(v)) for v in row) for row in A) + "]"


__all__ += ["SectionContext", "matrix_text", "unavailable", "unavailable_section"]
