"""MATLAB/Octave export of a certificate (``ppmc-verify certify --mat``) and the check script.

The .mat file holds every matrix of the LMIs (29) under the paper's names, in the
original coordinates and in the solver's exactly scaled coordinates (struct
``scaled``), with the gain set, the exact margins and a ``readme`` naming each LMI.
The shipped script ``ppmc_check_cert.m`` (:func:`check_script_path`) re-checks the
scaled LMIs with ``chol``.  Why both: in the original coordinates the paper's gains
put 1e5 next to 1 and the LMI matrices are positive definite only by ~1e-12 against
entries ~0.4 -- below what a double-precision ``eig`` or ``chol`` can decide.  The
scaling is a congruence by powers of two and a positive time factor, so each scaled
LMI matrix is positive definite exactly when the original one is, and there the
margins (~1e-2) are far above round-off.  The exact check remains
``ppmc-verify check-cert FILE.json``.

Scaled quantities (``scaling`` block of the certificate; D = diag(state),
R = diag(F_rows), Q_j = diag(E_rows[j]), tau = time_scale):
A~_j = D^-1 A_j D / tau, F~_j = R F_j D, E~_j = Q_j E_j D, S~_j = D^-1 S_j C_j (C_j a
power-of-two column normalisation), T~ = R^-1 T R^-1, W~_j = Q_j^-1 W_j Q_j^-1,
U~_j = Q_j^-1 U_j Q_j^-1 / tau, P~_j = F~_j^T T~ F~_j.  Then
S~^T (P~ - E~^T W~ E~) S~ = C^T S^T (P - E^T W E) S C and
-S~^T (A~^T P~ + P~ A~ + E~^T U~ E~) S~ = C^T (-S^T (A^T P + P A + E^T U E) S) C / tau.
"""

from __future__ import annotations

import io
import math
from fractions import Fraction
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.certificate.document import Certificate, share_readable
from ppmc_verify.checker.exact import eye, mat_add, mat_mul, mat_t
from ppmc_verify.fileio import atomic_write

__all__ = ["write_mat", "mat_contents", "check_script_path", "SCRIPT_NAME"]

SCRIPT_NAME = "ppmc_check_cert.m"

Matrix = list[list[Fraction]]


def check_script_path() -> Path:
    """Where the installed package keeps ``ppmc_check_cert.m`` (package data)."""
    return Path(str(resources.files("ppmc_verify") / "data" / SCRIPT_NAME))


def _diag(v: list[Fraction]) -> Matrix:
    n = len(v)
    return [[v[i] if i == j else Fraction(0) for j in range(n)] for i in range(n)]


def _f(M: Matrix | list[Fraction]) -> np.ndarray:
    if M and not isinstance(M[0], list):
        return np.array([[float(x) for x in M]])  # a row vector
    return np.array([[float(x) for x in r] for r in M], dtype=float).reshape(len(M), len(M[0]) if M else 0)


def _pow2_normalise_columns(S: Matrix) -> Matrix:
    """S C with C = diag(2^-k) making each column's largest entry in [0.5, 1) (exact)."""
    out = [list(r) for r in S]
    for c in range(len(S[0])):
        big = max(abs(r[c]) for r in S)
        if big == 0:
            continue
        k = math.floor(math.log2(big)) + 1
        s = Fraction(2) ** (-k)
        for r in out:
            r[c] *= s
    return out


def _scaling(cert: Certificate, n: int, nF: int, rows: list[int]) -> tuple[list[Fraction], list[Fraction], list[list[Fraction]], Fraction]:
    sc = cert.data.get("scaling") or {}
    state = [Fraction(x) for x in sc.get("state", ["1"] * n)]
    F_rows = [Fraction(x) for x in sc.get("F_rows", ["1"] * nF)]
    E_rows = [[Fraction(x) for x in e] for e in sc.get("E_rows", [["1"] * r for r in rows])]
    tau = Fraction(sc.get("time_scale", "1"))
    return state, F_rows, E_rows, tau


def _multiplier_name(cert: Certificate, kind: str, j: int) -> str | None:
    name = f"{kind}{j}"
    return name if name in cert.data["variables"] else None


def mat_contents(cert: Certificate) -> dict[str, Any]:
    """The variables of the .mat file (module docstring), as numpy arrays, strings and dicts."""
    sysx = cert.system()
    var = cert.exact_variables()
    n = sysx.n
    T = var["T"]
    nF = len(T)
    rows = [len(m.E) for m in sysx.modes]
    state, F_rows, E_rows, tau = _scaling(cert, n, nF, rows)
    D, Dinv = _diag(state), _diag([1 / x for x in state])
    R_inv = _diag([1 / x for x in F_rows])
    T_s = mat_mul(mat_mul(R_inv, T), R_inv)
    ppmc = cert.kind == "ppmc"
    out: dict[str, Any] = {}
    scaled: dict[str, Any] = {}
    modes_o, modes_s = [], []
    for j, m in enumerate(sysx.modes):
        S = m.basis
        P = mat_mul(mat_mul(mat_t(m.F), T), m.F)
        F_s = mat_mul(mat_mul(_diag(F_rows), m.F), D)
        A_s = [[x / tau for x in r] for r in mat_mul(mat_mul(Dinv, m.A), D)]
        S_s = _pow2_normalise_columns(mat_mul(Dinv, S))
        P_s = mat_mul(mat_mul(mat_t(F_s), T_s), F_s)
        mo = {"name": m.name, "A": _f(m.A), "F": _f(m.F), "S": _f(S), "P": _f(P)}
        ms = {"name": m.name, "A": _f(A_s), "F": _f(F_s), "S": _f(S_s), "P": _f(P_s)}
        for key in ("E", "U", "W"):
            mo[key] = np.zeros((0, 0))
            ms[key] = np.zeros((0, 0))
        if m.E:
            Q = _diag(E_rows[j])
            Q_inv = _diag([1 / x for x in E_rows[j]])
            E_s = mat_mul(mat_mul(Q, m.E), D)
            mo["E"], ms["E"] = _f(m.E), _f(E_s)
            for kind in ("U", "W"):
                name = _multiplier_name(cert, kind, j)
                if name is None:
                    continue
                X = var[name]
                X_s = mat_mul(mat_mul(Q_inv, X), Q_inv)
                if kind == "U":
                    X_s = [[x / tau for x in r] for r in X_s]
                mo[kind], ms[kind] = _f(X), _f(X_s)
                out[name], scaled[name] = _f(X), _f(X_s)
        modes_o.append(mo)
        modes_s.append(ms)
        # the paper's names: F_j, S_j, P_j per mode
        out[f"F{j}"], out[f"S{j}"], out[f"P{j}"] = mo["F"], mo["S"], mo["P"]
        scaled[f"F{j}"], scaled[f"S{j}"], scaled[f"P{j}"] = ms["F"], ms["S"], ms["P"]
        if not ppmc:  # a PWA system's own mode names: A{j}, E{j} (no paper names to clash with)
            out[f"A{j}"], scaled[f"A{j}"] = mo["A"], ms["A"]
            if m.E:
                out[f"E{j}"], scaled[f"E{j}"] = mo["E"], ms["E"]
    out["T"], scaled["T"] = _f(T), _f(T_s)
    if ppmc:
        from ppmc_verify.checker.system import ppmc_matrices

        pm = ppmc_matrices(cert.data["gainset"])
        # (26): A, G; (25): E1, E2 (vectors); (27): Abar, Gbar; Theorem 2: Ebar1, Ebar2
        out["A"], out["G"] = _f(pm["A"]), _f(pm["G"])
        out["E1"], out["E2"] = _f(pm["E1"]).T, _f(pm["E2"]).T
        out["Abar"], out["Gbar"] = modes_o[0]["A"], modes_o[1]["A"]
        out["Ebar1"], out["Ebar2"] = modes_o[1]["E"], modes_o[2]["E"]
        scaled["Abar"], scaled["Gbar"] = modes_s[0]["A"], modes_s[1]["A"]
        scaled["Ebar1"], scaled["Ebar2"] = modes_s[1]["E"], modes_s[2]["E"]
    scaled["time_scale"] = float(tau)
    scaled["state"] = np.array([float(x) for x in state])
    scaled["F_rows"] = np.array([float(x) for x in F_rows])
    scaled["meaning"] = str((cert.data.get("scaling") or {}).get("meaning", "no scaling (identity)"))
    scaled["modes"] = _cell(modes_s)
    out["modes"] = _cell(modes_o)
    out["scaled"] = scaled
    out["margins"] = {_field(k): float(Fraction(v)) for k, v in cert.data["margins"].items()}
    out["margins_exact"] = {_field(k): str(v) for k, v in cert.data["margins"].items()}
    out["normalised_margin"] = float(cert.data.get("normalised_margin") or math.nan)
    out["variant"] = cert.variant
    out["multipliers"] = cert.data.get("multipliers", "")
    out["kind"] = cert.kind
    if cert.data.get("gainset") is not None:
        out["gainset"] = _matlab_value(cert.data["gainset"])
        out["gainset_sha256"] = str(cert.data.get("gainset_sha256") or "")
    out["readme"] = _readme(cert, [m.name for m in sysx.modes], ppmc)
    return out


def _field(key: str) -> str:
    # MATLAB field names: letters, digits, underscores
    return "".join(c if c.isalnum() else "_" for c in key).strip("_")


def _cell(items: list[dict[str, Any]]) -> np.ndarray:
    arr = np.empty((1, len(items)), dtype=object)
    for k, it in enumerate(items):
        arr[0, k] = it
    return arr


def _matlab_value(v: Any) -> Any:
    if isinstance(v, dict):
        return {_field(str(k)): _matlab_value(x) for k, x in v.items()}
    if v is None:
        return np.zeros((0, 0))
    if isinstance(v, bool):
        return np.array(v)
    if isinstance(v, (list, tuple)):
        return np.array([_matlab_value(x) for x in v], dtype=object if any(isinstance(x, (dict, str)) for x in v) else float)
    return v


def _readme(cert: Certificate, mode_names: list[str], ppmc: bool) -> str:
    names = ("A, G: (26); E1, E2: the vectors of (25); Abar = A_bar (mode Omega0) and Gbar = G_bar (Omega1, Omega2) "
             "of (27); Ebar1, Ebar2: the region matrices of (29b); F0..F2 of Theorem 2 (l^T = [l1 l2, l1 + l2])"
             if ppmc else "A{j}, E{j}: the PWA system's mode matrices and region rows; F{j}: continuity matrices")
    lmis = []
    for j, name in enumerate(mode_names):
        w = f"E{j}' W{j} E{j}" if not ppmc else (f"Ebar{j}' W{j} Ebar{j}" if j else "")
        u = f"E{j}' U{j} E{j}" if not ppmc else (f"Ebar{j}' U{j} Ebar{j}" if j else "")
        a = ("Abar" if j == 0 else "Gbar") if ppmc else f"A{j}"
        lmis.append(f"positivity[{name}]: S{j}' (P{j}" + (f" - {w}" if w else "") + f") S{j} > 0")
        lmis.append(f"decrease[{name}]: -S{j}' ({a}' P{j} + P{j} {a}" + (f" + {u}" if u else "") + f") S{j} > 0")
    return (
        f"ppmc-verify certificate of the LMIs (29) (Johansson & Rantzer), kind {cert.kind}, variant {cert.variant}, "
        f"multipliers {cert.data.get('multipliers')}. "
        f"Variables: T (V = xbar' F_j' T F_j xbar), P{{j}} = F{{j}}' T F{{j}} (P_j of (29)), U{{j}} = M_j (decrease) and "
        f"W{{j}} = N_j (positivity) multipliers, S{{j}} the basis of mode j (xbar = S_j z; identity when unrestricted). "
        f"Matrices: {names}. LMIs: " + "; ".join(lmis) + ". "
        "multipliers 'nonneg': every entry of U{j}, W{j} >= 0; 'pd': U{j}, W{j} positive definite. "
        "Top level: original coordinates (double; the LMIs hold by margins 'margins', exact rationals in "
        "'margins_exact', often far below the round-off of the entries). Struct 'scaled': the same names in the "
        "solver's power-of-two scaled coordinates (scaled.meaning), where each LMI matrix is a positive multiple of a "
        "congruence of the original one, so definiteness is the same and the margins are well above round-off. "
        "'modes' / 'scaled.modes': per mode the struct {name, A, F, E, S, P, U, W} ([] where absent). "
        "Check in MATLAB/Octave: ppmc_check_cert('FILE.mat') (the script ships with ppmc-verify; "
        "python -c \"from ppmc_verify.certificate.matlab import check_script_path; print(check_script_path())\"). "
        "The exact check is 'ppmc-verify check-cert FILE.json' (rational arithmetic)."
    )


def write_mat(cert: Certificate, path: str | Path, *, force: bool = False) -> Path:
    """Write :func:`mat_contents` as a MATLAB v5 .mat file (atomically; ``force`` replaces)."""
    from scipy.io import savemat

    buf = io.BytesIO()
    savemat(buf, mat_contents(cert), do_compression=True, long_field_names=True)
    return share_readable(atomic_write(path, buf.getvalue(), force=force))
