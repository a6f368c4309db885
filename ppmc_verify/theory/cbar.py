"""The safe set C̄ of (14) and Theorem 1's initial condition -- the one implementation of the rule.

(14) defines C̄ = C_{1,0} ∩ C_{1,1} ∩ C_{2,0} ∩ C_{2,1} with non-strict inequalities
(h1, h2 of (12) and φ1, ψ1 of (13) all ≥ 0), but Theorem 1 assumes the four initial values
are *positive*.  The tool reads "x(0) ∈ C̄" as Theorem 1's hypothesis, i.e. the strict
form: a state on the boundary of C̄ (some value exactly 0) is not covered by Theorem 1
(docs/interpretations.md, item 13).  Every stage that asks "does Theorem 1 apply from this
state?" -- the conditions stage, the sweep, the certificate validation -- calls
:func:`in_C_bar`; none writes its own comparison.

The values are the closed form of (12)-(13) with p_i(t) = p0 e^{-a t} + p_inf of (7):
p_i(t) = p0 e^{-a t} + p_inf and ṗ_i(t) = -a p0 e^{-a t}.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from ppmc_verify.theory.model import Model

NAMES = ("h1(0)", "h2(0)", "phi1(0)", "psi1(0)")
"""The four values of Theorem 1's hypothesis, in the order of (12)-(13)."""


def barrier_values(model: "Model", x1: float, x2: float, t: float = 0.0) -> dict[str, float]:
    """h1, h2 of (12) and φ1, ψ1 of (13) at the error state (x1, x2) and time t.

    h1 = x1 + p1, h2 = p2 - x1, φ1 = ḣ1 + l1 h1 = x2 + ṗ1 + l1 h1, ψ1 = ḣ2 + l1 h2 = ṗ2 - x2 + l1 h2.
    Keys are named for t = 0 ("h1(0)", ...) whatever ``t`` is: the rule is about a start state.
    """
    p1, p2 = model.p1, model.p2
    e1, e2 = math.exp(-p1.a * t), math.exp(-p2.a * t)
    pv1, dp1 = p1.p0 * e1 + p1.p_inf, -p1.a * p1.p0 * e1
    pv2, dp2 = p2.p0 * e2 + p2.p_inf, -p2.a * p2.p0 * e2
    h1 = x1 + pv1
    h2 = pv2 - x1
    return {
        "h1(0)": h1,
        "h2(0)": h2,
        "phi1(0)": x2 + dp1 + model.l1 * h1,
        "psi1(0)": dp2 - x2 + model.l1 * h2,
    }


def value_ok(v: float) -> bool:
    """One value of Theorem 1's hypothesis holds: strictly positive (the paper's "positive")."""
    return v > 0.0


def in_C_bar(model: "Model", x1: float, x2: float, t: float = 0.0) -> bool:
    """Theorem 1's hypothesis at (x1, x2, t): h1, h2, φ1, ψ1 all > 0 (see the module docstring)."""
    return all(value_ok(v) for v in barrier_values(model, x1, x2, t).values())


def x0_in_C_bar(model: "Model") -> bool:
    """Theorem 1's hypothesis at the gain set's initial error state ``model.x0``, t = 0."""
    return in_C_bar(model, float(model.x0[0]), float(model.x0[1]), 0.0)


__all__ = ["NAMES", "barrier_values", "in_C_bar", "value_ok", "x0_in_C_bar"]
