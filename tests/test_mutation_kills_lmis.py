"""Mutation testing of checker/lmis.py (issue 20): the invariance of range S_j under A_j (J&R's restricted modes)
decided on hand systems -- a survivor of mutmut let a mode pass with S of full column rank whose range A leaves, or
(``and`` made ``or``).  A rank-deficient S is refused before, by the system reader."""

from __future__ import annotations

from fractions import Fraction

import pytest

from ppmc_verify.checker import core as ck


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
    from ppmc_verify.errors import CertificateFormatError

    with pytest.raises(CertificateFormatError, match=r"system.modes\[0\].S: must be an n x k matrix of full column rank"):
        _invariance([[-1, 0], [0, -1]], [[1, 1], [0, 0]])
