"""The conditions sweep against the batch checker it calls: where the per-point time goes.

Run:  python benchmarks/bench_sweep_gap.py [--points N]

Side by side in one process on the same grid (k1 x k2 around the paper's gains):
the sweep (``run_sweep`` in process, CSV journal written) and ``check_conditions_batch``
alone on the same gain sets (no validation, no rows, no file).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from ppmc_verify.sweep.executors import SerialExecutor
from ppmc_verify.sweep.points import generate_points, point_gainset
from ppmc_verify.sweep.run import run_sweep
from ppmc_verify.sweep.load import load_sweep_spec
from ppmc_verify.theory.conditions import batch_params, check_conditions_batch
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=4000)
    args = ap.parse_args()
    n = int(math.sqrt(args.points))
    gs = default_gainset()
    with tempfile.TemporaryDirectory() as tmp:
        spec_file = Path(tmp) / "s.toml"
        spec_file.write_text(f'name = "gap"\ncompute = ["conditions"]\n[axes]\n'
                             f'k1 = {{ linspace = [1000, 3000, {n}] }}\nk2 = {{ linspace = [50, 150, {n}] }}\n')
        sp = load_sweep_spec(spec_file, gainset=gs)
        run_sweep(sp, gs, out=None, executor=SerialExecutor())  # warm (imports, caches)
        t0 = time.perf_counter()
        run_sweep(sp, gs, out=Path(tmp) / "o.csv", executor=SerialExecutor(), force=True)
        t_sweep = time.perf_counter() - t0
        pts = generate_points(sp)
        t0 = time.perf_counter()
        gss = [point_gainset(gs, sp, p) for p in pts]
        t_valid = time.perf_counter() - t0
        models = [build_model(g) for g in gss]
        t0 = time.perf_counter()
        check_conditions_batch(batch_params(models))
        t_batch = time.perf_counter() - t0
    print(f"| what ({sp.n_points} points) | points/s |")
    print("|---|---|")
    print(f"| sweep, conditions only, in process, CSV journal | {sp.n_points / t_sweep:,.0f} |")
    print(f"| of which: the per-point gain sets (validation) | {sp.n_points / t_valid:,.0f} |")
    print(f"| `check_conditions_batch` alone, same gain sets | {sp.n_points / t_batch:,.0f} |")


if __name__ == "__main__":
    main()
