"""The five file kinds the tool writes and re-checks, in one table (untrusted side).

=========  =============================  ==================================================
kind       ``format`` (and ``kind``)      what it certifies
=========  =============================  ==================================================
ppmc       ppmc-verify/certificate, ppmc  LMIs (29) for the PPMC loop (27) of a gain set
pwa        ppmc-verify/certificate, pwa   J&R Theorem 1 for a PWA system from a file
sampled    ppmc-verify/certificate,       the sampled-data loop at the DSP rate (discrete
           sampled                        PWQ, issue 12)
sampled-   ppmc-verify/certificate,       a robust invariant set of the sampled loop with
perform.   sampled-performance            reference and load (issue 22)
verdicts   ppmc-verify/verdicts           every gain-condition verdict of a report
=========  =============================  ==================================================

Every place outside the trusted checker that asks "what kind of file is this, and what does
it mean for binding, simulation, the gain conditions" asks :func:`kind_of` and reads a
:class:`FileKind` -- the kind is not dispatched on strings anywhere else.  The checker keeps
its own dispatch (:data:`ppmc_verify.checker.dispatch.KINDS`, the trusted core imports nothing
of this package); ``tests/test_certificate_kinds.py`` checks that both tables name the same kinds.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ppmc_verify.checker.dispatch import CERT_FORMAT, CERT_VERSION, read_certificate

__all__ = ["BUNDLE_FORMAT", "CERT_FORMAT", "FileKind", "KINDS", "kind_of", "read_file", "writer"]

BUNDLE_FORMAT = "ppmc-verify/verdicts"


@dataclass(frozen=True)
class FileKind:
    """One kind of file.

    Attributes
    ----------
    name : the kind ("ppmc", "pwa", "sampled", "verdicts").
    format, version : the file's ``format`` and ``version`` fields.
    binds : what ``check-cert --gainset`` / ``--pwa`` binds it to: "gainset" or "pwa".
    loop : the loop ``check-cert --simulate`` runs: "continuous" (the loop (27) of kind ppmc),
        "sampled" (the certificate's own sampled loop) or None (not validated by simulation).
    gain_conditions : the checker also decides the gain conditions (17), (28) of its gain set.
    system : where the system it is about comes from: "gainset" (the loop (27) re-derived from the
        stored gain set), "stored" (the PWA system stored in the file), "map" (the sampled loop's
        discrete map in its ``sampled`` block) or None (a bundle: no system).
    writer : "module:function" that writes it (resolved by :func:`writer`).
    doc : the docs page that documents the layout.
    """

    name: str
    format: str
    version: int
    binds: str
    loop: str | None
    gain_conditions: bool
    system: str | None
    writer: str
    doc: str


KINDS: dict[str, FileKind] = {
    "ppmc": FileKind("ppmc", CERT_FORMAT, CERT_VERSION, binds="gainset", loop="continuous", gain_conditions=True,
                     system="gainset", writer="ppmc_verify.certificate.format:build_certificate", doc="docs/certificate-format.md"),
    "pwa": FileKind("pwa", CERT_FORMAT, CERT_VERSION, binds="pwa", loop=None, gain_conditions=False, system="stored",
                    writer="ppmc_verify.certificate.format:build_certificate", doc="docs/certificate-format.md"),
    "sampled": FileKind("sampled", CERT_FORMAT, CERT_VERSION, binds="gainset", loop="sampled", gain_conditions=False,
                        system="map", writer="ppmc_verify.certificate.sampled:sampled_certificate", doc="docs/certificate-format.md"),
    "sampled-performance": FileKind("sampled-performance", CERT_FORMAT, CERT_VERSION, binds="gainset", loop=None,
                                    gain_conditions=False, system="map",
                                    writer="ppmc_verify.certificate.performance:performance_certificate",
                                    doc="docs/prescribed-performance.md"),
    "verdicts": FileKind("verdicts", BUNDLE_FORMAT, 1, binds="gainset", loop=None, gain_conditions=True,
                         system=None, writer="ppmc_verify.certificate.bundle:write_verdicts_bundle", doc="docs/rigorous-verdicts.md"),
}


def kind_of(data: Any) -> FileKind | None:
    """The kind of a parsed file; None when it is none of the four (the checker then says why)."""
    if not isinstance(data, dict):
        return None
    if data.get("format") == BUNDLE_FORMAT:
        return KINDS["verdicts"]
    if data.get("format") == CERT_FORMAT:
        k = data.get("kind")
        return KINDS.get(k) if isinstance(k, str) and k != "verdicts" else None
    return None


def read_file(path: str | Path) -> tuple[dict[str, Any], FileKind | None]:
    """Read a certificate or verdicts-bundle file once, strictly (the checker's reader), and its kind."""
    data = read_certificate(path)
    return data, kind_of(data)


def writer(kind: str) -> Callable[..., Any]:
    """The function that writes files of ``kind`` (imported on use: the writers pull in numpy)."""
    module, _, name = KINDS[kind].writer.partition(":")
    return getattr(importlib.import_module(module), name)
