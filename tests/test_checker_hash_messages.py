"""The stale-hash line of a pwa certificate names the stored value as it is, cut only when long (issue 20).

``safe()`` marks a cut value with its own "..."; the message used to add another, so a stored hash read
``stored 0123456789abcdef......,`` and a short stored value ``stored abc...,`` as if it had been cut.
The reference hash is the one the shipped file stores (its check passes, so it is the system's SHA-256).
"""

from __future__ import annotations

import json
from pathlib import Path

from ppmc_verify.checker import check_certificate

CERT = Path(__file__).resolve().parents[1] / "certificates" / "jr1998-two-half-planes.json"


def _detail(stored: str) -> tuple[str, str]:
    cert = json.loads(CERT.read_text())
    true = cert["system_sha256"]
    cert["system_sha256"] = stored
    r = check_certificate(cert)
    assert r.failing == "system_sha256"
    return r.checks[0].detail, true[:16]


def test_a_short_stored_value_is_shown_whole_without_an_ellipsis():
    detail, sha16 = _detail("abc")
    assert detail == f"stored abc, the system hashes to {sha16}..."


def test_a_long_stored_value_is_cut_once():
    detail, sha16 = _detail("0123456789abcdef" * 4)
    assert detail == f"stored 0123456789abcdef..., the system hashes to {sha16}..."


def test_a_verdicts_bundle_with_a_short_stale_hash_shows_it_without_an_ellipsis():
    from ppmc_verify.checker.bundle import check_bundle

    d = json.loads((Path(__file__).resolve().parents[1] / "reports" / "paper-pmsm.verdicts.json").read_text())
    true = d["gainset_sha256"]  # the committed bundle is valid, so its stored hash is the gain set's
    d["gainset_sha256"] = "abc"
    assert check_bundle(d).mismatches == (f"gainset_sha256: stored 'abc', the gain set hashes to {true[:12]}...",)
