"""The pipeline's stage results in the results cache: typed JSON codecs, and the exact re-check of certificates.

:func:`load` gives a cached stage result only when its entry (:mod:`ppmc_verify.pipeline.cache`: key and payload
hash) decodes (:mod:`ppmc_verify.jsoncodec`, JSON only) into the expected result type *and* every certificate it
carries passes the trusted checker again (:func:`ppmc_verify.checker.dispatch.check_certificate`, exact
arithmetic) for this very gain set (its SHA-256) and option set; for the certify stage the fresh
check must moreover equal the stored one field by field.  Anything else -- an undecodable payload, another type,
a certificate the checker rejects (a tampered P entry), one bound to another gain set -- is counted as rejected
and the stage recomputes (and overwrites) it: a "holds" read from the cache rests on a proof re-checked in this
run.  What is not a proof (simulation evidence, brackets, counts) is information protected by the key and the
payload hash (the simulation stage's runs, moreover, only in the shape the stage writes: every run once, under its
own case and controller); counterexamples are taken as stored (they were verified when computed by this same tool version,
and the report carries their replay).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Callable

from ppmc_verify.jsoncodec import CodecError, decode, encode


class Untrusted(ValueError):
    """A cached result whose evidence does not re-check: ignored, recomputed."""


def cert_sha(data: Any) -> str:
    """SHA-256 of a certificate document's canonical JSON without its ``solver`` block (how long the solve took:
    it differs between two runs that find the same certificate) and ``validation`` block (the evidence it keys)."""
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k not in ("solver", "validation")}
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _recheck(doc: Any, gs: Any, options: Any = None) -> Any:
    """The exact check of a certificate document carried by a cached result; Untrusted unless it is valid, about
    ``gs`` (its SHA-256) and, for a sampled kind, about the implementation ``options`` (``SampledOptions.to_dict``)."""
    from ppmc_verify.checker.dispatch import check_certificate
    from ppmc_verify.errors import CertificateFormatError

    if not isinstance(doc, dict):
        raise Untrusted("certificate is not a JSON object")
    try:
        fresh = check_certificate(doc)
    except (CertificateFormatError, ValueError, TypeError, KeyError, ArithmeticError) as exc:
        raise Untrusted(f"certificate malformed: {exc}") from None
    if not fresh.success:
        raise Untrusted(f"certificate re-check: {fresh.message}")
    if fresh.sha256 != gs.sha256():
        raise Untrusted("the certificate is about another gain set")
    if options is not None and (doc.get("sampled") or {}).get("options") != options:
        raise Untrusted("the certificate is about other implementation options")
    return fresh


def recheck_certify(out: Any, gs: Any) -> Any:
    """A cached :class:`~ppmc_verify.certificate.outcome.CertifyOutcome`: only a certified one is cached; its
    certificate must pass the exact check again, with a check record equal to the stored one."""
    from ppmc_verify.status import Status

    if out.status is not Status.HOLDS or out.certificate is None or out.check is None:
        raise Untrusted("only a certified outcome is taken from the cache")
    fresh = _recheck(out.certificate.data, gs)
    if fresh.to_dict() != out.check.to_dict():
        raise Untrusted("the certificate's re-check differs from the stored check")
    return out


def recheck_sampled(res: Any, gs: Any) -> Any:
    """A cached :class:`~ppmc_verify.sampled.analysis.SampledResult`: its certificate (and the synthesis's) re-checked;
    its status must be the rule's for the re-checked evidence."""
    from ppmc_verify.sampled.analysis import sampled_verdict

    docs = [res.certificate, getattr(res.synthesis, "certificate", None) if res.certificate is not None else None]
    if docs[1] == docs[0]:  # the synthesis carries the same document (the usual case): one exact check
        docs.pop()
    for doc in docs:
        if doc is not None:
            _recheck(doc, gs, res.options)
    if res.status is not sampled_verdict(res.certificate is not None, res.counterexample is not None):
        raise Untrusted("status is not the rule's for the stored evidence")
    return res


def recheck_performance(res: Any, gs: Any) -> Any:
    """A cached :class:`~ppmc_verify.sampled.performance.PerformanceResult` of the gain set's own options: its
    certificate document re-checked."""
    return performance_recheck(None)(res, gs)


def performance_recheck(opts: Any) -> Callable[[Any, Any], Any]:
    """The re-check of a cached PerformanceResult for options ``opts`` (None: the gain set's own): the certificate
    is about the gain set as run with those options (:func:`~ppmc_verify.sampled.performance.run_gainset`)."""

    def recheck(res: Any, gs: Any) -> Any:
        if res.certificate_document is not None:
            from ppmc_verify.sampled.performance import run_gainset
            from ppmc_verify.theory.implementation import options_for

            o = opts if opts is not None else options_for(gs)
            _recheck(res.certificate_document, run_gainset(gs, o), o.to_dict())
        return res

    return recheck


def simulation_recheck(groups: Any) -> Callable[[Any, Any], Any]:
    """The check of a cached simulation entry: the rows the simulation stage writes ((case, controller, result or
    None, error or None), every (case, controller) pair of ``groups`` once, each result about its own case and
    controller, and the PPC re-derivation row).  Simulation is evidence, not a proof: nothing to re-check exactly,
    but an entry of another shape is refused."""
    want = {pair for group in groups for pair in group}
    derivations = sum(any(ctrl == "ppc" for _, ctrl in group) for group in groups)  # one per group with PPC runs

    def recheck(rows: Any, gs: Any) -> Any:
        from ppmc_verify.sim.simulate import SimulationResult

        seen: set[tuple[str, str]] = set()
        if sum(isinstance(row, tuple) and row[:1] == ("*",) for row in rows) != derivations:
            raise Untrusted("the cached simulation has not the PPC derivation rows the stage writes")
        for row in rows:
            if not (isinstance(row, tuple) and len(row) == 4 and isinstance(row[0], str) and isinstance(row[1], str)
                    and (row[3] is None or isinstance(row[3], str)) and (row[2] is None) != (row[3] is None)):
                raise Untrusted("a simulation row is not (case, controller, result, error)")
            case, ctrl, res, _ = row
            if case == "*":
                if ctrl != "ppc-derivation" or not (res is None or isinstance(res, dict)):
                    raise Untrusted("the PPC derivation row is not a report")
                continue
            if (case, ctrl) not in want or (case, ctrl) in seen:
                raise Untrusted(f"simulation row {case}/{ctrl} is not one the stage runs, or is repeated")
            if res is not None and not (isinstance(res, SimulationResult) and res.case == case and res.controller == ctrl):
                raise Untrusted(f"simulation row {case}/{ctrl} carries another run")
            seen.add((case, ctrl))
        if seen != want:
            raise Untrusted("the cached simulation misses runs")
        return list(rows)

    return recheck


def load(cache: Any, gs: Any, stage: str, options: Any, cls: type | tuple[type, ...],
         recheck: Callable[[Any, Any], Any] | None = None) -> Any | None:
    """The cached result of ``stage`` (an instance of ``cls``, re-checked by ``recheck``), or None (recompute)."""
    if cache is None:
        return None
    payload = cache.load(gs.sha256(), stage, options)
    if payload is None:
        return None
    try:
        obj = decode(payload)
        if not isinstance(obj, cls):
            raise Untrusted(f"not a {cls}")
        return recheck(obj, gs) if recheck is not None else obj
    except (CodecError, Untrusted, AttributeError, TypeError, ValueError, KeyError):  # never trusted: recomputed
        cache.reject(stage)
        return None


def store(cache: Any, gs: Any, stage: str, options: Any, obj: Any) -> None:
    """Store ``obj`` (best effort: a result the codec does not write, or an unwritable cache, stores nothing)."""
    if cache is None or obj is None:
        return
    try:
        payload = encode(obj)
    except CodecError:
        return
    cache.store(gs.sha256(), stage, options, payload)


__all__ = ["Untrusted", "cert_sha", "load", "performance_recheck", "recheck_certify", "recheck_performance", "recheck_sampled", "simulation_recheck", "store"]
