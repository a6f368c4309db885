"""Kill tests for the mutmut survivors of ppmc_verify/checker/exact.py (issue 20).

Every expected value is worked out by hand in the comments (decimal digits of a rational written
out, pivots of LDL^T by elimination on paper, x^T M x of the witness re-computed here), never
copied back from the code under test.  The classified survivors are in
benchmarks/mutation-survivors-exact.txt.
"""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from ppmc_verify.checker.exact import (
    dot,
    fmt,
    is_positive_definite,
    mat_mul,
    mat_t,
    mat_vec,
    min_eigenvalue,
    rank,
    zeros,
)

PI = F(314159265358979, 10**14)  # 3.14159265358979


# --- fmt: the float path (|e| < 300) ---------------------------------------------------------


def test_fmt_small_values_by_hand() -> None:
    assert fmt(0) == "0"  # exact zero: a bare 0, no sign, no exponent
    assert fmt(F(0)) == "0"
    assert fmt(1) == "1"  # one is not zero
    assert fmt(F(1, 2)) == "0.5"  # below one and positive: no sign
    assert fmt(F(1, 8)) == "0.125"
    assert fmt(-2) == "-2"  # negatives keep exactly one minus sign
    assert fmt(F(-1, 3)) == "-0.333333"
    assert fmt(10**20) == "1e+20"  # %g switches to the exponent above 10^6


def test_fmt_digits_of_pi() -> None:
    # 3.14159265358979 to 6 / 7 / 3 / 9 significant digits
    assert fmt(PI) == "3.14159"  # the default is 6 digits
    assert fmt(PI, 7) == "3.141593"
    assert fmt(PI, 3) == "3.14"
    assert fmt(PI, digits=9) == "3.14159265"
    assert fmt(-PI, 4) == "-3.142"


# --- fmt: the exact path (|e| >= 300), where float() would overflow or underflow -----------


def test_fmt_the_exponent_boundary() -> None:
    # 10^300 has e = 300: the exact path (mantissa 1, 5 decimals); 10^299 stays on the float path
    assert fmt(10**300) == "1.00000e+300"
    assert fmt(10**299) == "1e+299"
    # 10^-300 has e = -300: the exact path; 10^-299 stays on the float path
    assert fmt(F(1, 10**300)) == "1.00000e-300"
    assert fmt(F(1, 10**299)) == "1e-299"


def test_fmt_huge_values_by_hand() -> None:
    # 10^400 exactly: e = 400 (not 399: 10^e <= a), mantissa 1
    assert fmt(10**400) == "1.00000e+400"
    # 3 * 10^400: the digit count gives e = 400 directly, mantissa 3
    assert fmt(3 * 10**400) == "3.00000e+400"
    assert fmt(-3 * 10**400) == "-3.00000e+400"
    # 5 * 10^399: 400 digits, e = 399, mantissa 5
    assert fmt(5 * 10**399) == "5.00000e+399"
    # 10^400 / 3 = 3.333...e399: the digit count says 400, one too many; the correction gives 399
    assert fmt(F(10**400, 3)) == "3.33333e+399"
    # pi * 10^400: 5 decimals of the mantissa for 6 digits, 2 for 3, 8 for 9
    assert fmt(PI * 10**400) == "3.14159e+400"
    assert fmt(PI * 10**400, 3) == "3.14e+400"
    assert fmt(PI * 10**400, 9) == "3.14159265e+400"
    assert fmt(-PI * 10**400, 4) == "-3.142e+400"


def test_fmt_tiny_values_by_hand() -> None:
    # 7 / 10^400: e = 1 - 401 = -400, mantissa 7
    assert fmt(F(7, 10**400)) == "7.00000e-400"
    # 1 / (3 * 10^400) = 3.333...e-401: the digit count says -400, corrected to -401
    assert fmt(F(1, 3 * 10**400)) == "3.33333e-401"
    assert fmt(F(-1, 3 * 10**400), 2) == "-3.3e-401"


# --- the small matrix helpers, on non-square inputs --------------------------------------------


def test_mat_t_mul_vec_dot_by_hand() -> None:
    a = [[F(1), F(2), F(3)], [F(4), F(5), F(6)]]  # 2 x 3
    assert mat_t(a) == [[1, 4], [2, 5], [3, 6]]
    assert mat_t([]) == []
    b = [[F(1), F(0)], [F(0), F(1)], [F(1), F(1)]]  # 3 x 2
    # rows of a times columns of b: [1+3, 2+3], [4+6, 5+6]
    assert mat_mul(a, b) == [[4, 5], [10, 11]]
    # b a is 3 x 3: [1 2 3], [4 5 6], [5 7 9]
    assert mat_mul(b, a) == [[1, 2, 3], [4, 5, 6], [5, 7, 9]]
    assert mat_vec(a, [F(1), F(-1), F(2)]) == [1 - 2 + 6, 4 - 5 + 12]
    assert dot([F(1, 2), F(3)], [F(4), F(-1, 3)]) == 2 - 1


def test_empty_sums_are_exact_fractions() -> None:
    # the empty dot product and a 2 x 0 matrix times the empty vector: exact zeros of type Fraction
    # (an int 0 would turn a later int / int division into a float in the exact checker)
    z = dot([], [])
    assert z == 0 and type(z) is F
    w = mat_vec([[], []], [])
    assert w == [0, 0] and all(type(x) is F for x in w)


def test_zeros_shape_by_hand() -> None:
    z = zeros(2, 3)  # 2 rows of 3 exact zeros, the rows distinct lists
    assert z == [[0, 0, 0], [0, 0, 0]] and all(type(x) is F for r in z for x in r)
    z[0][0] = F(1)
    assert z[1][0] == 0
    assert zeros(0, 4) == []


def test_rank_by_hand() -> None:
    assert rank([]) == 0
    assert rank([[F(1), F(2), F(3)], [F(2), F(4), F(6)]]) == 1  # second row = 2 x first
    assert rank([[F(0), F(1)], [F(1), F(0)], [F(1), F(1)]]) == 2  # 3 x 2, pivot not in row 0


# --- is_positive_definite / min_eigenvalue ---------------------------------------------------


def _quad(m: list[list[F]], v: list[F]) -> F:
    n = len(m)
    return sum((v[i] * m[i][j] * v[j] for i in range(n) for j in range(n)), F(0))


def test_positive_definite_3x3_by_hand() -> None:
    # [[4 2 2], [2 5 3], [2 3 6]]: d0 = 4, l10 = l20 = 1/2, d1 = 5 - 1 = 4, l21 = (3 - 1)/4 = 1/2,
    # d2 = 6 - 1 - 1 = 4: all pivots > 0
    m = [[F(4), F(2), F(2)], [F(2), F(5), F(3)], [F(2), F(3), F(6)]]
    r = is_positive_definite(m)
    assert r.ok and r.pivot is None and r.value is None and r.witness is None


def test_indefinite_3x3_pivot_and_witness() -> None:
    # [[1 2 0], [2 1 0], [0 0 5]]: d0 = 1, l10 = 2, d1 = 1 - 4 = -3 <= 0 at pivot 1;
    # L^T v = e_1 with l10 = 2: v = (-2, 1, 0), v^T M v = 4 - 8 + 1 = -3
    m = [[F(1), F(2), F(0)], [F(2), F(1), F(0)], [F(0), F(0), F(5)]]
    r = is_positive_definite(m)
    assert not r.ok and r.pivot == 1 and r.value == -3
    assert r.witness == [-2, 1, 0]
    assert _quad(m, r.witness) == -3
    lam = min_eigenvalue(m)  # eigenvalues 3, -1, 5
    assert lam is not None and abs(lam - (-1.0)) < 1e-12


def test_third_pivot_fails_with_a_two_step_back_substitution() -> None:
    # [[2 1 1], [1 2 1], [1 1 1]]: d0 = 2, l10 = l20 = 1/2, d1 = 3/2, l21 = (1 - 1/2)/(3/2) = 1/3,
    # d2 = 1 - 1/2 - 1/6 = 1/3 > 0: positive definite.  Change the corner to 1/3:
    # d2 = 1/3 - 2/3 = -1/3 at pivot 2; v2 = 1, v1 = -1/3, v0 = -(1/2 v1 + 1/2 v2) = -1/3
    m = [[F(2), F(1), F(1)], [F(1), F(2), F(1)], [F(1), F(1), F(1, 3)]]
    r = is_positive_definite(m)
    assert not r.ok and r.pivot == 2 and r.value == F(-1, 3)
    assert r.witness == [F(-1, 3), F(-1, 3), 1]
    assert _quad(m, r.witness) == F(-1, 3)
    m[2][2] = F(1)
    assert is_positive_definite(m).ok


def test_singular_psd_and_negative_first_pivot() -> None:
    # [[1 1], [1 1]]: d0 = 1, d1 = 0: not positive definite, witness (-1, 1) with v^T M v = 0
    m = [[F(1), F(1)], [F(1), F(1)]]
    r = is_positive_definite(m)
    assert not r.ok and r.pivot == 1 and r.value == 0 and r.witness == [-1, 1]
    assert _quad(m, r.witness) == 0
    # [[-1 0], [0 3]]: the first pivot fails, witness e_0
    r = is_positive_definite([[F(-1), F(0)], [F(0), F(3)]])
    assert not r.ok and r.pivot == 0 and r.value == -1 and r.witness == [1, 0]


def test_min_eigenvalue_finite_and_overflowing() -> None:
    assert min_eigenvalue([]) is None
    lam = min_eigenvalue([[F(2), F(1)], [F(1), F(2)]])  # eigenvalues 1 and 3
    assert lam is not None and abs(lam - 1.0) < 1e-12
    # entries beyond the float range: None, not an overflow
    assert min_eigenvalue([[F(10**400)]]) is None
    # [[-a a], [a -a]] with a = 10^308: every entry is a finite float, but the eigenvalue -2a is
    # beyond the float range: the float solver cannot return it, so no number is shown
    a = F(10**308)
    assert min_eigenvalue([[-a, a], [a, -a]]) is None


@pytest.mark.parametrize("digits", [1, 2, 6, 7, 12])
def test_fmt_exact_path_has_digits_significant_digits(digits: int) -> None:
    # 2 * 10^500 always has mantissa 2 followed by (digits - 1) zeros
    mant = "2" if digits == 1 else "2." + "0" * (digits - 1)
    assert fmt(2 * 10**500, digits) == f"{mant}e+500"
