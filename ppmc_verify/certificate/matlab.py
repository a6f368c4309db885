"""MATLAB export of a certificate (``ppmc-verify certify --mat``)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.certificate.format import Certificate, _readable
from ppmc_verify.fileio import atomic_write


def write_mat(cert: Certificate, path: str | Path, *, force: bool = False) -> Path:
    """MATLAB .mat with every variable (double, original coordinates), margins and the system matrices."""
    import io

    from scipy.io import savemat

    sysx = cert.system()
    d: dict[str, Any] = {k: np.array(v, dtype=float) for k, v in cert.data["variables_float"].items()}
    for j, m in enumerate(sysx.modes):
        d[f"A{j}"] = np.array([[float(x) for x in r] for r in m.A])
        d[f"F{j}"] = np.array([[float(x) for x in r] for r in m.F])
        if m.E:
            d[f"E{j}"] = np.array([[float(x) for x in r] for r in m.E])
        if m.S is not None:
            d[f"S{j}"] = np.array([[float(x) for x in r] for r in m.S])
    d["margins"] = {k.replace("[", "_").replace("]", ""): float(Fraction(v)) for k, v in cert.data["margins"].items()}
    d["variant"] = cert.variant
    buf = io.BytesIO()
    savemat(buf, d, do_compression=True)
    return _readable(atomic_write(path, buf.getvalue(), force=force))
