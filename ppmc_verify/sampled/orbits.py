"""Counterexamples for the sampled-data loop: verified periodic orbits of the discrete PWA map (issue 12).

A periodic orbit of ``zbar+ = Phibar_c zbar`` that follows the cell sequence c_0 .. c_{p-1} is
the solution of a *linear* fixed-point problem: with the composite
M = Phibar_{c_{p-1}} ... Phibar_{c_0} = [[M_x, g], [0, 1]], z_0 = (I - M_x)^{-1} g.  Candidates
come from two searches -- every cell sequence up to a short period (enumeration) and the tails
of many simulated trajectories of the map (detection) -- and each is then **verified**:

* the fixed point is computed in exact rationals for rational matrices A_k (the midpoints of
  the rigorous interval enclosure of the map: :func:`ppmc_verify.checker.discrete.sampled_map`,
  or the exact matrices of a rational textbook map) with radii r_k = |Phi_k - A_k| -- the enclosure's
  midpoints rounded to a dyadic grid first, the rounding added to the radii (:data:`EXACT_BITS`), so the
  arithmetic runs on integer matrices (:func:`_bounded_fixed_point`);
* the true orbit is z* = z~ + delta with an exact bound: for RM = prod(|A_k| + r_k) - prod|A_k|
  (entrywise, >= |M* - M~|) and C = (I - M~_x)^{-1}, ``||delta||_inf <= ||b||_inf / (1 - ||K||_inf)``
  with K = |C| RM_x, b = |C| (RM_x |z~| + RM_g), provided ||K||_inf < 1 (then I - M* is invertible);
  each point of the orbit is the fixed point of the rotated sequence and gets its own bound;
* every point lies **strictly** inside its claimed cell: each row e of the cell satisfies
  e . z~bar_k - sum_i |e_i| ||delta_k|| > 0, exactly -- so the map is affine with that cell's
  matrix on a neighbourhood of every point, whatever the tie rules on faces;
* the monodromy matrix M_x's eigenvalues (floating point, reported as such) say attracting or not;
* amplitude in e, omega and the applied current; inside the envelope -p1_inf < e < p2_inf or not
  (decided with the same bound; ``None`` when the bound straddles it).

The orbit is replayed in :func:`ppmc_verify.sim.simulate.simulate` from the initial state that
locked into it (:func:`replay`): the simulator, not the map, then shows the oscillation.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

from ppmc_verify.sampled.exact_map import (ExactMapData, IntMatrix, TextbookMap, exact_data_of_sampled, int_inverse,
                                           int_matrix, int_mul)


@dataclass(frozen=True)
class OrbitCheck:
    ok: bool
    message: str
    points: tuple[tuple[Fraction, ...], ...] = ()
    delta: tuple[Fraction, ...] = ()
    min_slack: Fraction | None = None


EXACT_BITS = 160
"""A cell whose midpoint entries need a common denominator of more than 2^EXACT_BITS (the sampled map's: the
enclosure's midpoints have unrelated denominators) is verified on its midpoints rounded to multiples of
2^-EXACT_BITS, the rounding added to the radii (rounded up to multiples of 2^-(EXACT_BITS + 8)): a rigorous
enclosure of the same maps, on which the exact arithmetic is integer arithmetic with bounded digits."""


def _cell_integers(data: ExactMapData, c: int) -> tuple[IntMatrix, int, IntMatrix, IntMatrix, int]:
    """(N_A, D_A, |N_A|, N_U, D_U): A~_c = N_A / D_A and |A~_c| + r_c = N_U / D_U, the midpoint A~_c and radius r_c
    of cell c as stated, or on the dyadic grid of :data:`EXACT_BITS` when their denominators are larger."""
    from ppmc_verify.sampled.intervals import ceil_dyadic, round_dyadic

    A, r = data.A[c], data.r[c]
    NA, DA = int_matrix(A)
    if DA > 1 << EXACT_BITS:
        Ad = [[round_dyadic(x, EXACT_BITS) for x in row] for row in A]
        r = [[rr + abs(x - xd) for x, xd, rr in zip(row, rowd, rrow)] for row, rowd, rrow in zip(A, Ad, r)]
        A = Ad
        NA, DA = int_matrix(A)
    NU, DU = int_matrix([[abs(x) + y for x, y in zip(ra, rr)] for ra, rr in zip(A, r)])
    if DU > 1 << (EXACT_BITS + 8):
        NU, DU = int_matrix([[ceil_dyadic(abs(x) + y, EXACT_BITS + 8) for x, y in zip(ra, rr)] for ra, rr in zip(A, r)])
    return NA, DA, [[abs(x) for x in row] for row in NA], NU, DU


def _bounded_fixed_point(data: ExactMapData, seq: Sequence[int], sign: int,
                         cells: dict[int, Any] | None = None) -> tuple[list[Fraction], Fraction] | str:
    """The exact solution z~ of T(z) = sign z for the composite T over ``seq`` of the midpoint maps, and the bound
    ||z* - z~||_inf <= dnorm on the solution z* for any maps within the radii (module docstring); or why not.
    sign = +1: a periodic point; sign = -1: an anti-periodic one (odd maps).  ``cells``: the cells' integer data
    (:func:`_cell_integers`), computed here if not given.

    On integer matrices (the composites M = N_M / D_M, prod |A~| = N_a / D_M, prod (|A~| + r) = N_u / D_u, RM =
    N_R / L with L = lcm(D_M, D_u)): z~ = T^{-1} sign N_g with T = D_M I - sign N_Mx, C = (I - sign M_x)^{-1} =
    D_M T^{-1}, and with T^{-1} = Y / d the bound's terms over the common denominators of the module docstring."""
    n = data.n
    cells = {} if cells is None else cells
    for c in seq:
        if c not in cells:
            cells[c] = _cell_integers(data, c)
    NM, Na, Nu = cells[seq[0]][0], cells[seq[0]][2], cells[seq[0]][3]
    DM, Du = cells[seq[0]][1], cells[seq[0]][4]
    for c in seq[1:]:
        NA, DA, aNA, NU, DU = cells[c]
        NM, Na, Nu, DM, Du = int_mul(NA, NM), int_mul(aNA, Na), int_mul(NU, Nu), DA * DM, DU * Du
    L = math.lcm(DM, Du)
    NR = [[u * (L // Du) - a * (L // DM) for u, a in zip(ur, ar)] for ur, ar in zip(Nu, Na)]
    # sign z - T(z) = 0  <=>  (D_M I - sign N_Mx) z = sign N_g
    T = [[DM * int(i == j) - sign * NM[i][j] for j in range(n)] for i in range(n)]
    inv = int_inverse(T)
    if inv is None:
        return (f"I - M is singular for the sequence {list(seq)}: no isolated periodic orbit" if sign > 0 else
                f"I + M is singular for the half sequence {list(seq)}")
    Y, d = inv
    Nz = [sum(Y[i][j] * sign * NM[j][n] for j in range(n)) for i in range(n)]  # z~ = Nz / d
    aY, ad = [[abs(x) for x in row] for row in Y], abs(d)
    # ||K|| = D_M max_i sum_j (|Y| N_Rx)_ij / (|d| L)
    Kmax = max(sum(sum(aY[i][j] * NR[j][l] for j in range(n)) for l in range(n)) for i in range(n))
    if DM * Kmax >= ad * L:
        return f"the enclosure is too wide to bound the orbit (||K|| = {float(Fraction(DM * Kmax, ad * L)):.3g} >= 1)"
    # b_i = D_M sum_j |Y|_ij (sum_l N_Rjl |Nz_l| + N_Rjn |d|) / (|d|^2 L); dnorm = max b / (1 - ||K||)
    inner = [sum(NR[j][l] * abs(Nz[l]) for l in range(n)) + NR[j][n] * ad for j in range(n)]
    bmax = max((sum(aY[i][j] * inner[j] for j in range(n)) for i in range(n)), default=0)
    return [Fraction(x, d) for x in Nz], Fraction(DM * bmax, ad * (ad * L - DM * Kmax))


def _slack(row: Sequence[Fraction], z: Sequence[Fraction], dnorm: Fraction, sign: int = 1) -> Fraction:
    """The least value of the cell row e on the box ||sign z~ - z|| <= dnorm: > 0 means strictly inside."""
    n = len(z)
    return (sum((row[i] * sign * z[i] for i in range(n)), Fraction(0)) + row[n]
            - sum((abs(row[i]) for i in range(n)), Fraction(0)) * dnorm)


def verify_orbit(data: ExactMapData, seq: Sequence[int]) -> OrbitCheck:
    """Verify a periodic orbit with cell sequence ``seq`` exactly (module docstring)."""
    p = len(seq)
    pts, deltas, slack_min = [], [], None
    cells: dict[int, Any] = {}
    for k in range(p):
        rot = list(seq[k:]) + list(seq[:k])
        fp = _bounded_fixed_point(data, rot, +1, cells)
        if isinstance(fp, str):
            return OrbitCheck(False, fp)
        z, dnorm = fp
        pts.append(tuple(z))
        deltas.append(dnorm)
        for row in data.rows[rot[0]]:
            s = _slack(row, z, dnorm)
            slack_min = s if slack_min is None else min(slack_min, s)
            if not s > 0:
                return OrbitCheck(False, f"point {k} of the orbit is not strictly inside cell {data.names[rot[0]]} "
                                  f"(a row has value {float(s):.3g} after the enclosure bound)",
                                  tuple(pts), tuple(deltas), slack_min)
    # each point is the fixed point of its rotated sequence, so the points are one orbit
    return OrbitCheck(True, f"verified: {p} points strictly inside their cells (min slack {float(slack_min):.3g}, "
                      f"enclosure bound {float(max(deltas)):.2g})", tuple(pts), tuple(deltas), slack_min)


def verify_antisymmetric_orbit(data: ExactMapData, half: Sequence[int]) -> OrbitCheck:
    """Verify an orbit z_0 .. z_{h-1}, -z_0 .. -z_{h-1} of an odd map (``data.mirror``), exactly.

    For each k the point z_k solves the *anti-periodic* problem T_k(z) = -z, T_k the composite over
    c_k .. c_{h-1}, mirror(c_0) .. mirror(c_{k-1}) -- nonsingular where the periodic problem is not (a
    neutral direction, eigenvalue +1 of the monodromy, gives eigenvalue 2 of I + M).  Bound and strict
    cell membership as in :func:`verify_orbit`, for z_k in c_k and -z_k in mirror(c_k); oddness of the
    true map (same expressions, +-i_max and sigma1 = sigma2) closes the orbit after 2h steps.
    """
    if data.mirror is None:
        return OrbitCheck(False, "the map is not odd (or not checked to be): no antisymmetric orbit")
    mir = data.mirror
    h = len(half)
    full = list(half) + [mir[c] for c in half]
    pts, deltas, slack_min = [], [], None
    cells: dict[int, Any] = {}
    for k in range(h):
        seq = full[k:k + h]
        fp = _bounded_fixed_point(data, seq, -1, cells)
        if isinstance(fp, str):
            return OrbitCheck(False, fp)
        z, dnorm = fp
        pts.append(tuple(z))
        deltas.append(dnorm)
        for cell, sign in ((seq[0], 1), (mir[seq[0]], -1)):
            for row in data.rows[cell]:
                s_ = _slack(row, z, dnorm, sign)
                slack_min = s_ if slack_min is None else min(slack_min, s_)
                if not s_ > 0:
                    return OrbitCheck(False, f"point {k} (sign {sign:+d}) of the antisymmetric orbit is not strictly "
                                      f"inside cell {data.names[cell]} ({float(s_):.3g})", tuple(pts), tuple(deltas),
                                      slack_min)
    allp = tuple(pts) + tuple(tuple(-x for x in p) for p in pts)
    return OrbitCheck(True, f"verified (antisymmetric, odd map): {2 * h} points strictly inside their cells (min slack "
                      f"{float(slack_min):.3g}, enclosure bound {float(max(deltas)):.2g})", allp,
                      tuple(deltas) * 2, slack_min)


def unstable_equilibrium(data: ExactMapData, cell: int = 0, *, k_max: int = 400) -> OrbitCheck:
    """Prove that the origin (a fixed point of the linear origin cell, interior) is unstable: rho(Phi_0) > 1.

    |tr(A^k)| = |sum_i lambda_i^k| <= n rho^k, so |tr(A^k)| > n proves rho > 1.  With the enclosure,
    |tr(A*^k) - tr(A~^k)| <= tr((|A~| + r)^k - |A~|^k); the test is on the lower bound.  Powers k = 2^j
    up to ``k_max`` (exact, on integer matrices: :func:`_cell_integers`).
    """
    n = data.n
    A = [row[:n] for row in data.A[cell][:n]]
    if any(data.A[cell][i][n] != 0 or data.r[cell][i][n] != 0 for i in range(n)) or \
            not all(row[n] > 0 for row in data.rows[cell]):
        return OrbitCheck(False, "the cell is not linear with the origin in its interior")
    # the exact powers grow in digits with every squaring (seconds at k = 256); a float spectral radius
    # clearly below 1 means there is nothing to prove -- a hint that skips the work, never a verdict
    rho_float = float(max(abs(np.linalg.eigvals(np.array(A, dtype=float)))))
    if rho_float < 1.0 - 1e-6:
        return OrbitCheck(False, f"not attempted: the floating-point spectral radius of Phi_0 is {rho_float:.6f} < 1")
    # integer matrices (:func:`_cell_integers`, leading n x n block): P = A~^k = N^k / D^k, |A~|^k = |N|^k / D^k,
    # (|A~| + r)^k = N_U^k / D_U^k
    NA, DA, aNA, NU, DU = _cell_integers(data, cell)
    P, Pa, Pu = ([row[:n] for row in X[:n]] for X in (NA, aNA, NU))
    Dk, DUk, k = DA, DU, 1
    while k <= k_max:
        tr = Fraction(sum(P[i][i] for i in range(n)), Dk)
        err = Fraction(sum(Pu[i][i] for i in range(n)), DUk) - Fraction(sum(Pa[i][i] for i in range(n)), Dk)
        if abs(tr) - err > n:
            rho_lb = float(abs(tr) - err) ** (1.0 / k) / float(n) ** (1.0 / k)
            return OrbitCheck(True, f"the equilibrium is unstable: |tr(Phi_0^{k})| - enclosure > n, so "
                              f"rho(Phi_0) >= {rho_lb:.4f} > 1", ((Fraction(0),) * n,), (Fraction(0),), None)
        # square (rounding the exact powers to keep the digits bounded would need outward rounding; k <= 400)
        P, Pa, Pu, Dk, DUk, k = int_mul(P, P), int_mul(Pa, Pa), int_mul(Pu, Pu), Dk * Dk, DUk * DUk, 2 * k
    return OrbitCheck(False, f"no proof that rho(Phi_0) > 1 up to k = {k_max}")


# ---------------------------------------------------------------- search
def _float_fixed_point(Phibars: Sequence[np.ndarray], seq: Sequence[int]) -> np.ndarray | None:
    M = np.eye(Phibars[0].shape[0])
    for c in seq:
        M = Phibars[c] @ M
    n = M.shape[0] - 1
    try:
        return np.linalg.solve(np.eye(n) - M[:n, :n], M[:n, n])
    except np.linalg.LinAlgError:
        return None


def _canonical(seq: Sequence[int]) -> tuple[int, ...]:
    """The sequence rotated to its lexicographically smallest form, reduced to its primitive period."""
    s = tuple(seq)
    p = len(s)
    for d in range(1, p + 1):
        if p % d == 0 and s == s[:d] * (p // d):
            s = s[:d]
            break
    return min(s[k:] + s[:k] for k in range(len(s)))


@dataclass(frozen=True, kw_only=True)
class PeriodicOrbit:
    """A verified periodic orbit (module docstring); ``states`` are floats of the exact points."""

    cells: tuple[int, ...]
    cell_names: tuple[str, ...]
    states: tuple[tuple[float, ...], ...]
    verified: bool
    message: str
    monodromy_eigenvalues: tuple[complex, ...]
    attracting: bool
    amplitude: dict[str, float]
    inside_envelope: bool | None
    start: tuple[float, ...] | None = None  # an initial state (simulator-compatible) that locks into it
    found_by: str = "enumeration"
    locked: int = 0  # random starts of the search whose tail is this cell sequence
    of: int = 0  # random starts of the search

    @property
    def period(self) -> int:
        return len(self.cells)

    @property
    def neutral(self) -> bool:
        """A monodromy eigenvalue on the unit circle within 1e-9 (floats): a family of orbits (e.g. every sample
        saturated, the position neutral), not an isolated one; the orbit alone is then neither attracting nor not."""
        return any(abs(abs(x) - 1.0) < 1e-9 for x in self.monodromy_eigenvalues)

    @property
    def family_attracting(self) -> bool:
        """A neutral family is attracting as a set when random starts lock into it in simulation."""
        return self.neutral and self.locked > 0

    @property
    def family_description(self) -> str:
        return f"neutral family; attracts {self.locked} of {self.of} random starts in simulation"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "periodic orbit", "period": self.period, "cells": list(self.cell_names),
                "states": [list(s) for s in self.states], "amplitude": dict(self.amplitude),
                "inside_envelope": self.inside_envelope, "attracting": self.attracting,
                "monodromy_spectral_radius": max((abs(x) for x in self.monodromy_eigenvalues), default=0.0),
                "verified": self.verified, "message": self.message, "found_by": self.found_by,
                "start": None if self.start is None else list(self.start),
                "family": None if not self.neutral else {
                    "kind": "neutral family", "attracting": self.family_attracting, "attracts_starts": self.locked,
                    "starts": self.of, "description": self.family_description}}


@dataclass(frozen=True, kw_only=True)
class OrbitSearch:
    """What the search did and found (the budget is part of the evidence)."""

    orbits: tuple[PeriodicOrbit, ...]
    starts: int
    steps: int
    enumerated_up_to: int
    sequences_tried: int
    converged: int
    diverged: int
    periodic: int
    other: int
    seconds: float
    rejected: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {"starts": self.starts, "steps": self.steps, "enumerated_up_to": self.enumerated_up_to,
                "sequences_tried": self.sequences_tried, "converged": self.converged, "diverged": self.diverged,
                "periodic": self.periodic, "other": self.other, "seconds": self.seconds,
                "orbits": [o.to_dict() for o in self.orbits]}


def search_orbits(pwa: Any, data: ExactMapData, starts: np.ndarray, *, steps: int = 2000, max_period: int = 24,
                  enumerate_up_to: int = 2, describe: Any = None, exclude_origin: bool = True) -> OrbitSearch:
    """Find and verify periodic orbits of ``pwa`` (a SampledPWA or a TextbookMap).

    ``starts`` (N, n): initial states for the detection search; ``describe(states) -> (amplitude,
    inside_envelope)`` adds the physical description (default: max |z_i|).  ``exclude_origin``: the
    equilibrium z = 0 (a fixed point of the origin cell) is not a counterexample and is left out.
    """
    t0 = time.perf_counter()
    Phibars = [np.array([[float(x) for x in row] for row in A]) for A in data.A]
    nc = len(Phibars)
    cands: dict[tuple[int, ...], tuple[str, tuple[float, ...] | None]] = {}
    tried = 0
    for p in range(1, enumerate_up_to + 1):
        for seq in itertools.product(range(nc), repeat=p):
            if _canonical(seq) != seq:
                continue
            tried += 1
            z = _float_fixed_point(Phibars, seq)
            if z is None:
                continue
            ok, zz = True, z
            for c in seq:  # float pre-screen: every point inside (loosely) its cell
                if np.min(np.array([[float(x) for x in r] for r in data.rows[c]]) @ np.append(zz, 1.0)) < -1e-9:
                    ok = False
                    break
                zz = Phibars[c][:-1, :-1] @ zz + Phibars[c][:-1, -1]
            if ok:
                cands.setdefault(seq, ("enumeration", None))
    conv = div = per = oth = 0
    locks: dict[tuple[int, ...], int] = {}
    if len(starts):
        keep = min(4 * max_period + 8, steps)
        Z, C = pwa.iterate_batch(np.asarray(starts, dtype=float), steps, keep=keep)
        for i in range(Z.shape[0]):
            last = Z[i, -1]
            if not np.all(np.isfinite(last)):
                div += 1
                continue
            if np.max(np.abs(last)) <= 1e-9 * (1 + np.max(np.abs(Z[i, 0]))):
                conv += 1
                continue
            tail = C[i]
            found = False
            for p in range(1, max_period + 1):
                if np.array_equal(tail[-3 * p:], np.tile(tail[-p:], 3)) and \
                        np.allclose(Z[i, -1], Z[i, -1 - p], rtol=1e-6, atol=1e-9):
                    seq = _canonical(tail[-p:])
                    locks[seq] = locks.get(seq, 0) + 1
                    if seq not in cands or cands[seq][1] is None:
                        cands[seq] = ("simulation", tuple(float(x) for x in starts[i]))
                    found = True
                    break
            if found:
                per += 1
            else:
                oth += 1
    orbits, rejected = [], []
    for seq, (how, start) in cands.items():
        chk = verify_orbit(data, seq)
        p = len(seq)
        if not chk.ok and "singular" in chk.message and data.mirror is not None and p % 2 == 0 and \
                list(seq[p // 2:]) == [data.mirror[c] for c in seq[:p // 2]]:
            chk = verify_antisymmetric_orbit(data, seq[:p // 2])  # a neutral direction: the odd map's half-period problem
        if exclude_origin and chk.ok and all(x == 0 for p in chk.points for x in p):
            continue
        if not chk.ok:
            rejected.append(f"{[data.names[c] for c in seq]}: {chk.message}")
            continue
        pts = np.array([[float(x) for x in p] for p in chk.points])
        M = np.eye(data.n + 1)
        for c in seq:
            M = Phibars[c] @ M
        eig = np.linalg.eigvals(M[:-1, :-1])
        if describe is not None:
            amp, inside = describe(pts, chk)
        else:
            amp, inside = {f"z{i}": float(np.max(np.abs(pts[:, i]))) for i in range(data.n)}, None
        orbits.append(PeriodicOrbit(cells=tuple(seq), cell_names=tuple(data.names[c] for c in seq),
                                    states=tuple(tuple(p) for p in pts.tolist()), verified=True, message=chk.message,
                                    monodromy_eigenvalues=tuple(complex(x) for x in eig),
                                    attracting=bool(np.max(np.abs(eig)) < 1.0 - 1e-9), amplitude=amp,
                                    inside_envelope=inside,
                                    start=start, found_by=how, locked=locks.get(tuple(seq), 0), of=len(starts)))
    orbits.sort(key=lambda o: (not (o.attracting or o.family_attracting), o.start is None, o.period))
    return OrbitSearch(orbits=tuple(orbits), starts=len(starts), steps=steps, enumerated_up_to=enumerate_up_to,
                       sequences_tried=tried, converged=conv, diverged=div, periodic=per, other=oth,
                       seconds=time.perf_counter() - t0, rejected=tuple(rejected))


def sampled_describe(pwa: Any):
    """Amplitude (e, omega, current) and inside-the-envelope of an orbit of the sampled PMSM map."""
    lp = pwa.params

    def describe(pts: np.ndarray, chk: OrbitCheck) -> tuple[dict[str, float], bool | None]:
        cur = max(abs(pwa.current(z)) for z in pts)
        amp = {"e": float(np.max(np.abs(pts[:, 0]))), "omega": float(np.max(np.abs(pts[:, 1]))), "current": float(cur)}
        d = max(float(x) for x in chk.delta) if chk.delta else 0.0
        x1 = pts[:, 0]
        if np.all((x1 - d > -lp.p1_inf) & (x1 + d < lp.p2_inf)):
            inside: bool | None = True
        elif np.any((x1 + d < -lp.p1_inf) | (x1 - d > lp.p2_inf)):
            inside = False
        else:
            inside = None
        return amp, inside

    return describe


def default_starts(pwa: Any, count: int = 200, seed: int = 0) -> np.ndarray:
    """Simulator-compatible initial states (observer at 0, previous command 0): errors across the envelope."""
    rng = np.random.default_rng(seed)
    lp = pwa.params
    pinf = max(lp.p1_inf, lp.p2_inf)
    w = 10.0 * lp.b_true * lp.i_max / pwa.options.rate
    return np.array([pwa.initial_state(rng.uniform(-pinf, pinf), rng.uniform(-w, w)) for _ in range(count)])


def replay(gainset: Any, pwa: Any, orbit: PeriodicOrbit, *, steps: int = 2000) -> dict[str, Any]:
    """Replay an orbit in ``simulate``: from its start, the simulator's tail must show the orbit's cells and states."""
    from ppmc_verify.sampled.replay import replay_scenario, scenario_toml
    from ppmc_verify.theory.implementation import gainset_changes, options_gainset
    from ppmc_verify.sim.simulate import simulate

    if orbit.start is None:
        return {"replayed": False, "reason": "found by enumeration: no simulator start locks into it"}
    o = pwa.options
    g = options_gainset(gainset, o)
    x1, x2 = orbit.start[0], orbit.start[1]
    dur = (steps + 4 * orbit.period) / o.rate
    run = simulate(g, replay_scenario(x1, x2, duration=dur), "ppmc")
    p = orbit.period
    tail = np.column_stack([run.e[-4 * p:], run.e_dot[-4 * p:]])
    pts = np.array(orbit.states)[:, :2]
    dist = float(np.max([np.min(np.max(np.abs(pts - z) / (1 + np.abs(pts)), axis=1)) for z in tail]))
    ok = bool(np.isfinite(dist) and dist < 1e-5)
    note = "the simulator's tail is the orbit"
    if not ok:
        # a neutral direction (monodromy eigenvalue 1: with the current saturated throughout, the position is
        # neutral): the simulator may lock into a member of the family shifted in e -- same velocities, same
        # period, e shifted by a constant
        shift = float(np.mean(run.e[-4 * p:]) - np.mean(pts[:, 0]))
        dist_w = float(np.max([np.min(np.abs(pts[:, 1] - z[1]) / (1 + np.abs(pts[:, 1]))) for z in tail]))
        periodic = bool(np.allclose(run.e[-p:], run.e[-2 * p:-p], rtol=1e-6, atol=1e-9))
        neutral = any(abs(abs(lam) - 1.0) < 1e-9 for lam in orbit.monodromy_eigenvalues)
        if neutral and periodic and dist_w < 1e-5:
            ok = True
            note = (f"the simulator locks into the same orbit shifted by {shift:.4g} rad in e (the neutral direction of "
                    "the verified family: equal velocities, equal period)")
    return {"replayed": ok, "max_relative_distance": dist, "note": note, "scenario_toml": scenario_toml(x1, x2, duration=dur),
            "gainset_changes": gainset_changes(o),
            "max_abs_e_tail": float(np.max(np.abs(run.e[-4 * p:]))),
            "max_abs_current_tail": float(np.max(np.abs(run.u_applied[-4 * p:])))}


__all__ = ["verify_orbit", "verify_antisymmetric_orbit", "unstable_equilibrium", "search_orbits", "PeriodicOrbit", "OrbitSearch", "OrbitCheck", "TextbookMap",
           "ExactMapData", "exact_data_of_sampled", "sampled_describe", "default_starts", "replay"]
