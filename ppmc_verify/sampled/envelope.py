"""Envelope-violation counterexamples of the sampled loop (issue 12): a load within Assumption 1 under which
the error leaves the prescribed envelope of (7).

Envelope violation (kind ``"envelope violation"``)
--------------------------------------------------
A disturbance within Assumption 1 under which the sampled loop leaves the prescribed envelope
-p1_inf < e < p2_inf of (7) on the asymptotic envelope.  See :func:`verify_envelope_violation`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

from ppmc_verify.sampled.exact_map import ExactMapData
from ppmc_verify.sampled.intervals import box_slack, dyadic_data, propagate_boxes


ASSUMPTION1_TREATMENT = {
    True: ("the disturbance is the load part a = -T_L/J_true of the lumped d of (4); with the inertia mismatch the "
           "rest of d (the (K_t/J_true - K_t/J) i_q term) jumps at every ZOH current step, so no finite delta1 exists "
           "for it (docs/sampled-data.md): it is left out of the bound, the plant still contains it"),
    False: "nominal inertia: the lumped d of (4) is exactly the load part a = -T_L/J (friction matched), bounded as stated",
}


def load_columns_exact(gainset: Any, opts: dict[str, Any]) -> tuple[list[list[Fraction]], list[list[Fraction]]]:
    """Midpoints and radii (rationals) of the load columns D of :func:`ppmc_verify.sampled.pwa.load_columns`.

    Rigorous: E_j(beta_true h) enclosed by the checker's Taylor series with remainder
    (:func:`ppmc_verify.checker.discrete.series_enclosure`), the exact-hold observer's e^{-L h} likewise,
    everything else rational from the gain set (the same numbers :func:`~ppmc_verify.checker.discrete.sampled_map`
    re-derives).  Chosen over an arb matrix exponential: the columns are three scalar series, and the
    same enclosure code is already trusted by the checker.
    """
    from ppmc_verify.checker.discrete import Iv, parse_options, series_enclosure, state_names
    from ppmc_verify.checker.parse import frac

    o = parse_options(opts)
    g = gainset.normalised() if hasattr(gainset, "normalised") else gainset

    def num(path: str) -> Fraction:
        node = g
        for k in path.split("."):
            node = node[k]
        return frac(node, path)

    J, B = num("plant.J"), num("plant.B")
    Jt = (1 + num("plant.inertia_error")) * J if o["inertia_mismatch"] else J
    beta, betat = B / J, B / Jt
    L = num("controller.L")
    h = 1 / o["rate_hz"]
    x = betat * h
    e1, e2, e3 = (series_enclosure(x, j) for j in (1, 2, 3))
    dx1 = [h * h * e2, h * h * h * e3]
    dx2 = [h * e1, h * h * e2]
    dw = dx2 if o["velocity"] == "exact" else [c * (1 / h) for c in dx1]
    df = [c * (-beta) for c in dw]
    od = o["observer_discretisation"]
    if od == "euler":
        phi, w = Iv(1 - L * h), Fraction(0)
    elif od == "exact-hold":
        phi, w = series_enclosure(L * h, 0), Fraction(1, 2)
    else:
        a = L * h / 2
        phi, w = Iv((1 - a) / (1 + a)), Fraction(1, 2)
    ddh = [(1 - phi) * (cw * (1 / h) - cf * w) for cw, cf in zip(dw, df)]
    cols = {"x1": dx1, "x2": dx2, "w_meas": dw, "d_hat": ddh}
    rows = [cols.get(sname, [Iv(0), Iv(0)]) for sname in state_names(o)]
    mid = [[(c.lo + c.hi) / 2 for c in row] for row in rows]
    rad = [[(c.hi - c.lo) / 2 for c in row] for row in rows]
    return mid, rad


@dataclass(frozen=True)
class EnvelopeClaim:
    """From the equilibrium z_0 = 0 with a(0) = 0: load acceleration a(t) piecewise linear through the knots
    ``a`` (a_0 .. a_N at t_0 .. t_N, one per sample), the trajectory in cells ``cells`` (c_0 .. c_{N-1}),
    and x1 = e at t_N strictly outside (-p1_inf, p2_inf)."""

    a: tuple[Fraction, ...]
    cells: tuple[int, ...]


@dataclass(frozen=True)
class EnvelopeCheck:
    ok: bool
    message: str
    e_final: tuple[Fraction, Fraction] | None = None  # enclosure [lo, hi] of e(t_N)
    max_abs_d: Fraction | None = None
    max_abs_d_dot: Fraction | None = None


def verify_envelope_violation(data: ExactMapData, D: Any, Dr: Any, claim: EnvelopeClaim, *, rate: Fraction,
                              delta0: Fraction, delta1: Fraction, p1_inf: Fraction, p2_inf: Fraction) -> EnvelopeCheck:
    """Check an envelope-violation witness exactly.

    1. Assumption 1 for the piecewise linear a(t): |a_k| <= delta0 at every knot (so everywhere: |a| is
       maximal at knots) and |a_{k+1} - a_k| <= delta1 h (a is Lipschitz with constant delta1, a' exists
       but at the knots and |a'| <= delta1); a_0 = 0 (the equilibrium z_0 = 0 is at rest with it);
    2. interval propagation of z_{k+1} = Phi_{c_k} z_k + gamma_{c_k} + D [a_k, (a_{k+1} - a_k)/h] with the
       enclosures of Phi (r_c) and of D (Dr), every box strictly inside its cell c_k;
    3. the box of z_N: x1 > p2_inf or x1 < -p1_inf strictly (the envelope of (7) at p_i = p_i_inf).
    """
    a = claim.a
    N = len(claim.cells)
    if len(a) != N + 1:
        return EnvelopeCheck(False, f"the profile has {len(a)} knots for {N} steps (needs N + 1)")
    h = 1 / Fraction(rate)
    if a[0] != 0:
        return EnvelopeCheck(False, f"a_0 = {float(a[0]):.4g}: the witness starts at rest (a_0 = 0)")
    ma = max(abs(x) for x in a)
    md = max((abs(a[k + 1] - a[k]) / h for k in range(N)), default=Fraction(0))
    if ma > delta0:
        return EnvelopeCheck(False, f"|d| reaches {float(ma):.6g} > delta0 = {float(delta0):.6g}: outside Assumption 1")
    if md > delta1:
        return EnvelopeCheck(False, f"|d'| reaches {float(md):.6g} > delta1 = {float(delta1):.6g}: outside Assumption 1")
    inputs = [(a[k], (a[k + 1] - a[k]) / h) for k in range(N)]
    boxes = propagate_boxes(data, [Fraction(0)] * data.n, claim.cells, inputs=inputs, D=D, Dr=Dr)
    for k, c in enumerate(claim.cells):
        for row in data.rows[c]:
            s = box_slack(row, boxes[k])
            if not s > 0:
                return EnvelopeCheck(False, f"step {k}: the state is not strictly inside its cell {data.names[c]} "
                                     f"(row value {float(s):.3g})", max_abs_d=ma, max_abs_d_dot=md)
    m, rho = boxes[N][0][0], boxes[N][1][0]
    lo, hi = m - rho, m + rho
    if lo > p2_inf or hi < -p1_inf:
        return EnvelopeCheck(True, f"verified: after {N} samples e lies in [{float(lo):.6g}, {float(hi):.6g}] rad, "
                             f"strictly outside (-{float(p1_inf):.4g}, {float(p2_inf):.4g}); |d| <= {float(ma):.6g}, "
                             f"|d'| <= {float(md):.6g}", (lo, hi), ma, md)
    return EnvelopeCheck(False, f"e(t_N) in [{float(lo):.6g}, {float(hi):.6g}] rad is not strictly outside the envelope "
                         f"(-{float(p1_inf):.4g}, {float(p2_inf):.4g})", (lo, hi), ma, md)


@dataclass(frozen=True, kw_only=True)
class EnvelopeSearch:
    """What the envelope-violation search did and found (budget and closest approach are evidence)."""

    claim: EnvelopeClaim | None
    check: EnvelopeCheck | None
    profiles: int
    horizons: tuple[int, ...]
    best_ratio: float
    best_e: float
    seconds: float
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"profiles": self.profiles, "horizons": list(self.horizons), "best_abs_e_over_p_inf": self.best_ratio,
                "best_abs_e": self.best_e, "seconds": self.seconds, "message": self.message,
                "found": self.claim is not None}


def _slope_rows(N: int) -> Any:
    """Rows 2k, 2k+1 of the slope constraints +-(a_{k+1} - a_k) <= delta1 h on the knots a_1..a_N (a_0 = 0), as a
    sparse matrix: two nonzeros a row, where the dense form has 2 N^2 entries (copied again by linprog); HiGHS
    receives the same column-compressed entries either way."""
    from scipy.sparse import csc_array

    rows = np.concatenate([np.arange(2 * N), np.arange(2, 2 * N)])
    cols = np.concatenate([np.repeat(np.arange(N), 2), np.repeat(np.arange(N - 1), 2)])
    vals = np.concatenate([np.tile([1.0, -1.0], N), np.tile([-1.0, 1.0], N - 1)])
    return csc_array((vals, (rows, cols)), shape=(2 * N, N))


def _lp_profile(Phi0: np.ndarray, D: np.ndarray, N: int, h: float, d0: float, d1: float, sign: int) -> np.ndarray | None:
    """Knots a_0 = 0, a_1..a_N maximising sign * x1_N of the linear (origin) cell from z = 0 (scipy HiGHS; a search)."""
    from scipy.optimize import linprog

    n = Phi0.shape[0]
    lam = np.zeros(n)
    lam[0] = 1.0
    cs = np.zeros((N, 2))
    for k in range(N - 1, -1, -1):
        cs[k] = lam @ D
        lam = lam @ Phi0
    # x1_N = sum_k cs[k,0] a_k + cs[k,1] (a_{k+1} - a_k)/h; variables a_1..a_N
    c = np.zeros(N + 1)
    for k in range(N):
        c[k] += cs[k, 0] - cs[k, 1] / h
        c[k + 1] += cs[k, 1] / h
    obj = -sign * c[1:]
    b = np.full(2 * N, d1 * h)
    res = linprog(obj, A_ub=_slope_rows(N), b_ub=b, bounds=[(-d0, d0)] * N, method="highs")
    if res.status != 0:  # every solver result is checked; anything but optimal is no candidate
        return None
    return np.concatenate([[0.0], res.x])


def _ramp_profile(N: int, h: float, d0: float, d1: float, sign: int) -> np.ndarray:
    t = np.arange(N + 1) * h
    return sign * np.minimum(d1 * t, d0)


def _rational_profile(a: np.ndarray, h: Fraction, d0: Fraction, d1: Fraction) -> tuple[Fraction, ...]:
    """Round a float profile to rationals that satisfy the bounds exactly (slopes clipped, then values)."""
    out = [Fraction(0)]
    smax = d1 * h
    steps: dict[float, Fraction] = {}  # the profiles repeat few slopes (+-d1 h, 0): each parsed once
    for k in range(1, len(a)):
        df = float(a[k] - a[k - 1])
        if df == 0.0:  # the held value: out[-1] is inside [-d0, d0] already
            out.append(out[-1])
            continue
        step = steps.get(df)
        if step is None:
            step = steps[df] = max(-smax, min(smax, Fraction(f"{df:.7g}")))
        out.append(max(-d0, min(d0, out[-1] + step)))
    return tuple(out)


def search_envelope_violation(pwa: Any, data: ExactMapData, gainset: Any, *, horizons: Sequence[int] | None = None,
                              hold: int = 2) -> EnvelopeSearch:
    """Search a disturbance within Assumption 1 that drives e out of the envelope, and verify it.

    Candidates (floats): the LP-optimal knot sequences for the linear origin cell (maximise +-x1_N, every
    horizon N) and the ramp-and-hold profiles (slope delta1 to +-delta0), each continued by holding its
    last value for ``hold`` x N samples; each runs through the float PWA map with the load columns, and
    the first exit of the envelope, if any, is verified by :func:`verify_envelope_violation`.
    """
    from ppmc_verify.sampled.pwa import load_columns

    t0 = time.perf_counter()
    gsd = gainset.normalised()
    lp = pwa.params
    o = pwa.options
    h = o.h
    hq = 1 / Fraction(o.rate)
    d0q, d1q = Fraction(str(gsd["disturbance"]["delta0"])), Fraction(str(gsd["disturbance"]["delta1"]))
    p1q = Fraction(str(gsd["performance"]["p1"]["p_inf"]))
    p2q = Fraction(str(gsd["performance"]["p2"]["p_inf"]))
    d0, d1 = float(d0q), float(d1q)
    D = load_columns(pwa)
    Phib = np.stack([c.Phibar for c in pwa.cells])
    Phis, gams = [P[:-1, :-1] for P in Phib], [P[:-1, -1] for P in Phib]
    if horizons is None:
        ramp = int(math.ceil(d0 / d1 / h))  # samples to reach delta0 at the largest slope
        horizons = tuple(sorted({max(4, int(x)) for x in (10, 40, 160, min(ramp + 20, 2000))}))
    Dq, Dr = load_columns_exact(gainset, o.to_dict())
    ddata = dyadic_data(data)
    best_ratio, best_e, profiles = 0.0, 0.0, 0
    rejected = ""
    for N in horizons:
        for sign in (1, -1):
            for kind in ("lp", "ramp"):
                a = _lp_profile(Phib[0][:-1, :-1], D, N, h, d0, d1, sign) if kind == "lp" else \
                    _ramp_profile(N, h, d0, d1, sign)
                if a is None:
                    continue
                a = np.concatenate([a, np.full(hold * N, a[-1])])
                profiles += 1
                aq = _rational_profile(a, hq, d0q, d1q)
                af = np.array([float(x) for x in aq])
                V = np.empty((len(af) - 1, 2))  # the load input of each step: (a_k, slope), elementwise as before
                V[:, 0], V[:, 1] = af[:-1], (af[1:] - af[:-1]) / h
                z = np.zeros(pwa.n)
                zb = np.ones(pwa.n + 1)
                cells, exit_k = [], None
                for k in range(len(af) - 1):
                    zb[:-1] = z
                    c = pwa.cell_of_bar(zb)
                    cells.append(c)
                    z = Phis[c] @ z + gams[c] + D @ V[k]
                    if not np.isfinite(z).all():
                        break
                    r = z[0] / lp.p2_inf if z[0] > 0 else -z[0] / lp.p1_inf
                    if r > best_ratio:
                        best_ratio, best_e = float(r), float(abs(z[0]))
                    if r > 1.0 + 1e-9:
                        exit_k = k + 1
                        break
                if exit_k is None:
                    continue
                claim = EnvelopeClaim(a=aq[:exit_k + 1], cells=tuple(cells[:exit_k]))
                chk = verify_envelope_violation(ddata, Dq, Dr, claim, rate=Fraction(o.rate), delta0=d0q, delta1=d1q,
                                                p1_inf=p1q, p2_inf=p2q)
                if chk.ok:
                    return EnvelopeSearch(claim=claim, check=chk, profiles=profiles, horizons=tuple(horizons),
                                          best_ratio=best_ratio, best_e=best_e, seconds=time.perf_counter() - t0,
                                          message=chk.message)
                rejected = chk.message
    msg = (f"no envelope violation: {profiles} disturbance profiles within Assumption 1 (LP-optimal for the linear "
           f"cell and ramp-and-hold, horizons {', '.join(map(str, horizons))} samples, each held {hold}x longer); "
           f"closest approach |e| = {best_e:.4g} rad = {100 * best_ratio:.3g}% of p_inf"
           + (f" (last rejected: {rejected})" if rejected else ""))
    return EnvelopeSearch(claim=None, check=None, profiles=profiles, horizons=tuple(horizons), best_ratio=best_ratio,
                          best_e=best_e, seconds=time.perf_counter() - t0, message=msg)


def load_scenario_of(claim: EnvelopeClaim, *, rate: float, J_true: float, start: float = 10.0, tail: int = 5,
                     name: str = "sampled-envelope-violation") -> tuple[Any, str]:
    """The replay scenario: T_L(t) = -J_true a(t - start), piecewise linear (collinear pieces merged), and its TOML."""
    from ppmc_verify.sim.scenarios import LoadProfile, Scenario

    h = 1.0 / rate
    a = [float(x) for x in claim.a]
    N = len(a) - 1
    starts, texts = [0.0], ["0"]
    k = 0
    while k < N:
        slope = a[k + 1] - a[k]
        m = k + 1
        while m < N and a[m + 1] - a[m] == slope:
            m += 1
        tk = start + k * h
        starts.append(tk)
        texts.append(f"{-J_true * a[k]!r} + {-J_true * slope / h!r}*(t - {tk!r})")
        k = m
    starts.append(start + N * h)
    texts.append(f"{-J_true * a[N]!r}")
    dur = (N + tail) * h
    scn = Scenario(name=name, duration=dur, load=LoadProfile(starts=tuple(starts), texts=tuple(texts)), theta0=0.0,
                   omega0=0.0, start_time=start, description="envelope-violation replay on the asymptotic envelope")
    toml = (f'name = "{name}"\nduration = {dur!r}\nstart = {start!r}\n[initial]\ntheta = 0.0\nomega = 0.0\n' +
            "".join(f'[[load]]\nfrom = {s!r}\ntorque = "{t}"\n' for s, t in zip(starts, texts)))
    return scn, toml


def replay_envelope(gainset: Any, pwa: Any, claim: EnvelopeClaim) -> dict[str, Any]:
    """Replay the witness in ``simulate``: the load profile as a scenario; the simulator's e must leave the envelope."""
    from ppmc_verify.theory.implementation import gainset_changes, options_gainset
    from ppmc_verify.sim.simulate import simulate

    o = pwa.options
    p = gainset.plant
    J_true = (1.0 + p.inertia_error) * p.J if o.inertia_mismatch else p.J
    scn, toml = load_scenario_of(claim, rate=o.rate, J_true=J_true)
    run = simulate(options_gainset(gainset, o), scn, "ppmc")
    N = len(claim.cells)
    lp = pwa.params
    e = np.asarray(run.e)
    out_idx = np.nonzero((e > lp.p2_inf) | (e < -lp.p1_inf))[0]
    first = int(out_idx[0]) if out_idx.size else None
    return {"replayed": bool(first is not None and first <= N + 1), "first_exit_sample": first,
            "e_at_exit": None if first is None else float(e[first]), "samples": N,
            "max_abs_e": float(np.nanmax(np.abs(e))), "max_abs_current": float(np.nanmax(np.abs(run.u_applied))),
            "note": (f"the simulator's e leaves the envelope at sample {first} (the map: sample {N})" if first is not None
                     else "the simulator's e stays inside the envelope"),
            "scenario_toml": toml, "load_segments": len(scn.load.starts), "gainset_changes": gainset_changes(o)}


def envelope_counterexample(gainset: Any, pwa: Any, data: ExactMapData, **kw: Any) -> tuple[dict[str, Any] | None,
                                                                                            EnvelopeSearch]:
    """Search, verify and replay an envelope violation; the ``sampled.counterexample`` dict (or None) and the search."""
    srch = search_envelope_violation(pwa, data, gainset, **kw)
    if srch.claim is None:
        return None, srch
    cl = srch.claim
    rp = replay_envelope(gainset, pwa, cl)
    # the float trajectory of the witness (map with the load columns) for the amplitudes and the states
    from ppmc_verify.sampled.pwa import load_columns

    D = load_columns(pwa)
    h = pwa.h
    a = [float(x) for x in cl.a]
    z = np.zeros(pwa.n)
    Zs, cur = [z], []
    for k, c in enumerate(cl.cells):
        cell = pwa.cells[c]
        cur.append(pwa.current(z))
        z = cell.Phi @ z + cell.gamma + D @ np.array([a[k], (a[k + 1] - a[k]) / h])
        Zs.append(z)
    Zs = np.array(Zs)
    names = []
    for c in cl.cells:
        if not names or names[-1] != pwa.cells[c].name:
            names.append(pwa.cells[c].name)
    lo, hi = srch.check.e_final
    cx = {"kind": "envelope violation", "period": None, "cells": names, "states": [Zs[0].tolist(), Zs[-1].tolist()],
          "amplitude": {"e": float(max(abs(lo), abs(hi))), "omega": float(np.max(np.abs(Zs[:, 1]))),
                        "current": float(max(abs(x) for x in cur))},
          "inside_envelope": False, "attracting": None, "verified": True, "message": srch.check.message,
          "steps": len(cl.cells), "e_final_enclosure": [float(lo), float(hi)],
          "disturbance": {"form": "piecewise linear a(t) through one knot per sample, a(0) = 0; T_L = -J_true a",
                          "knots": a, "max_abs_d": float(srch.check.max_abs_d),
                          "max_abs_d_dot": float(srch.check.max_abs_d_dot),
                          "delta0": float(gainset.disturbance.delta0), "delta1": float(gainset.disturbance.delta1),
                          "applies_to": ASSUMPTION1_TREATMENT[bool(pwa.options.inertia_mismatch)]},
          "replay": rp}
    return cx, srch


