"""The verdicts bundle: every gain-condition verdict with the data it rests on, re-checkable by the checker.

``ppmc-verify check-cert BUNDLE.json`` recomputes each row from the gain set stored in the bundle
(exact rationals, rigorous exponential enclosures, standard library only:
:mod:`ppmc_verify.checker.conditions`), says for each whether it is proved, refuted or not
established, and exits 1 when a stored "holds" / "fails" is not what it finds.  When the bundle
embeds the certificate of (29), its LMIs are checked exactly too and the Theorem 2 row is complete.

Layout (JSON, version 1)::

    {"format": "ppmc-verify/verdicts", "version": 1, "gainset": {...normalised...},
     "gainset_sha256": "...", "rows": [{"key": "17_1", "equation": "(17)", "i": 1, "status": "holds",
     "proof": "proved", "infimum_enclosure": ["lo", "hi"], "worst_t": ..., "witness_t": ...}, ...],
     "certificate": {...} or null, "tool": {...}}

Keys: 17_1, 17_2 (17), sigma (sigma_1 + sigma_2 >= 0), x0 (x(0) in C-bar), 28_1, 28_2 (28).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ppmc_verify.fileio import atomic_write
from ppmc_verify.status import Status, from_proof_word, proof_word
from ppmc_verify.theory.conditions import ConditionsReport
from ppmc_verify.theory.gainset import GainSet

FORMAT = "ppmc-verify/verdicts"
VERSION = 1
_KEYS = {("(17)", 1): "17_1", ("(17)", 2): "17_2", ("sigma-sum", None): "sigma", ("(28)", 1): "28_1", ("(28)", 2): "28_2"}


def bundle_rows(report: ConditionsReport) -> list[dict[str, Any]]:
    """The bundle's rows from a conditions report (the initial rows fold into one "x0" row)."""
    rows: list[dict[str, Any]] = []
    for r in report.rows:
        key = _KEYS.get((r.equation, r.i))
        if key is None:
            continue
        rows.append({"key": key, "equation": r.equation, "i": r.i, "name": r.name, "status": r.status.value,
                     "proof": r.proof_word, "strict": r.strict,
                     "infimum_enclosure": None if r.infimum_enclosure is None else list(r.infimum_enclosure),
                     "worst_t": None if r.worst_t is None or r.worst_t == float("inf") else r.worst_t,
                     "worst_t_is_limit": r.worst_t_is_limit, "witness_t": r.witness_t})
    init = [r for r in report.rows if r.equation == "initial"]
    if init:
        st = Status.HOLDS if all(r.holds for r in init) else Status.FAILS
        decided = all(from_proof_word(r.proof_word) is not Status.NOT_ESTABLISHED for r in init)
        proof = proof_word(st if decided else Status.NOT_ESTABLISHED)
        rows.append({"key": "x0", "equation": "initial", "i": None, "name": "x(0) in C-bar", "status": st.value,
                     "proof": proof, "strict": True,
                     "values": {r.name.split(" ")[0]: r.value for r in init}})
    return rows


def verdicts_bundle(gainset: GainSet, report: ConditionsReport, certificate: dict[str, Any] | None = None) -> dict[str, Any]:
    """The bundle as a JSON-ready dict (``certificate``: the PPMC certificate's data for these gains, optional)."""
    from ppmc_verify import __version__

    return {"format": FORMAT, "version": VERSION, "gainset": gainset.normalised(), "gainset_sha256": gainset.sha256(),
            "rows": bundle_rows(report), "certificate": certificate,
            "recheck": "ppmc-verify check-cert <this file>",
            "tool": {"name": "ppmc-verify", "version": __version__}}


def write_verdicts_bundle(path: str | Path, gainset: GainSet, report: ConditionsReport,
                          certificate: dict[str, Any] | None = None, *, force: bool = False) -> Path:
    """Write the bundle atomically (an existing file is replaced only with ``force``)."""
    text = json.dumps(verdicts_bundle(gainset, report, certificate), indent=1, allow_nan=False) + "\n"
    return atomic_write(path, text, force=force)


def recheck_command(path: str | Path) -> str:
    """The one command that re-checks every verdict of the bundle at ``path``."""
    import shlex

    return f"ppmc-verify check-cert {shlex.quote(str(path))}"


def verdicts_file_for(certificate_file: str | Path | None) -> str | None:
    """The bundle's file name beside the report: ``<name>.verdicts.json`` next to ``<name>.certificate.json``."""
    if certificate_file is None:
        return None
    p = Path(certificate_file)
    stem = p.name[: -len(".certificate.json")] if p.name.endswith(".certificate.json") else p.stem
    return str(p.with_name(f"{stem}.verdicts.json"))
