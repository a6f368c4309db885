"""One JSON shape: every command's ``--json`` has ``verdict`` at the top level (docs/json-contract.md).

Each command is run once, as small as it runs (few stages, short horizons), through the real
CLI; the commands walked must be every command the app registers, so a new one joins here.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.cli import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
STATUSES = {"holds", "fails", "not established"}
FAST_REPORT_SKIP = ["prescribed performance", "derivation", "closed loop", "certificate", "simulation", "sampled data",
                    "sampled verdict",
                    "critical rates", "validation", "implementation variants", "fidelity"]


def _json(args: list[str], *codes: int) -> dict:
    res = runner.invoke(app, args)
    assert res.exit_code in codes, (args, res.exit_code, res.output[-2000:])
    doc = json.loads(res.stdout)
    assert isinstance(doc, dict) and "verdict" in doc, (args, sorted(doc) if isinstance(doc, dict) else doc)
    return doc


def _commands(tmp: Path) -> dict[str, list[str]]:
    spec = tmp / "tiny.toml"
    spec.write_text('compute = ["conditions"]\n[axes]\nk1 = { list = [900, 1000] }\n')
    return {
        "check": ["check", "--no-lmi", "--json"],
        "derive": ["derive", "--json"],
        "certify": ["certify", "--no-validate", "--json", "-o", str(tmp / "c.json")],
        "certify --sampled": ["certify", "--sampled", "--json", "--no-margins", "-o", str(tmp / "s.json")],
        "check-cert": ["check-cert", str(ROOT / "certificates" / "paper-pmsm.json"), "--json"],
        "simulate": ["simulate", "--case", "I", "--controller", "ppmc", "--duration", "0.3", "--json"],
        "report": ["report", "--no-pdf", "--no-margins", "--html", str(tmp / "r.html"), "--json", *sum((["--skip", s] for s in FAST_REPORT_SKIP), [])],
        "sweep": ["sweep", str(spec), "--json", "-o", str(tmp / "s.csv")],
    }


def test_every_command_is_walked(tmp_path: Path) -> None:
    names = {c.name or c.callback.__name__ for c in app.registered_commands}
    assert names == {k.split(" ")[0] for k in _commands(tmp_path)}, names


@pytest.fixture(scope="module")
def docs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    from conftest import shared_sampled_analyses

    tmp = tmp_path_factory.mktemp("json")
    with shared_sampled_analyses():  # the shape of the JSON is tested, not the analyses: computed once per session
        return {name: _json(args, 0, 1) for name, args in _commands(tmp).items()}


@pytest.mark.parametrize("name", ["check", "derive", "simulate", "report", "sweep", "certify --sampled"])
def test_the_top_level_verdict_is_a_status(docs: dict[str, dict], name: str) -> None:
    assert docs[name]["verdict"] in STATUSES, docs[name]["verdict"]


def test_check_cert_keeps_its_words(docs: dict[str, dict]) -> None:
    assert docs["check-cert"]["verdict"] == "valid" and docs["check-cert"]["valid"] is True


def test_certify_verdict_is_the_certificate_verdict(docs: dict[str, dict]) -> None:
    v = docs["certify"]["verdict"]
    assert v["claim"] == "Certificate" and v["status"] in STATUSES and v["holds"] == docs["certify"]["certified"]


@pytest.mark.parametrize("name, claims", [("check", {"Theorem 1", "Theorem 2"}),
                                          ("report", {"Prescribed performance (DSP rate)", "Theorem 1", "Theorem 2",
                                                      "Certificate", "Simulation", "Sampled stability (at rest)"})])
def test_claims_where_a_command_decides_several(docs: dict[str, dict], name: str, claims: set[str]) -> None:
    doc = docs[name]
    assert set(doc["claims"]) == claims
    assert doc["claims"] == {v["claim"]: v["status"] for v in doc["verdicts"]}
    # the top-level verdict is their combination: holds only if all hold, fails if one fails
    # (report: of the claims it is gated on, ``--gate``; the default is the design verdict)
    st = {doc["claims"][c] for c in doc.get("gate", doc["claims"])}
    want = "holds" if st == {"holds"} else "fails" if "fails" in st else "not established"
    assert doc["verdict"] == want


def test_simulate_verdict_is_the_simulation_claim(docs: dict[str, dict]) -> None:
    doc = docs["simulate"]
    assert [v["claim"] for v in doc["verdicts"]] == ["Simulation"] and doc["verdicts"][0]["status"] == doc["verdict"]


def test_derive_verdict_is_the_sympy_proofs(docs: dict[str, dict]) -> None:
    doc = docs["derive"]
    assert doc["verdict"] == ("holds" if doc["all_checks_passed"] else "fails")


def test_a_sweep_decides_no_claim(docs: dict[str, dict]) -> None:
    assert docs["sweep"]["verdict"] == "not established"


def test_certify_sampled_verdict_is_the_sampled_block(docs: dict[str, dict]) -> None:
    doc = docs["certify --sampled"]
    assert doc["verdict"] == doc["sampled"]["verdict"]


def test_report_option_sets_are_empty_when_the_design_verdict_stage_did_not_run(docs: dict[str, dict]) -> None:
    # the fixture's report skips "prescribed performance": no rows, and the claim is not established (never a row
    # made up for a stage that did not run); the rows themselves are tested in test_performance_report.py
    assert docs["report"]["performance_option_sets"] == []
    assert docs["report"]["claims"]["Prescribed performance (DSP rate)"] == "not established"
