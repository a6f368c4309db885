"""`certify` / `check-cert` end to end, literature PWA systems via --pwa, mutation tests, shipped certificates."""

from __future__ import annotations

import dataclasses
import json
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from ppmc_verify.checker import core as ck
from ppmc_verify import lmi
from ppmc_verify.certificate.format import build_certificate, load_certificate
from ppmc_verify.certificate.lyapunov import _trs_max, lyapunov_value
from ppmc_verify.pipeline.certify import certify
from ppmc_verify.cli import app
from ppmc_verify.theory.pwa import PWASystem, load_pwa
from ppmc_verify.status import Status

warnings.filterwarnings("ignore", message="Solution may be inaccurate")
ROOT = Path(__file__).resolve().parents[1]
PWA = ROOT / "examples" / "pwa"
runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def paper_cert(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cert") / "paper.json"
    r = run("certify", "-o", str(out), "--mat", "--no-validate")  # the validation block: test_certify_validation.py
    assert r.exit_code == 0, r.output
    return out


def test_certify_then_check_cert_passes(paper_cert) -> None:
    r = run("check-cert", str(paper_cert))
    assert r.exit_code == 0, r.output
    assert "valid: all" in r.output and "ok   decrease[Omega1]" in r.output
    data = json.loads(paper_cert.read_text())
    for key in ("format", "version", "gainset", "gainset_sha256", "variant", "scaling", "variables",
                "variables_float", "margins", "solver", "tool", "interpretation", "ultimate_bound", "condition_28"):
        assert key in data, key
    assert data["solver"]["status"] == "optimal" and data["variant"] == "restricted-jr"
    assert all("/" in x or x.lstrip("-").isdigit() for row in data["variables"]["T"] for x in row)


def test_mat_export_matches_json(paper_cert) -> None:
    from scipy.io import loadmat

    m = loadmat(paper_cert.with_suffix(".mat"))
    T = np.array([[float(Fraction(x)) for x in r] for r in json.loads(paper_cert.read_text())["variables"]["T"]])
    assert np.array_equal(m["T"], T)
    assert m["Abar"].shape == (3, 3) and m["S0"].shape == (3, 2)  # the paper's names (Abar = A_bar of (27))


def test_refuses_overwrite_without_force(paper_cert) -> None:
    r = run("certify", "-o", str(paper_cert))
    assert r.exit_code == 2 and "--force" in r.output


def test_check_cert_json_and_tampered_exit_1(paper_cert, tmp_path) -> None:
    data = json.loads(paper_cert.read_text())
    t = Fraction(data["variables"]["T"][2][2])
    data["variables"]["T"][2][2] = str(-t)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    r = run("check-cert", str(bad))
    assert r.exit_code == 1
    assert "FAIL" in r.output and "smallest eigenvalue" in r.output
    r = run("check-cert", str(bad), "--json")
    doc = json.loads(r.output)
    assert r.exit_code == 1 and doc["valid"] is False and doc["failing"].startswith(("positivity", "decrease"))
    assert doc["min_eigenvalue"] < 0


@pytest.mark.parametrize(
    "content, text",
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"format": "something-else", "version": 1}), "format"),
        (json.dumps({"format": "ppmc-verify/certificate", "version": 1}), "missing key"),
        (json.dumps([1, 2, 3]), "JSON object"),
    ],
)
def test_check_cert_malformed_exit_2(tmp_path, content, text) -> None:
    f = tmp_path / "c.json"
    f.write_text(content)
    r = run("check-cert", str(f))
    assert r.exit_code == 2 and text in r.output and "Traceback" not in r.output


def test_check_cert_missing_file_exit_2(tmp_path) -> None:
    r = run("check-cert", str(tmp_path / "nope.json"))
    assert r.exit_code == 2 and "does not exist" in r.output


def test_literal_variant_reported_infeasible_with_direction(tmp_path) -> None:
    r = run("certify", "--variant", "literal", "-o", str(tmp_path / "l.json"), "--json")
    doc = json.loads(r.output)
    assert r.exit_code == 1 and doc["certified"] is False
    sd = doc["variants"]["literal"]["structural_direction"]
    assert sd["mode"] == "Omega0" and [Fraction(x) for x in sd["xbar"]][:2] == [0, 0]
    assert not (tmp_path / "l.json").exists()


def test_bad_variant_exit_2(tmp_path) -> None:
    r = run("certify", "--variant", "nonneg", "-o", str(tmp_path / "x.json"))
    assert r.exit_code == 2


# ---------------------------------------------------------------- literature PWA systems
def _simulate(pwa: PWASystem, x0, t_end: float = 30.0) -> float:
    """Reference: integrate the switched system (mode = the region containing x) and return |x(t_end)|."""

    def f(t, x):
        for m in pwa.modes:
            if np.all(m.E @ x >= 0):
                return m.A @ x
        raise AssertionError("state in no region")

    s = solve_ivp(f, (0, t_end), x0, max_step=0.01, rtol=1e-8, atol=1e-12)
    return float(np.linalg.norm(s.y[:, -1]))


def test_jr_example_no_common_but_piecewise_quadratic(tmp_path) -> None:
    path = PWA / "jr1998-two-half-planes.json"
    pwa = load_pwa(path)
    assert all(_simulate(pwa, x0) < 1e-3 for x0 in ([1, 0], [0, 1], [-1, 1], [1, 1]))  # stable (reference)
    r = run("certify", "--pwa", str(path), "--variant", "common", "-o", str(tmp_path / "c.json"), "--json")
    assert r.exit_code == 1
    assert json.loads(r.output)["variants"]["common"]["status"] == "fails"  # no common quadratic LF
    out = tmp_path / "jr.json"
    r = run("certify", "--pwa", str(path), "--variant", "nonneg", "-o", str(out))
    assert r.exit_code == 0, r.output
    assert run("check-cert", str(out)).exit_code == 0
    data = json.loads(out.read_text())
    assert data["kind"] == "pwa" and data["system"]["name"] == "jr1998-two-half-planes"


def test_spiral_stable_is_certified_and_unstable_is_not(tmp_path) -> None:
    stable, unstable = load_pwa(PWA / "spiral-quadrants-stable.json"), load_pwa(PWA / "spiral-quadrants-unstable.json")
    assert _simulate(stable, [1.0, 0.5], 40) < 1e-3
    assert _simulate(unstable, [1.0, 0.5], 40) > 1e3  # each mode Hurwitz, the switched system diverges
    assert run("certify", "--pwa", str(PWA / "spiral-quadrants-stable.json"), "-o", str(tmp_path / "s.json")).exit_code == 0
    r = run("certify", "--pwa", str(PWA / "spiral-quadrants-unstable.json"), "-o", str(tmp_path / "u.json"), "--json")
    doc = json.loads(r.output)
    assert r.exit_code == 1 and set(doc["variants"]) == {"nonneg", "pd", "common"}
    assert all(v["status"] != "holds" for v in doc["variants"].values())
    assert not (tmp_path / "u.json").exists()


def _forge(result: lmi.SynthesisResult, pwa: PWASystem, path: Path) -> Path:
    """Write what the solver found as if it were a certificate (the mutation under test)."""
    forged = dataclasses.replace(result, status=Status.HOLDS)
    build_certificate(forged, pwa=pwa).write(path)
    return path


def test_mutation_dropping_sign_conditions_lets_unstable_through_checker_rejects(tmp_path) -> None:
    pwa = load_pwa(PWA / "spiral-quadrants-unstable.json")
    r = lmi.synthesize(pwa, multipliers="nonneg", sign_constraints=False)
    assert r.solver["status"] == "optimal" and r.margin > 1e-3  # the solver "finds a certificate"
    assert r.status is not Status.HOLDS  # ... which the built-in exact check refuses
    res = run("check-cert", str(_forge(r, pwa, tmp_path / "m.json")))
    assert res.exit_code == 1 and "nonneg U" in res.output


def test_mutation_dropping_continuity_lets_unstable_through_checker_rejects(tmp_path) -> None:
    """Independent quadratic forms per mode (F_j selects block j of T): no continuity of V."""
    pwa = load_pwa(PWA / "spiral-quadrants-unstable.json")
    k, n = len(pwa.modes), pwa.n
    modes = tuple(dataclasses.replace(m, F=np.kron(np.eye(k)[:, j : j + 1], np.eye(n))) for j, m in enumerate(pwa.modes))
    mutated = PWASystem(name=pwa.name + "-no-continuity", modes=modes, boundaries=pwa.boundaries)
    r = lmi.synthesize(mutated, multipliers="nonneg")
    assert r.solver["status"] == "optimal" and r.margin > 1e-3  # the solver "finds a certificate"
    assert r.check is not None and r.check.failing.startswith("continuity")
    res = run("check-cert", str(_forge(r, mutated, tmp_path / "c.json")))
    assert res.exit_code == 1 and "FAIL continuity" in res.output


# ---------------------------------------------------------------- V along trajectories, ultimate bound
def test_lyapunov_value_matches_hand_formula(paper_cert) -> None:
    cert = load_certificate(paper_cert)
    g = cert.data["gainset"]["controller"]
    k1, k2, l1, l2 = g["k1"], g["k2"], g["l1"], g["l2"]
    T = np.array(cert.data["variables_float"]["T"])
    x = np.array([[1e-4, 1e-3], [-3.0, 0.0], [3.0, 1.0]])
    s1 = np.array([100.0, 100.0, 100.0])
    s2 = np.array([100.0, 100.0, 100.0])
    V, mode = lyapunov_value(cert, x, s1, s2)
    E1 = np.array([l1 * l2 - k1, l1 + l2 - k2])
    expect_mode = [1 if E1 @ xi + 100 < 0 else 2 if -E1 @ xi + 100 < 0 else 0 for xi in x]
    assert list(mode) == expect_mode and set(mode) == {0, 1, 2}
    for xi, m, v in zip(x, mode, V):
        acc = {0: -k1 * xi[0] - k2 * xi[1], 1: -l1 * l2 * xi[0] - (l1 + l2) * xi[1] - 100.0,
               2: -l1 * l2 * xi[0] - (l1 + l2) * xi[1] + 100.0}[m]  # F_j xbar_j = [x2', x1, x2]
        f = np.array([acc, xi[0], xi[1]])
        assert v == pytest.approx(f @ T @ f, rel=1e-12)


def test_ultimate_bound_contains_every_point_with_nonnegative_vdot(paper_cert) -> None:
    """Sampling reference in Omega0: where dV/dt >= 0 is possible under |e_d| <= eps, V <= level."""
    cert = load_certificate(paper_cert)
    ub = cert.data["ultimate_bound"]
    eps = ub["eps_inf"]
    sysx = cert.system()
    md = sysx.modes[0]
    T = np.array(cert.data["variables_float"]["T"])
    F = np.array([[float(x) for x in r] for r in md.F])[:, :2]
    A = np.array([[float(x) for x in r] for r in md.A])[:2, :2]
    P = F.T @ T @ F
    rng = np.random.default_rng(3)
    x = rng.normal(size=(200000, 2)) * np.array([0.03, 3.0]) * rng.random((200000, 1))
    vdot = np.einsum("ij,jk,ik->i", x, A.T @ P + P @ A, x) + 2 * eps * np.abs(x @ P[:, 1])
    V = np.einsum("ij,jk,ik->i", x, P, x)
    bad = vdot >= 0
    assert bad.sum() > 100  # the sampling does reach the set
    assert V[bad].max() <= ub["level"] * (1 + 1e-9)
    assert V[bad].max() >= 0.5 * ub["level"]  # and the level is not wildly loose in Omega0
    inside = V <= ub["level"]
    assert np.abs(x[inside, 0]).max() <= ub["e_bound_rad"]
    assert ub["appendix_e_bound_rad"] > 0


def test_trs_max_against_sampling() -> None:
    rng = np.random.default_rng(0)
    for k in range(60):
        n = int(rng.integers(1, 4))
        H = rng.normal(size=(n, n))
        H = H + H.T if k % 2 else -H @ H.T
        g = rng.normal(size=n) * rng.choice([0.0, 1e-3, 1.0])
        c = float(rng.normal())
        u = rng.normal(size=(40000, n))
        u /= np.linalg.norm(u, axis=1)[:, None]
        u = np.vstack([u, u * rng.random((40000, 1)) ** (1 / n)])
        ref = float(np.max(np.einsum("ij,jk,ik->i", u, H, u) + 2 * u @ g + c))
        got = _trs_max(H, g, c)
        assert ref - 1e-8 * max(1, abs(ref)) <= got <= ref + 0.05 * max(1.0, abs(ref))


# ---------------------------------------------------------------- the shipped certificates (CI re-check)
SHIPPED = sorted((ROOT / "certificates").glob("*.json"))


def test_shipped_certificates_exist() -> None:
    assert (ROOT / "certificates" / "paper-pmsm.json") in SHIPPED


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_certificate_rechecks(path: Path) -> None:
    r = run("check-cert", str(path))
    assert r.exit_code == 0, r.output
    assert ck.check_file(path).success


def test_library_certify_matches_cli_status() -> None:
    out = certify(variant="restricted-pd")
    assert out.status is Status.FAILS and out.certificate is None


def test_with_validation_is_a_copy_and_stays_valid(paper_cert) -> None:
    cert = load_certificate(paper_cert)
    before = json.dumps(cert.data.get("validation"), sort_keys=True)
    v = cert.with_validation({"runs": 3, "max_V_increase": 0.0})
    # a copy: the original keeps its own block (whatever the committed file holds)
    assert json.dumps(cert.data.get("validation"), sort_keys=True) == before and v.data["validation"]["runs"] == 3
    assert ck.check_certificate(json.loads(v.to_json())).success


def test_derivation_pwa_export_is_not_a_pwa_certificate_but_the_gain_set_path_is(tmp_path) -> None:
    """closed_loop(model).pwa("restricted") through --pwa is refused: its Omega0 holds on all of R^3 (no E rows)
    but is checked only on s = 0, and s is not a constant coordinate -- as a J&R PWA system the file says nothing
    about Omega0 at s != 0.  The PPMC's own argument (s jumps to 0 at the switch, F0 e3 = 0) lives in the
    gain-set path, which certifies the same loop."""
    from ppmc_verify.theory.closedloop import closed_loop
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.model import build_model

    model = build_model(default_gainset())
    f = tmp_path / "ppmc.json"
    f.write_text(closed_loop(model).pwa("restricted").to_json())
    r = run("certify", "--pwa", str(f), "--variant", "nonneg", "-o", str(tmp_path / "c.json"), "--json")
    doc = json.loads(r.output)
    assert r.exit_code == 1 and "confinement[Omega0]" in doc["message"], r.output
    assert not (tmp_path / "c.json").exists()
    direct = lmi.synthesize_ppmc(model, "restricted-jr")
    assert direct.success


@pytest.mark.parametrize("toml", sorted((ROOT / "examples").glob("*.toml")), ids=lambda p: p.name)
def test_every_example_gainset_has_a_current_certificate(toml: Path) -> None:
    """certificates/<name>.json exists for each shipped gain set and certifies exactly that gain set."""
    from ppmc_verify.theory.gainset import load_gainset

    gs = load_gainset(toml)
    path = ROOT / "certificates" / f"{gs.name}.json"
    assert path.exists(), f"run: ppmc-verify certify {toml.relative_to(ROOT)}"
    assert json.loads(path.read_text())["gainset_sha256"] == gs.sha256(), "stale certificate: re-run certify --force"
