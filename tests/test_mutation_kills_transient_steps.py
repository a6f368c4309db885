"""Kill tests for one step of the exact transient propagation (issue 20, ppmc_verify/checker/transient.py): what
the whole-file mutation run left alive after tests/test_mutation_kills_transient.py.

Independent references, each written here: sigma_i(t_k) of (11) by mpmath at 60 digits (both ends of the
checker's enclosure, for eps0 = delta0 - delta1/L above 1, in (0, 1), at 0 and below 0, and for a side constant c in
(0, 1)); the sigma-sum boundaries 0 and 1 by hand; the law (24)-(25) at a point by hand (s_i, u_cmd, the clip) with
the cell labels re-decided from the recorded forms; period maps made exact on the grid where one rounding is to be
seen (an initial state, a vertex remainder, a constant term, the envelope room at exactly 0); the in_ellipsoid
boundary sqrt(A) + sqrt(Q) = 1 with R != 1; and the check's records and messages by hand.
"""

from __future__ import annotations

import copy
import random
from fractions import Fraction as F

import mpmath
import pytest

from ppmc_verify.checker import transient as T
from ppmc_verify.checker.discrete import Iv
from ppmc_verify.checker.result import Recorder
from ppmc_verify.errors import CertificateFormatError

from conftest import edited_at
from test_mutation_kills_period import GS, OPTS, pm
from test_mutation_kills_transient import _at, law, mp, sigma_exact

AX = T.direction_basis([F(0), F(0), F(0), F(1)], 3)
ONE_R = [F(1)] * 4


def gainset(**changes) -> dict:
    """GS with the entries at the paths ``a__b`` set (a copy)."""
    gs = copy.deepcopy(GS)
    for path, v in changes.items():
        gs = edited_at(gs, tuple(path.split("__")), v)
    return gs


def rng_of(f: list[int]) -> tuple[int, int]:
    mg = sum(map(abs, f[1:]))
    return f[0] - mg, f[0] + mg


# ---------------------------------------------------------------- sigma_i(t_k), both ends
@pytest.mark.parametrize("delta0,cs", [(3, None), ("1/2", None), ("7/50", None), (0, None), (3, (F(1, 2), F(-1, 2))),
                                      (0, (F(0), F(0))), ("1/2", (F(0), F(0)))])
def test_sigma_enclosures_contain_the_exact_sigma_at_every_step(delta0, cs):
    """delta0 = 3: eps0 = 143/50 > 1; 1/2: eps0 = 9/25 in (0, 1); 7/50: eps0 = 0; 0: eps0 = -7/50 < 0 (both branches
    of the enclosure of eps(t)).  The sides' constants c are 168 and -100 (both branches of c e^{-a t}), or 1/2 and -1/2
    (c in (0, 1)), or 0 and 0: then c e^{-a t} is exact and the end of eps(t)'s enclosure alone decides each end
    (a swapped end of e^{-L t} is then always outside).  Both ends must enclose sigma_i(t_k) (the exponentials' enclosures are 2^-(B+24)-wide, so a
    swapped end is seen) and be tight (1e-15); sigma_sum_lo is the sum of the lower ends."""
    gs = gainset(disturbance__delta0=delta0)
    tm = pm(gs)
    if cs is not None:
        tm.sides = [{**sd, "c": c} for sd, c in zip(tm.sides, cs)]
    mpmath.mp.dps = 60
    n = 0
    for rec in T.propagate(tm, 12, 40, 12, ONE_R, AX):
        if "sigma" not in rec:
            break
        for i, side in enumerate(("p1", "p2")):
            lo, hi = rec["sigma"][i]
            ex = sigma_exact(gs, side, rec["t"], cs[i] if cs else None)
            assert mp(lo) <= ex <= mp(hi) and hi - lo < F(1, 10 ** 15), (rec["k"], side)
        assert rec["sigma_sum_lo"] == rec["sigma"][0][0] + rec["sigma"][1][0]
        n += 1
    assert n >= 12


@pytest.mark.parametrize("delta0,stops", [(52, True), ("103/2", False)])
def test_the_sigma_sum_boundaries_by_hand(delta0, stops):
    """sigma1(0) + sigma2(0) = 12 + 168 + 24 - 100 - 2 delta0 (eps(0) = delta0): 0 at delta0 = 52 (not > 0: the QP
    (21) may be infeasible, stop) and 1 at delta0 = 51.5 (propagate on)."""
    recs = list(T.propagate(pm(gainset(disturbance__delta0=delta0)), 2, 40, 12, ONE_R, AX))
    assert recs[0]["sigma_sum_lo"] == (0 if stops else 1)
    assert ("stop" in recs[0]) is stops and len(recs) == (1 if stops else 3)


def test_a_wide_sigma_enclosure_enters_the_s_form_whole():
    """Side 1's constant made 2^32: sigma_1's enclosure is then wider than a grid unit (k 2^-64 relative, times
    2^32), and the s_1 form's range must contain the exact range of 20 x1 + 14 x2 over the set plus the whole
    [sigma_lo, sigma_hi] -- not a point of it."""
    B = 40
    tm = pm()
    tm.sides = [{**tm.sides[0], "c": F(2 ** 32)}, tm.sides[1]]
    wide = 0
    for rec in T.propagate(tm, 6, B, 12, ONE_R, AX):
        if "s_forms" not in rec:
            break
        slo, shi = rec["sigma"][0]
        lin = [20 * rec["c"][0] + 14 * rec["c"][1]] + [20 * v[0] + 14 * v[1] for v in rec["G"]]
        lo, hi = rng_of(lin)
        s_lo, s_hi = rng_of(rec["s_forms"][0])
        assert s_lo <= lo + slo * (1 << B) and hi + shi * (1 << B) <= s_hi, rec["k"]
        wide += (shi - slo) * (1 << B) > 4
    assert wide >= 4


def _exact_step0(sig1: F, sig2: F, u_coef: F, i_max: int | str = 5):
    """A period map whose step 0 is exact on the grid: s1 = w + sigma1, s2 = -w + sigma2, u0 = u_coef w, with w the
    load's slope s (|s| <= delta1 = 7, on the grid) and sigma_i(0) = base_i (c_i = 0, base shifted by eps(0))."""
    gs = gainset(plant__i_max=i_max)
    tm = pm(gs)
    eps0 = tm.eps[0] + tm.eps[1]
    tm.sides = [{**sd, "c": F(0), "base": s + eps0} for sd, s in zip(tm.sides, (sig1, sig2))]
    tm.s_lin = [_exact_row(tm, {"s": F(1)}), _exact_row(tm, {"s": F(-1)})]
    tm.u0 = _exact_row(tm, {"s": u_coef})
    return next(T.propagate(tm, 2, 40, 12, ONE_R, AX))


@pytest.mark.parametrize("sig1,label", [(F(7), "C1 inactive"), (F(-7), "C1 active"),
                                        (F(-7) + F(1, 2 ** 40), "C1 straddled"), (F(7) - F(1, 2 ** 40), "C1 straddled"),
                                        (F(8), "C1 inactive"), (F(-8), "C1 active")])
def test_the_cell_labels_at_their_exact_boundaries(sig1, label):
    """s1 in [sigma1 - 7, sigma1 + 7] exactly: a range ending at 0 is inactive (lower end 0) or active (upper end 0);
    one unit past 0 is straddled."""
    rec = _exact_step0(sig1, F(9), F(0))
    assert rng_of(rec["s_forms"][0]) == ((sig1 - 7) * 2 ** 40, (sig1 + 7) * 2 ** 40)
    assert rec["cells"][0] == label and rec["cells"][1] == "C2 inactive"


@pytest.mark.parametrize("sig1", [F(0), F(-7) + F(1, 2 ** 40), F(7) - F(1, 2 ** 40), F(1, 3), F(-8)])
def test_min_s_zero_is_enclosed_pointwise(sig1):
    """min(s1, 0) for s1 = w + sigma1 exactly (|w| <= 7): at every grid point of w's symbol, the recorded form of
    min(s1, 0) minus its part in w's symbol is within the other symbols' radius of the true value -- also where s1's
    range ends within one grid unit above 0 (sigma1 = -7 + 2^-40), so the kink of min(., 0) must be at 0."""
    rec = _exact_step0(sig1, F(9), F(0))
    m1 = rec["min_forms"][0]
    m1 = m1 + [0] * (len(rec["s_forms"][0]) - len(m1))
    iw = 1  # the load's slope s is the first input: the first symbol of the step (the initial state is on the grid)
    free = sum(abs(x) for j, x in enumerate(m1[1:], 1) if j != iw)
    one = 1 << 40
    for n in range(-64, 65):
        eta = F(n, 64)
        s1 = (sig1 + 7 * eta) * one
        assert abs(min(s1, 0) - (m1[0] + m1[iw] * eta)) <= free, n


@pytest.mark.parametrize("coef,label", [(F(1, 2), "unsaturated"), (F(-1, 2), "unsaturated"),
                                        (F(1, 2) + F(1, 2 ** 40), "saturation reached")])
def test_the_saturation_label_at_its_exact_boundary(coef, label):
    """u_cmd = coef w with |w| <= 7, i_max = 7/2 and both constraints inactive: u_cmd's range is [-7/2, 7/2] =
    [-i_max, i_max] exactly (unsaturated), or 7 units wider (saturation reached)."""
    rec = _exact_step0(F(8), F(8), coef, i_max="7/2")
    assert rec["cells"][:2] == ["C1 inactive", "C2 inactive"] and rec["cells"][2] == label
    if label == "unsaturated":
        assert rng_of(rec["u_cmd"]) == (-7 * 2 ** 39, 7 * 2 ** 39)


# ---------------------------------------------------------------- the law at a point and the cells
CASES = [  # (theta0, omega0, i_max, observer current): which cells and labels each reaches is asserted below
    ("1/2", -1, 5, "saturated"), ("1/2", -1, 16, "saturated"), ("1/2", -1, 4096, "saturated"),
    ("-9/2", -10, 4096, "saturated"), ("-9/2", -10, 4096, "commanded"), ("1/2", -1, 16, "commanded"),
    ("-9/2", 1, 18, "saturated"),
]


def label_of(rng: tuple[int, int], name: str) -> str:
    lo, hi = rng
    return name + (" inactive" if lo >= 0 else (" active" if hi <= 0 else " straddled"))


@pytest.mark.parametrize("case", CASES)
def test_the_law_forms_contain_the_law_at_points_of_the_set_and_the_cells_follow_them(case):
    """Random loads in the bounds and the hand law: s1, s2 and u_cmd at the point lie in the ranges of the recorded
    forms; the next state's enclosure lies in the next set's hull; every cell label is the one the recorded form's
    range decides (C_i inactive iff s_i >= 0 on it, active iff <= 0, else straddled; unsaturated iff u_cmd's range
    is inside [-i_max, i_max])."""
    th, om, im, obs = case
    gs = gainset(initial__theta=th, initial__omega=om, plant__i_max=im)
    tm = pm(gs, observer_current=obs)
    B, steps = 48, 6
    recs = list(T.propagate(tm, steps, B, 12, ONE_R, AX))
    assert "stop" not in recs[-1] and len(recs) == steps + 1
    one, tol = 1 << B, F(1, 2 ** 100)
    for rec in recs[:-1]:
        ranges = [rng_of(f) for f in rec["s_forms"]] + [rng_of(rec["u_cmd"])]
        cells = [label_of(ranges[0], "C1"), label_of(ranges[1], "C2"),
                 "unsaturated" if -im * one <= ranges[2][0] and ranges[2][1] <= im * one else "saturation reached"]
        assert rec["cells"] == cells, rec["k"]
    rng = random.Random(3)
    for trial in range(3):
        x = dict(zip(tm.states, tm.x0))
        for k in range(steps):
            rec = recs[k]
            w = {n: tm.bounds[n] * (F(rng.choice((-1, 1))) if trial == 0 else F(rng.randint(-100, 100), 100))
                 for n in tm.inputs}
            s1, s2, u, us = law(gs, {**x, **w}, rec["t"], F(im))
            for val, (lo, hi) in zip((s1, s2, u), [rng_of(f) for f in rec["s_forms"]] + [rng_of(rec["u_cmd"])]):
                assert F(lo, one) - tol <= val <= F(hi, one) + tol, (trial, k)
            point = {**x, **w, "u_cmd": u, "u_sat": us, "one": F(1)}
            nxt = [_at(row, tm.V, point) for row in tm.succ]
            for s, iv, (lo, hi) in zip(tm.states, nxt, T.hull(recs[k + 1], B)):
                assert lo - tol <= iv.lo and iv.hi <= hi + tol, (trial, k, s)
            x = {s: (iv.lo + iv.hi) / 2 for s, iv in zip(tm.states, nxt)}


def test_the_cases_reach_every_cell_label():
    """The cases above are not vacuous: together they reach C1 active and inactive, C2 active, inactive and
    straddled, unsaturated and saturation reached, with u_cmd's range across -i_max and across +i_max at some step."""
    seen, across = set(), set()
    for th, om, im, obs in CASES:
        tm = pm(gainset(initial__theta=th, initial__omega=om, plant__i_max=im), observer_current=obs)
        for rec in list(T.propagate(tm, 6, 48, 12, ONE_R, AX))[:-1]:
            seen.update(rec["cells"])
            lo, hi = rng_of(rec["u_cmd"])
            across |= {s for s in (-1, 1) if lo < s * im << 48 < hi}
    assert {"C1 active", "C1 inactive", "C2 active", "C2 inactive", "C2 straddled", "unsaturated",
            "saturation reached"} <= seen and across == {-1, 1}


# ---------------------------------------------------------------- roundings seen on maps exact on the grid
def test_an_initial_state_off_the_grid_is_one_unit_wide():
    """x1(0) = theta0 - A = 1/3 + 2 = 7/3 is off every binary grid: the first set is floor +- 1 unit in x1 (one
    generator of one unit along x1) and exactly the point in the states on the grid."""
    B = 40
    tm = pm(gainset(initial__theta="1/3"))
    rec = next(T.propagate(tm, 3, B, 12, ONE_R, AX))
    assert tm.x0 == [F(7, 3), F(-1), F(0), F(0)]
    assert rec["c"] == [(7 << B) // 3, -(1 << B), 0, 0] and rec["G"] == [[1, 0, 0, 0]]
    (lo, hi), *rest = T.hull(rec, B)
    assert lo < F(7, 3) < hi and hi - lo == F(2, 2 ** B)
    assert rest == [(F(-1), F(-1)), (F(0), F(0)), (F(0), F(0))]


def _exact_row(tm, terms: dict[str, F]) -> list[Iv]:
    row = [Iv(0)] * len(tm.V)
    for name, c in terms.items():
        row[tm.V.index(name)] = Iv(c)
    return row


def test_a_constant_term_of_the_period_map_is_kept():
    """a+ = a + 1/4 (a constant term through the form 'one'): after one period a is exactly 1/4."""
    tm = pm()
    ia = tm.states.index("a")
    tm.succ = [_exact_row(tm, {"a": F(1), "one": F(1, 4)}) if i == ia else r for i, r in enumerate(tm.succ)]
    recs = list(T.propagate(tm, 1, 40, 200, ONE_R, AX))
    assert T.hull(recs[1], 40)[ia] == (F(1, 4), F(1, 4))


def test_an_exact_row_stays_exact_beside_rows_that_round():
    """x1+ = x1 exactly (x1(0) = 5/2 on the grid) while the later rows (x2, d_hat, a) round and add fresh symbols:
    after one period x1 is still exactly the point 5/2 -- the symbols created after x1's row have no part in x1."""
    tm = pm()
    tm.succ = [_exact_row(tm, {"x1": F(1)})] + tm.succ[1:]
    recs = list(T.propagate(tm, 1, 40, 200, ONE_R, AX))
    assert tm.x0[0] == F(5, 2) and len(recs[1]["G"]) > 0
    assert T.hull(recs[1], 40)[0] == (F(5, 2), F(5, 2))


@pytest.mark.parametrize("sign", [1, -1])
def test_the_envelope_room_of_an_exact_vertex_form_by_hand(sign):
    """One vertex form e = +-x1 with remainder |r| <= 1/3 (off the grid), x1(0) = 7/3 (c +- 1 unit):
    the room at k = 0 is p_i(h) minus the largest side of e over the set plus 1/3 -- side p2 for e = x1, p1 for
    e = -x1 -- and the checker's room is a lower bound of it within two grid units (the remainder rounded up, the
    exponential's enclosure 2^-64-wide)."""
    B = 40
    tm = pm(gainset(initial__theta="1/3"))
    tm.vertices = [(_exact_row(tm, {"x1": F(sign)}), F(1, 3))]
    rec = next(T.propagate(tm, 3, B, 12, ONE_R, AX))
    c = rec["c"][0]  # x1 in [c - 1, c + 1] units
    mpmath.mp.dps = 60
    h = mp(tm.h)
    p1 = 3 * mpmath.exp(-2 * h) + mpmath.mpf(1) / 10
    p2 = 4 * mpmath.exp(-5 * h) + mpmath.mpf(1) / 5
    hi_e = mp(F(c + 1, 1 << B) + F(1, 3)) if sign > 0 else mp(-F(c - 1, 1 << B) + F(1, 3))
    lo_e = mp(F(c - 1, 1 << B) - F(1, 3)) if sign > 0 else mp(-F(c + 1, 1 << B) - F(1, 3))
    exact = min(p2 - hi_e, p1 + lo_e)
    got = mp(rec["env_margin"])
    assert got <= exact and exact - got < mpmath.mpf(2) / 2 ** B


def test_an_envelope_room_of_exactly_zero_stops():
    """p2 made the constant 5/2 (p0 = 0, p_inf = 5/2) and e = x1 = 5/2 exactly, r = 0: the room p2 - e is 0, which
    is not > 0 -- the propagation stops at step 0."""
    tm = pm()
    tm.sides[1] = {**tm.sides[1], "p0": F(0), "p_inf": F(5, 2)}
    tm.vertices = [(_exact_row(tm, {"x1": F(1)}), F(0))]
    recs = list(T.propagate(tm, 3, 40, 12, ONE_R, AX))
    assert len(recs) == 1 and recs[0]["env_margin"] == 0 and recs[0]["stop"].startswith("the error may reach")


# ---------------------------------------------------------------- small pieces by hand
def test_in_ellipsoid_boundary_with_a_scaled_coordinate():
    """A generator of 4 units (B = 2: 1) along a coordinate scaled by R = 2: ghat = 1/2, P = 4 there -> Q = 1, A = 0:
    sqrt(A) + sqrt(Q) = 1 exactly (s = 1 + A - Q = 0), inside."""
    P2, R2 = [[F(4), F(1)], [F(1), F(1)]], [F(2), F(1)]
    assert T.in_ellipsoid([0, 0], [[4, 0]], 2, P2, R2) == (True, 0, 1)
    assert T.in_ellipsoid([0, 0], [[5, 0]], 2, P2, R2)[0] is False  # Q = 25/16


def test_pwl_relaxation_radius_with_negative_offsets():
    """clip_5 of y = -20 + 16 eta (units, B = 4): the chord offsets lie in [-5, -4] units, centre (-5 - 4) // 2 = -5,
    radius -4 - (-5) = 1 (never a radius from a sum with the negative centre, which would be 0): the relaxation
    contains clip(y) at every grid point of eta."""
    g = T._Grid(4, 1)
    out = g.pwl([-20, 16], [-5, 5], T._clip(5))
    assert len(out) == 3 and g.S == 2 and out[2] >= 1
    for n in range(-16, 17):
        eta = F(n, 16)
        y = -20 + 16 * eta
        centre = out[0] + out[1] * eta
        assert abs(max(-5, min(5, y)) - centre) <= abs(out[2]), n


def test_pwl_relaxation_by_hand_with_an_odd_offset_range():
    """min(y, 0) for y = -3 + 7 eta (B = 4: y = -48 + 112 eta units) on [-10, 4]: chord slope 10/14 -> 11/16 on the
    grid; offsets phi(p) - (11/16) p at p = -10, 4, 0: -50, -44, 0 units, so [-50, 0], centre -25, radius 25:
    (11/16) y - 25 = -58 + 77 eta, plus 25 of a fresh symbol."""
    g = T._Grid(4, 1)
    assert g.pwl([-48, 112], [0], T._min0) == [-58, 77, 25] and g.S == 2


def test_pwl_of_a_set_beyond_a_kink_off_centre():
    """The clip of y in [6, 8] (above i_max = 5): the constant 5 -- the piece is picked at the set's midpoint 7,
    never at a point outside the set such as (6 + 8)/3 < 5."""
    g = T._Grid(4, 1)
    assert g.pwl([7, 1], [-5, 5], T._clip(5)) == [5, 0] and g.S == 1
    g = T._Grid(4, 1)
    assert g.pwl([-7, 1], [-5, 5], T._clip(5)) == [-5, 0]


def test_messages_of_the_refusals():
    tm = pm(gainset(plant__i_max="1/3"))
    with pytest.raises(CertificateFormatError) as exc:
        next(T.propagate(tm, 3, 40, 12, ONE_R, AX))
    assert str(exc.value) == ("certificate: the transient check needs i_max on the rounding grid (a dyadic rational "
                              "with at most rounding_bits fractional bits)")
    with pytest.raises(CertificateFormatError) as exc:
        next(T.propagate(pm(), 3, 40, 12, ONE_R, [[F(0)] * 4 for _ in range(4)]))
    assert str(exc.value) == "certificate: sampled.transient.reduction_basis is singular"
    raw = {"method": "zonotope", "horizon_steps": 10, "rounding_bits": 40, "order_limit": 12,
           "reduction_basis": [["1", "0"], ["0", "x"]]}
    with pytest.raises(CertificateFormatError) as exc:
        T.parse_params(raw, 2)
    assert str(exc.value) == "sampled.transient.reduction_basis[1][1] = 'x': not a rational 'p/q' string"


# ---------------------------------------------------------------- check_transient's records and messages
def _raw(n: int) -> dict:
    return {"method": "zonotope", "horizon_steps": n, "rounding_bits": 40, "order_limit": 12,
            "reduction_basis": [[str(int(i == j)) for j in range(4)] for i in range(4)]}


def _size(tm, rec) -> str:
    return ", ".join(f"{s} in [{float(lo):.4g}, {float(hi):.4g}]" for s, (lo, hi) in zip(tm.states, T.hull(rec, 40)))


def test_check_transient_unsaturated_counts_and_the_set_in_its_messages():
    """i_max = 4096: no step reaches saturation (0 saturated steps); the handover's message and the returned size
    carry the last set's hull by hand; the worst room is the minimum over the steps even where it is not the last."""
    gs = gainset(plant__i_max=4096)
    tm = pm(gs)
    P = [[F(int(i == j), 10 ** 6) for j in range(4)] for i in range(4)]
    rec = Recorder()
    out = T.check_transient(rec, copy.deepcopy(gs), dict(OPTS), P, ONE_R, F(1, 10), _raw(10))
    recs = list(T.propagate(tm, 10, 40, 12, ONE_R, AX))
    assert out["saturated_steps"] == 0 and all(r["cells"][2] == "unsaturated" for r in recs[:-1])
    assert out["size"] == _size(tm, recs[-1])
    ok, A, Q = T.in_ellipsoid(recs[-1]["c"], recs[-1]["G"], 40, P, ONE_R)
    assert rec.checks[-1].detail == (f"(sqrt(A) + sqrt(Q))^2 <= 1 with A = chat^T P chat = {float(A):.6g}, Q = sum "
                                     f"|Ghat^T P Ghat| = {float(Q):.6g} at t_N = 0.1 s; the set there: "
                                     f"{_size(tm, recs[-1])}")
    rooms = [r["env_margin"] for r in recs[:-1]]
    assert out["worst_room"] == min(rooms)
    # a state moving away from the envelope: the room grows first, so its minimum is not the last step's
    gs = gainset(initial__theta="3/2", initial__omega=-40, plant__i_max=4096)
    out = T.check_transient(Recorder(), copy.deepcopy(gs), dict(OPTS), P, ONE_R, F(1, 50), _raw(3))
    rooms = [r["env_margin"] for r in list(T.propagate(pm(gs), 3, 40, 12, ONE_R, AX))[:-1]]
    assert rooms[0] < rooms[1] < rooms[2] and out["worst_room"] == rooms[0]


def test_a_stopped_propagation_fails_with_the_set_in_its_message():
    tm = pm()
    rec = Recorder()
    P = [[F(int(i == j), 10 ** 6) for j in range(4)] for i in range(4)]
    T.check_transient(rec, copy.deepcopy(GS), dict(OPTS), P, ONE_R, F(1, 5), _raw(40))
    recs = list(T.propagate(tm, 40, 40, 12, ONE_R, AX))
    last = rec.checks[-1]
    assert last.name == "transient: propagation" and last.passed is False
    assert last.detail == (f"stopped at step 15 (t = 0.15 s): {recs[-1]['stop']}; the set there: "
                           f"{_size(tm, recs[-1])}")
