"""Sweep throughput: points per second for conditions, LMIs and simulation; 1 vs 2 local workers.

Each measurement runs the sweep path side by side with a naive reference:

* conditions -- the vectorised batch (one numpy pass per block of 256) vs
  :func:`ppmc_verify.theory.conditions.check_conditions` point by point (root
  isolation with brentq, no fixes);
* LMIs -- the sweep's evaluator (one compiled DPP problem per process, re-used)
  vs :func:`ppmc_verify.lmi.synthesis.synthesize_ppmc` with a fresh compilation per point;
* simulation -- Case I (10 s at 1 kHz) per point;
* workers -- the same LMI and simulation sweeps on ``LocalExecutor(1)`` and
  ``LocalExecutor(2)`` (process start-up and per-process compilation included).

Run: ``python benchmarks/bench_sweep.py`` (about two minutes on 2 cores).
Prints a table; the numbers in benchmarks/README.md come from it.
"""

from __future__ import annotations

import time
import warnings

warnings.simplefilter("ignore")

from ppmc_verify import sweep as S  # noqa: E402
from ppmc_verify.sweep import evaluators as EV  # noqa: E402
from ppmc_verify.sweep.executors import LocalExecutor, SerialExecutor  # noqa: E402
from ppmc_verify.theory.gainset import default_gainset  # noqa: E402


def _spec(text: str) -> S.SweepSpec:
    return S.loads_sweep_spec(text, source="bench")


COND = """
name = "bench-cond"
compute = ["conditions"]
[axes]
k1 = { logspace = [400, 2e5, 50] }
l1 = { logspace = [100, 2e4, 40] }
delta0 = { list = [100, 8000] }
"""

LMI = """
name = "bench-lmi"
compute = ["conditions", "lmi"]
chunk_size = 4
[axes]
l1 = { logspace = [500, 8000, 8] }
l2 = { logspace = [10, 200, 8] }
[lmi]
variants = ["restricted-jr", "restricted-pd"]
"""

SIM = """
name = "bench-sim"
compute = ["simulation"]
chunk_size = 2
[axes]
"plant.inertia_error" = { linspace = [-0.3, 0.3, 8] }
velocity = { list = ["encoder", "backward_difference"] }
[simulation]
case = "I"
batch = false                            # single runs (simulate); the batched variant below flips it
"""


CPU: dict[str, float] = {}


def timed(fn, repeat: int = 1, key: str | None = None):
    """Best wall time of ``repeat`` runs (the CI machine is shared: the minimum is the least disturbed).

    With ``key``, the CPU time of this process for the best run is kept in ``CPU[key]``
    (in-process runs only): points per CPU-second do not depend on other load.
    """
    best, out = float("inf"), None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        if dt < best:
            best = dt
            if key:
                CPU[key] = time.process_time() - c0
    return best, out


def _burn(spec: S.SweepSpec) -> S.Evaluator:
    def evaluate(gainsets, spec, points):
        out = []
        for _ in points:  # fixed pure-python work (~40 ms on an idle core): the machine's own speed-up
            x = 0
            for i in range(400_000):
                x += i * i
            out.append({"x": float(x)})
        return out

    return S.Evaluator("conditions", ("x",), evaluate)


def _sleepy(spec: S.SweepSpec) -> S.Evaluator:
    def evaluate(gainsets, spec, points):
        time.sleep(0.05 * len(points))  # 50 ms per point, no CPU: measures the executor alone
        return [{"x": 1.0} for _ in gainsets]

    return S.Evaluator("conditions", ("x",), evaluate)


def main() -> None:
    gs = default_gainset()
    rows: list[tuple[str, str]] = []

    # ---------------------------------------------------------------- conditions
    spec = _spec(COND)
    S.run_sweep(_spec(COND.replace("50] }", "3] }")), out=None)  # warm imports
    dt, res = timed(lambda: S.run_sweep(spec, out=None, executor=SerialExecutor()), 3, "cond")
    from ppmc_verify.theory.conditions import check_conditions

    pts = S.generate_points(spec)[:: max(1, spec.n_points // 60)]
    gss = [S.point_gainset(gs, spec, p) for p in pts]
    dt_ref, _ = timed(lambda: [check_conditions(g, fixes=False) for g in gss])
    rate, rate_ref = spec.n_points / dt, len(gss) / dt_ref
    rows.append(("conditions only, batch, 1 process", f"{rate:,.0f} points/s ({spec.n_points} points in {dt:.2f} s; "
                 f"{spec.n_points / CPU['cond']:,.0f} per CPU-s)"))
    rows.append(("  naive: check_conditions per point", f"{rate_ref:,.1f} points/s -> batch is {rate / rate_ref:,.0f}x"))

    # ---------------------------------------------------------------- LMIs
    from ppmc_verify import lmi
    from ppmc_verify.theory.model import build_model

    spec = _spec(LMI)
    S.run_sweep(_spec(LMI.replace("8] }", "1] }")), out=None)  # compile both structures once (in-process)
    dt, res = timed(lambda: S.run_sweep(spec, out=None, executor=SerialExecutor()), 3, "lmi")
    lmi_rate = spec.n_points / dt
    n_cert = sum(bool(x) for x in res.table.column("lmi.certified"))
    rows.append((
        "conditions + 2 LMI variants, 1 process (compiled)",
        f"{lmi_rate:.1f} points/s ({spec.n_points} points, {n_cert} certified, {dt:.1f} s; "
        f"{spec.n_points / CPU['lmi']:.1f} per CPU-s)",
    ))
    pts = S.generate_points(spec)[:3]

    def naive():
        for p in pts:
            m = build_model(S.point_gainset(gs, spec, p))
            for v in ("restricted-jr", "restricted-pd"):
                lmi.synthesis._CACHE.clear()
                lmi.synthesize_ppmc(m, v, diagnose=False)

    dt_ref, _ = timed(naive)
    rows.append(("  naive: compile per point", f"{len(pts) / dt_ref:.2f} points/s -> re-use is {lmi_rate / (len(pts) / dt_ref):.0f}x"))

    # ---------------------------------------------------------------- simulation
    spec_sim = _spec(SIM)
    S.run_sweep(_spec(SIM.replace("0.3, 8] }", "0.3, 1] }")), out=None)  # warm the generated law
    dt, _ = timed(lambda: S.run_sweep(spec_sim, out=None, executor=SerialExecutor()), 3, "sim")
    rows.append(("simulation (Case I, 10 s at 1 kHz), 1 process",
                 f"{spec_sim.n_points / dt:.2f} points/s ({spec_sim.n_points} runs, {dt:.1f} s; "
                 f"{spec_sim.n_points / CPU['sim']:.2f} per CPU-s)"))
    spec_b = _spec(SIM.replace('velocity = { list = ["encoder", "backward_difference"] }',
                               'velocity = { list = ["encoder", "backward_difference"] }\n"scenario.load_scale" = { list = [0.5, 1, 2, 4] }')
                   .replace("0.3, 8] }", "0.3, 16] }").replace("chunk_size = 2", "chunk_size = 128").replace("batch = false", "batch = true"))
    assert EV.simulation_batch_plan(spec_b)[0]
    S.run_sweep(_spec(SIM.replace("0.3, 8] }", "0.3, 1] }").replace("batch = false", "batch = true")), out=None)
    dt_b, _ = timed(lambda: S.run_sweep(spec_b, out=None, executor=SerialExecutor()), 2, "simb")
    rows.append(("simulation batched (simulate_batch, 64 per call: 2 velocities x 64)",
                 f"{spec_b.n_points / dt_b:.2f} points/s ({spec_b.n_points} runs, {dt_b:.1f} s; "
                 f"{spec_b.n_points / CPU['simb']:.2f} per CPU-s) -> {spec_b.n_points / dt_b / (spec_sim.n_points / dt):.1f}x single runs"))

    # ---------------------------------------------------------------- 1 vs 2 workers
    big_lmi = _spec(LMI.replace("8] }", "18] }"))
    big_sim = _spec(SIM.replace("0.3, 8] }", "0.3, 16] }"))
    for label, sp in ((f"LMI sweep ({big_lmi.n_points} points)", big_lmi), (f"simulation sweep ({big_sim.n_points} runs)", big_sim)):
        times = {}
        for w in (1, 2):
            def run(w=w):
                with LocalExecutor(w) as ex:  # a fresh pool each time: start-up + compile counted
                    return S.run_sweep(sp, out=None, executor=ex)

            times[w], _ = timed(run, 2)
        rows.append((
            f"{label}: LocalExecutor(1) vs (2)",
            f"{times[1]:.1f} s vs {times[2]:.1f} s -> speed-up {times[1] / times[2]:.2f}x (start-up + compile included)",
        ))

    # the executor alone: an evaluator that sleeps (no CPU), so other load does not matter
    saved = dict(S.EVALUATORS)
    S.EVALUATORS.update(EV._evaluator_factories())
    try:
        sp = _spec('compute = "conditions"\nchunk_size = 2\n[axes]\nk1 = { linspace = [100, 200, 40] }')
        for label, ev in (("executor alone (40 x 50 ms sleeps)", _sleepy), ("control: fixed pure-python work (40 x ~40 ms)", _burn)):
            S.EVALUATORS["conditions"] = ev
            t = {}
            for w in (1, 2):
                def run(w=w):
                    with LocalExecutor(w) as ex:
                        return S.run_sweep(sp, out=None, executor=ex)

                t[w], _ = timed(run, 2)
            rows.append((f"{label}: (1) vs (2)", f"{t[1]:.2f} s vs {t[2]:.2f} s -> {t[1] / t[2]:.2f}x"))
    finally:
        S.EVALUATORS.clear()
        S.EVALUATORS.update(saved)

    import os

    rows.append(("load average (1, 5, 15 min) at the end", ", ".join(f"{x:.2f}" for x in os.getloadavg())))
    width = max(len(a) for a, _ in rows)
    for a, b in rows:
        print(f"{a:<{width}}  {b}")


if __name__ == "__main__":
    main()
