"""certify records the validation by simulation; check-cert shows it and --simulate re-runs it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``ppmc-verify ARGS`` in ``cwd``, in this process (``conftest.cli_in_process``: the console entry point with
    check-cert's fast path).  Formerly a fresh interpreter per call, ~1.5 s of imports each; nothing here is about
    the process."""
    from conftest import cli_in_process

    return cli_in_process(*args, cwd=cwd)


pytestmark = pytest.mark.slow  # certify and check-cert --simulate each run the 21 continuous-time validation runs


@pytest.fixture(scope="module")
def certified(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("cert")
    proc = _run("certify", "-o", "paper.json", "--json", cwd=d)
    assert proc.returncode == 0, proc.stderr
    return d / "paper.json"


def test_certificate_carries_validation_block(certified: Path) -> None:
    data = json.loads(certified.read_text())
    block = data["validation"]
    assert block["n_runs"] == len(block["runs"]) > 0
    # certify validates on the loop the certificate certifies, the continuous-time loop (27): there a
    # disagreement is a replayable counterexample ("fails"); "holds" needs the minimum judged fraction
    assert block["loop"] == "continuous"
    if block["n_disagreements"]:
        assert block["status"] == "fails"
    else:
        assert block["status"] == ("holds" if block["judged_fraction"] >= block["min_judged_fraction"]
                                   else "not established")
    assert block["judged"] + block["samples_outside_hypotheses"] > 0
    # every run is reported with its verdicts; disagreements are counted, not hidden
    assert block["n_disagreements"] == sum(
        "disagrees" in (r.get("theorem1"), r.get("certificate")) for r in block["runs"]
    )


def test_rerun_reproduces_stored_validation(certified: Path) -> None:
    proc = _run("check-cert", str(certified), "--simulate", "--json", cwd=certified.parent)
    data = json.loads(proc.stdout)
    assert data["valid"] is True
    stored, rerun = data["validation"], data["validation_rerun"]
    # the simulation is deterministic: the re-run must say what the file says
    for key in ("status", "n_runs", "n_disagreements", "ultimate_bound_level"):
        assert rerun[key] == stored[key], key
    assert proc.returncode == (1 if rerun["status"] == "fails" else 0)


def test_validation_block_is_outside_the_exact_check(certified: Path, tmp_path: Path) -> None:
    # the block is evidence, not part of what the checker verifies: editing it changes
    # neither validity nor the gain-set hash check
    data = json.loads(certified.read_text())
    data["validation"]["status"] = "fails"
    f = tmp_path / "edited.json"
    f.write_text(json.dumps(data))
    proc = _run("check-cert", str(f), cwd=tmp_path)
    assert proc.returncode == 0
    assert "validation by simulation: fails" in proc.stdout


def test_no_validate_leaves_block_out(tmp_path: Path) -> None:
    proc = _run("certify", "-o", "c.json", "--no-validate", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "c.json").read_text()).get("validation") is None


def test_generic_plant_certifies_and_validation_is_skipped_with_reason(tmp_path: Path) -> None:
    text = (Path(__file__).resolve().parents[1] / "examples" / "paper-pmsm.toml").read_text()
    start, end = text.index("[plant]"), text.index("[controller]")
    generic = text[:start] + '[plant]\nmodel = "generic"\nb = 2812.5\ng = "-40.625*xi2"\n\n' + text[end:]
    (tmp_path / "generic.toml").write_text(generic.replace('name = "paper-pmsm"', 'name = "generic-plant"'))
    proc = _run("certify", "generic.toml", "-o", "g.json", cwd=tmp_path)
    # the LMIs (29) do not depend on the plant, only on k and l: certified as for the PMSM
    assert proc.returncode == 0, proc.stderr
    block = json.loads((tmp_path / "g.json").read_text())["validation"]
    assert block["status"] == "skipped" and "PMSM" in block["message"] and block["n_runs"] == 0


def test_report_certificate_goes_beside_the_html(tmp_path: Path) -> None:
    out = tmp_path / "elsewhere"
    # where the files go does not depend on the long stages (the full pipeline makes the committed report)
    skips = [a for st in ("prescribed performance", "simulation", "sampled data", "sampled verdict", "critical rates",
                          "validation", "implementation variants", "fidelity")
             for a in ("--skip", st)]
    proc = _run("report", "--no-pdf", "--html", str(out / "r.html"), "--json", "--gate", "all", *skips, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr  # the paper's configuration, every claim gating: Theorem 2 fails
    data = json.loads(proc.stdout)
    assert data["verdict"] == "fails" and data["claims"]["Theorem 2"] == "fails"
    from ppmc_verify.theory.gainset import default_gainset

    assert default_gainset().name == "paper-pmsm"
    # the certificate takes the stem of the HTML given (issue 25: --html r.html writes r.certificate.json)
    assert Path(data["certificate"]) == out / "r.certificate.json" and (out / "r.certificate.json").exists()
    assert not (tmp_path / "reports").exists()  # nothing written where it was not asked for
