"""The simulated plant: the PMSM (30) with the *true* inertia, integrated between samples.

Model (30), with the ideal current loop of Section IV-A (i_q = i_q*, saturated)::

    theta' = w
    J_true w' = -B w + K_t sat(i_q*) - T_L(t),     K_t = 1.5 n_p psi_f  [N m/A]

and ``J_true = (1 + inertia_error) J``.  The controller only knows the nominal
``J`` (b = K_t / J, friction B / J).

Integration
-----------
Fixed-step classical RK4 with ``substeps`` steps per sample period (default 10,
i.e. 0.1 ms at 1 kHz).  Because the plant is *linear* in its state with the
current held constant over a sample (zero-order hold) and the load torque a
known function of time, one RK4 substep is an exact linear map

    x+ = M x + N i + P T_L(t) + Q T_L(t + h/2) + R T_L(t + h)

(the RK4 formula applied to x' = A x + B_i i + B_T T_L(t), nothing else), and
``substeps`` of them compose to ``x_{k+1} = Phi x_k + Gamma i_k + F_k`` with
``F_k`` computed for all samples at once from the load on the node grid.  This
is the same arithmetic as a substep loop (tests compare with a literal RK4 loop
and show convergence under step halving and against the exact ZOH map
``expm``), only vectorised.  A load segment boundary that falls on a sample
instant is honoured exactly (each substep evaluates the segment of its own
start; its end node takes the left limit).

Lumped disturbance (4)/(5) in terms of the nominal model
---------------------------------------------------------
The controller's model is x2' = f + b u + d with f = -(B/J) w - theta_d''.  The
true plant gives, with u the *applied* (saturated) current::

    d = -(B/J_true - B/J) w + (K_t/J_true - K_t/J) u - T_L / J_true   [rad/s^2]

so d contains the load and the inertia/friction mismatch (interpretation 10).
Under zero-order hold ``u`` is piecewise constant, so d jumps at the samples
where the current steps; d-dot is reported as the sample-to-sample backward
difference (the mean of d' over the period, jumps included).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ppmc_verify.theory.gainset import GainSet, PmsmPlant
from ppmc_verify.errors import InputError

LoadFn = Callable[[np.ndarray, bool], np.ndarray]
"""T_L(t, left) [N m]; ``left=True`` asks for the left limit at segment boundaries."""


@dataclass(frozen=True, kw_only=True)
class PmsmPlantParameters:
    """True and nominal parameters of the PMSM (30) [SI units]."""

    J: float
    """Nominal inertia used by the controller [kg m^2]."""
    J_true: float
    """Inertia of the simulated plant, (1 + inertia_error) J [kg m^2]."""
    B: float
    """Viscous friction [N m s/rad] (the same in plant and model)."""
    K_t: float
    """Torque constant 1.5 n_p psi_f [N m/A]."""
    i_max: float
    """Saturation of the q-axis current reference [A]."""

    def __post_init__(self) -> None:
        for name in ("J", "J_true", "K_t", "i_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"plant parameter {name} = {v!r}: must be finite and > 0")
        if not (math.isfinite(self.B) and self.B >= 0):
            raise InputError(f"plant parameter B = {self.B!r}: must be finite and >= 0")

    @classmethod
    def from_gainset(cls, gs: GainSet) -> "PmsmPlantParameters":
        p = gs.plant
        if not isinstance(p, PmsmPlant):
            raise InputError(f"plant.model = {p.model!r}: the simulator needs the PMSM plant (model = 'pmsm')")
        return cls(J=p.J, J_true=(1.0 + p.inertia_error) * p.J, B=p.B, K_t=1.5 * p.n_p * p.psi_f, i_max=p.i_max)

    @property
    def b(self) -> float:
        """Nominal control gain b = K_t / J of (4) [rad/s^2 per A]."""
        return self.K_t / self.J

    @property
    def b_true(self) -> float:
        return self.K_t / self.J_true

    @property
    def friction(self) -> float:
        """Nominal B / J [1/s]."""
        return self.B / self.J

    @property
    def friction_true(self) -> float:
        return self.B / self.J_true

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B_i, B_T) of x' = A x + B_i i_q + B_T T_L, x = [theta, w]."""
        A = np.array([[0.0, 1.0], [0.0, -self.friction_true]])
        Bi = np.array([0.0, self.b_true])
        BT = np.array([0.0, -1.0 / self.J_true])
        return A, Bi, BT

    def saturate(self, i_cmd: float) -> float:
        return min(max(i_cmd, -self.i_max), self.i_max)

    def lumped_disturbance(self, w: np.ndarray | float, i_applied: np.ndarray | float, T_L: np.ndarray | float):
        """d of (4)/(5) seen by the nominal model, eq. in the module docstring [rad/s^2]."""
        return (
            -(self.friction_true - self.friction) * w
            + (self.b_true - self.b) * i_applied
            - np.asarray(T_L) / self.J_true
        )

    def disturbance_bound(
        self, *, T_max: float, dT_max: float, w_max: float, dw_max: float
    ) -> tuple[float, float]:
        """A-priori bounds (delta0, delta1 candidates) from the load profile and the mismatch.

        delta0 = max|T_L|/J_true + |K_t/J_true - K_t/J| i_max + |B/J_true - B/J| w_max
        delta1 = max|T_L'|/J_true + |B/J_true - B/J| max|w'|  (+ the current-rate term
        |K_t/J_true - K_t/J| |di_q/dt|, which has no a-priori bound under ZOH: the current
        steps at every sample; it is reported from the run instead).
        """
        dm = abs(self.b_true - self.b)
        df = abs(self.friction_true - self.friction)
        return T_max / self.J_true + dm * self.i_max + df * w_max, dT_max / self.J_true + df * dw_max


def rk4_substep_maps(A: np.ndarray, Bi: np.ndarray, BT: np.ndarray, h: float):
    """The RK4 step for x' = A x + Bi u + BT w(t) as linear maps.

    Returns ``(M, N, P, Q, R)`` with ``x+ = M x + N u + P w(t) + Q w(t+h/2) + R w(t+h)``
    -- obtained by running the RK4 formula on basis vectors, not by re-deriving it.
    """
    n = A.shape[0]

    def step(x, u, w0, wh, w1):
        k1 = A @ x + np.outer(Bi, u) + np.outer(BT, w0)
        k2 = A @ (x + 0.5 * h * k1) + np.outer(Bi, u) + np.outer(BT, wh)
        k3 = A @ (x + 0.5 * h * k2) + np.outer(Bi, u) + np.outer(BT, wh)
        k4 = A @ (x + h * k3) + np.outer(Bi, u) + np.outer(BT, w1)
        return x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)

    z = np.zeros(1)
    M = step(np.eye(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
    N = step(np.zeros((n, 1)), np.ones(1), z, z, z)[:, 0]
    P = step(np.zeros((n, 1)), z, np.ones(1), z, z)[:, 0]
    Q = step(np.zeros((n, 1)), z, z, np.ones(1), z)[:, 0]
    R = step(np.zeros((n, 1)), z, z, z, np.ones(1))[:, 0]
    return M, N, P, Q, R


@dataclass(frozen=True)
class SampledPlant:
    """x_{k+1} = Phi x_k + Gamma i_k + F_k: ``substeps`` RK4 steps per sample period.

    ``F`` (shape (n_samples, 2)) is the load's contribution, precomputed.
    ``method = "exact"`` uses the exact ZOH map expm for Phi, Gamma and RK4 (fine
    grid) for the load only -- a reference for tests.
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    F: np.ndarray
    h: float
    substeps: int


def sample_plant(params: PmsmPlantParameters, load: LoadFn, t_samples: np.ndarray, h: float, substeps: int,
                 *, method: str = "rk4") -> SampledPlant:
    """Precompute the sampled-data plant map over the sample instants ``t_samples`` [s]."""
    if substeps < 1:
        raise InputError(f"substeps = {substeps!r}: must be an integer >= 1")
    A, Bi, BT = params.matrices()
    hs = h / substeps
    M, N, P, Q, R = rk4_substep_maps(A, Bi, BT, hs)
    # composition over the substeps: x_S = M^S x + sum_j M^(S-1-j) (N u + load_j)
    powers = [np.eye(2)]
    for _ in range(substeps):
        powers.append(M @ powers[-1])
    Phi = powers[substeps]
    Gamma = sum(powers[substeps - 1 - j] @ N for j in range(substeps))
    n = len(t_samples)
    j = np.arange(substeps)
    t0 = t_samples[:, None] + j[None, :] * hs
    w0 = load(t0, False)
    wh = load(t0 + 0.5 * hs, False)
    w1 = load(t0 + hs, True)
    F = np.zeros((n, 2))
    for jj in range(substeps):
        Wj = powers[substeps - 1 - jj]
        F += np.outer(w0[:, jj], Wj @ P) + np.outer(wh[:, jj], Wj @ Q) + np.outer(w1[:, jj], Wj @ R)
    if method == "exact":
        aug = np.zeros((3, 3))
        aug[:2, :2] = A * h
        aug[:2, 2] = Bi * h
        E = scipy.linalg.expm(aug)
        Phi, Gamma = E[:2, :2], E[:2, 2]
    elif method != "rk4":
        raise InputError(f"integration method = {method!r}: must be 'rk4' or 'exact'")
    return SampledPlant(Phi=Phi, Gamma=np.asarray(Gamma), F=F, h=h, substeps=substeps)


@dataclass(frozen=True)
class PlantMap:
    """One DSP period of the plant with delay and current loop: ``x_{k+1} = Phi x_k + Gp i_{k-1} + Gc i_k + F_k``.

    x = [theta, w] (ideal current loop) or [theta, w, i_q] (first-order current loop);
    i_k = sat(i_q*_k) is the current reference computed at t_k and applied from
    t_k + tau h on, i_{k-1} the one before it (applied on [t_k, t_k + tau h)).  Dense
    output: ``theta`` at the relative instants ``nodes`` (in (0, h]) is
    ``dPhi[j] @ x_k + dGp[j] i_{k-1} + dGc[j] i_k + dF[k, j]`` (row 0 of the maps).
    """

    Phi: np.ndarray
    Gp: np.ndarray
    Gc: np.ndarray
    F: np.ndarray
    nodes: np.ndarray
    dPhi: np.ndarray
    dGp: np.ndarray
    dGc: np.ndarray
    dF: np.ndarray
    h: float
    tau: float
    segments: int


def plant_matrices(params: PmsmPlantParameters, current_tau: float | None):
    """(A, B_i, B_T) of the plant with the ideal (``current_tau=None``) or a first-order current loop.

    First-order loop: i_q' = (i_q* - i_q)/tau_i, the state gains i_q and the input is i_q*.
    """
    if current_tau is None:
        return params.matrices()
    bt, ft, iJ, a = params.b_true, params.friction_true, 1.0 / params.J_true, 1.0 / current_tau
    A = np.array([[0.0, 1.0, 0.0], [0.0, -ft, bt], [0.0, 0.0, -a]])
    return A, np.array([0.0, 0.0, a]), np.array([0.0, -iJ, 0.0])


def sample_plant_delayed(params: PmsmPlantParameters, load: LoadFn, t_samples: np.ndarray, h: float, substeps: int,
                         *, tau: float = 0.0, current_tau: float | None = None) -> PlantMap:
    """The plant over one DSP period with a computation delay of ``tau`` samples (0 <= tau <= 1).

    The period is covered by ``substeps`` equal RK4 steps (refined so that a step is at most
    current_tau/4 with a current loop: RK4 is then accurate on the fast current pole); the step
    that contains the switching instant tau h is split there, so the held input changes exactly
    at t_k + tau h (exact ZOH with delay, up to the RK4 error).  tau = 0 and tau = 1 need no split:
    the map is then the whole-sample one of :func:`sample_plant` (Gp = 0, resp. Gc = 0; tested).
    """
    if substeps < 1:
        raise InputError(f"substeps = {substeps!r}: must be an integer >= 1")
    if not (0.0 <= tau <= 1.0):
        raise InputError(f"delay_samples = {tau!r}: must be between 0 and 1 (a fraction of the sample period)")
    A, Bi, BT = plant_matrices(params, current_tau)
    nx = A.shape[0]
    refine = 1 if current_tau is None else max(1, math.ceil(4.0 * h / (substeps * current_tau)))
    S = substeps * refine
    hs = h / S
    # segments (start, length, uses previous input, record dense output at the end)
    edges = [j * hs for j in range(S + 1)]
    ts = tau * h
    if 0.0 < tau < 1.0 and not any(abs(e - ts) <= 1e-12 * h for e in edges):
        edges.append(ts)
        edges.sort()
    segs = []
    for a0, a1 in zip(edges[:-1], edges[1:]):
        jj = round(a1 / hs)
        segs.append((a0, a1 - a0, a1 <= ts + 1e-12 * h, abs(a1 - jj * hs) <= 1e-12 * h and jj % refine == 0))
    n = len(t_samples)
    Phi = np.eye(nx)
    Gp = np.zeros(nx)
    Gc = np.zeros(nx)
    F = np.zeros((n, nx))
    nodes, dPhi, dGp, dGc, dF = [], [], [], [], []
    cache: dict[float, tuple] = {}
    for a0, ln, prev, rec in segs:
        key = round(ln / h, 15)
        if key not in cache:
            cache[key] = rk4_substep_maps(A, Bi, BT, ln)
        M, N, P, Q, R = cache[key]
        t0 = t_samples + a0
        w0 = load(t0, False)
        wh = load(t0 + 0.5 * ln, False)
        w1 = load(t0 + ln, True)
        Phi = M @ Phi
        Gp = M @ Gp + (N if prev else 0.0)
        Gc = M @ Gc + (0.0 if prev else N)
        F = F @ M.T + np.outer(w0, P) + np.outer(wh, Q) + np.outer(w1, R)
        if rec:
            nodes.append(a0 + ln)
            dPhi.append(Phi[0].copy())
            dGp.append(Gp[0])
            dGc.append(Gc[0])
            dF.append(F[:, 0].copy())
    return PlantMap(Phi=Phi, Gp=Gp, Gc=Gc, F=F, nodes=np.array(nodes), dPhi=np.array(dPhi), dGp=np.array(dGp),
                    dGc=np.array(dGc), dF=np.array(dF).T.reshape(n, len(nodes)), h=h, tau=tau, segments=len(segs))


def rk4_reference_loop(params: PmsmPlantParameters, load: LoadFn, x0, i_of_k, t_samples, h, substeps):
    """A literal RK4 substep loop (slow; for tests): returns states at the samples, shape (n+1, 2)."""
    A, Bi, BT = params.matrices()
    hs = h / substeps
    x = np.array(x0, dtype=float)
    out = [x.copy()]

    def rhs(tt, xx, u, left=False):
        TL = float(np.asarray(load(np.array([tt]), left))[0])
        return A @ xx + Bi * u + BT * TL

    for k, tk in enumerate(t_samples):
        u = i_of_k(k, x)
        for j in range(substeps):
            ts = tk + j * hs
            k1 = rhs(ts, x, u)
            k2 = rhs(ts + hs / 2, x + hs / 2 * k1, u)
            k3 = rhs(ts + hs / 2, x + hs / 2 * k2, u)
            k4 = rhs(ts + hs, x + hs * k3, u, left=True)
            x = x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x.copy())
    return np.array(out)


__all__ = [
    "PmsmPlantParameters",
    "SampledPlant",
    "PlantMap",
    "plant_matrices",
    "sample_plant_delayed",
    "sample_plant",
    "rk4_substep_maps",
    "rk4_reference_loop",
]
