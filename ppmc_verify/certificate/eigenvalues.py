"""Smallest eigenvalue of every LMI block of a PPMC certificate, from the checker's own exact blocks (information)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def lmi_block_eigenvalues(cert: Any) -> dict[str, float]:
    """Smallest eigenvalue (float) of every LMI block of (29) of ``cert`` (a :class:`~ppmc_verify.certificate.format.Certificate`).

    The blocks are the checker's (:func:`ppmc_verify.checker.core.lmi_matrices`, re-derived from the gain set);
    the floats are for the report's table only -- the exact check decides.
    """
    from ppmc_verify.checker import core as ck

    sysx = cert.system()
    V = cert.exact_variables()
    U = {j: V[f"U{j}"] for j, m in enumerate(sysx.modes) if m.E and f"U{j}" in V}
    W = {j: V[f"W{j}"] for j, m in enumerate(sysx.modes) if m.E and f"W{j}" in V}
    out = {}
    for name, M in ck.lmi_matrices(sysx, V["T"], U, W).items():
        A = np.array([[float(x) for x in r] for r in M], dtype=float)
        out[name] = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0]) if A.size else math.nan
    return out


__all__ = ["lmi_block_eigenvalues"]
