"""Simulation fidelity: how far each DSP choice puts the sampled loop from the continuous-time design.

The observer (8) must be discretised to run at the DSP rate, and the paper does not say
how (docs/simulation.md).  :func:`observer_fidelity` *measures* the choice: it runs the
continuous-time loop (the design the theorems are about: controller inside the
integrator, observer (8) integrated, no ZOH) and the sampled-data loop with each option
of ``implementation.observer_discretisation`` -- all else equal: exact velocity, no
computation delay, ideal current loop, the gain set's other choices -- and reports, per
case and controller,

* ``max_distance_ss``: max_k |e_sampled(t_k) - e_continuous(t_k)| over the steady-state
  window t >= t_ss of the continuous run [rad] -- the primary distance (it does not depend
  on the run length, and the steady state is where the headline numbers are read);
* ``max_distance_startup``: the same over the start-up transient t < t_ss [rad], where the
  current saturates and the observer starts from d_hat(0) = 0 (reported, not ranked:
  forward Euler's sign-alternating pole rings there more than the other options);
* ``rms_distance``: sqrt(mean_k (e_sampled - e_continuous)^2) over the whole run [rad];
* the headline metrics of both loops (max |e| steady state, max violation, entry time).

The option with the smallest *mean* (over the runs) ``max_distance_ss`` is ``best``; the
gain set's default is chosen to be it, and the result says whether it still is
(``default_is_best``) -- a test keeps the two in step.  The worst case over the runs is
reported too: for the paper's gain set it ranks differently (Tustin) because of one run,
the Case III PPMC.  At the load switch every option activates C2 for a single sample; forward
Euler's sign-alternating pole (phi = -0.2) overshoots the jump of d (d_hat = +1.9e3 against
d of about 0), and the held one-sample command (-2.0 A against -0.8 / -1.0 A) brakes the error
to a peak of 0.014 rad, where the continuous-time PPMC peaks at 0.046 rad like the baseline.

Why forward Euler is closest (first-order lag argument, stated in the docs): every option
is d_hat_k = phi d_hat_{k-1} + (1 - phi) m_k with m_k the mean of d over the last period.
At low frequencies this lags d by h phi/(1 - phi) (the filter's group delay at DC) plus
h/2 (the mean) plus h/2 (the command is held over the next period): the *compensation
lag* ``lag(option) = h phi/(1 - phi) + h``.  The continuous observer lags by 1/L.
For Euler, phi = 1 - L h gives exactly h (1 - L h)/(L h) + h = 1/L; exact-hold gives
h e^{-Lh}/(1 - e^{-Lh}) + h = 1.43 ms at L h = 1.2 (1.72 x 1/L), Tustin 1.33 ms (1.6 x).
A disturbance-dominated steady-state error scales with that lag.
"""

from __future__ import annotations

from ppmc_verify.jsoncodec import JsonResult

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.theory.gainset import GainSet

FIDELITY_OPTIONS = {"velocity": "exact", "delay_samples": 0.0, "current_loop": "ideal"}


def compensation_lag(discretisation: str, L: float, h: float) -> float:
    """Low-frequency lag [s] of the disturbance compensation: observer group delay + mean + hold (module docstring)."""
    from ppmc_verify.sim.controllers import observer_coefficients

    phi, _ = observer_coefficients(discretisation, L, h)
    return h * phi / (1.0 - phi) + h


@dataclass(frozen=True, kw_only=True)
class FidelityRow:
    """One (case, controller, observer option): the sampled run against the continuous one."""

    case: str
    controller: str
    option: str
    rms_distance: float
    max_distance_ss: float
    max_distance_startup: float
    max_abs_error_ss: float | None
    max_abs_error_ss_continuous: float | None
    max_violation: float | None
    max_violation_continuous: float | None
    entry_time: float | None
    entry_time_continuous: float | None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class ObserverFidelity:
    """:func:`observer_fidelity`'s result (frozen): rows, the measured best option and the default."""

    rows: tuple[FidelityRow, ...]
    options: tuple[str, ...]
    worst_ss: dict[str, float]
    mean_ss: dict[str, float]
    closest_in: dict[str, int]
    best: str
    default: str
    default_is_best: bool
    lag: dict[str, float]
    lag_continuous: float
    message: str
    seconds: float
    interpretation: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "best": self.best, "default": self.default, "default_is_best": self.default_is_best,
            "worst_distance_ss": dict(self.worst_ss), "mean_distance_ss": dict(self.mean_ss),
            "closest_in": dict(self.closest_in), "lag": dict(self.lag), "lag_continuous": self.lag_continuous,
            "message": self.message, "seconds": self.seconds, "rows": [r.to_dict() for r in self.rows],
            "interpretation": list(self.interpretation),
        }


def _none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def observer_fidelity(
    gs: GainSet,
    cases: "tuple[Any, ...] | list[Any]" = ("I", "II", "III"),
    controllers: "tuple[str, ...] | list[str]" = ("baseline", "ppmc"),
    *,
    durations: dict[str, float] | None = None,
    duration_scale: float = 1.0,
    continuous_runs: "dict[tuple[str, str], Any] | None" = None,
) -> ObserverFidelity:
    """Measure each observer discretisation against the continuous-time loop (module docstring).

    ``durations`` maps a case name to its run length [s] (default: the scenario's times
    ``duration_scale``).  Cost: one continuous run (about 5-15x a sampled one) and three
    sampled runs per (case, controller).  ``continuous_runs`` ({(case, controller): run}) reuses
    continuous-time runs already made (used when their length matches).
    """
    from ppmc_verify.sim.controllers import OBSERVER_DISCRETISATIONS
    from ppmc_verify.sim.scenarios import resolve_scenario
    from ppmc_verify.sim.simulate import simulate

    t0 = time.perf_counter()
    h = 1.0 / gs.controller.sample_rate
    rows: list[FidelityRow] = []
    for case in cases:
        scn = resolve_scenario(case)
        dur = (durations or {}).get(scn.name, scn.duration * duration_scale)
        for ctrl in controllers:
            c = (continuous_runs or {}).get((scn.name, ctrl))
            n_expected = int(round(dur * gs.controller.sample_rate)) + 1
            if c is None or not c.continuous or len(c.t) != n_expected:
                c = simulate(gs, scn, ctrl, continuous=True, duration=dur)  # exact velocity, no hold, no delay
            for opt in OBSERVER_DISCRETISATIONS:
                s = simulate(gs, scn, ctrl, duration=dur, observer_discretisation=opt, **FIDELITY_OPTIONS)
                diff = s.e - c.e
                ok = np.isfinite(diff)
                rms = float(np.sqrt(np.mean(diff[ok] ** 2))) if ok.any() else math.nan
                ms, mc = s.metrics, c.metrics
                t_ss = mc.t_ss if mc is not None else math.inf
                win = ok & (s.t >= t_ss)
                su = ok & (s.t < t_ss)
                rows.append(FidelityRow(
                    case=scn.name, controller=ctrl, option=opt, rms_distance=rms,
                    max_distance_ss=float(np.max(np.abs(diff[win]))) if win.any() else math.nan,
                    max_distance_startup=float(np.max(np.abs(diff[su]))) if su.any() else math.nan,
                    max_abs_error_ss=_none(ms.max_abs_error_ss) if ms else None,
                    max_abs_error_ss_continuous=_none(mc.max_abs_error_ss) if mc else None,
                    max_violation=_none(ms.max_violation) if ms else None,
                    max_violation_continuous=_none(mc.max_violation) if mc else None,
                    entry_time=ms.entry_time if ms else None, entry_time_continuous=mc.entry_time if mc else None,
                ))
    dist = {o: [r.max_distance_ss for r in rows if r.option == o and math.isfinite(r.max_distance_ss)]
            for o in OBSERVER_DISCRETISATIONS}
    worst = {o: max(v, default=math.inf) for o, v in dist.items()}
    mean = {o: (sum(v) / len(v) if v else math.inf) for o, v in dist.items()}
    best = min(mean, key=lambda o: mean[o])
    best_worst = min(worst, key=lambda o: worst[o])
    wins = {o: 0 for o in OBSERVER_DISCRETISATIONS}
    for key in {(r.case, r.controller) for r in rows}:
        grp = [r for r in rows if (r.case, r.controller) == key and math.isfinite(r.max_distance_ss)]
        if grp:
            wins[min(grp, key=lambda r: r.max_distance_ss).option] += 1
    default = gs.implementation.observer_discretisation
    L = gs.controller.L
    lag = {o: compensation_lag(o, L, h) for o in OBSERVER_DISCRETISATIONS}
    msg = (f"closest to the continuous-time loop: {best} (mean over the runs of the steady-state distance "
           "max|e_s - e_c|: " + ", ".join(f"{o} {mean[o]:.3g}" for o in OBSERVER_DISCRETISATIONS) + " rad; closest in "
           + ", ".join(f"{o} {wins[o]}" for o in OBSERVER_DISCRETISATIONS) + f" of {sum(wins.values())} runs)"
           + ("" if best_worst == best else
              f"; by the worst case over the runs {best_worst} ("
              + ", ".join(f"{o} {worst[o]:.3g}" for o in OBSERVER_DISCRETISATIONS) + " rad)")
           + f"; gain set's choice: {default}" + ("" if default == best else " (NOT the closest)"))
    interp = (
        "all else equal: exact velocity, no computation delay, ideal current loop; the continuous-time loop has the "
        "controller inside the integrator and (8) integrated",
        f"compensation lag (observer group delay at DC + mean + hold): "
        + ", ".join(f"{o} {1e3 * lag[o]:.3g} ms" for o in OBSERVER_DISCRETISATIONS)
        + f"; continuous observer 1/L = {1e3 / L:.3g} ms",
    )
    return ObserverFidelity(rows=tuple(rows), options=tuple(OBSERVER_DISCRETISATIONS), worst_ss=worst, mean_ss=mean, closest_in=wins, best=best,
                            default=default, default_is_best=default == best, lag=lag, lag_continuous=1.0 / L,
                            message=msg, seconds=time.perf_counter() - t0, interpretation=interp)


@dataclass(frozen=True, kw_only=True)
class FidelityStudies(JsonResult):
    """The report's simulation-fidelity evidence: observer options, sensitivity table, Assumption 1."""

    observer: ObserverFidelity | None
    sensitivity: Any  # sensitivity.SensitivityTable
    assumption1: Any  # assumption1.Assumption1Result
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"observer": None if self.observer is None else self.observer.to_dict(),
                "sensitivity": self.sensitivity.to_dict(), "assumption1": self.assumption1.to_dict(),
                "seconds": self.seconds}


def fidelity_studies(gs: GainSet, *, duration_scale: float = 1.0, ppmc_runs: "dict[str, Any] | None" = None,
                     continuous_runs: "dict[tuple[str, str], Any] | None" = None,
                     observer_cases: tuple[str, ...] = ("II",)) -> FidelityStudies:
    """The three studies for the report, reusing the runs the pipeline already made.

    ``ppmc_runs`` ({case: sampled PPMC run of the gain set}) are the sensitivity table's default
    column and Assumption 1's runs; the observer-fidelity comparison is made for ``observer_cases``
    (the PPMC) -- Case II by default, whose continuous-time run the implementation-variants stage
    already has -- since a continuous-time run costs about 15 sampled ones (``simulate --study
    fidelity`` runs all cases and both controllers).
    """
    from ppmc_verify.sim.assumption1 import assumption1_analysis
    from ppmc_verify.sim.sensitivity import sensitivity_table

    t0 = time.perf_counter()
    obs = observer_fidelity(gs, observer_cases, ("ppmc",), duration_scale=duration_scale,
                            continuous_runs=continuous_runs) if observer_cases else None
    sens = sensitivity_table(gs, ("I", "II", "III"), "ppmc", duration_scale=duration_scale, base_runs=ppmc_runs)
    a1 = assumption1_analysis(gs, ("I", "II", "III"), "ppmc", duration_scale=duration_scale, runs=ppmc_runs)
    return FidelityStudies(observer=obs, sensitivity=sens, assumption1=a1, seconds=time.perf_counter() - t0)


__all__ = ["FIDELITY_OPTIONS", "FidelityRow", "ObserverFidelity", "FidelityStudies", "compensation_lag",
           "fidelity_studies", "observer_fidelity"]
