"""Evaluating a certificate's Lyapunov function V (29) and the ultimate bound it implies (untrusted, float)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ppmc_verify.certificate.document import Certificate
from ppmc_verify.errors import InputError
from ppmc_verify.checker import core as ck


# ---------------------------------------------------------------- V and the ultimate bound
def lyapunov_value(cert: Certificate | dict[str, Any], x: Any, sigma1: Any, sigma2: Any) -> tuple[np.ndarray, np.ndarray]:
    """V of (36) along a PPMC trajectory: mode by region, V = |F_j xbar_j|_T^2.

    Parameters
    ----------
    cert : a PPMC certificate.
    x : (N, 2) error states [rad, rad/s].
    sigma1, sigma2 : (N,) sigma_i(t) of (25) [rad/s^2].

    Returns
    -------
    V : (N,) values; mode : (N,) int, 1 where E_1^T x + sigma_1 < 0, 2 where E_2^T x + sigma_2 < 0, else 0.
    """
    c = cert if isinstance(cert, Certificate) else Certificate(cert)
    if c.kind != "ppmc":
        raise InputError("lyapunov_value needs a PPMC certificate (kind 'ppmc')")
    sysx = c.system()
    T = np.array([[float(v) for v in r] for r in c.exact_variables()["T"]])
    m = ck.ppmc_matrices(c.data["gainset"])
    E1 = np.array([float(v) for v in m["E1"]])
    E2 = np.array([float(v) for v in m["E2"]])
    X = np.atleast_2d(np.asarray(x, dtype=float))
    s1 = np.broadcast_to(np.asarray(sigma1, dtype=float), X.shape[:1])
    s2 = np.broadcast_to(np.asarray(sigma2, dtype=float), X.shape[:1])
    mode = np.where(X @ E1 + s1 < 0, 1, np.where(X @ E2 + s2 < 0, 2, 0))
    third = np.where(mode == 1, -s1, np.where(mode == 2, s2, 0.0))
    xbar = np.column_stack([X, third])
    V = np.empty(len(X))
    for j, md in enumerate(sysx.modes):
        F = np.array([[float(v) for v in r] for r in md.F])
        sel = mode == j
        fx = xbar[sel] @ F.T
        V[sel] = np.einsum("ij,jk,ik->i", fx, T, fx)
    return V, mode


def _trs_max(H: np.ndarray, g: np.ndarray, const: float) -> float:
    """max u^T H u + 2 g^T u + const over |u| <= 1 (trust-region subproblem via the secular equation)."""
    lam, vec = np.linalg.eigh(H)
    gt = vec.T @ g
    lmax = float(lam[-1])
    best = -math.inf
    if lmax < 0:  # concave: the stationary point may be interior
        u = -gt / lam
        if float(u @ u) <= 1.0:
            best = const + float(u @ (lam * u) + 2 * gt @ u)
    top = lam >= lmax - 1e-12 * max(1.0, abs(lmax))
    if np.all(np.abs(gt[top]) <= 1e-13 * max(1e-300, float(np.linalg.norm(g)))):  # hard case
        u = np.where(top, 0.0, gt / np.where(top, 1.0, lmax - lam))
        nu2 = float(u @ u)
        if nu2 <= 1.0:
            k = int(np.argmax(top))
            u[k] = math.sqrt(1.0 - nu2)
            return max(best, const + float(u @ (lam * u) + 2 * gt @ u))

    def norm_u(mu: float) -> float:
        return float(np.linalg.norm(gt / (mu - lam)))

    lo, hi = lmax, lmax + float(np.linalg.norm(g)) + 1e-300
    while norm_u(hi) > 1.0:
        hi = lmax + 2 * (hi - lmax)
    for _ in range(300):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if norm_u(mid) > 1.0 else (lo, mid)
    u = gt / (hi - lam)
    return max(best, const + float(u @ (lam * u) + 2 * gt @ u))


def mode_blocks(cert: Certificate) -> list[dict[str, Any]]:
    """Per mode j of (27) (floats from the exact variables): name, ``E`` (the mode has a constraint row),
    the basis S_j, P_j = F_j^T T F_j, Pz = S_j^T P_j S_j and the decrease / positivity matrices Q_j, Ppos_j of
    the LMIs (29) as the certificate's variables make them."""
    sysx = cert.system()
    V = cert.exact_variables()
    U = {j: V[f"U{j}"] for j, m in enumerate(sysx.modes) if m.E and f"U{j}" in V}
    W = {j: V[f"W{j}"] for j, m in enumerate(sysx.modes) if m.E and f"W{j}" in V}
    blocks = ck.lmi_matrices(sysx, V["T"], U, W)
    T = np.array([[float(x) for x in r] for r in V["T"]])

    def fl(m: Any) -> np.ndarray:
        return np.array([[float(x) for x in r] for r in m])

    out = []
    for md in sysx.modes:
        S, F = fl(md.basis), fl(md.F)
        P = F.T @ T @ F
        out.append({"name": md.name, "E": bool(md.E), "S": S, "P": P, "Pz": S.T @ P @ S,
                    "Q": fl(blocks[f"decrease[{md.name}]"]), "Ppos": fl(blocks[f"positivity[{md.name}]"])})
    return out


def growth_level(Q: np.ndarray, Pz: np.ndarray, v: np.ndarray, scale: float = 1.0) -> float:
    """max z^T Pz z over {z : z^T Q z <= 2 scale |v^T z|} (the set where dV/dt <= -z^T Q z + 2 scale |v^T z| may
    be >= 0; two ellipsoids through the origin): a trust-region problem, Q positive definite (Cholesky raises
    otherwise)."""
    Lc = np.linalg.cholesky(Q)
    c = scale * np.linalg.solve(Q, v)
    rho = scale * float(v @ c)
    K = math.sqrt(max(rho, 0.0)) * np.linalg.inv(Lc).T
    return _trs_max(K.T @ Pz @ K, K.T @ Pz @ c, float(c @ Pz @ c))


def ultimate_bound(cert: Certificate, eps_inf: float, *, input_index: int = 1, e_index: int = 0) -> dict[str, Any]:
    """The ultimate bound on |e| = |x1| implied by the certificate for |e_d| <= eps_inf (sigma_i' -> 0).

    In mode j (xbar = S_j z), with Q_j the certified decrease matrix and Ppos_j the positivity
    matrix, on the region dV/dt <= -z^T Q_j z + 2 eps |b_j^T z|, b_j = S_j^T P_j e_2.  The set
    N_j where dV/dt may be >= 0 is the union of two ellipsoids; c* = max_j max_{N_j} V is the
    smallest level with N = U_j N_j inside {V <= c*} (a sublevel set is invariant, a ball is
    not).  Then |x1| <= max_j sqrt(c* s_j^T Ppos_j^-1 s_j), s_j^T z = x1, since V >= z^T Ppos_j z
    on the region.  The Appendix's own bound: the balls of radius 2 lambda_max(P_j) eps / eta_j
    with eta_j = lambda_min(Q_j), (38)-(39).
    """
    eps = float(eps_inf)
    per_mode = []
    levels = []
    for mb in mode_blocks(cert):
        Q, Pz = mb["Q"], mb["Pz"]
        level = growth_level(Q, Pz, mb["S"].T @ mb["P"][:, input_index], eps)
        eta = float(np.linalg.eigvalsh(Q)[0])
        lam_max = float(np.linalg.eigvalsh(Pz)[-1])
        levels.append(level)
        per_mode.append({"mode": mb["name"], "level": level, "eta": eta, "lambda_max_P": lam_max,
                         "appendix_radius": 2 * lam_max * eps / eta, "_S": mb["S"], "_Ppos": mb["Ppos"]})
    cstar = max(levels) * (1 + 1e-6)  # the trust-region maximum is computed to ~1e-9 relative: round up
    e_bounds = []
    for pm in per_mode:
        s = pm.pop("_S")[e_index]
        Ppos = pm.pop("_Ppos")
        pm["e_bound"] = math.sqrt(cstar * float(s @ np.linalg.solve(Ppos, s))) if np.any(s) else 0.0
        e_bounds.append(pm["e_bound"])
    return {
        "eps_inf": eps,
        "level": cstar,
        "e_bound_rad": max(e_bounds),
        "appendix_e_bound_rad": per_mode[0]["appendix_radius"],
        "appendix_radius_by_mode": {pm["mode"]: pm["appendix_radius"] for pm in per_mode},
        "by_mode": per_mode,
        "method": "smallest sublevel set {V <= level} containing every point where dV/dt may be >= 0 "
        "under |e_d| <= eps_inf (sigma_i' -> 0), |e| bound from V >= z^T Ppos_j z on each region; "
        "the Appendix's bound is the ball ||xbar|| <= 2 lambda_max(P_0) eps / eta_0 of (39) "
        "(not itself invariant).",
        "units": "level: V [as T]; bounds: rad",
    }
