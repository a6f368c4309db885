"""Tests that kill mutants of the trusted core which survived the suite (benchmarks/README.md, "Mutation testing").

Each test names the mutant it kills and checks the property against an independent reference
(a hand computation in exact rationals), not against the code under test.
"""

from __future__ import annotations

from fractions import Fraction

import pytest

from ppmc_verify.checker.exact import is_positive_definite
from ppmc_verify.status import Status
from ppmc_verify import verdicts as V


def _quad(m, v) -> Fraction:
    n = len(m)
    return sum((v[i] * m[i][j] * v[j] for i in range(n) for j in range(n)), Fraction(0))


F = Fraction


# ---------------------------------------------------------------- checker/exact.py: `dk <= 0` -> `dk < 0`


@pytest.mark.parametrize("m", [
    [[F(1), F(1)], [F(1), F(1)]],  # rank 1: last pivot exactly 0 (the mutant calls it positive definite)
    [[F(0)]],  # the zero 1x1 matrix
    [[F(4), F(2), F(0)], [F(2), F(1), F(0)], [F(0), F(0), F(3)]],  # a zero pivot in the middle (mutant: 1/0)
    [[F(1), F(0)], [F(0), F(0)]],
])
def test_singular_psd_matrices_are_not_positive_definite(m) -> None:
    """Sylvester: a singular matrix is not > 0.  Reference: det = 0 by hand and the witness's v^T M v = 0 exactly."""
    r = is_positive_definite(m)
    assert r.ok is False
    assert r.witness is not None and any(x != 0 for x in r.witness)
    assert _quad(m, r.witness) == r.value <= 0  # the witness replays: v^T M v = d_k <= 0, exactly


def test_positive_definite_with_tiny_pivot_is_still_positive_definite() -> None:
    """The other side of the boundary: a pivot of 2^-200 is > 0 (no tolerance in the exact test)."""
    eps = F(1, 2 ** 200)
    assert is_positive_definite([[F(1), F(1)], [F(1), 1 + eps]]).ok is True


# ---------------------------------------------------------------- checker/conditions.py: x(0) in C-bar `v > 0` -> `v >= 0`


def _boundary_gainset() -> dict:
    """h1(0) = x1(0) + p1(0) = (0 - 1.5) + (1.25 + 0.25) = 0 exactly; phi1, psi1, h2 > 0 (hand values below)."""
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset().with_updates({"reference.amplitude": 1.5, "performance.p1.p0": 1.25,
                                         "performance.p1.p_inf": 0.25, "initial.theta": 0.0, "initial.omega": 10.0})
    return gs.normalised()


def test_checker_x0_on_the_boundary_of_C_bar_is_outside() -> None:
    """Theorem 1 assumes h1(0), h2(0), phi1(0), psi1(0) *positive* (docs/interpretations.md, item 13)."""
    from ppmc_verify.checker.conditions import check_gainset_conditions

    g = _boundary_gainset()
    x1, x2 = F(g["initial"]["theta"]) - F(g["reference"]["amplitude"]), F(g["initial"]["omega"])
    p1 = g["performance"]["p1"]
    h1 = x1 + F(p1["p0"]) + F(p1["p_inf"])
    phi1 = x2 - F(p1["a"]) * F(p1["p0"]) + F(g["controller"]["l1"]) * h1
    assert h1 == 0 and phi1 > 0  # the hand reference: exactly on the boundary h1 = 0, the rest inside
    cond = check_gainset_conditions(g)
    assert cond.initial["h1(0)"] == 0
    assert all(v > 0 for k, v in cond.initial.items() if k != "h1(0)")
    assert cond.x0_in_C_bar is False
    assert cond.row("x0").status is Status.FAILS
    # the untrusted conditions stage decides the same strict rule
    from ppmc_verify.theory.conditions import check_conditions
    from ppmc_verify.theory.gainset import gainset_from_dict

    assert check_conditions(gainset_from_dict(g), fixes=False).x0_in_C_bar is False


# ---------------------------------------------------------------- verdicts.py: the `verified` guard of the sampled rule


def _res(*, cert: bool, orbit: dict | None):
    from types import SimpleNamespace

    check = SimpleNamespace(success=True) if cert else None
    return SimpleNamespace(check=check, certificate={"kind": "sampled"} if cert else None, counterexample=orbit,
                           roa_level=1e-4 if cert else None, message="m")


_ORBIT = {"kind": "periodic orbit", "period": 4, "inside_envelope": False,
          "amplitude": {"e": 0.1, "omega": 3.0, "current": 1.0}}


def test_an_unverified_orbit_is_no_counterexample() -> None:
    """'fails' only with a witness that replays: a candidate orbit the exact verification did not confirm is none."""
    unverified = {**_ORBIT, "verified": False}
    assert V.sampled_data(None, [("own", _res(cert=False, orbit=unverified))]).status is Status.NOT_ESTABLISHED
    assert V.sampled_data(None, [("own", _res(cert=True, orbit=unverified))]).status is Status.HOLDS
    assert V.sampled_data(None, [("own", _res(cert=False, orbit={**_ORBIT, "verified": True}))]).status is Status.FAILS
    no_flag = {k: v for k, v in _ORBIT.items()}
    assert V.sampled_data(None, [("own", _res(cert=False, orbit=no_flag))]).status is Status.NOT_ESTABLISHED


def test_the_parts_of_the_sampled_claim_follow_the_same_rule() -> None:
    """Each option set's part: an unverified orbit does not fail it, an unchecked certificate does not hold it."""
    from types import SimpleNamespace

    unchecked = SimpleNamespace(check=SimpleNamespace(success=False), certificate={"kind": "sampled"},
                                counterexample=None, roa_level=None, message="rejected")
    v = V.sampled_data(None, [("own", _res(cert=True, orbit=None)),
                              ("delay", _res(cert=False, orbit={**_ORBIT, "verified": False})),
                              ("rejected", unchecked)])
    assert [p.status for p in v.parts] == [Status.HOLDS, Status.NOT_ESTABLISHED, Status.NOT_ESTABLISHED]


# ---------------------------------------------------------------- checker/exact.py: rank, nullspace, the pivot index


def _matvec(a, v):
    return [sum((x * y for x, y in zip(r, v)), F(0)) for r in a]


@pytest.mark.parametrize("a, rk", [([], 0), ([[F(0), F(1)]], 1), ([[F(0), F(0), F(2)], [F(0), F(3), F(1)]], 2),
                                   ([[F(1), F(2)], [F(2), F(4)]], 1)])
def test_rank_against_hand_values(a, rk) -> None:
    """Kills rank's `continue` -> `break` (a zero first column) and the empty-matrix guards."""
    from ppmc_verify.checker.exact import rank

    assert rank(a) == rk


@pytest.mark.parametrize("a, ncols, dim", [([[F(2), F(4)]], None, 1), ([[F(1), F(1), F(1)], [F(1), F(2), F(3)]], None, 1),
                                           ([[F(3), F(0), F(0)], [F(0), F(5), F(0)]], None, 1), ([], 2, 2),
                                           ([[F(1), F(0)]], 2, 1)])
def test_nullspace_vectors_are_null_and_span_the_kernel(a, ncols, dim) -> None:
    """A v = 0 exactly for every basis vector, and dim = n - rank (rank-nullity, by hand above)."""
    from ppmc_verify.checker.exact import nullspace, rank

    basis = nullspace(a, ncols)
    n = ncols if ncols is not None else len(a[0])
    assert len(basis) == dim == n - rank(a)
    for v in basis:
        assert len(v) == n and any(x != 0 for x in v)
        assert all(x == 0 for x in _matvec(a, v))


def test_the_failing_pivot_is_named() -> None:
    m = [[F(2), F(0), F(0)], [F(0), F(3), F(0)], [F(0), F(0), F(-1)]]
    r = is_positive_definite(m)
    assert (r.ok, r.pivot, r.value) == (False, 2, F(-1))


def test_nullspace_of_no_rows_and_no_columns_is_empty() -> None:
    """The empty matrix without ``ncols`` has 0 columns: the kernel is R^0, no basis vector (kills the default guards)."""
    from ppmc_verify.checker.exact import nullspace

    assert nullspace([]) == []
