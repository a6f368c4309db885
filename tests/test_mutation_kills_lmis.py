"""Mutation testing of checker/lmis.py (issue 20): the invariance of range S_j under A_j (J&R's restricted modes)
decided on hand systems -- a survivor of mutmut let a mode pass with S of full column rank whose range A leaves, or
(``and`` made ``or``).  A rank-deficient S is refused before, by the system reader.

Then every other check's decision and one-line message on hand systems: duplicate mode names, missing or
non-symmetric variables, a negative multiplier entry, continuity across a boundary, F0 e3 = 0, missing or
non-positive margins, and a failing LMI's pivot, eigenvalue and witness (derived by hand in each test).  A message
is what a user or a script reads: a changed text is an observable change."""

from __future__ import annotations

from fractions import Fraction

import pytest

from ppmc_verify.checker import core as ck
from ppmc_verify.errors import CertificateFormatError


def _invariance(A, S):
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "inv", "n": 2,
         "modes": [{"name": "m", "A": A, "F": [[1, 0], [0, 1]], "E": [], "S": S}]}
    T = [[Fraction(1), Fraction(0)], [Fraction(0), Fraction(1)]]
    res = ck.check_system(ck.pwa_system(s), {"T": T}, {"positivity[m]": Fraction(1, 2), "decrease[m]": Fraction(1, 2)},
                          "nonneg")
    return next(c for c in res.checks if c.name == "invariance[m]")


@pytest.mark.parametrize("A, S, ok", [
    ([[-1, 1], [0, -2]], [[1], [0]], True),  # A e1 = -e1: the x1 axis is invariant
    ([[0, 1], [1, 0]], [[1], [0]], False),  # A e1 = e2: full column rank, range not invariant
    ([[-1, 0], [0, -2]], [[1, 0], [0, 1]], True),  # the whole plane
])
def test_range_s_invariance_by_hand(A, S, ok):
    c = _invariance(A, S)
    assert c.passed is ok
    assert c.detail == ("range S is A-invariant, S of full column rank" if ok
                        else "range S is not invariant under A (or S is rank deficient)")


def test_a_rank_deficient_s_is_refused_by_the_reader():
    # the rank half of the invariance test is the system reader's rule too: such an S never reaches check_lmis
    with pytest.raises(CertificateFormatError, match=r"system.modes\[0\].S: must be an n x k matrix of full column rank"):
        _invariance([[-1, 0], [0, -1]], [[1, 1], [0, 0]])


# ---- the messages and decisions of check_lmis on hand systems (every expected text written from the rule)
Fr = Fraction
Check = ck.Check


def _mat(*rows):
    return [[Fr(x) for x in r] for r in rows]


I1, I2 = _mat((1,)), _mat((1, 0), (0, 1))
NEG_I2 = _mat((-1, 0), (0, -1))


def _mode(name, n=1, F=None, E=()):
    A = _mat((-1,)) if n == 1 else NEG_I2
    return ck.ExactMode(name, A, F or (I1 if n == 1 else I2), [list(r) for r in E])


def _system(*modes, boundaries=(), jump=None):
    return ck.ExactSystem("hand", tuple(modes), tuple(boundaries), jump)


def _named(res, name):
    return [c for c in res.checks if c.name == name]


def test_a_mode_name_used_twice_is_refused_naming_it():
    s = _system(_mode("a"), _mode("b"), _mode("b"))
    msg = "mode name 'b' is used twice (checks are per mode: names must be unique)"
    with pytest.raises(CertificateFormatError) as e:
        ck.check_system(s, {"T": I1}, {}, "nonneg")
    assert str(e.value) == msg
    with pytest.raises(CertificateFormatError) as e:
        ck.lmi_matrices(s, I1, {}, {})
    assert str(e.value) == msg


def test_missing_multipliers_are_named():
    s = _system(_mode("m", 2, E=I2))  # a region row set: U0 and W0 are needed
    res = ck.check_system(s, {"T": I2}, {}, "nonneg")
    assert res.checks == [Check("variables present", False, "missing variable(s) ['U0', 'W0'] for this system")]
    assert res.message == "invalid: variables present: missing variable(s) ['U0', 'W0'] for this system"


def test_symmetry_and_size_of_each_variable():
    s = _system(_mode("m", 2, E=I2))
    res = ck.check_system(s, {"T": _mat((1, 2), (0, 1)), "U0": I1, "W0": I2}, {}, "nonneg")
    assert res.checks == [Check("symmetric T", False, "T must be a symmetric 2x2 matrix"),
                          Check("symmetric U0", False, "U0 must be a symmetric 2x2 matrix"),
                          Check("symmetric W0", True, "W0 is a symmetric 2x2 matrix")]  # then nothing else
    assert res.message == "invalid: symmetric T: T must be a symmetric 2x2 matrix"


def test_a_negative_multiplier_entry_is_named_with_its_value():
    s = _system(_mode("m", 2, E=I2))
    W = _mat((2, -3), (-3, 5))  # symmetric; first negative entry in row-major order: [0][1]
    res = ck.check_system(s, {"T": I2, "U0": I2, "W0": W}, {}, "nonneg")
    assert _named(res, "nonneg U0") == [Check("nonneg U0", True, "U0 has nonnegative entries")]
    assert _named(res, "nonneg W0") == [Check("nonneg W0", False, "W0[0][1] = -3 < 0")]
    assert res.message == "invalid: nonneg W0: W0[0][1] = -3 < 0"


def test_continuity_across_a_boundary_by_hand():
    # F_a - F_b = [[0, -1], [0, 0]]: every row a multiple of h = [0, 1] (vanishes on x2 = 0), not of [1, 0]; h = 0
    # is no boundary at all
    s = _system(_mode("a", 2), _mode("b", 2, F=_mat((1, 1), (0, 1))),
                boundaries=[(0, 1, [Fr(0), Fr(1)]), (1, 0, [Fr(1), Fr(0)]), (0, 1, [Fr(0), Fr(0)])])
    res = ck.check_system(s, {"T": I2}, {}, "nonneg")
    assert [c for c in res.checks if c.name.startswith("continuity")] == [
        Check("continuity[a|b]", True, "F_i - F_j vanishes on h^T xbar = 0"),
        Check("continuity[b|a]", False, "a row of F_i - F_j is not a multiple of h^T"),
        Check("continuity[a|b]", False, "a row of F_i - F_j is not a multiple of h^T")]
    assert res.message == "invalid: continuity[b|a]: a row of F_i - F_j is not a multiple of h^T"


@pytest.mark.parametrize("F, ok", [(_mat((1, 0), (0, 0)), True), (I2, False)])
def test_the_first_mode_form_must_not_see_the_jumping_coordinate(F, ok):
    res = ck.check_system(_system(_mode("a", 2, F=F), jump=1), {"T": I2}, {}, "nonneg")
    detail = ("V in Omega0 does not depend on xbar_3 (which jumps at a switch)" if ok
              else "F0 e3 != 0: V is discontinuous at the switch of xbar_3")
    assert _named(res, "F0 e3 = 0") == [Check("F0 e3 = 0", ok, detail)]


def test_margins_missing_or_not_positive_are_named_for_every_inequality():
    # one mode, A = -1, F = 1, T = 1: positivity M = [1], decrease M = -(A P + P A) = [2]
    s = _system(_mode("a"))
    sym = Check("symmetric T", True, "T is a symmetric 1x1 matrix")
    res = ck.check_system(s, {"T": I1}, {}, "nonneg")
    assert res.checks == [sym, Check("positivity[a]", False, "no margin stated for this inequality"),
                          Check("decrease[a]", False, "no margin stated for this inequality")]
    res = ck.check_system(s, {"T": I1}, {"positivity[a]": Fr(0), "decrease[a]": Fr(-1, 2)}, "nonneg")
    rule = "is not positive (strict inequality needs a margin > 0)"
    assert res.checks == [sym, Check("positivity[a]", False, f"stated margin 0 {rule}"),
                          Check("decrease[a]", False, f"stated margin -0.5 {rule}")]
    res = ck.check_system(s, {"T": I1}, {"positivity[a]": Fr(1, 2), "decrease[a]": Fr(1, 2)}, "nonneg")
    assert res.checks == [sym, Check("positivity[a]", True, "exact: M - 0.5 I > 0 (all LDL^T pivots positive)"),
                          Check("decrease[a]", True, "exact: M - 0.5 I > 0 (all LDL^T pivots positive)")]
    assert res.success and res.message == "valid: all 3 checks passed exactly"


def test_a_failing_inequality_reports_pivot_eigenvalue_and_witness():
    # T = [[1, 2], [2, 1]], A = -I, m = 1/2.  positivity: M - m I = [[1/2, 2], [2, 1/2]]: d0 = 1/2, l = 4,
    # d1 = 1/2 - 16/2 = -15/2, v = [-4, 1] (v^T (M - m I) v = -15/2), eigenvalues 1/2 -+ 2.  decrease: 2T - m I =
    # [[3/2, 4], [4, 3/2]]: l = 8/3, d1 = 3/2 - (64/9)(3/2) = -55/6, v = [-8/3, 1], eigenvalues 3/2 -+ 4.
    s = _system(_mode("a", 2))
    res = ck.check_system(s, {"T": _mat((1, 2), (2, 1))}, {"positivity[a]": Fr(1, 2), "decrease[a]": Fr(1, 2)},
                          "nonneg")
    pos = ("M - 0.5 I is not positive definite: pivot 1 = -7.5, smallest eigenvalue -1.5, witness v = [-4, 1] "
           "with v^T (M - m I) v = -7.5")
    dec = ("M - 0.5 I is not positive definite: pivot 1 = -9.16667, smallest eigenvalue -2.5, witness v = "
           "[-2.66667, 1] with v^T (M - m I) v = -9.16667")
    assert res.checks[1:] == [Check("positivity[a]", False, pos), Check("decrease[a]", False, dec)]
    assert res.message == f"invalid: positivity[a]: {pos}"
    assert res.witness == ["-4", "1"] and res.min_eigenvalue == pytest.approx(-1.5)


def test_a_zero_pivot_and_an_eigenvalue_beyond_floats():
    s = _system(_mode("a"))
    # m = 1: positivity M - I = [0], pivot 0 = 0, v = [1]; decrease 2 - 1 = 1 > 0
    res = ck.check_system(s, {"T": I1}, {"positivity[a]": Fr(1), "decrease[a]": Fr(1)}, "nonneg")
    assert res.checks[1:] == [
        Check("positivity[a]", False, "M - 1 I is not positive definite: pivot 0 = 0, smallest eigenvalue 0, "
                                      "witness v = [1] with v^T (M - m I) v = 0"),
        Check("decrease[a]", True, "exact: M - 1 I > 0 (all LDL^T pivots positive)")]
    # T = -10^400: no float eigenvalue (n/a), the pivot -10^400 - 1/2 shown in the checker's long format
    res = ck.check_system(s, {"T": [[Fr(-10 ** 400)]]}, {"positivity[a]": Fr(1, 2), "decrease[a]": Fr(1, 2)},
                          "nonneg")
    assert res.checks[1] == Check("positivity[a]", False, "M - 0.5 I is not positive definite: pivot 0 = "
                                  "-1.00000e+400, smallest eigenvalue n/a, witness v = [1] with v^T (M - m I) v = "
                                  "-1.00000e+400")
    assert res.min_eigenvalue is None and res.witness == ["1"]
