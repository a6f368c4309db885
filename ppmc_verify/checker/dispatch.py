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
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

from ppmc_verify.checker.exact import Matrix
from ppmc_verify.checker.parse import MAX_MODES, MAX_ROWS, fmatrix, frac, read_json, safe, safe_path
from ppmc_verify.checker.result import CheckResult
from ppmc_verify.errors import CertificateFormatError

_RATIONAL_TEXT = re.compile(r"[+-]?\d+(?:\.\d+)?(?:/\d+)?")
CERT_FORMAT = "ppmc-verify/certificate"
CERT_VERSION = 1
REQUIRED_KEYS = ("format", "version", "kind", "gainset", "gainset_sha256", "variant", "multipliers",
                 "scaling", "variables", "variables_float", "margins", "solver", "tool")

KINDS: dict[str, str] = {
    "ppmc": "ppmc_verify.checker.ppmc",  # the PPMC loop (27) of a gain set: LMIs (29)
    "pwa": "ppmc_verify.checker.pwa",  # a continuous-time PWA system from a file: J&R Theorem 1
    "sampled": "ppmc_verify.checker.discrete",  # the sampled-data loop at the DSP rate: discrete PWQ (issue 12)
    "sampled-performance": "ppmc_verify.checker.performance_cert",  # robust invariant set, moving reference, load (22)
}


@dataclass(frozen=True)
class Bound:
    """One field a certificate is about, bound to the gain set the user means (``check-cert --gainset``).

    ``certificate`` / ``gainset``: a dotted path into the certificate / the normalised gain set, or
    :class:`Fixed` for a value the checker's model of the loop fixes.  ``same``: when the two values
    describe the same loop although they differ (default: equal; numbers compared as exact rationals).
    """

    field: str
    certificate: "str | Fixed"
    gainset: "str | Fixed"
    same: Callable[[Any, Any, dict[str, Any]], bool] | None = None


@dataclass(frozen=True)
class Fixed:
    value: Any


def _same_inertia(cert: Any, gs_value: Any, gs: dict[str, Any]) -> bool:
    # the gain set's loop runs the true inertia (1 + inertia_error) J; off is the same loop only when the error is 0
    err = _resolve(gs, "plant.inertia_error")
    return cert is True or (cert is False and not isinstance(err, bool) and isinstance(err, (int, float, str))
                            and frac(err, "gainset.plant.inertia_error") == 0)


SAMPLED_OPTIONS = (
    Bound("rate_hz", "sampled.options.rate_hz", "controller.sample_rate"),
    Bound("velocity", "sampled.options.velocity", "implementation.velocity"),
    Bound("delay_samples", "sampled.options.delay_samples", "implementation.delay_samples"),
    Bound("observer_discretisation", "sampled.options.observer_discretisation", "implementation.observer_discretisation"),
    Bound("observer_current", "sampled.options.observer_current", "implementation.observer_current"),
    Bound("current_bound_in_qp", "sampled.options.current_bound_in_qp", "implementation.current_bound_in_qp"),
    Bound("inertia_mismatch", "sampled.options.inertia_mismatch", Fixed(True), _same_inertia),
    Bound("current_loop", Fixed("ideal"), "implementation.current_loop"),  # the map models i_q = sat(i_q*) only
)
"""The sampled loop's options against the gain set's ``controller.sample_rate`` and ``[implementation]``.
``velocity = "encoder"`` binds to no certificate: the map has the backward difference, not the quantiser."""

BINDINGS: dict[str, tuple[str, tuple[Bound, ...]]] = {
    "ppmc": ("gainset", ()),  # (29) depends on the gains only: the hash binds it
    "pwa": ("pwa", ()),
    "sampled": ("gainset", SAMPLED_OPTIONS),
    "sampled-performance": ("gainset", SAMPLED_OPTIONS),
}
"""kind -> (what ``--gainset`` / ``--pwa`` binds it to, the fields compared beyond the hash).  A new kind is one
entry (e.g. ``"sampled-performance": ("gainset", SAMPLED_OPTIONS)``); a kind without an entry never binds."""


def _resolve(data: Any, where: "str | Fixed") -> Any:
    if isinstance(where, Fixed):
        return where.value
    node = data
    for key in where.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _is_number(x: Any) -> bool:
    return (isinstance(x, (int, float)) and not isinstance(x, bool)) or (
        isinstance(x, str) and _RATIONAL_TEXT.fullmatch(x) is not None)


def _equal(a: Any, b: Any) -> bool:
    if _is_number(a) and _is_number(b):
        try:
            return frac(a) == frac(b)
        except CertificateFormatError:
            return False
    return type(a) is type(b) and a == b


def _leaf_diffs(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """(dotted key, value in a, value in b) for every leaf where two gain sets differ (sorted keys)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[tuple[str, Any, Any]] = []
        for k in sorted(set(a) | set(b), key=str):
            out += _leaf_diffs(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if _equal(a, b) else [(prefix.rstrip("."), a, b)]


def _show(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if x is None:
        return "(absent)"
    if _is_number(x):
        try:
            return str(frac(x))
        except CertificateFormatError:
            pass
    return safe(str(x), 40)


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
    if cert["kind"] == "sampled" and isinstance(cert.get("sampled"), dict) and "roa" in cert["sampled"]:
        # a claimed region of attraction is part of the certificate: the base check and every roa hypothesis
        from ppmc_verify.checker.sampled_roa import check_roa

        res = check_roa(cert, variables, margins)
    else:
        res = kind_module(cert["kind"]).check(cert, variables, margins)
    fields = BINDINGS.get(cert["kind"], ("", ()))[1]
    return replace(res, bound=tuple((b.field, _resolve(cert, b.certificate)) for b in fields),
                   gainset=cert.get("gainset") if isinstance(cert.get("gainset"), dict) else None)


def read_certificate(path: str | Path) -> dict[str, Any]:
    """Read a certificate file once, strictly (limits, no duplicate keys, no NaN)."""
    data = read_json(path, "certificate")
    if not isinstance(data, dict):
        raise CertificateFormatError(f"{safe_path(path)}: certificate: top level must be a JSON object")
    return data


def check_path(path: str | Path) -> tuple[dict[str, Any], CheckResult]:
    """Read ``path`` once and check it: (the parsed certificate, the result); malformed -> error."""
    data = read_certificate(path)
    try:
        return data, check_certificate(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe_path(path)}: {exc}") from None


def check_file(path: str | Path) -> CheckResult:
    """Load and check a certificate file (malformed -> :class:`CertificateFormatError`)."""
    return check_path(path)[1]


def load_json(path: str | Path) -> dict[str, Any]:
    """The parsed certificate file (strict reader); kept for the writer's ``load_certificate``."""
    return read_certificate(path)


def bind(result: CheckResult, *, kind: str, sha256: str, what: str, gainset: dict[str, Any] | None = None) -> CheckResult:
    """``result`` with the check that the certificate is for exactly what the user means.

    ``kind``: the input's kind (``"ppmc"`` or ``"sampled"`` for a gain set, ``"pwa"`` for a system; any two
    kinds bound to the same input type by :data:`BINDINGS` agree); ``sha256``: the hash of the input
    (``--gainset G.toml``: the normalised gain set by the rule of ``gainset_sha256``; ``--pwa``:
    :func:`system_sha256`).  Then every field of ``BINDINGS[kind]`` -- for kind ``sampled`` the rate,
    velocity measurement, delay, observer discretisation and feed, current bound, inertia option and current
    loop -- is compared with ``gainset`` (the normalised gain set; default: the certificate's own, which
    the equal hash has just shown to be identical).  Any difference makes the certificate invalid *for
    that use* (``invalid: binding: <field>: certificate <a>, gain set <b>``), whatever its own checks say.
    """
    from ppmc_verify.checker.result import Check
    from ppmc_verify.status import Status

    mine = BINDINGS.get(str(result.kind))
    theirs = BINDINGS.get(kind)
    same_input = mine is not None and theirs is not None and mine[0] == theirs[0]
    ok = same_input and result.sha256 == sha256
    diffs: list[str] = []
    if same_input and (ok or gainset is not None):
        gs = gainset if gainset is not None else result.gainset
        for b, (name, cval) in zip(mine[1], result.bound):  # type: ignore[index]
            gval = _resolve(gs, b.gainset)
            if not (_equal(cval, gval) or (b.same is not None and b.same(cval, gval, gs or {}))):
                where = "" if isinstance(b.gainset, Fixed) else f" ({b.gainset} of the gain set)"
                diffs.append(f"{name}: certificate {_show(cval)}, gain set {_show(gval)}{where}")
        if not ok and isinstance(result.gainset, dict) and isinstance(gainset, dict):
            diffs += [f"gainset.{k}: certificate {_show(a)}, gain set {_show(b)}"
                      for k, a, b in _leaf_diffs(result.gainset, gainset)]
    if ok and not diffs:
        opts = f"; its {', '.join(n for n, _ in result.bound)} are the gain set's" if result.bound else ""
        detail = f"the certificate is for {what} (SHA-256 {sha256}){opts}"
    elif diffs:
        ok = False
        detail = diffs[0] + (f"; also {'; '.join(diffs[1:4])}" if diffs[1:] else "") + ("; ..." if diffs[4:] else "")
    elif not same_input:
        detail = f"{what} is a {kind} input but the certificate is of kind {result.kind!r}"
    else:
        detail = (f"the certificate is for {result.subject} (SHA-256 {str(result.sha256)[:16]}...), not for {what} "
                  f"(SHA-256 {sha256[:16]}...)")
    checks = [*result.checks, Check("binding", ok, detail)]
    if ok or not result.success:  # a failed certificate keeps its first failure, with the binding check added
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
        raise CertificateFormatError(f"{safe_path(path)}: {exc}") from None
    return system_sha256(sysx), sysx.name
