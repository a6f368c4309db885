"""The report's 'critical rates' stage, one option set after the other in one process (issue 24), no assertions.

Run:  python benchmarks/bench_critical_rates.py [--sets 0,3] [--profile N] [--json FILE]

For each of the six option sets of the report (:data:`~ppmc_verify.pipeline.sampled.PAPER_OPTION_SETS`, the paper's
gain set): the sampled verdict at the own rate (as the report's 'sampled verdict' stage: 60 starts x 1500 steps, not
timed), then :func:`~ppmc_verify.sampled.critical_rate.critical_rate` warm-started from it (as ``with_critical_rate``),
timed in CPU (``time.process_time``: this process only, nothing is forked) and wall.  Printed per set: the evaluations
(rate, C certified / R refuted / - neither, with the refuting kind and the certificate's box), the bracket, the times.
``--json`` writes the same as JSON, so two code versions can be compared exactly
(``cd /tmp && PYTHONPATH=/work/main python .../bench_critical_rates.py --json main.json``).
``--profile N`` prints the N heaviest functions (cProfile, cumulative) per set.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import time


def mark(e: dict) -> str:
    return "C" if e["certified"] else "R" if e["refuted"] else "-"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", default="", help="comma-separated indices into the six option sets (default: all)")
    ap.add_argument("--profile", type=int, default=0)
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    from ppmc_verify.pipeline.sampled import PAPER_OPTION_SETS
    from ppmc_verify.sampled.analysis import analyse_sampled
    from ppmc_verify.sampled.critical_rate import critical_rate, own_rate_evaluation
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.implementation import options_for

    gs = default_gainset()
    idx = [int(i) for i in args.sets.split(",")] if args.sets else range(len(PAPER_OPTION_SETS))
    out = []
    tot_c = tot_w = 0.0
    for i in idx:
        name, kw = PAPER_OPTION_SETS[i]
        o = options_for(gs, **kw)
        res = analyse_sampled(gs, o, starts=60, steps=1500)
        known = (own_rate_evaluation(res),)
        prof = cProfile.Profile() if args.profile else None
        w0, c0 = time.perf_counter(), time.process_time()
        if prof:
            prof.enable()
        cr = critical_rate(gs, o, known=known)
        if prof:
            prof.disable()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        tot_c += c
        tot_w += w
        evs = [{"rate_hz": e["rate_hz"], "mark": mark(e), "refuted_by": e.get("refuted_by"), "box": e.get("box")}
               for e in cr.evaluations]
        row = {"set": name, "refuted_up_to": cr.refuted_up_to, "certified_from": cr.certified_from,
               "reason": cr.reason, "evaluations": evs, "cpu_s": c, "wall_s": w}
        out.append(row)
        print(f"{name}: bracket [{cr.refuted_up_to!r}, {cr.certified_from!r}], {len(evs)} evaluations, "
              f"CPU {c:.2f} s, wall {w:.2f} s" + (f"; {cr.reason}" if cr.reason else ""))
        print("   " + ", ".join(f"{e['rate_hz']:.6g} {e['mark']}"
                                + (f" ({e['refuted_by']})" if e["refuted_by"] else "")
                                + (f" [{e['box']}]" if e["box"] else "") for e in evs))
        if prof:
            s = io.StringIO()
            pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(args.profile)
            print(s.getvalue())
    print(f"all: CPU {tot_c:.2f} s, wall {tot_w:.2f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
