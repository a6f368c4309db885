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
    args = ap.parse_args()
    from ppmc_verify.checker.dispatch import check_certificate
    from ppmc_verify.lmi.discrete import synthesize_sampled
    from ppmc_verify.pipeline.sampled import critical_rate
    from ppmc_verify.sim.orbits import default_starts, exact_data_of_sampled, search_orbits
    from ppmc_verify.sim.sampled_pwa import build_sampled_pwa, options_for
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
        cr, w3, c3 = timed(lambda: critical_rate(gs, o))
        ev = len(cr.evaluations)
        grid = math.ceil(math.log(32.0) / math.log(1.05)) + 1  # f/4 .. 8 f with ratio 1.05
        print(f"3. critical rate (exact velocity): certified_from {cr.certified_from}, refuted_up_to "
              f"{cr.refuted_up_to}, {ev} evaluations, wall {w3:.1f} s, CPU {c3:.1f} s; a 1.05-ratio log grid over the "
              f"same range: {grid} evaluations ({grid / ev:.1f}x)")
        print(f"   spectral thresholds: {cr.spectral_threshold_hz}")


if __name__ == "__main__":
    main()
