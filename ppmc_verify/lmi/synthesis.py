"""LMI synthesis of piecewise quadratic Lyapunov functions (29) -- cvxpy + Clarabel.

Generic over :class:`~ppmc_verify.theory.pwa.PWASystem` (Johansson & Rantzer 1998,
Theorem 1).  For every mode j with basis S_j (``xbar = S_j z``), region
``E_j xbar >= 0`` and ``P_j = F_j^T T F_j`` with one symmetric T (continuity of
V is structural: the F_j of the system agree on the boundaries)::

    positivity[j]:   S_j^T (P_j - E_j^T W_j E_j) S_j           >= m I      (29b, N_i = W_i)
    decrease[j]:    -S_j^T (A_j^T P_j + P_j A_j + E_j^T U_j E_j) S_j >= m I  (29a/b, M_i = U_i)

with multipliers U_j, W_j that are either symmetric with nonnegative entries
("nonneg", J&R; valid because E_j xbar >= 0 componentwise in the region) or
positive definite ("pd", as printed in (29b); then ``pd[U_j]: U_j >= m I``).
The strict inequalities are margins m > 0; the LMIs are homogeneous, so the
margin is maximised under the norm bound max_i |y_i| <= 1 on all variables
(T and the multipliers may be indefinite, so no trace normalisation).

Numerics (interpretation 7)
---------------------------
* **Scaling.**  Time tau = w t and diagonal congruences xbar = D z, rows of F
  and E scaled by R and Q, all powers of two chosen by a small LP that
  minimises the spread of the nonzero entries (the paper's gains put 1e5 next
  to 1).  Scaled variables map back exactly: T = R T~ R, W_j = Q_j W~_j Q_j,
  U_j = w Q_j U~_j Q_j (rational; done in :class:`fractions.Fraction`).
* **Headroom.**  Phase 1 maximises the margin t*; phase 2 fixes the margin at
  ``headroom * t*`` and minimises ||y||_2 (a unique point inside the feasible
  set, not the max-margin point at its edge).
* **Believing the solver.**  Only Clarabel's ``optimal`` counts (one status
  table, :data:`SOLVER_STATUS`); the rounded certificate is re-checked exactly
  by :func:`ppmc_verify.checker.core.check_system` in original coordinates before it
  is reported as a certificate.
* **Infeasibility is a claim.**  When no positive margin exists the tool looks
  for an exact *structural direction*: a vector v (kernels of F_j S_j, A_j S_j,
  the common kernel of an LMI's coefficient matrices, real eigenvectors) such
  that ``v v^T`` (plus ``a a^T``, a = E_j S_j v, on the pd-multiplier LMIs) is a
  Farkas certificate -- sum_k <Z_k, L_k,i> = 0 for every free variable and
  <= 0 for every sign-constrained one -- verified in Fractions.  Otherwise it
  solves the Farkas SDP, and makes that certificate exact: Z_k = V_k M_k V_k^T
  on the solver's eigenvectors, M_k corrected exactly so the linear conditions
  hold, M_k > 0 decided by LDL^T (:func:`_exact_farkas`); if that repair fails
  the float residuals are reported instead.
* **DPP.**  Each LMI is ``vec(Z_k) = L_k y - t vec(I)``, ``Z_k >= 0`` with the
  coefficient matrix L_k a cvxpy Parameter, so one compiled problem is reused
  for every gain set of the same structure (sweeps).

This module is *not* trusted: the checker is.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import replace
from fractions import Fraction
from typing import Any, Literal

import numpy as np

from ppmc_verify.lmi import exact as rx
from ppmc_verify.lmi.diagnose import diagnose_infeasible
from ppmc_verify.lmi.scaling import Scaling, choose_scaling, scaled_modes
from ppmc_verify.lmi.structure import CLARABEL_OPTIONS, Layout, SynthesisResult, basis_float, blocks_float
from ppmc_verify.status import Status
from ppmc_verify.theory.pwa import PWASystem

__all__ = [
    "SOLVER_STATUS",
    "Scaling",
    "SynthesisResult",
    "synthesize",
    "synthesize_common",
    "exact_system",
]

Multipliers = Literal["nonneg", "pd"]

SOLVER_STATUS: dict[str, tuple[bool, str]] = {
    # cvxpy status -> (usable, meaning).  Anything not listed is a failure.
    "optimal": (True, "solved to Clarabel's default tolerances"),
    "optimal_inaccurate": (False, "reduced accuracy (Clarabel AlmostSolved): never a certificate"),
    "infeasible": (False, "solver claims infeasibility (impossible with the norm-bounded max-margin form)"),
    "infeasible_inaccurate": (False, "inaccurate infeasibility claim"),
    "unbounded": (False, "solver claims unboundedness (impossible with the norm bound)"),
    "unbounded_inaccurate": (False, "inaccurate unboundedness claim"),
    "user_limit": (False, "iteration or time limit"),
    "solver_error": (False, "solver error"),
}

MARGIN_TOL = 1e-7


# ---------------------------------------------------------------- exact systems and the checker
def checker_verdict(system: rx.ExactSystem, variables: dict[str, rx.Matrix], margins: dict[str, Fraction],
                    multipliers: str) -> Any:
    """The trusted checker's verdict on a rounded certificate of ``system`` (before it is reported).

    The synthesis side's exact system is handed over as plain data; the checker builds its
    own objects from it, so nothing of this module's arithmetic is trusted.
    """
    from ppmc_verify.checker import core as ck

    modes = tuple(ck.ExactMode(m.name, m.A, m.F, m.E, m.S) for m in system.modes)
    return ck.check_system(ck.ExactSystem(system.name, modes, system.boundaries, system.jump_coordinate),
                           variables, margins, multipliers)



def _fr(a: np.ndarray | None) -> rx.Matrix | None:
    return None if a is None else [[Fraction(float(x)) for x in r] for r in np.atleast_2d(a)]


def exact_system(pwa: PWASystem, *, jump_coordinate: int | None = None) -> rx.ExactSystem:
    """The PWA system in exact rationals (every float is converted exactly)."""
    modes = tuple(rx.ExactMode(m.name, _fr(m.A), _fr(m.F), _fr(m.E) if m.E.size else [], _fr(m.S)) for m in pwa.modes)
    bounds = tuple((b.modes[0], b.modes[1], [Fraction(float(x)) for x in b.h]) for b in pwa.boundaries)
    return rx.ExactSystem(pwa.name, modes, bounds, jump_coordinate)


# ---------------------------------------------------------------- the compiled (DPP) problems
class _Problem:
    """Phase 1 (max margin, |y| <= 1) and phase 2 (margin fixed, min ||y||) for one structure."""

    def __init__(self, dims: dict[str, int], ny: int, nonneg: tuple[int, ...]) -> None:
        import cvxpy as cp

        self.keys = list(dims)
        self.L = {k: cp.Parameter((d * d, ny), name=f"L_{k}") for k, d in dims.items()}
        self.y = cp.Variable(ny)
        self.t = cp.Variable()
        self.tfix = cp.Parameter(nonneg=True)
        self.Z = {k: cp.Variable((d, d), symmetric=True) for k, d in dims.items()}
        eyes = {k: np.eye(d).reshape(-1, order="F") for k, d in dims.items()}
        sign = [self.y[list(nonneg)] >= 0] if nonneg else []
        c1, c2 = list(sign), list(sign)
        self.Z2 = {k: cp.Variable((d, d), symmetric=True) for k, d in dims.items()}
        for k in self.keys:
            c1 += [self.Z[k] >> 0, cp.vec(self.Z[k], order="F") == self.L[k] @ self.y - self.t * eyes[k]]
            c2 += [self.Z2[k] >> 0, cp.vec(self.Z2[k], order="F") == self.L[k] @ self.y - self.tfix * eyes[k]]
        self.p1 = cp.Problem(cp.Maximize(self.t), c1 + [cp.abs(self.y) <= 1, self.t <= 1])
        self.p2 = cp.Problem(cp.Minimize(cp.norm(self.y, 2)), c2)  # norm, not sum_squares: Clarabel is accurate on the SOC form

    def solve(self, L: dict[str, np.ndarray], *, headroom: float | None) -> dict[str, Any]:
        for k in self.keys:
            self.L[k].value = L[k]
        import cvxpy as cp

        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # the status is handled through SOLVER_STATUS, not a warning
                warnings.simplefilter("ignore", UserWarning)
                self.p1.solve(solver="CLARABEL", warm_start=False, **CLARABEL_OPTIONS)
            status = self.p1.status
        except cp.error.SolverError:  # Clarabel gave up: a failure, never a verdict
            status = "solver_error"
        info: dict[str, Any] = {"phase1_status": status, "status": status, "point": "phase 1 (max margin)"}
        if status == "solver_error":
            info.update(max_margin_scaled=None, usable=False, y=None, time=time.perf_counter() - t0)
            return info
        t_star = None if self.t.value is None else float(self.t.value)
        info["max_margin_scaled"] = t_star
        y = None if self.y.value is None else np.array(self.y.value)
        usable = SOLVER_STATUS.get(self.p1.status, (False, ""))[0]
        if usable and headroom is not None and t_star is not None and t_star > MARGIN_TOL:
            self.tfix.value = headroom * t_star
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)
                    self.p2.solve(solver="CLARABEL", warm_start=False, **CLARABEL_OPTIONS)
                info["phase2_status"] = self.p2.status
            except cp.error.SolverError:
                info["phase2_status"] = "solver_error"
            if SOLVER_STATUS.get(info["phase2_status"], (False, ""))[0] and self.y.value is not None:
                y = np.array(self.y.value)
                info["point"] = f"phase 2: margin fixed at {headroom:g} x max, min ||y||_2"
            else:  # the phase-1 point is a valid (optimal) solution too, only at the edge
                info["point"] = "phase 1 (max margin); phase 2 was not optimal"
        info["usable"] = usable
        info["time"] = time.perf_counter() - t0
        info["y"] = y
        return info


_CACHE: dict[Any, _Problem] = {}


def _problem(dims: dict[str, int], ny: int, nonneg: tuple[int, ...]) -> _Problem:
    key = (tuple(dims.items()), ny, nonneg)
    if key not in _CACHE:
        _CACHE[key] = _Problem(dims, ny, nonneg)
    return _CACHE[key]


def _solver_info() -> dict[str, Any]:
    import clarabel

    return {"name": "CLARABEL", "version": getattr(clarabel, "__version__", "unknown"), "via": "cvxpy",
            "options": dict(CLARABEL_OPTIONS)}


def _round(x: float, nonneg: bool) -> Fraction:
    f = Fraction(f"{x:.12g}")
    return max(f, Fraction(0)) if nonneg else f


def _map_back(layout: Layout, ytil: list[Fraction], sc: Scaling, pwa: PWASystem) -> dict[str, rx.Matrix]:
    V = layout.matrices(ytil, Fraction(0))
    two = Fraction(2)
    R = [two**k for k in sc.F_rows]
    w = two**sc.time
    out = {"T": [[R[a] * V["T"][a][b] * R[b] for b in range(len(R))] for a in range(len(R))]}
    for j, m in enumerate(pwa.modes):
        if m.E.shape[0]:
            Q = [two**k for k in sc.E_rows[j]]
            r = len(Q)
            out[f"W{j}"] = [[Q[a] * V[f"W{j}"][a][b] * Q[b] for b in range(r)] for a in range(r)]
            out[f"U{j}"] = [[w * Q[a] * V[f"U{j}"][a][b] * Q[b] for b in range(r)] for a in range(r)]
    return out


def _margin_down(x: float) -> Fraction:
    """A short rational <= x (3 significant digits, rounded down)."""
    if x <= 0 or not math.isfinite(x):
        return Fraction(0)
    e = math.floor(math.log10(x)) - 2
    return Fraction(math.floor(x / 10.0**e)) * (Fraction(10) ** e)


def common_pwa(pwa: PWASystem, F_common: np.ndarray | None) -> PWASystem:
    Fc = np.eye(pwa.n) if F_common is None else np.asarray(F_common, dtype=float)
    modes = tuple(replace(m, F=Fc.copy()) for m in pwa.modes)
    return PWASystem(name=pwa.name, modes=modes, boundaries=pwa.boundaries, description=pwa.description, meta=pwa.meta)


def synthesize(
    pwa: PWASystem,
    *,
    multipliers: Multipliers = "nonneg",
    variant: str | None = None,
    scale: bool = True,
    headroom: float | None = 0.5,
    sign_constraints: bool = True,
    exact: rx.ExactSystem | None = None,
    diagnose: bool = True,
    _common: bool = False,
) -> SynthesisResult:
    """Search a piecewise quadratic Lyapunov function V = |F_j xbar|_T^2 of ``pwa`` (J&R Thm 1, (29)).

    Parameters
    ----------
    pwa : the system (modes, regions, bases, boundaries).
    multipliers : "nonneg" (J&R, symmetric, entries >= 0) or "pd" (positive definite, as (29b)).
    variant : label recorded in the result (default: ``multipliers``).
    scale : automatic power-of-two time/state scaling (recorded, mapped back exactly).
    headroom : phase 2 fixes the margin at ``headroom`` x max margin and minimises ||y||;
        None solves phase 1 only.
    sign_constraints : False drops the multiplier sign conditions -- for mutation tests only.
    exact : the exact system the certificate is checked against (default: ``pwa`` converted exactly).
    diagnose : look for a structural direction / Farkas certificate when no margin exists.

    Returns
    -------
    SynthesisResult
    """
    if multipliers not in ("nonneg", "pd"):
        raise ValueError(f"multipliers = {multipliers!r}: must be 'nonneg' or 'pd'")
    variant = variant or multipliers
    exact = exact if exact is not None else exact_system(pwa)
    layout = Layout.of(pwa)
    sc0 = choose_scaling(pwa, enabled=scale)
    names = [m.name for m in pwa.modes]
    nonneg = tuple(range(layout.offsets[1], layout.ny)) if (multipliers == "nonneg" and sign_constraints and len(layout.names) > 1) else ()
    # Clarabel's accuracy is sensitive on borderline problems: retry with the time scale moved
    # by a factor 2 (still exact) before giving up.  Every attempt is recorded.
    attempts = []
    for shift in ((0, 1, -1, 2, -2) if scale else (0,)):
        sc = replace(sc0, time=sc0.time + shift)
        smodes, cols = scaled_modes(pwa, sc)
        L = basis_float(layout, smodes, multipliers, names)
        dims = {k: int(round(math.sqrt(v.shape[0]))) for k, v in L.items()}
        prob = _problem(dims, layout.ny, nonneg)
        info = prob.solve(L, headroom=headroom)
        attempts.append({"time_scale_exponent": sc.time, "status": info["status"], "max_margin_scaled": info["max_margin_scaled"]})
        if info["usable"]:
            break
    solver = _solver_info() | {k: info[k] for k in ("status", "phase1_status", "time", "max_margin_scaled", "point")}
    if "phase2_status" in info:
        solver["phase2_status"] = info["phase2_status"]
    if len(attempts) > 1:
        solver["attempts"] = attempts
    common = dict(variant=variant, multipliers=multipliers, solver=solver, scaling=sc, system=pwa, common=_common)
    t_star = info["max_margin_scaled"]
    if not info["usable"] or info["y"] is None:
        meaning = SOLVER_STATUS.get(info["status"], (False, "unknown status: treated as failure"))[1]
        return SynthesisResult(status=Status.NOT_ESTABLISHED, message=f"solver status {info['status']!r}: {meaning}", **common)
    if t_star is None or t_star <= MARGIN_TOL:
        if not diagnose:
            return SynthesisResult(status=Status.NOT_ESTABLISHED, margin=t_star,
                                   message=f"no positive margin (max margin {t_star:.3g} in scaled coordinates)", **common)
        return diagnose_infeasible(pwa, exact, layout, multipliers, smodes, L, nonneg, t_star, common, cols)
    # round, map back exactly, state margins, check exactly
    nn = set(nonneg)
    ytil = [_round(v, i in nn) for i, v in enumerate(info["y"])]
    V = _map_back(layout, ytil, sc, pwa)
    Vf_scaled = {k: np.array(v, dtype=float) for k, v in layout.matrices([float(x) for x in ytil]).items()}
    Bs = blocks_float(smodes, Vf_scaled, multipliers, names)
    w = 2.0**sc.time
    margins: dict[str, Fraction] = {}
    for k, B in Bs.items():
        lam = float(np.linalg.eigvalsh(B)[0])
        if k.startswith("positivity["):
            j = names.index(k[len("positivity["):-1])
            factor = 1.0 / float(np.max(cols[j] ** 2))
        elif k.startswith("decrease["):
            j = names.index(k[len("decrease["):-1])
            factor = w / float(np.max(cols[j] ** 2))
        else:  # pd[U j] / pd[W j]
            j = int(k[4:-1])
            q2 = float(np.min((2.0 ** np.array(sc.E_rows[j], dtype=float)) ** 2))
            factor = q2 * (w if k[3] == "U" else 1.0)
        margins[k] = _margin_down(0.9 * lam * factor)
    Vnum = {k: np.array([[float(x) for x in r] for r in v]) for k, v in V.items()}
    res = None
    for _ in range(4):
        res = checker_verdict(exact, V, margins, multipliers)
        if res.success:
            break
        margins = {k: v / 8 for k, v in margins.items()}
    assert res is not None
    smallest = float(min(margins.values())) if margins else None
    if not res.success:
        return SynthesisResult(status=Status.NOT_ESTABLISHED, margin=t_star, margins=margins, variables=Vnum,
                               exact_variables=V, check=res,
                               message=f"solver found margin {t_star:.3g} (scaled) but the rounded certificate "
                               f"fails the exact check: {res.message}", **common)
    return SynthesisResult(status=Status.HOLDS, margin=t_star, margins=margins, variables=Vnum, exact_variables=V,
                           check=res, message=f"certificate found (max margin {t_star:.3g} scaled; smallest stated "
                           f"margin {smallest:.3g} in original coordinates) and verified exactly", **common)


def synthesize_common(pwa: PWASystem, *, F_common: np.ndarray | None = None, multipliers: Multipliers = "nonneg",
                      **kw: Any) -> SynthesisResult:
    """Common quadratic Lyapunov function: one P = F_c^T T F_c in every mode (default F_c = I).

    With the S-procedure of ``multipliers``; the baseline that shows whether the piecewise
    form was needed.
    """
    sys_c = common_pwa(pwa, F_common)
    kw.setdefault("variant", "common")
    if "exact" in kw and kw["exact"] is not None:
        ex = kw["exact"]
        Fc = _fr(np.eye(pwa.n) if F_common is None else np.asarray(F_common, dtype=float))
        kw["exact"] = rx.ExactSystem(ex.name, tuple(replace(m, F=Fc) for m in ex.modes), ex.boundaries, ex.jump_coordinate)
    return synthesize(sys_c, multipliers=multipliers, _common=True, **kw)


