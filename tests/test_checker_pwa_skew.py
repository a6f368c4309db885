"""A PWA certificate whose T is not symmetric must be refused with a verdict, not a traceback (issue 20).

V_j(x) = x^T F_j^T T F_j x depends only on the symmetric part of T.  With T skew (T^T = -T), every V_j is
identically 0, so V is continuous everywhere; the certificate is still invalid, because the LMI layer requires a
symmetric T.  Found by mutation testing of checker/pwa.py: the continuity check tested the bilinear form
u^T D v (which a skew D does not make vanish) and then probed the quadratic form x^T D x (which it does), so it
raised AssertionError instead of recording a check.
"""

from __future__ import annotations

from fractions import Fraction as F

from ppmc_verify.checker import check_certificate
from ppmc_verify.checker.polyhedra import Hull
from ppmc_verify.checker.pwa import _quad_witness
from ppmc_verify.checker.system import pwa_system, system_sha256
from ppmc_verify.status import Status


def test_a_skew_T_is_refused_by_the_symmetry_check_not_a_traceback():
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "skew", "n": 2, "modes": [
        {"name": "a", "A": [[-1, 0], [0, -1]], "F": [[1, 0], [0, 1]], "E": [[1, 0]]},
        {"name": "b", "A": [[-1, 0], [0, -1]], "F": [[0, 0], [0, 0]], "E": [[-1, 0]]},
        {"name": "c", "A": [[-1, 0], [0, -1]], "F": [[0, 0], [0, 0]]}]}
    cert = {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None,
            "gainset_sha256": None, "system": s, "system_sha256": system_sha256(pwa_system(s)), "variant": "nonneg",
            "multipliers": "nonneg", "scaling": None, "variables_float": {}, "solver": {}, "tool": {},
            "variables": {"T": [["0", "1"], ["-1", "0"]], "U0": [["0"]], "W0": [["0"]], "U1": [["0"]],
                          "W1": [["0"]]},
            "margins": {"positivity[a]": "1"}}
    r = check_certificate(cert)
    # modes b and c (the whole plane) overlap in a 2-dimensional set where V_b = V_c = 0, and V_a = x^T T x = 0
    rows = {c.name: c for c in r.checks}
    assert rows["continuity[a|c]"].passed and rows["continuity[b|c]"].passed and rows["continuity[a|b]"].passed
    assert r.status is Status.FAILS and r.failing == "symmetric T"
    assert r.message == "invalid: symmetric T: T must be a symmetric 2x2 matrix"


def test_the_continuity_witness_uses_the_symmetric_part():
    # D = [[0, 1], [-1, 0]]: x^T D x = 0 everywhere although u^T D v = 1 for u = e1, v = e2
    h = Hull(implicit=(), interior=[F(0), F(0)], basis=[[F(1), F(0)], [F(0), F(1)]])
    assert _quad_witness(h, [], [[F(0), F(1)], [F(-1), F(0)]]) is None
    # D = [[0, 2], [0, 0]]: x^T D x = 2 x y; on (1/2, 1/2) (p + eps (e1 + e2), eps = 1/2) it is 1/2
    assert _quad_witness(h, [], [[F(0), F(2)], [F(0), F(0)]]) == [F(1, 2), F(1, 2)]
