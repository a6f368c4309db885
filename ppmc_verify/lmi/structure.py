"""The structure of the LMIs (29) shared by the synthesis and its infeasibility evidence (untrusted).

The free-variable layout y (T's upper triangle, then U_j, W_j), the LMI blocks as functions of
it (float for the solver, exact for the evidence), the solver settings and the result type of
:func:`~ppmc_verify.lmi.synthesis.synthesize` -- the pieces :mod:`ppmc_verify.lmi.synthesis`
and :mod:`ppmc_verify.lmi.diagnose` both need, so neither imports the other's internals.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.lmi import exact as rx
from ppmc_verify.lmi.scaling import Scaling
from ppmc_verify.status import Status
from ppmc_verify.theory.pwa import PWASystem

__all__ = ["CLARABEL_OPTIONS", "Layout", "SynthesisResult", "basis_float", "blocks_float", "exact_blocks"]

# Clarabel with default tolerances; static regularisation 1e-7 instead of 1e-8 because on these
# small, badly scaled SDPs the default stalls at "AlmostSolved" on a few percent of gain sets
# (measured: 4/43 -> 0/43).  The exact check, not the solver, decides what is certified.
CLARABEL_OPTIONS: dict[str, Any] = {"static_regularization_constant": 1e-7}  # phase-1 margins below this (scaled problem, |y| <= 1) are "no margin"


# ---------------------------------------------------------------- the LMI structure
@dataclass(frozen=True)
class Layout:
    """The free-variable vector y: T's upper triangle, then (U_j, W_j) of each mode with a region."""

    names: tuple[str, ...]
    sizes: tuple[int, ...]
    offsets: tuple[int, ...]
    ny: int

    @staticmethod
    def of(pwa: PWASystem) -> "Layout":
        names, sizes = ["T"], [pwa.t_size]
        for j, m in enumerate(pwa.modes):
            if m.E.shape[0]:
                names += [f"U{j}", f"W{j}"]
                sizes += [m.E.shape[0]] * 2
        offs, o = [], 0
        for s in sizes:
            offs.append(o)
            o += s * (s + 1) // 2
        return Layout(tuple(names), tuple(sizes), tuple(offs), o)

    def unit(self, i: int) -> tuple[str, int, int, int]:
        for name, s, o in zip(self.names, self.sizes, self.offsets):
            if o <= i < o + s * (s + 1) // 2:
                k = i - o
                for a in range(s):
                    for b in range(a, s):
                        if k == 0:
                            return name, s, a, b
                        k -= 1
        raise IndexError(i)

    def matrices(self, y: Any, zero: Any = 0.0) -> dict[str, list[list[Any]]]:
        out = {}
        for name, s, o in zip(self.names, self.sizes, self.offsets):
            M = [[zero] * s for _ in range(s)]
            k = o
            for a in range(s):
                for b in range(a, s):
                    M[a][b] = M[b][a] = y[k]
                    k += 1
            out[name] = M
        return out

    def vector(self, mats: dict[str, Any]) -> list[Any]:
        y = []
        for name, s in zip(self.names, self.sizes):
            M = mats[name]
            y += [M[a][b] for a in range(s) for b in range(a, s)]
        return y


def blocks_float(modes: list[dict[str, np.ndarray]], V: dict[str, np.ndarray], multipliers: str,
                  names: list[str]) -> dict[str, np.ndarray]:
    out = {}
    T = V["T"]
    for j, (m, nm) in enumerate(zip(modes, names)):
        S, A, F, E = m["S"], m["A"], m["F"], m["E"]
        P = F.T @ T @ F
        pos, dec = P, A.T @ P + P @ A
        if E.size:
            pos = pos - E.T @ V[f"W{j}"] @ E
            dec = dec + E.T @ V[f"U{j}"] @ E
        out[f"positivity[{nm}]"] = S.T @ pos @ S
        out[f"decrease[{nm}]"] = -(S.T @ dec @ S)
    if multipliers == "pd":
        for j, m in enumerate(modes):
            if m["E"].size:
                out[f"pd[U{j}]"] = V[f"U{j}"]
                out[f"pd[W{j}]"] = V[f"W{j}"]
    return out


def basis_float(layout: Layout, modes: list[dict[str, np.ndarray]], multipliers: str,
                 names: list[str]) -> dict[str, np.ndarray]:
    """Coefficient matrices: block k = sum_i y_i L_k,i, returned as (d_k^2, ny) arrays (column-major vec)."""
    cols: dict[str, list[np.ndarray]] = {}
    for i in range(layout.ny):
        e = np.zeros(layout.ny)
        e[i] = 1.0
        V = {k: np.array(v, dtype=float) for k, v in layout.matrices(e).items()}
        for k, B in blocks_float(modes, V, multipliers, names).items():
            cols.setdefault(k, []).append(B.reshape(-1, order="F"))
    return {k: np.stack(v, axis=1) for k, v in cols.items()}


def exact_blocks(system: rx.ExactSystem, V: dict[str, rx.Matrix], multipliers: str) -> dict[str, rx.Matrix]:
    U = {j: V[f"U{j}"] for j, m in enumerate(system.modes) if m.E}
    W = {j: V[f"W{j}"] for j, m in enumerate(system.modes) if m.E}
    out = rx.lmi_matrices(system, V["T"], U, W)
    if multipliers == "pd":
        for j in U:
            out[f"pd[U{j}]"] = U[j]
            out[f"pd[W{j}]"] = W[j]
    return out


# ---------------------------------------------------------------- results
@dataclass(frozen=True, kw_only=True)
class SynthesisResult:
    """Outcome of an LMI synthesis (the shape of scipy's OptimizeResult).

    Attributes
    ----------
    status : HOLDS = certificate found and passed the exact check; FAILS = infeasible with
        evidence (``structural_direction`` or ``infeasibility``); NOT_ESTABLISHED otherwise.
    variant, multipliers, message : what was solved and the one-line verdict.
    margin : the normalised margin: the phase-1 max margin t* of the scaled problem with all
        variables bounded by max_i |y_i| <= 1 (dimensionless; <= 0 when infeasible).
    margins : stated margin of every LMI (exact rationals, original coordinates).
    variables : T, U_j, W_j (numpy, original coordinates); ``exact_variables`` the same as Fractions.
    solver : name, version, status, time [s], max margin of the scaled problem.
    scaling : the :class:`Scaling` used.
    structural_direction : for a structural infeasibility: the LMI, the exact vector v, the explanation.
    infeasibility : otherwise, the Farkas certificate of the solver and its residuals.
    check : the exact check (:class:`ppmc_verify.checker.core.CheckResult`) of the certificate.
    """

    status: Status
    variant: str
    multipliers: str
    message: str
    margin: float | None = None
    margins: dict[str, Fraction] = field(default_factory=dict)
    variables: dict[str, np.ndarray] = field(default_factory=dict)
    exact_variables: dict[str, rx.Matrix] = field(default_factory=dict, repr=False)
    solver: dict[str, Any] = field(default_factory=dict)
    scaling: Scaling | None = None
    structural_direction: dict[str, Any] | None = None
    infeasibility: dict[str, Any] | None = None
    check: Any = field(default=None, repr=False)  # the checker's CheckResult of the rounded certificate
    system: PWASystem | None = field(default=None, repr=False, compare=False)
    common: bool = False

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS
