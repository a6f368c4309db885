"""Vectorised batch simulation: N parameter variants of one (scenario, controller) in one numpy pass.

The sweeps' fast path (:func:`simulate_batch`): the same sampled-data loop as
:func:`ppmc_verify.sim.simulate.simulate` -- ZOH controller at the DSP rate, RK4 plant
with the true inertia, saturation -- advanced for every variant at once, with the metrics
accumulated on the fly (traces only on request).  The tests compare it with ``simulate``
variant by variant.  A module of its own so that simulate.py holds the one-run simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError
from ppmc_verify.sim.plant import PmsmPlantParameters
from ppmc_verify.sim.scenarios import Scenario, check_sample_budget
from ppmc_verify.sim.simulate import (DIVERGENCE_E, DIVERGENCE_W, SimulationOptions, d_hat0, divergence_bound,
                                      resolve_inputs)
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import build_model


BATCH_KEYS = ("plant.inertia_error", "plant.i_max", "controller.k1", "controller.k2", "controller.l1", "controller.l2",
              "controller.L", "disturbance.delta0", "disturbance.delta1", "initial.theta", "initial.omega", "load_scale")


@dataclass(frozen=True, kw_only=True)
class BatchResult:
    """Per-variant metrics of :func:`simulate_batch` (arrays of length N; NaN where undefined)."""

    case: str
    controller: str
    variants: dict[str, np.ndarray]
    violation_fraction: np.ndarray
    max_violation: np.ndarray
    entry_time: np.ndarray
    max_abs_error_ss: np.ndarray
    rms_error_ss: np.ndarray
    max_current: np.ndarray
    saturated_fraction: np.ndarray
    active_fraction: np.ndarray
    max_abs_d: np.ndarray
    max_abs_d_dot: np.ndarray
    diverged: np.ndarray
    e_final: np.ndarray
    infeasible_fraction: np.ndarray
    d_within_delta0: np.ndarray
    d_dot_within_delta1: np.ndarray
    applicable: np.ndarray
    traces: dict[str, np.ndarray] | None = None

    @property
    def n(self) -> int:
        return len(self.diverged)

    def metrics_dicts(self) -> list[dict[str, Any]]:
        keys = ("violation_fraction", "max_violation", "entry_time", "max_abs_error_ss", "rms_error_ss", "max_current",
                "saturated_fraction", "active_fraction", "infeasible_fraction", "max_abs_d", "max_abs_d_dot",
                "d_within_delta0", "d_dot_within_delta1", "applicable", "diverged")
        out = []
        for i in range(self.n):
            row = {}
            for k in keys:
                v = getattr(self, k)[i]
                if k in ("diverged", "d_within_delta0", "d_dot_within_delta1", "applicable"):
                    row[k] = bool(v)
                else:
                    row[k] = None if not np.isfinite(v) else float(v)
            out.append(row)
        return out


def simulate_batch(
    gainset: GainSet,
    scenario: Scenario | str,
    controller: str,
    variants: dict[str, Any],
    *,
    options: SimulationOptions | None = None,
    record_traces: bool = False,
    **overrides: Any,
) -> BatchResult:
    """Simulate N parameter variants of one (scenario, controller) in one numpy pass (sampled data).

    Parameters
    ----------
    variants
        ``{key: array of length N (or scalar)}`` with keys of :data:`BATCH_KEYS`: dotted gain-set
        keys (validated per variant like :meth:`GainSet.with_updates`) and ``load_scale``
        (multiplies the scenario's T_L).  The performance functions are the scenario's.
    record_traces
        Keep e, u_cmd and mode as (N, n+1) arrays (memory: 24 N n bytes).

    The arithmetic is that of :func:`simulate` (tests compare variant by variant); the PPMC
    uses the generated functions of the derivation with gains as arrays, and hands any
    variant/sample with sigma1 + sigma2 < 0 or a binding current bound to that variant's
    ``ClosedLoop.law``.  The continuous-time mode is not batched.
    """
    from ppmc_verify.theory.closedloop import closed_loop
    from ppmc_verify.theory.ppc_derivation import ppc_functions

    scn, base = resolve_inputs(scenario, controller, options, overrides)
    if base.continuous:
        raise InputError("simulate_batch: continuous = True is not batched; use simulate()")
    gs0 = scn.gainset_for(gainset)
    opts = base.resolved(gs0)
    for k in variants:
        if k not in BATCH_KEYS:
            raise InputError(f"variant key {k!r}: must be one of {', '.join(BATCH_KEYS)}")
    arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in variants.items()}
    N = max([len(a) for a in arrays.values()] + [1])
    for k, a in arrays.items():
        if len(a) not in (1, N):
            raise InputError(f"variant {k!r} has length {len(a)}; all must have length {N} or 1")
        arrays[k] = np.broadcast_to(a, (N,)).copy()
    load_scale = arrays.pop("load_scale", np.ones(N))
    # per-variant gain sets (validated) and models
    models, plants, gss = [], [], []
    for i in range(N):
        g = gs0.with_updates(**{k: float(a[i]) for k, a in arrays.items()}) if arrays else gs0
        gss.append(g)
        models.append(build_model(g))
        plants.append(PmsmPlantParameters.from_gainset(g))
    m0 = models[0]
    fs = gs0.controller.sample_rate
    h = 1.0 / fs
    duration = opts.duration if opts.duration is not None else scn.duration
    n = check_sample_budget(fs, duration)  # per run, before any allocation
    t = scn.start_time + np.arange(n + 1) * h
    S = opts.substeps
    col = lambda f: np.array([f(m) for m in models])  # noqa: E731
    colp = lambda f: np.array([f(p) for p in plants])  # noqa: E731
    k1, k2, l1, l2, L = col(lambda m: m.k1), col(lambda m: m.k2), col(lambda m: m.l1), col(lambda m: m.l2), col(lambda m: m.L)
    b = colp(lambda p: p.b)
    fr = colp(lambda p: p.friction)
    imax = colp(lambda p: p.i_max)
    # plant maps per variant: x+ = Phi x + Gamma i + scale * C @ [w0, wh, w1]
    Phi = np.empty((N, 2, 2))
    Gam = np.empty((N, 2))
    C = np.empty((N, 2, 3 * S))
    from ppmc_verify.sim.plant import rk4_substep_maps

    for i, p in enumerate(plants):
        A, Bi, BT = p.matrices()
        M, Nn, P, Q, R = rk4_substep_maps(A, Bi, BT, h / S)
        pw = [np.eye(2)]
        for _ in range(S):
            pw.append(M @ pw[-1])
        Phi[i] = pw[S]
        Gam[i] = sum(pw[S - 1 - j] @ Nn for j in range(S))
        for j in range(S):
            W = pw[S - 1 - j]
            C[i, :, j], C[i, :, S + j], C[i, :, 2 * S + j] = W @ P, W @ Q, W @ R
    js = np.arange(S)
    t0 = t[:-1, None] + js[None, :] * (h / S)
    Wload = np.concatenate([scn.load(t0, False), scn.load(t0 + 0.5 * h / S, False), scn.load(t0 + h / S, True)], axis=1)
    T_L = scn.load(t, False)
    # time functions (performance common to all variants; eps per variant)
    A_, w_ = m0.reference.amplitude, m0.reference.omega
    ref0, ref1, ref2 = A_ * np.cos(w_ * t), -A_ * w_ * np.sin(w_ * t), -A_ * w_ * w_ * np.cos(w_ * t)
    P1, DP1, DDP1 = m0.p1.p(t), m0.p1.dp(t), m0.p1.ddp(t)
    P2, DP2, DDP2 = m0.p2.p(t), m0.p2.dp(t), m0.p2.ddp(t)
    eps_c = np.array([[c for c, _ in m.eps.terms] + [0.0] * (2 - len(m.eps.terms)) for m in models])
    eps_r = np.array([[r for _, r in m.eps.terms] + [0.0] * (2 - len(m.eps.terms)) for m in models])
    if opts.delay_samples not in (0, 1) or opts.current_loop != "ideal":
        raise InputError("simulate_batch: a fractional delay or a first-order current loop is not batched; use simulate()")
    from ppmc_verify.sim.controllers import observer_coefficients

    phi_w = [observer_coefficients(opts.observer_discretisation, float(Li), h) for Li in L]
    phi = np.array([c[0] for c in phi_w])
    w_obs = phi_w[0][1]
    sat_obs = opts.observer_current == "saturated"
    delay = opts.delay_samples == 1
    vel = opts.velocity
    q = 2.0 * math.pi / (4.0 * opts.encoder_lines) if vel == "encoder" else 0.0
    b_true, fr_true, J_true = colp(lambda p: p.b_true), colp(lambda p: p.friction_true), colp(lambda p: p.J_true)
    # controller set-up
    if controller == "ppmc":
        D = closed_loop(m0).derivation
        Fn = {nm: D.numeric(nm) for nm in ("s1", "s2", "u0", "u1", "u2", "sigma_sum")}
        loops: dict[int, Any] = {}
        u_bound = imax if opts.current_bound_in_qp else None
    ppc_na = np.zeros(N, bool)
    if controller == "ppc":
        pf = ppc_functions("numpy")["u" if opts.ppc_variant == "derived" else "u_printed"]
        last_valid = np.zeros(N)
        ppc_k, ppc_lam = gs0.ppc.k, gs0.ppc.lam
    # state
    th = np.array([g.initial.theta for g in gss])  # the state at the first sample (scenario's start)
    om = np.array([g.initial.omega for g in gss])
    th_prev_meas = None
    dh = np.array([d_hat0(p, scn, opts) for p in plants])
    x2p = fp = up_obs = None
    prev_cmd = np.zeros(N)
    alive = np.ones(N, bool)
    # metric accumulators
    p1a, p2a = m0.p1.a, m0.p2.a
    outside0 = np.maximum(np.maximum(-P1[0] - (th - ref0[0]), (th - ref0[0]) - P2[0]), 0.0)
    starts_inside = outside0 == 0.0
    entered = starts_inside.copy()
    entry_time = np.full(N, np.nan)  # first sample inside (for t_ss)
    last_out = np.full(N, np.nan)  # last sample outside: the reported entry time
    viol_count = np.zeros(N)
    win_count = np.zeros(N)
    max_viol = np.zeros(N)
    t_ss_base = 5.0 / min(p1a, p2a)
    ss_max = np.zeros(N)
    ss_sq = np.zeros(N)
    ss_cnt = np.zeros(N)
    max_cur = np.zeros(N)
    sat_cnt = np.zeros(N)
    act_cnt = np.zeros(N)
    infeas_cnt = np.zeros(N)
    max_d = np.zeros(N)
    max_dd = np.zeros(N)
    d_prev = None
    n_alive = np.zeros(N)
    if record_traces:
        tr_e = np.full((N, n + 1), np.nan)
        tr_u = np.full((N, n + 1), np.nan)
        tr_m = np.zeros((N, n + 1), np.int8)
    e = th - ref0[0]
    div_bound = divergence_bound(P1[0], P2[0], e)  # the stated bound of `diverged` (simulate.divergence_bound)
    over_bound = np.zeros(N, bool)
    for k in range(n + 1):
        tk = t[k]
        e = th - ref0[k]
        over_bound |= alive & (np.abs(e) > div_bound)
        ok = alive & (np.abs(e) < DIVERGENCE_E) & (np.abs(om) < DIVERGENCE_W)
        alive = ok
        if not alive.any():
            break
        if vel == "encoder":
            thm = np.floor(th / q) * q
        else:
            thm = th
        if vel == "exact" or th_prev_meas is None:
            omm = om
        else:
            omm = (thm - th_prev_meas) / h
        th_prev_meas = thm
        x1 = thm - ref0[k]
        x2 = omm - ref1[k]
        f = -fr * omm - ref2[k]
        if x2p is not None:
            dh = phi * dh + (1.0 - phi) * ((x2 - x2p) / h - (w_obs * f + (1.0 - w_obs) * fp) - b * up_obs)
        mode = np.zeros(N, np.int8)
        if controller == "baseline":
            u = -(k1 * x1 + k2 * x2 + f + dh) / b
        elif controller == "ppmc":
            eps = eps_c[:, 0] * np.exp(-eps_r[:, 0] * tk) + eps_c[:, 1] * np.exp(-eps_r[:, 1] * tk)
            a = (x1, x2, f, dh, P1[k], DP1[k], DDP1[k], P2[k], DP2[k], DDP2[k], eps, k1, k2, l1, l2, b)
            s1, s2 = Fn["s1"](*a), Fn["s2"](*a)
            in1 = s1 < 0
            in2 = (s2 < 0) & ~in1
            u = np.where(in1, Fn["u1"](*a), np.where(in2, Fn["u2"](*a), Fn["u0"](*a)))
            mode = np.where(in1, 1, np.where(in2, 2, 0)).astype(np.int8)
            qp_infeasible = Fn["sigma_sum"](*a) < 0
            hard = qp_infeasible.copy()
            if u_bound is not None:
                hard |= ~(np.abs(u) < u_bound)
            for i in np.flatnonzero(hard & alive):
                if i not in loops:
                    loops[i] = closed_loop(models[i])
                out = loops[i].law(tk, x1[i], x2[i], f[i], dh[i], u_bound=None if u_bound is None else u_bound[i])
                u[i], mode[i] = float(out.u), int(out.mode)
                qp_infeasible[i] = not bool(out.feasible)
            infeas_cnt += alive & qp_infeasible
        else:
            valid = (-P1[k] < x1) & (x1 < P2[k])
            with np.errstate(all="ignore"):
                uu = pf(x1, x2, P1[k], DP1[k], DDP1[k], P2[k], DP2[k], DDP2[k], f, dh, b, ppc_k, ppc_lam)
            u = np.where(valid, uu, last_valid)
            last_valid = u
            mode = np.where(valid, 0, -1).astype(np.int8)
            # eta undefined: the PPC cannot be evaluated; the variant stops and has no metrics (as simulate)
            ppc_na |= alive & ~valid
            alive = alive & valid
            if not alive.any():
                break
        u_act = prev_cmd if delay else u
        prev_cmd = u
        i_app = np.clip(u_act, -imax, imax)
        x2p, fp, up_obs = x2, f, (i_app if sat_obs else u_act)
        # metrics at this sample (true error)
        outside = np.maximum(np.maximum(-P1[k] - e, e - P2[k]), 0.0)
        newly = alive & ~entered & (outside == 0.0)
        last_out = np.where(alive & (outside > 0), tk, last_out)
        entry_time[newly] = tk
        entered |= newly
        win = alive & entered
        win_count += win
        viol_count += win & (outside > 0)
        max_viol = np.where(win, np.maximum(max_viol, outside), max_viol)
        t_ss = np.where(starts_inside | ~entered, t_ss_base, np.maximum(t_ss_base, np.nan_to_num(entry_time) + 1.0))
        ss = alive & (tk >= t_ss)
        ae = np.abs(e)
        ss_max = np.where(ss, np.maximum(ss_max, ae), ss_max)
        ss_sq += np.where(ss, ae * ae, 0.0)
        ss_cnt += ss
        n_alive += alive
        max_cur = np.where(alive, np.maximum(max_cur, np.abs(u)), max_cur)
        sat_cnt += alive & (np.abs(u) > imax)
        act_cnt += alive & (mode > 0)
        d = -(fr_true - fr) * om + (b_true - b) * i_app - load_scale * T_L[k] / J_true
        max_d = np.where(alive, np.maximum(max_d, np.abs(d)), max_d)
        if d_prev is not None:
            max_dd = np.where(alive, np.maximum(max_dd, np.abs(d - d_prev) / h), max_dd)
        d_prev = d
        if record_traces:
            tr_e[alive, k] = e[alive]
            tr_u[alive, k] = u[alive]
            tr_m[:, k] = mode
        if k < n:
            Fk = load_scale[:, None] * (C @ Wload[k])
            th, om = (Phi[:, 0, 0] * th + Phi[:, 0, 1] * om + Gam[:, 0] * i_app + Fk[:, 0],
                      Phi[:, 1, 0] * th + Phi[:, 1, 1] * om + Gam[:, 1] * i_app + Fk[:, 1])
    with np.errstate(all="ignore"):
        nwin = np.maximum(win_count, 1)
        res = BatchResult(
            case=scn.name, controller=controller, variants={**arrays, "load_scale": load_scale},
            violation_fraction=viol_count / nwin,
            max_violation=np.where(win_count > 0, max_viol, np.nan),
            entry_time=last_out,
            max_abs_error_ss=np.where(ss_cnt > 0, ss_max, np.nan),
            rms_error_ss=np.where(ss_cnt > 0, np.sqrt(ss_sq / np.maximum(ss_cnt, 1)), np.nan),
            max_current=max_cur, saturated_fraction=sat_cnt / np.maximum(n_alive, 1),
            active_fraction=act_cnt / np.maximum(n_alive, 1) if controller == "ppmc" else np.full(N, np.nan),
            max_abs_d=max_d, max_abs_d_dot=max_dd, diverged=(~alive & ~ppc_na) | over_bound, e_final=np.where(alive, e, np.nan),
            infeasible_fraction=infeas_cnt / np.maximum(n_alive, 1) if controller == "ppmc" else np.full(N, np.nan),
            d_within_delta0=max_d <= col(lambda m: m.delta0),
            d_dot_within_delta1=max_dd <= col(lambda m: m.delta1),
            applicable=~ppc_na,
            traces={"e": tr_e, "u_cmd": tr_u, "mode": tr_m} if record_traces else None,
        )
    if ppc_na.any():  # not applicable: no metrics (NaN), only the flag
        for name in ("violation_fraction", "max_violation", "entry_time", "max_abs_error_ss", "rms_error_ss", "max_current",
                     "saturated_fraction", "active_fraction", "max_abs_d", "max_abs_d_dot", "e_final",
                     "infeasible_fraction"):
            getattr(res, name)[ppc_na] = np.nan
    return res


__all__ = ["BATCH_KEYS", "BatchResult", "simulate_batch"]
