"""Counterexamples: periodic orbits of PWA maps found and verified exactly (ppmc_verify.sampled.orbits).

The reference is a textbook map with a known stable limit cycle, written down by hand:

    x+ = -2 sat_{1/2}(x) * (x in [-1/2, 1/2]) / saturating at -1, +1;  y+ = y/2 + x/10

(the unstable linear part -2 x locks into the saturated oscillation x = 1, -1, ...).  Its
period-2 orbit is (1, -1/15) -> (-1, 1/15) -> (1, -1/15): computed here by hand, not by the code.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from ppmc_verify.sampled.exact_map import TextbookMap
from ppmc_verify.sampled.orbits import search_orbits, verify_antisymmetric_orbit, verify_orbit


def _map(sat_level: str = "1"):
    h = Fraction(1, 2)
    s = Fraction(sat_level)
    return TextbookMap.of([
        ("lin", [[1, 0, h], [-1, 0, h]], [[-2, 0, 0], [Fraction(1, 10), h, 0], [0, 0, 1]]),
        ("sat+", [[1, 0, -h]], [[0, 0, -s], [Fraction(1, 10), h, 0], [0, 0, 1]]),
        ("sat-", [[-1, 0, -h]], [[0, 0, s], [Fraction(1, 10), h, 0], [0, 0, 1]]),
    ])


def test_known_limit_cycle_is_found_and_verified():
    m = _map()
    rng = np.random.default_rng(0)
    starts = rng.uniform(-3, 3, size=(50, 2))
    res = search_orbits(m, m.exact_data(), starts, steps=200, enumerate_up_to=0)
    assert res.periodic >= 1 and res.diverged == 0
    orbit = next(o for o in res.orbits if o.period == 2)
    assert orbit.verified and orbit.attracting and orbit.found_by == "simulation"
    assert set(orbit.cell_names) == {"sat+", "sat-"}
    pts = {tuple(p) for p in orbit.states}
    assert pts == {(1.0, float(Fraction(-1, 15))), (-1.0, float(Fraction(1, 15)))}
    # monodromy: d/dz of two saturated steps = diag(0, 1/4)
    assert sorted(abs(x) for x in orbit.monodromy_eigenvalues) == pytest.approx([0.0, 0.25])


def test_exact_orbit_points_and_the_unstable_origin():
    m = _map()
    chk = verify_orbit(m.exact_data(), (1, 2))
    assert chk.ok and chk.min_slack == Fraction(1, 2)
    assert chk.points[0] == (Fraction(1), Fraction(-1, 15))
    # the origin is a fixed point of the linear cell, strictly inside, and repelling (-2)
    res = search_orbits(m, m.exact_data(), np.zeros((0, 2)), enumerate_up_to=1, exclude_origin=False)
    fixed = [o for o in res.orbits if o.period == 1]
    assert len(fixed) == 1 and fixed[0].cell_names == ("lin",) and not fixed[0].attracting
    # as a counterexample search the equilibrium is left out
    res = search_orbits(m, m.exact_data(), np.zeros((0, 2)), enumerate_up_to=1)
    assert not [o for o in res.orbits if o.period == 1]


def test_perturbed_orbit_leaving_its_cell_is_rejected():
    # a saturation level below the threshold: the 'orbit' of (sat+, sat-) is x = -0.4, 0.4 -- inside the
    # linear cell, not in the cells it claims
    m = _map("2/5")
    chk = verify_orbit(m.exact_data(), (1, 2))
    assert not chk.ok and "not strictly inside" in chk.message
    # a sequence whose fixed point lies outside its cell: (sat+, sat+) gives x = -1
    chk = verify_orbit(_map().exact_data(), (1,))
    assert not chk.ok
    # an orbit exactly on a face is not 'strictly inside' (sat level = threshold)
    chk = verify_orbit(_map("1/2").exact_data(), (1, 2))
    assert not chk.ok


def _neutral_map():
    """x+ = x + y/10 (an integrator: x is neutral), y+ = -2 sat(y): a family of period-2 orbits, odd map.

    By hand: y = 1, -1, ...; x0 + 1/10 = x1, x1 - 1/10 = x0 for any x0 -- the periodic problem is
    singular; the antisymmetric member has x1 = -x0, so x0 = -1/20: {(-1/20, 1), (1/20, -1)}.
    """
    h = Fraction(1, 2)
    t = Fraction(1, 10)
    return TextbookMap.of([
        ("lin", [[0, 1, h], [0, -1, h]], [[1, t, 0], [0, -2, 0], [0, 0, 1]]),
        ("sat+", [[0, 1, -h]], [[1, t, 0], [0, 0, -1], [0, 0, 1]]),
        ("sat-", [[0, -1, -h]], [[1, t, 0], [0, 0, 1], [0, 0, 1]]),
    ])


def test_neutral_family_is_verified_by_its_antisymmetric_member():
    m = _neutral_map()
    assert "singular" in verify_orbit(m.exact_data(), (1, 2)).message
    data = m.exact_data(mirror=(0, 2, 1))
    chk = verify_antisymmetric_orbit(data, (1,))
    assert chk.ok and chk.points == ((Fraction(-1, 20), Fraction(1)), (Fraction(1, 20), Fraction(-1)))
    # without the oddness the half-period problem proves nothing: refused
    assert not verify_antisymmetric_orbit(m.exact_data(), (1,)).ok
    # a declared mirror that is not one is refused
    with pytest.raises(ValueError, match="mirror"):
        m.exact_data(mirror=(0, 1, 2))
    # found from simulated tails and verified; neutral, hence not attracting
    res = search_orbits(m, data, np.random.default_rng(2).uniform(-2, 2, size=(20, 2)), steps=100, enumerate_up_to=0)
    o = next(o for o in res.orbits if o.period == 2)
    assert "antisymmetric" in o.message and not o.attracting
    assert any(abs(abs(x) - 1) < 1e-12 for x in o.monodromy_eigenvalues)


def test_unstable_equilibrium_is_proved_and_a_stable_one_is_not():
    from ppmc_verify.sampled.orbits import unstable_equilibrium

    chk = unstable_equilibrium(_map().exact_data())  # x+ = -2 x: rho = 2
    assert chk.ok and "unstable" in chk.message
    h = Fraction(1, 2)
    stable = TextbookMap.of([("lin", [[1, 0, h], [-1, 0, h]], [[Fraction(-9, 10), 0, 0], [Fraction(1, 10), h, 0], [0, 0, 1]])])
    assert not unstable_equilibrium(stable.exact_data()).ok  # rho = 0.9: no proof of instability
    # a non-normal stable matrix with large transient growth is not mistaken for an unstable one
    nonnormal = TextbookMap.of([("lin", [[1, 0, h], [-1, 0, h]], [[Fraction(99, 100), 1000, 0], [0, Fraction(99, 100), 0],
                                                                 [0, 0, 1]])])
    assert not unstable_equilibrium(nonnormal.exact_data()).ok


def _solve(A, b):
    """Reference: exact Gaussian elimination in plain Fractions (None if singular), independent of the integer code."""
    n = len(A)
    M = [list(A[i]) + [b[i]] for i in range(n)]
    for col in range(n):
        piv = next((r for r in range(col, n) if M[r][col] != 0), None)
        if piv is None:
            return None
        M[col], M[piv] = M[piv], M[col]
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col] / M[col][col]
                M[r] = [x - f * y for x, y in zip(M[r], M[col])]
    return [M[i][n] / M[i][i] for i in range(n)]


def _inverse(A):
    cols = [_solve(A, [Fraction(int(i == j)) for i in range(len(A))]) for j in range(len(A))]
    return None if any(c is None for c in cols) else [[cols[j][i] for j in range(len(A))] for i in range(len(A))]


def _fraction_fixed_point(A, seq):
    """Reference: the fixed point of the composite midpoint map in plain Fractions (Gaussian elimination)."""
    from ppmc_verify.checker.exact import mat_mul

    M = A[seq[0]]
    for c in seq[1:]:
        M = mat_mul(A[c], M)
    n = len(M) - 1
    return _solve([[Fraction(int(i == j)) - M[i][j] for j in range(n)] for i in range(n)], [M[i][n] for i in range(n)])


def test_integer_inverse_equals_the_fraction_inverse():
    from ppmc_verify.sampled.exact_map import int_inverse

    rng = np.random.default_rng(3)
    singular = 0
    for _ in range(200):
        n = int(rng.integers(1, 6))
        a = rng.integers(-4, 5, size=(n, n)).tolist()
        ref = _inverse([[Fraction(x) for x in r] for r in a])
        got = int_inverse(a)
        singular += ref is None
        assert (got is None) == (ref is None)
        if got is not None:
            Y, d = got
            assert [[Fraction(y, d) for y in r] for r in Y] == ref
    assert singular > 0  # the singular branch was exercised


def test_sampled_orbit_check_on_the_dyadic_grid_encloses_the_stated_midpoints():
    """The paper's sampled map: its midpoints have denominators far beyond 2^EXACT_BITS, so the orbit check runs
    on the rounded grid with the rounding in the radius.  The fixed point of the *stated* midpoints (plain
    Fractions, the reference) is one of the maps the bound covers, so it must lie within the bound; the
    verdicts of an exact reference on the unrounded data agree (period-1 and -2 sequences of two rates)."""
    from dataclasses import replace

    from ppmc_verify.sampled.exact_map import exact_data_of_sampled, int_matrix
    from ppmc_verify.sampled.orbits import EXACT_BITS, _bounded_fixed_point
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.implementation import options_for

    gs = default_gainset()
    checked = 0
    for f in (400.0, 1000.0):
        o = replace(options_for(gs, velocity="exact", delay=0.0), rate=f)
        data = exact_data_of_sampled(build_sampled_pwa(gs, o), gs)
        assert int_matrix(data.A[0])[1] > 1 << EXACT_BITS  # the rounded path is the one under test
        for seq in [(c,) for c in range(9)] + [(c, d) for c in range(9) for d in range(c + 1, 9)]:
            ref = _fraction_fixed_point(data.A, seq)
            got = _bounded_fixed_point(data, seq, +1)
            if ref is None or isinstance(got, str):
                continue
            z, dnorm = got
            assert 0 <= dnorm < Fraction(1, 10**15)
            assert max(abs(a - b) for a, b in zip(z, ref)) <= dnorm
            checked += 1
    assert checked >= 20


def test_the_rounding_to_the_grid_is_in_the_bound():
    """Adversarial: a rational map with radius 0 whose entries need more than EXACT_BITS of denominator; the
    rounded grid point's fixed point differs from the exact one, and only the rounding in the radius covers it."""
    from ppmc_verify.sampled.orbits import _bounded_fixed_point

    a, b = Fraction(1, 3) + Fraction(1, 7**90), Fraction(2, 11**70)
    m = TextbookMap.of([("cell", [[1, 0, 1], [-1, 0, 1]], [[a, 0, b], [0, a, -b], [0, 0, 1]])])
    z, dnorm = _bounded_fixed_point(m.exact_data(), (0,), +1)
    exact = b / (1 - a)
    assert z[0] != exact and 0 < abs(z[0] - exact) <= dnorm and abs(z[1] + exact) <= dnorm
    assert dnorm < Fraction(1, 2**150)
    # with small denominators nothing is rounded: the exact fixed point, bound 0
    z, dnorm = _bounded_fixed_point(_map().exact_data(), (1, 2), +1)
    assert z == [Fraction(1), Fraction(-1, 15)] and dnorm == 0
