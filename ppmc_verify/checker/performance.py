"""Prescribed performance at the DSP rate (issue 22): the exact check of an actuator-authority counterexample.

The claim refuted: for the loop as it runs (any controller, any sample rate, delay, observer or velocity
option), with the gain set's reference theta_d(t) = A cos(Omega t), envelope (7) and initial state, for
**every** load in

    W = { T_L : |T_L(t)| <= J_true delta0,  |dT_L/dt| <= J_true delta1,  T_L(0) = 0 }

(Assumption 1's bounds on the load's acceleration T_L/J_true of the true rotor) the error e = theta - theta_d
stays in (-p1(t), p2(t)).  The counterexample is a piecewise linear T_L in W (rational knots, held constant
after the last one) and a time t*.  The proof uses only the plant (30) with the true inertia and |i_q| <= i_max
(the saturation of the q-axis current reference; the first-order current loop keeps it too):

    sigma w' = -beta sigma w + b sigma i - sigma T_L/J_true <= -beta sigma w + b i_max - alpha(t),
    alpha = sigma T_L / J_true,  beta = B/J_true,  b = K_t/J_true,  sigma = +1 (e pushed down) or -1 (up),

so by comparison sigma w <= v(t), sigma theta <= y(t) with v' = -beta v + b i_max - alpha, y' = v from the
initial state: explicit on every linear piece of alpha (module functions).  Then
sigma e(t*) = sigma theta(t*) - sigma theta_d(t*) <= y(t*) + |A|, and the claim is refuted if

    y(t*) + |A| + p_sigma(t*) < 0,   p_+ = p1, p_- = p2 (i.e. e(t*) < -p1(t*), resp. e(t*) > p2(t*)).

If moreover t* is past the last knot, v(t*) <= 0 and b i_max <= alpha_last, then v stays <= 0, y does not
increase and p_sigma does not increase, so the error is outside the envelope for **all** t >= t*.

Everything is rational from the gain set's numbers (binary64 values read exactly); e^{-x} is enclosed by the
checker's Taylor series with remainder after halving the argument (``exp_neg``).  Nothing of the writer's
floats is believed: only the knots, sigma and t* are read.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.discrete import TAYLOR_BITS, Iv, gainset_number, series_enclosure
from ppmc_verify.checker.exact import fmt
from ppmc_verify.checker.parse import frac
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.errors import CertificateFormatError

COVERS_AUTHORITY = ("the loop as it runs, whatever the controller, rate, observer, velocity or delay option: the "
                    "PMSM (30) with the true inertia and |i_q| <= i_max, the gain set's reference, envelope (7) and "
                    "initial state; under the stated load in W the error is outside the envelope at t*")
MAX_KNOTS = 64


def _round_out(x: Iv) -> Iv:
    s = 2 ** TAYLOR_BITS
    lo, hi = x.lo * s, x.hi * s
    return Iv(Fraction(lo.numerator // lo.denominator, s), Fraction(-((-hi.numerator) // hi.denominator), s))


def exp_neg(x: Fraction) -> Iv:
    """e^{-x} for rational x >= 0, enclosed: E_0(x / 2^k) by Taylor series with remainder, squared k times
    (outward rounded; positive intervals, so squaring is monotone)."""
    if x < 0:
        raise CertificateFormatError(f"exp_neg needs x >= 0, got {fmt(x)}")
    k = 0
    while x > 2 ** k:
        k += 1
    e = series_enclosure(x / 2 ** k, 0)
    for _ in range(k):
        e = _round_out(e * e)
    return Iv(max(e.lo, Fraction(0)), e.hi)


def plant_numbers(g: dict[str, Any]) -> dict[str, Fraction]:
    """J_true, beta = B/J_true, b_true = K_t/J_true, i_max, delta0, delta1 (exact, from the gain set's numbers)."""
    if not isinstance(g.get("plant"), dict) or g["plant"].get("model") != "pmsm":
        raise CertificateFormatError("gainset.plant.model must be 'pmsm' (the authority bound needs K_t and i_max)")
    n = lambda path: gainset_number(g, path)  # noqa: E731 - one gain-set reader for every checker kind
    J = n("plant.J")
    Jt = (1 + n("plant.inertia_error")) * J
    Kt = Fraction(3, 2) * n("plant.n_p") * n("plant.psi_f")
    return {"J_true": Jt, "beta": n("plant.B") / Jt, "b_true": Kt / Jt, "i_max": n("plant.i_max"),
            "delta0": n("disturbance.delta0"), "delta1": n("disturbance.delta1")}


def profile_in_W(knots: list[tuple[Fraction, Fraction]], J_true: Fraction, delta0: Fraction,
                 delta1: Fraction) -> tuple[bool, str]:
    """Exactly: T_L piecewise linear through ``knots`` (t_0 = 0 < t_1 < ..., held after the last) lies in W."""
    if not knots or knots[0] != (0, 0):
        return False, "the profile must start at (t, T_L) = (0, 0): T_L(0) = 0"
    for (ta, Ta), (tb, Tb) in zip(knots, knots[1:]):
        if not tb > ta:
            return False, f"knot times must increase strictly ({fmt(ta)} then {fmt(tb)})"
        if abs(Tb - Ta) > J_true * delta1 * (tb - ta):
            return False, (f"|dT_L/dt| = {float(abs(Tb - Ta) / (tb - ta)):.9g} on [{float(ta):.6g}, {float(tb):.6g}] s "
                           f"exceeds J_true delta1 = {float(J_true * delta1):.9g} N m/s")
    worst = max(abs(T) for _, T in knots)  # |T_L| of a piecewise linear function is largest at a knot
    if worst > J_true * delta0:
        return False, f"|T_L| reaches {float(worst):.9g} > J_true delta0 = {float(J_true * delta0):.9g} N m"
    return True, (f"T_L(0) = 0, |T_L| <= {float(worst):.9g} <= J_true delta0 = {float(J_true * delta0):.9g} N m, "
                  f"every slope within J_true delta1 = {float(J_true * delta1):.9g} N m/s (exact)")


def _piece(v0: Fraction, y0: Fraction, c0: Fraction, s: Fraction, beta: Fraction, tau: Fraction) -> tuple[Fraction, Fraction]:
    """Upper ends of v(tau), y(tau) for v' = -beta v + c0 - s tau, y' = v from (v0, y0); both increase with v0."""
    if tau == 0:
        return v0, y0
    if beta == 0:
        return v0 + c0 * tau - s * tau * tau / 2, y0 + v0 * tau + c0 * tau * tau / 2 - s * tau ** 3 / 6
    E = exp_neg(beta * tau)
    v = E * (v0 - c0 / beta - s / beta ** 2) + (c0 / beta - s * tau / beta + s / beta ** 2)
    y = (1 - E) * (v0 / beta - c0 / beta ** 2 - s / beta ** 3) + (y0 + c0 * tau / beta - s * tau * tau / (2 * beta)
                                                                   + s * tau / beta ** 2)
    return v.hi, y.hi


def authority_bound(g: dict[str, Any], knots: list[tuple[Fraction, Fraction]], sigma: int,
                    t_star: Fraction) -> tuple[Fraction, Fraction]:
    """Upper bounds (v(t*), y(t*)) of sigma w and sigma theta at t* for every input |i| <= i_max (module docstring)."""
    P = plant_numbers(g)
    beta, c, Jt = P["beta"], P["b_true"] * P["i_max"], P["J_true"]
    v, y = sigma * gainset_number(g, "initial.omega"), sigma * gainset_number(g, "initial.theta")
    pieces = list(zip(knots, knots[1:])) + [(knots[-1], None)]
    for (ta, Ta), nxt in pieces:
        if t_star <= ta:
            break
        alpha0 = sigma * Ta / Jt
        if nxt is None:
            s, tb = Fraction(0), t_star
        else:
            tb = min(nxt[0], t_star)
            s = sigma * (nxt[1] - Ta) / (nxt[0] - ta) / Jt
        v, y = _piece(v, y, c - alpha0, s, beta, tb - ta)
    return v, y


def verify_authority_counterexample(g: dict[str, Any], cx: dict[str, Any]) -> CheckResult:
    """Check an actuator-authority counterexample exactly: ``cx`` = {``load_profile`` [[t, T_L], ...] (rationals,
    ``"p/q"`` strings or numbers), ``sigma`` (+1: e below -p1, -1: e above p2), ``t_star``}."""
    rec = Recorder()
    prof = cx.get("load_profile")
    if not isinstance(prof, list) or not 1 <= len(prof) <= MAX_KNOTS or not all(
            isinstance(k, list) and len(k) == 2 for k in prof):
        raise CertificateFormatError(f"counterexample.load_profile must be a list of 1..{MAX_KNOTS} [t, T_L] pairs")
    knots = [(frac(t, "load_profile.t"), frac(T, "load_profile.T_L")) for t, T in prof]
    sigma = cx.get("sigma")
    if sigma not in (1, -1) or isinstance(sigma, bool):
        raise CertificateFormatError("counterexample.sigma must be 1 (e below -p1) or -1 (e above p2)")
    t_star = frac(cx.get("t_star"), "counterexample.t_star")
    P = plant_numbers(g)
    ok, detail = profile_in_W(knots, P["J_true"], P["delta0"], P["delta1"])
    rec("load in W", ok, detail)
    if not rec("t* > 0", t_star > 0, f"t* = {float(t_star):.9g} s"):
        return rec.result(kind="authority-counterexample", covers=COVERS_AUTHORITY)
    if ok:
        v, y = authority_bound(g, knots, sigma, t_star)
        side = "p1" if sigma == 1 else "p2"
        A = abs(gainset_number(g, "reference.amplitude"))
        p0, pinf, a = (gainset_number(g, f"performance.{side}.{k}") for k in ("p0", "p_inf", "a"))
        p_hi = p0 * exp_neg(a * t_star).hi + pinf
        bound = y + A + p_hi
        what = "e(t*) < -p1(t*)" if sigma == 1 else "e(t*) > p2(t*)"
        rec("outside the envelope at t*", bound < 0,
            f"sigma e(t*) <= {float(y + A):.9g} rad < -{side}(t*) >= -{float(p_hi):.9g} rad: {what}" if bound < 0 else
            f"the bound sigma theta(t*) + |A| + {side}(t*) = {float(bound):.6g} rad is not < 0 (no proof at this t*)")
        last_t, last_T = knots[-1]
        forever = t_star >= last_t and v <= 0 and P["b_true"] * P["i_max"] <= sigma * last_T / P["J_true"]
        note = ("for all t >= t*: the velocity bound stays <= 0 (b_true i_max <= the held load acceleration), so "
                "the error stays outside" if forever and bound < 0 else "at t* (not claimed for all later t)")
        return rec.result(kind="authority-counterexample", covers=COVERS_AUTHORITY, notes=(note,))
    return rec.result(kind="authority-counterexample", covers=COVERS_AUTHORITY)


__all__ = ["exp_neg", "plant_numbers", "profile_in_W", "authority_bound", "verify_authority_counterexample",
           "COVERS_AUTHORITY"]
