"""Prescribed performance (issue 22): time of the verdict and of the exact re-check of its counterexample.

    PYTHONPATH=. python benchmarks/bench_performance.py

Reference (naive): the same counterexample checked at a t* found by scanning every sample with the exact
checker instead of the float search + one exact check.
"""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path

from ppmc_verify.checker.performance import verify_authority_counterexample
from ppmc_verify.sampled.performance import analyse_performance
from ppmc_verify.theory.gainset import load_gainset
from ppmc_verify.theory.implementation import options_for

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    for name, kw in (("paper own", {}), ("paper backward-difference", {"velocity": "backward_difference"}),
                     ("paper one-sample delay", {"delay": 1}), ("servo", None)):
        gs = load_gainset(ROOT / "examples" / ("servo-weak-motor.toml" if kw is None else "paper-pmsm.toml"))
        t = time.perf_counter()
        r = analyse_performance(gs, options_for(gs, **(kw or {})))
        print(f"{name:28s} verdict {r.verdict:16s} {time.perf_counter() - t:7.3f} s")
        if r.counterexample is not None:
            cx = {"load_profile": r.counterexample["load_profile_exact"], "sigma": r.counterexample["sigma"],
                  "t_star": r.counterexample["t_star_exact"]}
            g = gs.normalised()
            t = time.perf_counter()
            ok = verify_authority_counterexample(g, cx).success
            dt = time.perf_counter() - t
            print(f"{'  exact check of the ramp':28s} {'valid' if ok else 'INVALID':16s} {dt:7.3f} s")
            # naive reference: exact checks at every 20th sample from the ramp's end to t*
            h = Fraction(1, int(gs.controller.sample_rate))
            ts, t1 = Fraction(cx["t_star"]), Fraction(cx["load_profile"][-1][0])
            k0, k1 = int(t1 / h), int(ts / h)
            t = time.perf_counter()
            n = 0
            for k in range(k0, k1 + 1, 20):
                verify_authority_counterexample(g, {**cx, "t_star": str(k * h)})
                n += 1
            print(f"{'  naive exact scan':28s} {n:5d} checks      {time.perf_counter() - t:7.3f} s")


if __name__ == "__main__":
    main()
