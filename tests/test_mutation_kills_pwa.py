"""Mutation testing of checker/polyhedra.py (issue 20): cones, hulls and covering on hand-built cases whose answers
are known by inspection, and the covering's own re-verification reached by a deliberately wrong search."""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from ppmc_verify.checker import polyhedra as ph
from ppmc_verify.checker.exact import dot


def M(*rows):
    return [[F(x) for x in r] for r in rows]


def test_cone_point_strict_and_none():
    x = ph.cone_point(M((1, 0)), M((0, 1)), 2)  # x >= 0, y > 0
    assert x is not None and x[0] >= 0 and x[1] > 0
    assert ph.cone_point(M((1, 0), (-1, 0)), M((1, 0)), 2) is None  # x = 0 and x > 0


def test_hull_of_a_full_cone_is_the_whole_space():
    h = ph.hull(M((1, 0), (0, 1)), 2)  # the quadrant spans R^2
    assert h.implicit == () and h.dim == 2
    assert h.basis == [[1, 0], [0, 1]]  # the standard basis (not a rank-1 matrix of ones)
    assert all(dot(r, h.interior) >= 1 for r in M((1, 0), (0, 1)))


def test_hull_finds_the_implicit_equalities():
    # {x >= 0, -x >= 0, y >= 0}: x = 0 on the cone; rows 0 and 1 implicit, the hull is the y axis
    G = M((1, 0), (-1, 0), (0, 1))
    h = ph.hull(G, 2)
    assert h.implicit == (0, 1) and h.dim == 1
    assert h.basis[0][0] == 0 and h.basis[0][1] != 0
    assert h.interior[0] == 0 and h.interior[1] >= 1
    # 3-d: x = 0 and y = 0 from four rows (x >= 0, -x >= 0, y >= 0, -y >= 0), z >= 0 free to grow
    G3 = M((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1))
    h3 = ph.hull(G3, 3)
    assert h3.implicit == (0, 1, 2, 3) and h3.dim == 1 and h3.basis[0][:2] == [0, 0]
    # the extra rows must hold strictly: x > 0 on the y axis is empty
    assert ph.hull(G, 2, extra=M((1, 0))) is None
    h4 = ph.hull(M((1, 0)), 2, extra=M((0, 1)))  # x >= 0 with y > 0: a half-plane, nothing implicit
    assert h4.implicit == () and h4.dim == 2 and h4.interior[1] >= 1


def test_a_point_off_the_kernel_by_hand():
    # C = {x >= 0, y >= 0}; D = (1, -1): D p = 0 at p = (1, 1), D b = 1 for b = (1, 0)
    G, D = M((1, 0), (0, 1)), M((1, -1))
    h = ph.Hull(implicit=(), interior=[F(1), F(1)], basis=[[F(1), F(0)], [F(0), F(1)]])
    x = ph.point_off_kernel(h, G, D)
    # big = max |G_k b| over the non-implicit rows = 1, eps = 1 / (1 + 1) = 1/2: x = p + b / 2
    assert x == [F(3, 2), F(1)]
    assert all(dot(r, x) >= 0 for r in G) and dot(D[0], x) != 0
    # with b = (-3, 0): big = 3, eps = 1/4, x = (1/4, 1) -- still in C (a bigger eps would leave it)
    h2 = ph.Hull(implicit=(), interior=[F(1), F(1)], basis=[[F(-3), F(0)]])
    assert ph.point_off_kernel(h2, G, D) == [F(1, 4), F(1)]
    # an implicit row does not count in big: row 1 implicit, b = (-3, 5) -> big = |G_0 b| = 3
    h3 = ph.Hull(implicit=(1,), interior=[F(1), F(1)], basis=[[F(-3), F(5)]])
    assert ph.point_off_kernel(h3, G, D) == [F(1, 4), F(1) + F(5, 4)]
    assert ph.point_off_kernel(h, G, M((0, 0))) is None  # D vanishes everywhere
    assert ph.point_off_kernel(h, G, M((1, 0))) == [F(1), F(1)]  # D p != 0 already


def test_covering_by_hand():
    # R^2 by the two half-planes x >= 0 and x <= 0: covered
    assert ph.uncovered_point([], [], [M((1, 0)), M((-1, 0))], 2) is None
    # R^2 by x >= 0 and y >= 0: the open third quadrant is not
    x = ph.uncovered_point([], [], [M((1, 0)), M((0, 1))], 2)
    assert x is not None and x[0] < 0 and x[1] < 0
    # the quadrant x, y >= 0 by {x >= y} and {y >= x}: covered; by {x >= 2y} and {y >= 2x}: a wedge is left
    Q = M((1, 0), (0, 1))
    assert ph.uncovered_point(Q, [], [M((1, -1)), M((-1, 1))], 2) is None
    w = ph.uncovered_point(Q, [], [M((1, -2)), M((-2, 1))], 2)
    assert w is not None and w[0] - 2 * w[1] < 0 and w[1] - 2 * w[0] < 0 and w[0] >= 0 and w[1] >= 0
    # a strict domain row is kept strictly: y > 0 with regions {x >= 0}, {x <= 0, y <= 0}: the half-plane x < 0, y > 0
    s = ph.uncovered_point([], M((0, 1)), [M((1, 0)), M((-1, 0), (0, -1))], 2)
    assert s is not None and s[0] < 0 and s[1] > 0
    assert ph.uncovered_point(Q, [], [[]], 2) is None  # a region with no rows is the whole space


def test_the_covering_reverifies_its_point(monkeypatch):
    real = ph.cone_point
    bad = {"point": None}

    def lying(G, H, n):  # the search's answers, except the last: a wrong point
        x = real(G, H, n)
        return bad["point"] if (x is not None and bad["point"] is not None and len(H) >= 2) else x

    monkeypatch.setattr(ph, "cone_point", lying)
    regions = [M((1, 0)), M((0, 1))]
    bad["point"] = [F(1), F(-1)]  # outside the domain y <= 0? domain here: y <= 0 is not a row -- use one
    with pytest.raises(AssertionError, match=r"^uncovered point outside the domain$"):
        ph.uncovered_point(M((0, -1)), M((-1, 0)), regions, 2)  # domain y <= 0, x < 0; (1, -1) has x > 0
    bad["point"] = [F(-1), F(1)]  # in the domain y >= 0 ... but inside the region y >= 0
    with pytest.raises(AssertionError, match=r"^uncovered point inside a region$"):
        ph.uncovered_point([], [], regions, 2)
    bad["point"] = [F(-1), F(0)]  # on the boundary y = 0 of region 2: inside it (>= 0), not uncovered
    with pytest.raises(AssertionError, match=r"^uncovered point inside a region$"):
        ph.uncovered_point([], [], regions, 2)
    bad["point"] = [F(-1), F(-1)]  # a genuine uncovered point is returned
    assert ph.uncovered_point([], [], regions, 2) == [F(-1), F(-1)]
    bad["point"] = [F(0), F(-1)]  # strict domain x < 0 violated on its boundary (x = 0)
    with pytest.raises(AssertionError, match=r"^uncovered point outside the domain$"):
        ph.uncovered_point([], M((-1, 0)), [M((0, 1))], 2)


def test_a_point_on_a_closed_domain_face_is_in_the_domain(monkeypatch):
    # domain x >= 0 (closed): the uncovered point (0, -1) lies on its face and misses the region y >= 0
    real = ph.cone_point
    monkeypatch.setattr(ph, "cone_point", lambda G, H, n: [F(0), F(-1)] if real(G, H, n) is not None else None)
    assert ph.uncovered_point(M((1, 0)), [], [M((0, 1))], 2) == [F(0), F(-1)]
    monkeypatch.setattr(ph, "cone_point", lambda G, H, n: [F(1, 2), F(-1)] if real(G, H, n) is not None else None)
    assert ph.uncovered_point(M((1, 0)), [], [M((0, 1))], 2) == [F(1, 2), F(-1)]  # 0 < x < 1: inside, not ">= 1"
