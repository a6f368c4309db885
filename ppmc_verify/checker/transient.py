"""The transient of "Prescribed performance (DSP rate)" (issue 22, part B): from the initial state into E.

Claim checked.  For the sampled loop exactly as ``simulate`` runs it (the map of
:mod:`ppmc_verify.checker.performance_cert`, but with the *whole* law (24) and the current saturation, the
time-varying envelope (7) and observer bound (11)), from the gain set's initial state, for **every** load in W:
the error stays strictly inside (-p1(t), p2(t)) on [0, t_N] at and between the samples, and the state
zeta_N = [z_N; a_N] lies in the certificate's invariant ellipsoid E at t_N = N h >= T0.  With E's own proof
(invariance, cell, envelope for t >= T0) that is "for all t >= 0".

Method: a zonotope Z_k = {c + G xi : |xi|_inf <= 1} with every coordinate a multiple of 2^-B (B =
``rounding_bits``), propagated by this module, deterministically, in integers (exact dyadic rationals):

* **the law at sample k** -- s1 = (l1 l2 - k1) x1 + (l1 + l2 - k2) x2m + sigma1(t_k),
  s2 = -(l1 l2 - k1) x1 - (l1 + l2 - k2) x2m + sigma2(t_k) (= b(u0 - u1), b(u2 - u0) of (24)-(25)),
  sigma_i(t) = l1 l2 p_i + (l1 + l2) p_i' + p_i'' - eps(t) of (11) and (25), enclosed by intervals
  (e^{-a t_k} by powers of the enclosure of e^{-a h}, rounded outward); the KKT solution is
  u = u0 - min(s1, 0)/b + min(s2, 0)/b (s1 + s2 = sigma1 + sigma2 > 0 is checked: never both negative),
  u_sat = min(max(u, -i_max), i_max);
* **a scalar piecewise-linear phi of an affine form y** (min(., 0), the saturation): with [l, u] the exact range
  of y over the set and any slope lam, phi(y) - lam y is piecewise linear with kinks at phi's breakpoints, so
  its exact range [mn, mx] on [l, u] is attained at l, u or a kink inside: phi(y) in lam y + (mx + mn)/2 +
  (mx - mn)/2 eta with a fresh symbol eta (lam = the chord slope; a set in one piece needs none);
* **the period** -- z+ = C [z; u_sat; u; w; 1] with C the interval matrix of the ZOH and the observer
  (exponentials enclosed by :func:`~ppmc_verify.checker.discrete.series_enclosure`), the load a as a state
  with a+ = a + h s, the exogenous inputs w = [s, v, alpha, j, q1, q2, (cw), cf] of performance_cert (each a
  fresh symbol of radius W_i per step; the reference's terms are treated as free in their bounds, conservative);
  a_0 = 0, so |a_k| <= delta1 t_k is implied.  Every product with an interval coefficient [m - r, m + r] is
  m x + r |x| eta; every rounding to the grid adds its bound to a fresh symbol of that row (a box);
* **order reduction** -- above ``order_limit`` generators the smallest, measured in the coordinates of the
  certificate's ``reduction_basis`` T (rounded to 2^-40; any invertible T is sound), are replaced by the box
  T diag(sum_j |T^-1 g_j|) (:class:`Basis`; it contains their Minkowski sum);
* **envelope** at step k, for every tau in [0, h]: e(t_k + tau) = x1 + g1 x2 + b_true(c_p u_prev_sat +
  c_u u_sat) + (c_p + c_u)(a - alpha - beta_true v) + r (performance_cert (iii)), max over the set at the 4
  (6 with delay) vertices of (g1, c_p, c_u) plus |r| < p_i(t_{k+1}) (p_i decreasing), each side;
* **handover** -- Z_N in E: with zhat = zeta / R, A = chat^T P chat and Q = sum_ij |(Ghat^T P Ghat)_ij|,
  max_Z zhat^T P zhat <= (sqrt(A) + sqrt(Q))^2 (|xi_j| <= 1), and sqrt(A) + sqrt(Q) <= 1 is decided without
  roots: A <= 1 (so 1 - sqrt(A) >= 0), 1 + A - Q >= 0 and 4 A <= (1 + A - Q)^2.

Only the parameters (N, B, order limit) are read; the map, the initial state and every set are recomputed here.
"""

from __future__ import annotations

from fractions import Fraction
from operator import add, mul
from typing import Any, Iterator

from ppmc_verify.checker.discrete import Iv, series_enclosure
from ppmc_verify.checker.period import PeriodMap
from ppmc_verify.checker.exact import ZERO, Matrix, eye, fmt
from ppmc_verify.checker.parse import frac
from ppmc_verify.errors import CertificateFormatError

MAX_STEPS = 200_000
BITS_RANGE = (24, 256)
ORDER_RANGE = (4, 400)


# ---------------------------------------------------------------- integer affine forms on the grid 2^-B
class _Grid:
    """Affine forms f = f[0] + sum_j f[j] eta_j (|eta_j| <= 1), integers in units of 2^-B; fresh symbols are
    appended (``self.S`` counts them).  Every result is rounded down to the grid and the rounding's bound (and
    every interval coefficient's radius times |x|) goes to one fresh symbol of the result."""

    def __init__(self, B: int, S: int) -> None:
        self.B, self.one, self.S = B, 1 << B, S

    def fresh(self, r: int) -> list[int]:
        """A new symbol with radius r (units) as a form."""
        self.S += 1
        f = [0] * (self.S + 1)
        f[self.S] = r
        return f

    def q(self, x: Fraction, up: bool = False) -> int:
        n = x.numerator << self.B
        return -((-n) // x.denominator) if up else n // x.denominator

    def coef(self, c: Iv | Fraction) -> tuple[int, int]:
        """(mid, rad) on the grid with [mid - rad, mid + rad] containing the coefficient's interval."""
        lo, hi = (c.lo, c.hi) if isinstance(c, Iv) else (c, c)
        a, z = self.q(lo), self.q(hi, up=True)
        m = (a + z) // 2
        return m, max(z - m, m - a)

    @staticmethod
    def mag(f: list[int]) -> int:
        return sum(map(abs, f))

    def lin(self, terms: list[tuple[tuple[int, int], list[int]]]) -> list[int]:
        # map() keeps the loops over the (long, mostly dense) forms in C: the propagation's hot path
        acc = [0] * (self.S + 1)
        err = 0
        for (m, r), f in terms:
            if m:
                acc[:len(f)] = map(add, acc, map(m.__mul__, f))
            if r:
                err += r * self.mag(f)
        out = [x >> self.B for x in acc]
        low = self.one - 1  # x is off the grid iff its low B bits are not all 0 (also for x < 0)
        bound = -((-err) >> self.B) + sum(1 for x in acc if x & low)
        if bound:  # acc (hence out) has S + 1 entries: the new symbol is the next one
            self.S += 1
            out.append(bound)
        return out

    def pad(self, f: list[int]) -> list[int]:
        return f + [0] * (self.S + 1 - len(f))

    def pwl(self, y: list[int], kinks: list[int], phi: Any) -> list[int]:
        """phi(y) for a piecewise-linear phi with breakpoints ``kinks`` (module docstring)."""
        mg = sum(abs(x) for x in y[1:])
        lo, hi = y[0] - mg, y[0] + mg
        inside = [k for k in kinks if lo < k < hi]
        if not inside:  # one linear piece over the whole set (phi is continuous): slope y + offset exactly
            s0, o0 = phi(Fraction(lo + hi, 2), piece=True)
            return self.lin([((s0 << self.B, 0), y), ((o0, 0), [self.one])])
        lam = Fraction(phi(hi) - phi(lo), hi - lo)
        lm = self.q(lam)
        pts = [lo, hi] + inside
        res = [(phi(p) << self.B) - lm * p for p in pts]  # units 2^-2B
        mn, mx = min(res), max(res)
        c_lo, c_hi = mn >> self.B, -((-mx) >> self.B)
        cm = (c_lo + c_hi) // 2
        rad = max(c_hi - cm, cm - c_lo)
        out = self.lin([((lm, 0), y), ((cm, 0), [self.one])])
        return self.plus_fresh(out, rad)

    def plus_fresh(self, f: list[int], r: int) -> list[int]:
        """f + r eta with a fresh symbol eta (the form padded to the grown symbol count first: the symbol is last)."""
        if not r:
            return f
        e = self.fresh(r)
        return [a + b for a, b in zip(self.pad(f), e)]


def _min0(v: int, piece: bool = False) -> Any:
    if piece:
        return (1, 0) if v < 0 else (0, 0)
    return min(v, 0)


def _clip(im: int) -> Any:
    def f(v: int, piece: bool = False) -> Any:
        if piece:
            return (0, im) if v >= im else ((0, -im) if v <= -im else (1, 0))
        return max(-im, min(im, v))
    return f


class _ExpPow:
    """lo <= e^{-x t_k} <= hi for t_k = k h, by powers of the enclosure of e^{-x h} (outward, 2^-Q grid)."""

    def __init__(self, x: Fraction, Q: int) -> None:
        e = series_enclosure(x, 0)
        self.Q = Q
        self.blo, self.bhi = (e.lo.numerator << Q) // e.lo.denominator, -((-(e.hi.numerator << Q)) // e.hi.denominator)
        self.lo = self.hi = 1 << Q

    def step(self) -> None:
        self.lo = (self.lo * self.blo) >> self.Q
        self.hi = -((-(self.hi * self.bhi)) >> self.Q)

    def iv(self) -> tuple[Fraction, Fraction]:
        return Fraction(self.lo, 1 << self.Q), Fraction(self.hi, 1 << self.Q)


VBITS = 40  # the reduction basis T is rounded to multiples of 2^-VBITS


class Basis:
    """The order reduction's box directions: the columns of T (rounded to the 2^-VBITS grid: T_d), with its exact
    inverse enclosed as S 2^-VBITS + [-Eb, Eb] 2^-VBITS.  Sound for any invertible T: for the boxed generators,
    sum_j xi_j g_j = T_d sum_j xi_j y_j with y_j = T_d^-1 g_j, so it lies in T_d diag(r) box, r = sum_j |y_j|."""

    def __init__(self, T: list[list[Fraction]]) -> None:
        one = 1 << VBITS
        m = len(T)
        self.Td = [[(T[i][j] * one).__floor__() for j in range(m)] for i in range(m)]
        inv = _inverse([[Fraction(x, one) for x in row] for row in self.Td])
        self.S = [[(x * one).__floor__() for x in row] for row in inv]
        self.Eb = [[(abs(inv[i][j] * one - self.S[i][j])).__ceil__() for j in range(m)] for i in range(m)]
        self.m = m

    def y(self, g: list[int]) -> list[int]:
        """|T_d^-1 g| entrywise, enclosed upward (grid units)."""
        out = []
        ag = list(map(abs, g))
        for Si, Ei in zip(self.S, self.Eb):
            v = abs(sum(map(mul, Si, g))) + sum(map(mul, Ei, ag))
            out.append(-((-v) >> VBITS))
        return out

    def boxes(self, r: list[int]) -> list[list[int]]:
        """Generators r_j T_d[:, j] rounded down, plus the axis box of the rounding (< 1 unit per entry)."""
        m, out, ax = self.m, [], [0] * self.m
        for j in range(m):
            if r[j]:
                col = [r[j] * self.Td[i][j] for i in range(m)]
                out.append([x >> VBITS for x in col])
                for i in range(m):
                    ax[i] += 1 if col[i] % (1 << VBITS) else 0
        return out + [[ax[i] if k == i else 0 for k in range(m)] for i in range(m) if ax[i]]


def _inverse(M: list[list[Fraction]]) -> list[list[Fraction]]:
    m = len(M)
    A = [row[:] + [Fraction(int(i == j)) for j in range(m)] for i, row in enumerate(M)]
    for c in range(m):
        p = next((r for r in range(c, m) if A[r][c] != 0), None)
        if p is None:
            raise CertificateFormatError("certificate: sampled.transient.reduction_basis is singular")
        A[c], A[p] = A[p], A[c]
        piv = A[c][c]
        A[c] = [x / piv for x in A[c]]
        for r in range(m):
            if r != c and A[r][c] != 0:
                f = A[r][c]
                A[r] = [x - f * y for x, y in zip(A[r], A[c])]
    return [row[m:] for row in A]


def direction_basis(v: list[Fraction], ia: int) -> list[list[Fraction]]:
    """T = [e_i (i != a), v] (v_a = 1): the load's direction with the axes."""
    m = len(v)
    return [[(v[i] if j == ia else Fraction(int(i == j))) for j in range(m)] for i in range(m)]


def _reduce(G: list[list[int]], K: int, m: int, basis: Basis, wgt: list[int]) -> list[list[int]]:
    """Keep the K - m generators largest in the basis coordinates (weighted), box the others (:class:`Basis`)."""
    ys = [basis.y(g) for g in G]
    size = [sum(map(mul, y, wgt)) for y in ys]
    keyed = sorted(range(len(G)), key=lambda j: (size[j], j))
    cut = len(G) - (K - 2 * m)
    box = [sum(ys[j][i] for j in keyed[:cut]) for i in range(m)]
    return [G[j] for j in sorted(keyed[cut:])] + basis.boxes(box)


def propagate(tm: PeriodMap, N: int, B: int, K: int, R: list[Fraction],
              T: list[list[Fraction]] | None = None) -> Iterator[dict[str, Any]]:
    """Yield, for k = 0..N, the step's record: {k, t, c, G (the set before the period k), env_margin (the worst
    room p_i(t_{k+1}) - max side of e on [t_k, t_{k+1}], units rad, None at k = N), sigma ([lo, hi] of sigma_1,
    sigma_2 at t_k), sigma_sum_lo, cells, s_forms, min_forms and u_cmd (the forms of s_i, min(s_i, 0) and u_cmd the
    cells and the law are computed from, grid units)}.
    Stops (last record with ``stop``) at the first failed test."""
    g = _Grid(B, 0)
    m = len(tm.states)
    c = [g.q(x) for x in tm.x0]  # floor on the grid; a value off the grid gets a generator of one unit
    G: list[list[int]] = [[1 if i == j else 0 for i in range(m)] for j in range(m) if c[j] != tm.x0[j] * g.one]
    succ = [[g.coef(x) for x in row] for row in tm.succ]
    u0 = [g.coef(x) for x in tm.u0]
    s_lin = [[g.coef(x) for x in row] for row in tm.s_lin]
    verts = [([g.coef(x) for x in f], g.q(r, up=True)) for f, r in tm.vertices]
    inv_b = g.coef(Fraction(1) / tm.b)
    im = g.q(tm.i_max)  # a grid value <= i_max: the clip's kinks are then inside-or-at the true ones
    if im != tm.i_max * g.one:
        raise CertificateFormatError("certificate: the transient check needs i_max on the rounding grid (a dyadic "
                                     "rational with at most rounding_bits fractional bits)")
    Q = B + 24
    ex = [_ExpPow(sd["a"] * tm.h, Q) for sd in tm.sides]
    exL = _ExpPow(tm.eps[2] * tm.h, Q)
    basis = Basis(T if T is not None else eye(m))  # the axes
    # weight of basis coordinate j: sum_i |T_ij| / R_i (the boxed column's size in E's scaling)
    wgt = [max(1, (sum((abs(Fraction(basis.Td[i][j], 1 << VBITS)) / R[i] for i in range(m)), ZERO)
                   * (1 << 20)).__floor__()) for j in range(m)]
    one = [g.one]
    for k in range(N + 1):
        t = k * tm.h
        rec: dict[str, Any] = {"k": k, "t": t, "c": list(c), "G": [list(v) for v in G]}
        if k == N:
            yield rec
            return
        g.S = len(G)
        X = [[c[i]] + [v[i] for v in G] for i in range(m)]
        forms = {s: X[i] for i, s in enumerate(tm.states)}
        for name in tm.inputs:
            forms[name] = g.fresh(g.q(tm.bounds[name], up=True))
        forms["one"] = one
        # sigma_i(t_k), its interval as a centre and a fresh symbol
        eL = exL.iv()
        eps_lo = tm.eps[0] * eL[0] + tm.eps[1] if tm.eps[0] >= 0 else tm.eps[0] * eL[1] + tm.eps[1]
        eps_hi = tm.eps[0] * eL[1] + tm.eps[1] if tm.eps[0] >= 0 else tm.eps[0] * eL[0] + tm.eps[1]
        sig = []
        for sd, e in zip(tm.sides, ex):
            lo_e, hi_e = e.iv()
            cl, ch = (sd["c"] * lo_e, sd["c"] * hi_e) if sd["c"] >= 0 else (sd["c"] * hi_e, sd["c"] * lo_e)
            sig.append((sd["base"] + cl - eps_hi, sd["base"] + ch - eps_lo))
        rec["sigma"] = sig
        rec["sigma_sum_lo"] = sig[0][0] + sig[1][0]
        if not rec["sigma_sum_lo"] > 0:
            rec["stop"] = f"sigma1 + sigma2 >= {fmt(rec['sigma_sum_lo'])} is not > 0 (the QP (21) may be infeasible)"
            yield rec
            return

        def val(row: list[tuple[int, int]]) -> list[int]:
            return g.lin([(cf, forms[v]) for cf, v in zip(row, tm.V) if (cf[0] or cf[1]) and v in forms])

        s_forms = []
        for row, (slo, shi) in zip(s_lin, sig):
            cm, rad = g.coef(Iv(slo, shi))
            s_forms.append(g.plus_fresh(g.lin([((g.one, 0), val(row)), ((cm, 0), one)]), rad))
        m1, m2 = [g.pwl(g.pad(sf), [0], _min0) for sf in s_forms]
        uq = g.lin([((g.one, 0), val(u0)), ((-inv_b[0], inv_b[1]), m1), (inv_b, m2)])
        uq = g.pad(uq)
        cells = []
        for sf, nm in zip(s_forms, ("C1", "C2")):
            mg = g.mag(sf) - abs(sf[0])
            cells.append(nm + (" inactive" if sf[0] - mg >= 0 else (" active" if sf[0] + mg <= 0 else " straddled")))
        mg = g.mag(uq) - abs(uq[0])
        cells.append("unsaturated" if -im <= uq[0] - mg and uq[0] + mg <= im else "saturation reached")
        rec["cells"] = cells
        rec["s_forms"], rec["min_forms"], rec["u_cmd"] = s_forms, [m1, m2], uq  # the cells' and the law's forms
        forms["u_cmd"] = uq
        forms["u_sat"] = g.pwl(uq, [-im, im], _clip(im))
        # the envelope on [t_k, t_{k+1}] against p_i(t_{k+1})
        for e in ex:
            e.step()
        exL.step()
        room = None
        for f_row, r in verts:
            f = val(f_row)
            mg = g.mag(f) - abs(f[0])
            hi_e, lo_e = f[0] + mg + r, f[0] - mg - r
            for sd, e, side in ((tm.sides[1], ex[1], hi_e), (tm.sides[0], ex[0], -lo_e)):
                p_lo = sd["p0"] * e.iv()[0] + sd["p_inf"]
                rm = p_lo - Fraction(side, g.one)
                room = rm if room is None else min(room, rm)
        rec["env_margin"] = room
        if not room > 0:
            rec["stop"] = f"the error may reach the envelope on [{fmt(t)}, {fmt(t + tm.h)}] s (room {fmt(room, 4)} rad)"
            yield rec
            return
        yield rec
        rows = [g.pad(val(row)) for row in succ]
        S = g.S
        rows = [r + [0] * (S + 1 - len(r)) for r in rows]
        c = [r[0] for r in rows]
        G = [[rows[i][j] for i in range(m)] for j in range(1, S + 1)]
        G = [v for v in G if any(v)]
        if len(G) > K:
            G = _reduce(G, K, m, basis, wgt)

def hull(rec: dict[str, Any], B: int) -> list[tuple[Fraction, Fraction]]:
    """The interval hull of a step's set (per coordinate)."""
    out = []
    for i, ci in enumerate(rec["c"]):
        r = sum(abs(v[i]) for v in rec["G"])
        out.append((Fraction(ci - r, 1 << B), Fraction(ci + r, 1 << B)))
    return out


def in_ellipsoid(c: list[int], G: list[list[int]], B: int, P: Matrix, R: list[Fraction]) -> tuple[bool, Fraction, Fraction]:
    """(Z in E by the sufficient test of the module docstring, A, Q)."""
    m = len(c)
    ch = [Fraction(c[i], 1 << B) / R[i] for i in range(m)]
    A = sum((ch[i] * P[i][j] * ch[j] for i in range(m) for j in range(m)), ZERO)
    Gh = [[Fraction(v[i], 1 << B) / R[i] for i in range(m)] for v in G]
    PG = [[sum((P[i][j] * gv[j] for j in range(m)), ZERO) for i in range(m)] for gv in Gh]
    Q = ZERO
    for a in range(len(Gh)):
        for b2 in range(len(Gh)):
            Q += abs(sum((Gh[a][i] * PG[b2][i] for i in range(m)), ZERO))
    s = 1 + A - Q  # sqrt(A) + sqrt(Q) <= 1  <=>  A <= 1 and 2 sqrt(A) <= 1 + A - Q
    return A <= 1 and s >= 0 and 4 * A <= s * s, A, Q


KEYS = {"method", "horizon_steps", "rounding_bits", "order_limit", "reduction_basis"}


def parse_params(raw: Any, m: int) -> tuple[int, int, int, list[list[Fraction]]]:
    """(N, B, K, T) from the certificate's ``sampled.transient`` block (``t_N``, ``notes``: informative)."""
    if not isinstance(raw, dict) or not KEYS <= set(raw) or set(raw) - KEYS - {"t_N", "notes"}:
        raise CertificateFormatError("certificate: sampled.transient must be an object with method, horizon_steps, "
                                     "rounding_bits, order_limit, reduction_basis (t_N, notes informative)")
    if raw.get("method") != "zonotope":
        raise CertificateFormatError("certificate: sampled.transient.method must be 'zonotope'")
    vals = []
    for key, (lo, hi) in (("horizon_steps", (1, MAX_STEPS)), ("rounding_bits", BITS_RANGE), ("order_limit", ORDER_RANGE)):
        v = raw.get(key)
        if type(v) is not int or not lo <= v <= hi:
            raise CertificateFormatError(f"certificate: sampled.transient.{key} = {v!r}: must be an integer in "
                                         f"[{lo}, {hi}]")
        vals.append(v)
    d = raw["reduction_basis"]
    if not isinstance(d, list) or len(d) != m or any(not isinstance(r, list) or len(r) != m for r in d):
        raise CertificateFormatError(f"certificate: sampled.transient.reduction_basis must be {m} x {m}")
    T = [[frac(x, f"sampled.transient.reduction_basis[{i}][{j}]") for j, x in enumerate(r)] for i, r in enumerate(d)]
    if any(abs(x) > 10 ** 6 for r in T for x in r):
        raise CertificateFormatError("certificate: sampled.transient.reduction_basis: entries at most 1e6 in size")
    return vals[0], vals[1], vals[2], T


def check_transient(rec: Any, gs: dict[str, Any], raw_opts: Any, P: Matrix, R: list[Fraction], T0: Fraction,
                    raw: Any) -> dict[str, Any]:
    """Record the transient's checks on ``rec`` (a Recorder); returns the numbers for the notes."""
    tm = PeriodMap(gs, raw_opts)
    m = len(tm.states)
    N, B, K, T = parse_params(raw, m)
    if K <= 2 * m:
        raise CertificateFormatError(f"certificate: sampled.transient.order_limit must be > {2 * m} (twice the state "
                                     "dimension: the boxes of a reduction)")
    tN = N * tm.h
    rec("transient: horizon", tN >= T0, f"t_N = N h = {fmt(tN)} s >= T0 = {fmt(T0)} s (E's proof starts at T0)")
    qp = not tm.opts["current_bound_in_qp"]
    rec("transient: law modelled", qp, "the law (24) without the current bound in the QP (the option "
        "current_bound_in_qp changes the QP; not modelled by the transient check)")
    if not qp:
        return {}
    worst, last, stop, sat_steps, straddles = None, None, None, 0, 0
    for r in propagate(tm, N, B, K, R, T):
        last = r
        if "stop" in r:
            stop = r
            break
        if r["k"] < N:
            worst = r["env_margin"] if worst is None else min(worst, r["env_margin"])
            sat_steps += r["cells"][2] != "unsaturated"
            straddles += sum("straddled" in x for x in r["cells"][:2])
    size = ", ".join(f"{s} in [{float(lo):.4g}, {float(hi):.4g}]" for s, (lo, hi) in zip(tm.states, hull(last, B)))
    if stop is not None:
        rec("transient: propagation", False, f"stopped at step {stop['k']} (t = {float(stop['t']):.6g} s): "
            f"{stop['stop']}; the set there: {size}")
        return {"stopped_at": float(stop["t"])}
    rec("transient: envelope", worst is not None and worst > 0, f"-p1(t) < e(t) < p2(t) on [0, {fmt(tN)}] s at and "
        f"between the samples, for every load in W: worst room {float(worst):.6g} rad")
    ok, A, Q = in_ellipsoid(last["c"], last["G"], B, P, R)
    rec("transient: handover Z_N in E", ok, f"(sqrt(A) + sqrt(Q))^2 <= 1 with A = chat^T P chat = {float(A):.6g}, "
        f"Q = sum |Ghat^T P Ghat| = {float(Q):.6g} at t_N = {fmt(tN)} s; the set there: {size}")
    return {"t_N": tN, "worst_room": worst, "A": A, "Q": Q, "size": size, "saturated_steps": sat_steps,
            "straddled_constraints": straddles, "generators": len(last["G"])}


__all__ = ["PeriodMap", "propagate", "hull", "in_ellipsoid", "check_transient", "parse_params"]
