"""Benchmark of the conditions stage: CLI cold start, scalar vs vectorised rate, the rigorous paths.

Run:  python benchmarks/bench_conditions.py [--quick] [--rigorous-only]

The rigorous section (issue 13) reports: the validated decision time per gain set (ball
arithmetic, :mod:`ppmc_verify.theory.rigorous`) against the float decision; the checker's own
decision (:mod:`ppmc_verify.checker.conditions`, integers and fractions) -- the time check-cert
adds; the batch throughput with the near-boundary confirmation on the sweep distribution and on
a near-boundary-heavy one; and, on gain sets at relative margins 1e-6 ... 1e-14 from each
boundary, how often the float path is wrong or undecided (against the 60-digit reference of
tests/mpref.py) while the rigorous paths are always right.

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


def _median_time(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def rigorous(quick: bool) -> None:
    """Issue 13: validated decisions, the checker's time, confirmation in the batch, float errors."""
    import json
    from pathlib import Path

    from ppmc_verify.checker import conditions as cc
    from ppmc_verify.theory import rigorous as rg
    from ppmc_verify.theory.conditions import decide, _KEYS, _spec, smallest_m

    n = 40 if quick else 200
    params = _random_params(n, seed=5)
    base = build_model(default_gainset())
    models = [
        dataclasses.replace(
            base, **{k: float(params[k][j]) for k in ("k1", "k2", "l1", "l2", "L", "delta0", "delta1")},
            p1=Performance(float(params["p0_1"][j]), float(params["p_inf_1"][j]), float(params["a_1"][j])),
            p2=Performance(float(params["p0_2"][j]), float(params["p_inf_2"][j]), float(params["a_2"][j])))
        for j in range(n)]
    rg.prove_conditions(models[0])
    t0 = time.perf_counter()
    for m in models:
        rg.prove_conditions(m)
    t_rig = (time.perf_counter() - t0) / n

    def float_five(m) -> None:
        mm, _ = smallest_m(m)
        for k in _KEYS:
            s_ = _spec(m, k, mm)
            decide(s_.lhs - s_.rhs, strict=s_.strict)

    float_five(models[0])
    t0 = time.perf_counter()
    for m in models:
        float_five(m)
    t_float = (time.perf_counter() - t0) / n
    gsets = []
    for m in models:
        g = default_gainset().normalised()
        for k in ("k1", "k2", "l1", "l2", "L"):
            g["controller"][k] = getattr(m, k)
        g["disturbance"].update(delta0=m.delta0, delta1=m.delta1)
        for i in (1, 2):
            p = m.performance(i)
            g["performance"][f"p{i}"].update(p0=p.p0, p_inf=p.p_inf, a=p.a)
        gsets.append(g)
    t0 = time.perf_counter()
    for g in gsets:
        cc.check_gainset_conditions(g)
    t_chk = (time.perf_counter() - t0) / n
    paper = default_gainset().normalised()
    t_paper = _median_time(lambda: cc.check_gainset_conditions(paper), 7)
    print("\nrigorous decisions of (17) x2 + sigma-sum + (28) x2 (+ x(0) for the checker), per gain set")
    print(f"  validated, arb balls (theory/rigorous), n={n}:        {t_rig * 1e3:8.2f} ms")
    print(f"  float root isolation + lyap (theory/conditions.decide): {t_float * 1e3:8.2f} ms   "
          f"(rigorous / float = {t_rig / t_float:.1f}x)")
    print(f"  checker, integers + fractions (checker/conditions):   {t_chk * 1e3:8.2f} ms   "
          f"(paper gain set: {t_paper * 1e3:.1f} ms; goal < 50 ms)")
    src = Path(cc.__file__).read_text().splitlines()
    print(f"  checker/conditions.py: {len(src)} lines, standard library only")

    for label, nb, near in (("sweep distribution", 100_000, 0.0), ("1% of entries near a boundary", 20_000, 0.01)):
        P = _random_params(nb, seed=9)
        if near:
            # move a fraction of the entries to within ~1e-12 of the (17)_1 boundary by scaling delta
            out0 = check_conditions_batch(P, confirm_band=None)
            idx = np.flatnonzero(out0["margin_17_1"] > 0)[: int(near * nb)]
            from ppmc_verify.theory.conditions import _PointModel
            for j in idx:
                pm = _PointModel(P, int(j))
                # s* = inf lhs / eps on a dense grid is enough to land inside the safety band
                t = np.concatenate([[0.0], np.logspace(-6, 3, 4000)])
                p = pm.performance(1)
                e = p.p0 * np.exp(-p.a * t)
                lhs = pm.l1 * pm.l2 * (e + p.p_inf) - (pm.l1 + pm.l2) * p.a * e + p.a**2 * e
                eps = (pm.delta0 - pm.delta1 / pm.L) * np.exp(-pm.L * t) + pm.delta1 / pm.L
                sstar = float(np.min(lhs / eps))
                P["delta0"][j] *= sstar * (1 - 1e-12)
                P["delta1"][j] *= sstar * (1 - 1e-12)
        check_conditions_batch({k: v[:100] for k, v in P.items()})
        t0 = time.perf_counter()
        out = check_conditions_batch(P)
        t_conf = time.perf_counter() - t0
        t0 = time.perf_counter()
        check_conditions_batch(P, confirm_band=None)
        t_plain = time.perf_counter() - t0
        conf = sum(int(out[f"confirmed_{k}"].sum()) for k in rg.KEYS)
        pts = int(np.any(np.stack([out[f"confirmed_{k}"] for k in rg.KEYS]), axis=0).sum())
        print(f"  batch, {label}, n={nb:,}: {nb / t_conf:10.0f} gain sets/s with confirmation "
              f"({conf} conditions of {pts} gain sets re-decided rigorously), {nb / t_plain:10.0f} /s float only "
              f"(goal >= 10,000 /s)")

    # float errors on gain sets concentrated at the boundaries, against the 60-digit reference
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_rigorous as TR  # the near-boundary generator and the reference of the test suite
    from ppmc_verify.theory.conditions import batch_params
    from ppmc_verify.theory.gainset import gainset_from_dict

    cases = TR.near_boundary_cases(n_per_key=4 if quick else 10, seed=31)
    ms = [build_model(gainset_from_dict(g)) for _, _, g in cases]
    flt = check_conditions_batch(batch_params(ms), confirm_band=None)
    conf = check_conditions_batch(batch_params(ms))
    counts = {"cases": len(cases), "reference undecided": 0, "float wrong": 0, "float undecided": 0,
              "confirmed batch wrong": 0, "rigorous wrong": 0, "rigorous undecided": 0, "checker wrong": 0}
    by_delta: dict[str, list[int]] = {}
    for j, (key, delta, g) in enumerate(cases):
        want = TR.condition_ref(g, key)
        if want is None:
            counts["reference undecided"] += 1
            continue
        fw = "holds" if flt[f"holds_{key}"][j] else "fails" if flt[f"fails_{key}"][j] else None
        cw = "holds" if conf[f"holds_{key}"][j] else "fails" if conf[f"fails_{key}"][j] else None
        rw = rg.prove_condition(ms[j], key).status.value
        kw = {r.key: r for r in cc.check_gainset_conditions(g).rows}[key].status.value
        bucket = by_delta.setdefault(f"{abs(delta):.0e}", [0, 0, 0])
        bucket[0] += 1
        if fw is None:
            counts["float undecided"] += 1
            bucket[2] += 1
        elif fw != want:
            counts["float wrong"] += 1
            bucket[1] += 1
        counts["confirmed batch wrong"] += cw != want
        counts["rigorous wrong"] += rw != want and rw != "not established"
        counts["rigorous undecided"] += rw == "not established"
        counts["checker wrong"] += kw != want
    print("\nnear-boundary gain sets (relative margin delta at the worst t), against the 60-digit reference")
    print("  " + json.dumps(counts))
    for d, (tot, wrong, und) in sorted(by_delta.items(), key=lambda kv: -float(kv[0])):
        print(f"  |delta| = {d}: {tot:3d} cases, float path wrong {wrong:3d}, undecided {und:3d}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer runs")
    ap.add_argument("--rigorous-only", action="store_true", help="only the rigorous section (issue 13)")
    args = ap.parse_args()
    if args.rigorous_only:
        rigorous(args.quick)
        return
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
    rigorous(args.quick)


if __name__ == "__main__":
    main()
