"""The certify stage: LMI synthesis of (29), export, and the exact check of the written file.

Behind ``ppmc-verify certify``: the variants of (29) are tried in order
(:data:`AUTO_ORDER`), the first certificate found is built in the file format
(:mod:`ppmc_verify.certificate.format`) and believed only when the trusted
checker accepts the *serialised* document -- "certified" means found **and**
passed that check.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from fractions import Fraction
from typing import Any

from ppmc_verify.certificate.format import build_certificate
from ppmc_verify.certificate.outcome import CertifyOutcome
from ppmc_verify.checker import core as ck
from ppmc_verify.errors import InputError
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import GainSet, default_gainset
from ppmc_verify.verdicts import AUTO_ORDER  # admissible variants of (29) first, then the informational ones


PWA_AUTO_ORDER = ("nonneg", "pd", "common")


def _condition_28(gs: GainSet, rep: Any) -> dict[str, Any]:
    rows = [r for r in rep.rows if r.equation == "(28)"]
    sig = [r for r in rep.rows if r.equation == "(17)"]
    return {
        "evaluated": True,
        "holds": all(r.holds for r in rows),
        "m": rep.m,
        "rows": [{"i": r.i, "status": r.status.value, "margin": r.margin, "worst_t": None if r.worst_t is None or
                  math.isinf(r.worst_t) else r.worst_t} for r in rows],
        "sigma_nonnegative_(17)": all(r.holds for r in sig),
        "note": "Theorem 2 needs (28) and (29); this certificate covers (29) only. The J&R multipliers are "
        "valid only where sigma_i(t) >= 0, i.e. where (17) holds.",
    }


def _sprocedure_rows(pwa: Any) -> Any:
    """``pwa`` for the synthesis, with the E rows a restricted mode cannot use in its S-procedure zeroed.

    A mode whose basis S_j drops the constant coordinate c (an origin cell of an affine system)
    is checked on z with xbar = S_j z, where an E row that uses xbar_c is not a constraint
    (the checker requires the multipliers of such rows to be zero).  Zeroing those rows for the
    solver makes it find exactly such multipliers; :func:`_zero_rows` then writes them as 0.
    """
    import numpy as np

    from ppmc_verify.theory.pwa import PWASystem

    c = getattr(pwa, "constant_coordinate", None)
    if c is None:
        return pwa, {}
    rows: dict[int, list[int]] = {}
    modes = []
    for j, m in enumerate(pwa.modes):
        drop = m.S is not None and np.linalg.matrix_rank(np.column_stack([m.S, np.eye(pwa.n)[:, c]])) > m.S.shape[1]
        use = [k for k in range(m.E.shape[0]) if drop and m.E[k, c] != 0]
        if use:
            E = m.E.copy()
            E[use, :] = 0.0
            m = replace(m, E=E)
            rows[j] = use
        modes.append(m)
    if not rows:
        return pwa, {}
    return PWASystem(name=pwa.name, modes=tuple(modes), boundaries=pwa.boundaries, description=pwa.description,
                     constant_coordinate=c), rows


def _zero_rows(result: Any, rows: dict[int, list[int]]) -> Any:
    """The synthesis result with the multiplier rows/columns of :func:`_sprocedure_rows` set to exactly 0."""
    if not rows or not result.success:
        return result
    V = {k: [r[:] for r in v] for k, v in result.exact_variables.items()}
    for j, use in rows.items():
        for X in ("U", "W"):
            M = V.get(f"{X}{j}")
            for k in use if M is not None else ():
                for l in range(len(M)):
                    M[k][l] = M[l][k] = Fraction(0)
    return replace(result, exact_variables=V)


def _common_factor(pwa: Any) -> Any:
    """F of the PWA ``common`` variant, as the checker defines it (the coordinates every mode keeps)."""
    import numpy as np

    from ppmc_verify.certificate.format import system_as_written

    F = ck.common_factor(ck.pwa_system(system_as_written(pwa)).modes, pwa.n)
    return np.array([[float(x) for x in r] for r in F])


def certify(gainset: GainSet | None = None, *, variant: str = "auto", pwa: Any = None) -> CertifyOutcome:
    """Synthesise, export and exactly check a certificate of (29) (or of a PWA system from a file).

    Variants are tried in order; a variant counts only when its *serialised* certificate passes the
    trusted checker (with ``auto`` the next variant is tried otherwise), so nothing the checker
    would reject is ever returned as a certificate.
    """
    from ppmc_verify import lmi
    from ppmc_verify.theory.model import build_model

    results: dict[str, Any] = {}
    checks: dict[str, ck.CheckResult] = {}
    if pwa is not None:
        allowed = ("auto",) + PWA_AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: for --pwa must be one of {', '.join(allowed)}")
        order = PWA_AUTO_ORDER if variant == "auto" else (variant,)
        gs = None
        solve_pwa, rows = _sprocedure_rows(pwa)

        def synth(v: str) -> Any:
            if v == "common":
                try:
                    Fc = _common_factor(pwa)
                except InputError as exc:
                    return _refused(v, f"refused: {exc}")
                return _zero_rows(lmi.synthesize_common(solve_pwa, F_common=Fc, variant="common"), rows)
            return _zero_rows(lmi.synthesize(solve_pwa, multipliers=v), rows)
    else:
        allowed = ("auto",) + AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: must be one of {', '.join(allowed)}")
        gs = gainset if gainset is not None else default_gainset()
        model = build_model(gs)
        order = AUTO_ORDER if variant == "auto" else (variant,)

        results = {v: lmi.synthesize_ppmc(model, v) for v in order}  # every variant, for the comparison table

        def synth(v: str) -> Any:
            return results[v]
    from ppmc_verify.theory.conditions import check_conditions

    rep = check_conditions(gs, fixes=False) if gs else None
    c28 = _condition_28(gs, rep) if gs else None
    for v in order:
        results[v] = synth(v)
        if not results[v].success:
            continue
        tried = {k: f"{r.status.value}: {r.message}" for k, r in results.items()}
        cert = build_certificate(results[v], gainset=gs, pwa=pwa, condition_28=c28, variants_tried=tried)
        check = ck.check_certificate(json.loads(cert.to_json()))  # check what is written, not what is in memory
        if check.success:
            return CertifyOutcome(status=Status.HOLDS, message=f"certified ({v}): {results[v].message}",
                                  variant=v, results=results, certificate=cert, check=check, conditions=rep)
        checks[v] = check
        results[v] = _refused(v, f"the exported certificate fails the exact check: {check.message}", results[v])
    msgs = "; ".join(f"{v}: {r.status.value} ({r.message})" for v, r in results.items())
    out = replace(_not_certified(msgs, results), conditions=rep)
    last = next(reversed(checks.values()), None) if checks else None
    return replace(out, check=last) if last is not None else out


def _refused(variant: str, message: str, base: Any = None) -> Any:
    """A not-established synthesis result carrying ``message`` (the variant is not certified)."""
    if base is not None:
        return replace(base, status=Status.NOT_ESTABLISHED, message=message)
    from ppmc_verify.lmi.synthesis import SynthesisResult

    return SynthesisResult(status=Status.NOT_ESTABLISHED, message=message, variant=variant, multipliers="nonneg")


def _not_certified(msgs: str, results: dict[str, Any]) -> CertifyOutcome:
    status = Status.FAILS if all(r.status is Status.FAILS for r in results.values()) else Status.NOT_ESTABLISHED
    return CertifyOutcome(status=status, message=f"not certified: {msgs}", variant=None, results=results)
