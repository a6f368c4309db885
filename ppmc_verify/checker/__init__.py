"""The trusted exact certificate checker (standard library + ppmc_verify.errors / ppmc_verify.status only).

``from ppmc_verify.checker import check_file`` -- see :mod:`ppmc_verify.checker.core` for the
layout and :mod:`ppmc_verify.checker.dispatch` for adding a certificate kind.  Names resolve
on first use, so importing the package loads nothing else.
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "check_certificate": "dispatch", "check_file": "dispatch", "check_path": "dispatch",
    "read_certificate": "dispatch", "validate_schema": "dispatch", "KINDS": "dispatch",
    "CheckResult": "result", "Check": "result", "LIMITS": "parse",
}
__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        value = getattr(importlib.import_module(f"ppmc_verify.checker.{_NAMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ppmc_verify.checker' has no attribute {name!r}")
