"""A certificate document in memory: :class:`Certificate`, loading one, sharing the written file.

The object of every kind of the ``ppmc-verify/certificate`` format (``ppmc``, ``pwa``,
``sampled``; the table is :mod:`ppmc_verify.certificate.kinds`).  Reading is strict and
schema-validated by the trusted checker (:mod:`ppmc_verify.checker.dispatch`) so that writer
and checker agree on one definition; the writers are :mod:`ppmc_verify.certificate.format`
(ppmc, pwa) and :mod:`ppmc_verify.certificate.sampled`.
"""

from __future__ import annotations

import copy
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ppmc_verify.certificate.kinds import KINDS
from ppmc_verify.checker import core as ck
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.fileio import atomic_write

__all__ = ["Certificate", "load_certificate", "share_readable", "tool_block"]


@dataclass(frozen=True)
class Certificate:
    """A certificate (the JSON object in ``data``); immutable -- ``with_*`` return new ones."""

    data: dict[str, Any]

    @property
    def kind(self) -> str:
        return self.data["kind"]

    @property
    def variant(self) -> str:
        return self.data["variant"]

    def exact_variables(self) -> dict[str, ck.Matrix]:
        return {k: ck.fmatrix(v, f"variables.{k}") for k, v in self.data["variables"].items()}

    def system(self) -> ck.ExactSystem:
        """The exact continuous-time system (re-derived from the gain set, or the stored PWA data)."""
        source = KINDS[self.kind].system if self.kind in KINDS else None
        if source == "gainset":
            return ck.ppmc_system(self.data["gainset"], self.variant)
        if source == "stored":
            return ck.pwa_system(self.data["system"], common=self.variant == "common")
        raise CertificateFormatError(f"certificate: kind {self.kind!r} is not about a continuous-time PWA system")

    def to_json(self) -> str:
        return json.dumps(self.data, indent=1, allow_nan=False) + "\n"

    def write(self, path: str | Path, *, force: bool = False) -> Path:
        """Write atomically; an existing file is not replaced without ``force``."""
        return share_readable(atomic_write(path, self.to_json(), force=force))

    def with_validation(self, block: dict[str, Any]) -> "Certificate":
        """A copy with the optional ``validation`` block (simulation evidence) filled in."""
        data = copy.deepcopy(self.data)
        data["validation"] = block
        return Certificate(data)

    def check(self) -> ck.CheckResult:
        return ck.check_certificate(self.data)


def load_certificate(path: str | Path) -> Certificate:
    """Load and validate a certificate file (schema errors -> :class:`CertificateFormatError`)."""
    data = ck.load_json(path)
    try:
        ck.validate_schema(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{path}: {exc}") from None
    return Certificate(data)


def share_readable(p: Path) -> Path:
    """``p`` made world-readable: certificates are meant to be shared and re-checked (mkstemp creates 0600)."""
    os.chmod(p, 0o644)
    return p


def tool_block() -> dict[str, str]:
    """The ``tool`` block every written file carries (name and version of the writer)."""
    from ppmc_verify import __version__

    return {"name": "ppmc-verify", "version": __version__}
