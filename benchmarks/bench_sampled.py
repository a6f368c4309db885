"""Benchmarks of the sampled-data verdict (issue 12), side by side with naive references (no assertions).

Run:  python benchmarks/bench_sampled.py [--skip-critical]

1. the discrete-time certificate for the paper's gains (exact velocity, 1 kHz): synthesis + exact check,
   against the naive formulation that keeps a decrease LMI for every cell pair (no LP exclusion); goal < 10 s;
   the exact check alone;
2. the counterexample search (one-sample delay): budget (starts x steps, enumerated sequences) and time,
   the vectorised map iteration against the per-state Python loop (the same map, the same budget per start);
3. the critical-rate bisection of the six option sets to 1 % (issue 23), against today's (issue-12) bisection
   (default box only, 8 evaluations, 5 % per side) as the reference; goals < 60 s per bracket, < 3 min for six;
   the certificate + region of attraction of the own options, goal < 10 s.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

WALL = time.perf_counter
CPU = time.process_time


def _pct(w):
    return "-" if w is None else f"{100 * (w - 1):.0f} %"


def timed(fn):
    w, c = WALL(), CPU()
    out = fn()
    return out, WALL() - w, CPU() - c


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-critical", action="store_true")
    ap.add_argument("--escape-only", action="store_true")
    args = ap.parse_args()
    if args.escape_only:
        escape_benchmarks()
        return
    from ppmc_verify.checker.dispatch import check_certificate
    from ppmc_verify.lmi.discrete import synthesize_sampled
    from ppmc_verify.sampled.critical_rate import critical_rate
    from ppmc_verify.sampled.exact_map import exact_data_of_sampled
    from ppmc_verify.sampled.orbits import default_starts, search_orbits
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset()
    o = options_for(gs, velocity="exact", delay=0.0)
    P = build_sampled_pwa(gs, o)
    synthesize_sampled(P, gainset=gs)  # warm: imports, cvxpy, derivation cache
    r, w, c = timed(lambda: synthesize_sampled(P, gainset=gs))
    rn, wn, cn = timed(lambda: synthesize_sampled(P, gainset=gs, exclude_transitions=False))
    print(f"1. certificate (paper, exact velocity, 1 kHz): {r.status.value}, {r.transitions_lmi} LMIs + "
          f"{r.transitions_excluded} excluded; wall {w:.2f} s, CPU {c:.2f} s")
    print(f"   naive (LMI for all {rn.transitions_lmi} pairs): {rn.status.value}; wall {wn:.2f} s, CPU {cn:.2f} s; "
          f"ratio {wn / w:.2f}x wall")
    _, wc, cc = timed(lambda: check_certificate(r.certificate))
    print(f"   exact check alone: wall {wc:.2f} s, CPU {cc:.2f} s")
    od = options_for(gs, velocity="exact", delay=1.0)
    Pd = build_sampled_pwa(gs, od)
    data = exact_data_of_sampled(Pd, gs)
    starts = default_starts(Pd, 200)
    res, w2, c2 = timed(lambda: search_orbits(Pd, data, starts, steps=3000, enumerate_up_to=2))
    print(f"2. counterexample search (one-sample delay): budget {res.starts} starts x {res.steps} steps + "
          f"{res.sequences_tried} sequences up to period {res.enumerated_up_to}; {len(res.orbits)} verified orbit(s) "
          f"(period {res.orbits[0].period if res.orbits else '-'}); wall {w2:.2f} s, CPU {c2:.2f} s")
    k = 10
    _, wl, _ = timed(lambda: [Pd.iterate(z, 3000) for z in starts[:k]])
    _, wb, _ = timed(lambda: Pd.iterate_batch(starts, 3000, keep=100))
    print(f"   iteration: batch of 200 starts {wb:.2f} s vs per-state loop {wl / k * 200:.1f} s (measured on {k}, "
          f"scaled): ratio {wl / k * 200 / wb:.0f}x")
    from ppmc_verify.lmi.discrete import reached_states
    from ppmc_verify.lmi.discrete_roa import region_of_attraction

    def cert_and_roa():
        s = synthesize_sampled(P, gainset=gs)
        return s, region_of_attraction(s.certificate, P, dict(reached_states(P), x1=0.1))[0]

    (rs, roa), w, c = timed(cert_and_roa)
    print(f"   certificate + region of attraction (escape level, inner box, both exactly checked): box {rs.box}, "
          f"{roa.message}; wall {w:.2f} s, CPU {c:.2f} s (goal < 10 s)")
    if not args.skip_critical:
        from ppmc_verify.pipeline.sampled import PAPER_OPTION_SETS
        from ppmc_verify.sampled.analysis import analyse_sampled
        from ppmc_verify.sampled.critical_rate import own_rate_evaluation

        total = {"new": [0.0, 0.0], "ref": [0.0, 0.0]}
        for name, kw in PAPER_OPTION_SETS:  # what the report's 'critical rates' stage does
            oo = options_for(gs, **kw)
            res = analyse_sampled(gs, oo, starts=60, steps=1500)
            known = (own_rate_evaluation(res),)
            c, w4, c4 = timed(lambda: critical_rate(gs, oo, known=known))
            r, w5, c5 = timed(lambda: reference_bisection(gs, oo, known=known))
            total["new"][0] += w4
            total["new"][1] += c4
            total["ref"][0] += w5
            total["ref"][1] += c5
            marks = ", ".join(f"{e['rate_hz']:.4g} {'C' if e['certified'] else 'R' if e['refuted'] else '-'}"
                              for e in c.evaluations)
            print(f"3. {name}: {res.verdict} at {oo.rate:g} Hz; refuted up to {c.refuted_up_to:.5g}, certified from "
                  f"{c.certified_from:.5g} (width {100 * (c.width - 1):.2f} %, {len(c.evaluations)} evaluations, "
                  f"wall {w4:.1f} s, CPU {c4:.1f} s){'; ' + c.reason if c.reason else ''}\n   {marks}\n"
                  f"   reference (issue-12 bisection: default box only, 8 evaluations, 5 %): refuted up to "
                  f"{r['refuted_up_to']}, certified from {r['certified_from']} (width "
                  f"{_pct(r['width'])}), wall {w5:.1f} s")
        print(f"   all six option sets: wall {total['new'][0]:.1f} s, CPU {total['new'][1]:.1f} s (goal < 180 s); "
              f"reference wall {total['ref'][0]:.1f} s, CPU {total['ref'][1]:.1f} s")

    escape_benchmarks()


def reference_bisection(gs, opts, *, known=(), evaluations=8, resolution=1.05, starts=60, steps=1500):
    """Today's (issue-12) bisection, the reference: the default box only (no box family, no SCS), no warm start,
    each of the two brackets halved until 5 % or 8 evaluations."""
    from dataclasses import replace

    from ppmc_verify.lmi.discrete import default_half_widths, synthesize_on_box
    from ppmc_verify.sampled.analysis import refuted_at
    from ppmc_verify.sampled.critical_rate import _brackets
    from ppmc_verify.sampled.pwa import build_sampled_pwa

    evals = [dict(e) for e in known]

    def ev(f):
        if any(math.isclose(e["rate_hz"], f, rel_tol=1e-9) for e in evals):
            return
        pwa = build_sampled_pwa(gs, replace(opts, rate=float(f)))
        kind = refuted_at(gs, pwa, starts=starts, steps=steps)
        ok = False if kind else synthesize_on_box(pwa, gainset=gs, phase2=False,
                                                  half_widths=default_half_widths(pwa)).success
        evals.append({"rate_hz": f, "certified": ok, "refuted": kind is not None})

    ev(opts.rate / 4)
    ev(opts.rate * 8)
    while len(evals) < evaluations:
        wide = [(b / a, a, b) for a, b in _brackets(evals).values() if b / a > resolution]
        if not wide:
            break
        _, a, b = max(wide)
        ev(math.sqrt(a * b))
    c = min((e["rate_hz"] for e in evals if e["certified"]), default=None)
    r = max((e["rate_hz"] for e in evals if e["refuted"]), default=None)
    return {"certified_from": None if c is None else round(c, 1), "refuted_up_to": None if r is None else round(r, 1),
            "width": None if c is None or r is None else c / r}


def escape_benchmarks() -> None:
    """4. divergence and envelope-violation searches (sim/escape.py); interval propagation vs exact rationals."""
    from ppmc_verify.sampled.divergence import search_divergence
    from ppmc_verify.sampled.envelope import load_columns_exact
    from ppmc_verify.sampled.intervals import dyadic_data, propagate_boxes
    from ppmc_verify.sampled.divergence import large_starts
    from ppmc_verify.sampled.envelope import search_envelope_violation
    from ppmc_verify.sampled.exact_map import exact_data_of_sampled
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset()
    o = options_for(gs, velocity="exact", delay=0.0)
    P = build_sampled_pwa(gs, o)
    data = exact_data_of_sampled(P, gs)
    r, w, c = timed(lambda: search_envelope_violation(P, data, gs))
    print(f"4. envelope search (paper, 1 kHz): {r.profiles} profiles, found {r.claim is not None}, closest "
          f"{100 * r.best_ratio:.3g}% of p_inf; wall {w:.2f} s, CPU {c:.2f} s")
    gw = gs.with_updates(**{"plant.i_max": 2.0})
    Pw = build_sampled_pwa(gw, o)
    dw = exact_data_of_sampled(Pw, gw)
    rw, w, c = timed(lambda: search_envelope_violation(Pw, dw, gw))
    print(f"   envelope search (i_max = 2 A): found {rw.claim is not None} after {len(rw.claim.cells)} samples; "
          f"wall {w:.2f} s, CPU {c:.2f} s")
    Dq, Dr = load_columns_exact(gw, o.to_dict())
    dd = dyadic_data(dw)
    cl = rw.claim
    k = 150
    inp = [(cl.a[i], (cl.a[i + 1] - cl.a[i]) * 1000) for i in range(k)]
    _, wi, _ = timed(lambda: propagate_boxes(dd, [0] * dd.n, cl.cells[:k], inputs=inp, D=Dq, Dr=Dr))
    _, wx, _ = timed(lambda: propagate_boxes(dd, [0] * dd.n, cl.cells[:k], inputs=inp, D=Dq, Dr=Dr, exact=True))
    print(f"   propagation of {k} steps: dyadic-rounded intervals {wi * 1e3:.1f} ms vs exact rationals (no rounding) "
          f"{wx * 1e3:.1f} ms: ratio {wx / wi:.1f}x")
    o250 = options_for(gs, rate=250.0)
    P2 = build_sampled_pwa(gs, o250)
    d2 = exact_data_of_sampled(P2, gs)
    rd, w, c = timed(lambda: search_divergence(P2, d2, large_starts(P2, 20), steps=600, covering=True))
    print(f"   divergence search (250 Hz, 20 large starts x 600 steps): {rd.diverging} growing, {rd.tried} claims, "
          f"verified {rd.claim is not None} (entry step {len(rd.claim.transient) if rd.claim else '-'}); wall {w:.2f} s, CPU {c:.2f} s")
    rd1, w, c = timed(lambda: search_divergence(P, data, large_starts(P, 20), steps=600, covering=True))
    print(f"   divergence search (paper, 1 kHz): {rd1.diverging} growing; wall {w:.2f} s, CPU {c:.2f} s")


if __name__ == "__main__":
    main()
