"""The model stage: from a gain set to the quantities the theory is written in.

Everything time-varying in Theorems 1 and 2 -- the performance functions (7),
the estimation-error bound eps(t) of (11), sigma_i(t) of (25) and both sides of
(17) and (28) -- is a finite sum of exponentials ``sum_j c_j exp(-r_j t)`` with
rates ``r_j >= 0``.  :class:`ExpSum` carries such sums exactly (coefficients and
rates, not samples), so the conditions stage can decide "for all t >= 0" on
[0, inf) without a time grid (interpretation 2).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ppmc_verify.theory.gainset import GainSet, GenericPlant, PmsmPlant


@dataclass(frozen=True)
class ExpSum:
    """f(t) = sum_j coef_j * exp(-rate_j * t), rates >= 0, merged and sorted by rate.

    Terms with equal rates are merged; zero coefficients are dropped.
    """

    terms: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        merged: dict[float, float] = {}
        for c, r in self.terms:
            if r < 0 or not math.isfinite(r) or not math.isfinite(c):
                raise ValueError(f"ExpSum term ({c}, {r}): rate must be finite and >= 0, coefficient finite")
            merged[float(r)] = merged.get(float(r), 0.0) + float(c)
        object.__setattr__(self, "terms", tuple((c, r) for r, c in sorted(merged.items()) if c != 0.0))

    @classmethod
    def const(cls, c: float) -> "ExpSum":
        return cls(((c, 0.0),))

    @property
    def coefs(self) -> np.ndarray:
        return np.array([c for c, _ in self.terms], dtype=float)

    @property
    def rates(self) -> np.ndarray:
        return np.array([r for _, r in self.terms], dtype=float)

    @property
    def limit(self) -> float:
        """lim_{t -> inf} f(t): the coefficient of the rate-0 term."""
        return sum(c for c, r in self.terms if r == 0.0)

    def __call__(self, t: ArrayLike) -> np.ndarray:
        tt = np.asarray(t, dtype=float)
        out = np.zeros_like(tt)
        for c, r in self.terms:
            out = out + c * np.exp(-r * tt)
        return out

    def derivative(self, order: int = 1) -> "ExpSum":
        return ExpSum(tuple((c * (-r) ** order, r) for c, r in self.terms))

    def __add__(self, other: "ExpSum | float") -> "ExpSum":
        if not isinstance(other, ExpSum):
            other = ExpSum.const(float(other))
        return ExpSum(self.terms + other.terms)

    __radd__ = __add__

    def __neg__(self) -> "ExpSum":
        return ExpSum(tuple((-c, r) for c, r in self.terms))

    def __sub__(self, other: "ExpSum | float") -> "ExpSum":
        if not isinstance(other, ExpSum):
            other = ExpSum.const(float(other))
        return self + (-other)

    def __rsub__(self, other: float) -> "ExpSum":
        return ExpSum.const(float(other)) - self

    def __mul__(self, k: float) -> "ExpSum":
        return ExpSum(tuple((c * float(k), r) for c, r in self.terms))

    __rmul__ = __mul__

    def __str__(self) -> str:
        if not self.terms:
            return "0"
        # "a - b*exp(...)", not "a + -b*exp(...)"
        parts = [f"{abs(c):.6g}" if r == 0 else f"{abs(c):.6g}*exp(-{r:.6g} t)" for c, r in self.terms]
        text = ("-" if self.terms[0][0] < 0 else "") + parts[0]
        for (c, _), p in zip(self.terms[1:], parts[1:]):
            text += (" - " if c < 0 else " + ") + p
        return text


def linear_combination(parts: Iterable[tuple[float, ExpSum]]) -> ExpSum:
    out = ExpSum()
    for k, f in parts:
        out = out + k * f
    return out


@dataclass(frozen=True)
class Performance:
    """p(t) = p0 exp(-a t) + p_inf of (7) with its exact derivatives."""

    p0: float
    p_inf: float
    a: float

    @property
    def p(self) -> ExpSum:
        return ExpSum(((self.p0, self.a), (self.p_inf, 0.0)))

    @property
    def dp(self) -> ExpSum:
        return self.p.derivative(1)

    @property
    def ddp(self) -> ExpSum:
        return self.p.derivative(2)


def estimation_error_bound(delta0: float, delta1: float, L: float) -> ExpSum:
    """eps(t) = (delta0 - delta1/L) exp(-L t) + delta1/L, eq. (11) [rad/s^2]."""
    return ExpSum(((delta0 - delta1 / L, L), (delta1 / L, 0.0)))


@dataclass(frozen=True)
class ReferenceSignal:
    """theta_d(t) = A cos(w t) and its derivatives (Assumption 1's xi_d)."""

    amplitude: float
    omega: float

    def __call__(self, t: ArrayLike, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative of theta_d at ``t`` [rad/s^order]."""
        tt = np.asarray(t, dtype=float)
        phase = self.omega * tt + order * math.pi / 2
        return self.amplitude * self.omega**order * np.cos(phase)


@dataclass(frozen=True)
class Model:
    """The error model (5) of a gain set with everything Theorems 1-2 are written in.

    Attributes follow the paper's names: ``b`` of (4), gains ``k1 k2 l1 l2 L``,
    performance functions ``p1 p2`` (7), ``eps`` (11), ``sigma1 sigma2`` (25).
    ``friction`` is B/J for the PMSM (g = -friction * xi2); a generic plant
    keeps its expression in ``g_text``.
    """

    name: str
    b: float
    k1: float
    k2: float
    l1: float
    l2: float
    L: float
    sample_rate: float
    p1: Performance
    p2: Performance
    delta0: float
    delta1: float
    reference: ReferenceSignal
    x0: tuple[float, float]
    u_max: float | None
    friction: float | None = None
    g_text: str | None = None
    plant_kind: str = "pmsm"
    gainset: GainSet | None = field(default=None, repr=False, compare=False)

    @property
    def eps(self) -> ExpSum:
        return estimation_error_bound(self.delta0, self.delta1, self.L)

    def performance(self, i: int) -> Performance:
        return {1: self.p1, 2: self.p2}[i]

    def sigma(self, i: int) -> ExpSum:
        """sigma_i = l1 l2 p_i + (l1 + l2) p_i' + p_i'' - eps, as in (25)."""
        p = self.performance(i)
        return linear_combination(
            [(self.l1 * self.l2, p.p), (self.l1 + self.l2, p.dp), (1.0, p.ddp), (-1.0, self.eps)]
        )

    @property
    def sigma1(self) -> ExpSum:
        return self.sigma(1)

    @property
    def sigma2(self) -> ExpSum:
        return self.sigma(2)

    @property
    def E1(self) -> np.ndarray:
        """E_1 = [l1 l2 - k1, l1 + l2 - k2] of (25)."""
        return np.array([self.l1 * self.l2 - self.k1, self.l1 + self.l2 - self.k2])

    @property
    def degenerate(self) -> bool:
        """Remark 1: k1 = l1 l2 or k2 = l1 + l2 (a zero entry of E_i)."""
        return bool(np.any(self.E1 == 0.0))


def build_model(gs: GainSet) -> Model:
    """The model of ``gs``: nominal plant gain b, gains, (7), (11), reference, x(0).

    x(0) = [theta(0) - theta_d(0), omega(0) - theta_d'(0)] from ``[initial]``.
    """
    c = gs.controller
    ref = ReferenceSignal(gs.reference.amplitude, gs.reference.omega)
    x0 = (gs.initial.theta - float(ref(0.0)), gs.initial.omega - float(ref(0.0, 1)))
    plant = gs.plant
    if isinstance(plant, PmsmPlant):
        b, u_max, friction, g_text, kind = plant.b, plant.i_max, plant.friction, None, "pmsm"
    else:
        assert isinstance(plant, GenericPlant)
        b, u_max, friction, g_text, kind = plant.b, plant.u_max, None, plant.g, "generic"
    pf = gs.performance
    return Model(
        name=gs.name,
        b=b,
        k1=c.k1,
        k2=c.k2,
        l1=c.l1,
        l2=c.l2,
        L=c.L,
        sample_rate=c.sample_rate,
        p1=Performance(pf.p1.p0, pf.p1.p_inf, pf.p1.a),
        p2=Performance(pf.p2.p0, pf.p2.p_inf, pf.p2.a),
        delta0=gs.disturbance.delta0,
        delta1=gs.disturbance.delta1,
        reference=ref,
        x0=x0,
        u_max=u_max,
        friction=friction,
        g_text=g_text,
        plant_kind=kind,
        gainset=gs,
    )
