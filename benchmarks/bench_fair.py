"""The simulation against a *fair* per-step QP reference, and the continuous-time mode's cost.

Run:  python benchmarks/bench_fair.py [--steps N] [--repeat R]

References, side by side in one process on the same sampled-data loop (same plant map,
observer, load; Case III, PPMC):

* naive -- build a new cvxpy problem of the QP (21) at every sample and solve it
  (``bench_simulate.naive_qp_loop``: what the README's old ratio was measured against);
* fair  -- build the problem once with cvxpy ``Parameter``s (v, alpha_1, alpha_2; DPP, so
  cvxpy compiles it once) and re-solve it at every sample with Clarabel: what an engineer
  who solves a QP per DSP step would write.

Both are run for ``--steps`` samples and scaled to the 20,001 samples of a 20 s run.  The
tool's run is full length.  The continuous-time mode (controller inside the integrator) is
timed against the sampled run of the same case.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cvxpy as cp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_simulate import naive_qp_loop, qp_reference_loop  # noqa: E402

from ppmc_verify.sim.simulate import simulate  # noqa: E402
from ppmc_verify.theory.gainset import default_gainset  # noqa: E402


def fair_solver(b: float):
    """The fair reference: the QP (21) built once with cvxpy Parameters (DPP: compiled once), re-solved."""
    u = cp.Variable()
    v, a1, a2 = cp.Parameter(), cp.Parameter(), cp.Parameter()
    prob = cp.Problem(cp.Minimize(0.5 * cp.square(u - v)), [a1 + b * u >= 0, a2 - b * u >= 0])
    assert prob.is_dpp()

    def solve(vv: float, aa1: float, aa2: float) -> float:
        v.value, a1.value, a2.value = vv, aa1, aa2
        prob.solve(solver=cp.CLARABEL)
        if prob.status != cp.OPTIMAL:  # "optimal_inaccurate" is a failure too
            raise RuntimeError(f"fair QP: {prob.status}")
        return float(u.value)

    return solve


def fair_qp_loop(gs, case: str, steps: int) -> tuple[float, np.ndarray]:
    """Seconds per sample of the per-step QP loop with one DPP-compiled problem, and its e trace."""
    return qp_reference_loop(gs, case, steps, fair_solver)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=600, help="samples of each per-step QP reference")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    gs = default_gainset()
    simulate(gs, "I", "ppmc", duration=0.01)  # one-off derivation outside the timings
    fair, e_fair = fair_qp_loop(gs, "III", args.steps)
    naive, e_naive = naive_qp_loop(gs, "III", args.steps)
    ref = simulate(gs, "III", "ppmc", duration=args.steps / 1000)
    tool = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = simulate(gs, "III", "ppmc")
        tool.append(time.perf_counter() - t0)
    assert len(r.t) == 20001
    cont = []
    for _ in range(max(1, args.repeat - 1)):
        t0 = time.perf_counter()
        simulate(gs, "III", "ppmc", continuous=True)
        cont.append(time.perf_counter() - t0)
    tt = statistics.median(tool)
    print(f"per-step QP references, {args.steps} samples: fair (DPP, compiled once) {fair * 1e3:.3f} ms/sample, "
          f"naive (rebuilt) {naive * 1e3:.3f} ms/sample; max |e_fair - e_tool| = {np.max(np.abs(e_fair - ref.e)):.2e} rad, "
          f"max |e_naive - e_tool| = {np.max(np.abs(e_naive - ref.e)):.2e} rad")
    print("| what | tool | fair reference (DPP) | ratio | naive reference (rebuilt) | ratio |")
    print("|---|---|---|---|---|---|")
    print(f"| one 20 s run, Case III, PPMC (median of {args.repeat}) | {tt:.3f} s | {fair * 20001:.1f} s | "
          f"{fair * 20001 / tt:.0f} x | {naive * 20001:.1f} s | {naive * 20001 / tt:.0f} x |")
    tc = statistics.median(cont)
    print(f"| continuous-time mode, same run | {tc:.2f} s | sampled run {tt:.3f} s | {tc / tt:.1f} x slower | | |")


if __name__ == "__main__":
    main()
