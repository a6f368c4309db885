"""Kill tests for the checker's exact linear feasibility (issue 20, ppmc_verify/checker/lp.py).

Independent references: hand-built systems whose answer is known (a box, an empty strip, a degenerate row), and for
random small systems a second solver (scipy's HiGHS ``linprog``, floats; only systems it decides with a clear margin
are compared).  Every answer's certificate is re-verified here in ``fractions``, by the test's own loops.
"""

from __future__ import annotations

import random
from fractions import Fraction as F

import pytest

from ppmc_verify.checker import lp
from ppmc_verify.errors import CertificateFormatError


@pytest.fixture(autouse=True)
def _budget():
    lp.reset_budget()
    yield
    lp.reset_budget()


def point_ok(A, b, x):
    return all(sum(a * v for a, v in zip(row, x)) >= bi for row, bi in zip(A, b))


def farkas_ok(A, b, y, n):
    return (all(v >= 0 for v in y) and all(sum(y[i] * A[i][k] for i in range(len(A))) == 0 for k in range(n))
            and sum(yi * bi for yi, bi in zip(y, b)) > 0)


def decide(A, b, n):
    A = [[F(x) for x in r] for r in A]
    b = [F(x) for x in b]
    res = lp.feasible(A, b, n)
    if res.feasible:
        assert res.farkas is None and len(res.point) == n and point_ok(A, b, res.point)
    else:
        assert res.point is None and len(res.farkas) == len(A) and farkas_ok(A, b, res.farkas, n)
    return res.feasible


@pytest.mark.parametrize("A, b, n, answer", [
    ([], [], 3, True),
    ([[1]], [1], 1, True),  # x >= 1
    ([[1], [-1]], [1, 0], 1, False),  # x >= 1, x <= 0
    ([[1], [-1]], [1, -1], 1, True),  # x = 1 exactly
    ([[1], [-1]], [1, -2], 1, True),  # 1 <= x <= 2
    ([[1], [-1]], [1, -F(1, 2)], 1, False),  # x >= 1, x <= 1/2
    ([[1], [-1]], [F(1, 2), -F(1, 3)], 1, False),  # x >= 1/2, x <= 1/3
    ([[0, 0]], [0], 2, True),  # 0 >= 0
    ([[0, 0]], [1], 2, False),  # 0 >= 1: y = [1]
    ([[0, 0]], [-1], 2, True),
    ([[1, 0], [0, 1], [-1, -1]], [0, 0, -1], 2, True),  # the triangle x, y >= 0, x + y <= 1
    ([[1, 0], [0, 1], [-1, -1]], [0, 0, F(1, 100)], 2, False),  # x, y >= 0, x + y <= -1/100
    ([[1, 1], [1, -1], [-2, 0]], [2, 2, -4], 2, True),  # x + y >= 2, x - y >= 2, x <= 2: the point (2, 0)
    ([[1, 1], [1, -1], [-2, 0]], [2, 2, -3], 2, False),  # ... x <= 3/2
    ([[-1, 0], [0, -1], [1, 1]], [-1, -1, 2], 2, True),  # x, y <= 1, x + y >= 2: the corner (1, 1)
    ([[-1, 0], [0, -1], [1, 1]], [-1, -1, F(201, 100)], 2, False),
    ([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]], [1, 1, 1, -3], 3, True),  # one point (1, 1, 1)
    ([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]], [1, 1, 1, -F(299, 100)], 3, False),
    ([[2, -3]], [-7], 2, True), ([[-5]], [10], 1, True), ([[-5]], [-10], 1, True),
    ([[1, 2], [2, 4]], [1, 2], 2, True), ([[1, 2], [-2, -4]], [1, -1], 2, False),
])
def test_hand_built_systems(A, b, n, answer):
    assert decide(A, b, n) is answer


def test_the_empty_system_is_the_origin_and_costs_nothing():
    lp.reset_budget(0)
    res = lp.feasible([], [], 4)
    assert res.feasible and res.point == [0, 0, 0, 0]


def test_the_work_limit():
    lp.reset_budget(2)
    assert lp.feasible([[F(1)]], [F(0)], 1).feasible
    assert lp.feasible([[F(1)]], [F(0)], 1).feasible
    with pytest.raises(CertificateFormatError) as exc:
        lp.feasible([[F(1)]], [F(0)], 1)
    assert str(exc.value) == ("the system needs more than 2000 exact feasibility problems (work limit of the checker; "
                              "fewer modes or region rows)")
    lp.reset_budget()
    assert lp._budget["left"] == lp.MAX_LPS == 2000


def test_the_verifiers_by_hand():
    A, b = [[F(1), F(0)], [F(0), F(1)], [F(-1), F(-1)]], [F(0), F(0), F(-1)]
    assert lp._verify_point(A, b, [F(0), F(0)]) and lp._verify_point(A, b, [F(1), F(0)])  # on the edges
    assert not lp._verify_point(A, b, [F(1), F(1, 10**9)])
    assert not lp._verify_point(A, b, [F(-1, 10**9), F(0)])
    A2, b2 = [[F(1)], [F(-1)]], [F(1), F(0)]
    assert lp._verify_farkas(A2, b2, [F(1), F(1)], 1)
    assert lp._verify_farkas(A2, b2, [F(3), F(3)], 1)
    assert not lp._verify_farkas(A2, b2, [F(1), F(2)], 1)  # A^T y != 0
    assert not lp._verify_farkas(A2, b2, [F(-1), F(-1)], 1)  # y < 0
    # a negative multiplier that passes the other two rules: A^T y = 1 - 1 = 0, b^T y = 1 > 0; only y >= 0 refuses it
    assert not lp._verify_farkas([[F(1)], [F(2)]], [F(1), F(0)], [F(1), F(-1, 2)], 1)
    assert not lp._verify_farkas([[F(1)], [F(2)]], [F(1), F(0)], [F(4), F(-2)], 1)
    assert not lp._verify_farkas([[F(2)], [F(1)]], [F(0), F(1)], [F(-1, 2), F(1)], 1)  # the first one negative
    assert lp._verify_farkas([[F(1)], [F(-2)]], [F(1), F(0)], [F(2), F(1)], 1)
    assert not lp._verify_farkas(A2, b2, [F(0), F(0)], 1)  # b^T y = 0 is no contradiction
    assert not lp._verify_farkas([[F(1)], [F(-1)]], [F(0), F(0)], [F(1), F(1)], 1)  # b^T y = 0
    assert not lp._verify_farkas([[F(1), F(0)], [F(-1), F(1)]], [F(1), F(0)], [F(1), F(1)], 2)  # second column
    assert lp._verify_farkas([[F(0), F(0)]], [F(1)], [F(1)], 2)


def test_random_systems_against_highs():
    from scipy.optimize import linprog

    rng = random.Random(20)
    compared = {True: 0, False: 0}
    for _ in range(120):
        n, m = rng.randint(1, 3), rng.randint(1, 6)
        A = [[F(rng.randint(-4, 4)) for _ in range(n)] for _ in range(m)]
        b = [F(rng.randint(-6, 6), rng.randint(1, 3)) for _ in range(m)]
        # max t s.t. A x >= b + t, t <= 1: t* > 0 feasible with margin, t* < 0 infeasible with margin
        c = [0.0] * n + [-1.0]
        Aub = [[-float(x) for x in r] + [1.0] for r in A]
        bub = [-float(x) for x in b]
        ref = linprog(c, A_ub=Aub, b_ub=bub, bounds=[(None, None)] * n + [(None, 1.0)], method="highs")
        if ref.status != 0 or abs(ref.x[-1]) < 1e-6:
            continue
        expect = bool(ref.x[-1] > 0)
        assert decide(A, b, n) is expect, (A, b)
        compared[expect] += 1
    assert compared[True] >= 20 and compared[False] >= 20, compared


def test_phase1_on_its_own_equations():
    # M z = r, z >= 0: z = (1, 2) is the only solution of z1 = 1, z2 = 2
    z, pi = lp._phase1([[F(1), F(0)], [F(0), F(1)]], [F(1), F(2)])
    assert pi is None and z == [1, 2]
    # z1 + z2 = -1 has no z >= 0: pi^T M <= 0, pi^T r > 0
    z, pi = lp._phase1([[F(1), F(1)]], [F(-1)])
    assert z is None and pi[0] * -1 > 0 and all(pi[0] * x <= 0 for x in (1, 1))
    # a row with its own slack column and one needing an artificial; z = (1/2, 0, 3/2)
    M = [[F(2), F(1), F(0)], [F(1), F(-1), F(1)]]
    z, pi = lp._phase1(M, [F(1), F(2)])
    assert pi is None and all(v >= 0 for v in z)
    assert [sum(a * v for a, v in zip(r, z)) for r in M] == [1, 2]


# -- the fallback branch of ``feasible`` (the Farkas system solved on its own) --------------------------------------
# With a correct phase I its multipliers are a Farkas certificate, so the branch is reached only when they do not
# verify.  Phase I's first call (on the system itself) is replaced by one that returns no point and a wrong
# multiplier; every later call is the real phase I.  The answer must still be decided and verified, never guessed.

def _first_call_lies(monkeypatch, wrong):
    real, calls = lp._phase1, []

    def phase1(M, r):
        calls.append(len(M))
        return (None, wrong(len(M))) if len(calls) == 1 else real(M, r)

    monkeypatch.setattr(lp, "_phase1", phase1)
    return calls


@pytest.mark.parametrize("A, b, n", [
    ([[1], [-1]], [1, 0], 1),  # x >= 1, x <= 0
    ([[1, 1], [1, -1], [-2, 0]], [2, 2, -3], 2),
    ([[-1, 0], [0, -1], [1, 1]], [-1, -1, F(201, 100)], 2),
    ([[1, 2], [-2, -4]], [1, -1], 2),
])
def test_an_infeasible_system_is_decided_by_the_fallback_with_a_verified_farkas_vector(monkeypatch, A, b, n):
    calls = _first_call_lies(monkeypatch, lambda m: [F(-1)] * m)  # negative: fails _verify_farkas
    A = [[F(x) for x in r] for r in A]
    b = [F(x) for x in b]
    res = lp.feasible(A, b, n)
    assert len(calls) == 2  # the fallback ran (its system has n + 1 rows)
    assert calls[1] == n + 1
    assert res.feasible is False and res.point is None
    assert len(res.farkas) == len(A) and farkas_ok(A, b, res.farkas, n)


@pytest.mark.parametrize("A, b, n", [([[1]], [1], 1), ([[-1, 0], [0, -1], [1, 1]], [-1, -1, 2], 2), ([[2, -3]], [-7], 2)])
def test_a_feasible_system_never_gets_infeasible_from_the_fallback(monkeypatch, A, b, n):
    # phase I "lost" the point: the fallback finds no Farkas vector (none exists) and says so -- an error, not an answer
    _first_call_lies(monkeypatch, lambda m: [F(1)] * m)
    A = [[F(x) for x in r] for r in A]
    b = [F(x) for x in b]
    with pytest.raises(lp.LpError, match=r"^neither a point nor a Farkas certificate was found$"):
        lp.feasible(A, b, n)


def test_a_fallback_vector_that_does_not_verify_is_an_error(monkeypatch):
    # x >= 1, x <= 0 (n = 1, m = 2): the system's phase I has rows of width 2n + m = 4, the Farkas system's of m + 1 = 3.
    # Both lie: no point and a negative multiplier, then the fallback's y = (1, 0), t = 0 -- A^T y = 1, not 0
    A, b = [[F(1)], [F(-1)]], [F(1), F(0)]
    monkeypatch.setattr(lp, "_phase1", lambda M, r: (None, [F(-1)] * len(M)) if len(M[0]) == 4 else ([F(1), F(0), F(0)], None))
    with pytest.raises(lp.LpError, match=r"^phase I returned a Farkas vector that does not verify$"):
        lp.feasible(A, b, 1)


def test_a_point_from_phase1_that_violates_the_system_is_an_error(monkeypatch):
    # x >= 1 (n = 1, m = 1): phase I's variables are (u, v, s); u = v = 0 gives x = 0, which violates x >= 1
    monkeypatch.setattr(lp, "_phase1", lambda M, r: ([F(0), F(0), F(0)], None))
    with pytest.raises(lp.LpError, match=r"^phase I returned a point that violates the system$"):
        lp.feasible([[F(1)]], [F(1)], 1)
