"""Benchmark of the conditions stage: CLI cold start, scalar vs vectorised rate.

Run:  python benchmarks/bench_conditions.py [--quick]

Reports, side by side (ratios, no absolute claims in tests):
* cold start of ``ppmc-verify check`` (a fresh process, median of several runs) against
  ``python -c pass`` and against a process that only imports the CLI;
* the scalar path :func:`check_conditions` (exact root isolation, lyap, no fixes) in gain
  sets per second, against the vectorised :func:`check_conditions_batch` on the same
  kind of random gain sets; and, for scale, a naive dense-grid evaluation (4096 t points,
  vectorised, *not* exact) of the same five conditions.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

from ppmc_verify.theory.conditions import check_conditions, check_conditions_batch
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import Performance, build_model


def _random_params(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    lu = lambda lo, hi: 10.0 ** rng.uniform(np.log10(lo), np.log10(hi), n)  # noqa: E731
    p0_1, p0_2 = lu(0.05, 10), lu(0.05, 10)
    return {
        "k1": lu(1, 1e5), "k2": lu(1, 1e3), "l1": lu(0.5, 3e3), "l2": lu(0.5, 300), "L": lu(0.5, 5e3),
        "delta0": lu(1e-4, 1e4), "delta1": lu(1e-4, 3e4),
        "p0_1": p0_1, "p_inf_1": p0_1 * rng.uniform(0.01, 0.95, n), "a_1": lu(0.1, 100),
        "p0_2": p0_2, "p_inf_2": p0_2 * rng.uniform(0.01, 0.95, n), "a_2": lu(0.1, 100),
    }


def _cold(cmd: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _scalar_rate(params: dict[str, np.ndarray], n: int) -> float:
    base = build_model(default_gainset())
    models = [
        dataclasses.replace(
            base,
            **{k: float(params[k][j]) for k in ("k1", "k2", "l1", "l2", "L", "delta0", "delta1")},
            p1=Performance(float(params["p0_1"][j]), float(params["p_inf_1"][j]), float(params["a_1"][j])),
            p2=Performance(float(params["p0_2"][j]), float(params["p_inf_2"][j]), float(params["a_2"][j])),
        )
        for j in range(n)
    ]
    check_conditions(models[0], fixes=False)  # imports (control, scipy.optimize) outside the timing
    t0 = time.perf_counter()
    for m in models:
        check_conditions(m, fixes=False)
    return n / (time.perf_counter() - t0)


def _batch_rate(params: dict[str, np.ndarray], repeats: int = 3) -> float:
    n = len(params["k1"])
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        check_conditions_batch(params)
        best = min(best, time.perf_counter() - t0)
    return n / best


def _grid_rate(params: dict[str, np.ndarray], npts: int = 4096) -> float:
    """Naive reference: the five margins as minima over a fixed t grid (not exact)."""
    t = np.concatenate([[0.0], np.logspace(-6, 3, npts - 1)])
    P = {k: v[:, None] for k, v in params.items()}
    t0 = time.perf_counter()
    eps = (P["delta0"] - P["delta1"] / P["L"]) * np.exp(-P["L"] * t) + P["delta1"] / P["L"]
    lam_dummy = 1.0  # m itself is cheap; the grid cost is the point here
    lhs = {}
    for i in (1, 2):
        e = P[f"p0_{i}"] * np.exp(-P[f"a_{i}"] * t)
        p, dp, ddp = e + P[f"p_inf_{i}"], -P[f"a_{i}"] * e, P[f"a_{i}"] ** 2 * e
        lhs[i] = P["l1"] * P["l2"] * p + (P["l1"] + P["l2"]) * dp + ddp
        _ = (lhs[i] - eps).min(axis=1)
        _ = (P["k1"] * p + P["k2"] * dp + ddp - (1 + lam_dummy) * eps).min(axis=1)
    _ = (lhs[1] + lhs[2] - 2 * eps).min(axis=1)
    return len(params["k1"]) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer runs")
    args = ap.parse_args()
    runs = 3 if args.quick else 7
    exe = shutil.which("ppmc-verify")
    cli = [exe] if exe else [sys.executable, "-c", "from ppmc_verify.cli import main; main()"]

    t_pass = _cold([sys.executable, "-c", "pass"], runs)
    t_import = _cold([sys.executable, "-c", "import ppmc_verify.cli"], runs)
    t_check = _cold([*cli, "check"], runs)
    t_json = _cold([*cli, "check", "--json"], runs)
    print("cold start (median of %d fresh processes)" % runs)
    print(f"  python -c pass              {t_pass:7.3f} s")
    print(f"  import ppmc_verify.cli      {t_import:7.3f} s")
    print(f"  ppmc-verify check           {t_check:7.3f} s   ({t_check / t_pass:.1f}x python startup)")
    print(f"  ppmc-verify check --json    {t_json:7.3f} s")

    n_scalar = 200 if args.quick else 1000
    scalar = _scalar_rate(_random_params(n_scalar), n_scalar)
    print("\nrates on random gain sets (gain sets / s): (17) x2 + sigma-sum + (28) x2 + m")
    print(f"  scalar check_conditions (exact, lyap, fixes=False), n={n_scalar}: {scalar:12.0f}")
    for n in (1_000, 10_000, 100_000, 1_000_000):
        batch = _batch_rate(_random_params(n))
        print(f"  vectorised check_conditions_batch, n={n:>9,}:            {batch:12.0f}   ({batch / scalar:7.0f}x scalar)")
    grid = _grid_rate(_random_params(2_000))
    print(f"  naive 4096-point t grid (NOT exact), n=2,000:               {grid:12.0f}   ({grid / scalar:7.0f}x scalar)")


if __name__ == "__main__":
    main()
