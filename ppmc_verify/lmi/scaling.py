"""Exact power-of-two scaling of a PWA system for the LMI synthesis (docs/interpretations.md).

The paper's gains put 1e5 next to 1; the synthesis solves a scaled problem and
maps the certificate back exactly (powers of two are exact in binary floating
point and in Fractions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.theory.pwa import PWASystem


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


def scaled_modes(pwa: PWASystem, sc: Scaling) -> tuple[list[dict[str, np.ndarray]], list[np.ndarray]]:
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
