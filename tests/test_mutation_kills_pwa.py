"""Mutation testing of checker/polyhedra.py and checker/pwa.py (issue 20).

polyhedra.py: cones, hulls and covering on hand-built cases whose answers are known by inspection, and the
covering's own re-verification reached by a deliberately wrong search.  pwa.py: small PWA systems (n = 1, 2, 3,
rational entries) whose every hypothesis of J&R 1998 Theorem 1 is decided by hand -- the constant coordinate,
the cover, the confinement of restricted modes, continuity on every common face, sliding on common facets --
each check row (name, passed, detail) and witness written from the rule, the witness re-verified here."""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from ppmc_verify.checker import polyhedra as ph
from ppmc_verify.checker import pwa
from ppmc_verify.checker.exact import dot
from ppmc_verify.checker.lp import reset_budget
from ppmc_verify.checker.system import pwa_system
from ppmc_verify.status import Status


@pytest.fixture(autouse=True)
def _fresh_lp_budget():
    """Each test is one check's work: the exact LP work limit restarts (else a long in-process run exhausts it)."""
    reset_budget()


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


# ---------------------------------------------------------------- checker/pwa.py: helpers
COVER_TAIL = " (exact subtraction, each empty piece proved by a Farkas certificate)"
COVER_WHOLE = "the regions cover the whole space" + COVER_TAIL
NO_SLIDE = "no point of the common facet where both vector fields point into the other region (Farkas certificate)"
INSIDE_S = "the region lies in range S (its linear hull, derived from E, is inside range S)"


def cover_domain(c):
    return f"the regions cover the domain xbar_{c} > 0" + COVER_TAIL


def const_ok(c):
    return f"xbar_{c} has zero dynamics in every mode (stays 1)"


def cont_ok(d):
    return f"V_i = V_j on the common {d}-dimensional face (derived from E)"


def jump(v, at):
    return f"V jumps by {v} at xbar = {at}, a point of both regions"


def sliding(at):
    return (f"at xbar = {at} on the common facet, A_i xbar points into the other region and A_j xbar back: sliding "
            "motion, which J&R's theorem excludes")


def outside(at):
    return (f"the point xbar = {at} of the region is outside range S, and the mode does not just ignore a constant "
            "coordinate: the LMIs checked on range S say nothing there")


def mode(name, A, Fm, E=None, S=None):
    return {"name": name, "A": A, "F": Fm, "E": E, "S": S}


def system(n, modes, c=None):
    d = {"format": "ppmc-verify/pwa", "version": 1, "name": "t", "n": n, "modes": modes}
    if c is not None:
        d["constant_coordinate"] = c
    return d


def rows(sysd, variables=None):
    """Every check row of check_structure: (name, passed, detail, witness)."""
    out = []

    def rec(name, ok, detail, lam=None, witness=None):
        out.append((name, ok, detail, witness))
        return ok

    pwa.check_structure(pwa_system(sysd), {k: M(*v) for k, v in (variables or {}).items()}, rec)
    return out


def rescale(monkeypatch, k):
    """Every witness search returns k times its point: an equally valid point of the same cones (k > 0)."""
    for name in ("uncovered_point", "point_off_kernel", "_quad_witness", "cone_point"):
        real = getattr(pwa, name)

        def scaled(*a, _real=real):
            x = _real(*a)
            return None if x is None else [k * v for v in x]

        monkeypatch.setattr(pwa, name, scaled)


def quad(P, x):
    return sum(x[a] * P[a][b] * x[b] for a in range(len(x)) for b in range(len(x)))


def V(Fm, T, x):
    """V_j(x) = (F_j x)^T T (F_j x), from the matrices as written."""
    y = [sum(F(f) * xi for f, xi in zip(r, x)) for r in Fm]
    return quad([[F(t) for t in r] for r in T], y)


I2 = ((1, 0), (0, 1))
NEG = [[-1, 0], [0, -1]]


# ---------------------------------------------------------------- continuity and sliding, witnesses given by hand
# The line x' = +1 (x <= 0), x' = -1 (x >= 0) as xbar = (x, 1): both fields point at x = 0 -- a sliding point --
# and V_left(0, 1) = 1, V_right(0, 1) = (0, 2) . (0, 2) = 4: V jumps by -3 there.  The common face in the domain
# is the ray (0, t), t > 0: the physical witness is exactly [0, 1], whatever point of the ray a search returns.
LINE = system(2, [mode("left", [[0, 1], [0, 0]], [[1, 0], [0, 1]], [[-1, 0]]),
                  mode("right", [[0, -1], [0, 0]], [[1, 0], [0, 2]], [[1, 0]])], c=1)


@pytest.mark.parametrize("k", [None, F(1, 2), F(3)])
def test_a_jump_and_a_sliding_point_at_a_point_given_by_hand(monkeypatch, k):
    if k is not None:
        rescale(monkeypatch, k)
    got = rows(LINE, {"T": I2})
    assert got == [("constant coordinate", True, const_ok(1), None), ("cover", True, cover_domain(1), None),
                   ("continuity[left|right]", False, jump("-3", "[0, 1]"), ["0", "1"]),
                   ("sliding[left|right]", False, sliding("[0, 1]"), ["0", "1"])]
    x = [F(0), F(1)]  # the reference: in both regions, V jumps, and both fields cross x = 0 towards each other
    assert -x[0] >= 0 and x[0] >= 0
    assert V(LINE["modes"][0]["F"], I2, x) == 1 and V(LINE["modes"][1]["F"], I2, x) == 4
    assert dot([F(0), F(1)], x) > 0 and dot([F(0), F(-1)], x) < 0  # left: x' = +1 (into x > 0); right: x' = -1


def test_no_sliding_when_the_fields_point_away_with_the_modes_listed_right_first():
    # right (x >= 0, written 1000 x >= 0): x' = +1; left: x' = -1 -- both leave x = 0: no sliding.  The facet's
    # normal must be turned to point from the first-listed region (right) into the second (left).
    s = system(2, [mode("right", [[0, 1], [0, 0]], [[2, 0], [0, 1]], [[1000, 0]]),
                   mode("left", [[0, -1], [0, 0]], [[1, 0], [0, 1]], [[-1, 0]])], c=1)
    # V_right - V_left = 3 x^2 vanishes on the face x = 0: continuous
    assert rows(s, {"T": I2}) == [("constant coordinate", True, const_ok(1), None),
                                  ("cover", True, cover_domain(1), None),
                                  ("continuity[right|left]", True, cont_ok(1), None),
                                  ("sliding[right|left]", True, NO_SLIDE, None)]


# jr1998-like half-planes without a constant coordinate: F_left x = (-x1, x1, x2), F_right x = (x1, x1, x2); with
# this T, V_left = x1^2 + x2^2 and V_right = 5 x1^2 + x2^2 agree on x1 = 0 only.  x' = -x in both: on x1 = 0 the
# normal velocity is 0, no sliding.
HALF = system(2, [mode("left", NEG, [[-1, 0], [1, 0], [0, 1]], [[-1, 0]]),
                  mode("right", NEG, [[1, 0], [1, 0], [0, 1]], [[1, 0]])])
T3 = ((1, 1, 0), (1, 2, 0), (0, 0, 1))


def test_continuity_on_a_face_where_the_forms_differ_elsewhere():
    x = [F(2), F(3)]
    assert V(HALF["modes"][0]["F"], T3, x) == 4 + 9 and V(HALF["modes"][1]["F"], T3, x) == 20 + 9
    assert rows(HALF, {"T": T3}) == [("cover", True, COVER_WHOLE, None),
                                     ("continuity[left|right]", True, cont_ok(1), None),
                                     ("sliding[left|right]", True, NO_SLIDE, None)]


@pytest.mark.parametrize("T", [None, I2, ((1, 0), (0, 1), (0, 0))])
def test_no_continuity_row_without_a_T_of_the_size_of_F(T):
    # F has 3 rows: T absent, 2 x 2, or 3 x 2 gives no V to compare (the LMI layer refuses such a T)
    assert rows(HALF, None if T is None else {"T": T}) == [("cover", True, COVER_WHOLE, None),
                                                           ("sliding[left|right]", True, NO_SLIDE, None)]


def test_the_four_quadrants_meet_in_facets_and_at_the_origin():
    # Q1..Q4, x' = -x: opposite quadrants meet at the origin only (a 0-dimensional face, no sliding analysis),
    # neighbours in a half-axis (1-dimensional facet, normal velocity 0: no sliding).
    q = [("Q1", [[1, 0], [0, 1]]), ("Q2", [[-1, 0], [0, 1]]), ("Q3", [[-1, 0], [0, -1]]), ("Q4", [[1, 0], [0, -1]])]
    s = system(2, [mode(nm, NEG, [[1, 0], [0, 1]], E) for nm, E in q])
    want = [("cover", True, COVER_WHOLE, None)]
    for i, j, d in ((1, 2, 1), (1, 3, 0), (1, 4, 1), (2, 3, 1), (2, 4, 0), (3, 4, 1)):
        want.append((f"continuity[Q{i}|Q{j}]", True, cont_ok(d), None))
        if d == 1:
            want.append((f"sliding[Q{i}|Q{j}]", True, NO_SLIDE, None))
    assert rows(s, {"T": I2}) == want


def test_sliding_is_analysed_only_between_full_dimensional_regions():
    # 'axis' is the line x2 = 0 (not full-dimensional): it meets up/up2/low in that line, no sliding analysis;
    # up and up2 coincide (a 2-dimensional common set: not a facet); up|low and up2|low share the facet x2 = 0.
    # F_low = diag(1, 2): V_low - V_up = 3 x2^2 vanishes on the axis only.
    s = system(2, [mode("axis", NEG, [[1, 0], [0, 1]], [[0, 1], [0, -1]]), mode("up", NEG, [[1, 0], [0, 1]], [[0, 1]]),
                   mode("up2", NEG, [[1, 0], [0, 1]], [[0, 1]]), mode("low", NEG, [[1, 0], [0, 2]], [[0, -1]])])
    assert rows(s, {"T": I2}) == [
        ("cover", True, COVER_WHOLE, None),
        ("continuity[axis|up]", True, cont_ok(1), None), ("continuity[axis|up2]", True, cont_ok(1), None),
        ("continuity[axis|low]", True, cont_ok(1), None), ("continuity[up|up2]", True, cont_ok(2), None),
        ("continuity[up|low]", True, cont_ok(1), None), ("sliding[up|low]", True, NO_SLIDE, None),
        ("continuity[up2|low]", True, cont_ok(1), None), ("sliding[up2|low]", True, NO_SLIDE, None)]


def test_a_jump_on_a_two_dimensional_overlap_is_a_point_of_both_regions():
    # a and b are both the half-plane x1 >= 0; V_a = x1^2 + x2^2, V_b = 4 x1^2 + x2^2: V jumps by -3 x1^2 at every
    # point with x1 > 0.  c (x1 <= 0) agrees with both on x1 = 0.
    Fa, Fb = [[1, 0], [0, 1]], [[2, 0], [0, 1]]
    s = system(2, [mode("a", NEG, Fa, [[1, 0]]), mode("b", NEG, Fb, [[1, 0]]), mode("c", NEG, Fa, [[-1, 0]])])
    got = rows(s, {"T": I2})
    assert [r[:2] for r in got] == [("cover", True), ("continuity[a|b]", False), ("continuity[a|c]", True),
                                    ("sliding[a|c]", True), ("continuity[b|c]", True), ("sliding[b|c]", True)]
    assert got[2][2:] == (cont_ok(1), None) and got[3][2:] == (NO_SLIDE, None) and got[4][2] == cont_ok(1)
    w = [F(v) for v in got[1][3]]
    d = V(Fa, I2, w) - V(Fb, I2, w)
    assert w[0] >= 0 and d != 0 and d == -3 * w[0] ** 2  # in both regions, and V_a != V_b there
    assert got[1][2] == jump(pwa.fmt(d), "[" + ", ".join(pwa.fmt(v) for v in w) + "]")


# ---------------------------------------------------------------- cover and the constant coordinate
@pytest.mark.parametrize("k", [None, F(1, 2), F(3)])
def test_an_uncovered_point_given_by_hand(monkeypatch, k):
    # n = 1, xbar = (1): the only region xbar_0 <= 0 misses the domain xbar_0 > 0 -- the point [1] is uncovered,
    # and the restricted mode's region has no point in the domain
    if k is not None:
        rescale(monkeypatch, k)
    s = system(1, [mode("neg", [[0]], [[1]], [[-1]], [[1]])], c=0)
    assert rows(s) == [("constant coordinate", True, const_ok(0), None),
                       ("cover", False, "the point xbar = [1] lies in no region", ["1"]),
                       ("confinement[neg]", True, "the region has no point in the domain", None)]


def test_an_uncovered_open_quadrant():
    # x1 >= 0 and x2 >= 0 leave the open third quadrant (their common set, the first quadrant, is 2-dimensional)
    got = rows(system(2, [mode("e", NEG, [[1, 0]], [[1, 0]]), mode("n", NEG, [[1, 0]], [[0, 1]])]))
    assert len(got) == 1 and got[0][:2] == ("cover", False)
    w = [F(v) for v in got[0][3]]
    assert w[0] < 0 and w[1] < 0  # in neither region
    assert got[0][2] == f"the point xbar = [{pwa.fmt(w[0])}, {pwa.fmt(w[1])}] lies in no region"


@pytest.mark.parametrize("k", [None, F(1, 2), F(3)])
def test_an_uncovered_interval_of_an_affine_system(monkeypatch, k):
    # x <= -1 and x >= 1 (rows (-1, -1), (1, -1) on xbar = (x, 1)) leave -1 < x < 1; they do not meet
    if k is not None:
        rescale(monkeypatch, k)
    # (as cones they meet where xbar_1 <= -|xbar_0|, outside the domain: no common face to compare V on)
    got = rows(system(2, [mode("l", [[0, 0], [0, 0]], [[1, 0]], [[-1, -1]]),
                          mode("r", [[0, 0], [0, 0]], [[1, 0]], [[1, -1]])], c=1), {"T": ((1,),)})
    assert len(got) == 2 and got[0] == ("constant coordinate", True, const_ok(1), None) and got[1][:2] == ("cover", False)
    w = [F(v) for v in got[1][3]]
    assert w[1] == 1 and -1 < w[0] < 1
    assert got[1][2] == f"the point xbar = [{pwa.fmt(w[0])}, 1] lies in no region"


def test_the_constant_coordinate_must_have_zero_dynamics():
    # xbar = (x, 1): mode 'drift' has (xbar_1)' = x, so xbar_1 does not stay 1.  On x = 0: ok's field x' = 1 leaves
    # towards ok's own side, drift's has no normal component: no sliding.
    s = system(2, [mode("ok", [[0, 1], [0, 0]], [[1, 0]], [[1, 0]]),
                   mode("drift", [[0, 0], [1, 0]], [[1, 0]], [[-1, 0]])], c=1)
    assert rows(s) == [("constant coordinate", False, "mode 'drift': row 1 of A is not zero, so xbar_1 does not stay 1",
                        None), ("cover", True, cover_domain(1), None), ("sliding[ok|drift]", True, NO_SLIDE, None)]


# ---------------------------------------------------------------- confinement of restricted modes
REST = mode("rest", [[0, 0], [0, 0]], [[1, 0]])  # the whole space: covers, never a facet, no sliding analysis
S1 = [[1], [0]]  # range S = the x1 axis (drops xbar_2)


def confinement(md, c=1, variables=None, first_rest=False):
    s = system(2, [REST, md] if first_rest else [md, REST], c=c)
    head = [("constant coordinate", True, const_ok(c), None), ("cover", True, cover_domain(c), None)] if c is not None \
        else [("cover", True, COVER_WHOLE, None)]
    got = rows(s, variables)
    assert got[:-1] == head and got[-1][0] == f"confinement[{md['name']}]"
    return got[-1][1:]


def test_a_region_without_a_point_in_the_domain_is_confined():
    assert confinement(mode("off", [[0, 1], [0, 0]], [[1, 0]], [[0, -1]], S1)) == \
        (True, "the region has no point in the domain", None)


def test_a_region_inside_range_S():
    assert confinement(mode("axis", [[0, 0], [0, 0]], [[1, 0]], [[0, 1], [0, -1]], S1), c=None) == \
        (True, INSIDE_S, None)


def test_a_mode_that_ignores_the_constant_coordinate():
    # A = [[-1, 0], [0, 0]] and F = [[1, 0]] vanish on e_2, range S + span e_2 = R^2
    ign = "the mode ignores the constant coordinate xbar_1 (A, F vanish on it; "
    assert confinement(mode("ign", [[-1, 0], [0, 0]], [[1, 0]], [[1, 0]], S1)) == (True, ign + "no E row uses it)", None)
    # E row x + 1 >= 0 uses xbar_1: allowed only with zero multipliers for it
    md = mode("ign2", [[-1, 0], [0, 0]], [[1, 0]], [[1, 1]], S1)
    zero = "the multipliers of E rows [0], which use it, are zero)"
    assert confinement(md, variables={"U0": ((0,),), "W0": ((0,),)}) == (True, ign + zero, None)
    assert confinement(md) == (True, ign + zero, None)  # absent multipliers: the LMI layer reports them


def test_a_multiplier_on_an_E_row_that_uses_the_dropped_coordinate():
    md = mode("ign3", [[-1, 0], [0, 0]], [[1, 0]], [[1, 0], [1, 1]], S1)  # row 1 uses xbar_1, row 0 does not
    msg = "E rows [1] use xbar_1, which S drops: their multipliers in {} must be zero (the S-procedure on z would " \
          "use a constraint that does not hold)"
    Z, R1, C1 = ((0, 0), (0, 0)), ((0, 0), (0, 1)), ((0, 1), (1, 0))
    assert confinement(md, variables={"U1": Z, "W1": C1}, first_rest=True) == (False, msg.format("W1"), None)
    assert confinement(md, variables={"U1": R1, "W1": C1}, first_rest=True) == (False, msg.format("U1"), None)
    ok = (True, ("the mode ignores the constant coordinate xbar_1 (A, F vanish on it; the multipliers of E rows [1], "
                 "which use it, are zero)"), None)
    assert confinement(md, variables={"U1": Z, "W1": ((5, 0), (0, 0))}, first_rest=True) == ok
    assert confinement(md, variables={"U1": Z, "W1": Z, "X1": C1}, first_rest=True) == ok  # X1: not a multiplier


@pytest.mark.parametrize("k", [None, F(1, 2), F(3)])
def test_a_region_point_outside_range_S_given_by_hand(monkeypatch, k):
    if k is not None:
        rescale(monkeypatch, k)
    # the region x = 0 (the ray (0, t)) is not in range S = x1 axis; physical point [0, 1]
    pin = [[1, 0], [-1, 0]]
    for md in (mode("pin", [[0, 1], [0, 0]], [[1, 0]], pin, S1),   # A uses xbar_1 (an affine term)
               mode("pinF", [[-1, 0], [0, 0]], [[1, 1]], pin, S1)):  # A does not, F does
        assert confinement(md) == (False, outside("[0, 1]"), ["0", "1"])
    # range S = span e_2 (the constant only): range S + span e_2 is not R^2; the region x = 1 is the ray t (1, 1)
    assert confinement(mode("diag", [[0, 0], [0, 0]], [[1, 0]], [[1, -1], [-1, 1]], [[0], [1]])) == \
        (False, outside("[1, 1]"), ["1", "1"])


def test_a_region_point_outside_range_S_without_a_constant_coordinate():
    # the ray x1 = x2 >= 0 (t (1, 1)) against range S = x1 axis
    passed, detail, wit = confinement(mode("slant", [[0, 0], [0, 0]], [[1, 0]], [[0, 1], [1, -1], [-1, 1]], S1),
                                      c=None)
    w = [F(v) for v in wit]
    assert not passed and w[0] == w[1] > 0  # in the region, and not on the x1 axis
    assert detail == outside(f"[{pwa.fmt(w[0])}, {pwa.fmt(w[1])}]")


# ---------------------------------------------------------------- the small helpers, by hand
def test_witness_rendering_scales_to_the_physical_point():
    assert pwa._vec([F(1, 2), F(-3)]) == ["1/2", "-3"]
    assert pwa._show([F(1, 2), F(-3)], None) == "[0.5, -3]" and pwa._physical([F(1, 2), F(-3)], None) == ["1/2", "-3"]
    assert pwa._show([F(3), F(2)], 1) == "[1.5, 1]" and pwa._physical([F(3), F(2)], 1) == ["3/2", "1"]  # / 2
    assert pwa._show([F(1), F(1, 2)], 1) == "[2, 1]" and pwa._physical([F(1), F(1, 2)], 1) == ["2", "1"]  # / (1/2)
    # only a point with xbar_c > 0 is a physical state (a ray of the domain): others are shown as they are
    assert pwa._show([F(1), F(-2)], 1) == "[1, -2]" and pwa._physical([F(1), F(-2)], 1) == ["1", "-2"]
    assert pwa._show([F(1), F(0)], 1) == "[1, 0]" and pwa._physical([F(1), F(0)], 1) == ["1", "0"]


def test_which_multipliers_touch_the_rows():
    assert pwa._uses_rows(M((1, 1), (1, 1)), []) is False  # no row asked
    assert pwa._uses_rows(None, [0]) is False  # absent (the LMI layer reports it)
    assert pwa._uses_rows([[F(0), F(0)], [F(0)]], [0]) is True  # malformed: ragged
    assert pwa._uses_rows(M((0,)), [1]) is True  # malformed: row 1 of a 1 x 1 matrix
    assert pwa._uses_rows(M((0, 0), (0, 0)), [0, 1]) is False
    assert pwa._uses_rows(M((0, 0), (0, 5)), [0]) is False  # nonzero only outside row/column 0
    assert pwa._uses_rows(M((0, 0), (2, 0)), [0]) is True  # column 0 (M not symmetric)
    assert pwa._uses_rows(M((0, 2), (0, 0)), [0]) is True  # row 0
    assert pwa._uses_rows(M((0, 0), (0, 5)), [1]) is True


def test_the_jump_witness_probes_by_hand():
    E2 = [[F(1), F(0)], [F(0), F(1)]]
    h = ph.Hull(implicit=(), interior=[F(1), F(1)], basis=E2)
    Q = M((1, 0), (0, 1))  # C = the first quadrant, p = (1, 1)
    assert pwa._quad_witness(ph.Hull((0, 1), [F(0), F(0)], []), Q, M((1, 0), (0, 1))) is None  # the origin only
    assert pwa._quad_witness(h, Q, M((0, 0), (0, 0))) is None
    assert pwa._quad_witness(h, Q, M((1, 0), (0, 2))) == [F(1), F(1)]  # q(p) = 3
    # q = x^2 - y^2: q(p) = 0; d = e1, big = 1, eps = 1/4: q(5/4, 1) = 9/16
    assert pwa._quad_witness(h, Q, M((1, 0), (0, -1))) == [F(5, 4), F(1)]
    # q = 8x^2 - 18xy + 10y^2: zero at p and at p + e1/4, q(p + e1/2) = q(3/2, 1) = 18 - 27 + 10 = 1
    D = M((8, -9), (-9, 10))
    assert quad(D, [F(1), F(1)]) == 0 and quad(D, [F(5, 4), F(1)]) == 0
    assert pwa._quad_witness(h, Q, D) == [F(3, 2), F(1)]
    # q = 2xy on the whole plane (no rows: eps = 1/2), p = 0: zero along e1 and e2, q(1/2, 1/2) = 1/2 on e1 + e2
    h0 = ph.Hull(implicit=(), interior=[F(0), F(0)], basis=E2)
    assert pwa._quad_witness(h0, [], M((0, 1), (1, 0))) == [F(1, 2), F(1, 2)]
    # q = 2xy + y^2: zero along e1, then e1 + e2 (before e2 alone): q(1/2, 1/2) = 3/4
    assert pwa._quad_witness(h0, [], M((0, 1), (1, 1))) == [F(1, 2), F(1, 2)]
    # 3-d, q = 2xy + 2xz: e1 (zero), then e1 + e2 comes before e1 + e3
    E3 = [[F(int(i == j)) for j in range(3)] for i in range(3)]
    h3 = ph.Hull(implicit=(), interior=[F(0)] * 3, basis=E3)
    assert pwa._quad_witness(h3, [], M((0, 1, 1), (1, 0, 0), (1, 0, 0))) == [F(1, 2), F(1, 2), F(0)]
    # a hull with implicit rows: C = {z >= 0, -z >= 0, x >= 0, y >= 0}, hull z = 0 (basis e1, e2), p = (1, 1, 0);
    # q = x^2 - y^2: the step along e1 is bounded by the free rows x, y (big = 1): eps = 1/4, q(5/4, 1, 0) = 9/16
    hz = ph.Hull(implicit=(0, 1), interior=[F(1), F(1), F(0)], basis=[E3[0], E3[1]])
    G = M((0, 0, 1), (0, 0, -1), (1, 0, 0), (0, 1, 0))
    assert pwa._quad_witness(hz, G, M((1, 0, 0), (0, -1, 0), (0, 0, 0))) == [F(5, 4), F(1), F(0)]


# ---------------------------------------------------------------- check(): the certificate layer
def _jr1998():
    import json
    from pathlib import Path

    return json.loads((Path(__file__).resolve().parents[1] / "certificates" / "jr1998-two-half-planes.json").read_text())


def _canonical_sha(sysd):
    """SHA-256 of the canonical form, by the rule of the format (sorted keys, (',', ':'), entries as reduced p/q)."""
    import hashlib
    import json

    def m(X):
        return None if X is None else [[str(F(str(v))) for v in r] for r in X]

    doc = {"name": sysd["name"], "n": sysd["n"], "constant_coordinate": sysd.get("constant_coordinate"),
           "modes": [{"name": d["name"], "A": m(d["A"]), "F": m(d["F"]), "E": m(d.get("E")), "S": m(d.get("S"))}
                     for d in sysd["modes"]]}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode("utf-8")).hexdigest()


NOTES = (("Witness points are physical states (xbar_c = 1 when there is a constant coordinate); LMI witness vectors "
          "are in the mode's basis coordinates z (xbar = S_j z)."),
         ("Sliding is excluded on common facets; sets of dimension <= n - 2 where regions meet are not analysed "
          "(for n = 2 that is the origin only)."))


def _check(cert):
    from ppmc_verify.checker import check_certificate

    return check_certificate(cert)


def test_a_valid_pwa_certificate_every_row():
    cert = _jr1998()
    sha = _canonical_sha(cert["system"])
    assert cert["system_sha256"] == sha
    r = _check(cert)
    # x' = A x on x1 <= 0 / x1 >= 0; on x1 = 0, x = (0, t): left x1' = -4t (into x1 > 0 iff t < 0), right x1' = -4t
    # (back into x1 < 0 iff t > 0): never both -- no sliding
    lmi = ["symmetric T", "symmetric U0", "symmetric W0", "symmetric U1", "symmetric W1", "nonneg U0", "nonneg W0",
           "nonneg U1", "nonneg W1", "positivity[left]", "decrease[left]", "positivity[right]", "decrease[right]"]
    assert [(c.name, c.passed, c.detail) for c in r.checks[:5]] == [
        ("system_sha256", True, "SHA-256 of the system matches"),
        ("multiplier type", True, "variant nonneg uses nonneg multipliers"), ("cover", True, COVER_WHOLE),
        ("continuity[left|right]", True, cont_ok(1)), ("sliding[left|right]", True, NO_SLIDE)]
    assert [c.name for c in r.checks[5:]] == lmi and all(c.passed for c in r.checks)
    assert r.status is Status.HOLDS and r.message == "valid: all 18 checks passed exactly" and r.failing is None
    assert r.notes == NOTES and r.kind == "pwa" and r.subject == "system 'jr1998-two-half-planes'"
    assert r.sha256 == sha and r.covers == pwa.COVERS and r.covers.startswith("V is a piecewise quadratic Lyapunov")


def test_a_wrong_system_hash_stops_before_the_structure():
    cert = _jr1998()
    cert["system_sha256"] = "0123456789abcdef" * 4
    r = _check(cert)
    # the stored value cut to its first 16 characters, the true hash's first 16 (safe() adds its own "..." to a cut
    # value, the message another: not asserted either way)
    detail = r.checks[0].detail
    assert detail.startswith("stored 0123456789abcdef...") and "0123456789abcdef0" not in detail
    assert detail.endswith(f"..., the system hashes to {_canonical_sha(cert['system'])[:16]}...")
    assert [(c.name, c.passed) for c in r.checks] == [("system_sha256", False), ("multiplier type", True)]
    assert r.checks[1].detail == "variant nonneg uses nonneg multipliers"
    assert r.status is Status.FAILS and r.failing == "system_sha256" and r.message == "invalid: system_sha256: " + detail


@pytest.mark.parametrize("variant,mult,ok,detail", [
    ("pd", "nonneg", False, "variant pd needs pd multipliers, file says nonneg"),
    ("common", "pd", False, "variant common needs nonneg multipliers, file says pd"),
    ("pd", "pd", True, "variant pd uses pd multipliers")])
def test_the_multiplier_type_of_each_variant(variant, mult, ok, detail):
    cert = _jr1998() | {"variant": variant, "multipliers": mult}
    r = _check(cert)
    assert [(c.name, c.passed, c.detail) for c in r.checks[:2]] == [
        ("system_sha256", True, "SHA-256 of the system matches"), ("multiplier type", ok, detail)]
    assert [c.name for c in r.checks[2:5]] == ([] if not ok else ["cover", "continuity[left|right]", "sliding[left|right]"])
    assert r.status is Status.FAILS  # pd: U0 = 0 is not positive definite
    if not ok:
        assert r.failing == "multiplier type" and len(r.checks) == 2


def test_the_common_variant_compares_the_common_V():
    # the LINE system (V jumps by -3 at x = 0 with its own F) as a certificate: the common variant replaces every
    # F by the coordinates all modes keep (both here: F = I), so V_left = V_right and continuity holds
    s = LINE | {"name": "line"}
    base = {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": s, "system_sha256": _canonical_sha(s), "multipliers": "nonneg", "scaling": None,
            "variables": {"T": [["1", "0"], ["0", "1"]]}, "variables_float": {}, "margins": {"x": "1"},
            "solver": {}, "tool": {}}
    own = _check(base | {"variant": "nonneg"})
    common = _check(base | {"variant": "common"})
    rows_own = {c.name: (c.passed, c.detail) for c in own.checks}
    rows_common = {c.name: (c.passed, c.detail) for c in common.checks}
    assert rows_own["continuity[left|right]"] == (False, jump("-3", "[0, 1]"))
    assert own.failing == "continuity[left|right]" and own.witness == ["0", "1"]
    assert rows_common["continuity[left|right]"] == (True, cont_ok(1))
    assert rows_common["system_sha256"] == (True, "SHA-256 of the system matches")  # the hash is of the file's system
    assert common.failing == "sliding[left|right]" and common.witness == ["0", "1"]
    missing = "missing variable(s) ['U0', 'W0', 'U1', 'W1'] for this system"
    assert rows_own["variables present"] == rows_common["variables present"] == (False, missing)


def test_every_restricted_mode_gets_its_row_and_every_meeting_pair_its_face():
    # ign (ignores xbar_1), off (no point in the domain), ign3 (a multiplier on a row using xbar_1), pin (the
    # ray x = 0 outside range S): each has its own confinement row, whatever the ones before it gave.  With one
    # F for all, V agrees everywhere; off meets nobody in the domain (ign|off comes before ign's other pairs), the
    # rest meet in x >= 0 (2-d) or x = 0.
    s = system(2, [mode("ign", [[-1, 0], [0, 0]], [[1, 0]], [[1, 0]], S1),
                   mode("off", [[0, 1], [0, 0]], [[1, 0]], [[0, -1]], S1),
                   mode("ign3", [[-1, 0], [0, 0]], [[1, 0]], [[1, 0], [1, 1]], S1),
                   mode("pin", [[0, 1], [0, 0]], [[1, 0]], [[1, 0], [-1, 0]], S1), REST], c=1)
    got = rows(s, {"T": ((1,),), "U2": ((0, 0), (0, 0)), "W2": ((0, 1), (1, 0))})
    assert got == [
        ("constant coordinate", True, const_ok(1), None), ("cover", True, cover_domain(1), None),
        ("confinement[ign]", True, ("the mode ignores the constant coordinate xbar_1 (A, F vanish on it; no E row "
                                    "uses it)"), None),
        ("confinement[off]", True, "the region has no point in the domain", None),
        ("confinement[ign3]", False, ("E rows [1] use xbar_1, which S drops: their multipliers in W2 must be zero "
                                      "(the S-procedure on z would use a constraint that does not hold)"), None),
        ("confinement[pin]", False, outside("[0, 1]"), ["0", "1"]),
        ("continuity[ign|ign3]", True, cont_ok(2), None), ("continuity[ign|pin]", True, cont_ok(1), None),
        ("continuity[ign|rest]", True, cont_ok(2), None), ("continuity[ign3|pin]", True, cont_ok(1), None),
        ("continuity[ign3|rest]", True, cont_ok(2), None), ("continuity[pin|rest]", True, cont_ok(1), None)]


def test_in_one_dimension_the_common_facet_is_the_origin():
    # x' = -x on x >= 0 and on x <= 0: they meet at 0 (dimension 0 = n - 1), where both fields vanish
    s = system(1, [mode("pos", [[-1]], [[1]], [[1]]), mode("neg", [[-1]], [[1]], [[-1]])])
    assert rows(s) == [("cover", True, COVER_WHOLE, None), ("sliding[pos|neg]", True, NO_SLIDE, None)]


def test_the_step_off_range_S_stays_in_the_domain(monkeypatch):
    # xbar = (1, x, y), the region x = -1 (rows xbar_0 + xbar_1 >= 0 and <= 0), y >= 0; its hull is
    # {xbar_0 + xbar_1 = 0} with basis b1 = (-1, 1, 0), b2 = (0, 0, 1).  Given the relative-interior point
    # p = (1, -1, 1) (x = -1, y = 1), which lies in range S = span{(1, -1, 1), (0, 1, 0)}: the step along b1 must
    # keep every non-implicit row of the region -- y >= 0 (0 along b1) and the domain row xbar_0 (-1 along b1) --
    # positive: eps = 1 / (1 + 1), the point (1/2, -1/2, 1), physically (1, -1, 2).
    E = [[1, 1, 0], [-1, -1, 0], [0, 0, 1]]
    p = [F(1), F(-1), F(1)]
    real = pwa.hull

    def given_interior(G, n, extra=()):
        h = real(G, n, extra)
        if h is not None and [list(r) for r in G[:3]] == M(*E) and len(h.basis) == 2:
            assert all(dot(G[k], p) == 0 if k in h.implicit else dot(G[k], p) >= 1 for k in range(len(G)))
            assert all(dot(r, p) >= 1 for r in extra)
            return ph.Hull(h.implicit, p, h.basis)
        return h

    monkeypatch.setattr(pwa, "hull", given_interior)
    S = [[1, 0], [-1, 1], [1, 0]]
    s = system(3, [mode("m", [[0, 0, 0], [1, 0, 0], [0, 0, 0]], [[0, 1, 0]], E, S),
                   mode("rest", [[0, 0, 0], [0, 0, 0], [0, 0, 0]], [[0, 1, 0]])], c=0)
    got = rows(s)
    assert got == [("constant coordinate", True, const_ok(0), None), ("cover", True, cover_domain(0), None),
                   ("confinement[m]", False, outside("[1, -1, 2]"), ["1", "-1", "2"])]
    w = [F(1), F(-1), F(2)]  # in the region, and off range S: (1, 0, -1) . S = 0, (1, 0, -1) . w = -1
    assert all(dot(r, w) >= 0 for r in M(*E)) and dot([F(1), F(0), F(-1)], w) != 0
    assert all(dot([F(1), F(0), F(-1)], [F(S[i][j]) for i in range(3)]) == 0 for j in range(2))
