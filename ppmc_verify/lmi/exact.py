"""Exact rational linear algebra for the synthesis side -- *not* trusted.

The LMI layer needs exact arithmetic of its own: the PWA system in rationals,
the LMI matrices of a rounded certificate, kernels for structural infeasibility
directions, LDL^T positive-definiteness tests for the Farkas repair.  This module
provides them so that the trusted checker (:mod:`ppmc_verify.checker`) serves no
untrusted code: the checker keeps its own, independent copy of what it needs and
re-derives every matrix itself.  A result computed here is evidence for the
synthesis, never a verdict; certificates are believed only after the checker
accepts the serialised file.

The PPMC closed loop (26)-(27) in rationals is re-derived here from the gain-set
numbers (the l^T typo fixed: l^T = [l1 l2, l1 + l2], docs/interpretations.md).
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


def ppmc_matrices(gainset: dict[str, Any]) -> dict[str, Any]:
    """The matrices of (26)-(27) and Theorem 2, re-derived in Fractions from the gains.

    A, G (26); A_bar, G_bar (27); F0, F1 = F2 with l^T = [l1 l2, l1 + l2]
    (interpretation 5); E1 = [l1 l2 - k1, l1 + l2 - k2] = -E2 (25); E_bar_i of Theorem 2.
    """
    try:
        c = gainset["controller"]
        k1, k2, l1, l2 = (frac(c[k]) for k in ("k1", "k2", "l1", "l2"))
    except (KeyError, TypeError):
        raise ValueError("gainset: needs controller.k1, k2, l1, l2") from None
    o, z = Fraction(1), Fraction(0)
    a, b = l1 * l2, l1 + l2
    E1 = [a - k1, b - k2]
    E2 = [-E1[0], -E1[1]]
    return {
        "A": [[z, o], [-k1, -k2]],
        "G": [[z, o], [-a, -b]],
        "A_bar": [[z, o, z], [-k1, -k2, z], [z, z, z]],
        "G_bar": [[z, o, z], [-a, -b, o], [z, z, z]],
        "F0": [[-k1, -k2, z], [o, z, z], [z, o, z]],
        "F1": [[-a, -b, o], [o, z, z], [z, o, z]],
        "F2": [[-a, -b, o], [o, z, z], [z, o, z]],
        "E1": E1,
        "E2": E2,
        "E_bar1": [[-E1[0], -E1[1], o], [z, z, -o]],
        "E_bar2": [[-E2[0], -E2[1], -o], [z, z, o]],
    }


def ppmc_system(gainset: dict[str, Any], variant: str) -> ExactSystem:
    """The PPMC closed loop (27) as a PWA system for ``variant`` (interpretations 4, 6).

    xbar = [x1, x2, s] with s = -sigma_1 in Omega_1, s = sigma_2 in Omega_2 and
    s = 0 in Omega_0; the boundaries are E_1^T x + sigma_1 = 0 (h = [E_1, -1])
    and E_2^T x + sigma_2 = 0 (h = [E_2, 1]).  "literal": Omega_0 in R^3 as
    printed; otherwise Omega_0 restricted to R^2 x {0}.  "common": one
    quadratic form in x for all modes (F_j = [I_2 0]).
    """
    m = ppmc_matrices(gainset)
    o, z = Fraction(1), Fraction(0)
    S0 = None if variant == "literal" else [[o, z], [z, o], [z, z]]
    if variant == "common":
        F0 = F1 = F2 = [[o, z, z], [z, o, z]]
    else:
        F0, F1, F2 = m["F0"], m["F1"], m["F2"]
    E1, E2 = m["E1"], m["E2"]
    return ExactSystem(
        name="ppmc",
        modes=(
            ExactMode("Omega0", m["A_bar"], F0, [], S0),
            ExactMode("Omega1", m["G_bar"], F1, m["E_bar1"]),
            ExactMode("Omega2", m["G_bar"], F2, m["E_bar2"]),
        ),
        boundaries=((0, 1, [E1[0], E1[1], -o]), (0, 2, [E2[0], E2[1], o])),
        jump_coordinate=2,
    )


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
