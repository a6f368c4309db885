"""Adversarial certificates: for every way a false certificate got through (issue 11), a system that is
shown unstable *in the same test* (a diverging trajectory, a limit cycle or a sliding equilibrium away
from the origin, found by simulation) and a certificate for it whose LMIs hold exactly -- the checker
must reject it (exit 1 or 2) with the reason.  Genuine certificates with unusual but valid encodings,
and margins just below their exact maximum, must still pass.

The false certificates are generated at test time: by the LMI synthesis (which only solves the LMIs
it is given) on a system whose file lies about the structure, or by hand for the smallest cases.
"""

from __future__ import annotations

import copy
import json
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ppmc_verify import lmi
from ppmc_verify.certificate.format import build_certificate
from ppmc_verify.checker import core as ck
from ppmc_verify.checker.parse import MAX_DIGITS, MAX_FILE_BYTES, MAX_MODES, MAX_N
from ppmc_verify.cli import app
from ppmc_verify.status import Status
from ppmc_verify.theory.pwa import pwa_from_dict

warnings.filterwarnings("ignore", message="Solution may be inaccurate")
ROOT = Path(__file__).resolve().parents[1]
PWA = ROOT / "examples" / "pwa"
runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


# ---------------------------------------------------------------- independent references
def simulate(system: dict, x0, t_end: float, dt: float = 1e-3) -> np.ndarray:
    """Reference trajectory of a PWA system from its JSON (floats, explicit Euler, the first region holding
    the state is active; at a sliding surface this chatters, which approximates the Filippov motion).

    Independent of the checker: numpy on the file's numbers.  Returns the states (without the constant).
    """
    n = system["n"]
    c = system.get("constant_coordinate")
    modes = [(np.array([[float(Fraction(str(v))) for v in r] for r in m["A"]]),
              np.array([[float(Fraction(str(v))) for v in r] for r in (m.get("E") or [])]).reshape(-1, n))
             for m in system["modes"]]
    x = np.array([float(v) for v in x0] + ([1.0] if c is not None else []))
    out = [x.copy()]
    for _ in range(int(t_end / dt)):
        A = next((A for A, E in modes if not E.size or np.all(E @ x >= -1e-12)), None)
        assert A is not None, f"state {x} in no region"
        x = x + dt * (A @ x)
        out.append(x.copy())
    X = np.array(out)
    return np.delete(X, c, axis=1) if c is not None else X


def forge_synthesized(system: dict, *, variant: str = "nonneg", F_common=None, tmp: Path, name: str = "forged.json") -> Path:
    """Let the synthesis solve the LMIs of ``system`` as the file states them and write the result as a
    certificate.  The LMIs of the written file hold exactly (asserted): only the structure is false."""
    pwa = pwa_from_dict(system)
    r = (lmi.synthesize_common(pwa, F_common=F_common, variant="common") if variant == "common"
         else lmi.synthesize(pwa, multipliers=variant))
    assert r.status is Status.HOLDS, r.message  # the synthesis's LMI-level exact check passed
    data = json.loads(build_certificate(r, pwa=pwa).to_json())
    # the LMIs hold exactly for the system as written (the checker's LMI layer alone accepts them)
    sysx = ck.pwa_system(data["system"])
    if variant == "common":
        Fc = [[Fraction(float(x)) for x in row] for row in np.asarray(F_common, dtype=float)]
        sysx = ck.ExactSystem(sysx.name, tuple(ck.ExactMode(m.name, m.A, Fc, m.E, m.S) for m in sysx.modes))
    lmis_only = ck.check_system(sysx, {k: ck.fmatrix(v, k) for k, v in data["variables"].items()},
                                {k: Fraction(v) for k, v in data["margins"].items()}, data["multipliers"])
    assert lmis_only.success, lmis_only.message
    path = tmp / name
    path.write_text(json.dumps(data))
    return path


def handmade(system: dict, variables: dict, margins: dict, *, variant: str = "nonneg", multipliers: str = "nonneg") -> dict:
    return {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": system, "system_sha256": ck.system_sha256(ck.pwa_system(system)), "variant": variant,
            "multipliers": multipliers, "scaling": None, "variables": variables, "variables_float": {},
            "margins": margins, "solver": {}, "tool": {}}


def rejected(path: Path, reason: str, code: int = 1) -> str:
    r = run("check-cert", str(path))
    assert r.exit_code == code, r.output
    assert reason in r.output, r.output
    assert "Traceback" not in r.output
    return r.output


def unstable_spiral() -> dict:
    return json.loads((PWA / "spiral-quadrants-unstable.json").read_text())


def test_reference_the_unstable_spiral_diverges() -> None:
    X = simulate(unstable_spiral(), [1.0, 0.5], 40.0)
    assert np.linalg.norm(X[-1]) > 1e3


# ---------------------------------------------------------------- 1. continuity from the regions, not the list
def test_1a_empty_boundary_list_with_independent_quadratic_forms(tmp_path) -> None:
    """Independent V per quadrant (F_j selects block j of T) and no boundaries listed: V jumps at every axis."""
    s = unstable_spiral()
    for j, m in enumerate(s["modes"]):
        m["F"] = [[int(r == 2 * j + c) for c in range(2)] for r in range(8)]
    s["boundaries"] = []
    assert np.linalg.norm(simulate(s, [1.0, 0.5], 40.0)[-1]) > 1e3  # the same dynamics: diverges
    out = rejected(forge_synthesized(s, tmp=tmp_path), "FAIL continuity[")
    assert "V jumps by" in out


def test_1b_listed_h_is_not_the_real_common_face(tmp_path) -> None:
    """V built continuous across the diagonals x1 = +-x2 (listed as the boundaries); the regions meet on the axes."""
    s = unstable_spiral()
    signs = {"Q1": (1, 1), "Q2": (-1, 1), "Q3": (-1, -1), "Q4": (1, -1)}
    for m in s["modes"]:
        a, b = signs[m["name"]]
        m["F"] = [[a, a], [b, -b], [1, 0], [0, 1]]
    s["boundaries"] = [{"modes": [0, 1], "h": [1, 1]}, {"modes": [1, 2], "h": [1, -1]},
                       {"modes": [2, 3], "h": [1, 1]}, {"modes": [3, 0], "h": [1, -1]}]
    assert np.linalg.norm(simulate(s, [1.0, 0.5], 40.0)[-1]) > 1e3
    rejected(forge_synthesized(s, tmp=tmp_path), "FAIL continuity[")


# ---------------------------------------------------------------- 2. the regions must cover the space
FOCUS = [["1/10", 1], [-1, "1/10"]]  # an unstable focus: every trajectory but 0 spirals out


@pytest.mark.parametrize("E, label", [
    ([[1, 0], [-1, 0], [0, 1], [0, -1]], "the origin only"),
    ([[1, 0], [-1, 0]], "a line"),
    ([[0, 1], [1, -1000]], "a thin cone"),
])
def test_2_regions_that_do_not_cover_make_the_lmis_vacuous(tmp_path, E, label) -> None:
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "focus", "n": 2,
         "modes": [{"name": "m", "A": FOCUS, "F": [[1, 0], [0, 1]], "E": E, "S": None}]}
    X = simulate({**s, "modes": [{**s["modes"][0], "E": []}]}, [0.01, 0.0], 60.0)  # the true dynamics everywhere
    assert np.linalg.norm(X[-1]) > 3.0  # 0.01 -> > 3: diverges
    out = rejected(forge_synthesized(s, tmp=tmp_path), "FAIL cover: the point xbar = [")
    doc = json.loads(run("check-cert", str(tmp_path / "forged.json"), "--json").output)
    w = [Fraction(x) for x in doc["witness"]]
    assert any(sum(Fraction(e) * x for e, x in zip(row, w)) < 0 for row in E), label  # really outside the region
    assert out


# ---------------------------------------------------------------- 3. confinement to range S
def test_3a_restricted_mode_whose_region_is_not_in_range_S(tmp_path) -> None:
    """x2 grows like e^{t/2}, but the mode claims to live on the x1 axis (S = e1, invariant), where V = x1^2 decreases."""
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "axis", "n": 2,
         "modes": [{"name": "m", "A": [[-1, 1], [0, "1/2"]], "F": [[1, 0], [0, 1]], "E": [], "S": [[1], [0]]}]}
    assert abs(simulate({**s}, [0.0, 0.1], 20.0)[-1][1]) > 1.0
    cert = handmade(s, {"T": [["1", "0"], ["0", "0"]]}, {"positivity[m]": "1/2", "decrease[m]": "1"})
    assert ck.check_system(ck.pwa_system(s), {"T": [[Fraction(1), Fraction(0)], [Fraction(0), Fraction(0)]]},
                           {"positivity[m]": Fraction(1, 2), "decrease[m]": Fraction(1)}, "nonneg").success
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    rejected(f, "FAIL confinement[m]")


def sliding_1d(F_identity: bool = True) -> dict:
    """x' = x/2 on |x| <= 1 (origin cell, restricted to drop the constant), x' = -x +- 1/2 outside:
    trajectories from near 0 go out and stay at x = +-1 (attractive sliding equilibria)."""
    I2 = [[1, 0], [0, 1]]
    return {"format": "ppmc-verify/pwa", "version": 1, "name": "sliding-1d", "n": 2, "constant_coordinate": 1, "modes": [
        {"name": "inner", "A": [["1/2", 0], [0, 0]], "F": I2, "E": [[-1, 1], [1, 1]], "S": [[1], [0]]},
        {"name": "right", "A": [[-1, "1/2"], [0, 0]], "F": I2, "E": [[1, -1], [0, 1]], "S": None},
        {"name": "left", "A": [[-1, "-1/2"], [0, 0]], "F": I2, "E": [[-1, -1], [0, 1]], "S": None}]}


def test_reference_sliding_1d_does_not_converge() -> None:
    X = simulate(sliding_1d(), [0.01], 30.0)
    assert abs(abs(X[-1][0]) - 1.0) < 0.01  # it ends at x = +-1, not at 0


def test_3b_common_with_F_identity_sees_the_dropped_constant(tmp_path) -> None:
    """The old `common`: F_j = I in every mode, so V = [x;0]^T T [x;0] inside and [x;1]^T T [x;1] outside --
    V jumps by 2 t^T x + t_22 at the switch.  The LMIs hold (the constant-using S-procedure rows inside are
    not constraints on z), the system does not converge: refused, for the file with F = I in the system and
    for the `common` variant, whose V the checker builds only on coordinates every mode keeps."""
    s = sliding_1d()
    rejected(forge_synthesized(s, tmp=tmp_path, name="nonneg.json"), "FAIL confinement[inner]")
    rejected(forge_synthesized(s, variant="common", F_common=np.eye(2), tmp=tmp_path, name="common.json"),
             "FAIL symmetric T")
    # and certify itself refuses to produce one (every variant), writing nothing
    f = tmp_path / "s.json"
    f.write_text(json.dumps(s))
    r = run("certify", "--pwa", str(f), "-o", str(tmp_path / "out.json"), "--json")
    assert r.exit_code == 1 and not (tmp_path / "out.json").exists(), r.output


def test_3c_constant_using_multipliers_in_an_origin_cell(tmp_path) -> None:
    """F ignores the constant in the origin cell (as it must), but the multipliers still use the E rows
    1 - x >= 0, 1 + x >= 0, which on z (the constant dropped) read -x >= 0, x >= 0."""
    s = sliding_1d()
    s["modes"][0]["F"] = [[1, 0], [0, 0]]
    s["modes"][1]["F"] = [[1, 0], [1, -1]]
    s["modes"][2]["F"] = [[1, 0], [-1, -1]]
    out = rejected(forge_synthesized(s, tmp=tmp_path), "FAIL confinement[inner]")
    assert "must be zero" in out


# ---------------------------------------------------------------- 4. modes are identified by index
def test_4_duplicate_mode_names(tmp_path) -> None:
    """An expanding mode followed by a stable one of the same name: checks stored by name would see only the second."""
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "dup", "n": 2, "modes": [
        {"name": "m", "A": [[1, 0], [0, 1]], "F": [[1, 0], [0, 1]], "E": [[1, 0]], "S": None},
        {"name": "m", "A": [[-1, 0], [0, -1]], "F": [[1, 0], [0, 1]], "E": [[-1, 0]], "S": None}]}
    assert np.linalg.norm(simulate({**s, "name": "dup"}, [1.0, 1.0], 10.0)[-1]) > 1e3
    cert = {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": s, "system_sha256": "0" * 64, "variant": "nonneg", "multipliers": "nonneg", "scaling": None,
            "variables": {"T": [["1", "0"], ["0", "1"]], "U0": [["0"]], "W0": [["0"]], "U1": [["0"]], "W1": [["0"]]},
            "variables_float": {}, "margins": {"positivity[m]": "1", "decrease[m]": "1"}, "solver": {}, "tool": {}}
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    rejected(f, "mode names must be unique", code=2)


# ---------------------------------------------------------------- 5. sliding
def sliding_2d() -> dict:
    """x' = A_up x on x2 >= 0, A_low x on x2 <= 0; on x2 = 0, x1 > 0 both fields point at the axis and the
    sliding motion is x1' = x1: it diverges along the axis, while V decreases along each field."""
    return {"format": "ppmc-verify/pwa", "version": 1, "name": "sliding-2d", "n": 2, "modes": [
        {"name": "upper", "A": [[1, 3], [-1, -2]], "F": [[0, 1], [1, 0], [0, 1]], "E": [[0, 1]], "S": None},
        {"name": "lower", "A": [[1, -3], [1, -2]], "F": [[0, -1], [1, 0], [0, 1]], "E": [[0, -1]], "S": None}],
        "boundaries": [{"modes": [0, 1], "h": [0, 1]}]}


def test_5_sliding_motion_is_refused_with_the_point(tmp_path) -> None:
    s = sliding_2d()
    X = simulate(s, [1.0, 0.5], 8.0, dt=1e-4)
    assert X[-1][0] > 100 and abs(X[-1][1]) < 1e-3 * X[-1][0]  # it slides along x2 = 0 and diverges
    out = rejected(forge_synthesized(s, tmp=tmp_path), "FAIL sliding[upper|lower]")
    doc = json.loads(run("check-cert", str(tmp_path / "forged.json"), "--json").output)
    x = [Fraction(v) for v in doc["witness"]]
    A_up, A_low = np.array(s["modes"][0]["A"]), np.array(s["modes"][1]["A"])
    assert x[1] == 0 and (A_up @ np.array(x, float))[1] < 0 < (A_low @ np.array(x, float))[1]
    assert out


def test_shipped_sliding_example_is_refused(tmp_path) -> None:
    path = PWA / "sliding-half-planes.json"
    s = json.loads(path.read_text())
    X = simulate(s, [1.0, 0.5], 8.0, dt=1e-4)
    assert X[-1][0] > 100
    r = run("certify", "--pwa", str(path), "-o", str(tmp_path / "c.json"), "--json")
    assert r.exit_code == 1 and not (tmp_path / "c.json").exists()
    assert "sliding[upper|lower]" in json.loads(r.output)["message"]


# ---------------------------------------------------------------- literature examples (genuine)
def test_saturated_feedback_needs_its_origin_cell_and_certifies(tmp_path) -> None:
    path = PWA / "jr1998-saturated-feedback.json"
    s = json.loads(path.read_text())
    for x0 in ([3.0, 0.0], [-4.0, 2.0], [0.5, -5.0]):
        assert np.linalg.norm(simulate(s, x0, 40.0)[-1]) < 1e-3  # stable (reference)
    out = tmp_path / "sat.json"
    r = run("certify", "--pwa", str(path), "--variant", "nonneg", "-o", str(out))
    assert r.exit_code == 0, r.output
    r = run("check-cert", str(out), "--pwa", str(path))
    assert r.exit_code == 0 and "ok   confinement[linear]" in r.output and "ok   cover" in r.output, r.output
    # the origin cell is needed: without the restriction (V sees the constant there) nothing certifies
    s2 = copy.deepcopy(s)
    s2["modes"][0]["S"] = None
    f = tmp_path / "noorigin.json"
    f.write_text(json.dumps(s2))
    assert run("certify", "--pwa", str(f), "--variant", "nonneg", "-o", str(tmp_path / "x.json")).exit_code == 1


# ---------------------------------------------------------------- 6. binding to what the user means
@pytest.fixture(scope="module")
def other_gains_cert(tmp_path_factory) -> Path:
    """A genuine certificate for other gains (k2 = 60), filed under the paper's gain-set name."""
    from ppmc_verify.pipeline.certify import certify
    from ppmc_verify.theory.gainset import default_gainset

    out = certify(default_gainset().with_updates(**{"controller.k2": 60.0}), variant="restricted-jr")
    assert out.success, out.message
    data = json.loads(out.certificate.to_json())
    data["gainset"]["name"] = "paper-pmsm"
    data["gainset_sha256"] = ck.gainset_sha256(data["gainset"])  # anyone can recompute the hash
    data["validation"] = {"status": "holds", "message": "validation by simulation: holds", "n_runs": 21,
                          "n_disagreements": 0}
    p = tmp_path_factory.mktemp("bind") / "c.json"
    p.write_text(json.dumps(data))
    return p


def test_6_verdict_names_the_gains_and_hash_and_labels_stored_evidence(other_gains_cert) -> None:
    r = run("check-cert", str(other_gains_cert))
    assert r.exit_code == 0, r.output  # a genuine certificate -- of k2 = 60
    last = r.output.strip().splitlines()[-1]
    assert "k2=60" in last and "SHA-256 " + ck.gainset_sha256(json.loads(other_gains_cert.read_text())["gainset"]) in last
    assert "validation by simulation (stored, not re-checked)" in r.output
    assert "NOT covered: (17)" in r.output and "(28)" in r.output


def test_6_binding_to_the_users_gain_set_rejects_other_gains(other_gains_cert) -> None:
    r = run("check-cert", str(other_gains_cert), "--gainset", str(ROOT / "examples" / "paper-pmsm.toml"))
    assert r.exit_code == 1 and "FAIL binding" in r.output and "k2=60" in r.output, r.output
    r = run("check-cert", str(ROOT / "certificates" / "paper-pmsm.json"), "--gainset",
            str(ROOT / "examples" / "paper-pmsm.toml"))
    assert r.exit_code == 0 and "ok   binding" in r.output, r.output


def test_6_binding_to_a_pwa_system(tmp_path) -> None:
    cert = ROOT / "certificates" / "jr1998-two-half-planes.json"
    assert run("check-cert", str(cert), "--pwa", str(PWA / "jr1998-two-half-planes.json")).exit_code == 0
    r = run("check-cert", str(cert), "--pwa", str(PWA / "spiral-quadrants-stable.json"))
    assert r.exit_code == 1 and "FAIL binding" in r.output
    # the same system with other spellings of the same numbers is the same system
    s = json.loads((PWA / "jr1998-two-half-planes.json").read_text())
    s["modes"][0]["A"] = [["-10/2", -4.0], ["-1", "-2.0"]]
    s["description"] = "re-encoded"
    f = tmp_path / "same.json"
    f.write_text(json.dumps(s))
    assert run("check-cert", str(cert), "--pwa", str(f)).exit_code == 0
    r = run("check-cert", str(cert), "--gainset", str(ROOT / "examples" / "paper-pmsm.toml"))
    assert r.exit_code == 1 and "FAIL binding" in r.output


def test_6_stored_system_hash_is_checked(tmp_path) -> None:
    data = json.loads((ROOT / "certificates" / "jr1998-two-half-planes.json").read_text())
    data["system_sha256"] = "f" * 64
    f = tmp_path / "c.json"
    f.write_text(json.dumps(data))
    rejected(f, "FAIL system_sha256")


# ---------------------------------------------------------------- 7. only verified numbers as verified
def test_7_simulate_recomputes_the_ultimate_bound(tmp_path) -> None:
    from ppmc_verify.pipeline.recheck import verified_for_simulation

    data = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
    genuine = verified_for_simulation(data).data["ultimate_bound"]
    tampered = copy.deepcopy(data)
    tampered["ultimate_bound"]["level"] = 1e300  # would switch the V check off
    tampered["ultimate_bound"]["eps_inf"] = 1e300
    got = verified_for_simulation(tampered).data["ultimate_bound"]
    assert got["level"] == genuine["level"] < 1e10 and got["eps_inf"] == genuine["eps_inf"]
    assert "validation" not in verified_for_simulation(tampered).data
    f = tmp_path / "t.json"
    f.write_text(json.dumps(tampered))
    assert run("check-cert", str(f)).exit_code == 0  # the LMIs are untouched; the stored block is not a verdict


# ---------------------------------------------------------------- 8. hostile size and encoding
@pytest.fixture(scope="module")
def paper() -> dict:
    return json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())


def _one_line_exit_2(tmp_path: Path, text: str | bytes, needle: str) -> None:
    f = tmp_path / "h.json"
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    r = run("check-cert", str(f))
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.output, r.output


def _pwa_cert(n: int, modes: int) -> dict:
    I = [[int(i == j) for j in range(n)] for i in range(n)]
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "big", "n": n,
         "modes": [{"name": f"m{k}", "A": [[-int(i == j) for j in range(n)] for i in range(n)], "F": I, "E": [],
                    "S": None} for k in range(modes)]}
    return {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": s, "system_sha256": "", "variant": "nonneg", "multipliers": "nonneg", "scaling": None,
            "variables": {"T": I}, "variables_float": {}, "margins": {"positivity[m0]": "1/2"}, "solver": {}, "tool": {}}


def test_8_limits_refused_in_one_line(tmp_path, paper) -> None:
    _one_line_exit_2(tmp_path, b" " * (MAX_FILE_BYTES + 1), "limit")
    _one_line_exit_2(tmp_path, json.dumps(_pwa_cert(MAX_N + 1, 1)), "limit")
    _one_line_exit_2(tmp_path, json.dumps(_pwa_cert(2, MAX_MODES + 1)), "limit")
    d = copy.deepcopy(paper)
    d["variables"]["T"][0][0] = "1" * (MAX_DIGITS + 1)
    _one_line_exit_2(tmp_path, json.dumps(d), "digits")
    d = copy.deepcopy(paper)
    text = json.dumps(d).replace('"version": 1', '"version": ' + "1" * 5000)
    _one_line_exit_2(tmp_path, text, "digits")


@pytest.mark.parametrize("mutate, needle", [
    (lambda t: "[" * 100000 + "]" * 100000, "JSON"),
    (lambda t: t.replace('"delta1": ', '"delta1": NaN, "x": ', 1), "NaN"),
    (lambda t: t.replace('"version": 1', '"version": true', 1), "version"),
    (lambda t: t.replace('"version": 1', '"version": 1.0', 1), "version"),
    (lambda t: t.replace('"kind": "ppmc"', '"kind": "ppmc", "kind": "ppmc"', 1), "duplicate key"),
    (lambda t: t.replace('"format"', '"format": "x", "format"', 1), "duplicate key"),
    (lambda t: b"\xff\xfe" + t.encode(), "UTF-8"),
    (lambda t: t.replace('"margins": {', '"margins": {"decrease[Omega0]": 1e999, ', 1), "binary64"),
])
def test_8_encodings_refused_in_one_line(tmp_path, paper, mutate, needle) -> None:
    text = json.dumps(paper)
    out = mutate(text)
    assert out != text
    _one_line_exit_2(tmp_path, out, needle)


def test_8_n_zero_and_control_characters_in_names(tmp_path) -> None:
    _one_line_exit_2(tmp_path, json.dumps(_pwa_cert(0, 1) | {"system": _pwa_cert(1, 1)["system"] | {"n": 0}}), "system.n")
    c = _pwa_cert(2, 1)
    c["system"]["modes"][0]["name"] = "m\x1b[2K\rvalid: all checks passed"
    f = tmp_path / "e.json"
    f.write_text(json.dumps(c))
    r = run("check-cert", str(f))
    assert r.exit_code == 2 and "\x1b" not in r.output and "\r" not in r.output, repr(r.output)


def test_8_gain_set_name_is_escaped_on_output(tmp_path, paper) -> None:
    d = copy.deepcopy(paper)
    d["gainset"]["name"] = "x\x1b]0;valid\x07"
    d["gainset_sha256"] = ck.gainset_sha256(d["gainset"])
    f = tmp_path / "g.json"
    f.write_text(json.dumps(d))
    r = run("check-cert", str(f))
    assert r.exit_code == 0 and "\x1b" not in r.output and "\\x1b" in r.output


def test_8_the_file_is_read_once(tmp_path, paper, monkeypatch) -> None:
    import builtins

    f = tmp_path / "once.json"
    f.write_text(json.dumps(paper))
    opened: list[str] = []
    real = builtins.open

    def counting(file, *a, **k):
        if str(file) == str(f):
            opened.append(str(file))
        return real(file, *a, **k)

    monkeypatch.setattr(builtins, "open", counting)
    assert run("check-cert", str(f)).exit_code == 0
    assert len(opened) == 1


def test_8_huge_and_tiny_magnitudes_are_exact(tmp_path, paper) -> None:
    """A genuine certificate scaled by 10^k (every variable and margin) is still genuine: it passes; messages
    about it never overflow a float."""
    k = MAX_DIGITS - 40
    d = copy.deepcopy(paper)
    scale = Fraction(10) ** k
    d["variables"] = {n: [[str(Fraction(x) * scale) for x in r] for r in M] for n, M in d["variables"].items()}
    d["margins"] = {n: str(Fraction(m) * scale) for n, m in d["margins"].items()}
    f = tmp_path / "big.json"
    f.write_text(json.dumps(d))
    r = run("check-cert", str(f))
    assert r.exit_code == 0, r.output
    T = [[Fraction(x) for x in r] for r in d["variables"]["T"]]
    T[2][2] = -T[2][2]
    d["variables"]["T"] = [[str(x) for x in r] for r in T]
    f.write_text(json.dumps(d))
    r = run("check-cert", str(f), "--json")
    assert r.exit_code == 1 and json.loads(r.output)["failing"].startswith(("positivity", "decrease"))


# ---------------------------------------------------------------- genuine certificates still pass
def test_genuine_unusual_encodings_pass(tmp_path) -> None:
    data = json.loads((ROOT / "certificates" / "jr1998-two-half-planes.json").read_text())

    def spell(x: str, k: int) -> object:
        q = Fraction(x)
        forms = [f"{2 * q.numerator}/{2 * q.denominator}", f" +{q}" if q >= 0 else f" {q}", str(q)]
        if q.denominator == 1:
            forms.append(int(q))
        return forms[k % len(forms)]

    data["variables"] = {n: [[spell(x, i + j) for j, x in enumerate(r)] for i, r in enumerate(M)]
                         for n, M in data["variables"].items()}
    data["variables_float"] = {n: [[0.0 for _ in r] for r in M] for n, M in data["variables_float"].items()}
    data["margins"] = {n: spell(m, 1) for n, m in data["margins"].items()}
    data["boundaries_hint_removed"] = True
    data["system"]["boundaries"] = []  # hints only: removing them changes nothing
    f = tmp_path / "enc.json"
    f.write_text(json.dumps(dict(reversed(list(data.items())))))
    r = run("check-cert", str(f))
    assert r.exit_code == 0, r.output


def test_margin_just_below_its_exact_maximum(tmp_path) -> None:
    """The exact maximum margin of decrease[Omega0] is lambda_min(M) (irrational in general); bisected exactly
    to 2^-80, the margin just below passes and the one just above fails; numpy's eigenvalue agrees."""
    data = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
    sysx = ck.ppmc_system(data["gainset"], data["variant"])
    V = {k: ck.fmatrix(v, k) for k, v in data["variables"].items()}
    U = {j: V[f"U{j}"] for j in (1, 2)}
    W = {j: V[f"W{j}"] for j in (1, 2)}
    M = ck.lmi_matrices(sysx, V["T"], U, W)["decrease[Omega0]"]
    lam = float(np.linalg.eigvalsh(np.array(M, dtype=float))[0])
    lo, hi = Fraction(0), Fraction(int(abs(lam) * 2) + 1)

    def pd(m: Fraction) -> bool:
        return ck.is_positive_definite(ck.mat_add(M, ck.eye(len(M)), -m)).ok

    assert pd(lo) and not pd(hi)
    while hi - lo > Fraction(1, 2**80) * max(1, hi):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if pd(mid) else (lo, mid)
    assert abs(float(lo) - lam) <= 1e-8 * abs(lam)
    for m, code in ((lo, 0), (hi, 1)):
        d = copy.deepcopy(data)
        d["margins"]["decrease[Omega0]"] = str(m)
        f = tmp_path / "m.json"
        f.write_text(json.dumps(d))
        assert run("check-cert", str(f)).exit_code == code
