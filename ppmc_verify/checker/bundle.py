"""The checker's Theorem 1 / Theorem 2 verdicts and its check of a verdicts bundle (standard library only).

A bundle (``<name>.verdicts.json``) is valid only when it lists every theorem row of its gain set exactly once,
each with the status the checker decides itself (:func:`ppmc_verify.checker.conditions.check_gainset_conditions`);
the status it reports is the theorems' verdict as the checker finds it (:func:`bundle_status`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ppmc_verify.checker.conditions import PROOF, ConditionsCheck, Row, check_gainset_conditions
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status, combine

BUNDLE_FORMAT = "ppmc-verify/verdicts"
BUNDLE_VERSION = 1
_STATUS_WORDS = {s.value: s for s in (Status.HOLDS, Status.FAILS, Status.NOT_ESTABLISHED)}
_PROOF_WORDS = set(PROOF.values())


def gainset_sha256(normalised: Any) -> str:
    """SHA-256 of the canonical JSON of the normalised gain set (the gain-set module's rule)."""
    import hashlib
    import json

    text = json.dumps(normalised, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def theorem_rows(cond: ConditionsCheck, lmi29: Status | None) -> list[dict[str, Any]]:
    """Theorem 1 / Theorem 2 on the checker's own authority: each hypothesis proved / refuted / not established.

    Theorem 1: (17) for i = 1, 2 (and it applies from x(0) only when x(0) is in C-bar);
    Theorem 2: (28) for i = 1, 2 and the LMIs (29) (``lmi29``: the status of an exactly checked
    certificate of these gains; None when no certificate was given: not established).
    """
    t1 = cond.theorem1()
    c28 = cond.theorem2_conditions()
    l29 = lmi29 if lmi29 is not None else Status.NOT_ESTABLISHED
    t2 = combine([c28, l29])
    return [
        {"claim": "Theorem 1 hypotheses: (17) i = 1, 2", "status": t1.value, "proof": PROOF[t1]},
        {"claim": "QP (21) feasible for all t: sigma_1 + sigma_2 >= 0", "status": cond.row("sigma").status.value,
         "proof": cond.row("sigma").proof},
        {"claim": "Theorem 1 applies from x(0): x(0) in C-bar", "status": cond.row("x0").status.value,
         "proof": cond.row("x0").proof},
        {"claim": "Theorem 2 condition (28) i = 1, 2 with the smallest m", "status": c28.value, "proof": PROOF[c28]},
        {"claim": "Theorem 2 LMIs (29): an exactly checked certificate of these gains",
         "status": l29.value, "proof": PROOF[l29] if lmi29 is not None else "not established (no certificate given)"},
        {"claim": "Theorem 2 hypotheses: (28) and (29)", "status": t2.value, "proof": PROOF[t2]},
    ]


@dataclass(frozen=True)
class BundleCheck:
    """The re-check of a verdicts bundle: the checker's own rows and whether every stored claim stands."""

    conditions: ConditionsCheck
    sha256: str
    mismatches: tuple[str, ...]
    certificate: Any  # the embedded certificate object (checked by the caller through the dispatch) or None

    @property
    def success(self) -> bool:
        return not self.mismatches


def row_label(r: Row) -> str:
    """``(28), i = 1``, ``sigma-sum``, ``x(0) in C-bar``: a theorem row as the bundle's messages name it."""
    if r.key == "x0":
        return "x(0) in C-bar"
    return r.equation if r.i is None else f"{r.equation}, i = {r.i}"


def bundle_status(cond: ConditionsCheck, lmi29: Status | None) -> tuple[Status, str]:
    """The theorems' verdict as the checker finds it (Theorem 1: (17); Theorem 2: (28) and (29)) and a summary.

    This, never the bundle's own claims, is the status ``check-cert`` prints for a bundle: "holds" only
    when both theorems' hypotheses are proved here (a bundle can say no more than its rows).
    """
    t = {r["claim"]: _STATUS_WORDS[r["status"]] for r in theorem_rows(cond, lmi29)}
    t1 = t["Theorem 1 hypotheses: (17) i = 1, 2"]
    t2 = t["Theorem 2 hypotheses: (28) and (29)"]
    return combine([t1, t2]), f"Theorem 1 {t1.value}, Theorem 2 {t2.value}"


def check_bundle(data: Any) -> BundleCheck:
    """Re-check a ``ppmc-verify/verdicts`` bundle: recompute every condition from its gain set.

    "valid" means the bundle says all and says it right: every theorem row (17_1, 17_2, sigma, x0,
    28_1, 28_2) exactly once (a missing row: "incomplete: row (28), i = 1 missing"; a repeated one:
    "added"), each with the status the checker finds (a stored "not established" where the checker
    decides is altered too), a proof word that matches its status, and the equation / i of its key.
    An unknown key is malformed (exit 2).
    """
    if not isinstance(data, dict) or data.get("format") != BUNDLE_FORMAT:
        raise CertificateFormatError(f"verdicts: format must be {BUNDLE_FORMAT!r}")
    if type(data.get("version")) is not int or data["version"] != BUNDLE_VERSION:
        raise CertificateFormatError(f"verdicts: version must be the integer {BUNDLE_VERSION}")
    gs = data.get("gainset")
    if not isinstance(gs, dict):
        raise CertificateFormatError("verdicts: gainset must be an object")
    sha = gainset_sha256(gs)
    mism: list[str] = []
    if data.get("gainset_sha256") != sha:
        stored = str(data.get("gainset_sha256"))
        mism.append(f"gainset_sha256: stored {stored[:12]!r}{'...' if len(stored) > 12 else ''}, the gain set hashes "
                    f"to {sha[:12]}...")
    rows = data.get("rows")
    if not isinstance(rows, list) or len(rows) > 64:
        raise CertificateFormatError("verdicts: rows must be a list (at most 64)")
    cond = check_gainset_conditions(gs)
    mine = {r.key: r for r in cond.rows}
    seen: dict[str, int] = {}
    altered: list[str] = []
    for k, row in enumerate(rows):
        if not isinstance(row, dict) or not isinstance(row.get("key"), str):
            raise CertificateFormatError(f"verdicts: rows[{k}] needs a string 'key'")
        key = row["key"]
        if key not in mine:
            raise CertificateFormatError(f"verdicts: rows[{k}].key = {key[:20]!r}: must be one of {sorted(mine)}")
        st = row.get("status")
        if st not in _STATUS_WORDS:
            raise CertificateFormatError(f"verdicts: rows[{k}].status = {str(st)[:20]!r}: must be one of {sorted(_STATUS_WORDS)}")
        if "proof" in row and row["proof"] not in _PROOF_WORDS:
            raise CertificateFormatError(f"verdicts: rows[{k}].proof = {str(row['proof'])[:20]!r}: must be one of {sorted(_PROOF_WORDS)}")
        seen[key] = seen.get(key, 0) + 1
        if seen[key] == 2:
            mism.append(f"added: row {row_label(mine[key])} listed twice")
        claimed = _STATUS_WORDS[st]
        if mine[key].status is not claimed:  # a stored "not established" hides a decided row: altered too
            altered.append(f"{key}: stored {claimed.value}, the checker finds {mine[key].status.value}")
        if "proof" in row and row["proof"] != PROOF[claimed]:
            altered.append(f"{key}: stored status {claimed.value} with proof {row['proof']!r}")
        for field, want in (("equation", mine[key].equation), ("i", mine[key].i)):
            if field in row and row[field] != want:
                altered.append(f"{key}: stored {field} {str(row[field])[:20]!r}, the row is {want!r}")
    missing = [f"incomplete: row {row_label(r)} missing" for r in cond.rows if r.key not in seen]
    mism[:0] = missing  # the first problem named is the first missing row
    mism += altered
    cert = data.get("certificate")
    if cert is not None and not isinstance(cert, dict):
        raise CertificateFormatError("verdicts: certificate must be an object or null")
    if isinstance(cert, dict) and cert.get("gainset") != gs:
        mism.append("certificate: it is for a different gain set than the bundle's")
    return BundleCheck(cond, sha, tuple(mism), cert)
