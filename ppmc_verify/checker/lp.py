"""Exact linear feasibility in rational arithmetic: a small phase-I simplex whose answers are checked.

Every question the checker asks about polyhedra is a linear *feasibility* question

    is there an x with  A x >= b ?

and every answer is returned with a certificate that :func:`feasible` verifies itself, in
``fractions``, before returning it:

* feasible: the point x (``A x >= b`` is re-evaluated exactly);
* infeasible: a Farkas vector y >= 0 with ``A^T y = 0`` and ``b^T y > 0`` (then no x exists:
  ``0 = y^T A x >= y^T b > 0`` would be a contradiction).

The simplex (dense tableau, Bland's rule, so it terminates without cycling) is therefore only a
*search* procedure: a bug in it can make the checker give up (:class:`LpError`, never a verdict),
but it cannot make a false answer pass.  Why not Fourier-Motzkin: its intermediate systems grow
doubly exponentially with the dimension; the simplex stays polynomial per pivot and the
certificates keep the part that must be trusted to two short loops (:func:`_verify_point`,
:func:`_verify_farkas`).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from ppmc_verify.checker.exact import ONE, ZERO, Matrix, Vector


class LpError(RuntimeError):
    """The search failed to produce a verified certificate (an internal error, never a verdict)."""


MAX_LPS = 2000
"""Work limit: most exact feasibility problems one certificate check may solve (a hostile system
with many regions could otherwise make the exact cover check run for hours)."""

_budget = {"left": MAX_LPS}


def reset_budget(n: int = MAX_LPS) -> None:
    """Start a new check with ``n`` feasibility problems allowed."""
    _budget["left"] = n


def _spend() -> None:
    from ppmc_verify.errors import CertificateFormatError

    _budget["left"] -= 1
    if _budget["left"] < 0:
        raise CertificateFormatError(f"the system needs more than {MAX_LPS} exact feasibility problems "
                                     "(work limit of the checker; fewer modes or region rows)")


@dataclass(frozen=True)
class Feasibility:
    """Answer to "is there x with A x >= b": ``point`` (verified) or ``farkas`` (verified)."""

    feasible: bool
    point: Vector | None = None
    farkas: Vector | None = None


def _phase1(M: Matrix, r: Vector) -> tuple[Vector | None, Vector | None]:
    """Phase I of the simplex for ``M z = r, z >= 0`` (Bland's rule).

    Returns ``(z, None)`` with a solution, or ``(None, pi)`` where ``pi`` are the simplex multipliers
    of the optimal phase-I basis (for the rows as given): ``pi^T M <= 0`` and ``pi^T r > 0`` -- a
    Farkas certificate of infeasibility, re-verified by the caller.

    A row (sign-flipped so that its right side is >= 0) that has its own slack column (a column
    nonzero only in this row, with a positive entry) starts with that slack basic; only the other
    rows get an artificial variable.  Tableau rows are integer lists (each a positive multiple of
    its equation, divided by the gcd of its entries): fraction-free pivoting is several times
    faster than Fractions.  Only the objective row is kept in Fractions (it gives the multipliers).
    """
    from math import gcd

    m = len(M)
    ncol = len(M[0]) if M else 0
    nnz = [sum(1 for i in range(m) if M[i][k] != 0) for k in range(ncol)]
    single = [next((k for k in range(ncol) if nnz[k] == 1 and M[i][k] != 0), None) for i in range(m)]
    # flip rows so r >= 0; a row with r_i = 0 may be flipped either way: choose its own column positive
    sign = [-1 if r[i] < 0 else 1 if r[i] > 0 else (1 if single[i] is None or M[i][single[i]] > 0 else -1)
            for i in range(m)]
    own: list[int | None] = []
    for i in range(m):
        k = next((k for k in range(ncol) if nnz[k] == 1 and sign[i] * M[i][k] > 0), None)
        own.append(k)
    art = [i for i in range(m) if own[i] is None]
    width = ncol + len(art)
    rows: list[list[int]] = []
    basis: list[int] = []
    start_coef: list[Fraction] = []
    for i in range(m):
        extra = [ONE if a == i else ZERO for a in art]
        vals = [sign[i] * x for x in M[i]] + extra + [sign[i] * r[i]]
        den = 1
        for v in vals:
            den = den * v.denominator // gcd(den, v.denominator)
        rows.append([int(v * den) for v in vals])
        if own[i] is None:
            basis.append(ncol + art.index(i))
            start_coef.append(Fraction(1))
        else:
            basis.append(own[i])
            start_coef.append(sign[i] * M[i][own[i]])
    # reduced costs of "minimise the sum of the artificials" (Fractions: one row)
    cost = [ZERO] * (width + 1)
    for i in art:
        row = rows[i]
        scale = row[basis[i]]  # the row is scale x (the flipped equation)
        for k in range(ncol):
            cost[k] -= Fraction(row[k], scale)
        cost[width] -= Fraction(row[width], scale)
    while True:
        enter = next((k for k in range(width) if cost[k] < 0), None)  # Bland: smallest index
        if enter is None:
            break
        best: tuple[int, int, int, int] | None = None  # (num, den, basis index, row)
        for i, row in enumerate(rows):
            a = row[enter]
            if a > 0:
                num, den = row[width], a
                if best is None or num * best[1] < best[0] * den or (num * best[1] == best[0] * den and basis[i] < best[2]):
                    best = (num, den, basis[i], i)
        if best is None:  # unbounded direction: cannot happen for a phase-I objective >= 0
            raise LpError("phase I unbounded")
        p = best[3]
        prow = rows[p]
        pe = prow[enter]
        nz = [k for k, x in enumerate(prow) if x != 0]
        for i, row in enumerate(rows):
            f = row[enter]
            if i != p and f != 0:
                new = [x * pe for x in row]
                for k in nz:
                    new[k] -= f * prow[k]
                g = 0
                for x in new:
                    if x:
                        g = gcd(g, x)
                rows[i] = [x // g for x in new] if g > 1 else new
        ce = cost[enter]
        for k in nz:
            cost[k] -= ce * Fraction(prow[k], pe)
        basis[p] = enter
    if cost[width] != 0:  # optimum of the artificial sum is -cost[width] > 0
        # multipliers of the flipped rows from the reduced cost of each row's starting column k:
        # rc_k = c_k - pi_i * coef_k  (c_k = 1 for an artificial, 0 for a slack)
        pi = []
        for i in range(m):
            k = ncol + art.index(i) if own[i] is None else own[i]
            ck = ONE if own[i] is None else ZERO
            pi.append((ck - cost[k]) / start_coef[i] * sign[i])
        return None, pi
    z = [ZERO] * ncol
    for i, b in enumerate(basis):
        if b < ncol:
            z[b] = Fraction(rows[i][width], rows[i][b])
    return z, None


def _verify_point(A: Matrix, b: Vector, x: Vector) -> bool:
    return all(sum((a * v for a, v in zip(row, x)), ZERO) >= bi for row, bi in zip(A, b))


def _verify_farkas(A: Matrix, b: Vector, y: Vector, n: int) -> bool:
    if any(v < 0 for v in y):
        return False
    if any(sum((y[i] * A[i][k] for i in range(len(A))), ZERO) != 0 for k in range(n)):
        return False
    return sum((yi * bi for yi, bi in zip(y, b)), ZERO) > 0


def feasible(A: Matrix, b: Vector, n: int) -> Feasibility:
    """Decide exactly whether ``A x >= b`` has a solution x in Q^n; the answer is verified."""
    m = len(A)
    if m == 0:
        return Feasibility(True, point=[ZERO] * n)
    _spend()
    # x = u - v, slack s:  A u - A v - s = b,  (u, v, s) >= 0
    M = [list(A[i]) + [-x for x in A[i]] + [-ONE if k == i else ZERO for k in range(m)] for i in range(m)]
    z, pi = _phase1(M, list(b))
    if z is not None:
        x = [z[k] - z[n + k] for k in range(n)]
        if not _verify_point(A, b, x):
            raise LpError("phase I returned a point that violates the system")
        return Feasibility(True, point=x)
    if pi is not None and _verify_farkas(A, b, pi, n):  # y = pi: pi^T [A, -A, -I] <= 0, pi^T b > 0
        return Feasibility(False, farkas=pi)
    # fallback: solve the Farkas system y >= 0, A^T y = 0, b^T y - t = 1, t >= 0
    F = [[A[i][k] for i in range(m)] + [ZERO] for k in range(n)] + [list(b) + [-ONE]]
    w, _ = _phase1(F, [ZERO] * n + [ONE])
    if w is None:
        raise LpError("neither a point nor a Farkas certificate was found")
    y = w[:m]
    if not _verify_farkas(A, b, y, n):
        raise LpError("phase I returned a Farkas vector that does not verify")
    return Feasibility(False, farkas=y)
