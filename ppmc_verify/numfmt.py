"""Number formatting for human-readable text (verdict reasons, report tables, CLI lines).

One formatter so that a number reads the same in the verdict box, the report's tables
and the command line: ``—`` for a missing value or NaN, ±inf spelled as ∞, ``digits``
significant digits otherwise.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def fmt(x: Any, digits: int = 4) -> str:
    """Format a number for a table or a sentence: ``—`` for None/NaN, ``∞``/``−∞``, booleans as yes/no."""
    if x is None:
        return "—"
    if isinstance(x, (bool, np.bool_)):  # numpy's bool is not a numbers.Integral
        return "yes" if x else "no"
    if isinstance(x, numbers.Integral):
        return str(int(x))
    if isinstance(x, numbers.Real):
        xf = float(x)
        if math.isnan(xf):
            return "—"
        if math.isinf(xf):
            return "∞" if xf > 0 else "−∞"
        return f"{xf:.{digits}g}"
    return str(x)


__all__ = ["fmt"]
