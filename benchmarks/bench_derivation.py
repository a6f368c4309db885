"""Benchmark of the derivation stage (issue #3).

1. ``derive()`` cold (fresh interpreter; sympy import timed separately) and cached.
2. The generated law ``ClosedLoop.law`` vectorised over 10^6 states, against the naive
   reference: one generic QP solve of (21) per state (a parametrised cvxpy problem, so only
   the solver call is repeated -- the fairest per-state baseline), as a ratio.

Run: ``python benchmarks/bench_derivation.py [--states N] [--qp-states M]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np

COLD = r"""
import time, json
t0 = time.perf_counter()
import sympy
t1 = time.perf_counter()
from ppmc_verify.theory.derivation import derive
t2 = time.perf_counter()
D = derive()
t3 = time.perf_counter()
D2 = derive()
t4 = time.perf_counter()
print(json.dumps({"import_sympy": t1 - t0, "import_module": t2 - t1, "derive_cold": t3 - t2,
                  "derive_cached": t4 - t3, "checks": len(D.checks), "all_passed": D.all_passed}))
"""


def bench_cold(reps: int) -> dict[str, float]:
    runs = []
    for _ in range(reps):
        out = subprocess.run([sys.executable, "-c", COLD], check=True, capture_output=True, text=True)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    keys = ("import_sympy", "import_module", "derive_cold", "derive_cached")
    res: dict[str, float] = {k: statistics.median(r[k] for r in runs) for k in keys}
    res["checks"] = runs[0]["checks"]
    res["all_passed"] = runs[0]["all_passed"]
    return res


def bench_law(n_states: int, n_qp: int) -> dict[str, float]:
    import cvxpy as cp

    from ppmc_verify import build_model, default_gainset
    from ppmc_verify.theory.closedloop import closed_loop

    cl = closed_loop(build_model(default_gainset()))
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2, n_states)
    x1, x2 = rng.normal(0, 1, n_states), rng.normal(0, 30, n_states)
    f, d_hat = rng.normal(0, 1e3, n_states), rng.normal(0, 1e3, n_states)
    cl.law(t[:1000], x1[:1000], x2[:1000], f[:1000], d_hat[:1000])  # warm up
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        out = cl.law(t, x1, x2, f, d_hat)
        times.append(time.perf_counter() - t0)
    law_rate = n_states / min(times)
    n_scalar = 2000
    t0 = time.perf_counter()
    for k in range(n_scalar):
        cl.law(float(t[k]), float(x1[k]), float(x2[k]), float(f[k]), float(d_hat[k]))
    scalar_s = (time.perf_counter() - t0) / n_scalar

    # naive reference: one generic QP per state, parametrised so that only the solve repeats
    uu = cp.Variable()
    v_p, lo_p, hi_p = cp.Parameter(), cp.Parameter(), cp.Parameter()
    prob = cp.Problem(cp.Minimize(0.5 * cp.square(uu - v_p)), [uu >= lo_p, uu <= hi_p])
    results = {}
    for solver in ("OSQP", "CLARABEL"):
        v_p.value, lo_p.value, hi_p.value = 0.0, -1.0, 1.0
        prob.solve(solver=solver)  # compile once
        t0 = time.perf_counter()
        worst = 0.0
        for k in range(n_qp):
            v_p.value, lo_p.value, hi_p.value = float(out.v[k]), float(out.u_lo[k]), float(out.u_hi[k])
            prob.solve(solver=solver, warm_start=True)
            worst = max(worst, abs(uu.value - out.u[k]) / max(1.0, abs(out.u[k])))
        rate = n_qp / (time.perf_counter() - t0)
        results[solver] = {"states_per_s": rate, "max_rel_diff": worst}
    return {
        "law_states_per_s": law_rate,
        "law_scalar_call_s": scalar_s,
        "n_states": n_states,
        "qp": results,
        "ratio_vs_osqp": law_rate / results["OSQP"]["states_per_s"],
        "ratio_vs_clarabel": law_rate / results["CLARABEL"]["states_per_s"],
        "scalar_ratio_vs_osqp": 1.0 / (scalar_s * results["OSQP"]["states_per_s"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--qp-states", type=int, default=300)
    ap.add_argument("--cold-reps", type=int, default=3)
    args = ap.parse_args()
    cold = bench_cold(args.cold_reps)
    print(f"derive() cold (median of {args.cold_reps} fresh interpreters): {cold['derive_cold']:.3f} s "
          f"(+ sympy import {cold['import_sympy']:.3f} s, module import {cold['import_module']:.3f} s); "
          f"cached: {cold['derive_cached'] * 1e6:.1f} us; ratio cold/cached = {cold['derive_cold'] / cold['derive_cached']:.3g}; "
          f"{cold['checks']} checks, all passed = {cold['all_passed']}")
    law = bench_law(args.states, args.qp_states)
    print(f"law, vectorised over {law['n_states']} states: {law['law_states_per_s']:.3g} states/s")
    for name, r in law["qp"].items():
        print(f"per-state generic QP ({name}, parametrised cvxpy): {r['states_per_s']:.3g} states/s, "
              f"max rel. difference from the law {r['max_rel_diff']:.1e}")
    print(f"ratio law / per-state QP: {law['ratio_vs_osqp']:.3g}x (OSQP), {law['ratio_vs_clarabel']:.3g}x (Clarabel)")
    print(f"law, one scalar state per call: {law['law_scalar_call_s'] * 1e6:.1f} us; "
          f"ratio vs per-state OSQP solve: {law['scalar_ratio_vs_osqp']:.3g}x")


if __name__ == "__main__":
    main()
