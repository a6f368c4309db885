"""The continuous loop (27) between two samples as one affine map, where the PPMC law stays in one mode.

Where the law (24)-(25) is in one mode j (0: u = v; 1: C1 active, s1 < 0; 2: C2 active, s2 < 0 <= s1), is not
delegated to the exact law (sigma1 + sigma2 >= 0, |u| < u_bound when set) and is not saturated (|u| < i_max), the
closed loop (27) with the observer (8) is x' = A_j x + c(t) in x = (theta, omega, z): A_j depends on the gains
only (the law is affine in (x1, x2, f, d_hat) with gain-only coefficients,
:meth:`~ppmc_verify.theory.derivation.Derivation.affine_split`), c(t) on the reference, the law's time parts and
the load.  RK4 applied to it is affine too: every RK4 node state, the law's region values s1, s2 and the command
u at every node, theta at each substep end and the state after the sample are ``G_j x_k + o_k``.  ``G_j`` is
computed once per mode, the offsets ``o_k`` for a chunk of samples at a time, vectorised over the samples.

The step-by-step RK4 of :func:`~ppmc_verify.sim.continuous.continuous_loop` stays the reference: a sample is taken
from the map only when every node is in the sample's mode with a margin, |s| and lim - |u| above :data:`MARGIN`
times the size of the terms they are summed from (the same affine recursion run on absolute values), so that
rounding cannot change a branch the step-by-step path would take; any other sample (a mode change inside the
sample, a node near a region boundary, delegation, saturation) is integrated step by step.  ``accepted`` and
``fallbacks`` count the two (``fallback_at``: the samples integrated step by step).
"""

from __future__ import annotations

from typing import Any

import numpy as np

MARGIN = 1e-9
"""Relative margin of the region tests on the affine path: far above the rounding of either path (~1e-15)."""
CHUNK = 4096
"""Samples per offset block (bounded memory: ~6 MB per mode and block at 10 substeps)."""


class AffineSteps:
    """Per-sample affine maps of the RK4 loop (module docstring) for the PPMC law's node terms.

    ``pre``: :meth:`~ppmc_verify.sim.controllers.Ppmc.node_terms` at the substeps' start, middle and end nodes
    (keys ``"0"``, ``"m"``, ``"1"``, ``n * S`` each); ``refs``: theta_d, theta_d', theta_d'' at those nodes (arrays
    ``(n, S)``); ``loads``: T_L at the same nodes as the step-by-step loop takes it (arrays ``(n, S)``).
    """

    def __init__(self, pre: dict[str, Any], refs: dict[str, tuple[np.ndarray, ...]], loads: dict[str, np.ndarray],
                 *, n: int, S: int, hs: float, L: float, fr: float, b: float, frt: float, bt: float, iJ: float,
                 i_max: float, u_bound: float | None, chunk: int | None = None) -> None:
        self.n, self.S, self.hs, self.chunk = n, S, hs, chunk or CHUNK
        self.L, self.fr, self.b, self.frt, self.bt, self.iJ = L, fr, b, frt, bt, iJ
        self.lim = i_max if u_bound is None else min(i_max, u_bound)
        neg, (_, self.a1), (_, self.a2), (_, c0), (_, c1), (_, c2) = pre["0"]
        self.c = (c0, c1, c2)
        shape = (n, S)
        self.inp = {}
        for key in ("0", "m", "1"):
            ng, (S1, _), (S2, _), (U0, _), (U1, _), (U2, _) = pre[key]
            r0, r1, r2 = (np.asarray(r, dtype=float).reshape(shape) for r in refs[key])
            self.inp[key] = {"neg": np.asarray(ng, dtype=bool).reshape(shape), "r0": r0, "r1": r1, "r2": r2,
                             "S1": np.asarray(S1, dtype=float).reshape(shape),
                             "S2": np.asarray(S2, dtype=float).reshape(shape),
                             "U": [np.asarray(U, dtype=float).reshape(shape) for U in (U0, U1, U2)],
                             "TL": np.asarray(loads[key], dtype=float).reshape(shape)}
        self.neg_any = np.zeros(n, dtype=bool)
        for key in ("0", "m", "1"):
            self.neg_any |= self.inp[key]["neg"].any(axis=1)
        self.neg_any = self.neg_any.tolist()
        self.H: dict[int, np.ndarray] = {}
        self._cur: dict[int, tuple[np.ndarray, np.ndarray, int, int]] = {}
        self.accepted = 0
        self.fallbacks = 0
        self.fallback_at: list[int] = []  # the samples integrated step by step

    # -- the affine recursion ------------------------------------------------------------------------------------
    def _matrices(self, mode: int, size: bool) -> tuple[np.ndarray, np.ndarray]:
        """(A, G) of (27) in ``mode`` for x = (theta, omega, z): x' = A x + c(t), (s1, s2, u) = G x + T(t).

        With x1 = theta - r0, x2 = omega - r1, f = -(B/J) omega - r2 and d_hat = z + L x2, a row
        a . (x1, x2, f, d_hat) of the law (24)-(25) is (a0, a1 - (B/J) a2 + L a3, a3) . x + a time part.  With
        ``size`` the sums of the terms' absolute values instead (no cancellation): the sizes, for the margins."""
        L, fr, b, frt, bt = self.L, self.fr, self.b, self.frt, self.bt
        if size:
            G = np.array([[abs(a[0]), abs(a[1]) + abs(fr * a[2]) + L * abs(a[3]), abs(a[3])]
                          for a in (self.a1, self.a2, self.c[mode])])
            g = G[2]
            A = np.array([[0.0, 1.0, 0.0], [abs(bt) * g[0], abs(frt) + abs(bt) * g[1], abs(bt) * g[2]],
                          [L * abs(b) * g[0], L * (abs(fr) + abs(b) * g[1] + L), L * (abs(b) * g[2] + 1.0)]])
            return A, G
        G = np.array([[a[0], a[1] - fr * a[2] + L * a[3], a[3]] for a in (self.a1, self.a2, self.c[mode])])
        g = G[2]
        A = np.array([[0.0, 1.0, 0.0], [bt * g[0], -frt + bt * g[1], bt * g[2]],
                      [-L * b * g[0], -L * (-fr + b * g[1] + L), -L * (b * g[2] + 1.0)]])
        return A, G

    def _time_parts(self, mode: int, k0: int, k1: int, size: bool) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per node key, T (S, 3, nc): the time parts of (s1, s2, u), and c (S, 3, nc): those of x', for samples
        ``k0:k1``.  With ``size``: upper bounds of the terms' sizes over the samples (shape (S, 3, 1)), from the
        inputs' largest absolute values (the size recursion is monotone in them)."""
        L, b, bt, iJ = self.L, self.b, self.bt, self.iJ
        rows = (self.a1, self.a2, self.c[mode])
        out = {}
        for key, d in self.inp.items():
            names = ("S1", "S2", "r0", "r1", "r2", "TL")
            S1, S2, r0, r1, r2, TL = (d[nm][k0:k1].T for nm in names)
            U = d["U"][mode][k0:k1].T
            if size:
                S1, S2, r0, r1, r2, TL, U = (np.full((self.S, 1), np.abs(v).max()) for v in (S1, S2, r0, r1, r2, TL, U))
                T = np.stack([base + abs(a[0]) * r0 + (abs(a[1]) + L * abs(a[3])) * r1 + abs(a[2]) * r2
                              for a, base in zip(rows, (S1, S2, U))], axis=1)
                Tu = T[:, 2]
                c = np.stack([np.zeros_like(Tu), abs(bt) * Tu + abs(iJ) * TL, L * (abs(b) * Tu + r2 + L * r1)], axis=1)
            else:
                T = np.stack([base - a[0] * r0 - (a[1] + L * a[3]) * r1 - a[2] * r2
                              for a, base in zip(rows, (S1, S2, U))], axis=1)
                Tu = T[:, 2]
                c = np.stack([np.zeros_like(Tu), bt * Tu - iJ * TL, -L * (b * Tu - r2 - L * r1)], axis=1)
            out[key] = (T, c)
        return out

    def _run(self, A: np.ndarray, G: np.ndarray, X: np.ndarray,
             parts: dict[str, tuple[np.ndarray, np.ndarray]] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The step-by-step loop's RK4 recursion on x' = A x + c, (s1, s2, u) = G x + T, from the states X (3, B)
        (``parts`` None: c = T = 0, the linear part).  Returns (s1, s2, u) at the 4 S nodes (4 S, 3, B), theta at
        the substep ends (S, B) and the final state (3, B)."""
        S, hs = self.S, self.hs
        B = X.shape[1]
        vals = np.empty((4 * S, 3, B))
        dense = np.empty((S, B))

        def node(X: np.ndarray, key: str, j: int, col: int) -> np.ndarray:
            if parts is None:
                vals[col] = G @ X
                return A @ X
            T, c = parts[key]
            vals[col] = G @ X + T[j]
            return A @ X + c[j]

        h2, h6 = 0.5 * hs, hs / 6.0
        for j in range(S):
            K1 = node(X, "0", j, 4 * j)
            K2 = node(X + h2 * K1, "m", j, 4 * j + 1)
            K3 = node(X + h2 * K2, "m", j, 4 * j + 2)
            K4 = node(X + hs * K3, "1", j, 4 * j + 3)
            X = X + h6 * (K1 + 2 * K2 + 2 * K3 + K4)
            dense[j] = X[0]
        return vals, dense, X

    def _tests(self, mode: int, vals: np.ndarray) -> list[tuple[float, float, np.ndarray]]:
        """(sign, limit, values (4 S, B)) of the rows that must be > 0 for every node to stay in ``mode`` of (24),
        undelegated and unsaturated: mode 0: s1, s2 >= 0; mode 1: s1 < 0; mode 2: s1 >= 0 > s2; and lim -/+ u > 0."""
        s1, s2, u = vals[:, 0], vals[:, 1], vals[:, 2]
        regions = {0: [(1.0, 0.0, s1), (1.0, 0.0, s2)], 1: [(-1.0, 0.0, s1)], 2: [(1.0, 0.0, s1), (-1.0, 0.0, s2)]}
        return regions[mode] + [(-1.0, self.lim, u), (1.0, self.lim, u)]

    def _linear(self, mode: int) -> None:
        """H (rows, 6): the outputs' (theta at the substep ends, the final state) and the test rows' coefficients on
        (theta, omega, z, |theta|, |omega|, |z|)."""
        eye = np.eye(3)
        vals, dense, fin = self._run(*self._matrices(mode, False), eye, None)
        size, _, _ = self._run(*self._matrices(mode, True), eye, None)
        rows = [np.hstack([sgn * v, -MARGIN * w]) for (sgn, _, v), (_, _, w) in
                zip(self._tests(mode, vals), self._tests(mode, size))]
        out = np.hstack([np.vstack([dense, fin]), np.zeros((self.S + 3, 3))])
        self.H[mode] = np.ascontiguousarray(np.vstack([out] + rows))

    def _offsets(self, mode: int, blk: int) -> np.ndarray:
        """The offsets (nc, rows) of block ``blk``'s samples: the outputs, then the test rows less the margins."""
        k0 = blk * self.chunk
        k1 = min(self.n, k0 + self.chunk)
        vals, dense, fin = self._run(*self._matrices(mode, False), np.zeros((3, k1 - k0)),
                                     self._time_parts(mode, k0, k1, False))
        size, _, _ = self._run(*self._matrices(mode, True), np.zeros((3, 1)), self._time_parts(mode, k0, k1, True))
        cols = [sgn * v + lim - MARGIN * w for (sgn, lim, v), (_, _, w) in
                zip(self._tests(mode, vals), self._tests(mode, size))]
        return np.ascontiguousarray(np.vstack([dense, fin] + cols).T)

    # -- one sample ----------------------------------------------------------------------------------------------
    def _block(self, mode: int, k: int) -> tuple[np.ndarray, np.ndarray, int, int]:
        """(H, offsets, k0, k1) of ``mode`` for the block of samples k0 <= k < k1 (one block per mode is kept)."""
        if mode not in self.H:
            self._linear(mode)
        blk = k // self.chunk
        k0 = blk * self.chunk
        e = self._cur[mode] = (self.H[mode], self._offsets(mode, blk), k0, min(self.n, k0 + self.chunk))
        return e

    def advance(self, k: int, mode: int, th: float, om: float, z: float,
                dense: np.ndarray) -> tuple[float, float, float] | None:
        """The state after sample ``k`` from (th, om, z) at its start, with theta at the substep ends written to
        ``dense[k]``, when every RK4 node of the sample is in ``mode`` with the margin; else None (step by step)."""
        if mode not in (0, 1, 2) or self.neg_any[k]:
            self.fallbacks += 1
            self.fallback_at.append(k)
            return None
        e = self._cur.get(mode)
        if e is None or not e[2] <= k < e[3]:
            e = self._block(mode, k)
        H, off, k0, _ = e
        y = H @ np.array((th, om, z, abs(th), abs(om), abs(z)))
        y += off[k - k0]
        P = self.S + 3
        if not _MIN(y[P:]) > 0.0:  # NaN fails too
            self.fallbacks += 1
            self.fallback_at.append(k)
            return None
        dense[k] = y[:self.S]
        self.accepted += 1
        th, om, z = y[self.S:P].tolist()
        return th, om, z


_MIN = np.minimum.reduce

__all__ = ["AffineSteps", "CHUNK", "MARGIN"]
