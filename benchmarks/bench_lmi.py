"""Benchmarks of the certificate stage, each side by side with a naive reference (ratios, no assertions).

Run:  python benchmarks/bench_lmi.py [--n 100]

1. certify one gain set (synthesis of restricted-jr + export + exact check of the serialised file),
   warm, against a naive cvxpy formulation built from scratch (matrix variables, no scaling, no DPP);
   target < 1 s.
2. the exact checker alone (Fractions, LDL^T) against a float eigenvalue check of the same LMIs;
   target < 0.2 s.
3. LMI re-solves across N gain sets: one compiled DPP problem reused vs. rebuilding it for every
   gain set; target >= 50 re-solves/s.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings
from typing import Any, Callable

import numpy as np

warnings.filterwarnings("ignore", message="Solution may be inaccurate")


CLOCK = time.process_time  # CPU time of this process: the CI machine is shared (load from other jobs)


def _time(fn: Callable[[], Any], repeat: int = 5) -> float:
    ts = []
    for _ in range(repeat):
        t = CLOCK()
        fn()
        ts.append(CLOCK() - t)
    return statistics.median(ts)


def naive_synthesis(model: Any) -> str:
    """Reference: (29) restricted-jr written directly in cvxpy (no scaling, no DPP), max margin."""
    import cvxpy as cp

    from ppmc_verify.theory.closedloop import closed_loop

    cl = closed_loop(model)
    T = cp.Variable((3, 3), symmetric=True)
    t = cp.Variable()
    S0 = np.array([[1.0, 0], [0, 1.0], [0, 0]])
    P0 = cl.F0.T @ T @ cl.F0
    cons = [S0.T @ P0 @ S0 >> t * np.eye(2), -(S0.T @ (cl.A_bar.T @ P0 + P0 @ cl.A_bar) @ S0) >> t * np.eye(2)]
    for F, E in ((cl.F1, cl.E_bar1), (cl.F2, cl.E_bar2)):
        U = cp.Variable((2, 2), symmetric=True)
        W = cp.Variable((2, 2), symmetric=True)
        P = F.T @ T @ F
        cons += [U >= 0, W >= 0, P - E.T @ W @ E >> t * np.eye(3),
                 -(cl.G_bar.T @ P + P @ cl.G_bar + E.T @ U @ E) >> t * np.eye(3),
                 cp.abs(U) <= 1, cp.abs(W) <= 1]
    cons += [cp.abs(T) <= 1, t <= 1]
    prob = cp.Problem(cp.Maximize(t), cons)
    prob.solve(solver="CLARABEL")
    return prob.status


def main() -> dict[str, Any]:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="gain sets for the re-solve benchmark")
    args = ap.parse_args()

    from ppmc_verify.checker import core as ck
    from ppmc_verify import lmi
    from ppmc_verify.pipeline.certify import certify
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.model import build_model

    gs = default_gainset()
    model = build_model(gs)
    out: dict[str, Any] = {}

    # 1. certify (warm) vs naive
    t_cold0 = CLOCK()
    certify(gs, variant="restricted-jr")
    out["certify_first_call_s"] = CLOCK() - t_cold0
    out["certify_s"] = _time(lambda: certify(gs, variant="restricted-jr"))
    out["certify_auto_all_variants_s"] = _time(lambda: certify(gs, variant="auto"), repeat=3)
    out["naive_status"] = naive_synthesis(model)
    out["naive_s"] = _time(lambda: naive_synthesis(model))

    # 2. checker vs float eigenvalue check
    cert = json.loads(certify(gs, variant="restricted-jr").certificate.to_json())
    out["checker_s"] = _time(lambda: ck.check_certificate(cert), repeat=10)

    def float_check() -> bool:
        sysx = ck.ppmc_system(cert["gainset"], cert["variant"])
        V = {k: ck.fmatrix(v, k) for k, v in cert["variables"].items()}
        blocks = ck.lmi_matrices(sysx, V["T"], {1: V["U1"], 2: V["U2"]}, {1: V["W1"], 2: V["W2"]})
        return all(np.linalg.eigvalsh(np.array(M, dtype=float))[0] > 0 for M in blocks.values())

    out["float_check_s"] = _time(float_check, repeat=10)

    # 2b. the checker as a fresh process (what CI pays per file) vs an empty interpreter
    import subprocess
    import sys
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        fh.write(json.dumps(cert))
    code = f"from ppmc_verify.checker.core import check_file; assert check_file({fh.name!r}).success"
    wall = []
    for c in (code, "pass"):
        t = time.perf_counter()
        for _ in range(3):
            subprocess.run([sys.executable, "-c", c], check=True)
        wall.append((time.perf_counter() - t) / 3)
    out["checker_process_s"], out["python_empty_s"] = wall

    # 3. DPP re-solves across gain sets vs rebuilding
    rng = np.random.default_rng(0)
    models = []
    for _ in range(args.n):
        f = np.exp(rng.uniform(-0.3, 0.3, size=4))
        g = gs.with_updates(**{"controller.k1": 1600 * f[0], "controller.k2": 80 * f[1],
                               "controller.l1": 2000 * f[2], "controller.l2": 50 * f[3]})
        models.append(build_model(g))
    lmi.synthesize_ppmc(models[0], "restricted-jr", headroom=None, diagnose=False)  # compile once
    t, tw = CLOCK(), time.perf_counter()
    reuse = [lmi.synthesize_ppmc(m, "restricted-jr", headroom=None, diagnose=False) for m in models]
    out["reuse_per_s"] = args.n / (CLOCK() - t)
    out["reuse_per_s_wall"] = args.n / (time.perf_counter() - tw)
    k = min(args.n, 20)
    t = CLOCK()
    rebuilt = []
    for m in models[:k]:
        lmi.synthesis._CACHE.clear()
        rebuilt.append(lmi.synthesize_ppmc(m, "restricted-jr", headroom=None, diagnose=False))
    out["rebuild_per_s"] = k / (CLOCK() - t)
    out["reuse_certified"] = sum(r.success for r in reuse)
    out["agree_on_first_k"] = all(a.status == b.status for a, b in zip(reuse[:k], rebuilt))
    out["n"] = args.n

    import os

    print(f"CPU time of this process (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"{'benchmark':44s} {'tool':>12s} {'reference':>12s} {'ratio':>8s}")
    print(f"{'certify restricted-jr, warm [s] vs naive':44s} {out['certify_s']:12.4f} {out['naive_s']:12.4f} "
          f"{out['naive_s'] / out['certify_s']:8.2f}x")
    print(f"{'certify vs target 1 s':44s} {out['certify_s']:12.4f} {1.0:12.4f} {1.0 / out['certify_s']:8.1f}x")
    print(f"{'certify first call (compile) [s]':44s} {out['certify_first_call_s']:12.4f}")
    print(f"{'certify --variant auto (4 variants) [s]':44s} {out['certify_auto_all_variants_s']:12.4f}")
    print(f"{'exact checker [s] vs float eigvalsh':44s} {out['checker_s']:12.4f} {out['float_check_s']:12.4f} "
          f"{out['checker_s'] / out['float_check_s']:8.2f}x slower")
    print(f"{'checker as a fresh process [s, wall] vs empty':44s} {out['checker_process_s']:12.4f} "
          f"{out['python_empty_s']:12.4f} {out['checker_process_s'] / out['python_empty_s']:8.1f}x")
    print(f"{'exact checker vs target 0.2 s':44s} {out['checker_s']:12.4f} {0.2:12.4f} {0.2 / out['checker_s']:8.1f}x")
    print(f"{'re-solves/s: DPP reuse vs rebuild':44s} {out['reuse_per_s']:12.1f} {out['rebuild_per_s']:12.1f} "
          f"{out['reuse_per_s'] / out['rebuild_per_s']:8.1f}x")
    print(f"{'re-solves/s vs target 50/s':44s} {out['reuse_per_s']:12.1f} {50.0:12.1f} {out['reuse_per_s'] / 50:8.1f}x")
    print(f"{'re-solves/s (wall clock, same run)':44s} {out['reuse_per_s_wall']:12.1f}")
    print(f"certified {out['reuse_certified']}/{args.n} perturbed gain sets; reuse and rebuild agree: {out['agree_on_first_k']}; "
          f"naive formulation status: {out['naive_status']}")
    return out


if __name__ == "__main__":
    main()
