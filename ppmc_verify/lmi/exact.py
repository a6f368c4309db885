"""Exact rational linear algebra for the synthesis side -- *not* trusted.

The LMI layer needs exact arithmetic of its own: the PWA system in rationals,
the LMI matrices of a rounded certificate, kernels for structural infeasibility
directions, LDL^T positive-definiteness tests for the Farkas repair.  This module
provides them so that the trusted checker (:mod:`ppmc_verify.checker`) serves no
untrusted code: the checker keeps its own, independent copy of what it needs and
re-derives every matrix itself.  A result computed here is evidence for the
synthesis, never a verdict; certificates are believed only after the checker
accepts the serialised file.

The PPMC closed loop (26)-(27) in rationals is *not* derived here: the synthesis checks its
rounded certificates against the trusted checker's derivation
(:func:`ppmc_verify.checker.system.ppmc_system`), the one every command rests its (29)
verdict on.  An independent copy survives only as the cross-check in tests/test_one_derivation.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

Matrix = list[list[Fraction]]


def frac(x: Any) -> Fraction:
    """A number (int, float, decimal or "p/q" string) as an exact Fraction."""
    if isinstance(x, bool):
        raise ValueError(f"{x!r} is not a number")
    return Fraction(x)


def mat_t(a: Matrix) -> Matrix:
    return [list(c) for c in zip(*a)] if a else []


def mat_mul(a: Matrix, b: Matrix) -> Matrix:
    bt = mat_t(b)
    return [[sum((x * y for x, y in zip(r, c)), Fraction(0)) for c in bt] for r in a]


def mat_add(a: Matrix, b: Matrix, s: Fraction | int = 1) -> Matrix:
    return [[x + s * y for x, y in zip(r, q)] for r, q in zip(a, b)]


def eye(n: int) -> Matrix:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def congruence(x: Matrix, s: Matrix) -> Matrix:
    """S^T X S."""
    return mat_mul(mat_t(s), mat_mul(x, s))


def rank(a: Matrix) -> int:
    """Exact rank by Gaussian elimination."""
    m = [r[:] for r in a]
    rk, cols = 0, len(m[0]) if m else 0
    for c in range(cols):
        piv = next((i for i in range(rk, len(m)) if m[i][c] != 0), None)
        if piv is None:
            continue
        m[rk], m[piv] = m[piv], m[rk]
        for i in range(len(m)):
            if i != rk and m[i][c] != 0:
                f = m[i][c] / m[rk][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[rk])]
        rk += 1
    return rk


def nullspace(a: Matrix, ncols: int | None = None) -> list[list[Fraction]]:
    """An exact basis of {v : a v = 0} (reduced row echelon form)."""
    n = ncols if ncols is not None else (len(a[0]) if a else 0)
    m = [r[:] for r in a]
    pivots: list[int] = []
    rk = 0
    for c in range(n):
        piv = next((i for i in range(rk, len(m)) if m[i][c] != 0), None)
        if piv is None:
            continue
        m[rk], m[piv] = m[piv], m[rk]
        m[rk] = [x / m[rk][c] for x in m[rk]]
        for i in range(len(m)):
            if i != rk and m[i][c] != 0:
                f = m[i][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[rk])]
        pivots.append(c)
        rk += 1
    basis = []
    for free in (c for c in range(n) if c not in pivots):
        v = [Fraction(0)] * n
        v[free] = Fraction(1)
        for r, pc in enumerate(pivots):
            v[pc] = -m[r][free]
        basis.append(v)
    return basis


@dataclass(frozen=True)
class PdResult:
    """Outcome of the exact positive-definiteness test of one symmetric matrix."""

    ok: bool
    pivot: int | None = None  # index of the first pivot <= 0
    value: Fraction | None = None  # that pivot d_k = v^T M v
    witness: list[Fraction] | None = None


def is_positive_definite(m: Matrix) -> PdResult:
    """LDL^T without pivoting; M > 0 iff every pivot is > 0 (Sylvester's criterion).

    If pivot k is <= 0, v = L_k^{-T} e_k (leading (k+1) block, zero-padded)
    satisfies v^T M v = d_k exactly: the witness.
    """
    n = len(m)
    lower = eye(n)
    d: list[Fraction] = []
    for k in range(n):
        dk = m[k][k] - sum((lower[k][j] ** 2 * d[j] for j in range(k)), Fraction(0))
        if dk <= 0:
            v = [Fraction(0)] * n
            v[k] = Fraction(1)
            for i in range(k - 1, -1, -1):  # back-substitution of L^T v = e_k
                v[i] = -sum((lower[j][i] * v[j] for j in range(i + 1, k + 1)), Fraction(0))
            return PdResult(False, k, dk, v)
        d.append(dk)
        for i in range(k + 1, n):
            s = m[i][k] - sum((lower[i][j] * lower[k][j] * d[j] for j in range(k)), Fraction(0))
            lower[i][k] = s / dk
    return PdResult(True)


@dataclass(frozen=True)
class ExactMode:
    name: str
    A: Matrix
    F: Matrix
    E: Matrix  # [] when the mode holds on the whole space
    S: Matrix | None = None

    @property
    def basis(self) -> Matrix:
        return eye(len(self.A)) if self.S is None else self.S


@dataclass(frozen=True)
class ExactSystem:
    name: str
    modes: tuple[ExactMode, ...]
    boundaries: tuple[tuple[int, int, list[Fraction]], ...] = ()
    jump_coordinate: int | None = None  # PPMC: index of xbar_3, which jumps at a switch


def lmi_matrices(system: ExactSystem, T: Matrix, U: dict[int, Matrix], W: dict[int, Matrix]) -> dict[str, Matrix]:
    """Every LMI of J&R Theorem 1 / (29) as a matrix that must be positive definite (before the margin)."""
    out: dict[str, Matrix] = {}
    for j, md in enumerate(system.modes):
        S = md.basis
        P = congruence(T, md.F)
        pos, dec = P, mat_add(mat_mul(mat_t(md.A), P), mat_mul(P, md.A))
        if md.E:
            pos = mat_add(pos, congruence(W[j], md.E), -1)
            dec = mat_add(dec, congruence(U[j], md.E))
        out[f"positivity[{md.name}]"] = congruence(pos, S)
        out[f"decrease[{md.name}]"] = [[-x for x in r] for r in congruence(dec, S)]
    return out
