"""ppmc-verify: verification and certificates for PP-CBF prescribed-performance motion control.

The package is laid out as the pipeline (see docs/architecture.md)::

    theory/       gain set -> model -> derivation -> closed loop -> conditions
    lmi/          LMI synthesis of the piecewise quadratic Lyapunov function (29)
    certificate/  the certificate file format
    checker/      the trusted exact checker (imports nothing of the pipeline)
    sim/          plant, controllers, scenarios, simulation, sampled-data analysis, validation
    report/       rendering of verdicts and stage results
    sweep/        gain-space sweeps and campaigns
    cli/          the command line

Importing the package loads nothing but this file: the names below are resolved on first
use, so ``import ppmc_verify.checker`` stays free of pydantic, numpy and the pipeline.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "GainSetError": "ppmc_verify.errors",
    "InputError": "ppmc_verify.errors",
    "PpmcError": "ppmc_verify.errors",
    "Status": "ppmc_verify.status",
    "GainSet": "ppmc_verify.theory.gainset",
    "default_gainset": "ppmc_verify.theory.gainset",
    "load_gainset": "ppmc_verify.theory.gainset",
    "ExpSum": "ppmc_verify.theory.model",
    "Model": "ppmc_verify.theory.model",
    "build_model": "ppmc_verify.theory.model",
}

__all__ = [*_LAZY, "__version__"]


def __getattr__(name: str) -> Any:
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("ppmc-verify")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            value = "0.1.0"
    elif name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'ppmc_verify' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
