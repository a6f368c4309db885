"""python-control interop: a gain set from a ``control.StateSpace`` (or ``control.TransferFunction``) plant.

The closed loop the other way round is on the result objects:
:meth:`ppmc_verify.theory.closedloop.ClosedLoop.mode_statespace` (each mode of (27),
continuous time) and :func:`ppmc_verify.sampled.modes.sampled_loop_statespace` (the
sampled-data loops of the sampled analysis, discrete time with ``dt = T_s``).

A plant is meaningful for the PPMC when it is the double-integrator-like form of (4)
and (30): a SISO, continuous-time, second-order system whose output is the position
xi1, whose input acts on the acceleration only (relative degree 2) and which is
observable from that output.  Whatever its realisation, its coordinates are then
changed to (xi1, xi2) = (y, y'), where it reads xi2' = g1 xi1 + g2 xi2 + b u: the
generic plant of the gain-set format with the linear ``g = g1*xi1 + g2*xi2``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import GainSet, default_gainset, gainset_from_dict

__all__ = ["gainset_from_statespace", "plant_from_statespace"]


def plant_from_statespace(sys: Any, *, rtol: float = 1e-9) -> tuple[float, float, float]:
    """``(g1, g2, b)`` of xi2' = g1 xi1 + g2 xi2 + b u for a python-control plant (module docstring).

    ``sys`` is a ``control.StateSpace`` or a ``control.TransferFunction`` (converted with
    ``control.ss``: any realisation gives the same (g1, g2, b)).  With O = [C; C A]
    (observability matrix): y' = C A x needs C B = 0, and then y'' = C A^2 O^-1 [y, y'] + C A B u,
    so [g1, g2] = C A^2 O^-1 and b = C A B.
    """
    sys = _as_statespace(sys)
    try:
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D))
    except AttributeError:
        raise InputError(f"plant = {type(sys).__name__}: must be a control.StateSpace (use control.ss(...))") from None
    dt = getattr(sys, "dt", 0)
    if dt not in (0, None):
        raise InputError(f"plant.dt = {dt!r}: must be 0 (a continuous-time plant; the PPMC theory is continuous-time)")
    if A.shape != (2, 2) or B.shape != (2, 1) or C.shape != (1, 2):
        raise InputError(f"plant shape = {A.shape[0]} states, {B.shape[1]} inputs, {C.shape[0]} outputs: must be "
                         "2 states, 1 input (the control), 1 output (the position), the form of (4)/(30)")
    scale = max(np.abs(A).max(), np.abs(B).max(), np.abs(C).max(), 1e-300)
    if abs(D[0, 0]) > rtol * scale:
        raise InputError(f"plant.D = {D[0, 0]!r}: must be 0 (the position does not depend on the input directly)")
    CB = float((C @ B)[0, 0])
    if abs(CB) > rtol * float(np.abs(C).sum() * np.abs(B).sum()):
        raise InputError(f"plant C B = {CB!r}: must be 0 (relative degree 2: the input acts on the acceleration, "
                         "as in (4)/(30))")
    O = np.vstack([C, C @ A])
    if abs(np.linalg.det(O)) <= rtol * float(np.abs(O).max()) ** 2:
        raise InputError("plant: not observable from its output (rank [C; C A] < 2); the output must be the position")
    g1, g2 = (C @ A @ A @ np.linalg.inv(O)).ravel()
    b = float((C @ A @ B)[0, 0])
    if not b > 0:
        raise InputError(f"plant b = C A B = {b!r}: must be > 0 (positive input accelerates; flip the input's sign)")
    return float(g1), float(g2), b


def _as_statespace(sys: Any) -> Any:
    """A transfer function as a state-space realisation (``control.ss``); anything else unchanged."""
    if hasattr(sys, "num") and hasattr(sys, "den") and not hasattr(sys, "A"):
        import control  # optional interop; only a TransferFunction needs it here

        try:
            return control.ss(sys)
        except (ValueError, TypeError, control.ControlMIMONotImplemented if hasattr(control, "ControlMIMONotImplemented")
                else ValueError) as exc:
            raise InputError(f"plant = {type(sys).__name__}: cannot be realised as a state space ({exc}); it must be a "
                             "proper SISO transfer function such as b/(s^2 + beta s)") from None
    return sys


def _user_name(sys: Any) -> str | None:
    """The system's own name, None for python-control's generated ``sys[3]``."""
    import re

    name = getattr(sys, "name", None)
    return name if isinstance(name, str) and name and not re.fullmatch(r"sys\[\d+\](\$\w+)*", name) else None


def gainset_from_statespace(sys: Any, *, base: GainSet | None = None, name: str | None = None,
                            u_max: float | None = None) -> GainSet:
    """A generic-plant gain set whose plant is ``sys`` (module docstring); the rest from ``base``.

    ``sys`` is a ``control.StateSpace`` or ``control.TransferFunction`` (e.g. ``control.tf([b], [1, beta, 0])``).
    The gain set's name is ``name``, else the system's own name, else ``statespace-plant``.
    ``base`` defaults to the paper's gain set (its gains, performance functions,
    disturbance bounds, reference); ``u_max`` is the input bound, if any.
    """
    g1, g2, b = plant_from_statespace(sys)
    data = (base or default_gainset()).normalised()
    data["name"] = name or _user_name(sys) or "statespace-plant"
    # repr() keeps every digit; the safe expression parser reads it back exactly
    plant: dict[str, Any] = {"model": "generic", "b": b, "g": f"({g1!r})*xi1 + ({g2!r})*xi2"}
    if u_max is not None:
        plant["u_max"] = u_max
    data["plant"] = plant
    return gainset_from_dict(data, source=f"gain set from control.{type(sys).__name__}")
