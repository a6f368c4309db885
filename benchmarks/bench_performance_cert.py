"""The sampled-performance certificate (issue 22): synthesis, exact check and the margin brackets.

    PYTHONPATH=. python benchmarks/bench_performance_cert.py            # the three option sets
    PYTHONPATH=. python benchmarks/bench_performance_cert.py --naive    # own options' brackets vs the naive search

``--naive``: the own options' margin brackets as shipped, side by side with the naive transient search (the exact
rational handover test at every step from T0 on, without the float pre-test that skips it where it certainly
fails) -- the same brackets, the time ratio.

Targets: certificate < 60 s, exact check < 10 s, brackets < 5 min for the three option sets of the paper.
No naive reference is timed (there is no slower route to the same proof in the tool).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from ppmc_verify.certificate.performance import performance_certificate
from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.lmi.invariant import synthesise
from ppmc_verify.sampled.brackets import brackets
from ppmc_verify.sampled.invariant_set import certificate_T0
from ppmc_verify.sampled.performance import authority_counterexample, run_gainset
from ppmc_verify.sampled.transient import transient_certificate
from ppmc_verify.theory.gainset import load_gainset
from ppmc_verify.theory.implementation import options_for

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    gs = load_gainset(ROOT / "examples" / "paper-pmsm.toml")
    for name, kw in (("own", {}), ("backward-difference", {"velocity": "backward_difference"}),
                     ("one-sample delay", {"delay": 1})):
        o = options_for(gs, **kw)
        g = run_gainset(gs, o)
        t = time.perf_counter()
        sol = synthesise(g.normalised(), o.to_dict(), T0=certificate_T0(g))
        ts = time.perf_counter() - t
        doc = json.loads(json.dumps(performance_certificate(g, o, sol)))
        t = time.perf_counter()
        res = check_certificate(doc)
        tc = time.perf_counter() - t
        t = time.perf_counter()
        full, fres, tr = transient_certificate(doc)
        tt = time.perf_counter() - t
        tfc = None
        if full is not None:
            t = time.perf_counter()
            assert check_certificate(json.loads(json.dumps(full))).success
            tfc = time.perf_counter() - t
        print(f"{name:20s} transient {tt:6.2f} s ({'holds' if full is not None else 'not established'}: "
              f"{tr.message[:160]}; {tr.numbers})  full exact check "
              f"{'-' if tfc is None else f'{tfc:.2f} s'}", flush=True)
        t = time.perf_counter()
        b = brackets(g, o, invariant_ok=res.success, refute=authority_counterexample)
        tb = time.perf_counter() - t
        print(f"{name:20s} synth {ts:6.2f} s (lambda {sol.lam}, |e| <= {sol.e_extent:.4g})  check {tc:6.3f} s "
              f"({res.verdict})  brackets {tb:6.2f} s: scale refuted {b['disturbance_scale']['refuted']}, certified "
              f"{b['disturbance_scale']['certified']}, inv. set to scale "
              f"{b['disturbance_scale']['invariant_set_certified']:.4g}, rate >= {b['sample_rate_hz']['certified']} "
              f"(inv. set {b['sample_rate_hz']['invariant_set_certified']}), delay <= {b['delay_samples']['certified']} "
              f"(inv. set {b['delay_samples']['invariant_set_certified']})", flush=True)


def naive_vs_shipped() -> None:
    """The brackets of the own options, shipped vs naive (module docstring); asserts the same margins."""
    import contextlib

    import ppmc_verify.sampled.brackets as BR
    import ppmc_verify.sampled.transient as TR

    gs = load_gainset(ROOT / "examples" / "paper-pmsm.toml")
    o = options_for(gs)
    g = run_gainset(gs, o)

    @contextlib.contextmanager
    def naive():
        pre = TR._may_be_in_E
        TR._may_be_in_E = lambda *a: True  # the exact rational test at every step from T0 on
        try:
            yield
        finally:
            TR._may_be_in_E = pre

    out = {}
    for label, ctx in (("shipped", contextlib.nullcontext()), ("naive", naive())):
        with ctx:
            t = time.perf_counter()
            b = BR.brackets(g, o, invariant_ok=True, refute=authority_counterexample)
            out[label] = (time.perf_counter() - t, {k: (v["certified"], v["refuted"]) for k, v in b.items()})
        print(f"{label:8s} brackets {out[label][0]:7.2f} s  {out[label][1]}", flush=True)
    assert out["shipped"][1] == out["naive"][1], "the margins differ"
    print(f"ratio naive / shipped = {out['naive'][0] / out['shipped'][0]:.2f}x (same margins)")


if __name__ == "__main__":
    import sys

    naive_vs_shipped() if "--naive" in sys.argv[1:] else main()
