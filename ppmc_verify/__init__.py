"""ppmc-verify: verification and certificates for PP-CBF prescribed-performance motion control.

Pipeline (design.md): gain set -> model -> derivation -> conditions -> LMI
certificate -> exact checker; simulation and report consume them.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import GainSetError, InputError, PpmcError
from .gainset import GainSet, default_gainset, load_gainset
from .model import ExpSum, Model, build_model
from .status import Status

try:
    __version__ = version("ppmc-verify")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.1.0"

__all__ = [
    "GainSet",
    "GainSetError",
    "InputError",
    "PpmcError",
    "Status",
    "ExpSum",
    "Model",
    "build_model",
    "default_gainset",
    "load_gainset",
    "__version__",
]
