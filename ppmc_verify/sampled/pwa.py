"""The sampled-data PPMC loop as a discrete-time piecewise-affine map (issue 12).

One DSP period of :func:`ppmc_verify.sim.simulate.simulate` (measure, observer update,
the KKT law (24) of the QP (21), saturation, zero-order hold, the plant (30) with the
*true* inertia and friction) is, on each cell ``c`` of the state space, an affine map::

    z_{k+1} = Phi_c z_k + gamma_c,      zbar = [z; 1],  zbar_{k+1} = Phibar_c zbar_k

Cells: ``{Omega0, Omega1, Omega2} x {unsat, sat+, sat-}``.  The law region is the KKT
rule of :meth:`ppmc_verify.theory.closedloop.ClosedLoop.law` (Omega1 = {s1 <= 0},
Omega2 = {s1 >= 0, s2 <= 0}, Omega0 = {s1 >= 0, s2 >= 0}; with sigma1 + sigma2 > 0 these
cover the space); the saturation index says which branch of sat(.) the QP output of this
sample takes (with a computation delay the previous one is already stored saturated).  Cells are closed; on a common face both maps agree (the law and
sat are continuous), so the map is well defined.

State (the simulator's memory at the start of a period, *after* its observer update is
due -- i.e. what the DSP holds when sample k arrives)::

    z = [x1, x2, (w_meas), d_hat, (u_prev), (u_prev_sat)]

* x1 = theta - theta_d [rad], x2 = omega - theta_d' [rad/s] of the true plant;
* ``w_meas`` (backward-difference velocity only): the velocity error measured at this sample,
  (x1_k - x1_{k-1})/h, computed in the previous period; the observer differences it;
* d_hat: the observer's estimate at this sample (8) (exact-hold discretisation of the
  simulator, :class:`ppmc_verify.sim.controllers.DiscreteObserver`);
* ``u_prev_sat`` (computation delay tau > 0, a fraction of the period): sat of the previous command,
  which the plant sees over [t_k, t_k + tau h) (exact ZOH with the switch at tau h);
* ``u_prev`` (tau > 0, observer fed the commanded current, no bound in the QP): the previous
  command itself (the observer sees tau u_prev + (1 - tau) u_k).

Observer: the simulator's recursion d_hat_k = phi d_hat_{k-1} + (1 - phi)[(w_k - w_{k-1})/h -
(w f_k + (1 - w) f_{k-1}) - b u_obs] with (phi, w) of ``implementation.observer_discretisation``
(:func:`ppmc_verify.sim.controllers.observer_coefficients`: euler, exact-hold, tustin).

The observer update of sample k needs the measurement of sample k, so the map advances
the plant and then updates the observer with the new measurement: ``d_hat`` in z_{k+1}
is the estimate the controller uses at k+1.  With z_0 = [x1(0), x2(0), (x2(0)), d_hat(0), (0)]
the sequence equals the simulator's from its first sample (tests compare step by step).

Coefficients of the law are *evaluated* from the derivation's generated functions
(``Derivation.numeric("u0" | "u1" | "u2" | "s1" | "s2")``), not retyped; each is checked
to be affine on the arguments it is evaluated at.

Treatment of the time-varying parts (stated in every export)
-------------------------------------------------------------
The map is the loop **on the asymptotic envelope**: p_i = p_i,inf, p_i' = p_i'' = 0 and
eps = delta1/L (so sigma_i = l1 l2 p_i,inf - delta1/L are constants), **reference at rest**
(theta_d constant, so theta_d' = theta_d'' = 0) and **no load** (T_L = 0).  This is one
admissible operating condition of the paper's problem (a constant reference and zero load
satisfy Assumption 1), so a periodic orbit of this map is a genuine counterexample for the
sampled loop; a certificate of this map says nothing about the transient phase
(p_i decaying) or a moving reference, which enter the real loop as exogenous inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import GainSet, PmsmPlant
from ppmc_verify.theory.implementation import SampledOptions, options_for

REGIONS = ("Omega0", "Omega1", "Omega2")
SATURATIONS = ("unsat", "sat+", "sat-")


TREATMENT = (
    "asymptotic envelope: p_i = p_i_inf, p_i' = p_i'' = 0, eps = delta1/L (sigma_i constant); reference at rest "
    "(theta_d constant); no load (T_L = 0). One admissible operating condition of Assumption 1: an orbit of this "
    "map is a counterexample for the sampled loop; a certificate covers this condition only (the decaying p_i, a "
    "moving reference and the load enter the real loop as exogenous inputs)."
)



@dataclass(frozen=True, kw_only=True)
class LoopParameters:
    """The numbers the map is built from (SI units); all read from the gain set."""

    b: float  # nominal K_t / J  [rad/s^2/A]
    beta: float  # nominal B / J [1/s]
    b_true: float
    beta_true: float
    i_max: float
    k1: float
    k2: float
    l1: float
    l2: float
    L: float
    p1_inf: float
    p2_inf: float
    eps_inf: float

    @property
    def sigma1(self) -> float:
        return self.l1 * self.l2 * self.p1_inf - self.eps_inf

    @property
    def sigma2(self) -> float:
        return self.l1 * self.l2 * self.p2_inf - self.eps_inf


def loop_parameters(gs: GainSet, opts: SampledOptions) -> LoopParameters:
    p = gs.plant
    if not isinstance(p, PmsmPlant):
        raise InputError(f"plant.model = {p.model!r}: the sampled-data map models the PMSM (30) (model = 'pmsm')")
    c = gs.controller
    Kt = 1.5 * p.n_p * p.psi_f
    J_true = (1.0 + p.inertia_error) * p.J if opts.inertia_mismatch else p.J
    return LoopParameters(b=Kt / p.J, beta=p.B / p.J, b_true=Kt / J_true, beta_true=p.B / J_true, i_max=p.i_max,
                          k1=c.k1, k2=c.k2, l1=c.l1, l2=c.l2, L=c.L, p1_inf=gs.performance.p1.p_inf,
                          p2_inf=gs.performance.p2.p_inf, eps_inf=gs.disturbance.delta1 / c.L)


def state_names(opts: SampledOptions) -> tuple[str, ...]:
    names = ["x1", "x2"]
    if opts.velocity == "backward-difference":
        names.append("w_meas")
    names.append("d_hat")
    if opts.delay_samples > 0:
        if opts.observer_current == "commanded" and not opts.current_bound_in_qp:
            names.append("u_prev")
        names.append("u_prev_sat")
    return tuple(names)


def law_coefficients(lp: LoopParameters) -> dict[str, np.ndarray]:
    """Affine coefficients [c_x1, c_x2, c_f, c_dhat, c_0] of u0, u1, u2, s1, s2 on the asymptotic envelope.

    Evaluated from the derivation's generated functions at (x1, x2, f, d_hat) = 0 and the unit
    vectors, with p_i = p_i_inf, p_i' = p_i'' = 0, eps = eps_inf; affinity is checked at a second point.
    """
    from ppmc_verify.theory.derivation import derive

    D = derive()
    tail = (lp.p1_inf, 0.0, 0.0, lp.p2_inf, 0.0, 0.0, lp.eps_inf, lp.k1, lp.k2, lp.l1, lp.l2, lp.b)
    out = {}
    for name in ("u0", "u1", "u2", "s1", "s2"):
        fn = D.numeric(name)

        def ev(x: np.ndarray) -> float:
            return float(fn(*x, *tail))

        c0 = ev(np.zeros(4))
        coef = np.array([ev(np.eye(4)[i]) - c0 for i in range(4)] + [c0])
        probe = np.array([0.37, -1.9, 2.3, 0.71])
        pred = coef[:4] @ probe + c0
        if not abs(ev(probe) - pred) <= 1e-9 * (1.0 + abs(pred) + float(np.abs(coef).sum())):
            raise RuntimeError(f"derived {name} is not affine in (x1, x2, f, d_hat) on the asymptotic envelope")
        out[name] = coef
    return out


@dataclass(frozen=True, kw_only=True)
class Cell:
    """One cell: region x saturation, its rows (``E zbar >= 0``) and its affine map."""

    index: int
    region: str
    saturation: str
    E: np.ndarray  # (r, n+1)
    Phibar: np.ndarray  # (n+1, n+1), last row [0 ... 0 1]

    @property
    def name(self) -> str:
        return f"{self.region}/{self.saturation}"

    @property
    def Phi(self) -> np.ndarray:
        return self.Phibar[:-1, :-1]

    @property
    def gamma(self) -> np.ndarray:
        return self.Phibar[:-1, -1]

    @property
    def contains_origin(self) -> bool:
        return bool(np.all(self.E[:, -1] > 0)) if self.E.size else True


@dataclass(frozen=True, kw_only=True)
class SampledPWA:
    """The sampled-data loop as a discrete-time PWA map (module docstring)."""

    gainset_name: str
    options: SampledOptions
    params: LoopParameters
    states: tuple[str, ...]
    cells: tuple[Cell, ...]
    forms: dict[str, np.ndarray] = field(repr=False)  # per-cell-free affine forms: s1, s2, sat expression
    sat_forms: dict[str, np.ndarray] = field(repr=False)  # region -> affine form of the saturated quantity

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def h(self) -> float:
        return self.options.h

    def cell_of(self, z: np.ndarray) -> int:
        """The cell the simulator's rules put z in (strict comparisons as in simulate/law)."""
        return self.cell_of_bar(np.append(np.asarray(z, dtype=float), 1.0))

    def cell_of_bar(self, zb: np.ndarray) -> int:
        """:meth:`cell_of` of ``zbar = [z; 1]`` (a caller stepping one state reuses its buffer)."""
        s1 = float(self.forms["s1"] @ zb)
        s2 = float(self.forms["s2"] @ zb)
        region = "Omega1" if s1 < 0 else ("Omega2" if s2 < 0 else "Omega0")
        e = float(self.sat_forms[region] @ zb)
        im = self.params.i_max
        sat = "sat+" if e > im else ("sat-" if e < -im else "unsat")
        return REGIONS.index(region) * 3 + SATURATIONS.index(sat)

    def step(self, z: np.ndarray) -> tuple[np.ndarray, int]:
        c = self.cells[self.cell_of(z)]
        return c.Phi @ z + c.gamma, c.index

    def iterate(self, z0: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """States z_0..z_n (shape (n+1, dim)) and the cell of each z_0..z_{n-1}; stops early on non-finite states."""
        Z = np.full((n + 1, self.n), np.nan)
        C = np.full(n, -1, dtype=int)
        z = np.asarray(z0, dtype=float)
        Z[0] = z
        for k in range(n):
            if not np.all(np.isfinite(z)) or np.max(np.abs(z)) > 1e12:
                break
            z, C[k] = self.step(z)
            Z[k + 1] = z
        return Z, C

    def cells_of(self, Z: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`cell_of` for states Z of shape (N, n)."""
        Zb = np.hstack([Z, np.ones((Z.shape[0], 1))])
        s1, s2 = Zb @ self.forms["s1"], Zb @ self.forms["s2"]
        reg = np.where(s1 < 0, 1, np.where(s2 < 0, 2, 0))
        E = np.stack([Zb @ self.sat_forms[r] for r in REGIONS], axis=1)
        e = np.take_along_axis(E, reg[:, None], axis=1)[:, 0]
        im = self.params.i_max
        sat = np.where(e > im, 1, np.where(e < -im, 2, 0))
        return reg * 3 + sat

    def iterate_batch(self, Z0: np.ndarray, n: int, *, keep: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Iterate N states at once: returns the last ``keep`` (default all) states (N, keep+1, dim)
        and their cells (N, keep); a non-finite or huge state (> 1e12) is frozen as NaN.

        The same arithmetic as :meth:`cells_of` and one map step per state, with the per-step overhead
        (copies, stacking) taken out of the loop: the ``[z; 1]`` buffer is reused, the regions' saturated
        quantities are selected instead of gathered, and frozen states are zeroed only on the steps that have any."""
        keep = n if keep is None else min(keep, n)
        Phib = np.stack([c.Phibar for c in self.cells])
        Z = np.array(Z0, dtype=float, copy=True)
        N = Z.shape[0]
        outZ = np.full((N, keep + 1, self.n), np.nan)
        outC = np.full((N, keep), -1, dtype=int)
        if keep == n:
            outZ[:, 0] = Z
        Zb = np.ones((N, self.n + 1))
        f1, f2 = self.forms["s1"], self.forms["s2"]
        sat = [self.sat_forms[r] for r in REGIONS]
        im = self.params.i_max
        for k in range(n):
            bad = ~(np.max(np.abs(Z), axis=1) <= 1e12)  # NaN, +-inf or huge (max propagates NaN)
            anybad = bool(bad.any())
            if anybad:
                Z[bad] = np.nan
            Zb[:, :-1] = Z
            if anybad:
                Zb[bad, :-1] = 0.0  # as cells_of(nan_to_num(Z)): a frozen state's cell is never used
            s1, s2 = Zb @ f1, Zb @ f2
            reg = np.where(s1 < 0, 1, np.where(s2 < 0, 2, 0))
            e = np.where(reg == 0, Zb @ sat[0], np.where(reg == 1, Zb @ sat[1], Zb @ sat[2]))
            C = reg * 3 + np.where(e > im, 1, np.where(e < -im, 2, 0))
            M = Phib[C]
            Zn = np.einsum("nij,nj->ni", M[:, :-1, :-1], Z) + M[:, :-1, -1]
            if anybad:
                Zn[bad] = np.nan
            j = k - (n - keep)
            if j >= 0:
                outC[:, j] = np.where(bad, -1, C) if anybad else C
                outZ[:, j + 1] = Zn
            elif j == -1:
                outZ[:, 0] = Zn
            Z = Zn
        return outZ, outC

    def initial_state(self, x1: float, x2: float, d_hat: float = 0.0) -> np.ndarray:
        """z_0 as the simulator starts: measured velocity = true velocity, u_prev = 0."""
        vals = {"x1": x1, "x2": x2, "w_meas": x2, "d_hat": d_hat, "u_prev": 0.0, "u_prev_sat": 0.0}
        return np.array([vals[s] for s in self.states])

    def current(self, z: np.ndarray) -> float:
        """The current applied over the period that starts at z [A]."""
        zb = np.append(np.asarray(z, dtype=float), 1.0)
        c = self.cells[self.cell_of(z)]
        return float(self._applied_forms[c.index] @ zb)  # type: ignore[attr-defined]

    def to_pwa_dict(self) -> dict[str, Any]:
        """The map in the PWA JSON format (docs/pwa-format.md) with ``"time": "discrete"``.

        Mode j: ``zbar+ = A_j zbar`` on ``E_j zbar >= 0`` with zbar = [z; 1] (J&R's constant
        coordinate); F = I (no continuity is needed in discrete time).
        """
        m = self.n + 1
        eye = np.eye(m).tolist()
        return {
            "format": "ppmc-verify/pwa",
            "version": 1,
            "name": f"sampled-ppmc-{self.gainset_name}",
            "n": m,
            "time": "discrete",
            "sample_time": self.h,
            "constant_coordinate": self.n,
            "description": (f"sampled-data PPMC loop of gain set {self.gainset_name!r} ({self.options.label()}); "
                            f"zbar = [{', '.join(self.states)}, 1]; " + TREATMENT),
            "modes": [{"name": c.name, "A": c.Phibar.tolist(), "F": eye, "E": c.E.tolist(), "S": None,
                       "contains_origin": c.contains_origin} for c in self.cells],
            "boundaries": [],
        }


def build_sampled_pwa(gs: GainSet, opts: SampledOptions | None = None, *, plant: str = "zoh",
                      substeps: int = 10) -> SampledPWA:
    """The discrete-time PWA map of the sampled loop of ``gs`` (module docstring).

    Parameters
    ----------
    gs : the gain set (nominal plant, gains, p_i_inf, delta1, L, i_max).
    opts : implementation options (default: the gain set's, :func:`options_for`).
    plant : ``"zoh"`` (default): the exact ZOH of (30) in closed form; ``"rk4"``: the simulator's
        composition of ``substeps`` RK4 steps (the same arithmetic as ``simulate``, for step-by-step
        comparison; it differs from the exact ZOH by the RK4 truncation error, ~1e-12 relative).
    """
    from ppmc_verify.sampled.modes import zoh_plant

    opts = opts or options_for(gs)
    lp = loop_parameters(gs, opts)
    if not lp.sigma1 + lp.sigma2 > 0:
        raise InputError(f"sigma1 + sigma2 = {lp.sigma1 + lp.sigma2:g} on the asymptotic envelope: the QP (21) is "
                         "infeasible there; the sampled map is defined for sigma1 + sigma2 > 0")
    names = state_names(opts)
    n = len(names)
    h = opts.h
    idx = {s: i for i, s in enumerate(names)}

    def coord(name: str) -> np.ndarray:
        v = np.zeros(n + 1)
        v[idx[name]] = 1.0
        return v

    one = np.zeros(n + 1)
    one[-1] = 1.0
    x1, x2, dh = coord("x1"), coord("x2"), coord("d_hat")
    # backward difference: the velocity measured at sample k, (x1_k - x1_{k-1})/h, is computed at the
    # end of period k-1 (when x1_{k-1} is still at hand) and carried as the coordinate w_meas
    wm = x2 if opts.velocity == "exact" else coord("w_meas")
    f = -lp.beta * wm
    K = law_coefficients(lp)

    def law(name: str) -> np.ndarray:
        c = K[name]
        return c[0] * x1 + c[1] * wm + c[2] * f + c[3] * dh + c[4] * one

    s1, s2 = law("s1"), law("s2")
    u_qp = {"Omega0": law("u0"), "Omega1": law("u1"), "Omega2": law("u2")}
    region_rows = {"Omega0": [s1, s2], "Omega1": [-s1], "Omega2": [s1, -s2]}
    tau = float(opts.delay_samples)
    if plant == "zoh":
        # exact ZOH with the held input switching at tau h: x+ = Phi(h) x + Gp u_prev_sat + Gc u_sat,
        # Gp = Phi((1 - tau) h) Gamma(tau h), Gc = Gamma((1 - tau) h)
        Phi_p, _ = zoh_plant(lp.beta_true, lp.b_true, h)
        Phi_late, Gam_late = zoh_plant(lp.beta_true, lp.b_true, (1.0 - tau) * h)
        _, Gam_early = zoh_plant(lp.beta_true, lp.b_true, tau * h)
        Gp, Gc = Phi_late @ Gam_early, Gam_late
    elif plant == "rk4":
        from ppmc_verify.sim.plant import PmsmPlantParameters, sample_plant_delayed

        pp = PmsmPlantParameters.from_gainset(gs if opts.inertia_mismatch else
                                              gs.with_updates(**{"plant.inertia_error": 0.0}))
        pm = sample_plant_delayed(pp, lambda t, left=False: np.zeros(np.shape(t)), np.zeros(1), h, substeps, tau=tau)
        Phi_p, Gp, Gc = pm.Phi[:2, :2], pm.Gp[:2], pm.Gc[:2]
    else:
        raise InputError(f"plant = {plant!r}: must be 'zoh' or 'rk4'")
    from ppmc_verify.sim.controllers import observer_coefficients

    phi, wgt = observer_coefficients(opts.observer_discretisation, lp.L, h)
    im = lp.i_max
    delayed = tau > 0.0
    zero = 0.0 * one
    prev_sat = coord("u_prev_sat") if delayed else zero
    cells: list[Cell] = []
    sat_forms: dict[str, np.ndarray] = {}
    applied_forms: list[np.ndarray] = []
    for r in REGIONS:
        uq = u_qp[r]
        sat_forms[r] = uq  # the cell's saturation index is that of the QP output at this sample
        for s in SATURATIONS:
            u_sat = uq if s == "unsat" else (im if s == "sat+" else -im) * one
            rows = list(region_rows[r])
            if s == "unsat":
                rows += [im * one - uq, uq + im * one]
            elif s == "sat+":
                rows += [uq - im * one]
            else:
                rows += [-im * one - uq]
            cmd = u_sat if opts.current_bound_in_qp else uq  # the law with the bound returns sat(u_qp)
            if opts.observer_current == "saturated":
                u_obs = tau * prev_sat + (1.0 - tau) * u_sat
            else:
                prev_cmd = (coord("u_prev") if "u_prev" in idx else prev_sat) if delayed else zero
                u_obs = tau * prev_cmd + (1.0 - tau) * cmd
            x1n = Phi_p[0, 0] * x1 + Phi_p[0, 1] * x2 + Gp[0] * prev_sat + Gc[0] * u_sat
            x2n = Phi_p[1, 0] * x1 + Phi_p[1, 1] * x2 + Gp[1] * prev_sat + Gc[1] * u_sat
            wmn = x2n if opts.velocity == "exact" else (x1n - x1) / h
            fn = -lp.beta * wmn
            dhn = phi * dh + (1.0 - phi) * ((wmn - wm) / h - (wgt * fn + (1.0 - wgt) * f) - lp.b * u_obs)
            nxt = {"x1": x1n, "x2": x2n, "w_meas": wmn, "d_hat": dhn, "u_prev": cmd, "u_prev_sat": u_sat}
            Phibar = np.vstack([nxt[sname] for sname in names] + [one])
            cells.append(Cell(index=len(cells), region=r, saturation=s, E=np.array(rows), Phibar=Phibar))
            applied_forms.append(prev_sat if delayed else u_sat)  # the current at t_k (right limit)
    out = SampledPWA(gainset_name=gs.name, options=opts, params=lp, states=names, cells=tuple(cells),
                     forms={"s1": s1, "s2": s2}, sat_forms=sat_forms)
    object.__setattr__(out, "_applied_forms", applied_forms)
    return out


def _series(x: float, j: int, terms: int = 40) -> float:
    """E_j(x) = sum_k (-x)^k / (k + j)!  (E_0 = e^-x, E_1 = (1 - e^-x)/x, ...) without cancellation."""
    if x > 5.0:
        # closed form, E_j(x) = (-1)^j (e^-x - sum_{k<j} (-x)^k/k!) / x^j
        return (-1) ** j * (math.exp(-x) - sum((-x) ** k / math.factorial(k) for k in range(j))) / x ** j
    return sum((-x) ** k / math.factorial(k + j) for k in range(terms))


def load_columns(pwa: SampledPWA) -> np.ndarray:
    """The load input columns D (n x 2) of one period: z+ = Phi_c z + gamma_c + D [a_k, s_k].

    The load enters the plant (30) as x2' = ... + a(t), a = -T_L / J_true [rad/s^2] (the load part of the
    lumped disturbance d of (4)), here piecewise linear: a(t) = a_k + s_k (t - t_k) on a period.  The exact
    ZOH of x1' = x2, x2' = -beta x2 + a(t) gives x+ = Phi x + [h^2 E_2, h E_1] a_k + [h^3 E_3, h^2 E_2] s_k
    with E_j(x) = sum_k (-x)^k/(k+j)! at x = beta_true h.  The law of sample k does not see a_k, so D is the
    same in every cell; the observer (8) sees the load through the next measurement (w and f of z+).
    """
    lp, o = pwa.params, pwa.options
    h = o.h
    x = lp.beta_true * h
    e1, e2, e3 = _series(x, 1), _series(x, 2), _series(x, 3)
    dx1 = np.array([h * h * e2, h ** 3 * e3])
    dx2 = np.array([h * e1, h * h * e2])
    dw = dx2 if o.velocity == "exact" else dx1 / h
    df = -lp.beta * dw
    from ppmc_verify.sim.controllers import observer_coefficients

    phi, wgt = observer_coefficients(o.observer_discretisation, lp.L, h)
    ddh = (1.0 - phi) * (dw / h - wgt * df)
    cols = {"x1": dx1, "x2": dx2, "w_meas": dw, "d_hat": ddh}
    return np.array([cols.get(sname, np.zeros(2)) for sname in pwa.states])


__all__ = ["SampledPWA", "load_columns", "Cell", "LoopParameters", "build_sampled_pwa", "loop_parameters",
           "law_coefficients", "state_names", "REGIONS", "SATURATIONS", "TREATMENT"]
