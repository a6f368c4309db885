"""The .mat export and the MATLAB/Octave check script ppmc_check_cert.m.

Python side: every matrix under the paper's names, P_j = F_j^T T F_j, the scaled
coordinates re-derived here from the certificate's scaling block.  Octave side (GNU
Octave, skipped only when it is not installed): the shipped script accepts the
committed certificates and rejects a tampered one.
"""

from __future__ import annotations

import copy
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat

from ppmc_verify.certificate.format import Certificate, load_certificate
from ppmc_verify.certificate.matlab import check_script_path, write_mat

ROOT = Path(__file__).resolve().parents[1]
OCTAVE = shutil.which("octave-cli") or shutil.which("octave")
PAPER = ROOT / "certificates" / "paper-pmsm.json"
PWA = ROOT / "certificates" / "jr1998-two-half-planes.json"


def _mat(cert: Certificate, path: Path) -> dict:
    write_mat(cert, path)
    return loadmat(path, squeeze_me=False, struct_as_record=False)


def test_mat_has_the_papers_names_and_consistent_matrices(tmp_path: Path) -> None:
    cert = load_certificate(PAPER)
    d = _mat(cert, tmp_path / "c.mat")
    for name in ("Abar", "Gbar", "Ebar1", "Ebar2", "F0", "F1", "F2", "S0", "S1", "S2", "P0", "P1", "P2", "T",
                 "U1", "U2", "W1", "W2", "A", "G", "E1", "E2", "readme", "gainset", "margins", "scaled"):
        assert name in d, name
    assert "A1" not in d and "E0" not in d  # no generic names that clash with the paper's
    k1, k2 = (cert.data["gainset"]["controller"][k] for k in ("k1", "k2"))
    l1, l2 = (cert.data["gainset"]["controller"][k] for k in ("l1", "l2"))
    # independent of the exporter: the paper's matrices from the gains
    np.testing.assert_array_equal(d["Abar"], [[0, 1, 0], [-k1, -k2, 0], [0, 0, 0]])
    np.testing.assert_array_equal(d["Gbar"], [[0, 1, 0], [-l1 * l2, -(l1 + l2), 1], [0, 0, 0]])
    np.testing.assert_array_equal(d["E1"].ravel(), [l1 * l2 - k1, l1 + l2 - k2])
    T = np.array(cert.data["variables_float"]["T"])
    np.testing.assert_allclose(d["T"], T, rtol=1e-15)
    for j in range(3):
        F = d[f"F{j}"]
        np.testing.assert_allclose(d[f"P{j}"], F.T @ T @ F, rtol=1e-12, atol=1e-12 * np.abs(F.T @ T @ F).max())
    readme = str(d["readme"][0])
    for lmi in cert.data["margins"]:
        assert lmi in readme
    assert "check-cert" in readme and "scaled" in readme
    assert d["gainset"][0, 0].controller[0, 0].k1[0, 0] == k1


def test_scaled_coordinates_follow_the_scaling_block(tmp_path: Path) -> None:
    cert = load_certificate(PAPER)
    d = _mat(cert, tmp_path / "c.mat")
    sc = cert.data["scaling"]
    D = np.diag([float(Fraction(x)) for x in sc["state"]])
    R = np.diag([float(Fraction(x)) for x in sc["F_rows"]])
    tau = float(Fraction(sc["time_scale"]))
    s = d["scaled"][0, 0]
    np.testing.assert_allclose(s.Abar, np.linalg.inv(D) @ d["Abar"] @ D / tau, rtol=1e-14)
    np.testing.assert_allclose(s.F1, R @ d["F1"] @ D, rtol=1e-14)
    np.testing.assert_allclose(s.P1, D @ d["P1"] @ D, rtol=1e-12)
    # the scaled LMI matrices are congruent to the original ones (same definiteness), far better conditioned
    m_o, m_s = d["modes"][0, 1][0, 0], s.modes[0, 1][0, 0]
    dec_o = -(m_o.A.T @ m_o.P + m_o.P @ m_o.A + m_o.E.T @ m_o.U @ m_o.E)
    dec_s = -(m_s.A.T @ m_s.P + m_s.P @ m_s.A + m_s.E.T @ m_s.U @ m_s.E)
    np.testing.assert_allclose(dec_s, D @ dec_o @ D / tau, rtol=1e-9, atol=1e-12 * np.abs(dec_s).max())
    ev_o = np.linalg.eigvalsh(dec_o)
    ev_s = np.linalg.eigvalsh(dec_s)
    assert ev_s.min() / ev_s.max() > 1e3 * (ev_o.min() / ev_o.max())


def test_script_ships_with_the_package() -> None:
    path = check_script_path()
    assert path.is_file() and path.read_text().startswith("function ok = ppmc_check_cert(")
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '"data/*.m"' in pyproject  # package data: installed with the wheel


def _octave(mat: Path, cwd: Path) -> subprocess.CompletedProcess:
    shutil.copy(check_script_path(), cwd / "ppmc_check_cert.m")
    return subprocess.run([OCTAVE, "--no-gui", "--no-window-system", "--quiet", "--eval",
                           f"exit(~ppmc_check_cert('{mat.name}'))"], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(OCTAVE is None, reason="GNU Octave is not installed (Debian package 'octave')")
@pytest.mark.parametrize("cert_file", [PAPER, PWA], ids=["paper-pmsm", "jr1998"])
def test_octave_accepts_the_certificate(tmp_path: Path, cert_file: Path) -> None:
    write_mat(load_certificate(cert_file), tmp_path / "c.mat")
    proc = _octave(tmp_path / "c.mat", tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "all LMIs hold in the scaled coordinates" in proc.stdout and "FAIL" not in proc.stdout
    assert "check-cert" in proc.stdout


@pytest.mark.skipif(OCTAVE is None, reason="GNU Octave is not installed (Debian package 'octave')")
@pytest.mark.parametrize("tamper", ["negate-T", "scale-W1"])
def test_octave_rejects_a_tampered_certificate(tmp_path: Path, tamper: str) -> None:
    cert = load_certificate(PAPER)
    data = copy.deepcopy(cert.data)
    if tamper == "negate-T":
        data["variables"]["T"] = [[str(-Fraction(x)) for x in r] for r in data["variables"]["T"]]
    else:  # a multiplier far too large: positivity P - E' W E > 0 fails in Omega1
        data["variables"]["W1"] = [[str(Fraction(x) * 10**6) for x in r] for r in data["variables"]["W1"]]
    bad = Certificate(data)
    assert not bad.check().success  # the exact checker agrees that it is invalid
    write_mat(bad, tmp_path / "bad.mat")
    proc = _octave(tmp_path / "bad.mat", tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "FAIL" in proc.stdout
