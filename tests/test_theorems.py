"""The joined verdict table: conditions plus the (29) rows, against independent checks."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ppmc_verify.checker import core as checker
from ppmc_verify.certificate.format import build_certificate
from ppmc_verify.theory.conditions import check_conditions
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.lmi import certify_variants
from ppmc_verify.theory.model import build_model
from ppmc_verify.status import Status, combine
from ppmc_verify.theory.theorems import ADMISSIBLE, check_theorems, lmi_rows


@pytest.fixture(scope="module")
def paper():
    gs = default_gainset()
    model = build_model(gs)
    return gs, model, certify_variants(model)


def test_admissible_row_agrees_with_the_exact_checker(paper) -> None:
    gs, _, results = paper
    rows = lmi_rows(results)
    admissible = [r for r in rows if r.in_verdict]
    assert len(admissible) == 1
    # Independent evidence: export every admissible certificate and re-check it with the
    # solver-free checker from the JSON alone.
    exact_ok = []
    for v in ADMISSIBLE:
        if results[v].status is Status.HOLDS:
            cert = build_certificate(results[v], gainset=gs)
            exact_ok.append(checker.check_certificate(json.loads(cert.to_json())).success)
    assert (admissible[0].status is Status.HOLDS) == any(exact_ok)


def test_literal_variant_never_enters_the_verdict(paper) -> None:
    _, _, results = paper
    rows = lmi_rows(results)
    literal = [r for r in rows if r.detail.startswith("literal:")]
    assert literal and not literal[0].in_verdict
    # design note 4: P0 = F0^T T F0 is singular for every T, so the literal LMIs cannot hold
    assert literal[0].status is Status.FAILS


def test_verdict_combines_conditions_and_29(paper) -> None:
    _, model, _ = paper
    joined = check_theorems(model)
    gains_only = check_conditions(model)
    in_verdict = [r.status for r in joined.rows if r.in_verdict]
    assert joined.status is combine(in_verdict)
    # the gain-condition rows are unchanged by the join
    assert joined.rows[: len(gains_only.rows)] == gains_only.rows


def test_check_cli_json_has_29_rows() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "ppmc_verify.cli", "check", "--json"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode in (0, 1), out.stderr
    data = json.loads(out.stdout)
    eqs = [c["equation"] for c in data["conditions"]]
    assert "(29)" in eqs and "(28)" in eqs and "(17)" in eqs
    assert (out.returncode == 0) == (data["verdict"] == "holds")


def test_table_headers_keep_their_units() -> None:
    # Rich parses headers as markup: "[s]" is its strikethrough tag and vanished once
    def run(*args: str) -> str:
        return subprocess.run([sys.executable, "-m", "ppmc_verify.cli", *args], capture_output=True, text=True,
                              timeout=300, env={**__import__("os").environ, "COLUMNS": "250"}).stdout

    assert "worst t [s]" in run("check", "--no-lmi")
    out = run("simulate", "--case", "I", "--controller", "baseline")
    assert "[rad]" in out and "[s]" in out


def test_version_flag() -> None:
    from ppmc_verify import __version__

    out = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "--version"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == f"ppmc-verify {__version__}"
