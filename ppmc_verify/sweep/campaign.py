"""Robustness campaigns: Monte Carlo simulation of one gain set and the probability of leaving the envelope.

A campaign is a sweep (:mod:`ppmc_verify.sweep`) whose spec has a
``[campaign]`` table and ``compute = ["simulation"]``: random axes over the
inertia error (``plant.inertia_error``), the load (``scenario.load_amplitude``,
``scenario.load_frequency``, ``scenario.load_offset``), the initial state
(``scenario.theta0``, ``scenario.omega0``) and, as grid or choice axes, the
measurement (``implementation.velocity`` = ``encoder`` -- 2500 lines x4 by
default, ``implementation.encoder_lines`` -- or ``backward-difference``).  It
runs on the same executors, with the same seeds and the same resumable table.

:func:`summarise_campaign` then counts the runs whose metric (default
``max_violation`` [rad], the largest excursion of e outside
-p1 <= e <= p2) exceeds ``threshold`` (default 0) and reports

* the probability of envelope violation with a two-sided confidence interval
  at ``confidence`` (Clopper-Pearson ``"exact"`` by default, or ``"wilson"``,
  via :func:`scipy.stats.binomtest`), overall and per combination of the grid
  axes (e.g. per measurement method);
* the worst case found: the run with the largest metric (ties -- e.g. no
  violation at all -- broken by the smallest ``sim.min_envelope_margin``, the
  closest call), its parameters and its metrics.

Runs whose gain set is invalid or whose simulation raised are not counted in
n; they are reported as ``n_invalid`` / ``n_error``.

``[campaign]`` keys: ``metric`` (a simulation column, default
``max_violation``), ``threshold`` (default 0), ``confidence`` (default 0.95),
``method`` (``exact`` | ``wilson``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import build_model
from ppmc_verify.sweep.journal import SweepTable
from ppmc_verify.sweep.load import sweep_spec_from_dict
from ppmc_verify.sweep.spec import STATUS_ERROR, STATUS_INVALID, STATUS_OK, SweepSpec


@dataclass(frozen=True, kw_only=True)
class ViolationEstimate:
    """k violations in n runs: estimate k/n and the confidence interval [low, high]."""

    n: int
    k: int
    probability: float
    low: float
    high: float
    confidence: float
    method: str
    group: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {
            "group": dict(self.group),
            "n": self.n,
            "violations": self.k,
            "probability": self.probability,
            "ci_low": self.low,
            "ci_high": self.high,
            "confidence": self.confidence,
            "method": self.method,
        }


@dataclass(frozen=True, kw_only=True)
class CampaignResult:
    """Outcome of a robustness campaign (scipy-style ``success`` / ``status`` / ``message``)."""

    name: str
    gainset: str
    metric: str
    threshold: float
    overall: ViolationEstimate
    groups: tuple[ViolationEstimate, ...]
    worst: dict[str, Any] | None
    n_invalid: int
    n_error: int

    @property
    def status(self) -> str:
        if self.overall.n == 0:
            return "no runs"
        return "violations found" if self.overall.k else "no violation found"

    @property
    def success(self) -> bool:
        return self.overall.n > 0 and self.overall.k == 0

    @property
    def message(self) -> str:
        o = self.overall
        if o.n == 0:
            return f"no valid simulation run ({self.n_invalid} invalid, {self.n_error} errors)"
        method = "Clopper-Pearson" if o.method == "exact" else "Wilson"
        return (
            f"P({self.metric} > {self.threshold:g}) = {o.probability:.4g} ({o.k}/{o.n} runs), "
            f"{100 * o.confidence:g}% {method} interval [{o.low:.4g}, {o.high:.4g}]"
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "gainset": self.gainset,
            "status": self.status,
            "message": self.message,
            "metric": self.metric,
            "threshold": self.threshold,
            "overall": self.overall.as_dict(),
            "groups": [g.as_dict() for g in self.groups],
            "worst": self.worst,
            "n_invalid": self.n_invalid,
            "n_error": self.n_error,
        }


def proportion_interval(k: int, n: int, *, confidence: float = 0.95, method: str = "exact") -> tuple[float, float]:
    """Two-sided confidence interval of a binomial proportion k/n.

    ``method = "exact"`` is Clopper-Pearson, ``"wilson"`` the Wilson score
    interval (:meth:`scipy.stats.binomtest(...).proportion_ci`).
    """
    from scipy.stats import binomtest

    if n <= 0:
        return (0.0, 1.0)
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method=method)
    return float(ci.low), float(ci.high)


def _estimate(k: int, n: int, conf: float, method: str, group: dict[str, Any]) -> ViolationEstimate:
    lo, hi = proportion_interval(k, n, confidence=conf, method=method)
    return ViolationEstimate(
        n=n, k=k, probability=(k / n if n else math.nan), low=lo, high=hi, confidence=conf, method=method, group=group
    )


def summarise_campaign(table: SweepTable, spec: SweepSpec, *, gainset_name: str = "") -> CampaignResult:
    """Probability of envelope violation with its confidence interval, and the worst case.

    Raises
    ------
    InputError
        If the spec has no ``[campaign]`` table or the metric is not a column.
    """
    if spec.campaign is None:
        raise InputError(f"sweep spec '{spec.name}': not a campaign (no [campaign] table)")
    c = spec.campaign
    metric = str(c.get("metric", "max_violation"))
    if metric not in table.columns:
        sim_cols = [x for x in table.columns if x.startswith("sim.")]
        cand = f"sim.{metric}"
        if cand in table.columns:
            metric = cand
        else:
            raise InputError(f"campaign.metric = {metric!r}: not a column of the table; choose one of {', '.join(sim_cols)}")
    threshold = float(c.get("threshold", 0.0))
    conf = float(c.get("confidence", 0.95))
    method = str(c.get("method", "exact"))
    rows = table.as_dicts()
    ok = [r for r in rows if r["status"] == STATUS_OK and isinstance(r.get(metric), (int, float)) and not isinstance(r.get(metric), bool)]
    n_invalid = sum(r["status"] == STATUS_INVALID for r in rows)
    n_error = sum(r["status"] == STATUS_ERROR for r in rows) + sum(
        1 for r in rows if r["status"] == STATUS_OK and r not in ok
    )

    def violated(r: dict[str, Any]) -> bool:
        v = float(r[metric])
        return math.isnan(v) or v > threshold  # NaN: the run broke down (e.g. diverged) -- count it

    overall = _estimate(sum(violated(r) for r in ok), len(ok), conf, method, {})
    gkeys = [a.key for a in spec.grid_axes]
    groups: list[ViolationEstimate] = []
    if gkeys:
        by: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for r in ok:
            by.setdefault(tuple(r[k] for k in gkeys), []).append(r)
        for key in sorted(by, key=lambda t: tuple(str(x) for x in t)):
            rs = by[key]
            groups.append(_estimate(sum(violated(r) for r in rs), len(rs), conf, method, dict(zip(gkeys, key))))
    worst = None
    if ok:
        def badness(r: dict[str, Any]) -> tuple[float, float, int]:
            v = float(r[metric])
            # ties (typically: no violation anywhere, all 0) are broken by the closest call
            margin = r.get("sim.min_envelope_margin")
            tie = -float(margin) if isinstance(margin, (int, float)) and not isinstance(margin, bool) and math.isfinite(margin) else -math.inf
            return (math.inf if math.isnan(v) else v, tie, -int(r["point_id"]))

        w = max(ok, key=badness)
        worst = {
            "point_id": w["point_id"],
            "metric": metric,
            "value": float(w[metric]),
            "parameters": {k: w[k] for k in spec.keys},
            "metrics": {k: v for k, v in w.items() if k.startswith("sim.")},
        }
    return CampaignResult(
        name=spec.name,
        gainset=gainset_name,
        metric=metric,
        threshold=threshold,
        overall=overall,
        groups=tuple(groups),
        worst=worst,
        n_invalid=n_invalid,
        n_error=n_error,
    )


def default_campaign_data(gs: GainSet, *, samples: int = 200, seed: int = 2026, case: str = "I") -> dict[str, Any]:
    """The default robustness campaign of a gain set, as spec data.

    Inertia error uniform in [-30 %, +30 %]; load 0.1 + A sin(2 pi f t) N m with
    A uniform in [0, 0.15] N m and f log-uniform in [0.1, 10] Hz; initial
    angle theta(0) uniform so that e(0) = theta(0) - theta_d(0) lies in the
    inner half of the envelope [-p1(0)/2, p2(0)/2]; omega(0) uniform in
    theta_d'(0) +- 1 rad/s; measurement: encoder (2500 lines x4 unless the gain
    set says otherwise) and backward difference as two groups of ``samples``
    runs each.
    """
    m = build_model(gs)
    th_d0 = float(m.reference(0.0))
    om_d0 = float(m.reference(0.0, 1))
    p1_0 = m.p1.p0 + m.p1.p_inf
    p2_0 = m.p2.p0 + m.p2.p_inf
    return {
        "name": f"{gs.name}-robustness",
        "compute": ["simulation"],
        "seed": seed,
        "samples": samples,
        "axes": {
            "implementation.velocity": {"list": ["encoder", "backward-difference"]},
            "plant.inertia_error": {"uniform": [-0.3, 0.3]},
            "scenario.load_amplitude": {"uniform": [0.0, 0.15]},
            "scenario.load_frequency": {"loguniform": [0.1, 10.0]},
            "scenario.theta0": {"uniform": [th_d0 - 0.5 * p1_0, th_d0 + 0.5 * p2_0]},
            "scenario.omega0": {"uniform": [om_d0 - 1.0, om_d0 + 1.0]},
        },
        "simulation": {"case": case, "controller": "ppmc"},
        "campaign": {"metric": "max_violation", "threshold": 0.0, "confidence": 0.95, "method": "exact"},
    }


def default_campaign_spec(gs: GainSet, *, samples: int = 200, seed: int = 2026, case: str = "I") -> SweepSpec:
    """:func:`default_campaign_data` validated into a spec."""
    return sweep_spec_from_dict(default_campaign_data(gs, samples=samples, seed=seed, case=case), source="default campaign", gainset=gs)


__all__ = [
    "CampaignResult",
    "ViolationEstimate",
    "proportion_interval",
    "summarise_campaign",
    "default_campaign_data",
    "default_campaign_spec",
]
