"""Sampled-data (and continuous-time) simulation of the PMSM (30) under baseline, PPMC and PPC.

Timeline of one DSP period k (sample rate f_s, h = 1/f_s), the default::

    measure theta_k (exact or encoder-quantised), velocity (exact / backward difference)
    -> error x1, x2 and f = -(B/J) w_meas - theta_d''        (nominal model, (5))
    -> observer update d_hat_k                              (controllers.DiscreteObserver)
    -> command u_k = i_q*                                    (22), (21) or (31)
    -> applied over [t_k, t_k+1): sat(u_k) (delay 0) or sat(u_{k-1}) (delay 1)
    -> plant (30) with J_true, RK4 substeps                  (plant.sample_plant)

``continuous=True`` instead evaluates the controller inside the RK4 integrator at
every stage (no ZOH, no delay, exact velocity, observer (8) integrated as a state)
to isolate the sampled-data effects.  Traces are recorded at the sample instants.

Metrics (``Metrics``)
---------------------
* violation_fraction / max_violation: samples with e outside [-p1, p2] and the worst
  distance outside [rad], counted from the first entry into the envelope (from t = 0 if
  x(0) is inside; over the whole run if it never enters);
* entry_time: first sample inside the envelope when x(0) is outside (null otherwise);
* steady state: t >= t_ss = max(5 / min(a1, a2), entry_time + 1 s): max_abs_error_ss,
  rms_error_ss [rad];
* max_current = max |i_q*| [A], saturated_fraction (|i_q*| > i_max);
* active_fraction (PPMC: mode 1 or 2), ill_defined_at (PPC), max_abs_d, max_abs_d_dot
  (backward differences over a sample, so current steps count) against delta0, delta1 and
  the a-priori bound of the scenario's load and the inertia mismatch;
* diverged: the error leaves the stated bound |e| > divergence_bound = 10 max(p1(0), p2(0), |e(0)|) [rad]
  (ten times the widest the envelope or the initial error ever is: far outside anything the controller was
  designed for), or grows without bound as far as a run can tell: a non-finite state, |e| > 1e3 rad or
  |w| > 1e5 rad/s (the run stops there); diverged_at is the first such sample.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ppmc_verify.sim.continuous import DIVERGENCE_E, DIVERGENCE_W, run_continuous, trace_buffers as _trace_buffers
from ppmc_verify.sim.controllers import OBSERVER_DISCRETISATIONS, DiscreteObserver, Ppc, make_controller
from ppmc_verify.errors import InputError
from ppmc_verify.names import OPTION_VALUES, canonical_option
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import Model, build_model
from ppmc_verify.sim.plant import PmsmPlantParameters, sample_plant_delayed
from ppmc_verify.sim.scenarios import Scenario, check_sample_budget, resolve_scenario

CONTROLLERS = ("baseline", "ppmc", "ppc")
DIVERGENCE_FACTOR = 10.0


def divergence_bound(p1_0: Any, p2_0: Any, e0: Any) -> Any:
    """The stated bound of ``diverged`` [rad]: DIVERGENCE_FACTOR x max(p1(0), p2(0), |e(0)|) (works on arrays)."""
    return DIVERGENCE_FACTOR * np.maximum(np.maximum(p1_0, p2_0), np.abs(e0))


@dataclass(frozen=True, kw_only=True)
class SimulationOptions:
    """Implementation choices (interpretation 12); ``None`` fields take the gain set's [implementation]."""

    continuous: bool = False
    substeps: int = 10
    observer_current: str | None = None
    observer_discretisation: str | None = None
    current_bound_in_qp: bool | None = None
    delay_samples: float | None = None
    current_loop: str | None = None
    current_loop_tau: float | None = None
    window: tuple[float, float] | None = None
    velocity: str | None = None
    encoder_lines: int | None = None
    ppc_variant: str = "derived"
    exact_law: bool = False
    observer_init: str = "zero"
    duration: float | None = None

    def resolved(self, gs: GainSet) -> "SimulationOptions":
        imp = gs.implementation
        opts = SimulationOptions(
            continuous=self.continuous,
            substeps=self.substeps,
            observer_current=(imp.observer_current if self.observer_current is None
                              else canonical_option("observer_current", self.observer_current)),
            observer_discretisation=(imp.observer_discretisation if self.observer_discretisation is None
                                     else canonical_option("observer_discretisation", self.observer_discretisation)),
            current_loop=imp.current_loop if self.current_loop is None else canonical_option("current_loop", self.current_loop),
            current_loop_tau=imp.current_loop_tau if self.current_loop_tau is None else self.current_loop_tau,
            window=self.window,
            current_bound_in_qp=imp.current_bound_in_qp if self.current_bound_in_qp is None else self.current_bound_in_qp,
            delay_samples=imp.delay_samples if self.delay_samples is None else self.delay_samples,
            velocity=imp.velocity if self.velocity is None else canonical_option("velocity", self.velocity),
            encoder_lines=imp.encoder_lines if self.encoder_lines is None else self.encoder_lines,
            ppc_variant=self.ppc_variant,
            exact_law=self.exact_law,
            observer_init=self.observer_init,
            duration=self.duration,
        )
        if opts.observer_current not in ("saturated", "commanded"):
            raise InputError(f"observer_current = {opts.observer_current!r}: must be 'saturated' or 'commanded'")
        if isinstance(opts.delay_samples, bool) or not isinstance(opts.delay_samples, (int, float)) or \
                not 0.0 <= opts.delay_samples <= 1.0:
            raise InputError(f"delay_samples = {opts.delay_samples!r}: must be a number between 0 and 1 "
                             "(the computation delay as a fraction of the sample period)")
        if opts.observer_discretisation not in OBSERVER_DISCRETISATIONS:
            raise InputError(f"observer_discretisation = {opts.observer_discretisation!r}: must be one of "
                             + ", ".join(OBSERVER_DISCRETISATIONS))
        if opts.current_loop not in ("ideal", "first-order"):
            raise InputError(f"current_loop = {opts.current_loop!r}: must be 'ideal' or 'first-order'")
        if not (isinstance(opts.current_loop_tau, (int, float)) and opts.current_loop_tau > 0
                and math.isfinite(opts.current_loop_tau)):
            raise InputError(f"current_loop_tau = {opts.current_loop_tau!r}: must be finite and > 0 [s]")
        if opts.continuous and opts.current_loop != "ideal":
            raise InputError("current_loop = 'first-order' is modelled in sampled-data runs only (not with continuous)")
        if opts.window is not None:
            w = opts.window
            if not (isinstance(w, (tuple, list)) and len(w) == 2 and all(math.isfinite(float(v)) for v in w)
                    and float(w[0]) < float(w[1])):
                raise InputError(f"window = {w!r}: must be (T0, T1) with T0 < T1, finite [s]")
        if opts.velocity not in OPTION_VALUES["velocity"]:
            raise InputError(f"velocity = {opts.velocity!r}: must be " + ", ".join(OPTION_VALUES["velocity"]))
        if not (isinstance(opts.substeps, int) and opts.substeps >= 1):
            raise InputError(f"substeps = {opts.substeps!r}: must be an integer >= 1")
        if opts.observer_init not in ("zero", "load"):
            raise InputError(f"observer_init = {opts.observer_init!r}: must be 'zero' (the paper's d_hat(0) = 0) or 'load'")
        if opts.duration is not None and not (opts.duration > 0 and math.isfinite(opts.duration)):
            raise InputError(f"duration = {opts.duration!r}: must be finite and > 0")
        return opts


@dataclass(frozen=True, kw_only=True)
class Metrics:
    """Per-run metrics (module docstring; the simulate JSON contract, docs/json-contract.md)."""

    violation_fraction: float
    max_violation: float
    max_violation_between_samples: float
    periods_violated_between_samples: int
    entry_time: float | None
    first_entry_time: float | None
    starts_inside: bool
    max_abs_error_ss: float
    rms_error_ss: float
    t_ss: float
    t_ss_end: float
    max_current: float
    saturated_fraction: float
    active_fraction: float | None
    active1_fraction: float | None
    active2_fraction: float | None
    infeasible_fraction: float | None
    ill_defined_at: float | None
    max_abs_d: float
    max_abs_d_dot: float
    max_abs_d_dot_smooth: float
    delta0: float
    delta1: float
    d_within_delta0: bool
    d_dot_within_delta1: bool
    d_bound_apriori: float
    d_dot_bound_apriori: float
    diverged: bool
    diverged_at: float | None
    divergence_bound: float = math.nan
    """[rad]: ``diverged`` means |e| exceeded it (or the run blew up and stopped)."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class SimulationResult:
    """One run: traces at the sample instants (numpy arrays, length n+1) and metrics."""

    case: str
    controller: str
    continuous: bool
    applicable: bool
    message: str
    options: dict[str, Any]
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    u_cmd: np.ndarray
    u_applied: np.ndarray
    d: np.ndarray
    d_hat: np.ndarray
    d_dot: np.ndarray
    mode: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    feasible: np.ndarray
    T_L: np.ndarray
    metrics: Metrics | None
    """None when the run is not applicable (``not_applicable_at``, ``message`` say when and why)."""
    i_q: np.ndarray | None = None
    interpretation: tuple[str, ...] = field(default=())
    not_applicable_at: float | None = None

    TRACE_NAMES = ("t", "theta", "omega", "e", "e_dot", "u_cmd", "u_applied", "i_q", "d", "d_hat", "d_dot", "mode",
                   "p1", "p2", "feasible", "T_L")

    def traces(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.TRACE_NAMES}

    def to_dict(self) -> dict[str, Any]:
        """The run as in the simulate JSON contract (no traces)."""
        return {
            "case": self.case,
            "controller": self.controller,
            "continuous": self.continuous,
            "applicable": self.applicable,
            "message": self.message,
            "not_applicable_at": self.not_applicable_at,
            "options": dict(self.options),
            "metrics": None if self.metrics is None else self.metrics.to_dict(),
            "interpretation": list(self.interpretation),
        }


def _case_name(scn: Scenario) -> str:
    return scn.name


def model_for(gs: GainSet, scenario: Scenario) -> Model:
    """The controller's model in a scenario: the gain set with the scenario's x(0) and p_i."""
    return build_model(scenario.gainset_for(gs))




def resolve_inputs(
    scenario: Any, controller: str, options: "SimulationOptions | None", overrides: dict[str, Any]
) -> tuple[Scenario, "SimulationOptions"]:
    """The scenario and the options (defaults, then keyword overrides) of a simulate call."""
    if controller not in CONTROLLERS:
        raise InputError(f"controller = {controller!r}: must be one of {', '.join(CONTROLLERS)}")
    scn = resolve_scenario(scenario)
    base = options or SimulationOptions()
    if overrides:
        unknown = set(overrides) - set(SimulationOptions.__dataclass_fields__)
        if unknown:
            raise InputError(f"simulate option {sorted(unknown)[0]!r} is unknown")
        base = SimulationOptions(**{**asdict(base), **overrides})
    return scn, base

def simulate(
    gainset: GainSet,
    scenario: Scenario | str = "I",
    controller: str = "ppmc",
    *,
    continuous: bool = False,
    options: SimulationOptions | None = None,
    **overrides: Any,
) -> SimulationResult:
    """Simulate the PMSM (30) under ``controller`` in ``scenario``.

    Parameters
    ----------
    gainset
        The gain set (nominal plant, gains, implementation defaults).
    scenario
        A :class:`Scenario`, ``"I" | "II" | "III"`` or a TOML path.
    controller
        ``"baseline"`` (22), ``"ppmc"`` (21) or ``"ppc"`` (31).
    continuous
        Evaluate the controller inside the integrator (no ZOH).
    options, **overrides
        :class:`SimulationOptions` fields (``substeps``, ``observer_current``,
        ``current_bound_in_qp``, ``delay_samples``, ``velocity``, ``encoder_lines``,
        ``ppc_variant``, ``duration``).
    """
    scn, base = resolve_inputs(scenario, controller, options, overrides)
    initial_from = scn.initial_source
    scn = scn.resolved_for(gainset)  # the gain set's [initial] unless the scenario sets the state
    if continuous:
        base = SimulationOptions(**{**asdict(base), "continuous": True})
    opts = base.resolved(gainset)
    gs = scn.gainset_for(gainset)
    model = build_model(gs)
    params = PmsmPlantParameters.from_gainset(gs)
    duration = opts.duration if opts.duration is not None else scn.duration
    fs = gs.controller.sample_rate
    h = 1.0 / fs
    n = check_sample_budget(fs, duration)  # before any allocation
    if n < 2:
        raise InputError(f"duration = {duration!r} s: shorter than two sample periods at {fs:g} Hz")
    t = scn.start_time + np.arange(n + 1) * h
    u_bound = params.i_max if opts.current_bound_in_qp else None
    ctrl = make_controller(controller, model, u_bound=u_bound, ppc_k=gs.ppc.k, ppc_lambda=gs.ppc.lam,
                           ppc_variant=opts.ppc_variant, exact_law=opts.exact_law)
    if opts.continuous:
        raw = run_continuous(model, params, scn, ctrl, t, h, opts, d_hat0(params, scn, opts))
    else:
        raw = _run_sampled(model, params, scn, ctrl, t, h, opts)
    res = _finish(gs, model, params, scn, controller, ctrl, opts, t, h, raw)
    note = f"initial state theta(0) = {scn.theta0:.6g} rad, omega(0) = {scn.omega0:.6g} rad/s from {initial_from}"
    return replace(res, interpretation=(*res.interpretation, note))


def d_hat0(params: PmsmPlantParameters, scn: Scenario, opts: SimulationOptions) -> float:
    """Initial observer estimate: 0 (the paper) or, with ``observer_init = "load"``, the part of d at the
    first sample that does not depend on the current: -(B/J_true - B/J) w0 - T_L(t0)/J_true (exact for the
    nominal inertia; used for runs that start late, as if the observer had converged)."""
    if opts.observer_init == "zero":
        return 0.0
    TL = float(scn.load(np.array([scn.start_time]))[0])
    return float(params.lumped_disturbance(scn.omega0, 0.0, TL))


def _run_sampled(model, params, scn, ctrl, t, h, opts) -> dict[str, Any]:
    n = len(t) - 1
    tau = float(opts.delay_samples)
    ctau = opts.current_loop_tau if opts.current_loop == "first-order" else None
    pm = sample_plant_delayed(params, scn.load, t[:-1], h, opts.substeps, tau=tau, current_tau=ctau)
    Phi = pm.Phi.tolist()
    Gp, Gc = pm.Gp.tolist(), pm.Gc.tolist()
    F = pm.F.tolist()
    nx = len(Phi)
    (p00, p01), (p10, p11) = Phi[0][:2], Phi[1][:2]
    gp0, gp1, gc0, gc1 = Gp[0], Gp[1], Gc[0], Gc[1]
    A, w = model.reference.amplitude, model.reference.omega
    ref0 = (A * np.cos(w * t)).tolist()
    ref1 = (-A * w * np.sin(w * t)).tolist()
    ref2 = (-A * w * w * np.cos(w * t)).tolist()
    fr, b = params.friction, params.b
    obs = DiscreteObserver(model.L, h, b, d_hat0(params, scn, opts), discretisation=opts.observer_discretisation)
    imax = params.i_max
    sat_obs = opts.observer_current == "saturated"
    vel = opts.velocity
    q = 2.0 * math.pi / (4.0 * opts.encoder_lines) if vel == "encoder" else 0.0
    cmd = ctrl.command
    stop_on_ill = isinstance(ctrl, Ppc)
    x = [scn.theta0, scn.omega0] + ([0.0] if nx == 3 else [])  # first-order loop: i_q(0) = 0
    theta, omega, ucmd, uapp, dhat, mode, feas = _trace_buffers(n + 1)
    iq = [math.nan] * (n + 1)
    ucur_sat = [math.nan] * (n + 1)
    th_meas_prev = None
    prev_cmd = prev_sat = 0.0  # the command before t0 is 0
    diverged_at = not_applicable_at = None
    for k in range(n + 1):
        th, om = x[0], x[1]
        theta[k] = th
        omega[k] = om
        tk = t[k]
        if not (abs(th - ref0[k]) < DIVERGENCE_E and abs(om) < DIVERGENCE_W):  # also catches NaN
            diverged_at = tk
            break
        if vel == "encoder":
            thm = math.floor(th / q) * q
        else:
            thm = th
        if vel == "exact":
            omm = om
        else:
            omm = om if th_meas_prev is None else (thm - th_meas_prev) / h
            # at k = 0 the previous position is not measured: take the known initial velocity
        th_meas_prev = thm
        x1 = thm - ref0[k]
        x2 = omm - ref1[k]
        f = -fr * omm - ref2[k]
        dh = obs.update(x2, f)
        u, md, ok = cmd(tk, x1, x2, f, dh)
        if stop_on_ill and md == -1:  # the PPC's eta is not defined: the law cannot be evaluated
            not_applicable_at = tk
            mode[k], feas[k] = md, ok
            break
        u_sat = imax if u > imax else (-imax if u < -imax else u)
        # the reference at t_k (right limit): the new command unless the delay holds the old one
        i_now = u_sat if tau == 0.0 else prev_sat
        u_mean_cmd = tau * prev_cmd + (1.0 - tau) * u  # over the coming period
        obs.hold(tau * prev_sat + (1.0 - tau) * u_sat if sat_obs else u_mean_cmd)
        ucmd[k], uapp[k], dhat[k], mode[k], feas[k] = u, i_now, dh, md, ok
        iq[k] = x[2] if nx == 3 else i_now
        ucur_sat[k] = u_sat
        if k < n:
            Fk = F[k]
            if nx == 2:
                x = [p00 * th + p01 * om + gp0 * prev_sat + gc0 * u_sat + Fk[0],
                     p10 * th + p11 * om + gp1 * prev_sat + gc1 * u_sat + Fk[1]]
            else:
                x = [sum(Phi[r][c] * x[c] for c in range(nx)) + Gp[r] * prev_sat + Gc[r] * u_sat + Fk[r]
                     for r in range(nx)]
        prev_cmd, prev_sat = u, u_sat
    # dense output between samples from the same maps: theta(t_k + node_j) for every period k
    X = np.column_stack([theta, omega] + ([iq] if nx == 3 else []))[:-1]
    us = np.array(ucur_sat)
    up = np.concatenate([[0.0], us[:-1]])[:-1]
    dense = X @ pm.dPhi.T + np.outer(up, pm.dGp) + np.outer(us[:-1], pm.dGc) + pm.dF
    return {
        "theta": np.array(theta), "omega": np.array(omega), "u_cmd": np.array(ucmd), "u_applied": np.array(uapp),
        "d_hat": np.array(dhat), "mode": np.array(mode), "feasible": np.array(feas), "diverged_at": diverged_at,
        "not_applicable_at": not_applicable_at, "i_q": np.array(iq), "dense_nodes": pm.nodes, "dense_theta": dense,
    }


def apriori_disturbance_bound(gs: GainSet, scenario: Scenario) -> tuple[float, float]:
    """(delta0, delta1) candidates from the scenario's load and the inertia mismatch (plant.disturbance_bound).

    The speed is bounded by the assumption w_max = 2 max|theta_d'| (stated; the friction terms are
    small for the PMSM), the acceleration physically by |w'| <= (B w_max + K_t i_max + max|T_L|)/J_true.
    The current-rate term of d' has no a-priori bound under ZOH and is excluded.
    """
    params = PmsmPlantParameters.from_gainset(gs)
    T_max, dT_max = scenario.load_extrema()
    A, w = abs(gs.reference.amplitude), gs.reference.omega
    w_max = 2 * A * w
    dw_max = (params.B * w_max + params.K_t * params.i_max + T_max) / params.J_true
    return params.disturbance_bound(T_max=T_max, dT_max=dT_max, w_max=w_max, dw_max=dw_max)


def _finish(gs, model, params, scn, controller, ctrl, opts, t, h, raw) -> SimulationResult:
    theta, omega = raw["theta"], raw["omega"]
    ref = model.reference
    e = theta - ref(t)
    e_dot = omega - ref(t, 1)
    p1 = model.p1.p(t)
    p2 = model.p2.p(t)
    T_L = scn.load(t, False)
    u_app = raw["u_applied"]
    i_q = raw["i_q"]
    # d of the nominal model x2' = f + b u + d with u the reference at t_k; with a first-order current loop the
    # lag i_q - u enters d as b (i_q - u) (zero for the ideal loop, where i_q = u)
    d = params.lumped_disturbance(omega, i_q, T_L) + params.b * (i_q - u_app)
    d_dot = np.full_like(d, np.nan)
    d_dot[1:] = np.diff(d) / h
    # the smooth part of d' (no current steps): friction mismatch and load rate, for information
    d_smooth = params.lumped_disturbance(omega, 0.0, T_L)
    d_dot_smooth = np.full_like(d, np.nan)
    d_dot_smooth[1:] = np.diff(d_smooth) / h
    for s in scn.load.switch_times:
        d_dot_smooth[(t > s - 1e-12) & (t - h < s - 1e-12)] = np.nan
    valid = np.isfinite(theta)
    diverged_at = raw["diverged_at"]
    na_at = raw.get("not_applicable_at")
    # the dense output between samples (the nodes strictly inside each period)
    nodes = np.asarray(raw["dense_nodes"])
    inner = nodes < h * (1 - 1e-9)
    td = (t[:-1, None] + nodes[None, inner])
    th_d = np.asarray(raw["dense_theta"])[:, inner]
    e_dense = th_d - ref(td)
    out_dense = np.maximum(np.maximum(-model.p1.p(td) - e_dense, e_dense - model.p2.p(td)), 0.0)
    x0 = (float(e[0]), float(e_dot[0]))
    inside0 = -p1[0] < x0[0] < p2[0]
    applicable, message = True, "ok"
    if na_at is not None:
        applicable = False
        k = int(np.argmin(np.abs(t - na_at)))
        where = "e(0)" if k == 0 else f"e({na_at:.4g} s)"
        message = (f"the PPC (31) is not applicable: {where} = {e[k]:.4g} rad is outside (-p1, p2) = "
                   f"({-p1[k]:.4g}, {p2[k]:.4g}), where its transformed error eta is undefined; the run stops "
                   f"at t = {na_at:.4g} s and has no metrics")
        metrics = None
    else:
        metrics = compute_metrics(
            model=model, t=t, e=e, p1=p1, p2=p2, u_cmd=raw["u_cmd"], mode=raw["mode"], feasible=raw["feasible"],
            d=d, d_dot=d_dot, d_dot_smooth=d_dot_smooth, i_max=params.i_max, controller=controller,
            ill_defined_at=getattr(ctrl, "ill_defined_at", None), diverged_at=diverged_at, valid=valid,
            apriori=apriori_disturbance_bound(gs, scn), window=opts.window, outside_between=out_dense,
        )
        if metrics.diverged:
            message = (f"diverged at t = {metrics.diverged_at:.4g} s (|e| > {metrics.divergence_bound:.4g} rad"
                       + (", the run stopped" if diverged_at is not None else "") + ")")
    interp = [
        "plant: PMSM (30) with J_true = (1 + inertia_error) J, ideal current loop, i_q* saturated at +-i_max",
        f"integration: RK4, {opts.substeps} substeps per sample" + (" (controller inside the integrator)" if opts.continuous else " (ZOH)"),
        f"observer: (8) discretised by '{opts.observer_discretisation}' (docs/simulation.md)"
        if not opts.continuous else "observer: (8) integrated in continuous time",
        "d: lumped disturbance of the nominal model with the applied current; d_dot: backward difference per sample",
    ]
    if not opts.continuous:
        interp.append(f"computation delay {opts.delay_samples:g} sample; current loop {opts.current_loop}"
                      + (f" (tau_i = {opts.current_loop_tau:g} s)" if opts.current_loop == "first-order" else ""))
    if controller == "ppc":
        interp.append("PPC: re-derived (31) (the print's '-2 a1 x1 x2' read as '-2 a2 x1 x2'); the run stops when x1 "
                      "leaves (-p1, p2)" if opts.ppc_variant == "derived" else
                      "PPC: the printed (31) as is (comparison variant)")
    optd = {k: v for k, v in asdict(opts).items() if k != "duration"}
    optd["duration"] = float(t[-1])
    return SimulationResult(
        case=_case_name(scn), controller=controller, continuous=opts.continuous, applicable=applicable,
        message=message, options=optd, t=t, theta=theta, omega=omega, e=e, e_dot=e_dot, u_cmd=raw["u_cmd"],
        u_applied=u_app, d=d, d_hat=raw["d_hat"], d_dot=d_dot, mode=raw["mode"], p1=p1, p2=p2,
        feasible=raw["feasible"], T_L=T_L, i_q=i_q, metrics=metrics, interpretation=tuple(interp),
        not_applicable_at=None if na_at is None else float(na_at),
    )


def _nanmax(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else math.nan


def compute_metrics(*, model: Model, t, e, p1, p2, u_cmd, mode, feasible, d, d_dot, d_dot_smooth, i_max, controller,
                    ill_defined_at, diverged_at, valid, apriori, window: tuple[float, float] | None = None,
                    outside_between: np.ndarray | None = None) -> Metrics:
    """The metrics of one run (definitions in the module docstring and docs/simulation.md).

    ``outside_between`` (shape (n, m)): the distance outside the envelope at m dense-output
    instants strictly inside each period k (between t_k and t_k+1).
    """
    v = valid & np.isfinite(e)
    outside = np.maximum(np.maximum(-p1 - e, e - p2), 0.0)
    inside = (outside == 0.0) & v
    starts_inside = bool(inside[0])
    if starts_inside:
        first_entry_time, first = None, 0
    else:
        idx = np.flatnonzero(inside)
        first_entry_time = float(t[idx[0]]) if idx.size else None
        first = int(idx[0]) if idx.size else 0
    out_idx = np.flatnonzero((outside > 0) & v)
    entry_time = float(t[out_idx[-1]]) if out_idx.size else None  # last sample outside
    win = v.copy()
    win[:first] = False
    nwin = max(int(win.sum()), 1)
    violation_fraction = float(np.sum((outside > 0) & win) / nwin)
    max_violation = float(np.max(outside[win])) if win.any() else math.nan
    if outside_between is not None and outside_between.size and len(outside_between) == len(t) - 1:
        pw = win[:-1] & v[1:]  # periods inside the counting window whose both ends were simulated
        ob = np.where(np.isfinite(outside_between), outside_between, 0.0)[pw]
        max_between = float(np.max(ob)) if ob.size else math.nan
        periods_between = int(np.sum(np.any(ob > 0, axis=1))) if ob.size else 0
    else:
        max_between, periods_between = math.nan, 0
    a = min(model.p1.a, model.p2.a)
    if window is not None:
        t_ss, t_ss_end = float(window[0]), float(window[1])
    else:
        t_ss, t_ss_end = 5.0 / a, math.inf
        if first_entry_time is not None:
            t_ss = max(t_ss, first_entry_time + 1.0)
    ss = v & (t >= t_ss) & (t <= t_ss_end)
    err = np.abs(e[ss])
    max_abs_error_ss = float(np.max(err)) if err.size else math.nan
    rms_error_ss = float(np.sqrt(np.mean(err**2))) if err.size else math.nan
    uc = u_cmd[v]
    nv = max(int(v.sum()), 1)
    if controller == "ppmc":
        m = mode[v]
        active = float(np.sum(m != 0) / nv)
        a1f, a2f = float(np.sum(m == 1) / nv), float(np.sum(m == 2) / nv)
        infeas = float(np.sum(~feasible[v]) / nv)
    else:
        active = a1f = a2f = infeas = None
    mad = _nanmax(np.abs(d[v]))
    madd = _nanmax(np.abs(d_dot[v]))
    madd_s = _nanmax(np.abs(d_dot_smooth[v]))
    bound = float(divergence_bound(p1[0], p2[0], e[0])) if len(e) and np.isfinite(e[0]) else math.inf
    over = np.flatnonzero(v & (np.abs(np.where(v, e, 0.0)) > bound))
    first_over = float(t[over[0]]) if over.size else None
    div_at = [x for x in (first_over, None if diverged_at is None else float(diverged_at)) if x is not None]
    return Metrics(
        violation_fraction=violation_fraction,
        max_violation=max_violation,
        max_violation_between_samples=max_between,
        periods_violated_between_samples=periods_between,
        entry_time=entry_time,
        first_entry_time=first_entry_time,
        starts_inside=starts_inside,
        max_abs_error_ss=max_abs_error_ss,
        rms_error_ss=rms_error_ss,
        t_ss=float(t_ss),
        t_ss_end=float(min(t_ss_end, float(t[v][-1]) if v.any() else t_ss_end)),
        # a command that overflowed (a diverging observer drives i_q* to +-inf, then inf - inf = NaN) is not
        # "undefined": the largest finite |i_q*| is reported (a lower bound; > 1e300 says the command diverged)
        max_current=float(np.max(np.abs(uc[np.isfinite(uc)]))) if np.isfinite(uc).any() else math.nan,
        saturated_fraction=float(np.sum(np.abs(uc) > i_max) / nv),
        active_fraction=active,
        active1_fraction=a1f,
        active2_fraction=a2f,
        infeasible_fraction=infeas,
        ill_defined_at=None if ill_defined_at is None else float(ill_defined_at),
        max_abs_d=mad,
        max_abs_d_dot=madd,
        max_abs_d_dot_smooth=madd_s,
        delta0=model.delta0,
        delta1=model.delta1,
        d_within_delta0=bool(mad <= model.delta0),
        d_dot_within_delta1=bool(madd <= model.delta1),
        d_bound_apriori=float(apriori[0]),
        d_dot_bound_apriori=float(apriori[1]),
        diverged=bool(div_at),
        diverged_at=min(div_at) if div_at else None,
        divergence_bound=bound,
    )


__all__ = [
    "simulate",
    "SimulationOptions",
    "SimulationResult",
    "Metrics",
    "compute_metrics",
    "apriori_disturbance_bound",
    "model_for",
    "CONTROLLERS",
]


@dataclass(frozen=True, kw_only=True)
class CaseRuns:
    """Several runs (and, attached by the caller, the per-mode sampled-data analysis): what ``ppmc-verify simulate``
    presents.  ``sampled_data`` is :func:`ppmc_verify.sampled.modes.sampled_data_analysis` of the gain set, a later
    stage than the simulator, so :func:`run_cases` leaves it None."""

    gainset: str
    runs: tuple[SimulationResult, ...]
    ppc_derivation: dict[str, Any]
    sampled_data: Any = None  # ppmc_verify.sampled.modes.SampledDataResult

    def to_dict(self) -> dict[str, Any]:
        """The ``simulate --json`` document (docs/json-contract.md)."""
        return {
            "gainset": self.gainset,
            "runs": [r.to_dict() for r in self.runs],
            "sampled_data": None if self.sampled_data is None else self.sampled_data.to_dict(),
            "sampled": {"modes": None if self.sampled_data is None else self.sampled_data.modes()},
            "ppc_derivation": self.ppc_derivation,
        }


def run_cases(
    gainset: GainSet,
    cases: "list[str | Scenario] | tuple[str | Scenario, ...]" = ("I", "II", "III"),
    controllers: "list[str] | tuple[str, ...]" = CONTROLLERS,
    *,
    continuous: bool = False,
    progress: Any = None,
    **options: Any,
) -> CaseRuns:
    """Run every (case, controller) pair of ``gainset`` (``sampled_data`` is left to the caller, see :class:`CaseRuns`).

    ``progress(n)`` is called after each run (for a progress bar).
    """
    from ppmc_verify.theory.ppc_derivation import ppc_derivation_report

    scns = [resolve_scenario(c) for c in cases]
    for c in controllers:
        if c not in CONTROLLERS:
            raise InputError(f"controller = {c!r}: must be one of {', '.join(CONTROLLERS)} or all")
    runs = []
    for scn in scns:
        for c in controllers:
            runs.append(simulate(gainset, scn, c, continuous=continuous, **options))
            if progress is not None:
                progress(1)
    ppc = ppc_derivation_report() if "ppc" in controllers else {}
    return CaseRuns(gainset=gainset.name, runs=tuple(runs), ppc_derivation=ppc)


__all__ += ["CaseRuns", "run_cases"]


def envelope_clearance(result: SimulationResult) -> float | None:
    """[rad] min over the samples from the first entry into the envelope of min(e + p1, p2 - e); < 0 is a violation.

    Counted over the window of ``violation_fraction`` (from t = 0 when x(0) is inside, from
    ``first_entry_time`` otherwise).  None when the run has no metrics, no finite error sample,
    or never entered the envelope.  The Simulation verdict's evidence and the report's case
    tables both read this number.
    """
    m = result.metrics
    if m is None:
        return None
    e, p1, p2, t = (np.asarray(getattr(result, k), dtype=float) for k in ("e", "p1", "p2", "t"))
    if e.size == 0 or not np.isfinite(e).any():
        return None
    start = 0.0 if m.starts_inside else (m.first_entry_time if m.first_entry_time is not None else math.inf)
    sel = t >= start
    if not sel.any():
        return None
    return float(np.nanmin(np.minimum(e[sel] + p1[sel], p2[sel] - e[sel])))


__all__ += ["envelope_clearance"]
