"""Exact data of a discrete PWA map: rational cell rows, map midpoints and entrywise radii (issue 12).

For the sampled PMSM loop the data is the checker's own rigorous re-derivation (interval ZOH enclosures,
:func:`ppmc_verify.checker.discrete.sampled_map`); for textbook maps it is exact (radius 0).  Every
counterexample verifier of this package (orbits, divergence, envelope violation) reads only this data.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

# ---------------------------------------------------------------- exact data of a map
Matrix = list  # list[list[Fraction]]


@dataclass(frozen=True)
class ExactMapData:
    """Rational cell rows and map midpoints A_c with entrywise radii r_c (>= |Phi_c - A_c|)."""

    names: tuple[str, ...]
    rows: tuple[Matrix, ...]
    A: tuple[Matrix, ...]
    r: tuple[Matrix, ...]
    mirror: tuple[int, ...] | None = None
    """Cell of -z for each cell (z -> -z maps cell c onto mirror[c] and the map is odd), or None."""

    @property
    def n(self) -> int:
        return len(self.A[0]) - 1


def exact_data_of_sampled(pwa: Any, gainset: Any) -> ExactMapData:
    """The rigorous data of a sampled PMSM map: the checker's own re-derivation (intervals)."""
    from ppmc_verify.lmi.discrete import exact_sampled_map

    _, cells, sig = exact_sampled_map(gainset.normalised(), pwa.options.to_dict())
    A, r = [], []
    for ec in cells:
        mids = [[((x.lo + x.hi) / 2).limit_denominator(10**24) for x in row] for row in ec.Phibar]
        A.append(mids)
        r.append([[x.dist(m) for x, m in zip(row, mrow)] for row, mrow in zip(ec.Phibar, mids)])
    mirror = None
    if sig["sigma1"] == sig["sigma2"]:
        # p1_inf = p2_inf: the law is odd (u1(-z) = -u2(z), sat+ <-> sat-), so is the map: Omega1 <-> Omega2,
        # sat+ <-> sat-; the enclosures are checked to be mirror images exactly before this is used
        swap = {0: 0, 1: 2, 2: 1}
        mirror = tuple(swap[c // 3] * 3 + swap[c % 3] for c in range(len(cells)))
        n = len(A[0]) - 1
        sgn = [-1] * n + [1]
        for c, m in enumerate(mirror):
            if any(A[m][i][j] != sgn[i] * sgn[j] * A[c][i][j] or r[m][i][j] != r[c][i][j]
                   for i in range(n + 1) for j in range(n + 1)):
                mirror = None
                break
    return ExactMapData(tuple(ec.name for ec in cells), tuple(ec.rows for ec in cells), tuple(A), tuple(r), mirror)


@dataclass(frozen=True)
class TextbookMap:
    """A small rational PWA map ``zbar+ = Phibar_c zbar`` on cells ``E_c zbar >= 0`` (the first cell that holds)."""

    names: tuple[str, ...]
    E: tuple[np.ndarray, ...]
    Phibar: tuple[np.ndarray, ...]
    exact_E: tuple[Matrix, ...]
    exact_Phibar: tuple[Matrix, ...]

    @classmethod
    def of(cls, cells: Sequence[tuple[str, Sequence[Sequence[Any]], Sequence[Sequence[Any]]]]) -> "TextbookMap":
        names = tuple(c[0] for c in cells)
        eE = tuple([[Fraction(x) for x in row] for row in c[1]] for c in cells)
        eP = tuple([[Fraction(x) for x in row] for row in c[2]] for c in cells)
        return cls(names, tuple(np.array([[float(x) for x in r] for r in e]) for e in eE),
                   tuple(np.array([[float(x) for x in r] for r in p]) for p in eP), eE, eP)

    @property
    def n(self) -> int:
        return self.Phibar[0].shape[0] - 1

    def cells_of(self, Z: np.ndarray) -> np.ndarray:
        Zb = np.hstack([Z, np.ones((Z.shape[0], 1))])
        out = np.full(Z.shape[0], len(self.names) - 1)
        done = np.zeros(Z.shape[0], bool)
        for c, E in enumerate(self.E):
            inside = np.all(Zb @ E.T >= 0, axis=1) & ~done
            out[inside] = c
            done |= inside
        return out

    def iterate_batch(self, Z0: np.ndarray, n: int, *, keep: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        keep = n if keep is None else min(keep, n)
        Z = np.array(Z0, dtype=float)
        Ph = np.stack(self.Phibar)
        outZ = np.full((Z.shape[0], keep + 1, self.n), np.nan)
        outC = np.full((Z.shape[0], keep), -1)
        if keep == n:
            outZ[:, 0] = Z
        for k in range(n):
            C = self.cells_of(Z)
            j = k - (n - keep)
            Z = np.einsum("nij,nj->ni", Ph[C][:, :-1, :-1], Z) + Ph[C][:, :-1, -1]
            if j >= 0:
                outC[:, j] = C
                outZ[:, j + 1] = Z
            elif j == -1:
                outZ[:, 0] = Z
        return outZ, outC

    def exact_data(self, mirror: tuple[int, ...] | None = None) -> ExactMapData:
        """Exact data (radius 0); ``mirror`` declares the map odd (checked exactly: A_m = J A_c J)."""
        zero = [[Fraction(0)] * (self.n + 1) for _ in range(self.n + 1)]
        if mirror is not None:
            n = self.n
            sgn = [-1] * n + [1]
            for c, m in enumerate(mirror):
                if any(self.exact_Phibar[m][i][j] != sgn[i] * sgn[j] * self.exact_Phibar[c][i][j]
                       for i in range(n + 1) for j in range(n + 1)):
                    raise ValueError(f"mirror: cell {m} is not the mirror image of cell {c}")
        return ExactMapData(self.names, self.exact_E, self.exact_Phibar, tuple(zero for _ in self.names), mirror)


# ---------------------------------------------------------------- exact helpers
# ---------------------------------------------------------------- integer matrices over one denominator
# Fraction arithmetic normalises (a gcd) after every operation; products of long cell sequences carry thousands
# of digits, so the exact verifiers compute on integer matrices N with one denominator D (the matrix is N / D)
# and form Fractions only for their results: the same exact values, without the per-operation gcds.
IntMatrix = list  # list[list[int]]


def int_matrix(a: Matrix) -> tuple[IntMatrix, int]:
    """(N, D) with a = N / D exactly, D the least common denominator of the entries."""
    import math

    D = math.lcm(*(Fraction(x).denominator for r in a for x in r))
    return [[Fraction(x).numerator * (D // Fraction(x).denominator) for x in r] for r in a], D


def int_mul(a: IntMatrix, b: IntMatrix) -> IntMatrix:
    bt = list(zip(*b))
    return [[sum(x * y for x, y in zip(r, c)) for c in bt] for r in a]


def int_inverse(a: IntMatrix) -> tuple[IntMatrix, int] | None:
    """(Y, d) with a^{-1} = Y / d exactly (d = +-det a), or None if a is singular: fraction-free Gauss-Jordan
    elimination (Bareiss) -- every division is exact, the entries stay minors of a."""
    n = len(a)
    M = [list(r) + [int(i == j) for j in range(n)] for i, r in enumerate(a)]
    prev = 1
    for k in range(n):
        piv = next((r for r in range(k, n) if M[r][k] != 0), None)
        if piv is None:
            return None
        M[k], M[piv] = M[piv], M[k]
        p = M[k][k]
        for i in range(n):
            if i != k:
                f = M[i][k]
                M[i] = [(p * x - f * y) // prev for x, y in zip(M[i], M[k])]
        prev = p
    # left block = d I with d = M[n-1][n-1] (the last pivot), right block = d a^{-1}
    return [r[n:] for r in M], M[n - 1][n - 1]


__all__ = ["Matrix", "ExactMapData", "exact_data_of_sampled", "TextbookMap", "IntMatrix", "int_matrix", "int_mul",
           "int_inverse"]
