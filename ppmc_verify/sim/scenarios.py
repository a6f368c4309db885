"""Simulation scenarios: the paper's Cases I-III (Section IV-C) and user scenarios from TOML.

A scenario fixes what the gain set does not: the load torque T_L(t) [N m] (piecewise,
each segment a safe expression of absolute time ``t``), the initial plant state
theta(0), omega(0) [rad, rad/s], the duration [s] and optionally performance
functions that override the gain set's (Case II).

Built-in cases (reference theta_d = 1.5 pi cos(pi t / 2) comes from the gain set)::

    I    T_L = 0.1 + 0.05 sin(2 pi t); p_i of the gain set (paper: 2pi e^-6t + 0.1,
         0.4pi e^-6t + 0.1); 20 s
    II   T_L = 0.1 + 0.15 sin(2 pi t); p1 = p2 = 0.4 pi e^-6t + 0.1; 20 s.
         x1(0) = -1.5 pi < -p1(0): outside the envelope, the PPC (31) is not applicable
    III  T_L = 0.05 + 0.15 sin(3pi/2 t - pi/2), switched at t = 10 s to
         -0.05 - 0.05 cos(3pi/2 t); p_i as Case I; 20 s

All three start at theta(0) = 0, omega(0) = 0 (so e(0) = -1.5 pi) and run 20 s, the
horizon of the paper's figures (``duration=`` shortens a run).

TOML format of a user scenario::

    name = "heavy-load"
    duration = 10.0                 # s
    start = 0.0                     # optional: absolute time of the first sample [s]
    [initial]                       # optional, default: the gain set's [initial] (the state at `start`)
    theta = 0.0
    omega = 0.0
    [[load]]                        # one or more segments, increasing `from`
    from = 0.0                      # s; the first segment must start at 0
    torque = "0.1 + 0.05*sin(2*pi*t)"
    [[load]]
    from = 10.0
    torque = "-0.05"
    [performance]                   # optional: same form as the gain set's
    p1 = { p0 = "0.4*pi", p_inf = 0.1, a = 6 }
    p2 = { p0 = "0.4*pi", p_inf = 0.1, a = 6 }
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from ppmc_verify.errors import ExpressionError, InputError
from ppmc_verify.theory.gainset import GainSet, Num, Performance as PerformanceTable, Pos, format_validation_error
from ppmc_verify.fileio import parse_toml, read_text_file
from ppmc_verify.safe_expr import parse_expression


class ScenarioError(InputError):
    """A scenario file that is unreadable or violates a rule (message names key, value, rule)."""


#: Most samples one simulated run may have (sample_rate x duration): each sample costs about
#: 0.7 kB of traces, so this bounds a run to well under 1 GB (docs/limits.md).
MAX_SAMPLES_PER_RUN = 1_000_000
#: Most [[load]] segments of a scenario file.
MAX_LOAD_SEGMENTS = 1000


def check_sample_budget(sample_rate: float, duration: float, *, what: str = "simulation") -> int:
    """The number of samples of a run, refused above :data:`MAX_SAMPLES_PER_RUN` before any allocation."""
    n = sample_rate * duration
    if not n <= MAX_SAMPLES_PER_RUN:
        raise ScenarioError(
            f"{what}: sample_rate x duration = {sample_rate:g} Hz x {duration:g} s = {n:.3g} samples: more than "
            f"{MAX_SAMPLES_PER_RUN:,} samples per run (docs/limits.md); lower controller.sample_rate or the duration"
        )
    return int(round(n))


def _torque(value: Any) -> Any:
    # `torque = true` is not a load: TOML booleans are not numbers
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise ValueError("must be a number [N m] or an arithmetic string of t, not a boolean")
    if isinstance(value, int) and abs(value) > 1e12:
        raise ValueError("must lie within -1e12 .. 1e12 N m")
    return value


_CONFIG = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=True)


class _LoadSegment(BaseModel):
    model_config = _CONFIG
    start: Annotated[Num, Field(alias="from", ge=0, le=3600.0)]
    torque: Annotated[str | float, BeforeValidator(_torque)]


class _Initial(BaseModel):
    model_config = _CONFIG
    theta: Num = 0.0
    omega: Num = 0.0


class _ScenarioTable(BaseModel):
    model_config = _CONFIG
    name: Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")]
    duration: Annotated[Pos, Field(le=3600.0)]
    start: Annotated[Num, Field(ge=0, le=3600.0)] = 0.0
    initial: _Initial | None = None
    load: Annotated[list[_LoadSegment], Field(min_length=1, max_length=MAX_LOAD_SEGMENTS)]
    performance: PerformanceTable | None = None

    @model_validator(mode="after")
    def _segments(self) -> "_ScenarioTable":
        if self.load[0].start != 0.0:
            raise ValueError(f"load[0].from = {self.load[0].start!r}: the first load segment must start at 0")
        for i in range(1, len(self.load)):
            if not self.load[i].start > self.load[i - 1].start:
                raise ValueError(
                    f"load[{i}].from = {self.load[i].start!r}: segments must start at strictly increasing times"
                )
        return self


@dataclass(frozen=True, kw_only=True)
class LoadProfile:
    """Piecewise load torque T_L(t) [N m]; segment j holds for starts[j] <= t < starts[j+1]."""

    starts: tuple[float, ...]
    texts: tuple[str, ...]

    def __post_init__(self) -> None:
        exprs = tuple(parse_expression(str(s), variables=("t",), where=f"load[{j}].torque")
                      for j, s in enumerate(self.texts))
        object.__setattr__(self, "_exprs", exprs)

    def __call__(self, t: np.ndarray | float, left: bool = False) -> np.ndarray:
        """T_L at ``t``; ``left=True`` gives the left limit at a segment start."""
        tt = np.asarray(t, dtype=float)
        idx = np.searchsorted(np.asarray(self.starts), tt, side="left" if left else "right") - 1
        idx = np.clip(idx, 0, len(self.starts) - 1)
        out = np.zeros(tt.shape)
        for j, ex in enumerate(self._exprs):  # type: ignore[attr-defined]
            mask = idx == j
            if np.any(mask):
                val = np.broadcast_to(np.asarray(ex(t=tt[mask]), dtype=float), tt[mask].shape)
                out[mask] = val
        if not np.all(np.isfinite(out)):
            bad = tt[~np.isfinite(out)][0]
            raise ScenarioError(f"load torque is not finite at t = {bad:g} s (check the expression)")
        return out

    @property
    def switch_times(self) -> tuple[float, ...]:
        return self.starts[1:]


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A simulation scenario (frozen).  ``performance`` overrides the gain set's when set."""

    name: str
    duration: float
    load: LoadProfile
    theta0: float | None = None
    """theta(0) [rad]; None: the gain set's ``[initial].theta``."""
    omega0: float | None = None
    """omega(0) [rad/s]; None: the gain set's ``[initial].omega``."""
    performance: dict[str, dict[str, float]] | None = None
    description: str = ""
    start_time: float = 0.0
    """Absolute time of the first sample [s]; theta0/omega0 are the state then (p_i, theta_d, T_L
    are functions of absolute time)."""

    @property
    def initial_source(self) -> str:
        """Where the initial state of a run comes from: the scenario or the gain set's [initial]."""
        return "the gain set's [initial]" if self.theta0 is None and self.omega0 is None else f"scenario {self.name}"

    def resolved_for(self, gs: GainSet) -> "Scenario":
        """This scenario with a concrete initial state: its own, else the gain set's ``[initial]``."""
        import dataclasses

        if self.theta0 is not None and self.omega0 is not None:
            return self
        return dataclasses.replace(
            self,
            theta0=gs.initial.theta if self.theta0 is None else self.theta0,
            omega0=gs.initial.omega if self.omega0 is None else self.omega0,
        )

    def gainset_for(self, gs: GainSet) -> GainSet:
        """The gain set the controller uses in this scenario (initial state if the scenario sets it, p_i overridden)."""
        changes: dict[str, Any] = {}
        if self.theta0 is not None:
            changes["initial.theta"] = self.theta0
        if self.omega0 is not None:
            changes["initial.omega"] = self.omega0
        if self.performance is not None:
            changes["performance.p1"] = dict(self.performance["p1"])
            changes["performance.p2"] = dict(self.performance["p2"])
        return gs.with_updates(**changes) if changes else gs

    def load_extrema(self, n: int = 20001) -> tuple[float, float]:
        """(max|T_L|, max|T_L'|) on a dense grid [N m, N m/s] (T_L' by differences, jumps excluded)."""
        t = np.linspace(self.start_time, self.start_time + self.duration, n)
        T = self.load(t)
        dT = np.diff(T) / np.diff(t)
        # a jump between two grid points is not a derivative; drop the intervals that contain one
        for s in self.load.switch_times:
            dT[(t[:-1] < s) & (t[1:] >= s)] = 0.0
        return float(np.max(np.abs(T))), float(np.max(np.abs(dT))) if dT.size else 0.0


_PI = math.pi
_CASE_II_P = {"p0": 0.4 * _PI, "p_inf": 0.1, "a": 6.0}

BUILTIN_CASES: dict[str, Scenario] = {
    "I": Scenario(
        name="I",
        duration=20.0,
        load=LoadProfile(starts=(0.0,), texts=("0.1 + 0.05*sin(2*pi*t)",)),
        description="Case I (prescribed performance tracking): T_L = 0.1 + 0.05 sin(2 pi t) N m",
    ),
    "II": Scenario(
        name="II",
        duration=20.0,
        load=LoadProfile(starts=(0.0,), texts=("0.1 + 0.15*sin(2*pi*t)",)),
        performance={"p1": dict(_CASE_II_P), "p2": dict(_CASE_II_P)},
        description="Case II (nonlocal initial error): p1 = p2 = 0.4 pi e^-6t + 0.1, T_L = 0.1 + 0.15 sin(2 pi t) N m",
    ),
    "III": Scenario(
        name="III",
        duration=20.0,
        load=LoadProfile(
            starts=(0.0, 10.0),
            texts=("0.05 + 0.15*sin(3*pi/2*t - pi/2)", "-0.05 - 0.05*cos(3*pi/2*t)"),
        ),
        description="Case III (sudden load change): T_L = 0.05 + 0.15 sin(3pi/2 t - pi/2), "
        "-0.05 - 0.05 cos(3pi/2 t) from t = 10 s",
    ),
}


def builtin_case(name: str) -> Scenario:
    """Case ``"I"``, ``"II"`` or ``"III"`` of Section IV-C."""
    key = str(name).upper()
    if key not in BUILTIN_CASES:
        raise ScenarioError(f"case = {name!r}: must be one of I, II, III or a scenario TOML file")
    return BUILTIN_CASES[key]


def scenario_from_dict(data: dict[str, Any], *, source: str = "scenario") -> Scenario:
    """Validate plain data (parsed TOML) into a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: top level must be a table")
    try:
        table = _ScenarioTable.model_validate(data)
    except ValidationError as exc:
        fields: dict[str, Any] = {}
        err = ScenarioError(format_validation_error(exc, source, _ScenarioTable, fields=fields).replace(f"{source}: : ", f"{source}: "))
        err.key, err.value, err.rule = fields.get("key"), fields.get("value"), fields.get("rule")  # for --json
        raise err from None
    texts = []
    for j, seg in enumerate(table.load):
        text = seg.torque if isinstance(seg.torque, str) else repr(float(seg.torque))
        try:
            ex = parse_expression(text, variables=("t",), where=f"{source}: load[{j}].torque")
        except ExpressionError as exc:
            raise ScenarioError(str(exc)) from None
        # a load that is not finite where it starts ("1/0", "1e308*10") is refused now, not mid-run
        t0 = table.start + seg.start
        v = np.asarray(ex(t=np.array([t0])), dtype=float)
        if not np.all(np.isfinite(v)):
            raise ScenarioError(f"{source}: load[{j}].torque = {text[:80]!r}: not finite at t = {t0:g} s")
        texts.append(text)
    perf = None
    if table.performance is not None:
        perf = {k: getattr(table.performance, k).model_dump() for k in ("p1", "p2")}
    return Scenario(
        name=table.name,
        duration=table.duration,
        load=LoadProfile(starts=tuple(s.start for s in table.load), texts=tuple(texts)),
        theta0=None if table.initial is None else table.initial.theta,
        omega0=None if table.initial is None else table.initial.omega,
        performance=perf,
        description=f"user scenario from {source}",
        start_time=table.start,
    )


def loads_scenario(text: str, *, source: str = "scenario") -> Scenario:
    return scenario_from_dict(parse_toml(text, source=source, error=ScenarioError), source=source)


def load_scenario(path: str | Path) -> Scenario:
    """Load a user scenario TOML file (format in the module docstring)."""
    text = read_text_file(path, what="scenario", error=ScenarioError)
    return loads_scenario(text, source=str(path))


def resolve_scenario(spec: str | Path | Scenario) -> Scenario:
    """A built-in case name (I, II, III), a TOML path, or a Scenario."""
    if isinstance(spec, Scenario):
        return spec
    if isinstance(spec, str) and spec.upper() in BUILTIN_CASES:
        return BUILTIN_CASES[spec.upper()]
    if not isinstance(spec, (str, Path)) or "\x00" in str(spec) or len(str(spec)) > 4096:
        raise ScenarioError(f"case = {str(spec)[:80]!r}: must be one of I, II, III or a scenario TOML file")
    p = Path(spec)
    if p.suffix.lower() == ".toml" or p.exists():
        return load_scenario(p)
    raise ScenarioError(f"case = {str(spec)!r}: must be one of I, II, III or a scenario TOML file")


__all__ = [
    "Scenario",
    "LoadProfile",
    "ScenarioError",
    "BUILTIN_CASES",
    "builtin_case",
    "scenario_from_dict",
    "loads_scenario",
    "load_scenario",
    "resolve_scenario",
    "check_sample_budget",
    "MAX_SAMPLES_PER_RUN",
    "MAX_LOAD_SEGMENTS",
]
