"""Mutation testing of checker/ppmc.py (issue 20): the gain-set hash against hashlib over canonical JSON written by
hand, the subject line, and the check of the shipped certificate and of edited copies (a stale hash, the multiplier
type each variant needs, the LMIs skipped after a failed early check, what the result carries)."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import pytest

from ppmc_verify.checker import ppmc
from ppmc_verify.checker.dispatch import check_certificate, validate_schema
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

ROOT = Path(__file__).resolve().parents[1]
CERT = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
VARS, MARGINS = validate_schema(CERT)
PAPER_HASH = hashlib.sha256(json.dumps(CERT["gainset"], sort_keys=True, separators=(",", ":")).encode()).hexdigest()
SUBJECT = "gains k1=1600, k2=80, l1=2000, l2=50 (gain set 'paper-pmsm')"  # the file's controller gains


def test_gainset_sha256_against_hashlib_over_hand_written_json() -> None:
    gs = {"b": 1, "a": [1.5, "x", None], "c": {"z": None, "y": True, "é": False}}
    text = '{"a":[1.5,"x",null],"b":1,"c":{"y":true,"z":null,"\\u00e9":false}}'
    assert ppmc.gainset_sha256(gs) == hashlib.sha256(text.encode("ascii")).hexdigest()
    assert ppmc.gainset_sha256({}) == hashlib.sha256(b"{}").hexdigest()
    with pytest.raises(ValueError):
        ppmc.gainset_sha256({"x": float("nan")})  # no NaN in canonical JSON
    assert ppmc.gainset_sha256(CERT["gainset"]) == PAPER_HASH == CERT["gainset_sha256"]


@pytest.mark.parametrize("controller, name, text", [
    ({"k1": 1600, "k2": 80.0, "l1": "2000", "l2": "1/3"}, "paper",
     "gains k1=1600, k2=80, l1=2000, l2=0.3333333333 (gain set 'paper')"),
    ({"k1": "2/3", "k2": 12345678901, "l1": 0.1, "l2": "-5/2"}, "x",
     "gains k1=0.6666666667, k2=1.23456789e+10, l1=0.1, l2=-2.5 (gain set 'x')"),
    ({"k1": 1, "k2": 2, "l1": 3, "l2": 4}, "n" * 45, "gains k1=1, k2=2, l1=3, l2=4 (gain set '" + "n" * 40 + "...')"),
    ({"k1": 1, "k2": 2, "l1": 3, "l2": 4}, "n" * 40, "gains k1=1, k2=2, l1=3, l2=4 (gain set '" + "n" * 40 + "')"),
    ({"k1": 1, "k2": 2, "l1": 3, "l2": 4}, "a\x1bb", "gains k1=1, k2=2, l1=3, l2=4 (gain set 'a\\\\x1bb')"),
    ({"k1": 1, "k2": 2, "l1": 3, "l2": 4}, 7, "gains k1=1, k2=2, l1=3, l2=4"),
    ({"k1": 1, "k2": 2, "l1": 3, "l2": 4}, None, "gains k1=1, k2=2, l1=3, l2=4"),
])
def test_gains_text(controller, name, text) -> None:
    gs = {"controller": controller} if name is None else {"controller": controller, "name": name}
    assert ppmc.gains_text(gs) == text


def test_gains_text_needs_the_four_gains() -> None:
    with pytest.raises(CertificateFormatError) as e:
        ppmc.gains_text({"controller": {"k1": 1, "k2": 2, "l1": 3}})
    assert str(e.value) == "gainset: needs controller.k1, k2, l1, l2"


def _check(**changes):
    c = copy.deepcopy(CERT)
    c.update(changes)
    return ppmc.check(c, VARS, MARGINS)


NOTES = ("Only the LMIs (29) and their structural identities are checked; witness vectors are in the mode's basis "
         "coordinates z (xbar = S_j z).",
         "Not checked here: condition (28) and sigma_i(t) >= 0 for all t (condition (17)); the nonnegative (J&R) "
         "multipliers are a valid S-procedure only where sigma_i >= 0. `ppmc-verify check` decides both; the "
         "certificate's condition_28 block records them (stored, not re-checked).")


def test_the_shipped_certificate() -> None:
    res = ppmc.check(CERT, VARS, MARGINS)
    assert res.status is Status.HOLDS and res.success and res.failing is None and res.witness is None
    assert res.message == f"valid: all {len(res.checks)} checks passed exactly" and all(c.passed for c in res.checks)
    assert res.kind == "ppmc" and res.sha256 == PAPER_HASH and res.subject == SUBJECT and res.covers == ppmc.COVERS
    assert (res.checks[0].name, res.checks[0].passed, res.checks[0].detail) == (
        "gainset_sha256", True, "SHA-256 of the gain set matches")
    assert (res.checks[1].name, res.checks[1].passed, res.checks[1].detail) == (
        "multiplier type", True, "variant restricted-jr uses nonneg multipliers")
    names = [c.name for c in res.checks]
    for lmi in ("positivity[Omega0]", "decrease[Omega0]", "positivity[Omega1]", "decrease[Omega2]"):
        assert lmi in names  # the LMIs (29) ran, for every margin the file states
    assert "(29)" in res.covers and "(17)" in res.covers and "(28)" in res.covers
    assert res.notes == NOTES
    via = check_certificate(CERT)  # through the dispatch: the same answer
    assert via.to_dict() == res.to_dict() and via.bound == () and via.gainset == CERT["gainset"]


@pytest.mark.parametrize("stored, shown", [
    ("0123456789abcdef" * 4, "0123456789ab..."),  # the first 12 characters, one ellipsis
    ("0123456789ab", "0123456789ab"), (12345, "12345"),  # nothing cut: no ellipsis
    ("\x1b[2J" + "0" * 60, "\\x1b[2J00000000..."),  # 12 characters of the file's text, escaped
])
def test_a_stale_hash_fails_first_and_the_lmis_do_not_run(stored, shown) -> None:
    res = _check(gainset_sha256=stored)
    detail = f"stale hash: stored {shown}, gain set hashes to {PAPER_HASH[:12]}..."
    assert res.status is Status.FAILS and res.message == f"invalid: gainset_sha256: {detail}"
    assert res.failing == "gainset_sha256" and res.min_eigenvalue is None and res.witness is None
    assert [(c.name, c.passed, c.detail) for c in res.checks] == [
        ("gainset_sha256", False, detail), ("multiplier type", True, "variant restricted-jr uses nonneg multipliers")]
    assert res.sha256 == PAPER_HASH and res.subject == SUBJECT and res.kind == "ppmc"  # the hash of the gains read
    assert res.covers == ppmc.COVERS and res.notes == NOTES


@pytest.mark.parametrize("variant, need, other", [("literal", "pd", "nonneg"), ("restricted-pd", "pd", "nonneg"),
                                                  ("restricted-jr", "nonneg", "pd"), ("common", "nonneg", "pd")])
def test_each_variant_needs_its_multiplier_type(variant, need, other) -> None:
    res = _check(variant=variant, multipliers=other)
    detail = f"variant {variant} needs {need} multipliers, file says {other}"
    assert res.status is Status.FAILS and res.message == f"invalid: multiplier type: {detail}"
    assert res.failing == "multiplier type"
    assert [(c.name, c.passed, c.detail) for c in res.checks] == [
        ("gainset_sha256", True, "SHA-256 of the gain set matches"), ("multiplier type", False, detail)]
    right = _check(variant=variant, multipliers=need)  # the LMIs run (and fail or hold: these are jr's variables)
    assert (right.checks[1].name, right.checks[1].passed, right.checks[1].detail) == (
        "multiplier type", True, f"variant {variant} uses {need} multipliers")
    assert len(right.checks) > 2 and right.failing != "multiplier type"
    if variant == "literal":  # Omega0 in R^3: F0 e3 = 0 (F0's third column is zero), so P0 = F0^T T F0 is singular
        assert right.failing == "positivity[Omega0]" and right.witness == ["0", "0", "1"]
    if variant == "common":  # one form in x: F_j = [I_2 0] has 2 rows, the file's T is 3 x 3
        assert len(CERT["variables"]["T"]) == 3 and right.failing == "symmetric T"


def test_a_long_multiplier_word_is_cut() -> None:
    res = _check(multipliers="m" * 90)
    assert res.message == f"invalid: multiplier type: variant restricted-jr needs nonneg multipliers, file says " \
                          f"{'m' * 80}..."


def test_a_failed_hash_and_a_wrong_type_keep_the_first() -> None:
    res = _check(gainset_sha256="0" * 64, multipliers="pd")
    assert res.failing == "gainset_sha256" and [c.passed for c in res.checks] == [False, False]


def test_the_gain_set_domain_is_checked_first() -> None:
    gs = copy.deepcopy(CERT["gainset"])
    gs["controller"]["k1"] = True
    with pytest.raises(CertificateFormatError) as e:
        _check(gainset=gs)
    assert str(e.value) == "gainset.controller.k1 = True: must be a number"
