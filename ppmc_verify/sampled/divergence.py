"""Divergence counterexamples of the sampled loop (issue 12): a verified unbounded trajectory.

Decided in exact rationals with the rigorous enclosure of the map (:mod:`ppmc_verify.sampled.exact_map`) and
the interval propagation of :mod:`ppmc_verify.sampled.intervals`; floats only search.

Divergence (kind ``"divergence"``)
----------------------------------
A proof that one trajectory is unbounded.  The claim: a start z_0 (exact, simulator-compatible),
a transient cell sequence c_0 .. c_{N-1}, and a cycle of p phases (S_i, c_i, g_i), S_i = cell c_i
intersected with extra rows (a polyhedron), g_i linear, and delta > 0.  Checked:

1. delta > 0; the boxes of z_0 .. z_{N-1} strictly inside their cells, the box of z_N strictly in S_0;
2. for every phase i and every z in S_i and every map within the enclosure (|Phi - A| <= r):
   z+ in S_{i+1} (indices mod p) and ``g_{i+1}(z+) - g_i(z) > delta``.

Both are "for all z in a polyhedron, a linear function is positive": the error term
``sum_j (|s|^T r)_j |zbar_j|`` is bounded by linear upper bounds ``|z_j| < U_j . zbar`` on S_i stated
in the claim and proved first; then ``{z in S_i : L(z) <= 0}`` is shown infeasible with the exact
rational simplex (:func:`ppmc_verify.checker.lp.feasible`, whose Farkas vector is re-verified).
With ``covering`` (the cells cover the space, as the sampled map's do) S_i need not lie in one cell:
it is proved disjoint from every cell whose enclosure differs from c_i's.
By induction z_{N + kp + i} in S_i and g(z_{N+m}) >= g_0(z_N) + m delta -> infinity; a linear
function is bounded on bounded sets, so ||z_k|| -> infinity: the sampled loop diverges from z_0.
(This is a discrete Lyapunov-type *instability* argument -- Chetaev's idea with a linear
function on an invariant polyhedron -- applied to the map of one DSP period of (24)-(27).)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

from ppmc_verify.sampled.exact_map import ExactMapData
from ppmc_verify.sampled.intervals import Q, box_slack, dyadic_data, infeasible, propagate_boxes


@dataclass(frozen=True)
class Phase:
    """One phase of a divergence claim: S = cell ``cell`` intersected with ``rows`` (each ``row . [z; 1] >= 0``),
    the growth function ``g`` (length n) and linear bounds |z_j| < U . [z; 1] on S (``abs_bounds``: (j, U))."""

    cell: int
    rows: tuple[tuple[Fraction, ...], ...]
    g: tuple[Fraction, ...]
    abs_bounds: tuple[tuple[int, tuple[Fraction, ...]], ...] = ()


@dataclass(frozen=True)
class DivergenceClaim:
    """z_0 = ``start``, cells ``transient`` for z_0 .. z_{N-1}, then z_N in S_0 and the ``cycle`` of phases."""

    start: tuple[Fraction, ...]
    transient: tuple[int, ...]
    cycle: tuple[Phase, ...]
    delta: Fraction


@dataclass(frozen=True)
class DivergenceCheck:
    ok: bool
    message: str
    entry_index: int | None = None
    g_entry: Fraction | None = None
    min_slack: Fraction | None = None


def _phase_rows(data: ExactMapData, ph: Phase, covering: bool = False) -> list[tuple[Fraction, ...]]:
    own = [] if covering else [tuple(r) for r in data.rows[ph.cell]]
    return own + [tuple(r) for r in ph.rows]


def _same_map(data: ExactMapData, c: int, d: int) -> bool:
    return data.A[c] == data.A[d] and data.r[c] == data.r[d]


def _error_bound(data: ExactMapData, c: int, s: Sequence[Fraction], bounds: dict[int, tuple[Fraction, ...]],
                 what: str) -> tuple[list[Fraction] | None, str]:
    """Linear upper bound (over [z; 1]) of |s . (Phibar - A_c) [z; 1]| on a phase with ``bounds``."""
    n = data.n
    r = data.r[c]
    w = [sum((abs(s[i]) * r[i][j] for i in range(n)), Q(0)) for j in range(n + 1)]
    out = [Q(0)] * n + [w[n]]
    for j in range(n):
        if w[j] == 0:
            continue
        if j not in bounds:
            return None, f"{what}: the enclosure radius acts on coordinate {j} but the claim states no bound on |z_{j}|"
        out = [o + w[j] * u for o, u in zip(out, bounds[j])]
    return out, ""


def verify_divergence(data: ExactMapData, claim: DivergenceClaim, *, covering: bool = False) -> DivergenceCheck:
    """Check a divergence claim exactly (module docstring, "Divergence"); every failure says which hypothesis.

    ``covering``: the caller asserts that the closed cells cover the state space (true for the sampled
    map: the law's decision tree x the saturation branch).  Then S_i need not lie in one cell: it is
    proved disjoint from every cell whose enclosure (A, r) differs from that of c_i (exact LP each), so
    every z in S_i is mapped by a matrix within that enclosure -- e.g. a saturated phase may cross the
    region faces (Omega0/1/2 sat+ are one affine map).  Without it S_i lies in cell c_i by construction.
    """
    n = data.n
    if not claim.delta > 0:
        return DivergenceCheck(False, f"delta = {claim.delta}: the growth per step must be > 0")
    if not claim.cycle:
        return DivergenceCheck(False, "the claim has no invariant phase")
    if len(claim.start) != n or any(len(p.g) != n for p in claim.cycle):
        return DivergenceCheck(False, "dimension mismatch between the claim and the map")
    N = len(claim.transient)
    boxes = propagate_boxes(data, claim.start, claim.transient)
    slack_min: Fraction | None = None
    for k, c in enumerate(claim.transient):
        for row in data.rows[c]:
            s = box_slack(row, boxes[k])
            slack_min = s if slack_min is None else min(slack_min, s)
            if not s > 0:
                return DivergenceCheck(False, f"step {k} of the trajectory is not strictly inside its cell "
                                       f"{data.names[c]} (row value {float(s):.3g})")
    for row in _phase_rows(data, claim.cycle[0], covering):
        s = box_slack(row, boxes[N])
        if not s > 0:
            return DivergenceCheck(False, f"z_{N} is not strictly inside S_0 (cell {data.names[claim.cycle[0].cell]}; "
                                   f"row value {float(s):.3g})")
    p = len(claim.cycle)
    for i, ph in enumerate(claim.cycle):
        nxt = claim.cycle[(i + 1) % p]
        S = _phase_rows(data, ph, covering)
        if covering:
            for c in range(len(data.A)):
                if not _same_map(data, c, ph.cell) and not infeasible(S + [tuple(r) for r in data.rows[c]], n):
                    return DivergenceCheck(False, f"phase {i}: S_{i} meets cell {data.names[c]}, whose map differs "
                                           f"from that of {data.names[ph.cell]}")
        bounds = {j: tuple(U) for j, U in ph.abs_bounds}
        for j, U in bounds.items():
            if len(U) != n + 1 or not 0 <= j < n:
                return DivergenceCheck(False, f"phase {i}: a bound on |z_{j}| has the wrong size")
            e = [Q(int(k == j)) for k in range(n)] + [Q(0)]
            for sgn in (1, -1):
                # |z_j| < U . zbar on S: {z in S : sgn z_j - U . zbar >= 0} is empty
                if not infeasible(S + [tuple(sgn * a - u for a, u in zip(e, U))], n):
                    return DivergenceCheck(False, f"phase {i}: the stated bound on |z_{j}| does not hold on S_{i}")
        A = data.A[ph.cell]
        for t, s in enumerate(_phase_rows(data, nxt, covering)):
            err, why = _error_bound(data, ph.cell, s, bounds, f"phase {i}")
            if err is None:
                return DivergenceCheck(False, why)
            L = [sum((s[a] * A[a][j] for a in range(n + 1)), Q(0)) - err[j] for j in range(n + 1)]
            if not infeasible(S + [tuple(-x for x in L)], n):
                return DivergenceCheck(False, f"S_{i} is not invariant: its image may leave S_{(i + 1) % p} (row {t} of "
                                       f"cell {data.names[nxt.cell]} and the phase)")
        gn = list(nxt.g) + [Q(0)]
        err, why = _error_bound(data, ph.cell, gn, bounds, f"phase {i}")
        if err is None:
            return DivergenceCheck(False, why)
        L = [sum((gn[a] * A[a][j] for a in range(n + 1)), Q(0)) - (ph.g[j] if j < n else claim.delta) - err[j]
             for j in range(n + 1)]
        if not infeasible(S + [tuple(-x for x in L)], n):
            return DivergenceCheck(False, f"phase {i}: the increment g_{(i + 1) % p}(z+) - g_{i}(z) > delta = "
                                   f"{float(claim.delta):.3g} is not proved on S_{i}")
    m0 = boxes[N][0]
    g0 = sum((a * b for a, b in zip(claim.cycle[0].g, m0)), Q(0)) - sum(
        (abs(a) * rr for a, rr in zip(claim.cycle[0].g, boxes[N][1])), Q(0))
    return DivergenceCheck(True, f"verified: from z_{N} (after {N} steps strictly inside their cells) the trajectory "
                           f"stays in a cycle of {p} invariant polyhedra and g grows by more than "
                           f"{float(claim.delta):.3g} per step", N, g0, slack_min)


@dataclass(frozen=True, kw_only=True)
class DivergenceSearch:
    """What the divergence search did and found (the budget is part of the evidence)."""

    claim: DivergenceClaim | None
    check: DivergenceCheck | None
    starts: int
    steps: int
    diverging: int
    tried: int
    seconds: float
    message: str
    growing: int | None = None  # the coordinate g follows
    rejected: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {"starts": self.starts, "steps": self.steps, "diverging": self.diverging, "claims_tried": self.tried,
                "seconds": self.seconds, "message": self.message, "found": self.claim is not None}


def _q(x: float, digits: int = 9) -> Fraction:
    return Fraction(f"{float(x):.{digits}g}")


def _periodic_tail(C: np.ndarray, max_period: int = 4) -> tuple[int, int] | None:
    """(p, t0): the smallest period p of the cell tail and the first index from which it repeats."""
    K = len(C)
    for p in range(1, max_period + 1):
        if K < 3 * p + 2:
            continue
        t0 = K - p
        while t0 - 1 >= 0 and C[t0 - 1] == C[t0 - 1 + p]:
            t0 -= 1
        if K - t0 >= 3 * p + 2:
            return p, t0
    return None


def _functionals(data: ExactMapData, cells: Sequence[int], j: int) -> list[list[np.ndarray]]:
    """Per phase: the raw coordinates but j, and the real left eigenvectors l of the cycle's linear part
    (|lambda| < 1 or = 1), transported forward (l Phi_{p-1} ... Phi_i at phase i): directions in which the
    cycle contracts or is neutral, so that slabs (or slowly opening cones) along them can be invariant."""
    n = data.n
    Phis = [np.array([[float(x) for x in row[:n]] for row in data.A[c][:n]]) for c in cells]
    p = len(cells)
    M = np.eye(n)
    for P in Phis:
        M = P @ M
    out = [[np.eye(n)[a] for a in range(n) if a != j] for _ in range(p)]
    lam, V = np.linalg.eig(M.T)
    for k in range(n):
        if abs(lam[k].imag) > 1e-12 or not 1e-9 < abs(lam[k]) <= 1.0 + 1e-12:
            continue
        l0 = np.real(V[:, k])
        l0 = l0 / np.max(np.abs(l0))
        for i in range(p):
            T = np.eye(n)
            for P in Phis[i:]:
                T = P @ T
            li = l0 @ T
            if np.count_nonzero(np.abs(li) > 1e-12 * np.max(np.abs(li))) > 1:  # a unit vector is a raw coordinate
                out[i].append(li / np.max(np.abs(li)))
    return out


def _claims_for(Z: np.ndarray, C: np.ndarray, data: ExactMapData, j: int) -> list[DivergenceClaim]:
    """Candidate claims following coordinate j along the float trajectory Z (z_0 .. z_K), cells C."""
    n = data.n
    K = len(C)
    pt = _periodic_tail(C)
    if pt is None:
        return []
    p, t0 = pt
    cyc_cells = [int(C[K - p + i]) for i in range(p)]
    funcs = _functionals(data, cyc_cells, j)
    out = []
    fit_from = t0 + (K - t0) // 2
    sig = [1 if Z[K - p + i, j] >= 0 else -1 for i in range(p)]  # sign of phase i (index K - p + i)

    def phase_of(k: int) -> int:
        return (k - (K - p)) % p

    y = np.array([sig[phase_of(k)] * Z[k, j] for k in range(K)])
    inc = np.diff(y[fit_from:K])
    if len(inc) == 0 or not np.all(inc > 0):
        return []
    for theta, cone in ((1.0, False), (1.0, True), (16.0, False), (16.0, True), (1000.0, False)):
        # entry: from here on y is increasing; the lower bound M is half the entry's y
        N = fit_from
        M = 0.5 * float(np.min(y[N:K]))
        if not M > 0:
            return out
        delta = 0.25 * float(np.min(inc))
        # pass 1: per phase and functional, the centre m0, the tie rho to y and the residual
        stats: list[list[tuple[float, float, float] | None]] = []
        for i in range(p):
            ks = [k for k in range(N, K) if phase_of(k) == i]
            yk = y[ks]
            ys = float(np.max(np.abs(yk)))  # y spans many decades: fit against y / max y
            row_stats: list[tuple[float, float, float] | None] = []
            for fa in funcs[i]:
                raw = np.count_nonzero(fa) == 1
                za = Z[ks] @ np.array([float(_q(x, 12)) for x in fa])
                X = np.column_stack([np.ones(len(ks)), yk / ys])
                coef = np.linalg.lstsq(X, za, rcond=None)[0] if len(ks) >= 2 else np.array([za[0], 0.0])
                m0, rho = float(coef[0]), float(coef[1]) / ys
                res = float(np.max(np.abs(za - m0 - rho * yk)))
                if not cone:  # a slab: the coordinate is bounded, not tied to y
                    if not raw and abs(rho) * float(np.ptp(yk)) > 0.1 * (abs(m0) + res + 1e-12):
                        row_stats.append(None)  # a direction that grows with y: no slab along it
                        continue
                    m0, rho = 0.5 * float(np.max(za) + np.min(za)), 0.0
                    res = 0.5 * float(np.ptp(za))
                row_stats.append((m0, rho, res))
            stats.append(row_stats)
        # one width per functional for all phases (a phase's slab must fit into the next one's)
        nf = len(funcs[0])
        width = []
        for f_ in range(nf):
            got = [st[f_] for st in stats if st[f_] is not None]
            width.append(theta * max((2.0 * r_ + 1e-7 * (1.0 + abs(m_))) for m_, _, r_ in got) if got else None)
        phases = []
        for i in range(p):
            rows, bounds = [], []
            g = tuple(Q(sig[i]) if a == j else Q(0) for a in range(n))
            ej = [Q(0)] * (n + 1)
            ej[j] = Q(sig[i])
            rows.append(tuple(ej[:n]) + (-_q(M, 6),))  # sig z_j >= M
            bounds.append((j, tuple(ej[:n]) + (_q(1e-9 * M + 1e-12, 3),)))
            for f_, fa in enumerate(funcs[i]):
                if stats[i][f_] is None or width[f_] is None:
                    continue
                m0, rho, _ = stats[i][f_]
                raw = int(np.argmax(np.abs(fa))) if np.count_nonzero(fa) == 1 else None
                fq = [_q(x, 12) for x in fa]
                # raw coordinates get 20x wider slabs than the eigen-directions: where the eigen-rows bound them
                # the raw rows are then implied (so invariant) and only serve the |z_j| bounds
                w = width[f_] * (20.0 if raw is not None and len(funcs[i]) > n - 1 else 1.0)
                kap = theta * (0.01 * abs(rho) + 1e-3 * w / M) if cone else 0.0
                # |z_a - m0 - rho y| <= w + kap y, y = sig z_j
                base = list(fq) + [Q(0)]
                qm, qr, qw, qk = _q(m0), _q(rho), _q(w, 4), _q(kap, 4)
                yrow = [Q(0)] * (n + 1)
                yrow[j] = Q(sig[i])
                # up: w + kap y - (z_a - m0 - rho y) >= 0;  lo: w + kap y + (z_a - m0 - rho y) >= 0
                up = [-base[t] + (qk + qr) * yrow[t] for t in range(n + 1)]
                up[n] += qw + qm
                lo = [base[t] + (qk - qr) * yrow[t] for t in range(n + 1)]
                lo[n] += qw - qm
                rows += [tuple(up), tuple(lo)]
                if raw is not None:
                    # |z_a| <= |m0| + w + (|rho| + kap) y (+ a little so that the bound is strict)
                    U = [(abs(qr) + qk) * yrow[t] for t in range(n + 1)]
                    U[n] = abs(qm) + qw + _q(1e-9 * (1 + abs(m0)), 3)
                    bounds.append((raw, tuple(U)))
            phases.append(Phase(cell=int(C[K - p + i]), rows=tuple(rows), g=g, abs_bounds=tuple(bounds)))
        # rotate so that phase 0 is the phase of index N
        r0 = phase_of(N)
        cyc = tuple(phases[(r0 + i) % p] for i in range(p))
        start = tuple(Q(float(x)) for x in Z[0])
        out.append(DivergenceClaim(start=start, transient=tuple(int(c) for c in C[:N]), cycle=cyc,
                                   delta=_q(delta, 3)))
    return out


def _float_iterate(pwa: Any, data: ExactMapData, Z0: np.ndarray, steps: int, cap: float = 1e200):
    """States (N, steps+1, n) and cells (N, steps) of the float map (midpoints); NaN past ``cap``."""
    Ph = np.stack([np.array([[float(x) for x in row] for row in A]) for A in data.A])
    Z = np.array(Z0, dtype=float)
    N, n = Z.shape
    outZ = np.full((N, steps + 1, n), np.nan)
    outC = np.full((N, steps), -1, dtype=int)
    outZ[:, 0] = Z
    alive = np.ones(N, bool)
    for k in range(steps):
        alive &= np.all(np.isfinite(Z), axis=1) & (np.max(np.abs(np.nan_to_num(Z, nan=np.inf)), axis=1) < cap)
        if not alive.any():
            break
        Zs = np.where(alive[:, None], Z, 0.0)
        Cc = pwa.cells_of(Zs)
        M = Ph[Cc]
        Zn = np.einsum("nij,nj->ni", M[:, :-1, :-1], Zs) + M[:, :-1, -1]
        Zn[~alive] = np.nan
        outC[alive, k] = Cc[alive]
        outZ[:, k + 1] = Zn
        Z = Zn
    return outZ, outC


def search_divergence(pwa: Any, data: ExactMapData, starts: np.ndarray, *, steps: int = 600,
                      max_candidates: int = 3, growth: float = 50.0, covering: bool = False) -> DivergenceSearch:
    """Find and verify a divergence claim (module docstring) from the float trajectories of ``starts``.

    ``pwa``: a SampledPWA or TextbookMap (``iterate_batch``).  A trajectory is a candidate when its
    largest coordinate grows by ``growth`` (or overflows); claims follow each coordinate that grows
    monotonically on the periodic cell tail.  Only :func:`verify_divergence` decides.
    """
    t0 = time.perf_counter()
    starts = np.asarray(starts, dtype=float)
    if len(starts) == 0:
        return DivergenceSearch(claim=None, check=None, starts=0, steps=steps, diverging=0, tried=0,
                                seconds=0.0, message="no starts")
    Z, C = _float_iterate(pwa, data, starts, steps)
    sizes = []
    for i in range(Z.shape[0]):
        fin = np.all(np.isfinite(Z[i]), axis=1)
        K = int(np.argmin(fin)) - 1 if not np.all(fin) else Z.shape[1] - 1
        big = float(np.max(np.abs(Z[i, K])))
        if K >= 8 and big > growth * (1.0 + float(np.max(np.abs(Z[i, 0])))):
            sizes.append((K, i))
    ddata = dyadic_data(data)
    tried = 0
    rejected: list[str] = []
    # shortest blow-ups first: the transient to verify is shortest there
    for K, i in sorted(sizes)[:max_candidates]:
        # keep the growth below the float range the search trusts and the transient short
        Zi, Ci = Z[i, :K + 1], C[i, :K]
        last = np.abs(Zi[-1]) / (1.0 + np.max(np.abs(Zi[: max(1, K // 4)]), axis=0))
        for j in np.argsort(-last):
            for claim in _claims_for(Zi, Ci, ddata, int(j)):
                tried += 1
                chk = verify_divergence(ddata, claim, covering=covering)
                if chk.ok:
                    return DivergenceSearch(claim=claim, check=chk, starts=len(starts), steps=steps,
                                            diverging=len(sizes), tried=tried, seconds=time.perf_counter() - t0,
                                            message=chk.message, growing=int(j), rejected=tuple(rejected))
                rejected.append(chk.message)
    msg = (f"no verified divergence: {len(sizes)} of {len(starts)} trajectories grow by {growth:g}x in {steps} steps, "
           f"{tried} claims tried" + (f" (last rejection: {rejected[-1]})" if rejected else ""))
    return DivergenceSearch(claim=None, check=None, starts=len(starts), steps=steps, diverging=len(sizes), tried=tried,
                            seconds=time.perf_counter() - t0, message=msg, rejected=tuple(rejected))


# ---------------------------------------------------------------- envelope violation


def large_starts(pwa: Any, count: int = 20, seed: int = 1) -> np.ndarray:
    """Simulator-compatible initial states far outside the envelope (|e| up to 30 p_inf, |omega| up to 30 x the
    velocity one sample of full current gives): where a divergence, if any, shows first."""
    rng = np.random.default_rng(seed)
    lp = pwa.params
    pinf = max(lp.p1_inf, lp.p2_inf)
    w = 30.0 * lp.b_true * lp.i_max / pwa.options.rate
    return np.array([pwa.initial_state(rng.uniform(-30 * pinf, 30 * pinf), rng.uniform(-w, w)) for _ in range(count)])


def divergence_counterexample(gainset: Any, pwa: Any, data: ExactMapData, *, starts: int = 20, steps: int = 600,
                              replay_steps: int = 50) -> tuple[dict[str, Any] | None, DivergenceSearch]:
    """Search, verify and replay a divergence; the ``sampled.counterexample`` dict (or None) and the search."""
    # the sampled map's closed cells cover the state space (decision tree x saturation branch)
    srch = search_divergence(pwa, data, large_starts(pwa, starts), steps=steps, covering=True)
    if srch.claim is None:
        return None, srch
    from ppmc_verify.sampled.replay import replay_scenario, scenario_toml, states_from_run
    from ppmc_verify.theory.implementation import gainset_changes, options_gainset
    from ppmc_verify.sim.simulate import simulate

    cl, chk = srch.claim, srch.check
    N, p = len(cl.transient), len(cl.cycle)
    z0 = [float(x) for x in cl.start]
    K = N + replay_steps
    o = pwa.options
    rp: dict[str, Any]
    try:
        run = simulate(options_gainset(gainset, o), replay_scenario(z0[0], z0[1], duration=(K + 1) / o.rate), "ppmc")
        Zs = states_from_run(pwa, run)
        ph = cl.cycle[(K - N) % p]
        gK = float(sum(float(a) * b for a, b in zip(ph.g, Zs[K])))
        bound = float(chk.g_entry) + replay_steps * float(cl.delta)
        ok = bool(np.isfinite(gK) and gK >= bound * (1 - 1e-6) - 1e-9 * abs(bound))
        rp = {"replayed": ok, "samples": K, "g_at_sample": gK, "g_lower_bound": bound,
              "max_abs_e": float(np.nanmax(np.abs(run.e[:K + 1]))), "max_abs_omega": float(np.nanmax(np.abs(run.e_dot[:K + 1]))),
              "note": f"in the simulator g(z_{K}) = {gK:.4g} >= g(z_{N}) + {replay_steps} delta = {bound:.4g}",
              "scenario_toml": scenario_toml(z0[0], z0[1], duration=(K + 1) / o.rate),
              "gainset_changes": gainset_changes(o)}
    except Exception as exc:  # an overflowing run is no replay (stated, not hidden)
        rp = {"replayed": False, "note": f"the simulator run failed: {type(exc).__name__}"}
    zN = [float(x) for x in propagate_boxes(data, cl.start, cl.transient)[-1][0]]
    cx = {"kind": "divergence", "period": None, "cells": [data.names[ph.cell] for ph in cl.cycle],
          "states": [z0, zN], "amplitude": {"e": abs(zN[0]), "omega": abs(zN[1]), "current": abs(float(pwa.current(np.array(zN))))},
          "inside_envelope": None, "attracting": False, "verified": True, "message": chk.message,
          "entry_step": N, "growth": {"g": [[float(x) for x in ph.g] for ph in cl.cycle], "g_entry": float(chk.g_entry),
                                      "delta_per_step": float(cl.delta),
                                      "coordinate": pwa.states[srch.growing] if srch.growing is not None else None},
          "replay": rp}
    return cx, srch
