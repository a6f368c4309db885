"""Sampled-data analysis of the PPMC modes (interpretation 9).

The theory is continuous-time; the DSP runs at f_s with zero-order hold.  Each mode of
the PPMC closed loop is, in its homogeneous part, a linear state feedback on the error:

* Omega0 (no constraint active): the baseline (22), gains (k1, k2);
* Omega1 / Omega2 (C1 or C2 active): u of (24), whose state-dependent part is the same
  form with gains (l1 l2, l1 + l2) (the p_i, eps and d_hat terms are exogenous).

For gains (K1, K2) this module builds the exact discrete-time map of one DSP period --
the plant (30) discretised by ZOH (``scipy.linalg.expm`` of the augmented matrix, the
``c2d(ss(...), h, "zoh")`` of python-control), the sampled observer of
:mod:`ppmc_verify.sim.controllers`, the velocity measurement and the computation delay --
and returns its spectral radius.  Models (cumulative; ``model`` is the honest name of each row)::

    double-integrator   the loop of (26): x1'' = v, v = -K1 x1 - K2 x2 held (no friction, d_hat = d = 0)
    pmsm-nominal        the PMSM (30) with the nominal J (viscous damping acting continuously; f
                        cancels it with the sampled velocity), no observer
    pmsm-true-inertia   + the true inertia (1 + inertia_error) J (b and B/J of the plant change)
    +observer(<d>)      + the disturbance observer (8) discretised by <d> (euler | exact-hold | tustin)
    +velocity(<kind>)   + the velocity measurement (encoder: linearised = backward difference)
    +delay(<tau>)       + the computation delay, tau in [0, 1] samples (exact ZOH with delay)

(the last row is the gain set's configuration; ``configuration`` keys: ``double-integrator``,
``pmsm-nominal``, ``pmsm-true-inertia``, ``observer``, ``velocity``, ``full``).

The critical sample period is the largest h such that the spectral radius is < 1 for
all periods in (0, h]: found on a logarithmic grid and refined by bisection on the exact
ZOH map.  Quantisation (encoder) and saturation are nonlinear and not in this linear
analysis; the simulation covers them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.implementation import map_velocity
from ppmc_verify.sim.plant import PmsmPlantParameters
from ppmc_verify.status import Status

CONFIGURATIONS = ("double-integrator", "pmsm-nominal", "pmsm-true-inertia", "observer", "velocity", "full")


def zoh_plant(beta: float, b: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of x1' = x2, x2' = -beta x2 + b u under ZOH over h, in closed form.

    Phi = [[1, g1], [0, e^{-beta h}]], Gamma = b [g2, g1] with g1 = (1 - e^{-beta h})/beta and
    g2 = (h - g1)/beta (limits h and h^2/2 as beta -> 0).  Equal to :func:`zoh_plant_expm`
    and to python-control's ``c2d`` (tested); used because it is ~100x faster than expm.
    """
    bh = beta * h
    if abs(bh) < 1e-6:
        g1 = h * (1 - bh / 2 + bh * bh / 6)
        g2 = h * h * (0.5 - bh / 6 + bh * bh / 24)
    else:
        g1 = -math.expm1(-bh) / beta
        g2 = (h - g1) / beta
    Phi = np.array([[1.0, g1], [0.0, math.exp(-bh)]])
    return Phi, np.array([b * g2, b * g1])


def zoh_plant_delayed(beta: float, b: float, h: float, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma_prev, Gamma_cur) of the ZOH plant with a computation delay of tau samples (0 <= tau <= 1).

    The input u_{k-1} acts on [t_k, t_k + tau h), u_k on [t_k + tau h, t_k+1):
    Gamma_cur = int_0^{(1-tau) h} e^{A s} B ds, Gamma_prev = e^{A (1-tau) h} int_0^{tau h} e^{A s} B ds
    (tau = 0: Gamma_prev = 0; tau = 1: Gamma_cur = 0; Gamma_prev + Gamma_cur = Gamma).
    """
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"delay tau = {tau!r}: must be in [0, 1] samples")
    Phi, _ = zoh_plant(beta, b, h)
    Phi_c, G_c = zoh_plant(beta, b, (1.0 - tau) * h)
    _, G_t = zoh_plant(beta, b, tau * h)
    return Phi, Phi_c @ G_t, G_c


def zoh_plant_expm(beta: float, b: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) by ``scipy.linalg.expm`` of the augmented matrix [[A, B], [0, 0]] h."""
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -beta
    M[1, 2] = b
    E = scipy.linalg.expm(M * h)
    return E[:2, :2], E[:2, 2]


@dataclass(frozen=True, kw_only=True)
class LoopSpec:
    """One linear sampled-data loop: gains, plant, observer, velocity, delay."""

    K1: float
    K2: float
    b: float  # nominal, used by the controller and the observer
    beta: float  # nominal B/J, in f
    b_true: float
    beta_true: float
    L: float | None  # None: no observer (d_hat = 0)
    velocity: str = "exact"  # or "backward-difference"
    delay: float = 0.0  # samples, 0 <= delay <= 1
    observer: str = "exact-hold"  # discretisation of (8): euler | exact-hold | tustin


STATE_NAMES = ("x1", "x2", "x1_prev", "w_meas_prev", "d_hat_prev", "applied_prev", "command_prev")


def loop_matrix(spec: LoopSpec, h: float) -> np.ndarray:
    """The 7x7 matrix of one DSP period for the state ``STATE_NAMES`` (module docstring).

    Built by running the simulator's order of operations on basis vectors (the map is
    linear), so the sequence is exactly that of :mod:`ppmc_verify.sim.simulate`.
    """
    from ppmc_verify.sim.controllers import observer_coefficients

    tau = float(spec.delay)
    Phi, Gp, Gc = zoh_plant_delayed(spec.beta_true, spec.b_true, h, tau)
    Z = np.eye(7)
    x1, x2, x1p, wmp, dhp, ap, up = Z
    wm = x2 if spec.velocity == "exact" else (x1 - x1p) / h
    f, fp = -spec.beta * wm, -spec.beta * wmp
    if spec.L is None:
        dh = 0.0 * x1
    else:
        phi, w = observer_coefficients(spec.observer, spec.L, h)
        dh = phi * dhp + (1 - phi) * ((wm - wmp) / h - (w * f + (1 - w) * fp) - spec.b * ap)
    u = -(spec.K1 * x1 + spec.K2 * wm + f + dh) / spec.b
    a = tau * up + (1.0 - tau) * u  # the mean current over the coming period (what the observer is fed)
    xn = np.outer(Phi[:, 0], x1) + np.outer(Phi[:, 1], x2) + np.outer(Gp, up) + np.outer(Gc, u)
    return np.vstack([xn[0], xn[1], x1, wm, dh, a, u])


def loop_statespace(spec: LoopSpec, h: float, *, name: str | None = None) -> Any:
    """One sampled-data loop as a discrete-time ``control.StateSpace`` with ``dt = h``.

    A = :func:`loop_matrix`, states ``STATE_NAMES``; one input, a disturbance
    acceleration d [rad/s^2] held over the period (it enters the plant (30) like
    b_true u, so its ZOH column is Gamma / b_true); outputs e = x1 [rad] and the
    applied current [A]; ``name`` the system's name (default: its gains, velocity, delay and
    rate; '.' becomes '_', which python-control requires).  Needs python-control.
    """
    import control  # optional interop; not needed by any command

    _, Gam = zoh_plant(spec.beta_true, spec.b_true, h)
    B = np.zeros((7, 1))
    B[:2, 0] = Gam / spec.b_true
    C = np.zeros((2, 7))
    C[0, 0] = 1.0
    C[1, STATE_NAMES.index("applied_prev")] = 1.0
    label = name or (f"sampled loop K1={spec.K1:g}, K2={spec.K2:g}, velocity {spec.velocity}, delay {spec.delay:g}, "
                     f"at {1.0 / h:g} Hz")
    label = label.replace(".", "_")  # python-control refuses '.' in a system name (it separates subsystem signals)
    return control.ss(loop_matrix(spec, h), B, C, np.zeros((2, 1)), dt=h, inputs=["d"], outputs=["e", "i_applied"],
                      states=list(STATE_NAMES), name=label)


def sampled_loop_statespace(gs: GainSet, mode: str = "active", configuration: str = "full") -> Any:
    """The sampled-data loop of ``mode`` (baseline or active) in one configuration, ``dt = T_s``.

    A discrete-time ``control.StateSpace`` named ``"<gain set> <mode> mode, <model> at <rate> Hz"``; input ``d``
    (disturbance acceleration [rad/s^2]), outputs ``e`` [rad] and ``i_applied`` [A], states :data:`STATE_NAMES`
    (:func:`loop_statespace`).
    """
    c = gs.controller
    gains = {"baseline": (c.k1, c.k2), "active": (c.l1 * c.l2, c.l1 + c.l2)}
    if mode not in gains or configuration not in CONFIGURATIONS:
        from ppmc_verify.errors import InputError

        raise InputError(f"mode = {mode!r}, configuration = {configuration!r}: mode must be baseline or active, "
                         f"configuration one of {', '.join(CONFIGURATIONS)}")
    model, spec = loop_specs(gs, *gains[mode])[configuration]
    return loop_statespace(spec, 1.0 / c.sample_rate, name=f"{gs.name} {mode} mode, {model} at {c.sample_rate:g} Hz")


def spectral_radius(spec: LoopSpec, h: float) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(spec, h)))))


def critical_period(spec: LoopSpec, *, h_min: float = 1e-6, h_max: float = 0.1, grid: int = 120,
                    rtol: float = 1e-6) -> float | None:
    """Largest h with spectral radius < 1 on all of (0, h] (grid + bisection); None if stable up to h_max."""
    hs = np.geomspace(h_min, h_max, grid)
    rho = np.array([spectral_radius(spec, h) for h in hs])
    bad = np.flatnonzero(rho >= 1.0)
    if bad.size == 0:
        return None
    j = int(bad[0])
    if j == 0:
        return 0.0
    lo, hi = hs[j - 1], hs[j]
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        if spectral_radius(spec, mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return float(lo)


@dataclass(frozen=True, kw_only=True)
class ModeAnalysis:
    """One row: a PPMC mode's homogeneous loop under one model, at the gain set's sample period."""

    mode: str
    K1: float
    K2: float
    configuration: str
    model: str
    spectral_radius: float
    critical_period: float | None
    stable: bool

    @property
    def critical_rate_hz(self) -> float | None:
        """Lowest rate f_s with spectral radius < 1 for all periods up to 1/f_s (None: stable up to 10 Hz)."""
        return None if not self.critical_period else 1.0 / self.critical_period

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["critical_rate"] = self.critical_rate_hz
        d["critical_rate_hz"] = self.critical_rate_hz
        return d


@dataclass(frozen=True, kw_only=True)
class SampledDataResult:
    """Spectral radii of the ZOH-discretised modes at the sample rate, per model."""

    status: Status
    message: str
    sample_period: float
    rows: tuple[ModeAnalysis, ...]
    continuous_stable: dict[str, bool] = field(default_factory=dict)
    implementation_variants: tuple[dict[str, Any], ...] = ()
    interpretation: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        return self.status.success

    def row(self, mode: str, configuration: str = "full") -> ModeAnalysis:
        """The row of ``mode`` by configuration key (module docstring) or by model name."""
        for r in self.rows:
            if r.mode == mode and configuration in (r.configuration, r.model):
                return r
        raise KeyError((mode, configuration))

    def modes(self) -> list[dict[str, Any]]:
        """The ``sampled.modes`` list of ``simulate --json``: one entry per (mode, model)."""
        return [{"mode": r.mode, "model": r.model, "K1": r.K1, "K2": r.K2, "spectral_radius": r.spectral_radius,
                 "critical_rate_hz": r.critical_rate_hz, "stable": r.stable} for r in self.rows]

    def to_dict(self) -> dict[str, Any]:
        """The ``sampled_data`` block of ``simulate --json`` (``modes`` is also ``sampled.modes``)."""
        b, a = self.row("baseline"), self.row("active")
        bi, ai = self.row("baseline", "pmsm-nominal"), self.row("active", "pmsm-nominal")
        return {
            "status": self.status.value,
            "message": self.message,
            "sample_period": self.sample_period,
            "baseline_spectral_radius": b.spectral_radius,
            "active_spectral_radius": a.spectral_radius,
            "baseline_critical_period": b.critical_period,
            "active_critical_period": a.critical_period,
            "baseline_spectral_radius_pmsm_nominal": bi.spectral_radius,
            "active_spectral_radius_pmsm_nominal": ai.spectral_radius,
            "baseline_critical_period_pmsm_nominal": bi.critical_period,
            "active_critical_period_pmsm_nominal": ai.critical_period,
            "modes": self.modes(),
            "rows": [r.to_dict() for r in self.rows],
            "implementation_variants": list(self.implementation_variants),
            "interpretation": list(self.interpretation),
        }


def loop_specs(gs: GainSet, K1: float, K2: float) -> dict[str, tuple[str, LoopSpec]]:
    """The cumulative models of the module docstring for gains (K1, K2): ``{configuration: (model, spec)}``."""
    p = PmsmPlantParameters.from_gainset(gs)
    imp = gs.implementation
    vel = map_velocity(imp.velocity)  # the options' owner decides the map's velocity (theory/implementation)
    obs = imp.observer_discretisation
    common = dict(K1=K1, K2=K2, b=p.b, beta=p.friction)
    true = dict(b_true=p.b_true, beta_true=p.friction_true)
    m_obs = f"pmsm-true-inertia+observer({obs})"
    m_vel = f"{m_obs}+velocity({imp.velocity})"
    return {
        "double-integrator": ("double-integrator",
                              LoopSpec(K1=K1, K2=K2, b=p.b, beta=0.0, b_true=p.b, beta_true=0.0, L=None)),
        "pmsm-nominal": ("pmsm-nominal", LoopSpec(**common, b_true=p.b, beta_true=p.friction, L=None)),
        "pmsm-true-inertia": ("pmsm-true-inertia", LoopSpec(**common, **true, L=None)),
        "observer": (m_obs, LoopSpec(**common, **true, L=gs.controller.L, observer=obs)),
        "velocity": (m_vel, LoopSpec(**common, **true, L=gs.controller.L, observer=obs, velocity=vel)),
        "full": (f"{m_vel}+delay({imp.delay_samples:g})",
                 LoopSpec(**common, **true, L=gs.controller.L, observer=obs, velocity=vel, delay=imp.delay_samples)),
    }


def sampled_data_analysis(gs: GainSet, *, critical: bool = True) -> SampledDataResult:
    """Spectral radius of each PPMC mode's ZOH closed loop at ``gs``'s sample rate (module docstring)."""
    from ppmc_verify.sim.controllers import OBSERVER_DISCRETISATIONS

    c = gs.controller
    h = 1.0 / c.sample_rate
    modes = {"baseline": (c.k1, c.k2), "active": (c.l1 * c.l2, c.l1 + c.l2)}
    rows = []
    cont = {}
    for mode, (K1, K2) in modes.items():
        cont[mode] = bool(K1 > 0 and K2 > 0)  # s^2 + K2 s + K1 (nominal, exact d): Hurwitz iff both > 0
        for cfg, (model, spec) in loop_specs(gs, K1, K2).items():
            rho = spectral_radius(spec, h)
            hc = critical_period(spec) if critical else None
            rows.append(ModeAnalysis(mode=mode, K1=K1, K2=K2, configuration=cfg, model=model, spectral_radius=rho,
                                     critical_period=hc, stable=rho < 1.0))
    # the other implementation choices of interpretation 12 (observer discretisation x velocity x delay), true inertia
    variants = []
    p = PmsmPlantParameters.from_gainset(gs)
    for obs in OBSERVER_DISCRETISATIONS:
        for vel in ("exact", "backward-difference"):
            for delay in (0.0, 0.5, 1.0):
                row: dict[str, Any] = {"observer_discretisation": obs, "velocity": vel, "delay_samples": delay,
                                       "model": f"pmsm-true-inertia+observer({obs})+velocity({vel})+delay({delay:g})"}
                for mode, (K1, K2) in modes.items():
                    spec = LoopSpec(K1=K1, K2=K2, b=p.b, beta=p.friction, b_true=p.b_true, beta_true=p.friction_true,
                                    L=c.L, velocity=vel, delay=delay, observer=obs)
                    row[f"{mode}_spectral_radius"] = spectral_radius(spec, h)
                    hc = critical_period(spec) if critical else None
                    row[f"{mode}_critical_period"] = hc
                    row[f"{mode}_critical_rate_hz"] = 1.0 / hc if hc else None
                variants.append(row)
    full = [r for r in rows if r.configuration == "full"]
    unstable = [r for r in full if not r.stable]
    if unstable:
        status = Status.FAILS
        msg = "; ".join(
            f"{r.mode} mode (K1 = {r.K1:g}, K2 = {r.K2:g}, model {r.model}) is unstable at h = {h:g} s: spectral radius "
            f"{r.spectral_radius:.4f}" + (f", critical period {r.critical_period:.4g} s ({1 / r.critical_period:.4g} Hz)"
                                           if r.critical_period else "")
            for r in unstable
        )
    else:
        status = Status.HOLDS
        msg = f"all modes stable at h = {h:g} s (spectral radii " + ", ".join(
            f"{r.mode} {r.spectral_radius:.4f}" for r in full) + ")"
    interp = (
        "each mode linearised: homogeneous error feedback with gains (k1, k2) in Omega0 and (l1 l2, l1 + l2) in "
        "Omega1/Omega2; p_i, eps, load and reference are exogenous",
        "double-integrator = the loop of (26) under ZOH; pmsm-* = the plant (30) discretised exactly (ZOH, closed "
        "form = expm); observer as in the simulator; encoder taken as backward difference (quantisation not linear)",
        "per-mode radii are information, not a verdict on the switched loop: a stable mode does not imply a stable "
        "switched loop, nor an unstable one divergence",
    )
    return SampledDataResult(status=status, message=msg, sample_period=h, rows=tuple(rows), continuous_stable=cont,
                             implementation_variants=tuple(variants), interpretation=interp)


__all__ = [
    "zoh_plant",
    "zoh_plant_expm",
    "zoh_plant_delayed",
    "LoopSpec",
    "loop_matrix",
    "loop_specs",
    "spectral_radius",
    "loop_statespace",
    "sampled_loop_statespace",
    "critical_period",
    "ModeAnalysis",
    "SampledDataResult",
    "sampled_data_analysis",
    "CONFIGURATIONS",
    "STATE_NAMES",
]
