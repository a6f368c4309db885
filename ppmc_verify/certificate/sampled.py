"""Certificate files of kind ``sampled``: the discrete-time PWQ certificate of the sampled loop (issue 12).

The layout is docs/certificate-format.md, "Sampled-data certificates"; the trusted checker
(:mod:`ppmc_verify.checker.discrete`) reads it with its own parser.  The synthesis
(:mod:`ppmc_verify.lmi.discrete`) computes the rational numbers and hands them to
:func:`sampled_certificate`, which alone knows the file's keys; :func:`sampled_options` reads
the implementation options a certificate was made for back (one mapping,
:func:`ppmc_verify.theory.implementation.options_from_dict`).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.certificate.document import tool_block
from ppmc_verify.checker.dispatch import CERT_FORMAT, CERT_VERSION

__all__ = ["INTERPRETATION", "rational_text", "sampled_certificate", "sampled_options"]

INTERPRETATION = ("discrete-time PWQ Lyapunov function of the sampled loop (Ferrari-Trecate et al. 2002) on "
                  "the asymptotic envelope, reference at rest, no load")


def rational_text(x: Fraction) -> str:
    """An exact rational as the file writes it: "p/q", or "p" for an integer."""
    return f"{x.numerator}/{x.denominator}" if x.denominator != 1 else str(x.numerator)


def _solver_version() -> str:
    try:
        import clarabel
    except ImportError:  # pragma: no cover
        return "unknown"
    return getattr(clarabel, "__version__", "unknown")


def sampled_certificate(gainset: Any, pwa: Any, *, variant: str, Rq: list[Fraction], Phit: list, radii: list,
                        variables: dict, W: dict, transitions: list, q: Fraction, margin: Fraction,
                        solver_status: str, seconds: float) -> dict[str, Any]:
    """The ``kind = "sampled"`` certificate document (a JSON-ready dict).

    ``pwa``: the discrete map (:class:`~ppmc_verify.sampled.pwa.SampledPWA`) whose cells ``Phit``
    (exact Phibar_c per cell, scaled coordinates) and ``radii`` were certified; ``Rq`` the exact
    half-widths R of the box; ``variables`` the P_c, ``W`` the cell multipliers and ``transitions``
    the decrease conditions c -> c' (LMI multipliers or Farkas exclusions), all as exact strings;
    ``q`` the region-of-attraction level; ``margin`` the rational margin t.
    """
    return {
        "format": CERT_FORMAT,
        "version": CERT_VERSION,
        "kind": "sampled",
        "gainset": gainset.normalised(),
        "gainset_sha256": gainset.sha256(),
        "variant": variant,
        "multipliers": "nonneg",
        "interpretation": INTERPRETATION,
        "scaling": {"coordinates": "zhat = z / R (R = sampled.half_widths)", "rows": "exact (no row scaling stored)"},
        "variables": variables,
        "variables_float": {k: [[float(Fraction(x)) for x in r] for r in v] for k, v in variables.items()},
        "margins": {"t": rational_text(margin)},
        "solver": {"name": "CLARABEL", "version": _solver_version(), "status": solver_status, "time": seconds},
        "tool": tool_block(),
        "sampled": {
            "options": pwa.options.to_dict(),
            "states": list(pwa.states),
            "half_widths": [rational_text(r) for r in Rq],
            "roa_level": rational_text(q),
            "cells": [{"name": c.name, "Phibar": [[rational_text(x) for x in row] for row in M], "radius": rational_text(r)}
                      for c, M, r in zip(pwa.cells, Phit, radii)],
            "W": W,
            "transitions": transitions,
        },
    }


def sampled_options(data: dict[str, Any]) -> Any:
    """The :class:`~ppmc_verify.theory.implementation.SampledOptions` a sampled certificate was made for."""
    from ppmc_verify.theory.implementation import options_from_dict

    return options_from_dict(data["sampled"]["options"])
