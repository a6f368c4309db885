"""Gain-space sweeps: certification maps over a grid or a random sample of gain sets.

A sweep varies any subset of the numeric keys of a gain set (k1, k2, l1, l2, L
of (8), (13), (22); delta0, delta1 of Assumption 1; p0, p_inf, a of the
performance functions (7); plant and implementation keys) -- and, for
simulations, the parameters of the load scenario -- and evaluates at every
point what the spec asks for:

* ``conditions`` -- the Theorem 1/2 verdicts and margins ((17) i=1,2,
  sigma-sum, (28) i=1,2, the smallest m, x(0) in C-bar) through the vectorised
  :func:`ppmc_verify.theory.conditions.check_conditions_batch` (:func:`conditions_evaluator`);
* ``lmi`` -- LMI certification of (29) per variant, every certificate checked
  exactly in rational arithmetic by the stage; one compiled cvxpy problem per
  structure and worker process (:func:`lmi_evaluator`);
* ``simulation`` -- the metrics of :func:`ppmc_verify.sim.simulate.simulate`, or of
  ``simulate_batch`` when every axis can be batched (:func:`simulation_evaluator`).

Table columns: ``point_id``, one column per axis (its dotted key), ``status``
(``ok`` | ``invalid`` -- the point's gain set breaks a rule, named in
``message`` -- | ``error`` -- a stage raised, named in ``message``), then the
evaluators' ``cond.*``, ``lmi.*``, ``sim.*`` columns.  Floats are written with
``repr`` (they read back exactly), booleans as true/false, undefined as empty.

Determinism
-----------
Points are generated from the spec alone: the grid axes form a Cartesian
product (in the spec's order, the last axis fastest), each grid point is
repeated ``samples`` times when random axes exist, and point ``id`` draws its
random values from ``numpy.random.SeedSequence(seed, spawn_key=(id,))``.  The
result of a point therefore never depends on which worker computed it or when.
Work is cut into fixed blocks of ``chunk_size`` consecutive ids.

Resumable output
----------------
The output CSV is also the journal: its first line records the SHA-256 of
the spec and the base gain set, then each finished block is appended with its
point ids, flushed and ``fsync``-ed.  Restarted with the same output, a sweep
reads what is there (dropping a torn last line), skips the ids already
present and computes only the rest; a file of a different spec is refused.
When every point is present the file is rewritten atomically in id order, so
an interrupted-and-resumed sweep ends with byte-for-byte the same table as an
uninterrupted one.

Spec file (TOML)
----------------
::

    name = "k1-l1"                      # optional, default: the file's stem
    compute = ["conditions", "lmi"]     # any of conditions | lmi | simulation
    seed = 2026                         # master seed (random axes), default 0
    samples = 64                        # draws per grid point; needed iff random axes
    chunk_size = 16                     # optional: points per task

    [axes]                              # dotted gain-set keys; k1 k2 l1 l2 L delta0
    k1 = { linspace = [400, 3200, 8] }  #   delta1 and p1.p0 ... are short forms
    l1 = { logspace = [500, 8000, 5] }  # geometric spacing between the VALUES given
    delta0 = { list = [4000, "8000"] }  # explicit values (arithmetic on pi allowed)
    "plant.inertia_error" = { uniform = [-0.3, 0.3] }
    "performance.p1.a" = { loguniform = [1, 20] }
    "implementation.velocity" = { choice = ["exact", "encoder"] }

    [maps]                              # heatmaps over two axes (optional)
    x = "k1"
    y = "l1"
    formats = ["png", "svg"]

    [simulation]                        # options of the simulation evaluator
    case = "I"                          # I | II | III | a scenario TOML
    controller = "ppmc"                 # ppmc | baseline | ppc
    duration = 10.0                     # [s], default: the scenario's
    continuous = false                  # true: controller inside the integrator
    batch = "auto"                      # auto | true | false (simulate_batch)

    [lmi]
    variants = ["restricted-jr", "restricted-pd"]   # also "literal", "common"
    diagnose = false                    # search infeasibility evidence (slower)

    [campaign]                          # makes it a robustness campaign
    metric = "max_violation"            # (ppmc_verify.sweep.campaign)
    threshold = 0.0
    confidence = 0.95
    method = "exact"                    # Clopper-Pearson | "wilson"

Scenario axes (simulation only) are ``scenario.load_amplitude``,
``scenario.load_frequency``, ``scenario.load_offset`` (the load becomes
``offset + A sin(2 pi f t)`` N m; unswept parts default to Case I's 0.1,
0.05, 1 Hz), ``scenario.load_scale`` (a factor on the case's own load) and
``scenario.theta0``, ``scenario.omega0`` (the initial state; the scenario,
not ``[initial]``, sets it in simulations).  Examples: ``examples/sweeps/``.

Every rule violated is an :class:`~ppmc_verify.errors.InputError` with a
one-line message naming the key, the value and the rule.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.errors import ExpressionError, GainSetError, InputError, PpmcError
from ppmc_verify.theory.gainset import GainSet, default_gainset
from ppmc_verify.fileio import parse_toml, read_text_file
from ppmc_verify.safe_expr import evaluate_number

SWEEP_FORMAT = "ppmc-verify/sweep"
SWEEP_FORMAT_VERSION = 1

COMPUTE_KINDS = ("conditions", "lmi", "simulation")
GRID_KINDS = ("linspace", "logspace", "list")
RANDOM_KINDS = ("uniform", "loguniform", "choice")

#: Short axis names for the keys the issue names; anything else is written dotted.
AXIS_ALIASES: dict[str, str] = {
    "k1": "controller.k1",
    "k2": "controller.k2",
    "l1": "controller.l1",
    "l2": "controller.l2",
    "L": "controller.L",
    "sample_rate": "controller.sample_rate",
    "delta0": "disturbance.delta0",
    "delta1": "disturbance.delta1",
    "inertia_error": "plant.inertia_error",
    "velocity": "implementation.velocity",
    **{f"p{i}.{k}": f"performance.p{i}.{k}" for i in (1, 2) for k in ("p0", "p_inf", "a")},
}

#: Axes that are not gain-set keys but parameters of the simulated load scenario.
SCENARIO_AXES: dict[str, str] = {
    "scenario.load_amplitude": "amplitude A of the load T_L = offset + A sin(2 pi f t) [N m] (default 0.05)",
    "scenario.load_frequency": "frequency f of that load [Hz] (default 1)",
    "scenario.load_offset": "constant part of that load [N m] (default 0.1)",
    "scenario.load_scale": "factor on the case's own load torque T_L(t) [-] (batched by simulate_batch)",
    "scenario.theta0": "initial rotor angle theta(0) of the simulation [rad]",
    "scenario.omega0": "initial speed omega(0) of the simulation [rad/s]",
}
#: Defaults of the sinusoidal load when only some of its parameters are swept (Case I's load).
LOAD_DEFAULTS = {"load_amplitude": 0.05, "load_frequency": 1.0, "load_offset": 0.1}

STATUS_OK, STATUS_INVALID, STATUS_ERROR = "ok", "invalid", "error"
BASE_COLUMNS = ("point_id", "status", "message")

_SPEC_KEYS = {"name", "compute", "seed", "samples", "chunk_size", "axes", "maps", "simulation", "lmi", "campaign"}


# --------------------------------------------------------------------------- spec


@dataclass(frozen=True, kw_only=True)
class Axis:
    """One swept key.

    ``kind`` is a grid kind (``linspace``, ``logspace``, ``list``) whose
    ``values`` are fixed, or a random kind (``uniform``, ``loguniform``,
    ``choice``) drawn per point from ``low``/``high`` or ``values``.
    """

    key: str
    kind: str
    values: tuple[Any, ...] = ()
    low: float | None = None
    high: float | None = None

    @property
    def is_grid(self) -> bool:
        return self.kind in GRID_KINDS

    @property
    def is_scenario(self) -> bool:
        return self.key.startswith("scenario.")

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"key": self.key, "kind": self.kind}
        if self.values:
            out["values"] = list(self.values)
        if self.low is not None:
            out["low"], out["high"] = self.low, self.high
        return out


@dataclass(frozen=True, kw_only=True)
class MapSpec:
    """Which two axes the heatmaps are drawn over and in which formats."""

    x: str
    y: str
    formats: tuple[str, ...] = ("png",)


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A validated sweep spec (see the module docstring for the TOML form)."""

    name: str
    compute: tuple[str, ...]
    axes: tuple[Axis, ...]
    seed: int = 0
    samples: int = 1
    chunk_size: int | None = None
    maps: MapSpec | None = None
    simulation: Mapping[str, Any] = field(default_factory=dict)
    lmi: Mapping[str, Any] = field(default_factory=dict)
    campaign: Mapping[str, Any] | None = None

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)

    @property
    def grid_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.is_grid)

    @property
    def random_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if not a.is_grid)

    @property
    def n_points(self) -> int:
        n = 1
        for a in self.grid_axes:
            n *= len(a.values)
        return n * (self.samples if self.random_axes else 1)

    @property
    def block_size(self) -> int:
        if self.chunk_size is not None:
            return self.chunk_size
        # Conditions alone are one vectorised numpy pass: big blocks.  An LMI point costs ~0.05 s,
        # a single simulation ~0.1 s; a batched simulation call has ~1 s fixed cost: 64 per call.
        if "simulation" in self.compute and simulation_batch_plan(self)[0]:
            return 64
        if "lmi" in self.compute:
            return 4
        if "simulation" in self.compute:
            return 8
        return 256

    def as_dict(self) -> dict[str, Any]:
        """Canonical plain data (what the spec hash is computed from)."""
        return {
            "name": self.name,
            "compute": list(self.compute),
            "axes": [a.as_dict() for a in self.axes],
            "seed": self.seed,
            "samples": self.samples,
            "chunk_size": self.block_size,
            "maps": None if self.maps is None else {"x": self.maps.x, "y": self.maps.y, "formats": list(self.maps.formats)},
            "simulation": dict(self.simulation),
            "lmi": dict(self.lmi),
            "campaign": None if self.campaign is None else dict(self.campaign),
        }

    def sha256(self, gainset: GainSet | None = None) -> str:
        """SHA-256 of the canonical spec and (if given) the base gain set's hash.

        ``maps`` is left out: redrawing maps over other axes must not invalidate results.
        """
        data = self.as_dict()
        data.pop("maps")
        if "simulation" in self.compute:  # the path (batched or not) changes the digits
            data["simulation_batched"] = simulation_batch_plan(self)[0]
        from ppmc_verify import __version__

        data["format"] = [SWEEP_FORMAT, SWEEP_FORMAT_VERSION, __version__]  # another tool version: other digits
        data["gainset_sha256"] = None if gainset is None else gainset.sha256()
        text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


def _leaf(data: Mapping[str, Any], dotted: str) -> tuple[bool, Any]:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    return (not isinstance(node, Mapping)), node


def _number(value: Any, where: str, rule: str = "must be a finite number") -> float:
    if isinstance(value, bool):
        raise InputError(f"{where} = {value!r}: {rule}, not a boolean")
    if isinstance(value, str):
        try:
            return float(evaluate_number(value, where=where))
        except ExpressionError as exc:
            raise InputError(str(exc)) from None
    if not isinstance(value, (int, float)):
        raise InputError(f"{where} = {value!r}: {rule}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{where} = {value!r}: {rule}")
    return v


def _int(value: Any, where: str, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"{where} = {value!r}: must be an integer >= {minimum}")
    return int(value)


def _parse_axis(key: str, raw: Any, base: Mapping[str, Any], source: str) -> Axis:
    where = f"{source}: axes.{key}"
    full = AXIS_ALIASES.get(key, key)
    if full.startswith("scenario."):
        if full not in SCENARIO_AXES:
            raise InputError(f"{where}: unknown scenario axis; allowed: {', '.join(SCENARIO_AXES)}")
        kind_of_value: type = float
    else:
        is_leaf, current = _leaf(base, full)
        if not is_leaf:
            raise InputError(
                f"{where}: '{full}' is not a key of the gain set (write dotted keys such as controller.k1, "
                f"performance.p1.a, or the short forms {', '.join(list(AXIS_ALIASES)[:8])}, ...)"
            )
        if full == "name":
            raise InputError(f"{where}: the gain-set name cannot be swept")
        kind_of_value = str if isinstance(current, str) else (bool if isinstance(current, bool) else float)
    if not isinstance(raw, Mapping) or len(raw) != 1:
        raise InputError(
            f"{where} = {raw!r}: must be a table with exactly one of "
            f"{', '.join(GRID_KINDS + RANDOM_KINDS)} (e.g. {{ linspace = [400, 3200, 8] }})"
        )
    (kind, arg), = raw.items()
    where_k = f"{where}.{kind}"
    if kind not in GRID_KINDS + RANDOM_KINDS:
        raise InputError(f"{where}: unknown axis kind '{kind}'; allowed: {', '.join(GRID_KINDS + RANDOM_KINDS)}")
    if kind_of_value is not float and kind not in ("list", "choice"):
        raise InputError(f"{where_k}: '{full}' takes {kind_of_value.__name__} values; use list or choice")
    if not isinstance(arg, list):
        raise InputError(f"{where_k} = {arg!r}: must be an array")
    if kind in ("linspace", "logspace"):
        if len(arg) != 3:
            raise InputError(f"{where_k} = {arg!r}: must be [start, stop, num]")
        lo, hi = _number(arg[0], f"{where_k}[0]"), _number(arg[1], f"{where_k}[1]")
        num = _int(arg[2], f"{where_k}[2] (num)", minimum=1)
        if kind == "logspace":
            if lo <= 0 or hi <= 0:
                raise InputError(f"{where_k} = {arg!r}: logspace needs start > 0 and stop > 0 (values, not exponents)")
            vals = np.geomspace(lo, hi, num)
        else:
            vals = np.linspace(lo, hi, num)
        if num >= 2 and lo == hi:
            raise InputError(f"{where_k} = {arg!r}: start equals stop; use list = [{lo!r}] for one value")
        # 12 significant digits: 2000 rather than 2000.0000000000002 from geomspace's rounding
        return Axis(key=full, kind=kind, values=tuple(float(f"{v:.12g}") for v in vals))
    if kind in ("list", "choice"):
        if not arg:
            raise InputError(f"{where_k} = []: must list at least one value")
        if kind_of_value is float:
            vals = tuple(_number(v, f"{where_k}[{j}]") for j, v in enumerate(arg))
        else:
            for j, v in enumerate(arg):
                if not isinstance(v, kind_of_value):
                    raise InputError(f"{where_k}[{j}] = {v!r}: '{full}' takes {kind_of_value.__name__} values")
            vals = tuple(arg)
        if len(set(vals)) != len(vals):
            raise InputError(f"{where_k} = {arg!r}: values must be distinct")
        return Axis(key=full, kind=kind, values=vals)
    # uniform / loguniform
    if len(arg) != 2:
        raise InputError(f"{where_k} = {arg!r}: must be [low, high]")
    lo, hi = _number(arg[0], f"{where_k}[0]"), _number(arg[1], f"{where_k}[1]")
    if not lo < hi:
        raise InputError(f"{where_k} = {arg!r}: needs low < high")
    if kind == "loguniform" and lo <= 0:
        raise InputError(f"{where_k} = {arg!r}: loguniform needs low > 0")
    return Axis(key=full, kind=kind, low=lo, high=hi)


def sweep_spec_from_dict(
    data: Mapping[str, Any], *, source: str = "sweep spec", default_name: str = "sweep", gainset: GainSet | None = None
) -> SweepSpec:
    """Validate plain data (parsed TOML) into a :class:`SweepSpec`.

    Axis keys are checked against ``gainset`` (default: the embedded one).
    """
    if not isinstance(data, Mapping):
        raise InputError(f"{source}: top level must be a table")
    for k in data:
        if k not in _SPEC_KEYS:
            raise InputError(f"{source}: unknown key '{k}' (value {data[k]!r}); allowed: {', '.join(sorted(_SPEC_KEYS))}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or len(name) > 200 or any(c in name for c in "/\\\n"):
        raise InputError(f"{source}: name = {name!r}: must be a non-empty string without / or newlines")
    compute_raw = data.get("compute", ["conditions"])
    if isinstance(compute_raw, str):
        compute_raw = [compute_raw]
    if not isinstance(compute_raw, list) or not compute_raw:
        raise InputError(f"{source}: compute = {compute_raw!r}: must be a non-empty array of {', '.join(COMPUTE_KINDS)}")
    for c in compute_raw:
        if c not in COMPUTE_KINDS:
            raise InputError(f"{source}: compute = {compute_raw!r}: '{c}' is not one of {', '.join(COMPUTE_KINDS)}")
    if len(set(compute_raw)) != len(compute_raw):
        raise InputError(f"{source}: compute = {compute_raw!r}: entries must be distinct")
    compute = tuple(c for c in COMPUTE_KINDS if c in compute_raw)  # canonical order
    seed = data.get("seed", 0)
    seed = _int(seed, f"{source}: seed", minimum=0)
    base = (gainset or default_gainset()).normalised()
    axes_raw = data.get("axes")
    if not isinstance(axes_raw, Mapping) or not axes_raw:
        raise InputError(f"{source}: axes: missing or empty; give at least one axis, e.g. k1 = {{ linspace = [400, 3200, 8] }}")
    axes = tuple(_parse_axis(k, v, base, source) for k, v in axes_raw.items())
    seen: set[str] = set()
    for a in axes:
        if a.key in seen:
            raise InputError(f"{source}: axes: '{a.key}' appears twice (once as a short form?)")
        seen.add(a.key)
    has_random = any(not a.is_grid for a in axes)
    if has_random:
        if "samples" not in data:
            raise InputError(f"{source}: samples: missing; random axes ({', '.join(a.key for a in axes if not a.is_grid)}) need a number of samples")
        samples = _int(data["samples"], f"{source}: samples", minimum=1)
    else:
        if "samples" in data:
            raise InputError(f"{source}: samples = {data['samples']!r}: only meaningful with random axes (uniform, loguniform, choice)")
        samples = 1
    if any(a.is_scenario for a in axes) and "simulation" not in compute:
        raise InputError(f"{source}: axes: scenario.* axes only act on simulations; add \"simulation\" to compute")
    chunk = data.get("chunk_size")
    if chunk is not None:
        chunk = _int(chunk, f"{source}: chunk_size", minimum=1)
    maps = None
    if "maps" in data:
        m = data["maps"]
        if not isinstance(m, Mapping):
            raise InputError(f"{source}: maps = {m!r}: must be a table with x and y")
        for k in m:
            if k not in ("x", "y", "formats"):
                raise InputError(f"{source}: maps: unknown key '{k}'; allowed: x, y, formats")
        keys = [a.key for a in axes]
        xy = []
        for k in ("x", "y"):
            v = m.get(k)
            full = AXIS_ALIASES.get(v, v) if isinstance(v, str) else v
            if full not in keys:
                raise InputError(f"{source}: maps.{k} = {v!r}: must be one of the axes ({', '.join(keys)})")
            xy.append(full)
        if xy[0] == xy[1]:
            raise InputError(f"{source}: maps: x and y are both '{xy[0]}'; choose two different axes")
        formats = m.get("formats", ["png"])
        if isinstance(formats, str):
            formats = [formats]
        if not isinstance(formats, list) or not formats or any(f not in ("png", "svg", "pdf") for f in formats):
            raise InputError(f"{source}: maps.formats = {formats!r}: must be an array of png, svg, pdf")
        maps = MapSpec(x=xy[0], y=xy[1], formats=tuple(formats))
    simulation = _options(data.get("simulation", {}), f"{source}: simulation", {"case", "controller", "continuous", "duration", "batch"})
    if "simulation" in data and "simulation" not in compute and data.get("campaign") is None:
        raise InputError(f"{source}: simulation: options given but \"simulation\" is not in compute")
    lmi = _options(data.get("lmi", {}), f"{source}: lmi", {"variants", "diagnose"})
    campaign = None
    if "campaign" in data:
        campaign = _options(data["campaign"], f"{source}: campaign", {"metric", "threshold", "confidence", "method"})
        if "simulation" not in compute:
            raise InputError(f"{source}: campaign: a robustness campaign needs \"simulation\" in compute")
        conf = campaign.get("confidence", 0.95)
        if isinstance(conf, bool) or not isinstance(conf, (int, float)) or not 0 < conf < 1:
            raise InputError(f"{source}: campaign.confidence = {conf!r}: must be a number in (0, 1)")
        method = campaign.get("method", "exact")
        if method not in ("exact", "wilson"):
            raise InputError(f"{source}: campaign.method = {method!r}: must be 'exact' (Clopper-Pearson) or 'wilson'")
        thr = campaign.get("threshold", 0.0)
        if isinstance(thr, bool) or not isinstance(thr, (int, float)) or not math.isfinite(thr):
            raise InputError(f"{source}: campaign.threshold = {thr!r}: must be a finite number")
    return SweepSpec(
        name=name,
        compute=compute,
        axes=axes,
        seed=seed,
        samples=samples,
        chunk_size=chunk,
        maps=maps,
        simulation=simulation,
        lmi=lmi,
        campaign=campaign,
    )


def _options(raw: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(raw, Mapping):
        raise InputError(f"{where} = {raw!r}: must be a table")
    for k, v in raw.items():
        if k not in allowed:
            raise InputError(f"{where}: unknown key '{k}' (value {v!r}); allowed: {', '.join(sorted(allowed))}")
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{where}.{k} = {v!r}: must be finite")
    return dict(sorted(raw.items()))


def loads_sweep_spec(text: str, *, source: str = "sweep spec", default_name: str = "sweep", gainset: GainSet | None = None) -> SweepSpec:
    """Parse TOML text into a :class:`SweepSpec`."""
    data = parse_toml(text, source=source)
    return sweep_spec_from_dict(data, source=source, default_name=default_name, gainset=gainset)


def load_sweep_spec(path: str | Path, *, gainset: GainSet | None = None) -> SweepSpec:
    """Load and validate a sweep spec file."""
    p = Path(path)
    text = read_text_file(p, what="sweep spec")
    return loads_sweep_spec(text, source=str(p), default_name=p.stem, gainset=gainset)


# --------------------------------------------------------------------------- points


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its id and the value of every axis (spec order)."""

    id: int
    values: tuple[Any, ...]


def point_seed(master_seed: int, point_id: int) -> np.random.SeedSequence:
    """The seed of point ``point_id``: ``SeedSequence(master_seed, spawn_key=(point_id,))``.

    It depends only on the master seed and the id -- never on the worker or the order.
    """
    return np.random.SeedSequence(master_seed, spawn_key=(point_id,))


def point_values(spec: SweepSpec, point_id: int) -> tuple[Any, ...]:
    """The axis values of point ``point_id`` (grid index and random draws)."""
    if not 0 <= point_id < spec.n_points:
        raise IndexError(f"point id {point_id} outside 0..{spec.n_points - 1}")
    grid = spec.grid_axes
    n_random = len(spec.random_axes)
    grid_index = point_id // spec.samples if n_random else point_id
    # Unravel in C order: the last grid axis varies fastest (itertools.product order).
    gvals: list[Any] = []
    rem = grid_index
    for a in reversed(grid):
        rem, j = divmod(rem, len(a.values))
        gvals.append(a.values[j])
    gvals.reverse()
    rvals: list[Any] = []
    if n_random:
        rng = np.random.default_rng(point_seed(spec.seed, point_id))
        for a in spec.random_axes:
            if a.kind == "uniform":
                rvals.append(float(rng.uniform(a.low, a.high)))
            elif a.kind == "loguniform":
                rvals.append(float(math.exp(rng.uniform(math.log(a.low), math.log(a.high)))))
            else:  # choice
                rvals.append(a.values[int(rng.integers(len(a.values)))])
    gi, ri = iter(gvals), iter(rvals)
    return tuple(next(gi) if a.is_grid else next(ri) for a in spec.axes)


def generate_points(spec: SweepSpec) -> list[Point]:
    """All points of ``spec`` in id order."""
    return [Point(i, point_values(spec, i)) for i in range(spec.n_points)]


def point_gainset(base: GainSet, spec: SweepSpec, point: Point) -> GainSet:
    """The gain set of a point (scenario axes are not gain-set keys and are left out).

    Raises
    ------
    GainSetError
        If the changed gain set breaks a rule (e.g. p0 <= p_inf).
    """
    changes = {k: v for k, v in zip(spec.keys, point.values) if not k.startswith("scenario.")}
    if not changes:
        return base
    fast = _updated_sections(base, changes)
    return fast if fast is not None else base.with_updates(**changes)


def _updated_sections(base: GainSet, changes: Mapping[str, Any]) -> GainSet | None:
    """``base.with_updates(**changes)`` by re-validating only the changed tables.

    The gain set has no rule across tables (each table validates itself), so
    validating the changed tables and copying them into ``base`` gives the same
    gain set as :meth:`GainSet.with_updates` -- about 5x faster, which is most of
    the cost of a conditions-only sweep.  Returns ``None`` (the caller then uses
    ``with_updates``, which also words the error) when a table fails, or when a
    change touches ``plant.model`` or a top-level key.
    """
    from pydantic import ValidationError

    by_table: dict[str, dict[str, Any]] = {}
    for dotted, value in changes.items():
        table, _, rest = dotted.partition(".")
        if not rest or dotted == "plant.model":
            return None
        by_table.setdefault(table, {})[rest] = value
    update: dict[str, Any] = {}
    for table, sub in by_table.items():
        section = getattr(base, table, None)
        if section is None or not hasattr(section, "model_dump"):
            return None
        data = section.model_dump(mode="json", by_alias=True)
        for rest, value in sub.items():
            node = data
            *path, last = rest.split(".")
            for key in path:
                node = node[key]
            node[last] = value
        try:
            update[table] = type(section).model_validate(data)
        except ValidationError:
            return None
    return base.model_copy(update=update)


def scenario_values(spec: SweepSpec, point: Point) -> dict[str, float]:
    """The scenario-axis values of a point, without the ``scenario.`` prefix."""
    return {k.split(".", 1)[1]: v for k, v in zip(spec.keys, point.values) if k.startswith("scenario.")}


# --------------------------------------------------------------------------- evaluators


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


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "nan"
        return repr(f)
    s = str(getattr(v, "value", v)) if not isinstance(v, str) else v
    return s.replace("\r", " ").replace("\n", " ")


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (type(exc).__name__ + ": " + (text[0] if text else "")) if not isinstance(exc, PpmcError) else (text[0] if text else type(exc).__name__)


@dataclass(frozen=True)
class ChunkTask:
    """A block of points to evaluate (picklable; sent to workers)."""

    spec: SweepSpec
    gainset: dict[str, Any]
    points: tuple[Point, ...]
    columns: tuple[str, ...]


_GAINSET_CACHE: dict[str, GainSet] = {}


def _base_gainset(data: dict[str, Any]) -> GainSet:
    from ppmc_verify.theory.gainset import gainset_from_dict, gainset_sha256

    key = gainset_sha256(data)
    gs = _GAINSET_CACHE.get(key)
    if gs is None:
        gs = _GAINSET_CACHE[key] = gainset_from_dict(data, source="sweep base gain set")
    return gs


def evaluate_chunk(task: ChunkTask) -> list[list[str]]:
    """Evaluate a block of points; one CSV row (list of strings) per point, in id order.

    A point whose gain set breaks a rule gets status ``invalid``; an
    evaluator error on one point gets status ``error`` with the message --
    neither stops the sweep.
    """
    spec = task.spec
    base = _base_gainset(task.gainset)
    rows: dict[int, dict[str, Any]] = {}
    valid: list[tuple[Point, GainSet]] = []
    for p in task.points:
        row: dict[str, Any] = {"point_id": p.id, "status": STATUS_OK, "message": ""}
        row.update(dict(zip(spec.keys, p.values)))
        rows[p.id] = row
        try:
            valid.append((p, point_gainset(base, spec, p)))
        except GainSetError as exc:
            row["status"], row["message"] = STATUS_INVALID, _one_line(exc)
    for kind in spec.compute:
        ev = get_evaluator(kind, spec)
        live = [(p, g) for p, g in valid if rows[p.id]["status"] == STATUS_OK]
        if not live:
            continue
        kw = {"base": base} if ev.wants_base else {}
        try:
            results = ev.evaluate([g for _, g in live], spec, [p for p, _ in live], **kw)
            pairs = list(zip(live, results, strict=True))
        except Exception:  # noqa: BLE001 - a batch failure: retry point by point to isolate it
            pairs = []
            for p, g in live:
                try:
                    pairs.append(((p, g), ev.evaluate([g], spec, [p], **kw)[0]))
                except Exception as exc1:  # noqa: BLE001 - recorded in the table, never silently dropped
                    rows[p.id]["status"], rows[p.id]["message"] = STATUS_ERROR, f"{kind}: {_one_line(exc1)}"
        for (p, _), res in pairs:
            rows[p.id].update(res)
    return [[_fmt(rows[p.id].get(c)) for c in task.columns] for p in sorted(task.points, key=lambda q: q.id)]


# The stage evaluators themselves (conditions, lmi, simulation) live at the end of the module.


# --------------------------------------------------------------------------- journal / table


def _header_line(spec_hash: str, spec: SweepSpec) -> str:
    return f"# {SWEEP_FORMAT} version={SWEEP_FORMAT_VERSION} spec_sha256={spec_hash} name={spec.name} points={spec.n_points}\n"


def _parse_header(line: str) -> dict[str, str]:
    if not line.startswith(f"# {SWEEP_FORMAT} "):
        return {}
    out = {}
    for tok in line[2:].split()[1:]:
        if "=" in tok:
            k, v = tok.split("=", 1)
            out[k] = v
    return out


@dataclass
class _Existing:
    header: dict[str, str]
    columns: tuple[str, ...]
    rows: dict[int, list[str]]
    good_bytes: int
    sorted_complete: bool


def _read_existing(path: Path, raw: bytes | None = None) -> _Existing | None:
    """Parse a (possibly torn) sweep file (or its bytes); ``None`` if absent or empty."""
    if raw is None:
        if not path.exists() or path.stat().st_size == 0:
            return None
        raw = path.read_bytes()
    if not raw:
        return None
    # A torn last line (killed mid-write) is dropped; everything before the last newline stands.
    cut = raw.rfind(b"\n") + 1
    text = raw[:cut].decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if not lines:
        return _Existing({}, (), {}, 0, False)
    header = _parse_header(lines[0])
    if not header:
        return _Existing({}, (), {}, cut, False)
    if len(lines) < 2:
        return _Existing(header, (), {}, cut, False)
    columns = tuple(next(csv.reader([lines[1]])))
    rows: dict[int, list[str]] = {}
    order: list[int] = []
    for ln in lines[2:]:
        fields = next(csv.reader([ln]), None)
        if not fields or len(fields) != len(columns):
            continue
        try:
            pid = int(fields[0])
        except ValueError:
            continue
        if pid not in rows:
            rows[pid] = fields
            order.append(pid)
    return _Existing(header, columns, rows, cut, order == sorted(order))


def _csv_text(rows: Iterable[Sequence[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


@dataclass(frozen=True)
class SweepTable:
    """A sweep table read back from CSV: columns and typed values (floats, bools, strings)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]

    def column(self, name: str) -> list[Any]:
        j = self.columns.index(name)
        return [r[j] for r in self.rows]

    def as_dicts(self) -> list[dict[str, Any]]:
        return [dict(zip(self.columns, r)) for r in self.rows]

    def array(self, name: str) -> np.ndarray:
        """A numeric column as floats (empty / non-numeric -> NaN, true/false -> 1/0)."""
        out = []
        for v in self.column(name):
            if isinstance(v, bool):
                out.append(float(v))
            elif isinstance(v, (int, float)):
                out.append(float(v))
            else:
                out.append(math.nan)
        return np.array(out, dtype=float)


def _typed(s: str) -> Any:
    if s == "":
        return None
    if s == "true":
        return True
    if s == "false":
        return False
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def read_sweep_table(path: str | Path) -> SweepTable:
    """Read a sweep CSV (finished or partial) into a :class:`SweepTable`."""
    ex = _read_existing(Path(path))
    if ex is None or not ex.header:
        raise InputError(f"'{path}' is not a ppmc-verify sweep table (first line must be '# {SWEEP_FORMAT} ...')")
    ids = sorted(ex.rows)
    return SweepTable(ex.columns, tuple(tuple(_typed(x) for x in ex.rows[i]) for i in ids))


# --------------------------------------------------------------------------- run


@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """Outcome of :func:`run_sweep` (scipy-style ``success`` / ``status`` / ``message``)."""

    spec: SweepSpec
    path: Path | None
    spec_sha256: str
    gainset_name: str
    columns: tuple[str, ...]
    n_points: int
    n_computed: int
    n_resumed: int
    n_ok: int
    n_invalid: int
    n_error: int
    elapsed: float
    executor: str
    complete: bool
    rows_text: tuple[tuple[str, ...], ...] = field(repr=False, compare=False, default=())

    @functools.cached_property
    def table(self) -> SweepTable:
        """The rows in id order, typed (built on first access)."""
        return SweepTable(self.columns, tuple(tuple(_typed(x) for x in r) for r in self.rows_text))

    @property
    def status(self) -> str:
        return "complete" if self.complete else "interrupted"

    @property
    def success(self) -> bool:
        return self.complete

    @property
    def message(self) -> str:
        msg = (
            f"{self.n_points} points ({self.n_resumed} from the existing file, {self.n_computed} computed): "
            f"{self.n_ok} ok, {self.n_invalid} invalid gain sets, {self.n_error} evaluation errors"
        )
        if self.elapsed > 0 and self.n_computed:
            msg += f"; {self.n_computed / self.elapsed:.3g} points/s on {self.executor}"
        return msg

    @property
    def points_per_second(self) -> float:
        return self.n_computed / self.elapsed if self.elapsed > 0 else math.nan

    def summary(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {
            "name": self.spec.name,
            "status": self.status,
            "message": self.message,
            "output": None if self.path is None else str(self.path),
            "spec_sha256": self.spec_sha256,
            "gainset": self.gainset_name,
            "compute": list(self.spec.compute),
            "axes": [a.as_dict() for a in self.spec.axes],
            "seed": self.spec.seed,
            "n_points": self.n_points,
            "n_computed": self.n_computed,
            "n_resumed": self.n_resumed,
            "n_ok": self.n_ok,
            "n_invalid": self.n_invalid,
            "n_error": self.n_error,
            "elapsed_s": self.elapsed,
            "points_per_second": self.points_per_second,
            "executor": self.executor,
            "columns": list(self.columns),
        }


def prepare_output(
    path: Path, spec: SweepSpec, spec_hash: str, *, resume: bool, force: bool, raw: bytes | None = None
) -> _Existing | None:
    """Decide what to do with an existing output before any work.

    Returns the parsed file when resuming, ``None`` when starting afresh.

    Raises
    ------
    InputError
        If the file belongs to another spec / gain set (and not ``force``), is not
        a sweep table, or exists while ``resume`` is false and ``force`` is false.
    """
    if path.is_dir():
        raise InputError(f"--out '{path}' is a directory; give a file name")
    ex = _read_existing(path, raw)
    if ex is None or force:
        return None
    if not resume:
        raise InputError(f"--out '{path}' exists; pass --resume to continue it or --force to replace it")
    if not ex.header:
        raise InputError(f"--out '{path}' exists and is not a ppmc-verify sweep table; pass --force to replace it")
    if ex.header.get("spec_sha256") != spec_hash:
        raise InputError(
            f"--out '{path}' was written by another spec or gain set (spec_sha256 {ex.header.get('spec_sha256', '?')[:12]}... "
            f"!= {spec_hash[:12]}...); refusing to mix results: use another --out or --force"
        )
    return ex


def count_done(spec: SweepSpec, gainset: GainSet | None, out: str | Path | None) -> int:
    """How many points of ``spec`` an existing ``out`` already holds (0 if none or not ours).

    For progress bars: the ETA should count only the points still to compute.
    """
    if out is None:
        return 0
    p = Path(out)
    if p.suffix.lower() == ".parquet":
        p = p.with_name(p.name + ".partial.csv")
    try:
        ex = _read_existing(p)
    except OSError:
        return 0
    if ex is None or ex.header.get("spec_sha256") != spec.sha256(gainset or default_gainset()):
        return 0
    return sum(1 for i in ex.rows if 0 <= i < spec.n_points)


def _open_locked(path: Path) -> Any:
    """Open the journal (binary, append) under an exclusive POSIX record lock.

    Two sweeps on one file would interleave their rows.  ``fcntl.lockf`` locks
    belong to this process and are *not* inherited by forked workers (a ``flock``
    would be, and a worker that starts late would keep the file locked after the
    sweep).  The price of POSIX locks: closing *any* descriptor of the file in this
    process drops the lock, so while it is held the journal is read and written
    through this handle only.
    """
    fh = open(path, "a+b")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return fh
    try:
        fcntl.lockf(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise InputError(f"--out '{path}' is being written by another running sweep; wait for it or use another --out") from None
    return fh


def _close_journal(fh: Any) -> None:
    fh.close()


def run_sweep(
    spec: SweepSpec,
    gainset: GainSet | None = None,
    *,
    out: str | Path | None = None,
    executor: Any = None,
    resume: bool = True,
    force: bool = False,
    progress: Callable[[int], None] | None = None,
    on_block: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run a sweep, appending finished blocks to ``out`` and resuming from it.

    Parameters
    ----------
    spec
        The validated spec (:func:`load_sweep_spec`).
    gainset
        The base gain set every point modifies (default: the embedded one).
    out
        Output CSV; ``None`` keeps the table in memory only (no resume).
        A ``.parquet`` name writes Parquet at the end (needs pyarrow), with
        the CSV journal beside it as ``NAME.parquet.partial.csv``.
    executor
        :mod:`ppmc_verify.sweep.executors` object; default: in-process serial.
    resume, force
        With an existing ``out`` of the same spec: continue it (``resume``),
        or start over (``force``).  A file of another spec is refused unless
        ``force``.
    progress
        Called with the number of points computed, after each block (points
        resumed from ``out`` are not reported: :func:`count_done` gives them).
    on_block
        Called with ``(points_done, n_points)`` after each block is on disk
        (tests use it to interrupt a sweep).

    Returns
    -------
    SweepResult
        ``complete`` is true when every point is in the table.
    """
    from ppmc_verify.sweep.executors import SerialExecutor

    gs = gainset or default_gainset()
    spec_hash = spec.sha256(gs)
    columns = columns_of(spec)
    executor = executor or SerialExecutor()
    final_path = Path(out) if out is not None else None
    parquet = final_path is not None and final_path.suffix.lower() == ".parquet"
    if parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError(f"--out '{final_path}': Parquet output needs pyarrow (pip install pyarrow); use a .csv name") from None
    journal = final_path.with_name(final_path.name + ".partial.csv") if parquet and final_path else final_path

    done: dict[int, list[str]] = {}
    fh = None
    if journal is not None:
        if parquet and final_path is not None and final_path.exists() and not force:
            raise InputError(f"--out '{final_path}' exists; pass --force to replace it")
        if journal.is_dir():
            raise InputError(f"--out '{journal}' is a directory; give a file name")
        journal.parent.mkdir(parents=True, exist_ok=True)
        existed = journal.exists()
        fh = _open_locked(journal)
        try:
            fh.seek(0)
            ex = prepare_output(journal, spec, spec_hash, resume=resume, force=force, raw=fh.read())
            if ex is not None and ex.columns and ex.columns != columns:
                raise InputError(f"--out '{journal}': its columns differ from this version's; use another --out or --force")
        except BaseException:
            _close_journal(fh)
            if not existed:
                journal.unlink(missing_ok=True)
            raise
        # "a+b": every write appends, after the truncation below (to the last complete line).
        if ex is None or not ex.columns:
            fh.truncate(0)
            fh.write((_header_line(spec_hash, spec) + _csv_text([columns])).encode("utf-8"))
        else:
            done = {i: r for i, r in ex.rows.items() if 0 <= i < spec.n_points}
            fh.truncate(ex.good_bytes)
        fh.flush()
        os.fsync(fh.fileno())
    n_resumed = len(done)

    todo_blocks: list[tuple[Point, ...]] = []
    bs = spec.block_size
    for start in range(0, spec.n_points, bs):
        ids = [i for i in range(start, min(start + bs, spec.n_points)) if i not in done]
        if ids:
            todo_blocks.append(tuple(Point(i, point_values(spec, i)) for i in ids))
    tasks = (ChunkTask(spec=spec, gainset=gs.normalised(), points=b, columns=columns) for b in todo_blocks)

    t0 = time.perf_counter()
    n_computed = 0
    complete = False
    try:
        for rows in executor.imap_unordered(evaluate_chunk, tasks):
            if fh is not None:
                fh.write(_csv_text(rows).encode("utf-8"))
                fh.flush()
                os.fsync(fh.fileno())
            for r in rows:
                done[int(r[0])] = r
            n_computed += len(rows)
            if progress:
                progress(len(rows))
            if on_block:
                on_block(len(done), spec.n_points)
        complete = len(done) == spec.n_points
    finally:
        if fh is not None:
            _close_journal(fh)
    elapsed = time.perf_counter() - t0

    ordered = [done[i] for i in sorted(done)]
    if complete and journal is not None and final_path is not None:
        text = _header_line(spec_hash, spec) + _csv_text([columns]) + _csv_text(ordered)
        if parquet:
            _write_parquet(final_path, columns, ordered)
            journal.unlink(missing_ok=True)
        elif journal.read_text(encoding="utf-8") != text:
            from ppmc_verify.fileio import atomic_write

            atomic_write(journal, text, force=True)
    status_j = columns.index("status")
    statuses = [r[status_j] for r in ordered]
    return SweepResult(
        spec=spec,
        path=final_path,
        spec_sha256=spec_hash,
        gainset_name=gs.name,
        columns=columns,
        n_points=spec.n_points,
        n_computed=n_computed,
        n_resumed=n_resumed,
        n_ok=statuses.count(STATUS_OK),
        n_invalid=statuses.count(STATUS_INVALID),
        n_error=statuses.count(STATUS_ERROR),
        elapsed=elapsed,
        executor=getattr(executor, "description", type(executor).__name__),
        complete=complete,
        rows_text=tuple(tuple(r) for r in ordered),
    )


# --------------------------------------------------------------------------- maps


def _map_grid(table: SweepTable, spec: SweepSpec, col: str, kind: str) -> tuple[list[Any], list[Any], np.ndarray]:
    """Values over (x, y): the worst over the other axes (min margin; flag true only if all true)."""
    assert spec.maps is not None
    ax = {a.key: a for a in spec.axes}
    xs, ys = list(ax[spec.maps.x].values), list(ax[spec.maps.y].values)
    z = np.full((len(ys), len(xs)), np.nan)
    xcol, ycol, scol = table.column(spec.maps.x), table.column(spec.maps.y), table.column("status")
    vals = table.array(col)
    for xv, yv, st, v in zip(xcol, ycol, scol, vals):
        if st != STATUS_OK or math.isnan(v):
            continue
        i, j = xs.index(xv), ys.index(yv)
        cur = z[j, i]
        worse = max if kind == "excess" else min  # flags: min of 1/0 is "true for all"
        z[j, i] = v if math.isnan(cur) else worse(cur, v)
    return xs, ys, z


def _ticks(values: Sequence[Any]) -> list[str]:
    """Tick labels with the fewest significant digits (>= 3) that keep neighbours distinct."""
    if not all(isinstance(v, float) for v in values):
        return [str(v) for v in values]
    for digits in range(3, 13):
        labels = [f"{v:.{digits}g}" for v in values]
        if len(set(labels)) == len(labels):
            return labels
    return [repr(v) for v in values]


@dataclass(frozen=True)
class MapImage:
    """One rendered map: the column it shows, its kind, the format and the file's bytes."""

    column: str
    kind: str
    format: str
    data: bytes
    filename: str


def write_maps(
    table: SweepTable, spec: SweepSpec, directory: str | Path, *, force: bool = False, formats: Sequence[str] | None = None
) -> list[Path]:
    """Write :func:`render_maps` to ``directory`` (atomically), one file per map and format.

    Raises
    ------
    InputError
        If the spec has no ``[maps]`` table, or a file exists and not ``force``.
    """
    from ppmc_verify.fileio import atomic_write, check_writable

    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError(f"--maps '{directory}' exists and is not a directory")
    fmts = tuple(formats or spec.maps.formats)
    check_writable([directory / _map_filename(spec, c, f) for c, _ in _map_targets(table, spec) for f in fmts], force=force)
    return [atomic_write(directory / im.filename, im.data, force=True) for im in render_maps(table, spec, formats=fmts)]


def _map_targets(table: SweepTable | None, spec: SweepSpec) -> list[tuple[str, str]]:
    targets: list[tuple[str, str]] = []
    for kind in spec.compute:
        targets.extend(get_evaluator(kind, spec).map_columns)
    columns = table.columns if table is not None else columns_of(spec)
    return [(c, k) for c, k in targets if c in columns]


def map_paths(spec: SweepSpec, directory: str | Path, *, formats: Sequence[str] | None = None) -> list[Path]:
    """The files :func:`write_maps` will write (to refuse existing ones before a long sweep)."""
    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    fmts = tuple(formats or spec.maps.formats)
    return [Path(directory) / _map_filename(spec, c, f) for c, _ in _map_targets(None, spec) for f in fmts]


def _map_filename(spec: SweepSpec, column: str, fmt: str) -> str:
    return f"{spec.name}-{column.replace('.', '_')}.{fmt}"


def render_maps(table: SweepTable, spec: SweepSpec, *, formats: Sequence[str] | None = None) -> list[MapImage]:
    """Heatmaps of margins and maps of the certified region over ``spec.maps`` (x, y), in memory.

    Over a grid, each cell shows the worst case over the other axes: the
    smallest margin (the largest violation), and "holds" only when it holds
    for every value of the other axes (grey: no valid point).  Colours are
    symmetric about 0 (red: negative margin / violation), logarithmic when the
    magnitudes span more than three decades, with the zero contour drawn.  With
    a random x or y axis the points are scattered instead.  The report can embed
    the bytes directly (SVG or PNG).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, SymLogNorm, TwoSlopeNorm

    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    fmts = tuple(formats or spec.maps.formats)
    for f in fmts:
        if f not in ("png", "svg", "pdf"):
            raise InputError(f"map format {f!r}: must be png, svg or pdf")
    targets = _map_targets(table, spec)

    ax_by_key = {a.key: a for a in spec.axes}
    gridded = ax_by_key[spec.maps.x].is_grid and ax_by_key[spec.maps.y].is_grid
    images: list[MapImage] = []
    for col, kind in targets:
        fig, axp = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
        if gridded:
            xs, ys, z = _map_grid(table, spec, col, kind)
            if kind == "flag":
                cmap = ListedColormap(["#c0392b", "#27ae60"]).with_extremes(bad="#bbbbbb")
                im = axp.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, vmin=0, vmax=1)
                cb = fig.colorbar(im, ax=axp, ticks=[0.25, 0.75])
                cb.ax.set_yticklabels(["no", "yes"])
            else:
                finite = z[np.isfinite(z)]
                norm: Any = None
                if finite.size:
                    # Symmetric about 0 so the colour's side says the sign (red: violated / negative margin).
                    vlim = float(np.max(np.abs(finite))) or 1.0
                    nz = np.abs(finite[finite != 0])
                    if nz.size and vlim / float(nz.min()) > 1e3:
                        norm = SymLogNorm(linthresh=float(nz.min()), vmin=-vlim, vmax=vlim, base=10)
                    else:
                        norm = TwoSlopeNorm(vmin=-vlim, vcenter=0.0, vmax=vlim)
                cmap = matplotlib.colormaps["RdYlGn_r" if kind == "excess" else "RdYlGn"].with_extremes(bad="#bbbbbb")
                im = axp.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, norm=norm)
                fig.colorbar(im, ax=axp, label=col)
                if finite.size and finite.min() < 0 < finite.max() and min(z.shape) >= 2:
                    axp.contour(np.arange(len(xs)), np.arange(len(ys)), np.nan_to_num(z, nan=-np.inf), levels=[0.0], colors="k", linewidths=1.2)
                if z.size <= 144:
                    for (j, i), v in np.ndenumerate(z):
                        if math.isfinite(v):
                            axp.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7)
            step_x = max(1, len(xs) // 10)
            step_y = max(1, len(ys) // 10)
            axp.set_xticks(range(0, len(xs), step_x), _ticks(xs[::step_x]), rotation=45)
            axp.set_yticks(range(0, len(ys), step_y), _ticks(ys[::step_y]))
        else:
            st = np.array([s == STATUS_OK for s in table.column("status")])
            xv = np.array([v if isinstance(v, (int, float)) else np.nan for v in table.column(spec.maps.x)], dtype=float)
            yv = np.array([v if isinstance(v, (int, float)) else np.nan for v in table.column(spec.maps.y)], dtype=float)
            zv = table.array(col)
            ok = st & np.isfinite(zv)
            if kind == "flag":
                axp.scatter(xv[ok & (zv > 0.5)], yv[ok & (zv > 0.5)], c="#27ae60", s=14, label="yes")
                axp.scatter(xv[ok & (zv <= 0.5)], yv[ok & (zv <= 0.5)], c="#c0392b", s=14, marker="x", label="no")
                axp.legend(loc="best")
            else:
                vlim = float(np.max(np.abs(zv[ok]))) if ok.any() else 1.0
                sc = axp.scatter(xv[ok], yv[ok], c=zv[ok], cmap="RdYlGn_r" if kind == "excess" else "RdYlGn",
                                 norm=TwoSlopeNorm(vmin=-(vlim or 1.0), vcenter=0.0, vmax=vlim or 1.0), s=14)
                fig.colorbar(sc, ax=axp, label=col)
            axp.scatter(xv[~ok], yv[~ok], c="#bbbbbb", s=8, label="invalid / error")
            for key, setter in ((spec.maps.x, axp.set_xscale), (spec.maps.y, axp.set_yscale)):
                a = ax_by_key[key]
                if a.kind in ("loguniform", "logspace") or (a.kind == "list" and a.values and all(
                        isinstance(v, float) and v > 0 for v in a.values) and max(a.values) / min(a.values) > 100):
                    setter("log")
        others = [a.key for a in spec.axes if a.key not in (spec.maps.x, spec.maps.y)]
        title = f"{spec.name}: {col}"
        if others and gridded:
            title += "\n(worst case over " + ", ".join(others) + ")"
        axp.set_title(title, fontsize=10)
        axp.set_xlabel(spec.maps.x)
        axp.set_ylabel(spec.maps.y)
        for f in fmts:
            buf = io.BytesIO()
            fig.savefig(buf, format=f, dpi=120, metadata={"Date": None} if f == "svg" else None)
            images.append(MapImage(col, kind, f, buf.getvalue(), _map_filename(spec, col, f)))
        plt.close(fig)
    return images


# --------------------------------------------------------------------------- stage evaluators


def _missing_stage(kind: str, module: str, exc: BaseException) -> InputError:
    return InputError(f"compute = {kind!r}: the stage ppmc_verify.{module} is not available ({_one_line(exc)})")


COND_KEYS = ("17_1", "17_2", "sigma", "28_1", "28_2")
"""Conditions of :func:`ppmc_verify.theory.conditions.check_conditions_batch`: (17) i=1,2, sigma-sum, (28) i=1,2."""

_COND_EQ = {"17_1": ("(17)", 1), "17_2": ("(17)", 2), "sigma": ("sigma-sum", None), "28_1": ("(28)", 1), "28_2": ("(28)", 2)}


def _x0_in_C_bar(model: Any) -> bool:
    """h1(0), h2(0) of (12) and phi1(0), psi1(0) of (13) all > 0 at x(0).

    The closed form of :func:`ppmc_verify.theory.conditions.initial_values` with
    p(0) = p0 + p_inf and p'(0) = -a p0 of (7) (its ExpSum path costs a third of a
    conditions sweep); the tests compare it with ``check_conditions``.
    """
    x1, x2 = model.x0
    p1, p2 = model.p1, model.p2
    h1 = x1 + (p1.p0 + p1.p_inf)
    h2 = (p2.p0 + p2.p_inf) - x1
    phi1 = x2 - p1.a * p1.p0 + model.l1 * h1
    psi1 = -p2.a * p2.p0 - x2 + model.l1 * h2
    return bool(h1 > 0.0 and h2 > 0.0 and phi1 > 0.0 and psi1 > 0.0)


def conditions_evaluator(spec: SweepSpec) -> Evaluator:
    """Theorem 1/2 verdicts and margins, vectorised over the block (one numpy pass).

    Columns: ``cond.holds`` (all five conditions hold), ``cond.theorem1``
    ((17) and sigma-sum), ``cond.m`` (smallest admissible m of (28)),
    ``cond.x0_in_C_bar`` (h1, h2, phi1, psi1 > 0 at t = 0 for the gain set's
    [initial] state: Theorem 1 applies from x(0); not part of the verdict), and per
    condition c in :data:`COND_KEYS`: ``cond.status_c`` (holds / fails / not
    established -- within rounding of 0), ``cond.margin_c`` (inf over t >= 0
    of lhs - rhs), ``cond.worst_t_c`` [s] (inf: the limit t -> inf).
    """
    try:
        from ppmc_verify.theory.conditions import batch_params, check_conditions_batch
        from ppmc_verify.theory.model import build_model
    except ImportError as exc:  # pragma: no cover - the stage is part of the package
        raise _missing_stage("conditions", "conditions", exc) from None
    cols = ["cond.holds", "cond.theorem1", "cond.m", "cond.x0_in_C_bar"]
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
                "cond.x0_in_C_bar": _x0_in_C_bar(model),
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


LMI_DEFAULT_VARIANTS = ("restricted-jr", "restricted-pd")


def _lmi_variants(spec: SweepSpec) -> tuple[str, ...]:
    from ppmc_verify.lmi.synthesis import VARIANTS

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
    from ppmc_verify.lmi import synthesis as lmi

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

    Columns: ``lmi.certified`` (some variant HOLDS: a certificate found *and*
    passed the exact rational check), ``lmi.variant`` (the first such), per
    variant v ``lmi.status_v``, ``lmi.margin_v`` (the smallest stated margin of
    the certificate, original coordinates; empty without a certificate) and
    ``lmi.max_margin_scaled_v`` (the solver's phase-1 maximal margin of the scaled,
    norm-bounded problem -- a solver claim, positive where a certificate was
    within reach; empty when the solver gave none), and ``lmi.detail`` (the
    message of every variant that did not hold).
    """
    try:
        from ppmc_verify.lmi.synthesis import synthesize_ppmc
        from ppmc_verify.theory.model import build_model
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
            for v in variants:
                # The compiled problems are shared by the threads of a process (Dask workers with
                # several threads): cvxpy Parameters are not thread-safe, so one solve at a time.
                with _LMI_LOCK, warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # cvxpy's "inaccurate" warning: the status says it
                    _fresh_solver_state()
                    res = synthesize_ppmc(model, v, diagnose=diagnose)
                row[f"lmi.status_{v}"] = res.status.value
                # a margin only where there is a certificate (original coordinates, exactly checked)
                row[f"lmi.margin_{v}"] = res.margin if res.success else None
                row[f"lmi.max_margin_scaled_{v}"] = res.solver.get("max_margin_scaled")
                if res.success and not row["lmi.certified"]:
                    row["lmi.certified"], row["lmi.variant"] = True, v
                if not res.success:
                    details.append(f"{v}: {res.message}")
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


_SIM_SCENARIO_TO_BATCH = {"theta0": "initial.theta", "omega0": "initial.omega", "load_scale": "load_scale"}


def simulation_batch_plan(spec: SweepSpec) -> tuple[bool, str]:
    """Whether the simulations of ``spec`` go through :func:`~ppmc_verify.sim.simulate.simulate_batch`.

    Decided from the spec alone (never from a block), so every point of a sweep takes
    the same path.  ``[simulation].batch``: ``"auto"`` (default) batches when every
    axis can be batched -- gain-set keys of ``simulate.BATCH_KEYS`` (except
    ``initial.*``, which the scenario overrides), ``scenario.theta0/omega0/load_scale``,
    and any key that is constant per group (the other gain-set keys: each distinct
    combination is one batch call) -- and ``continuous`` is false; ``true`` requires it,
    ``false`` runs :func:`~ppmc_verify.sim.simulate.simulate` point by point.  A sine load
    (``scenario.load_amplitude/frequency/offset``) changes the scenario per point and is
    not batched.  Returns (batched, reason).
    """
    mode = spec.simulation.get("batch", "auto")
    if mode not in ("auto", True, False):
        raise InputError(f"simulation.batch = {mode!r}: must be \"auto\", true or false")
    if mode is False:
        return False, "simulation.batch = false"
    try:
        from ppmc_verify.sim.simulate import BATCH_KEYS, simulate_batch  # noqa: F401
    except ImportError:
        reason = "simulate_batch is not available"
        if mode is True:
            raise InputError(f"simulation.batch = true: {reason}") from None
        return False, reason
    reason = ""
    if spec.simulation.get("continuous", False):
        reason = "continuous-time runs are not batched"
    for a in spec.axes:
        if a.is_scenario and a.key.split(".", 1)[1] not in _SIM_SCENARIO_TO_BATCH:
            reason = f"axis {a.key} changes the scenario per point"
        elif a.key.startswith("initial."):
            reason = f"axis {a.key} (the scenario sets the initial state; use scenario.theta0/omega0)"
    if reason and mode is True:
        raise InputError(f"simulation.batch = true: {reason}")
    return (not reason), (reason or "all axes batched or grouped")


def _batch_rows(gainsets: Sequence[GainSet], spec: SweepSpec, points: Sequence[Point], base: GainSet,
                controller: str, duration: float | None) -> list[dict[str, Any]]:
    """Simulate a block with simulate_batch: one call per group of equal non-batched values."""
    from ppmc_verify.theory.model import build_model
    from ppmc_verify.sim.simulate import BATCH_KEYS, simulate_batch

    scn = point_scenario(spec, points[0])  # batched specs have no per-point scenario changes
    batched = [k for k in spec.keys if (k in BATCH_KEYS and not k.startswith("initial.")) or
               (k.startswith("scenario.") and k.split(".", 1)[1] in _SIM_SCENARIO_TO_BATCH)]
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
            variants[k if not k.startswith("scenario.") else _SIM_SCENARIO_TO_BATCH[k.split(".", 1)[1]]] = np.array(col, dtype=float)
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
            md = res.metrics.to_dict()
            row = {f"sim.{m}": md.get(m) for m in SIM_METRICS}
            row["sim.applicable"] = res.applicable
            row["sim.min_envelope_margin"] = min_envelope_margin(res.e, res.p1, res.p2)
            rows.append(row)
        return rows

    maps = (("sim.max_violation", "excess"), ("sim.min_envelope_margin", "margin"), ("sim.rms_error_ss", "excess"))
    return Evaluator("simulation", cols, evaluate, maps, wants_base=True)


def _write_parquet(path: Path, columns: Sequence[str], rows: Sequence[Sequence[str]]) -> None:  # pragma: no cover - needs pyarrow
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {c: [_typed(r[j]) for r in rows] for j, c in enumerate(columns)}
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)


__all__ = [
    "Axis",
    "MapSpec",
    "SweepSpec",
    "Point",
    "Evaluator",
    "EVALUATORS",
    "SweepResult",
    "SweepTable",
    "ChunkTask",
    "load_sweep_spec",
    "loads_sweep_spec",
    "sweep_spec_from_dict",
    "generate_points",
    "point_values",
    "point_seed",
    "point_gainset",
    "scenario_values",
    "columns_of",
    "evaluate_chunk",
    "run_sweep",
    "count_done",
    "read_sweep_table",
    "get_evaluator",
    "write_maps",
    "render_maps",
    "map_paths",
    "MapImage",
]

