"""One closed status vocabulary shared by conditions, synthesis and checker.

Results across the pipeline carry ``status`` (a :class:`Status`), ``success``
derived from it, and a one-line ``message`` -- the habit of
``scipy.optimize.OptimizeResult``.
"""

from __future__ import annotations

import enum


class Status(str, enum.Enum):
    """Verdict of a condition, a synthesis or a check."""

    HOLDS = "holds"
    """The property was established (with the reported margin)."""
    FAILS = "fails"
    """The property was shown not to hold (with a witness or a margin < 0)."""
    NOT_ESTABLISHED = "not established"
    """Neither shown nor refuted (e.g. a solver gave no usable answer)."""
    SKIPPED = "skipped"
    """Not evaluated because a prerequisite failed; the message says which."""

    @property
    def success(self) -> bool:
        return self is Status.HOLDS

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value


def from_evidence(*, proved: bool, refuted: bool) -> Status:
    """The three words from the evidence: a verified witness -> FAILS, else a checked proof -> HOLDS, else
    NOT_ESTABLISHED (a witness outranks a proof: a proof that a witness contradicts covered less than it claimed)."""
    if refuted:
        return Status.FAILS
    return Status.HOLDS if proved else Status.NOT_ESTABLISHED


def combine(statuses: "list[Status] | tuple[Status, ...]") -> Status:
    """Overall verdict of several statuses: FAILS dominates, then NOT_ESTABLISHED.

    SKIPPED entries do not make a verdict hold; a list that is all SKIPPED is
    NOT_ESTABLISHED.
    """
    s = list(statuses)
    if any(x is Status.FAILS for x in s):
        return Status.FAILS
    if s and all(x is Status.HOLDS for x in s):
        return Status.HOLDS
    return Status.NOT_ESTABLISHED
