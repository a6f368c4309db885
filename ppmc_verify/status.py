"""Every word a user can see, and the translation of each stage's own words into it.

Results across the pipeline carry ``status`` (a :class:`Status`), ``success`` derived from it,
and a one-line ``message`` -- the habit of ``scipy.optimize.OptimizeResult``.  Stages keep a few
words of their own (a proof is "proved", a certificate file "valid", a simulated run "agrees");
each such vocabulary is one table below, mapping the stage's words to a :class:`Status` as
cvxpy's ``settings.py`` maps solver statuses.  :func:`translate` reads a table; a word a table
does not know is never success: it reads as *not established*.

================  ==========================================  ==========================================
table             stage (where the words are written)         words
================  ==========================================  ==========================================
RESULT_WORDS      any result's JSON ``status``                holds | fails | not established | skipped
PROOF_WORDS       rigorous decisions (theory/rigorous.py,     proved | refuted | not established
                  theory/conditions.py, checker/conditions)
CHECK_WORDS       the exact checker (checker/result.py)       valid | invalid | malformed
RUN_WORDS         validation by simulation (sim/validate.py,  agrees | disagrees | not covered | skipped
                  sampled/validate.py)
SAMPLED_WORDS     sampled-data evidence (sampled/)            certified | refuted
STAGE_WORDS       pipeline stage records (pipeline/run.py)    ok | skipped | failed
POINT_WORDS       sweep points (sweep/spec.py)                ok | invalid | error
================  ==========================================  ==========================================
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from typing import Literal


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


def combine(statuses: Iterable[Status]) -> Status:
    """"All must hold": FAILS if any fails, HOLDS only if there is at least one and all hold, else NOT_ESTABLISHED.

    The one rule every conjunction uses (a claim of several conditions, the validation parts, the
    checker's theorem rows).  SKIPPED entries do not make a verdict hold; an empty or all-SKIPPED
    list is NOT_ESTABLISHED.
    """
    s = list(statuses)
    if any(x is Status.FAILS for x in s):
        return Status.FAILS
    if s and all(x is Status.HOLDS for x in s):
        return Status.HOLDS
    return Status.NOT_ESTABLISHED


# --------------------------------------------------------------------------- each stage's words -> Status

RESULT_WORDS: Mapping[str, Status] = {s.value: s for s in Status}
"""The ``status`` field of any result written as JSON (the words of :class:`Status` itself)."""

PROVED, REFUTED, UNDECIDED = "proved", "refuted", "not established"
PROOF_WORDS: Mapping[Status, str] = {Status.HOLDS: PROVED, Status.FAILS: REFUTED, Status.NOT_ESTABLISHED: UNDECIDED}
"""The word of a rigorous decision: a proof (HOLDS), a witness (FAILS) or neither."""

VALID, INVALID, MALFORMED = "valid", "invalid", "malformed"
CHECK_WORDS: Mapping[str, Status] = {VALID: Status.HOLDS, INVALID: Status.FAILS, MALFORMED: Status.NOT_ESTABLISHED}
"""A certificate file: passed every exact check, failed one (with its witness), or could not be read."""

AGREES, DISAGREES, NOT_COVERED, NOT_RUN = "agrees", "disagrees", "not covered", "skipped"
RUN_WORDS: Mapping[str, Status] = {AGREES: Status.HOLDS, DISAGREES: Status.FAILS, NOT_COVERED: Status.NOT_ESTABLISHED,
                                   NOT_RUN: Status.SKIPPED}
"""One simulated run judged against a claim: a replayable disagreement is the witness."""

CERTIFIED = "certified"
SAMPLED_WORDS: Mapping[str, Status] = {CERTIFIED: Status.HOLDS, REFUTED: Status.FAILS}
"""Sampled-data evidence at one rate: an exactly checked discrete certificate, or a verified orbit / escape."""

StageOutcome = Literal["ok", "skipped", "failed"]
STAGE_WORDS: Mapping[str, Status] = {"ok": Status.HOLDS, "skipped": Status.SKIPPED, "failed": Status.NOT_ESTABLISHED}
"""How a pipeline stage went.  A failed stage establishes nothing (it is no witness): NOT_ESTABLISHED."""

POINT_OK, POINT_INVALID, POINT_ERROR = "ok", "invalid", "error"
POINT_WORDS: Mapping[str, Status] = {POINT_OK: Status.HOLDS, POINT_INVALID: Status.SKIPPED,
                                     POINT_ERROR: Status.NOT_ESTABLISHED}
"""A sweep point: evaluated, refused by the gain-set rules before evaluation, or failed while evaluating."""


def translate(table: Mapping[str, Status], word: object) -> Status:
    """``table[word]``; a word the table does not know is NOT_ESTABLISHED (never success)."""
    return table.get(word, Status.NOT_ESTABLISHED) if isinstance(word, str) else Status.NOT_ESTABLISHED


def proof_word(status: Status) -> str:
    """"proved" | "refuted" | "not established" for a decided status (SKIPPED: not established)."""
    return PROOF_WORDS.get(status, UNDECIDED)


def from_proof_word(word: object) -> Status:
    """The inverse of :func:`proof_word`; an unknown word is NOT_ESTABLISHED."""
    return translate({w: s for s, w in PROOF_WORDS.items()}, word)


def check_word(status: Status) -> str:
    """"valid" for a passed certificate check, "invalid" otherwise (the checker's :class:`CheckResult`)."""
    return VALID if status is Status.HOLDS else INVALID
