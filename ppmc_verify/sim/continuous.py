"""The continuous-time loop (27) of :func:`ppmc_verify.sim.simulate.simulate` (``continuous=True``): the certified loop.

RK4 with the controller evaluated at every integrator node (no zero-order hold, exact velocity).  The law's
time-only parts are computed once per node, vectorised: with the PPMC law split as affine in the state
(:meth:`~ppmc_verify.theory.derivation.Derivation.affine_split`, proved by sympy) each evaluation is a few
products (:meth:`~ppmc_verify.sim.controllers.Ppmc.node_law`); else the generated functions are called with the
precomputed time arguments, else the controller's ``command``.  Split out of simulate.py (module size).
"""

from __future__ import annotations

import math

import numpy as np

from ppmc_verify.sim.affine_steps import AffineSteps
from ppmc_verify.sim.controllers import Ppc, TimeFunctions, observer_rhs

DIVERGENCE_E = 1e3
DIVERGENCE_W = 1e5
"""A run stops as diverged when |e| [rad] or |omega| [rad/s] reaches these (both loops)."""


def trace_buffers(size: int) -> tuple[list[float], list[float], list[float], list[float], list[float], list[int], list[bool]]:
    """Per-sample buffers (theta, omega, u_cmd, u_applied, d_hat, mode, feasible); NaN marks a sample not reached."""
    nan = [math.nan] * size
    return nan[:], nan[:], nan[:], nan[:], nan[:], [0] * size, [True] * size


def run_continuous(model, params, scn, ctrl, t, h, opts, d_hat_start: float = 0.0, *,
                   affine: bool = True) -> dict[str, np.ndarray]:
    """The continuous-time loop (27) over the sample grid ``t``: RK4 with ``opts.substeps`` substeps per sample and the
    controller evaluated at every node (no hold), the observer started at ``d_hat_start``; the raw traces :func:`~ppmc_verify.sim.simulate.simulate` finishes.

    With ``affine`` (and the PPMC law's node terms) a sample whose nodes all stay in one mode of (24), undelegated
    and unsaturated, is one affine map (:class:`~ppmc_verify.sim.affine_steps.AffineSteps`); the others, and every
    sample with ``affine=False``, are integrated step by step.  ``raw["affine"]`` counts both (None: not used)."""
    n = len(t) - 1
    S = opts.substeps
    hs = h / S
    tf = TimeFunctions.of(model)
    fr, b, L = params.friction, params.b, model.L
    frt, bt, iJ = params.friction_true, params.b_true, 1.0 / params.J_true
    imax = params.i_max
    sat_obs = opts.observer_current == "saturated"
    # load at the RK4 nodes: start (right limit), middle, end (left limit) of each substep
    ts = t[0] + (np.arange(n * S) * hs).reshape(n, S)
    loads = {"0": scn.load(ts, False), "m": scn.load(ts + 0.5 * hs, False), "1": scn.load(ts + hs, True)}
    w0, wm, w1 = (_Rows(loads[key]) for key in ("0", "m", "1"))
    cmd = ctrl.command

    def control(tt, th, om, z):
        rd0, rd1, rd2 = tf.reference(tt)
        x1, x2 = th - rd0, om - rd1
        f = -fr * om - rd2
        dh = z + L * x2
        u, md, ok = cmd(tt, x1, x2, f, dh)
        i_app = imax if u > imax else (-imax if u < -imax else u)
        return x2, f, dh, u, i_app, md, ok

    def rhs(tt, th, om, z, TL):
        x2, f, dh, u, i_app, _, _ = control(tt, th, om, z)
        return om, -frt * om + bt * i_app - iJ * TL, observer_rhs(L, z, x2, f, b, i_app if sat_obs else u)

    tv_of = getattr(ctrl, "time_values", None)
    if tv_of is not None:
        # The law's time-only arguments and the reference at every node, computed once (vectorised) instead of
        # at each of the 4 S evaluations per sample: a node is a sample, a substep's start, middle or end.
        ref = model.reference
        tnodes = {"s": t, "0": t[:-1, None] + np.arange(S) * hs}
        tnodes["m"], tnodes["1"] = tnodes["0"] + 0.5 * hs, tnodes["0"] + hs
        terms_of = getattr(ctrl, "node_terms", None)
        pre = {key: terms_of(tt.ravel()) for key, tt in tnodes.items()} if terms_of is not None else {}
        if pre and all(v is not None for v in pre.values()):
            # The law is affine in the state (theory/derivation.affine_split): its time parts per node, so each of
            # the 4 S evaluations per sample is a few products instead of the generated functions' calls.
            ref_arrays = {key: (ref(tt), ref(tt, 1), ref(tt, 2)) for key, tt in tnodes.items()}
            # the nodes' lists and laws only when a sample is integrated step by step (on the affine path most are not)
            refs = _Lazy(lambda key: (*(np.ravel(r).tolist() for r in ref_arrays[key]), ctrl.node_law(pre[key])))
            steps = AffineSteps(pre, ref_arrays, loads, n=n, S=S, hs=hs, L=L, fr=fr, b=b, frt=frt, bt=bt, iJ=iJ,
                                i_max=imax, u_bound=ctrl.u_bound) if affine else None
            rs = refs["s"]

            def control_pre(tk, k, th, om, z):
                r0, r1, r2, law = rs
                x1, x2 = th - r0[k], om - r1[k]
                f = -fr * om - r2[k]
                dh = z + L * x2
                u, md, ok = law(tk, x1, x2, f, dh, k)
                i_app = imax if u > imax else (-imax if u < -imax else u)
                return x2, f, dh, u, i_app, md, ok

            def rhs_with(refs, k0):
                def rhs_pre(tj, k, j, node, th, om, z, TL):
                    r0, r1, r2, law = refs[node]
                    i = (k - k0) * S + j
                    x2 = om - r1[i]
                    f = -fr * om - r2[i]
                    u = law(tj, th - r0[i], x2, f, z + L * x2, i)[0]
                    i_app = imax if u > imax else (-imax if u < -imax else u)
                    return om, -frt * om + bt * i_app - iJ * TL, observer_rhs(L, z, x2, f, b, i_app if sat_obs else u)

                return rhs_pre

            def sample_rhs(k):
                # a sample integrated step by step on the affine path: its own nodes' lists and laws only
                sl = slice(k * S, (k + 1) * S)
                return rhs_with({key: (*(np.ravel(r)[sl].tolist() for r in ref_arrays[key]),
                                       ctrl.node_law(_sliced(pre[key], sl))) for key in ("0", "m", "1")}, k)

            return continuous_loop(model, params, scn, ctrl, t, h, opts, w0, wm, w1, tf, control_pre, rhs_with(refs, 0),
                                   d_hat_start, steps, sample_rhs if steps is not None else None)
        nodes = {key: (list(zip(*tv_of(tt))), ref(tt).ravel().tolist(), ref(tt, 1).ravel().tolist(),
                       ref(tt, 2).ravel().tolist()) for key, tt in tnodes.items()}
        cmd_tv = ctrl.command_tv

        def control_at(tt, th, om, z, nd, i):
            tvs, r0, r1, r2 = nd
            x1, x2 = th - r0[i], om - r1[i]
            f = -fr * om - r2[i]
            dh = z + L * x2
            u, md, ok = cmd_tv(tt, x1, x2, f, dh, tvs[i])
            i_app = imax if u > imax else (-imax if u < -imax else u)
            return x2, f, dh, u, i_app, md, ok

        def rhs_at(tt, th, om, z, TL, nd, i):
            x2, f, dh, u, i_app, _, _ = control_at(tt, th, om, z, nd, i)
            return om, -frt * om + bt * i_app - iJ * TL, observer_rhs(L, z, x2, f, b, i_app if sat_obs else u)

        return continuous_loop(model, params, scn, ctrl, t, h, opts, w0, wm, w1, tf,
                                lambda tk, k, th, om, z: control_at(tk, th, om, z, nodes["s"], k),
                                lambda tj, k, j, node, th, om, z, TL: rhs_at(tj, th, om, z, TL, nodes[node], k * S + j),
                                d_hat_start)
    return continuous_loop(model, params, scn, ctrl, t, h, opts, w0, wm, w1, tf,
                            lambda tk, k, th, om, z: control(tk, th, om, z),
                            lambda tj, k, j, node, th, om, z, TL: rhs(tj, th, om, z, TL), d_hat_start)


class _Rows:
    """Row ``k`` of an (n, S) array as a list of floats, made when asked (the step-by-step loop's loads)."""

    def __init__(self, a: np.ndarray) -> None:
        self.a = a

    def __getitem__(self, k: int) -> list[float]:
        return self.a[k].tolist()


class _Lazy(dict):
    """A dict whose missing entries are made by ``make(key)`` on first use."""

    def __init__(self, make) -> None:
        super().__init__()
        self.make = make

    def __missing__(self, key):
        v = self[key] = self.make(key)
        return v


def _sliced(terms, sl: slice):
    """:meth:`~ppmc_verify.sim.controllers.Ppmc.node_terms` restricted to the nodes ``sl``."""
    neg, *rest = terms
    return (neg[sl], *((base[sl], coef) for base, coef in rest))


def continuous_loop(model, params, scn, ctrl, t, h, opts, w0, wm, w1, tf, control_k, rhs_node,
                    d_hat_start: float = 0.0, steps: AffineSteps | None = None,
                    sample_rhs=None) -> dict[str, np.ndarray]:
    """RK4 over each sample's S substeps with the controller evaluated at every node (``rhs_node``, or
    ``sample_rhs(k)`` when given); a sample that ``steps`` (:class:`~ppmc_verify.sim.affine_steps.AffineSteps`)
    takes as one affine map is not integrated here."""
    n = len(t) - 1
    S = opts.substeps
    hs = h / S
    L = model.L
    th, om = scn.theta0, scn.omega0
    z = d_hat_start - L * (om - tf.reference(float(t[0]))[1])  # d_hat(t0) = 0 or the load part
    theta, omega, ucmd, uapp, dhat, mode, feas = trace_buffers(n + 1)
    diverged_at = not_applicable_at = None
    stop_on_ill = isinstance(ctrl, Ppc)
    dense = np.full((n, S), np.nan)  # theta at the substep ends (dense output between samples)
    for k in range(n + 1):
        tk = t[k]
        theta[k], omega[k] = th, om
        rd0 = tf.reference(tk)[0]
        if not (abs(th - rd0) < DIVERGENCE_E and abs(om) < DIVERGENCE_W and math.isfinite(z)):
            diverged_at = tk
            break
        _, _, dh, u, i_app, md, ok = control_k(tk, k, th, om, z)
        if stop_on_ill and md == -1:
            not_applicable_at = tk
            mode[k], feas[k] = md, ok
            break
        ucmd[k], uapp[k], dhat[k], mode[k], feas[k] = u, i_app, dh, md, ok
        if k == n:
            break
        if steps is not None:
            nxt = steps.advance(k, md, th, om, z, dense)
            if nxt is not None:
                th, om, z = nxt
                continue
        rhs = rhs_node if sample_rhs is None else sample_rhs(k)
        dk = dense[k]
        W0, WM, W1 = w0[k], wm[k], w1[k]
        for j in range(S):
            tj = tk + j * hs
            a1, b1, c1 = rhs(tj, k, j, "0", th, om, z, W0[j])
            a2, b2, c2 = rhs(tj + 0.5 * hs, k, j, "m", th + 0.5 * hs * a1, om + 0.5 * hs * b1, z + 0.5 * hs * c1, WM[j])
            a3, b3, c3 = rhs(tj + 0.5 * hs, k, j, "m", th + 0.5 * hs * a2, om + 0.5 * hs * b2, z + 0.5 * hs * c2, WM[j])
            a4, b4, c4 = rhs(tj + hs, k, j, "1", th + hs * a3, om + hs * b3, z + hs * c3, W1[j])
            th += hs / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
            om += hs / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
            z += hs / 6.0 * (c1 + 2 * c2 + 2 * c3 + c4)
            dk[j] = th
    return {
        "theta": np.array(theta), "omega": np.array(omega), "u_cmd": np.array(ucmd), "u_applied": np.array(uapp),
        "d_hat": np.array(dhat), "mode": np.array(mode), "feasible": np.array(feas), "diverged_at": diverged_at,
        "not_applicable_at": not_applicable_at, "i_q": np.array(uapp), "dense_nodes": (np.arange(S) + 1) * hs,
        "dense_theta": dense,
        "affine": None if steps is None else {"accepted": steps.accepted, "fallbacks": steps.fallbacks,
                                              "fallback_at": tuple(steps.fallback_at)},
    }


__all__ = ["DIVERGENCE_E", "DIVERGENCE_W", "continuous_loop", "run_continuous", "trace_buffers"]
