"""Rigorous verdicts of the gain conditions against an independent 60-digit reference (mpmath).

The gain sets are concentrated near the boundary of each condition: the disturbance (delta0,
delta1) is scaled to s* (1 - delta) with s* = inf_t lhs(t) / rhs(t) computed by the reference
and delta in +-1e-6 ... +-1e-14, so the relative margin at the worst t is about delta; plus
gain sets whose t -> inf limit is exactly 0 (dyadic numbers with l1 l2 p_inf = delta1 / L).
The condition's exponential sum is written here from the paper by hand, in Fractions.
"""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from fractions import Fraction

import mpmath
import numpy as np
import pytest

from mpref import RESOLUTION, mpq, reference_decision, reference_infimum
from ppmc_verify.checker import conditions as cc
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import default_gainset

BASE = default_gainset().normalised()
KEYS = ("17_1", "17_2", "sigma", "28_1", "28_2")
STRICT = {"17_1": False, "17_2": False, "sigma": False, "28_1": True, "28_2": True}


# ---------------------------------------------------------------- the conditions, by hand (paper (7), (11), (17), (25), (28))
def _F(x) -> Fraction:
    return Fraction(x)


def lhs_terms(g: dict, key: str) -> list[tuple[Fraction, Fraction]]:
    c = {k: _F(v) for k, v in g["controller"].items()}
    out = []
    idx = (1, 2) if key == "sigma" else (int(key[-1]),)
    for i in idx:
        p = g["performance"][f"p{i}"]
        p0, pinf, a = _F(p["p0"]), _F(p["p_inf"]), _F(p["a"])
        if key.startswith("28"):
            g1, g2 = c["k1"], c["k2"]
        else:
            g1, g2 = c["l1"] * c["l2"], c["l1"] + c["l2"]
        # g1 p + g2 p' + p'' with p = p0 e^{-a t} + p_inf
        out += [(p0 * (g1 - g2 * a + a * a), a), (g1 * pinf, Fraction(0))]
    return out


def eps_terms(g: dict) -> list[tuple[Fraction, Fraction]]:
    d0, d1, L = _F(g["disturbance"]["delta0"]), _F(g["disturbance"]["delta1"]), _F(g["controller"]["L"])
    return [(d0 - d1 / L, L), (d1 / L, Fraction(0))]


def m_mp(g: dict) -> mpmath.mpf:
    """m = 4 lambda_max(P_G) ||E_1||, P_G from scipy-free mpmath solving G^T P + P G = -I."""
    with mpmath.workdps(100):
        return _m_mp(g)


def _m_mp(g: dict) -> mpmath.mpf:
    c = {k: mpq(_F(v)) for k, v in g["controller"].items()}
    a, b = c["l1"] * c["l2"], c["l1"] + c["l2"]
    G = mpmath.matrix([[0, 1], [-a, -b]])
    # vec(G^T P + P G) = -vec(I): a 4x4 linear system
    M = mpmath.matrix(4, 4)
    for i in range(2):
        for j in range(2):
            for k in range(2):
                for l in range(2):
                    M[2 * i + j, 2 * k + l] = (G[k, i] if l == j else 0) + (G[l, j] if k == i else 0)
    rhs = mpmath.matrix([-1, 0, 0, -1])
    p = mpmath.lu_solve(M, rhs)
    P = mpmath.matrix([[p[0], p[1]], [p[2], p[3]]])
    lam = max(mpmath.eigsy(P)[0])
    return 4 * lam * mpmath.sqrt((a - c["k1"]) ** 2 + (b - c["k2"]) ** 2)


def rhs_factor(g: dict, key: str) -> mpmath.mpf:
    if key == "sigma":
        return mpmath.mpf(2)
    if key.startswith("28"):
        return 1 + m_mp(g)
    return mpmath.mpf(1)


def condition_ref(g: dict, key: str) -> str | None:
    """The reference decision of the condition (the rhs factor 1 + m enters as a 60-digit number)."""
    with mpmath.workdps(60):
        k = rhs_factor(g, key)
        # k is irrational for (28): carry it as a fraction with 60 digits (far below every margin tested)
        kq = Fraction(int(k * 10**55), 10**55) if key.startswith("28") else Fraction(int(k))
    terms = lhs_terms(g, key) + [(-kq * c, r) for c, r in eps_terms(g)]
    return reference_decision(terms, STRICT[key])


def scale_to_boundary(g: dict, key: str, delta: float) -> dict | None:
    """g with (delta0, delta1) scaled to s* (1 - delta): s* = inf_t lhs / (factor eps) by the reference."""
    with mpmath.workdps(40):
        lhs = [(mpq(c), mpq(r)) for c, r in lhs_terms(g, key)]
        eps = [(mpq(c), mpq(r)) for c, r in eps_terms(g)]
        k = rhs_factor(g, key)

        def ratio(t):
            return mpmath.fsum(c * mpmath.exp(-r * t) for c, r in lhs) / (k * mpmath.fsum(c * mpmath.exp(-r * t) for c, r in eps))

        rates = [r for _, r in lhs + eps if r > 0]
        ts = [mpmath.mpf(0)] + [mpmath.mpf("1e-6") / max(rates) * (mpmath.mpf(80) / min(rates) / (mpmath.mpf("1e-6") / max(rates))) ** (mpmath.mpf(j) / 400) for j in range(401)]
        vals = [ratio(t) for t in ts]
        j = min(range(len(vals)), key=lambda q: vals[q])
        best = vals[j]
        if 0 < j < len(ts) - 1:
            tmin = mpmath.findroot(lambda t: mpmath.diff(ratio, t), (ts[j - 1], ts[j + 1]), solver="anderson")
            best = min(best, ratio(tmin))
        lim_eps = sum((c for c, r in eps if r == 0), mpmath.mpf(0))
        if lim_eps > 0:
            best = min(best, sum((c for c, r in lhs if r == 0), mpmath.mpf(0)) / (k * lim_eps))
        if not best > 0:
            return None
        s = float(best * (1 - mpmath.mpf(delta)))
    out = copy.deepcopy(g)
    out["disturbance"]["delta0"] = g["disturbance"]["delta0"] * s
    out["disturbance"]["delta1"] = g["disturbance"]["delta1"] * s
    return out


def random_gainset(rng: np.random.Generator) -> dict:
    g = copy.deepcopy(BASE)
    f = np.exp(rng.uniform(-1.5, 1.5, size=8))
    c = g["controller"]
    c["k1"], c["k2"], c["l1"], c["l2"], c["L"] = (1600 * f[0], 80 * f[1], 2000 * f[2], 50 * f[3], 1200 * f[4])
    for i, q in ((1, 5), (2, 6)):
        g["performance"][f"p{i}"]["a"] = 6.0 * f[q]
    g["disturbance"]["delta1"] = 12000.0 * f[7]
    return g


def near_boundary_cases(n_per_key: int, seed: int) -> list[tuple[str, float, dict]]:
    rng = np.random.default_rng(seed)
    deltas = [s * 10.0**-e for e in (6, 8, 10, 12, 13, 14) for s in (1, -1)]
    out = []
    for key in KEYS:
        got = 0
        while got < n_per_key:
            d = deltas[int(rng.integers(len(deltas)))] if got >= 2 else (1e-13 if got == 0 else -1e-13)
            g = scale_to_boundary(random_gainset(rng), key, d)
            if g is not None:
                out.append((key, d, g))
                got += 1
    return out


# ---------------------------------------------------------------- the checker's decision of a single sum
def test_exp_bounds_enclose_mpmath() -> None:
    rng = np.random.default_rng(1)
    with mpmath.workdps(160):  # W = 384 bits needs more than 116 digits
        for _ in range(60):
            x = -Fraction(float(10 ** rng.uniform(-9, 4))).limit_denominator(10**12)
            for W in cc.PRECISIONS:
                lo, hi = cc.exp_bounds(x, W)
                e = mpmath.exp(mpq(x))
                assert mpq(lo) <= e <= mpq(hi)
                assert hi - lo <= Fraction(64, 1 << W)  # absolute width: a few units of 2^-W


def test_false_inputs_are_rejected() -> None:
    """Adversarial first: sums that are negative somewhere only just, or only at large t, are refuted."""
    # (e^{-t} - 1/2)^2 - 1e-30: negative only in a window of width ~1e-15 around ln 2
    tiny = Fraction(1, 10**30)
    d = cc.decide([(1, 2), (-1, 1), (Fraction(1, 4) - tiny, 0)], strict=False)
    assert d.status is Status.FAILS and d.witness_t is not None
    with mpmath.workdps(60):
        t = mpq(d.witness_t)
        assert mpmath.exp(-2 * t) - mpmath.exp(-t) + mpq(Fraction(1, 4) - tiny) < 0
    # positive on [0, 50], negative beyond: the tail must be seen (limit -1e-12)
    d = cc.decide([(1, Fraction(1, 10)), (-Fraction(1, 10**12), 0)], strict=False)
    assert d.status is Status.FAILS
    # zero at t = 0 exactly: >= holds, > fails with the witness t = 0
    assert cc.decide([(1, 6), (-1, 1200)], strict=False).status is Status.HOLDS
    d = cc.decide([(1, 6), (-1, 1200)], strict=True)
    assert d.status is Status.FAILS and d.witness_t == 0
    # the limit exactly 0, approached from below after a positive start
    d = cc.decide([(-1, 6), (2, 1200)], strict=False)
    assert d.status is Status.FAILS and d.witness_t is not None and d.witness_t > 0


def test_tangency_is_not_established() -> None:
    """(e^{-t} - 1/2)^2 >= 0 touches 0 at t = ln 2: no finite precision proves it, none refutes it."""
    d = cc.decide([(1, 2), (-1, 1), (Fraction(1, 4), 0)], strict=False)
    assert d.status is Status.NOT_ESTABLISHED and d.bits == cc.PRECISIONS[-1]
    assert d.lo <= 0 <= d.hi and d.hi - d.lo < Fraction(1, 10**90)
    with mpmath.workdps(60):
        assert mpq(d.t_lo) <= mpmath.log(2) <= mpq(d.t_hi)


def test_random_sums_against_the_reference() -> None:
    rng = np.random.default_rng(7)
    for _ in range(15):
        n = int(rng.integers(2, 5))
        terms = [(Fraction(float(rng.choice([-1, 1]) * 10 ** rng.uniform(-2, 3))), Fraction(float(10 ** rng.uniform(-1, 3))))
                 for _ in range(n)] + [(Fraction(float(rng.uniform(-50, 50))), Fraction(0))]
        ref = reference_infimum(terms)
        for strict in (False, True):
            d = cc.decide(terms, strict=strict)
            with mpmath.workdps(60):
                assert mpq(d.lo) - RESOLUTION * ref["scale"] <= ref["inf"] <= mpq(d.hi) + RESOLUTION * ref["scale"]
            want = reference_decision(terms, strict)
            if want is not None:
                assert d.status.value == want, (terms, strict, d)


# ---------------------------------------------------------------- gain sets at the boundary
def _rows_by_key(g: dict) -> dict[str, cc.Row]:
    res = cc.check_gainset_conditions(g)
    return {r.key: r for r in res.rows}


def test_near_boundary_gain_sets_never_contradict_the_reference(record_property) -> None:
    from ppmc_verify.theory.conditions import batch_params, check_conditions_batch
    from ppmc_verify.theory.gainset import gainset_from_dict
    from ppmc_verify.theory.model import build_model

    cases = near_boundary_cases(n_per_key=5, seed=11)
    flt = check_conditions_batch(batch_params([build_model(gainset_from_dict(g)) for _, _, g in cases]), confirm_band=None)
    undecided_ref = 0
    float_wrong = float_undecided = 0
    for j, (key, delta, g) in enumerate(cases):
        want = condition_ref(g, key)
        got = _rows_by_key(g)[key]
        if want is None:
            undecided_ref += 1
            continue
        fw = "holds" if flt[f"holds_{key}"][j] else "fails" if flt[f"fails_{key}"][j] else None
        float_wrong += fw is not None and fw != want
        float_undecided += fw is None
        # decided by the reference with a margin far above the checker's resolution: must agree
        assert got.status.value == want, (key, delta, got.detail)
        assert got.proof == {"holds": "proved", "fails": "refuted"}[want]
        if want == "fails":
            assert got.witness_t is not None
    assert undecided_ref == 0  # every |delta| >= 1e-14 is resolved by 60 digits
    # the float path (unconfirmed batch) on the same set: counted and shown, not asserted
    shown = f"float path on {len(cases)} near-boundary cases: {float_wrong} wrong, {float_undecided} undecided"
    record_property("float_path", shown)
    print(shown)


def test_limit_exactly_zero() -> None:
    """Dyadic gain sets with l1 l2 p_inf = delta1 / L: the (17) limit is exactly 0."""
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(8):
        g = copy.deepcopy(BASE)
        c = g["controller"]
        c["l1"], c["l2"], c["L"] = float(rng.integers(200, 4000)), float(rng.integers(8, 200)), float(2 ** int(rng.integers(8, 12)))
        pinf = 2.0 ** -int(rng.integers(2, 5))
        a = float(rng.integers(1, 40))
        for i in (1, 2):
            g["performance"][f"p{i}"].update({"p_inf": pinf, "a": a, "p0": float(rng.integers(1, 8))})
        g["disturbance"]["delta1"] = c["l1"] * c["l2"] * pinf * c["L"]
        g["disturbance"]["delta0"] = float(rng.choice([1.0, 100.0, 1e4, 1e6]))
        rows = _rows_by_key(g)
        for key in ("17_1", "17_2", "sigma"):
            terms = lhs_terms(g, key) + [(-(2 if key == "sigma" else 1) * c_, r) for c_, r in eps_terms(g)]
            assert sum(cc_ for cc_, r in terms if r == 0) == 0  # the construction: limit exactly 0
            want = reference_decision(terms, False)
            assert want is not None
            assert rows[key].status.value == want, (key, g, rows[key].detail)
            seen.add(want)
    assert seen == {"holds", "fails"}


def test_m_is_enclosed_and_P_G_solves_lyapunov() -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        g = random_gainset(rng)
        lo, hi = cc.m_bounds(cc.gain_data(g))
        with mpmath.workdps(100):
            m = m_mp(g)
            slack = m * mpmath.mpf(10) ** -90  # the reference's own rounding (LU and eigsy lose a few digits)
            assert mpq(lo) - slack <= m <= mpq(hi) + slack and hi - lo < Fraction(1, 10**40) * hi
        # python-control's float lyap stays a cross-check of the exact P_G (and of the float closed form)
        import control

        from ppmc_verify.theory.conditions import lyapunov_P_G

        l1, l2 = g["controller"]["l1"], g["controller"]["l2"]
        P = [[float(x) for x in r] for r in cc.P_G(Fraction(l1), Fraction(l2))]
        G = np.array([[0.0, 1.0], [-l1 * l2, -(l1 + l2)]])
        np.testing.assert_allclose(control.lyap(G.T, np.eye(2)), P, rtol=1e-8)
        np.testing.assert_allclose(lyapunov_P_G(l1, l2), P, rtol=1e-12)


def test_initial_state_exact() -> None:
    """x(0) = (theta - A, omega) exactly: theta_d'(0) = 0 (the float path has A w cos(pi/2) ~ 1e-15)."""
    g = copy.deepcopy(BASE)
    rows = _rows_by_key(g)
    assert rows["x0"].status is Status.HOLDS
    A = Fraction(g["reference"]["amplitude"])
    p1 = g["performance"]["p1"]
    # h1(0) = x1 + p1(0) = -A + p0 + p_inf: the point just outside C-bar
    g["initial"]["theta"] = float(A - Fraction(p1["p0"]) - Fraction(p1["p_inf"]))
    h1 = Fraction(g["initial"]["theta"]) - A + Fraction(p1["p0"]) + Fraction(p1["p_inf"])
    assert _rows_by_key(g)["x0"].status is (Status.HOLDS if h1 > 0 else Status.FAILS)


# ---------------------------------------------------------------- the pipeline's path, the bundle, check-cert
from typer.testing import CliRunner  # noqa: E402

from ppmc_verify.cli import app  # noqa: E402
from ppmc_verify.theory import rigorous as rg  # noqa: E402
from ppmc_verify.certificate.bundle import write_verdicts_bundle  # noqa: E402
from ppmc_verify.theory.conditions import batch_params, check_conditions, check_conditions_batch  # noqa: E402
from ppmc_verify.theory.gainset import gainset_from_dict  # noqa: E402
from ppmc_verify.theory.model import build_model  # noqa: E402

runner = CliRunner()


def _cli(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def _relative_margin_17(g: dict) -> mpmath.mpf:
    """The reference's relative margin of (17) i = 1 at its worst t: inf (lhs - eps) / eps(t*)."""
    terms = lhs_terms(g, "17_1") + [(-c, r) for c, r in eps_terms(g)]
    ref = reference_infimum(terms)
    with mpmath.workdps(60):
        t = ref["t"]
        eps = sum(mpq(c) * (mpmath.exp(-mpq(r) * t) if t is not None else (1 if r == 0 else 0)) for c, r in eps_terms(g))
        return ref["inf"] / eps


@pytest.mark.parametrize("delta", [1e-13, -1e-13])
def test_margin_1e13_decided_and_rechecked_by_check_cert(delta: float, tmp_path) -> None:
    g = scale_to_boundary(copy.deepcopy(BASE), "17_1", delta)
    rel = _relative_margin_17(g)
    assert 0.5e-13 < abs(rel) < 2e-13 and (rel > 0) == (delta > 0)  # the construction, per the reference
    gs = gainset_from_dict(g)
    report = check_conditions(build_model(gs), fixes=False)
    row = report.row("(17)", 1)
    # the float path cannot see a margin this close to its rounding level: its verdict is not the proof
    if delta > 0:
        assert row.status is Status.HOLDS and row.proof == "proved"
        assert Fraction(row.infimum_enclosure[0]) >= 0
    else:
        assert row.status is Status.FAILS and row.proof == "refuted" and row.witness_t is not None
        assert Fraction(row.infimum_enclosure[1]) < 0
        with mpmath.workdps(60):  # the witness, evaluated by the reference
            t = mpq(Fraction(row.witness_t))
            terms = lhs_terms(g, "17_1") + [(-c, r) for c, r in eps_terms(g)]
            assert mpmath.fsum(mpq(c) * mpmath.exp(-mpq(r) * t) for c, r in terms) < 0
    path = write_verdicts_bundle(tmp_path / "verdicts.json", gs, report)
    res = _cli("check-cert", str(path), "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    mine = {r["key"]: r for r in out["conditions"]["rows"]}
    assert mine["17_1"]["proof"] == ("proved" if delta > 0 else "refuted")
    assert all(set(r) >= {"status", "proof", "infimum_enclosure"} for r in out["conditions"]["rows"])
    text = _cli("check-cert", str(path)).output
    assert ("proved" if delta > 0 else "refuted") in text and "17_1" in text


def test_tampered_bundle_is_rejected(tmp_path) -> None:
    """Adversarial: a bundle claiming (17) holds for a gain set where it fails; and a hash for other gains."""
    g = scale_to_boundary(copy.deepcopy(BASE), "17_1", -1e-10)
    gs = gainset_from_dict(g)
    report = check_conditions(build_model(gs), fixes=False)
    path = write_verdicts_bundle(tmp_path / "v.json", gs, report)
    data = json.loads(path.read_text())
    for row in data["rows"]:
        if row["key"] == "17_1":
            assert row["status"] == "fails"
            row["status"], row["proof"] = "holds", "proved"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    res = _cli("check-cert", str(bad))
    assert res.exit_code == 1 and "17_1: stored holds, the checker finds fails" in res.output
    data = json.loads(path.read_text())
    data["gainset"]["controller"]["k1"] = 1601.0  # the hash no longer matches
    bad.write_text(json.dumps(data))
    assert _cli("check-cert", str(bad)).exit_code == 1
    data["format"] = "ppmc-verify/verdicts"
    data["rows"] = [{"key": "nonsense", "status": "holds"}]
    bad.write_text(json.dumps(data))
    assert _cli("check-cert", str(bad)).exit_code == 2


def test_check_json_rows_carry_proof_and_enclosure() -> None:
    res = _cli("check", "--no-lmi", "--json")
    rows = json.loads(res.output)["conditions"]
    for r in rows:
        assert r["proof"] in ("proved", "refuted", "not established")
        assert r["status"] in ("holds", "fails", "not established") and "margin" in r and "worst_t" in r
        lo, hi = (Fraction(x) for x in r["infimum_enclosure"])
        assert lo <= hi
        if r["margin"] is not None and r["equation"] != "initial":
            # the float margin lies in (or within float rounding of) the rigorous enclosure
            assert float(lo) - 1e-9 * abs(float(lo)) <= r["margin"] <= float(hi) + 1e-9 * abs(float(hi))


def test_pipeline_and_checker_agree_near_the_boundary() -> None:
    """The two rigorous implementations (arb balls; integers + fractions) and the confirmed batch."""
    cases = near_boundary_cases(n_per_key=2, seed=23)
    models = [build_model(gainset_from_dict(g)) for _, _, g in cases]
    out = check_conditions_batch(batch_params(models))
    for j, ((key, delta, g), model) in enumerate(zip(cases, models)):
        p = rg.prove_condition(model, key)
        c = _rows_by_key(g)[key]
        assert p.status is c.status and p.status is not Status.NOT_ESTABLISHED, (key, delta)
        assert max(p.lo, c.lo) <= min(p.hi, c.hi)  # the two enclosures intersect
        assert out[f"confirmed_{key}"][j]  # |relative margin| <= 1e-6 is inside the safety band ...
        assert out[f"holds_{key}"][j] == (p.status is Status.HOLDS)  # ... so the batch gives the proof
        assert out[f"fails_{key}"][j] == (p.status is Status.FAILS)


def test_float_farkas_evidence_is_not_a_refutation(monkeypatch) -> None:
    """A dual certificate that holds only to a float residual must give 'not established', labelled."""
    from pathlib import Path

    from ppmc_verify import lmi
    from ppmc_verify.lmi import diagnose
    from ppmc_verify.theory.pwa import load_pwa

    monkeypatch.setattr(diagnose, "_exact_farkas", lambda *a, **k: {"verified": False, "reason": "forced"})
    pwa = load_pwa(Path(__file__).resolve().parents[1] / "examples" / "pwa" / "spiral-quadrants-unstable.json")
    r = lmi.synthesize(pwa, multipliers="nonneg")
    assert r.status is Status.NOT_ESTABLISHED
    assert "float evidence only, not a proof" in r.message and "forced" in r.message
