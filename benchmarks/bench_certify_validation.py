"""Benchmark (issue 24): ``certify``'s validation by simulation (21 continuous-loop runs) -- time and judgement.

Usage: ``python benchmarks/bench_certify_validation.py OUT.json [one|two]``: certifies the paper's gains, runs
the validation in this process (``one``) or split over the two forked workers as ``certify`` does (``two``),
prints the CPU and wall time with the machine (cores, load average), and writes the judgement -- every status,
count and message, no float -- and the full result to OUT.json.  Run it on two revisions and compare the
``judgement`` blocks (``python benchmarks/bench_certify_validation.py --compare A.json B.json``): equal means the
same judgement; the floats' largest relative difference is printed.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time


def _judgement(d: dict) -> dict:
    keep: dict = {}
    for k, x in d.items():
        if k == "runs":
            keep[k] = [{kk: vv for kk, vv in r.items() if isinstance(vv, (str, int, bool)) and kk != "seconds"}
                       for r in x]
        elif k != "seconds" and not isinstance(x, float):
            keep[k] = x
    return keep


def _floats(x, y, path=""):
    if isinstance(x, dict):
        return [d for k in x if "seconds" not in k for d in _floats(x[k], y.get(k), f"{path}/{k}")]
    if isinstance(x, list):
        return [d for i, (u, v) in enumerate(zip(x, y)) for d in _floats(u, v, f"{path}[{i}]")]
    if isinstance(x, float) and x != y:
        return [(path, abs(x - y) / max(abs(x), 1e-300))]
    return []


def main() -> None:
    if sys.argv[1] == "--compare":
        a, b = (json.load(open(p)) for p in sys.argv[2:4])
        diffs = _floats(a["result"], b["result"])
        print(f"judgement equal: {a['judgement'] == b['judgement']}; {len(diffs)} floats differ, largest relative "
              f"difference {max((d[1] for d in diffs), default=0.0):.3g}")
        return
    from ppmc_verify.pipeline.certify import certify
    from ppmc_verify.pipeline.run import validate_continuous
    from ppmc_verify.sim.validate import validate_certificate
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset()
    out = certify(gs)
    mode = sys.argv[2] if len(sys.argv) > 2 else "two"
    load0 = os.getloadavg()
    c0, w0 = time.process_time(), time.perf_counter()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    v = (validate_certificate(out.certificate.data, gs, continuous=True) if mode == "one"
         else validate_continuous(out.certificate, gs))
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    wall = time.perf_counter() - w0
    d = v.to_dict()
    json.dump({"judgement": _judgement(d), "result": d}, open(sys.argv[1], "w"), indent=1, default=str)
    print(f"{mode}: wall {wall:.2f} s, CPU {cpu:.2f} s (this process + workers); {os.cpu_count()} cores, load "
          f"{load0[0]:.2f} before, {os.getloadavg()[0]:.2f} after; status {v.status.value}")


if __name__ == "__main__":
    main()
