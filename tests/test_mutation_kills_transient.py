"""Kill tests for the exact transient propagation of "Prescribed performance (DSP rate)" (issue 20,
ppmc_verify/checker/transient.py).

Independent references: the integer affine forms of ``_Grid`` against exact rational evaluation at random and vertex
points of their symbols (every result must contain the exact value; the hand-computed cases fix the rounding
direction unit for unit), e^{-x k} against mpmath at 60 digits, the reduction basis against exact rational
inversion, the handover test at its exact boundary (sqrt(A) + sqrt(Q) = 1), and the propagation of the hand-built
gain set of test_mutation_kills_period (no friction, i_max = 5) against a point trajectory whose law is written here
from (24)-(25) (u = u0 - min(s1, 0)/b + min(s2, 0)/b, clipped), with sigma_i(0) = 177 and -79 by hand.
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

from test_mutation_kills_period import GS, OPTS, pm

AX = T.direction_basis([F(0), F(0), F(0), F(1)], 3)  # the axes of (x1, x2, d_hat, a)


def value(f: list[int], eta: list[F]) -> F:
    """A form's value (grid units) at the symbol values eta[1:] (eta[0] is the constant's 1)."""
    return f[0] + sum((c * e for c, e in zip(f[1:], eta[1:])), F(0))


def etas(n: int, rng: random.Random, count: int = 40) -> list[list[F]]:
    pts = [[F(1)] + [F(rng.choice((-1, 1))) for _ in range(n)] for _ in range(count // 2)]
    pts += [[F(1)] + [F(rng.randint(-1000, 1000), 1000) for _ in range(n)] for _ in range(count // 2)]
    return pts


# ---------------------------------------------------------------- _Grid
def test_grid_rounding_by_hand():
    g = T._Grid(4, 0)
    assert (g.one, g.S) == (16, 0)
    assert g.q(F(1, 3)) == 5 and g.q(F(1, 3), up=True) == 6  # 16/3 = 5.33
    assert g.q(F(-1, 3)) == -6 and g.q(F(-1, 3), up=True) == -5
    assert g.q(F(1, 2)) == g.q(F(1, 2), up=True) == 8  # on the grid: no rounding either way
    assert g.coef(F(1, 2)) == (8, 0)
    assert g.coef(Iv(F(1, 3), F(1, 2))) == (6, 2)  # [5, 8] units: mid (5 + 8) // 2 = 6, radius max(8 - 6, 6 - 5)
    m, r = g.coef(Iv(F(-1, 3), F(1, 3)))  # [-6, 6]
    assert (m, r) == (0, 6)
    for lo, hi in ((F(1, 7), F(3, 5)), (F(-9, 7), F(-1, 9)), (F(5, 3), F(5, 3))):
        m, r = g.coef(Iv(lo, hi))
        assert F(m - r, 16) <= lo and hi <= F(m + r, 16) and 2 * r <= g.q(hi, up=True) - g.q(lo) + 1


def test_grid_coef_radius_is_the_larger_half():
    g = T._Grid(4, 0)
    # [5, 8]: (5 + 8) // 2 = 6, the radius must cover 8 - 6 = 2 (not 6 - 5 = 1)
    assert g.coef(Iv(F(5, 16), F(8, 16))) == (6, 2)
    # [-8, -5]: (-13) // 2 = -7, the radius must cover -7 - (-8) = 1 and -5 - (-7) = 2
    assert g.coef(Iv(F(-8, 16), F(-5, 16))) == (-7, 2)


def test_fresh_and_pad():
    g = T._Grid(8, 2)
    f = g.fresh(7)
    assert f == [0, 0, 0, 7] and g.S == 3
    assert g.pad([1, 2]) == [1, 2, 0, 0]
    assert T._Grid.mag([3, -4, 0, 5]) == 12


def test_lin_by_hand():
    g = T._Grid(2, 1)  # unit 1/4; one symbol so far
    # (3/4) * (1 + 1/4 eta1) = 3/4 + 3/16 eta1: the constant 12/16 -> 3 units exactly, 3/16 eta1 floors to 0 and
    # is off the grid: one fresh symbol of one unit
    out = g.lin([((3, 0), [4, 1])])
    assert out == [3, 0, 1] and g.S == 2
    # an exact product: no fresh symbol
    g = T._Grid(2, 1)
    assert g.lin([((4, 0), [4, -8])]) == [4, -8] and g.S == 1
    # an interval coefficient [2, 6] units ([1/2, 3/2]) times f = 1 + eta1 (units 4, 4): mid 4, radius 2 * |f| = 16
    # units^2 = 4 units
    g = T._Grid(2, 1)
    assert g.lin([((4, 2), [4, 4])]) == [4, 4, 4] and g.S == 2
    # negative values are floored (toward -inf), the rounding still covered by the fresh symbol
    g = T._Grid(2, 0)
    assert g.lin([((-3, 0), [1])]) == [-1, 1]  # -3/16 -> floor -1 unit (-1/4), error 1/16 <= 1 unit
    # the radius's rounding is upward: radius 1 unit (1/4) times |f| = 4 units (1) is 1 unit; times |f| = 1 unit
    # (1/4) it is 1/16, rounded up to 1 unit (not down to 0)
    g = T._Grid(2, 0)
    assert g.lin([((0, 1), [4])]) == [0, 1]
    g = T._Grid(2, 0)
    assert g.lin([((0, 1), [1])]) == [0, 1]


@pytest.mark.parametrize("B", [3, 8, 30])
def test_lin_encloses_the_exact_value(B):
    rng = random.Random(B)
    for _ in range(30):
        S = rng.randint(0, 5)
        g = T._Grid(B, S)
        terms, ivs = [], []
        for _ in range(rng.randint(1, 4)):
            lo = F(rng.randint(-5000, 5000), rng.randint(1, 300))
            iv = Iv(lo, lo + F(rng.randint(0, 40), rng.randint(1, 50)) * rng.randint(0, 1))
            f = [rng.randint(-10 ** 6, 10 ** 6) for _ in range(rng.randint(1, S + 1))]
            terms.append((g.coef(iv), f))
            ivs.append((iv, f))
        out = g.lin(terms)
        assert len(out) <= g.S + 1
        shared, fresh = out[:S + 1], sum(abs(x) for x in out[S + 1:])
        for eta in etas(S, rng):
            for pick in (0, 1, F(1, 2)):
                exact = sum(((iv.lo + pick * (iv.hi - iv.lo)) * value(f, eta) for iv, f in ivs), F(0))
                assert abs(exact - value(shared + [0] * (S + 1 - len(shared)), eta)) <= fresh


# ---------------------------------------------------------------- _Grid.pwl
def test_min0_and_clip_by_hand():
    assert T._min0(-3) == -3 and T._min0(2) == 0 and T._min0(0) == 0
    assert T._min0(-3, piece=True) == (1, 0) and T._min0(0, piece=True) == (0, 0) and T._min0(5, piece=True) == (0, 0)
    c = T._clip(5)
    assert [c(v) for v in (-9, -5, 0, 3, 5, 9)] == [-5, -5, 0, 3, 5, 5]
    assert c(9, piece=True) == (0, 5) and c(5, piece=True) == (0, 5) and c(-5, piece=True) == (0, -5)
    assert c(-9, piece=True) == (0, -5) and c(4, piece=True) == (1, 0) and c(-4, piece=True) == (1, 0)


def test_pwl_by_hand():
    B = 4
    g = T._Grid(B, 1)
    # min(4 eta, 0) (units) on [-4, 4]: chord slope 1/2, range of phi - y/2 on {-4, 4, 0}: [-2, 0] -> -1 +- 1
    out = g.pwl([0, 4], [0], T._min0)
    assert out == [-1, 2, 1] and g.S == 2
    # one piece: y in [-7, -1] is all negative, min(y, 0) = y exactly, no symbol
    g = T._Grid(B, 1)
    assert g.pwl([-4, 3], [0], T._min0) == [-4, 3] and g.S == 1
    g = T._Grid(B, 1)
    assert g.pwl([4, 3], [0], T._min0) == [0, 0] and g.S == 1  # y in [1, 7]: min = 0
    # a set that touches the kink from one side is one piece (the kink is not strictly inside)
    g = T._Grid(B, 1)
    assert g.pwl([-3, 3], [0], T._min0) == [-3, 3] and g.S == 1
    # the clip above its upper kink: the constant i_max
    g = T._Grid(B, 1)
    assert g.pwl([9, 2], [-5, 5], T._clip(5)) == [5, 0] and g.S == 1


@pytest.mark.parametrize("which", ["min0", "clip"])
def test_pwl_encloses_phi(which):
    rng = random.Random(hash(which) % 1000)
    B = 6
    for _ in range(40):
        S = rng.randint(1, 4)
        im = rng.randint(1, 200)
        phi, kinks = (T._min0, [0]) if which == "min0" else (T._clip(im), [-im, im])
        g = T._Grid(B, S)
        y = [rng.randint(-300, 300)] + [rng.randint(-150, 150) for _ in range(S)]
        out = g.pad(g.pwl(y, kinks, phi))
        shared, fresh = out[:S + 1], sum(abs(x) for x in out[S + 1:])
        for eta in etas(S, rng) + [[F(1)] + [F(0)] * S]:
            v = value(y, eta)
            assert abs(phi(v) - value(shared, eta)) <= fresh, (y, eta)


# ---------------------------------------------------------------- exponentials, basis, reduction
@pytest.mark.parametrize("x", [F(1, 50), F(1, 1000), F(3, 7), F(0)])
def test_exppow_brackets_the_exponential(x):
    mpmath.mp.dps = 60
    e = T._ExpPow(x, 80)
    assert e.iv() == (1, 1)
    for k in range(1, 60):
        e.step()
        lo, hi = e.iv()
        true = mpmath.exp(-mpmath.mpf(x.numerator) / x.denominator * k)
        assert mpmath.mpf(lo.numerator) / lo.denominator <= true <= mpmath.mpf(hi.numerator) / hi.denominator
        assert hi - lo <= F(k * 4 + 4, 2 ** 78)  # outward by about a unit per step, not more


def test_inverse_and_direction_basis():
    M = [[F(2), F(1), F(0)], [F(0), F(0), F(3)], [F(1), F(0), F(1)]]  # a zero pivot: rows must be swapped
    inv = T._inverse(M)
    assert [[sum(M[i][k] * inv[k][j] for k in range(3)) for j in range(3)] for i in range(3)] == \
        [[F(int(i == j)) for j in range(3)] for i in range(3)]
    with pytest.raises(CertificateFormatError, match="reduction_basis is singular"):
        T._inverse([[F(1), F(2)], [F(2), F(4)]])
    v = [F(3), F(-1, 2), F(1)]
    assert T.direction_basis(v, 2) == [[1, 0, 3], [0, 1, F(-1, 2)], [0, 0, 1]]
    assert T.direction_basis(v, 0) == [[3, 0, 0], [F(-1, 2), 1, 0], [1, 0, 1]]


def test_basis_y_encloses_the_exact_coordinates_and_boxes_contain_their_sum():
    rng = random.Random(4)
    one = 1 << T.VBITS
    for _ in range(20):
        m = 3
        Tm = [[F(rng.randint(-50, 50), rng.randint(1, 9)) for _ in range(m)] for _ in range(m)]
        for i in range(m):
            Tm[i][i] += 20
        b = T.Basis(Tm)
        Td = [[F(x, one) for x in row] for row in b.Td]
        assert all(abs(Td[i][j] - Tm[i][j]) < F(1, one) for i in range(m) for j in range(m))
        inv = T._inverse(Td)
        for _ in range(5):
            gvec = [rng.randint(-10 ** 16, 10 ** 16) for _ in range(m)]  # large: the enclosure term shows in y
            exact = [abs(sum(inv[i][k] * gvec[k] for k in range(m))) for i in range(m)]
            y = b.y(gvec)
            assert all(exact[i] <= y[i] <= exact[i] + 2 + sum(abs(x) for x in gvec) * 8 / one for i in range(m))
        r = [rng.randint(0, 10 ** 6) for _ in range(m)]
        gens = b.boxes(r)
        for _ in range(10):  # a point of T_d diag(r) box is in the zonotope of the boxes: residual <= the axis box
            s = [F(rng.randint(-100, 100), 100) for _ in range(m)]
            p = [sum(s[j] * r[j] * Td[i][j] for j in range(m)) for i in range(m)]
            kept = gens[:sum(1 for x in r if x)]
            axis = gens[len(kept):]
            near = [sum(sj * gj[i] for sj, gj in zip([s[j] for j in range(m) if r[j]], kept)) for i in range(m)]
            room = [sum(abs(a[i]) for a in axis) for i in range(m)]
            assert all(abs(p[i] - near[i]) <= room[i] for i in range(m))


def test_boxes_by_hand():
    b = T.Basis([[F(1), F(1, 3)], [F(0), F(1)]])
    one = 1 << T.VBITS
    assert b.Td == [[one, one // 3], [0, one]]
    # r = (2, 3): columns 2 e1 and 3 T_d[:, 1] = (3 floor(one/3)/one, 3): the first entry is off the grid
    gens = b.boxes([2, 3])
    assert gens[0] == [2, 0] and gens[1] == [(3 * (one // 3)) >> T.VBITS, 3] == [0, 3]
    assert gens[2:] == [[1, 0]]  # the axis box of the rounding: one unit in the first coordinate
    assert b.boxes([0, 0]) == []


def test_reduce_keeps_the_largest_and_boxes_the_rest():
    m, K = 2, 6
    b = T.Basis([[F(1), F(0)], [F(0), F(1)]])
    G = [[1, 0], [0, -9], [5, 5], [2, -1], [0, 1], [7, 0], [-3, 0]]
    out = T._reduce(G, K, m, b, [1, 1])
    # sizes |g|_1: 1, 9, 10, 3, 1, 7, 3; keep K - 2m = 2 largest (10, 9) in their order, box the 5 others
    assert out[:2] == [[0, -9], [5, 5]]
    assert out[2:] == [[1 + 2 + 7 + 3, 0], [0, 1 + 1]]
    # weights decide: with the second coordinate weighted 100, [0, 1] (size 100) weighs more than [7, 0] (7); one
    # is kept, [0, -9] (900)
    out = T._reduce(G, 5, m, b, [1, 100])
    assert out[:1] == [[0, -9]]
    assert out[1:] == [[1 + 5 + 2 + 7 + 3, 0], [0, 5 + 1 + 1]]
    # ties broken by index: the earlier generators are boxed first, the last one kept
    assert T._reduce([[1, 0], [0, 1], [0, -1]], 5, m, b, [1, 1]) == [[0, -1], [1, 0], [0, 1]]


# ---------------------------------------------------------------- hull, handover, parameters
def test_hull_by_hand():
    rec = {"c": [8, -4], "G": [[1, 2], [-3, 0]]}
    assert T.hull(rec, 2) == [(F(4, 4), F(12, 4)), (F(-6, 4), F(-2, 4))]
    assert T.hull({"c": [5], "G": []}, 0) == [(5, 5)]


def test_handover_at_its_exact_boundary():
    P, R = [[F(1)]], [F(1)]
    ok, A, Q = T.in_ellipsoid([2], [[2]], 2, P, R)  # chat = 1/2, ghat = 1/2: sqrt(A) + sqrt(Q) = 1 exactly
    assert (ok, A, Q) == (True, F(1, 4), F(1, 4))
    assert not T.in_ellipsoid([8], [[9]], 4, P, R)[0]  # ghat = 9/16: just outside
    ok, A, Q = T.in_ellipsoid([4], [], 2, P, R)  # the centre on the boundary, no generator
    assert (ok, A, Q) == (True, 1, 0)
    assert not T.in_ellipsoid([5], [], 2, P, R)[0]  # A = 25/16 > 1
    assert not T.in_ellipsoid([0], [[5]], 2, P, R)[0]  # Q = 25/16 > 1 with A = 0
    # R scales, P couples: chat = (1/2, 0) with R = (2, 1), P = [[4, 1], [1, 1]] -> A = 1; a generator (0, 1/2):
    # Ghat^T P Ghat = 1/4, so sqrt(A) + sqrt(Q) > 1
    P2, R2 = [[F(4), F(1)], [F(1), F(1)]], [F(2), F(1)]
    assert T.in_ellipsoid([4, 0], [[0, 2]], 2, P2, R2) == (False, 1, F(1, 4))
    assert T.in_ellipsoid([4, 0], [], 2, P2, R2) == (True, 1, 0)
    assert T.in_ellipsoid([0, 2], [], 2, P2, R2) == (True, F(1, 4), 0)  # chat = (0, 1/2): the (1, 1) entry of P
    assert T.in_ellipsoid([2, 2], [], 2, P2, R2) == (True, F(1, 4) + 2 * F(1, 8) + F(1, 4), 0)  # (1/4, 1/2): coupled
    # two generators: Q is the sum of |entries| of Ghat^T P Ghat, off-diagonal included
    ok, A, Q = T.in_ellipsoid([0, 0], [[1, 0], [0, 1]], 2, [[F(1), F(-1, 2)], [F(-1, 2), F(1)]], [F(1), F(1)])
    assert Q == F(1, 16) + F(1, 16) + 2 * F(1, 32) and A == 0 and ok


def _params(**kw):
    raw = {"method": "zonotope", "horizon_steps": 10, "rounding_bits": 40, "order_limit": 12,
           "reduction_basis": [["1", "0"], ["0", "1"]]}
    raw.update(kw)
    return {k: v for k, v in raw.items() if v is not None}


def test_parse_params_accepts_the_edges():
    assert T.parse_params(_params(), 2) == (10, 40, 12, [[1, 0], [0, 1]])
    assert T.parse_params(_params(t_N="0.1", notes="x"), 2)[0] == 10
    for key, (lo, hi) in (("horizon_steps", (1, T.MAX_STEPS)), ("rounding_bits", T.BITS_RANGE),
                          ("order_limit", T.ORDER_RANGE)):
        for v in (lo, hi):
            assert T.parse_params(_params(**{key: v}), 2)[("horizon_steps", "rounding_bits", "order_limit").index(key)] == v
    assert T.parse_params(_params(reduction_basis=[["1000000", "0"], ["0", "-1000000"]]), 2)[3][1][1] == -10 ** 6


@pytest.mark.parametrize("key,bad", [("horizon_steps", 0), ("horizon_steps", T.MAX_STEPS + 1), ("horizon_steps", True),
                                     ("horizon_steps", 2.0), ("rounding_bits", 23), ("rounding_bits", 257),
                                     ("order_limit", 3), ("order_limit", 401), ("order_limit", "12")])
def test_parse_params_refuses_out_of_range_integers(key, bad):
    lo, hi = {"horizon_steps": (1, T.MAX_STEPS), "rounding_bits": T.BITS_RANGE, "order_limit": T.ORDER_RANGE}[key]
    with pytest.raises(CertificateFormatError) as exc:
        T.parse_params(_params(**{key: bad}), 2)
    assert str(exc.value) == f"certificate: sampled.transient.{key} = {bad!r}: must be an integer in [{lo}, {hi}]"


def test_parse_params_refuses_the_shape():
    head = ("certificate: sampled.transient must be an object with method, horizon_steps, rounding_bits, order_limit, "
            "reduction_basis (t_N, notes informative)")
    for raw in ([], _params(order_limit=None), {**_params(), "extra": 1}):
        with pytest.raises(CertificateFormatError) as exc:
            T.parse_params(raw, 2)
        assert str(exc.value) == head
    with pytest.raises(CertificateFormatError) as exc:
        T.parse_params(_params(method="box"), 2)
    assert str(exc.value) == "certificate: sampled.transient.method must be 'zonotope'"
    for basis in ([["1", "0"]], [["1"], ["0", "1"]], "I", [["1", "0"], ("0", "1")]):
        with pytest.raises(CertificateFormatError) as exc:
            T.parse_params(_params(reduction_basis=basis), 2)
        assert str(exc.value) == "certificate: sampled.transient.reduction_basis must be 2 x 2"
    with pytest.raises(CertificateFormatError) as exc:
        T.parse_params(_params(reduction_basis=[["1000001", "0"], ["0", "1"]]), 2)
    assert str(exc.value) == "certificate: sampled.transient.reduction_basis: entries at most 1e6 in size"


# ---------------------------------------------------------------- the propagation on the hand-built gain set
def mp(x: F) -> mpmath.mpf:
    return mpmath.mpf(x.numerator) / x.denominator


def sigma_exact(gs: dict, side: str, t: F, c: F | None = None) -> mpmath.mpf:
    """sigma_i(t) = l1 l2 p_inf + c e^{-a t} - eps(t), c = p0 (l1 l2 - (l1 + l2) a + a^2),
    eps(t) = (delta0 - delta1/L) e^{-L t} + delta1/L (11)."""
    k = gs["controller"]
    l1, l2, L = F(k["l1"]), F(k["l2"]), F(k["L"])
    d0, d1 = F(gs["disturbance"]["delta0"]), F(gs["disturbance"]["delta1"])
    p = gs["performance"][side]
    p0, pinf, a = F(p["p0"]), F(p["p_inf"]), F(p["a"])
    if c is None:
        c = p0 * (l1 * l2 - (l1 + l2) * a + a * a)
    eps = mp(d0 - d1 / L) * mpmath.exp(-mp(L * t)) + mp(d1 / L)
    return mp(l1 * l2 * pinf) + mp(c) * mpmath.exp(-mp(a * t)) - eps


def law(gs: dict, x: dict[str, F], t: F, im: F = F(5)) -> tuple[F, F, F, F]:
    """(s1, s2, u_cmd, u_sat) of (24)-(25) at the point x by hand (beta = 0, b = 10: the gain set GS)."""
    k = gs["controller"]
    k1, k2, l1, l2 = (F(k[n]) for n in ("k1", "k2", "l1", "l2"))
    mpmath.mp.dps = 60
    sig = [F(mpmath.nstr(sigma_exact(gs, side, t), 50, strip_zeros=False)) for side in ("p1", "p2")]
    lin = (l1 * l2 - k1) * x["x1"] + (l1 + l2 - k2) * x["x2"]
    s1, s2 = lin + sig[0], -lin + sig[1]
    b = F(10)
    u0 = (-k1 * x["x1"] - k2 * x["x2"] + x["alpha"] - x["d_hat"]) / b
    u = u0 - min(s1, F(0)) / b + min(s2, F(0)) / b
    return s1, s2, u, max(-im, min(im, u))


def test_sigma_at_zero_by_hand():
    tm = pm()
    first = next(T.propagate(tm, 5, 40, 12, [F(1)] * 4, AX))
    assert first["sigma_sum_lo"] == 177 + (-79)  # 12 + 168 - 3 and 24 - 100 - 3
    assert first["k"] == 0 and first["t"] == 0 and first["G"] == [] and first["c"] == [5 << 39, -(1 << 40), 0, 0]
    assert first["cells"] == ["C1 inactive", "C2 active", "saturation reached"]


@pytest.mark.parametrize("i_max", [5, 4096])
def test_the_propagated_sets_contain_a_point_trajectory_of_the_hand_law(i_max):
    """Random loads in the bounds, the law by hand, the period's interval forms evaluated at the point: the whole
    enclosure of the next state is inside the hull of the checker's next set, for 15 steps (i_max = 5: saturated
    throughout; 4096: unsaturated, C2 active, so the law's every term counts)."""
    gs = copy.deepcopy(GS)
    gs["plant"]["i_max"] = i_max
    tm = pm(gs)
    B = 48
    recs = list(T.propagate(tm, 15, B, 12, [F(1)] * 4, AX))
    assert len(recs) == 16 and "stop" not in recs[-1]
    rng = random.Random(9)
    for trial in range(4):
        x = dict(zip(tm.states, tm.x0))
        for k in range(15):
            t = k * tm.h
            w = {n: tm.bounds[n] * F(rng.choice((-1, 1)) if trial < 2 else rng.randint(-100, 100), 1 if trial < 2 else 100)
                 for n in tm.inputs}
            _, _, u, us = law(gs, {**x, **w}, t, F(i_max))
            point = {**x, **w, "u_cmd": u, "u_sat": us, "one": F(1)}
            nxt = [_at(row, tm.V, point) for row in tm.succ]
            hull = T.hull(recs[k + 1], B)
            for s, iv, (lo, hi) in zip(tm.states, nxt, hull):
                assert lo - F(1, 2 ** 100) <= iv.lo and iv.hi <= hi + F(1, 2 ** 100), (trial, k, s)
            x = {s: (iv.lo + iv.hi) / 2 for s, iv in zip(tm.states, nxt)}


def test_the_propagation_stops_where_the_envelope_may_be_reached():
    tm = pm()
    recs = list(T.propagate(tm, 40, 40, 12, [F(1)] * 4, AX))
    last = recs[-1]
    assert last["k"] == 15 and recs[-2]["env_margin"] > 0 and last["env_margin"] <= 0
    assert last["stop"] == (f"the error may reach the envelope on [{T.fmt(last['t'])}, {T.fmt(last['t'] + tm.h)}] s "
                            f"(room {T.fmt(last['env_margin'], 4)} rad)")
    assert all("stop" not in r for r in recs[:-1]) and all(r["env_margin"] > 0 for r in recs[:-1])
    # the room is p_i(t_{k+1}) minus the largest side of e: at k = 0, e on [0, h] stays near x1(0) = 5/2 < p2(h)
    p2h = 4 * mpmath.exp(-5 * 0.01) + 0.2
    assert 0 < float(recs[0]["env_margin"]) < float(p2h) - 2.5 + 0.05
    full = list(T.propagate(tm, 10, 40, 12, [F(1)] * 4, AX))
    assert [r["k"] for r in full] == list(range(11)) and "env_margin" not in full[-1] and "stop" not in full[-1]


def test_sigma_sum_not_positive_stops_at_step_zero():
    gs = copy.deepcopy(GS)
    gs["disturbance"] = {"delta0": 200, "delta1": 7}  # eps(0) = 200: sigma1 + sigma2 = 36 + 68 - 400 < 0
    tm = pm(gs)
    recs = list(T.propagate(tm, 5, 40, 12, [F(1)] * 4, AX))
    assert len(recs) == 1 and recs[0]["sigma_sum_lo"] == 36 + 68 - 400
    assert recs[0]["stop"] == "sigma1 + sigma2 >= -296 is not > 0 (the QP (21) may be infeasible)"


def test_i_max_off_the_grid_is_refused():
    gs = copy.deepcopy(GS)
    gs["plant"]["i_max"] = "1/3"
    with pytest.raises(CertificateFormatError, match="i_max on the rounding grid"):
        next(T.propagate(pm(gs), 3, 40, 12, [F(1)] * 4, AX))


def test_check_transient_records_by_hand():
    tm = pm()
    P = [[F(int(i == j), 10 ** 6) for j in range(4)] for i in range(4)]
    raw = {"method": "zonotope", "horizon_steps": 10, "rounding_bits": 40, "order_limit": 12,
           "reduction_basis": [[str(int(i == j)) for j in range(4)] for i in range(4)]}
    rec = Recorder()
    out = T.check_transient(rec, copy.deepcopy(GS), dict(OPTS), P, [F(1)] * 4, F(1, 5), raw)
    names = [c.name for c in rec.checks]
    assert names == ["transient: horizon", "transient: law modelled", "transient: envelope",
                     "transient: handover Z_N in E"]
    assert [c.passed for c in rec.checks] == [False, True, True, True]
    assert rec.checks[0].detail == "t_N = N h = 0.1 s >= T0 = 0.2 s (E's proof starts at T0)"
    recs = list(T.propagate(tm, 10, 40, 12, [F(1)] * 4, AX))  # the basis of the raw block: the axes
    steps = recs[:-1]
    assert out["t_N"] == F(1, 10) and out["generators"] == len(recs[-1]["G"])
    assert out["saturated_steps"] == sum(r["cells"][2] != "unsaturated" for r in steps) == 10
    assert out["straddled_constraints"] == sum(sum("straddled" in c for c in r["cells"][:2]) for r in steps)
    assert out["worst_room"] == min(r["env_margin"] for r in steps)
    assert rec.checks[2].detail == ("-p1(t) < e(t) < p2(t) on [0, 0.1] s at and between the samples, for every load "
                                    f"in W: worst room {float(out['worst_room']):.6g} rad")
    ok, A, Q = T.in_ellipsoid(recs[-1]["c"], recs[-1]["G"], 40, P, [F(1)] * 4)
    assert ok and out["A"] == A and out["Q"] == Q
    # the horizon holds at T0 = t_N exactly; the handover fails with a P too large
    rec = Recorder()
    T.check_transient(rec, copy.deepcopy(GS), dict(OPTS), [[F(10 ** 6) * int(i == j) for j in range(4)]
                                                            for i in range(4)], [F(1)] * 4, F(1, 10), raw)
    assert [c.passed for c in rec.checks] == [True, True, True, False]
    # a run stopped by the envelope
    rec = Recorder()
    out = T.check_transient(rec, copy.deepcopy(GS), dict(OPTS), P, [F(1)] * 4, F(1, 5), {**raw, "horizon_steps": 40})
    assert [c.name for c in rec.checks][-1] == "transient: propagation" and not rec.checks[-1].passed
    assert rec.checks[-1].detail.startswith("stopped at step 15 (t = 0.15 s): the error may reach the envelope on ")
    assert out == {"stopped_at": 0.15}
    # the current bound in the QP: not modelled, nothing propagated
    rec = Recorder()
    assert T.check_transient(rec, copy.deepcopy(GS), {**OPTS, "current_bound_in_qp": True}, P, [F(1)] * 4, F(1, 10),
                             raw) == {}
    assert [(c.name, c.passed) for c in rec.checks] == [("transient: horizon", True), ("transient: law modelled", False)]
    assert rec.checks[1].detail == ("the law (24) without the current bound in the QP (the option current_bound_in_qp "
                                    "changes the QP; not modelled by the transient check)")
    assert rec.checks[0].detail == "t_N = N h = 0.1 s >= T0 = 0.1 s (E's proof starts at T0)"
    with pytest.raises(CertificateFormatError) as exc:
        T.check_transient(Recorder(), copy.deepcopy(GS), dict(OPTS), P, [F(1)] * 4, F(1, 5), {**raw, "order_limit": 8})
    assert str(exc.value) == ("certificate: sampled.transient.order_limit must be > 8 (twice the state dimension: the "
                              "boxes of a reduction)")
    T.check_transient(Recorder(), copy.deepcopy(GS), dict(OPTS), P, [F(1)] * 4, F(1, 5), {**raw, "order_limit": 9})


def test_default_reduction_basis_is_the_axes():
    tm = pm()
    a = list(T.propagate(tm, 12, 40, 10, [F(1)] * 4))  # no basis given
    b = list(T.propagate(tm, 12, 40, 10, [F(1)] * 4, AX))
    assert [r["G"] for r in a] == [r["G"] for r in b] and [r["c"] for r in a] == [r["c"] for r in b]


def _at(form, V, point):
    """An interval form over V (PeriodMap.V) evaluated at a point, in interval arithmetic."""
    acc = Iv(0)
    for cf, v in zip(form, V):
        acc = acc + cf * point[v]
    return acc


def test_the_first_set_contains_the_extreme_points_of_the_first_period():
    """Saturated at u = -5 for every load (u <= -32.7 by hand), the first period is affine in the inputs w: for each
    state and direction, w at the vertex of the input box that pushes that state furthest gives a point of the true
    reachable set, and its whole interval enclosure must be inside the hull of the checker's set at t_1."""
    tm = pm()
    B = 48
    recs = list(T.propagate(tm, 1, B, 12, [F(1)] * 4, AX))
    hull = T.hull(recs[1], B)
    x = dict(zip(tm.states, tm.x0))
    for i, s in enumerate(tm.states):
        row = tm.succ[i]
        for sign in (1, -1):
            w = {}
            for n in tm.inputs:
                c = row[tm.V.index(n)]
                w[n] = tm.bounds[n] * (sign if (c.lo + c.hi) >= 0 else -sign)
            _, _, u, us = law(GS, {**x, **w}, F(0))
            assert us == -5
            iv = _at(row, tm.V, {**x, **w, "u_cmd": u, "u_sat": us, "one": F(1)})
            lo, hi = hull[i]
            assert lo <= iv.lo and iv.hi <= hi, (s, sign, float(iv.lo - lo), float(hi - iv.hi))


@pytest.mark.parametrize("omega0", [-1, 50])
def test_the_first_envelope_room_against_its_exact_value(omega0):
    """At k = 0 the set is the point x(0) with the loads in their box: the room p_i(h) - max side of e over [0, h] is
    computed here from the vertex forms by interval arithmetic and the exact exponential (mpmath); the checker's
    room is at most that (outward rounding) and no more than 1e-9 below it.  With omega(0) = 50 the error grows over
    the period, so the worst vertex is one with the intersample remainder |r| > 0."""
    gs = copy.deepcopy(GS)
    gs["initial"]["omega"] = omega0
    tm = pm(gs)
    rec = next(T.propagate(tm, 1, 48, 12, [F(1)] * 4, AX))
    x = dict(zip(tm.states, tm.x0))
    *_, us = law(gs, {**x, **{n: F(0) for n in tm.inputs}}, F(0))
    rooms = []
    mpmath.mp.dps = 60
    for form, r in tm.vertices:
        base = _at(form, tm.V, {**x, **{n: F(0) for n in tm.inputs}, "u_cmd": F(0), "u_sat": us, "one": F(1)})
        spread = sum(max(abs(form[tm.V.index(n)].lo), abs(form[tm.V.index(n)].hi)) * tm.bounds[n] for n in tm.inputs)
        hi_e, lo_e = base.hi + spread + r, base.lo - spread - r
        for sd, side in ((tm.sides[1], hi_e), (tm.sides[0], -lo_e)):
            p = sd["p0"] * mpmath.exp(-mpmath.mpf(sd["a"].numerator) / sd["a"].denominator / 100) + \
                mpmath.mpf(sd["p_inf"].numerator) / sd["p_inf"].denominator
            rooms.append(p - mpmath.mpf(side.numerator) / side.denominator)
    exact = min(rooms)
    got = mpmath.mpf(rec["env_margin"].numerator) / rec["env_margin"].denominator
    assert got <= exact and exact - got < 1e-9, (float(got), float(exact))


def test_the_cell_labels_follow_the_sets():
    """Whenever the interval hull of a set already decides the sign of s1 or s2 (s = +-(20 x1 + 14 x2) + sigma_i(t_k),
    sigma_i by mpmath), the checker's label (decided on the zonotope, finer than its hull) says the same."""
    tm = pm()
    B = 48
    mpmath.mp.dps = 40
    decided = 0
    for rec in T.propagate(tm, 12, B, 12, [F(1)] * 4, AX):
        if rec["k"] == 12:
            break
        (x1l, x1h), (x2l, x2h) = T.hull(rec, B)[:2]
        t = mpmath.mpf(rec["t"].numerator) / rec["t"].denominator
        eps = (mpmath.mpf(143) / 50) * mpmath.exp(-50 * t) + mpmath.mpf(7) / 50
        sig1 = 12 + 168 * mpmath.exp(-2 * t) - eps
        sig2 = 24 - 100 * mpmath.exp(-5 * t) - eps
        lin_lo = 20 * mpmath.mpf(x1l.numerator) / x1l.denominator + 14 * mpmath.mpf(x2l.numerator) / x2l.denominator
        lin_hi = 20 * mpmath.mpf(x1h.numerator) / x1h.denominator + 14 * mpmath.mpf(x2h.numerator) / x2h.denominator
        c1, c2 = rec["cells"][:2]
        if lin_lo + sig1 > 1e-9:
            assert c1 == "C1 inactive", rec["k"]
            decided += 1
        if -lin_lo + sig2 < -1e-9:
            assert c2 == "C2 active", rec["k"]
            decided += 1
        assert (lin_hi + sig1 < -1e-9) <= (c1 == "C1 active")
    assert decided >= 20


def test_the_sigma_sum_is_a_lower_bound_at_every_step():
    """sigma1 + sigma2 at t_k (the QP's feasibility, (11) and (25)) by mpmath: the record's value is a lower bound of
    it, and a tight one (1e-15), at every step -- it is decided on lower bounds of both sides."""
    tm = pm()
    mpmath.mp.dps = 50
    for rec in T.propagate(tm, 12, 48, 12, [F(1)] * 4, AX):
        if rec["k"] == 12:
            break
        t = mpmath.mpf(rec["t"].numerator) / rec["t"].denominator
        eps = (mpmath.mpf(143) / 50) * mpmath.exp(-50 * t) + mpmath.mpf(7) / 50
        exact = 12 + 168 * mpmath.exp(-2 * t) + 24 - 100 * mpmath.exp(-5 * t) - 2 * eps
        got = mpmath.mpf(rec["sigma_sum_lo"].numerator) / rec["sigma_sum_lo"].denominator
        assert got <= exact and exact - got < 1e-15, rec["k"]


@pytest.mark.parametrize("name", ["s", "j"])
def test_an_input_off_the_grid_enters_with_its_whole_bound(name):
    """The load's bound enters as a symbol of radius >= the bound (rounded up, never down).  The period map is made
    exact on the grid for the state a (a+ = a + w, coefficient 1: no other rounding in that row) and the input's
    bound set to 1/3, off every binary grid: after one period the set's a-interval must contain +-1/3, the exact
    image of the extreme inputs, and be no wider than one grid unit beyond it."""
    tm = pm()
    B = 40
    ia, iw = tm.states.index("a"), tm.V.index(name)
    row = [Iv(0)] * len(tm.V)
    row[tm.V.index("a")] = Iv(1)
    row[iw] = Iv(1)
    tm.succ = [row if i == ia else r for i, r in enumerate(tm.succ)]
    tm.bounds = {**tm.bounds, name: F(1, 3)}
    recs = list(T.propagate(tm, 1, B, 200, [F(1)] * 4, AX))
    assert tm.x0[ia] == 0 and "stop" not in recs[0]
    lo, hi = T.hull(recs[1], B)[ia]
    assert lo <= F(-1, 3) and F(1, 3) <= hi
    assert hi - F(1, 3) <= F(1, 2 ** B) and F(-1, 3) - lo <= F(1, 2 ** B)
