"""Synthesis of the robust invariant ellipsoid of the asymptotic sampled loop (issue 22; the producer).

The map, the cell rows and the intersample functionals are the trusted checker's
(:func:`ppmc_verify.checker.performance_cert.performance_map`, re-derived from the gain set); here they are
read as floats (interval midpoints), the S-procedure LMIs of that module's docstring are solved with cvxpy +
Clarabel for a grid of lambda (only ``optimal`` is believed), P and the multipliers are rounded to rationals and
the certificate is believed only after the exact check (:mod:`ppmc_verify.certificate.performance` writes it).

Objective: minimise trace(P) in the scaled coordinates zhat = zeta / R (the largest set the inclusions (ii),
(iii) allow), with relative margins so that the rounded numbers pass the strict exact tests.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.checker.performance_cert import performance_map

LAMBDAS = (0.99, 0.995, 0.98, 0.998, 0.97, 0.95, 0.999)


@dataclass(frozen=True, kw_only=True)
class InvariantSolution:
    """A candidate (rational) or the reason none was found."""

    ok: bool
    message: str
    T0: Fraction
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    R: tuple[Fraction, ...] = ()
    P: tuple[tuple[Fraction, ...], ...] = ()
    multipliers: dict[str, Any] | None = None
    lam: float | None = None
    solver_status: str = ""
    seconds: float = 0.0
    e_extent: float | None = None  # max over E of |e| at the samples [rad]


def _floats(form: list[Any]) -> np.ndarray:
    return np.array([float((x.lo + x.hi) / 2) for x in form])


def _scaling(C: np.ndarray, m: int, bounds: np.ndarray, ia: int, d0: float, d1: float, h: float) -> np.ndarray:
    """Half-widths R from a simulation of the linear map: ramps of a to +-delta0 with extreme reference terms."""
    Z = np.zeros(m)
    mx = np.zeros(m)
    rng = np.random.default_rng(0)
    n = int(min(20000, 4 * d0 / (d1 * h) + 200))
    p = C.shape[1] - m
    for k in range(n):
        w = rng.choice([-1.0, 1.0], size=p) * bounds
        w[0] = d1 if Z[ia] < d0 - d1 * h else 0.0  # the input s first
        Z = C[:, :m] @ Z + C[:, m:] @ w
        mx = np.maximum(mx, np.abs(Z))
    R = np.maximum(mx * 3.0, 1e-9)
    R[ia] = d0
    return R


def synthesise(gainset: dict[str, Any], opts: dict[str, Any], *, T0: Fraction) -> InvariantSolution:
    """The ellipsoid and multipliers for the gain set (normalised dict) and options (``SampledOptions.to_dict()``)."""
    import cvxpy as cp

    t0 = time.perf_counter()
    pm = performance_map(gainset, opts, T0)
    m, p = len(pm.states), len(pm.inputs)
    C = np.array([_floats(f) for f in pm.succ])  # m x (m + p)
    W = np.array([float(pm.bounds[k]) for k in pm.inputs])
    ia = pm.states.index("a")
    d0, h = float(pm.consts["delta0"]), float(pm.h)
    R = _scaling(C, m, W, ia, d0, float(pm.consts["delta1"]), h)
    Rq = [Fraction(float(f"{r:.3g}")) for r in R]
    R = np.array([float(r) for r in Rq])
    S = np.concatenate([R, W])
    Ch = C * S[None, :] / R[:, None]
    q = m + p
    v = np.zeros(q)
    v[ia] = 1.0
    if "s" in pm.inputs:
        v[m + pm.inputs.index("s")] = h * W[pm.inputs.index("s")] / R[ia]
    da = d0 / R[ia]

    def scaled(form: np.ndarray) -> tuple[np.ndarray, float]:
        return form[:m] * R, float(np.sum(np.abs(form[m:]) * W))

    incl = []  # (c, r): max_E c^T zhat < r
    for row, sig in pm.s_rows:
        c, _ = scaled(np.array([float(x) for x in row]))
        incl.append((c, float(sig)))
    c, wp = scaled(_floats(pm.u0))
    incl.append((c, float(pm.consts["i_max"]) - wp))
    for form, rem in pm.vertices:
        c, wp = scaled(_floats(form))
        incl.append((c, float(pm.consts["p_min"]) - wp - float(rem)))
    if any(r <= 0 for _, r in incl):
        return InvariantSolution(ok=False, message="an inclusion has no room: the input terms alone exceed it", T0=T0,
                                 seconds=time.perf_counter() - t0)
    best = None
    last = ""
    for lam in LAMBDAS:
        P = cp.Variable((m, m), symmetric=True)
        mu = cp.Variable(p, nonneg=True)
        nu = cp.Variable(nonneg=True)
        ka = cp.Variable(nonneg=True)
        top = lam * P + nu * np.outer(np.eye(m)[ia], np.eye(m)[ia])
        Mexp = cp.bmat([[top, np.zeros((m, p))], [np.zeros((p, m)), cp.diag(mu)]]) + ka * np.outer(v, v) \
            - Ch.T @ P @ Ch
        eps = 1e-7
        cons = [(Mexp + Mexp.T) / 2 >> eps * np.eye(q), 1 - lam - cp.sum(mu) - (nu + ka) * da * da >= 1e-6]
        for c, r in incl:
            rr = (0.995 * r) ** 2
            cons.append(cp.bmat([[P, c.reshape(-1, 1)], [c.reshape(1, -1), np.array([[rr]])]]) >> 0)
        prob = cp.Problem(cp.Minimize(cp.trace(P)), cons)
        try:
            with warnings.catch_warnings():  # "may be inaccurate" is a status, checked below
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as exc:  # a failed solve is no candidate
            last = f"lambda = {lam}: solver error {exc}"
            continue
        if prob.status != "optimal":  # optimal_inaccurate is a failure (cvxpy warns; the status decides)
            last = f"lambda = {lam}: {prob.status}"
            continue
        best = (lam, P.value, mu.value, nu.value, ka.value, prob.status)
        break
    if best is None:
        return InvariantSolution(ok=False, message=f"no invariant ellipsoid found ({last})", T0=T0,
                                 seconds=time.perf_counter() - t0)
    lam, Pv, muv, nuv, kav, status = best
    Pv = (Pv + Pv.T) / 2
    Pq = tuple(tuple(Fraction(float(f"{x:.15g}")) for x in row) for row in Pv)
    Pq = tuple(tuple(Pq[min(i, j)][max(i, j)] for j in range(m)) for i in range(m))

    def down(x: float) -> Fraction:
        return Fraction(max(0.0, float(f"{x * (1 - 1e-9):.12g}")))

    mult = {"lambda": Fraction(str(lam)), "mu": [down(x) for x in muv], "nu": down(nuv), "kappa": down(kav)}
    Pinv = np.linalg.inv(Pv)
    ext = float(np.sqrt(Pinv[0, 0]) * R[0])
    return InvariantSolution(ok=True, message="candidate found", T0=T0, states=tuple(pm.states),
                             inputs=tuple(pm.inputs), R=tuple(Rq), P=Pq, multipliers=mult, lam=lam,
                             solver_status=status, seconds=time.perf_counter() - t0, e_extent=ext)


__all__ = ["InvariantSolution", "synthesise", "LAMBDAS"]
