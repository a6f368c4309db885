"""Sampled-data analysis of the PPMC modes (design.md note 9).

The theory is continuous-time; the DSP runs at f_s with zero-order hold.  Each mode of
the PPMC closed loop is, in its homogeneous part, a linear state feedback on the error:

* Omega0 (no constraint active): the baseline (22), gains (k1, k2);
* Omega1 / Omega2 (C1 or C2 active): u of (24), whose state-dependent part is the same
  form with gains (l1 l2, l1 + l2) (the p_i, eps and d_hat terms are exogenous).

For gains (K1, K2) this module builds the exact discrete-time map of one DSP period --
the plant (30) discretised by ZOH (``scipy.linalg.expm`` of the augmented matrix, the
``c2d(ss(...), h, "zoh")`` of python-control), the sampled observer of
:mod:`ppmc_verify.sim.controllers`, the velocity measurement and the computation delay --
and returns its spectral radius.  Configurations (cumulative):

``ideal``      nominal plant, exact velocity, no observer (d_hat = 0), no delay
``mismatch``   + true inertia (1 + inertia_error) J (b and B/J of the plant change)
``observer``   + the disturbance observer (8) as discretised in the simulator
``velocity``   + the gain set's velocity measurement (encoder: linearised = backward difference)
``full``       + the gain set's computation delay (0 or 1 sample)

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
from ppmc_verify.sim.plant import PmsmPlantParameters
from ppmc_verify.status import Status

CONFIGURATIONS = ("ideal", "mismatch", "observer", "velocity", "full")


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
    velocity: str = "exact"  # or "backward_difference"
    delay: int = 0


STATE_NAMES = ("x1", "x2", "x1_prev", "w_meas_prev", "d_hat_prev", "applied_prev", "command_prev")


def loop_matrix(spec: LoopSpec, h: float) -> np.ndarray:
    """The 7x7 matrix of one DSP period for the state ``STATE_NAMES`` (module docstring).

    Built by running the simulator's order of operations on basis vectors (the map is
    linear), so the sequence is exactly that of :mod:`ppmc_verify.sim.simulate`.
    """
    Phi, Gam = zoh_plant(spec.beta_true, spec.b_true, h)
    Z = np.eye(7)
    x1, x2, x1p, wmp, dhp, ap, up = Z
    wm = x2 if spec.velocity == "exact" else (x1 - x1p) / h
    f, fp = -spec.beta * wm, -spec.beta * wmp
    if spec.L is None:
        dh = 0.0 * x1
    else:
        phi = math.exp(-spec.L * h)
        dh = phi * dhp + (1 - phi) * ((wm - wmp) / h - 0.5 * (f + fp) - spec.b * ap)
    u = -(spec.K1 * x1 + spec.K2 * wm + f + dh) / spec.b
    a = u if spec.delay == 0 else up
    xn = np.outer(Phi[:, 0], x1) + np.outer(Phi[:, 1], x2) + np.outer(Gam, a)
    return np.vstack([xn[0], xn[1], x1, wm, dh, a, u])


def loop_statespace(spec: LoopSpec, h: float) -> Any:
    """One sampled-data loop as a discrete-time ``control.StateSpace`` with ``dt = h``.

    A = :func:`loop_matrix`, states ``STATE_NAMES``; one input, a disturbance
    acceleration d [rad/s^2] held over the period (it enters the plant (30) like
    b_true u, so its ZOH column is Gamma / b_true); outputs e = x1 [rad] and the
    applied current [A].  Needs python-control.
    """
    import control  # optional interop; not needed by any command

    _, Gam = zoh_plant(spec.beta_true, spec.b_true, h)
    B = np.zeros((7, 1))
    B[:2, 0] = Gam / spec.b_true
    C = np.zeros((2, 7))
    C[0, 0] = 1.0
    C[1, STATE_NAMES.index("applied_prev")] = 1.0
    return control.ss(loop_matrix(spec, h), B, C, np.zeros((2, 1)), dt=h, inputs=["d"], outputs=["e", "i_applied"],
                      states=list(STATE_NAMES))


def sampled_loop_statespace(gs: GainSet, mode: str = "active", configuration: str = "full") -> Any:
    """The sampled-data loop of ``mode`` (baseline or active) in one configuration, ``dt = T_s``."""
    c = gs.controller
    gains = {"baseline": (c.k1, c.k2), "active": (c.l1 * c.l2, c.l1 + c.l2)}
    if mode not in gains or configuration not in CONFIGURATIONS:
        from ppmc_verify.errors import InputError

        raise InputError(f"mode = {mode!r}, configuration = {configuration!r}: mode must be baseline or active, "
                         f"configuration one of {', '.join(CONFIGURATIONS)}")
    return loop_statespace(loop_specs(gs, *gains[mode])[configuration], 1.0 / c.sample_rate)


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
    mode: str
    K1: float
    K2: float
    configuration: str
    spectral_radius: float
    critical_period: float | None
    stable: bool

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["critical_rate"] = None if not self.critical_period else 1.0 / self.critical_period
        return d


@dataclass(frozen=True, kw_only=True)
class SampledDataResult:
    """Spectral radii of the ZOH-discretised modes at the sample rate, per configuration."""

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
        for r in self.rows:
            if r.mode == mode and r.configuration == configuration:
                return r
        raise KeyError((mode, configuration))

    def to_dict(self) -> dict[str, Any]:
        """The ``sampled_data`` block of ``simulate --json``."""
        b, a = self.row("baseline"), self.row("active")
        bi, ai = self.row("baseline", "ideal"), self.row("active", "ideal")
        return {
            "status": self.status.value,
            "message": self.message,
            "sample_period": self.sample_period,
            "baseline_spectral_radius": b.spectral_radius,
            "active_spectral_radius": a.spectral_radius,
            "baseline_critical_period": b.critical_period,
            "active_critical_period": a.critical_period,
            "baseline_spectral_radius_ideal": bi.spectral_radius,
            "active_spectral_radius_ideal": ai.spectral_radius,
            "baseline_critical_period_ideal": bi.critical_period,
            "active_critical_period_ideal": ai.critical_period,
            "rows": [r.to_dict() for r in self.rows],
            "implementation_variants": list(self.implementation_variants),
            "interpretation": list(self.interpretation),
        }


def loop_specs(gs: GainSet, K1: float, K2: float) -> dict[str, LoopSpec]:
    """The cumulative configurations of the module docstring for gains (K1, K2)."""
    p = PmsmPlantParameters.from_gainset(gs)
    imp = gs.implementation
    vel = "exact" if imp.velocity == "exact" else "backward_difference"
    common = dict(K1=K1, K2=K2, b=p.b, beta=p.friction)
    return {
        "ideal": LoopSpec(**common, b_true=p.b, beta_true=p.friction, L=None),
        "mismatch": LoopSpec(**common, b_true=p.b_true, beta_true=p.friction_true, L=None),
        "observer": LoopSpec(**common, b_true=p.b_true, beta_true=p.friction_true, L=gs.controller.L),
        "velocity": LoopSpec(**common, b_true=p.b_true, beta_true=p.friction_true, L=gs.controller.L, velocity=vel),
        "full": LoopSpec(**common, b_true=p.b_true, beta_true=p.friction_true, L=gs.controller.L, velocity=vel,
                         delay=imp.delay_samples),
    }


def sampled_data_analysis(gs: GainSet, *, critical: bool = True) -> SampledDataResult:
    """Spectral radius of each PPMC mode's ZOH closed loop at ``gs``'s sample rate (module docstring)."""
    c = gs.controller
    h = 1.0 / c.sample_rate
    modes = {"baseline": (c.k1, c.k2), "active": (c.l1 * c.l2, c.l1 + c.l2)}
    rows = []
    cont = {}
    for mode, (K1, K2) in modes.items():
        cont[mode] = bool(K1 > 0 and K2 > 0)  # s^2 + K2 s + K1 (nominal, exact d): Hurwitz iff both > 0
        for cfg, spec in loop_specs(gs, K1, K2).items():
            rho = spectral_radius(spec, h)
            hc = critical_period(spec) if critical else None
            rows.append(ModeAnalysis(mode=mode, K1=K1, K2=K2, configuration=cfg, spectral_radius=rho,
                                     critical_period=hc, stable=rho < 1.0))
    # the other implementation choices of note 12 (velocity x delay), full configuration
    variants = []
    p = PmsmPlantParameters.from_gainset(gs)
    for vel in ("exact", "backward_difference"):
        for delay in (0, 1):
            row: dict[str, Any] = {"velocity": vel, "delay_samples": delay}
            for mode, (K1, K2) in modes.items():
                spec = LoopSpec(K1=K1, K2=K2, b=p.b, beta=p.friction, b_true=p.b_true, beta_true=p.friction_true,
                                L=c.L, velocity=vel, delay=delay)
                row[f"{mode}_spectral_radius"] = spectral_radius(spec, h)
                row[f"{mode}_critical_period"] = critical_period(spec) if critical else None
            variants.append(row)
    full = [r for r in rows if r.configuration == "full"]
    unstable = [r for r in full if not r.stable]
    if unstable:
        status = Status.FAILS
        msg = "; ".join(
            f"{r.mode} mode (K1 = {r.K1:g}, K2 = {r.K2:g}) is unstable at h = {h:g} s: spectral radius "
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
        "plant (30) discretised exactly (ZOH, closed form = expm); observer as in the simulator; encoder taken as backward "
        "difference (quantisation not linear)",
        "a stable mode does not imply a stable switched loop; the simulation covers switching and saturation",
    )
    return SampledDataResult(status=status, message=msg, sample_period=h, rows=tuple(rows), continuous_stable=cont,
                             implementation_variants=tuple(variants), interpretation=interp)


__all__ = [
    "zoh_plant",
    "zoh_plant_expm",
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
