"""Certificate files: the common schema, and the dispatch to one checker module per ``kind``.

Adding a kind (e.g. a discrete-time PWA certificate): write ``ppmc_verify/checker/<module>.py``
with ``VARIANTS`` (the allowed ``variant`` values), ``MULTIPLIERS`` (optional; default
``("nonneg", "pd")``) and ``check(cert, variables, margins) -> CheckResult``, then add one line
to :data:`KINDS`.  The module may import only the standard library, other checker modules,
:mod:`ppmc_verify.errors` and :mod:`ppmc_verify.status` (``tests/test_checker.py`` enforces it).
Modules are imported on first use, so a kind costs nothing until a file of that kind is read.
"""

from __future__ import annotations

import importlib
from fractions import Fraction
from pathlib import Path
from typing import Any

from ppmc_verify.checker.exact import Matrix
from ppmc_verify.checker.parse import MAX_MODES, MAX_ROWS, fmatrix, frac, read_json, safe
from ppmc_verify.checker.result import CheckResult
from ppmc_verify.errors import CertificateFormatError

CERT_FORMAT = "ppmc-verify/certificate"
CERT_VERSION = 1
REQUIRED_KEYS = ("format", "version", "kind", "gainset", "gainset_sha256", "variant", "multipliers",
                 "scaling", "variables", "variables_float", "margins", "solver", "tool")

KINDS: dict[str, str] = {
    "ppmc": "ppmc_verify.checker.ppmc",  # the PPMC loop (27) of a gain set: LMIs (29)
    "pwa": "ppmc_verify.checker.pwa",  # a continuous-time PWA system from a file: J&R Theorem 1
    "sampled": "ppmc_verify.checker.discrete",  # the sampled-data loop at the DSP rate: discrete PWQ (issue 12)
}


def kind_module(kind: str) -> Any:
    return importlib.import_module(KINDS[kind])


def validate_schema(cert: Any) -> tuple[dict[str, Matrix], dict[str, Fraction]]:
    """Raise :class:`CertificateFormatError` unless ``cert`` has the version-1 layout; return the exact numbers."""
    if not isinstance(cert, dict):
        raise CertificateFormatError("certificate: top level must be a JSON object")
    if cert.get("format") != CERT_FORMAT:
        raise CertificateFormatError(f"certificate: format = {safe(repr(cert.get('format')), 40)}: must be {CERT_FORMAT!r}")
    if type(cert.get("version")) is not int or cert["version"] != CERT_VERSION:
        raise CertificateFormatError(f"certificate: version = {safe(repr(cert.get('version')), 20)}: this checker "
                                     f"reads version {CERT_VERSION} (an integer)")
    for key in REQUIRED_KEYS:
        if key not in cert:
            raise CertificateFormatError(f"certificate: missing key {key!r}")
    kind = cert["kind"]
    if not isinstance(kind, str) or kind not in KINDS:
        raise CertificateFormatError(f"certificate: kind = {safe(repr(kind), 40)}: must be one of {sorted(KINDS)}")
    mod = kind_module(kind)
    if not isinstance(cert["variant"], str) or cert["variant"] not in mod.VARIANTS:
        raise CertificateFormatError(f"certificate: variant = {safe(repr(cert['variant']), 40)}: must be one of "
                                     f"{list(mod.VARIANTS)} for kind {kind!r}")
    mults = getattr(mod, "MULTIPLIERS", ("nonneg", "pd"))
    if not isinstance(cert["multipliers"], str) or cert["multipliers"] not in mults:
        raise CertificateFormatError(f"certificate: multipliers = {safe(repr(cert['multipliers']), 40)}: must be one "
                                     f"of {list(mults)}")
    if kind == "ppmc" and not isinstance(cert["gainset"], dict):
        raise CertificateFormatError("certificate: gainset must be an object for a PPMC certificate")
    if kind == "pwa":
        if not isinstance(cert.get("system"), dict):
            raise CertificateFormatError("certificate: a 'pwa' certificate needs the 'system' object")
        if "system_sha256" not in cert:
            raise CertificateFormatError("certificate: missing key 'system_sha256'")
    for key, most in (("variables", 2 * MAX_MODES + 1), ("margins", 4 * MAX_MODES)):
        if not isinstance(cert[key], dict) or not cert[key]:
            raise CertificateFormatError(f"certificate: {key} must be a non-empty object")
        if len(cert[key]) > most:
            raise CertificateFormatError(f"certificate: {key} has {len(cert[key])} entries, more than the limit {most}")
    variables = {k: fmatrix(v, f"variables.{safe(k, 40)}", max_rows=MAX_ROWS, max_cols=MAX_ROWS)
                 for k, v in cert["variables"].items()}
    margins = {k: frac(v, f"margins.{safe(k, 40)}") for k, v in cert["margins"].items()}
    return variables, margins


def check_certificate(cert: dict[str, Any]) -> CheckResult:
    """Check a parsed certificate; raises :class:`CertificateFormatError` if it is malformed."""
    from ppmc_verify.checker.lp import reset_budget

    variables, margins = validate_schema(cert)
    reset_budget()
    return kind_module(cert["kind"]).check(cert, variables, margins)


def read_certificate(path: str | Path) -> dict[str, Any]:
    """Read a certificate file once, strictly (limits, no duplicate keys, no NaN)."""
    data = read_json(path, "certificate")
    if not isinstance(data, dict):
        raise CertificateFormatError(f"{safe(path)}: certificate: top level must be a JSON object")
    return data


def check_path(path: str | Path) -> tuple[dict[str, Any], CheckResult]:
    """Read ``path`` once and check it: (the parsed certificate, the result); malformed -> error."""
    data = read_certificate(path)
    try:
        return data, check_certificate(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe(path)}: {exc}") from None


def check_file(path: str | Path) -> CheckResult:
    """Load and check a certificate file (malformed -> :class:`CertificateFormatError`)."""
    return check_path(path)[1]


def load_json(path: str | Path) -> dict[str, Any]:
    """The parsed certificate file (strict reader); kept for the writer's ``load_certificate``."""
    return read_certificate(path)


def bind(result: CheckResult, *, kind: str, sha256: str, what: str) -> CheckResult:
    """``result`` with the check that the certificate is for exactly the user's gain set / system.

    ``sha256`` is the hash of what the user means (``--gainset G.toml``: the normalised gain set by
    the same rule as ``gainset_sha256``; ``--pwa SYSTEM.json``: :func:`system_sha256`).  A mismatch
    makes the certificate invalid *for that use*, whatever its own checks say.
    """
    from dataclasses import replace

    from ppmc_verify.checker.result import Check
    from ppmc_verify.status import Status

    ok = result.kind == kind and result.sha256 == sha256
    if ok:
        detail = f"the certificate is for {what} (SHA-256 {sha256})"
    elif result.kind != kind:
        detail = f"{what} is a {kind} input but the certificate is of kind {result.kind!r}"
    else:
        detail = (f"the certificate is for {result.subject} (SHA-256 {str(result.sha256)[:16]}...), not for {what} "
                  f"(SHA-256 {sha256[:16]}...)")
    checks = [*result.checks, Check("binding", ok, detail)]
    if ok:
        return replace(result, checks=checks)
    if not result.success:  # keep the first failure, add the binding check
        return replace(result, checks=checks)
    return replace(result, status=Status.FAILS, checks=checks, message=f"invalid: binding: {detail}", failing="binding",
                   min_eigenvalue=None, witness=None)


def system_file_sha256(path: str | Path) -> tuple[str, str]:
    """(canonical SHA-256, name) of a ``ppmc-verify/pwa`` system file, read strictly by the checker."""
    from ppmc_verify.checker.system import pwa_system, system_sha256

    data = read_json(path, "system")
    try:
        sysx = pwa_system(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe(path)}: {exc}") from None
    return system_sha256(sysx), sysx.name
