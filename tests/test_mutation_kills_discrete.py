"""Kill tests for the sampled-data certificate checker (issue 20, ppmc_verify/checker/discrete.py).

Independent references: interval arithmetic against the exact products and sums at the endpoints (every sign case
by hand), the outward rounding and the exponential enclosures against mpmath at 80 digits, the options' rules and
messages by hand, and, for ``check``, a genuine certificate of the low-gain loop of test_sampled_certificate with one
field edited at a time: each edit must be refused by the rule that names it (its message by hand), and the
genuine certificate's records (names, order, notes) are stated here.
"""

from __future__ import annotations

import copy
import json
import math
from fractions import Fraction as F
from pathlib import Path

import mpmath
import pytest

from ppmc_verify.checker import discrete as D
from ppmc_verify.checker.discrete import Iv
from ppmc_verify.errors import CertificateFormatError

from conftest import DELETE, edited_at

mpmath.mp.dps = 80


def mp(q: F) -> mpmath.mpf:
    return mpmath.mpf(q.numerator) / q.denominator


# ---------------------------------------------------------------- intervals
def test_interval_construction_and_exactness():
    a = Iv(3)
    assert (a.lo, a.hi, a.exact) == (3, 3, True) and isinstance(a.lo, F) and isinstance(a.hi, F)
    b = Iv(F(1, 3), 2)
    assert (b.lo, b.hi, b.exact) == (F(1, 3), 2, False) and isinstance(b.hi, F)
    assert Iv(0, 0).exact and Iv(-1).hi == -1


@pytest.mark.parametrize("x,y", [((1, 2), (3, 5)), ((-2, 1), (3, 4)), ((-3, -1), (-5, 2)), ((-2, 3), (-4, 5)),
                                 ((0, 0), (-1, 1)), ((-7, -2), (-3, -1))])
def test_interval_arithmetic_is_the_exact_range(x, y):
    a, b = Iv(F(x[0]), F(x[1])), Iv(F(y[0]), F(y[1]))
    prods = [p * q for p in x for q in y]
    m = a * b
    assert (m.lo, m.hi) == (min(prods), max(prods))
    s = a + b
    assert (s.lo, s.hi) == (x[0] + y[0], x[1] + y[1])
    d = a - b
    assert (d.lo, d.hi) == (x[0] - y[1], x[1] - y[0])
    n = -a
    assert (n.lo, n.hi) == (-x[1], -x[0])
    # with a plain number on either side
    assert ((a + 2).lo, (a + 2).hi) == (x[0] + 2, x[1] + 2) and ((2 + a).lo, (2 + a).hi) == (x[0] + 2, x[1] + 2)
    assert ((a - 2).lo, (a - 2).hi) == (x[0] - 2, x[1] - 2)
    r = 5 - a
    assert (r.lo, r.hi) == (5 - x[1], 5 - x[0])
    t = -3 * a
    assert (t.lo, t.hi) == (-3 * x[1], -3 * x[0])
    t = a * F(1, 2)
    assert (t.lo, t.hi) == (F(x[0], 2), F(x[1], 2))


def test_interval_distance():
    a = Iv(F(1), F(4))
    assert a.dist(F(2)) == 2 and a.dist(F(3)) == 2 and a.dist(F(5)) == 4 and a.dist(F(0)) == 4 and a.dist(F(1)) == 3
    assert Iv(2).dist(F(2)) == 0


# ---------------------------------------------------------------- rounding and exponentials
def test_round_is_outward_to_work_bits():
    W = D.WORK_BITS
    assert D._round(F(0), True) == 0 and D._round(F(0), False) == 0
    for q in (F(1, 3), F(10 ** 60, 7), F(1, 7 * 10 ** 60), F(2, 3) ** 200, F(5, 1), F(1, 1 << 300)):
        lo, hi = D._round(q, False), D._round(q, True)
        assert lo <= q <= hi and hi - lo <= q / (1 << (W - 2)), q
        assert lo.denominator & (lo.denominator - 1) == 0 and hi.denominator & (hi.denominator - 1) == 0  # dyadic
        if q.denominator & (q.denominator - 1):  # not dyadic: strictly rounded
            assert lo < q < hi
    # q = 1/3: s = W + 2 - 1 ... the bits kept by hand: floor(2^(W+1) / 3) / 2^(W+1)
    assert D._round(F(1, 3), False) == F((1 << (W + 1)) // 3, 1 << (W + 1))
    assert D._round(F(1, 3), True) == F((1 << (W + 1)) // 3 + 1, 1 << (W + 1))
    big = F(3 ** 200)  # an integer with more than W bits: rounded in its high bits
    assert D._round(big, False) < big < D._round(big, True) and D._round(big, True).denominator == 1
    assert D._round(F(1 << 400), True) == 1 << 400  # exactly representable


@pytest.mark.parametrize("y", [F(0), F(1, 2), F(1, 3), F(1, 1000)])
@pytest.mark.parametrize("j", [0, 1, 2, 3])
def test_series_and_its_remainder(y, j):
    s, r = D._series(y, j)
    true = mpmath.nsum(lambda k: (-mp(y)) ** k / mpmath.factorial(k + j), [0, mpmath.inf]) if y else \
        1 / mpmath.factorial(j)
    assert abs(mp(s) - true) <= mp(r) and r <= F(1, 1 << D.WORK_BITS)
    if y == 0:
        assert (s, r) == (F(1, math.factorial(j)), 0)


@pytest.mark.parametrize("xl,xu", [(F(0), F(0)), (F(1, 2), F(1, 2)), (F(3, 5), F(7, 10)), (F(10), F(10)),
                                   (F(123, 4), F(124, 4)), (F(700), F(701))])
def test_exp_neg_brackets_every_x_in_the_interval(xl, xu):
    lo, hi = D._exp_neg(xl, xu)
    assert 0 <= lo <= hi
    assert mp(lo) <= mpmath.exp(-mp(xu)) and mpmath.exp(-mp(xl)) <= mp(hi)
    if xl == xu and xu < 100:
        assert hi - lo <= F(1, 1 << (D.WORK_BITS - 20)) * (1 + hi)  # tight, not just sound


def test_exp_neg_of_a_huge_argument_stops_at_the_floor():
    lo, hi = D._exp_neg(F(3000), F(3000))  # e^-3000 is below 2^-(2 WORK_BITS) long before the last squaring
    assert lo == 0 and 0 < hi < F(1, 1 << (2 * D.WORK_BITS)) and mpmath.exp(-3000) <= mp(hi)


@pytest.mark.parametrize("x", [F(0), F(1, 10), F(1, 2), F(1, 2) + F(1, 10 ** 40), F(2, 3), F(5), F(40), F(1, 7)])
@pytest.mark.parametrize("j", [0, 1, 2, 3])
def test_series_enclosure_against_mpmath(x, j):
    e = D.series_enclosure(x, j)
    if x == 0:
        true = 1 / mpmath.factorial(j)
    else:  # E_j(x) = (-1)^j (e^-x - sum_{k<j} (-x)^k / k!) / x^j
        X = mp(x)
        true = (-1) ** j * (mpmath.exp(-X) - sum((-X) ** k / mpmath.factorial(k) for k in range(j))) / X ** j
    assert mp(e.lo) <= true <= mp(e.hi), (x, j)
    out = 1 << D.TAYLOR_BITS
    assert (e.lo * out).denominator == 1 and (e.hi * out).denominator == 1  # on the 2^-TAYLOR_BITS grid
    assert e.hi - e.lo <= F(1, 1 << (D.TAYLOR_BITS - 8)) * (1 + abs(e.hi)) * (1 + (1 / x ** j if x > F(1, 2) else 0))


def test_series_enclosure_refuses_a_negative_argument():
    with pytest.raises(CertificateFormatError) as exc:
        D.series_enclosure(F(-1, 3), 0)
    assert str(exc.value) == "series enclosure needs x >= 0, got -0.333333"


# ---------------------------------------------------------------- gain set, observer, options
def test_gainset_number():
    g = {"plant": {"J": "1/3", "B": 0.5}, "x": 3}
    assert D.gainset_number(g, "plant.J") == F(1, 3) and D.gainset_number(g, "plant.B") == F(1, 2)
    assert D.gainset_number(g, "x") == 3
    for path in ("plant.K", "q.J", "x.y", "plant.J.z"):
        with pytest.raises(CertificateFormatError) as exc:
            D.gainset_number(g, path)
        assert str(exc.value) == f"certificate: gainset.{path} is missing"


def test_observer_factor_by_hand():
    L, h = F(50), F(1, 1000)
    phi, w = D.observer_factor("euler", L, h)
    assert (phi.lo, phi.hi, w) == (F(19, 20), F(19, 20), 0)
    phi, w = D.observer_factor("tustin", L, h)
    assert (phi.lo, phi.hi, w) == (F(39, 41), F(39, 41), F(1, 2))  # (1 - 1/40) / (1 + 1/40)
    phi, w = D.observer_factor("exact-hold", L, h)
    assert w == F(1, 2) and mp(phi.lo) <= mpmath.exp(-mpmath.mpf(1) / 20) <= mp(phi.hi) and not phi.exact


@pytest.mark.parametrize("opts,names", [
    ({"velocity": "exact", "delay_samples": 0, "observer_current": "saturated", "current_bound_in_qp": False},
     ["x1", "x2", "d_hat"]),
    ({"velocity": "backward_difference", "delay_samples": 0, "observer_current": "commanded", "current_bound_in_qp": False},
     ["x1", "x2", "w_meas", "d_hat"]),
    ({"velocity": "exact", "delay_samples": 1, "observer_current": "saturated", "current_bound_in_qp": False},
     ["x1", "x2", "d_hat", "u_prev_sat"]),
    ({"velocity": "exact", "delay_samples": 1, "observer_current": "commanded", "current_bound_in_qp": False},
     ["x1", "x2", "d_hat", "u_prev", "u_prev_sat"]),
    ({"velocity": "backward_difference", "delay_samples": F(1, 2), "observer_current": "commanded",
      "current_bound_in_qp": True}, ["x1", "x2", "w_meas", "d_hat", "u_prev_sat"]),
])
def test_state_names(opts, names):
    assert D.state_names(opts) == names


OPTS = {"rate_hz": 1000, "velocity": "exact", "delay_samples": 0, "observer_current": "saturated",
        "current_bound_in_qp": False, "observer_discretisation": "euler", "inertia_mismatch": True}


def test_parse_options_accepts_and_converts():
    o = D.parse_options(dict(OPTS, rate_hz="2500.5", delay_samples="1/2"))
    assert o["rate_hz"] == F(5001, 2) and o["delay_samples"] == F(1, 2) and o["velocity"] == "exact"
    for d in (0, 1):
        assert D.parse_options(dict(OPTS, delay_samples=d))["delay_samples"] == d
    raw = dict(OPTS)
    D.parse_options(raw)
    assert raw == OPTS  # the input is not changed


@pytest.mark.parametrize("edit,message", [
    (None, "certificate: sampled.options must be an object"),
    ({"rate_hz": None}, "certificate: sampled.options: key 'rate_hz' missing or unknown"),
    ({"zeta": 1}, "certificate: sampled.options: key 'zeta' missing or unknown"),
    ({"rate_hz": 0}, "certificate: sampled.options.rate_hz must be > 0"),
    ({"rate_hz": -5}, "certificate: sampled.options.rate_hz must be > 0"),
    ({"delay_samples": F(-1, 10)}, "certificate: sampled.options.delay_samples must be in [0, 1]"),
    ({"delay_samples": "11/10"}, "certificate: sampled.options.delay_samples must be in [0, 1]"),
    ({"velocity": "euler"}, "certificate: sampled.options.velocity = 'euler': must be one of ['exact', "
                            "'backward_difference']"),
    ({"observer_current": "x"}, "certificate: sampled.options.observer_current = 'x': must be one of ['saturated', "
                                "'commanded']"),
    ({"observer_discretisation": "zoh"}, "certificate: sampled.options.observer_discretisation = 'zoh': must be one of "
                                         "['euler', 'exact-hold', 'tustin']"),
    ({"current_bound_in_qp": 0}, "certificate: sampled.options.current_bound_in_qp must be true or false"),
    ({"inertia_mismatch": "true"}, "certificate: sampled.options.inertia_mismatch must be true or false"),
])
def test_parse_options_refuses(edit, message):
    if edit is None:
        raw = ["rate_hz"]
    else:
        raw = {k: v for k, v in {**OPTS, **edit}.items() if v is not None}
        raw = {k: (str(v) if isinstance(v, F) else v) for k, v in raw.items()}
    with pytest.raises(CertificateFormatError) as exc:
        D.parse_options(raw)
    assert str(exc.value) == message


def test_every_valid_choice_is_accepted():
    for key, allowed in (("velocity", ("exact", "backward_difference")), ("observer_current", ("saturated", "commanded")),
                         ("observer_discretisation", ("euler", "exact-hold", "tustin"))):
        for v in allowed:
            assert D.parse_options(dict(OPTS, **{key: v}))[key] == v
    for v in (True, False):
        assert D.parse_options(dict(OPTS, current_bound_in_qp=v, inertia_mismatch=v))["inertia_mismatch"] is v


def test_options_text_by_hand():
    o = D.parse_options(OPTS)
    assert D.options_text({"name": "paper"}, o) == (
        "sampled loop of gain set 'paper' at 1000 Hz, velocity exact, delay 0 samples, observer euler fed saturated, "
        "current bound in the QP off, inertia mismatch on (true inertia (1 + inertia_error) J)")
    o = D.parse_options(dict(OPTS, delay_samples=1, current_bound_in_qp=True, inertia_mismatch=False,
                             velocity="backward_difference", observer_current="commanded",
                             observer_discretisation="tustin", rate_hz="2500"))
    assert D.options_text({}, o) == (
        "sampled loop of gain set 'None' at 2500 Hz, velocity backward_difference, delay 1 sample, observer tustin fed "
        "commanded, current bound in the QP on, inertia mismatch off (nominal J)")
    assert "delay 0.5 samples" in D.options_text({"name": "x"}, D.parse_options(dict(OPTS, delay_samples="1/2")))


# ---------------------------------------------------------------- helpers
def test_matrix_helpers_by_hand():
    a = [[F(1), F(-2)], [F(3), F(4)]]
    b = [[F(0), F(1)], [F(-1), F(2)]]
    assert D._mm(a, b) == [[2, -3], [-4, 11]]
    assert D._mm([[F(1), F(2), F(3)]], [[F(1)], [F(1)], [F(1)]]) == [[6]]
    assert D._abs(a) == [[1, 2], [3, 4]]
    assert D._add(a, b) == [[1, -1], [2, 6]] and D._add(a, b, a) == [[2, -3], [5, 10]] and D._add(a) == a
    assert D._add([[F(1), F(2), F(3)]], [[F(1), F(1), F(1)]]) == [[2, 3, 4]]
    assert D._sym([[F(1), F(2)], [F(2), F(5)]]) and not D._sym(a) and D._sym([[F(7)]])
    assert not D._sym([[F(1), F(2), F(0)], [F(2), F(1), F(0)], [F(1), F(0), F(1)]])
    assert D._rowsum_max(a) == 7 and D._rowsum_max([[F(-1), F(-2)], [F(-5), F(1)]]) == -3 and D._rowsum_max([]) == 0
    assert D._dec(F(1, 3)) == "0.3333" and D._dec(F(10) ** 400 / 3).startswith("3.333e+399")


def test_refuted_by_hand():
    class PD:
        pivot, value, witness = 2, F(-1, 3), [F(1), F(-1, 2), F(0)]
    assert D._refuted(PD, "M = P") == ("pivot 2 = -0.3333 <= 0; witness v = [1, -1/2, 0] (scaled coordinates zhat = "
                                       "z / R) with v^T M v = -0.3333 <= 0, M = P")


def test_parse_sq_and_vec():
    assert D._parse_sq([["1", "2"], ["3", "4"]], "w", 2) == [[1, 2], [3, 4]]
    for raw in ([["1", "2"]], [["1"], ["2"]], [["1", "2"], ["3"]]):
        with pytest.raises(CertificateFormatError) as exc:
            D._parse_sq(raw, "sampled.W.1", 2)
        assert str(exc.value).startswith("sampled.W.1")  # named, whichever rule of the matrix refuses it
    with pytest.raises(CertificateFormatError) as exc:
        D._parse_sq([["1", "2"]], "sampled.W.1", 2)
    assert str(exc.value) == "sampled.W.1: must be 2 x 2"
    assert D._parse_vec(["1/2", 3], "v", 2) == [F(1, 2), 3]
    for raw in (["1"], "12", None, ["1", "2", "3"]):
        with pytest.raises(CertificateFormatError) as exc:
            D._parse_vec(raw, "sampled.half_widths", 2)
        assert str(exc.value) == "sampled.half_widths: must be a list of 2 numbers"
    with pytest.raises(CertificateFormatError) as exc:
        D._parse_vec(["1", "x"], "mu", 2)
    assert "mu[1]" in str(exc.value)


def test_exact_cell_name():
    c = D.ExactCell("Omega2", "sat-", [[F(1)]], [[Iv(1)]])
    assert c.name == "Omega2/sat-" and (c.region, c.saturation, c.rows, c.Phibar[0][0].lo) == ("Omega2", "sat-", [[1]], 1)


# ---------------------------------------------------------------- check(): a genuine certificate, edited one field at a time
# tests/data/sampled-low-gain.json: the certificate test_sampled_certificate's low_gain_cert synthesizes (the low-gain
# loop at 5 kHz, cvxpy + Clarabel, lmi/discrete.py), stored so that these tests need no solver; the checker re-derives
# everything from its gain set and options.
DATA = Path(__file__).parent / "data" / "sampled-low-gain.json"
CELLS = [f"{r}/{s}" for r in D.REGIONS for s in D.SATURATIONS]


@pytest.fixture(scope="module")
def genuine():
    return json.loads(DATA.read_text())


def _check(cert):
    from ppmc_verify.checker.dispatch import check_certificate

    return check_certificate(copy.deepcopy(cert))


def _refused(cert, message):
    with pytest.raises(CertificateFormatError) as exc:
        _check(cert)
    assert str(exc.value) == message


def test_the_genuine_certificate_and_its_records(genuine):
    res = _check(genuine)
    assert res.success and res.kind == "sampled" and res.message == f"valid: all {len(res.checks)} checks passed exactly"
    names = [c.name for c in res.checks]
    assert names[:3] == ["gainset hash", "sigma1 + sigma2 > 0", "cover"]
    assert names[3:12] == [f"enclosure[{c}]" for c in CELLS]
    assert names[12:14] == ["origin cell", "level q > 0"]
    assert names[14:23] == [f"symmetric[P{c}]" for c in range(9)] and names[23] == "origin V"
    pos = [n for n in names if n.startswith(("positivity[", "multipliers[W"))]
    assert pos == ["positivity[Omega0/unsat]"] + [x for c in range(1, 9) for x in (f"multipliers[W{c}]",
                                                                                   f"positivity[{CELLS[c]}]")]
    assert names[names.index("transitions listed") - 1] == "positivity[Omega2/sat-]"
    tr = genuine["sampled"]["transitions"]
    kinds = {(t["from"], t["to"]): t["kind"] for t in tr}
    want = []
    for (i, j) in sorted(kinds):
        label = f"{CELLS[i]}->{CELLS[j]}"
        if kinds[(i, j)] == "infeasible":
            want.append(f"infeasible[{label}]")
        else:
            want += ([] if (i, j) == (0, 0) else [f"multipliers[{label}]"]) + [f"decrease[{label}]"]
    assert names[names.index("transitions listed") + 1:] == want and len(kinds) == 81
    s = genuine["sampled"]
    q = F(s["roa_level"])
    R = [F(x) for x in s["half_widths"]]
    assert res.notes[:4] == (f"roa_level q = {D._dec(q)} (V <= q inside the box)", f"domain: |x1| <= {D._dec(R[0])}",
                             f"domain: |x2| <= {D._dec(R[1])}", f"domain: |d_hat| <= {D._dec(R[2])}")
    assert res.notes[4].startswith("largest robustness term rho = ") and \
        res.notes[5] == "the map is the loop on the asymptotic envelope, reference at rest, no load"
    rhos = [F(0)]
    for c in res.checks:
        if c.name.startswith("decrease["):
            rhos.append(c.detail.split("rho = ")[1].split(" ")[0])
    assert res.notes[4] == "largest robustness term rho = " + max(rhos[1:], key=lambda t: float(t))
    assert res.subject == D.options_text(genuine["gainset"], D.parse_options(s["options"]))
    assert res.covers == D.COVERS
    d = {c.name: c.detail for c in res.checks}
    # sigma_i = l1 l2 p_inf - delta1 / L = 200 * 20 * 0.1 - 12000 / 1200 = 390 on both sides (the stored gain set)
    assert d["sigma1 + sigma2 > 0"] == ("sigma1 = 390, sigma2 = 390 on the asymptotic envelope: the QP (21) is feasible "
                                        "and the law's regions are the decision tree")
    assert d["level q > 0"] == f"q = {D._dec(q)}"
    assert d["gainset hash"].startswith(f"SHA-256 of the gain set {genuine['gainset_sha256'][:12]}...")


@pytest.mark.parametrize("path,value,message", [
    (("gainset",), [], "certificate: gainset must be an object for a sampled certificate"),
    (("sampled",), DELETE, "certificate: a 'sampled' certificate needs the 'sampled' object"),
    (("sampled",), "x", "certificate: a 'sampled' certificate needs the 'sampled' object"),
    (("sampled", "states"), ["x1", "x2"], "certificate: sampled.states = ['x1', 'x2']: the options give ['x1', 'x2', "
                                          "'d_hat']"),
    (("sampled", "half_widths"), ["1/5", "0", "3"], "certificate: sampled.half_widths must be > 0"),
    (("sampled", "half_widths"), ["1/5", "-1", "3"], "certificate: sampled.half_widths must be > 0"),
    (("sampled", "half_widths"), ["1/5", "1"], "sampled.half_widths: must be a list of 3 numbers"),
    (("sampled", "cells"), {}, "certificate: sampled.cells must list the 9 cells"),
    (("sampled", "W"), [], "certificate: sampled.W must be an object"),
    (("sampled", "transitions"), {}, "certificate: sampled.transitions must be a list (one entry per cell pair)"),
    (("variables", "P3"), DELETE, "certificate: variables.P3 (V on cell Omega1/unsat) is missing"),
])
def test_malformed_fields_are_named(genuine, path, value, message):
    _refused(edited_at(genuine, path, value), message)


def test_malformed_cells_transitions_and_matrices_are_named(genuine):
    cells = genuine["sampled"]["cells"]
    _refused(edited_at(genuine, ("sampled", "cells"), cells[:8]), "certificate: sampled.cells must list the 9 cells")
    _refused(edited_at(genuine, ("sampled", "cells", 1, "name"), "Omega0/sat-"),
             "certificate: sampled.cells[1] must be the cell 'Omega0/sat+'")
    _refused(edited_at(genuine, ("sampled", "cells", 2), ["x"]), "certificate: sampled.cells[2] must be the cell 'Omega0/sat-'")
    P = genuine["variables"]["P2"]
    _refused(edited_at(genuine, ("variables", "P2"), [r[:3] for r in P]), "certificate: variables.P2 must be 4 x 4")
    _refused(edited_at(genuine, ("variables", "P2"), P[:3]), "certificate: variables.P2 must be 4 x 4")
    tr = genuine["sampled"]["transitions"]
    _refused(edited_at(genuine, ("sampled", "transitions"), tr + tr[:1]),
             "certificate: sampled.transitions must be a list (one entry per cell pair)")
    _refused(edited_at(genuine, ("sampled", "transitions", 5, "from"), "1"),
             "certificate: sampled.transitions[5] needs integer 'from', 'to'")
    _refused(edited_at(genuine, ("sampled", "transitions", 5, "to"), True),
             "certificate: sampled.transitions[5] needs integer 'from', 'to'")
    _refused(edited_at(genuine, ("sampled", "transitions", 5), "x"),
             "certificate: sampled.transitions[5] needs integer 'from', 'to'")
    first = (tr[0]["from"], tr[0]["to"])
    _refused(edited_at(genuine, ("sampled", "transitions", 5), {**tr[0]}),
             f"certificate: sampled.transitions[5]: pair {first} out of range or repeated")
    for bad in (9, -1):
        t = {**tr[5], "to": bad}
        _refused(edited_at(genuine, ("sampled", "transitions", 5), t),
                 f"certificate: sampled.transitions[5]: pair ({tr[5]['from']}, {bad}) out of range or repeated")
    _refused(edited_at(genuine, ("sampled", "transitions", 5, "kind"), "lyapunov"),
             "certificate: sampled.transitions[5].kind = 'lyapunov': must be 'lmi' or 'infeasible'")
    k00 = next(k for k, t in enumerate(tr) if (t["from"], t["to"]) == (0, 0))
    _refused(edited_at(genuine, ("sampled", "transitions", k00, "U"), [["0"]]),
             f"certificate: sampled.transitions[{k00}] (lmi): key 'U' missing or not allowed (a lmi entry has no data)")
    kl = next(k for k, t in enumerate(tr) if t["kind"] == "lmi" and (t["from"], t["to"]) != (0, 0))
    _refused(edited_at(genuine, ("sampled", "transitions", kl, "mu"), DELETE),
             f"certificate: sampled.transitions[{kl}] (lmi): key 'mu' missing or not allowed (a lmi entry has "
             "['U', 'mu'])")
    ki = next(k for k, t in enumerate(tr) if t["kind"] == "infeasible")
    _refused(edited_at(genuine, ("sampled", "transitions", ki, "extra"), 1),
             f"certificate: sampled.transitions[{ki}] (infeasible): key 'extra' missing or not allowed (a infeasible "
             "entry has ['lambda', 'nu'])")
    W = genuine["sampled"]["W"]["4"]
    _refused(edited_at(genuine, ("sampled", "W", "4"), [r[:-1] for r in W]), f"sampled.W.4: must be {len(W)} x {len(W)}")


def _fails(cert, failing):
    res = _check(cert)
    assert not res.success and res.failing == failing, res.message
    return res


def _resha(cert):
    from ppmc_verify.checker.ppmc import gainset_sha256

    cert["gainset_sha256"] = gainset_sha256(cert["gainset"])
    return cert


def test_each_recorded_rule_fails_on_its_ownedited_at(genuine):
    _fails(edited_at(genuine, ("gainset_sha256",), "0" * 64), "gainset hash")
    # the enclosure: a stated radius below the rigorous distance, and a last row that is not [0 ... 0 1]
    res = _fails(edited_at(genuine, ("sampled", "cells", 4, "radius"), "1/" + "1" + "0" * 40), "enclosure[Omega1/sat+]")
    assert res.message.endswith("(rigorous; stated radius 1e-40)")
    for i, j, v in ((3, 3, "1" + "0" * 45 + "1/1" + "0" * 45), (3, 0, "1/" + "1" + "0" * 45)):
        rows = copy.deepcopy(genuine["sampled"]["cells"][0]["Phibar"])
        rows[i][j] = v  # the constant row of zbar = [z; 1] must stay [0 ... 0 1] exactly, however small the change
        _fails(edited_at(genuine, ("sampled", "cells", 0, "Phibar"), rows), "enclosure[Omega0/unsat]")
    for q in ("0", "-1/1000"):
        _fails(edited_at(genuine, ("sampled", "roa_level"), q), "level q > 0")
    P = copy.deepcopy(genuine["variables"]["P3"])
    P[0][1] = str(F(P[0][1]) + F(1, 10 ** 30))
    _fails(edited_at(genuine, ("variables", "P3"), P), "symmetric[P3]")
    res = _fails(edited_at(genuine, ("variant",), "common"), "common")
    assert {c.name: c.detail for c in res.checks}["common"] == "one quadratic V = z^T P z for every cell"
    P0 = copy.deepcopy(genuine["variables"]["P0"])
    P0[3][0] = P0[0][3] = "1/1000000"
    _fails(edited_at(genuine, ("variables", "P0"), P0), "origin V")
    P0 = copy.deepcopy(genuine["variables"]["P0"])
    P0[3][3] = "1/1000000"  # a constant part: V(0) != 0
    _fails(edited_at(genuine, ("variables", "P0"), P0), "origin V")
    W = copy.deepcopy(genuine["sampled"]["W"]["4"])
    W[0][0] = "-1/1000000000"
    _fails(edited_at(genuine, ("sampled", "W", "4"), W), "multipliers[W4]")
    W = copy.deepcopy(genuine["sampled"]["W"]["4"])
    W[0][1] = str(F(W[0][1]) + 1)
    _fails(edited_at(genuine, ("sampled", "W", "4"), W), "multipliers[W4]")


def test_positivity_and_decrease_fail_with_replayable_witnesses(genuine):
    q = F(genuine["sampled"]["roa_level"])
    res = _fails(edited_at(genuine, ("sampled", "roa_level"), str(q * 10 ** 6)), "positivity[Omega0/unsat]")
    assert res.message.startswith("invalid: positivity[Omega0/unsat]: pivot ") and \
        res.message.endswith(", M = P_0[:n, :n] - q I")
    wit = [F(x) for x in res.witness]
    P0 = [[F(x) for x in r] for r in genuine["variables"]["P0"]]
    M = [[P0[i][j] - (q * 10 ** 6 if i == j else 0) for j in range(3)] for i in range(3)]
    assert sum(wit[i] * M[i][j] * wit[j] for i in range(3) for j in range(3)) <= 0  # replayed here
    # another cell: its M includes the S-procedure term and the constant row
    P5 = copy.deepcopy(genuine["variables"]["P5"])
    P5 = [[str(F(x) / 10 ** 8) for x in r] for r in P5]
    res = _fails(edited_at(genuine, ("variables", "P5"), P5), "positivity[Omega1/sat-]")
    assert res.message.endswith(", M = P_c - Ehat_c^T W_c Ehat_c - q diag(I, 0)") and len(res.witness) == 4
    # the decrease: V on the target cell scaled up makes V(z+) > V(z)
    tr = genuine["sampled"]["transitions"]
    t = next(t for t in tr if t["kind"] == "lmi" and (t["from"], t["to"]) == (3, 4))
    P4 = [[str(F(x) * 50) for x in r] for r in genuine["variables"]["P4"]]
    res = _check(edited_at(genuine, ("variables", "P4"), P4))
    assert not res.success
    dec = [c for c in res.checks if c.name.startswith("decrease[") and not c.passed]
    assert dec and all(c.name.endswith("->Omega1/sat+]") for c in dec) and t["kind"] == "lmi"
    assert dec[0].detail.startswith("pivot ") and ", M = -D(Phitilde) - rho I, rho = " in dec[0].detail
    # the origin transition (a linear map): -(A^T P A - P) - rho I; with -P0 it is -(its genuine value), indefinite
    P0 = [[str(-F(x)) for x in r] for r in genuine["variables"]["P0"]]
    res = _check(edited_at(genuine, ("variables", "P0"), P0))
    d00 = next(c for c in res.checks if c.name == "decrease[Omega0/unsat->Omega0/unsat]")
    assert not d00.passed and d00.detail.startswith("pivot ")


def test_transitions_and_their_multipliers(genuine):
    tr = genuine["sampled"]["transitions"]
    k = next(k for k, t in enumerate(tr) if t["kind"] == "lmi" and (t["from"], t["to"]) == (3, 4))
    dropped = edited_at(genuine, ("sampled", "transitions"), tr[:k] + tr[k + 1:])
    res = _fails(dropped, "transitions listed")
    assert res.message == "invalid: transitions listed: pair Omega1/unsat -> Omega1/sat+ has neither"
    U = copy.deepcopy(tr[k]["U"])
    U[0][0] = "-1/1000000000000"
    _fails(edited_at(genuine, ("sampled", "transitions", k, "U"), U), "multipliers[Omega1/unsat->Omega1/sat+]")
    U = copy.deepcopy(tr[k]["U"])
    U[1][0] = str(F(U[1][0]) + 1)
    _fails(edited_at(genuine, ("sampled", "transitions", k, "U"), U), "multipliers[Omega1/unsat->Omega1/sat+]")
    mu = list(tr[k]["mu"])
    mu[2] = "-1/1000000000000"
    _fails(edited_at(genuine, ("sampled", "transitions", k, "mu"), mu), "multipliers[Omega1/unsat->Omega1/sat+]")
    ki = next(k for k, t in enumerate(tr) if t["kind"] == "infeasible")
    label = f"{CELLS[tr[ki]['from']]}->{CELLS[tr[ki]['to']]}"
    lam = list(tr[ki]["lambda"])
    lam[0] = str(-abs(F(lam[0])) - 1)
    res = _fails(edited_at(genuine, ("sampled", "transitions", ki, "lambda"), lam), f"infeasible[{label}]")
    assert res.message.endswith("(must be < 0, multipliers >= 0)")
    nu = ["0"] * len(tr[ki]["nu"])
    lam = ["0"] * len(tr[ki]["lambda"])  # zero multipliers: the Farkas bound is 0, not < 0
    res = _fails(edited_at(edited_at(genuine, ("sampled", "transitions", ki, "lambda"), lam), ("sampled", "transitions", ki, "nu"),
                       nu), f"infeasible[{label}]")
    assert res.message == f"invalid: infeasible[{label}]: Farkas bound 0 (must be < 0, multipliers >= 0)"
    _refused(edited_at(genuine, ("sampled", "transitions", ki, "nu"), nu[:-1]),
             f"transition {label} nu: must be a list of {len(nu)} numbers")
    # an infeasibility claimed for a transition that occurs: the genuine LMI pair (3, 4) claimed infeasible
    n_from = len(D.sampled_map(genuine["gainset"], genuine["sampled"]["options"])[1][3].rows)
    n_to = len(D.sampled_map(genuine["gainset"], genuine["sampled"]["options"])[1][4].rows)
    fake = {"from": 3, "to": 4, "kind": "infeasible", "lambda": ["1"] * (n_from + 6), "nu": ["1"] * n_to}
    _fails(edited_at(genuine, ("sampled", "transitions", k), fake), "infeasible[Omega1/unsat->Omega1/sat+]")


def test_the_sigma_sum_rule(genuine):
    # delta1 / L above l1 l2 p_inf: sigma1 + sigma2 <= 0 (a consistent hash: only the mathematics can refuse it)
    g = copy.deepcopy(genuine)
    c = g["gainset"]
    c["disturbance"]["delta1"] = float(c["controller"]["L"]) * float(c["controller"]["l1"]) * float(c["controller"]["l2"]) * 10
    res = _check(_resha(g))
    assert not res.success and res.failing == "sigma1 + sigma2 > 0", res.message


def test_exp_neg_rounds_each_squaring_outward():
    # the enclosure after k squarings, against the same squarings done exactly (no rounding): lo below, hi above
    for xl, xu in ((F(3, 5), F(7, 10)), (F(10), F(10)), (F(123, 4), F(124, 4))):
        k = 0
        while xu > F(1, 2) * (1 << k):
            k += 1
        s, r = D._series(xu / (1 << k), 0)
        lo0 = max(s - r, F(0))
        s, r = D._series(xl / (1 << k), 0)
        hi0 = s + r
        lo, hi = D._exp_neg(xl, xu)
        assert lo <= lo0 ** (2 ** k) and hi0 ** (2 ** k) <= hi, (xl, xu)
        assert lo < lo0 ** (2 ** k) and hi0 ** (2 ** k) < hi  # rounded (the exact squares are not on the grid)


def test_parse_sq_keeps_the_matrix_limits():
    with pytest.raises(CertificateFormatError) as exc:
        D._parse_sq([["1"] * 33] * 2, "sampled.W.1", 2)
    assert str(exc.value) == "sampled.W.1: 33 columns, more than the limit 32"
    with pytest.raises(CertificateFormatError) as exc:
        D._parse_sq([["1"] * 2] * 33, "sampled.W.1", 2)
    assert "33" in str(exc.value) and "limit 32" in str(exc.value)


def test_more_messages_by_hand(genuine):
    _refused(edited_at(genuine, ("sampled", "cells", 4, "radius"), "x"),
             "sampled.cells[4].radius = 'x': not a rational 'p/q' string")
    _refused(edited_at(genuine, ("sampled", "transitions", 5, "kind"), "k" * 50),
             "certificate: sampled.transitions[5].kind = 'kkkkkkkkkkkkkkkkkkk...: must be 'lmi' or 'infeasible'")
    res = _check(genuine)
    d = {c.name: c.detail for c in res.checks}
    assert d["origin V"] == "V on the origin cell has no affine or constant part (V(0) = 0)"
    assert d["origin cell"] == "Omega0/unsat contains the origin in its interior and its map is linear (gamma = 0 exactly)"
    assert d["cover"] == ("cells = law decision tree (s1 <= 0 | s1 >= 0 & s2 <= 0 | s1 >= 0 & s2 >= 0) x saturation "
                          "branch (u >= i_max | |u| <= i_max | u <= -i_max): every state is in a cell (closed cells)")
    assert all(d[f"positivity[{c}]"] == "V_c - q |z/R|^2 - (E zbar)^T W (E zbar) > 0" for c in CELLS)
    assert all(d[f"symmetric[P{c}]"] == "P_c = P_c^T" for c in range(9))
    assert all(d[f"multipliers[W{c}]"] == "symmetric, entries >= 0" for c in range(1, 9))
    assert d["transitions listed"] == "every pair (c, c') has a decrease LMI or an infeasibility proof"
    lab = "Omega1/unsat->Omega1/sat+"
    assert d[f"multipliers[{lab}]"] == "U symmetric with entries >= 0, mu >= 0"
    assert d[f"decrease[{lab}]"].startswith("-(D + rho I) > 0 with rho = ") and \
        d[f"decrease[{lab}]"].endswith(" absorbing the enclosure")
    inf = next(n for n in d if n.startswith("infeasible["))
    a, b = inf[len("infeasible["):-1].split("->")
    assert d[inf].startswith(f"no state of the box in {a} maps into {b}: Farkas bound -") and d[inf].endswith(" < 0")


def test_the_level_q_enters_every_cells_positivity(genuine):
    # P on Omega1/sat+ lowered by 13/10000 diag(I, 0): its own room for q (about 0.00138 in zhat) drops below q
    # (0.000563), while the origin cell, checked first, still passes
    P4 = [[F(x) - (F(13, 10000) if i == j and i < 3 else 0) for j, x in enumerate(r)]
          for i, r in enumerate(genuine["variables"]["P4"])]
    res = _fails(edited_at(genuine, ("variables", "P4"), [[str(x) for x in r] for r in P4]), "positivity[Omega1/sat+]")
    assert res.message.endswith(", M = P_c - Ehat_c^T W_c Ehat_c - q diag(I, 0)")


def test_box_multipliers_enter_with_their_signs(genuine):
    # mu_m (1 - zhat_m^2) >= 0 is added as D[m][m] -= mu_m, D[n][n] += mu_m: huge mu makes -D's constant entry
    # negative, so the decrease must fail (with the signs swapped it would pass)
    tr = genuine["sampled"]["transitions"]
    k = next(k for k, t in enumerate(tr) if t["kind"] == "lmi" and (t["from"], t["to"]) == (3, 4))
    _fails(edited_at(genuine, ("sampled", "transitions", k, "mu"), ["1000000"] * 3), "decrease[Omega1/unsat->Omega1/sat+]")


def _mat(a, b):
    return [[sum((x * y for x, y in zip(r, c)), F(0)) for c in zip(*b)] for r in a]


def _T(a):
    return [list(c) for c in zip(*a)]


def _abs_m(a):
    return [[abs(x) for x in r] for r in a]


def _plus(*ms):
    return [[sum(m[i][j] for m in ms) for j in range(len(ms[0][0]))] for i in range(len(ms[0]))]


def test_exp_neg_reduces_the_argument_no_more_than_needed():
    # x <= 1/2: no squaring, the series there as it is (k = 0); x in (1/2, 1]: exactly one halving and squaring
    s, r = D._series(F(1, 3), 0)
    assert D._exp_neg(F(1, 3), F(1, 3)) == (s - r, s + r)
    s, r = D._series(F(3, 8), 0)
    assert D._exp_neg(F(3, 4), F(3, 4)) == (D._round((s - r) ** 2, False), D._round((s + r) ** 2, True))


@pytest.mark.parametrize("radius", [None, "1/10"])
def test_the_robustness_term_rho_by_the_documented_bound(genuine, radius):
    """rho = max row sum of B >= ||D(Phi) - D(Phitilde)||, B written here from docs/certificate-format.md: for the
    origin pair |A|^T|P|Ar + Ar^T|P||A| + Ar^T|P|Ar; for a cell pair the same with the whole map plus the S-procedure
    rows' terms t1 + t1^T + t2 + t2^T + G2r^T |U22| G2r (t1 = |G1|^T |U12| G2r, t2 = |G2|^T |U22| G2r)."""
    if radius is not None:  # stated radii large enough that every term of B shows in rho's 4 digits
        genuine = copy.deepcopy(genuine)
        for c in (0, 3):
            genuine["sampled"]["cells"][c]["radius"] = radius
    s = genuine["sampled"]
    names, cells, _ = D.sampled_map(genuine["gainset"], s["options"])
    n = len(names)
    N = n + 1
    S = [F(x) for x in s["half_widths"]] + [F(1)]
    Ph = [[[F(c["Phibar"][i][j]) * S[j] / S[i] for j in range(N)] for i in range(N)] for c in s["cells"]]
    rh = [[[F(c["radius"]) * S[j] / S[i] for j in range(N)] for i in range(N)] for c in s["cells"]]
    Eh = [[[row[j] * S[j] for j in range(N)] for row in cell.rows] for cell in cells]
    P = [[[F(x) for x in r] for r in genuine["variables"][f"P{c}"]] for c in range(9)]
    d = {c.name: c.detail for c in _check(genuine).checks}

    def shown(label):  # "rho = X absorbing ..." when the decrease holds, "..., rho = X" at the end when it fails
        return d[f"decrease[{label}]"].split("rho = ")[1].split(" ")[0]

    A = [r[:n] for r in Ph[0][:n]]
    Ar = [r[:n] for r in rh[0][:n]]
    aP = _abs_m([r[:n] for r in P[0][:n]])
    B = _plus(_mat(_mat(_T(_abs_m(A)), aP), Ar), _mat(_mat(_T(Ar), aP), _abs_m(A)), _mat(_mat(_T(Ar), aP), Ar))
    assert shown("Omega0/unsat->Omega0/unsat") == D._dec(max(sum(r) for r in B))
    t = next(t for t in s["transitions"] if (t["from"], t["to"]) == (3, 4))
    i, j = 3, 4
    U = [[F(x) for x in r] for r in t["U"]]
    k1 = len(Eh[i])
    G2 = _mat(Eh[j], Ph[i])
    G2r = _mat(_abs_m(Eh[j]), rh[i])
    aU = _abs_m(U)
    U12 = [r[k1:] for r in aU[:k1]]
    U22 = [r[k1:] for r in aU[k1:]]
    aPj, aPh = _abs_m(P[j]), _abs_m(Ph[i])
    t1 = _mat(_mat(_T(_abs_m(Eh[i])), U12), G2r)
    t2 = _mat(_mat(_T(_abs_m(G2)), U22), G2r)
    B = _plus(_mat(_mat(_T(aPh), aPj), rh[i]), _mat(_mat(_T(rh[i]), aPj), aPh), _mat(_mat(_T(rh[i]), aPj), rh[i]),
              t1, _T(t1), t2, _T(t2), _mat(_mat(_T(G2r), U22), G2r))
    assert shown("Omega1/unsat->Omega1/sat+") == D._dec(max(sum(r) for r in B))


def test_the_farkas_bound_by_the_documented_formula(genuine):
    """bound = w_n + sum_k |w_k| + sum_l (nu^T |Ehat_c'| rhat)_l with w = lambda^T [Ehat_c; box] + nu^T Ehat_c' Phihat_c
    and the box rows [-e_m, 1], [e_m, 1] (1 -+ zhat_m >= 0), written here; lambda given a weight on a box row so that
    the rows enter the number shown."""
    s = genuine["sampled"]
    names, cells, _ = D.sampled_map(genuine["gainset"], s["options"])
    n = len(names)
    N = n + 1
    S = [F(x) for x in s["half_widths"]] + [F(1)]
    k = next(k for k, t in enumerate(s["transitions"]) if t["kind"] == "infeasible")
    t = s["transitions"][k]
    i, j = t["from"], t["to"]
    Ph = [[F(s["cells"][i]["Phibar"][a][b]) * S[b] / S[a] for b in range(N)] for a in range(N)]
    rh = [[F(s["cells"][i]["radius"]) * S[b] / S[a] for b in range(N)] for a in range(N)]
    Ehi = [[row[b] * S[b] for b in range(N)] for row in cells[i].rows]
    Ehj = [[row[b] * S[b] for b in range(N)] for row in cells[j].rows]
    box = [[(-1 if c == m else 0) for c in range(n)] + [1] for m in range(n)] + \
        [[(1 if c == m else 0) for c in range(n)] + [1] for m in range(n)]
    G1, G2, G2r = Ehi + box, _mat(Ehj, Ph), _mat(_abs_m(Ehj), rh)
    lam = [F(x) for x in t["lambda"]]
    lam[len(Ehi)] += F(1, 100)  # 1 - zhat_0 >= 0 weighted 1/100
    nu = [F(x) for x in t["nu"]]
    w = [sum(lam[a] * G1[a][c] for a in range(len(G1))) + sum(nu[a] * G2[a][c] for a in range(len(G2))) for c in range(N)]
    unc = sum(sum(nu[a] * G2r[a][c] for a in range(len(G2))) for c in range(N))
    bound = w[n] + sum(abs(x) for x in w[:n]) + unc
    res = _check(edited_at(genuine, ("sampled", "transitions", k, "lambda"), [str(x) for x in lam]))
    label = f"{CELLS[i]}->{CELLS[j]}"
    detail = next(c.detail for c in res.checks if c.name == f"infeasible[{label}]")
    assert f"Farkas bound {D._dec(bound)} " in detail


def test_the_map_refuses_non_positive_plant_parameters(genuine):
    g = genuine["gainset"]
    for path, value in (("psi_f", 0), ("n_p", 0), ("J", 0), ("B", -1), ("inertia_error", -1)):
        bad = copy.deepcopy(g)
        bad["plant"][path] = value
        with pytest.raises(CertificateFormatError) as exc:
            D.sampled_map(bad, genuine["sampled"]["options"])
        assert str(exc.value) == "certificate: gainset plant parameters must be positive", path
