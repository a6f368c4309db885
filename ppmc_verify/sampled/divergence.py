"""Counterexamples for the sampled-data loop beyond periodic orbits (issue 12): divergence, envelope violation.

Both are *verified* witnesses, decided in exact rationals (``fractions``) with the rigorous
interval enclosure of the map (:func:`ppmc_verify.checker.discrete.sampled_map`: rational
midpoints A_c, entrywise radii r_c >= |Phi_c - A_c|; :class:`ppmc_verify.sim.orbits.ExactMapData`).
Floats only *search*; nothing a float says is believed.

Interval propagation (both kinds)
---------------------------------
A trajectory z_0, z_1, ... of ``zbar+ = Phibar_c zbar`` (+ ``D v`` with a load input) is enclosed
in boxes (centre m_k, radius rho_k, rationals):
``m_{k+1} = A_c [m_k; 1] (+ D~ v_k)``, ``rho_{k+1} = |A_c| [rho_k; 0] + r_c (|[m_k; 1]| + [rho_k; 0])
(+ r_D |v_k|)``, then the centre is rounded to a dyadic grid and the rounding added to the radius
(outward), so the digits stay bounded (the naive exact-rational reference is in benchmarks/).
Step k's cell c_k is *strictly determined*: every row e of c_k has ``e . [m_k; 1] - sum_i |e_i| rho_k,i
> 0``, so the true state is in the interior of c_k whatever the tie rules on faces and whatever
the map is within its enclosure.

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

Envelope violation (kind ``"envelope violation"``)
--------------------------------------------------
A disturbance within Assumption 1 under which the sampled loop leaves the prescribed envelope
-p1_inf < e < p2_inf of (7) on the asymptotic envelope.  See :func:`verify_envelope_violation`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

from ppmc_verify.sim.orbits import ExactMapData

Q = Fraction
Vec = tuple  # tuple[Fraction, ...]
GRID_BITS = 64
"""Centres of the boxes are rounded to multiples of 2^-GRID_BITS (the rounding goes into the radius)."""


# ---------------------------------------------------------------- intervals
def _round(x: Fraction, bits: int = GRID_BITS) -> Fraction:
    s = 1 << bits
    return Fraction(math.floor(x * s + Fraction(1, 2)), s)


def _ceil(x: Fraction, bits: int = GRID_BITS) -> Fraction:
    s = 1 << bits
    return Fraction(math.ceil(x * s), s)


def dyadic_data(data: ExactMapData, bits: int = 80) -> ExactMapData:
    """``data`` with the midpoints rounded to 2^-bits and the rounding added to the radii (still rigorous)."""
    A, r = [], []
    for Ac, rc in zip(data.A, data.r):
        Ad = [[_round(x, bits) for x in row] for row in Ac]
        A.append(Ad)
        r.append([[_ceil(rr + abs(x - xd), bits + 8) for x, xd, rr in zip(row, rowd, rrow)]
                  for row, rowd, rrow in zip(Ac, Ad, rc)])
    return ExactMapData(data.names, data.rows, tuple(A), tuple(r), data.mirror)


def propagate_boxes(data: ExactMapData, start: Sequence[Fraction], cells: Sequence[int], *,
                    inputs: Sequence[Sequence[Fraction]] | None = None, D: Any = None, Dr: Any = None,
                    exact: bool = False, bits: int = GRID_BITS) -> list[tuple[Vec, Vec]]:
    """Boxes (centre, radius) of z_0 .. z_len(cells) (module docstring); ``exact`` = no rounding (reference)."""
    n = data.n
    m = [Q(x) for x in start]
    rho = [Q(0)] * n
    out = [(tuple(m), tuple(rho))]
    for k, c in enumerate(cells):
        A, r = data.A[c], data.r[c]
        mb = m + [Q(1)]
        amb = [abs(x) for x in mb]
        nm, nr = [], []
        for i in range(n):
            Ai, ri = A[i], r[i]
            s = sum((Ai[j] * mb[j] for j in range(n + 1)), Q(0))
            e = sum((abs(Ai[j]) * rho[j] + ri[j] * (amb[j] + rho[j]) for j in range(n)), Q(0)) + ri[n]
            if inputs is not None:
                v = inputs[k]
                s += sum((D[i][l] * v[l] for l in range(len(v))), Q(0))
                e += sum((Dr[i][l] * abs(v[l]) for l in range(len(v))), Q(0))
            if not exact:
                sr = _round(s, bits)
                e = _ceil(e + abs(s - sr), bits)
                s = sr
            nm.append(s)
            nr.append(e)
        m, rho = nm, nr
        out.append((tuple(m), tuple(rho)))
    return out


def box_slack(row: Sequence[Fraction], box: tuple[Vec, Vec]) -> Fraction:
    """Lower bound of ``row . [z; 1]`` over the box (> 0: the whole box strictly satisfies the row)."""
    m, rho = box
    n = len(m)
    return sum((row[i] * m[i] - abs(row[i]) * rho[i] for i in range(n)), Q(0)) + row[n]


def _infeasible(rows: Sequence[Sequence[Fraction]], n: int) -> bool:
    """Exactly: no z with ``row . [z; 1] >= 0`` for all rows (a verified Farkas vector), via the checker's simplex."""
    from ppmc_verify.checker.lp import LpError, feasible, reset_budget

    reset_budget()
    try:
        return not feasible([list(r[:n]) for r in rows], [-r[n] for r in rows], n).feasible
    except LpError:
        return False  # the search failed: no proof (never a verdict)


# ---------------------------------------------------------------- divergence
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
                if not _same_map(data, c, ph.cell) and not _infeasible(S + [tuple(r) for r in data.rows[c]], n):
                    return DivergenceCheck(False, f"phase {i}: S_{i} meets cell {data.names[c]}, whose map differs "
                                           f"from that of {data.names[ph.cell]}")
        bounds = {j: tuple(U) for j, U in ph.abs_bounds}
        for j, U in bounds.items():
            if len(U) != n + 1 or not 0 <= j < n:
                return DivergenceCheck(False, f"phase {i}: a bound on |z_{j}| has the wrong size")
            e = [Q(int(k == j)) for k in range(n)] + [Q(0)]
            for sgn in (1, -1):
                # |z_j| < U . zbar on S: {z in S : sgn z_j - U . zbar >= 0} is empty
                if not _infeasible(S + [tuple(sgn * a - u for a, u in zip(e, U))], n):
                    return DivergenceCheck(False, f"phase {i}: the stated bound on |z_{j}| does not hold on S_{i}")
        A = data.A[ph.cell]
        for t, s in enumerate(_phase_rows(data, nxt, covering)):
            err, why = _error_bound(data, ph.cell, s, bounds, f"phase {i}")
            if err is None:
                return DivergenceCheck(False, why)
            L = [sum((s[a] * A[a][j] for a in range(n + 1)), Q(0)) - err[j] for j in range(n + 1)]
            if not _infeasible(S + [tuple(-x for x in L)], n):
                return DivergenceCheck(False, f"S_{i} is not invariant: its image may leave S_{(i + 1) % p} (row {t} of "
                                       f"cell {data.names[nxt.cell]} and the phase)")
        gn = list(nxt.g) + [Q(0)]
        err, why = _error_bound(data, ph.cell, gn, bounds, f"phase {i}")
        if err is None:
            return DivergenceCheck(False, why)
        L = [sum((gn[a] * A[a][j] for a in range(n + 1)), Q(0)) - (ph.g[j] if j < n else claim.delta) - err[j]
             for j in range(n + 1)]
        if not _infeasible(S + [tuple(-x for x in L)], n):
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
ASSUMPTION1_TREATMENT = {
    True: ("the disturbance is the load part a = -T_L/J_true of the lumped d of (4); with the inertia mismatch the "
           "rest of d (the (K_t/J_true - K_t/J) i_q term) jumps at every ZOH current step, so no finite delta1 exists "
           "for it (docs/sampled-data.md): it is left out of the bound, the plant still contains it"),
    False: "nominal inertia: the lumped d of (4) is exactly the load part a = -T_L/J (friction matched), bounded as stated",
}


def load_columns_exact(gainset: Any, opts: dict[str, Any]) -> tuple[list[list[Fraction]], list[list[Fraction]]]:
    """Midpoints and radii (rationals) of the load columns D of :func:`ppmc_verify.sim.sampled_pwa.load_columns`.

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
    A = np.zeros((2 * N, N))
    for k in range(N):
        if k > 0:
            A[2 * k, k - 1] = -1.0
            A[2 * k + 1, k - 1] = 1.0
        A[2 * k, k] = 1.0
        A[2 * k + 1, k] = -1.0
    b = np.full(2 * N, d1 * h)
    res = linprog(obj, A_ub=A, b_ub=b, bounds=[(-d0, d0)] * N, method="highs")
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
    for k in range(1, len(a)):
        step = Fraction(f"{float(a[k] - a[k - 1]):.7g}")
        step = max(-smax, min(smax, step))
        nxt = max(-d0, min(d0, out[-1] + step))
        out.append(nxt)
    return tuple(out)


def search_envelope_violation(pwa: Any, data: ExactMapData, gainset: Any, *, horizons: Sequence[int] | None = None,
                              hold: int = 2) -> EnvelopeSearch:
    """Search a disturbance within Assumption 1 that drives e out of the envelope, and verify it.

    Candidates (floats): the LP-optimal knot sequences for the linear origin cell (maximise +-x1_N, every
    horizon N) and the ramp-and-hold profiles (slope delta1 to +-delta0), each continued by holding its
    last value for ``hold`` x N samples; each runs through the float PWA map with the load columns, and
    the first exit of the envelope, if any, is verified by :func:`verify_envelope_violation`.
    """
    from ppmc_verify.sim.sampled_pwa import load_columns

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
                z = np.zeros(pwa.n)
                cells, exit_k = [], None
                for k in range(len(af) - 1):
                    c = int(pwa.cell_of(z))
                    cells.append(c)
                    z = Phib[c][:-1, :-1] @ z + Phib[c][:-1, -1] + D @ np.array([af[k], (af[k + 1] - af[k]) / h])
                    if not np.all(np.isfinite(z)):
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


def _gainset_changes(o: Any) -> dict[str, Any]:
    """The gain-set changes under which ``simulate`` runs the map's loop (as :func:`options_gainset` makes them)."""
    out = {"reference.amplitude": 0.0, "controller.sample_rate": o.rate, "implementation.velocity": o.velocity,
           "implementation.delay_samples": o.delay_samples, "implementation.observer_current": o.observer_current,
           "implementation.current_bound_in_qp": o.current_bound_in_qp,
           "implementation.observer_discretisation": o.observer_discretisation}
    if not o.inertia_mismatch:
        out["plant.inertia_error"] = 0.0
    return out


def replay_envelope(gainset: Any, pwa: Any, claim: EnvelopeClaim) -> dict[str, Any]:
    """Replay the witness in ``simulate``: the load profile as a scenario; the simulator's e must leave the envelope."""
    from ppmc_verify.sim.sampled_pwa import options_gainset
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
            "scenario_toml": toml, "load_segments": len(scn.load.starts), "gainset_changes": _gainset_changes(o)}


def envelope_counterexample(gainset: Any, pwa: Any, data: ExactMapData, **kw: Any) -> tuple[dict[str, Any] | None,
                                                                                            EnvelopeSearch]:
    """Search, verify and replay an envelope violation; the ``sampled.counterexample`` dict (or None) and the search."""
    srch = search_envelope_violation(pwa, data, gainset, **kw)
    if srch.claim is None:
        return None, srch
    cl = srch.claim
    rp = replay_envelope(gainset, pwa, cl)
    # the float trajectory of the witness (map with the load columns) for the amplitudes and the states
    from ppmc_verify.sim.sampled_pwa import load_columns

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
    from ppmc_verify.sim.sampled_pwa import options_gainset, replay_scenario, scenario_toml, states_from_run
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
              "gainset_changes": _gainset_changes(o)}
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
