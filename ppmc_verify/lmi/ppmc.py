"""The LMIs (29) for the PPMC closed loop (27): the interpretations of (29) as variants.

``literal`` (Omega_0 in R^3 as printed), ``restricted-pd`` (Omega_0 restricted to
R^2 x {0}, positive definite multipliers as printed in (29b)), ``restricted-jr``
(restricted, Johansson-Rantzer multipliers) and ``common`` (one quadratic form);
see docs/interpretations.md.  Each certificate is checked against an exact
re-derivation of the closed loop from the gain-set numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppmc_verify.checker.system import ppmc_system
from ppmc_verify.lmi.synthesis import SynthesisResult, common_pwa, synthesize
from ppmc_verify.theory.pwa import PWASystem


# ---------------------------------------------------------------- the PPMC closed loop
VARIANTS = ("literal", "restricted-pd", "restricted-jr", "common")


def ppmc_pwa(model: Any, variant: str) -> PWASystem:
    """The PPMC closed loop (27) in PWA form, from the derivation stage (:mod:`ppmc_verify.theory.closedloop`)."""
    from ppmc_verify.theory.closedloop import closed_loop  # sympy: loaded only when a PPMC system is needed

    return closed_loop(model).pwa("literal" if variant == "literal" else "restricted")


def synthesize_ppmc(model: Any, variant: str, **kw: Any) -> SynthesisResult:
    """One variant of (29) for the PPMC closed loop of ``model`` (docs/interpretations.md).

    The rounded certificate is checked against the trusted checker's exact re-derivation of
    (27) from the gain-set numbers (:func:`ppmc_verify.checker.system.ppmc_system`, the same
    derivation ``certify`` and ``check-cert`` use), not against the float closed loop the
    solver saw.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant = {variant!r}: must be one of {', '.join(VARIANTS)}")
    gs = model.gainset.normalised()
    pwa = ppmc_pwa(model, variant)
    ex = ppmc_system(gs, variant)  # the checker's derivation: the one that decides the written file too
    if variant == "common":
        Fc = np.array([[1.0, 0, 0], [0, 1.0, 0]])
        return synthesize(common_pwa(pwa, Fc), multipliers="nonneg", variant="common", exact=ex, _common=True, **kw)
    mult = "nonneg" if variant == "restricted-jr" else "pd"
    return synthesize(pwa, multipliers=mult, variant=variant, exact=ex, **kw)


def certify_variants(model: Any, **kw: Any) -> dict[str, SynthesisResult]:
    """All variants: "literal", "restricted-pd", "restricted-jr" and the "common" baseline."""
    return {v: synthesize_ppmc(model, v, **kw) for v in VARIANTS}
