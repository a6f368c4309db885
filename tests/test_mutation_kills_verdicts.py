"""Mutation testing of verdicts.py (issue 20): the rules, fed hand-built stage results, against hand-written outcomes.

Each test reads one rule of the module docstring (or docs/json-contract.md for the JSON shape) and states, by hand,
what the rule says for inputs chosen so that every branch decides differently.  The stage results are stand-ins
(real ConditionResult rows, SimpleNamespace for the rest) so the tests are fast and exact.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from ppmc_verify import verdicts as V
from ppmc_verify.errors import InputError
from ppmc_verify.status import Status
from ppmc_verify.theory.conditions import ConditionResult

H, F, N, S = Status.HOLDS, Status.FAILS, Status.NOT_ESTABLISHED, Status.SKIPPED


def _row(eq: str, i: int | None, st: Status, **kw) -> ConditionResult:
    return ConditionResult(equation=eq, i=i, status=st, **kw)


def _cond(*rows: ConditionResult, x0: bool = True, m: float = 2.0) -> SimpleNamespace:
    return SimpleNamespace(rows=tuple(rows), x0_in_C_bar=x0, m=m)


def _init(name: str, value: float, refuted: bool = False) -> ConditionResult:
    enc = (f"{value - 0.5}", f"{value - 0.25}") if refuted else None
    return _row("initial", None, F if refuted else H, name=name, value=value,
                proof="refuted" if refuted else "proved", infimum_enclosure=enc)


def _synth(st: Status, margin: float | None = 0.5, message: str = "msg") -> SimpleNamespace:
    return SimpleNamespace(status=st, margin=margin, message=message, success=st is H)


# --------------------------------------------------------------------------- gates, the JSON shape


def test_resolve_gates_words() -> None:
    assert V.resolve_gates(None) == (V.PERFORMANCE,)  # the default is the design gate
    assert V.resolve_gates([]) == (V.PERFORMANCE,)
    assert V.resolve_gates(["ALL"]) == V.CLAIMS
    assert V.resolve_gates([" theorem 1 "]) == ("Theorem 1",)
    assert V.resolve_gates(["CERTIFICATE"]) == ("Certificate",)
    # repeated words add each claim once, in the order given
    assert V.resolve_gates(["theorem 2", "all"]) == ("Theorem 2",) + tuple(c for c in V.CLAIMS if c != "Theorem 2")
    assert V.resolve_gates(["Theorem 1", "Theorem 1"]) == ("Theorem 1",)
    # ``available``: a gate names only claims the command decides
    assert V.resolve_gates(["all"], available=("Theorem 1", "Theorem 2")) == ("Theorem 1", "Theorem 2")
    assert V.resolve_gates(["design"], available=("Theorem 1",)) == ()
    with pytest.raises(InputError) as e:
        V.resolve_gates(["theorem 3"], available=("Theorem 1", "Theorem 2"))
    assert str(e.value) == "--gate = 'theorem 3': must be design, all or a claim name (Theorem 1, Theorem 2)"


def test_verdict_json_shape() -> None:
    """docs/json-contract.md: name/claim, status, holds, reason, margin/evidence, parts; the set adds ``verdict``."""
    part = V.Verdict(claim="p", status=F, reason="r2")
    v = V.Verdict(claim="c", status=H, reason="r", evidence="e", parts=(part,))
    assert v.to_dict() == {"name": "c", "claim": "c", "status": "holds", "holds": True, "reason": "r", "margin": "e",
                           "evidence": "e", "parts": [{"name": "p", "claim": "p", "status": "fails", "holds": False,
                                                       "reason": "r2", "margin": "", "evidence": "", "parts": []}]}
    vs = V.Verdicts(items=(v, V.Verdict(claim="d", status=N, reason="x")))
    assert vs.to_dict() == {"verdict": "not established", "verdicts": [v.to_dict(), vs["d"].to_dict()]}
    assert len(vs) == 2 and [x.claim for x in vs] == ["c", "d"] and not vs.success
    assert [x.claim for x in vs.gated(["d", "zzz"])] == ["d"]
    assert [x.claim for x in vs.only("d", "c")] == ["d", "c"]
    assert V.Verdicts(items=(v,)).success and V.Verdicts(items=(v,)).status is H
    with pytest.raises(KeyError):
        vs["zzz"]


# --------------------------------------------------------------------------- Theorem 1


def test_theorem1_reasons_and_parts() -> None:
    r1 = _row("(17)", 1, H, margin=0.5, relative_margin=0.25, worst_t=math.inf, detail="d1")
    r2 = _row("(17)", 2, H, margin=0.75, worst_t=0.002, detail="d2")
    init = (_init("h1(0) [rad]", 1.0), _init("h2(0) [rad]", 2.0))
    v = V.theorem1(_cond(r1, r2, *init))
    assert v.status is H and v.claim == "Theorem 1"
    assert v.reason.startswith("(17) holds for i = 1, 2 on [0, ∞) and the initial state lies in C̄")
    assert v.evidence == "(17), i = 1: margin 0.5, relative 0.25, as t → ∞"  # the smallest margin decides
    assert [p.claim for p in v.parts] == ["(17), i = 1", "(17), i = 2", "x(0) ∈ C̄ (h1, h2, φ1, ψ1 > 0 at t = 0)"]
    assert v.parts[1].evidence == "(17), i = 2: margin 0.75, at t = 0.002 s" and v.parts[0].reason == "d1"
    assert v.parts[2].status is H and v.parts[2].evidence == "h1(0) = 1, h2(0) = 2"
    assert v.parts[2].reason == "x(0) lies in C̄: Theorem 1 applies from the initial state"

    bad = V.theorem1(_cond(r1, _row("(17)", 2, F, margin=-1.0, detail="sigma_2 < 0"), *init))
    assert bad.status is F and bad.reason == "(17) fails for i = 2; sigma_2 < 0"
    assert bad.evidence == "(17), i = 2: margin -1"
    und = V.theorem1(_cond(r1, _row("(17)", 2, N, margin=0.0), *init))
    assert und.status is N and und.reason == "(17) is not established for i = 2"  # the trailing "; " is stripped
    # an undecided row is never said to fail, beside a failing one
    mixed = V.theorem1(_cond(_row("(17)", 1, N, margin=0.0), _row("(17)", 2, F, margin=-1.0), *init))
    assert mixed.status is F and mixed.reason == "(17) fails for i = 2; (17) is not established for i = 1"

    out = V.theorem1(_cond(r1, r2, _init("h1(0) [rad]", 1.0), _init("phi1(0) [-]", -0.5), x0=False))
    assert out.status is N and out.parts[2].status is N
    assert out.parts[2].reason == "x(0) lies outside C̄: Theorem 1 does not apply from it"
    assert out.reason.endswith("(only Theorem 2's finite-time entry covers it): phi1(0) = -0.5.")
    assert out.evidence == "(17), i = 1: margin 0.5, relative 0.25, as t → ∞"
    none = V.theorem1(_cond(r1, r2, x0=False))
    assert none.reason.endswith(": no initial-condition rows.")
    assert V.theorem1(V.Missing("conditions stage failed: boom")).reason == "conditions stage failed: boom"
    assert V.theorem1(None).reason == "the conditions stage was not run"


def test_theorem1_fails_at_t0_only_on_a_refuted_negative_h() -> None:
    r = _row("(17)", 1, H, margin=0.5)
    h1 = _init("h1(0) [rad]", -1.0, refuted=True)  # enclosure [-1.5, -1.25] < 0
    v = V.theorem1(_cond(r, h1, x0=False))
    assert v.status is F and v.evidence == "witness t = 0: h1(0) = -1"
    assert v.reason.startswith("e(0) is outside the envelope at t = 0 (h1(0) = -1 < 0, exactly)")
    assert "(17): holds)." in v.reason and len(v.parts) == 2
    h2 = _init("h2(0) [rad]", -1.0, refuted=True)
    assert V.theorem1(_cond(r, h2, x0=False)).status is F
    # φ1(0) < 0 only takes x(0) out of C̄; a refuted h1 whose enclosure reaches 0 is no witness; nor an unproved one
    assert V.theorem1(_cond(r, _init("phi1(0) [-]", -1.0, refuted=True), x0=False)).status is N
    touching = _row("initial", None, F, name="h1(0) [rad]", value=-1.0, proof="refuted", infimum_enclosure=("-1", "0"))
    assert V.theorem1(_cond(r, touching, x0=False)).status is N
    unproved = _row("initial", None, F, name="h1(0) [rad]", value=-1.0, proof="not established",
                    infimum_enclosure=("-2", "-1"))
    assert V.theorem1(_cond(r, unproved, x0=False)).status is N
    no_enclosure = _row("initial", None, F, name="h1(0) [rad]", value=-1.0, proof="refuted")
    assert V.theorem1(_cond(r, no_enclosure, x0=False)).status is N
    # a failing (17) keeps its own verdict (its witness) before the t = 0 one
    assert V.theorem1(_cond(_row("(17)", 1, F, margin=-1.0), h1, x0=False)).reason.startswith("(17) fails for i = 1")


# --------------------------------------------------------------------------- (29), the loop's hypotheses


def test_loop_hypotheses_by_variant() -> None:
    sig = _row("sigma-sum", None, F, margin=-0.5, witness_t="0.0016")
    c17 = _row("(17)", 2, H, margin=0.5)
    cond = _cond(sig, c17)
    assert V.loop_hypotheses(None, "restricted-jr") == () and V.loop_hypotheses(cond, None) == ()
    assert V.loop_hypotheses(V.Missing("x"), "restricted-jr") == ()
    pd = V.loop_hypotheses(cond, "restricted-pd")
    assert [h.claim for h in pd] == ["hypothesis sigma-sum"]  # the PD multipliers need no cell membership
    assert pd[0].status is F and pd[0].evidence == "sigma-sum: margin -0.5"
    assert pd[0].reason == "the QP (21) feasible for all t: the loop is the PWA system (26)-(27); witness t = 1.6 ms"
    jr = V.loop_hypotheses(cond, "restricted-jr")
    assert [h.claim for h in jr] == ["hypothesis sigma-sum", "hypothesis (17), i = 2"]
    assert jr[1].reason == "σ_i ≥ 0 for the J&R S-procedure cells of (29b)" and jr[1].status is H
    # no witness time on a holding row, nor on a failing row without one
    assert "witness" not in V.loop_hypotheses(_cond(_row("sigma-sum", None, F)), "restricted-pd")[0].reason
    assert V.loop_hypotheses(_cond(_row("sigma-sum", None, F, witness_t="x")), "restricted-pd")[0].reason.endswith(
        "witness t = ?")


def test_lmi_29_rule() -> None:
    assert V.lmi_29(None) == V.Verdict(claim="(29)", status=N, reason="the LMIs (29) were not solved")
    assert V.lmi_29({}).reason == "the LMIs (29) were not solved"
    ok = V.lmi_29({"restricted-jr": _synth(H, 0.5, "jr ok"), "restricted-pd": _synth(H, 0.25, "pd ok")})
    assert ok == V.Verdict(claim="(29)", status=H, reason="certified by restricted-jr (jr ok)",
                           evidence="normalised margin 0.5")
    # a certified variant counts only with its hypotheses: J&R rests on (17), PD does not
    c17_fails = _cond(_row("sigma-sum", None, H, margin=1.0), _row("(17)", 2, F, margin=-1.0, witness_t="0.002"))
    pd = V.lmi_29({"restricted-jr": _synth(H, 0.5, "jr ok"), "restricted-pd": _synth(H, 0.25, "pd ok")}, c17_fails)
    assert pd.status is H and pd.reason == "certified by restricted-pd (pd ok)" and pd.evidence == "normalised margin 0.25"
    only_jr = V.lmi_29({"restricted-jr": _synth(H, 0.5), "restricted-pd": _synth(F)}, c17_fails)
    assert only_jr.status is N and only_jr.claim == "(29)"
    assert only_jr.reason == "certified by restricted-jr, but the hypothesis (17), i = 2 fails (witness t = 2 ms) for the loop"
    assert only_jr.evidence == "normalised margin 0.5" and [p.claim for p in only_jr.parts] == [
        "hypothesis sigma-sum", "hypothesis (17), i = 2"]
    sig_fails = _cond(_row("sigma-sum", None, F, margin=-1.0))
    both = V.lmi_29({"restricted-jr": _synth(H, 0.5), "restricted-pd": _synth(H, 0.25)}, sig_fails)
    assert both.status is N and both.reason.startswith("certified by restricted-jr, restricted-pd, but the hypothesis "
                                                       "sigma-sum fails for the loop")
    # nothing certified
    fails = V.lmi_29({"restricted-jr": _synth(F, message="jr infeasible"), "literal": _synth(H),
                      "restricted-pd": _synth(F, message="pd infeasible")})
    assert fails == V.Verdict(claim="(29)", status=F,
                              reason="no admissible variant is feasible: restricted-jr: jr infeasible; restricted-pd: "
                                     "pd infeasible")
    assert V.lmi_29({"restricted-pd": _synth(F, message="pd infeasible")}).reason == \
        "no admissible variant is feasible: restricted-pd: pd infeasible"
    und = V.lmi_29({"restricted-jr": _synth(F), "restricted-pd": _synth(N)})
    assert und == V.Verdict(claim="(29)", status=N, reason="no admissible variant certified; a solve gave no usable answer")
    assert V.lmi_29({"common": _synth(H)}).status is N  # no admissible variant was solved at all


def _outcome(st: Status, variant: str | None, check_ok: bool | None, *, ub: dict | None = None,
             results: dict | None = None, conditions=None) -> SimpleNamespace:
    check = None if check_ok is None else SimpleNamespace(success=check_ok, message="checked: " + str(check_ok))
    data = {"normalised_margin": 0.25, **({"ultimate_bound": ub} if ub is not None else {})}
    return SimpleNamespace(status=st, message="outcome message", variant=variant, results=results or {},
                           certificate=SimpleNamespace(data=data) if variant else None, check=check,
                           conditions=conditions)


def test_certificate_rule_parts_and_evidence() -> None:
    res = {"restricted-jr": _synth(H, 0.25, "solved"), "literal": _synth(F, None, "infeasible")}
    v = V.certificate(_outcome(H, "restricted-jr", True, ub={"e_bound_rad": 16.7}, results=res))
    assert v.status is H and v.claim == "Certificate"
    assert v.reason == "LMIs (29) certified (restricted-jr) and the written certificate passed the exact rational check."
    assert v.evidence == "normalised margin 0.25; ultimate bound |e| ≤ 16.7 rad"
    assert [(p.claim, p.status, p.reason, p.evidence) for p in v.parts] == [
        ("(29), restricted-jr", H, "solved", "normalised margin 0.25"), ("(29), literal", F, "infeasible", ""),
        ("exact check of the written certificate", H, "checked: True", "")]
    assert V.certificate(_outcome(H, "restricted-jr", True, ub={})).evidence == "normalised margin 0.25"
    rejected = V.certificate(_outcome(H, "restricted-jr", False))
    assert rejected.status is N and rejected.reason == "outcome message"
    assert rejected.parts[-1] == V.Verdict(claim="exact check of the written certificate", status=F, reason="checked: False")
    unchecked = V.certificate(_outcome(N, None, None))
    assert unchecked.parts[-1] == V.Verdict(claim="exact check of the written certificate", status=N,
                                            reason="no certificate to check")
    assert unchecked.evidence == "" and unchecked.reason == "outcome message"
    common = V.certificate(_outcome(H, "common", True))
    assert common.reason == ("the common certificate passed the exact check, but that variant does not establish (29) "
                             "(admissible: restricted-jr, restricted-pd).")
    assert common.evidence == "normalised margin 0.25"
    assert V.certificate(_outcome(H, "common", True), admissible=("common",)).status is H
    assert V.certificate(V.Missing("certify failed")).reason == "certify failed"
    assert V.certificate(None).reason == "the certificate stage was not run"


def test_certificate_names_a_failed_hypothesis() -> None:
    c17 = _cond(_row("sigma-sum", None, H, margin=1.0), _row("(17)", 1, F, margin=-1.0, witness_t="0.001"))
    o = _outcome(H, "restricted-jr", True, ub={"e_bound_rad": 16.7}, conditions=c17)
    v = V.certificate(o)
    assert v.status is N
    assert "but its hypothesis (17), i = 1 fails (witness t = 1 ms), so where it fails" in v.reason
    assert v.evidence == "normalised margin 0.25; ultimate bound of (27), not the loop's |e| ≤ 16.7 rad"
    assert [p.claim for p in v.parts][-2:] == ["hypothesis sigma-sum", "hypothesis (17), i = 1"]
    # the conditions given explicitly win over the outcome's; a PWA file (admissible=None) has no loop hypotheses
    ok = _cond(_row("sigma-sum", None, H, margin=1.0), _row("(17)", 1, H, margin=1.0))
    assert V.certificate(o, conditions=ok).status is H
    assert V.certificate(o, admissible=None).status is H and len(V.certificate(o, admissible=None).parts) == 1


# --------------------------------------------------------------------------- Theorem 2


def test_theorem2_reasons() -> None:
    h29 = V.Verdict(claim="(29)", status=H, reason="certified", evidence="normalised margin 0.5")
    n29 = V.Verdict(claim="(29)", status=N, reason="not solved")
    f29 = V.Verdict(claim="(29)", status=F, reason="infeasible")
    r1, r2 = _row("(28)", 1, H, margin=0.5), _row("(28)", 2, H, margin=0.25)
    v = V.theorem2(_cond(r1, r2), h29)
    assert v.status is H and v.claim == "Theorem 2" and v.evidence == "(28), i = 2: margin 0.25"
    assert v.reason.startswith("(28) holds for i = 1, 2 on [0, ∞) and the LMIs (29) have an exactly checked certificate")
    assert [p.claim for p in v.parts] == ["(28), i = 1", "(28), i = 2", "(29)"]
    assert v.parts[2] == V.Verdict(claim="(29)", status=H, reason="certified", evidence="normalised margin 0.5")
    bad = _row("(28)", 2, F, margin=-1.0, fix={"L_min": 3.0, "m_max": 1.5})
    f = V.theorem2(_cond(r1, bad, m=2.0), h29)
    assert f.status is F and f.evidence == "(28), i = 2: margin -1"
    assert f.reason == ("(28) fails for i = 2 with the smallest admissible m = 2 (it would hold with L ≥ 3 or m ≤ 1.5, "
                        "others fixed); certificate for (29): holds.")
    assert V.theorem2(_cond(r1, r2), f29).status is F  # (29) refuted: Theorem 2's LMIs have no solution
    n = V.theorem2(_cond(r1, r2), n29)
    assert n.status is N and n.reason == "(28) holds; the certificate of (29) does not establish it (not established): not solved"
    und = V.theorem2(_cond(r1, _row("(28)", 2, N, margin=0.0)), h29)
    assert und.status is N and und.reason == "(28): not established" and und.evidence == "(28), i = 2: margin 0"
    miss = V.theorem2(V.Missing("no conditions"), h29)
    assert miss.status is N and miss.reason == "no conditions" and miss.parts == (h29,)


def test_fix_text_takes_the_strictest_limit() -> None:
    rows = [_row("(28)", 1, F, fix={"L_min": 2.0, "delta0_max": 0.5, "zz": 1.0}),
            _row("(28)", 2, F, fix={"L_min": 3.0, "delta0_max": 0.25, "m_max": None})]
    assert V._fix_text(rows) == " (it would hold with L ≥ 3 or δ0 ≤ 0.25 or zz 1, others fixed)"
    assert V._fix_text([_row("(28)", 1, F)]) == ""


# --------------------------------------------------------------------------- Simulation


def _run(*, diverged=False, violation=0.0, entry=0.01, inside=False, d_ok=True, dd_ok=True, metrics=True):
    import numpy as np

    t = np.linspace(0, 1, 3)
    m = SimpleNamespace(diverged=diverged, diverged_at=0.5, first_entry_time=entry, starts_inside=inside,
                        violation_fraction=violation, max_violation=0.125, d_within_delta0=d_ok, d_dot_within_delta1=dd_ok)
    # e = 0 inside -p1 < e < p2 with p1 = 1, p2 = 0.5: the clearance is 0.5 rad
    return SimpleNamespace(metrics=m if metrics else None, t=t, e=np.zeros_like(t), p1=np.ones_like(t),
                           p2=np.full_like(t, 0.5), message="run message")


def test_simulation_reasons_parts_and_evidence() -> None:
    good = {c: _run() for c in ("I", "II", "III")}
    v = V.simulation(good)
    assert v.status is H and v.evidence == "min envelope clearance 0.5 rad (Case I)"
    assert v.reason == ("PPMC in Cases I–III (sampled-data, true inertia, saturation): no divergence, envelope entered "
                        "and never left after entry.")
    assert [(p.claim, p.status, p.reason, p.evidence) for p in v.parts][0] == (
        "Case I", H, "entered the envelope and never left it after entry", "min envelope clearance 0.5 rad")
    f = V.simulation({"I": _run(diverged=True), "II": _run(violation=0.25), "III": _run(entry=None)})
    assert f.status is F and f.reason == ("PPMC: Case I: diverged at t = 0.5 s; Case II: left the envelope (0.25 of "
                                          "samples, worst 0.125 rad); Case III: never entered the envelope.")
    assert [p.status for p in f.parts] == [F, F, F] and f.parts[1].reason.startswith("left the envelope")
    assert V.simulation({"I": _run(entry=None, inside=True)}).status is H  # started inside: no entry needed
    a = V.simulation({"I": _run(d_ok=False), "II": _run(dd_ok=False), "III": _run()})
    assert a.status is H and a.reason.endswith(" Assumption 1 (|d| ≤ δ0, |ḋ| ≤ δ1) was exceeded in Case(s) I, II.")
    miss = V.simulation({"I": V.Missing("run failed"), "II": _run(metrics=False), "III": _run()})
    assert miss.status is N and miss.reason == "PPMC runs missing: Case I: run failed; Case II: no metrics (run message)"
    assert miss.parts[0] == V.Verdict(claim="Case I", status=N, reason="run failed")
    assert miss.parts[1] == V.Verdict(claim="Case II", status=N, reason="no metrics: run message")
    assert miss.evidence == "min envelope clearance 0.5 rad (Case III)"
    # the validation parts and the claim's reason with them
    ok = SimpleNamespace(status=H, message="every judged sample agrees")
    bad = SimpleNamespace(status=F, message="a run disagrees: it oscillates")
    w = V.simulation(good, ok, bad)
    assert w.status is F and w.reason == (
        "PPMC kept the envelope in Cases I–III, but certificate validation: continuous loop, continuous-time "
        "certificate: every judged sample agrees [holds]; sampled loop, discrete-time certificate: a run disagrees: "
        "it oscillates [fails]")
    assert w.parts[-1] == V.Verdict(claim="validation by simulation, sampled loop, discrete-time certificate", status=F,
                                    reason="a run disagrees: it oscillates")
    h = V.simulation(good, ok)
    assert h.status is H and h.reason.endswith(
        " Certificate validation: continuous loop, continuous-time certificate: every judged sample agrees [holds]")
    m = V.simulation(good, None, V.Missing("stage failed"))
    assert m.status is N and m.parts[-1] == V.Verdict(
        claim="validation by simulation, sampled loop, discrete-time certificate", status=N,
        reason="not available (stage failed)")
    assert V.simulation(None).reason == "the simulation stage was not run"


# --------------------------------------------------------------------------- sampled stability, performance


def test_sampled_data_evidence_and_parts() -> None:
    orbit = {"kind": "periodic orbit", "period": 6, "verified": True, "inside_envelope": False,
             "amplitude": {"e": 0.03, "current": 10.0}}
    cx = SimpleNamespace(check=None, certificate=None, counterexample=orbit, roa_level=None, message="orbit found")
    v = V.sampled_data(None, [("own", cx)])
    assert v.claim == V.SAMPLED_STABILITY and v.reason == "own: orbit found"
    assert v.evidence == "periodic orbit, period 6, |e| <= 0.03 rad, |i| <= 10 A, not inside the envelope"
    assert "|i| <= 10 A, inside the envelope" in V.sampled_data(
        None, [("own", SimpleNamespace(**{**vars(cx), "counterexample": {**orbit, "inside_envelope": True}}))]).evidence
    cert = SimpleNamespace(check=SimpleNamespace(success=True), certificate={}, counterexample=None, roa_level=0.125,
                           message="certified")
    c = V.sampled_data(None, [("own", cert)])
    assert c.status is H and c.evidence == "discrete certificate, roa_level 0.125 in its box"
    assert c.parts == (V.Verdict(claim="own", status=H, reason="certified"),)
    # a certificate that is None, or a check without one, proves nothing; an unverified orbit refutes nothing
    assert V.sampled_data(None, [("own", SimpleNamespace(**{**vars(cert), "certificate": None}))]).status is N
    unverified = SimpleNamespace(**{**vars(cx), "counterexample": {**orbit, "verified": False}})
    assert V.sampled_data(None, [("own", unverified)]).status is N
    nothing = V.sampled_data(None, None)
    assert nothing.status is N and nothing.reason == ("the sampled verdict stage was not run; per-mode spectral "
                                                      "radii are neither a proof nor a counterexample")
    assert V.sampled_data(None, []).reason == ("the sampled-data verdict stage did not run; per-mode spectral radii are "
                                               "neither a proof nor a counterexample")
    assert V.sampled_data(None, V.Missing("boom")).reason.startswith("boom; ")
    rows = (SimpleNamespace(mode="active", configuration="full", spectral_radius=1.25, critical_period=0.5),
            SimpleNamespace(mode="active", configuration="ideal", spectral_radius=0.5, critical_period=0.5))
    info = V.sampled_data(SimpleNamespace(rows=rows), [("own", cert)]).parts[-1]
    assert info == V.Verdict(claim="active mode, full implementation (information)", status=S,
                             reason="per-mode spectral radius: neither a proof nor a counterexample for the switched loop",
                             evidence="spectral radius 1.25, critical period 0.5 s")
    assert len(V.sampled_data(SimpleNamespace(rows=rows), None).parts) == 1
    assert V.sampled_data(V.Missing("x"), None).parts == ()


def test_performance_rule() -> None:
    auth = SimpleNamespace(holds=True, message="authority ok", b_i_max=2.5, worst_load=1.5)
    cert = SimpleNamespace(certificate={"valid": True, "covers": "all t >= 0"}, counterexample=None, authority=auth,
                           reason="certified")
    v = V.performance(cert)
    assert v.status is H and v.claim == V.PERFORMANCE and v.reason == "certified" and v.evidence == ""
    assert v.parts == (V.Verdict(claim="actuator authority", status=H, reason="authority ok",
                                 evidence="b_true i_max = 2.5 vs delta0 = 1.5 rad/s^2"),)
    weak = SimpleNamespace(holds=False, message="too weak", b_i_max=1.0, worst_load=1.5)
    cx = SimpleNamespace(certificate=None, counterexample={"verified": True, "t_star": 0.25, "t_exit": 0.5},
                         authority=weak, reason="refuted")
    f = V.performance(cx)
    assert f.status is F and f.parts[0].status is F
    assert f.evidence == "envelope violation under a load in W: e(t) outside from t* = 0.25 s (simulated exit at 0.5 s)"
    assert V.performance(SimpleNamespace(**{**vars(cert), "certificate": {"valid": False}})).status is N
    assert V.performance(SimpleNamespace(**{**vars(cx), "counterexample": {**cx.counterexample, "verified": False}})
                         ).status is N
    assert V.performance(None).reason == "the prescribed performance stage was not run"
    assert V.performance(V.Missing("skipped: no load set")).reason == "skipped: no load set"


# --------------------------------------------------------------------------- evaluate, from_check, exit codes


def test_evaluate_uses_the_certificate_before_the_lmis() -> None:
    c = _cond(_row("(17)", 1, H, margin=1.0), _row("(28)", 1, H, margin=1.0), _row("sigma-sum", None, H, margin=1.0))
    lmi = {"restricted-pd": _synth(H, 0.5, "pd ok")}
    vs = V.evaluate(conditions=c, lmi=lmi)
    assert vs["Theorem 2"].status is H and vs["Theorem 2"].parts[-1].reason == "certified by restricted-pd (pd ok)"
    assert vs["Certificate"] == V.Verdict(claim="Certificate", status=N, reason="no certificate file was produced "
                                          "(the LMIs were solved without export)")
    o = _outcome(N, None, None)
    vs2 = V.evaluate(conditions=c, certify=o, lmi=lmi)  # a certify outcome decides (29) even with LMI results
    assert vs2["Certificate"].reason == "outcome message" and vs2["Theorem 2"].status is N
    assert V.evaluate(conditions=c, certify=V.Missing("skip"), lmi=lmi)["Theorem 2"].status is H
    assert V.evaluate(conditions=c)["Certificate"].reason == "the certificate stage was not run"


def _check(st, *, failing="", witness=(), mineig=None, subject="", checks=()):
    return SimpleNamespace(status=st, failing=failing, witness=list(witness), min_eigenvalue=mineig, message="m",
                           subject=subject, checks=[SimpleNamespace(name=n, passed=p, detail=d) for n, p, d in checks])


def test_from_check_evidence() -> None:
    v = V.from_check(_check(F, failing="(29a) T > 0", witness=("1", "2", "3", "4", "5"), mineig=-0.25,
                            subject="f.json", checks=[("a", True, "ok"), ("b", False, "no")]))["Certificate"]
    assert v.status is F and v.reason == "m -- f.json"
    assert v.evidence == "first failing check: (29a) T > 0; witness 1, 2, 3, 4 …; min eigenvalue -0.25"
    assert v.parts == (V.Verdict(claim="a", status=H, reason="ok"), V.Verdict(claim="b", status=F, reason="no"))
    assert V.from_check(_check(F, witness=("1", "2")))["Certificate"].evidence == "witness 1, 2"
    assert V.from_check(_check(F, witness=("1", "2", "3", "4")))["Certificate"].evidence == "witness 1, 2, 3, 4"
    assert V.from_check(_check(F, failing="x"))["Certificate"].evidence == "first failing check: x"
    ok = V.from_check(_check(H, failing="x", mineig=1.0), claim="Sampled")
    assert ok["Sampled"].status is H and ok["Sampled"].evidence == "" and ok["Sampled"].reason == "m"
    assert V.from_check(_check(S))["Certificate"].status is N  # no status of the checker's: nothing is established


def test_evaluate_hands_every_stage_to_its_rule() -> None:
    sig_fails = _cond(_row("(17)", 1, H, margin=1.0), _row("(28)", 1, H, margin=1.0),
                      _row("sigma-sum", None, F, margin=-1.0))
    lmi = {"restricted-pd": _synth(H, 0.5, "pd ok")}
    # Theorem 2's (29) from the LMIs rests on the loop hypotheses of these conditions: sigma-sum fails here
    assert V.evaluate(conditions=sig_fails, lmi=lmi)["Theorem 2"].status is N
    o = _outcome(H, "restricted-pd", True)  # the outcome carries no conditions: evaluate's decide
    assert V.evaluate(conditions=sig_fails, certify=o)["Certificate"].status is N
    auth = SimpleNamespace(holds=True, message="ok", b_i_max=2.0, worst_load=1.0)
    perf = SimpleNamespace(certificate={"valid": True, "covers": "all t >= 0"}, counterexample=None, authority=auth,
                           reason="certified")
    good = {c: _run() for c in ("I", "II", "III")}
    bad = SimpleNamespace(status=F, message="a run disagrees")
    ok = SimpleNamespace(status=H, message="agrees")
    cert = SimpleNamespace(check=SimpleNamespace(success=True), certificate={}, counterexample=None, roa_level=0.5,
                           message="certified")
    rows = (SimpleNamespace(mode="active", configuration="full", spectral_radius=0.5, critical_period=0.5),)
    vs = V.evaluate(conditions=sig_fails, ppmc_runs=good, validation=ok, sampled_validation=bad,
                    performance_result=perf, sampled=SimpleNamespace(rows=rows), sampled_verdicts=[("own", cert)])
    assert vs[V.PERFORMANCE].status is H and vs["Simulation"].status is F
    assert vs[V.SAMPLED_STABILITY].status is H and len(vs[V.SAMPLED_STABILITY].parts) == 2
    assert V.evaluate(conditions=sig_fails, ppmc_runs=good, validation=bad)["Simulation"].status is F


def test_the_worst_row_decides_the_evidence() -> None:
    h_small = _row("(17)", 1, H, margin=0.1, relative_margin=0.5)
    h_big = _row("(17)", 2, H, margin=0.05, relative_margin=0.75)  # smaller margin, larger relative one
    n = _row("(17)", 1, N, margin=5.0)
    f = _row("(17)", 2, F, margin=9.0)
    assert V._worst([h_big, h_small]) is h_small  # the relative margin decides when there is one
    assert V._worst([h_small, n]) is n and V._worst([n, f, h_small]) is f and V._worst([]) is None
    nan = _row("(17)", 1, H, margin=float("nan"))
    assert V._worst([nan, h_small]) is h_small and V._worst([_row("(17)", 1, H), h_small]) is h_small


# --------------------------------------------------------------------------- the survivors of the first run (issue 20e)
#
# The claim name is the key --gate, Verdicts[...] and Verdicts.gated() select on, and the JSON's "claim": every
# branch of every claim must carry it; each branch's parts and evidence are what the report shows under the claim.


def test_every_branch_keeps_its_claim_name_parts_and_evidence() -> None:
    h29 = V.Verdict(claim="(29)", status=H, reason="certified", evidence="normalised margin 0.5")
    n29 = V.Verdict(claim="(29)", status=N, reason="not solved")
    init = (_init("h1(0) [rad]", 1.0), _init("h2(0) [rad]", 2.0))
    r17 = _row("(17)", 1, H, margin=0.5, detail="d1")
    # Theorem 1: missing stage, (17) fails, x(0) outside C̄
    assert V.theorem1(None).claim == "Theorem 1"
    t1f = V.theorem1(_cond(r17, _row("(17)", 2, F, margin=-1.0, detail="d2"), *init))
    assert t1f.claim == "Theorem 1" and [(p.claim, p.status) for p in t1f.parts] == [
        ("(17), i = 1", H), ("(17), i = 2", F), ("x(0) ∈ C̄ (h1, h2, φ1, ψ1 > 0 at t = 0)", H)]
    t1o = V.theorem1(_cond(r17, _init("phi1(0) [-]", -0.5), x0=False))
    assert t1o.claim == "Theorem 1" and [p.claim for p in t1o.parts] == [
        "(17), i = 1", "x(0) ∈ C̄ (h1, h2, φ1, ψ1 > 0 at t = 0)"]
    # Theorem 2: missing stage, (28) fails, (29) not established, (28) undecided
    t2m = V.theorem2(None, h29)
    assert t2m.claim == "Theorem 2" and t2m.reason == "the conditions stage was not run"
    r1, r2 = _row("(28)", 1, H, margin=0.5), _row("(28)", 2, H, margin=0.25)
    t2f = V.theorem2(_cond(r1, _row("(28)", 2, F, margin=-1.0)), h29)
    assert [p.claim for p in t2f.parts] == ["(28), i = 1", "(28), i = 2", "(29)"]
    t2n = V.theorem2(_cond(r1, r2), n29)
    assert t2n.evidence == "(28), i = 2: margin 0.25"  # the smallest (28) margin, even when (29) decides
    assert t2n.parts == (V.Verdict(claim="(28), i = 1", status=H, reason="", evidence="(28), i = 1: margin 0.5"),
                         V.Verdict(claim="(28), i = 2", status=H, reason="", evidence="(28), i = 2: margin 0.25"),
                         V.Verdict(claim="(29)", status=N, reason="not solved"))
    t2u = V.theorem2(_cond(r1, _row("(28)", 2, N, margin=0.0)), h29)
    assert t2u.claim == "Theorem 2" and [p.claim for p in t2u.parts] == ["(28), i = 1", "(28), i = 2", "(29)"]
    # Certificate: a checked certificate of an inadmissible variant; an unchecked one keeps its margin as evidence
    common = V.certificate(_outcome(H, "common", True, results={"common": _synth(H, 0.25, "solved")}))
    assert common.claim == "Certificate" and [(p.claim, p.status) for p in common.parts] == [
        ("(29), common", H), ("exact check of the written certificate", H)]
    assert V.certificate(_outcome(H, "restricted-jr", False)).evidence == "normalised margin 0.25"
    # Simulation: fails, runs missing, validation fails, holds
    good = {c: _run() for c in ("I", "II", "III")}
    f = V.simulation({"I": _run(diverged=True), "II": _run(), "III": _run()})
    assert (f.claim, f.status, f.evidence) == ("Simulation", F, "min envelope clearance 0.5 rad (Case I)")
    m = V.simulation({"I": V.Missing("run failed"), "II": _run(), "III": _run()})
    assert (m.claim, m.status, m.evidence) == ("Simulation", N, "min envelope clearance 0.5 rad (Case II)")
    w = V.simulation(good, SimpleNamespace(status=F, message="a run disagrees"))
    assert (w.claim, w.status, w.evidence) == ("Simulation", F, "min envelope clearance 0.5 rad (Case I)")
    assert V.simulation(good).claim == "Simulation"
    # gating by name finds each claim (a renamed claim would drop out of --gate)
    vs = V.Verdicts(items=(t1f, t2u, common, f))
    assert [v.claim for v in vs.gated(V.resolve_gates(["all"]))] == ["Theorem 1", "Theorem 2", "Certificate", "Simulation"]


def test_statuses_and_empty_evidence_of_the_edge_branches() -> None:
    # a row's part carries the row's own status (and the JSON can be written)
    v = V.theorem1(_cond(_row("(17)", 1, N, margin=0.0), _row("(17)", 2, H, margin=1.0), _init("h1(0) [rad]", 1.0)))
    assert [p.status for p in v.parts] == [N, H, H] and v.to_dict()["parts"][0]["status"] == "not established"
    assert V.performance(None).status is N and V.performance(V.Missing("off")).status is N
    # no (17) rows: nothing is established, and no row is named
    none17 = V.theorem1(_cond(_init("h1(0) [rad]", 1.0)))
    assert none17.status is N and none17.reason == "(17): no rows" and none17.evidence == ""
    # no (28) rows: no worst row, no evidence
    assert V.theorem2(_cond(), V.Verdict(claim="(29)", status=H, reason="c")).evidence == ""
    # a sampled result with neither an orbit nor a certificate level shows no evidence (a string, never null)
    bare = SimpleNamespace(check=None, certificate=None, counterexample=None, roa_level=None, message="nothing")
    s = V.sampled_data(None, [("own", bare)])
    assert s.status is N and s.evidence == "" and s.to_dict()["evidence"] == ""
    # no run with a clearance: no evidence; a Missing simulation stage is named by its own reason
    assert V.simulation({"I": V.Missing("run failed")}).evidence == ""
    assert V.simulation(V.Missing("simulation skipped: --no-sim")).reason == "simulation skipped: --no-sim"
    # an enclosure that is not a number is no witness that e(0) is outside the envelope
    garbled = _row("initial", None, F, name="h1(0) > 0", value=-1.0, proof="refuted", infimum_enclosure=("-2", "n/a"))
    g = V.theorem1(_cond(_row("(17)", 1, H, margin=0.5), garbled, x0=False))
    assert g.status is N and not g.reason.startswith("e(0)")
    with pytest.raises(KeyError) as e:
        V.Verdicts(items=())["Theorem 3"]
    assert e.value.args == ("Theorem 3",)


# The evidence digits (docs: fmt's significant digits per number) and the sentences are the user-visible output of a
# verdict; 3.14159265 reads 3.14 / 3.142 / 3.1416 / 3.14159 / 3.141593 at 3 / 4 / 5 / 6 / 7 significant digits.
PI = 3.14159265


def test_evidence_digits() -> None:
    row = _row("(17)", 1, H, margin=PI, relative_margin=PI / 10, worst_t=PI / 1000)
    assert V._margin_text(row) == "(17), i = 1: margin 3.142, relative 0.314, at t = 0.003142 s"
    assert V._fix_text([_row("(28)", 1, F, fix={"L_min": PI})]) == " (it would hold with L ≥ 3.142, others fixed)"
    t2 = V.theorem2(_cond(_row("(28)", 1, F, margin=-1.0), m=PI), V.Verdict(claim="(29)", status=H, reason="c"))
    assert t2.reason == "(28) fails for i = 1 with the smallest admissible m = 3.142; certificate for (29): holds."
    # Theorem 1's initial values, in the x(0) part, the t = 0 witness and the outside-C̄ reason
    t1 = V.theorem1(_cond(_row("(17)", 1, H, margin=1.0), _init("h1(0) > 0", PI)))
    assert t1.parts[-1].evidence == "h1(0) = 3.142"
    wit = V.theorem1(_cond(_row("(17)", 1, H, margin=1.0), _init("h1(0) > 0", -PI, refuted=True), x0=False))
    assert wit.evidence == "witness t = 0: h1(0) = -3.142"
    out = V.theorem1(_cond(_row("(17)", 1, H, margin=1.0), _init("phi1(0) > 0", -PI), x0=False))
    assert out.reason.endswith("covers it): phi1(0) = -3.142.")
    # (29): the margin of a certified variant, with and without its hypotheses
    assert V.lmi_29({"restricted-pd": _synth(H, PI / 10)}).evidence == "normalised margin 0.314"
    sig = _cond(_row("sigma-sum", None, F, margin=-1.0))
    assert V.lmi_29({"restricted-pd": _synth(H, PI / 10)}, sig).evidence == "normalised margin 0.314"
    # the Certificate claim and its solve parts
    o = SimpleNamespace(status=H, message="m", variant="restricted-jr", results={"restricted-jr": _synth(H, PI / 10)},
                        certificate=SimpleNamespace(data={"normalised_margin": PI / 10,
                                                          "ultimate_bound": {"e_bound_rad": 16.789}}),
                        check=SimpleNamespace(success=True, message="ok"), conditions=None)
    c = V.certificate(o)
    assert c.evidence == "normalised margin 0.314; ultimate bound |e| ≤ 16.8 rad"
    assert c.parts[0].evidence == "normalised margin 0.314"
    # the checker's minimum eigenvalue
    assert V.from_check(_check(F, mineig=-PI))["Certificate"].evidence == "min eigenvalue -3.142"
    # prescribed performance: the authority at 6 digits, t* at 6, the simulated exit at 5
    auth = SimpleNamespace(holds=False, message="weak", b_i_max=PI, worst_load=1.23456789)
    cx = SimpleNamespace(certificate=None, counterexample={"verified": True, "t_star": PI / 1000, "t_exit": 0.0123456789},
                         authority=auth, reason="refuted")
    p = V.performance(cx)
    assert p.parts[0].evidence == "b_true i_max = 3.14159 vs delta0 = 1.23457 rad/s^2"
    assert p.evidence == "envelope violation under a load in W: e(t) outside from t* = 0.00314159 s (simulated exit at " \
                         "0.012346 s)"
    # sampled stability: the orbit's amplitudes and the certificate's level at 3 digits, the mode radii at 5 and 4
    orbit = {"kind": "periodic orbit", "period": 4, "verified": True, "inside_envelope": True,
             "amplitude": {"e": PI / 100, "current": 12.3456}}
    so = SimpleNamespace(check=None, certificate=None, counterexample=orbit, roa_level=None, message="orbit")
    assert V.sampled_data(None, [("own", so)]).evidence == \
        "periodic orbit, period 4, |e| <= 0.0314 rad, |i| <= 12.3 A, inside the envelope"
    sc = SimpleNamespace(check=SimpleNamespace(success=True), certificate={}, counterexample=None, roa_level=PI / 10,
                         message="certified")
    rows = (SimpleNamespace(mode="active", configuration="full", spectral_radius=1.23456789, critical_period=PI / 1000),)
    sd = V.sampled_data(SimpleNamespace(rows=rows), [("own", sc)])
    assert sd.evidence == "discrete certificate, roa_level 0.314 in its box"
    assert sd.parts[-1].evidence == "spectral radius 1.2346, critical period 0.003142 s"
    # simulation: the clearance at 4 digits, the violation at 3
    r = _run(violation=0.0123456)
    r.metrics.max_violation = PI / 10
    r.p2[:] = PI / 10  # e = 0, p1 = 1: the clearance min(e + p1, p2 - e) is p2
    s = V.simulation({"I": r})
    assert s.reason == "PPMC: Case I: left the envelope (0.0123 of samples, worst 0.314 rad)."
    assert s.evidence == "min envelope clearance 0.3142 rad (Case I)"
    assert s.parts[0].evidence == "min envelope clearance 0.3142 rad"


def test_reason_sentences_and_separators() -> None:
    init = (_init("h1(0) [rad]", 1.0), _init("h2(0) [rad]", 2.0))
    ok17 = (_row("(17)", 1, H, margin=1.0), _row("(17)", 2, H, margin=1.0))
    assert V.theorem1(_cond(*ok17, *init)).reason == (
        "(17) holds for i = 1, 2 on [0, ∞) and the initial state lies in C̄: the envelope is forward invariant (given "
        "Assumption 1 with the gain set's δ0, δ1).")
    both = V.theorem1(_cond(_row("(17)", 1, F, margin=-1.0, detail="d1"), _row("(17)", 2, F, margin=-2.0), *init))
    assert both.reason == "(17) fails for i = 1, i = 2; d1"
    # only the trailing "; " is stripped (a detail ending in a capital X keeps it)
    assert V.theorem1(_cond(_row("(17)", 2, F, margin=-1.0, detail="cell X"), *init)).reason == \
        "(17) fails for i = 2; cell X"
    out = V.theorem1(_cond(*ok17, _init("phi1(0) > 0", -0.5), _init("psi1(0) > 0", -0.25), x0=False))
    assert out.reason == ("(17) holds for i = 1, 2, but x(0) is outside C̄, so Theorem 1 does not apply from the initial "
                          "state (only Theorem 2's finite-time entry covers it): phi1(0) = -0.5, psi1(0) = -0.25.")
    w = V.theorem1(_cond(*ok17, _init("h1(0) > 0", -1.0, refuted=True), _init("h2(0) > 0", -2.0, refuted=True), x0=False))
    assert w.evidence == "witness t = 0: h1(0) = -1, h2(0) = -2"
    assert w.reason.startswith("e(0) is outside the envelope at t = 0 (h1(0) = -1, h2(0) = -2 < 0, exactly)")
    h29 = V.Verdict(claim="(29)", status=H, reason="certified")
    assert V.theorem2(_cond(_row("(28)", 1, H, margin=1.0)), h29).reason == (
        "(28) holds for i = 1, 2 on [0, ∞) and the LMIs (29) have an exactly checked certificate (given Assumption 1 "
        "with the gain set's δ0, δ1).")
    assert V.theorem2(_cond(_row("(28)", 1, F, margin=-1.0), _row("(28)", 2, F, margin=-1.0)), h29).reason == (
        "(28) fails for i = 1, i = 2 with the smallest admissible m = 2; certificate for (29): holds.")
    # two failed hypotheses are joined by "; "
    two = _cond(_row("sigma-sum", None, F, margin=-1.0, witness_t="0.001"), _row("(17)", 2, F, margin=-1.0, witness_t="0.002"))
    assert V.lmi_29({"restricted-jr": _synth(H, 0.5)}, two).reason == (
        "certified by restricted-jr, but the hypothesis sigma-sum fails (witness t = 1 ms); (17), i = 2 fails (witness "
        "t = 2 ms) for the loop")
    c17 = _cond(_row("sigma-sum", None, H, margin=1.0), _row("(17)", 1, F, margin=-1.0, witness_t="0.001"))
    assert V.certificate(_outcome(H, "restricted-jr", True, conditions=c17)).reason == (
        "LMIs (29) certified (restricted-jr) and the written certificate passed the exact rational check: it is valid "
        "for the PWA system (27); but its hypothesis (17), i = 1 fails (witness t = 1 ms), so where it fails the closed "
        "loop is not covered by the certificate and the ultimate bound is not established for the loop.")
