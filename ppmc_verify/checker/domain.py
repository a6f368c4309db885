"""The checker's own gain-set domain rules: the rules of the gain-set format (docs/gainset-format.md,
docs/limits.md), re-stated in the standard library for gain sets stored in certificates and bundles.

A gain set the gain-set reader refuses is refused here too, in one line naming the field, the value
and the rule (a :class:`~ppmc_verify.errors.CertificateFormatError`: exit 2), before any arithmetic
depends on it -- so ``L = 0`` never divides, ``L = 1e40`` never reaches a shift and ``a = 5e-324``
never reaches a logarithm.  Stricter than the reader in one point: a binary64 number whose exact
rational needs more than :data:`~ppmc_verify.checker.parse.MAX_DIGITS` digits -- every |x| below about
1e-84, subnormals included -- is refused by :func:`~ppmc_verify.checker.parse.frac` before any rule here
(a normalised gain set never holds one; the magnitude rules below then bound every value to 1e-12 .. 1e12).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.parse import frac, safe
from ppmc_verify.errors import CertificateFormatError

LO, HI = Fraction(1e-12), Fraction(10**12)  # MIN_MAGNITUDE, MAX_MAGNITUDE of the gain-set format (as binary64)
MAX_RATE = Fraction(10**6)  # MAX_SAMPLE_RATE

# rule name -> (test, text); a rule applies to a key only where the key is present (the kind modules
# require the keys they use)
_RULES = {
    "pos": (lambda x: LO <= x <= HI, "must lie within 1e-12 .. 1e+12 (a positive parameter; docs/limits.md)"),
    "rate": (lambda x: LO <= x <= MAX_RATE, "must lie within 1e-12 .. 1e+06 Hz (docs/limits.md)"),
    "nonneg": (lambda x: 0 <= x <= HI, "must lie within 0 .. 1e+12 (docs/limits.md)"),
    "num": (lambda x: abs(x) <= HI, "must be at most 1e+12 in magnitude (docs/limits.md)"),
    "count": (lambda x: LO <= x <= HI and x.denominator == 1, "must be a whole number within 1 .. 1e+12 "
              "(pole pairs are counted)"),
    "inertia": (lambda x: -1 < x < 10, "must lie in (-1, 10) (J_true = (1 + inertia_error) J > 0)"),
    "delay": (lambda x: 0 <= x <= 1, "must lie within 0 .. 1 (a fraction of the sample period)"),
    "lines": (lambda x: 1 <= x <= 10**7 and x.denominator == 1, "must be an integer 1 .. 1e7"),
}
NUMBERS = {
    "plant.J": "pos", "plant.B": "nonneg", "plant.n_p": "count", "plant.psi_f": "pos", "plant.i_max": "pos",
    "plant.inertia_error": "inertia", "plant.b": "pos",
    **{f"controller.{k}": "pos" for k in ("k1", "k2", "l1", "l2", "L")}, "controller.sample_rate": "rate",
    **{f"performance.p{i}.{k}": "pos" for i in (1, 2) for k in ("p0", "p_inf", "a")},
    "disturbance.delta0": "pos", "disturbance.delta1": "nonneg",
    "reference.amplitude": "num", "reference.omega": "nonneg", "initial.theta": "num", "initial.omega": "num",
    "ppc.k": "pos", "ppc.lambda": "pos",
    "implementation.delay_samples": "delay", "implementation.current_loop_tau": "pos",
    "implementation.encoder_lines": "lines",
}
CHOICES = {
    "plant.model": ("pmsm", "generic"),
    "implementation.observer_current": ("saturated", "commanded"),
    "implementation.observer_discretisation": ("euler", "exact-hold", "tustin"),
    "implementation.current_loop": ("ideal", "first-order"),
    "implementation.velocity": ("exact", "backward_difference", "encoder"),
    "implementation.infeasible_fallback": ("midpoint", "baseline", "c1", "c2"),
}
BOOLEANS = ("implementation.current_bound_in_qp",)


def _get(gs: dict[str, Any], dotted: str) -> tuple[bool, Any]:
    node: Any = gs
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            return False, None
        node = node[key]
    return True, node


def check_gainset(gs: Any, where: str = "gainset") -> None:
    """Raise :class:`CertificateFormatError` (one line: field, value, rule) unless ``gs`` obeys the domain rules."""
    if not isinstance(gs, dict):
        raise CertificateFormatError(f"{where}: must be an object")
    for dotted, rule in NUMBERS.items():
        present, raw = _get(gs, dotted)
        if not present:
            continue
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise CertificateFormatError(f"{where}.{dotted} = {safe(repr(raw), 40)}: must be a number")
        x = frac(raw, f"{where}.{dotted}")
        test, text = _RULES[rule]
        if not test(x):
            raise CertificateFormatError(f"{where}.{dotted} = {safe(repr(raw), 40)}: {text}")
    for dotted, allowed in CHOICES.items():
        present, raw = _get(gs, dotted)
        if present and raw not in allowed:
            raise CertificateFormatError(f"{where}.{dotted} = {safe(repr(raw), 40)}: must be one of {list(allowed)}")
    for dotted in BOOLEANS:
        present, raw = _get(gs, dotted)
        if present and not isinstance(raw, bool):
            raise CertificateFormatError(f"{where}.{dotted} = {safe(repr(raw), 40)}: must be true or false")
    for i in (1, 2):  # p0 > p_inf > 0 of (7)
        (h0, p0), (h1, pinf) = _get(gs, f"performance.p{i}.p0"), _get(gs, f"performance.p{i}.p_inf")
        if h0 and h1 and not frac(p0) > frac(pinf):
            raise CertificateFormatError(f"{where}.performance.p{i}.p0 = {safe(repr(p0), 40)}: must be greater than "
                                         f"p_inf = {safe(repr(pinf), 40)} (rule p0 > p_inf > 0 of (7))")


__all__ = ["check_gainset", "NUMBERS", "CHOICES"]
