"""Run every stage of the pipeline for one gain set: the typed results the verdicts and the report read.

:func:`run_pipeline` runs the stages of :data:`STAGES` (one table: name, the function that gives
the stage's result, and the work it starts early in worker processes) and returns a frozen
:class:`PipelineRun`: one typed field per stage result, ``None`` when the stage produced nothing,
and a :class:`StageRecord` per stage saying how it went (ok / skipped / failed, seconds, message).
A failing stage never stops the others: its exception becomes the record's message, and
:meth:`PipelineRun.missing` hands the verdicts a :class:`~ppmc_verify.verdicts.Missing` with that reason.

Orchestration only: the stage math is in its stage (theory/, pipeline/certify.py, sim/, sampled/),
the verdicts in :mod:`ppmc_verify.verdicts`, the presentation in :mod:`ppmc_verify.report`.  The
stages that do not depend on each other (Cases I–III, the sampled verdict and critical rate of each
option set, the implementation variants, both validations) run in forked workers
(:mod:`ppmc_verify.pipeline.workers`) while this process runs the others in table order; a task gives
the same result wherever it runs.  With :mod:`ppmc_verify.pipeline.cache` the results of a stage are
taken from the user's cache when the same gain set, options and tool version computed them before.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any


from ppmc_verify.errors import InputError
from ppmc_verify.pipeline import stagecache as sc
from ppmc_verify.pipeline.workers import Task, Workers
from ppmc_verify.sim.portrait import PhasePortrait, phase_portrait
from ppmc_verify.sim.variants import CONTINUOUS_CASE, VARIANT_CASES, VariantRun, implementation_variants
from ppmc_verify.status import StageOutcome
from ppmc_verify.theory.gainset import GainSet, load_gainset
from ppmc_verify.theory.model import Model, build_model
from ppmc_verify.verdicts import SIMULATED_CASES, Missing, Verdicts, evaluate

if TYPE_CHECKING:  # pragma: no cover
    from ppmc_verify.pipeline.certify import CertifyOutcome
    from ppmc_verify.sim.fidelity import FidelityStudies
    from ppmc_verify.sampled.modes import SampledDataResult
    from ppmc_verify.sim.scenarios import Scenario
    from ppmc_verify.sim.simulate import SimulationResult
    from ppmc_verify.sim.validate import ValidationResult
    from ppmc_verify.theory.closedloop import ClosedLoop
    from ppmc_verify.theory.conditions import ConditionsReport
    from ppmc_verify.theory.derivation import Derivation

CONTROLLERS = ("baseline", "ppmc", "ppc")


@dataclass(frozen=True, kw_only=True)
class StageRecord:
    """How one stage went: ``ok``, ``skipped`` (on request or for want of an input) or ``failed`` (the message says why)."""

    name: str
    outcome: StageOutcome  # the words and their translation: ppmc_verify/status.py (STAGE_WORDS)
    seconds: float
    message: str = ""


@dataclass(frozen=True, kw_only=True)
class CaseRuns:
    """The runs of one scenario: controller -> SimulationResult, or the error message of a failed run."""

    case: str
    scenario: "Scenario"
    runs: Mapping[str, "SimulationResult"]
    errors: Mapping[str, str]



@dataclass(frozen=True, kw_only=True)
class PipelineRun:
    """Every stage result of one pipeline run (``None``: the stage produced nothing; see :attr:`records`)."""

    gainset: GainSet
    model: Model
    source: str
    duration_scale: float
    records: tuple[StageRecord, ...]
    conditions: "ConditionsReport | None" = None
    derivation: "Derivation | None" = None
    closed_loop: "ClosedLoop | None" = None
    certify: "CertifyOutcome | None" = None
    lmi_eigenvalues: Mapping[str, float] | None = None
    """Smallest eigenvalue of every LMI block of the certificate (floats of the checker's exact blocks)."""
    simulation: Mapping[str, CaseRuns] | None = None
    sampled: "SampledDataResult | None" = None
    performance: Any = None
    """:class:`~ppmc_verify.sampled.performance.PerformanceResult` of the gain set's own options (issue 22)."""
    performance_sets: tuple[tuple[str, Any], ...] | None = None
    """(option set names, PerformanceResult): the own options first, then the paper's backward-difference and
    one-sample-delay sets (without margins) unless they are the own loop."""
    sampled_verdicts: Any = None
    """(name, :class:`~ppmc_verify.sampled.analysis.SampledResult`) per implementation option set (own options first)."""
    validation: "ValidationResult | None" = None
    """The continuous-time certificate judged on continuous-loop runs (:func:`~ppmc_verify.sim.validate.validate_certificate`)."""
    sampled_validation: Any = None
    """The own options' discrete certificate judged on sampled-loop runs (:class:`~ppmc_verify.sim.validate.SampledValidation`;
    a :class:`Missing` when it could not run)."""
    model_gap: "ValidationResult | None" = None
    """The sampled Cases I–III judged against the continuous certificate: the gap between the two models (information)."""
    variants: Mapping[str, tuple[VariantRun, ...]] | None = None
    ppc_derivation: Mapping[str, Any] | None = None
    portrait: PhasePortrait | None = None
    fidelity: "FidelityStudies | None" = None
    """Observer options against the continuous loop, sensitivity table, Assumption 1 (sim.fidelity)."""
    certificate_file: str | None = None
    certificate_json: str | None = field(default=None, repr=False)
    """The certificate file's text, with the validation block when validation ran; None without a certificate."""

    def record(self, name: str) -> StageRecord:
        for r in self.records:
            if r.name == name:
                return r
        return StageRecord(name=name, outcome="skipped", seconds=0.0, message="stage was not run")

    def missing(self, name: str) -> Missing:
        """Why stage ``name`` has no result, for the verdicts."""
        rec = self.record(name)
        word = {"skipped": "skipped", "failed": "failed"}.get(rec.outcome, rec.outcome)
        return Missing(f"{name} stage {word}: {rec.message}")

    def result_or_missing(self, name: str, value: Any) -> Any:
        return value if value is not None else self.missing(name)

    @property
    def ok_stages(self) -> frozenset[str]:
        return frozenset(r.name for r in self.records if r.outcome == "ok")

    def verdicts(self) -> Verdicts:
        """The five verdicts of this run (:func:`ppmc_verify.verdicts.evaluate`)."""
        runs: Any = self.missing("simulation")
        if self.simulation is not None:
            runs = {case: (cr.runs["ppmc"] if "ppmc" in cr.runs else Missing(cr.errors.get("ppmc", "no PPMC run")))
                    for case, cr in self.simulation.items()}
        validation: Any = None  # not asked for: no certificate, or skipped
        if self.validation is not None:
            validation = self.validation
        elif self.record("validation").outcome == "failed":
            validation = self.missing("validation")
        sval: Any = self.sampled_validation
        if sval is None and self.record("validation").outcome == "failed":
            sval = self.missing("validation")
        return evaluate(
            sampled_validation=sval,
            conditions=self.result_or_missing("conditions", self.conditions),
            certify=self.result_or_missing("certificate", self.certify),
            ppmc_runs=runs,
            validation=validation,
            sampled=self.result_or_missing("sampled data", self.sampled),
            sampled_verdicts=self.result_or_missing("sampled verdict", self.sampled_verdicts),
            performance_result=self.result_or_missing("prescribed performance", self.performance),
        )


# --------------------------------------------------------------------------- worker tasks (top level: picklable)


def certificate_json(outcome: "CertifyOutcome | None", validation: "ValidationResult | None" = None) -> str | None:
    """The certificate file text of a certify outcome, with the validation-by-simulation block when it ran.

    None when there is no certificate.  The validation block is the optional ``validation``
    key of the certificate format (not covered by the exact check; ``check-cert`` shows it).
    """
    if outcome is None or outcome.certificate is None:
        return None
    cert = outcome.certificate
    if validation is not None:
        cert = cert.with_validation(validation.to_dict())
    return cert.to_json()


def _timed(fn: Callable[..., Any], *args: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    return fn(*args), time.perf_counter() - t0


def _simulate_group(gs: GainSet, pairs: tuple[tuple[str, str], ...], duration_scale: float) -> list[tuple[str, str, Any, str | None]]:
    """Run (case, controller) pairs of the built-in cases; (case, controller, result or None, error or None).

    A PPC run also returns the re-derivation report of (31) (cached in the process by the PPC
    runs, so nearly free).
    """
    from ppmc_verify.sim.scenarios import builtin_case
    from ppmc_verify.sim.simulate import simulate

    out: list[tuple[str, str, Any, str | None]] = []
    for case, ctrl in pairs:
        scn = builtin_case(case)
        try:
            out.append((case, ctrl, simulate(gs, scn, ctrl, duration=scn.duration * duration_scale), None))
        except Exception as exc:  # one failed run is reported in its case, the others still shown
            out.append((case, ctrl, None, f"{type(exc).__name__}: {exc}"))
    if any(ctrl == "ppc" for _, ctrl in pairs):
        try:
            from ppmc_verify.theory.ppc_derivation import ppc_derivation_report

            out.append(("*", "ppc-derivation", ppc_derivation_report(), None))
        except Exception as exc:
            out.append(("*", "ppc-derivation", None, f"{type(exc).__name__}: {exc}"))
    return out


def _validate_task(cert_data: dict[str, Any], gs: GainSet, spread_duration: float, part: int | None = None) -> Any:
    """The continuous-time certificate judged on continuous-loop runs (the loop (27) it certifies).
    ``part`` 0: Cases I–III, 1: the initial-state spreads (about equal cost), None: all."""
    from ppmc_verify.sim.validate import validate_certificate, validation_runs
    from ppmc_verify.theory.gainset import PmsmPlant

    runs = None
    if part is not None and isinstance(gs.plant, PmsmPlant):
        runs = [r for r in validation_runs(gs, spread_duration=spread_duration) if r[0].startswith("case ") == (part == 0)]
    return validate_certificate(cert_data, gs, continuous=True, spread_duration=spread_duration, runs=runs)


def validate_continuous(cert: Any, gs: GainSet, *, spread_duration: float = 3.0, workers: int | None = None,
                        cache: bool = False) -> Any:
    """:func:`~ppmc_verify.sim.validate.validate_certificate` on the continuous loop, its runs split over the
    workers (Cases I–III | the spreads) and combined (:func:`~ppmc_verify.sim.validate.combine_validations`):
    the same runs, rows and judgement as one call, in about half the time on two cores.  With ``cache`` the
    result of an earlier validation of the same certificate and run length (``certify`` or ``report``) is taken
    from the results cache, and a new one stored."""
    from ppmc_verify.pipeline.cache import ResultsCache
    from ppmc_verify.sim.validate import ValidationResult, combine_validations

    data = cert.data if hasattr(cert, "data") else cert
    store = ResultsCache() if cache else None
    key = _validation_key(data, spread_duration)
    hit = sc.load(store, gs, "validation", key, ValidationResult)
    if hit is not None:
        return hit
    with Workers(workers) as pool:
        tasks = [pool.submit(_validate_task, data, gs, spread_duration, part) for part in (0, 1)]
        out = combine_validations([t.result() for t in tasks], gs)
    sc.store(store, gs, "validation", key, out)
    return out


SAMPLED_VALIDATION_DURATION = 1.0
"""Duration [s] of each sampled-loop validation run (not scaled: convergence to |e| <= 1e-6 rad must be reachable)."""

SAMPLED_SEARCH = {"starts": 60, "steps": 1500}
"""The counterexample-search budget of the sampled verdict per option set."""


def _validate_sampled_task(gs: GainSet, certificate: dict[str, Any] | None) -> Any:
    """The gain set's own options' discrete certificate judged on sampled-loop runs."""
    from ppmc_verify.sampled.validate import validate_sampled
    from ppmc_verify.theory.implementation import options_for

    return validate_sampled(gs, options_for(gs), certificate, duration=SAMPLED_VALIDATION_DURATION)


def _validate_sampled_after(analysed: tuple[Any, float], gs: GainSet, cache: Any = None) -> tuple[Any, float]:
    """The own options' sampled-loop validation (taken from / stored in the results cache when ``cache``)."""
    from ppmc_verify.sampled.validate import SampledValidation

    def go() -> Any:
        key = _sval_key(analysed[0])
        hit = sc.load(cache, gs, "sampled validation", key, SampledValidation)
        if hit is None:
            hit = _validate_sampled_task(gs, analysed[0].certificate)
            sc.store(cache, gs, "sampled validation", key, hit)
        return hit

    return _timed(go)


def _analyse_set(gs: GainSet, opts: Any, cache: Any = None) -> tuple[Any, float]:
    """The sampled verdict of one option set (:func:`~ppmc_verify.sampled.analysis.analyse_sampled`); with ``cache``
    an earlier result whose certificate passes the exact check again (:func:`~.stagecache.recheck_sampled`, here in
    the worker) is taken instead, and a computed one stored."""
    from ppmc_verify.sampled.analysis import SampledResult, analyse_sampled

    def go() -> Any:
        hit = sc.load(cache, gs, "sampled verdict", _sampled_key(opts), SampledResult, sc.recheck_sampled)
        if hit is None:
            hit = analyse_sampled(gs, opts, **SAMPLED_SEARCH)
            sc.store(cache, gs, "sampled verdict", _sampled_key(opts), hit)
        return hit

    return _timed(go)


def _rate_set(analysed: tuple[Any, float], gs: GainSet, name: str, kw: Any, cache: Any = None) -> tuple[Any, float]:
    """The critical-rate bracket of one option set: :func:`~ppmc_verify.pipeline.sampled.add_critical_rates` of that
    set alone (``kw`` None: the gain set's own options); with ``cache`` an earlier bracket of the same options."""
    from dataclasses import replace

    from ppmc_verify.pipeline.sampled import add_critical_rates
    from ppmc_verify.sampled.analysis import CriticalRate
    from ppmc_verify.theory.implementation import options_for

    res = analysed[0]
    key = _sampled_key(options_for(gs, **(kw or {})))
    cr = sc.load(cache, gs, "critical rates", key, CriticalRate)
    if cr is not None:  # as with_critical_rate combines them
        return replace(res, critical_rate=cr, seconds=res.seconds + cr.seconds), 0.0
    sets, own = (((name, kw),), False) if kw is not None else ((), True)
    out = _timed(lambda: add_critical_rates(gs, [(name, res)], sets, own_first=own)[0][1])
    sc.store(cache, gs, "critical rates", key, out[0].critical_rate)
    return out


def _sampled_key(o: Any) -> dict[str, Any]:
    return {"options": o.to_dict(), "search": SAMPLED_SEARCH}


def _sval_key(own: Any) -> dict[str, Any]:
    cert = own.certificate
    return {"options": own.options, "certificate": None if cert is None else sc.cert_sha(cert),
            "duration": SAMPLED_VALIDATION_DURATION}


def _variants_task(gs: GainSet, case: str, duration_scale: float) -> tuple[Any, float]:
    from ppmc_verify.sim.variants import variant_runs

    return _timed(variant_runs, gs, case, duration_scale)


# Work split for the workers: the PPC runs share one symbolic re-derivation of (31) per process,
# the PPMC runs one derivation of (24); grouping by controller keeps each cold start once.
_SIM_GROUPS: tuple[tuple[tuple[str, str], ...], ...] = (
    tuple((case, "ppc") for case in SIMULATED_CASES),
    tuple((case, "ppmc") for case in SIMULATED_CASES),
    tuple((case, "baseline") for case in SIMULATED_CASES),
)


class _Skip(Exception):
    """A stage cannot run for want of an input (recorded as skipped with the reason)."""


# --------------------------------------------------------------------------- the run's scratch space


@dataclass
class _Run:
    """Mutable scratch space of one run; the result is the frozen :class:`PipelineRun`."""

    gs: GainSet
    model: Model
    duration_scale: float
    advance: Callable[[str], None]
    skip: frozenset[str]
    workers: Workers
    cache: Any = None
    margins: bool = True
    records: list[StageRecord] = field(default_factory=list)
    out: dict[str, Any] = field(default_factory=dict)
    tasks: dict[str, Any] = field(default_factory=dict)
    worker_seconds: dict[str, float] = field(default_factory=dict)

    def wants(self, *names: str) -> bool:
        return not any(n in self.skip for n in names)

    def run(self, stage: "Stage") -> None:
        """Run one stage; record it; keep its result.  Never raises for a stage error."""
        name = stage.name
        t0 = time.perf_counter()
        out = None
        if name in self.skip:
            rec = StageRecord(name=name, outcome="skipped", seconds=0.0, message="skipped on request (skip=...)")
        else:
            try:
                out = stage.run(self)
                rec = StageRecord(name=name, outcome="ok", seconds=self._seconds(name, t0))
            except _Skip as exc:
                rec = StageRecord(name=name, outcome="skipped", seconds=time.perf_counter() - t0, message=str(exc))
            except Exception as exc:  # a failed stage becomes a stated failure, never a crash
                tb = traceback.extract_tb(exc.__traceback__)
                where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
                rec = StageRecord(name=name, outcome="failed", seconds=time.perf_counter() - t0,
                                  message=f"{type(exc).__name__}: {exc}{where}")
        self.out[stage.key] = out
        self.records.append(rec)
        self.advance(name)

    def _seconds(self, name: str, t0: float) -> float:
        """The stage's own work: its tasks' time where they ran in workers, else its time here."""
        return self.worker_seconds.get(name, time.perf_counter() - t0)

    def take(self, stage: str, tasks: Sequence[Task]) -> list[Any]:
        """The results of a stage's timed tasks ((value, seconds) each); their seconds are the stage's."""
        vals = [t.result() for t in tasks]
        self.worker_seconds[stage] = self.worker_seconds.get(stage, 0.0) + sum(s for _, s in vals)
        return [v for v, _ in vals]


# --------------------------------------------------------------------------- the stages


def _simulation_key(r: _Run) -> dict[str, Any]:
    return {"duration_scale": float(r.duration_scale), "groups": _SIM_GROUPS}


def _start_simulation(r: _Run) -> None:
    hit = sc.load(r.cache, r.gs, "simulation", _simulation_key(r), list,
                  sc.simulation_recheck(_SIM_GROUPS))
    if hit is not None:  # the runs of an earlier identical run (same gain set, tool version, durations)
        r.tasks["simulation cached"] = hit
        return
    r.tasks["simulation"] = [r.workers.submit(_timed, _simulate_group, r.gs, pairs, r.duration_scale)
                             for pairs in _SIM_GROUPS]


def _simulation(r: _Run) -> dict[str, CaseRuns]:
    from ppmc_verify.sim.scenarios import builtin_case

    done: dict[tuple[str, str], tuple[Any, str | None]] = {}
    cached = r.tasks.pop("simulation cached", None)
    rows = cached if cached is not None else [row for group in r.take("simulation", r.tasks.pop("simulation", ()))
                                              for row in group]
    if cached is None and all(err is None for *_, err in rows):  # a run that failed is not kept: it runs again
        sc.store(r.cache, r.gs, "simulation", _simulation_key(r), rows)
    for case, ctrl, res, err in rows:
        if case == "*":
            r.out["ppc_derivation"] = res
        else:
            done[(case, ctrl)] = (res, err)
    out: dict[str, CaseRuns] = {}
    for case in SIMULATED_CASES:
        runs: dict[str, Any] = {}
        errors: dict[str, str] = {}
        for ctrl in CONTROLLERS:
            res, err = done.get((case, ctrl), (None, "not run"))
            if res is not None:
                runs[ctrl] = res
            else:
                errors[ctrl] = str(err)
        out[case] = CaseRuns(case=case, scenario=builtin_case(case), runs=runs, errors=errors)
    return out


def _sampled_data(r: _Run) -> Any:
    from ppmc_verify.sampled.modes import sampled_data_analysis

    return sampled_data_analysis(r.gs)


def _start_sampled(r: _Run) -> None:
    """One task per distinct option set (the sampled verdict), each chained to its critical rate and, for the
    gain set's own options, to the sampled loop's validation."""
    from ppmc_verify.pipeline.sampled import REPORT_OPTION_SETS
    from ppmc_verify.theory.implementation import options_for

    if not r.wants("sampled data", "sampled verdict"):
        return
    named = [("gain set's own options", options_for(r.gs), None)] + \
        [(name, options_for(r.gs, **kw), kw) for name, kw in REPORT_OPTION_SETS]
    first: dict[Any, tuple[Task, Task | None]] = {}
    rows = []
    for name, o, kw in named:
        key = tuple(sorted(o.to_dict().items()))
        if key not in first:  # the same options share one result (as analyse_option_sets does)
            a = r.workers.submit(_analyse_set, r.gs, o, r.cache)
            c = r.workers.then(a, _rate_set, r.gs, name, kw, r.cache) if r.wants("critical rates") else None
            first[key] = (a, c)
        rows.append((name, key))
    r.tasks["sampled"] = (rows, first)
    if r.wants("validation"):
        own = first[rows[0][1]][0]
        r.tasks["sampled validation"] = r.workers.then(own, _validate_sampled_after, r.gs, r.cache)


def _sampled_rows(r: _Run, index: int, stage: str) -> tuple[tuple[str, Any], ...]:
    rows, first = r.tasks["sampled"]
    keys = list(dict.fromkeys(k for _, k in rows))
    vals = dict(zip(keys, r.take(stage, [first[k][index] for k in keys])))
    return tuple((name, vals[k]) for name, k in rows)


def _sampled_verdicts(r: _Run) -> Any:
    if r.out.get("sampled") is None:  # one sampled-data analysis: the verdict stage goes with it
        rec = next((x for x in r.records if x.name == "sampled data"), None)
        raise _Skip(f"needs the sampled data stage ({rec.outcome if rec else 'not run'}: "
                    f"{rec.message if rec else ''})")
    return _sampled_rows(r, 0, "sampled verdict")


def _critical_rates(r: _Run) -> Any:
    if r.out.get("sampled verdicts") is None:
        raise _Skip("needs the sampled verdict stage")
    rates = _sampled_rows(r, 1, "critical rates")
    r.out["sampled verdicts"] = rates  # the same rows, each with its bracket
    return rates


def _certificate(r: _Run) -> Any:
    from ppmc_verify.certificate.outcome import CertifyOutcome
    from ppmc_verify.pipeline.certify import certify
    from ppmc_verify.sim.validate import ValidationResult

    out = sc.load(r.cache, r.gs, "certificate", {"variant": "auto"}, CertifyOutcome, sc.recheck_certify)
    if out is None:
        out = certify(r.gs)
        if out.success:
            sc.store(r.cache, r.gs, "certificate", {"variant": "auto"}, out)
    if out.certificate is not None and r.wants("validation"):
        key = _validation_key(out.certificate.data, 3.0 * r.duration_scale)
        hit = sc.load(r.cache, r.gs, "validation", key, ValidationResult)
        # validation by simulation overlaps the remaining stages, split over the workers
        r.tasks["validation"] = (key, [Task.of(((hit,), 0.0))] if hit is not None else [
            r.workers.submit(_timed, _validate_task, out.certificate.data, r.gs, 3.0 * r.duration_scale, part)
            for part in (0, 1)])
    return out


def _validation_key(cert_data: Any, spread_duration: float) -> dict[str, Any]:
    """The continuous validation depends on the certificate and the runs' length only (shared with ``certify``)."""
    return {"certificate": sc.cert_sha(cert_data), "spread_duration": float(spread_duration)}


def _validation(r: _Run) -> tuple[Any, Any, Any]:
    """(continuous-certificate validation, sampled-loop validation, model gap); each loop by its own certificate."""
    from ppmc_verify.sim.validate import combine_validations

    cert = r.out.get("certify")
    key, tasks = r.tasks.pop("validation", (None, None))
    if tasks is None:
        raise _Skip("there is no certificate to validate")
    parts = r.take("validation", tasks)
    if isinstance(parts[0], tuple):  # from the cache
        cont = parts[0][0]
    else:
        cont = combine_validations(parts, r.gs)
        sc.store(r.cache, r.gs, "validation", key, cont)
    own = r.out.get("sampled verdicts")
    sampled: Any = None  # not asked for when the sampled verdict stage was skipped on request
    stask = r.tasks.pop("sampled validation", None)
    if own and stask is not None:
        sampled = r.take("validation", [stask])[0]
    elif own:
        sampled = _validate_sampled_task(r.gs, own[0][1].certificate)
    elif r.wants("sampled verdict"):
        sampled = Missing("the sampled loop's validation needs the sampled verdict stage (its discrete certificate)")
    gap = None
    sim = r.out.get("simulation") or {}
    if cert is not None and cert.certificate is not None and sim:
        from ppmc_verify.sim.validate import model_gap

        gap = model_gap(cert.certificate, r.gs, {case: cr.runs.get("ppmc") for case, cr in sim.items()})
    r.out["sampled validation"], r.out["model gap"] = sampled, gap
    return cont


def _start_variants(r: _Run) -> None:
    r.tasks["variants"] = [r.workers.submit(_variants_task, r.gs, case, r.duration_scale) for case in VARIANT_CASES]


def _variants(r: _Run) -> dict[str, tuple[VariantRun, ...]]:
    return dict(zip(VARIANT_CASES, r.take("implementation variants", r.tasks.pop("variants", ()))))


def _fidelity(r: _Run) -> Any:
    from ppmc_verify.sim.fidelity import FidelityStudies, fidelity_studies

    sim = r.out.get("simulation") or {}
    ppmc = {case: cr.runs["ppmc"] for case, cr in sim.items() if "ppmc" in cr.runs}
    if not ppmc:  # its default column and Assumption 1 are the simulation stage's PPMC runs
        raise _Skip("the simulation stage has no PPMC runs to compare the implementation choices with")
    cont = {}
    for case, rows in (r.out.get("variants") or {}).items():
        for vr in rows:
            if vr.options.get("continuous") and vr.result is not None:
                cont[(case, "ppmc")] = vr.result
    key = {"duration_scale": r.duration_scale}
    hit = sc.load(r.cache, r.gs, "fidelity", key, FidelityStudies)
    if hit is not None:
        return hit
    # the observer comparison reuses the variants stage's continuous-time run (15 sampled runs' worth)
    out = fidelity_studies(r.gs, duration_scale=r.duration_scale, ppmc_runs=ppmc, continuous_runs=cont,
                            observer_cases=tuple(case for case, _ in cont))
    sc.store(r.cache, r.gs, "fidelity", key, out)
    return out


def _conditions(r: _Run) -> Any:
    from ppmc_verify.theory.conditions import check_conditions

    return check_conditions(r.model)


def _performance_key(gs: GainSet, margins: bool, opts: Any = None) -> dict[str, Any]:
    from ppmc_verify.theory.implementation import options_for

    return {"options": (opts if opts is not None else options_for(gs)).to_dict(), "margins": margins}


def _performance_task(gs: GainSet, margins: bool = True, opts: Any = None, cache: Any = None) -> Any:
    """The design verdict for options ``opts`` (None: the gain set's own); with ``cache`` an earlier result whose
    certificate passes the exact check again (:func:`~.stagecache.performance_recheck`, here in the worker: the
    re-check of a transient takes seconds) is taken instead, and a computed one stored."""
    from ppmc_verify.sampled.performance import PerformanceResult, analyse_performance
    from ppmc_verify.theory.implementation import options_for

    key = _performance_key(gs, margins, opts)
    hit = sc.load(cache, gs, "prescribed performance", key, PerformanceResult, sc.performance_recheck(opts))
    if hit is None:
        hit = analyse_performance(gs, opts if opts is not None else options_for(gs), margins=margins)
        sc.store(cache, gs, "prescribed performance", key, hit)
    return hit


def _start_performance(r: _Run) -> None:
    """The design verdict is the longest stage (its margins bisect the whole chain): started first, in a worker,
    so that it overlaps the sampled verdicts and critical rates instead of running before them; the other option
    sets' verdicts (without margins) in workers beside it."""
    from ppmc_verify.pipeline.sampled import performance_option_sets

    r.tasks["performance"] = [
        (name, r.workers.submit(_timed, _performance_task, r.gs, r.margins if o is None else False, o, r.cache))
        for name, o in performance_option_sets(r.gs)]


def _performance(r: _Run) -> Any:
    """The claim "Prescribed performance (DSP rate)" for the gain set's own options (issue 22); the paper's other
    option sets' verdicts go to ``performance_sets`` (evidence shown in the report, not gating)."""
    if "performance" not in r.tasks:
        _start_performance(r)
    started = r.tasks.pop("performance")
    outs = r.take("prescribed performance", [task for _, task in started])
    r.out["performance_sets"] = tuple((name, out) for (name, _), out in zip(started, outs))
    return outs[0]


def _derivation(r: _Run) -> Any:
    from ppmc_verify.theory.derivation import derive

    return derive()


def _closed_loop(r: _Run) -> Any:
    from ppmc_verify.theory.closedloop import closed_loop

    return closed_loop(r.model)


@dataclass(frozen=True)
class Stage:
    """One row of :data:`STAGES`: ``run`` gives the result (stored under ``key``), ``start`` (optional) submits
    the stage's work to the workers before any stage runs, so that it overlaps the stages before it."""

    name: str
    key: str
    run: Callable[[_Run], Any]
    start: Callable[[_Run], None] | None = None
    first: bool = False
    """Start this stage's work before the other stages' (the longest one: the workers take tasks in order)."""


STAGES: tuple[Stage, ...] = (
    Stage("conditions", "conditions", _conditions),
    Stage("derivation", "derivation", _derivation),
    Stage("closed loop", "closed_loop", _closed_loop),
    Stage("certificate", "certify", _certificate),
    Stage("simulation", "simulation", _simulation, _start_simulation),
    Stage("sampled data", "sampled", _sampled_data),
    Stage("sampled verdict", "sampled verdicts", _sampled_verdicts, _start_sampled),
    Stage("critical rates", "critical rates", _critical_rates),
    # taken after the main process's own stages, so that it derives and certifies while the workers (re-)check the
    # design verdict; started first
    Stage("prescribed performance", "performance", _performance, _start_performance, first=True),
    Stage("validation", "validation", _validation),
    Stage("implementation variants", "variants", _variants, _start_variants),
    Stage("fidelity", "fidelity", _fidelity),
)
"""The pipeline, in the order its stages are recorded (and shown); a new stage is one row."""

STAGE_NAMES = tuple(s.name for s in STAGES)
"""The pipeline stages, in the order they run (each one step of the CLI's progress)."""


def run_pipeline(
    gainset: GainSet | str | None = None,
    *,
    duration_scale: float = 1.0,
    source: str | None = None,
    progress: Callable[[str], None] | None = None,
    skip: Sequence[str] = (),
    parallel: bool | None = None,
    certificate_file: str | None = None,
    workers: int | None = None,
    cache: bool = True,
    margins: bool = True,
    idle: Sequence[Callable[[], Any]] = (),
) -> PipelineRun:
    """Run every stage on ``gainset`` (a GainSet, a TOML path, or None for the paper's) and collect the results.

    ``duration_scale`` in (0, 1] scales every scenario's duration (tests use 0.1); ``skip``
    names stages of :data:`STAGE_NAMES` not to run; ``workers`` is the number of forked worker
    processes for the independent stages (default :func:`~ppmc_verify.pipeline.workers.default_workers`,
    0: everything in this process; identical results either way; ``parallel`` is the former flag, ignored);
    ``cache`` takes and stores the cacheable stages' results in the user's cache
    (:mod:`ppmc_verify.pipeline.cache`); ``margins=False`` leaves out the design verdict's margin brackets (its
    slowest part; the verdict itself is unchanged and the report says the margins were not computed);
    ``progress`` is called with each stage's name when it finishes; ``idle`` as in
    :class:`~ppmc_verify.pipeline.workers.Workers` (run when this process first waits for a worker).
    Raises :class:`~ppmc_verify.errors.InputError` for a bad gain set or option, never for a stage.
    """
    if not (isinstance(duration_scale, (int, float)) and math.isfinite(duration_scale) and 0 < duration_scale <= 1.0):
        raise InputError(f"duration_scale = {duration_scale!r}: must be a number in (0, 1]")
    unknown = [x for x in skip if x not in STAGE_NAMES]
    if unknown:
        raise InputError(f"skip = {unknown[0]!r}: not a stage; stages are {', '.join(STAGE_NAMES)}")
    if gainset is None or isinstance(gainset, str):
        src = source or (gainset if isinstance(gainset, str) else "embedded default (the paper's PMSM experiment)")
        gs = load_gainset(gainset)
    else:
        gs, src = gainset, source or "GainSet object"
    model = build_model(gs)
    n = workers
    from ppmc_verify.pipeline.cache import ResultsCache

    with Workers(n, idle=idle) as pool:
        r = _Run(gs=gs, model=model, duration_scale=float(duration_scale), advance=progress or (lambda name: None),
                 skip=frozenset(skip), workers=pool, cache=ResultsCache(enabled=cache) if cache else None,
                 margins=bool(margins))
        for st in sorted(STAGES, key=lambda st: not st.first):
            if st.start is not None and st.name not in r.skip:
                st.start(r)
        for st in STAGES:
            r.run(st)
    outcome = r.out.get("certify")
    eigs = None
    if outcome is not None and outcome.certificate is not None:
        from ppmc_verify.certificate.eigenvalues import lmi_block_eigenvalues

        try:
            eigs = lmi_block_eigenvalues(outcome.certificate)
        except Exception:  # the section says the eigenvalues are missing; the verdict does not use them
            eigs = None
    t0 = time.perf_counter()
    portrait = phase_portrait(model, r.out.get("closed_loop"), outcome)
    r.records.append(StageRecord(name="phase portrait", outcome="ok", seconds=time.perf_counter() - t0))
    return PipelineRun(
        gainset=gs, model=model, source=src, duration_scale=float(duration_scale), records=tuple(r.records),
        conditions=r.out.get("conditions"), derivation=r.out.get("derivation"), closed_loop=r.out.get("closed_loop"),
        certify=outcome, lmi_eigenvalues=eigs, simulation=r.out.get("simulation"), sampled=r.out.get("sampled"),
        sampled_verdicts=r.out.get("sampled verdicts"), performance=r.out.get("performance"),
        performance_sets=r.out.get("performance_sets"),
        validation=r.out.get("validation"), sampled_validation=r.out.get("sampled validation"),
        model_gap=r.out.get("model gap"), variants=r.out.get("variants"), ppc_derivation=r.out.get("ppc_derivation"),
        portrait=portrait, fidelity=r.out.get("fidelity"), certificate_file=certificate_file,
        certificate_json=certificate_json(outcome, r.out.get("validation")),
    )


__all__ = [
    "CONTINUOUS_CASE",
    "CONTROLLERS",
    "CaseRuns",
    "PhasePortrait",
    "PipelineRun",
    "STAGES",
    "STAGE_NAMES",
    "Stage",
    "StageRecord",
    "VARIANT_CASES",
    "VariantRun",
    "certificate_json",
    "implementation_variants",
    "phase_portrait",
    "run_pipeline",
    "validate_continuous",
]
