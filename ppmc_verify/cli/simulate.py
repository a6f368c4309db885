"""`ppmc-verify simulate`: PMSM runs of Cases I-III (or a scenario file), metrics, traces, sampled-data radii.

Presents :func:`ppmc_verify.sim.simulate.run_cases`.  Traces go to ``--out DIR`` as one
CSV (header row, SI units) or NPZ per run, named ``case-<case>_<controller>[_continuous]``.
Exit code 0, or 2 on bad input (including an existing trace file without --force).
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ppmc_verify.errors import InputError
if TYPE_CHECKING:  # the stage (scipy, sympy) is imported only when the command runs
    from ppmc_verify.sim.simulate import CaseRuns, SimulationResult
from ._app import EXIT_OK, FORCE_OPT, GAINSET_ARG, JSON_OPT, app, console, edge, kv_table, load, print_json, progress, show_progress

_UNITS = {"t": "s", "theta": "rad", "omega": "rad/s", "e": "rad", "e_dot": "rad/s", "u_cmd": "A", "u_applied": "A",
          "d": "rad/s^2", "d_hat": "rad/s^2", "d_dot": "rad/s^3", "mode": "-", "p1": "rad", "p2": "rad",
          "feasible": "-", "T_L": "N m"}


def trace_name(case: str, controller: str, continuous: bool, fmt: str) -> str:
    """``case-<case>_<controller>[_continuous].<fmt>`` (the case name made filename-safe)."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in case)
    return f"case-{safe}_{controller}{'_continuous' if continuous else ''}.{fmt}"


def trace_filename(run: SimulationResult, fmt: str) -> str:
    return trace_name(run.case, run.controller, run.continuous, fmt)


def trace_bytes(run: SimulationResult, fmt: str) -> bytes:
    import numpy as np

    tr = run.traces()
    if fmt == "npz":
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: np.asarray(v, dtype=float if k not in ("mode",) else np.int8) for k, v in tr.items()})
        return buf.getvalue()
    cols = list(tr)
    data = np.column_stack([np.asarray(tr[c], dtype=float) for c in cols])
    buf = io.StringIO()
    buf.write(",".join(f"{c} [{_UNITS.get(c, '-')}]" for c in cols) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.10g")
    return buf.getvalue().encode()


def parse_window(text: str) -> tuple[float, float]:
    """``T0:T1`` [s] -> (T0, T1); one-line InputError naming the flag otherwise (no eval)."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        t0, t1 = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(f"--window = {text!r}: must be T0:T1, two numbers of seconds (e.g. 5:20)") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 < t1):
        raise InputError(f"--window = {text!r}: must satisfy 0 <= T0 < T1, both finite")
    return t0, t1


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    return f"{x:.{digits}g}"


def _max_applied(run: SimulationResult) -> float | None:
    import numpy as np

    u = np.asarray(run.traces().get("u_applied", []), dtype=float)
    u = u[np.isfinite(u)]  # NaN marks a sample not reached
    return float(np.max(np.abs(u))) if u.size else None


def render(res: CaseRuns) -> None:
    out = console
    headers = ["case", "ctrl", "viol. frac", "max viol [rad]", "max viol between samples [rad]", "entry [s]",
               "max|e| ss [rad]", "rms e ss [rad]", "max|i*| cmd [A]", "max|i| applied [A]", "sat frac", "active frac",
               "max|d|", "max|d'|", "diverged"]
    rows = []
    for r in res.runs:
        m = r.metrics
        name = r.controller + (" (ct)" if r.continuous else "")
        if m is None:  # not applicable: no metrics, the reason and the time are printed below
            rows.append([r.case, name, *(["n/a"] * (len(headers) - 2))])
            continue
        rows.append([r.case, name, _fmt(m.violation_fraction), _fmt(m.max_violation),
                     _fmt(m.max_violation_between_samples), _fmt(m.entry_time),
                     _fmt(m.max_abs_error_ss), _fmt(m.rms_error_ss), _fmt(m.max_current), _fmt(_max_applied(r)),
                     _fmt(m.saturated_fraction), _fmt(m.active_fraction), _fmt(m.max_abs_d),
                     _fmt(m.max_abs_d_dot), _fmt(m.diverged)])
    kv_table(out, f"PMSM simulation -- {res.gainset}", headers, rows,
             justify={h: "right" for h in headers[2:]}, head_cols=2)
    out.print("i* is the unsaturated current command of the controller, i the current applied after the "
              "saturation |i| <= i_max; entry = the last sample outside the envelope; metric definitions: "
              "docs/simulation.md", markup=False)
    measured = [r for r in res.runs if r.metrics is not None]
    if measured:
        m = measured[0].metrics
        out.print(f"Assumption 1: delta0 = {m.delta0:g} rad/s^2, delta1 = {m.delta1:g} rad/s^3 (d' is the "
                      "sample-to-sample difference, so current steps count)")
        d0 = max(r.metrics.d_bound_apriori for r in measured)
        d1 = max(r.metrics.d_dot_bound_apriori for r in measured)
        out.print(f"a-priori bound from the load profiles and the inertia mismatch (for the gain set's disturbance table): delta0 >= "
                  f"{d0:.5g}, delta1 >= {d1:.5g} (the current-rate term of d' is not bounded a priori under ZOH)")
    for r in res.runs:
        if r.message != "ok":
            out.print(f"note ({r.case}, {r.controller}): {r.message}")
    if res.runs:
        out.print("interpretation: " + "; ".join(res.runs[0].interpretation))
    sd = res.sampled_data
    kv_table(out, f"sampled-data modes at h = {sd.sample_period:g} s (per-mode spectral radius: information, not a "
             "verdict on the switched loop)", ["mode", "model", "spectral radius", "critical rate [Hz]"],
             [[r.mode, r.model, f"{r.spectral_radius:.4f}", _fmt(r.critical_rate_hz)] for r in sd.rows],
             justify={"spectral radius": "right", "critical rate [Hz]": "right"}, head_cols=2)
    out.print(f"sampled data ({sd.status.value}): {sd.message}", markup=False)
    if res.ppc_derivation:
        out.print(f"PPC (31): {res.ppc_derivation['message']}")


@app.command("simulate")
@edge
def simulate_cmd(
    gainset: Path = GAINSET_ARG,
    case: str = typer.Option("all", "--case", help="I, II, III, all, or a scenario TOML file."),
    controller: str = typer.Option("all", "--controller", help="baseline, ppmc, ppc or all."),
    continuous: bool = typer.Option(False, "--continuous", help="Controller inside the integrator (no ZOH)."),
    out: Path = typer.Option(None, "--out", help="Directory for the traces (one file per run)."),
    fmt: str = typer.Option("csv", "--format", help="Trace format: csv or npz."),
    velocity: str = typer.Option(None, "--velocity", help="Override [implementation] velocity: exact, "
                                 "backward-difference or encoder."),
    delay: float = typer.Option(None, "--delay", help="Override [implementation] delay_samples: the computation "
                                "delay as a fraction of the sample period, 0 to 1."),
    observer_current: str = typer.Option(None, "--observer-current", help="Override: saturated or commanded."),
    observer_discretisation: str = typer.Option(None, "--observer-discretisation",
                                                help="Override [implementation] observer_discretisation: euler, "
                                                "exact-hold or tustin."),
    current_loop: str = typer.Option(None, "--current-loop", help="Override: ideal or first-order."),
    current_loop_tau: float = typer.Option(None, "--current-loop-tau", help="Override: the first-order current loop's "
                                           "time constant [s]."),
    duration: float = typer.Option(None, "--duration", help="Run length [s] (default: the case's, 20 s for I-III)."),
    window: str = typer.Option(None, "--window", help="Steady-state window T0:T1 [s] for max|e| ss and rms e ss "
                               "(default: from max(5/a, first entry + 1 s) to the end)."),
    current_bound_in_qp: bool = typer.Option(None, "--current-bound-in-qp/--no-current-bound-in-qp",
                                             help="Override: the current bound as a QP constraint.", show_default=False),
    study: list[str] = typer.Option([], "--study", help="Also run a fidelity study (repeatable): fidelity (each "
                                    "observer discretisation against the continuous-time loop), sensitivity (the "
                                    "headline metrics under each implementation choice), assumption1 (d, d' and e_d "
                                    "by segment, the delta0/delta1 each case implies). On the --case cases; "
                                    "--duration scales them."),
    force: bool = FORCE_OPT,
    json_output: bool = JSON_OPT,
) -> None:
    """Simulate the PMSM under the controllers: metrics table, traces, sampled-data spectral radii.

    Implementation choices come from the gain set's [implementation]
    table; the --velocity, --delay, --observer-current, --observer-discretisation, --current-loop,
    --current-loop-tau and --current-bound-in-qp flags override them
    (for the runs and the sampled-data analysis alike).
    """
    gs = load(gainset)
    changes = {f"implementation.{k}": v for k, v in (("velocity", velocity), ("delay_samples", delay),
                                                      ("observer_current", observer_current),
                                                      ("observer_discretisation", observer_discretisation),
                                                      ("current_loop", current_loop),
                                                      ("current_loop_tau", current_loop_tau),
                                                      ("current_bound_in_qp", current_bound_in_qp)) if v is not None}
    if changes:
        gs = gs.with_updates(**changes)
    run_opts: dict = {}
    if duration is not None:
        if not (math.isfinite(duration) and 0 < duration <= 3600):
            raise InputError(f"--duration = {duration!r}: must be a number of seconds in (0, 3600]")
        run_opts["duration"] = duration
    if window is not None:
        run_opts["window"] = parse_window(window)
    cases = ["I", "II", "III"] if case.lower() == "all" else [case]
    for st in study:
        if st not in STUDIES:
            raise InputError(f"--study = {st!r}: must be one of {', '.join(STUDIES)}")
    from ppmc_verify.sim.simulate import CONTROLLERS, run_cases

    ctrls = list(CONTROLLERS) if controller.lower() == "all" else [controller.lower()]
    for c in ctrls:
        if c not in CONTROLLERS:
            raise InputError(f"--controller = {controller!r}: must be one of baseline, ppmc, ppc, all")
    if fmt not in ("csv", "npz"):
        raise InputError(f"--format = {fmt!r}: must be csv or npz")
    if out is not None and out.exists() and not out.is_dir():
        raise InputError(f"--out = '{out}': exists and is not a directory")
    from ppmc_verify.fileio import atomic_write, check_writable
    from ppmc_verify.sim.scenarios import resolve_scenario

    scenarios = [resolve_scenario(c) for c in cases]
    if out is not None:  # the trace files are known before the runs: refuse an existing one before the work
        check_writable([out / trace_name(s.name, c, continuous, fmt) for s in scenarios for c in ctrls], force=force)
    stages = iter([f"Case {s.name}, {c}" for s in scenarios for c in ctrls])
    with progress(show_progress(json_output), "simulate", total=len(cases) * len(ctrls)) as advance:
        advance(0, next(stages, None))
        res = run_cases(gs, scenarios, ctrls, continuous=continuous, progress=lambda n=1: advance(n, next(stages, "sampled-data analysis")),
                        **run_opts)
        if res is not None and getattr(res, "sampled_data", None) is None:
            from dataclasses import replace

            from ppmc_verify.sampled.modes import sampled_data_analysis

            res = replace(res, sampled_data=sampled_data_analysis(gs))
    if out is not None:
        paths = [out / trace_filename(r, fmt) for r in res.runs]
        check_writable(paths, force=force)
        for r, p in zip(res.runs, paths):
            atomic_write(p, trace_bytes(r, fmt), force=force)
    studies = {}
    if study:
        with progress(show_progress(json_output), "fidelity studies", total=len(study)) as advance:
            for st in dict.fromkeys(study):
                studies[st] = run_study(st, gs, cases, duration)
                advance(1)
    if json_output:
        sim = _simulation_verdict(res)
        doc = {"verdict": sim.status.value, "verdicts": [sim.to_dict()], **res.to_dict()}
        if out is not None:
            for run, p in zip(doc["runs"], paths):
                run["trace_file"] = str(p)
        if studies:
            doc["studies"] = {k: v.to_dict() for k, v in studies.items()}
        print_json(doc)
    else:
        render(res)
        for name, r in studies.items():
            render_study(name, r)
        if out is not None:
            console.print(f"traces written to {out}/ ({len(res.runs)} {fmt} files)")
    raise typer.Exit(EXIT_OK)


def _simulation_verdict(res: CaseRuns):  # noqa: ANN202 - a verdicts.Verdict, imported lazily
    """The Simulation claim (:func:`ppmc_verify.verdicts.simulation`) on the PPMC runs shown (none: not established)."""
    from ppmc_verify.verdicts import Missing, simulation

    ppmc = {r.case: r for r in res.runs if r.controller == "ppmc" and not r.continuous}
    if not ppmc:  # the claim is about the sampled loop under the PPMC
        return simulation(Missing("no sampled-data PPMC run (--controller without ppmc, or --continuous)"))
    return simulation(ppmc)


STUDIES = ("fidelity", "sensitivity", "assumption1")


def run_study(name: str, gs, cases: list[str], duration: float | None):
    """One --study on ``cases`` (a --duration sets each case's run length)."""
    from ppmc_verify.sim.scenarios import resolve_scenario

    scns = [resolve_scenario(c) for c in cases]
    durations = {s.name: duration if duration is not None else s.duration for s in scns}
    if name == "fidelity":
        from ppmc_verify.sim.fidelity import observer_fidelity

        return observer_fidelity(gs, scns, durations=durations)
    scale = 1.0
    if duration is not None:  # the same length for every case: a per-case scale is not needed by these studies
        import dataclasses

        scns = [dataclasses.replace(s, duration=duration) for s in scns]
    if name == "sensitivity":
        from ppmc_verify.sim.sensitivity import sensitivity_table

        return sensitivity_table(gs, scns, duration_scale=scale)
    from ppmc_verify.sim.assumption1 import assumption1_analysis

    return assumption1_analysis(gs, scns, duration_scale=scale)


def _rng(v, metric: str = "") -> str:
    lo, hi = v
    if lo is None:
        return "never outside" if metric == "entry_time" else "n/a"
    return _fmt(lo) if lo == hi else f"{_fmt(lo)} .. {_fmt(hi)}"


def render_study(name: str, r) -> None:
    out = console
    if name == "fidelity":
        kv_table(out, "observer discretisation against the continuous-time loop (exact velocity, no delay)",
                 ["case", "ctrl", "option", "max|e_s - e_c| steady [rad]", "start-up [rad]", "max|e| ss [rad]",
                  "continuous [rad]"],
                 [[x.case, x.controller, x.option, _fmt(x.max_distance_ss), _fmt(x.max_distance_startup),
                   _fmt(x.max_abs_error_ss), _fmt(x.max_abs_error_ss_continuous)] for x in r.rows], head_cols=3)
        out.print(r.message, markup=False)
        for line in r.interpretation:
            out.print("  " + line, markup=False)
        return
    if name == "sensitivity":
        choices = list(r.choices)
        kv_table(out, "sensitivity of the headline metrics (PPMC; one choice changed at a time; range over its "
                 "alternatives)", ["case", "metric", "default", *choices],
                 [[x.case, f"{x.label} [{x.unit}]", _fmt(x.default) if x.default is not None or x.metric != "entry_time"
                   else "never outside", *(_rng(x.ranges[c], x.metric) for c in choices)] for x in r.rows], head_cols=2)
        out.print("default: " + ", ".join(f"{k} = {v}" for k, v in r.default_labels.items()), markup=False)
        for n in r.notes:
            out.print("note: " + n, markup=False)
        return
    rows = []
    for c in r.cases:
        for sgm in c.segments:
            rows.append([c.case, sgm.segment, _fmt(sgm.max_abs_d), _fmt(sgm.max_abs_d_dot), _fmt(sgm.max_abs_d_dot_smooth),
                         _fmt(sgm.max_abs_d_dot_zoh), _fmt(sgm.max_abs_e_d), _fmt(sgm.e_d_within_eps_fraction)])
    kv_table(out, "Assumption 1 by segment (PPMC, sampled data)", ["case", "segment", "max|d|", "max|d'|",
             "smooth |d'|", "ZOH steps |d'|", "max|e_d|", "|e_d| <= eps frac"], rows, head_cols=2)
    for c in r.cases:
        out.print(c.statement, markup=False)
    out.print(r.statement, markup=False)
