"""pipeline/recheck.py: check-cert as a pipeline -- a frozen result the CLI only renders."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from ppmc_verify.errors import CertificateFormatError, InputError
from ppmc_verify.pipeline.recheck import RecheckResult, recheck
from ppmc_verify.status import Status

ROOT = Path(__file__).resolve().parents[1]
CERT = ROOT / "certificates" / "paper-pmsm.json"
BUNDLE = ROOT / "reports" / "paper-pmsm.verdicts.json"
PAPER = ROOT / "examples" / "paper-pmsm.toml"


def test_the_shipped_certificate_is_valid_and_the_result_is_frozen() -> None:
    r = recheck(CERT)
    assert isinstance(r, RecheckResult) and r.valid and r.exit_code == 0 and r.status is Status.HOLDS
    assert r.verdict == "valid" == r.blocks["verdict"] and r.kind == "ppmc"
    assert r.message == r.blocks["verdict_line"] and r.message.startswith("valid")
    assert r.conditions is not None and r.theorems  # kind ppmc: the gain conditions, by the checker
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.verdict = "invalid"  # type: ignore[misc]


def test_a_tampered_certificate_is_invalid(tmp_path: Path) -> None:
    data = json.loads(CERT.read_text())
    data["variables"]["T"][0][0] = "-1"  # T no longer positive definite: the LMIs fail
    f = tmp_path / "t.json"
    f.write_text(json.dumps(data))
    r = recheck(f)
    assert not r.valid and r.exit_code == 1 and r.verdict == "invalid" and r.status is Status.FAILS
    assert r.blocks["valid"] is False and r.blocks["failing"]


def test_binding_to_another_gain_set_is_invalid(tmp_path: Path) -> None:
    other = tmp_path / "g.toml"
    text = PAPER.read_text()
    assert "\nk1 = 1600\n" in text
    other.write_text(text.replace("\nk1 = 1600\n", "\nk1 = 1601\n"))
    assert recheck(CERT, gainset_file=PAPER).valid  # its own gain set binds
    r = recheck(CERT, gainset_file=other)
    assert not r.valid and r.blocks["failing"] == "binding"


def test_the_bundle_is_rechecked_and_a_changed_verdict_is_invalid(tmp_path: Path) -> None:
    r = recheck(BUNDLE)
    assert r.valid and r.kind == "verdicts" and r.blocks["kind"] == "verdicts" and not r.problems
    data = json.loads(BUNDLE.read_text())
    row = next(x for x in data["rows"] if x["status"] == "holds")
    row["status"] = "fails"
    f = tmp_path / "b.verdicts.json"
    f.write_text(json.dumps(data))
    bad = recheck(f)
    assert not bad.valid and bad.exit_code == 1 and bad.problems and bad.blocks["mismatches"]


def test_refused_combinations_raise(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="--continuous"):
        recheck(CERT, continuous=True)
    with pytest.raises(InputError, match="not both"):
        recheck(CERT, gainset_file=PAPER, pwa_file=PAPER)
    f = tmp_path / "x.json"
    f.write_text(json.dumps({"format": "ppmc-verify/certificate", "version": 1}))
    with pytest.raises(CertificateFormatError, match="missing key"):
        recheck(f)
