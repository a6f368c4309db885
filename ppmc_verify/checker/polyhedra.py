"""Exact geometry of polyhedral cones {x : G x >= 0} for the PWA hypotheses (J&R 1998, Theorem 1).

Regions of a PWA system are cones ``R_j = {xbar : E_j xbar >= 0}`` (affine systems carry the
constant 1 as a coordinate, so their cells are the slices ``xbar_c = 1`` of cones).  Everything
here reduces to :func:`ppmc_verify.checker.lp.feasible`, whose answers carry verified
certificates; each function below states what its answer proves.
"""

from __future__ import annotations

from dataclasses import dataclass

from ppmc_verify.checker.exact import ONE, ZERO, Matrix, Vector, dot, nullspace
from ppmc_verify.checker.lp import feasible


def cone_point(G: Matrix, H: Matrix, n: int) -> Vector | None:
    """A point x with ``G x >= 0`` and ``H x > 0`` (strictly), or None if there is none.

    For a cone, ``H x > 0`` is solvable iff ``H x >= 1`` is (scale x), so one feasibility
    problem decides it; None is backed by a verified Farkas certificate.
    """
    res = feasible(list(G) + list(H), [ZERO] * len(G) + [ONE] * len(H), n)
    return res.point if res.feasible else None


@dataclass(frozen=True)
class Hull:
    """The linear hull of a cone C = {G x >= 0}: ``{x : G[k] x = 0 for k in implicit}``.

    ``implicit``: the rows that vanish on all of C (each proven by a Farkas certificate);
    ``interior``: a point of C with ``G[k] x >= 1`` for every other row (a relative-interior point);
    ``basis``: a basis of the hull; ``dim`` its dimension.
    """

    implicit: tuple[int, ...]
    interior: Vector
    basis: list[Vector]

    @property
    def dim(self) -> int:
        return len(self.basis)


def hull(G: Matrix, n: int, extra: Matrix = ()) -> Hull | None:
    """The linear hull of ``C = {x : G x >= 0}`` (``extra`` rows must hold strictly: C ∩ {extra x > 0}).

    Returns None when C ∩ {extra x > 0} is empty.  Method: ask for a point with *every* remaining
    row >= 1; if there is none, the verified Farkas vector y (y >= 0, sum_k y_k G_k = 0) proves
    ``G_k x = 0`` on C for every row with y_k > 0 among the asked ones (0 = y^T G x = sum y_k G_k x,
    each term >= 0).  Those rows are implicit equalities; repeat without them.
    """
    extra = list(extra)
    if extra and cone_point(G, extra, n) is None:
        return None
    ask = list(range(len(G)))
    implicit: list[int] = []
    while True:
        # rows found implicit: >= 0; rows asked: >= 1 (which implies >= 0); extra rows: >= 1
        rest = [k for k in range(len(G)) if k not in ask]
        A = [G[k] for k in rest] + [G[k] for k in ask] + extra
        b = [ZERO] * len(rest) + [ONE] * (len(ask) + len(extra))
        res = feasible(A, b, n)
        if res.feasible:
            point = res.point
            break
        y = res.farkas or []
        newly = [ask[i] for i in range(len(ask)) if y[len(rest) + i] > 0]
        if not newly:  # only the extra rows are contradicted: empty (already excluded above)
            return None
        implicit += newly
        ask = [k for k in ask if k not in newly]
    eqs = [G[k] for k in implicit]
    basis = nullspace(eqs, n) if eqs else [[ONE if i == j else ZERO for i in range(n)] for j in range(n)]
    return Hull(tuple(sorted(implicit)), point, basis)


def point_off_kernel(h: Hull, G: Matrix, D: Matrix) -> Vector | None:
    """A point x of C = {G x >= 0} with ``D x != 0``, or None when D vanishes on all of C.

    D vanishes on C iff it vanishes on C's linear hull (C spans its hull).  If a hull basis
    vector b has ``D b != 0``, then x = p + eps b (p the relative-interior point, eps small
    enough that every non-implicit row stays >= 0) is in C and ``D x != 0`` for p or for x.
    """
    def Dx(v: Vector) -> list:
        return [dot(r, v) for r in D]

    p = h.interior
    if any(Dx(p)):
        return p
    for b in h.basis:
        if any(Dx(b)):
            big = max([abs(dot(G[k], b)) for k in range(len(G)) if k not in h.implicit] + [ZERO])
            eps = ONE / (1 + big)  # G_k p >= 1 for the non-implicit rows, so G_k (p + eps b) > 0
            return [pi + eps * bi for pi, bi in zip(p, b)]
    return None


def uncovered_point(domain: Matrix, strict_domain: Matrix, regions: list[Matrix], n: int) -> Vector | None:
    """A point of the domain outside every region, or None when the regions cover the domain.

    Domain: ``{x : domain x >= 0, strict_domain x > 0}``; region j: ``{x : regions[j] x >= 0}``
    (a region with no rows is the whole space).  Exact subtraction: a piece P minus region R =
    union over k of P ∩ {R_1..R_(k-1) >= 0, R_k < 0}; pieces proven empty (verified Farkas
    certificate) are dropped.  A returned point satisfies every strict row strictly and misses
    every region (re-verified here).
    """
    pieces: list[tuple[list, list]] = [(list(domain), list(strict_domain))]
    for R in regions:
        if not R:
            return None
        nxt: list[tuple[list, list]] = []
        for G, H in pieces:
            for k in range(len(R)):
                G2, H2 = G + list(R[:k]), H + [[-x for x in R[k]]]
                if cone_point(G2, H2, n) is not None:
                    nxt.append((G2, H2))
        pieces = nxt
        if not pieces:
            return None
    G, H = pieces[0]
    x = cone_point(G, H, n)
    assert x is not None
    if not all(dot(r, x) >= 0 for r in domain) or not all(dot(r, x) > 0 for r in strict_domain):
        raise AssertionError("uncovered point outside the domain")
    if not all(any(dot(r, x) < 0 for r in R) for R in regions):
        raise AssertionError("uncovered point inside a region")
    return x
