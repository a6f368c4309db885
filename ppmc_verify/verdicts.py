"""The verdicts stage: the only place where stage results become verdicts.

Six claims are decided for a gain set, each a frozen :class:`Verdict` with sub-rows:

========================  =====================================================================
claim                     rule (stage results it reads)
========================  =====================================================================
``Theorem 1``             (17) for i = 1, 2 on [0, ∞) (conditions) and x(0) ∈ C̄ (Theorem 1's
                          hypothesis, :func:`ppmc_verify.theory.cbar.x0_in_C_bar`).  x(0)
                          outside C̄ makes Theorem 1 inapplicable from that state: *not
                          established* -- unless e(0) is outside the envelope (h1(0) < 0 or
                          h2(0) < 0, exactly): then the conclusion fails at t = 0, with that
                          witness (docs/interpretations.md, item 13).
``Theorem 2``             (28) for i = 1, 2 with the smallest admissible m (conditions) and an
                          exactly checked certificate of (29) in an :data:`ADMISSIBLE` variant,
                          with the certificate's own hypotheses (below).
``Certificate``           the certify stage found a certificate of (29) in an admissible
                          variant and the *written* file passed the exact rational check; as a
                          claim about the loop it rests on :func:`loop_hypotheses` (the QP (21)
                          feasible for all t, and (17) for the J&R multipliers): a hypothesis
                          that fails or is undecided leaves the claim *not established*, the
                          failing hypothesis named in the reason and a part.
``Simulation``            the PPMC in Cases I–III never diverges, enters the envelope and never
                          leaves it after entry; a certificate validation by simulation that ran
                          must hold too.
``Prescribed performance  :func:`performance` (issue 22): the envelope (7) for all t under every load in W
(DSP rate)``              for the loop as it runs; fails with a verified counterexample (first the actuator
                          authority's ramp), holds only with a checked sampled-performance certificate.
``Sampled stability       :func:`sampled_rule` on the sampled-data verdict stage: a verified
(at rest)``               periodic orbit of the DSP loop's PWA map fails it, a discrete-time
                          certificate that passed the exact check holds it; the per-mode ZOH
                          spectral radii are shown as information only.
========================  =====================================================================

``holds`` only with a proof the checker or the exact conditions stage established, ``fails``
only with a witness (a negative margin at a stated t, an unstable mode, a simulated
violation), otherwise ``not established``.  A stage that did not run is passed as a
:class:`Missing` with its reason, and every claim that needs it is *not established* with
that reason.

Each claim names the hypotheses it rests on in :data:`HYPOTHESES`; a hypothesis appears as a
part of the verdict (claim ``hypothesis …``) with its own status, so a failed one is visible.
A new claim is one function here and one entry in :data:`CLAIMS` (and :data:`HYPOTHESES`).
The exit code of every command that decides claims is :func:`exit_code`'s.

Callers: ``ppmc-verify check`` (Theorems 1 and 2 from the conditions and the LMI results),
``certify`` (the Certificate claim), ``report`` (all five, from
:func:`ppmc_verify.pipeline.run.run_pipeline`) and ``sweep`` (admissibility of (29)).  No other
module turns a stage result into a verdict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Union

from ppmc_verify.numfmt import fmt
from ppmc_verify.status import Status, combine, from_evidence

if TYPE_CHECKING:  # pragma: no cover - typing only; the verdicts load no stage
    from ppmc_verify.certificate.outcome import CertifyOutcome
    from ppmc_verify.checker.result import CheckResult
    from ppmc_verify.lmi import SynthesisResult
    from ppmc_verify.sampled.modes import SampledDataResult
    from ppmc_verify.sim.simulate import SimulationResult
    from ppmc_verify.sampled.validate import SampledValidation
    from ppmc_verify.sim.validate import ValidationResult
    from ppmc_verify.theory.conditions import ConditionResult, ConditionsReport

# --------------------------------------------------------------------------- vocabulary

PERFORMANCE = "Prescribed performance (DSP rate)"
SAMPLED_STABILITY = "Sampled stability (at rest)"
CLAIMS = (PERFORMANCE, "Theorem 1", "Theorem 2", "Certificate", "Simulation", SAMPLED_STABILITY)
"""The six claims, in the order every output lists them: the design verdict first (issue 22), the paper's theorems."""

GATES = {"design": (PERFORMANCE,), "all": CLAIMS}
"""``--gate`` words: ``design`` (the default) is the claim a deployed loop needs; ``all`` every claim."""


def resolve_gates(words: "Sequence[str] | None", available: Sequence[str] = CLAIMS) -> tuple[str, ...]:
    """The claims gated by ``--gate`` words (repeatable: ``design``, ``all`` or a claim name, case-insensitive).

    Raises :class:`~ppmc_verify.errors.InputError` naming the word and the allowed values.
    """
    from ppmc_verify.errors import InputError

    out: list[str] = []
    for w in (words or ["design"]):
        key = str(w).strip()
        names = GATES.get(key.lower())
        if names is None:
            hit = [c for c in available if c.lower() == key.lower()]
            if not hit:
                raise InputError(f"--gate = {key!r}: must be design, all or a claim name ({', '.join(available)})")
            names = tuple(hit)
        out.extend(n for n in names if n in available and n not in out)
    return tuple(out)

HYPOTHESES: dict[str, tuple[str, ...]] = {
    "Theorem 1": ("(17), i = 1, 2 on [0, ∞)", "x(0) ∈ C̄ (h1, h2, φ1, ψ1 > 0 at t = 0)", "Assumption 1 (δ0, δ1)"),
    "Theorem 2": ("(28), i = 1, 2 with the smallest admissible m", "(29) certified in an admissible variant",
                  "the certificate's hypotheses (see Certificate)", "Assumption 1 (δ0, δ1)"),
    "Certificate": ("(29) certified in an admissible variant, the written file exactly checked",
                    "sigma-sum: the QP (21) is feasible for all t, so the loop is the PWA system (26)-(27)",
                    "(17), i = 1, 2, for J&R multipliers: σ_i ≥ 0, so Ē_i x̄_i ≥ 0 on Ω_i (interpretations, item 6)"),
    "Simulation": ("the PPMC runs of Cases I-III", "each validation run judged by its own loop's certificate"),
    "Sampled data": ("the sampled-data verdict stage at the gain set's own options",),
}
"""What each claim rests on (the rule's text; the verdict shows each as a part with its status)."""

ADMISSIBLE = ("restricted-jr", "restricted-pd")
"""Variants of (29) whose certificate establishes (29) as Theorem 2 needs it, in the order tried.

Ω0 restricted to x̄0 ∈ R² × {0} (docs/interpretations.md, item 4) with the Johansson–Rantzer
nonnegative-entry or the printed positive-definite multipliers (item 6).  ``literal`` (the
print in R³) cannot hold strictly for any gains; ``common`` (one quadratic V) answers whether
the piecewise form was needed.  Both are tried and reported, neither establishes (29).
"""

INFORMATIONAL = ("literal", "common")
"""Variants of (29) that are solved and shown but never establish a verdict."""

AUTO_ORDER = ADMISSIBLE + INFORMATIONAL
"""The order ``certify --variant auto`` tries the variants in (the first certified one is exported)."""

SIMULATED_CASES = ("I", "II", "III")
"""The paper's cases the Simulation claim is decided on."""


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """One claim (or one sub-row of a claim) with its verdict.

    Attributes
    ----------
    claim : str
        What is claimed, e.g. "Theorem 1" or, for a sub-row, "(17), i = 1".
    status : Status
        holds | fails | not established (| skipped for a sub-row whose stage did not run).
    reason : str
        One sentence: why this status, with the deciding numbers.
    evidence : str
        The margin or witness behind the status (worst row, worst t, spectral radius ...);
        empty when there is none.
    parts : tuple of Verdict
        The sub-rows this verdict combines (each with its own status and evidence).
    """

    claim: str
    status: Status
    reason: str
    evidence: str = ""
    parts: tuple["Verdict", ...] = ()

    @property
    def holds(self) -> bool:
        return self.status is Status.HOLDS

    def to_dict(self) -> dict[str, Any]:
        """Plain data; ``name`` and ``margin`` repeat ``claim`` and ``evidence`` (the names of the JSON contract)."""
        return {
            "name": self.claim,
            "claim": self.claim,
            "status": self.status.value,
            "holds": self.holds,
            "reason": self.reason,
            "margin": self.evidence,
            "evidence": self.evidence,
            "parts": [p.to_dict() for p in self.parts],
        }


@dataclass(frozen=True, kw_only=True)
class Verdicts:
    """The verdicts of one evaluation: the five claims in :data:`CLAIMS` order."""

    items: tuple[Verdict, ...]

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, claim: str) -> Verdict:
        for v in self.items:
            if v.claim == claim:
                return v
        raise KeyError(claim)

    def gated(self, claims: Sequence[str]) -> "Verdicts":
        """The verdicts of the gated claims present here (``--gate``; missing claims are left out)."""
        return Verdicts(items=tuple(v for v in self.items if v.claim in claims))

    def only(self, *claims: str) -> "Verdicts":
        """The verdicts of ``claims`` only (e.g. ``check`` decides Theorems 1 and 2)."""
        return Verdicts(items=tuple(self[c] for c in claims))

    @property
    def status(self) -> Status:
        """HOLDS only if every verdict holds; FAILS if any fails; else NOT_ESTABLISHED."""
        return combine([v.status for v in self.items])

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    def to_dict(self) -> dict[str, Any]:
        return {"verdict": self.status.value, "verdicts": [v.to_dict() for v in self.items]}


@dataclass(frozen=True)
class Missing:
    """A stage result that is not there: the stage was skipped, is unavailable or failed; ``reason`` says which."""

    reason: str


CaseRun = Union["SimulationResult", Missing]
"""The PPMC run of one case, or why there is none."""


def _missing(x: Any) -> bool:
    return x is None or isinstance(x, Missing)


def _why(x: Any, stage: str) -> str:
    return x.reason if isinstance(x, Missing) else f"the {stage} stage was not run"


# --------------------------------------------------------------------------- condition rows


def _rows(cond: "ConditionsReport", *equations: str) -> list["ConditionResult"]:
    return [r for r in cond.rows if r.equation in equations]


def _worst(rows: Sequence["ConditionResult"]) -> "ConditionResult | None":
    """The row that decides: a failing row before an undecided one before a holding one; smallest margin first."""

    def key(r: "ConditionResult") -> tuple[int, float]:
        rank = 0 if r.status is Status.FAILS else 1 if r.status is not Status.HOLDS else 2
        v = r.relative_margin if r.relative_margin is not None else r.margin
        return (rank, float(v) if v is not None and math.isfinite(v) else math.inf)

    return min(rows, key=key) if rows else None


def _label(r: "ConditionResult") -> str:
    return f"{r.equation}{'' if r.i is None else f', i = {r.i}'}"


def _margin_text(r: "ConditionResult | None") -> str:
    if r is None:
        return ""
    parts = [f"margin {fmt(r.margin, 4)}"]
    if r.relative_margin is not None:
        parts.append(f"relative {fmt(r.relative_margin, 3)}")
    if r.worst_t is not None:
        parts.append("as t → ∞" if math.isinf(float(r.worst_t)) else f"at t = {fmt(r.worst_t, 4)} s")
    return f"{_label(r)}: " + ", ".join(parts)


def _row_verdict(r: "ConditionResult") -> Verdict:
    return Verdict(claim=_label(r), status=r.status, reason=r.detail, evidence=_margin_text(r))


_FIX_NAMES = {"delta0_max": "δ0 ≤", "delta1_max": "δ1 ≤", "disturbance_scale_max": "(δ0, δ1) scaled by ≤", "L_min": "L ≥",
              "m_max": "m ≤"}


def _fix_text(rows: Sequence["ConditionResult"]) -> str:
    """The conditions stage's single-parameter limit values for failing rows (the strictest over the rows)."""
    fixes: dict[str, list[float | None]] = {}
    for r in rows:
        for k, v in (r.fix or {}).items():
            fixes.setdefault(k, []).append(v)
    parts = []
    for k, vals in fixes.items():
        if vals and all(v is not None for v in vals):
            v = max(vals) if k == "L_min" else min(vals)  # type: ignore[type-var]
            parts.append(f"{_FIX_NAMES.get(k, k)} {fmt(v, 4)}")
    return " (it would hold with " + " or ".join(parts) + ", others fixed)" if parts else ""


# --------------------------------------------------------------------------- the claims


def theorem1(cond: "ConditionsReport | Missing | None") -> Verdict:
    """Theorem 1: (17) for i = 1, 2 on [0, ∞) and x(0) ∈ C̄ (its hypothesis, strict)."""
    if _missing(cond):
        return Verdict(claim="Theorem 1", status=Status.NOT_ESTABLISHED, reason=_why(cond, "conditions"))
    rows = _rows(cond, "(17)")
    init = _rows(cond, "initial")
    x0_part = Verdict(
        claim="x(0) ∈ C̄ (h1, h2, φ1, ψ1 > 0 at t = 0)",
        status=Status.HOLDS if cond.x0_in_C_bar else Status.NOT_ESTABLISHED,
        reason=("x(0) lies in C̄: Theorem 1 applies from the initial state" if cond.x0_in_C_bar
                else "x(0) lies outside C̄: Theorem 1 does not apply from it"),
        evidence=", ".join(f"{r.name.split(' ')[0]} = {fmt(r.value, 4)}" for r in init),
    )
    parts = (*(_row_verdict(r) for r in rows), x0_part)
    st17 = combine([r.status for r in rows])
    worst = _worst(rows)
    outside = [r for r in init if _outside_envelope(r)]
    if outside and st17 is not Status.FAILS:  # a witness against the conclusion itself, at t = 0
        w = ", ".join(f"{r.name.split(' ')[0]} = {fmt(r.value, 4)}" for r in outside)
        return Verdict(claim="Theorem 1", status=Status.FAILS,
                       reason=f"e(0) is outside the envelope at t = 0 ({w} < 0, exactly): the prescribed performance "
                       f"constraints fail at t = 0 whatever the gains (x(0) ∉ C̄, Theorem 1's hypothesis; (17): "
                       f"{st17.value}).", evidence=f"witness t = 0: {w}", parts=parts)
    if st17 is not Status.HOLDS:
        bad = [r for r in rows if r.status is not Status.HOLDS]
        # "fails" only for a row with a witness; an undecided row is "not established" (three words, three meanings)
        said = [f"(17) {word} for " + ", ".join(f"i = {r.i}" for r in group)
                for word, group in (("fails", [r for r in bad if r.status is Status.FAILS]),
                                    ("is not established", [r for r in bad if r.status is not Status.FAILS])) if group]
        reason = "; ".join(said or ["(17): no rows"]) + "; " + (bad[0].detail if bad else "")
        return Verdict(claim="Theorem 1", status=st17, reason=reason.rstrip("; "), evidence=_margin_text(_worst(bad)), parts=parts)
    if cond.x0_in_C_bar:
        return Verdict(claim="Theorem 1", status=Status.HOLDS,
                       reason="(17) holds for i = 1, 2 on [0, ∞) and the initial state lies in C̄: the envelope is forward "
                       "invariant (given Assumption 1 with the gain set's δ0, δ1).",
                       evidence=_margin_text(worst), parts=parts)
    from ppmc_verify.theory.cbar import value_ok

    detail = ", ".join(f"{r.name.split(' ')[0]} = {fmt(r.value, 4)}" for r in init if r.value is None or not value_ok(r.value))
    return Verdict(claim="Theorem 1", status=Status.NOT_ESTABLISHED,
                   reason="(17) holds for i = 1, 2, but x(0) is outside C̄, so Theorem 1 does not apply from the initial state "
                   "(only Theorem 2's finite-time entry covers it): " + (detail or "no initial-condition rows") + ".",
                   evidence=_margin_text(worst), parts=parts)


def _outside_envelope(r: "ConditionResult") -> bool:
    """An initial row h1(0) or h2(0) that the conditions stage proved negative (its exact value's upper end < 0).

    h1 = e + p1 and h2 = p2 - e: a negative one puts e(0) outside the envelope -p1(0) < e(0) < p2(0).
    φ1(0), ψ1(0) ≤ 0 only take x(0) out of C̄ (Theorem 1's hypothesis): no witness against the envelope.
    """
    if not r.name.startswith(("h1(0)", "h2(0)")) or r.proof_word != "refuted" or r.infimum_enclosure is None:
        return False
    try:
        return float(r.infimum_enclosure[1]) < 0.0
    except ValueError:  # pragma: no cover - the stage writes decimal strings
        return False


def _ms(t: Any) -> str:
    try:
        return f"{float(t) * 1e3:.4g} ms"
    except (TypeError, ValueError):
        return "?"


def loop_hypotheses(cond: "ConditionsReport | Missing | None", variant: str | None) -> tuple[Verdict, ...]:
    """The hypotheses under which a certificate of (29) in ``variant`` speaks about the PPMC loop (rows of ``cond``).

    * sigma-sum (σ1 + σ2 ≥ 0 for all t): the QP (21) is feasible, so (24)-(26) is the loop and (27)
      its augmentation (docs/interpretations.md, item 1);
    * (17) for i = 1, 2 when the multipliers are J&R's (``restricted-jr``): their S-procedure uses
      Ē_i x̄_i ≥ 0 componentwise on Ω_i, whose last row is σ_i ≥ 0 (item 6).  The printed PD
      multipliers need no cell membership.

    Each is a part ``hypothesis …`` with the conditions stage's status and witness; ``()`` when the
    conditions are not available (a PWA system from a file has none).
    """
    if _missing(cond) or variant is None:
        return ()
    need = _rows(cond, "sigma-sum") + (_rows(cond, "(17)") if variant == "restricted-jr" else [])
    out = []
    for r in need:
        where = f"; witness t = {_ms(r.witness_t)}" if r.status is Status.FAILS and r.witness_t is not None else ""
        out.append(Verdict(claim=f"hypothesis {_label(r)}", status=r.status,
                           reason=("σ_i ≥ 0 for the J&R S-procedure cells of (29b)" if r.equation == "(17)" else
                                   "the QP (21) feasible for all t: the loop is the PWA system (26)-(27)") + where,
                           evidence=_margin_text(r)))
    return tuple(out)


def _hypotheses_text(hyps: Sequence[Verdict]) -> str:
    """'(17), i = 2 fails (witness t = 1.622 ms)' for the hypotheses that do not hold; '' when all hold."""
    bad = [h for h in hyps if h.status is not Status.HOLDS]
    return "; ".join(f"{h.claim.removeprefix('hypothesis ')} {h.status.value}"
                     + (f" ({h.reason.split('; ', 1)[1]})" if "; witness" in h.reason else "") for h in bad)


def lmi_29(results: "Mapping[str, SynthesisResult] | None",
           conditions: "ConditionsReport | Missing | None" = None) -> Verdict:
    """(29) from the LMI stage's results per variant: holds iff an :data:`ADMISSIBLE` variant is certified.

    A :class:`~ppmc_verify.lmi.synthesis.SynthesisResult` holds only after solver status
    'optimal' and a passed exact re-check (synthesis refuses everything else).  With
    ``conditions`` (Theorem 2's use) a certified variant counts only with its
    :func:`loop_hypotheses`: the first certified variant whose hypotheses hold decides.
    """
    if not results:
        return Verdict(claim="(29)", status=Status.NOT_ESTABLISHED, reason="the LMIs (29) were not solved")
    certified = [v for v in ADMISSIBLE if v in results and results[v].status is Status.HOLDS]
    usable = [v for v in certified if not _hypotheses_text(loop_hypotheses(conditions, v))]
    if certified and not usable:
        v = certified[0]
        return Verdict(claim="(29)", status=Status.NOT_ESTABLISHED,
                       reason=f"certified by {', '.join(certified)}, but the hypothesis "
                       f"{_hypotheses_text(loop_hypotheses(conditions, v))} for the loop",
                       evidence=f"normalised margin {fmt(results[v].margin, 3)}", parts=loop_hypotheses(conditions, v))
    if certified:
        certified = usable
        r = results[certified[0]]
        return Verdict(claim="(29)", status=Status.HOLDS, reason=f"certified by {certified[0]} ({r.message})",
                       evidence=f"normalised margin {fmt(r.margin, 3)}")
    if any(v in results and results[v].status is Status.NOT_ESTABLISHED for v in ADMISSIBLE) or not any(v in results for v in ADMISSIBLE):
        return Verdict(claim="(29)", status=Status.NOT_ESTABLISHED,
                       reason="no admissible variant certified; a solve gave no usable answer")
    return Verdict(claim="(29)", status=Status.FAILS, reason="no admissible variant is feasible: " + "; ".join(
        f"{v}: {results[v].message}" for v in ADMISSIBLE if v in results))


def certificate(outcome: "CertifyOutcome | Missing | None", *, admissible: Sequence[str] | None = ADMISSIBLE,
                conditions: "ConditionsReport | Missing | None" = None) -> Verdict:
    """Certificate: a certificate of (29) in an admissible variant whose written file passed the exact check,
    and the hypotheses under which it speaks about the loop (:func:`loop_hypotheses`).

    ``admissible=None`` for a PWA system from a file, where every variant's LMIs are the claim.
    ``conditions``: the conditions stage's report; default the one the certify stage carries
    (``outcome.conditions``).  A hypothesis that does not hold leaves the claim *not established*
    (the certificate stays valid for the PWA system (27); a failed hypothesis is no witness that
    the loop misbehaves), named in the reason and as a part.
    """
    if _missing(outcome):
        return Verdict(claim="Certificate", status=Status.NOT_ESTABLISHED, reason=_why(outcome, "certificate"))
    cert = outcome.certificate
    evidence = ""
    if cert is not None:
        ub = cert.data.get("ultimate_bound") or {}
        evidence = f"normalised margin {fmt(cert.data.get('normalised_margin'), 3)}"
        if "e_bound_rad" in ub:
            evidence += f"; ultimate bound |e| ≤ {fmt(ub['e_bound_rad'], 3)} rad"
    checked = outcome.check is not None and outcome.check.success
    check_part = Verdict(
        claim="exact check of the written certificate",
        status=(Status.HOLDS if checked else Status.NOT_ESTABLISHED if outcome.check is None else Status.FAILS),
        reason="no certificate to check" if outcome.check is None else outcome.check.message,
    )
    solve_parts = tuple(Verdict(claim=f"(29), {v}", status=r.status, reason=r.message,
                                evidence="" if r.margin is None else f"normalised margin {fmt(r.margin, 3)}")
                        for v, r in outcome.results.items())
    cond = conditions if conditions is not None else getattr(outcome, "conditions", None)
    hyps = loop_hypotheses(cond, outcome.variant) if admissible is not None else ()
    parts = (*solve_parts, check_part, *hyps)
    if outcome.status is Status.HOLDS and checked:
        if admissible is not None and outcome.variant not in admissible:
            return Verdict(claim="Certificate", status=Status.NOT_ESTABLISHED,
                           reason=f"the {outcome.variant} certificate passed the exact check, but that variant does not establish "
                           f"(29) (admissible: {', '.join(admissible)}).", evidence=evidence, parts=parts)
        bad = _hypotheses_text(hyps)
        if bad:
            return Verdict(claim="Certificate", status=Status.NOT_ESTABLISHED,
                           reason=f"LMIs (29) certified ({outcome.variant}) and the written certificate passed the exact "
                           f"rational check: it is valid for the PWA system (27); but its hypothesis {bad}, so where it fails "
                           "the closed loop is not covered by the certificate and the ultimate bound is not established "
                           "for the loop.", evidence=evidence.replace("ultimate bound", "ultimate bound of (27), not the loop's"),
                           parts=parts)
        return Verdict(claim="Certificate", status=Status.HOLDS,
                       reason=f"LMIs (29) certified ({outcome.variant}) and the written certificate passed the exact rational check.",
                       evidence=evidence, parts=parts)
    status = outcome.status if outcome.status is not Status.HOLDS else Status.NOT_ESTABLISHED
    return Verdict(claim="Certificate", status=status, reason=str(outcome.message), evidence=evidence, parts=parts)


def theorem2(cond: "ConditionsReport | Missing | None", cert29: Verdict) -> Verdict:
    """Theorem 2: (28) for i = 1, 2 with the smallest admissible m, and (29) certified (``cert29``).

    ``cert29`` is :func:`certificate` (report, certify) or :func:`lmi_29` (check).
    """
    if _missing(cond):
        return Verdict(claim="Theorem 2", status=Status.NOT_ESTABLISHED, reason=_why(cond, "conditions"),
                       parts=(Verdict(claim="(29)", status=cert29.status, reason=cert29.reason, evidence=cert29.evidence),))
    rows = _rows(cond, "(28)")
    st28 = combine([r.status for r in rows])
    worst = _worst(rows)
    parts = (*(_row_verdict(r) for r in rows),
             Verdict(claim="(29)", status=cert29.status, reason=cert29.reason, evidence=cert29.evidence))
    if st28 is Status.FAILS:
        bad = [r for r in rows if r.status is Status.FAILS]
        return Verdict(claim="Theorem 2", status=Status.FAILS,
                       reason="(28) fails for " + ", ".join(f"i = {r.i}" for r in bad)
                       + f" with the smallest admissible m = {fmt(cond.m, 4)}" + _fix_text(bad)
                       + f"; certificate for (29): {cert29.status.value}.",
                       evidence=_margin_text(_worst(bad)), parts=parts)
    if cert29.status is not Status.HOLDS:
        return Verdict(claim="Theorem 2", status=Status.FAILS if cert29.status is Status.FAILS else Status.NOT_ESTABLISHED,
                       reason=f"(28) {st28.value}; the certificate of (29) does not establish it ({cert29.status.value}): "
                       f"{cert29.reason}",
                       evidence=_margin_text(worst), parts=parts)
    if st28 is Status.HOLDS:
        return Verdict(claim="Theorem 2", status=Status.HOLDS,
                       reason="(28) holds for i = 1, 2 on [0, ∞) and the LMIs (29) have an exactly checked certificate "
                       "(given Assumption 1 with the gain set's δ0, δ1).", evidence=_margin_text(worst), parts=parts)
    return Verdict(claim="Theorem 2", status=Status.NOT_ESTABLISHED, reason=f"(28): {st28.value}",
                   evidence=_margin_text(worst), parts=parts)


def validation_rule(statuses: Sequence[Status]) -> Status:
    """The validation part of the Simulation claim (issue 12): each loop judged by its own certificate.

    Fails if any part fails (a replayable run), holds only if every part holds, else not established:
    "all must hold", :func:`ppmc_verify.status.combine`."""
    return combine(statuses)


def simulation(ppmc_runs: "Mapping[str, CaseRun] | Missing | None",
               validation: "ValidationResult | Missing | None" = None,
               sampled_validation: "SampledValidation | Missing | None" = None) -> Verdict:
    """Simulation: the PPMC in each case never diverges, enters the envelope and never leaves it after entry.

    The validation part (issue 12) judges each loop by its own certificate: ``validation`` the
    continuous-time certificate (LMIs (29)) on continuous-loop runs, ``sampled_validation`` the
    discrete-time certificate of the gain set's own options on sampled-loop runs.  Each is ``None``
    when it was not asked for (no certificate, or skipped) -- then it does not enter the verdict; a
    :class:`Missing` when it was asked for but did not produce a result -- then the verdict is not
    established; a result -- then it must hold too (:func:`validation_rule`).
    """
    from ppmc_verify.sim.simulate import envelope_clearance

    if _missing(ppmc_runs):
        return Verdict(claim="Simulation", status=Status.NOT_ESTABLISHED, reason=_why(ppmc_runs, "simulation"))
    problems: list[str] = []
    missing: list[str] = []
    assumption: list[str] = []
    worst: tuple[float, str] | None = None
    parts: list[Verdict] = []
    for case, r in ppmc_runs.items():
        if isinstance(r, Missing):
            missing.append(f"Case {case}: {r.reason}")
            parts.append(Verdict(claim=f"Case {case}", status=Status.NOT_ESTABLISHED, reason=r.reason))
            continue
        m = r.metrics
        if m is None:  # a run without metrics decides nothing
            missing.append(f"Case {case}: no metrics ({r.message})")
            parts.append(Verdict(claim=f"Case {case}", status=Status.NOT_ESTABLISHED, reason=f"no metrics: {r.message}"))
            continue
        problem = None
        if m.diverged:
            problem = f"diverged at t = {fmt(m.diverged_at)} s"
        elif m.first_entry_time is None and not m.starts_inside:
            problem = "never entered the envelope"
        elif m.violation_fraction > 0:
            problem = f"left the envelope ({fmt(m.violation_fraction, 3)} of samples, worst {fmt(m.max_violation, 3)} rad)"
        c = envelope_clearance(r)
        if c is not None and (worst is None or c < worst[0]):
            worst = (c, case)
        if not (m.d_within_delta0 and m.d_dot_within_delta1):
            assumption.append(case)
        if problem:
            problems.append(f"Case {case}: {problem}")
        parts.append(Verdict(claim=f"Case {case}", status=Status.FAILS if problem else Status.HOLDS,
                             reason=problem or "entered the envelope and never left it after entry",
                             evidence=f"min envelope clearance {fmt(c, 4)} rad"))
    evidence = f"min envelope clearance {fmt(worst[0], 4)} rad (Case {worst[1]})" if worst else ""
    a_note = f" Assumption 1 (|d| ≤ δ0, |ḋ| ≤ δ1) was exceeded in Case(s) {', '.join(assumption)}." if assumption else ""
    vals: list[tuple[Status, str]] = []
    for label, v in (("continuous loop, continuous-time certificate", validation),
                     ("sampled loop, discrete-time certificate", sampled_validation)):
        if isinstance(v, Missing):
            vals.append((Status.NOT_ESTABLISHED, f"{label}: not available ({v.reason})"))
        elif v is not None:
            vals.append((v.status, f"{label}: {v.message}"))
    val: tuple[Status, str] | None = None
    if vals:
        val = (validation_rule([st for st, _ in vals]), "; ".join(f"{m} [{st.value}]" for st, m in vals))
        for st, m in vals:
            parts.append(Verdict(claim="validation by simulation, " + m.split(":", 1)[0], status=st,
                                 reason=m.split(":", 1)[1].strip()))
    ptuple = tuple(parts)
    if problems:
        return Verdict(claim="Simulation", status=Status.FAILS, reason="PPMC: " + "; ".join(problems) + "." + a_note,
                       evidence=evidence, parts=ptuple)
    if missing:
        return Verdict(claim="Simulation", status=Status.NOT_ESTABLISHED, reason="PPMC runs missing: " + "; ".join(missing),
                       evidence=evidence, parts=ptuple)
    if val is not None and val[0] is not Status.HOLDS:
        return Verdict(claim="Simulation", status=val[0],
                       reason="PPMC kept the envelope in Cases I–III, but certificate validation: " + val[1] + a_note,
                       evidence=evidence, parts=ptuple)
    extra = f" Certificate validation: {val[1]}" if val is not None else ""
    return Verdict(claim="Simulation", status=Status.HOLDS,
                   reason="PPMC in Cases I–III (sampled-data, true inertia, saturation): no divergence, envelope entered and "
                   "never left after entry." + a_note + extra, evidence=evidence, parts=ptuple)


def sampled_rule(certified: bool, counterexample: bool) -> Status:
    """The Sampled-data rule (issue 12): fails with a verified counterexample (a periodic orbit other than the
    equilibrium, replayable), holds with a discrete-time certificate that passed the exact check, else not
    established.  A verified orbit outvotes a certificate (which proves convergence only on its own domain)."""
    return from_evidence(proved=bool(certified), refuted=bool(counterexample))


def _sampled_status(r: Any) -> Status:
    """:func:`sampled_rule` on one option set's SampledResult: only an exactly checked certificate proves, only a
    verified orbit or escape (``counterexample["verified"]``) refutes."""
    if getattr(r, "model_gap", None):  # the map is not the loop as it runs: its evidence decides nothing
        return Status.NOT_ESTABLISHED
    cx = r.counterexample
    return sampled_rule(bool(r.check is not None and r.check.success and r.certificate is not None),
                        cx is not None and bool(cx.get("verified")))


def _mode_info(res: Any) -> tuple[Verdict, ...]:
    if _missing(res) or res is None:
        return ()
    full = [r for r in res.rows if r.configuration == "full"]
    return tuple(Verdict(claim=f"{r.mode} mode, full implementation (information)", status=Status.SKIPPED,
                         reason="per-mode spectral radius: neither a proof nor a counterexample for the switched loop",
                         evidence=f"spectral radius {fmt(r.spectral_radius, 5)}, critical period {fmt(r.critical_period, 4)} s")
                 for r in full)


def sampled_data(res: "SampledDataResult | Missing | None", verdict_sets: Any = None) -> Verdict:
    """Sampled data: the sampled-data verdict stage (``verdict_sets``: (name, SampledResult) per option set,
    the gain set's own options first) under :func:`sampled_rule`; the per-mode radii of ``res`` are information."""
    info = _mode_info(res)
    if _missing(verdict_sets) or not verdict_sets:
        why = _why(verdict_sets, "sampled verdict") if _missing(verdict_sets) else "the sampled-data verdict stage did not run"
        return Verdict(claim=SAMPLED_STABILITY, status=Status.NOT_ESTABLISHED,
                       reason=f"{why}; per-mode spectral radii are neither a proof nor a counterexample", parts=info)
    name, first = verdict_sets[0]
    cx = first.counterexample
    status = _sampled_status(first)
    if cx is not None:
        evidence = (f"{cx['kind']}, period {cx['period']}, |e| <= {fmt(cx['amplitude']['e'], 3)} rad, |i| <= "
                    f"{fmt(cx['amplitude']['current'], 3)} A, {'inside' if cx['inside_envelope'] else 'not inside'} the envelope")
    elif first.roa_level is not None:
        evidence = f"discrete certificate, roa_level {fmt(first.roa_level, 3)} in its box"
    else:
        evidence = ""
    parts = tuple(Verdict(claim=n, status=_sampled_status(r), reason=str(r.message)) for n, r in verdict_sets) + info
    return Verdict(claim=SAMPLED_STABILITY, status=status, reason=f"{name}: {first.message}", evidence=evidence,
                   parts=parts)


def performance(res: Any) -> Verdict:
    """Prescribed performance (DSP rate): the :class:`~ppmc_verify.sampled.performance.PerformanceResult` of the
    gain set's own options (issue 22).  fails only with its verified counterexample, holds only with a certificate
    that passed the exact check; the actuator authority is a sub-row (by name)."""
    if _missing(res) or res is None:
        why = _why(res, "prescribed performance") if _missing(res) else "the prescribed-performance stage did not run"
        return Verdict(claim=PERFORMANCE, status=Status.NOT_ESTABLISHED, reason=why)
    cx = res.counterexample
    cert = res.certificate
    # proved: a certificate whose exact check passed AND that covers the claim (all t >= 0: the invariant set and
    # the transient); a checked invariant set alone is a partial proof
    status = from_evidence(proved=bool(cert is not None and cert.get("valid") is True
                                       and cert.get("covers") == "all t >= 0"),
                           refuted=bool(cx is not None and cx.get("verified")))
    a = res.authority
    parts = (Verdict(claim="actuator authority", status=Status.HOLDS if a.holds else Status.FAILS, reason=a.message,
                     evidence=f"b_true i_max = {fmt(a.b_i_max, 6)} vs delta0 = {fmt(a.worst_load, 6)} rad/s^2"),)
    evidence = ("" if cx is None else f"envelope violation under a load in W: e(t) outside from t* = {fmt(cx['t_star'], 6)} s"
                f" (simulated exit at {fmt(cx['t_exit'], 5)} s)")
    return Verdict(claim=PERFORMANCE, status=status, reason=res.reason, evidence=evidence, parts=parts)


def evaluate(
    *,
    conditions: "ConditionsReport | Missing | None",
    certify: "CertifyOutcome | Missing | None" = None,
    lmi: "Mapping[str, SynthesisResult] | None" = None,
    ppmc_runs: "Mapping[str, CaseRun] | Missing | None" = None,
    validation: "ValidationResult | Missing | None" = None,
    sampled: "SampledDataResult | Missing | None" = None,
    sampled_verdicts: Any = None,
    sampled_validation: "SampledValidation | Missing | None" = None,
    performance_result: Any = None,
) -> Verdicts:
    """All five verdicts from typed stage results (``None`` or :class:`Missing` for a stage that did not run).

    Parameters
    ----------
    conditions
        :func:`ppmc_verify.theory.conditions.check_conditions` of the gain set.
    certify
        The certify stage's outcome (:class:`~ppmc_verify.pipeline.certify.CertifyOutcome`);
        decides the Certificate claim and (29) for Theorem 2.
    lmi
        The LMI stage's results per variant (:func:`ppmc_verify.lmi.certify_variants`);
        used for (29) when there is no ``certify`` outcome (``ppmc-verify check``).
    ppmc_runs
        Case -> the PPMC :class:`~ppmc_verify.sim.simulate.SimulationResult` (or a Missing).
    validation
        The continuous-time certificate's validation on continuous-loop runs (see :func:`simulation`).
    sampled_validation
        The discrete-time certificate's validation on sampled-loop runs (see :func:`simulation`).
    sampled
        :func:`ppmc_verify.sampled.modes.sampled_data_analysis` of the gain set (per-mode radii, information).
    sampled_verdicts
        :func:`ppmc_verify.pipeline.sampled.analyse_option_sets` ((name, SampledResult), own options first):
        decides Sampled stability (at rest).
    performance_result
        :func:`ppmc_verify.sampled.performance.analyse_performance` of the gain set's own options: decides
        Prescribed performance (DSP rate).
    """
    cert = certificate(certify, conditions=conditions) if not _missing(certify) or lmi is None else None
    cert29 = cert if cert is not None else lmi_29(lmi, conditions)
    if cert is None:
        cert = Verdict(claim="Certificate", status=Status.NOT_ESTABLISHED,
                       reason="no certificate file was produced (the LMIs were solved without export)")
    return Verdicts(items=(
        performance(performance_result),
        theorem1(conditions),
        theorem2(conditions, cert29),
        cert,
        simulation(ppmc_runs, validation, sampled_validation),
        sampled_data(sampled, sampled_verdicts),
    ))


# --------------------------------------------------------------------------- a checked file, and exit codes


def from_check(result: "CheckResult", *, claim: str = "Certificate") -> Verdicts:
    """The verdict of the trusted checker on one file (:class:`ppmc_verify.checker.result.CheckResult`).

    HOLDS when every exact check passed; FAILS when one failed -- the checker names the check and,
    where there is one, an exact witness (a point or vector in rationals), so the refutation
    replays; anything else (a result without a status) is NOT_ESTABLISHED.  Each check is a part.
    """
    st = result.status if result.status in (Status.HOLDS, Status.FAILS) else Status.NOT_ESTABLISHED
    evidence = ""
    if st is Status.FAILS:
        evidence = f"first failing check: {result.failing}" if result.failing else ""
        if result.witness:
            evidence += f"; witness {', '.join(result.witness[:4])}{' …' if len(result.witness) > 4 else ''}"
        if result.min_eigenvalue is not None:
            evidence += f"; min eigenvalue {fmt(result.min_eigenvalue, 4)}"
    parts = tuple(Verdict(claim=c.name, status=Status.HOLDS if c.passed else Status.FAILS, reason=c.detail)
                  for c in result.checks)
    reason = result.message + (f" -- {result.subject}" if result.subject else "")
    return Verdicts(items=(Verdict(claim=claim, status=st, reason=reason, evidence=evidence.lstrip("; "), parts=parts),))


EXIT_HOLDS, EXIT_NOT_HOLDS = 0, 1
"""The exit codes a decision sets (bad input is 2, an internal error 3: the CLI's, not a verdict's)."""


def _status_of(x: "Status | Verdict | Verdicts") -> Status:
    return x if isinstance(x, Status) else x.status


def exit_code(*decided: "Status | Verdict | Verdicts", refutable: Sequence["Status | Verdict | Verdicts"] = ()) -> int:
    """0 iff every ``decided`` claim holds and no ``refutable`` evidence fails, else 1.

    ``decided``: what the command decides (``check``: both theorems; ``report``: all five claims;
    ``certify``: the Certificate claim; ``check-cert``: :func:`from_check`).  ``refutable``:
    evidence that can only take the exit code to 1 (``check-cert --simulate``: a contradiction
    found by the re-run, a replayable run; a re-run that decided nothing leaves the exit code alone).
    With nothing decided the exit code is 1: nothing holds.
    """
    holds = bool(decided) and combine([_status_of(d) for d in decided]) is Status.HOLDS
    refuted = any(_status_of(r) is Status.FAILS for r in refutable)
    return EXIT_HOLDS if holds and not refuted else EXIT_NOT_HOLDS


__all__ = [
    "ADMISSIBLE",
    "AUTO_ORDER",
    "CLAIMS",
    "PERFORMANCE",
    "SAMPLED_STABILITY",
    "GATES",
    "resolve_gates",
    "performance",
    "EXIT_HOLDS",
    "EXIT_NOT_HOLDS",
    "HYPOTHESES",
    "INFORMATIONAL",
    "Missing",
    "SIMULATED_CASES",
    "Verdict",
    "Verdicts",
    "certificate",
    "evaluate",
    "exit_code",
    "from_check",
    "loop_hypotheses",
    "lmi_29",
    "sampled_data",
    "simulation",
    "validation_rule",
    "theorem1",
    "theorem2",
]
