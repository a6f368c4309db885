"""Mutation testing of checker/polyhedra.py (issue 20): ``hull``'s later rounds.

A phase-I Farkas vector may prove only some of a cone's implicit equalities; ``hull`` must then keep the rows found
(as ``>= 0``) and ask again.  The LP of the package happens to reveal the hand cases below in one round, so the
first round's answer is replaced by a *legal* partial one: a Farkas vector that is verified here to certify the
infeasibility of exactly the system hull asked (y >= 0, y^T A = 0, y^T b > 0), as ``lp.feasible`` could return.
"""

from __future__ import annotations

from fractions import Fraction as F

from ppmc_verify.checker import lp
from ppmc_verify.checker import polyhedra as ph
from ppmc_verify.checker.exact import dot


def M(*rows):
    return [[F(x) for x in r] for r in rows]


# C = {x1 >= 0, -x1 >= 0, x1 + x2 >= 0, x1 - x2 >= 0, x3 >= 0}: rows 0, 1 give x1 = 0, then rows 2, 3 give
# x2 = 0 (x2 >= 0 and -x2 >= 0); C is the ray x1 = x2 = 0, x3 >= 0 -- implicit rows 0..3, hull = span(e3).
G = M((1, 0, 0), (-1, 0, 0), (1, 1, 0), (1, -1, 0), (0, 0, 1))
PARTIAL = [F(1), F(1), F(0), F(0), F(0)]  # row 0 + row 1 = 0 with b^T y = 2: proves rows 0, 1 only


def _partial_first_round(monkeypatch):
    asked = []

    def first_partial(A, b, n):
        asked.append((A, b))
        if len(asked) > 1:
            return lp.feasible(A, b, n)
        # round 1 asks every row >= 1; PARTIAL must be a valid Farkas certificate of exactly that system
        assert A == G and b == [F(1)] * len(G) and n == 3
        assert all(v >= 0 for v in PARTIAL)
        assert all(sum(PARTIAL[i] * A[i][k] for i in range(len(A))) == 0 for k in range(n))
        assert sum(y * bi for y, bi in zip(PARTIAL, b)) > 0
        return lp.Feasibility(False, farkas=PARTIAL)

    monkeypatch.setattr(ph, "feasible", first_partial)
    return asked


def test_hull_keeps_the_rows_found_in_earlier_rounds(monkeypatch):
    asked = _partial_first_round(monkeypatch)
    h = ph.hull(G, 3)
    assert len(asked) >= 2  # the partial answer forced a second round
    assert h.implicit == (0, 1, 2, 3)  # hand-derived: x1 = x2 = 0 on C
    assert h.dim == 1 and all(b[0] == 0 and b[1] == 0 and b[2] != 0 for b in h.basis)
    x = h.interior  # in C, on the ray, with the only non-implicit row >= 1
    assert x[0] == 0 and x[1] == 0 and x[2] >= 1
    assert all(dot(r, x) >= 0 for r in G)


def test_hull_unpatched_agrees():
    h = ph.hull(G, 3)  # the same hand answer from the package's own LP (however many rounds it needs)
    assert h.implicit == (0, 1, 2, 3) and h.dim == 1
    assert h.interior[0] == 0 and h.interior[1] == 0 and h.interior[2] >= 1
