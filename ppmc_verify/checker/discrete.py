"""Check a ``kind = "sampled"`` certificate: the sampled-data PPMC loop at the DSP rate (issue 12).

The claim: for the discrete-time PWA map ``zbar+ = Phibar_c zbar`` of one DSP period (the
plant (30) with the true inertia under ZOH, the sampled observer, the KKT law (24) and the
current saturation; on the asymptotic envelope with the reference at rest and no load), the
piecewise quadratic V_c(z) = zbar^T P_c zbar decreases along every transition c -> c' that can
occur inside the box ``|z_i| <= R_i``, and V >= q |z/R|^2 on every cell, so the sublevel set
{V <= q} lies in the box, is invariant, and every trajectory from it converges to z = 0.

Everything is re-derived here, in ``fractions``, from the certificate's gain set and options --
nothing of the writer's map is believed:

* **cells** -- the law's decision tree (Omega1 = {s1 <= 0}, Omega2 = {s1 >= 0, s2 <= 0},
  Omega0 = {s1 >= 0, s2 >= 0}, with s_i = b (u0 - u1), b (u2 - u0) of (24)-(25) typed here from
  the paper's formulas; the derivation stage's sympy result is an independent reference in the
  tests) x the saturation branch of the QP output.  The tree covers the state space by
  construction (every z falls in one branch), and sigma1 + sigma2 > 0 is checked exactly;
* **the map** -- Phibar_c as *interval* matrices: the exponentials of the ZOH (e^{-beta h},
  (1 - e^{-beta h})/beta, (h - g1)/beta, with the computation delay's split at tau h) and of the
  exact-hold observer are enclosed by Taylor series with the remainder bound
  |E_j(x) - sum_{k<N} (-x)^k/(k+j)!| <= x^N/(N+j)! (x >= 0), everything else is rational;
* **the enclosure** -- r_c = entrywise max distance of the certificate's rational Phitilde_c
  from the interval matrix; it must not exceed the stated ``radius`` (a tampered matrix fails);
* **the LMIs** (scaled coordinates zhat = z / R; exact LDL^T): positivity of every cell,
  decrease of every transition with its S-procedure multipliers, made *robust*: with
  B the entrywise bound of |D(Phi) - D(Phitilde)| over |Phi - Phitilde| <= r and
  rho = max_i sum_j B_ij >= ||D(Phi) - D(Phitilde)||_2, the checker proves
  ``-D(Phitilde) - rho I > 0`` (docs/certificate-format.md, "Sampled-data certificates");
* **transition infeasibility** -- a pair without an LMI needs multipliers lambda, nu >= 0 with
  ``w_c + sum_k |w_k| + sum_l (|nu^T Ehat_c'| rhat)_l < 0`` for w = lambda^T [Ehat_c; box] +
  nu^T Ehat_c' Phihat_c, so no z of cell c in the box maps into c' for any Phi within r.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

from ppmc_verify.checker.exact import ONE, ZERO, Matrix, Vector, fmt, is_positive_definite, mat_t
from ppmc_verify.checker.parse import fmatrix, frac, safe
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.errors import CertificateFormatError

VARIANTS = ("pwq", "common")
MULTIPLIERS = ("nonneg",)
REGIONS = ("Omega0", "Omega1", "Omega2")
SATURATIONS = ("unsat", "sat+", "sat-")
COVERS = ("the sampled-data PPMC loop (one DSP period: ZOH plant (30) with the true inertia, sampled observer, KKT "
          "law (24), current saturation) on the asymptotic envelope with the reference at rest and no load: every "
          "state with V <= roa_level (inside the stated box) converges to the origin; robust to the rigorous "
          "enclosure of the ZOH exponentials")
TAYLOR_BITS = 110  # enclosures of the exponentials are rounded outward to multiples of 2^-TAYLOR_BITS


# ---------------------------------------------------------------- intervals
class Iv:
    """A closed interval [lo, hi] of rationals."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo: Fraction | int, hi: Fraction | int | None = None) -> None:
        self.lo = Fraction(lo)
        self.hi = Fraction(lo if hi is None else hi)

    def __add__(self, o: Any) -> "Iv":
        o = o if isinstance(o, Iv) else Iv(o)
        return Iv(self.lo + o.lo, self.hi + o.hi)

    __radd__ = __add__

    def __neg__(self) -> "Iv":
        return Iv(-self.hi, -self.lo)

    def __sub__(self, o: Any) -> "Iv":
        return self + (-(o if isinstance(o, Iv) else Iv(o)))

    def __rsub__(self, o: Any) -> "Iv":
        return (o if isinstance(o, Iv) else Iv(o)) - self

    def __mul__(self, o: Any) -> "Iv":
        o = o if isinstance(o, Iv) else Iv(o)
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        return Iv(min(p), max(p))

    __rmul__ = __mul__

    def dist(self, x: Fraction) -> Fraction:
        """max |y - x| over y in the interval."""
        return max(abs(self.hi - x), abs(x - self.lo))

    @property
    def exact(self) -> bool:
        return self.lo == self.hi


WORK_BITS = TAYLOR_BITS + 40  # significant bits kept while squaring (relative rounding, outward)
_HALF = Fraction(1, 2)


def _round(q: Fraction, up: bool) -> Fraction:
    """q >= 0 rounded to WORK_BITS significant bits, down or up."""
    if q == 0:
        return q
    s = WORK_BITS - (q.numerator.bit_length() - q.denominator.bit_length())
    n, d = (q.numerator << s, q.denominator) if s >= 0 else (q.numerator, q.denominator << -s)
    m = -((-n) // d) if up else n // d
    return Fraction(m, 1 << s) if s >= 0 else Fraction(m << -s)


def _series(y: Fraction, j: int) -> tuple[Fraction, Fraction]:
    """(sum_{k<N} (-y)^k / (k + j)!, y^N / (N + j)!) for 0 <= y <= 1/2: the terms halve, the remainder is
    at most the first omitted term (alternating, decreasing)."""
    tol = Fraction(1, 1 << WORK_BITS)
    s, term, k = ZERO, Fraction(1, math.factorial(j)), 0
    while abs(term) > tol:
        s += term
        k += 1
        term = term * (-y) / (k + j)
    return s, abs(term)


def _exp_neg(xl: Fraction, xu: Fraction) -> tuple[Fraction, Fraction]:
    """lo <= e^{-x} <= hi for every x in [xl, xu] (0 <= xl <= xu): argument reduction
    e^{-x} = (e^{-x/2^k})^(2^k) with x/2^k <= 1/2, the series there, k squarings rounded outward;
    below 2^-(2 WORK_BITS) the enclosure is [0, that bound] (squaring only shrinks it)."""
    k = 0
    while xu > _HALF * (1 << k):
        k += 1
    s, r = _series(xu / (1 << k), 0)
    lo = max(s - r, ZERO)
    s, r = _series(xl / (1 << k), 0)
    hi = s + r
    floor_ = Fraction(1, 1 << (2 * WORK_BITS))
    for _ in range(k):
        if hi < floor_:
            return ZERO, hi
        lo, hi = _round(lo * lo, False), _round(hi * hi, True)
    return lo, hi


def series_enclosure(x: Fraction, j: int) -> Iv:
    """E_j(x) = sum_k (-x)^k / (k + j)! for rational x >= 0 (E_0 = e^{-x}), enclosed.

    x is first enclosed by dyadics [xl, xu] (2^-WORK_BITS apart), so the digits of x do not grow the
    terms.  x <= 1/2: the series at xu and xl (E_j decreases in x) with the remainder bound
    x^N / (N + j)!; x > 1/2: e^{-x} by argument reduction (:func:`_exp_neg`), then
    E_j = (-1)^j (e^{-x} - sum_{k<j} (-x)^k / k!) / x^j with the exact x (E_1 = (1 - e^{-x}) / x, ...).  The work is O(WORK_BITS + log2 x) for every x;
    the enclosure is rounded outward to multiples of 2^-TAYLOR_BITS.
    """
    if x < 0:
        raise CertificateFormatError(f"series enclosure needs x >= 0, got {fmt(x)}")
    if not 0 <= j <= 16:  # pragma: no cover - the maps use E_0 .. E_3
        raise ValueError("series_enclosure: j must be 0 .. 16")
    scale = 1 << WORK_BITS
    xl, xu = Fraction(math.floor(x * scale), scale), Fraction(math.ceil(x * scale), scale)
    if xu <= _HALF:
        s, r = _series(xu, j)
        lo = s - r
        s, r = _series(xl, j)
        hi = s + r
    else:
        e_lo, e_hi = _exp_neg(xl, xu)
        # E_j(x) = (-1)^j (e^{-x} - T_j(x)) / x^j, T_j = sum_{k<j} (-x)^k / k! exact (E_1 = (1 - e^{-x}) / x, ...)
        T = sum((Fraction((-x) ** k, math.factorial(k)) for k in range(j)), ZERO)
        a, b = (e_lo - T) / x ** j, (e_hi - T) / x ** j
        lo, hi = (a, b) if j % 2 == 0 else (-b, -a)
    out = 1 << TAYLOR_BITS
    return Iv(Fraction(math.floor(lo * out), out), Fraction(math.ceil(hi * out), out))


# ---------------------------------------------------------------- the loop re-derived
def gainset_number(d: Any, path: str) -> Fraction:
    """The number at dotted ``path`` of a certificate's gain set, as an exact rational (one rule for every kind)."""
    node = d
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise CertificateFormatError(f"certificate: gainset.{path} is missing")
        node = node[key]
    return frac(node, f"gainset.{path}")


Form = list  # list[Iv] of length n + 1 (coefficients of zbar = [z; 1])


def observer_factor(od: str, L: Fraction, h: Fraction) -> tuple[Iv, Fraction]:
    """(phi, w) of the observer (8) as discretised over one period: d_hat+ = phi d_hat + (1 - phi) (measured
    acceleration residue, f weighted w at t_{k+1} and 1 - w at t_k); Euler phi = 1 - L h, w = 0; exact hold
    phi = e^{-L h} (enclosed), w = 1/2; Tustin phi = (1 - L h/2)/(1 + L h/2), w = 1/2."""
    if od == "euler":
        return Iv(1 - L * h), ZERO
    if od == "exact-hold":
        return series_enclosure(L * h, 0), Fraction(1, 2)
    a = L * h / 2
    return Iv((1 - a) / (1 + a)), Fraction(1, 2)


def state_names(opts: dict[str, Any]) -> list[str]:
    names = ["x1", "x2"]
    if opts["velocity"] == "backward_difference":
        names.append("w_meas")
    names.append("d_hat")
    if opts["delay_samples"] > 0:
        if opts["observer_current"] == "commanded" and not opts["current_bound_in_qp"]:
            names.append("u_prev")
        names.append("u_prev_sat")
    return names


def parse_options(raw: Any) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise CertificateFormatError("certificate: sampled.options must be an object")
    need = {"rate_hz", "velocity", "delay_samples", "observer_current", "current_bound_in_qp",
            "observer_discretisation", "inertia_mismatch"}
    if set(raw) != need:
        extra = sorted(set(raw) ^ need)[0]
        raise CertificateFormatError(f"certificate: sampled.options: key {safe(extra, 40)!r} missing or unknown")
    o = dict(raw)
    o["rate_hz"] = frac(raw["rate_hz"], "sampled.options.rate_hz")
    o["delay_samples"] = frac(raw["delay_samples"], "sampled.options.delay_samples")
    if not o["rate_hz"] > 0:
        raise CertificateFormatError("certificate: sampled.options.rate_hz must be > 0")
    if not 0 <= o["delay_samples"] <= 1:
        raise CertificateFormatError("certificate: sampled.options.delay_samples must be in [0, 1]")
    for key, allowed in (("velocity", ("exact", "backward_difference")), ("observer_current", ("saturated", "commanded")),
                         ("observer_discretisation", ("euler", "exact-hold", "tustin"))):
        if raw[key] not in allowed:
            raise CertificateFormatError(f"certificate: sampled.options.{key} = {safe(repr(raw[key]), 30)}: must be "
                                         f"one of {list(allowed)}")
    for key in ("current_bound_in_qp", "inertia_mismatch"):
        if not isinstance(raw[key], bool):
            raise CertificateFormatError(f"certificate: sampled.options.{key} must be true or false")
    return o


def options_text(gs: dict[str, Any], opts: dict[str, Any]) -> str:
    """What the certificate is about, for the verdict line: the gain set and every option of the loop."""
    d = opts["delay_samples"]
    return (f"sampled loop of gain set {safe(str(gs.get('name')), 60)!r} at {fmt(opts['rate_hz'])} Hz, velocity "
            f"{opts['velocity']}, delay {fmt(d)} sample{'s' if d != 1 else ''}, observer "
            f"{opts['observer_discretisation']} fed {opts['observer_current']}, current bound in the QP "
            f"{'on' if opts['current_bound_in_qp'] else 'off'}, inertia mismatch "
            f"{'on (true inertia (1 + inertia_error) J)' if opts['inertia_mismatch'] else 'off (nominal J)'}")


class ExactCell:
    def __init__(self, region: str, saturation: str, rows: Matrix, Phibar: list[list[Iv]]) -> None:
        self.region, self.saturation, self.rows, self.Phibar = region, saturation, rows, Phibar

    @property
    def name(self) -> str:
        return f"{self.region}/{self.saturation}"


def sampled_map(gainset: dict[str, Any], opts: dict[str, Any]) -> tuple[list[str], list[ExactCell], dict[str, Fraction]]:
    """The sampled loop's cells (exact rows) and interval maps, from the gain set and the raw options alone."""
    opts = parse_options(opts)
    J, B = gainset_number(gainset, "plant.J"), gainset_number(gainset, "plant.B")
    Kt = Fraction(3, 2) * gainset_number(gainset, "plant.n_p") * gainset_number(gainset, "plant.psi_f")
    ie = gainset_number(gainset, "plant.inertia_error") if opts["inertia_mismatch"] else ZERO
    Jt = (1 + ie) * J
    if not (J > 0 and Jt > 0 and B >= 0 and Kt > 0):
        raise CertificateFormatError("certificate: gainset plant parameters must be positive")
    b, beta, bt, betat = Kt / J, B / J, Kt / Jt, B / Jt
    im = gainset_number(gainset, "plant.i_max")
    k1, k2, l1, l2, L = (gainset_number(gainset, f"controller.{k}") for k in ("k1", "k2", "l1", "l2", "L"))
    p1, p2 = gainset_number(gainset, "performance.p1.p_inf"), gainset_number(gainset, "performance.p2.p_inf")
    eps = gainset_number(gainset, "disturbance.delta1") / L
    sig1, sig2 = l1 * l2 * p1 - eps, l1 * l2 * p2 - eps
    h = 1 / opts["rate_hz"]
    tau = opts["delay_samples"]
    names = state_names(opts)
    n = len(names)
    idx = {s: i for i, s in enumerate(names)}

    def coord(s: str) -> Form:
        v = [Iv(0)] * (n + 1)
        v = list(v)
        v[idx[s]] = Iv(1)
        return v

    one = [Iv(0)] * n + [Iv(1)]
    zero = [Iv(0)] * (n + 1)

    def lin(*terms: tuple[Any, Form]) -> Form:
        out = list(zero)
        for c, f in terms:
            out = [o + c * x for o, x in zip(out, f)]
        return out

    x1, x2, dh = coord("x1"), coord("x2"), coord("d_hat")
    wm = x2 if opts["velocity"] == "exact" else coord("w_meas")
    f = lin((-beta, wm))
    # the law (24) on the asymptotic envelope (p_i' = p_i'' = 0), typed from the paper's formulas
    u0 = lin((-k1 / b, x1), (-k2 / b, wm), (-1 / b, f), (-1 / b, dh))
    u1 = lin((-l1 * l2 / b, x1), (-(l1 + l2) / b, wm), (-1 / b, f), (-1 / b, dh), ((eps - l1 * l2 * p1) / b, one))
    u2 = lin((-l1 * l2 / b, x1), (-(l1 + l2) / b, wm), (-1 / b, f), (-1 / b, dh), ((l1 * l2 * p2 - eps) / b, one))
    s1 = lin((b, u0), (-b, u1))
    s2 = lin((b, u2), (-b, u0))
    uq = {"Omega0": u0, "Omega1": u1, "Omega2": u2}
    reg_rows = {"Omega0": [s1, s2], "Omega1": [lin((-1, s1))], "Omega2": [s1, lin((-1, s2))]}

    def zoh(t: Fraction) -> tuple[list[list[Iv]], list[Iv]]:
        x = betat * t
        e0 = series_enclosure(x, 0)
        g1 = t * series_enclosure(x, 1)
        g2 = t * t * series_enclosure(x, 2)
        return [[Iv(1), g1], [Iv(0), e0]], [bt * g2, bt * g1]

    Phi, _ = zoh(h)
    Phl, Gml = zoh((1 - tau) * h)
    _, Gme = zoh(tau * h)
    Gp = [Phl[0][0] * Gme[0] + Phl[0][1] * Gme[1], Phl[1][0] * Gme[0] + Phl[1][1] * Gme[1]]
    Gc = Gml
    phi, w = observer_factor(opts["observer_discretisation"], L, h)
    delayed = tau > 0
    prev_sat = coord("u_prev_sat") if delayed else zero
    cells = []
    for r in REGIONS:
        u = uq[r]
        for s in SATURATIONS:
            u_sat = u if s == "unsat" else lin((im if s == "sat+" else -im, one))
            rows = list(reg_rows[r])
            if s == "unsat":
                rows += [lin((im, one), (-1, u)), lin((1, u), (im, one))]
            elif s == "sat+":
                rows += [lin((1, u), (-im, one))]
            else:
                rows += [lin((-im, one), (-1, u))]
            cmd = u_sat if opts["current_bound_in_qp"] else u
            if opts["observer_current"] == "saturated":
                u_obs = lin((tau, prev_sat), (1 - tau, u_sat))
            else:
                prev_cmd = (coord("u_prev") if "u_prev" in idx else prev_sat) if delayed else zero
                u_obs = lin((tau, prev_cmd), (1 - tau, cmd))
            x1n = lin((Phi[0][0], x1), (Phi[0][1], x2), (Gp[0], prev_sat), (Gc[0], u_sat))
            x2n = lin((Phi[1][0], x1), (Phi[1][1], x2), (Gp[1], prev_sat), (Gc[1], u_sat))
            wmn = x2n if opts["velocity"] == "exact" else lin((1 / h, x1n), (-1 / h, x1))
            fn = lin((-beta, wmn))
            dhn = lin((phi, dh), (1 - phi, lin((1 / h, wmn), (-1 / h, wm), (-w, fn), (w - 1, f), (-b, u_obs))))
            nxt = {"x1": x1n, "x2": x2n, "w_meas": wmn, "d_hat": dhn, "u_prev": cmd, "u_prev_sat": u_sat}
            exact_rows = []
            for row in rows:
                if not all(c.exact for c in row):  # pragma: no cover - the rows are rational by construction
                    raise CertificateFormatError("internal: a cell row is not exact")
                exact_rows.append([c.lo for c in row])
            cells.append(ExactCell(r, s, exact_rows, [nxt[k] for k in names] + [one]))
    return names, cells, {"sigma1": sig1, "sigma2": sig2}


# ---------------------------------------------------------------- exact linear algebra helpers
def _mm(a: Matrix, b: Matrix) -> Matrix:
    bt = mat_t(b)
    return [[sum((x * y for x, y in zip(r, c)), ZERO) for c in bt] for r in a]


def _abs(a: Matrix) -> Matrix:
    return [[abs(x) for x in r] for r in a]


def _add(*ms: Matrix) -> Matrix:
    return [[sum((m[i][j] for m in ms), ZERO) for j in range(len(ms[0][0]))] for i in range(len(ms[0]))]


def _sym(m: Matrix) -> bool:
    return all(m[i][j] == m[j][i] for i in range(len(m)) for j in range(len(m)))


def _rowsum_max(m: Matrix) -> Fraction:
    return max((sum(r, ZERO) for r in m), default=ZERO)


def _dec(x: Fraction) -> str:
    return fmt(x, 4)  # never float(): a bound of 100-digit entries overflows binary64


def _minus_shifted(D: Matrix, rho: Fraction) -> Matrix:
    """M = -(D + rho I): the decrease's matrix, the robustness term rho on the diagonal only (module docstring)."""
    return [[-D[a][c] - (rho if a == c else 0) for c in range(len(D))] for a in range(len(D))]


def _refuted(pd: Any, what: str) -> str:
    """The failure of an LDL^T test with its exact witness: v^T M v = d_k <= 0 (zhat = z / R, zbar = [zhat; 1])."""
    v = "[" + ", ".join(str(x) for x in pd.witness) + "]"
    return (f"pivot {pd.pivot} = {_dec(pd.value)} <= 0; witness v = {v} (scaled coordinates zhat = z / R) with "
            f"v^T M v = {_dec(pd.value)} <= 0, {what}")


def _parse_sq(raw: Any, where: str, size: int) -> Matrix:
    m = fmatrix(raw, where, max_rows=32, max_cols=32)
    if len(m) != size or any(len(r) != size for r in m):
        raise CertificateFormatError(f"{where}: must be {size} x {size}")
    return m


def _parse_vec(raw: Any, where: str, size: int) -> Vector:
    if not isinstance(raw, list) or len(raw) != size:
        raise CertificateFormatError(f"{where}: must be a list of {size} numbers")
    return [frac(x, f"{where}[{i}]") for i, x in enumerate(raw)]


# ---------------------------------------------------------------- the check
def check(cert: dict[str, Any], variables: dict[str, Matrix], margins: dict[str, Fraction]) -> CheckResult:
    """Every hypothesis of the sampled-data claim (module docstring), exactly."""
    from ppmc_verify.checker.ppmc import gainset_sha256

    from ppmc_verify.checker.domain import check_gainset

    rec = Recorder()
    gs = cert.get("gainset")
    if not isinstance(gs, dict):
        raise CertificateFormatError("certificate: gainset must be an object for a sampled certificate")
    check_gainset(gs)  # the gain-set format's domain rules (one line, exit 2)
    blk = cert.get("sampled")
    if not isinstance(blk, dict):
        raise CertificateFormatError("certificate: a 'sampled' certificate needs the 'sampled' object")
    opts = parse_options(blk.get("options"))
    sha = gainset_sha256(gs)
    rec("gainset hash", sha == cert.get("gainset_sha256"), f"SHA-256 of the gain set {sha[:12]}...")
    names, cells, sig = sampled_map(gs, blk.get("options"))
    n = len(names)
    N = n + 1
    rec("sigma1 + sigma2 > 0", sig["sigma1"] + sig["sigma2"] > 0,
        f"sigma1 = {_dec(sig['sigma1'])}, sigma2 = {_dec(sig['sigma2'])} on the asymptotic envelope: the QP (21) is "
        "feasible and the law's regions are the decision tree")
    rec("cover", True, "cells = law decision tree (s1 <= 0 | s1 >= 0 & s2 <= 0 | s1 >= 0 & s2 >= 0) x saturation "
        "branch (u >= i_max | |u| <= i_max | u <= -i_max): every state is in a cell (closed cells)")
    if blk.get("states") != names:
        raise CertificateFormatError(f"certificate: sampled.states = {safe(repr(blk.get('states')), 60)}: the options "
                                     f"give {names}")
    R = _parse_vec(blk.get("half_widths"), "sampled.half_widths", n)
    if not all(x > 0 for x in R):
        raise CertificateFormatError("certificate: sampled.half_widths must be > 0")
    S = R + [ONE]
    raw_cells = blk.get("cells")
    if not isinstance(raw_cells, list) or len(raw_cells) != len(cells):
        raise CertificateFormatError(f"certificate: sampled.cells must list the {len(cells)} cells")
    Phit: list[Matrix] = []
    rhat: list[Matrix] = []
    for c, (cell, raw) in enumerate(zip(cells, raw_cells)):
        if not isinstance(raw, dict) or raw.get("name") != cell.name:
            raise CertificateFormatError(f"certificate: sampled.cells[{c}] must be the cell {cell.name!r}")
        M = _parse_sq(raw.get("Phibar"), f"sampled.cells[{c}].Phibar", N)
        claimed = frac(raw.get("radius"), f"sampled.cells[{c}].radius")
        r = [[cell.Phibar[i][j].dist(M[i][j]) for j in range(N)] for i in range(N)]
        rmax = max(max(row) for row in r)
        rec(f"enclosure[{cell.name}]", rmax <= claimed and M[n] == [ZERO] * n + [ONE],
            f"max |Phi - Phitilde| <= {_dec(rmax)} (rigorous; stated radius {_dec(claimed)})")
        # scaled coordinates zhat = z / R: Phihat = S^-1 Phi S, rhat likewise
        Phit.append([[M[i][j] * S[j] / S[i] for j in range(N)] for i in range(N)])
        rhat.append([[claimed * S[j] / S[i] for j in range(N)] for i in range(N)])
    Ehat = [[[row[j] * S[j] for j in range(N)] for row in cell.rows] for cell in cells]
    # origin cell: Omega0/unsat has gamma = 0 exactly (all forms linear there)
    o = 0
    rec("origin cell", all(cells[o].Phibar[i][n].lo == 0 == cells[o].Phibar[i][n].hi for i in range(n))
        and all(row[n] > 0 for row in cells[o].rows),
        "Omega0/unsat contains the origin in its interior and its map is linear (gamma = 0 exactly)")
    q = frac(blk.get("roa_level"), "sampled.roa_level")
    rec("level q > 0", q > 0, f"q = {_dec(q)}")
    P: list[Matrix] = []
    for c, cell in enumerate(cells):
        key = f"P{c}"
        if key not in variables:
            raise CertificateFormatError(f"certificate: variables.{key} (V on cell {cell.name}) is missing")
        Pc = variables[key]
        if len(Pc) != N or any(len(r) != N for r in Pc):
            raise CertificateFormatError(f"certificate: variables.{key} must be {N} x {N}")
        rec(f"symmetric[P{c}]", _sym(Pc), "P_c = P_c^T")
        P.append(Pc)
    if cert.get("variant") == "common":
        rec("common", all(P[c] == P[0] for c in range(len(P))), "one quadratic V = z^T P z for every cell")
    rec("origin V", all(P[o][n][j] == 0 and P[o][j][n] == 0 for j in range(N)), "V on the origin cell has no affine "
        "or constant part (V(0) = 0)")
    Wd = blk.get("W")
    if not isinstance(Wd, dict):
        raise CertificateFormatError("certificate: sampled.W must be an object")
    for c, cell in enumerate(cells):
        if c == o:
            M = [[P[o][i][j] - (q if i == j else 0) for j in range(n)] for i in range(n)]
        else:
            k = len(cell.rows)
            W = _parse_sq(Wd.get(str(c)), f"sampled.W.{c}", k)
            rec(f"multipliers[W{c}]", _sym(W) and all(x >= 0 for r in W for x in r), "symmetric, entries >= 0")
            G = Ehat[c]
            GWG = _mm(_mm(mat_t(G), W), G)
            M = [[P[c][i][j] - GWG[i][j] - (q if (i == j and i < n) else 0) for j in range(N)] for i in range(N)]
        pd = is_positive_definite(M)
        rec(f"positivity[{cell.name}]", pd.ok, "V_c - q |z/R|^2 - (E zbar)^T W (E zbar) > 0" if pd.ok else
            _refuted(pd, "M = P_c - Ehat_c^T W_c Ehat_c - q diag(I, 0)" if c != o else "M = P_0[:n, :n] - q I"),
            None, None if pd.ok else [str(x) for x in pd.witness])
    # transitions
    raw_t = blk.get("transitions")
    if not isinstance(raw_t, list) or len(raw_t) > len(cells) ** 2:
        raise CertificateFormatError("certificate: sampled.transitions must be a list (one entry per cell pair)")
    seen: dict[tuple[int, int], dict[str, Any]] = {}
    for k, t in enumerate(raw_t):
        if not isinstance(t, dict) or type(t.get("from")) is not int or type(t.get("to")) is not int:
            raise CertificateFormatError(f"certificate: sampled.transitions[{k}] needs integer 'from', 'to'")
        pair = (t["from"], t["to"])
        if not all(0 <= i < len(cells) for i in pair) or pair in seen:
            raise CertificateFormatError(f"certificate: sampled.transitions[{k}]: pair {pair} out of range or repeated")
        want = {"lmi": set() if pair == (0, 0) else {"U", "mu"}, "infeasible": {"lambda", "nu"}}.get(t.get("kind"))
        if want is None:
            raise CertificateFormatError(f"certificate: sampled.transitions[{k}].kind = {safe(repr(t.get('kind')), 20)}: "
                                         "must be 'lmi' or 'infeasible'")
        odd = sorted(set(t) ^ (want | {"from", "to", "kind"}))
        if odd:
            raise CertificateFormatError(f"certificate: sampled.transitions[{k}] ({t['kind']}): key {safe(odd[0], 20)!r} "
                                         f"missing or not allowed (a {t['kind']} entry has {sorted(want) or 'no data'})")
        seen[pair] = t
    missing = [(i, j) for i in range(len(cells)) for j in range(len(cells)) if (i, j) not in seen]
    rec("transitions listed", not missing, "every pair (c, c') has a decrease LMI or an infeasibility proof" if not
        missing else f"pair {cells[missing[0][0]].name} -> {cells[missing[0][1]].name} has neither")
    rho_max = ZERO
    for (i, j), t in sorted(seen.items()):
        label = f"{cells[i].name}->{cells[j].name}"
        Ph, rh = Phit[i], rhat[i]
        G2 = _mm(Ehat[j], Ph)
        G2r = _mm(_abs(Ehat[j]), rh)  # |delta G2| <= |Ehat_j| rhat
        if t.get("kind") == "infeasible":
            G1 = Ehat[i] + [[(-ONE if c == m else ZERO) for c in range(n)] + [ONE] for m in range(n)] + \
                [[(ONE if c == m else ZERO) for c in range(n)] + [ONE] for m in range(n)]
            lam = _parse_vec(t.get("lambda"), f"transition {label} lambda", len(G1))
            nu = _parse_vec(t.get("nu"), f"transition {label} nu", len(G2))
            ok_sign = all(x >= 0 for x in lam + nu)
            wv = [sum((lam[a] * G1[a][c] for a in range(len(G1))), ZERO) + sum((nu[a] * G2[a][c] for a in range(len(G2))), ZERO)
                  for c in range(N)]
            unc = sum((sum((nu[a] * G2r[a][c] for a in range(len(G2))), ZERO) for c in range(N)), ZERO)
            bound = wv[n] + sum((abs(x) for x in wv[:n]), ZERO) + unc
            rec(f"infeasible[{label}]", ok_sign and bound < 0,
                f"no state of the box in {cells[i].name} maps into {cells[j].name}: Farkas bound {_dec(bound)} < 0"
                if ok_sign and bound < 0 else f"Farkas bound {_dec(bound)} (must be < 0, multipliers >= 0)")
            continue
        if t.get("kind") != "lmi":
            raise CertificateFormatError(f"certificate: transition {label}: kind must be 'lmi' or 'infeasible'")
        Pj, Pi = P[j], P[i]
        if i == o and j == o:
            if any(Ph[a][n] != 0 for a in range(n)):
                raise CertificateFormatError("certificate: the origin cell's stored map must be linear")
            A = [r[:n] for r in Ph[:n]]
            Ar = [r[:n] for r in rh[:n]]
            Pjn = [r[:n] for r in Pj[:n]]
            D = _add(_mm(_mm(mat_t(A), Pjn), A), [[-x for x in r[:n]] for r in Pi[:n]])
            aP = _abs(Pjn)
            B = _add(_mm(_mm(mat_t(_abs(A)), aP), Ar), _mm(_mm(mat_t(Ar), aP), _abs(A)), _mm(_mm(mat_t(Ar), aP), Ar))
        else:
            G1 = Ehat[i]
            k1_, k2_ = len(G1), len(G2)
            U = _parse_sq(t.get("U"), f"transition {label} U", k1_ + k2_)
            mu = _parse_vec(t.get("mu"), f"transition {label} mu", n)
            rec(f"multipliers[{label}]", _sym(U) and all(x >= 0 for r in U for x in r) and all(x >= 0 for x in mu),
                "U symmetric with entries >= 0, mu >= 0")
            G = G1 + G2
            D = _add(_mm(_mm(mat_t(Ph), Pj), Ph), [[-x for x in r] for r in Pi], _mm(_mm(mat_t(G), U), G))
            for m in range(n):  # box: 1 - zhat_m^2 >= 0
                D[n][n] += mu[m]
                D[m][m] -= mu[m]
            aP, aPh = _abs(Pj), _abs(Ph)
            B = _add(_mm(_mm(mat_t(aPh), aP), rh), _mm(_mm(mat_t(rh), aP), aPh), _mm(_mm(mat_t(rh), aP), rh))
            # S-procedure rows of c' move with Phi: G = [G1; G2 + dG2], |dG2| <= G2r
            aU = _abs(U)
            U12 = [r[k1_:] for r in aU[:k1_]]
            U22 = [r[k1_:] for r in aU[k1_:]]
            t1 = _mm(_mm(mat_t(_abs(G1)), U12), G2r)
            t2 = _mm(_mm(mat_t(_abs(G2)), U22), G2r)
            B = _add(B, t1, mat_t(t1), t2, mat_t(t2), _mm(_mm(mat_t(G2r), U22), G2r))
        rho = _rowsum_max(B)
        rho_max = max(rho_max, rho)
        M = _minus_shifted(D, rho)
        pd = is_positive_definite(M)
        rec(f"decrease[{label}]", pd.ok, f"-(D + rho I) > 0 with rho = {_dec(rho)} absorbing the enclosure"
            if pd.ok else _refuted(pd, f"M = -D(Phitilde) - rho I, rho = {_dec(rho)}"), None,
            None if pd.ok else [str(x) for x in pd.witness])
    notes = (f"domain: |{names[k]}| <= {_dec(R[k])}" for k in range(n))
    res = rec.result(kind="sampled", subject=options_text(gs, opts), sha256=sha, covers=COVERS,
                     notes=(f"roa_level q = {_dec(q)} (V <= q inside the box)", *notes,
                            f"largest robustness term rho = {_dec(rho_max)}",
                            "the map is the loop on the asymptotic envelope, reference at rest, no load"))
    return res


__all__ = ["check", "sampled_map", "series_enclosure", "Iv", "state_names", "parse_options", "VARIANTS", "COVERS"]
