"""The numeric PPMC closed loop of a gain set: matrices (26)-(27), the law (24), the PWA form.

Everything here is *generated* from the symbolic derivation
(:func:`ppmc_verify.theory.derivation.derive`, sympy ``lambdify``); no formula of
(24)-(27) is retyped.  :func:`closed_loop` evaluates the derived matrices at a
gain set; :meth:`ClosedLoop.law` is the vectorised control law u*(t, x, d_hat)
of the QP (21) with its active mode; :meth:`ClosedLoop.pwa` writes the closed
loop in the generic piecewise-affine form of :mod:`ppmc_verify.theory.pwa`.

Infeasible QP (sigma1 + sigma2 < 0, interpretation 1)
-----------------------------------------------------
C1 and C2 read ``u >= u_lo`` and ``u <= u_hi`` with ``u_hi - u_lo =
(sigma1 + sigma2)/b``.  When ``u_lo > u_hi`` no u satisfies both; the law sets
``feasible = False`` and applies ``implementation.infeasible_fallback``:

* ``"midpoint"`` (default): ``u = (u_lo + u_hi)/2`` -- the minimiser of the
  larger of the two violations ``b (u_lo - u)`` and ``b (u - u_hi)``;
* ``"baseline"``: ``u = v`` of (22);
* ``"c1"`` / ``"c2"``: ``u = u_lo`` / ``u = u_hi`` (keep C1 / C2, drop the other).

The reported ``mode`` is then 1 for ``"c1"``, 2 for ``"c2"`` and 0 otherwise.

Current bound in the QP (interpretation 12)
-------------------------------------------
With ``u_bound`` (= i_max) the QP gets ``-u_bound <= u <= u_bound``; its
solution is ``clip(v, max(u_lo, -u_bound), min(u_hi, u_bound))``.  It is
infeasible when ``u_lo > u_hi`` or ``u_lo > u_bound`` or ``u_hi < -u_bound``;
then the fallback above is computed from C1/C2 alone (or the unbounded QP
solution when only the bound conflicts) and clipped to the bound -- the bound
is physical (the current saturates), so it always wins.  ``bound_active``
reports -1/+1 when the lower/upper bound holds with equality, else 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ppmc_verify.theory.derivation import INTERPRETATION, Derivation, derive
from ppmc_verify.errors import InputError
from ppmc_verify.theory.model import ExpSum, Model
from ppmc_verify.theory.pwa import Boundary, Mode, PWASystem

__all__ = ["ClosedLoop", "LawOutput", "closed_loop", "FALLBACKS", "VARIANTS"]

FALLBACKS = ("midpoint", "baseline", "c1", "c2")
VARIANTS = ("literal", "restricted")

AUGMENTED_CONVENTION = (
    "Augmented state xbar in R^3 (paper (27)): in Omega0 xbar_0 = [x1, x2, 0]; in Omega1 "
    "xbar_1 = [x1, x2, -sigma1]; in Omega2 xbar_2 = [x1, x2, sigma2]. x1 = e [rad], x2 = e' [rad/s], "
    "sigma_i [rad/s^2]. Mode Omega_i (i = 1, 2) holds on E_bar_i xbar_i >= 0, i.e. on Omega_i of (25) "
    "while sigma_i >= 0 (interpretation 6). Boundary Omega0|Omega_i: h^T xbar = 0 is the switching surface "
    "E_i^T x + sigma_i = 0 in mode i's coordinates (h_1 = [E_1, -1], h_2 = [E_2, 1]); since F0's third "
    "column is zero, F0 xbar = F_i xbar on it is the continuity of V (36). Affine terms delta_i of (27) "
    "(e_d and sigma_i') are disturbances, not part of the PWA matrices."
)


@dataclass(frozen=True, kw_only=True)
class LawOutput:
    """The value of the control law (24) at a batch of states (arrays broadcast together).

    Attributes
    ----------
    u : u* [A] (the QP solution, or the fallback where infeasible).
    mode : int8, 0 = no constraint active (Omega0), 1 = C1 active (Omega1), 2 = C2 active (Omega2);
        where infeasible: 1 for fallback "c1", 2 for "c2", else 0.
    feasible : bool, False where the QP (21) (with the bound, if given) has no solution.
    v : baseline (22) [A].
    u_lo, u_hi : the bounds of (18), C1 <=> u >= u_lo, C2 <=> u <= u_hi [A].
    s1, s2 : switching functions E_i^T x + sigma_i [rad/s^2] (C_i at u = v, times b).
    sigma_sum : sigma1 + sigma2 [rad/s^2]; the QP is infeasible iff it is < 0.
    bound_active : int8, -1 / +1 where -u_bound / +u_bound holds with equality, 0 otherwise.
    """

    u: np.ndarray
    mode: np.ndarray
    feasible: np.ndarray
    v: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    sigma_sum: np.ndarray
    bound_active: np.ndarray


@dataclass(frozen=True, eq=False, kw_only=True)
class ClosedLoop:
    """The PPMC closed loop (24)-(27) of one gain set, numeric.

    Attributes
    ----------
    model : the model it was built from.
    A, G : (26) [2x2].
    A_bar, G_bar : (27) [3x3].
    F0, F1, F2 : continuity matrices of Theorem 2 [3x3] (l^T = [l1 l2, l1 + l2], interpretation 5).
    E1, E2 : (25) [2-vectors].
    E_bar1, E_bar2 : region matrices of (29b) [2x3].
    degenerate : Remark 1: k1 = l1 l2 or k2 = l1 + l2 (a zero entry of E_i).
    degenerate_description : what the regions are in that case (None otherwise).
    fallback : the infeasible-QP fallback in use (module docstring).
    derivation : the symbolic derivation the numbers come from.
    """

    model: Model
    A: np.ndarray
    G: np.ndarray
    A_bar: np.ndarray
    G_bar: np.ndarray
    F0: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    E1: np.ndarray
    E2: np.ndarray
    E_bar1: np.ndarray
    E_bar2: np.ndarray
    degenerate: bool
    degenerate_description: str | None
    fallback: str
    derivation: Derivation = field(repr=False)
    interpretation: str = INTERPRETATION

    # ---- time functions ------------------------------------------------------------------

    def __post_init__(self) -> None:
        # p_i, p_i', p_i'', eps as one coefficient matrix over the distinct rates: one exp per rate
        m = self.model
        sums = (m.p1.p, m.p1.dp, m.p1.ddp, m.p2.p, m.p2.dp, m.p2.ddp, m.eps)
        rates = sorted({r for s in sums for _, r in s.terms})
        coefs = np.zeros((len(sums), len(rates)))
        for i, s in enumerate(sums):
            for c, r in s.terms:
                coefs[i, rates.index(r)] += c
        object.__setattr__(self, "_tf_rates", np.array(rates, dtype=float))
        object.__setattr__(self, "_tf_coefs", coefs)

    def _time_args(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """(p1, p1', p1'', p2, p2', p2'', eps) at t, exactly the ExpSums of the model."""
        tt = np.asarray(t, dtype=float)
        ex = np.exp(np.multiply.outer(-self._tf_rates, tt.ravel()))  # type: ignore[attr-defined]  (K, N)
        vals = self._tf_coefs @ ex  # type: ignore[attr-defined]  (7, N), rows contiguous
        return tuple(row.reshape(tt.shape) for row in vals)

    @property
    def _gains(self) -> tuple[float, ...]:
        m = self.model
        return (m.k1, m.k2, m.l1, m.l2, m.b)

    def sigma(self, i: int) -> ExpSum:
        """sigma_i(t) of (25) as an exact exponential sum [rad/s^2]."""
        return self.model.sigma(i)

    def matrices(self) -> dict[str, np.ndarray]:
        """The numeric matrices under their paper names (the ``derive --format json`` contract)."""
        return {k: getattr(self, k) for k in ("A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E1", "E2", "E_bar1", "E_bar2")}

    def to_dict(self) -> dict[str, Any]:
        """The ``derive --format json`` document (docs/json-contract.md).

        Top level: the numeric matrices under their paper names (nested lists), ``symbolic``
        (the derived forms as strings), ``checks`` (name, equation, passed, detail), the
        interpretation used, Remark 1's status and the differences from the print.
        """
        D = self.derivation
        gs = self.model.gainset
        doc: dict[str, Any] = {
            "gainset": self.model.name,
            "gainset_sha256": gs.sha256() if gs is not None else None,
            "status": D.status.value,
            "message": D.message,
            "interpretation": self.interpretation,
            "augmented_coordinates": AUGMENTED_CONVENTION,
        }
        doc.update({k: v.tolist() for k, v in self.matrices().items()})
        doc.update(
            {
                "gains": dict(zip(("k1", "k2", "l1", "l2", "b"), self._gains)),
                "sigma1": str(self.sigma(1)),
                "sigma2": str(self.sigma(2)),
                "degenerate": self.degenerate,
                "degenerate_description": self.degenerate_description,
                "infeasible_fallback": self.fallback,
                "symbolic": D.symbolic_forms(),
                "checks": [c.to_dict() for c in D.checks],
                "all_checks_passed": D.all_passed,
                "remark1": [
                    {"case": c.name, "condition": c.condition, "E1": str(c.E1.tolist()), "E2": str(c.E2.tolist()),
                     "regions": c.description}
                    for c in D.remark1
                ],
                "printed_differences": list(D.printed_differences),
                "derivation_seconds": D.seconds,
            }
        )
        return doc

    # ---- the law --------------------------------------------------------------------------

    def law(
        self,
        t: ArrayLike,
        x1: ArrayLike,
        x2: ArrayLike,
        f: ArrayLike,
        d_hat: ArrayLike,
        u_bound: float | None = None,
        *,
        fallback: str | None = None,
    ) -> LawOutput:
        """The PPMC-QP law (24): u*(t, x, f, d_hat), vectorised; arrays broadcast together.

        Parameters
        ----------
        t : time [s] (for p_i(t), eps(t), sigma_i(t)).
        x1, x2 : error state of (5) [rad], [rad/s].
        f : f(xi1, xi2, xi_d'') of (5) [rad/s^2].
        d_hat : observer estimate (8) [rad/s^2].
        u_bound : if given, -u_bound <= u <= u_bound is added to the QP [A] (interpretation 12).
        fallback : override of ``self.fallback`` for infeasible points.

        Returns
        -------
        LawOutput
        """
        fb = self.fallback if fallback is None else fallback
        if fb not in FALLBACKS:
            raise InputError(f"fallback = {fb!r}: must be one of {', '.join(FALLBACKS)}")
        if u_bound is not None and not (np.isfinite(u_bound) and u_bound > 0):
            raise InputError(f"u_bound = {u_bound!r}: must be a finite number > 0")
        tt, X1, X2, FF, DH = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (t, x1, x2, f, d_hat)))
        args = (X1, X2, FF, DH, *self._time_args(tt), *self._gains)
        shape = tt.shape
        vals = self.derivation.numeric("law")(*args)  # the fused generated function, LAW_OUTPUTS order

        def full(a: Any) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            return a if a.shape == shape else np.broadcast_to(a, shape)

        v, u_lo, u_hi, s1, s2, ssum, u0, u1, u2 = (full(a) for a in vals)
        # regions (25) from the KKT solution: Omega1 = {s1 < 0}, Omega2 = {s2 < 0} when feasible
        in1 = s1 < 0
        in2 = (s2 < 0) & ~in1
        feasible_qp = ssum >= 0
        u = np.where(in1, u1, np.where(in2, u2, u0))
        mode = np.where(in1, 1, np.where(in2, 2, 0)).astype(np.int8)
        # infeasible points: the documented fallback
        if fb == "midpoint":
            u_fb, m_fb = 0.5 * (u_lo + u_hi), 0
        elif fb == "baseline":
            u_fb, m_fb = v, 0
        elif fb == "c1":
            u_fb, m_fb = u_lo, 1
        else:
            u_fb, m_fb = u_hi, 2
        u = np.where(feasible_qp, u, u_fb)
        mode = np.where(feasible_qp, mode, m_fb).astype(np.int8)
        feasible = feasible_qp.copy()
        bound_active = np.zeros(shape, dtype=np.int8)
        if u_bound is not None:
            ub = float(u_bound)
            feasible = feasible_qp & (u_lo <= ub) & (u_hi >= -ub)
            lo_eff, hi_eff = np.maximum(u_lo, -ub), np.minimum(u_hi, ub)
            ok = feasible
            # feasible: clip(v, lo_eff, hi_eff); C_i active only where its own bound is the binding one
            u_ok = np.clip(v, lo_eff, np.maximum(hi_eff, lo_eff))
            m_ok = np.where((v < lo_eff) & (u_lo >= -ub), 1, np.where((v > hi_eff) & (u_hi <= ub), 2, 0))
            u = np.where(ok, u_ok, np.clip(u, -ub, ub))
            mode = np.where(ok, m_ok, mode).astype(np.int8)
            bound_active = np.where(u <= -ub, -1, np.where(u >= ub, 1, 0)).astype(np.int8)
        return LawOutput(
            u=u, mode=mode, feasible=feasible, v=v, u_lo=u_lo, u_hi=u_hi, s1=s1, s2=s2, sigma_sum=ssum,
            bound_active=bound_active,
        )

    # ---- dynamics helpers -----------------------------------------------------------------

    def xbar(self, mode: ArrayLike, t: ArrayLike, x1: ArrayLike, x2: ArrayLike) -> np.ndarray:
        """The augmented state of (27) in ``mode``'s coordinates, shape (..., 3)."""
        md, tt, X1, X2 = np.broadcast_arrays(np.asarray(mode), *(np.asarray(a, dtype=float) for a in (t, x1, x2)))
        third = np.where(md == 1, -self.sigma(1)(tt), np.where(md == 2, self.sigma(2)(tt), 0.0))
        return np.stack([X1, X2, third], axis=-1)

    def mode_matrix(self, mode: int) -> np.ndarray:
        """A_bar for mode 0, G_bar for modes 1 and 2."""
        return self.A_bar if mode == 0 else self.G_bar

    def mode_statespace(self, mode: int) -> Any:
        """Mode ``mode`` (0, 1, 2) of (27) as a continuous-time ``control.StateSpace``.

        xbar' = A_bar_j xbar + delta_j with A_bar_0 = A_bar and A_bar_1 = A_bar_2 = G_bar.
        States xbar = [e, e', xbar3] (xbar3 = 0, -sigma1, sigma2 in modes 0, 1, 2; see
        ``AUGMENTED_CONVENTION``), outputs the states, inputs the two non-zero entries of
        delta_j: the observer error e_d [rad/s^2] (row 2) and the rate of the third state
        xbar3' [rad/s^3] (row 3; -sigma1' or sigma2' along a trajectory, 0 in mode 0).
        Its poles are the eigenvalues of the mode: roots of s^2 + k2 s + k1 (mode 0) or
        of (s + l1)(s + l2) (modes 1, 2), and 0 for xbar3.  Needs python-control.
        """
        import control  # optional interop; not needed by any command

        if mode not in (0, 1, 2):
            raise InputError(f"mode = {mode!r}: must be 0, 1 or 2 (Omega_0, Omega_1, Omega_2 of (25))")
        B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        return control.ss(self.mode_matrix(mode), B, np.eye(3), np.zeros((3, 2)),
                          inputs=["e_d", "xbar3_rate"], outputs=["e", "e_dot", "xbar3"],
                          states=["e", "e_dot", "xbar3"], name=f"{self.model.name} mode Omega{mode}")

    def delta(self, mode: int, t: ArrayLike, e_d: ArrayLike) -> np.ndarray:
        """delta_j of (27): [0, e_d, 0], [0, e_d, -sigma1'], [0, e_d, sigma2'], shape (..., 3)."""
        tt, ed = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(e_d, dtype=float))
        third = {0: np.zeros_like(tt), 1: -self.sigma(1).derivative()(tt), 2: self.sigma(2).derivative()(tt)}[mode]
        return np.stack([np.zeros_like(tt), ed, third], axis=-1)

    # ---- the PWA description --------------------------------------------------------------

    def pwa(self, variant: Literal["literal", "restricted"] = "restricted") -> PWASystem:
        """The closed loop (27) as a :class:`~ppmc_verify.theory.pwa.PWASystem`.

        Parameters
        ----------
        variant : ``"literal"``: Omega0 in R^3 as printed (mode Omega0 = (A_bar, F0), no region
            rows, no S; (29a) then cannot hold strictly, interpretation 4);
            ``"restricted"``: Omega0 confined to xbar_0 in R^2 x {0} (S = [e1 e2]).

        Modes 1, 2 are (G_bar, F_i) on E_bar_i xbar_i >= 0 (valid while sigma_i >= 0).
        """
        if variant not in VARIANTS:
            raise InputError(f"variant = {variant!r}: must be one of {', '.join(VARIANTS)}")
        S = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]) if variant == "restricted" else None
        modes = (
            Mode(name="Omega0", A=self.A_bar.copy(), F=self.F0.copy(), E=np.zeros((0, 3)), S=S, contains_origin=True),
            Mode(name="Omega1", A=self.G_bar.copy(), F=self.F1.copy(), E=self.E_bar1.copy(), contains_origin=False),
            Mode(name="Omega2", A=self.G_bar.copy(), F=self.F2.copy(), E=self.E_bar2.copy(), contains_origin=False),
        )
        bounds = (
            Boundary(modes=(0, 1), h=np.array([self.E1[0], self.E1[1], -1.0])),
            Boundary(modes=(0, 2), h=np.array([self.E2[0], self.E2[1], 1.0])),
        )
        desc = (
            f"PPMC-QP closed loop (27) of gain set {self.model.name!r}, variant {variant!r}"
            + (" (Omega0 restricted to xbar_0 in R^2 x {0}, interpretation 4)" if S is not None else
               " (Omega0 in R^3 as printed; F0 has a zero third column, interpretation 4)")
            + ". " + AUGMENTED_CONVENTION + " Interpretation: " + INTERPRETATION
        )
        if self.degenerate:
            desc += " Remark 1 (degenerate gains): " + str(self.degenerate_description)
        meta: dict[str, Any] = {
            "variant": variant,
            "gainset": self.model.name,
            "augmented_coordinates": AUGMENTED_CONVENTION,
            "interpretation": INTERPRETATION,
            "degenerate": self.degenerate,
        }
        return PWASystem(
            name=f"ppmc-{self.model.name}-{variant}", modes=modes, boundaries=bounds, description=desc, meta=meta
        )


#: |E_1 entry| at or below this fraction of the terms it is the difference of counts as zero
#: (k1 = l1 l2 typed in decimal rarely rounds to an exact floating-point equality).
DEGENERATE_RTOL = 1e-12


def _remark1(E1: np.ndarray, model: Model) -> tuple[bool, str | None]:
    """Remark 1: zero entries of E_1 (k1 = l1 l2 and/or k2 = l1 + l2), exactly or within rounding."""
    z0 = abs(E1[0]) <= DEGENERATE_RTOL * max(abs(model.k1), abs(model.l1 * model.l2))
    z1 = abs(E1[1]) <= DEGENERATE_RTOL * max(abs(model.k2), abs(model.l1 + model.l2))
    if not (z0 or z1):
        return False, None
    D = derive()
    case = {(True, False): 0, (False, True): 1, (True, True): 2}[(bool(z0), bool(z1))]
    c = D.remark1[case]
    exact = (not z0 or E1[0] == 0.0) and (not z1 or E1[1] == 0.0)
    return True, (
        f"{c.name}{'' if exact else ' (within rounding)'} (k1 = {model.k1:g}, l1 l2 = {model.l1 * model.l2:g}, "
        f"k2 = {model.k2:g}, l1 + l2 = {model.l1 + model.l2:g}): {c.description}"
    )


def closed_loop(model: Model) -> ClosedLoop:
    """The numeric closed loop (24)-(27) of ``model``, from the cached symbolic derivation.

    Parameters
    ----------
    model : the model stage's output (:func:`ppmc_verify.theory.model.build_model`).

    Returns
    -------
    ClosedLoop
    """
    D = derive()
    g = (model.k1, model.k2, model.l1, model.l2, model.b)

    def num(name: str) -> np.ndarray:
        return np.array(D.numeric(name)(*g), dtype=float)

    E1 = num("E1").reshape(2)
    E2 = num("E2").reshape(2)
    degenerate, desc = _remark1(E1, model)
    fb = "midpoint"
    gs = model.gainset
    if gs is not None:
        fb = gs.implementation.infeasible_fallback
    return ClosedLoop(
        model=model, A=num("A"), G=num("G"), A_bar=num("A_bar"), G_bar=num("G_bar"), F0=num("F0"),
        F1=num("F1"), F2=num("F2"), E1=E1, E2=E2, E_bar1=num("E_bar1"), E_bar2=num("E_bar2"),
        degenerate=degenerate, degenerate_description=desc, fallback=fb, derivation=D,
    )


T_FROZEN = 1.0e3
"""[s] the time at which Fig. 6's 'constant performance functions' are taken (exp(-a t) underflows to 0)."""


def frozen_time_trajectories(cl: ClosedLoop, starts: np.ndarray, t_end: float, dt: float) -> tuple[np.ndarray, ...]:
    """Trajectories of the closed loop (26) with e_d = 0, f = 0 and frozen t = :data:`T_FROZEN` (Fig. 6a).

    Classic RK4 on the derived law from each row of ``starts`` ((N, 2) error states [rad, rad/s]);
    one (steps + 1, 2) array per start.  ``dt`` must resolve the fastest mode (RK4 is stable to
    |λ| dt ≲ 2.8).
    """
    b = float(cl.model.b)

    def rhs(x: np.ndarray) -> np.ndarray:
        out = cl.law(T_FROZEN, x[:, 0], x[:, 1], 0.0, 0.0)
        return np.stack([x[:, 1], b * out.u], axis=1)

    x = np.asarray(starts, dtype=float).copy()
    n = int(np.ceil(t_end / dt))
    path = np.empty((n + 1, *x.shape))
    path[0] = x
    for k in range(n):
        k1 = rhs(x)
        k2 = rhs(x + 0.5 * dt * k1)
        k3 = rhs(x + 0.5 * dt * k2)
        k4 = rhs(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        path[k + 1] = x
    return tuple(path[:, j, :] for j in range(x.shape[0]))


__all__ += ["T_FROZEN", "frozen_time_trajectories"]
