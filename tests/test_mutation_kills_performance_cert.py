"""Kill tests for the exact check of the robust invariant ellipsoid E (issue 20, ppmc_verify/checker/performance_cert.py).

Independent references: e^{-x} by ``decimal`` at 50 digits; hand ellipsoids for ``_inside`` (max over
{z^T P z <= 1} of c^T z = sqrt(c^T P^-1 c), worked out by hand); the shipped certificate
certificates/paper-pmsm-performance.json, whose every record detail is written here from the rule in the module
docstring with the gain set's numbers (b = K_t/J, b_true = K_t/J_true, sigma_i^lo of (7), (11), the intersample
vertex forms, the S-procedure constant); edited copies of it, each refusal's record and one-line message written
from the rule; and, for the invariance test (i), the S-procedure matrix M of the module docstring re-derived here
from the map, with one multiplier tuned so that M is singular up to a chosen exact margin: just above (the proof
holds), just below (it fails) and just inside the map's own enclosure (some map in the enclosure breaks it, so
the checker must refuse).
"""

from __future__ import annotations

import copy
import decimal
import json
import math
from fractions import Fraction as F
from pathlib import Path

import pytest

from ppmc_verify.checker.discrete import Iv
from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.checker.performance_cert import COVERS, COVERS_FULL, _exp_hi, _inside, _mid, _rad, check, performance_map
from ppmc_verify.errors import CertificateFormatError

ROOT = Path(__file__).resolve().parents[1]
STATES = ["x1", "x2", "d_hat", "a"]  # exact velocity, no delay
INPUTS = ["s", "v", "alpha", "j", "q1", "q2", "cf"]  # cw = 0 with the exact velocity


def g6(x: F) -> str:
    return f"{float(x):.6g}"


@pytest.fixture(scope="module")
def doc():
    return json.loads((ROOT / "certificates" / "paper-pmsm-performance.json").read_text())


@pytest.fixture(scope="module")
def res(doc):
    return check_certificate(copy.deepcopy(doc))


def edited(doc, fn):
    d = copy.deepcopy(doc)
    fn(d)
    return d


def raises(d) -> str:
    with pytest.raises(CertificateFormatError) as e:
        check_certificate(d)
    return str(e.value)


def record(r, name):
    (c,) = [c for c in r.checks if c.name == name]
    return c


# ---------------------------------------------------------------------------------------------------- helpers

def test_exp_hi_is_a_tight_upper_bound_against_decimal():
    decimal.getcontext().prec = 50
    for x in (F(0), F(1, 3), F(5), F(5004, 5)):
        hi = _exp_hi(x)
        ref = (-decimal.Decimal(x.numerator) / decimal.Decimal(x.denominator)).exp()
        hid = decimal.Decimal(hi.numerator) / decimal.Decimal(hi.denominator)
        # outward rounding is absolute (the Taylor grid): tight relative to 1e-25 plus 1e-32 absolute
        assert ref <= hid <= ref * (1 + decimal.Decimal(10) ** -25) + decimal.Decimal(10) ** -32


def test_mid_and_rad_of_hand_intervals():
    f = [Iv(1, 3), Iv(F(-5, 2), F(1, 2)), Iv(7)]
    assert _mid(f) == [2, -1, 7]
    assert _rad(f) == [1, F(3, 2), 0]


def test_inside_on_hand_ellipsoids():
    I2 = [[F(1), F(0)], [F(0), F(1)]]
    c = [F(3), F(4)]  # max over the unit disc of 3 z1 + 4 z2 = 5
    assert _inside(I2, c, F(6)) == (True, "[[P, c], [c^T, r^2]] > 0: max_E c^T zeta < r = 6")
    assert _inside(I2, c, F(501, 100))[0]
    for r in (F(5), F(4)):  # on the boundary and outside: the last pivot r^2 - 25 <= 0
        assert _inside(I2, c, r) == (False, f"[[P, c], [c^T, r^2]] is not > 0 (pivot 2): max_E c^T zeta >= r = {r}")
    assert _inside(I2, c, F(0)) == (False, "the room r = 0 is not > 0")
    assert _inside(I2, [F(0), F(0)], F(-1, 2)) == (False, "the room r = -0.5 is not > 0")
    P = [[F(2), F(1)], [F(1), F(2)]]  # max of z1 over z^T P z <= 1 is sqrt((P^-1)_11) = sqrt(2/3) = 0.8165
    assert _inside(P, [F(1), F(0)], F(5, 6))[0]
    assert not _inside(P, [F(1), F(0)], F(4, 5))[0]
    assert not _inside(P, [F(-1), F(0)], F(4, 5))[0]


# ---------------------------------------------------------------------------------------------------- the shipped E

def hand_numbers(doc):
    g = doc["gainset"]
    pl, ct, ref = g["plant"], g["controller"], g["reference"]
    J, B, Kt = F(pl["J"]), F(pl["B"]), F(3, 2) * F(pl["n_p"]) * F(pl["psi_f"])
    Jt = (1 + F(pl["inertia_error"])) * J
    A, W = abs(F(ref["amplitude"])), abs(F(ref["omega"]))
    h = 1 / F(doc["sampled"]["options"]["rate_hz"])
    d0, d1 = F(g["disturbance"]["delta0"]), F(g["disturbance"]["delta1"])
    return dict(b=Kt / J, bt=Kt / Jt, beta=B / J, betat=B / Jt, A=A, W=W, h=h, d0=d0, d1=d1, L=F(ct["L"]),
                l1l2=F(ct["l1"]) * F(ct["l2"]), i_max=F(pl["i_max"]))


def test_the_shipped_certificate_record_by_record(doc, res):
    n = hand_numbers(doc)
    s = doc["sampled"]
    T0 = F(s["T0"])
    assert res.success and res.failing is None and res.witness is None
    assert res.kind == "sampled-performance" and res.covers == COVERS and res.sha256 == doc["gainset_sha256"]
    names = ["gainset hash", "symmetric[P]", "multipliers >= 0", "S-procedure constant", "invariance",
             "cell: s1 > 0 (C1 inactive)", "cell: s2 > 0 (C2 inactive)", "cell: |u0| < i_max (unsaturated)"] + [
        f"envelope[vertex {k}]" for k in range(4)]  # g1 in {0, h} x (c_p, c_u) in {(0, 0), (0, h^2/2)}
    assert [c.name for c in res.checks] == names and all(c.passed for c in res.checks)
    det = {c.name: c.detail for c in res.checks}
    assert det["gainset hash"] == f"SHA-256 of the gain set {doc['gainset_sha256'][:12]}..."
    assert det["symmetric[P]"] == "P = P^T"
    assert det["multipliers >= 0"] == "lambda, mu, nu, kappa >= 0"
    m = s["multipliers"]
    da = n["d0"] / F(s["half_widths"][3])
    c0 = 1 - F(m["lambda"]) - sum(F(x) for x in m["mu"]) - (F(m["nu"]) + F(m["kappa"])) * da * da
    assert det["S-procedure constant"] == f"1 - lambda - sum mu - (nu + kappa)(delta0/R_a)^2 = {g6(c0)} >= 0"
    inv = det["invariance"]
    head, tail = "M - rho I > 0 with rho = ", (" (the map's enclosure): E is invariant for every load in W and every "
                                              "reference term")
    assert inv.startswith(head) and inv.endswith(tail) and 0 < float(inv[len(head):-len(tail)]) < 1e-20
    # sigma_i^lo = l1 l2 p_inf + min(0, c_i) e^{-a T0} - eps(T0): c_i > 0 (a = 6 < l2), eps(T0) = 7990 e^{-1000.8} + 10
    for i, side in ((1, "p1"), (2, "p2")):
        sig = n["l1l2"] * F(doc["gainset"]["performance"][side]["p_inf"]) - n["d1"] / n["L"]
        assert det[f"cell: s{i} > 0 (C{i} inactive)"] == (f"sigma^lo = {g6(sig)} for t >= T0 = 0.834 s; [[P, c], "
                                                          f"[c^T, r^2]] > 0: max_E c^T zeta < r = {g6(sig)}")
    # u0 = -(k1 x1 + (k2 - beta) x2 - alpha - beta v + d_hat) / b: the reference part (|A| W^2 + beta |A| W) / b
    ref = (n["A"] * n["W"] ** 2 + n["beta"] * n["A"] * n["W"]) / n["b"]
    assert det["cell: |u0| < i_max (unsaturated)"] == (f"reference part {g6(ref)} A; [[P, c], [c^T, r^2]] > 0: "
                                                       f"max_E c^T zeta < r = {g6(n['i_max'] - ref)}")
    # vertex: x1 + g1 x2 + c_u (b_true u0 + a - alpha - beta_true v): alpha's coefficient c_u (b_true/b - 1),
    # v's c_u (b_true beta/b - beta_true) = 0; the remainder h^3/6 (delta1 + |A| W^3 + beta_true |A| W^2) off (0, 0, 0)
    rem = n["h"] ** 3 / 6 * (n["d1"] + n["A"] * n["W"] ** 3 + n["betat"] * n["A"] * n["W"] ** 2)
    cu = n["h"] ** 2 / 2 * abs(n["bt"] / n["b"] - 1) * n["A"] * n["W"] ** 2
    p_min = F(doc["gainset"]["performance"]["p1"]["p_inf"])
    for k, extra in enumerate((F(0), cu + rem, rem, cu + rem)):
        assert det[f"envelope[vertex {k}]"] == (f"|e| < min(p1_inf, p2_inf) = 0.1 rad; input and remainder part "
                                                f"{g6(extra)} rad; [[P, c], [c^T, r^2]] > 0: max_E c^T zeta < r = "
                                                f"{g6(p_min - extra)}")
    R = ", ".join(f"{float(F(x)):.4g}" for x in s["half_widths"])
    assert res.notes == ("T0 = 0.834 s; lambda = 0.99", f"states {STATES}, half-widths {R}", f"inputs {INPUTS}",
                         f"largest intersample input/remainder term {g6(cu + rem)} rad")
    assert res.message == "valid: all 12 checks passed exactly"
    assert res.subject == ("sampled loop of gain set 'paper-pmsm' at 1000 Hz, velocity exact, delay 0 samples, observer "
                           "euler fed saturated, current bound in the QP off, inertia mismatch on (true inertia "
                           "(1 + inertia_error) J)")
    assert T0 == F(417, 500)


def test_the_format_2_certificate_adds_the_transient(doc):
    d2 = json.loads((ROOT / "certificates" / "paper-pmsm-prescribed-performance.json").read_text())
    r = check_certificate(d2)
    assert r.success and r.covers == COVERS_FULL
    assert [c.name for c in r.checks][-4:] == ["transient: horizon", "transient: law modelled", "transient: envelope",
                                               "transient: handover Z_N in E"]
    t_N = F(d2["sampled"]["transient"]["t_N"])
    assert r.notes[-1].startswith(f"transient: handover at t_N = {g6(t_N)} s, worst envelope room ")
    assert len(r.notes) == 5 and r.notes[0] == "T0 = 0.834 s; lambda = 0.99"
    v1 = edited(d2, lambda d: (d["sampled"].__setitem__("format_version", 1), d["sampled"].pop("transient")))
    r1 = check_certificate(v1)
    assert r1.covers == COVERS and len(r1.notes) == 4 and len(r1.checks) == 12


# ---------------------------------------------------------------------------------------------------- refusals

def test_a_stale_hash_is_refused_by_name(doc):
    r = check_certificate(edited(doc, lambda d: d.__setitem__("gainset_sha256", "0" * 64)))
    assert not r.success and r.failing == "gainset hash"
    assert r.message == f"invalid: gainset hash: SHA-256 of the gain set {doc['gainset_sha256'][:12]}..."
    assert [c.name for c in r.checks if not c.passed] == ["gainset hash"]


def test_an_asymmetric_P_is_refused_by_name(doc):
    def fn(d):
        d["variables"]["P"][0][1] = str(F(d["variables"]["P"][0][1]) * (1 + F(1, 10 ** 9)))
    r = check_certificate(edited(doc, fn))
    assert r.failing == "symmetric[P]" and r.message == "invalid: symmetric[P]: P = P^T"


def test_a_negative_multiplier_is_refused_and_a_zero_one_is_allowed(doc):
    r = check_certificate(edited(doc, lambda d: d["sampled"]["multipliers"].__setitem__("nu", "-1/1000000000000")))
    assert r.failing == "multipliers >= 0" and r.message == "invalid: multipliers >= 0: lambda, mu, nu, kappa >= 0"
    r0 = check_certificate(edited(doc, lambda d: d["sampled"]["multipliers"]["mu"].__setitem__(1, "0")))
    assert record(r0, "multipliers >= 0").passed  # >= 0, not > 0


def test_the_S_procedure_constant_at_zero_and_below(doc):
    s = doc["sampled"]
    m = s["multipliers"]
    rest = sum(F(x) for x in m["mu"]) + (F(m["nu"]) + F(m["kappa"])) * (F(8000) / F(s["half_widths"][3])) ** 2
    r = check_certificate(edited(doc, lambda d: d["sampled"]["multipliers"].__setitem__("lambda", str(1 - rest))))
    c = record(r, "S-procedure constant")
    assert c.passed and c.detail == "1 - lambda - sum mu - (nu + kappa)(delta0/R_a)^2 = 0 >= 0"  # c0 = 0 exactly
    # a smaller R_a: (delta0/R_a)^2 = 4 makes the constant negative: 1 - lambda - sum mu - 4 (nu + kappa)
    r = check_certificate(edited(doc, lambda d: d["sampled"]["half_widths"].__setitem__(3, "4000")))
    c0 = 1 - F(m["lambda"]) - sum(F(x) for x in m["mu"]) - 4 * (F(m["nu"]) + F(m["kappa"]))
    assert c0 < 0 and r.failing == "S-procedure constant"
    assert r.message == f"invalid: S-procedure constant: 1 - lambda - sum mu - (nu + kappa)(delta0/R_a)^2 = {g6(c0)} >= 0"


def test_T0_zero_is_allowed_and_lowers_sigma(doc):
    r = check_certificate(edited(doc, lambda d: d["sampled"].__setitem__("T0", 0)))
    # eps(0) = delta0: sigma^lo = l1 l2 p_inf - delta0 = 10000 - 8000 (p_inf the binary64 0.1)
    sig = 100000 * F(0.1) - 8000
    c = record(r, "cell: s1 > 0 (C1 inactive)")
    assert c.detail.startswith(f"sigma^lo = {g6(sig)} for t >= T0 = 0 s; ")
    assert r.notes[0] == "T0 = 0 s; lambda = 0.99"


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.__setitem__("gainset", []),
     "certificate: gainset must be an object for a sampled-performance certificate"),
    (lambda d: d.pop("sampled"), "certificate: a 'sampled-performance' certificate needs the 'sampled' object"),
    (lambda d: d["sampled"].__setitem__("format_version", True), "certificate: sampled.format_version must be one of [1, 2]"),
    (lambda d: d["sampled"].__setitem__("format_version", 3), "certificate: sampled.format_version must be one of [1, 2]"),
    (lambda d: d["sampled"].__setitem__("transient", {}),
     "certificate: sampled.transient is required with format_version 2 and not allowed with 1"),
    (lambda d: d["sampled"].__setitem__("format_version", 2),
     "certificate: sampled.transient is required with format_version 2 and not allowed with 1"),
    (lambda d: d["sampled"].__setitem__("T0", "abc"), "sampled.T0 = 'abc': not a rational 'p/q' string"),
    (lambda d: d["sampled"].__setitem__("T0", "-1/2"), "certificate: sampled.T0 must be >= 0"),
    (lambda d: d["sampled"].__setitem__("inputs", INPUTS[:-1]),
     f"certificate: sampled.states/inputs must be {STATES} / {INPUTS} (the options and the gain set give these)"),
    (lambda d: d["sampled"]["options"].__setitem__("velocity", "backward_difference"),
     "certificate: sampled.states/inputs must be ['x1', 'x2', 'w_meas', 'd_hat', 'a'] / ['s', 'v', 'alpha', 'j', "
     "'q1', 'q2', 'cw', 'cf'] (the options and the gain set give these)"),
    (lambda d: d["sampled"].__setitem__("half_widths", "1234"), "certificate: sampled.half_widths must list 4 numbers"),
    (lambda d: d["sampled"].__setitem__("half_widths", ["1"] * 5), "certificate: sampled.half_widths must list 4 numbers"),
    (lambda d: d["sampled"]["half_widths"].__setitem__(2, "x"), "sampled.half_widths[2] = 'x': not a rational 'p/q' string"),
    (lambda d: d["sampled"]["half_widths"].__setitem__(1, 0), "certificate: sampled.half_widths must be > 0"),
    (lambda d: [r.append("0") for r in d["variables"]["P"]], "certificate: variables.P must be 4 x 4"),
    (lambda d: d["variables"]["P"].pop(), "certificate: variables.P must be 4 x 4"),
    (lambda d: d["variables"].__setitem__("P", [["1"] * 4] * 5), "certificate: variables.P must be 4 x 4"),
    (lambda d: d["variables"].__setitem__("Q", d["variables"].pop("P")), "certificate: variables.P must be 4 x 4"),
    (lambda d: d["sampled"]["multipliers"].__setitem__("rho", "0"),
     "certificate: sampled.multipliers must have lambda, mu, nu, kappa"),
    (lambda d: d["sampled"].__setitem__("multipliers", ["lambda", "mu", "nu", "kappa"]),
     "certificate: sampled.multipliers must have lambda, mu, nu, kappa"),
    (lambda d: d["sampled"]["multipliers"].__setitem__("kappa", "x"),
     "sampled.multipliers.kappa = 'x': not a rational 'p/q' string"),
    (lambda d: d["sampled"]["multipliers"]["mu"].pop(), "certificate: sampled.multipliers.mu must list 7 numbers (one per input)"),
    (lambda d: d["sampled"]["multipliers"].__setitem__("mu", "0" * 7),
     "certificate: sampled.multipliers.mu must list 7 numbers (one per input)"),
    (lambda d: d["sampled"]["multipliers"]["mu"].__setitem__(6, "x"),
     "sampled.multipliers.mu[6] = 'x': not a rational 'p/q' string"),
])
def test_malformed_blocks_one_line_each(doc, edit, message):
    assert raises(edited(doc, edit)) == message


def test_P_missing_is_a_format_error_not_a_crash(doc):
    from ppmc_verify.checker.dispatch import validate_schema

    variables, margins = validate_schema(doc)
    with pytest.raises(CertificateFormatError, match=r"^certificate: variables\.P must be 4 x 4$"):
        check(copy.deepcopy(doc), {k: v for k, v in variables.items() if k != "P"}, margins)


def test_a_tiny_envelope_has_no_room(doc):
    """p_inf below the remainder: r = p_min - extra < 0 at the vertices off (0, 0, 0)."""
    from ppmc_verify.checker.ppmc import gainset_sha256

    def fn(d):
        for side in ("p1", "p2"):
            d["gainset"]["performance"][side]["p_inf"] = 1e-7
        d["gainset_sha256"] = gainset_sha256(d["gainset"])
    r = check_certificate(edited(doc, fn))
    c = record(r, "envelope[vertex 2]")  # extra = rem = 2.09e-6 > 1e-7
    assert not c.passed and c.detail.endswith("is not > 0") and "; the room r = -" in c.detail


def test_sigma_lo_with_a_negative_coefficient(doc):
    """p1.a = 100 lies between l2 = 50 and l1 = 2000: c_1 = p0 (l1 l2 - (l1 + l2) a + a^2) < 0 enters sigma_1^lo
    as c_1 e^{-a T0} (7), (11); T0 = 1/20: e^{-5}; eps(T0) = 7990 e^{-60} + 10."""
    from ppmc_verify.checker.ppmc import gainset_sha256

    def fn(d):
        d["gainset"]["performance"]["p1"]["a"] = 100.0
        d["gainset_sha256"] = gainset_sha256(d["gainset"])
        d["sampled"]["T0"] = "1/20"
    r = check_certificate(edited(doc, fn))
    p1 = doc["gainset"]["performance"]["p1"]
    c1 = p1["p0"] * (100000 - 2050 * 100 + 100 ** 2)
    sig = 100000 * p1["p_inf"] + c1 * math.exp(-5) - 7990 * math.exp(-60) - 10
    d1 = record(r, "cell: s1 > 0 (C1 inactive)").detail
    assert d1.startswith("sigma^lo = ") and d1.split(" ")[2] and " for t >= T0 = 0.05 s; " in d1
    assert math.isclose(float(d1.split(" ")[2]), sig, rel_tol=1e-5) and 0 < sig < 9990
    d2 = record(r, "cell: s2 > 0 (C2 inactive)").detail  # p2.a = 6: c_2 > 0, no term
    assert math.isclose(float(d2.split(" ")[2]), 100000 * 0.1 - 10, rel_tol=1e-9)


# ---------------------------------------------------------------------------------------------------- (i) tuned

def _solve(A, b):
    """A^-1 b exactly (Gauss-Jordan; A positive definite here)."""
    n = len(A)
    M = [A[i][:] + [b[i]] for i in range(n)]
    for k in range(n):
        piv = M[k][k]
        M[k] = [x / piv for x in M[k]]
        for i in range(n):
            if i != k and M[i][k]:
                f = M[i][k]
                M[i] = [x - f * y for x, y in zip(M[i], M[k])]
    return [M[i][n] for i in range(n)]


@pytest.fixture(scope="module")
def tuned(doc):
    """M of the module docstring from the map (scaled coordinates), the largest mu_k's threshold (where M is
    singular), its null vector x and the largest drop of x^T M x over the map's enclosure (one vertex D)."""
    s = doc["sampled"]
    T0 = F(s["T0"])
    pm = performance_map(doc["gainset"], s["options"], T0)
    P = [[F(x) for x in r] for r in doc["variables"]["P"]]
    R = [F(x) for x in s["half_widths"]]
    mt = s["multipliers"]
    lam, nu, kap, mu = F(mt["lambda"]), F(mt["nu"]), F(mt["kappa"]), [F(x) for x in mt["mu"]]
    m, p = len(pm.states), len(pm.inputs)
    q = m + p
    S = R + [pm.bounds[k] for k in pm.inputs]
    Cm = [[(c.lo + c.hi) / 2 * S[j] / R[i] for j, c in enumerate(pm.succ[i])] for i in range(m)]
    Cr = [[(c.hi - c.lo) / 2 * S[j] / R[i] for j, c in enumerate(pm.succ[i])] for i in range(m)]
    v = [F(0)] * q
    v[3] = F(1)
    v[m] = pm.h * pm.bounds["s"] / R[3]  # (a + h s) / R_a = zhat_a + (h W_s / R_a) what_s
    PC = [[sum(P[i][k] * Cm[k][j] for k in range(m)) for j in range(q)] for i in range(m)]
    M = [[kap * v[i] * v[j] - sum(Cm[k][i] * PC[k][j] for k in range(m)) for j in range(q)] for i in range(q)]
    for i in range(m):
        for j in range(m):
            M[i][j] += lam * P[i][j]
    M[3][3] += nu
    for k in range(p):
        M[m + k][m + k] += mu[k]
    k = max(range(p), key=lambda i: mu[i])
    J = m + k
    rest = [i for i in range(q) if i != J]
    y = _solve([[M[i][j] for j in rest] for i in rest], [M[i][J] for i in rest])
    margin = M[J][J] - sum(M[i][J] * yi for i, yi in zip(rest, y))  # the Schur complement at J
    x = [F(0)] * q
    x[J] = F(1)
    for i, yi in zip(rest, y):
        x[i] = -yi
    Cx = [sum(Cm[i][j] * x[j] for j in range(q)) for i in range(m)]
    PCx = [sum(P[i][j] * Cx[j] for j in range(m)) for i in range(m)]
    D = [[Cr[i][j] * (1 if PCx[i] >= 0 else -1) * (1 if x[j] >= 0 else -1) for j in range(q)] for i in range(m)]
    Dx = [sum(D[i][j] * x[j] for j in range(q)) for i in range(m)]
    drop = 2 * sum(a * b for a, b in zip(PCx, Dx)) + sum(Dx[i] * P[i][j] * Dx[j] for i in range(m) for j in range(m))
    # rho of the docstring: the max row sum of |C|^T |P| r + r^T |P| |C| + r^T |P| r (r = the radii), and the
    # multiplier at which M - rho I is singular
    aPr = [[sum(abs(P[i][k]) * Cr[k][j] for k in range(m)) for j in range(q)] for i in range(m)]
    T1 = [[sum(abs(Cm[k][i]) * aPr[k][j] for k in range(m)) for j in range(q)] for i in range(q)]
    T3 = [[sum(Cr[k][i] * aPr[k][j] for k in range(m)) for j in range(q)] for i in range(q)]
    rho = max(sum(T1[i][j] + T1[j][i] + T3[i][j] for j in range(q)) for i in range(q))
    N = [[M[i][j] - (rho if i == j else 0) for j in range(q)] for i in range(q)]
    y = _solve([[N[i][j] for j in rest] for i in rest], [N[i][J] for i in rest])
    margin_rho = N[J][J] - sum(N[i][J] * yi for i, yi in zip(rest, y))
    return {"k": k, "threshold": mu[k] - margin, "drop": drop, "mu": mu, "M": M, "J": J, "rho": rho,
            "threshold_rho": mu[k] - margin_rho}


def _with_mu(doc, k, value):
    """mu_k := value rounded down to the grid 2^-250 (the certificate's 100-digit limit; 2^-250 << the drop)."""
    g = F(math.floor(value * 2 ** 250), 2 ** 250)
    return edited(doc, lambda d: d["sampled"]["multipliers"]["mu"].__setitem__(k, str(g)))


def test_invariance_at_a_tuned_multiplier(doc, tuned):
    k, th, drop = tuned["k"], tuned["threshold"], tuned["drop"]
    assert 0 < th < tuned["mu"][k] and drop > 0
    # just above: M > 0 with a margin far beyond the enclosure's effect -- the proof holds
    r = check_certificate(_with_mu(doc, k, th + 10 ** 6 * drop))
    assert r.success, r.message
    # just below: x^T M x < 0 at the midpoint map itself -- no proof, with an exact witness
    r = check_certificate(_with_mu(doc, k, th - drop))
    assert r.failing == "invariance" and r.message.startswith("invalid: invariance: M - rho I is not > 0 (pivot ")
    assert r.message.endswith("): no invariance proof") and len(r.witness) == 4 + 7
    w = [F(x) for x in r.witness]  # v^T (M - rho I) v = the pivot <= 0, rho < 1e-20 (the holds test)
    M = [row[:] for row in tuned["M"]]
    M[tuned["J"]][tuned["J"]] += F(math.floor((th - drop) * 2 ** 250), 2 ** 250) - tuned["mu"][k]
    assert sum(w[i] * M[i][j] * w[j] for i in range(11) for j in range(11)) <= F(1, 10 ** 20) * sum(x * x for x in w)
    # inside the enclosure: x^T M x = c drop > 0 at the midpoint, but the vertex map Cm + D gives
    # x^T M x = (c - 1) drop < 0, and the true map may be that one: the checker must refuse
    for c in (F(1, 2), 1 - F(1, 1024)):
        r = check_certificate(_with_mu(doc, k, th + c * drop))
        assert r.failing == "invariance", r.message


def test_invariance_decides_M_minus_rho_I_to_2_to_the_minus_240(doc, tuned):
    """The rule of (i) as documented: accept iff M - rho I > 0, rho the stated bound of the enclosure's effect:
    mu_k 2^-240 above / below the value where M - rho I is singular (rho's second-order term r^T |P| r here
    ~2^-214 in a row sum)."""
    k, th = tuned["k"], tuned["threshold_rho"]
    assert th > tuned["threshold"] and 0 < tuned["rho"] < F(1, 10 ** 20)
    head = "M - rho I > 0 with rho = "
    r = check_certificate(_with_mu(doc, k, th + F(1, 2 ** 240)))
    assert r.success and record(r, "invariance").detail.startswith(head + g6(tuned["rho"]) + " ")
    r = check_certificate(_with_mu(doc, k, th - F(1, 2 ** 240)))
    assert r.failing == "invariance"

