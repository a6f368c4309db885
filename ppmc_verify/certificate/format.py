"""Certificate files of kinds ``ppmc`` and ``pwa`` (LMIs (29) / J&R Theorem 1): the writer.

The file format (``format = "ppmc-verify/certificate"``, ``version = 1``) is
documented in ``docs/certificate-format.md``; the schema check itself lives in
the trusted :mod:`ppmc_verify.checker.core` (:func:`~ppmc_verify.checker.core.validate_schema`)
so that writer and checker agree on one definition.

The document object and loading are :mod:`ppmc_verify.certificate.document`; the table of all
four file kinds :mod:`ppmc_verify.certificate.kinds`.  The certify stage that fills these files
is :mod:`ppmc_verify.pipeline.certify`; evaluating V and the ultimate bound is
:mod:`ppmc_verify.certificate.lyapunov`, the MATLAB export :mod:`ppmc_verify.certificate.matlab`.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from ppmc_verify.certificate.document import Certificate, load_certificate, tool_block
from ppmc_verify.certificate.lyapunov import ultimate_bound
from ppmc_verify.checker import core as ck
from ppmc_verify.errors import InputError
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import GainSet

__all__ = [
    "Certificate",  # the document object (ppmc_verify.certificate.document), re-exported
    "build_certificate",
    "load_certificate",  # re-exported from ppmc_verify.certificate.document
    "system_as_written",
]


INTERPRETATION = {
    "literal": "(29) as printed: Omega0 in R^3 (xbar_0 = [x1, x2, s]), positive definite M_i, N_i; "
    "F0 has a zero third column, so (29a) cannot hold strictly (interpretation 4).",
    "restricted-pd": "Omega0 restricted to xbar_0 in R^2 x {0} (S0 = [e1 e2], interpretation 4); M_i = U_i, N_i = W_i "
    "positive definite as printed in (29b) (interpretation 6); such multipliers are a valid but useless S-procedure: "
    "-E^T N E and E^T M E only tighten the LMIs, which then must hold on all of R^3.",
    "restricted-jr": "Omega0 restricted to xbar_0 in R^2 x {0} (interpretation 4); Johansson-Rantzer multipliers M_i = U_i, "
    "N_i = W_i symmetric with nonnegative entries (may be indefinite), valid because E_bar_i xbar_i >= 0 "
    "componentwise in Omega_i, which needs sigma_i(t) >= 0 (condition (17)) (interpretation 6).",
    "common": "Baseline: one quadratic form V = x^T T x for all modes (F_j = [I_2 0]), Omega0 restricted, "
    "Johansson-Rantzer multipliers.",
    "nonneg": "PWA system from file; Johansson-Rantzer multipliers (symmetric, nonnegative entries).",
    "pd": "PWA system from file; positive definite multipliers.",
}
COMMON_NOTE = (
    "Augmented state (27): xbar = [x1, x2, s], s = 0 in Omega0, -sigma_1 in Omega1, sigma_2 in Omega2; "
    "V = |F_j xbar_j|_T^2 = xbar_j^T P_j xbar_j with P_j = F_j^T T F_j (29); e_d and sigma_i' (delta_i of (27)) "
    "are disturbances, not part of the LMIs; U_j, W_j are the multipliers M_j, N_j of (29b)."
)


def _strings(M: ck.Matrix) -> list[list[str]]:
    return [[str(x) for x in r] for r in M]


# ---------------------------------------------------------------- building and certifying
def build_certificate(result: Any, *, gainset: GainSet | None = None, pwa: Any = None,
                      condition_28: dict[str, Any] | None = None, variants_tried: dict[str, str] | None = None) -> Certificate:
    """The certificate of a successful :class:`~ppmc_verify.lmi.synthesis.SynthesisResult` (original coordinates)."""
    if result.status is not Status.HOLDS:
        raise InputError(f"no certificate to export: {result.message}")
    kind = "ppmc" if gainset is not None else "pwa"
    norm = gainset.normalised() if gainset is not None else None
    data: dict[str, Any] = {
        "format": ck.CERT_FORMAT,
        "version": ck.CERT_VERSION,
        "kind": kind,
        "gainset": norm,
        "gainset_sha256": ck.gainset_sha256(norm) if norm is not None else None,
        "system": system_as_written(pwa) if kind == "pwa" else None,
        "variant": result.variant,
        "multipliers": result.multipliers,
        "interpretation": (INTERPRETATION.get(result.variant, "") + (" " + COMMON_NOTE if kind == "ppmc" else "")).strip(),
        "scaling": result.scaling.to_dict() if result.scaling is not None else None,
        "variables": {k: _strings(v) for k, v in result.exact_variables.items()},
        "variables_float": {k: [[float(x) for x in r] for r in v] for k, v in result.exact_variables.items()},
        "margins": {k: str(v) for k, v in result.margins.items()},
        "normalised_margin": result.margin,
        "solver": dict(result.solver),
        "tool": tool_block(),
        "ultimate_bound": None,
        "condition_28": condition_28 or {"evaluated": False, "note": "not evaluated"},
        "variants_tried": variants_tried or {},
        "validation": None,
    }
    if kind == "pwa":
        data["system_sha256"] = ck.system_sha256(ck.pwa_system(data["system"]))  # the checker's canonical hash
    cert = Certificate(data)
    if kind == "ppmc":
        eps_inf = gainset.disturbance.delta1 / gainset.controller.L
        try:
            cert.data["ultimate_bound"] = ultimate_bound(cert, eps_inf)
        except (np.linalg.LinAlgError, ValueError) as exc:  # reported, never silently dropped
            cert.data["ultimate_bound"] = {"error": f"not computed: {exc}"}
    return cert


def system_as_written(pwa: Any) -> dict[str, Any]:
    """The PWA system with its entries as the user wrote them ("1/10" stays 1/10, not the double 0.1).

    The loaded file is kept in ``pwa.meta["source"]``; it is used only when it still describes
    ``pwa`` (a system changed after loading is written from its arrays).
    """
    src = pwa.meta.get("source") if isinstance(getattr(pwa, "meta", None), dict) else None
    if isinstance(src, dict):
        from ppmc_verify.theory.pwa import pwa_from_dict

        try:
            if pwa_from_dict(src).to_dict() == pwa.to_dict():
                return copy.deepcopy(src)
        except InputError:
            pass
    return pwa.to_dict()
