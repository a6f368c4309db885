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


@dataclass(frozen=True)
class Feasibility:
    """Answer to "is there x with A x >= b": ``point`` (verified) or ``farkas`` (verified)."""

    feasible: bool
    point: Vector | None = None
    farkas: Vector | None = None


def _phase1(M: Matrix, r: Vector) -> Vector | None:
    """A z >= 0 with M z = r, or None if there is none (phase I, Bland's rule)."""
    m = len(M)
    ncol = len(M[0]) if M else 0
    rows: list[list[Fraction]] = []
    for i in range(m):
        s = -1 if r[i] < 0 else 1
        rows.append([s * x for x in M[i]] + [ONE if k == i else ZERO for k in range(m)] + [s * r[i]])
    width = ncol + m
    basis = [ncol + i for i in range(m)]
    # objective: minimise the sum of the artificials; reduced costs of the structural columns
    cost = [ZERO] * (width + 1)
    for row in rows:
        for k in range(ncol):
            cost[k] -= row[k]
        cost[width] -= row[width]
    while True:
        enter = next((k for k in range(width) if cost[k] < 0), None)  # Bland: smallest index
        if enter is None:
            break
        best: tuple[Fraction, int, int] | None = None
        for i, row in enumerate(rows):
            if row[enter] > 0:
                ratio = row[width] / row[enter]
                if best is None or ratio < best[0] or (ratio == best[0] and basis[i] < best[1]):
                    best = (ratio, basis[i], i)
        if best is None:  # unbounded direction: cannot happen for a phase-I objective >= 0
            raise LpError("phase I unbounded")
        p = best[2]
        prow = rows[p]
        piv = prow[enter]
        if piv != 1:
            prow = rows[p] = [x / piv for x in prow]
        nz = [k for k, x in enumerate(prow) if x != 0]
        for i, row in enumerate(rows):
            f = row[enter]
            if i != p and f != 0:
                for k in nz:
                    row[k] -= f * prow[k]
        f = cost[enter]
        for k in nz:
            cost[k] -= f * prow[k]
        basis[p] = enter
    if cost[width] != 0:  # optimum of the artificial sum is -cost[width] > 0
        return None
    z = [ZERO] * ncol
    for i, b in enumerate(basis):
        if b < ncol:
            z[b] = rows[i][width]
    return z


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
    # x = u - v, slack s:  A u - A v - s = b,  (u, v, s) >= 0
    M = [list(A[i]) + [-x for x in A[i]] + [-ONE if k == i else ZERO for k in range(m)] for i in range(m)]
    z = _phase1(M, list(b))
    if z is not None:
        x = [z[k] - z[n + k] for k in range(n)]
        if not _verify_point(A, b, x):
            raise LpError("phase I returned a point that violates the system")
        return Feasibility(True, point=x)
    # Farkas system: y >= 0, A^T y = 0, b^T y - t = 1, t >= 0
    F = [[A[i][k] for i in range(m)] + [ZERO] for k in range(n)] + [list(b) + [-ONE]]
    w = _phase1(F, [ZERO] * n + [ONE])
    if w is None:
        raise LpError("neither a point nor a Farkas certificate was found")
    y = w[:m]
    if not _verify_farkas(A, b, y, n):
        raise LpError("phase I returned a Farkas vector that does not verify")
    return Feasibility(False, farkas=y)
