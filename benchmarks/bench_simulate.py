"""Benchmark of the simulation stage: one 20 s run per controller, and a 1000-variant batch.

Run:  python benchmarks/bench_simulate.py [--quick]

Side by side with a naive reference: the same sampled-data loop (same plant map, observer,
load) in which the PPMC command of every sample is obtained by building and solving the
QP (21) with cvxpy (Clarabel) -- the "solve a QP per DSP step" implementation.  The naive
loop is run for ``--naive-steps`` samples and its per-sample cost is scaled to 20,000
samples (stated in the output); the tool's runs are full length.
"""

from __future__ import annotations

import argparse
import math
import time

import cvxpy as cp
import numpy as np

from ppmc_verify.sim.controllers import DiscreteObserver
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.sim.plant import PmsmPlantParameters, sample_plant
from ppmc_verify.sim.scenarios import builtin_case
from ppmc_verify.sim.batch import simulate_batch
from ppmc_verify.sim.simulate import model_for, simulate


def qp_reference_loop(gs, case: str, steps: int, make_solve) -> tuple[float, np.ndarray]:
    """Seconds per sample of the per-step QP reference loop, and its e trace (for a sanity check).

    ``make_solve(b)`` is called before the timing starts and returns ``solve(v, a1, a2) -> u``:
    the minimiser of (u - v)^2 / 2 subject to a1 + b u >= 0, a2 - b u >= 0 (the QP (21)).
    The loop around it (plant map, observer, law inputs) is the same for every reference.
    """
    scn = builtin_case(case).resolved_for(gs)
    gsc = scn.gainset_for(gs)
    m = model_for(gs, scn)
    p = PmsmPlantParameters.from_gainset(gsc)
    h = 1.0 / gsc.controller.sample_rate
    t = np.arange(steps + 1) * h
    sp = sample_plant(p, scn.load, t[:-1], h, 10)
    obs = DiscreteObserver(m.L, h, p.b, discretisation=gsc.implementation.observer_discretisation)
    solve = make_solve(m.b)
    x = np.array([scn.theta0, scn.omega0])
    es = []
    t0 = time.perf_counter()
    for k in range(steps + 1):
        tk = t[k]
        rd = [float(m.reference(tk, o)) for o in range(3)]
        x1, x2 = x[0] - rd[0], x[1] - rd[1]
        f = -p.friction * x[1] - rd[2]
        dh = obs.update(x2, f)
        P1, DP1, DDP1 = float(m.p1.p(tk)), float(m.p1.dp(tk)), float(m.p1.ddp(tk))
        P2, DP2, DDP2 = float(m.p2.p(tk)), float(m.p2.dp(tk)), float(m.p2.ddp(tk))
        eps = float(m.eps(tk))
        l1, l2 = m.l1, m.l2
        a1 = f + (l1 + l2) * (x2 + DP1) + l1 * l2 * (x1 + P1) + DDP1 + dh - eps
        a2 = -f + (l1 + l2) * (DP2 - x2) + l1 * l2 * (P2 - x1) + DDP2 - dh - eps
        v = -(m.k1 * x1 + m.k2 * x2 + f + dh) / m.b
        i = min(max(solve(v, a1, a2), -p.i_max), p.i_max)
        obs.hold(i)
        es.append(x1)
        if k < steps:
            x = sp.Phi @ x + sp.Gamma * i + sp.F[k]
    return (time.perf_counter() - t0) / (steps + 1), np.array(es)


def naive_solver(b: float):
    """The naive reference: a new cvxpy problem of the QP (21) built and solved at every sample."""
    def solve(v: float, a1: float, a2: float) -> float:
        u = cp.Variable()
        prob = cp.Problem(cp.Minimize(0.5 * cp.square(u - v)), [a1 + b * u >= 0, a2 - b * u >= 0])
        prob.solve(solver=cp.CLARABEL)
        if prob.status != cp.OPTIMAL:  # "optimal_inaccurate" is a failure too
            raise RuntimeError(f"naive QP: {prob.status}")
        return float(u.value)

    return solve


def naive_qp_loop(gs, case: str, steps: int) -> tuple[float, np.ndarray]:
    """Seconds per sample of the per-step cvxpy QP loop (rebuilt every sample), and its e trace."""
    return qp_reference_loop(gs, case, steps, naive_solver)


def naive_plant_seconds_per_sample(gs, steps: int) -> float:
    """Seconds per sample to integrate the plant (30) over one period with scipy's solve_ivp (held current)."""
    from scipy.integrate import solve_ivp

    p = PmsmPlantParameters.from_gainset(gs)
    scn = builtin_case("III")
    h = 1.0 / gs.controller.sample_rate
    x = np.array([0.0, 0.0])
    t0 = time.perf_counter()
    for k in range(steps):
        tk = k * h

        def rhs(t, y):
            T = float(scn.load(np.array([t]))[0])
            return [y[1], -p.friction_true * y[1] + p.b_true * 1.0 - T / p.J_true]

        x = solve_ivp(rhs, (tk, tk + h), x, rtol=1e-10, atol=1e-12).y[:, -1]
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer variants and naive steps")
    ap.add_argument("--naive-steps", type=int, default=None)
    ap.add_argument("--variants", type=int, default=None)
    args = ap.parse_args()
    gs = default_gainset()
    naive_steps = args.naive_steps or (200 if args.quick else 1000)
    nvar = args.variants or (100 if args.quick else 1000)
    # warm caches (sympy derivations) outside the timings, and say how long they take
    t0 = time.perf_counter()
    simulate(gs, "I", "ppmc", duration=0.01)
    simulate(gs, "I", "ppc", duration=0.01)
    print(f"one-off derivations (closedloop + PPC sympy), cold: {time.perf_counter() - t0:.2f} s")
    per_sample, e_naive = naive_qp_loop(gs, "III", naive_steps)
    naive_run = per_sample * 20001
    ref = simulate(gs, "III", "ppmc", duration=naive_steps / 1000)
    print(f"naive per-step cvxpy QP loop: {per_sample * 1e3:.3f} ms/sample -> {naive_run:.1f} s per 20 s run "
          f"(measured on {naive_steps} samples; max |e_naive - e_tool| = {np.max(np.abs(e_naive - ref.e)):.2e} rad)")
    print("| what | tool | naive reference | ratio |")
    print("|---|---|---|---|")
    for ctrl in ("baseline", "ppmc", "ppc"):
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            r = simulate(gs, "III", ctrl)
            times.append(time.perf_counter() - t0)
        best = min(times)
        assert len(r.t) == 20001
        print(f"| one 20 s run (20,000 samples), Case III, {ctrl} | {best:.3f} s | {naive_run:.1f} s | "
              f"{naive_run / best:.0f} x |")
    # the fidelity options (issue 14): same run with each; the plant map with a split period or a current state
    # against a naive plant integration (scipy solve_ivp per period, rtol 1e-10) of the same held inputs
    ref_e = simulate(gs, "III", "ppmc", duration=0.2).e
    per_naive = naive_plant_seconds_per_sample(gs, 200)
    for label, kw in (("euler (default)", {}), ("exact-hold", {"observer_discretisation": "exact-hold"}),
                      ("delay 0.5 sample", {"delay_samples": 0.5}),
                      ("first-order current loop 1e-4 s", {"current_loop": "first-order", "current_loop_tau": 1e-4})):
        t0 = time.perf_counter()
        r = simulate(gs, "III", "ppmc", **kw)
        tt = time.perf_counter() - t0
        print(f"| one 20 s run, Case III, PPMC, {label} | {tt:.3f} s | plant by solve_ivp per period: "
              f"{per_naive * 20001:.1f} s | {per_naive * 20001 / tt:.0f} x |")
    assert ref_e.size == 201
    if not args.quick:
        from ppmc_verify.sim.assumption1 import assumption1_analysis
        from ppmc_verify.sim.fidelity import observer_fidelity
        from ppmc_verify.sim.sensitivity import sensitivity_table

        for label, fn in (("observer fidelity study (Cases I-III x baseline, PPMC; 6 continuous + 18 sampled 20 s runs)",
                           lambda: observer_fidelity(gs)),
                          ("sensitivity table (Cases I-III, PPMC, 10 runs each)", lambda: sensitivity_table(gs)),
                          ("Assumption 1 by segment (Cases I-III, PPMC)", lambda: assumption1_analysis(gs))):
            t0 = time.perf_counter()
            fn()
            print(f"| {label} | {time.perf_counter() - t0:.1f} s | - | - |")
    rng = np.random.default_rng(5)
    variants = {"plant.inertia_error": rng.uniform(-0.3, 0.3, nvar), "load_scale": rng.uniform(0.5, 1.5, nvar),
                "controller.k1": rng.uniform(900, 2500, nvar)}
    for ctrl in ("baseline", "ppmc"):
        t0 = time.perf_counter()
        br = simulate_batch(gs, "III", ctrl, variants)
        tb = time.perf_counter() - t0
        # single runs of a few variants, scaled
        ns = 3
        t0 = time.perf_counter()
        for i in range(ns):
            g = gs.with_updates(**{"plant.inertia_error": float(variants["plant.inertia_error"][i]),
                                   "controller.k1": float(variants["controller.k1"][i])})
            simulate(g, "III", ctrl)
        single = (time.perf_counter() - t0) / ns * nvar
        print(f"| batch of {nvar} variants x 20 s, Case III, {ctrl} | {tb:.2f} s | naive QP: {naive_run * nvar:.0f} s; "
              f"{nvar} single runs: {single:.1f} s | {naive_run * nvar / tb:.0f} x (naive), {single / tb:.2f} x (single) |")
        assert br.n == nvar and not math.isnan(float(np.nanmax(br.max_abs_d)))


if __name__ == "__main__":
    main()
