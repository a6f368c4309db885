"""Kill tests for the whole-file mutation run of ppmc_verify/checker/discrete.py (issue 20, the survivors of
tests/test_mutation_kills_discrete.py and main's selection for the module; benchmarks/mutation-survivors-discrete-whole.txt).

Independent references: the float PWA map of the sampled loop (ppmc_verify/sampled/pwa.py: the sympy-derived law, the
closed-form ZOH, the simulator's observer coefficients -- it imports nothing of the checker) for every family of
options; the exponential's argument reduction and its floor by hand and against mpmath; the ZOH of a frictionless
plant (beta = 0: e^0 = 1, E_1(0) = 1, E_2(0) = 1/2, all exact); the options' and gain set's messages by hand.
"""

from __future__ import annotations

import copy
import signal
from fractions import Fraction as F

import mpmath
import numpy as np
import pytest

from ppmc_verify.checker import discrete as D
from ppmc_verify.errors import CertificateFormatError

from conftest import edited_at
from test_mutation_kills_discrete import OPTS, _check, _refused, _resha, genuine, mp  # noqa: F401 (genuine: the fixture)

mpmath.mp.dps = 80


# ---------------------------------------------------------------- the map against the derived float map, every option family
FAMILIES = [  # (velocity, delay, observer current, current bound in the QP, observer discretisation, inertia mismatch)
    ("exact", 0.0, "saturated", False, "euler", True),
    ("exact", 1.0, "commanded", False, "exact-hold", True),  # u_prev and u_prev_sat, the whole period delayed
    ("exact", 0.5, "saturated", False, "tustin", False),  # nominal inertia
    ("exact", 0.5, "saturated", True, "euler", True),
    ("backward_difference", 0.5, "commanded", True, "euler", True),  # bound in the QP: no u_prev, u_obs from sat
    ("backward_difference", 0.0, "commanded", False, "exact-hold", True),  # commanded, undelayed
    ("backward_difference", 0.5, "commanded", False, "tustin", True),  # u_prev, split period
    ("backward_difference", 1.0, "saturated", False, "exact-hold", False),
]


@pytest.fixture(scope="module")
def at_rest():
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.implementation import at_rest_gainset

    return at_rest_gainset(default_gainset())


@pytest.mark.parametrize("family", FAMILIES, ids=lambda f: "-".join(str(x) for x in f))
def test_the_map_is_the_derived_float_map_for_every_option_family(at_rest, family):
    """The checker's cells and interval maps against build_sampled_pwa's (independent float model of one DSP period):
    same states, same cell rows, every float entry inside its interval up to float rounding, tight intervals."""
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.theory.implementation import SampledOptions

    vel, delay, cur, qp, od, im = family
    o = SampledOptions(rate=2000.0, velocity=vel, delay_samples=delay, observer_current=cur, current_bound_in_qp=qp,
                       observer_discretisation=od, inertia_mismatch=im)
    P = build_sampled_pwa(at_rest, o)
    names, cells, sig = D.sampled_map(at_rest.normalised(), o.to_dict())
    assert names == list(P.states) and [c.name for c in cells] == [c.name for c in P.cells]
    assert abs(float(sig["sigma1"]) - P.params.sigma1) <= 1e-9 * abs(P.params.sigma1)
    assert abs(float(sig["sigma2"]) - P.params.sigma2) <= 1e-9 * abs(P.params.sigma2)
    for c, ec in zip(P.cells, cells):
        E = np.array([[float(x) for x in r] for r in ec.rows])
        assert E.shape == c.E.shape and np.allclose(E, c.E, rtol=1e-12, atol=1e-9), c.name
        assert len(ec.Phibar) == len(names) + 1 and all(len(r) == len(names) + 1 for r in ec.Phibar)
        lo = np.array([[float(x.lo) for x in r] for r in ec.Phibar])
        hi = np.array([[float(x.hi) for x in r] for r in ec.Phibar])
        tol = 1e-11 * (1 + np.abs(c.Phibar))
        assert np.all(lo - tol <= c.Phibar) and np.all(c.Phibar <= hi + tol), c.name
        assert np.all(hi - lo <= 1e-20 * (1 + np.abs(c.Phibar))), c.name


def test_a_frictionless_plant_is_accepted_and_its_zoh_is_exact(at_rest):
    """B = 0 is a valid plant (the map's rule is B >= 0): beta = 0, so e^{-beta h} = 1, E_1(0) = 1, E_2(0) = 1/2 and,
    with the Euler observer, every entry of every cell's map is an exact rational."""
    g = copy.deepcopy(at_rest.normalised())
    g["plant"]["B"] = 0
    opts = dict(OPTS, rate_hz=2000, delay_samples="1/2")
    names, cells, _ = D.sampled_map(g, opts)
    assert names == ["x1", "x2", "d_hat", "u_prev_sat"]
    assert all(x.exact for c in cells for r in c.Phibar for x in r)
    # a saturated cell: u = +-i_max does not depend on the state, so x1+ = x1 + h x2 + ..., x2+ = x2 + ... (the ZOH
    # of a double integrator, h = 1/2000)
    for c in (cells[1], cells[2], cells[4], cells[8]):
        assert [[x.lo for x in r[:2]] for r in c.Phibar[:2]] == [[1, F(1, 2000)], [0, 1]], c.name


# ---------------------------------------------------------------- the exponential: argument reduction and floor
def test_exp_neg_reduces_exactly_to_one_half():
    """x/2^k <= 1/2 with the least k: at xu = 1/2 no squaring (k = 0), at xu = 1 one (k = 1)."""
    s, r = D._series(F(1, 2), 0)
    assert D._exp_neg(F(1, 2), F(1, 2)) == (s - r, s + r)
    assert D._exp_neg(F(1), F(1)) == (D._round((s - r) ** 2, False), D._round((s + r) ** 2, True))


def test_exp_neg_gives_up_below_the_floor_and_not_before():
    """The squarings stop when the upper bound is below 2^-(2 WORK_BITS) = 2^-300 (the enclosure is then [0, hi]).
    x = 416: the bound before the last squaring is e^-208 = 2^-300.08 < 2^-300, so the result is [0, ~e^-208];
    x = 415: e^-207.5 = 2^-299.4 is above the floor, so the last squaring is done: lo > 0, hi ~ e^-415."""
    floor_ = F(1, 1 << (2 * D.WORK_BITS))
    lo, hi = D._exp_neg(F(416), F(416))
    assert lo == 0 and floor_ / 2 < hi < floor_ and mpmath.exp(-208) <= mp(hi) <= mpmath.exp(-208) * (1 + mpmath.mpf(10) ** -30)
    lo, hi = D._exp_neg(F(415), F(415))
    assert 0 < lo and mp(lo) <= mpmath.exp(-415) <= mp(hi) <= mpmath.exp(-415) * (1 + mpmath.mpf(10) ** -30)


def test_series_enclosure_takes_every_j_up_to_16():
    e = D.series_enclosure(F(1, 3), 16)  # E_16(1/3) = sum_k (-1/3)^k / (k + 16)!
    true = mpmath.nsum(lambda k: (-mpmath.mpf(1) / 3) ** k / mpmath.factorial(k + 16), [0, mpmath.inf])
    assert mp(e.lo) <= true <= mp(e.hi)
    with pytest.raises(ValueError) as exc:
        D.series_enclosure(F(1, 3), 17)
    assert str(exc.value) == "series_enclosure: j must be 0 .. 16"


# ---------------------------------------------------------------- options and gain-set numbers: rules and messages
def test_a_rate_below_one_hertz_is_a_rate():
    assert D.parse_options(dict(OPTS, rate_hz="1/2"))["rate_hz"] == F(1, 2)


@pytest.mark.parametrize("key,value,message", [
    ("rate_hz", "x", "sampled.options.rate_hz = 'x': not a rational 'p/q' string"),
    ("delay_samples", "x", "sampled.options.delay_samples = 'x': not a rational 'p/q' string"),
    ("velocity", "v" * 40, "certificate: sampled.options.velocity = '" + "v" * 29 + "...: must be one of ['exact', "
                            "'backward_difference']"),
])
def test_malformed_options_are_named(key, value, message):
    with pytest.raises(CertificateFormatError) as exc:
        D.parse_options(dict(OPTS, **{key: value}))
    assert str(exc.value) == message


def test_an_unknown_long_option_key_is_cut_at_40():
    with pytest.raises(CertificateFormatError) as exc:
        D.parse_options(dict(OPTS, **{"k" * 50: 1}))
    assert str(exc.value) == "certificate: sampled.options: key '" + "k" * 40 + "...' missing or unknown"


def test_a_malformed_gainset_number_is_named():
    with pytest.raises(CertificateFormatError) as exc:
        D.gainset_number({"plant": {"J": "x"}}, "plant.J")
    assert str(exc.value) == "gainset.plant.J = 'x': not a rational 'p/q' string"


def test_options_text_cuts_the_gain_set_name_at_60():
    text = D.options_text({"name": "n" * 70}, D.parse_options(OPTS))
    assert text.startswith("sampled loop of gain set '" + "n" * 60 + "...' at 1000 Hz, velocity exact")
    text = D.options_text({"name": "n" * 61}, D.parse_options(OPTS))
    assert text.startswith("sampled loop of gain set '" + "n" * 60 + "...' at 1000 Hz")


# ---------------------------------------------------------------- the series' remainder on the right side of the rounding grid
# x on the 2^-WORK_BITS grid (so xl = xu = x) chosen so that a point G of the 2^-TAYLOR_BITS output grid lies within the
# series' remainder r of its partial sum S at x (e^-x ~ 0.905, where r ~ 0.55 2^-150): the outward rounding then has to
# step over G, once with e^-x below G, once above it.
X_BELOW = F(142725365873392292812990786589158925262135318, 1 << 150)  # e^-x < G = 1174545629817130625350395744649075 / 2^110
X_ABOVE = F(142724762971769750057484679637290248014723354, 1 << 150)  # e^-x > G = 1174546125971805915730393752300886 / 2^110


@pytest.mark.parametrize("x,g,below", [(X_BELOW, 1174545629817130625350395744649075, True),
                                       (X_ABOVE, 1174546125971805915730393752300886, False)])
def test_series_enclosure_near_a_grid_point_of_its_output(x, g, below):
    G = F(g, 1 << D.TAYLOR_BITS)
    true = mpmath.exp(-mp(x))
    assert (true < mp(G)) is below and abs(true - mp(G)) < mpmath.mpf(2) ** -150  # the case is what it says
    e = D.series_enclosure(x, 0)
    assert mp(e.lo) <= true <= mp(e.hi) and e.lo < G < e.hi


# ---------------------------------------------------------------- check(): the rules on sigma, the origin cell, q, the radius
def _with_sigmas(cert, p1, p2, delta1):
    """The genuine certificate with p1.p_inf, p2.p_inf and delta1 set (re-hashed): sigma_i = l1 l2 p_i - delta1 / L with
    l1 l2 = 4000, L = 1200 in the stored gain set (binary64-exact values: the sigmas are exact)."""
    g = copy.deepcopy(cert)
    c = g["gainset"]
    assert (c["controller"]["l1"], c["controller"]["l2"], c["controller"]["L"]) == (200.0, 20.0, 1200.0)
    c["performance"]["p1"]["p_inf"], c["performance"]["p2"]["p_inf"], c["disturbance"]["delta1"] = p1, p2, delta1
    return _resha(g)


def _record(cert, name):
    return next(c for c in _check(cert).checks if c.name == name)


def test_the_sigma_sum_must_be_positive_not_just_non_negative(genuine):
    # sigma1 = 4000/16 - 500 = -250, sigma2 = 4000 * 3/16 - 500 = 250: the sum is 0, refused
    assert not _record(_with_sigmas(genuine, 0.0625, 0.1875, 600000.0), "sigma1 + sigma2 > 0").passed
    # delta1 / L = 499.75: sigma1 = -249.75, sigma2 = 250.25, the sum 1/2 > 0 is enough
    assert _record(_with_sigmas(genuine, 0.0625, 0.1875, 599700.0), "sigma1 + sigma2 > 0").passed


def test_the_origin_cell_needs_every_constant_strictly_positive(genuine):
    # sigma1 = 4000/16 - 250 = 0 exactly: the origin is on the face s1 = 0 of Omega0, not inside it
    assert not _record(_with_sigmas(genuine, 0.0625, 0.1, 300000.0), "origin cell").passed
    # sigma1 = 250 - 249.5 = 1/2 (> 0, below 1): the origin is inside
    assert _record(_with_sigmas(genuine, 0.0625, 0.1, 299400.0), "origin cell").passed
    # sigma1 = 250 - 260 < 0, sigma2 = 400 - 260 > 0: still a decision tree (sum > 0), the origin outside Omega0
    assert not _record(_with_sigmas(genuine, 0.0625, 0.1, 312000.0), "origin cell").passed


def test_a_stated_radius_equal_to_the_rigorous_distance_is_enough(genuine):
    """The rule is max |Phi - Phitilde| <= radius: the radius set to that maximum (over the interval map, whose
    entries test_the_map_is_the_derived_float_map_... checks against the float model) still passes."""
    s = genuine["sampled"]
    _, cells, _ = D.sampled_map(genuine["gainset"], s["options"])
    M = [[F(x) for x in r] for r in s["cells"][4]["Phibar"]]
    rmax = max(max(iv.hi - m, m - iv.lo) for row, mrow in zip(cells[4].Phibar, M) for iv, m in zip(row, mrow))
    assert 0 < rmax < F(s["cells"][4]["radius"])
    res = _check(edited_at(genuine, ("sampled", "cells", 4, "radius"), str(rmax)))
    assert res.success and {c.name: c.passed for c in res.checks}["enclosure[Omega1/sat+]"]


def test_more_malformed_fields_are_named(genuine):
    _refused(edited_at(genuine, ("sampled", "roa_level"), "x"), "sampled.roa_level = 'x': not a rational 'p/q' string")
    states = ["state_with_a_long_name_%d" % k for k in range(5)]
    _refused(edited_at(genuine, ("sampled", "states"), states),
             f"certificate: sampled.states = {repr(states)[:60]}...: the options give ['x1', 'x2', 'd_hat']")
    with pytest.raises(CertificateFormatError) as exc:
        _check(edited_at(genuine, ("sampled", "cells", 0, "Phibar"), "x"))
    assert str(exc.value).startswith("sampled.cells[0].Phibar")


def test_a_common_v_is_accepted_as_common(genuine):
    """variant 'common' with one P on every cell: the rule 'common' holds (whatever the LMIs then say)."""
    cert = edited_at(genuine, ("variant",), "common")
    for c in range(1, 9):
        cert = edited_at(cert, ("variables", f"P{c}"), genuine["variables"]["P0"])
    rec = _record(cert, "common")
    assert rec.passed and rec.detail == "one quadratic V = z^T P z for every cell"


def test_origin_v_needs_both_the_affine_row_and_column_zero(genuine):
    P0 = copy.deepcopy(genuine["variables"]["P0"])
    P0[3][0] = "1/1000000"  # the row only (P0 then not symmetric either): V(0) may still be 0, the affine part is not
    assert not _record(edited_at(genuine, ("variables", "P0"), P0), "origin V").passed


@pytest.mark.parametrize("factor", ["999/1000", "1001/1000"])
def test_the_origin_cells_positivity_is_p0_minus_q_identity(genuine, factor):
    """positivity[Omega0/unsat] holds iff P0[:n, :n] - q I > 0, i.e. iff q < lambda_min(P0[:n, :n]) (mpmath, 50 digits);
    q a hair below and above lambda_min."""
    P = [[mp(F(x)) for x in r[:3]] for r in genuine["variables"]["P0"][:3]]
    with mpmath.workdps(50):
        lam = min(mpmath.eigsy(mpmath.matrix(P))[0])
        q = F(mpmath.nstr(lam * mp(F(factor)), 30))
        below = mp(q) < lam
    assert below is (factor == "999/1000")
    rec = _record(edited_at(genuine, ("sampled", "roa_level"), str(q)), "positivity[Omega0/unsat]")
    assert rec.passed is below


def test_a_zero_s_procedure_multiplier_is_a_multiplier(genuine):
    W = copy.deepcopy(genuine["sampled"]["W"]["4"])
    W[0][1] = W[1][0] = "0"  # entries >= 0: zero is allowed (the term is then simply absent)
    assert _record(edited_at(genuine, ("sampled", "W", "4"), W), "multipliers[W4]").passed


@pytest.mark.parametrize("factor", ["999/1000", "1001/1000"])
def test_a_cells_positivity_subtracts_q_on_the_state_diagonal(genuine, factor):
    """positivity[Omega1/sat+]: A - q diag(I, 0) > 0 with A = P_4 - Ehat^T W_4 Ehat (written here, exact) holds iff
    A[n][n] > 0 and q < lambda_min of the Schur complement A[:n, :n] - a a^T / A[n][n] (a = A[:n, n]); mpmath,
    50 digits; q a hair below and above that bound."""
    s = genuine["sampled"]
    names, cells, _ = D.sampled_map(genuine["gainset"], s["options"])
    n = len(names)
    N = n + 1
    S = [F(x) for x in s["half_widths"]] + [F(1)]
    E = [[row[j] * S[j] for j in range(N)] for row in cells[4].rows]
    W = [[F(x) for x in r] for r in s["W"]["4"]]
    P4 = [[F(x) for x in r] for r in genuine["variables"]["P4"]]
    GWG = [[sum(E[a][i] * W[a][b] * E[b][j] for a in range(len(E)) for b in range(len(E))) for j in range(N)]
           for i in range(N)]
    A = [[P4[i][j] - GWG[i][j] for j in range(N)] for i in range(N)]
    assert A[n][n] > 0
    schur = [[A[i][j] - A[i][n] * A[j][n] / A[n][n] for j in range(n)] for i in range(n)]
    with mpmath.workdps(50):
        lam = min(mpmath.eigsy(mpmath.matrix([[mp(x) for x in r] for r in schur]))[0])
        q = F(mpmath.nstr(lam * mp(F(factor)), 30))
        below = mp(q) < lam
    assert below is (factor == "999/1000")
    assert _record(edited_at(genuine, ("sampled", "roa_level"), str(q)), "positivity[Omega1/sat+]").passed is below


CELLS = [f"{r}/{s}" for r in D.REGIONS for s in D.SATURATIONS]


def _farkas(genuine, m=None, radius=None):
    """(bound by hand, the record) of the first infeasibility proof: bound = w_n + sum_k |w_k| + sum_l
    (nu^T |Ehat_c'| rhat)_l with w = lambda^T [Ehat_c; box] + nu^T Ehat_c' Phihat_c and the box rows [-e_m, 1], [e_m, 1]
    (written here); lambda given a weight 1/100 on the box row 1 + zhat_m >= 0 (m given), the stated radius of the
    source cell replaced (radius given)."""
    k = next(k for k, t in enumerate(genuine["sampled"]["transitions"]) if t["kind"] == "infeasible")
    i = genuine["sampled"]["transitions"][k]["from"]
    if radius is not None:
        genuine = edited_at(genuine, ("sampled", "cells", i, "radius"), radius)
    s = genuine["sampled"]
    t = s["transitions"][k]
    j = t["to"]
    names, cells, _ = D.sampled_map(genuine["gainset"], s["options"])
    n = len(names)
    N = n + 1
    S = [F(x) for x in s["half_widths"]] + [F(1)]
    Ph = [[F(s["cells"][i]["Phibar"][a][b]) * S[b] / S[a] for b in range(N)] for a in range(N)]
    rh = [[F(s["cells"][i]["radius"]) * S[b] / S[a] for b in range(N)] for a in range(N)]
    Ehi = [[row[b] * S[b] for b in range(N)] for row in cells[i].rows]
    Ehj = [[row[b] * S[b] for b in range(N)] for row in cells[j].rows]
    box = [[F(-1 if c == mm else 0) for c in range(n)] + [F(1)] for mm in range(n)] + \
        [[F(1 if c == mm else 0) for c in range(n)] + [F(1)] for mm in range(n)]
    G1 = Ehi + box
    G2 = [[sum(Ehj[a][c] * Ph[c][b] for c in range(N)) for b in range(N)] for a in range(len(Ehj))]
    G2r = [[sum(abs(Ehj[a][c]) * rh[c][b] for c in range(N)) for b in range(N)] for a in range(len(Ehj))]
    lam = [F(x) for x in t["lambda"]]
    if m is not None:
        lam[len(Ehi) + n + m] += F(1, 100)
    nu = [F(x) for x in t["nu"]]
    w = [sum(lam[a] * G1[a][c] for a in range(len(G1))) + sum(nu[a] * G2[a][c] for a in range(len(G2))) for c in range(N)]
    unc = sum(nu[a] * G2r[a][c] for a in range(len(G2)) for c in range(N))
    bound = w[n] + sum(abs(x) for x in w[:n]) + unc
    res = _check(edited_at(genuine, ("sampled", "transitions", k, "lambda"), [str(x) for x in lam]))
    return bound, unc, next(c for c in res.checks if c.name == f"infeasible[{CELLS[i]}->{CELLS[j]}]")


@pytest.mark.parametrize("m", [0, 1, 2])
def test_the_farkas_box_rows_one_plus_zhat(genuine, m):
    bound, _, rec = _farkas(genuine, m=m)
    assert f"Farkas bound {D._dec(bound)} " in rec.detail


def test_the_farkas_bound_adds_the_enclosure_term(genuine):
    """A stated radius of 10 for the source cell: the term sum_l (nu^T |Ehat_c'| rhat)_l > 0 makes the bound >= 0, so
    the infeasibility proof no longer holds (the map may move the state into c' within its enclosure)."""
    bound, unc, rec = _farkas(genuine, radius="10")
    assert unc > 0 and bound >= 0 and not rec.passed
    assert rec.detail == f"Farkas bound {D._dec(bound)} (must be < 0, multipliers >= 0)"


def test_malformed_transition_entries_are_named(genuine):
    tr = genuine["sampled"]["transitions"]
    ki = next(k for k, t in enumerate(tr) if t["kind"] == "infeasible")
    label = f"{CELLS[tr[ki]['from']]}->{CELLS[tr[ki]['to']]}"
    _refused(edited_at(genuine, ("sampled", "transitions", ki, "e" * 25), 1),
             f"certificate: sampled.transitions[{ki}] (infeasible): key '{'e' * 20}...' missing or not allowed (a "
             "infeasible entry has ['lambda', 'nu'])")
    lam = tr[ki]["lambda"]
    _refused(edited_at(genuine, ("sampled", "transitions", ki, "lambda"), lam[:-1]),
             f"transition {label} lambda: must be a list of {len(lam)} numbers")


def test_an_affine_stored_origin_map_is_refused(genuine):
    rows = copy.deepcopy(genuine["sampled"]["cells"][0]["Phibar"])
    rows[0][3] = "1/1000000"  # gamma != 0 on the origin cell: its decrease LMI (linear, n x n) cannot be stated
    _refused(edited_at(genuine, ("sampled", "cells", 0, "Phibar"), rows),
             "certificate: the origin cell's stored map must be linear")


def test_the_origin_decrease_uses_the_stored_linear_map(genuine):
    """decrease[Omega0/unsat->Omega0/unsat] is -(A^T P0 A - P0) - rho I > 0 for the stored A: with A doubled,
    P0 - 4 A^T P0 A has a negative eigenvalue (mpmath, written here), so the decrease must fail."""
    rows = copy.deepcopy(genuine["sampled"]["cells"][0]["Phibar"])
    n = len(rows) - 1
    for i in range(n):
        for j in range(n):
            rows[i][j] = str(2 * F(rows[i][j]))
    S = [F(x) for x in genuine["sampled"]["half_widths"]]
    A = [[2 * F(genuine["sampled"]["cells"][0]["Phibar"][i][j]) * S[j] / S[i] for j in range(n)] for i in range(n)]
    P = [[F(x) for x in r[:n]] for r in genuine["variables"]["P0"][:n]]
    APA = [[sum(A[a][i] * P[a][b] * A[b][j] for a in range(n) for b in range(n)) for j in range(n)] for i in range(n)]
    with mpmath.workdps(50):
        lam = min(mpmath.eigsy(mpmath.matrix([[mp(P[i][j] - APA[i][j]) for j in range(n)] for i in range(n)]))[0])
    assert lam < 0
    assert not _record(edited_at(genuine, ("sampled", "cells", 0, "Phibar"), rows),
                       "decrease[Omega0/unsat->Omega0/unsat]").passed


def test_a_malformed_decrease_multiplier_is_named(genuine):
    tr = genuine["sampled"]["transitions"]
    k = next(k for k, t in enumerate(tr) if t["kind"] == "lmi" and (t["from"], t["to"]) == (3, 4))
    U = tr[k]["U"]
    _refused(edited_at(genuine, ("sampled", "transitions", k, "U"), [r[:-1] for r in U]),
             f"transition Omega1/unsat->Omega1/sat+ U: must be {len(U)} x {len(U)}")
    _refused(edited_at(genuine, ("sampled", "transitions", k, "mu"), tr[k]["mu"][:-1]),
             "transition Omega1/unsat->Omega1/sat+ mu: must be a list of 3 numbers")


def test_the_decrease_subtracts_the_robustness_term(genuine):
    """A stated radius of 1000 for the source cell Omega1/unsat: D(Phitilde) does not depend on the radius, rho grows
    like radius^2 |P| (B's term rhat^T |P| rhat), so -D - rho I > 0 must fail; only a checker that ignores rho accepts."""
    res = _check(edited_at(genuine, ("sampled", "cells", 3, "radius"), "1000"))
    rec = next(c for c in res.checks if c.name == "decrease[Omega1/unsat->Omega1/sat+]")
    rho = F(rec.detail.split("rho = ")[-1].replace("e+", "e"))
    assert not rec.passed and rho > 10 ** 6 and ", M = -D(Phitilde) - rho I, rho = " in rec.detail


# ---------------------------------------------------------------- the decrease's matrix, the result's witness and hash
def test_the_robustness_term_goes_on_the_diagonal_only():
    """M = -(D + rho I) by hand: rho on the diagonal, the off-diagonal entries only negated."""
    mat = [[F(1), F(2), F(-3)], [F(2), F(5), F(1, 2)], [F(-3), F(1, 2), F(0)]]
    assert D._minus_shifted(mat, F(1, 4)) == [[F(-5, 4), F(-2), F(3)], [F(-2), F(-21, 4), F(-1, 2)],
                                              [F(3), F(-1, 2), F(-1, 4)]]
    assert D._minus_shifted([[F(0)]], F(0)) == [[F(0)]]


def test_a_failing_decrease_carries_its_witness_and_the_result_its_hash(genuine):
    """Cell Omega1/unsat stated with radius 30: the first failing check is a decrease, and the result carries that
    check's exact witness -- the vector its message states (v^T M v = d_k <= 0) -- as decimal strings of rationals,
    nonzero; the result names the SHA-256 of the gain set the certificate states (written by the synthesis)."""
    res = _check(edited_at(genuine, ("sampled", "cells", 3, "radius"), "30"))
    assert not res.success and res.failing == "decrease[Omega1/unsat->Omega0/unsat]"
    rec = next(c for c in res.checks if c.name == res.failing)
    stated = rec.detail.split("witness v = [")[1].split("]")[0].split(", ")
    assert res.witness == stated and len(stated) == 4 and any(F(x) != 0 for x in stated)
    assert res.sha256 == genuine["gainset_sha256"]
    ok = _check(genuine)
    assert ok.success and ok.witness is None and ok.sha256 == genuine["gainset_sha256"]


# ---------------------------------------------------------------- bounded time

class _Late(Exception):
    pass


def _alarm(signum, frame):
    raise _Late("still running after 10 s")


@pytest.mark.parametrize("x", [F(0), F(1, 3), F(1, 2), F(5), F(40), F(10 ** 6, 7)])
def test_the_enclosures_answer_in_bounded_time(x):
    """series_enclosure(x, j) and the argument reduction return within 10 s (each takes milliseconds: the work is
    O(WORK_BITS + log2 x)) and enclose mpmath's E_j; a checker that never answers gives no verdict."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(10)
    try:
        for j in range(3):
            iv = D.series_enclosure(x, j)
            with mpmath.workdps(80):
                xm = mpmath.mpf(x.numerator) / x.denominator
                ex = (mpmath.exp(-xm) if j == 0 else
                      (1 - mpmath.exp(-xm)) / xm if j == 1 and x else
                      (mpmath.exp(-xm) - 1 + xm) / xm ** 2 if j == 2 and x else mpmath.mpf(1) / mpmath.factorial(j))
                assert mpmath.mpf(iv.lo.numerator) / iv.lo.denominator <= ex <= mpmath.mpf(iv.hi.numerator) / iv.hi.denominator
        lo, hi = D._exp_neg(x, x)
        assert 0 <= lo <= hi
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
