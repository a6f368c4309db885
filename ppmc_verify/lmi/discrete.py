"""Discrete-time piecewise quadratic Lyapunov synthesis for the sampled-data loop (issue 12).

Ferrari-Trecate, Cuzzola, Mignone, Morari, "Analysis of discrete-time piecewise affine and
hybrid systems", Automatica 38 (2002) -- the method behind MPT3's ``lyapunov('pwq')`` -- on
the map ``zbar+ = Phibar_c zbar`` of :mod:`ppmc_verify.sampled.pwa`, in the scaled
coordinates zhat = z / R of a stated box ``|z_i| <= R_i`` (the domain)::

    V_c(zhat) = zhatbar^T P_c zhatbar             (P_0 of the origin cell: no affine part)
    positivity[c]:  P_c - Ehat_c^T W_c Ehat_c - q diag(I, 0)        >= m I      (c != 0)
                    P_0 - q I                                       >= m I
    decrease[c->c']: -(Phihat_c^T P_c' Phihat_c - P_c + G^T U G + sum_k mu_k (e e^T - e_k e_k^T)) >= m I
                     G = [Ehat_c; Ehat_c' Phihat_c] (cell c, then its image in c'), U >= 0 entrywise,
                     mu >= 0 (the box 1 - zhat_k^2 >= 0); the origin's self-transition on the
                     linear part only (gamma_0 = 0, no S-procedure)

for every transition c -> c' that an LP cannot exclude inside the box (an excluded one
carries its Farkas multipliers instead, checked robustly by the checker).  Affine terms
enter through the constant coordinate.  {V <= q} lies in the unit ball of zhat, hence in the
box: the proved region of attraction.  ``variant = "common"``: one quadratic z^T P z for all
cells (no affine part).

Discipline as for the continuous LMIs (:mod:`ppmc_verify.lmi.synthesis`): all variables in
[-1, 1], maximise t with m >= t and q >= t; only Clarabel's ``optimal`` counts; the result
is rounded to rationals and believed only if the trusted checker
(:mod:`ppmc_verify.checker.discrete`) accepts the written certificate.  This module is *not*
trusted.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.status import Status

SOLVER_OK = ("optimal",)
MARGIN_MIN = 1e-9  # a phase-1 margin at or below this (scaled, |y| <= 1) is "no margin"
LP_INFEASIBLE_TOL = -1e-7  # Farkas bound below this: the transition is excluded (the checker re-decides)


Q_BITS = 80
"""The certificate's variables and multipliers (|y| <= 1 in the scaled problem) are rounded to multiples of
2^-Q_BITS (error <= 2^-81, far below every margin): dyadic rationals, so the exact check's sums and products keep
power-of-two denominators (the least common denominator of two is the larger one) instead of compounding
unrelated ones -- the check's cost is its number of operations, not the growth of their digits."""
MAP_BITS = 120
"""The stored map Phitilde: the enclosure's midpoints rounded to multiples of 2^-MAP_BITS where their denominator
is larger (the rounding goes into the stated radius, which the checker recomputes)."""


def to_q(x: float, den: int | None = None) -> Fraction:
    """``x`` on the dyadic grid of :data:`Q_BITS`, or (``den``) the closest fraction with denominator <= den."""
    if den is None:
        return Fraction(round(float(x) * (1 << Q_BITS)), 1 << Q_BITS)
    return Fraction(float(x)).limit_denominator(den)


def to_grid(x: Fraction, bits: int = MAP_BITS) -> Fraction:
    """x itself if its denominator is at most 2^bits, else the nearest multiple of 2^-bits."""
    s = 1 << bits
    return x if x.denominator <= s else Fraction(math.floor(x * s + Fraction(1, 2)), s)


def q_text(x: Fraction) -> str:
    return f"{x.numerator}/{x.denominator}" if x.denominator != 1 else str(x.numerator)


def _qmat(a: np.ndarray, den: int | None = None) -> list[list[str]]:
    return [[q_text(to_q(v, den)) for v in row] for row in np.atleast_2d(a)]


def qmat_scaled(a: np.ndarray, k: np.ndarray, den: int | None = None) -> list[list[str]]:
    """Round the multiplier of the *row-scaled* problem, then map it back exactly: (k_a k_b) a_ab with k powers of 2.

    Rounding after the back-map would put an absolute error of 1/den on entries that multiply rows of
    size 1e5-1e6 (the law's gains in the checker's rows): 1e-14 x (6e5)^2 ~ 4e-3, more than the margin.
    """
    kf = [Fraction(float(x)) for x in k]
    return [[q_text(to_q(v, den) * kf[i] * kf[j]) for j, v in enumerate(row)] for i, row in enumerate(np.atleast_2d(a))]


@dataclass(frozen=True, kw_only=True)
class DiscreteSynthesis:
    """Outcome of :func:`synthesize_sampled`: status, message, and the certificate when one was found."""

    status: Status
    message: str
    variant: str
    certificate: dict[str, Any] | None = None
    check: Any = None  # the checker's CheckResult on the written certificate
    margin: float | None = None
    roa_level: float | None = None
    half_widths: tuple[float, ...] = ()
    transitions_lmi: int = 0
    transitions_excluded: int = 0
    solver_status: str | None = None
    seconds: float = 0.0
    interpretation: tuple[str, ...] = field(default=())
    box: str = "given"  # which of the boxes tried (:func:`candidate_boxes`) carries the certificate
    boxes_tried: tuple[dict[str, Any], ...] = ()  # each box tried: label, half widths, outcome
    solver: str = "CLARABEL"

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS


_MAPS: dict[str, Any] = {}
_MAPS_KEPT = 4


def exact_sampled_map(gainset: dict[str, Any], options: dict[str, Any]) -> Any:
    """The checker's re-derivation :func:`ppmc_verify.checker.discrete.sampled_map` of (gain set, options), kept for
    the last few keys: the writer needs it for the counterexample verifiers and for every box it tries at one rate
    (the trusted check re-derives its own).  The result is shared: read it, never change it."""
    import json

    from ppmc_verify.checker.discrete import sampled_map

    key = json.dumps([gainset, options], sort_keys=True, default=str)
    if key not in _MAPS:
        while len(_MAPS) >= _MAPS_KEPT:
            _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = sampled_map(gainset, options)
    return _MAPS[key]


def default_half_widths(pwa: Any) -> dict[str, float]:
    """The default domain: twice the envelope in x1, the velocity a current step gives in 10 ms, etc."""
    lp = pwa.params
    pinf = max(lp.p1_inf, lp.p2_inf)
    w = 10.0 * lp.b_true * lp.i_max * 1e-3
    R = {"x1": 2.0 * pinf, "x2": w, "w_meas": w, "d_hat": lp.b * lp.i_max, "u_prev": 4.0 * lp.i_max,
         "u_prev_sat": lp.i_max}
    return {s: R[s] for s in pwa.states}


def pow2_row_scale(row: np.ndarray) -> float:
    m = float(np.max(np.abs(row)))
    return 1.0 if m == 0 else 2.0 ** (-int(np.round(np.log2(m))))


def _exclude(G1full: np.ndarray, G2: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """LP: min w_n + sum_k |w_k| over lambda, nu >= 0 with sum = 1, w = lambda^T G1full + nu^T G2."""
    from scipy.optimize import linprog

    a, b = G1full.shape[0], G2.shape[0]
    N = G1full.shape[1]
    n = N - 1
    # variables: lambda (a), nu (b), t (n); minimise w_n + sum t, t >= +-w_k
    C = np.vstack([G1full, G2])  # (a + b, N)
    c = np.concatenate([C[:, n], np.ones(n)])
    A_ub = np.vstack([np.hstack([C[:, :n].T, -np.eye(n)]), np.hstack([-C[:, :n].T, -np.eye(n)])])
    b_ub = np.zeros(2 * n)
    A_eq = np.concatenate([np.ones(a + b), np.zeros(n)])[None, :]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=[1.0], bounds=[(0, None)] * (a + b) + [(None, None)] * n,
                  method="highs")
    if res.status != 0:
        return 0.0, np.zeros(a), np.zeros(b)
    x = res.x
    return float(res.fun), np.clip(x[:a], 0, None), np.clip(x[a:a + b], 0, None)


REACH_FACTORS = (8.0, 4.0, 2.0)  # boxes tried after the default one: these multiples of the reached states


def reached_states(pwa: Any, *, starts: int = 21, seconds: float = 3.0) -> dict[str, float] | None:
    """max |z_i| along the map's trajectories from rest across the envelope (e(0) in [-p1_inf, p2_inf], omega = 0,
    observer at 0), over ``seconds`` of loop time; ``None`` if one of them does not stay finite (no box follows)."""
    lp = pwa.params
    Z0 = np.array([pwa.initial_state(e, 0.0) for e in np.linspace(-lp.p1_inf, lp.p2_inf, starts)])
    Z, _ = pwa.iterate_batch(Z0, max(10, int(seconds * pwa.options.rate)))
    if not np.all(np.isfinite(Z)):
        return None
    top = np.max(np.abs(Z), axis=(0, 1))
    return {s: float(v) for s, v in zip(pwa.states, top)}


def candidate_boxes(pwa: Any) -> list[tuple[str, dict[str, float]]]:
    """The boxes :func:`synthesize_sampled` tries, largest claim first: the default box (:func:`default_half_widths`),
    then |x1| <= 2 p_inf with every other state within k times what the loop reaches from rest in the envelope
    (:func:`reached_states`), k in :data:`REACH_FACTORS`.  A box is stated with the certificate it carries."""
    out = [("default", default_half_widths(pwa))]
    reach = reached_states(pwa)
    if reach is None:
        return out
    lp = pwa.params
    pinf = max(lp.p1_inf, lp.p2_inf)
    floor = {"x1": pinf, "x2": 1e-3, "w_meas": 1e-3, "d_hat": 1e-3, "u_prev": 1e-4, "u_prev_sat": 1e-4}
    for k in REACH_FACTORS:
        hw = {s: (2.0 * pinf if s == "x1" else k * max(reach[s], floor[s])) for s in pwa.states}
        if all(hw[s] <= out[0][1][s] for s in pwa.states):
            out.append((f"reach x{k:g}", hw))
    return out


def synthesize_sampled(pwa: Any, *, variant: str = "pwq", half_widths: dict[str, float] | None = None,
                       gainset: Any = None, exclude_transitions: bool = True, phase2: bool = True,
                       fallback: bool = True, prefer_box: str | None = None,
                       lazy_boxes: bool = False) -> DiscreteSynthesis:
    """:func:`synthesize_on_box` on ``half_widths``, or (``None``) on each of :func:`candidate_boxes` in turn until one
    carries a certificate that passes the exact check.  For each box Clarabel first; with ``fallback``, SCS when
    Clarabel does not end ``optimal`` (only SCS's ``optimal`` counts, and its rounded certificate is believed
    only after the exact check, like Clarabel's).  The result states the box used and every box tried.
    ``prefer_box`` (a label of :func:`candidate_boxes`, e.g. the box of the previous rate in a bisection) is tried
    first: the warm start of :func:`ppmc_verify.sampled.critical_rate.critical_rate`.

    ``lazy_boxes``: when the default box comes first (``prefer_box`` None or ``"default"``), the boxes from the
    reached states (:func:`reached_states`: seconds of loop time at high rates) are derived only if it fails; the
    boxes are tried in the same order either way, only the interpretation of a success on the default box no longer
    lists the boxes not derived (the bisection reads the verdict and the box)."""
    lazy = lazy_boxes and half_widths is None and prefer_box in (None, "default")
    if half_widths is not None:
        boxes = [("given", dict(half_widths))]
    else:
        boxes = [("default", default_half_widths(pwa))] if lazy else candidate_boxes(pwa)
    boxes.sort(key=lambda b: b[0] != prefer_box)
    tried: list[dict[str, Any]] = []
    last: DiscreteSynthesis | None = None
    t0 = time.perf_counter()
    # Clarabel on every box first; SCS only on the boxes where Clarabel did not end 'optimal'
    inaccurate: list[tuple[str, dict[str, float]]] = []
    plan = [(b, "CLARABEL") for b in boxes]
    while plan:
        (label, hw), solver = plan.pop(0)
        r = synthesize_on_box(pwa, variant=variant, half_widths=hw, gainset=gainset,
                              exclude_transitions=exclude_transitions, phase2=phase2, solver=solver)
        tried.append({"box": label, "half_widths": dict(zip(pwa.states, r.half_widths)), "solver": solver,
                      "solver_status": r.solver_status, "status": r.status.value, "margin": r.margin})
        if last is None or r.success or (r.margin or -1.0) > (last.margin or -1.0):
            last, box = r, label
        if r.success:
            break
        if solver == "CLARABEL" and r.solver_status not in SOLVER_OK:
            inaccurate.append((label, hw))
        if lazy:  # the default box failed: the other boxes now, in candidate_boxes' order, before any SCS retry
            lazy = False
            rest = candidate_boxes(pwa)[1:]
            boxes += rest
            plan = [(b, "CLARABEL") for b in rest] + plan
        if not plan and fallback and inaccurate:
            plan = [(b, "SCS") for b in inaccurate]
            inaccurate = []
            fallback = False
    from dataclasses import replace

    assert last is not None
    msg = last.message if last.success or len(boxes) == 1 else (
        f"no certificate on any of {len(boxes)} boxes ({', '.join(b for b, _ in boxes)}); last: {last.message}")
    interp = last.interpretation + ((f"box '{box}' of {len(boxes)} tried ({', '.join(b for b, _ in boxes)})",)
                                    if len(boxes) > 1 else ())
    return replace(last, message=msg, box=box, boxes_tried=tuple(tried), interpretation=interp,
                   seconds=time.perf_counter() - t0)


def synthesize_on_box(pwa: Any, *, variant: str = "pwq", half_widths: dict[str, float] | None = None,
                      gainset: Any = None, exclude_transitions: bool = True, phase2: bool = True,
                      solver: str = "CLARABEL") -> DiscreteSynthesis:
    """Discrete PWQ (or common quadratic) Lyapunov synthesis for a :class:`~ppmc_verify.sampled.pwa.SampledPWA`
    on one box (``half_widths``).

    Parameters
    ----------
    pwa : the sampled map (cells, scaled here).
    variant : ``"pwq"`` (one P_c per cell) or ``"common"`` (one quadratic form).
    half_widths : the box (state name -> R_i); default :func:`default_half_widths`.
    gainset : the gain set the map was built from (written into the certificate; required).
    exclude_transitions : drop the transitions an LP excludes inside the box (their Farkas multipliers go
        into the certificate); ``False`` keeps an LMI for every pair (the naive reference of the benchmark).
    solver : ``"CLARABEL"`` (default) or ``"SCS"`` (the fallback of :func:`synthesize_sampled`); only the
        status ``optimal`` counts, and the exact check decides either way.
    """
    import cvxpy as cp

    from ppmc_verify.checker.discrete import check as check_sampled

    t0 = time.perf_counter()
    if variant not in ("pwq", "common"):
        raise ValueError(f"variant = {variant!r}: must be 'pwq' or 'common'")
    Rd = default_half_widths(pwa) if half_widths is None else dict(half_widths)
    R = np.array([float(Rd[s]) for s in pwa.states])
    Rq = [to_q(r, 10**6) for r in R]
    R = np.array([float(r) for r in Rq])
    n = pwa.n
    N = n + 1
    S = np.append(R, 1.0)
    cells = pwa.cells
    nc = len(cells)
    # the map the checker will see: midpoints of its own enclosure (so the stored Phitilde is as close as it gets)
    gsd = gainset.normalised()
    _, exact_cells, _ = exact_sampled_map(gsd, pwa.options.to_dict())
    Phit_exact = [[[(e.lo + e.hi) / 2 for e in row] for row in ec.Phibar] for ec in exact_cells]
    Phit_q = [[[to_grid(x) for x in row] for row in M] for M in Phit_exact]
    radii = []
    for ec, M in zip(exact_cells, Phit_q):
        r = max(ec.Phibar[i][j].dist(M[i][j]) for i in range(N) for j in range(N))
        # stated radius: an upper bound with headroom, few digits; the checker recomputes its own
        radii.append(Fraction(-((-(r * 2 + Fraction(1, 10**30)) * 10**40) // 1), 10**40))
    Phih = [np.diag(1.0 / S) @ np.array([[float(x) for x in row] for row in M]) @ np.diag(S) for M in Phit_q]
    Ehat_exact = [[[x * (Rq[j] if j < n else 1) for j, x in enumerate(row)] for row in ec.rows] for ec in exact_cells]
    Eh = [np.array([[float(x) for x in row] for row in E]) for E in Ehat_exact]
    # row scaling (powers of two) for conditioning; multipliers are mapped back exactly
    rs = [np.array([pow2_row_scale(r) for r in E]) for E in Eh]
    Ehs = [E * k[:, None] for E, k in zip(Eh, rs)]
    box = np.vstack([np.hstack([-np.eye(n), np.ones((n, 1))]), np.hstack([np.eye(n), np.ones((n, 1))])])
    # transitions: LP exclusion
    trans_lmi: list[tuple[int, int]] = []
    excluded: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    for i in range(nc):
        for j in range(nc):
            G1full = np.vstack([Ehs[i], box])
            G2 = Ehs[j] @ Phih[i]
            val, lam, nu = _exclude(G1full, G2) if exclude_transitions else (0.0, None, None)
            if val < LP_INFEASIBLE_TOL:
                excluded[(i, j)] = (lam, nu)
            else:
                trans_lmi.append((i, j))
    o = 0
    # SDP
    P0 = cp.Variable((n, n), symmetric=True)
    Pv: list[Any] = []
    for c in range(nc):
        if c == o or variant == "common":
            Pv.append(cp.bmat([[P0, np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]]))
        else:
            Pv.append(cp.Variable((N, N), symmetric=True))
    m = cp.Variable()
    q = cp.Variable()
    tvar = cp.Variable()
    cons = [m >= tvar, q >= tvar, cp.abs(P0) <= 1, q <= 1]
    for c in range(nc):
        if c != o and variant != "common":
            cons.append(cp.abs(Pv[c]) <= 1)
    Wv: dict[int, Any] = {}
    I_n1 = np.diag(np.append(np.ones(n), 0.0))
    for c in range(nc):
        if c == o:
            cons.append(P0 - q * np.eye(n) - m * np.eye(n) >> 0)
            continue
        k = Ehs[c].shape[0]
        W = cp.Variable((k, k), symmetric=True)
        Wv[c] = W
        cons += [W >= 0, W <= 1]
        M = Pv[c] - Ehs[c].T @ W @ Ehs[c] - q * I_n1 - m * np.eye(N)
        cons.append(0.5 * (M + M.T) >> 0)
    Uv: dict[tuple[int, int], Any] = {}
    muv: dict[tuple[int, int], Any] = {}
    for (i, j) in trans_lmi:
        Ph = Phih[i]
        if i == o and j == o:
            A = Ph[:n, :n]
            D = A.T @ P0 @ A - P0
            cons.append(-0.5 * (D + D.T) - m * np.eye(n) >> 0)
            continue
        G = np.vstack([Ehs[i], Ehs[j] @ Ph])
        k = G.shape[0]
        U = cp.Variable((k, k), symmetric=True)
        mu = cp.Variable(n)
        Uv[(i, j)], muv[(i, j)] = U, mu
        cons += [U >= 0, U <= 1, mu >= 0, mu <= 1]
        boxq = cp.diag(cp.hstack([-mu, cp.sum(mu)]))
        D = Ph.T @ Pv[j] @ Ph - Pv[i] + G.T @ U @ G + boxq
        cons.append(-0.5 * (D + D.T) - m * np.eye(N) >> 0)
    prob = cp.Problem(cp.Maximize(tvar), cons)
    opts_solver = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 5000} if solver == "SCS" else {}
    try:
        prob.solve(solver=solver, **opts_solver)
        st = str(prob.status)
    except Exception as exc:  # noqa: BLE001 - a solver failure is a verdict input, reported
        st = f"solver_error ({type(exc).__name__})"
    if st in SOLVER_OK and tvar.value is not None and float(tvar.value) > MARGIN_MIN and phase2:
        # phase 2: the largest region of attraction at half the best margin (the margin stays positive)
        t1 = float(tvar.value)
        saved = {v: v.value for v in prob.variables()}
        p2 = cp.Problem(cp.Maximize(q), cons + [m >= 0.5 * t1])
        try:
            p2.solve(solver=solver, **opts_solver)
            st2 = str(p2.status)
        except Exception as exc:  # noqa: BLE001
            st2 = f"solver_error ({type(exc).__name__})"
        if st2 not in SOLVER_OK:  # keep phase 1's point: phase 2 only enlarges the level
            for v, val in saved.items():
                v.value = val
    secs = time.perf_counter() - t0
    base = dict(variant=variant, half_widths=tuple(R), transitions_lmi=len(trans_lmi),
                transitions_excluded=len(excluded), solver_status=st)
    interp = (f"domain: box |z_i| <= R_i with R = {dict(zip(pwa.states, (float(r) for r in R)))}",
              f"{len(trans_lmi)} transitions need a decrease LMI, {len(excluded)} excluded by an LP (Farkas) inside the box",
              "the map is the loop on the asymptotic envelope, reference at rest, no load")
    if st not in SOLVER_OK:
        return DiscreteSynthesis(status=Status.NOT_ESTABLISHED, message=f"solver status {st!r} (only 'optimal' counts)",
                                 seconds=secs, interpretation=interp, **base)
    tval = float(min(m.value, q.value)) if m.value is not None else float(tvar.value)
    if not tval > MARGIN_MIN:
        return DiscreteSynthesis(status=Status.NOT_ESTABLISHED, message=f"no positive margin: the best t = {tval:.3g} "
                                 f"(variant {variant}, this box); no discrete-time PWQ certificate of this form",
                                 margin=tval, seconds=secs, interpretation=interp, **base)
    # round to rationals, in the checker's row coordinates (undo the power-of-two row scaling exactly)
    P_val = [np.asarray(Pv[c].value if hasattr(Pv[c], "value") and Pv[c].value is not None else 0.0) for c in range(nc)]
    P0v = np.asarray(P0.value)
    P0v = 0.5 * (P0v + P0v.T)
    variables = {}
    for c in range(nc):
        if c == o or variant == "common":
            Pm = np.zeros((N, N))
            Pm[:n, :n] = P0v
        else:
            Pm = np.asarray(Pv[c].value)
            Pm = 0.5 * (Pm + Pm.T)
        variables[f"P{c}"] = _qmat(Pm)
    Wout = {}
    for c, W in Wv.items():
        Wout[str(c)] = qmat_scaled(np.clip(0.5 * (W.value + W.value.T), 0, None), rs[c])
    trans_out = []
    for (i, j) in trans_lmi:
        if i == o and j == o:
            trans_out.append({"from": i, "to": j, "kind": "lmi"})
            continue
        U = Uv[(i, j)].value
        k_sc = np.concatenate([rs[i], rs[j]])
        trans_out.append({"from": i, "to": j, "kind": "lmi", "U": qmat_scaled(np.clip(0.5 * (U + U.T), 0, None), k_sc),
                          "mu": [q_text(to_q(v)) for v in np.clip(muv[(i, j)].value, 0, None)]})
    for (i, j), (lam, nu) in sorted(excluded.items()):
        k_lam = np.concatenate([rs[i], np.ones(len(lam) - len(rs[i]))])
        trans_out.append({"from": i, "to": j, "kind": "infeasible",
                          "lambda": [q_text(to_q(v) * Fraction(float(k))) for v, k in zip(lam, k_lam)],
                          "nu": [q_text(to_q(v) * Fraction(float(k))) for v, k in zip(nu, rs[j])]})
    qv = to_q(min(float(q.value), 1.0) * (1 - 1e-9))
    from ppmc_verify.certificate.sampled import sampled_certificate  # the file's keys live in certificate/

    cert = sampled_certificate(gainset, pwa, variant=variant, Rq=Rq, Phit=Phit_q, radii=radii, variables=variables,
                               W=Wout, transitions=trans_out, q=qv, margin=to_q(float(m.value)), solver_status=st,
                               seconds=secs)
    from ppmc_verify.checker.dispatch import validate_schema

    vars_exact, margins_exact = validate_schema(cert)
    res = check_sampled(cert, vars_exact, margins_exact)
    secs = time.perf_counter() - t0
    cert["solver"]["time"] = secs
    if solver != "CLARABEL":
        import scs

        cert["solver"].update(name=solver, version=getattr(scs, "__version__", "unknown"))
    if not res.success:
        return DiscreteSynthesis(status=Status.NOT_ESTABLISHED, message=f"the rounded certificate fails the exact check "
                                 f"({res.failing}): {res.message}", certificate=cert, check=res, margin=float(m.value),
                                 roa_level=float(qv), seconds=secs, interpretation=interp, **base)
    return DiscreteSynthesis(status=Status.HOLDS, message=f"discrete-time {variant} certificate: exact check passed "
                             f"({len(res.checks)} checks), roa_level q = {float(qv):.4g} in the box",
                             certificate=cert, check=res, margin=float(m.value), roa_level=float(qv), seconds=secs,
                             interpretation=interp, solver=solver, **base)


__all__ = ["synthesize_sampled", "synthesize_on_box", "DiscreteSynthesis", "default_half_widths", "candidate_boxes",
           "exact_sampled_map",
           "reached_states"]
