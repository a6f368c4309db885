"""Sensitivity of the headline simulation metrics to each implementation choice the paper leaves open.

For every case and headline metric, :func:`sensitivity_table` reports the value under the
gain set's choices (the default) and, per choice, the range over its alternatives with
everything else at the default -- one choice changed at a time -- so that no single choice
can silently move a conclusion.  The choices (docs/simulation.md):

* observer discretisation: euler | exact-hold | tustin;
* measured velocity: exact | backward-difference | encoder;
* DOB input (the current the observer is fed): saturated | commanded;
* computation delay: 0 | 0.5 | 1 sample;
* sample rate: 800 Hz | 1 kHz | 2 kHz (the gain set's rate replaced; L h = 1.5 at 800 Hz keeps
  forward Euler's pole inside the unit circle).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from ppmc_verify.theory.gainset import GainSet

#: Headline metrics: (metric key, label, unit).
HEADLINE = (
    ("max_abs_error_ss", "max |e| steady state", "rad"),
    ("max_violation", "max violation at the samples", "rad"),
    ("max_violation_between_samples", "max violation between samples", "rad"),
    ("entry_time", "entry time (last sample outside)", "s"),
    ("max_current", "max |i_q*|", "A"),
)


def default_choices(gs: GainSet) -> dict[str, list[tuple[str, dict[str, Any]]]]:
    """choice -> [(label, simulate overrides or {'gainset': updates})] for the alternatives (the default excluded)."""
    imp = gs.implementation
    fs = gs.controller.sample_rate
    out: dict[str, list[tuple[str, dict[str, Any]]]] = {
        "observer discretisation": [(o, {"observer_discretisation": o}) for o in ("euler", "exact-hold", "tustin")
                                    if o != imp.observer_discretisation],
        "velocity": [(v, {"velocity": v}) for v in ("exact", "backward-difference", "encoder") if v != imp.velocity],
        "DOB input": [(c, {"observer_current": c}) for c in ("saturated", "commanded") if c != imp.observer_current],
        "delay": [(f"{d:g} sample", {"delay_samples": d}) for d in (0.0, 0.5, 1.0) if d != imp.delay_samples],
        "sample rate": [(f"{r:g} Hz", {"gainset": {"controller.sample_rate": r}}) for r in (800.0, 1000.0, 2000.0)
                        if r != fs],
    }
    return out


@dataclass(frozen=True, kw_only=True)
class SensitivityRow:
    """One (case, metric): the default value and, per choice, (min, max) over its alternatives."""

    case: str
    controller: str
    metric: str
    label: str
    unit: str
    default: float | None
    ranges: dict[str, tuple[float | None, float | None]]
    values: dict[str, dict[str, float | None]]

    @property
    def overall(self) -> tuple[float | None, float | None]:
        vals = [v for c in self.values.values() for v in c.values() if v is not None] + (
            [self.default] if self.default is not None else [])
        return (min(vals), max(vals)) if vals else (None, None)

    def to_dict(self) -> dict[str, Any]:
        return {"case": self.case, "controller": self.controller, "metric": self.metric, "label": self.label,
                "unit": self.unit, "default": self.default, "ranges": {k: list(v) for k, v in self.ranges.items()},
                "values": self.values, "overall": list(self.overall)}


@dataclass(frozen=True, kw_only=True)
class SensitivityTable:
    """:func:`sensitivity_table`'s frozen result."""

    rows: tuple[SensitivityRow, ...]
    choices: dict[str, tuple[str, ...]]
    default_labels: dict[str, str]
    notes: tuple[str, ...]
    seconds: float
    duration_scale: float

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [r.to_dict() for r in self.rows], "choices": {k: list(v) for k, v in self.choices.items()},
                "default": dict(self.default_labels), "notes": list(self.notes), "seconds": self.seconds,
                "duration_scale": self.duration_scale}


def _metric(run: Any, key: str) -> float | None:
    m = run.metrics
    if m is None:
        return None
    v = getattr(m, key)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    return float(v)


def sensitivity_table(gs: GainSet, cases: "tuple[Any, ...] | list[Any]" = ("I", "II", "III"),
                      controller: str = "ppmc", *, duration_scale: float = 1.0,
                      choices: "dict[str, list[tuple[str, dict[str, Any]]]] | None" = None,
                      base_runs: "dict[str, Any] | None" = None) -> SensitivityTable:
    """The headline metrics per case under the default and each alternative (module docstring).

    ``base_runs`` ({case name: run}) reuses default runs already made (when their length matches).
    """
    from ppmc_verify.sim.scenarios import resolve_scenario
    from ppmc_verify.sim.simulate import simulate

    t0 = time.perf_counter()
    ch = choices if choices is not None else default_choices(gs)
    imp = gs.implementation
    dlab = {"observer discretisation": imp.observer_discretisation, "velocity": imp.velocity,
            "DOB input": imp.observer_current, "delay": f"{imp.delay_samples:g} sample",
            "sample rate": f"{gs.controller.sample_rate:g} Hz"}
    rows: list[SensitivityRow] = []
    notes: list[str] = []
    for c in cases:
        scn = resolve_scenario(c)
        dur = scn.duration * duration_scale
        base = (base_runs or {}).get(scn.name)
        if base is None or base.continuous or len(base.t) != int(round(dur * gs.controller.sample_rate)) + 1:
            base = simulate(gs, scn, controller, duration=dur)
        alt: dict[str, dict[str, Any]] = {}
        for name, opts in ch.items():
            alt[name] = {}
            for label, kw in opts:
                kw = dict(kw)
                g = gs.with_updates(**kw.pop("gainset")) if "gainset" in kw else gs
                r = simulate(g, scn, controller, duration=dur, **kw)
                alt[name][label] = r
                if r.metrics is None or r.metrics.diverged:
                    notes.append(f"Case {scn.name}, {name} = {label}: {r.message}")
        for key, lab, unit in HEADLINE:
            values = {name: {label: _metric(r, key) for label, r in runs.items()} for name, runs in alt.items()}
            ranges = {}
            for name, vals in values.items():
                v = [x for x in vals.values() if x is not None]
                ranges[name] = (min(v), max(v)) if v else (None, None)
            rows.append(SensitivityRow(case=scn.name, controller=controller, metric=key, label=lab, unit=unit,
                                       default=_metric(base, key), ranges=ranges, values=values))
    return SensitivityTable(rows=tuple(rows), choices={k: tuple(lab for lab, _ in v) for k, v in ch.items()},
                            default_labels=dlab, notes=tuple(notes), seconds=time.perf_counter() - t0,
                            duration_scale=duration_scale)


__all__ = ["HEADLINE", "SensitivityRow", "SensitivityTable", "default_choices", "sensitivity_table"]
