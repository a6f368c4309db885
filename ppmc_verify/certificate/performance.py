"""Certificate files of kind ``sampled-performance``: the robust invariant set of the asymptotic loop (issue 22).

The layout is docs/prescribed-performance.md, "The sampled-performance certificate"; the trusted checker
(:mod:`ppmc_verify.checker.performance_cert`) reads it with its own parser and re-derives the map from the
gain set.  The synthesis (:mod:`ppmc_verify.lmi.invariant`) computes the rational numbers; this module alone
knows the file's keys.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.certificate.document import tool_block
from ppmc_verify.certificate.sampled import rational_text
from ppmc_verify.checker.dispatch import CERT_FORMAT, CERT_VERSION

__all__ = ["INTERPRETATION", "INTERPRETATION_FULL", "performance_certificate"]

INTERPRETATION = ("robust positively invariant ellipsoid of the sampled loop on the linear cell Omega0/unsat, with "
                  "the load (state a, slope input s) and the reference as bounded exogenous inputs, inside the "
                  "envelope at and between samples for t >= T0; the transient from the initial state is not covered")


def _solver_version() -> str:
    try:
        import clarabel
    except ImportError:  # pragma: no cover
        return "unknown"
    return getattr(clarabel, "__version__", "unknown")


INTERPRETATION_FULL = ("the transient from the initial state enclosed by exact zonotopes (parameters below; the checker "
                       "re-runs the propagation) up to t_N >= T0 and handed over into the robust positively invariant "
                       "ellipsoid E of the sampled loop on the linear cell Omega0/unsat (load and reference as bounded "
                       "exogenous inputs): inside the envelope for all t >= 0")


def performance_certificate(gainset: Any, opts: Any, sol: Any, transient: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``kind = "sampled-performance"`` document for the gain set, the options (:class:`SampledOptions`) and the
    rational solution ``sol`` (:class:`ppmc_verify.lmi.invariant.InvariantSolution`); with ``transient`` (the
    parameters of :func:`ppmc_verify.sampled.transient.find_transient`) it is format_version 2, the whole claim."""
    P = [[rational_text(x) for x in row] for row in sol.P]
    mult = sol.multipliers
    doc = {
        "format": CERT_FORMAT,
        "version": CERT_VERSION,
        "kind": "sampled-performance",
        "gainset": gainset.normalised(),
        "gainset_sha256": gainset.sha256(),
        "variant": "ellipsoid",
        "multipliers": "nonneg",
        "interpretation": INTERPRETATION if transient is None else INTERPRETATION_FULL,
        "scaling": {"coordinates": "zhat = zeta / R (R = sampled.half_widths), what = w / W (W: the checker's bounds)"},
        "variables": {"P": P},
        "variables_float": {"P": [[float(x) for x in row] for row in sol.P]},
        "margins": {"lambda": rational_text(mult["lambda"])},
        "solver": {"name": "CLARABEL", "version": _solver_version(), "status": sol.solver_status, "time": sol.seconds},
        "tool": tool_block(),
        "sampled": {
            "format_version": 1,
            "options": opts.to_dict(),
            "states": list(sol.states),
            "inputs": list(sol.inputs),
            "half_widths": [rational_text(r) for r in sol.R],
            "T0": rational_text(Fraction(sol.T0)),
            "multipliers": {"lambda": rational_text(mult["lambda"]), "mu": [rational_text(x) for x in mult["mu"]],
                            "nu": rational_text(mult["nu"]), "kappa": rational_text(mult["kappa"])},
        },
    }
    if transient is not None:
        doc["sampled"]["format_version"] = 2
        doc["sampled"]["transient"] = dict(transient)
    return doc
