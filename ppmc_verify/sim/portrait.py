"""The numbers of the Fig. 6-like phase plane: trajectories of the derived closed loop and the certificate's V on a grid.

Constant performance functions (t -> infinity): ranges from the envelope and the switching surfaces,
trajectories of the derived closed loop (:func:`ppmc_verify.theory.closedloop.frozen_time_trajectories`),
the certificate's V of (36) on a grid (:func:`ppmc_verify.certificate.lyapunov.lyapunov_value`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.theory.model import Model


@dataclass(frozen=True, kw_only=True)
class PhasePortrait:
    """The numbers of the Fig. 6-like phase plane: ranges, trajectories of the derived loop, V on a grid."""

    x1_range: tuple[float, float]
    x2_range: tuple[float, float]
    trajectories: tuple[np.ndarray, ...] = ()
    trajectories_note: str = ""
    """Why there are no trajectories (empty when there are)."""
    level_grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    level_values: tuple[float, ...] = ()
    level_note: str = ""
    """Why there are no level sets of V (empty when there are)."""
    bound_level: float | None = None


def phase_portrait(model: Model, cl: Any, outcome: Any) -> PhasePortrait:
    """The numbers behind the Fig. 6-like phase plane (constant performance functions, t → ∞).

    ``cl``: the :class:`~ppmc_verify.theory.closedloop.ClosedLoop` or None; ``outcome``: the certify outcome
    (:class:`~ppmc_verify.pipeline.certify.CertifyOutcome`) or None.

    Ranges from the envelope and the switching surfaces; trajectories of the derived closed loop
    (:func:`ppmc_verify.theory.closedloop.frozen_time_trajectories`); the certificate's V of (36)
    on a grid (:func:`ppmc_verify.certificate.lyapunov.lyapunov_value`).
    """
    s1, s2 = float(model.sigma1.limit), float(model.sigma2.limit)
    p1, p2 = model.p1.p_inf, model.p2.p_inf
    E1 = np.asarray(model.E1, dtype=float)
    half = 3.0 * max(p1, p2)
    x2h = 2.5 * (abs(E1[0]) * half + max(abs(s1), abs(s2))) / abs(E1[1]) if abs(E1[1]) > 0 else model.l1 * max(p1, p2)
    traj: tuple[np.ndarray, ...] = ()
    tnote = ""
    if cl is None:
        tnote = "no trajectories: the closed-loop stage has no result"
    else:
        from ppmc_verify.theory.closedloop import frozen_time_trajectories

        starts = np.array([[sx * half * 0.95, sy * x2h * 0.9] for sx in (-1, -0.5, 0.5, 1) for sy in (-1, 1)]
                          + [[-0.95 * half, 0.0], [0.95 * half, 0.0]])
        # Slowest closed-loop time constant of A and G sets the horizon; the step resolves the fastest.
        eig = np.concatenate([np.linalg.eigvals(cl.A), np.linalg.eigvals(cl.G)])
        re = np.abs(eig.real[eig.real < 0])
        t_end = min(6.0 / re.min(), 2.0) if re.size else 0.5
        dt = min(0.4 / re.max(), t_end / 200) if re.size else t_end / 2000  # RK4 is stable to 2.8/lambda
        try:
            traj = frozen_time_trajectories(cl, starts, t_end, dt)
        except Exception as exc:
            tnote = f"trajectories could not be computed: {type(exc).__name__}: {exc}"
    grid = None
    values: tuple[float, ...] = ()
    lnote = ""
    bound = None
    if outcome is None or outcome.certificate is None:
        lnote = "no certificate is available" if outcome is None else f"no certificate ({outcome.message})"
    else:
        from ppmc_verify.certificate.lyapunov import lyapunov_value

        cert = outcome.certificate
        GX, GY = np.meshgrid(np.linspace(-half, half, 161), np.linspace(-x2h, x2h, 161))
        try:
            val, _ = lyapunov_value(cert, np.column_stack([GX.ravel(), GY.ravel()]), s1, s2)
            GV = np.asarray(val, dtype=float).reshape(GX.shape)
            finite = GV[np.isfinite(GV)]
            if finite.size:
                qs = np.quantile(finite, [0.02, 0.08, 0.2, 0.4, 0.7])
                values = tuple(sorted(set(float(q) for q in qs if q > 0)))
                grid = (GX, GY, GV)
        except Exception as exc:
            lnote = f"level sets of V could not be evaluated: {type(exc).__name__}: {exc}"
        ub = cert.data.get("ultimate_bound") or {}
        bound = float(ub["level"]) if isinstance(ub, dict) and "level" in ub and grid is not None else None
    return PhasePortrait(x1_range=(-half, half), x2_range=(-x2h, x2h), trajectories=traj, trajectories_note=tnote,
                         level_grid=grid, level_values=values, level_note=lnote, bound_level=bound)


__all__ = ["PhasePortrait", "phase_portrait"]
