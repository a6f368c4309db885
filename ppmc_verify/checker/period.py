"""The one-period map of the sampled loop under load, re-derived from the gain set alone (issue 22).

Both parts of a ``sampled-performance`` certificate check this one derivation: the transient
(:mod:`ppmc_verify.checker.transient`) propagates sets through it with the whole law (24) and the saturation, and
the invariant ellipsoid (:mod:`ppmc_verify.checker.performance_cert`) uses it on the linear cell Omega0/unsat,
where u_sat = u_cmd = u0 (:meth:`PeriodMap.on_linear_cell`).

The state is zeta = [z; a]: z of :mod:`ppmc_verify.checker.discrete` (x1 = e, x2 = e', (w_meas), d_hat,
(u_prev), (u_prev_sat)) and a = -T_L/J_true, the load's acceleration of the true rotor (a+ = a + h s).  One period
is, for the sampled loop exactly as ``simulate`` runs it (ZOH at the rate, the true inertia and friction, the
observer as discretised, the velocity and delay options),

    z+ = C [z; u_sat; u_cmd; w],   w = [s, v, alpha, j, q1, q2, (cw), cf],  |w_i| <= W_i,

with C an interval matrix (the ZOH and observer exponentials enclosed by
:func:`~ppmc_verify.checker.discrete.series_enclosure`).  s: the chord slope of a over the period (|s| <= delta1);
v, alpha, j: theta_d', theta_d'', theta_d^(3) at t_k (|A| Omega, |A| Omega^2, |A| Omega^3); q1, q2: what the ZOH of
a general load in W and of the reference adds beyond their linear parts (|q2| <= delta1 h^2/4 + M2 h^3/6,
|q1| <= delta1 h^3/4 + M2 h^4/24, M2 = |A| Omega^4 + beta_true |A| Omega^3); cw: the backward-difference
velocity's reference error (|cw| <= h |A| Omega^2); cf: the change of theta_d'' + beta theta_d' over the period
(|cf| <= h (|A| Omega^3 + beta |A| Omega^2)).  Between samples, for tau in [0, h],

    e(t_k + tau) = x1 + g1 x2 + b_true (c_p u_prev_sat + c_u u_sat) + (c_p + c_u)(a - alpha - beta_true v) + r,

g1 in [0, h], c_p, c_u >= 0, c_p + c_u <= h^2/2 (c_p = 0 without delay), |r| <= h^3/6 (delta1 + |A| Omega^3 +
beta_true |A| Omega^2): ``vertices`` lists the forms at the vertices of (g1, c_p, c_u) with their |r|.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.discrete import gainset_number, Iv, observer_factor, parse_options, series_enclosure, state_names
from ppmc_verify.checker.exact import ZERO
from ppmc_verify.errors import CertificateFormatError


class PeriodMap:
    """The period's interval forms over V = states + [u_sat, u_cmd] + inputs + [one], the law's exact forms, the
    intersample vertex forms and the constants of sigma_i(t), p_i(t), from the gain set alone (module docstring)."""

    def __init__(self, gainset: dict[str, Any], raw_opts: Any) -> None:
        o = parse_options(raw_opts)
        self.opts = o
        g = gainset
        J, B = gainset_number(g, "plant.J"), gainset_number(g, "plant.B")
        Kt = Fraction(3, 2) * gainset_number(g, "plant.n_p") * gainset_number(g, "plant.psi_f")
        Jt = (1 + gainset_number(g, "plant.inertia_error")) * J if o["inertia_mismatch"] else J
        if not (J > 0 and Jt > 0 and B >= 0 and Kt > 0):
            raise CertificateFormatError("certificate: gainset plant parameters must be positive")
        b, beta, bt, betat = Kt / J, B / J, Kt / Jt, B / Jt
        self.b, self.i_max = b, gainset_number(g, "plant.i_max")
        k1, k2, l1, l2, L = (gainset_number(g, f"controller.{k}") for k in ("k1", "k2", "l1", "l2", "L"))
        d0, d1 = gainset_number(g, "disturbance.delta0"), gainset_number(g, "disturbance.delta1")
        self.delta0, self.delta1 = d0, d1
        A, W = abs(gainset_number(g, "reference.amplitude")), abs(gainset_number(g, "reference.omega"))
        h, tau = 1 / o["rate_hz"], o["delay_samples"]
        self.h = h
        bd = o["velocity"] == "backward_difference"
        M2 = A * W ** 4 + betat * A * W ** 3
        bounds = {"s": d1, "v": A * W, "alpha": A * W ** 2, "j": A * W ** 3,
                  "q1": d1 * h ** 3 / 4 + M2 * h ** 4 / 24, "q2": d1 * h ** 2 / 4 + M2 * h ** 3 / 6,
                  "cw": h * A * W ** 2 if bd else ZERO, "cf": h * (A * W ** 3 + beta * A * W ** 2)}
        self.inputs = [k for k in ("s", "v", "alpha", "j", "q1", "q2", "cw", "cf") if bounds[k] > 0]
        self.bounds = bounds
        self.states = state_names(o) + ["a"]
        self.V = self.states + ["u_sat", "u_cmd"] + self.inputs + ["one"]
        ix = {s: i for i, s in enumerate(self.V)}
        zero = [Iv(0)] * len(self.V)

        def var(s: str) -> list[Iv]:
            v = list(zero)
            if s in ix:
                v[ix[s]] = Iv(1)
            return v

        def lin(*terms: tuple[Any, list[Iv]]) -> list[Iv]:
            out = list(zero)
            for c, f in terms:
                out = [x + c * y for x, y in zip(out, f)]
            return out

        x1, x2, dh, a = var("x1"), var("x2"), var("d_hat"), var("a")
        wm = var("w_meas") if bd else x2
        us, uc = var("u_sat"), var("u_cmd")
        g_nom = lin((1, var("alpha")), (beta, var("v")))  # theta_d'' + beta theta_d' at t_k: f = -beta w - g_nom
        f = lin((-beta, wm), (-1, g_nom))
        self.u0 = lin((-k1 / b, x1), (-k2 / b, wm), (-1 / b, f), (-1 / b, dh))
        E1 = [l1 * l2 - k1, l1 + l2 - k2]
        self.s_lin = [lin((E1[0], x1), (E1[1], wm)), lin((-E1[0], x1), (-E1[1], wm))]
        delayed = tau > 0
        prev_sat = var("u_prev_sat") if delayed else list(zero)
        prev_cmd = (var("u_prev") if "u_prev" in ix else prev_sat) if delayed else list(zero)
        if o["observer_current"] == "saturated":
            u_obs = lin((tau, prev_sat), (1 - tau, us))
        else:
            cmd = us if o["current_bound_in_qp"] else uc
            u_obs = lin((tau, prev_cmd), (1 - tau, cmd))

        def zoh(t: Fraction) -> tuple[list[list[Iv]], list[Iv]]:
            xx = betat * t
            g1, g2 = t * series_enclosure(xx, 1), t * t * series_enclosure(xx, 2)
            return [[Iv(1), g1], [Iv(0), series_enclosure(xx, 0)]], [bt * g2, bt * g1]

        Phi, _ = zoh(h)
        Phl, Gc = zoh((1 - tau) * h)
        _, Gme = zoh(tau * h)
        Gp = [Phl[0][0] * Gme[0] + Phl[0][1] * Gme[1], Phl[1][0] * Gme[0] + Phl[1][1] * Gme[1]]
        xx = betat * h
        e1, e2, e3 = (series_enclosure(xx, k) for k in (1, 2, 3))
        D0, D1 = [h * h * e2, h * e1], [h ** 3 * e3, h * h * e2]  # ZOH of a(t) = a_k + s (t - t_k)
        acc0 = lin((1, a), (-1, var("alpha")), (-betat, var("v")))
        acc1 = lin((1, var("s")), (-1, var("j")), (-betat, var("alpha")))
        x1n = lin((Phi[0][0], x1), (Phi[0][1], x2), (Gp[0], prev_sat), (Gc[0], us), (D0[0], acc0), (D1[0], acc1),
                  (1, var("q1")))
        x2n = lin((Phi[1][0], x1), (Phi[1][1], x2), (Gp[1], prev_sat), (Gc[1], us), (D0[1], acc0), (D1[1], acc1),
                  (1, var("q2")))
        wmn = lin((1 / h, x1n), (-1 / h, x1), (1, var("cw"))) if bd else x2n
        fn = lin((-beta, wmn), (-1, g_nom), (-1, var("cf")))
        phi, w = observer_factor(o["observer_discretisation"], L, h)
        dhn = lin((phi, dh), (1 - phi, lin((1 / h, wmn), (-1 / h, wm), (-w, fn), (w - 1, f), (-b, u_obs))))
        nxt = {"x1": x1n, "x2": x2n, "w_meas": wmn, "d_hat": dhn, "u_prev": uc, "u_prev_sat": us,
               "a": lin((1, a), (h, var("s")))}
        self.succ = [nxt[s] for s in self.states]
        H2 = h * h / 2
        self.rem = h ** 3 / 6 * (d1 + A * W ** 3 + betat * A * W ** 2)
        corners = [(ZERO, ZERO)] + [(H2, ZERO)] * delayed + [(ZERO, H2)]
        self.vertices = []
        for g1 in (ZERO, h):
            for cp, cu in corners:
                form = lin((1, x1), (g1, x2), (bt * cp, prev_sat), (bt * cu, us), (cp + cu, acc0))
                self.vertices.append((form, self.rem if (g1, cp, cu) != (ZERO, ZERO, ZERO) else ZERO))
        # sigma_i(t) = l1 l2 p_inf + p0 (l1 l2 - (l1 + l2) a + a^2) e^{-a t} - eps(t),
        # eps(t) = (delta0 - delta1/L) e^{-L t} + delta1/L (11); p_i(t) = p0 e^{-a t} + p_inf (7)
        self.sides = []
        for side in ("p1", "p2"):
            p0, pinf, ai = (gainset_number(g, f"performance.{side}.{k}") for k in ("p0", "p_inf", "a"))
            if not (p0 > 0 and pinf > 0 and ai > 0):
                raise CertificateFormatError(f"certificate: gainset.performance.{side}: p0, p_inf, a must be > 0")
            self.sides.append({"p0": p0, "p_inf": pinf, "a": ai, "c": p0 * (l1 * l2 - (l1 + l2) * ai + ai * ai),
                               "base": l1 * l2 * pinf})
        self.eps = (d0 - d1 / L, d1 / L, L)
        th0, om0 = gainset_number(g, "initial.theta"), gainset_number(g, "initial.omega")
        x0 = {"x1": th0 - gainset_number(g, "reference.amplitude"), "x2": om0, "w_meas": om0, "d_hat": ZERO, "u_prev": ZERO,
              "u_prev_sat": ZERO, "a": ZERO}  # theta_d(0) = A, theta_d'(0) = 0; d_hat(0) = 0, no current before 0
        self.x0 = [x0[s] for s in self.states]

    def on_linear_cell(self, form: list[Iv]) -> list[Iv]:
        """``form`` over states + inputs with u_sat = u_cmd = u0 substituted (the law on Omega0/unsat).

        Each coefficient stays an enclosure of the true one: interval products are exact ranges, and the product
        of a summed coefficient encloses the sum of the products."""
        V = self.V
        one = form[V.index("one")]
        if one.lo or one.hi:  # pragma: no cover - no period form has a constant term
            raise CertificateFormatError("internal: a period form has a constant term")
        cols = [V.index(v) for v in self.states + self.inputs]
        out = [form[i] for i in cols]
        u0 = [self.u0[i] for i in cols]
        for name in ("u_sat", "u_cmd"):
            c = form[V.index(name)]
            if c.lo or c.hi:
                out = [x + c * y for x, y in zip(out, u0)]
        return out


__all__ = ["PeriodMap"]
