"""The symbolic derivation: its proofs, that they can fail, and `ppmc-verify derive`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from typer.testing import CliRunner

from ppmc_verify import build_model, default_gainset
from ppmc_verify.cli import app
from ppmc_verify.theory.closedloop import closed_loop
from ppmc_verify.theory.derivation import GAIN_ARGS, LAW_ARGS, derive, kkt_checks
from ppmc_verify.theory.gainset import default_gainset_text
from ppmc_verify.theory.pwa import load_pwa

runner = CliRunner()


def test_all_checks_hold_and_cover_the_claims() -> None:
    D = derive()
    assert D.all_passed, D.message
    names = {c.name for c in D.checks}
    required = {
        f"kkt-{kind}-Omega{j}" for kind in ("stationarity", "primal", "dual", "complementary") for j in range(3)
    } | {
        "regions-cover-R2",
        "both-active-only-if-sigma-sum-zero",
        "infeasible-iff-sigma-sum-negative",
        "V-continuous-Omega0-Omega1",
        "V-continuous-Omega0-Omega2",
        "closed-loop-affine-(26)",
        "augmented-delta-(27)",
        "matches-print-F_i-typo-fixed",
        "matches-print-u-Omega1",
        "matches-print-u-Omega2",
        "print-typo-detected",
        "observer-(9)",
        "remark1-both-degenerate",
    }
    assert required <= names, required - names


def test_cached_and_cold_time_recorded() -> None:
    assert derive() is derive()
    assert 0 < derive().seconds < 60  # the timing target is measured in benchmarks/, not asserted


def test_kkt_proof_refutes_wrong_candidates() -> None:
    """The sign proofs can fail: u = v is not the solution in Omega1, a wrong multiplier breaks stationarity."""
    D = derive()
    res = {c.name: c.passed for c in kkt_checks(1, D.v, 0, 0)}
    assert res["kkt-stationarity-Omega1"] and not res["kkt-primal-Omega1"]
    u1, l1_, l2_ = D.solutions[1]
    res = {c.name: c.passed for c in kkt_checks(1, u1, 2 * l1_, l2_)}
    assert not res["kkt-stationarity-Omega1"]
    # the Omega2 solution used in Omega1: C1 violated there
    u2, m1, m2 = D.solutions[2]
    res = {c.name: c.passed for c in kkt_checks(1, u2, m1, m2)}
    assert not all(res.values())
    # and the true solutions pass
    for j in range(3):
        assert all(c.passed for c in kkt_checks(j, *D.solutions[j]))


def test_symbolic_solution_is_the_qp_minimiser_at_random_points() -> None:
    """Independent of sympy's sign proofs: at random numbers, the chosen branch is feasible and no other
    feasible u is closer to v (1-D QP: compare with both bounds), and the multiplier is >= 0."""
    D = derive()
    syms = sp.symbols(" ".join(LAW_ARGS + GAIN_ARGS))
    fns = {k: D.numeric(k) for k in ("v", "u_lo", "u_hi", "u0", "u1", "u2", "s1", "s2", "sigma_sum")}
    lam1 = sp.lambdify(syms, D.solutions[1][1])  # arguments bind by name
    rng = np.random.default_rng(0)
    n = 20000
    args = [rng.normal(0, 10, n) for _ in LAW_ARGS] + [10 ** rng.uniform(0, 4, n) for _ in GAIN_ARGS]
    val = {k: np.asarray(fn(*args)) for k, fn in fns.items()}
    feas = val["sigma_sum"] >= 0
    u_star = np.where(val["s1"] < 0, val["u1"], np.where(val["s2"] < 0, val["u2"], val["u0"]))
    brute = np.clip(val["v"], val["u_lo"], val["u_hi"])  # 1-D projection, feasible points only
    scale = np.maximum(1, np.abs(brute))
    assert np.all(np.abs(u_star - brute)[feas] <= 1e-9 * scale[feas] * (1 + np.abs(val["u_lo"][feas]) / scale[feas]))
    in1 = feas & (val["s1"] < 0)
    assert np.all(np.asarray(lam1(*args))[in1] >= 0)
    np.testing.assert_allclose(val["u_hi"] - val["u_lo"], val["sigma_sum"] / args[-1], rtol=1e-9, atol=1e-9)


def test_printed_typo_is_reported() -> None:
    D = derive()
    diffs = " ".join(D.printed_differences)
    assert "l2 + l2" in diffs and "discontinuous" in diffs
    l1, l2 = sp.symbols("l1 l2", positive=True)
    printed = sp.Matrix([[-l1 * l2, -(l2 + l2), 1], [1, 0, 0], [0, 1, 0]])
    assert sp.simplify(D.F1 - printed) != sp.zeros(3, 3)
    assert sp.simplify((D.F1 - printed).subs(l1, l2)) == sp.zeros(3, 3)


def test_remark1_cases() -> None:
    D = derive()
    by = {c.name: c for c in D.remark1}
    assert by["k1 = l1 l2"].E1[0] == 0 and by["k1 = l1 l2"].E1[1] != 0
    assert by["k2 = l1 + l2"].E1[1] == 0 and by["k2 = l1 + l2"].E1[0] != 0
    assert by["k1 = l1 l2 and k2 = l1 + l2"].E1 == sp.zeros(2, 1)


def test_hand_derived_numbers_for_the_paper() -> None:
    """The paper's gains: G = [[0, 1], [-l1 l2, -(l1 + l2)]] = [[0, 1], [-1e5, -2050]], E1 = [98400, 1970]."""
    cl = closed_loop(build_model(default_gainset()))
    np.testing.assert_array_equal(cl.G, [[0, 1], [-100000, -2050]])
    np.testing.assert_array_equal(cl.E1, [100000 - 1600, 2050 - 80])
    np.testing.assert_array_equal(cl.F1[0], [-100000, -2050, 1])
    np.testing.assert_array_equal(cl.F0[:, 2], 0)


# -- CLI -------------------------------------------------------------------------------------


def test_cli_json_contract() -> None:
    r = runner.invoke(app, ["derive", "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    cl = closed_loop(build_model(default_gainset()))
    for name in ("A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E1", "E2", "E_bar1", "E_bar2"):
        np.testing.assert_array_equal(np.array(doc[name]), getattr(cl, name))
    assert isinstance(doc["symbolic"]["u_Omega1"], str)
    assert doc["all_checks_passed"] is True and len(doc["checks"]) == len(derive().checks)
    assert "l1 + l2" in doc["interpretation"]
    r2 = runner.invoke(app, ["derive", "--json"])
    assert r2.exit_code == 0 and json.loads(r2.stdout)["F1"] == doc["F1"]


@pytest.mark.parametrize("fmt", ["text", "latex"])
def test_cli_text_and_latex(fmt: str) -> None:
    r = runner.invoke(app, ["derive", "--format", fmt])
    assert r.exit_code == 0, r.output
    assert ("\\bar{\\mathbf{G}}" in r.stdout) if fmt == "latex" else ("kkt-dual-Omega1" in r.stdout)


def test_cli_pwa_out(tmp_path) -> None:
    out = tmp_path / "loop.json"
    r = runner.invoke(app, ["derive", "--pwa-out", str(out), "--variant", "literal", "--format", "json"])
    assert r.exit_code == 0, r.output
    p = load_pwa(out)
    assert p.modes[0].S is None and [m.name for m in p.modes] == ["Omega0", "Omega1", "Omega2"]
    before = out.read_text()
    r = runner.invoke(app, ["derive", "--pwa-out", str(out), "--variant", "restricted"])
    assert r.exit_code == 2 and "--force" in r.output and out.read_text() == before
    r = runner.invoke(app, ["derive", "--pwa-out", str(out), "--variant", "restricted", "--force"])
    assert r.exit_code == 0 and load_pwa(out).modes[0].S is not None


def test_cli_bad_input_exit_2(tmp_path) -> None:
    r = runner.invoke(app, ["derive", str(tmp_path / "missing.toml")])
    assert r.exit_code == 2 and "does not exist" in r.output
    bad = tmp_path / "bad.toml"
    bad.write_text(default_gainset_text().replace("k1 = 1600", "k1 = -1600"))
    r = runner.invoke(app, ["derive", str(bad)])
    assert r.exit_code == 2 and "k1" in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["derive", "--format", "yaml"])
    assert r.exit_code == 2


def test_cli_degenerate_reported(tmp_path) -> None:
    gs_text = default_gainset_text().replace("k1 = 1600", "k1 = 100000")  # = l1 l2 = 2000 * 50
    path = tmp_path / "deg.toml"
    path.write_text(gs_text)
    r = runner.invoke(app, ["derive", str(path), "--format", "json"])
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert doc["degenerate"] is True and "k1 = l1 l2" in doc["degenerate_description"]
    assert doc["E1"][0] == 0
