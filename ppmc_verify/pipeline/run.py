"""Run every stage of the pipeline for one gain set: the typed results the verdicts and the report read.

:func:`run_pipeline` runs, in order, the stages of :data:`STAGE_NAMES` (conditions,
derivation, closed loop, certificate, simulation of Cases I–III, sampled-data analysis,
certificate validation by simulation, implementation variants) and returns a frozen
:class:`PipelineRun`: one typed field per stage result, ``None`` when the stage produced
nothing, and a :class:`StageRecord` per stage saying how it went (ok / skipped / failed,
wall time, message).  A failing stage never stops the others: its exception becomes the
record's message, and :meth:`PipelineRun.missing` hands the verdicts a
:class:`~ppmc_verify.verdicts.Missing` with that reason.

The runner decides nothing (:mod:`ppmc_verify.verdicts` does) and renders nothing
(:mod:`ppmc_verify.report` does).  Optionally (``parallel=True``) the Case I–III runs and the
certificate validation run in two forked worker processes, overlapping the other stages.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ppmc_verify.errors import InputError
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

STAGE_NAMES = ("conditions", "prescribed performance", "derivation", "closed loop", "certificate", "simulation", "sampled data", "sampled verdict",
               "critical rates", "validation", "implementation variants", "fidelity")
"""The pipeline stages, in the order they run (each one step of the CLI's progress bar)."""

CONTROLLERS = ("baseline", "ppmc", "ppc")
VARIANT_CASES = ("II", "III")
CONTINUOUS_CASE = "II"


@dataclass(frozen=True, kw_only=True)
class StageRecord:
    """How one stage went: ``ok``, ``skipped`` (on request or for want of an input) or ``failed`` (the message says why)."""

    name: str
    outcome: Literal["ok", "skipped", "failed"]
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
class VariantRun:
    """The PPMC in one case with one implementation choice changed alone (docs/interpretations.md, item 12)."""

    label: str
    options: Mapping[str, Any]
    result: "SimulationResult | None"
    error: str | None = None


@dataclass(frozen=True, kw_only=True)
class PhasePortrait:
    """The numbers of the Fig. 6-like phase plane: ranges, trajectories of the derived loop, V on a grid."""

    x1_range: tuple[float, float]
    x2_range: tuple[float, float]
    trajectories: tuple[np.ndarray, ...] = ()
    trajectories_note: str = ""
    """Why there are no trajectories (empty when there are)."""
    level_grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    level_values: tuple[float, ...] = ()
    level_note: str = ""
    """Why there are no level sets of V (empty when there are)."""
    bound_level: float | None = None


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


# --------------------------------------------------------------------------- stage helpers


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


def lmi_block_eigenvalues(cert: Any) -> dict[str, float]:
    """Smallest eigenvalue (float) of every LMI block of ``cert``, from the checker's own exact blocks."""
    from ppmc_verify.checker import core as ck

    sysx = cert.system()
    V = cert.exact_variables()
    U = {j: V[f"U{j}"] for j, m in enumerate(sysx.modes) if m.E and f"U{j}" in V}
    W = {j: V[f"W{j}"] for j, m in enumerate(sysx.modes) if m.E and f"W{j}" in V}
    out = {}
    for name, M in ck.lmi_matrices(sysx, V["T"], U, W).items():
        A = np.array([[float(x) for x in r] for r in M], dtype=float)
        out[name] = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0]) if A.size else math.nan
    return out


def implementation_variants(gs: GainSet) -> list[tuple[str, dict[str, Any]]]:
    """The gain set's [implementation] and each single alternative (docs/interpretations.md, item 12), plus no ZOH."""
    imp = gs.implementation
    out: list[tuple[str, dict[str, Any]]] = [("gain set's choices (default)", {})]
    other_obs = "commanded" if imp.observer_current == "saturated" else "saturated"
    out.append((f"observer fed the {other_obs} current", {"observer_current": other_obs}))
    out.append((f"current bound in the QP: {'no' if imp.current_bound_in_qp else 'yes'}", {"current_bound_in_qp": not imp.current_bound_in_qp}))
    out.append((f"computation delay {1 - imp.delay_samples} sample", {"delay_samples": 1 - imp.delay_samples}))
    for vel in ("exact", "backward_difference", "encoder"):
        if vel != imp.velocity:
            out.append((f"velocity: {vel}" + (f" ({imp.encoder_lines} lines ×4)" if vel == "encoder" else ""), {"velocity": vel}))
    out.append(("continuous-time controller (no ZOH)", {"continuous": True}))
    return out


def _simulate_group(gs: GainSet, pairs: tuple[tuple[str, str], ...], duration_scale: float) -> list[tuple[str, str, Any, str | None]]:
    """Run (case, controller) pairs of the built-in cases; (case, controller, result or None, error or None).

    Top level so that worker processes can run it.  A PPC run also returns the re-derivation
    report of (31) (cached in the process by the PPC runs, so nearly free).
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
    """The continuous-time certificate judged on continuous-loop runs (the loop (27) it certifies); top level
    for worker processes.  ``part`` 0: Cases I–III, 1: the initial-state spreads (about equal cost), None: all."""
    from ppmc_verify.sim.validate import validate_certificate, validation_runs
    from ppmc_verify.theory.gainset import PmsmPlant

    runs = None
    if part is not None and isinstance(gs.plant, PmsmPlant):
        runs = [r for r in validation_runs(gs, spread_duration=spread_duration) if r[0].startswith("case ") == (part == 0)]
    return validate_certificate(cert_data, gs, continuous=True, spread_duration=spread_duration, runs=runs)


def _noop() -> None:
    """Forces a worker process to start (fork) before the heavy stages have run in the parent."""


SAMPLED_VALIDATION_DURATION = 1.0
"""Duration [s] of each sampled-loop validation run (not scaled: convergence to |e| <= 1e-6 rad must be reachable)."""


def _validate_sampled_task(gs: GainSet, certificate: dict[str, Any] | None) -> Any:
    """The gain set's own options' discrete certificate judged on sampled-loop runs; top level for workers."""
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.sampled.validate import validate_sampled

    return validate_sampled(gs, options_for(gs), certificate, duration=SAMPLED_VALIDATION_DURATION)


# Work split for two worker processes: the PPC runs share one symbolic re-derivation of (31) per
# process, the PPMC runs one derivation of (24); grouping by controller keeps each cold start once.
_SIM_GROUPS: tuple[tuple[tuple[str, str], ...], ...] = (
    tuple((case, "ppc") for case in SIMULATED_CASES),
    tuple((case, "ppmc") for case in SIMULATED_CASES),
    tuple((case, "baseline") for case in SIMULATED_CASES),
)


class _Skip(Exception):
    """A stage cannot run for want of an input (recorded as skipped with the reason)."""


@dataclass
class _Build:
    """Mutable scratch space of one run; the result is the frozen :class:`PipelineRun`."""

    gs: GainSet
    model: Model
    duration_scale: float
    advance: Callable[[str], None]
    skip: frozenset[str]
    parallel: bool
    records: list[StageRecord] = field(default_factory=list)
    out: dict[str, Any] = field(default_factory=dict)
    pool: Any = None
    sim_futures: list[Any] | None = None
    val_future: Any = None
    sval_future: Any = None

    def run(self, name: str, fn: Callable[[], Any]) -> Any:
        """Run one stage; record it; return its result or None.  Never raises for a stage error."""
        t0 = time.perf_counter()
        out = None
        if name in self.skip:
            rec = StageRecord(name=name, outcome="skipped", seconds=0.0, message="skipped on request (skip=...)")
        else:
            try:
                out = fn()
                rec = StageRecord(name=name, outcome="ok", seconds=time.perf_counter() - t0)
            except _Skip as exc:
                rec = StageRecord(name=name, outcome="skipped", seconds=time.perf_counter() - t0, message=str(exc))
            except Exception as exc:  # a failed stage becomes a stated failure, never a crash
                tb = traceback.extract_tb(exc.__traceback__)
                where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
                rec = StageRecord(name=name, outcome="failed", seconds=time.perf_counter() - t0,
                                  message=f"{type(exc).__name__}: {exc}{where}")
        self.records.append(rec)
        self.advance(name)
        return out

    # ---- parallel plumbing
    def start_workers(self) -> None:
        """Start the Case I–III runs in worker processes (fork) so they overlap the other stages; serial fallback."""
        if "simulation" in self.skip or not self.parallel:
            return
        import concurrent.futures as cf
        import multiprocessing as mp
        import os

        if "fork" not in mp.get_all_start_methods():
            return
        try:
            self.pool = cf.ProcessPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1)), mp_context=mp.get_context("fork"))
            self.sim_futures = [self.pool.submit(_simulate_group, self.gs, pairs, self.duration_scale) for pairs in _SIM_GROUPS]
        except Exception:  # no processes here (sandbox, platform): serial fallback
            self.pool, self.sim_futures = None, None

    def start_validation_workers(self) -> None:
        """The continuous-time validation runs (~70 s on an idle machine, 4x a sampled run) always go to two forked
        workers when processes are available, whatever ``parallel`` says: they overlap every other stage.  The
        workers are forked now, before the solvers and the symbolic derivations have run in this process."""
        if "validation" in self.skip or self.pool is not None:
            return
        import concurrent.futures as cf
        import multiprocessing as mp

        if "fork" not in mp.get_all_start_methods():
            return
        try:
            self.pool = cf.ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("fork"))
            for f in [self.pool.submit(_noop) for _ in range(2)]:
                f.result()
        except Exception:  # no processes here (sandbox, platform): serial fallback
            self.pool = None

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    # ---- the stages
    def certificate(self) -> Any:
        from ppmc_verify.pipeline.certify import certify

        out = certify(self.gs)
        if self.pool is not None and out.certificate is not None and "validation" not in self.skip:
            try:  # validation by simulation overlaps the remaining stages, split over the two workers
                self.val_future = [self.pool.submit(_validate_task, out.certificate.data, self.gs,
                                                    3.0 * self.duration_scale, part) for part in (0, 1)]
            except Exception:
                self.val_future = None
        return out

    def simulation(self) -> dict[str, CaseRuns]:
        from ppmc_verify.sim.scenarios import builtin_case

        done: dict[tuple[str, str], tuple[Any, str | None]] = {}

        def take(rows: list[tuple[str, str, Any, str | None]]) -> None:
            for case, ctrl, res, err in rows:
                if case == "*":
                    self.out["ppc_derivation"] = res
                else:
                    done[(case, ctrl)] = (res, err)

        for fut in self.sim_futures or ():
            try:
                take(fut.result())
            except Exception:  # a broken worker: those runs are redone serially below
                pass
        self.sim_futures = None
        out: dict[str, CaseRuns] = {}
        for case in SIMULATED_CASES:
            runs: dict[str, Any] = {}
            errors: dict[str, str] = {}
            for ctrl in CONTROLLERS:
                if (case, ctrl) not in done:
                    take(_simulate_group(self.gs, ((case, ctrl),), self.duration_scale))
                res, err = done[(case, ctrl)]
                if res is not None:
                    runs[ctrl] = res
                else:
                    errors[ctrl] = str(err)
            out[case] = CaseRuns(case=case, scenario=builtin_case(case), runs=runs, errors=errors)
        return out

    def submit_sampled_validation(self, own: Any) -> None:
        """Start the sampled loop's validation (its own discrete certificate) so it overlaps the later stages."""
        if self.pool is not None and "validation" not in self.skip:
            try:
                self.sval_future = self.pool.submit(_validate_sampled_task, self.gs, own.certificate)
            except Exception:
                self.sval_future = None

    def validation(self) -> tuple[Any, Any, Any]:
        """(continuous-certificate validation, sampled-loop validation, model gap); each loop by its own certificate."""
        cert = self.out.get("certify")
        futs, self.val_future = self.val_future, None
        cont = None
        if futs is not None:
            from ppmc_verify.sim.validate import combine_validations

            try:
                cont = combine_validations([f.result() for f in futs], self.gs)
            except Exception:  # a broken worker: validate in this process instead
                cont = None
        if cont is None:
            if cert is None or cert.certificate is None:
                raise _Skip("there is no certificate to validate")
            cont = _validate_task(cert.certificate.data, self.gs, 3.0 * self.duration_scale)
        own = self.out.get("sampled verdicts")
        sampled: Any = None  # not asked for when the sampled verdict stage was skipped on request
        sfut, self.sval_future = self.sval_future, None
        if own:
            if sfut is not None:
                try:
                    sampled = sfut.result()
                except Exception:
                    sampled = None
            if sampled is None:
                sampled = _validate_sampled_task(self.gs, own[0][1].certificate)
        elif "sampled verdict" not in self.skip:
            sampled = Missing("the sampled loop's validation needs the sampled verdict stage (its discrete certificate)")
        gap = None
        sim = self.out.get("simulation") or {}
        if cert is not None and cert.certificate is not None and sim:
            from ppmc_verify.sim.validate import model_gap

            gap = model_gap(cert.certificate, self.gs, {case: cr.runs.get("ppmc") for case, cr in sim.items()})
        return cont, sampled, gap

    def variants(self) -> dict[str, tuple[VariantRun, ...]]:
        from ppmc_verify.sim.scenarios import builtin_case
        from ppmc_verify.sim.simulate import simulate

        out: dict[str, tuple[VariantRun, ...]] = {}
        for case in VARIANT_CASES:
            scn = builtin_case(case)
            rows = []
            for label, kw in implementation_variants(self.gs):
                if kw.get("continuous") and case != CONTINUOUS_CASE:
                    continue  # the continuous-time mode is ~4x a sampled run: one case shows the sampled-data effect
                try:
                    rows.append(VariantRun(label=label, options=kw,
                                           result=simulate(self.gs, scn, "ppmc", duration=scn.duration * self.duration_scale, **kw)))
                except Exception as exc:  # an option the simulator refuses is reported, not fatal
                    rows.append(VariantRun(label=label, options=kw, result=None, error=f"{type(exc).__name__}: {exc}"))
            out[case] = tuple(rows)
        return out


    def fidelity(self) -> Any:
        from ppmc_verify.sim.fidelity import fidelity_studies

        sim = self.out.get("simulation") or {}
        ppmc = {case: cr.runs["ppmc"] for case, cr in sim.items() if "ppmc" in cr.runs}
        if not ppmc:  # its default column and Assumption 1 are the simulation stage's PPMC runs
            raise _Skip("the simulation stage has no PPMC runs to compare the implementation choices with")
        cont = {}
        for case, rows in (self.out.get("variants") or {}).items():
            for vr in rows:
                if vr.options.get("continuous") and vr.result is not None:
                    cont[(case, "ppmc")] = vr.result
        # the observer comparison reuses the variants stage's continuous-time run (15 sampled runs' worth)
        return fidelity_studies(self.gs, duration_scale=self.duration_scale, ppmc_runs=ppmc, continuous_runs=cont,
                                observer_cases=tuple(case for case, _ in cont))


def phase_portrait(model: Model, cl: "ClosedLoop | None", outcome: "CertifyOutcome | None") -> PhasePortrait:
    """The numbers behind the Fig. 6-like phase plane (constant performance functions, t → ∞).

    Ranges from the envelope and the switching surfaces; trajectories of the derived closed loop
    (:func:`ppmc_verify.theory.closedloop.frozen_time_trajectories`); the certificate's V of (36)
    on a grid (:func:`ppmc_verify.certificate.lyapunov.lyapunov_value`).
    """
    s1, s2 = float(model.sigma1.limit), float(model.sigma2.limit)
    p1, p2 = model.p1.p_inf, model.p2.p_inf
    E1 = np.asarray(model.E1, dtype=float)
    half = 3.0 * max(p1, p2)
    x2h = 2.5 * (abs(E1[0]) * half + max(abs(s1), abs(s2))) / abs(E1[1]) if abs(E1[1]) > 0 else model.l1 * max(p1, p2)
    traj: tuple[np.ndarray, ...] = ()
    tnote = ""
    if cl is None:
        tnote = "no trajectories: the closed-loop stage has no result"
    else:
        from ppmc_verify.theory.closedloop import frozen_time_trajectories

        starts = np.array([[sx * half * 0.95, sy * x2h * 0.9] for sx in (-1, -0.5, 0.5, 1) for sy in (-1, 1)]
                          + [[-0.95 * half, 0.0], [0.95 * half, 0.0]])
        # Slowest closed-loop time constant of A and G sets the horizon; the step resolves the fastest.
        eig = np.concatenate([np.linalg.eigvals(cl.A), np.linalg.eigvals(cl.G)])
        re = np.abs(eig.real[eig.real < 0])
        t_end = min(6.0 / re.min(), 2.0) if re.size else 0.5
        dt = min(0.4 / re.max(), t_end / 200) if re.size else t_end / 2000  # RK4 is stable to 2.8/lambda
        try:
            traj = frozen_time_trajectories(cl, starts, t_end, dt)
        except Exception as exc:
            tnote = f"trajectories could not be computed: {type(exc).__name__}: {exc}"
    grid = None
    values: tuple[float, ...] = ()
    lnote = ""
    bound = None
    if outcome is None or outcome.certificate is None:
        lnote = "no certificate is available" if outcome is None else f"no certificate ({outcome.message})"
    else:
        from ppmc_verify.certificate.lyapunov import lyapunov_value

        cert = outcome.certificate
        GX, GY = np.meshgrid(np.linspace(-half, half, 161), np.linspace(-x2h, x2h, 161))
        try:
            val, _ = lyapunov_value(cert, np.column_stack([GX.ravel(), GY.ravel()]), s1, s2)
            GV = np.asarray(val, dtype=float).reshape(GX.shape)
            finite = GV[np.isfinite(GV)]
            if finite.size:
                qs = np.quantile(finite, [0.02, 0.08, 0.2, 0.4, 0.7])
                values = tuple(sorted(set(float(q) for q in qs if q > 0)))
                grid = (GX, GY, GV)
        except Exception as exc:
            lnote = f"level sets of V could not be evaluated: {type(exc).__name__}: {exc}"
        ub = cert.data.get("ultimate_bound") or {}
        bound = float(ub["level"]) if isinstance(ub, dict) and "level" in ub and grid is not None else None
    return PhasePortrait(x1_range=(-half, half), x2_range=(-x2h, x2h), trajectories=traj, trajectories_note=tnote,
                         level_grid=grid, level_values=values, level_note=lnote, bound_level=bound)


@dataclass(frozen=True, kw_only=True)
class CheckRun:
    """What ``ppmc-verify check`` shows: the conditions table with the (29) rows, and the verdicts on Theorems 1 and 2."""

    table: "ConditionsReport"
    verdicts: Verdicts

    @property
    def success(self) -> bool:
        return self.verdicts.success

    def to_dict(self) -> dict[str, Any]:
        """``check --json``: the conditions table, ``verdict`` from the two theorems' verdicts, and ``verdicts``."""
        d = self.table.to_dict()
        d["verdict"] = "holds" if self.success else "fails"
        d["verdicts"] = [v.to_dict() for v in self.verdicts]
        return d


def run_check(model: Model | GainSet, *, lmi: bool = True) -> CheckRun:
    """The conditions stage and (with ``lmi``) the LMI stage for every variant of (29); Theorems 1 and 2 decided.

    Without ``lmi`` (29) is not solved, so Theorem 2 is not established (the table still shows (28)).
    """
    from ppmc_verify.theory.conditions import check_conditions
    from ppmc_verify.verdicts import LMI_NOTES, lmi_rows

    m = model if isinstance(model, Model) else build_model(model)
    cond = check_conditions(m)
    results = None
    table = cond
    if lmi:
        from ppmc_verify.lmi import certify_variants

        results = certify_variants(m)
        table = cond.with_rows(lmi_rows(results), notes=LMI_NOTES)
    verdicts = evaluate(conditions=cond, lmi=results if results is not None else {}).only("Theorem 1", "Theorem 2")
    return CheckRun(table=table, verdicts=verdicts)


def run_pipeline(
    gainset: GainSet | str | None = None,
    *,
    duration_scale: float = 1.0,
    source: str | None = None,
    progress: Callable[[str], None] | None = None,
    skip: Sequence[str] = (),
    parallel: bool = False,
    certificate_file: str | None = None,
) -> PipelineRun:
    """Run every stage on ``gainset`` (a GainSet, a TOML path, or None for the paper's) and collect the results.

    ``duration_scale`` in (0, 1] scales every scenario's duration (tests use 0.1); ``skip``
    names stages of :data:`STAGE_NAMES` not to run; ``parallel`` overlaps the simulations in
    two forked processes (identical results; off by default, see benchmarks/README.md);
    ``progress`` is called with each stage's name when it finishes.  Raises
    :class:`~ppmc_verify.errors.InputError` for a bad gain set or option, never for a stage.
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
    b = _Build(gs=gs, model=model, duration_scale=float(duration_scale), advance=progress or (lambda name: None),
               skip=frozenset(skip), parallel=bool(parallel))
    b.start_workers()
    b.start_validation_workers()
    try:
        from ppmc_verify.theory.closedloop import closed_loop
        from ppmc_verify.theory.conditions import check_conditions
        from ppmc_verify.theory.derivation import derive

        b.out["conditions"] = b.run("conditions", lambda: check_conditions(model))

        def performance() -> Any:
            from ppmc_verify.sampled.performance import analyse_performance
            from ppmc_verify.theory.implementation import options_for

            return analyse_performance(gs, options_for(gs))

        b.out["performance"] = b.run("prescribed performance", performance)
        b.out["derivation"] = b.run("derivation", derive)
        b.out["closed_loop"] = b.run("closed loop", lambda: closed_loop(model))
        b.out["certify"] = b.run("certificate", b.certificate)
        b.out["simulation"] = b.run("simulation", b.simulation)

        def sampled() -> Any:
            from ppmc_verify.sampled.modes import sampled_data_analysis

            return sampled_data_analysis(gs)

        b.out["sampled"] = b.run("sampled data", sampled)

        def sampled_verdicts() -> Any:
            from ppmc_verify.pipeline.sampled import analyse_option_sets

            if b.out.get("sampled") is None:  # one sampled-data analysis: the verdict stage goes with it
                rec = next((r for r in b.records if r.name == "sampled data"), None)
                raise _Skip(f"needs the sampled data stage ({rec.outcome if rec else 'not run'}: "
                            f"{rec.message if rec else ''})")
            out = tuple(analyse_option_sets(gs, starts=60, steps=1500))
            b.submit_sampled_validation(out[0][1])  # the gain set's own options lead
            return out

        b.out["sampled verdicts"] = b.run("sampled verdict", sampled_verdicts)

        def critical_rates() -> Any:
            from ppmc_verify.pipeline.sampled import add_critical_rates

            if b.out.get("sampled verdicts") is None:
                raise _Skip("needs the sampled verdict stage")
            return tuple(add_critical_rates(gs, b.out["sampled verdicts"]))

        rates = b.run("critical rates", critical_rates)
        if rates is not None:  # the same rows, each with its bracket
            b.out["sampled verdicts"] = rates
        vals = b.run("validation", b.validation)
        b.out["validation"], b.out["sampled validation"], b.out["model gap"] = vals if vals else (None, None, None)
        b.out["variants"] = b.run("implementation variants", b.variants)
        b.out["fidelity"] = b.run("fidelity", b.fidelity)
    finally:
        b.close()
    outcome = b.out.get("certify")
    eigs = None
    if outcome is not None and outcome.certificate is not None:
        try:
            eigs = lmi_block_eigenvalues(outcome.certificate)
        except Exception:  # the section says the eigenvalues are missing; the verdict does not use them
            eigs = None
    t0 = time.perf_counter()
    portrait = phase_portrait(model, b.out.get("closed_loop"), outcome)
    b.records.append(StageRecord(name="phase portrait", outcome="ok", seconds=time.perf_counter() - t0))
    return PipelineRun(
        gainset=gs, model=model, source=src, duration_scale=float(duration_scale), records=tuple(b.records),
        conditions=b.out.get("conditions"), derivation=b.out.get("derivation"), closed_loop=b.out.get("closed_loop"),
        certify=outcome, lmi_eigenvalues=eigs, simulation=b.out.get("simulation"), sampled=b.out.get("sampled"),
        sampled_verdicts=b.out.get("sampled verdicts"), performance=b.out.get("performance"),
        validation=b.out.get("validation"), sampled_validation=b.out.get("sampled validation"),
        model_gap=b.out.get("model gap"), variants=b.out.get("variants"), ppc_derivation=b.out.get("ppc_derivation"),
        portrait=portrait, fidelity=b.out.get("fidelity"), certificate_file=certificate_file,
        certificate_json=certificate_json(outcome, b.out.get("validation")),
    )


__all__ = [
    "CONTROLLERS",
    "CaseRuns",
    "CheckRun",
    "PhasePortrait",
    "PipelineRun",
    "STAGE_NAMES",
    "StageRecord",
    "VariantRun",
    "certificate_json",
    "implementation_variants",
    "lmi_block_eigenvalues",
    "phase_portrait",
    "run_check",
    "run_pipeline",
]
