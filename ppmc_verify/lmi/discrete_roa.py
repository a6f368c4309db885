"""The region of attraction of a sampled-data certificate: escape-set level and inner box (issue 23).

For a certificate of :func:`ppmc_verify.lmi.discrete.synthesize_sampled` (V_c fixed, rational), two
S-procedure bounds, in the scaled coordinates zhat = z / R of its box (rows normalised by powers of two,
multipliers mapped back exactly):

* the **escape level** gamma = min of V over the escape set -- the box points whose image leaves the
  box -- one LMI per (cell, coordinate, side) ``P_c - gamma e e^T - G^T U G >= delta I``,
  G = [cell rows; box rows; the face row pulled back through Phitilde_c, shifted by the enclosure];
  empty escape sets are excluded by an LP (Farkas multipliers);
* the **inner box** ``|z_i| <= s sigma_i``, sigma = (p_inf, the velocities and observer states the loop
  reaches from rest in the envelope), the largest s (bisection) with ``gamma e e^T - P_c - G^T U G >= delta I``
  on every cell (or the cell excluded by an LP).

Both are believed only after :func:`ppmc_verify.checker.sampled_roa.check_roa` (exact) accepts the
written ``sampled.roa`` block.  Only Clarabel's ``optimal`` counts.  Not trusted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.lmi.discrete import pow2_row_scale, to_q, qmat_scaled, q_text, SOLVER_OK

LP_EMPTY_TOL = -1e-7


@dataclass(frozen=True, kw_only=True)
class RegionOfAttraction:
    """The checked region of attraction of a sampled certificate (or why there is none)."""

    level: float | None
    inner_box: dict[str, float] | None
    scale: float | None  # s: the inner box is s x (p_inf, the reached states)
    envelope_fraction: float | None  # min(1, s): the fraction of |e| <= p_inf covered, with the states reached there
    shape: dict[str, float]
    check: Any = None
    message: str = ""
    seconds: float = 0.0

    @property
    def success(self) -> bool:
        return self.check is not None and self.check.success

    def to_dict(self) -> dict[str, Any]:
        return {"level": self.level, "inner_box": self.inner_box, "scale": self.scale,
                "envelope_fraction": self.envelope_fraction, "shape": dict(self.shape), "valid": self.success,
                "message": self.message, "seconds": self.seconds}


def _farkas(G: np.ndarray, beta: np.ndarray) -> np.ndarray | None:
    """lambda >= 0, sum = 1, minimising w_n + sum beta_j |w_j| (w = lambda^T G); returned when < LP_EMPTY_TOL."""
    from scipy.optimize import linprog

    a, N = G.shape
    n = N - 1
    c = np.concatenate([G[:, n], beta])
    A_ub = np.vstack([np.hstack([G[:, :n].T, -np.eye(n)]), np.hstack([-G[:, :n].T, -np.eye(n)])])
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * n), A_eq=np.concatenate([np.ones(a), np.zeros(n)])[None, :],
                  b_eq=[1.0], bounds=[(0, None)] * a + [(None, None)] * n, method="highs")
    if res.status != 0 or not res.fun < LP_EMPTY_TOL:
        return None
    return np.clip(res.x[:a], 0, None)


def _rows(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k = np.array([pow2_row_scale(r) for r in E])
    return E * k[:, None], k


def region_of_attraction(cert: dict[str, Any], pwa: Any, shape: dict[str, float], *,
                         steps: int = 12) -> tuple[RegionOfAttraction, dict[str, Any] | None]:
    """The escape level and the largest inner box of shape ``shape`` for ``cert`` (module docstring).

    Returns the result and the certificate with its ``sampled.roa`` block (``None`` if nothing was proved).
    """
    import cvxpy as cp

    from ppmc_verify.checker.dispatch import validate_schema
    from ppmc_verify.checker.sampled_roa import check_roa

    t0 = time.perf_counter()
    blk = cert["sampled"]
    n = len(blk["states"])
    N = n + 1
    R = np.array([float(Fraction(x)) for x in blk["half_widths"]])
    S = np.append(R, 1.0)
    P = [np.array([[float(Fraction(x)) for x in r] for r in cert["variables"][f"P{c}"]]) for c in range(len(pwa.cells))]
    Phit = [np.array([[float(Fraction(x)) for x in r] for r in c["Phibar"]]) for c in blk["cells"]]
    rad = [float(Fraction(c["radius"])) for c in blk["cells"]]
    Eh = [c.E * S[None, :] for c in pwa.cells]
    box = np.vstack([np.hstack([-np.eye(n), np.ones((n, 1))]), np.hstack([np.eye(n), np.ones((n, 1))])])
    eN = np.zeros((N, N))
    eN[n, n] = 1.0

    def fail(msg: str) -> tuple[RegionOfAttraction, None]:
        return RegionOfAttraction(level=None, inner_box=None, scale=None, envelope_fraction=None, shape=shape,
                                  message=msg, seconds=time.perf_counter() - t0), None

    # ---- escape level
    esc_lp: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}
    esc_G: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}
    for c in range(len(P)):
        Ph = np.diag(1.0 / S) @ Phit[c] @ np.diag(S)
        for k in range(n):
            rho = float(np.sum(rad[c] * S / S[k])) * (1 + 1e-9)
            for s in (1, -1):
                g = s * Ph[k].copy()
                g[n] -= 1.0 - rho
                Gs, ks = _rows(np.vstack([Eh[c], box, g]))
                lam = _farkas(Gs, np.ones(n))
                if lam is not None:
                    esc_lp[(c, k, s)] = (lam, ks)
                else:
                    esc_G[(c, k, s)] = (Gs, ks)
    scaleP = max(float(np.max(np.abs(p))) for p in P)
    gam = cp.Variable()
    delta = cp.Variable()
    Ue = {key: cp.Variable((G.shape[0], G.shape[0]), symmetric=True) for key, (G, _) in esc_G.items()}
    cons = [gam >= 0, gam <= 10 * scaleP, delta <= scaleP]
    for key, (G, _) in esc_G.items():
        U = Ue[key]
        M = P[key[0]] - gam * eN - G.T @ U @ G
        cons += [U >= 0, 0.5 * (M + M.T) - delta * np.eye(N) >> 0]
    if not esc_G:
        return fail("every escape set is empty: the box is invariant (not expected; nothing to bound)")
    pa = cp.Problem(cp.Maximize(gam), cons + [delta >= 0])
    try:
        pa.solve(solver="CLARABEL")
    except Exception as exc:  # noqa: BLE001 - a solver failure is reported, never believed
        return fail(f"escape level: solver error ({type(exc).__name__})")
    if str(pa.status) not in SOLVER_OK or gam.value is None or not float(gam.value) > 0:
        return fail(f"escape level: solver status {pa.status!r}, gamma = {gam.value}")
    g_cert = to_q(0.97 * float(gam.value))
    pb = cp.Problem(cp.Maximize(delta), cons + [gam == float(g_cert)])
    pb.solve(solver="CLARABEL")
    if str(pb.status) not in SOLVER_OK or not float(delta.value) > 0:
        return fail(f"escape level: no margin at 0.97 gamma (status {pb.status!r})")
    escape_out = []
    for (c, k, s), (lam, ks) in esc_lp.items():
        escape_out.append({"cell": c, "coord": k, "side": s, "kind": "infeasible",
                           "lambda": [q_text(to_q(v) * Fraction(float(kk))) for v, kk in zip(lam, ks)]})
    for (c, k, s), (_, ks) in esc_G.items():
        U = Ue[(c, k, s)].value
        escape_out.append({"cell": c, "coord": k, "side": s, "kind": "lmi",
                           "U": qmat_scaled(np.clip(0.5 * (U + U.T), 0, None), ks)})
    gam_f = float(g_cert)
    # ---- inner box: bisection on s
    sig = np.array([float(shape[st]) for st in blk["states"]])
    s_hi = float(np.min(R / sig))

    def inner_at(s: float) -> list[dict[str, Any]] | None:
        beta = s * sig / R
        ib = np.vstack([np.hstack([-np.eye(n), beta[:, None]]), np.hstack([np.eye(n), beta[:, None]])])
        out: list[Any] = []
        lmis = []
        for c in range(len(P)):
            Gs, ks = _rows(np.vstack([Eh[c], ib]))
            lam = _farkas(Gs, beta)
            if lam is not None:
                out.append({"kind": "infeasible", "lambda": [q_text(to_q(v) * Fraction(float(kk))) for v, kk in zip(lam, ks)]})
            else:
                out.append(None)
                lmis.append((c, Gs, ks))
        if not lmis:
            return out
        d = cp.Variable()
        Us = {c: cp.Variable((G.shape[0], G.shape[0]), symmetric=True) for c, G, _ in lmis}
        cc = [d <= scaleP]
        for c, G, _ in lmis:
            M = gam_f * eN - P[c] - G.T @ Us[c] @ G
            cc += [Us[c] >= 0, 0.5 * (M + M.T) - d * np.eye(N) >> 0]
        pr = cp.Problem(cp.Maximize(d), cc)
        try:
            pr.solve(solver="CLARABEL")
        except Exception:  # noqa: BLE001
            return None
        if str(pr.status) not in SOLVER_OK or d.value is None or not float(d.value) > 1e-12 * scaleP:
            return None
        for c, _, ks in lmis:
            U = Us[c].value
            out[c] = {"kind": "lmi", "U": qmat_scaled(np.clip(0.5 * (U + U.T), 0, None), ks)}
        return out

    lo, hi = 0.0, s_hi
    best: tuple[float, list[dict[str, Any]]] | None = None
    top = inner_at(hi)
    if top is not None:
        best = (hi, top)
    else:
        for _ in range(steps):
            mid = np.sqrt(lo * hi) if lo > 0 else hi / 8.0
            got = inner_at(mid)
            if got is not None:
                lo, best = mid, (mid, got)
            else:
                hi = mid
            if lo > 0 and hi / lo < 1.02:
                break
    if best is None:
        return fail(f"escape level gamma = {gam_f:.4g}, but no inner box of the shape down to s = {hi:.3g}")
    s_best, cells_out = best
    b = [to_q(s_best * x, 10**9) for x in sig]
    b = [min(x, Fraction(blk['half_widths'][j])) for j, x in enumerate(b)]
    out_cert = dict(cert)
    out_cert["sampled"] = dict(blk, roa={"level": q_text(g_cert), "escape": escape_out,
                                         "inner_box": {"half_widths": [q_text(x) for x in b], "cells": cells_out}})
    vv, mm = validate_schema(out_cert)
    res = check_roa(out_cert, vv, mm)
    ib_d = {st: float(x) for st, x in zip(blk["states"], b)}
    r = RegionOfAttraction(level=gam_f, inner_box=ib_d, scale=s_best, envelope_fraction=min(1.0, s_best), shape=shape,
                           check=res, seconds=time.perf_counter() - t0,
                           message=(f"{{V <= {gam_f:.4g}}} in the box (escape level) contains the box " + ", ".join(
                               f"|{k}| <= {v:.3g}" for k, v in ib_d.items()) + f" = {s_best:.3g} x the envelope box"
                               + ("" if res.success else f"; REJECTED by the exact check: {res.message}")))
    return r, (out_cert if res.success else None)


__all__ = ["region_of_attraction", "RegionOfAttraction"]
