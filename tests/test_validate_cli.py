"""check-cert --simulate: each certificate judged on the loop it certifies; --continuous; bad input; exit codes.

Adversarial first: a continuous certificate whose ultimate-bound level is falsified (the exact check does not cover
that float) must make ``check-cert --simulate`` exit 1 with the contradicting run named; ``--continuous`` with a
sampled certificate, or without ``--simulate``, is one line and exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.cli import app
from ppmc_verify.sim.validate import MIN_JUDGED_FRACTION

runner = CliRunner()
CERT = Path(__file__).resolve().parents[1] / "certificates" / "paper-pmsm.json"


@pytest.fixture()
def short_runs(monkeypatch):
    """Two 1-s continuous runs instead of the 21 default ones (same judging, shorter)."""
    import ppmc_verify.sim.validate as V

    full = V.validation_runs

    def two(gs, spread_duration=3.0):
        return [r for r in full(gs, spread_duration=1.0)
                if r[0] in ("e(0) = 0.5 p2(0), inertia error +0", "e(4 s) = 3 p2 (outside), inertia error +0")]

    monkeypatch.setattr(V, "validation_runs", two)


@pytest.fixture(scope="module")
def sampled_cert(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("s") / "exact.json"
    # the at-rest certificate is what these tests need: gate on that claim (issue 22: the default gate is the design verdict)
    from conftest import shared_sampled_analyses

    with shared_sampled_analyses():  # a certificate to re-check is needed, not a new analysis: shared in the session
        res = runner.invoke(app, ["certify", "--sampled", "--velocity", "exact", "--delay", "0", "-o", str(out), "--no-margins",
                                  "--gate", "Sampled stability (at rest)"])
    assert res.exit_code == 0, res.output
    return out


def test_a_falsified_level_fails_and_exits_1(short_runs, monkeypatch):
    import ppmc_verify.pipeline.recheck as C

    real = C.verified_for_simulation

    def small_level(data):  # the recomputed certificate with its level divided by 100
        cert = real(data)
        cert.data["ultimate_bound"]["level"] /= 100.0
        return cert

    monkeypatch.setattr(C, "verified_for_simulation", small_level)
    res = runner.invoke(app, ["check-cert", str(CERT), "--simulate", "--json"])
    assert res.exit_code == 1, res.output
    rr = json.loads(res.output)["validation_rerun"]
    assert rr["status"] == "fails" and rr["loop"] == "continuous"
    assert rr["disagreeing_runs"] and rr["disagreeing_runs"][0]["name"].startswith("e(")
    assert json.loads(res.output)["valid"] is True  # the exact check passes: only the simulation refutes


def test_ppmc_certificate_runs_the_continuous_loop_and_carries_the_counts(short_runs):
    for extra in ([], ["--continuous"]):  # the default is the loop it certifies; --continuous states it
        res = runner.invoke(app, ["check-cert", str(CERT), "--simulate", "--json", *extra])
        assert res.exit_code == 0, res.output
        rr = json.loads(res.output)["validation_rerun"]
        assert rr["loop"] == "continuous" and rr["status"] == "holds"
        assert rr["min_judged_fraction"] == MIN_JUDGED_FRACTION and rr["judged_fraction"] >= MIN_JUDGED_FRACTION
        assert rr["judged"] > 0 and "samples_outside_hypotheses" in rr and rr["n_runs"] == 2


def test_continuous_with_a_sampled_certificate_is_one_line_exit_2(sampled_cert):
    res = runner.invoke(app, ["check-cert", str(sampled_cert), "--simulate", "--continuous"])
    assert res.exit_code == 2 and "--continuous" in res.output and "sampled" in res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1


def test_continuous_needs_simulate():
    res = runner.invoke(app, ["check-cert", str(CERT), "--continuous"])
    assert res.exit_code == 2 and "--simulate" in res.output and "Traceback" not in res.output


def test_sampled_certificate_is_judged_on_its_sampled_loop(sampled_cert):
    res = runner.invoke(app, ["check-cert", str(sampled_cert), "--simulate", "--json"])
    assert res.exit_code == 0, res.output
    rr = json.loads(res.output)["validation_rerun"]
    assert rr["loop"] == "sampled" and rr["status"] == "holds", rr["message"]
    assert rr["judged_fraction"] >= rr["min_judged_fraction"] == MIN_JUDGED_FRACTION
    assert rr["judged"] > 0 and rr["n_disagreements"] == 0


def test_the_fast_command_line_path_knows_continuous(tmp_path):
    # `python -m ppmc_verify.cli check-cert` parses plain forms without Typer: --continuous must reach it too
    import subprocess
    import sys

    def run(*args):
        return subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "check-cert", str(CERT), *args],
                              capture_output=True, text=True, timeout=300, cwd=tmp_path)

    assert run().returncode == 0
    bad = run("--continuous")
    assert bad.returncode == 2 and "--simulate" in bad.stderr and "Traceback" not in bad.stderr + bad.stdout
