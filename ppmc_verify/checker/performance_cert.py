"""Check a ``kind = "sampled-performance"`` certificate: a robust invariant set of the asymptotic loop (issue 22).

The claim certified.  The sampled loop exactly as ``simulate`` runs it (ZOH at the rate, the true inertia and
friction, the observer as discretised, the velocity and delay options), with the gain set's reference
theta_d = A cos(Omega t), its envelope (7) and **every** load in W (|T_L| <= J_true delta0,
|dT_L/dt| <= J_true delta1).  Let a = -T_L/J_true (the load's acceleration of the true rotor) and
zeta_k = [z_k; a(t_k)] with z the state of :mod:`ppmc_verify.checker.discrete` (x1 = e, x2 = e', (w_meas),
d_hat, (u_prev), (u_prev_sat)).  With E = {zeta : zhat^T P zhat <= 1}, zhat = zeta / R:

    if zeta_k is in E at a sample t_k >= T0, then zeta_j is in E for every later sample and
    -p1(t) < e(t) < p2(t) for every t >= t_k, at and between the samples.

Hypotheses checked here, exactly (``fractions``), on the map re-derived from the gain set:

(ii)  **E lies in the linear cell** Omega0/unsat for every t >= T0: with sigma_i(t) >= sigma_i^lo (bounded below
      for t >= T0 from (7) and (11)), max_E (-/+ E1^T x) < sigma_i^lo and max_E |u0| + (reference part) < i_max.
      Max over E of c^T zeta is sqrt(chat^T P^-1 chat); ``sqrt(.) < r`` is decided without roots as
      [[P, chat], [chat^T, r^2]] > 0 (exact LDL^T).  On Omega0/unsat the law (24) is u = u0 = -(k1 x1 + k2 x2m
      + f + d_hat)/b (no p_i there), so one period is *linear*:

          zeta+ = A zeta + B w,   w = [s, v, alpha, j, q1, q2, (cw), cf],  |w_i| <= W_i

      with the inputs w, their bounds W and the interval matrices A, B of :class:`~ppmc_verify.checker.period.PeriodMap`
      -- the one derivation of the period, which the transient uses with the whole law -- at u_sat = u_cmd = u0.
(i)   **invariance** (S-procedure): with lambda, mu_i, nu, kappa >= 0 and
          M = diag(lambda P + nu e_a e_a^T, diag(mu)) + kappa v v^T - [A B]^T P [A B]   (scaled coordinates),
      v^T [zhat; what] = (a + h s)/R_a, the checker proves M - rho I > 0 for the midpoint map (rho bounds the
      enclosure's effect, as in checker/discrete.py) and 1 - lambda - sum mu_i - (nu + kappa)(delta0/R_a)^2 >= 0.
      Then zeta in E, |a| <= delta0, |a+| <= delta0, |w_i| <= W_i imply zeta+ in E.
(iii) **inside the envelope, between samples too**: for tau in [0, h],
          e(t_k + tau) = x1 + g1 x2 + b_true (c_p u_prev_sat + c_u u0) + (c_p + c_u)(a - alpha - beta_true v) + r,
      with g1 in [0, h], c_p, c_u >= 0, c_p + c_u <= h^2/2 (c_p = 0 without delay) and
      |r| <= h^3/6 (delta1 + |A| Omega^3 + beta_true |A| Omega^2); the support of E is convex in these
      coefficients, so its maximum is at the vertices, each checked: max_E + input part + |r| < min(p1_inf, p2_inf).

Nothing of the writer's map is read: only P, R, T0 and the multipliers.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.discrete import Iv, parse_options
from ppmc_verify.checker.exact import ZERO, Matrix, fmt, is_positive_definite
from ppmc_verify.checker.parse import frac
from ppmc_verify.checker.period import PeriodMap
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.errors import CertificateFormatError

VARIANTS = ("ellipsoid",)
MULTIPLIERS = ("nonneg",)
FORMAT_VERSION = 2  # of the ``sampled`` block of this kind: 2 = E and the transient, 1 = E alone (partial)
FORMAT_VERSIONS = (1, 2)
COVERS = ("the sampled loop with the gain set's reference and envelope under every load in W, from the time T0 on: "
          "once [z; a] is in the ellipsoid E at a sample t_k >= T0 it stays in E, inside the linear cell "
          "Omega0/unsat, and -p1(t) < e(t) < p2(t) for all t >= t_k (at and between samples); the transient from the "
          "initial state to E is NOT part of this certificate")
COVERS_FULL = ("the sampled loop with the gain set's reference, envelope and initial state under every load in W: "
               "-p1(t) < e(t) < p2(t) for ALL t >= 0, at and between the samples (the transient from x(0) enclosed "
               "by exact zonotopes up to t_N >= T0 and handed over into the robust invariant ellipsoid E, which "
               "keeps it inside from t_N on)")


def _exp_hi(x: Fraction) -> Fraction:
    """An upper bound of e^{-x}, x >= 0."""
    from ppmc_verify.checker.performance import exp_neg

    return exp_neg(x).hi


class PerfMap:
    """The linear map of one period on Omega0/unsat with its exogenous inputs (module docstring), as interval forms
    over the variables [zeta; w]; ``rows`` are exact forms (cell tests), ``bounds`` the |w_i| <= W_i."""

    def __init__(self, states: list[str], inputs: list[str], bounds: dict[str, Fraction], succ: list[list[Iv]],
                 u0: list[Iv], s_rows: list[tuple[list[Fraction], Fraction]], vertices: list[tuple[list[Iv], Fraction]],
                 h: Fraction, consts: dict[str, Fraction]) -> None:
        self.states, self.inputs, self.bounds, self.succ, self.u0 = states, inputs, bounds, succ, u0
        self.s_rows, self.vertices, self.h, self.consts = s_rows, vertices, h, consts


def performance_map(gainset: dict[str, Any], raw_opts: Any, T0: Fraction) -> PerfMap:
    """The map on Omega0/unsat, the cell rows for t >= T0 and the intersample vertex functionals: the one period
    map of :class:`~ppmc_verify.checker.period.PeriodMap` with u_sat = u_cmd = u0 (the law there)."""
    pm = PeriodMap(gainset, raw_opts)
    cols = pm.states + pm.inputs
    succ = [pm.on_linear_cell(f) for f in pm.succ]
    u0 = [pm.u0[pm.V.index(v)] for v in cols]
    vertices = [(pm.on_linear_cell(f), r) for f, r in pm.vertices]
    # cell rows of Omega0 for t >= T0: s1 = E^T [x1, x2m] + sigma1 >= 0, s2 = -E^T [x1, x2m] + sigma2 >= 0, with
    # sigma_i(t) >= l1 l2 p_inf + min(0, c_i) e^{-a T0} - max_{t >= T0} eps(t), eps of (11) monotone in t
    (c_exp, c_inf, L) = pm.eps
    eps_hi = max(c_inf, c_exp * _exp_hi(L * T0) + c_inf)
    s_rows = []
    for row, sd in zip(pm.s_lin, pm.sides):
        form = pm.on_linear_cell(row)
        if any(x.lo != x.hi for x in form):  # pragma: no cover - E1 is rational
            raise CertificateFormatError("internal: a cell row is not exact")
        s_rows.append(([x.lo for x in form], sd["base"] + min(ZERO, sd["c"]) * _exp_hi(sd["a"] * T0) - eps_hi))
    consts = {"i_max": pm.i_max, "delta0": pm.delta0, "delta1": pm.delta1, "h": pm.h,
              "p_min": min(sd["p_inf"] for sd in pm.sides)}
    return PerfMap(pm.states, pm.inputs, pm.bounds, succ, u0, s_rows, vertices, pm.h, consts)


def _mid(f: list[Iv]) -> list[Fraction]:
    return [(x.lo + x.hi) / 2 for x in f]


def _rad(f: list[Iv]) -> list[Fraction]:
    return [(x.hi - x.lo) / 2 for x in f]


def _inside(P: Matrix, c: list[Fraction], r: Fraction) -> tuple[bool, str]:
    """max over {zhat^T P zhat <= 1} of chat^T zhat < r, i.e. r > 0 and [[P, c], [c^T, r^2]] > 0 (exact)."""
    if not r > 0:
        return False, f"the room r = {fmt(r)} is not > 0"
    n = len(P)
    Mb = [P[i][:] + [c[i]] for i in range(n)] + [c + [r * r]]
    pd = is_positive_definite(Mb)
    return pd.ok, ("[[P, c], [c^T, r^2]] > 0: max_E c^T zeta < r = " + fmt(r)) if pd.ok else (
        f"[[P, c], [c^T, r^2]] is not > 0 (pivot {pd.pivot}): max_E c^T zeta >= r = {fmt(r)}")


def check(cert: dict[str, Any], variables: dict[str, Matrix], margins: dict[str, Fraction]) -> CheckResult:
    """(i)-(iii) of the module docstring, exactly."""
    from ppmc_verify.checker.discrete import options_text
    from ppmc_verify.checker.domain import check_gainset
    from ppmc_verify.checker.ppmc import gainset_sha256

    rec = Recorder()
    gs = cert.get("gainset")
    if not isinstance(gs, dict):
        raise CertificateFormatError("certificate: gainset must be an object for a sampled-performance certificate")
    check_gainset(gs)
    blk = cert.get("sampled")
    if not isinstance(blk, dict):
        raise CertificateFormatError("certificate: a 'sampled-performance' certificate needs the 'sampled' object")
    version = blk.get("format_version")
    if version not in FORMAT_VERSIONS or isinstance(version, bool):
        raise CertificateFormatError(f"certificate: sampled.format_version must be one of {list(FORMAT_VERSIONS)}")
    if (version == 2) != ("transient" in blk):
        raise CertificateFormatError("certificate: sampled.transient is required with format_version 2 and not "
                                     "allowed with 1")
    opts = parse_options(blk.get("options"))
    sha = gainset_sha256(gs)
    rec("gainset hash", sha == cert.get("gainset_sha256"), f"SHA-256 of the gain set {sha[:12]}...")
    T0 = frac(blk.get("T0"), "sampled.T0")
    if T0 < 0:
        raise CertificateFormatError("certificate: sampled.T0 must be >= 0")
    pm = performance_map(gs, blk.get("options"), T0)
    if blk.get("states") != pm.states or blk.get("inputs") != pm.inputs:
        raise CertificateFormatError(f"certificate: sampled.states/inputs must be {pm.states} / {pm.inputs} (the "
                                     "options and the gain set give these)")
    m, p = len(pm.states), len(pm.inputs)
    R = blk.get("half_widths")
    if not isinstance(R, list) or len(R) != m:
        raise CertificateFormatError(f"certificate: sampled.half_widths must list {m} numbers")
    R = [frac(x, f"sampled.half_widths[{i}]") for i, x in enumerate(R)]
    if not all(x > 0 for x in R):
        raise CertificateFormatError("certificate: sampled.half_widths must be > 0")
    S = R + [pm.bounds[k] for k in pm.inputs]  # zhat = zeta / R, what = w / W
    P = variables.get("P")
    if P is None or len(P) != m or any(len(r) != m for r in P):
        raise CertificateFormatError(f"certificate: variables.P must be {m} x {m}")
    rec("symmetric[P]", all(P[i][j] == P[j][i] for i in range(m) for j in range(m)), "P = P^T")
    mult = blk.get("multipliers")
    if not isinstance(mult, dict) or set(mult) != {"lambda", "mu", "nu", "kappa"}:
        raise CertificateFormatError("certificate: sampled.multipliers must have lambda, mu, nu, kappa")
    lam, nu, kap = (frac(mult[k], f"sampled.multipliers.{k}") for k in ("lambda", "nu", "kappa"))
    if not isinstance(mult["mu"], list) or len(mult["mu"]) != p:
        raise CertificateFormatError(f"certificate: sampled.multipliers.mu must list {p} numbers (one per input)")
    mu = [frac(x, f"sampled.multipliers.mu[{i}]") for i, x in enumerate(mult["mu"])]
    rec("multipliers >= 0", all(x >= 0 for x in [lam, nu, kap, *mu]), "lambda, mu, nu, kappa >= 0")
    ia = pm.states.index("a")
    da = pm.consts["delta0"] / R[ia]
    c0 = 1 - lam - sum(mu, ZERO) - (nu + kap) * da * da
    rec("S-procedure constant", c0 >= 0, f"1 - lambda - sum mu - (nu + kappa)(delta0/R_a)^2 = {fmt(c0)} >= 0")
    # (i) invariance, scaled: C = S_zeta^-1 [A B] S
    Cm = [[x * S[j] / R[i] for j, x in enumerate(_mid(pm.succ[i]))] for i in range(m)]
    Cr = [[x * S[j] / R[i] for j, x in enumerate(_rad(pm.succ[i]))] for i in range(m)]
    q = m + p
    PC = [[sum((P[i][k] * Cm[k][j] for k in range(m)), ZERO) for j in range(q)] for i in range(m)]
    CPC = [[sum((Cm[k][i] * PC[k][j] for k in range(m)), ZERO) for j in range(q)] for i in range(q)]
    v = [ZERO] * q
    v[ia] = Fraction(1)
    if "s" in pm.inputs:  # delta1 = 0 (a constant load): no slope input, v = e_a
        v[m + pm.inputs.index("s")] = pm.h * pm.bounds["s"] / R[ia]
    M = [[-CPC[i][j] + kap * v[i] * v[j] for j in range(q)] for i in range(q)]
    for i in range(m):
        for j in range(m):
            M[i][j] += lam * P[i][j]
    M[ia][ia] += nu
    for k in range(p):
        M[m + k][m + k] += mu[k]
    aP = [[abs(x) for x in r] for r in P]
    aC = [[abs(x) for x in r] for r in Cm]
    # |d(C^T P C)| <= |C|^T |P| r + r^T |P| |C| + r^T |P| r, entrywise; rho = max row sum >= its 2-norm
    aPr = [[sum((aP[i][k] * Cr[k][j] for k in range(m)), ZERO) for j in range(q)] for i in range(m)]
    T1 = [[sum((aC[k][i] * aPr[k][j] for k in range(m)), ZERO) for j in range(q)] for i in range(q)]
    T3 = [[sum((Cr[k][i] * aPr[k][j] for k in range(m)), ZERO) for j in range(q)] for i in range(q)]
    rho = max(sum((T1[i][j] + T1[j][i] + T3[i][j] for j in range(q)), ZERO) for i in range(q))
    pd = is_positive_definite([[M[i][j] - (rho if i == j else 0) for j in range(q)] for i in range(q)])
    rec("invariance", pd.ok, f"M - rho I > 0 with rho = {fmt(rho)} (the map's enclosure): E is invariant for every "
        "load in W and every reference term" if pd.ok else f"M - rho I is not > 0 (pivot {pd.pivot}, value "
        f"{fmt(pd.value)}): no invariance proof", None, None if pd.ok else [str(x) for x in pd.witness])

    def scaled(form: list[Fraction]) -> tuple[list[Fraction], Fraction]:
        """(zeta part in scaled coordinates, worst input part sum |c_i| W_i)."""
        return [form[i] * R[i] for i in range(m)], sum((abs(form[m + k]) * pm.bounds[pm.inputs[k]]
                                                        for k in range(p)), ZERO)

    # (ii) the cell: s1, s2 > 0 and |u0| < i_max on E for every t >= T0
    for name, (row, sig) in zip(("s1 > 0 (C1 inactive)", "s2 > 0 (C2 inactive)"), pm.s_rows):
        cz, _ = scaled(row)
        ok, d = _inside(P, [-x for x in cz], sig)
        rec(f"cell: {name}", ok, f"sigma^lo = {fmt(sig)} for t >= T0 = {fmt(T0)} s; " + d)
    if any(x.lo != x.hi for x in pm.u0):  # pragma: no cover - u0 is rational by construction
        raise CertificateFormatError("internal: u0 is not exact")
    cz, wpart = scaled(_mid(pm.u0))
    ok, d = _inside(P, cz, pm.consts["i_max"] - wpart)
    rec("cell: |u0| < i_max (unsaturated)", ok, f"reference part {fmt(wpart)} A; " + d)
    # (iii) the envelope at and between the samples
    worst = ZERO
    for k, (form, r) in enumerate(pm.vertices):
        if any(x.lo != x.hi for x in form):  # pragma: no cover - the vertex coefficients are rational
            raise CertificateFormatError("internal: an intersample functional is not exact")
        cz, wpart = scaled(_mid(form))
        extra = wpart + r
        worst = max(worst, extra)
        ok, d = _inside(P, cz, pm.consts["p_min"] - extra)
        rec(f"envelope[vertex {k}]", ok, f"|e| < min(p1_inf, p2_inf) = {fmt(pm.consts['p_min'])} rad; input and "
            f"remainder part {fmt(extra)} rad; " + d)
    notes = (f"T0 = {fmt(T0)} s; lambda = {fmt(lam)}", f"states {pm.states}, half-widths "
             + ", ".join(fmt(x, 4) for x in R), f"inputs {pm.inputs}",
             f"largest intersample input/remainder term {fmt(worst)} rad")
    if version == 2:
        from ppmc_verify.checker.transient import check_transient

        tr = check_transient(rec, gs, blk.get("options"), P, R, T0, blk["transient"])
        if "t_N" in tr:
            notes += (f"transient: handover at t_N = {fmt(tr['t_N'])} s, worst envelope room {float(tr['worst_room']):.6g}"
                      f" rad, {tr['generators']} generators at t_N, A = {float(tr['A']):.4g}, Q = {float(tr['Q']):.4g}",)
    return rec.result(kind="sampled-performance", subject=options_text(gs, opts), sha256=sha,
                      covers=COVERS_FULL if version == 2 else COVERS, notes=notes)


__all__ = ["check", "performance_map", "PerfMap", "VARIANTS", "COVERS", "COVERS_FULL", "FORMAT_VERSION", "FORMAT_VERSIONS"]
