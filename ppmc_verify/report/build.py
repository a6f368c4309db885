"""Assemble the verification report: run every pipeline stage, collect a :class:`ReportModel`.

The report stage only *presents* results of the earlier stages (conditions,
derivation, LMI certificate and exact check, simulation, sampled-data analysis,
certificate validation); it decides nothing itself.  Each stage is run through
:func:`_run_stage`, which records its wall time and turns a missing module or an
exception into an explicit "not available" / "failed" section -- a section is
never silently empty, and the verdict box then says *not established* with the
reason.

The :class:`ReportModel` is a tree of small frozen dataclasses (verdict
entries, sections made of blocks) rendered by :mod:`ppmc_verify.report.render`
to HTML and PDF; nothing here knows about HTML.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import math
import platform
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ppmc_verify.theory.gainset import GainSet, load_gainset
from ppmc_verify.theory.model import ExpSum, Model, build_model
from ppmc_verify.status import Status, combine
from . import figures as F

# --------------------------------------------------------------------------- the report model


@dataclass(frozen=True, kw_only=True)
class VerdictEntry:
    """One line of the verdict box: what, the verdict, a one-line reason and the margin."""

    name: str
    status: Status
    reason: str
    margin: str = ""


@dataclass(frozen=True, kw_only=True)
class Paragraph:
    """Text; ``kind`` selects the style: plain text, a note, a warning or an unavailability notice."""

    text: str
    kind: Literal["text", "note", "warning", "unavailable"] = "text"
    block: str = "paragraph"


@dataclass(frozen=True, kw_only=True)
class Table:
    """A table of strings; ``status_column`` marks a column holding verdict words (styled)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    status_column: int | None = None
    block: str = "table"


@dataclass(frozen=True, kw_only=True)
class FigureBlock:
    """A figure as inline SVG produced by :mod:`.figures` (trusted markup, never user text)."""

    id: str
    svg: str
    caption: str
    png: str = ""
    """The same figure as base64 PNG, used by the PDF (empty: the PDF uses the SVG)."""
    block: str = "figure"


@dataclass(frozen=True, kw_only=True)
class MathLine:
    """One displayed formula: a label and its rendered SVG (matplotlib mathtext)."""

    label: str
    svg: str
    note: str = ""


@dataclass(frozen=True, kw_only=True)
class MathMatrix:
    """A displayed matrix ``name = [cells]``; every cell a rendered SVG."""

    label: str
    name_svg: str
    cells: tuple[tuple[str, ...], ...]
    note: str = ""


@dataclass(frozen=True, kw_only=True)
class MathBlock:
    """A sequence of displayed formulas and matrices."""

    items: tuple[MathLine | MathMatrix, ...]
    caption: str = ""
    block: str = "math"


@dataclass(frozen=True, kw_only=True)
class KeyValues:
    """A definition list of (key, value) pairs."""

    items: tuple[tuple[str, str], ...]
    block: str = "keyvalues"


Block = Paragraph | Table | FigureBlock | MathBlock | KeyValues


@dataclass(frozen=True, kw_only=True)
class Section:
    """A report section; ``available`` false when its stage is missing or failed (the text says why)."""

    id: str
    title: str
    blocks: tuple[Block, ...]
    available: bool = True
    status: Status | None = None


@dataclass(frozen=True, kw_only=True)
class StageRecord:
    """How a pipeline stage went while the report was built."""

    name: str
    outcome: Literal["ok", "unavailable", "failed", "skipped"]
    seconds: float
    message: str = ""


@dataclass(frozen=True, kw_only=True)
class ReportModel:
    """The whole verification report, ready to render (HTML and PDF show the same content)."""

    title: str
    gainset_name: str
    gainset_sha256: str
    verdicts: tuple[VerdictEntry, ...]
    sections: tuple[Section, ...]
    stages: tuple[StageRecord, ...]
    generated: str
    command: str
    versions: tuple[tuple[str, str], ...]
    duration_scale: float = 1.0
    certificate_json: str | None = field(default=None, repr=False)
    """The certificate file's text (written next to the report by the CLI), None without a certificate."""
    certificate_file: str | None = None

    @property
    def status(self) -> Status:
        """HOLDS only if every verdict holds."""
        return combine([v.status for v in self.verdicts])

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    def verdict(self, name: str) -> VerdictEntry:
        for v in self.verdicts:
            if v.name == name:
                return v
        raise KeyError(name)

    def section(self, id: str) -> Section:
        for s in self.sections:
            if s.id == id:
                return s
        raise KeyError(id)

    def to_dict(self) -> dict[str, Any]:
        """Verdicts and stage records as plain data (for ``--json``)."""
        return {
            "gainset": self.gainset_name,
            "gainset_sha256": self.gainset_sha256,
            "verdict": self.status.value,
            "verdicts": [
                {"name": v.name, "status": v.status.value, "holds": v.status is Status.HOLDS, "reason": v.reason, "margin": v.margin}
                for v in self.verdicts
            ],
            "stages": [{"name": s.name, "outcome": s.outcome, "seconds": s.seconds, "message": s.message} for s in self.stages],
            "duration_scale": self.duration_scale,
            "certificate_file": self.certificate_file if self.certificate_json is not None else None,
        }


# Section ids in the order of issue 6 (the template renders them in this order).
SECTION_IDS = (
    "gainset",
    "interpretations",
    "derivation",
    "conditions",
    "certificate",
    "phase-plane",
    "cases",
    "sampled-data",
    "reproducibility",
)
VERDICT_NAMES = ("Theorem 1", "Theorem 2", "Certificate", "Simulation", "Sampled data")

# --------------------------------------------------------------------------- helpers


def fmt(x: Any, digits: int = 4) -> str:
    """Format a number for a table: ``—`` for None/NaN, ±inf spelled out."""
    if x is None:
        return "—"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        xf = float(x)
        if math.isnan(xf):
            return "—"
        if math.isinf(xf):
            return "∞" if xf > 0 else "−∞"
        return f"{xf:.{digits}g}"
    return str(x)


def status_of(obj: Any) -> Status:
    """The :class:`Status` of a stage result (``status`` attribute, a string, or a bool)."""
    if isinstance(obj, Status):
        return obj
    s = getattr(obj, "status", obj)
    if isinstance(s, Status):
        return s
    if isinstance(s, bool):
        return Status.HOLDS if s else Status.FAILS
    if isinstance(s, str):
        for st in Status:
            if s.lower() in (st.value, st.name.lower()):
                return st
        if s.lower() in ("optimal", "valid", "ok", "feasible", "certified"):
            return Status.HOLDS
        if s.lower() in ("invalid", "infeasible", "fails", "failed"):
            return Status.FAILS
    if hasattr(obj, "success"):
        return Status.HOLDS if bool(obj.success) else Status.FAILS
    return Status.NOT_ESTABLISHED


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    """First attribute or mapping key of ``obj`` among ``names`` (stage interfaces vary a little)."""
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
        if hasattr(obj, n):
            return getattr(obj, n)
    return default


class StageUnavailable(Exception):
    """A stage's module has not landed (or lacks the function the report needs)."""


_STAGE_MODULES = {
    "conditions": "theory.conditions", "derivation": "theory.derivation", "closedloop": "theory.closedloop",
    "certify": "pipeline.certify", "lmi": "lmi", "checker": "checker.core",
    "simulate": "sim.simulate", "scenarios": "sim.scenarios", "sampled": "sim.sampled", "validate": "sim.validate",
}


def _import(modname: str, *attrs: str) -> Any:
    """Import ``ppmc_verify.<modname>`` and check it has ``attrs``; else :class:`StageUnavailable`."""
    full = f"ppmc_verify.{_STAGE_MODULES.get(modname, modname)}"
    try:
        mod = importlib.import_module(full)
    except ModuleNotFoundError as exc:
        if exc.name and (exc.name == full or full.startswith(exc.name + ".") or exc.name.startswith(full)):
            raise StageUnavailable(f"module {full} is not part of this installation") from None
        raise
    missing = [a for a in attrs if not hasattr(mod, a)]
    if missing:
        raise StageUnavailable(f"module {full} does not provide {', '.join(missing)}")
    return mod


def _unavailable_section(id: str, title: str, record: StageRecord, extra: Sequence[Block] = ()) -> Section:
    word = {"unavailable": "not available", "skipped": "skipped (not requested)"}.get(record.outcome, "failed")
    return Section(
        id=id,
        title=title,
        available=False,
        status=Status.NOT_ESTABLISHED,
        blocks=(Paragraph(kind="unavailable", text=f"Stage '{record.name}' {word}: {record.message}. "
                          "Nothing in this section is established."), *extra),
    )


# --------------------------------------------------------------------------- build context


@dataclass
class _Ctx:
    """Mutable scratch space while building; the result is the frozen :class:`ReportModel`."""

    gs: GainSet
    model: Model
    duration_scale: float
    advance: Callable[[str], None]
    stages: list[StageRecord] = field(default_factory=list)
    results: dict[str, Any] = field(default_factory=dict)
    skip: frozenset[str] = frozenset()
    parallel: bool = False

    def run(self, name: str, fn: Callable[[], Any]) -> tuple[Any, StageRecord]:
        """Run one stage; return (result or None, record). Never raises for stage errors."""
        t0 = time.perf_counter()
        if name in self.skip:
            rec = StageRecord(name=name, outcome="skipped", seconds=0.0, message="skipped on request (build_report(skip=...))")
            self.stages.append(rec)
            self.results[name] = None
            self.advance(name)
            return None, rec
        try:
            out = fn()
            rec = StageRecord(name=name, outcome="ok", seconds=time.perf_counter() - t0)
        except StageUnavailable as exc:
            out, rec = None, StageRecord(name=name, outcome="unavailable", seconds=time.perf_counter() - t0, message=str(exc))
        except Exception as exc:  # a failed stage becomes a stated failure in the report, never a crash
            tb = traceback.extract_tb(exc.__traceback__)
            where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
            out = None
            rec = StageRecord(
                name=name, outcome="failed", seconds=time.perf_counter() - t0, message=f"{type(exc).__name__}: {exc}{where}"
            )
        self.stages.append(rec)
        self.results[name] = out
        self.advance(name)
        return out, rec


# --------------------------------------------------------------------------- stages

STAGE_NAMES = ("conditions", "derivation", "closed loop", "certificate", "simulation", "sampled data", "validation",
               "implementation variants")
"""The pipeline stages, in the order they run (each one step of the CLI's progress bar, plus figures and writing)."""


def _stage_conditions(ctx: _Ctx) -> Any:
    mod = _import("conditions", "check_conditions")
    return mod.check_conditions(ctx.model)


def _stage_derivation(ctx: _Ctx) -> Any:
    mod = _import("derivation", "derive")
    return mod.derive()


def _stage_closed_loop(ctx: _Ctx) -> Any:
    mod = _import("closedloop", "closed_loop")
    return mod.closed_loop(ctx.model)


def _stage_certificate(ctx: _Ctx) -> Any:
    mod = _import("certify", "certify")
    _import("lmi", "certify_variants")
    _import("checker", "check_certificate")
    out = mod.certify(ctx.gs)
    pool = ctx.results.get("_sim_pool")
    if pool is not None and out.certificate is not None and "validation" not in ctx.skip:
        try:  # validation by simulation overlaps the remaining stages
            ctx.results["_val_future"] = pool.submit(_validate_task, out.certificate.data, ctx.gs, _spread_duration(ctx))
        except Exception:
            pass
    return out


VARIANT_CASES = ("II", "III")
CONTINUOUS_CASE = "II"


def _implementation_variants(gs: GainSet) -> list[tuple[str, dict[str, Any]]]:
    """The gain set's [implementation] and each single alternative of design.md note 12, plus no ZOH."""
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


def _stage_variants(ctx: _Ctx) -> Any:
    sim = _import("simulate", "simulate")
    scen = _import("scenarios", "builtin_case")
    out: dict[str, list[tuple[str, dict[str, Any], Any, str | None]]] = {}
    for case in VARIANT_CASES:
        scn = scen.builtin_case(case)
        rows = []
        for label, kw in _implementation_variants(ctx.gs):
            if kw.get("continuous") and case != CONTINUOUS_CASE:
                continue  # the continuous-time mode is ~4x a sampled run: one case shows the sampled-data effect
            try:
                rows.append((label, kw, sim.simulate(ctx.gs, scn, "ppmc", duration=scn.duration * ctx.duration_scale, **kw), None))
            except Exception as exc:  # an option the simulator refuses is reported, not fatal
                rows.append((label, kw, None, f"{type(exc).__name__}: {exc}"))
        out[case] = rows
    return out


def _variants_blocks(ctx: _Ctx) -> list[Block]:
    """Note 12 (and note 9's continuous-time comparison): the PPMC under each implementation choice."""
    rec = _record(ctx, "implementation variants")
    res = ctx.results.get("implementation variants")
    if res is None:
        word = {"unavailable": "not available", "skipped": "skipped"}.get(rec.outcome, "failed")
        return [Paragraph(kind="unavailable", text=f"Implementation-choice runs (note 12) {word}: {rec.message}.")]
    blocks: list[Block] = []
    for case, rows in res.items():
        trows = []
        for label, _kw, r, err in rows:
            if r is None:
                trows.append((label, "run failed: " + str(err), *(["—"] * 6)))
                continue
            m = r.metrics
            trows.append((label, "diverged" if m.diverged else "ok", fmt(m.violation_fraction, 3), fmt(m.max_violation, 3),
                          fmt(m.entry_time, 3), fmt(m.max_abs_error_ss, 4), fmt(m.max_current, 4), fmt(m.active_fraction, 3)))
        blocks.append(Table(columns=("implementation (PPMC, Case " + case + ")", "run", "violation fraction", "max violation [rad]",
                                     "entry time [s]", "max |e| steady [rad]", "max |i_q*| [A]", "C1/C2 active fraction"),
                            rows=tuple(trows),
                            caption=f"Case {case} under the PPMC with each implementation choice the paper leaves open changed alone "
                            "(design.md note 12)" + (", and with the controller in continuous time (note 9: isolates the sampled-data effects)"
                                                     if case == CONTINUOUS_CASE else "") + "."))
    return blocks


def _spread_duration(ctx: _Ctx) -> float:
    return 3.0 * ctx.duration_scale


def _validate_task(cert_data: dict[str, Any], gs: GainSet, spread_duration: float) -> Any:
    """Certificate validation by simulation (issue 5's validate stage); top level for worker processes."""
    val = importlib.import_module("ppmc_verify.sim.validate")
    return val.validate_certificate(cert_data, gs, spread_duration=spread_duration)


CASES = ("I", "II", "III")
CONTROLLERS = ("baseline", "ppmc", "ppc")


@dataclass(frozen=True, kw_only=True)
class CaseRuns:
    """The runs of one scenario: controller -> SimulationResult, or the error message of a failed run."""

    case: str
    scenario: Any
    runs: dict[str, Any]
    errors: dict[str, str]


def _simulate_group(gs: GainSet, pairs: tuple[tuple[str, str], ...], duration_scale: float) -> list[tuple[str, str, Any, str | None]]:
    """Run (case, controller) pairs of the built-in cases; (case, controller, result or None, error or None).

    Top level so that worker processes can run it.
    """
    sim = importlib.import_module("ppmc_verify.sim.simulate")
    scen = importlib.import_module("ppmc_verify.sim.scenarios")
    out: list[tuple[str, str, Any, str | None]] = []
    for case, ctrl in pairs:
        scn = scen.builtin_case(case)
        try:
            out.append((case, ctrl, sim.simulate(gs, scn, ctrl, duration=scn.duration * duration_scale), None))
        except Exception as exc:  # one failed run is reported in its case, the others still shown
            out.append((case, ctrl, None, f"{type(exc).__name__}: {exc}"))
    if any(ctrl == "ppc" for _, ctrl in pairs):
        # note 11's re-derivation report: cached in this process by the PPC runs, so nearly free here
        try:
            from ppmc_verify.theory.ppc_derivation import ppc_derivation_report

            out.append(("*", "ppc-derivation", ppc_derivation_report(), None))
        except Exception as exc:
            out.append(("*", "ppc-derivation", None, f"{type(exc).__name__}: {exc}"))
    return out


# Work split for two worker processes: the PPC runs share one symbolic re-derivation of (31) per
# process, the PPMC runs one derivation of (24); grouping by controller keeps each cold start once.
_SIM_GROUPS: tuple[tuple[tuple[str, str], ...], ...] = (
    tuple((case, "ppc") for case in CASES),
    tuple((case, "ppmc") for case in CASES),
    tuple((case, "baseline") for case in CASES),
)


def _start_simulations(ctx: _Ctx) -> None:
    """Start the Case I-III runs in worker processes (fork) so they overlap the other stages.

    Falls back to serial runs in :func:`_stage_simulation` when processes are unavailable.
    """
    if "simulation" in ctx.skip or not ctx.parallel:
        return
    try:
        _import("simulate", "simulate")
        _import("scenarios", "builtin_case")
    except StageUnavailable:
        return
    import concurrent.futures as cf
    import multiprocessing as mp
    import os

    if "fork" not in mp.get_all_start_methods():
        return
    workers = max(1, min(2, os.cpu_count() or 1))
    try:
        pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork"))
        ctx.results["_sim_pool"] = pool
        ctx.results["_sim_futures"] = [pool.submit(_simulate_group, ctx.gs, pairs, ctx.duration_scale) for pairs in _SIM_GROUPS]
    except Exception:  # no processes here (sandbox, platform): serial fallback
        ctx.results.pop("_sim_pool", None)
        ctx.results.pop("_sim_futures", None)


def _stage_simulation(ctx: _Ctx) -> Any:
    _import("simulate", "simulate")
    scen = _import("scenarios", "builtin_case")
    done: dict[tuple[str, str], tuple[Any, str | None]] = {}
    futures = ctx.results.pop("_sim_futures", None)
    if futures:
        for fut in futures:
            try:
                for case, ctrl, res, err in fut.result():
                    if case == "*":
                        ctx.results["_ppc_report"] = res
                    else:
                        done[(case, ctrl)] = (res, err)
            except Exception:  # a broken worker: those runs are redone serially below
                pass
    out: dict[str, CaseRuns] = {}
    for case in CASES:
        scn = scen.builtin_case(case)
        runs: dict[str, Any] = {}
        errors: dict[str, str] = {}
        for ctrl in CONTROLLERS:
            if (case, ctrl) not in done:
                for c2, k2, res, err in _simulate_group(ctx.gs, ((case, ctrl),), ctx.duration_scale):
                    if c2 == "*":
                        ctx.results["_ppc_report"] = res
                    else:
                        done[(c2, k2)] = (res, err)
            res, err = done[(case, ctrl)]
            if res is not None:
                runs[ctrl] = res
            else:
                errors[ctrl] = str(err)
        out[case] = CaseRuns(case=case, scenario=scn, runs=runs, errors=errors)
    return out


def _stage_sampled(ctx: _Ctx) -> Any:
    mod = _import("sampled", "sampled_data_analysis")
    return mod.sampled_data_analysis(ctx.gs)


def _stage_validation(ctx: _Ctx) -> Any:
    _import("validate", "validate_certificate")
    fut = ctx.results.pop("_val_future", None)
    pool = ctx.results.pop("_sim_pool", None)
    try:
        if fut is not None:
            try:
                return fut.result()
            except Exception:  # a broken worker: validate in this process instead
                pass
        out = ctx.results.get("certificate")
        if out is None or out.certificate is None:
            raise StageUnavailable("there is no certificate to validate")
        return _validate_task(out.certificate.data, ctx.gs, _spread_duration(ctx))
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


# --------------------------------------------------------------------------- sections


def _gainset_section(gs: GainSet, source: str) -> Section:
    rows: list[tuple[str, str]] = []

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        else:
            rows.append((prefix, fmt(node, 8) if isinstance(node, float) else str(node)))

    walk("", gs.normalised())
    m = build_model(gs)
    derived = [
        ("b = 1.5 n_p ψ_f / J (nominal) [rad/s² per A]", fmt(m.b, 8)),
        ("E_1 = [l1 l2 − k1, l1 + l2 − k2]", f"[{fmt(m.E1[0], 8)}, {fmt(m.E1[1], 8)}]"),
        ("ε(∞) = δ1 / L [rad/s²]", fmt(m.eps.limit, 8)),
        ("x(0) = [e(0), ė(0)] [rad, rad/s]", f"[{fmt(m.x0[0], 6)}, {fmt(m.x0[1], 6)}]"),
    ]
    return Section(
        id="gainset",
        title="Gain set",
        blocks=(
            KeyValues(items=(("name", gs.name), ("source", source), ("SHA-256 of the normalised gain set", gs.sha256()))),
            Table(columns=("key", "value"), rows=tuple(rows), caption="The normalised gain set (numbers evaluated, defaults filled in)."),
            Table(columns=("derived quantity", "value"), rows=tuple(derived), caption="Quantities the theory uses, from the gain set."),
        ),
    )


def _condition_lhs(model: Model, i: int, which: str) -> ExpSum:
    p = model.performance(i)
    if which == "17":
        return model.l1 * model.l2 * p.p + (model.l1 + model.l2) * p.dp + p.ddp
    return model.k1 * p.p + model.k2 * p.dp + p.ddp


def _local_m(model: Model) -> tuple[float, np.ndarray]:
    # Only used to draw (28) when the conditions stage is missing; the verdict never uses it.
    from scipy.linalg import solve_continuous_lyapunov

    G = np.array([[0.0, 1.0], [-model.l1 * model.l2, -(model.l1 + model.l2)]])
    P_G = solve_continuous_lyapunov(G.T, -np.eye(2))
    return 4.0 * float(np.max(np.linalg.eigvalsh(P_G))) * float(np.linalg.norm(model.E1)), P_G


def _condition_rows(cond: Any) -> list[Any]:
    rows = _get(cond, "rows", "conditions", default=None)
    if rows is None and hasattr(cond, "to_dict"):
        rows = cond.to_dict().get("conditions", [])
    return list(rows or [])


def _row_field(row: Any, name: str) -> Any:
    return _get(row, name)


def _row_status(row: Any) -> Status:
    st = _get(row, "status")
    if st is not None:
        return status_of(st)
    h = _get(row, "holds")
    return Status.HOLDS if h else Status.FAILS


def _worst_t(cond: Any, eq: str, i: int | None) -> float | None:
    for r in _condition_rows(cond) if cond is not None else []:
        if _row_field(r, "equation") == eq and _row_field(r, "i") == i:
            w = _row_field(r, "worst_t")
            return None if w is None else float(w)
    return None


def _conditions_section(ctx: _Ctx, rec: StageRecord) -> tuple[Section, Any]:
    model = ctx.model
    cond = ctx.results.get("conditions")
    m_val = _get(cond, "m") if cond is not None else None
    m_note = ""
    if m_val is None:
        m_val, _ = _local_m(model)
        m_note = " (m computed by the report only to draw the curve; the conditions stage is unavailable)"
    m_val = float(m_val)
    rates = [model.p1.a, model.p2.a, model.L]
    t = F._time_grid(rates)
    p17, p28 = [], []
    for i in (1, 2):
        lhs = _condition_lhs(model, i, "17")
        p17.append(F.ConditionCurves(
            label=r"(17): $l_1 l_2 p_i + (l_1+l_2)\dot p_i + \ddot p_i \geq \epsilon(t)$, i = 1, 2",
            t=t, lhs=lhs(t), rhs=model.eps(t), lhs_label=f"left side, i = {i}", rhs_label=r"$\epsilon(t)$ (11)",
            worst_t=_worst_t(cond, "(17)", i)))
        lhs = _condition_lhs(model, i, "28")
        p28.append(F.ConditionCurves(
            label=f"(28): $k_1 p_i + k_2 \\dot p_i + \\ddot p_i > (1+m)\\epsilon(t)$, i = 1, 2, m = {m_val:.4g}",
            t=t, lhs=lhs(t), rhs=(1.0 + m_val) * model.eps(t), lhs_label=f"left side, i = {i}",
            rhs_label=r"$(1+m)\,\epsilon(t)$", worst_t=_worst_t(cond, "(28)", i)))
    ssum = model.sigma1 + model.sigma2
    psum = [F.ConditionCurves(
        label=r"exact QP feasibility (note 1): $\sigma_1(t) + \sigma_2(t) \geq 0$",
        t=t, lhs=ssum(t), rhs=np.zeros_like(t), lhs_label=r"$\sigma_1+\sigma_2$", rhs_label="0",
        worst_t=_worst_t(cond, "sigma-sum", None))]
    svg, png = F.conditions_figure([p17, psum, p28])
    fig = FigureBlock(
        id="fig-conditions",
        svg=svg,
        png=png,
        caption="Both sides of (17), σ1 + σ2 and (28) against t (log time axis; the plotted samples only illustrate — "
        "the verdicts are decided exactly over [0, ∞) by the conditions stage)" + m_note + ".",
    )
    blocks: list[Block] = []
    status: Status | None = None
    if cond is None:
        blocks.append(Paragraph(kind="unavailable", text=f"The conditions stage {'is not available' if rec.outcome == 'unavailable' else 'failed'}: "
                                f"{rec.message}. The curves below are drawn from the model's exact exponential sums, "
                                "but no verdict on (17), σ1 + σ2 ≥ 0, the initial condition or (28) is established."))
        blocks.append(fig)
        return Section(id="conditions", title="Conditions over t (Theorems 1 and 2)", blocks=tuple(blocks),
                       available=False, status=Status.NOT_ESTABLISHED), None
    rows = []
    for r in _condition_rows(cond):
        rows.append((
            str(_row_field(r, "equation")),
            fmt(_row_field(r, "i")),
            _row_status(r).value,
            fmt(_row_field(r, "worst_t")),
            fmt(_row_field(r, "value"), 6),
            fmt(_row_field(r, "required"), 6),
            fmt(_row_field(r, "margin"), 6),
            fmt(_row_field(r, "relative_margin"), 4),
            str(_row_field(r, "detail") or ""),
        ))
    blocks.append(Table(
        columns=("condition", "i", "verdict", "worst t [s]", "value", "required", "margin", "relative margin", "detail"),
        rows=tuple(rows), status_column=2,
        caption="Each 'for all t ≥ 0' condition decided exactly on [0, ∞) (design.md note 2)."))
    P_G = _get(cond, "P_G")
    kv = [("m (smallest admissible, note 3)", fmt(m_val, 8))]
    if P_G is not None:
        P = np.asarray(P_G, dtype=float)
        kv.append(("P_G (Gᵀ P_G + P_G G = −I)", "[" + "; ".join(", ".join(fmt(v, 6) for v in row) for row in P) + "]"))
    blocks.append(KeyValues(items=tuple(kv)))
    blocks.append(fig)
    status = combine([_row_status(r) for r in _condition_rows(cond)])
    return Section(id="conditions", title="Conditions over t (Theorems 1 and 2)", blocks=tuple(blocks), status=status), cond


def _derivation_section(ctx: _Ctx) -> Section:
    rec = _record(ctx, "derivation")
    der = ctx.results.get("derivation")
    if der is None:
        return _unavailable_section("derivation", "Derivation of the closed loop (KKT of the QP (21))", rec)
    return _derivation_content(ctx, der)


_TEX_NAMES = {
    "dp1": r"\dot{p}_1", "ddp1": r"\ddot{p}_1", "dddp1": r"\dddot{p}_1",
    "dp2": r"\dot{p}_2", "ddp2": r"\ddot{p}_2", "dddp2": r"\dddot{p}_2",
    "d_hat": r"\hat{d}", "epsilon": r"\epsilon", "depsilon": r"\dot{\epsilon}",
    "lambda1": r"\lambda_1", "lambda2": r"\lambda_2", "xbar3": r"\bar{x}_3", "e_d": "e_d",
}


def _tex(expr: Any) -> str:
    """sympy -> LaTeX with the paper's symbols (dot accents, hats)."""
    import sympy as sp

    names = {sym: _TEX_NAMES[sym.name] for sym in getattr(expr, "free_symbols", ()) if sym.name in _TEX_NAMES}
    return sp.latex(expr, symbol_names=names)


def _math_or_text(tex: str, fallback: str, fontsize: float = 10.5) -> tuple[str, str]:
    """(svg, note): rendered mathtext, or a plain-text fallback when mathtext cannot parse it."""
    try:
        return F.math_svg(tex, fontsize), ""
    except Exception:  # mathtext is a LaTeX subset; say so rather than drop the formula
        from markupsafe import escape

        return f'<code class="math-fallback">{escape(fallback)}</code>', "(shown as text: not expressible in mathtext)"


def _math_line(label: str, lhs_tex: str, expr: Any, note: str = "") -> MathLine:
    svg, fb = _math_or_text(f"{lhs_tex} = {_tex(expr)}", f"{lhs_tex} = {expr}")
    return MathLine(label=label, svg=svg, note=" ".join(x for x in (note, fb) if x))


def _math_matrix(label: str, name_tex: str, M: Any, note: str = "") -> MathLine:
    cells = [[_tex(M[r, c]) for c in range(M.shape[1])] for r in range(M.shape[0])]
    try:
        svg = F.matrix_svg(name_tex, cells, 10.0)
        fb = ""
    except Exception:  # mathtext is a LaTeX subset; show the matrix as text rather than drop it
        from markupsafe import escape

        svg = f'<code class="math-fallback">{escape(name_tex)} = {escape(str(M.tolist()))}</code>'
        fb = "(shown as text: not expressible in mathtext)"
    return MathLine(label=label, svg=svg, note=" ".join(x for x in (note, fb) if x))


def _derivation_content(ctx: _Ctx, der: Any) -> Section:
    blocks: list[Block] = []
    status = status_of(der)
    blocks.append(Paragraph(text="Derived with sympy from the error model (5), the observer (8), the PP-CBFs (12)–(16) and the QP (21) "
                            "— not transcribed from the paper. " + str(_get(der, "message", default=""))
                            + f" (derivation time {fmt(_get(der, 'seconds', default=None), 3)} s)."))
    interp = _get(der, "interpretation")
    if interp:
        blocks.append(Paragraph(kind="note", text="Interpretation: " + str(interp)))
    sol = der.solutions
    lines: list[MathLine | MathMatrix] = [
        _math_line("(16)", r"\alpha_1", der.alpha[0], "β₁ = " + str(der.beta[0])),
        _math_line("(16)", r"\alpha_2", der.alpha[1], "β₂ = " + str(der.beta[1])),
        _math_line("(22)", "v", der.v),
        _math_line("(23)", r"\mathcal{L}", der.lagrangian),
        _math_line("(24), Ω0", r"u^*|_{\Omega_0}", sol[0][0]),
        _math_line("(24), Ω1", r"u^*|_{\Omega_1}", sol[1][0], "λ₁ = " + str(sol[1][1])),
        _math_line("(24), Ω2", r"u^*|_{\Omega_2}", sol[2][0], "λ₂ = " + str(sol[2][2])),
        _math_line("(25)", r"\sigma_1", der.sigma[0]),
        _math_line("(25)", r"\sigma_2", der.sigma[1]),
    ]
    blocks.append(MathBlock(caption="The derived law and its ingredients (symbols: p_i and derivatives, ε of (11), d̂ of (8)).",
                            items=tuple(lines)))
    mats: list[MathLine | MathMatrix] = []  # matrices are single SVGs (MathLine)
    for name, tex, label in (
        ("E1", r"\mathbf{E}_1", "(25)"), ("E2", r"\mathbf{E}_2", "(25)"), ("A", r"\mathbf{A}", "(26)"), ("G", r"\mathbf{G}", "(26)"),
        ("A_bar", r"\bar{\mathbf{A}}", "(27)"), ("G_bar", r"\bar{\mathbf{G}}", "(27)"), ("F0", r"\mathbf{F}_0", "Thm 2"),
        ("F1", r"\mathbf{F}_1", "Thm 2 (note 5)"), ("F2", r"\mathbf{F}_2", "Thm 2 (note 5)"),
        ("E_bar1", r"\bar{\mathbf{E}}_1", "(29b)"), ("E_bar2", r"\bar{\mathbf{E}}_2", "(29b)"),
    ):
        mats.append(_math_matrix(label, tex, getattr(der, name)))
    for j in range(3):
        mats.append(_math_matrix("(26)", rf"\mathbf{{a}}_{j}", der.a[j]))
    for j in range(3):
        mats.append(_math_matrix("(27)", rf"\delta_{j}", der.delta[j]))
    blocks.append(MathBlock(caption="Closed loop (26), augmented system (27) and the matrices of Theorem 2, symbolic.", items=tuple(mats)))
    cl = ctx.results.get("closed loop")
    if cl is not None:
        num_rows = []
        for name in ("A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E1", "E2", "E_bar1", "E_bar2"):
            M = np.atleast_2d(np.asarray(getattr(cl, name), dtype=float))
            num_rows.append((name, "[" + "; ".join(", ".join(fmt(v, 8) for v in row) for row in M) + "]"))
        blocks.append(Table(columns=("matrix", "value for this gain set (rows separated by ';')"), rows=tuple(num_rows),
                            caption="The same matrices evaluated at the gain set (closed-loop stage, generated from the derivation)."))
        if getattr(cl, "degenerate", False):
            blocks.append(Paragraph(kind="warning", text="Remark 1 (degenerate gains): " + str(cl.degenerate_description)))
    else:
        rec = _record(ctx, "closed loop")
        blocks.append(Paragraph(kind="unavailable", text=f"Numeric matrices not available: closed-loop stage {rec.outcome} ({rec.message})."))
    checks = tuple((c.name, c.equation, c.status.value, c.detail) for c in der.checks)
    blocks.append(Table(columns=("proof", "equation", "verdict", "what was shown"), rows=checks, status_column=2,
                        caption=f"The claims about (23)–(27) proved with sympy ({len(checks)} checks)."))
    diffs = tuple(_get(der, "printed_differences", default=()) or ())
    if diffs:
        blocks.append(Table(columns=("difference between the derived forms and the paper's print",), rows=tuple((d,) for d in diffs)))
    r1 = tuple(_get(der, "remark1", default=()) or ())
    if r1:
        blocks.append(Table(columns=("Remark 1 case", "E_1", "regions"),
                            rows=tuple((c.name, str(list(c.E1)), c.description) for c in r1),
                            caption="Degenerate gains of Remark 1 (k1 = l1 l2 or k2 = l1 + l2) and the regions they give."))
    return Section(id="derivation", title="Derivation of the closed loop (KKT of the QP (21))", blocks=tuple(blocks), status=status)


def certificate_json(outcome: Any, validation: Any = None) -> str | None:
    """The certificate file text of a certify outcome, with the validation-by-simulation block when it ran.

    None when there is no certificate.  The validation block is the optional ``validation``
    key of the certificate format (not covered by the exact check; ``check-cert`` shows it).
    """
    cert = _get(outcome, "certificate")
    if cert is None:
        return None
    if validation is not None and hasattr(validation, "to_dict") and hasattr(cert, "with_validation"):
        cert = cert.with_validation(validation.to_dict())
    return cert.to_json()


def _lmi_block_eigs(cert: Any) -> dict[str, float]:
    """Smallest eigenvalue (float) of every LMI block of the certificate, re-derived by the checker's own code."""
    from ppmc_verify.checker import core as ck

    sysx = cert.system()
    V = cert.exact_variables()
    U = {j: V[f"U{j}"] for j, m in enumerate(sysx.modes) if m.E and f"U{j}" in V}
    W = {j: V[f"W{j}"] for j, m in enumerate(sysx.modes) if m.E and f"W{j}" in V}
    blocks = ck.lmi_matrices(sysx, V["T"], U, W)
    out = {}
    for name, M in blocks.items():
        A = np.array([[float(x) for x in r] for r in M], dtype=float)
        out[name] = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0]) if A.size else math.nan
    return out


def _certificate_section(ctx: _Ctx) -> Section:
    import hashlib

    rec = _record(ctx, "certificate")
    title = "Certificate for (29)"
    out = ctx.results.get("certificate")
    if out is None:
        return _unavailable_section("certificate", title, rec)
    blocks: list[Block] = [Paragraph(text=str(out.message))]
    rows = []
    for v, r in out.results.items():
        reason = r.message
        sd = r.structural_direction
        if sd:
            reason += f" — structural direction v = [{', '.join(sd.get('v', []))}] in {sd.get('lmi')} (found as {sd.get('found_as')})"
        rows.append((v, r.multipliers, r.status.value, fmt(r.margin, 4), reason))
    blocks.append(Table(columns=("variant", "multipliers", "verdict", "normalised margin", "outcome"), rows=tuple(rows), status_column=2,
                        caption="Every variant of (29) tried (design.md notes 4, 6, 7): literal as printed, Ω0 restricted to R²×{0} "
                        "with positive-definite or Johansson–Rantzer multipliers, and one common quadratic V as the baseline."))
    cert = out.certificate
    if cert is not None:
        d = cert.data
        text = certificate_json(out, ctx.results.get("validation")) or cert.to_json()
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        common = out.results.get("common")
        needed = ("not needed: a common quadratic V also certifies this gain set" if common is not None and common.success
                  else "needed: no common quadratic V was found")
        sc = d.get("scaling") or {}
        kv = [
            ("variant", f"{d.get('variant')} ({d.get('multipliers')} multipliers)"),
            ("interpretation", str(d.get("interpretation", ""))),
            ("piecewise form", needed),
            ("scaling", f"{sc.get('kind', '')}: time × {sc.get('time_scale')}, state diag({', '.join(sc.get('state', []))}), "
                        f"F rows diag({', '.join(sc.get('F_rows', []))})" if sc else "none"),
            ("solver", ", ".join(f"{k} {v}" for k, v in (d.get("solver") or {}).items() if k in ("name", "version", "status", "time", "via"))),
            ("normalised margin (scaled problem)", fmt(d.get("normalised_margin"), 4)),
            ("certificate file", ctx.results.get("_certificate_file") or "not written (library call without a file name)"),
            ("certificate SHA-256 (of the file's bytes)", sha),
            ("gain-set SHA-256 in the certificate", str(d.get("gainset_sha256"))),
        ]
        blocks.append(KeyValues(items=tuple(kv)))
        try:
            eigs = _lmi_block_eigs(cert)
        except Exception as exc:
            eigs = {}
            blocks.append(Paragraph(kind="warning", text=f"Eigenvalues of the LMI blocks could not be computed: {type(exc).__name__}: {exc}"))
        margins = d.get("margins") or {}
        names = list(dict.fromkeys([*margins.keys(), *eigs.keys()]))
        erows = []
        for n in names:
            mg = margins.get(n)
            mgf = float(__import__("fractions").Fraction(mg)) if mg is not None else None
            ev = eigs.get(n)
            erows.append((n, str(mg) if mg is not None else "—", fmt(mgf, 4), fmt(ev, 6),
                          fmt(ev / mgf, 4) if (ev is not None and mgf) else "—"))
        blocks.append(Table(columns=("LMI block", "stated margin (exact)", "margin", "λmin of the block", "λmin / margin"), rows=tuple(erows),
                            caption="Eigenvalue margins of every LMI, original coordinates: each block must be ≥ its stated margin × I "
                            "(strict inequalities as margins, note 7)."))
        chk = out.check
        if chk is not None:
            blocks.append(Paragraph(kind="text" if chk.success else "warning",
                                    text=f"Exact check of the written certificate (checker, rational arithmetic, no solver): {getattr(chk, 'verdict', chk.status)} — {chk.message}"))
            blocks.append(Table(columns=("check", "verdict", "detail"), status_column=1,
                                rows=tuple((c.name, "holds" if c.passed else "fails", c.detail) for c in chk.checks)))
            for note in getattr(chk, "notes", ()) or ():
                blocks.append(Paragraph(kind="note", text="Checker: " + str(note)))
        ub = d.get("ultimate_bound") or {}
        if "e_bound_rad" in ub:
            blocks.append(KeyValues(items=(
                ("ultimate bound on |e| (certificate)", f"{fmt(ub['e_bound_rad'], 4)} rad for ε∞ = {fmt(ub.get('eps_inf'))} rad/s²"),
                ("Appendix's own bound (39)", f"{fmt(ub.get('appendix_e_bound_rad'), 4)} rad"),
                ("sublevel set", f"V ≤ {fmt(ub.get('level'), 4)}"),
                ("method", str(ub.get("method", ""))),
            )))
        elif ub:
            blocks.append(Paragraph(kind="warning", text=f"Ultimate bound: {ub.get('error', ub)}"))
        c28 = d.get("condition_28") or {}
        if c28.get("evaluated"):
            blocks.append(Paragraph(kind="note", text=f"The certificate covers (29) only; condition (28) "
                                    f"{'holds' if c28.get('holds') else 'does NOT hold'} (m = {fmt(c28.get('m'))}). {c28.get('note', '')}"))
    elif out.check is not None:
        blocks.append(Paragraph(kind="warning", text=f"Exact check: {getattr(out.check, 'verdict', out.check.status)} — {out.check.message}"))
    return Section(id="certificate", title=title, blocks=tuple(blocks), status=status_of(out))


T_CONST = 1.0e3
"""[s] the time at which Fig. 6's 'constant performance functions' are taken (exp(-a t) underflows to 0)."""


def _phase_trajectories(cl: Any, starts: np.ndarray, t_end: float, dt: float) -> tuple[np.ndarray, ...]:
    """Trajectories of the closed loop (26) with e_d = 0, f = 0 and frozen t (Fig. 6a), RK4 on the derived law."""
    b = float(cl.model.b)

    def rhs(x: np.ndarray) -> np.ndarray:
        out = cl.law(T_CONST, x[:, 0], x[:, 1], 0.0, 0.0)
        return np.stack([x[:, 1], b * out.u], axis=1)

    x = starts.astype(float).copy()
    n = int(math.ceil(t_end / dt))
    path = np.empty((n + 1, *x.shape))
    path[0] = x
    for k in range(n):
        k1 = rhs(x)
        k2 = rhs(x + 0.5 * dt * k1)
        k3 = rhs(x + 0.5 * dt * k2)
        k4 = rhs(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        path[k + 1] = x
    return tuple(path[:, j, :] for j in range(x.shape[0]))


def _phase_plane_section(ctx: _Ctx, cert_info: Any = None) -> Section:
    model = ctx.model
    notes: list[Block] = []
    s1 = float(model.sigma1.limit)
    s2 = float(model.sigma2.limit)
    p1 = model.p1.p_inf
    p2 = model.p2.p_inf
    E1 = np.asarray(model.E1, dtype=float)
    E2 = -E1
    half = 3.0 * max(p1, p2)
    if abs(E1[1]) > 0:
        x2h = 2.5 * (abs(E1[0]) * half + max(abs(s1), abs(s2))) / abs(E1[1])
    else:
        x2h = model.l1 * max(p1, p2)
    traj: tuple[np.ndarray, ...] = ()
    cl = ctx.results.get("closed loop")
    if cl is None:
        rec = _record(ctx, "closed loop")
        notes.append(Paragraph(kind="unavailable", text=f"No trajectories: the closed-loop stage is {rec.outcome} ({rec.message})."))
    else:
        starts = np.array([[sx * half * 0.95, sy * x2h * 0.9] for sx in (-1, -0.5, 0.5, 1) for sy in (-1, 1)]
                          + [[-0.95 * half, 0.0], [0.95 * half, 0.0]])
        # Slowest closed-loop time constant of A and G sets the horizon; the step resolves the fastest.
        eig = np.concatenate([np.linalg.eigvals(cl.A), np.linalg.eigvals(cl.G)])
        re = np.abs(eig.real[eig.real < 0])
        t_end = min(6.0 / re.min(), 2.0) if re.size else 0.5
        dt = min(0.4 / re.max(), t_end / 200) if re.size else t_end / 2000  # RK4 is stable to 2.8/lambda
        try:
            traj = _phase_trajectories(cl, starts, t_end, dt)
        except Exception as exc:
            notes.append(Paragraph(kind="warning", text=f"Trajectories could not be computed: {type(exc).__name__}: {exc}"))
    level = None
    level_values: tuple[float, ...] = ()
    level_label = ""
    if cert_info is not None and cert_info.get("V") is not None:
        Vfun = cert_info["V"]
        gx = np.linspace(-half, half, 161)
        gy = np.linspace(-x2h, x2h, 161)
        GX, GY = np.meshgrid(gx, gy)
        try:
            GV = Vfun(GX, GY)
            finite = GV[np.isfinite(GV)]
            if finite.size:
                qs = np.quantile(finite, [0.02, 0.08, 0.2, 0.4, 0.7])
                level_values = tuple(sorted(set(float(q) for q in qs if q > 0)))
                level = (GX, GY, GV)
                level_label = "level sets of the certificate's V (36)"
        except Exception as exc:
            notes.append(Paragraph(kind="warning", text=f"Level sets of V could not be evaluated: {type(exc).__name__}: {exc}"))
    else:
        why = cert_info.get("why") if isinstance(cert_info, dict) else None
        notes.append(Paragraph(kind="unavailable", text="No level sets of V: " + (why or "no certificate is available") + "."))
    bound_level = cert_info.get("level") if isinstance(cert_info, dict) else None
    data = F.PhasePlaneData(E1=E1, E2=E2, sigma1=s1, sigma2=s2, p1=p1, p2=p2, x1_range=(-half, half), x2_range=(-x2h, x2h),
                            trajectories=traj, level_grid=level, level_values=level_values, level_label=level_label,
                            bound_level=bound_level if level is not None else None)
    svg, png = F.phase_plane_figure(data)
    fig = FigureBlock(id="fig-phase-plane", svg=svg, png=png,
                      caption="Phase plane of the error state with constant performance functions (t → ∞: p_i = p_i,∞, ε = δ1/L), "
                      f"like Fig. 6: regions Ω0, Ω1, Ω2 of (25), the switching surfaces E_iᵀx + σ_i = 0 (σ1 = {fmt(s1)}, σ2 = {fmt(s2)}), "
                      "the envelope −p1 ≤ x1 ≤ p2"
                      + (", trajectories of the derived closed loop with e_d = 0" if traj else "")
                      + (", level sets of the certificate's V" if level_values else "")
                      + (f", shaded: the certificate's ultimate-bound set V ≤ c* = {fmt(bound_level, 4)} (for |e_d| ≤ ε∞)" if bound_level and level is not None else "")
                      + ".")
    return Section(id="phase-plane", title="Phase plane (like Fig. 6)", blocks=(fig, *notes))


def _envelope_clearance(r: Any) -> float | None:
    """min over samples (after entry into the envelope) of min(e + p1, p2 - e) [rad]; < 0 is a violation."""
    e, p1, p2, t = (np.asarray(getattr(r, k), dtype=float) for k in ("e", "p1", "p2", "t"))
    if e.size == 0 or not np.isfinite(e).any():
        return None
    m = r.metrics
    start = 0.0 if m.starts_inside else (m.entry_time if m.entry_time is not None else math.inf)
    sel = t >= start
    if not sel.any():
        return None
    c = np.minimum(e[sel] + p1[sel], p2[sel] - e[sel])
    return float(np.nanmin(c))


_METRIC_COLUMNS = (
    ("violation_fraction", "violation fraction", 4),
    ("max_violation", "max violation [rad]", 4),
    ("entry_time", "entry time [s]", 4),
    ("max_abs_error_ss", "max |e| steady [rad]", 4),
    ("rms_error_ss", "RMS e steady [rad]", 4),
    ("max_current", "max |i_q*| [A]", 4),
    ("saturated_fraction", "saturated fraction", 3),
    ("active_fraction", "C1/C2 active fraction", 3),
    ("ill_defined_at", "PPC ill-defined at [s]", 4),
    ("max_abs_d", "max |d| [rad/s²]", 4),
    ("max_abs_d_dot", "max |ḋ| [rad/s³]", 4),
    ("diverged", "diverged", 3),
)


def _case_block(ctx: _Ctx, cr: CaseRuns) -> list[Block]:
    blocks: list[Block] = []
    scn = cr.scenario
    desc = _get(scn, "description", default="") or f"Case {cr.case}"
    dur = float(_get(scn, "duration", default=math.nan)) * ctx.duration_scale
    blocks.append(Paragraph(kind="text", text=f"Case {cr.case}: {desc}. Duration {fmt(dur)} s"
                            + (f" (scaled by {fmt(ctx.duration_scale)} from {fmt(_get(scn, 'duration'))} s)" if ctx.duration_scale != 1.0 else "")
                            + "; sampled-data controller at the DSP rate with ZOH; plant with the true inertia."))
    traces = []
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is None:
            continue
        if not r.applicable:
            continue
        omega_ref = ctx.model.reference(r.t, 1)
        traces.append(F.Trace(controller=ctrl, t=r.t, e=r.e, omega=r.omega, u_cmd=r.u_cmd, p1=r.p1, p2=r.p2, omega_ref=omega_ref))
    if traces:
        switches = tuple(getattr(getattr(scn, "load", None), "switch_times", ()) or ())
        sw = next((x for x in switches if x > 0 and x <= dur), None)
        i_max = getattr(ctx.gs.plant, "i_max", None)
        svg, png = F.case_figure(traces, i_max=i_max, load_switch=sw)
        blocks.append(FigureBlock(id=f"fig-case-{cr.case}", svg=svg, png=png,
                                  caption=f"Case {cr.case} (like Fig. {3 + CASES.index(cr.case) if cr.case in CASES else '?'}): (a) tracking error "
                                  "with the envelope −p1 ≤ e ≤ p2, (b) angular velocity, (c) q-axis current reference; "
                                  + ", ".join(F.LABELS[t.controller] for t in traces) + " overlaid"
                                  + ("; dash-dotted line: load switch" if sw is not None else "") + "."))
    # Metrics as rows, controllers as columns: fits a printed page.
    cols = []
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is None:
            cols.append(["run failed"] + ["—"] * (len(_METRIC_COLUMNS) + 1))
        elif not r.applicable:
            cols.append(["not applicable"] + ["—"] * (len(_METRIC_COLUMNS) + 1))
        else:
            m = r.metrics
            cols.append(["ok", fmt(_envelope_clearance(r), 4), *(fmt(getattr(m, k, None), d) for k, _, d in _METRIC_COLUMNS)])
    labels = ["run", "min envelope clearance [rad]", *(lab for _, lab, _ in _METRIC_COLUMNS)]
    rows = tuple((lab, *(c[j] for c in cols)) for j, lab in enumerate(labels))
    blocks.append(Table(columns=("metric", *(F.LABELS[c] for c in CONTROLLERS)), rows=rows,
                        caption=f"Case {cr.case} metrics (clearance = min over t after entry of min(e + p1, p2 − e); negative = outside; "
                        "'steady' = after the transient, t ≥ t_ss of the simulation stage)."))
    notes = []
    for ctrl in CONTROLLERS:
        r = cr.runs.get(ctrl)
        if r is not None and (not r.applicable or (r.message and r.message != "ok")):
            notes.append(f"{F.LABELS[ctrl]}: {r.message}")
        if ctrl in cr.errors:
            notes.append(f"{F.LABELS[ctrl]}: run failed — {cr.errors[ctrl]}")
    for n in notes:
        blocks.append(Paragraph(kind="note", text=n))
    r = cr.runs.get("ppmc")
    if r is not None:
        m = r.metrics
        blocks.append(Paragraph(kind="text" if (m.d_within_delta0 and m.d_dot_within_delta1) else "warning",
                                text=f"Assumption 1 in this run (note 10): max |d| = {fmt(m.max_abs_d)} vs δ0 = {fmt(m.delta0)} "
                                f"({'within' if m.d_within_delta0 else 'EXCEEDED'}); max |ḋ| = {fmt(m.max_abs_d_dot)} vs δ1 = {fmt(m.delta1)} "
                                f"({'within' if m.d_dot_within_delta1 else 'EXCEEDED'}); a-priori bounds from the load profile and "
                                f"the inertia mismatch: |d| ≤ {fmt(m.d_bound_apriori)}, |ḋ| ≤ {fmt(m.d_dot_bound_apriori)}."))
    return blocks


def _cases_section(ctx: _Ctx) -> Section:
    rec = _record(ctx, "simulation")
    sim = ctx.results.get("simulation")
    title = "Simulation of Cases I–III (like Figs. 3–5)"
    if sim is None:
        return _unavailable_section("cases", title, rec)
    blocks: list[Block] = []
    interp = None
    for cr in sim.values():
        for r in cr.runs.values():
            interp = interp or tuple(getattr(r, "interpretation", ()) or ())
    if interp:
        blocks.append(Paragraph(kind="note", text="Simulation interpretation: " + "; ".join(s.rstrip(".; ") for s in interp) + "."))
    for cr in sim.values():
        blocks.extend(_case_block(ctx, cr))
    blocks.extend(_validation_blocks(ctx))
    return Section(id="cases", title=title, blocks=tuple(blocks), status=_simulation_verdict(ctx).status)


def _validation_blocks(ctx: _Ctx) -> list[Block]:
    """Certificate validation by simulation: V along the runs and Theorem 1 where its preconditions hold."""
    rec = _record(ctx, "validation")
    v = ctx.results.get("validation")
    if v is None:
        word = {"unavailable": "not available", "skipped": "skipped"}.get(rec.outcome, "failed")
        return [Paragraph(kind="unavailable", text=f"Certificate validation by simulation {word}: {rec.message}.")]
    blocks: list[Block] = [Paragraph(kind="text" if status_of(v) is Status.HOLDS else "warning",
                                     text=f"Certificate validation by simulation: {status_of(v).value} — {v.message} "
                                     f"(ultimate-bound level {fmt(v.level)}, ε∞ = {fmt(v.eps_inf)}; {fmt(v.seconds, 3)} s).")]
    rows = []
    for r in v.runs:
        rows.append((r.name, fmt(r.e0, 4), "yes" if r.x0_in_Cbar else "no", "yes" if r.preconditions_hold else "no",
                     "yes" if r.envelope_held else "no", r.theorem1, f"{r.V_increases}/{r.V_samples_checked}", r.certificate,
                     "yes" if r.diverged else "no"))
    blocks.append(Table(columns=("run", "e(0) [rad]", "x(0) in C̄", "Thm 1 preconditions", "envelope held", "Theorem 1",
                                 "V increases / checked", "certificate", "diverged"), rows=tuple(rows),
                        caption="Each run compared with Theorem 1 (only where its preconditions hold) and with the certificate's V "
                        "(must decrease outside its ultimate-bound set where the bound's assumptions hold)."))
    for line in getattr(v, "interpretation", ()) or ():
        blocks.append(Paragraph(kind="note", text=str(line)))
    return blocks


def _sampled_section(ctx: _Ctx) -> Section:
    rec = _record(ctx, "sampled data")
    title = "Sampled-data analysis (note 9)"
    res = ctx.results.get("sampled data")
    if res is None:
        return _unavailable_section("sampled-data", title, rec, extra=_variants_blocks(ctx))
    blocks: list[Block] = [Paragraph(kind="text" if res.status is Status.HOLDS else "warning",
                                     text=f"Verdict: {res.status.value} — {res.message}.")]
    h = float(res.sample_period)
    rows = []
    for r in res.rows:
        hc = r.critical_period
        rows.append((r.mode, f"K1 = {fmt(r.K1)}, K2 = {fmt(r.K2)}", r.configuration, fmt(r.spectral_radius, 5),
                     "holds" if r.stable else "fails", fmt(hc, 4), fmt(1.0 / hc if hc else None, 4)))
    blocks.append(Table(columns=("mode", "gains", "configuration", "spectral radius", "stable (ρ < 1)", "critical period [s]", "critical rate [Hz]"),
                        rows=tuple(rows), status_column=4,
                        caption=f"ZOH-discretised closed loop of each PPMC mode at h = {fmt(h)} s ({fmt(1 / h)} Hz); configurations are cumulative "
                        "(ideal → inertia mismatch → observer → velocity measurement → computation delay)."))
    cont = getattr(res, "continuous_stable", {}) or {}
    if cont:
        blocks.append(Paragraph(text="Continuous-time (no ZOH) stability of each mode's homogeneous loop: "
                                + ", ".join(f"{k}: {'stable' if v else 'unstable'}" for k, v in cont.items()) + "."))
    for line in getattr(res, "interpretation", ()) or ():
        blocks.append(Paragraph(kind="note", text=str(line)))
    sim = ctx.results.get("simulation")
    if sim is not None:
        act = []
        for case, cr in sim.items():
            r = cr.runs.get("ppmc")
            if r is not None and r.metrics.active_fraction is not None:
                act.append(f"Case {case}: {fmt(r.metrics.active_fraction, 3)}")
        if act:
            blocks.append(Paragraph(text="Fraction of samples with C1 or C2 active in the sampled-data simulation (where the active "
                                    "mode's discrete loop governs): " + "; ".join(act) + "."))
    blocks.extend(_variants_blocks(ctx))
    return Section(id="sampled-data", title=title, blocks=tuple(blocks), status=res.status)


def _sampled_verdict(ctx: _Ctx) -> VerdictEntry:
    rec = _record(ctx, "sampled data")
    res = ctx.results.get("sampled data")
    if res is None:
        return VerdictEntry(name="Sampled data", status=Status.NOT_ESTABLISHED, reason=f"sampled-data stage {rec.outcome}: {rec.message}")
    full = [r for r in res.rows if r.configuration == "full"]
    worst = max(full, key=lambda r: r.spectral_radius) if full else None
    margin = f"max spectral radius {fmt(worst.spectral_radius, 4)} ({worst.mode} mode)" if worst else ""
    return VerdictEntry(name="Sampled data", status=res.status, reason=str(res.message), margin=margin)


def _record(ctx: _Ctx, name: str) -> StageRecord:
    for r in ctx.stages:
        if r.name == name:
            return r
    return StageRecord(name=name, outcome="unavailable", seconds=0.0, message="stage was not run")


def _interpretations_section(ctx: _Ctx) -> Section:
    notes = _interpretation_notes(ctx)
    rows = tuple((str(n), title, text) for n, title, text in notes)
    return Section(
        id="interpretations",
        title="Interpretations used (design.md notes 1–12)",
        blocks=(
            Paragraph(text="The paper leaves these points to the reader; only the notes that applied to this build are listed, "
                      "each with the interpretation chosen."),
            Table(columns=("note", "topic", "interpretation used"), rows=rows),
        ),
    )


def _interpretation_notes(ctx: _Ctx) -> list[tuple[int, str, str]]:
    """The design.md notes that applied to this build, each with the interpretation actually used."""
    out: list[tuple[int, str, str]] = []
    ok = {r.name for r in ctx.stages if r.outcome == "ok"}
    impl = ctx.gs.implementation
    cond = ctx.results.get("conditions")
    if "conditions" in ok:
        ss = [r for r in _condition_rows(cond) if _row_field(r, "equation") == "sigma-sum"]
        ss_txt = f" Here σ1 + σ2 ≥ 0 {_row_status(ss[0]).value}." if ss else ""
        out.append((1, "Feasibility of the QP",
                    "Both the sufficient per-constraint condition (17) and the exact condition σ1(t) + σ2(t) ≥ 0 are reported;"
                    f" where the QP is infeasible the controller applies the documented fallback '{impl.infeasible_fallback}'." + ss_txt))
        out.append((2, "'For all t ≥ 0'",
                    "Each condition is a sum of exponentials in t, decided exactly over [0, ∞) by root isolation (not on a time grid); "
                    "the worst t (or the limit t → ∞) and the margin are reported. The figures only illustrate."))
        out.append((3, "Theorem 2's m", f"The smallest admissible m = 4 λmax(P_G) ‖E_1‖ = {fmt(_get(cond, 'm'), 6)} is used, "
                    "with P_G from Gᵀ P_G + P_G G = −I."))
    cert = ctx.results.get("certificate")
    if cert is not None:
        res = getattr(cert, "results", {}) or {}
        lit = res.get("literal")
        if lit is not None:
            sd = lit.structural_direction or {}
            why = (f" — the tool found the structural direction v = [{', '.join(sd.get('v', []))}] in {sd.get('lmi')}" if sd else "")
            out.append((4, "(29a) as printed",
                        f"The literal (29) in R³ was tried: {lit.status.value}{why}. The certificate uses Ω0 restricted to x̄0 ∈ R² × {{0}}."))
        pd, jr = res.get("restricted-pd"), res.get("restricted-jr")
        if pd is not None or jr is not None:
            parts = []
            if pd is not None:
                parts.append(f"positive-definite M_i, N_i as printed: {pd.status.value} ({pd.message})")
            if jr is not None:
                parts.append(f"Johansson–Rantzer symmetric nonnegative-entry multipliers: {jr.status.value}")
            out.append((6, "Region multipliers", "; ".join(parts) + ". The J&R multipliers are valid where σ_i ≥ 0, i.e. where (17) holds."))
        chosen = getattr(cert, "certificate", None)
        sc = (chosen.data.get("scaling") or {}) if chosen is not None else {}
        out.append((7, "Strict LMIs and numerics",
                    "Strict inequalities as explicit margins with a norm bound on the variables; power-of-two time and state scaling"
                    + (f" (time × {sc.get('time_scale')})" if sc else "")
                    + " mapped back exactly; a certificate with headroom (not the max-margin point); only solver status 'optimal' "
                    "is accepted, and the rounded certificate is re-checked exactly in rational arithmetic; infeasibility is "
                    "reported with its structural direction where one exists."))
    der = ctx.results.get("derivation")
    if der is not None:
        diffs = tuple(_get(der, "printed_differences", default=()) or ())
        out.append((5, "Typo in F_i", "F_i uses lᵀ = [l1 l2, l1 + l2] (the paper prints l2 + l2)"
                    + (f"; the derivation detects the print's difference: {diffs[0]}" if diffs else "") + "."))
    if ctx.model.degenerate:
        cl = ctx.results.get("closed loop")
        out.append((8, "Remark 1 (degenerate gains)", "k1 = l1 l2 or k2 = l1 + l2: an entry of E_i is zero. "
                    + (str(cl.degenerate_description) if cl is not None and cl.degenerate_description else "")))
    if "sampled data" in ok or "simulation" in ok:
        out.append((9, "Sampled data", "The ZOH-discretised modes are analysed at the DSP rate (spectral radius, critical period) "
                    "and Cases I–III are simulated with the controller sampled at "
                    f"{fmt(ctx.gs.controller.sample_rate)} Hz and zero-order hold."))
    sim = ctx.results.get("simulation")
    if sim is not None:
        out.append((10, "Assumption 1", "The lumped disturbance d (load and inertia mismatch) actually produced in each run is "
                    f"compared with δ0 = {fmt(ctx.gs.disturbance.delta0)} and δ1 = {fmt(ctx.gs.disturbance.delta1)} (see each case)."))
        try:
            ppc = ctx.results.get("_ppc_report")
            if ppc is None:
                from ppmc_verify.theory.ppc_derivation import ppc_derivation_report

                ppc = ppc_derivation_report()
            out.append((11, "The classic PPC (31)", "Re-derived with sympy from η, r, a1, a2: " + str(ppc.get("message", ""))))
        except Exception as exc:  # the PPC derivation belongs to the simulation stage; say if it is missing
            out.append((11, "The classic PPC (31)", f"re-derivation report not available ({type(exc).__name__}: {exc})"))
    if "simulation" in ok or "sampled data" in ok or "implementation variants" in ok:
        out.append((12, "Choices the paper leaves open",
                     f"observer fed the {impl.observer_current} current; current bound in the QP: {'yes' if impl.current_bound_in_qp else 'no'}; "
                     f"computation delay {impl.delay_samples} sample(s); velocity measurement '{impl.velocity}'"
                     + (f" ({impl.encoder_lines} lines ×4)" if impl.velocity == "encoder" else "")
                     + f"; infeasible-QP fallback '{impl.infeasible_fallback}' (gain set [implementation], defaults stated in the gain set table)."
                     + (" Each alternative is also simulated alone in Cases II and III (table in the sampled-data section)."
                        if "implementation variants" in ok else "")))
    out.sort(key=lambda r: r[0])
    return out


def _verdicts(ctx: _Ctx, cond_section: Section) -> list[VerdictEntry]:
    cond = ctx.results.get("conditions")
    out: list[VerdictEntry] = []
    if cond is None:
        reason = f"conditions stage {_record(ctx, 'conditions').outcome}: {_record(ctx, 'conditions').message}"
        out.append(VerdictEntry(name="Theorem 1", status=Status.NOT_ESTABLISHED, reason=reason))
        t2 = VerdictEntry(name="Theorem 2", status=Status.NOT_ESTABLISHED, reason=reason)
    else:
        out.append(_theorem1_verdict(cond))
        t2 = _theorem2_verdict(ctx, cond)
    out.append(t2)
    out.append(_certificate_verdict(ctx))
    out.append(_simulation_verdict(ctx))
    out.append(_sampled_verdict(ctx))
    return out


def _rows_for(cond: Any, *eqs: str) -> list[Any]:
    return [r for r in _condition_rows(cond) if _row_field(r, "equation") in eqs]


def _worst_row(rows: Sequence[Any]) -> Any:
    def key(r: Any) -> tuple[int, float]:
        st = _row_status(r)
        rel = _row_field(r, "relative_margin")
        mar = _row_field(r, "margin")
        v = rel if rel is not None else mar
        v = float(v) if v is not None and np.isfinite(v) else math.inf
        return (0 if st is Status.FAILS else 1 if st is not Status.HOLDS else 2, v)

    return min(rows, key=key) if rows else None


def _row_summary(r: Any) -> str:
    eq = _row_field(r, "equation")
    i = _row_field(r, "i")
    return f"{eq}{'' if i is None else f', i = {i}'}"


def _margin_text(r: Any) -> str:
    if r is None:
        return ""
    mar = _row_field(r, "margin")
    rel = _row_field(r, "relative_margin")
    wt = _row_field(r, "worst_t")
    parts = [f"margin {fmt(mar, 4)}"]
    if rel is not None:
        parts.append(f"relative {fmt(rel, 3)}")
    if wt is not None:
        parts.append("as t → ∞" if math.isinf(float(wt)) else f"at t = {fmt(wt, 4)} s")
    return f"{_row_summary(r)}: " + ", ".join(parts)


_FIX_NAMES = {"delta0_max": "δ0 ≤", "delta1_max": "δ1 ≤", "disturbance_scale_max": "(δ0, δ1) scaled by ≤", "L_min": "L ≥",
              "m_max": "m ≤"}


def _fix_text(rows: Sequence[Any]) -> str:
    """The conditions stage's single-parameter limit values for failing rows (the strictest over the rows)."""
    fixes: dict[str, list[float | None]] = {}
    for r in rows:
        for k, v in (_row_field(r, "fix") or {}).items():
            fixes.setdefault(k, []).append(v)
    parts = []
    for k, vals in fixes.items():
        if vals and all(v is not None for v in vals):
            v = max(vals) if k == "L_min" else min(vals)
            parts.append(f"{_FIX_NAMES.get(k, k)} {fmt(v, 4)}")
    if not parts:
        return ""
    return " (it would hold with " + " or ".join(parts) + ", others fixed)"


def _theorem1_verdict(cond: Any) -> VerdictEntry:
    rows = _rows_for(cond, "(17)")
    init = _rows_for(cond, "initial")
    st17 = combine([_row_status(r) for r in rows])
    worst = _worst_row(rows)
    if st17 is not Status.HOLDS:
        bad = [r for r in rows if _row_status(r) is not Status.HOLDS]
        reason = "(17) fails for " + ", ".join(f"i = {_row_field(r, 'i')}" for r in bad) + "; " + (str(_row_field(bad[0], "detail") or ""))
        return VerdictEntry(name="Theorem 1", status=st17, reason=reason.rstrip("; "), margin=_margin_text(_worst_row(bad)))
    sti = combine([_row_status(r) for r in init]) if init else Status.NOT_ESTABLISHED
    if sti is Status.HOLDS:
        return VerdictEntry(name="Theorem 1", status=Status.HOLDS,
                            reason="(17) holds for i = 1, 2 on [0, ∞) and the initial state lies in C̄: the envelope is forward invariant "
                            "(given Assumption 1 with the gain set's δ0, δ1).",
                            margin=_margin_text(worst))
    detail = ", ".join(f"{str(_row_field(r, 'name') or _row_field(r, 'equation')).split(' ')[0]} = {fmt(_row_field(r, 'value'), 4)}"
                       for r in init if _row_status(r) is not Status.HOLDS)
    # x(0) outside C-bar makes Theorem 1 inapplicable from that state, not false (conditions stage, same reading).
    return VerdictEntry(name="Theorem 1", status=Status.NOT_ESTABLISHED,
                        reason="(17) holds for i = 1, 2, but x(0) is outside C̄, so Theorem 1 does not apply from the initial state "
                        "(only Theorem 2's finite-time entry covers it): " + (detail or "no initial-condition rows") + ".",
                        margin=_margin_text(worst))


def _theorem2_verdict(ctx: _Ctx, cond: Any) -> VerdictEntry:
    rows = _rows_for(cond, "(28)")
    st28 = combine([_row_status(r) for r in rows])
    worst = _worst_row(rows)
    cert_v = _certificate_verdict(ctx)
    if st28 is Status.FAILS:
        bad = [r for r in rows if _row_status(r) is Status.FAILS]
        return VerdictEntry(name="Theorem 2", status=Status.FAILS,
                            reason="(28) fails for " + ", ".join(f"i = {_row_field(r, 'i')}" for r in bad)
                            + f" with the smallest admissible m = {fmt(_get(cond, 'm'), 4)}" + _fix_text(bad)
                            + f"; certificate for (29): {cert_v.status.value}.",
                            margin=_margin_text(_worst_row(bad)))
    if cert_v.status is not Status.HOLDS:
        return VerdictEntry(name="Theorem 2", status=Status.NOT_ESTABLISHED if cert_v.status is not Status.FAILS else Status.FAILS,
                            reason=f"(28) {st28.value}; the LMIs (29) are not certified: {cert_v.reason}", margin=_margin_text(worst))
    if st28 is Status.HOLDS:
        return VerdictEntry(name="Theorem 2", status=Status.HOLDS,
                            reason="(28) holds for i = 1, 2 on [0, ∞) and the LMIs (29) have an exactly checked certificate "
                            "(given Assumption 1 with the gain set's δ0, δ1).",
                            margin=_margin_text(worst))
    return VerdictEntry(name="Theorem 2", status=Status.NOT_ESTABLISHED, reason=f"(28): {st28.value}", margin=_margin_text(worst))


def _certificate_verdict(ctx: _Ctx) -> VerdictEntry:
    rec = _record(ctx, "certificate")
    out = ctx.results.get("certificate")
    if out is None:
        return VerdictEntry(name="Certificate", status=Status.NOT_ESTABLISHED, reason=f"certificate stage {rec.outcome}: {rec.message}")
    st = status_of(out)
    margin = ""
    cert = out.certificate
    if cert is not None:
        ub = cert.data.get("ultimate_bound") or {}
        margin = f"normalised margin {fmt(cert.data.get('normalised_margin'), 3)}"
        if "e_bound_rad" in ub:
            margin += f"; ultimate bound |e| ≤ {fmt(ub['e_bound_rad'], 3)} rad"
    if st is Status.HOLDS and out.check is not None and out.check.success:
        reason = f"LMIs (29) certified ({out.variant}) and the written certificate passed the exact rational check."
    else:
        reason = str(out.message)
    return VerdictEntry(name="Certificate", status=st if (st is not Status.HOLDS or (out.check is not None and out.check.success)) else Status.NOT_ESTABLISHED,
                        reason=reason, margin=margin)


def _simulation_verdict(ctx: _Ctx) -> VerdictEntry:
    """The PPMC in Cases I-III: no divergence; envelope entered and kept (after entry); certificate validation if any."""
    rec = _record(ctx, "simulation")
    sim = ctx.results.get("simulation")
    if sim is None:
        return VerdictEntry(name="Simulation", status=Status.NOT_ESTABLISHED, reason=f"simulation stage {rec.outcome}: {rec.message}")
    problems: list[str] = []
    missing: list[str] = []
    worst: tuple[float, str] | None = None
    assumption: list[str] = []
    for case, cr in sim.items():
        r = cr.runs.get("ppmc")
        if r is None:
            missing.append(f"Case {case}: {cr.errors.get('ppmc', 'no run')}")
            continue
        m = r.metrics
        if m.diverged:
            problems.append(f"Case {case}: diverged at t = {fmt(m.diverged_at)} s")
        elif m.entry_time is None and not m.starts_inside:
            problems.append(f"Case {case}: never entered the envelope")
        elif m.violation_fraction > 0:
            problems.append(f"Case {case}: left the envelope ({fmt(m.violation_fraction, 3)} of samples, worst {fmt(m.max_violation, 3)} rad)")
        c = _envelope_clearance(r)
        if c is not None and (worst is None or c < worst[0]):
            worst = (c, case)
        if not (m.d_within_delta0 and m.d_dot_within_delta1):
            assumption.append(case)
    margin = f"min envelope clearance {fmt(worst[0], 4)} rad (Case {worst[1]})" if worst else ""
    a_note = (f" Assumption 1 (|d| ≤ δ0, |ḋ| ≤ δ1) was exceeded in Case(s) {', '.join(assumption)}." if assumption else "")
    val = _validation_status(ctx)
    if problems:
        return VerdictEntry(name="Simulation", status=Status.FAILS, reason="PPMC: " + "; ".join(problems) + "." + a_note, margin=margin)
    if missing:
        return VerdictEntry(name="Simulation", status=Status.NOT_ESTABLISHED, reason="PPMC runs missing: " + "; ".join(missing), margin=margin)
    if val is not None and val[0] is not Status.HOLDS:
        return VerdictEntry(name="Simulation", status=val[0], reason="PPMC kept the envelope in Cases I–III, but certificate validation: " + val[1] + a_note, margin=margin)
    extra = f" Certificate validation: {val[1]}" if val is not None else ""
    return VerdictEntry(name="Simulation", status=Status.HOLDS,
                        reason="PPMC in Cases I–III (sampled-data, true inertia, saturation): no divergence, envelope entered and never left after entry."
                        + a_note + extra, margin=margin)


def _validation_status(ctx: _Ctx) -> tuple[Status, str] | None:
    """(status, message) of certificate validation by simulation, or None when it did not run."""
    v = ctx.results.get("validation")
    if v is None:
        return None
    return status_of(v), str(_get(v, "message", default=""))


def _cert_info(ctx: _Ctx) -> dict[str, Any]:
    out = ctx.results.get("certificate")
    if out is None or out.certificate is None:
        why = "no certificate is available" if out is None else f"no certificate ({out.message})"
        return {"V": None, "why": why}
    from ppmc_verify.certificate.lyapunov import lyapunov_value

    cert = out.certificate
    s1 = float(ctx.model.sigma1.limit)
    s2 = float(ctx.model.sigma2.limit)

    def V(GX: np.ndarray, GY: np.ndarray) -> np.ndarray:
        X = np.column_stack([GX.ravel(), GY.ravel()])
        val, _ = lyapunov_value(cert, X, s1, s2)
        return np.asarray(val, dtype=float).reshape(GX.shape)

    ub = cert.data.get("ultimate_bound") or {}
    return {"V": V, "level": float(ub["level"]) if isinstance(ub, dict) and "level" in ub else None}


def _assemble(ctx: _Ctx, source: str) -> tuple[list[Section], list[VerdictEntry]]:
    cond_section, _ = _conditions_section(ctx, _record(ctx, "conditions"))
    sections = [
        _gainset_section(ctx.gs, source),
        _interpretations_section(ctx),
        _derivation_section(ctx),
        cond_section,
        _certificate_section(ctx),
        _phase_plane_section(ctx, _cert_info(ctx)),
        _cases_section(ctx),
        _sampled_section(ctx),
    ]
    return sections, _verdicts(ctx, cond_section)


def _reproducibility_section(ctx: _Ctx, command: str, generated: str, versions: Sequence[tuple[str, str]]) -> Section:
    stage_rows = tuple((s.name, s.outcome, f"{s.seconds:.2f}", s.message) for s in ctx.stages)
    return Section(
        id="reproducibility",
        title="Reproducibility",
        blocks=(
            KeyValues(items=(
                ("command line", command),
                ("date (UTC)", generated),
                ("gain set", ctx.gs.name),
                ("gain-set SHA-256", ctx.gs.sha256()),
                ("simulation duration scale", fmt(ctx.duration_scale)),
                ("source revision", _source_revision()),
                ("python", sys.version.split()[0]),
                ("platform", platform.platform()),
            )),
            Table(columns=("package", "version"), rows=tuple(versions), caption="Tool and dependency versions."),
            Table(columns=("stage", "outcome", "time [s]", "message"), rows=stage_rows, caption="Pipeline stages of this build."),
        ),
    )


def _source_revision() -> str:
    """The git revision of the package source when it is a checkout (else 'not a git checkout')."""
    import subprocess
    from pathlib import Path

    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return "not a git checkout"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "--", str(here.parent)],
                               capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + (" (package sources modified since)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def _versions() -> tuple[tuple[str, str], ...]:
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for pkg in ("ppmc-verify", "numpy", "scipy", "sympy", "cvxpy", "clarabel", "control", "pydantic", "matplotlib", "jinja2", "weasyprint"):
        try:
            out.append((pkg, version(pkg)))
        except PackageNotFoundError:
            out.append((pkg, "not installed"))
    return tuple(out)


# --------------------------------------------------------------------------- entry point


def build_report(
    gainset: GainSet | str | None = None,
    *,
    duration_scale: float = 1.0,
    command: str | None = None,
    source: str | None = None,
    progress: Callable[[str], None] | None = None,
    certificate_file: str | None = None,
    skip: Sequence[str] = (),
    parallel: bool = False,
) -> ReportModel:
    """Run the whole pipeline on ``gainset`` and assemble the report.

    Parameters
    ----------
    gainset
        A :class:`GainSet`, a path to a gain-set TOML file, or None for the
        embedded default (the paper's PMSM experiment).
    duration_scale
        Factor on every scenario's duration (1.0 = the paper's durations); the
        tests use a reduced value to stay fast.  Recorded in the report.
    command
        The command line to record (default: ``sys.argv``).
    source
        Where the gain set came from (file name), for the report.
    progress
        Called with each stage's name when it finishes (the CLI's progress bar).
    parallel
        Run the Case I-III simulations and the certificate validation in two
        forked worker processes, overlapping the other stages (results identical
        to serial runs; serial fallback where processes are unavailable).  Off by
        default: with the simulator's current speed the process start-up and
        contention on 2 cores cost more than they save (benchmarks/README.md).
    skip
        Stage names (of ``STAGE_NAMES``) not to run; their sections and verdicts
        then say so (for quick partial reports).
    certificate_file
        The file name the certificate will be written to (stated in the report;
        :func:`ppmc_verify.report.write_report` writes ``certificate_json`` there).

    Returns
    -------
    ReportModel
        Never raises for a failed stage: the failure is a section and a
        *not established* verdict.  Raises :class:`~ppmc_verify.errors.InputError`
        for a bad gain set or option.
    """
    from ppmc_verify.errors import InputError

    if not (isinstance(duration_scale, (int, float)) and math.isfinite(duration_scale) and 0 < duration_scale <= 1.0):
        raise InputError(f"duration_scale = {duration_scale!r}: must be a number in (0, 1]")
    if gainset is None or isinstance(gainset, str):
        src = source or (gainset if isinstance(gainset, str) else "embedded default (the paper's PMSM experiment)")
        gs = load_gainset(gainset)
    else:
        gs = gainset
        src = source or "GainSet object"
    model = build_model(gs)
    ctx = _Ctx(gs=gs, model=model, duration_scale=float(duration_scale), advance=progress or (lambda name: None))
    ctx.results["_certificate_file"] = certificate_file
    unknown = [x for x in skip if x not in STAGE_NAMES]
    if unknown:
        raise InputError(f"skip = {unknown[0]!r}: not a stage; stages are {', '.join(STAGE_NAMES)}")
    ctx.skip = frozenset(skip)
    ctx.parallel = bool(parallel)
    _start_simulations(ctx)

    cond_result, cond_rec = ctx.run("conditions", lambda: _stage_conditions(ctx))
    ctx.run("derivation", lambda: _stage_derivation(ctx))
    ctx.run("closed loop", lambda: _stage_closed_loop(ctx))
    ctx.run("certificate", lambda: _stage_certificate(ctx))
    ctx.run("simulation", lambda: _stage_simulation(ctx))
    ctx.run("sampled data", lambda: _stage_sampled(ctx))
    ctx.run("validation", lambda: _stage_validation(ctx))
    ctx.run("implementation variants", lambda: _stage_variants(ctx))

    pool = ctx.results.pop("_sim_pool", None)
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)
    t0 = time.perf_counter()
    sections, verdicts = _assemble(ctx, src)
    generated = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    cmd = command if command is not None else "build_report(...) (library call: " + " ".join(sys.argv) + ")"
    versions = _versions()
    ctx.stages.append(StageRecord(name="figures and sections", outcome="ok", seconds=time.perf_counter() - t0))
    ctx.advance("figures")
    sections = tuple(s for s in sections) + (_reproducibility_section(ctx, cmd, generated, versions),)
    return ReportModel(
        title=f"Verification report: {gs.name}",
        gainset_name=gs.name,
        gainset_sha256=gs.sha256(),
        verdicts=tuple(verdicts),
        sections=sections,
        stages=tuple(ctx.stages),
        generated=generated,
        command=cmd,
        versions=versions,
        duration_scale=float(duration_scale),
        certificate_json=certificate_json(ctx.results.get("certificate"), ctx.results.get("validation")),
        certificate_file=certificate_file,
    )


__all__ = [
    "Block",
    "FigureBlock",
    "KeyValues",
    "MathBlock",
    "MathLine",
    "MathMatrix",
    "Paragraph",
    "ReportModel",
    "SECTION_IDS",
    "Section",
    "StageRecord",
    "Table",
    "VERDICT_NAMES",
    "VerdictEntry",
    "build_report",
]
