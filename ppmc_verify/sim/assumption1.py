"""Assumption 1 read against the runs: |d| <= delta0, |d'| <= delta1, and what the proof actually uses.

Assumption 1 asks for known bounds |d| <= delta0, |d'| <= delta1 on the lumped disturbance
(4)/(5); the proofs use them only through the observer error bound |e_d(t)| <= eps(t) of
(10)/(11).  For one run per case (the PPMC, sampled data, the gain set's implementation
choices) :func:`assumption1_analysis` splits d, d' and e_d = d - d_hat by where they occur:

* ``start-up``: t < t_ss (the steady-state start of the metrics, max(5/min(a1, a2), first
  entry + 1 s); the current saturates, d_hat starts at 0);
* ``load switch``: [s, s + 5/sqrt(k1)) after each switch time s of the load profile
  (Remark 2 exempts sudden load changes; 5/sqrt(k1) is five time constants of the
  baseline loop, in which the error recovers);
* ``steady state``: the rest;

and d' (the backward difference per sample, as in the metrics) into

* the *smooth* part: load rate and viscous-friction mismatch, (d_s(t_k) - d_s(t_k-1))/h with
  d_s = -(B/J_true - B/J) w - T_L/J_true (the sample containing a load switch excluded);
* the *ZOH current steps*: (K_t/J_true - K_t/J) (i_k - i_k-1)/h (+ b (i_q - i_q*) lag terms
  with a first-order current loop).  Under zero-order hold with an inertia mismatch the
  applied current -- hence d -- jumps at every sample where the command changes: d is not
  differentiable there and **no finite delta1 exists** in the strict sense; the number shown
  is a sample difference that grows without bound as the sample period shrinks at a fixed jump.

Next to the gain set's delta0, delta1 it gives the values the scenario *implies*: in perfect
tracking from the inverse model (:func:`steady_state_disturbance`: analytic in the load profile
and the reference), a worst-case a-priori bound from the load profile and the mismatch
(:func:`ppmc_verify.sim.simulate.apriori_disturbance_bound`, the current-rate term excluded), the
measured maxima (|d|; the smooth |d'| outside start-up and switches), and the fraction of samples
with |e_d| <= eps(t) of (11) per segment.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.theory.gainset import GainSet

SEGMENTS = ("start-up", "steady state", "load switch")


@dataclass(frozen=True, kw_only=True)
class SegmentStats:
    """d, d' and e_d on one segment of a run (module docstring)."""

    segment: str
    samples: int
    seconds: float
    max_abs_d: float | None
    max_abs_d_dot: float | None
    max_abs_d_dot_smooth: float | None
    max_abs_d_dot_zoh: float | None
    max_abs_e_d: float | None
    e_d_within_eps_fraction: float | None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class Assumption1Case:
    """One case: segments, the gain set's delta0/delta1 and those the scenario implies, a statement."""

    case: str
    controller: str
    applicable: bool
    segments: tuple[SegmentStats, ...]
    delta0: float
    delta1: float
    delta0_apriori: float
    delta1_apriori: float
    delta0_steady: float
    delta1_steady: float
    delta0_measured: float | None
    delta1_measured_smooth: float | None
    zoh_jump_max: float | None
    e_d_within_eps_fraction: float | None
    t_startup_end: float
    switch_window: float
    statement: str

    def segment(self, name: str) -> SegmentStats | None:
        return next((s for s in self.segments if s.segment == name), None)

    def to_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != "segments"}
        d["segments"] = [s.to_dict() for s in self.segments]
        return d


@dataclass(frozen=True, kw_only=True)
class Assumption1Result:
    """:func:`assumption1_analysis`'s frozen result: per case, and the overall statement."""

    cases: tuple[Assumption1Case, ...]
    statement: str
    interpretation: tuple[str, ...]
    seconds: float

    def case(self, name: str) -> Assumption1Case:
        return next(c for c in self.cases if c.case == name)

    def to_dict(self) -> dict[str, Any]:
        return {"cases": [c.to_dict() for c in self.cases], "statement": self.statement,
                "interpretation": list(self.interpretation), "seconds": self.seconds}


def steady_state_disturbance(gs: GainSet, scenario: Any, n: int = 40001) -> tuple[float, float]:
    """(max|d|, max|d'|) in perfect tracking, from the inverse model: analytic in the profile and the reference.

    With theta = theta_d the plant (30) needs i(t) = (J_true theta_d'' + B theta_d' + T_L)/K_t, so
    d(t) = -(B/J_true - B/J) theta_d' + (K_t/J_true - K_t/J) i(t) - T_L/J_true; both maxima on a
    dense grid of the scenario's horizon (d' by differences of this smooth function; a load jump is
    excluded: Remark 2).  This is the steady state the loop tends to, before sampling effects.
    """
    from ppmc_verify.sim.plant import PmsmPlantParameters

    g = scenario.gainset_for(gs)
    p = PmsmPlantParameters.from_gainset(g)
    A, w = g.reference.amplitude, g.reference.omega
    t = np.linspace(scenario.start_time, scenario.start_time + scenario.duration, n)
    th1, th2 = -A * w * np.sin(w * t), -A * w * w * np.cos(w * t)
    T = scenario.load(t)
    i = (p.J_true * th2 + p.B * th1 + T) / p.K_t
    d = -(p.friction_true - p.friction) * th1 + (p.b_true - p.b) * i - T / p.J_true
    dd = np.diff(d) / np.diff(t)
    for sw in scenario.load.switch_times:
        dd[(t[:-1] < sw) & (t[1:] >= sw)] = 0.0
    return float(np.max(np.abs(d))), float(np.max(np.abs(dd))) if dd.size else 0.0


def _mx(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.max(np.abs(x))) if x.size else None


def analyse_run(gs: GainSet, run: Any, scenario: Any) -> Assumption1Case:
    """Split one :class:`~ppmc_verify.sim.simulate.SimulationResult` (module docstring)."""
    from ppmc_verify.sim.plant import PmsmPlantParameters
    from ppmc_verify.sim.simulate import apriori_disturbance_bound
    from ppmc_verify.theory.model import build_model

    g = scenario.gainset_for(gs)
    model = build_model(g)
    params = PmsmPlantParameters.from_gainset(g)
    a0, a1 = apriori_disturbance_bound(g, scenario)
    s0, s1 = steady_state_disturbance(gs, scenario)
    t = run.t
    h = float(t[1] - t[0])
    sw_win = 5.0 / math.sqrt(g.controller.k1)
    if run.metrics is None:
        return Assumption1Case(case=run.case, controller=run.controller, applicable=False, segments=(),
                               delta0=model.delta0, delta1=model.delta1, delta0_apriori=a0, delta1_apriori=a1,
                               delta0_steady=s0, delta1_steady=s1, delta0_measured=None, delta1_measured_smooth=None, zoh_jump_max=None,
                               e_d_within_eps_fraction=None, t_startup_end=math.nan, switch_window=sw_win,
                               statement=f"Case {run.case}: not applicable ({run.message})")
    t_su = run.metrics.t_ss
    d = run.d
    d_s = params.lumped_disturbance(run.omega, 0.0, run.T_L)
    d_c = d - d_s  # the current terms: (b_true - b) i_q + b (i_q - i_q*)
    dd = np.full_like(d, np.nan)
    dds = np.full_like(d, np.nan)
    ddc = np.full_like(d, np.nan)
    dd[1:], dds[1:], ddc[1:] = np.diff(d) / h, np.diff(d_s) / h, np.diff(d_c) / h
    switch = np.zeros(len(t), bool)
    in_switch = np.zeros(len(t), bool)
    for s in scenario.load.switch_times:
        switch |= (t > s - 1e-12) & (t - h < s - 1e-12)  # the sample whose period contains the jump
        in_switch |= (t >= s - 1e-12) & (t < s + sw_win)
    dds_clean = np.where(switch, np.nan, dds)
    e_d = d - run.d_hat
    eps = model.eps(t)  # (11) in absolute time, like p_i
    valid = np.isfinite(run.theta)
    seg_masks = {
        "start-up": valid & (t < t_su) & ~in_switch,
        "load switch": valid & in_switch,
        "steady state": valid & (t >= t_su) & ~in_switch,
    }
    segs = []
    for name in SEGMENTS:
        m = seg_masks[name]
        if not m.any():
            continue
        within = np.abs(e_d[m]) <= eps[m]
        segs.append(SegmentStats(segment=name, samples=int(m.sum()), seconds=float(m.sum() * h),
                                 max_abs_d=_mx(d[m]), max_abs_d_dot=_mx(dd[m]), max_abs_d_dot_smooth=_mx(dds_clean[m]),
                                 max_abs_d_dot_zoh=_mx(ddc[m]), max_abs_e_d=_mx(e_d[m]),
                                 e_d_within_eps_fraction=float(np.mean(within))))
    d0m = _mx(d[valid])
    d1m = _mx(dds_clean[valid & (t >= t_su) & ~in_switch])
    zoh = _mx(ddc[valid])
    frac = float(np.mean(np.abs(e_d[valid]) <= eps[valid]))
    ss = next((s for s in segs if s.segment == "steady state"), None)
    su = next((s for s in segs if s.segment == "start-up"), None)
    parts = [f"Case {run.case} ({run.controller}): max|d| = {d0m:.4g} vs delta0 = {model.delta0:g}"
             + (" (within)" if d0m is not None and d0m <= model.delta0 else " (exceeded)")]
    if su is not None:
        parts.append(f"start-up (t < {t_su:.3g} s): max|d'| = {su.max_abs_d_dot:.4g}")
    if ss is not None:
        parts.append(f"steady state: max|d'| = {ss.max_abs_d_dot:.4g} vs delta1 = {model.delta1:g}"
                     + (" (within)" if (ss.max_abs_d_dot or 0) <= model.delta1 else " (exceeded)")
                     + f" (smooth part {ss.max_abs_d_dot_smooth:.4g}, ZOH current steps {ss.max_abs_d_dot_zoh:.4g})")
    sw = next((s for s in segs if s.segment == "load switch"), None)
    if sw is not None:
        parts.append(f"load switch (Remark 2): max|d'| = {sw.max_abs_d_dot:.4g}")
    parts.append(f"the scenario implies, in perfect tracking, max|d| = {s0:.4g}, max|d'| = {s1:.4g}; a worst-case a-priori "
                 f"bound is delta0 = {a0:.4g}, delta1 = {a1:.4g} (current steps excluded)")
    parts.append(f"|e_d| <= eps(t) at {100 * frac:.1f} % of samples"
                 + (f" ({100 * ss.e_d_within_eps_fraction:.1f} % in steady state)" if ss is not None else ""))
    return Assumption1Case(case=run.case, controller=run.controller, applicable=True, segments=tuple(segs),
                           delta0=model.delta0, delta1=model.delta1, delta0_apriori=a0, delta1_apriori=a1,
                           delta0_steady=s0, delta1_steady=s1, delta0_measured=d0m, delta1_measured_smooth=d1m, zoh_jump_max=zoh,
                           e_d_within_eps_fraction=frac, t_startup_end=float(t_su), switch_window=sw_win,
                           statement="; ".join(parts) + ".")


def assumption1_analysis(gs: GainSet, cases: "tuple[Any, ...] | list[Any]" = ("I", "II", "III"),
                         controller: str = "ppmc", *, duration_scale: float = 1.0,
                         runs: "dict[str, Any] | None" = None) -> Assumption1Result:
    """Assumption 1 per case (module docstring); ``runs`` reuses simulations already made (by case name)."""
    from ppmc_verify.sim.scenarios import resolve_scenario
    from ppmc_verify.sim.simulate import simulate

    t0 = time.perf_counter()
    out = []
    for c in cases:
        scn = resolve_scenario(c)
        run = (runs or {}).get(scn.name)
        if run is None:
            run = simulate(gs, scn, controller, duration=scn.duration * duration_scale)
        out.append(analyse_run(gs, run, scn))
    inertia = gs.plant.inertia_error if hasattr(gs.plant, "inertia_error") else 0.0
    statement = (
        "Assumption 1 as the runs show it: the large |d'| values come from the start-up transient and from load "
        "switches (which Remark 2 exempts); outside them the smooth part of d' is what delta1 must bound. "
        + (f"With the inertia mismatch ({inertia:+g}) d jumps at every sample where the held current changes, so in "
           "the strict sense no finite delta1 exists under ZOH; the proofs use Assumption 1 only through "
           "|e_d| <= eps(t), which is the check that matters." if inertia != 0 else
           "Without inertia mismatch the current steps do not enter d.")
    )
    interp = (
        "d' is the backward difference per sample; smooth part = load rate and friction mismatch, ZOH part = current "
        "steps times (b_true - b)",
        "segments: start-up t < t_ss; load switch [s, s + 5/sqrt(k1)); steady state the rest",
        "a-priori delta0, delta1: max|T_L|/J_true + |b_true - b| i_max + friction mismatch x 2 max|theta_d'|, "
        "max|T_L'|/J_true + friction mismatch x max|w'| (current-rate term excluded)",
    )
    return Assumption1Result(cases=tuple(out), statement=statement, interpretation=interp,
                             seconds=time.perf_counter() - t0)


__all__ = ["steady_state_disturbance", "SEGMENTS", "SegmentStats", "Assumption1Case", "Assumption1Result", "analyse_run", "assumption1_analysis"]
