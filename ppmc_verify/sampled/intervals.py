"""Rigorous interval propagation of the sampled map (shared by the divergence and envelope-violation proofs).

A trajectory z_0, z_1, ... of ``zbar+ = Phibar_c zbar`` (+ ``D v`` with a load input) is enclosed
in boxes (centre m_k, radius rho_k, rationals):
``m_{k+1} = A_c [m_k; 1] (+ D~ v_k)``, ``rho_{k+1} = |A_c| [rho_k; 0] + r_c (|[m_k; 1]| + [rho_k; 0])
(+ r_D |v_k|)``, then the centre is rounded to a dyadic grid and the rounding added to the radius
(outward), so the digits stay bounded (the naive exact-rational reference is in benchmarks/).
Step k's cell c_k is *strictly determined*: every row e of c_k has ``e . [m_k; 1] - sum_i |e_i| rho_k,i
> 0``, so the true state is in the interior of c_k whatever the tie rules on faces and whatever
the map is within its enclosure.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any, Sequence

from ppmc_verify.sampled.exact_map import ExactMapData

Q = Fraction
Vec = tuple  # tuple[Fraction, ...]
GRID_BITS = 64
"""Centres of the boxes are rounded to multiples of 2^-GRID_BITS (the rounding goes into the radius)."""


def round_dyadic(x: Fraction, bits: int = GRID_BITS) -> Fraction:
    s = 1 << bits
    return Fraction(math.floor(x * s + Fraction(1, 2)), s)


def ceil_dyadic(x: Fraction, bits: int = GRID_BITS) -> Fraction:
    s = 1 << bits
    return Fraction(math.ceil(x * s), s)


def dyadic_data(data: ExactMapData, bits: int = 80) -> ExactMapData:
    """``data`` with the midpoints rounded to 2^-bits and the rounding added to the radii (still rigorous)."""
    A, r = [], []
    for Ac, rc in zip(data.A, data.r):
        Ad = [[round_dyadic(x, bits) for x in row] for row in Ac]
        A.append(Ad)
        r.append([[ceil_dyadic(rr + abs(x - xd), bits + 8) for x, xd, rr in zip(row, rowd, rrow)]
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
                sr = round_dyadic(s, bits)
                e = ceil_dyadic(e + abs(s - sr), bits)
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


def infeasible(rows: Sequence[Sequence[Fraction]], n: int) -> bool:
    """Exactly: no z with ``row . [z; 1] >= 0`` for all rows (a verified Farkas vector), via the checker's simplex."""
    from ppmc_verify.checker.lp import LpError, feasible, reset_budget

    reset_budget()
    try:
        return not feasible([list(r[:n]) for r in rows], [-r[n] for r in rows], n).feasible
    except LpError:
        return False  # the search failed: no proof (never a verdict)


__all__ = ["Q", "Vec", "GRID_BITS", "round_dyadic", "ceil_dyadic", "dyadic_data", "propagate_boxes", "box_slack", "infeasible"]
