"""Stage evaluators of a sweep: the per-point computations (conditions, lmi, simulation) and their registry.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError, PpmcError
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.sweep.points import Point, scenario_values
from ppmc_verify.sweep.spec import LOAD_DEFAULTS, SCENARIO_TO_BATCH, SweepSpec, simulation_batch_plan
from ppmc_verify.verdicts import ADMISSIBLE


@dataclass(frozen=True)
class Evaluator:
    """A per-point computation.

    ``evaluate(gainsets, spec, points)`` returns one row dict per point with the
    keys of ``columns`` (missing keys are written empty).  ``map_columns``
    lists ``(column, kind)`` with kind ``"margin"`` (heatmap of the worst =
    smallest value over the other axes), ``"excess"`` (heatmap of the worst =
    largest value, e.g. a violation) or ``"flag"`` (region map: true only if
    true for every value of the other axes).  With ``wants_base`` the
    sweep's base gain set is passed as the keyword ``base``.

    Contract: the row of a point must depend on that point alone -- not on
    the other points of the block -- so that tables do not depend on blocks,
    workers or order.
    """

    name: str
    columns: tuple[str, ...]
    evaluate: Callable[..., list[dict[str, Any]]]
    map_columns: tuple[tuple[str, str], ...] = ()
    wants_base: bool = False


def _evaluator_factories() -> dict[str, Callable[[SweepSpec], Evaluator]]:
    return {"conditions": conditions_evaluator, "lmi": lmi_evaluator, "simulation": simulation_evaluator}


#: Registry of evaluator factories; tests may wrap entries (e.g. to count calls).
EVALUATORS: dict[str, Callable[[SweepSpec], Evaluator]] = {}


def get_evaluator(kind: str, spec: SweepSpec) -> Evaluator:
    """The evaluator for ``kind`` (one of :data:`COMPUTE_KINDS`) under ``spec``."""
    if not EVALUATORS:
        EVALUATORS.update(_evaluator_factories())
    return EVALUATORS[kind](spec)


def columns_of(spec: SweepSpec) -> tuple[str, ...]:
    """The CSV columns of a sweep: id, axes, status, message, then each evaluator's columns."""
    cols: list[str] = ["point_id", *spec.keys, "status", "message"]
    for kind in spec.compute:
        cols.extend(get_evaluator(kind, spec).columns)
    return tuple(cols)


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (type(exc).__name__ + ": " + (text[0] if text else "")) if not isinstance(exc, PpmcError) else (text[0] if text else type(exc).__name__)


def _missing_stage(kind: str, module: str, exc: BaseException) -> InputError:
    return InputError(f"compute = {kind!r}: the stage ppmc_verify.{module} is not available ({one_line(exc)})")


COND_KEYS = ("17_1", "17_2", "sigma", "28_1", "28_2")
"""Conditions of :func:`ppmc_verify.theory.conditions.check_conditions_batch`: (17) i=1,2, sigma-sum, (28) i=1,2."""

_COND_EQ = {"17_1": ("(17)", 1), "17_2": ("(17)", 2), "sigma": ("sigma-sum", None), "28_1": ("(28)", 1), "28_2": ("(28)", 2)}


def conditions_evaluator(spec: SweepSpec) -> Evaluator:
    """Theorem 1/2 verdicts and margins, vectorised over the block (one numpy pass).

    Columns: ``cond.holds`` (all five conditions hold), ``cond.theorem1``
    ((17) and sigma-sum), ``cond.m`` (smallest admissible m of (28)),
    ``cond.x0_in_C_bar`` (h1, h2, phi1, psi1 > 0 at t = 0 for the gain set's
    [initial] state: Theorem 1 applies from x(0); not part of the verdict), ``cond.confirmed``
    (how many of the five were within the float path's safety band of the boundary and were
    re-decided by the validated path, :mod:`ppmc_verify.theory.rigorous`), and per
    condition c in :data:`COND_KEYS`: ``cond.status_c`` (holds / fails / not
    established -- within rounding of 0), ``cond.margin_c`` (inf over t >= 0
    of lhs - rhs), ``cond.worst_t_c`` [s] (inf: the limit t -> inf).
    """
    try:
        from ppmc_verify.theory.cbar import x0_in_C_bar
        from ppmc_verify.theory.conditions import batch_params, check_conditions_batch
        from ppmc_verify.theory.model import build_model
    except ImportError as exc:  # pragma: no cover - the stage is part of the package
        raise _missing_stage("conditions", "conditions", exc) from None
    cols = ["cond.holds", "cond.theorem1", "cond.m", "cond.x0_in_C_bar", "cond.confirmed"]
    for c in COND_KEYS:
        cols += [f"cond.status_{c}", f"cond.margin_{c}", f"cond.worst_t_{c}"]

    def evaluate(gainsets: Sequence[GainSet], spec: SweepSpec, points: Sequence[Point]) -> list[dict[str, Any]]:
        models = [build_model(g) for g in gainsets]
        out = check_conditions_batch(batch_params(models))
        rows = []
        for j, model in enumerate(models):
            row: dict[str, Any] = {
                "cond.holds": bool(out["holds"][j]),
                "cond.theorem1": bool(out["theorem1"][j]),
                "cond.m": float(out["m"][j]),
                # h1, h2, phi1, psi1 > 0 at t = 0: Theorem 1 applies from x(0) (not part of the verdict)
                "cond.x0_in_C_bar": x0_in_C_bar(model),  # the one rule (theory/cbar.py)
                # conditions decided within the safety band of the boundary: re-decided by the validated path
                "cond.confirmed": sum(bool(out[f"confirmed_{c}"][j]) for c in COND_KEYS),
            }
            for c in COND_KEYS:
                h, f = bool(out[f"holds_{c}"][j]), bool(out[f"fails_{c}"][j])
                row[f"cond.status_{c}"] = "holds" if h else ("fails" if f else "not established")
                row[f"cond.margin_{c}"] = float(out[f"margin_{c}"][j])
                row[f"cond.worst_t_{c}"] = float(out[f"worst_t_{c}"][j])
            rows.append(row)
        return rows

    maps = tuple((f"cond.margin_{c}", "margin") for c in COND_KEYS) + (("cond.theorem1", "flag"), ("cond.holds", "flag"))
    return Evaluator("conditions", tuple(cols), evaluate, maps)


LMI_DEFAULT_VARIANTS = ADMISSIBLE  # the variants that establish (29) (ppmc_verify.verdicts)


def _lmi_variants(spec: SweepSpec) -> tuple[str, ...]:
    from ppmc_verify.lmi import VARIANTS

    raw = spec.lmi.get("variants", list(LMI_DEFAULT_VARIANTS))
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw or any(v not in VARIANTS for v in raw) or len(set(raw)) != len(raw):
        raise InputError(f"lmi.variants = {raw!r}: must be a non-empty array of distinct entries of {', '.join(VARIANTS)}")
    return tuple(raw)


def _fresh_solver_state() -> None:
    """Drop Clarabel's cached solver objects, keeping the compiled (DPP) cvxpy problems.

    cvxpy re-uses a Clarabel solver through ``update`` when ``warm_start`` is on
    (its default); the answer then depends on what the process solved before
    (observed: ``optimal`` from a fresh solver, ``optimal_inaccurate`` after
    another variant).  Clearing the per-problem solver cache makes every point's
    result a function of the point alone -- the condition for sweep tables that do
    not depend on the worker or the order -- while the expensive compilation
    (seconds) is still done once per process.
    """
    from ppmc_verify import lmi

    for prob in getattr(lmi, "_CACHE", {}).values():
        for attr in ("p1", "p2"):
            cache = getattr(getattr(prob, attr, None), "_solver_cache", None)
            if isinstance(cache, dict):
                cache.clear()


_LMI_LOCK = threading.Lock()


def lmi_evaluator(spec: SweepSpec) -> Evaluator:
    """LMI certification of (29) per point, each certificate re-checked exactly.

    Uses :func:`ppmc_verify.lmi.synthesis.synthesize_ppmc` for each variant of
    ``[lmi].variants`` (default restricted-jr, restricted-pd; also literal,
    common); the compiled cvxpy problem of a structure is built once per worker
    process and re-used.  ``[lmi].diagnose = true`` also searches infeasibility
    evidence (slower; turns "not established" into "fails" where it finds it).

    Columns: ``lmi.certified`` ((29) holds by :func:`ppmc_verify.verdicts.lmi_29`: an
    admissible variant HOLDS -- a certificate found *and* passed the exact rational
    check; literal and common never count), ``lmi.variant`` (the first such), per
    variant v ``lmi.status_v``, ``lmi.margin_v`` (the smallest stated margin of
    the certificate, original coordinates; empty without a certificate) and
    ``lmi.max_margin_scaled_v`` (the solver's phase-1 maximal margin of the scaled,
    norm-bounded problem -- a solver claim, positive where a certificate was
    within reach; empty when the solver gave none), and ``lmi.detail`` (the
    message of every variant that did not hold).
    """
    try:
        from ppmc_verify.lmi import synthesize_ppmc
        from ppmc_verify.theory.model import build_model
        from ppmc_verify.verdicts import lmi_29
    except ImportError as exc:  # pragma: no cover
        raise _missing_stage("lmi", "lmi", exc) from None
    variants = _lmi_variants(spec)
    diagnose = spec.lmi.get("diagnose", False)
    if not isinstance(diagnose, bool):
        raise InputError(f"lmi.diagnose = {diagnose!r}: must be true or false")
    cols = ["lmi.certified", "lmi.variant"]
    for v in variants:
        cols += [f"lmi.status_{v}", f"lmi.margin_{v}", f"lmi.max_margin_scaled_{v}"]
    cols.append("lmi.detail")

    def evaluate(gainsets: Sequence[GainSet], spec: SweepSpec, points: Sequence[Point]) -> list[dict[str, Any]]:
        import warnings

        rows = []
        for gs in gainsets:
            model = build_model(gs)
            row: dict[str, Any] = {"lmi.certified": False, "lmi.variant": ""}
            details: list[str] = []
            results = {}
            for v in variants:
                # The compiled problems are shared by the threads of a process (Dask workers with
                # several threads): cvxpy Parameters are not thread-safe, so one solve at a time.
                with _LMI_LOCK, warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # cvxpy's "inaccurate" warning: the status says it
                    _fresh_solver_state()
                    res = synthesize_ppmc(model, v, diagnose=diagnose)
                results[v] = res
                row[f"lmi.status_{v}"] = res.status.value
                # a margin only where there is a certificate (original coordinates, exactly checked)
                row[f"lmi.margin_{v}"] = res.margin if res.success else None
                row[f"lmi.max_margin_scaled_{v}"] = res.solver.get("max_margin_scaled")
                if not res.success:
                    details.append(f"{v}: {res.message}")
            row["lmi.certified"] = lmi_29(results).holds  # the verdicts' rule for (29)
            row["lmi.variant"] = next((v for v in variants if v in ADMISSIBLE and results[v].success), "")
            row["lmi.detail"] = "; ".join(details)
            rows.append(row)
        return rows

    maps = (("lmi.certified", "flag"),) + tuple((f"lmi.max_margin_scaled_{v}", "margin") for v in variants)
    return Evaluator("lmi", tuple(cols), evaluate, maps)


SIM_METRICS = (
    "violation_fraction",
    "max_violation",
    "entry_time",
    "max_abs_error_ss",
    "rms_error_ss",
    "max_current",
    "saturated_fraction",
    "active_fraction",
    "infeasible_fraction",
    "max_abs_d",
    "max_abs_d_dot",
    "d_within_delta0",
    "d_dot_within_delta1",
    "diverged",
)


def point_scenario(spec: SweepSpec, point: Point) -> Any:
    """The scenario of a point: ``[simulation].case`` with the scenario axes applied.

    A swept load replaces the case's load torque by
    ``T_L = offset + A sin(2 pi f t)`` [N m] (unswept parameters take
    :data:`LOAD_DEFAULTS`, Case I's load); ``theta0``/``omega0`` replace the
    initial state; ``[simulation].duration`` the duration.
    """
    import dataclasses

    from ppmc_verify.sim.scenarios import LoadProfile, resolve_scenario

    scn = resolve_scenario(str(spec.simulation.get("case", "I")))
    sv = scenario_values(spec, point)
    changes: dict[str, Any] = {}
    if any(k in sv for k in LOAD_DEFAULTS):
        par = {k: float(sv.get(k, d)) for k, d in LOAD_DEFAULTS.items()}
        text = f"{par['load_offset']!r} + {par['load_amplitude']!r}*sin(2*pi*{par['load_frequency']!r}*t)"
        changes["load"] = LoadProfile(starts=(0.0,), texts=(text,))
        changes["name"] = f"{scn.name}+sine-load"
    if "theta0" in sv:
        changes["theta0"] = float(sv["theta0"])
    if "omega0" in sv:
        changes["omega0"] = float(sv["omega0"])
    return dataclasses.replace(scn, **changes) if changes else scn


def min_envelope_margin(e: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """Smallest distance of e inside -p1 <= e <= p2 over the run [rad]; negative when outside.

    min_k min(e_k + p1_k, p2_k - e_k) over the samples from the first one inside the
    envelope (all samples if it never enters) -- the same window as the simulation's
    violation metrics.  It ranks runs that all stay inside: the smallest value is the
    closest call.  NaN samples (a diverged run stops early) are ignored; NaN if none.
    """
    e, p1, p2 = (np.asarray(x, dtype=float) for x in (e, p1, p2))
    dist = np.minimum(e + p1, p2 - e)
    ok = np.isfinite(dist)
    if not ok.any():
        return math.nan
    inside = ok & (dist >= 0)
    first = int(np.argmax(inside)) if inside.any() else 0
    tail = dist[first:]
    return float(np.min(tail[np.isfinite(tail)]))


def _batch_rows(gainsets: Sequence[GainSet], spec: SweepSpec, points: Sequence[Point], base: GainSet,
                controller: str, duration: float | None) -> list[dict[str, Any]]:
    """Simulate a block with simulate_batch: one call per group of equal non-batched values."""
    from ppmc_verify.theory.model import build_model
    from ppmc_verify.sim.batch import BATCH_KEYS, simulate_batch

    # batched specs have no per-point scenario changes; no state in the scenario: the base's [initial]
    scn = point_scenario(spec, points[0]).resolved_for(base)
    batched = [k for k in spec.keys if (k in BATCH_KEYS and not k.startswith("initial.")) or
               (k.startswith("scenario.") and k.split(".", 1)[1] in SCENARIO_TO_BATCH)]
    grouped = [k for k in spec.keys if k not in batched]
    groups: dict[tuple[Any, ...], list[int]] = {}
    for j, p in enumerate(points):
        vals = dict(zip(spec.keys, p.values))
        groups.setdefault(tuple(vals[k] for k in grouped), []).append(j)
    out: list[dict[str, Any] | None] = [None] * len(points)
    for gvals, idx in groups.items():
        # The group's gain set: the sweep's base with the grouped values -- the same for
        # every block, whichever points it holds.
        g_base = base.with_updates(**dict(zip(grouped, gvals))) if grouped else base
        variants: dict[str, Any] = {}
        for k in batched:
            col = [dict(zip(spec.keys, points[j].values))[k] for j in idx]
            variants[k if not k.startswith("scenario.") else SCENARIO_TO_BATCH[k.split(".", 1)[1]]] = np.array(col, dtype=float)
        if "initial.theta" not in variants:
            variants["initial.theta"] = np.full(len(idx), float(scn.theta0))
        if "initial.omega" not in variants:
            variants["initial.omega"] = np.full(len(idx), float(scn.omega0))
        kw = {"duration": float(duration)} if duration is not None else {}
        res = simulate_batch(g_base, scn, controller, variants, record_traces=True, **kw)
        m0 = build_model(scn.gainset_for(g_base))
        fs = g_base.controller.sample_rate
        t = np.arange(res.traces["e"].shape[1]) / fs
        P1, P2 = m0.p1.p(t), m0.p2.p(t)
        for r, j in enumerate(idx):
            row: dict[str, Any] = {}
            for m in SIM_METRICS:
                v = getattr(res, m, None)
                if v is None:
                    row[f"sim.{m}"] = None  # not reported by the batch path
                    continue
                x = v[r]
                row[f"sim.{m}"] = bool(x) if m == "diverged" else (None if not np.isfinite(x) else float(x))
            row["sim.applicable"] = None
            row["sim.min_envelope_margin"] = min_envelope_margin(res.traces["e"][r], P1, P2)
            out[j] = row
    assert all(r is not None for r in out)
    return out  # type: ignore[return-value]


def simulation_evaluator(spec: SweepSpec) -> Evaluator:
    """Simulation metrics per point (:func:`ppmc_verify.sim.simulate.simulate` or ``simulate_batch``).

    ``[simulation]``: ``case`` (I, II, III or a scenario TOML; default I),
    ``controller`` (ppmc | baseline | ppc; default ppmc), ``continuous``
    (default false: sampled data at the gain set's rate), ``duration`` [s]
    (default: the scenario's), ``batch`` (auto | true | false, see
    :func:`simulation_batch_plan`).  Measurement effects come from the point's
    gain set (``implementation.velocity``, ``implementation.encoder_lines``), the
    inertia mismatch from ``plant.inertia_error``.  Columns ``sim.<metric>``
    for the metrics in :data:`SIM_METRICS`, ``sim.applicable`` and
    ``sim.min_envelope_margin`` (:func:`min_envelope_margin`).  The batch path
    does not report ``infeasible_fraction``, ``d_within_delta0``,
    ``d_dot_within_delta1`` and ``applicable`` (left empty); its numbers agree
    with the single runs to rounding, not bit for bit, so the path is fixed by
    the spec.
    """
    try:
        from ppmc_verify.sim.simulate import CONTROLLERS, simulate
    except ImportError as exc:  # pragma: no cover
        raise _missing_stage("simulation", "simulate", exc) from None
    opt = spec.simulation
    controller = opt.get("controller", "ppmc")
    if controller not in CONTROLLERS:
        raise InputError(f"simulation.controller = {controller!r}: must be one of {', '.join(CONTROLLERS)}")
    continuous = opt.get("continuous", False)
    if not isinstance(continuous, bool):
        raise InputError(f"simulation.continuous = {continuous!r}: must be true or false")
    duration = opt.get("duration")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration <= 3600):
        raise InputError(f"simulation.duration = {duration!r}: must be a number of seconds in (0, 3600]")
    case = opt.get("case", "I")
    if not isinstance(case, str):
        raise InputError(f"simulation.case = {case!r}: must be I, II, III or a scenario TOML file")
    batched, _reason = simulation_batch_plan(spec)
    cols = ("sim.applicable",) + tuple(f"sim.{m}" for m in SIM_METRICS) + ("sim.min_envelope_margin",)

    def evaluate(gainsets: Sequence[GainSet], spec: SweepSpec, points: Sequence[Point], *, base: GainSet) -> list[dict[str, Any]]:
        if batched:
            return _batch_rows(gainsets, spec, points, base, controller, duration)
        rows = []
        for gs, p in zip(gainsets, points, strict=True):
            res = simulate(gs, point_scenario(spec, p), controller, continuous=continuous,
                           **({"duration": float(duration)} if duration is not None else {}))
            md = res.metrics.to_dict() if res.metrics is not None else {}  # not applicable: no metrics
            row = {f"sim.{m}": md.get(m) for m in SIM_METRICS}
            row["sim.applicable"] = res.applicable
            row["sim.min_envelope_margin"] = min_envelope_margin(res.e, res.p1, res.p2)
            rows.append(row)
        return rows

    maps = (("sim.max_violation", "excess"), ("sim.min_envelope_margin", "margin"), ("sim.rms_error_ss", "excess"))
    return Evaluator("simulation", cols, evaluate, maps, wants_base=True)
