"""Mutation testing of checker/bundle.py (issue 20): the verdicts-bundle re-check against hand-tampered bundles.

The reference is the committed bundle reports/paper-pmsm.verdicts.json, written by the untrusted side
(certificate/bundle.py from theory/conditions.py's rigorous rows): (17) i = 1, 2, sigma-sum and x(0) proved,
(28) i = 1, 2 refuted.  Each tamper below is made by hand and its expected message written by hand from
check_bundle's docstring.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import pytest

from ppmc_verify.checker.bundle import (BUNDLE_FORMAT, BUNDLE_VERSION, bundle_status, check_bundle, gainset_sha256,
                                        row_label, theorem_rows)
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

BUNDLE = json.loads((Path(__file__).resolve().parents[1] / "reports" / "paper-pmsm.verdicts.json").read_text())


@pytest.fixture(scope="module")
def checked():
    return check_bundle(copy.deepcopy(BUNDLE))


def _b() -> dict:
    return copy.deepcopy(BUNDLE)


def _row(data: dict, key: str) -> dict:
    return next(r for r in data["rows"] if r["key"] == key)


def test_the_committed_bundle_is_valid(checked) -> None:
    assert (BUNDLE_FORMAT, BUNDLE_VERSION) == ("ppmc-verify/verdicts", 1)
    assert checked.success and checked.mismatches == () and checked.certificate == BUNDLE["certificate"]
    text = json.dumps(BUNDLE["gainset"], sort_keys=True, separators=(",", ":"))
    assert checked.sha256 == hashlib.sha256(text.encode()).hexdigest() == BUNDLE["gainset_sha256"]
    assert gainset_sha256({"b": 1, "a": [1.5]}) == hashlib.sha256(b'{"a":[1.5],"b":1}').hexdigest()
    with pytest.raises(ValueError):
        gainset_sha256({"a": float("nan")})  # no NaN in a canonical text


def test_theorem_rows_and_status(checked) -> None:
    cond = checked.conditions
    rows = theorem_rows(cond, None)
    assert [(r["status"], r["proof"]) for r in rows] == [
        ("holds", "proved"), ("holds", "proved"), ("holds", "proved"), ("fails", "refuted"),
        ("not established", "not established (no certificate given)"), ("fails", "refuted")]
    assert rows[0]["claim"] == "Theorem 1 hypotheses: (17) i = 1, 2"
    assert rows[4]["claim"] == "Theorem 2 LMIs (29): an exactly checked certificate of these gains"
    assert [(r["status"], r["proof"]) for r in theorem_rows(cond, Status.HOLDS)][4] == ("holds", "proved")
    assert bundle_status(cond, None) == (Status.FAILS, "Theorem 1 holds, Theorem 2 fails")
    assert bundle_status(cond, Status.FAILS) == (Status.FAILS, "Theorem 1 holds, Theorem 2 fails")
    labels = {r.key: row_label(r) for r in cond.rows}
    assert labels == {"17_1": "(17), i = 1", "17_2": "(17), i = 2", "sigma": "sigma-sum", "x0": "x(0) in C-bar",
                      "28_1": "(28), i = 1", "28_2": "(28), i = 2"}


def test_a_stored_claim_that_differs_is_named() -> None:
    d = _b()
    _row(d, "28_1").update(status="holds", proof="proved")  # a refuted row claimed proved
    _row(d, "17_2")["proof"] = "refuted"  # a proof word that does not match its status
    _row(d, "sigma")["equation"] = "(18)"
    _row(d, "x0")["i"] = 3
    _row(d, "28_2").update(status="not established", proof="not established")  # hides a decided row
    b = check_bundle(d)
    assert not b.success
    assert b.mismatches == ("17_2: stored status holds with proof 'refuted'",  # in the bundle's row order
                            "sigma: stored equation '(18)', the row is 'sigma-sum'",
                            "28_1: stored holds, the checker finds fails",
                            "28_2: stored not established, the checker finds fails",
                            "x0: stored i '3', the row is None")


def test_missing_added_and_foreign_rows() -> None:
    d = _b()
    d["rows"] = [r for r in d["rows"] if r["key"] not in ("17_2", "28_1")] + [_row(d, "sigma")]
    d["rows"][0] = {k: v for k, v in d["rows"][0].items() if k in ("key", "status")}  # no proof/equation: no check
    b = check_bundle(d)
    assert b.mismatches == ("incomplete: row (17), i = 2 missing", "incomplete: row (28), i = 1 missing",
                            "added: row sigma-sum listed twice")
    d = _b()
    d["rows"] += [_row(d, "x0")] * 2
    assert check_bundle(d).mismatches == ("added: row x(0) in C-bar listed twice",)  # once, however often repeated
    d = _b()
    d["gainset_sha256"] = "0123456789abcdef"
    assert check_bundle(d).mismatches == (
        f"gainset_sha256: stored '0123456789ab'..., the gain set hashes to {BUNDLE['gainset_sha256'][:12]}...",)
    d = _b()
    d["certificate"] = {**(d["certificate"] or {}), "gainset": {"other": 1}}
    assert check_bundle(d).mismatches == ("certificate: it is for a different gain set than the bundle's",)
    d = _b()
    d["certificate"] = None
    assert check_bundle(d).success and check_bundle(d).certificate is None


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(format="ppmc-verify/verdict"), "verdicts: format must be 'ppmc-verify/verdicts'"),
    (lambda d: d.update(version=True), "verdicts: version must be the integer 1"),
    (lambda d: d.update(version=2), "verdicts: version must be the integer 1"),
    (lambda d: d.update(gainset=[]), "verdicts: gainset must be an object"),
    (lambda d: d.update(rows={}), "verdicts: rows must be a list (at most 64)"),
    (lambda d: d.update(rows=d["rows"] * 11), "verdicts: rows must be a list (at most 64)"),
    (lambda d: d["rows"].append([]), "verdicts: rows[6] needs a string 'key'"),
    (lambda d: d["rows"].append({"key": 17}), "verdicts: rows[6] needs a string 'key'"),
    (lambda d: d["rows"].append({"key": "29"}),
     "verdicts: rows[6].key = '29': must be one of ['17_1', '17_2', '28_1', '28_2', 'sigma', 'x0']"),
    (lambda d: d["rows"][0].update(status="proved"),
     "verdicts: rows[0].status = 'proved': must be one of ['fails', 'holds', 'not established']"),
    (lambda d: d["rows"][0].update(status="skipped"),
     "verdicts: rows[0].status = 'skipped': must be one of ['fails', 'holds', 'not established']"),
    (lambda d: d["rows"][1].update(proof="holds"),
     "verdicts: rows[1].proof = 'holds': must be one of ['not established', 'proved', 'refuted']"),
    (lambda d: d.update(certificate=[]), "verdicts: certificate must be an object or null"),
])
def test_malformed_bundles_name_the_field(edit, message) -> None:
    d = _b()
    edit(d)
    with pytest.raises(CertificateFormatError) as e:
        check_bundle(d)
    assert str(e.value) == message


def test_not_a_bundle() -> None:
    for data in ([], None, {"format": None}):
        with pytest.raises(CertificateFormatError, match="format must be"):
            check_bundle(data)
    d = _b()
    d["rows"] = d["rows"] * 10 + d["rows"][:4]  # 64 rows: the limit itself is allowed
    assert len(d["rows"]) == 64 and check_bundle(d).mismatches[0].startswith("added: row (17), i = 1 listed twice")


# -- the survivors of the mutmut run (benchmarks/README.md, "checker/bundle.py") -----------------------------------

class _Cond:
    """A stand-in ConditionsCheck where (17) and (28) are proved -- no real gain set reaches it with (28) proved for
    the paper's gains, but the rule of Theorem 2 must still read the LMIs' status (29)."""

    def __init__(self, c28: Status) -> None:
        self.c28 = c28

    def theorem1(self) -> Status:
        return Status.HOLDS

    def theorem2_conditions(self) -> Status:
        return self.c28

    def row(self, key: str):
        class R:
            status, proof = Status.HOLDS, "proved"
        return R()


def test_theorem_2_reads_the_lmis_when_28_is_proved() -> None:
    cond = _Cond(Status.HOLDS)
    assert bundle_status(cond, Status.HOLDS) == (Status.HOLDS, "Theorem 1 holds, Theorem 2 holds")
    assert bundle_status(cond, None) == (Status.NOT_ESTABLISHED, "Theorem 1 holds, Theorem 2 not established")
    assert bundle_status(cond, Status.FAILS) == (Status.FAILS, "Theorem 1 holds, Theorem 2 fails")
    rows = theorem_rows(cond, Status.HOLDS)
    assert [(r["status"], r["proof"]) for r in rows][4:] == [("holds", "proved"), ("holds", "proved")]


def test_theorem_rows_claims_by_hand(checked) -> None:
    assert [r["claim"] for r in theorem_rows(checked.conditions, None)] == [
        "Theorem 1 hypotheses: (17) i = 1, 2",
        "QP (21) feasible for all t: sigma_1 + sigma_2 >= 0",
        "Theorem 1 applies from x(0): x(0) in C-bar",
        "Theorem 2 condition (28) i = 1, 2 with the smallest m",
        "Theorem 2 LMIs (29): an exactly checked certificate of these gains",
        "Theorem 2 hypotheses: (28) and (29)",
    ]


def test_at_most_64_rows() -> None:
    data = _b()
    data["rows"] = [copy.deepcopy(data["rows"][0]) for _ in range(65)]
    with pytest.raises(CertificateFormatError, match=r"^verdicts: rows must be a list \(at most 64\)$"):
        check_bundle(data)
    data["rows"] = data["rows"][:64]  # 64 is allowed: the repeats are named, not refused
    res = check_bundle(data)
    assert not res.success and "added: row (17), i = 1 listed twice" in res.mismatches


LONG = "abcdefghijklmnopqrstuvwxyz0123"  # 30 characters: the messages show the first 20


@pytest.mark.parametrize("field, message", [
    ("key", f"verdicts: rows[0].key = {LONG[:20]!r}: must be one of "
            "['17_1', '17_2', '28_1', '28_2', 'sigma', 'x0']"),
    ("status", f"verdicts: rows[0].status = {LONG[:20]!r}: must be one of "
               "['fails', 'holds', 'not established']"),
])
def test_long_values_are_cut_to_20_characters_in_messages(field, message) -> None:
    data = _b()
    data["rows"][0][field] = LONG
    with pytest.raises(CertificateFormatError) as e:
        check_bundle(data)
    assert str(e.value) == message


def test_a_long_proof_or_equation_is_cut_to_20_characters() -> None:
    data = _b()
    data["rows"][0]["proof"] = LONG
    with pytest.raises(CertificateFormatError) as e:
        check_bundle(data)
    assert str(e.value).startswith(f"verdicts: rows[0].proof = {LONG[:20]!r}: must be one of ")
    data = _b()
    row = data["rows"][0]
    row["equation"] = LONG
    res = check_bundle(data)
    assert f"{row['key']}: stored equation {LONG[:20]!r}, the row is " in " | ".join(res.mismatches)
