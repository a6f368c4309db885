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

Numerics (design.md note 7)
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
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any, Literal

import numpy as np

from ppmc_verify.checker import core as ck
from ppmc_verify.theory.pwa import Boundary, Mode, PWASystem
from ppmc_verify.status import Status

__all__ = [
    "SOLVER_STATUS",
    "Scaling",
    "SynthesisResult",
    "synthesize",
    "synthesize_common",
    "certify_variants",
    "ppmc_pwa",
    "lmi_condition_rows",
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
# Clarabel with default tolerances; static regularisation 1e-7 instead of 1e-8 because on these
# small, badly scaled SDPs the default stalls at "AlmostSolved" on a few percent of gain sets
# (measured: 4/43 -> 0/43).  The exact check, not the solver, decides what is certified.
CLARABEL_OPTIONS: dict[str, Any] = {"static_regularization_constant": 1e-7}  # phase-1 margins below this (scaled problem, |y| <= 1) are "no margin"


# ---------------------------------------------------------------- exact systems and scaling
def _fr(a: np.ndarray | None) -> ck.Matrix | None:
    return None if a is None else [[Fraction(float(x)) for x in r] for r in np.atleast_2d(a)]


def exact_system(pwa: PWASystem, *, jump_coordinate: int | None = None) -> ck.ExactSystem:
    """The PWA system in exact rationals (every float is converted exactly)."""
    modes = tuple(ck.ExactMode(m.name, _fr(m.A), _fr(m.F), _fr(m.E) if m.E.size else [], _fr(m.S)) for m in pwa.modes)
    bounds = tuple((b.modes[0], b.modes[1], [Fraction(float(x)) for x in b.h]) for b in pwa.boundaries)
    return ck.ExactSystem(pwa.name, modes, bounds, jump_coordinate)


@dataclass(frozen=True, kw_only=True)
class Scaling:
    """Powers of two: tau = 2^time t, xbar = diag(2^state) z, F rows 2^F_rows, E_j rows 2^E_rows[j]."""

    time: int
    state: tuple[int, ...]
    F_rows: tuple[int, ...]
    E_rows: tuple[tuple[int, ...], ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "powers of two (exact)",
            "time_scale": str(Fraction(2) ** self.time),
            "state": [str(Fraction(2) ** k) for k in self.state],
            "F_rows": [str(Fraction(2) ** k) for k in self.F_rows],
            "E_rows": [[str(Fraction(2) ** k) for k in e] for e in self.E_rows],
            "meaning": "tau = time_scale * t; xbar = diag(state) z; F~ = diag(F_rows) F diag(state); "
            "E~_j = diag(E_rows[j]) E_j diag(state); A~_j = diag(state)^-1 A_j diag(state) / time_scale; "
            "T = R T~ R, W_j = Q_j W~_j Q_j, U_j = time_scale Q_j U~_j Q_j (R = diag(F_rows), Q_j = diag(E_rows[j]))",
        }


def choose_scaling(pwa: PWASystem, *, enabled: bool = True) -> Scaling:
    """Pull every nonzero entry of the scaled A_j, F_j, E_j towards 1: least squares in log2.

    Unknowns a (state), b (time), r (F rows), q_j (E_j rows); an entry v of A_j[i, k]
    becomes v 2^(a_k - a_i - b), of F[r, k] v 2^(r_r + a_k), of E_j[l, k] v 2^(q_jl + a_k).
    The minimum-norm least-squares solution is rounded to integers (powers of two, exact).
    """
    n, p = pwa.n, pwa.t_size
    rows = [m.E.shape[0] for m in pwa.modes]
    if not enabled:
        return Scaling(time=0, state=(0,) * n, F_rows=(0,) * p, E_rows=tuple((0,) * r for r in rows))
    qoff = [n + 1 + p + sum(rows[:j]) for j in range(len(rows))]
    nv = n + 1 + p + sum(rows)
    M, rhs = [], []

    def entry(v: float, coefs: dict[int, float]) -> None:
        row = np.zeros(nv)
        for k, c in coefs.items():
            row[k] += c
        M.append(row)
        rhs.append(-math.log2(abs(v)))

    for j, m in enumerate(pwa.modes):
        for (i, k), v in np.ndenumerate(m.A):
            if v != 0:
                entry(v, {k: 1.0, n: -1.0} if i == k else {k: 1.0, i: -1.0, n: -1.0})
        for (r, k), v in np.ndenumerate(m.F):
            if v != 0:
                entry(v, {n + 1 + r: 1.0, k: 1.0})
        for (r, k), v in np.ndenumerate(m.E):
            if v != 0:
                entry(v, {qoff[j] + r: 1.0, k: 1.0})
    if not M:
        return choose_scaling(pwa, enabled=False)
    z = np.linalg.lstsq(np.array(M), np.array(rhs), rcond=None)[0]
    z = np.round(z - z[0] * np.array([1.0] * n + [0.0] + [-1.0] * (nv - n - 1))).astype(int)  # gauge a_0 = 0
    return Scaling(
        time=int(z[n]),
        state=tuple(int(x) for x in z[:n]),
        F_rows=tuple(int(x) for x in z[n + 1 : n + 1 + p]),
        E_rows=tuple(tuple(int(x) for x in z[qoff[j] : qoff[j] + rows[j]]) for j in range(len(rows))),
    )


def _scaled(pwa: PWASystem, sc: Scaling) -> tuple[list[dict[str, np.ndarray]], list[np.ndarray]]:
    """Scaled float mode data and the column scalings C_j of the scaled bases S~_j = D^-1 S_j C_j."""
    d = 2.0 ** np.array(sc.state, dtype=float)
    w = 2.0**sc.time
    R = 2.0 ** np.array(sc.F_rows, dtype=float)
    out, cols = [], []
    for j, m in enumerate(pwa.modes):
        Q = 2.0 ** np.array(sc.E_rows[j], dtype=float)
        S = m.basis / d[:, None]
        C = 2.0 ** -np.round(np.log2(np.abs(S).max(axis=0)))
        out.append({
            "A": m.A * d[None, :] / d[:, None] / w,
            "F": R[:, None] * m.F * d[None, :],
            "E": Q[:, None] * m.E * d[None, :] if m.E.size else m.E,
            "S": S * C[None, :],
        })
        cols.append(C)
    return out, cols


# ---------------------------------------------------------------- the LMI structure
@dataclass(frozen=True)
class _Layout:
    """The free-variable vector y: T's upper triangle, then (U_j, W_j) of each mode with a region."""

    names: tuple[str, ...]
    sizes: tuple[int, ...]
    offsets: tuple[int, ...]
    ny: int

    @staticmethod
    def of(pwa: PWASystem) -> "_Layout":
        names, sizes = ["T"], [pwa.t_size]
        for j, m in enumerate(pwa.modes):
            if m.E.shape[0]:
                names += [f"U{j}", f"W{j}"]
                sizes += [m.E.shape[0]] * 2
        offs, o = [], 0
        for s in sizes:
            offs.append(o)
            o += s * (s + 1) // 2
        return _Layout(tuple(names), tuple(sizes), tuple(offs), o)

    def unit(self, i: int) -> tuple[str, int, int, int]:
        for name, s, o in zip(self.names, self.sizes, self.offsets):
            if o <= i < o + s * (s + 1) // 2:
                k = i - o
                for a in range(s):
                    for b in range(a, s):
                        if k == 0:
                            return name, s, a, b
                        k -= 1
        raise IndexError(i)

    def matrices(self, y: Any, zero: Any = 0.0) -> dict[str, list[list[Any]]]:
        out = {}
        for name, s, o in zip(self.names, self.sizes, self.offsets):
            M = [[zero] * s for _ in range(s)]
            k = o
            for a in range(s):
                for b in range(a, s):
                    M[a][b] = M[b][a] = y[k]
                    k += 1
            out[name] = M
        return out

    def vector(self, mats: dict[str, Any]) -> list[Any]:
        y = []
        for name, s in zip(self.names, self.sizes):
            M = mats[name]
            y += [M[a][b] for a in range(s) for b in range(a, s)]
        return y


def _blocks_float(modes: list[dict[str, np.ndarray]], V: dict[str, np.ndarray], multipliers: str,
                  names: list[str]) -> dict[str, np.ndarray]:
    out = {}
    T = V["T"]
    for j, (m, nm) in enumerate(zip(modes, names)):
        S, A, F, E = m["S"], m["A"], m["F"], m["E"]
        P = F.T @ T @ F
        pos, dec = P, A.T @ P + P @ A
        if E.size:
            pos = pos - E.T @ V[f"W{j}"] @ E
            dec = dec + E.T @ V[f"U{j}"] @ E
        out[f"positivity[{nm}]"] = S.T @ pos @ S
        out[f"decrease[{nm}]"] = -(S.T @ dec @ S)
    if multipliers == "pd":
        for j, m in enumerate(modes):
            if m["E"].size:
                out[f"pd[U{j}]"] = V[f"U{j}"]
                out[f"pd[W{j}]"] = V[f"W{j}"]
    return out


def _basis_float(layout: _Layout, modes: list[dict[str, np.ndarray]], multipliers: str,
                 names: list[str]) -> dict[str, np.ndarray]:
    """Coefficient matrices: block k = sum_i y_i L_k,i, returned as (d_k^2, ny) arrays (column-major vec)."""
    cols: dict[str, list[np.ndarray]] = {}
    for i in range(layout.ny):
        e = np.zeros(layout.ny)
        e[i] = 1.0
        V = {k: np.array(v, dtype=float) for k, v in layout.matrices(e).items()}
        for k, B in _blocks_float(modes, V, multipliers, names).items():
            cols.setdefault(k, []).append(B.reshape(-1, order="F"))
    return {k: np.stack(v, axis=1) for k, v in cols.items()}


def _exact_blocks(system: ck.ExactSystem, V: dict[str, ck.Matrix], multipliers: str) -> dict[str, ck.Matrix]:
    U = {j: V[f"U{j}"] for j, m in enumerate(system.modes) if m.E}
    W = {j: V[f"W{j}"] for j, m in enumerate(system.modes) if m.E}
    out = ck.lmi_matrices(system, V["T"], U, W)
    if multipliers == "pd":
        for j in U:
            out[f"pd[U{j}]"] = U[j]
            out[f"pd[W{j}]"] = W[j]
    return out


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


# ---------------------------------------------------------------- results
@dataclass(frozen=True, kw_only=True)
class SynthesisResult:
    """Outcome of an LMI synthesis (the shape of scipy's OptimizeResult).

    Attributes
    ----------
    status : HOLDS = certificate found and passed the exact check; FAILS = infeasible with
        evidence (``structural_direction`` or ``infeasibility``); NOT_ESTABLISHED otherwise.
    variant, multipliers, message : what was solved and the one-line verdict.
    margin : the normalised margin: the phase-1 max margin t* of the scaled problem with all
        variables bounded by max_i |y_i| <= 1 (dimensionless; <= 0 when infeasible).
    margins : stated margin of every LMI (exact rationals, original coordinates).
    variables : T, U_j, W_j (numpy, original coordinates); ``exact_variables`` the same as Fractions.
    solver : name, version, status, time [s], max margin of the scaled problem.
    scaling : the :class:`Scaling` used.
    structural_direction : for a structural infeasibility: the LMI, the exact vector v, the explanation.
    infeasibility : otherwise, the Farkas certificate of the solver and its residuals.
    check : the exact check (:class:`ppmc_verify.checker.core.CheckResult`) of the certificate.
    """

    status: Status
    variant: str
    multipliers: str
    message: str
    margin: float | None = None
    margins: dict[str, Fraction] = field(default_factory=dict)
    variables: dict[str, np.ndarray] = field(default_factory=dict)
    exact_variables: dict[str, ck.Matrix] = field(default_factory=dict, repr=False)
    solver: dict[str, Any] = field(default_factory=dict)
    scaling: Scaling | None = None
    structural_direction: dict[str, Any] | None = None
    infeasibility: dict[str, Any] | None = None
    check: ck.CheckResult | None = field(default=None, repr=False)
    system: PWASystem | None = field(default=None, repr=False, compare=False)
    common: bool = False

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS


def _solver_info() -> dict[str, Any]:
    import clarabel

    return {"name": "CLARABEL", "version": getattr(clarabel, "__version__", "unknown"), "via": "cvxpy",
            "options": dict(CLARABEL_OPTIONS)}


def _round(x: float, nonneg: bool) -> Fraction:
    f = Fraction(f"{x:.12g}")
    return max(f, Fraction(0)) if nonneg else f


def _map_back(layout: _Layout, ytil: list[Fraction], sc: Scaling, pwa: PWASystem) -> dict[str, ck.Matrix]:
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


def _common_pwa(pwa: PWASystem, F_common: np.ndarray | None) -> PWASystem:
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
    exact: ck.ExactSystem | None = None,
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
    layout = _Layout.of(pwa)
    sc0 = choose_scaling(pwa, enabled=scale)
    names = [m.name for m in pwa.modes]
    nonneg = tuple(range(layout.offsets[1], layout.ny)) if (multipliers == "nonneg" and sign_constraints and len(layout.names) > 1) else ()
    # Clarabel's accuracy is sensitive on borderline problems: retry with the time scale moved
    # by a factor 2 (still exact) before giving up.  Every attempt is recorded.
    attempts = []
    for shift in ((0, 1, -1, 2, -2) if scale else (0,)):
        sc = replace(sc0, time=sc0.time + shift)
        smodes, cols = _scaled(pwa, sc)
        L = _basis_float(layout, smodes, multipliers, names)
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
        return _diagnose(pwa, exact, layout, multipliers, smodes, L, nonneg, t_star, common, cols)
    # round, map back exactly, state margins, check exactly
    nn = set(nonneg)
    ytil = [_round(v, i in nn) for i, v in enumerate(info["y"])]
    V = _map_back(layout, ytil, sc, pwa)
    Vf_scaled = {k: np.array(v, dtype=float) for k, v in layout.matrices([float(x) for x in ytil]).items()}
    Bs = _blocks_float(smodes, Vf_scaled, multipliers, names)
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
        res = ck.check_system(exact, V, margins, multipliers)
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


# ---------------------------------------------------------------- infeasibility evidence
def _candidates(md: ck.ExactMode) -> list[tuple[str, list[Fraction]]]:
    S = md.basis
    out: list[tuple[str, list[Fraction]]] = []
    for label, M in (("ker F_j S_j", ck.mat_mul(md.F, S)), ("ker A_j S_j", ck.mat_mul(md.A, S))):
        out += [(label, v) for v in ck.nullspace(M, len(S[0]))]
    # real eigenvectors of the restricted dynamics (rationalised; the exact test decides)
    Sf = np.array([[float(x) for x in r] for r in S])
    Af = np.array([[float(x) for x in r] for r in md.A])
    Ar = np.linalg.lstsq(Sf, Af @ Sf, rcond=None)[0]
    lam, vec = np.linalg.eig(Ar)
    for k in range(len(lam)):
        if abs(lam[k].imag) < 1e-12:
            v = np.real(vec[:, k])
            v = v / v[np.argmax(np.abs(v))]
            out.append((f"eigenvector (lambda = {lam[k].real:.4g})", [Fraction(float(x)).limit_denominator(10**6) for x in v]))
    return out


def _diagnose(pwa: PWASystem, exact: ck.ExactSystem, layout: _Layout, multipliers: str,
              smodes: list[dict[str, np.ndarray]], Lscaled: dict[str, np.ndarray], nonneg: tuple[int, ...],
              t_star: float | None, common: dict[str, Any], cols: list[np.ndarray]) -> SynthesisResult:
    """No positive margin: find an exact structural direction (rank-1 Farkas certificate) or the solver's dual."""
    nn = set(nonneg)
    found: list[dict[str, Any]] = []
    units = []
    for i in range(layout.ny):
        e = [Fraction(0)] * layout.ny
        e[i] = Fraction(1)
        units.append(_exact_blocks(exact, layout.matrices(e, Fraction(0)), multipliers))
    for j, md in enumerate(exact.modes):
        S = md.basis
        for key in (f"positivity[{md.name}]", f"decrease[{md.name}]"):
            # the common kernel of the block's coefficient matrices is a candidate too
            stacked = [row for u in units for row in u[key]]
            cands = _candidates(md) + [("common kernel of the LMI's coefficient matrices", v)
                                       for v in ck.nullspace(stacked, len(S[0]))]
            for label, v in cands:
                if all(x == 0 for x in v):
                    continue
                Z = {key: [[a * b for b in v] for a in v]}
                a_vec = [sum((r[c] * v[c] for c in range(len(v))), Fraction(0)) for r in ck.mat_mul(md.E, S)] if md.E else []
                if multipliers == "pd" and md.E and any(x != 0 for x in a_vec):
                    Z[f"pd[{'W' if key.startswith('pos') else 'U'}{j}]"] = [[a * b for b in a_vec] for a in a_vec]
                g = [sum((sum((Zk[r][c] * u[k][r][c] for r in range(len(Zk)) for c in range(len(Zk))), Fraction(0))
                          for k, Zk in Z.items()), Fraction(0)) for u in units]
                if all((gi <= 0) if i in nn else (gi == 0) for i, gi in enumerate(g)):
                    va = [str(x) for x in v]
                    xbar = [str(sum((S[r][c] * v[c] for c in range(len(v))), Fraction(0))) for r in range(len(S))]
                    if all(gi == 0 for gi in g):
                        why = ("v^T M(y) v = 0 for every value of the variables (each coefficient matrix L_k "
                               "satisfies v^T L_k v = 0" + (", the pd-multiplier terms cancelling against their own "
                                                           "LMI" if len(Z) > 1 else "") + "), but the strict LMI needs "
                               "v^T M v >= m |v|^2 > 0")
                    else:
                        why = ("v^T M(y) v <= 0 for every admissible value: the free variables do not enter and "
                               "the sign-constrained multipliers only lower it")
                    if multipliers == "pd" and md.E:
                        why += ("; positive definite multipliers can only tighten an LMI (the S-procedure with them "
                                "is valid but makes the LMI global)")
                    found.append({"lmi": key, "mode": md.name, "v": va, "xbar": xbar, "found_as": label,
                                  "pd_multiplier_direction": [str(x) for x in a_vec] if len(Z) > 1 else None,
                                  "explanation": why, "verified": "exactly (Fractions): rank-1 Farkas certificate"})
                    break  # one direction per LMI is enough
    if found:
        sd = dict(found[0])
        sd["all"] = [{"lmi": f["lmi"], "xbar": f["xbar"], "found_as": f["found_as"]} for f in found]
        return SynthesisResult(status=Status.FAILS, margin=t_star, structural_direction=sd,
                               message=f"infeasible (structural): along xbar = [{', '.join(sd['xbar'])}] in "
                               f"{sd['lmi']}, {sd['explanation']}"
                               + (f" (also in {', '.join(f['lmi'] for f in found[1:])})" if len(found) > 1 else ""),
                               **common)
    far = _farkas(Lscaled, nonneg)
    if far is not None and far["verified"]:
        ex = _exact_farkas(far, _exact_scaled(exact, common["scaling"], cols), layout, multipliers, nn)
        far["exact"] = ex
        how = ("verified exactly (Fractions) after rationalising it on the range of its eigenvectors"
               if ex.get("verified") else f"checked in floating point (residual {far['residual']:.2g}); the exact "
               f"repair failed: {ex.get('reason')}")
        return SynthesisResult(status=Status.FAILS, margin=t_star, infeasibility=far,
                               message=f"infeasible: the solver's Farkas certificate (dual) was {how}; no structural "
                               "direction found", **common)
    return SynthesisResult(status=Status.NOT_ESTABLISHED, margin=t_star, infeasibility=far,
                           message=f"no positive margin (max {t_star}) and no verified infeasibility certificate", **common)


def _exact_scaled(exact: ck.ExactSystem, sc: Scaling, cols: list[np.ndarray]) -> ck.ExactSystem:
    """The scaled system in Fractions (powers of two): A~ = D^-1 A D / w, F~ = R F D, E~ = Q E D, S~ = D^-1 S C."""
    two = Fraction(2)
    d = [two**k for k in sc.state]
    w = two**sc.time
    R = [two**k for k in sc.F_rows]
    modes = []
    for j, m in enumerate(exact.modes):
        Q = [two**k for k in sc.E_rows[j]]
        C = [Fraction(float(c)) for c in cols[j]]
        n = len(m.A)
        A = [[m.A[i][k] * d[k] / d[i] / w for k in range(n)] for i in range(n)]
        F = [[R[r] * m.F[r][k] * d[k] for k in range(n)] for r in range(len(m.F))]
        E = [[Q[r] * m.E[r][k] * d[k] for k in range(n)] for r in range(len(m.E))]
        S = [[m.basis[i][c] / d[i] * C[c] for c in range(len(C))] for i in range(n)]
        modes.append(ck.ExactMode(m.name, A, F, E, S))
    return ck.ExactSystem(exact.name, tuple(modes), exact.boundaries, exact.jump_coordinate)


def _independent_rows(rows: list[list[Fraction]]) -> list[int]:
    keep: list[int] = []
    for i in range(len(rows)):
        if ck.rank([rows[k] for k in keep + [i]]) == len(keep) + 1:
            keep.append(i)
    return keep


def _solve_exact(M: list[list[Fraction]], b: list[Fraction]) -> list[Fraction] | None:
    """Exact solution of a square system by fraction-free (Bareiss) elimination; None if singular.

    Rows are scaled to integers first: Python integers are much faster than Fractions here (no gcd
    per operation), which matters for the ~50-unknown dual repairs.
    """
    n = len(M)
    a: list[list[int]] = []
    for i in range(n):
        r = M[i] + [b[i]]
        den = 1
        for x in r:
            den = den * x.denominator // math.gcd(den, x.denominator)
        a.append([int(x * den) for x in r])
    prev = 1
    for k in range(n):
        piv = next((i for i in range(k, n) if a[i][k] != 0), None)
        if piv is None:
            return None
        a[k], a[piv] = a[piv], a[k]
        for i in range(k + 1, n):
            aik, akk = a[i][k], a[k][k]
            a[i] = [(a[i][j] * akk - aik * a[k][j]) // prev if j > k else 0 for j in range(n + 1)]
        prev = a[k][k]
    x = [Fraction(0)] * n
    for i in range(n - 1, -1, -1):
        s = Fraction(a[i][n]) - sum((a[i][j] * x[j] for j in range(i + 1, n)), Fraction(0))
        x[i] = s / a[i][i]
    return x


def _exact_farkas(far: dict[str, Any], exact_scaled: ck.ExactSystem, layout: _Layout, multipliers: str,
                  nn: set[int]) -> dict[str, Any]:
    """Turn the solver's float Farkas certificate into an exact one, or say why not.

    Z_k = V_k M_k V_k^T with V_k the (rationalised) eigenvectors of the solver's Z_k for its
    non-negligible eigenvalues; M_k = Lambda_k + Delta_k with the least-norm exact Delta that
    makes sum_k <Z_k, L_k,i> = 0 for every free variable (and every nearly active sign-constrained
    one).  Valid iff every M_k is positive definite and the remaining sign conditions hold --
    all decided in Fractions.  (Then Z_k >= 0, sum tr Z_k > 0: the strict LMIs are infeasible.)
    """
    Zf = {k: np.array(v) for k, v in far["Z"].items()}
    top = max(float(np.linalg.eigvalsh(z)[-1]) for z in Zf.values())
    Vs: dict[str, list[list[Fraction]]] = {}
    lam0: dict[str, list[Fraction]] = {}
    for k, z in Zf.items():
        lam, vec = np.linalg.eigh(z)
        keep = lam > 1e-6 * top
        if keep.any():
            # short rationals keep the exact elimination fast; the repair absorbs the rounding
            Vs[k] = [[Fraction(round(float(x) * 2**20), 2**20) for x in col] for col in vec[:, keep].T]
            lam0[k] = [Fraction(round(float(x) / top * 2**30), 2**30) for x in lam[keep]]
    units = []
    for i in range(layout.ny):
        e = [Fraction(0)] * layout.ny
        e[i] = Fraction(1)
        units.append(_exact_blocks(exact_scaled, layout.matrices(e, Fraction(0)), multipliers))
    unknowns = [(k, a, b) for k in Vs for a in range(len(Vs[k])) for b in range(a, len(Vs[k]))]

    def bil(u: list[Fraction], M: ck.Matrix, v: list[Fraction]) -> Fraction:
        return sum((u[r] * M[r][c] * v[c] for r in range(len(u)) for c in range(len(v))), Fraction(0))

    rows = [[(1 if a == b else 2) * bil(Vs[k][a], u[k], Vs[k][b]) for (k, a, b) in unknowns] for u in units]
    m0 = [lam0[k][a] if a == b else Fraction(0) for (k, a, b) in unknowns]
    g0 = [sum((c * m for c, m in zip(r, m0)), Fraction(0)) for r in rows]
    size = max((abs(float(x)) for x in g0), default=0.0) + max(abs(float(c)) for r in rows for c in r) * float(max(m0))
    eq = [i for i in range(len(rows)) if i not in nn or float(g0[i]) > -1e-6 * size]
    ind = _independent_rows([rows[i] for i in eq])
    A = [rows[eq[i]] for i in ind]
    rhs = [-g0[eq[i]] for i in ind]
    delta = [Fraction(0)] * len(unknowns)
    if A:
        # correct only a well-conditioned square subset of the unknowns (QR with column pivoting)
        from scipy.linalg import qr

        _, _, piv = qr(np.array([[float(c) for c in r] for r in A]), pivoting=True, mode="economic")
        cols_sel = sorted(int(c) for c in piv[: len(A)])
        x = _solve_exact([[r[c] for c in cols_sel] for r in A], rhs)
        if x is None:
            return {"verified": False, "reason": "singular correction system"}
        for c, v in zip(cols_sel, x):
            delta[c] = v
    m = [p + q for p, q in zip(m0, delta)]
    g = [sum((c * v for c, v in zip(r, m)), Fraction(0)) for r in rows]
    bad_free = [i for i in range(len(g)) if i not in nn and g[i] != 0]
    bad_nn = [i for i in nn if g[i] > 0]
    if bad_free or bad_nn:
        return {"verified": False, "reason": f"linear conditions not met exactly (free {bad_free}, signed {bad_nn})"}
    ranks: dict[str, int] = {}
    Z_exact: dict[str, list[list[str]]] = {}
    for k in Vs:
        r = len(Vs[k])
        Mk = [[Fraction(0)] * r for _ in range(r)]
        for (kk, a, b), v in zip(unknowns, m):
            if kk == k:
                Mk[a][b] = Mk[b][a] = v
        if not ck.is_positive_definite(Mk).ok:
            return {"verified": False, "reason": f"the repaired M of {k} is not positive definite"}
        ranks[k] = r
        V = [[Vs[k][c][row] for c in range(r)] for row in range(len(Vs[k][0]))]  # columns -> matrix
        Z_exact[k] = [[str(x) for x in row] for row in ck.mat_mul(V, ck.mat_mul(Mk, ck.mat_t(V)))]
    return {"verified": True, "ranks": ranks, "blocks": sorted(ranks), "Z_exact": Z_exact,
            "note": "Z_k = V_k M_k V_k^T with M_k > 0 exactly; sum_k <Z_k, L_k,i> = 0 (free i), <= 0 (signed i), "
            "on the exactly scaled system (a congruence of the original)"}


def _farkas(L: dict[str, np.ndarray], nonneg: tuple[int, ...]) -> dict[str, Any] | None:
    """Z_k >= 0, sum tr Z_k = 1, sum_k <Z_k, L_k,i> = 0 (free i), <= 0 (sign-constrained i)."""
    import cvxpy as cp

    dims = {k: int(round(math.sqrt(v.shape[0]))) for k, v in L.items()}
    Z = {k: cp.Variable((d, d), symmetric=True) for k, d in dims.items()}
    g = sum(L[k].T @ cp.vec(Z[k], order="F") for k in L)
    free = [i for i in range(next(iter(L.values())).shape[1]) if i not in set(nonneg)]
    cons = [Z[k] >> 0 for k in Z] + [sum(cp.trace(Z[k]) for k in Z) == 1]
    if free:
        cons.append(g[free] == 0)
    if nonneg:
        cons.append(g[list(nonneg)] <= 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver="CLARABEL", **CLARABEL_OPTIONS)
    except Exception:  # noqa: BLE001 - a failed dual solve is just "no evidence"
        return None
    if prob.status != "optimal":
        return {"status": prob.status, "verified": False}
    Zv = {k: np.array(z.value) for k, z in Z.items()}
    gv = sum(L[k].T @ Zv[k].reshape(-1, order="F") for k in L)
    res_free = float(np.max(np.abs(gv[free]))) if free else 0.0
    res_nn = float(max(0.0, np.max(gv[list(nonneg)]))) if nonneg else 0.0
    min_eig = min(float(np.linalg.eigvalsh(z)[0]) for z in Zv.values())
    residual = max(res_free, res_nn, max(0.0, -min_eig))
    return {"status": "optimal", "verified": residual < 1e-7, "residual": residual,
            "Z": {k: z.tolist() for k, z in Zv.items()}, "note": "on the scaled system (congruent)"}


def synthesize_common(pwa: PWASystem, *, F_common: np.ndarray | None = None, multipliers: Multipliers = "nonneg",
                      **kw: Any) -> SynthesisResult:
    """Common quadratic Lyapunov function: one P = F_c^T T F_c in every mode (default F_c = I).

    With the S-procedure of ``multipliers``; the baseline that shows whether the piecewise
    form was needed.
    """
    sys_c = _common_pwa(pwa, F_common)
    kw.setdefault("variant", "common")
    if "exact" in kw and kw["exact"] is not None:
        ex = kw["exact"]
        Fc = _fr(np.eye(pwa.n) if F_common is None else np.asarray(F_common, dtype=float))
        kw["exact"] = ck.ExactSystem(ex.name, tuple(replace(m, F=Fc) for m in ex.modes), ex.boundaries, ex.jump_coordinate)
    return synthesize(sys_c, multipliers=multipliers, _common=True, **kw)


# ---------------------------------------------------------------- the PPMC closed loop
VARIANTS = ("literal", "restricted-pd", "restricted-jr", "common")


def ppmc_pwa(model: Any, variant: str) -> PWASystem:
    """The PPMC closed loop in PWA form: from :mod:`ppmc_verify.theory.closedloop` when present."""
    base = "literal" if variant == "literal" else "restricted"
    try:
        from ppmc_verify.theory.closedloop import closed_loop
    except ImportError:  # pragma: no cover - the derivation stage is absent
        closed_loop = None
    if closed_loop is not None:
        return closed_loop(model).pwa(base)
    ex = ck.ppmc_system(model.gainset.normalised(), base if base == "literal" else "restricted-jr")
    return _pwa_from_exact(ex, name=f"ppmc-{model.name}-{base}")


def _pwa_from_exact(ex: ck.ExactSystem, name: str) -> PWASystem:
    def f(M: ck.Matrix | None) -> np.ndarray | None:
        return None if M is None else np.array([[float(x) for x in r] for r in M], dtype=float)

    modes = tuple(Mode(name=m.name, A=f(m.A), F=f(m.F), E=f(m.E) if m.E else np.zeros((0, len(m.A))), S=f(m.S))
                  for m in ex.modes)
    bounds = tuple(Boundary(modes=(i, j), h=np.array([float(x) for x in h])) for i, j, h in ex.boundaries)
    return PWASystem(name=name, modes=modes, boundaries=bounds)


def synthesize_ppmc(model: Any, variant: str, **kw: Any) -> SynthesisResult:
    """One variant of (29) for the PPMC closed loop of ``model`` (design notes 4, 6, 7).

    The certificate is checked against the checker's own exact re-derivation from the gain set.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}: must be one of {', '.join(VARIANTS)}")
    gs = model.gainset.normalised()
    pwa = ppmc_pwa(model, variant)
    ex = ck.ppmc_system(gs, variant)
    if variant == "common":
        Fc = np.array([[1.0, 0, 0], [0, 1.0, 0]])
        return synthesize(_common_pwa(pwa, Fc), multipliers="nonneg", variant="common", exact=ex, _common=True, **kw)
    mult = "nonneg" if variant == "restricted-jr" else "pd"
    return synthesize(pwa, multipliers=mult, variant=variant, exact=ex, **kw)


def certify_variants(model: Any, **kw: Any) -> dict[str, SynthesisResult]:
    """All variants: "literal", "restricted-pd", "restricted-jr" and the "common" baseline."""
    return {v: synthesize_ppmc(model, v, **kw) for v in VARIANTS}


def lmi_condition_rows(model: Any, results: dict[str, SynthesisResult] | None = None) -> list[dict[str, Any]]:
    """Rows for ``ppmc-verify check`` (design.md JSON contract, equation "(29)")."""
    results = results if results is not None else certify_variants(model)
    rows = []
    for v, r in results.items():
        if r.status is Status.HOLDS:
            detail = f"{v}: certificate found, exact check passed; normalised margin {r.margin:.3g}"
        else:
            detail = f"{v}: {r.status.value}: {r.message}"
        rows.append({"equation": "(29)", "i": None, "holds": r.status is Status.HOLDS, "worst_t": None,
                     "value": r.margin if r.status is Status.HOLDS else r.solver.get("max_margin_scaled"),
                     "required": 0.0, "margin": r.margin if r.status is Status.HOLDS else None,
                     "detail": detail, "variant": v, "status": r.status.value})
    return rows
