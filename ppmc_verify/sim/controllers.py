"""The controllers of Section IV as the DSP runs them: observer (8), baseline (22), PPMC-QP (21), PPC (31).

All controllers are evaluated on the *measured* error state (interpretation 12) and
return the q-axis current reference i_q* = u [A].  Time functions (p_i and its
derivatives, theta_d and its derivatives) are evaluated with ``math`` from the
model's exact exponential sums, so one call costs microseconds.

Disturbance observer (8), discretised
-------------------------------------
(8) is equivalent to the first-order filter d_hat' = L (d - d_hat) of the lumped
disturbance (subtract L x2' = L (f + b u + d) from z').  At the DSP rate with
L h = 1.2 (L = 1200, h = 1 ms) the discretisation is a real choice: it moves the
headline numbers (docs/simulation.md gives the measured effect).  All three options
(``implementation.observer_discretisation``) are one recursion in d_hat_k = z_k + L x2_k::

    d_hat_k = phi d_hat_{k-1} + (1 - phi) m_k,
    m_k = (x2_k - x2_{k-1})/h - (w f_k + (1 - w) f_{k-1}) - b u_{k-1}

(u_{k-1} the current over the last period: applied or commanded, option
``observer_current``; m_k is the period's mean of d when f is linear over it):

* ``euler`` -- forward Euler of (8),
  ``z_{k+1} = z_k - h L (f_k + b u_k + z_k + L x2_k)``: phi = 1 - L h, w = 0.
  Its pole 1 - L h = -0.2 alternates in sign but is inside the unit circle for
  0 < L h < 2 (the paper's L h = 1.2 qualifies); it is the default because it is
  measured closest to the continuous-time loop (``sim.fidelity``).
* ``exact-hold`` -- the exact discretisation of the filter for d constant over a
  period: phi = e^{-L h} = 0.30, w = 1/2.  It lags the continuous observer more
  (about 1.4 ms against 0.8 ms for Euler, under ZOH at 1 kHz).
* ``tustin`` -- trapezoidal rule applied to (8) with u held over the period:
  phi = (1 - L h/2)/(1 + L h/2), w = 1/2.

All three are unbiased for a constant d.  (Exact ZOH of (8) *treating x2 as a held
input* is not offered: it multiplies a constant d by L h / (1 - e^{-L h}) = 1.72.)

d_hat(0) = 0 as in the paper (z(0) = -L x2(0)).  The continuous-time mode
integrates (8) itself.

PPMC
----
The law is the symbolic KKT solution of (21) from :mod:`ppmc_verify.theory.closedloop`
(``closed_loop(model).law``); no QP is solved per step and the closed form is not
retyped here.  With ``current_bound_in_qp`` the bound |u| <= i_max is passed to it.

PPC (31)
--------
The law and its derivatives are those re-derived by :mod:`ppmc_verify.theory.ppc_derivation`
(the print has a typo, reported there).  eta is defined only for -p1 < x1 < p2.
**When x1 leaves (-p1, p2) the PPC holds its last valid command** (zero-order hold
continues, as a DSP whose log() returns NaN would keep the output register); it
resumes as soon as x1 is back inside.  The first such instant is reported as
``ill_defined_at``.  If x(0) is outside the envelope the PPC is not applicable
(the paper's Case II); the run is still made with the hold rule (command 0).
"""

from __future__ import annotations

import math

import numpy as np
from dataclasses import dataclass
from typing import Any, Callable

from ppmc_verify.theory.model import ExpSum, Model


def scalar_expsum(e: ExpSum) -> Callable[[float], float]:
    """A fast scalar evaluator of an exponential sum (same terms, ``math.exp``)."""
    terms = tuple(e.terms)
    if len(terms) == 2:
        (c0, r0), (c1, r1) = terms
        return lambda t: c0 * math.exp(-r0 * t) + c1 * math.exp(-r1 * t)
    return lambda t: sum(c * math.exp(-r * t) for c, r in terms)


@dataclass(frozen=True)
class TimeFunctions:
    """Scalar p_i, p_i', p_i'' and theta_d, theta_d', theta_d'' of a model."""

    p1: Callable[[float], float]
    dp1: Callable[[float], float]
    ddp1: Callable[[float], float]
    p2: Callable[[float], float]
    dp2: Callable[[float], float]
    ddp2: Callable[[float], float]
    amplitude: float
    omega: float

    @classmethod
    def of(cls, model: Model) -> "TimeFunctions":
        f = scalar_expsum
        return cls(f(model.p1.p), f(model.p1.dp), f(model.p1.ddp), f(model.p2.p), f(model.p2.dp),
                   f(model.p2.ddp), model.reference.amplitude, model.reference.omega)

    def reference(self, t: float) -> tuple[float, float, float]:
        """theta_d, theta_d', theta_d'' at t [rad, rad/s, rad/s^2]."""
        A, w = self.amplitude, self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        return A * c, -A * w * s, -A * w * w * c


OBSERVER_DISCRETISATIONS = ("euler", "exact-hold", "tustin")


def observer_coefficients(discretisation: str, L: float, h: float) -> tuple[float, float]:
    """(phi, w) of the sampled observer recursion (module docstring) for ``discretisation``."""
    if discretisation == "euler":
        return 1.0 - L * h, 0.0
    if discretisation == "exact-hold":
        return math.exp(-L * h), 0.5
    if discretisation == "tustin":
        a = 0.5 * L * h
        return (1.0 - a) / (1.0 + a), 0.5
    raise ValueError(f"observer_discretisation = {discretisation!r}: must be one of {', '.join(OBSERVER_DISCRETISATIONS)}")


class DiscreteObserver:
    """The sampled disturbance observer (module docstring): d_hat at each sample [rad/s^2]."""

    def __init__(self, L: float, h: float, b: float, d_hat0: float = 0.0, discretisation: str = "exact-hold") -> None:
        self.phi, self.w = observer_coefficients(discretisation, L, h)
        self.discretisation = discretisation
        self.h = h
        self.b = b
        self.d_hat = d_hat0
        self._prev: tuple[float, float, float] | None = None  # x2, f, u of the previous sample

    def update(self, x2: float, f: float) -> float:
        """Advance to the current sample with the measured x2 and f; returns d_hat."""
        if self._prev is not None:
            x2p, fp, up = self._prev
            mean_d = (x2 - x2p) / self.h - (self.w * f + (1.0 - self.w) * fp) - self.b * up
            self.d_hat = self.phi * self.d_hat + (1.0 - self.phi) * mean_d
        self._x2, self._f = x2, f
        return self.d_hat

    def hold(self, u: float) -> None:
        """Record the current that the plant sees (or is commanded) over the coming period."""
        self._prev = (self._x2, self._f, u)


def observer_rhs(L: float, z: float, x2: float, f: float, b: float, u: float) -> float:
    """z' of (8): -L (f + b u + z + L x2)."""
    return -L * (f + b * u + z + L * x2)


class Controller:
    """Interface: ``command(t, x1, x2, f, d_hat) -> (u [A], mode, feasible)``."""

    name = "?"

    def command(self, t: float, x1: float, x2: float, f: float, d_hat: float) -> tuple[float, int, bool]:
        raise NotImplementedError


class Baseline(Controller):
    """v = -(1/b) [k1 x1 + k2 x2 + f + d_hat], eq. (22)."""

    name = "baseline"

    def __init__(self, model: Model) -> None:
        self.k1, self.k2, self.b = model.k1, model.k2, model.b

    def command(self, t, x1, x2, f, d_hat):
        return -(self.k1 * x1 + self.k2 * x2 + f + d_hat) / self.b, 0, True


class Ppmc(Controller):
    """The PPMC-QP (21) through the derived closed-form KKT law of :mod:`ppmc_verify.theory.closedloop`.

    mode 0: no constraint active (u = v); 1: C1 active; 2: C2 active.

    Speed: ``ClosedLoop.law`` is vectorised numpy (~0.3 ms per scalar call).  Per sample
    this controller evaluates the *same generated functions* (``derivation.numeric``:
    s1, s2, u0, u1, u2, sigma_sum) on Python floats and applies the law's region rule
    (Omega1 = {s1 < 0}, Omega2 = {s2 < 0}); every sample that is not the plain feasible
    case -- sigma1 + sigma2 < 0 (fallback) or, with a current bound, |u| >= u_bound -- is
    handed to ``ClosedLoop.law`` itself.  ``exact_law=True`` sends every sample there
    (tests compare both along whole runs).
    """

    name = "ppmc"

    def __init__(self, model: Model, *, u_bound: float | None = None, exact_law: bool = False) -> None:
        from ppmc_verify.theory.closedloop import closed_loop  # the derivation stage's law
        from ppmc_verify.theory.derivation import GAIN_ARGS, LAW_ARGS

        if LAW_ARGS != ("x1", "x2", "f", "d_hat", "p1", "dp1", "ddp1", "p2", "dp2", "ddp2", "epsilon") or \
                GAIN_ARGS != ("k1", "k2", "l1", "l2", "b"):  # pragma: no cover - interface guard
            raise RuntimeError(f"derivation argument order changed: {LAW_ARGS} + {GAIN_ARGS}")
        self.loop = closed_loop(model)
        self._model = model
        self.u_bound = u_bound
        self.exact_law = exact_law
        D = self.loop.derivation
        self._f = {n: D.numeric(n) for n in ("s1", "s2", "u0", "u1", "u2", "sigma_sum")}
        self._gains = (model.k1, model.k2, model.l1, model.l2, model.b)
        self.tf = TimeFunctions.of(model)
        self._eps = scalar_expsum(model.eps)
        self.delegated = 0

    def _exact(self, t, x1, x2, f, d_hat):
        out = self.loop.law(t, x1, x2, f, d_hat, u_bound=self.u_bound)
        return float(out.u), int(out.mode), bool(out.feasible)

    def time_values(self, t: "np.ndarray") -> list[list[float]]:
        """p1, p1', p1'', p2, p2', p2'', epsilon at the times ``t`` (vectorised), for :meth:`command_tv`: the
        time-only arguments of the law, computed once per integrator node instead of at every evaluation."""
        m = self._model
        return [np.asarray(fn(t), dtype=float).ravel().tolist()
                for fn in (m.p1.p, m.p1.dp, m.p1.ddp, m.p2.p, m.p2.dp, m.p2.ddp, m.eps)]

    def node_terms(self, t: "np.ndarray") -> "tuple[Any, ...] | None":
        """The law's time-only parts at the times ``t`` for :meth:`node_law`, or None (then :meth:`command_tv`).

        (24)-(25) are affine in (x1, x2, f, d_hat) with gain-only coefficients
        (:meth:`~ppmc_verify.theory.derivation.Derivation.affine_split`): sigma1 + sigma2 depends on time only, and
        s1, s2, u0, u1, u2 are a time part plus four products (:meth:`node_law`).  Returns (sigma_sum < 0 per node, then
        (time part per node, 4 coefficients) for s1, s2, u0, u1, u2), the per-node parts as arrays.
        """
        if self.exact_law:
            return None
        D = self.loop.derivation
        splits = [D.affine_split(n) for n in ("sigma_sum", "s1", "s2", "u0", "u1", "u2")]
        if any(sp is None for sp in splits):
            return None
        tv = [np.asarray(fn(t), dtype=float).ravel() for fn in
              (self._model.p1.p, self._model.p1.dp, self._model.p1.ddp, self._model.p2.p, self._model.p2.dp,
               self._model.p2.ddp, self._model.eps)]
        out: list[Any] = []
        for i, (c0, c) in enumerate(splits):
            base = np.broadcast_to(np.asarray(c0(*tv, *self._gains), dtype=float), tv[0].shape)
            coef = tuple(float(x) for x in c(*self._gains))
            if i == 0:  # sigma_sum: time only (its state coefficients are 0 exactly, else no split is used)
                if any(coef):
                    return None
                out.append(base < 0)
            else:
                out.append((base, coef))
        return tuple(out)

    def node_law(self, terms: "tuple[Any, ...]") -> "Callable[..., tuple[float, int, bool]]":
        """:meth:`command_tv` at node ``i`` of :meth:`node_terms`: ``law(t, x1, x2, f, d_hat, i)``, the same region
        rule and delegation to the exact law, without evaluating the generated functions per call (the time parts
        and coefficients are bound once)."""
        neg, (S1, a1), (S2, a2), (U0, b0), (U1, b1), (U2, b2) = (
            x.tolist() if isinstance(x, np.ndarray) else (x[0].tolist(), x[1]) if isinstance(x[0], np.ndarray) else x
            for x in terms)  # Python floats: a list index and float products are faster than numpy scalars'
        a10, a11, a12, a13 = a1
        a20, a21, a22, a23 = a2
        b00, b01, b02, b03 = b0
        b10, b11, b12, b13 = b1
        b20, b21, b22, b23 = b2
        ub, exact = self.u_bound, self._exact

        def law(t: float, x1: float, x2: float, f: float, d_hat: float, i: int) -> tuple[float, int, bool]:
            if neg[i]:
                self.delegated += 1
                return exact(t, x1, x2, f, d_hat)
            if S1[i] + a10 * x1 + a11 * x2 + a12 * f + a13 * d_hat < 0:
                u, mode = U1[i] + b10 * x1 + b11 * x2 + b12 * f + b13 * d_hat, 1
            elif S2[i] + a20 * x1 + a21 * x2 + a22 * f + a23 * d_hat < 0:
                u, mode = U2[i] + b20 * x1 + b21 * x2 + b22 * f + b23 * d_hat, 2
            else:
                u, mode = U0[i] + b00 * x1 + b01 * x2 + b02 * f + b03 * d_hat, 0
            if ub is not None and not abs(u) < ub:
                self.delegated += 1
                return exact(t, x1, x2, f, d_hat)
            return u, mode, True

        return law

    def command_tv(self, t, x1, x2, f, d_hat, tv):
        """:meth:`command` with the time-only arguments ``tv`` (7 floats, :meth:`time_values` at ``t``) given."""
        if self.exact_law:
            return self._exact(t, x1, x2, f, d_hat)
        a = (x1, x2, f, d_hat, *tv, *self._gains)
        F = self._f
        if F["sigma_sum"](*a) < 0:
            self.delegated += 1
            return self._exact(t, x1, x2, f, d_hat)
        if F["s1"](*a) < 0:
            u, mode = F["u1"](*a), 1
        elif F["s2"](*a) < 0:
            u, mode = F["u2"](*a), 2
        else:
            u, mode = F["u0"](*a), 0
        if self.u_bound is not None and not abs(u) < self.u_bound:
            self.delegated += 1
            return self._exact(t, x1, x2, f, d_hat)
        return float(u), mode, True

    def command(self, t, x1, x2, f, d_hat):
        if self.exact_law:
            return self._exact(t, x1, x2, f, d_hat)
        tf = self.tf
        return self.command_tv(t, x1, x2, f, d_hat, (tf.p1(t), tf.dp1(t), tf.ddp1(t), tf.p2(t), tf.dp2(t),
                                                     tf.ddp2(t), self._eps(t)))


class Ppc(Controller):
    """The classic PPC (31) with sympy-derived derivatives; holds its last valid command when ill-defined.

    ``variant = "derived"`` (default) uses the re-derived law, ``"printed"`` the paper's
    print (with its '-2 a1 x1 x2' term) -- for comparison only.
    mode is 0 while eta is defined, -1 when x1 is outside (-p1, p2).
    """

    name = "ppc"

    def __init__(self, model: Model, *, k: float, lam: float, variant: str = "derived") -> None:
        from ppmc_verify.theory.ppc_derivation import ppc_functions

        if variant not in ("derived", "printed"):
            raise ValueError(f"ppc variant = {variant!r}: must be 'derived' or 'printed'")
        fns = ppc_functions("math")
        self._u = fns["u"] if variant == "derived" else fns["u_printed"]
        self.tf = TimeFunctions.of(model)
        self.b, self.k, self.lam = model.b, k, lam
        self.last_valid = 0.0
        self.ill_defined_at: float | None = None

    def command(self, t, x1, x2, f, d_hat):
        tf = self.tf
        P1, P2 = tf.p1(t), tf.p2(t)
        if not (-P1 < x1 < P2):
            if self.ill_defined_at is None:
                self.ill_defined_at = t
            return self.last_valid, -1, False
        u = self._u(x1, x2, P1, tf.dp1(t), tf.ddp1(t), P2, tf.dp2(t), tf.ddp2(t), f, d_hat, self.b, self.k, self.lam)
        self.last_valid = u
        return u, 0, True


def make_controller(name: str, model: Model, *, u_bound: float | None = None, ppc_k: float = 65.0,
                    ppc_lambda: float = 65.0, ppc_variant: str = "derived", exact_law: bool = False) -> Controller:
    """A fresh controller instance (PPC keeps state) by name."""
    if name == "baseline":
        return Baseline(model)
    if name == "ppmc":
        return Ppmc(model, u_bound=u_bound, exact_law=exact_law)
    if name == "ppc":
        return Ppc(model, k=ppc_k, lam=ppc_lambda, variant=ppc_variant)
    raise ValueError(f"controller = {name!r}: must be one of baseline, ppmc, ppc")


__all__ = [
    "Controller",
    "Baseline",
    "Ppmc",
    "Ppc",
    "DiscreteObserver",
    "OBSERVER_DISCRETISATIONS",
    "observer_coefficients",
    "observer_rhs",
    "TimeFunctions",
    "scalar_expsum",
    "make_controller",
]

