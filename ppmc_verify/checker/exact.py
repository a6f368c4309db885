"""Exact rational linear algebra for the checker (standard library ``fractions`` only).

Matrices are lists of rows of :class:`fractions.Fraction`.  Nothing here rounds; the only
float conversions are in :func:`fmt` (messages) and are guarded against overflow.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

Matrix = list[list[Fraction]]
Vector = list[Fraction]

ZERO = Fraction(0)
ONE = Fraction(1)


def mat_t(a: Matrix) -> Matrix:
    return [list(c) for c in zip(*a)] if a else []


def mat_mul(a: Matrix, b: Matrix) -> Matrix:
    bt = mat_t(b)
    return [[sum((x * y for x, y in zip(r, c)), ZERO) for c in bt] for r in a]


def mat_vec(a: Matrix, v: Vector) -> Vector:
    return [sum((x * y for x, y in zip(r, v)), ZERO) for r in a]


def dot(u: Vector, v: Vector) -> Fraction:
    return sum((x * y for x, y in zip(u, v)), ZERO)


def mat_add(a: Matrix, b: Matrix, s: Fraction | int = 1) -> Matrix:
    return [[x + s * y for x, y in zip(r, q)] for r, q in zip(a, b)]


def eye(n: int) -> Matrix:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def zeros(n: int, m: int) -> Matrix:
    return [[ZERO] * m for _ in range(n)]


def congruence(x: Matrix, s: Matrix) -> Matrix:
    """S^T X S."""
    return mat_mul(mat_t(s), mat_mul(x, s))


def is_symmetric(m: Matrix) -> bool:
    return all(len(r) == len(m) for r in m) and all(m[i][j] == m[j][i] for i in range(len(m)) for j in range(i))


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


def nullspace(a: Matrix, ncols: int | None = None) -> list[Vector]:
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
        v = [ZERO] * n
        v[free] = ONE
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
    witness: Vector | None = None


def is_positive_definite(m: Matrix) -> PdResult:
    """LDL^T without pivoting; M > 0 iff every pivot is > 0 (Sylvester's criterion).

    If pivot k is <= 0, v = L_k^{-T} e_k (leading (k+1) block, zero-padded)
    satisfies v^T M v = d_k exactly: the witness.
    """
    n = len(m)
    lower = eye(n)
    d: list[Fraction] = []
    for k in range(n):
        dk = m[k][k] - sum((lower[k][j] ** 2 * d[j] for j in range(k)), ZERO)
        if dk <= 0:
            v = [ZERO] * n
            v[k] = ONE
            for i in range(k - 1, -1, -1):  # back-substitution of L^T v = e_k
                v[i] = -sum((lower[j][i] * v[j] for j in range(i + 1, k + 1)), ZERO)
            return PdResult(False, k, dk, v)
        d.append(dk)
        for i in range(k + 1, n):
            s = m[i][k] - sum((lower[i][j] * lower[k][j] * d[j] for j in range(k)), ZERO)
            lower[i][k] = s / dk
    return PdResult(True)


def fmt(x: Fraction | int, digits: int = 6) -> str:
    """A short decimal rendering of an exact rational of any magnitude (messages only).

    ``float()`` overflows above ~1.8e308; this never does: huge or tiny values are shown as
    ``m.mmmmme±k`` computed from the integer digits.
    """
    x = Fraction(x)
    if x == 0:
        return "0"
    sign = "-" if x < 0 else ""
    a = abs(x)
    # decimal exponent e with 10^e <= a < 10^(e+1)
    e = len(str(a.numerator)) - len(str(a.denominator))
    if Fraction(10) ** e > a:
        e -= 1
    if -300 < e < 300:
        return f"{sign}{float(a):.{digits}g}"
    mant = a / Fraction(10) ** e
    return f"{sign}{float(mant):.{digits - 1}f}e{e:+d}"


def min_eigenvalue(m: Matrix) -> float | None:
    """Float smallest eigenvalue (for messages only; verdicts are exact).

    numpy is imported only here, when a rejection message is built; entries beyond the float
    range give ``None`` instead of an overflow.
    """
    if not m:
        return None
    try:
        rows = [[float(x) for x in r] for r in m]
    except OverflowError:
        return None
    import numpy as np  # messages only

    lam = float(np.linalg.eigvalsh(np.array(rows))[0])
    return lam if lam == lam and abs(lam) != float("inf") else None
