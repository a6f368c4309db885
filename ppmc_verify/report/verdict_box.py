"""The verdict box: the verdicts of :mod:`ppmc_verify.verdicts` as rows that read at a glance.

Presentation only -- every status is the verdicts stage's.  What this adds:

* an *information* word for a sub-row that is shown for information and decides nothing (the
  verdicts stage carries it as ``skipped`` with "(information)" in its claim; "skipped" would say the
  stage did not run);
* evidence without the sub-row's own label repeated in front of it ("(17), i = 1 — margin 9990",
  not "(17), i = 1 — (17), i = 1: margin 9990");
* for a claim decided by the gain set's own implementation options while other option sets are shown
  beside it (the pipeline's ``sampled_verdicts``, own options first): the deciding row is marked and
  the others are grouped "for comparison", with a sentence saying that only the own options decide.

No claim name is written here: the box takes any number of rows in the verdicts' order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ppmc_verify.status import Status
from ppmc_verify.verdicts import Verdict

INFORMATION = "information"
"""The word shown for a sub-row that is information only (never a verdict)."""

_INFO_TAG = "(information)"


@dataclass(frozen=True, kw_only=True)
class BoxPart:
    """One bullet under a claim: its word, its label and its evidence (label not repeated)."""

    label: str
    word: str
    css: str
    evidence: str = ""
    group: str = ""
    """'' (a part of the claim), 'decides' (the option set that decides), 'comparison' or 'information'."""


@dataclass(frozen=True, kw_only=True)
class BoxRow:
    """One claim of the verdict box."""

    claim: str
    status: Status
    reason: str
    evidence: str
    parts: tuple[BoxPart, ...] = ()
    note: str = ""
    """A sentence the reader needs to read the bullets right (e.g. which option set decides)."""

    @property
    def css(self) -> str:
        return self.status.value.replace(" ", "-")

    @property
    def anchor(self) -> str:
        return "verdict-" + "".join(c if c.isalnum() else "-" for c in self.claim.lower()).strip("-")


def is_information(v: Verdict) -> bool:
    """A sub-row shown for information only: it is neither a proof nor a counterexample."""
    return bool(getattr(v, "information", False)) or (v.status is Status.SKIPPED and _INFO_TAG in v.claim)


def strip_label(label: str, evidence: str) -> str:
    """``evidence`` without a leading ``"<label>: "`` (the verdicts stage's margin texts name their row), also when
    the label only ends with the row's name (``hypothesis (17), i = 1`` with ``(17), i = 1: margin …``)."""
    words = label.strip().split(" ")
    for k in range(len(words)):
        head = " ".join(words[k:]) + ":"
        if evidence.startswith(head):
            return evidence[len(head):].lstrip()
    return evidence


def _part(p: Verdict, group: str = "") -> BoxPart:
    if is_information(p):
        label = p.claim.replace(_INFO_TAG, "").strip().rstrip(",").strip()
        return BoxPart(label=label, word=INFORMATION, css=INFORMATION, evidence=strip_label(p.claim, p.evidence),
                       group="information")
    return BoxPart(label=p.claim, word=p.status.value, css=p.status.value.replace(" ", "-"),
                   evidence=strip_label(p.claim, p.evidence), group=group)


def option_set_names(run: Any) -> tuple[str, ...]:
    """The names of the sampled-data option sets of ``run`` (own options first), () when the stage gave none."""
    sets = getattr(run, "sampled_verdicts", None)
    if not isinstance(sets, (list, tuple)):
        return ()
    try:
        return tuple(str(name) for name, _ in sets)
    except (TypeError, ValueError):
        return ()


def box_row(v: Verdict, option_sets: tuple[str, ...] = ()) -> BoxRow:
    """The row of claim ``v``; ``option_sets`` are the option-set names whose first one alone decides ``v``."""
    names = set(option_sets)
    by_sets = len(option_sets) > 1 and any(p.claim in names for p in v.parts)
    parts: list[BoxPart] = []
    note = ""
    if by_sets:
        own = option_sets[0]
        deciding = [_part(p, "decides") for p in v.parts if p.claim == own]
        others = [_part(p, "comparison") for p in v.parts if p.claim in names and p.claim != own]
        rest = [_part(p) for p in v.parts if p.claim not in names]
        parts = deciding + others + rest
        note = (f"Only “{own}” decides this verdict; the other option sets are shown for comparison"
                + (": a “fails” among them is a counterexample for that other implementation, not for this gain set."
                   if any(o.word != v.status.value for o in others) else "."))
    else:
        parts = [_part(p) for p in v.parts]
    return BoxRow(claim=v.claim, status=v.status, reason=v.reason, evidence=v.evidence, parts=tuple(parts), note=note)


def verdict_box(verdicts: Any, run: Any = None) -> tuple[BoxRow, ...]:
    """Every verdict of ``verdicts`` (in order) as a :class:`BoxRow`."""
    sets = option_set_names(run) if run is not None else ()
    return tuple(box_row(v, sets) for v in verdicts)


__all__ = ["BoxPart", "BoxRow", "INFORMATION", "box_row", "is_information", "option_set_names", "strip_label", "verdict_box"]
