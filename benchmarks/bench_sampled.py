"""Benchmarks of the sampled-data verdict (issue 12), side by side with naive references (no assertions).

Run:  python benchmarks/bench_sampled.py [--skip-critical]

1. the discrete-time certificate for the paper's gains (exact velocity, 1 kHz): synthesis + exact check,
   against the naive formulation that keeps a decrease LMI for every cell pair (no LP exclusion); goal < 10 s;
   the exact check alone;
2. the counterexample search (one-sample delay): budget (starts x steps, enumerated sequences) and time,
   the vectorised map iteration against the per-state Python loop (the same map, the same budget per start);
3. the critical-rate bisection (exact velocity): time and evaluations, against the number of evaluations a
   log grid needs for the same bracket ratio (computed, not run); goal < 60 s.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

WALL = time.perf_counter
CPU = time.process_time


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
    if not args.skip_critical:
        from ppmc_verify.pipeline.sampled import PAPER_OPTION_SETS
        from ppmc_verify.sampled.analysis import analyse_sampled
        from ppmc_verify.sampled.critical_rate import own_rate_evaluation

        cr, w3, c3 = timed(lambda: critical_rate(gs, o))
        ev = len(cr.evaluations)
        grid = math.ceil(math.log(32.0) / math.log(1.05)) + 1  # f/4 .. 8 f with ratio 1.05
        print(f"3. critical rate (exact velocity, cold): certified_from {cr.certified_from}, refuted_up_to "
              f"{cr.refuted_up_to}, {ev} evaluations, wall {w3:.1f} s, CPU {c3:.1f} s; a 1.05-ratio log grid over the "
              f"same range: {grid} evaluations ({grid / ev:.1f}x)")
        print(f"   spectral thresholds: {cr.spectral_threshold_hz}")
        total_w = total_c = 0.0
        for name, kw in PAPER_OPTION_SETS:  # what the report's 'critical rates' stage does
            oo = options_for(gs, **kw)
            res = analyse_sampled(gs, oo, starts=60, steps=1500)
            c, w4, c4 = timed(lambda: critical_rate(gs, oo, known=(own_rate_evaluation(res),)))
            total_w, total_c = total_w + w4, total_c + c4
            marks = ", ".join(f"{e['rate_hz']:.4g} {'C' if e['certified'] else 'R' if e['refuted'] else '-'}"
                              for e in c.evaluations)
            thr = {k: round(v, 1) for k, v in c.spectral_threshold_hz.items() if v}
            print(f"   {name}: {res.verdict} at {oo.rate:g} Hz; refuted up to {c.refuted_up_to}, certified from "
                  f"{c.certified_from}; {marks}; thresholds {thr}; wall {w4:.1f} s")
        print(f"   all six option sets (seeded with the verdict at the gain set's rate): wall {total_w:.1f} s, "
              f"CPU {total_c:.1f} s")

    escape_benchmarks()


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
