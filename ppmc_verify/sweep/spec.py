"""Sweep specs: the validated form of a sweep spec file (part of :mod:`ppmc_verify.sweep`).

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

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppmc_verify.errors import ExpressionError, InputError
from ppmc_verify.safe_expr import evaluate_number
from ppmc_verify.theory.gainset import GainSet, default_gainset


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
    "observer_discretisation": "implementation.observer_discretisation",
    "delay_samples": "implementation.delay_samples",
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

# the words of a sweep point and their translation: ppmc_verify/status.py (POINT_WORDS)
from ppmc_verify.status import POINT_ERROR as STATUS_ERROR, POINT_INVALID as STATUS_INVALID, POINT_OK as STATUS_OK  # noqa: E402
BASE_COLUMNS = ("point_id", "status", "message")

_SPEC_KEYS = {"name", "compute", "seed", "samples", "chunk_size", "axes", "maps", "simulation", "lmi", "campaign"}

#: Most points a sweep may have unless the caller raises it (``--max-points``; docs/limits.md):
#: a conditions sweep runs ~1e4 points/s, so the default is minutes of work, not days.
MAX_POINTS = 1_000_000
#: Most axes of one spec.
MAX_AXES = 32


def _hint(key: str, allowed: Any) -> str:
    from ppmc_verify.theory.gainset import did_you_mean

    return did_you_mean(str(key), sorted(allowed))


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


def _parse_axis(key: str, raw: Any, base: Mapping[str, Any], source: str, max_points: int = MAX_POINTS) -> Axis:
    where = f"{source}: axes.{key}"
    full = AXIS_ALIASES.get(key, key)
    if full.startswith("scenario."):
        if full not in SCENARIO_AXES:
            raise InputError(f"{where}: unknown scenario axis;{_hint(full, SCENARIO_AXES)} allowed: {', '.join(SCENARIO_AXES)}")
        kind_of_value: type = float
    else:
        is_leaf, current = _leaf(base, full)
        if not is_leaf:
            leaves = _leaf_keys(base)
            raise InputError(
                f"{where}: '{full}' is not a key of the gain set;{_hint(full, leaves + list(AXIS_ALIASES))} "
                f"(write dotted keys such as controller.k1, performance.p1.a, or the short forms "
                f"{', '.join(list(AXIS_ALIASES)[:8])}, ...)"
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
        raise InputError(f"{where}: unknown axis kind '{kind}';{_hint(kind, GRID_KINDS + RANDOM_KINDS)} "
                         f"allowed: {', '.join(GRID_KINDS + RANDOM_KINDS)}")
    if kind_of_value is not float and kind not in ("list", "choice"):
        raise InputError(f"{where_k}: '{full}' takes {kind_of_value.__name__} values; use list or choice")
    if not isinstance(arg, list):
        raise InputError(f"{where_k} = {arg!r}: must be an array")
    if kind in ("linspace", "logspace"):
        if len(arg) != 3:
            raise InputError(f"{where_k} = {arg!r}: must be [start, stop, num]")
        lo, hi = _number(arg[0], f"{where_k}[0]"), _number(arg[1], f"{where_k}[1]")
        num = _int(arg[2], f"{where_k}[2] (num)", minimum=1)
        if num > max_points:  # before numpy allocates num values
            raise InputError(f"{where_k}[2] (num) = {num}: more than the {max_points:,} points a sweep may have "
                             "(--max-points raises the cap; docs/limits.md)")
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
        if len(arg) > max_points:
            raise InputError(f"{where_k}: {len(arg)} values: more than the {max_points:,} points a sweep may have")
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


def parse_sweep_spec(
    data: Mapping[str, Any], *, source: str = "sweep spec", default_name: str = "sweep", gainset: GainSet | None = None,
    max_points: int = MAX_POINTS,
) -> SweepSpec:
    """Parse plain data (parsed TOML) into a :class:`SweepSpec` (the file's grammar).

    Axis keys are checked against ``gainset`` (default: the embedded one); the number of
    points against ``max_points`` (:data:`MAX_POINTS`).  The options of every evaluator
    (``[simulation]`` case, controller, ..., ``[lmi]`` variants) are checked by
    :func:`ppmc_verify.sweep.load.sweep_spec_from_dict`, which every loader goes through.
    """
    if not isinstance(data, Mapping):
        raise InputError(f"{source}: top level must be a table")
    for k in data:
        if k not in _SPEC_KEYS:
            raise InputError(f"{source}: unknown key '{k}' (value {_short(data[k])});{_hint(k, _SPEC_KEYS)} "
                             f"allowed: {', '.join(sorted(_SPEC_KEYS))}")
    name = data.get("name", default_name)
    if (not isinstance(name, str) or not name or len(name) > 200 or any(c in name for c in "/\\")
            or any(ord(c) < 32 or ord(c) == 127 for c in name)):
        raise InputError(f"{source}: name = {_short(name)}: must be a non-empty string of at most 200 characters "
                         "without / \\ or control characters (it names the output files)")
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
    if len(axes_raw) > MAX_AXES:
        raise InputError(f"{source}: axes: {len(axes_raw)} axes: more than {MAX_AXES}")
    axes = tuple(_parse_axis(k, v, base, source, max_points) for k, v in axes_raw.items())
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
        if samples > max_points:
            raise InputError(f"{source}: samples = {samples}: more than the {max_points:,} points a sweep may have "
                             "(--max-points raises the cap; docs/limits.md)")
    else:
        if "samples" in data:
            raise InputError(f"{source}: samples = {data['samples']!r}: only meaningful with random axes (uniform, loguniform, choice)")
        samples = 1
    if any(a.is_scenario for a in axes) and "simulation" not in compute:
        raise InputError(f"{source}: axes: scenario.* axes only act on simulations; add \"simulation\" to compute")
    n_points = samples if has_random else 1
    for a in axes:
        if a.is_grid:
            n_points *= len(a.values)  # Python integers: no overflow, no allocation
    if n_points > max_points:
        raise InputError(f"{source}: axes: {n_points:,} points: more than {max_points:,} (--max-points raises the cap; "
                         "docs/limits.md)")
    chunk = data.get("chunk_size")
    if chunk is not None:
        chunk = _int(chunk, f"{source}: chunk_size", minimum=1)
        if chunk > 1_000_000:
            raise InputError(f"{source}: chunk_size = {chunk}: must be at most 1000000")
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
    spec = SweepSpec(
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
    return spec


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:60] + f"...({len(text)} chars)"


def _leaf_keys(data: Mapping[str, Any], prefix: str = "") -> list[str]:
    out: list[str] = []
    for k, v in data.items():
        if isinstance(v, Mapping):
            out.extend(_leaf_keys(v, f"{prefix}{k}."))
        else:
            out.append(f"{prefix}{k}")
    return out


def _options(raw: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(raw, Mapping):
        raise InputError(f"{where} = {_short(raw)}: must be a table")
    for k, v in raw.items():
        if k not in allowed:
            raise InputError(f"{where}: unknown key '{k}' (value {_short(v)});{_hint(k, allowed)} allowed: {', '.join(sorted(allowed))}")
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{where}.{k} = {v!r}: must be finite")
    return dict(sorted(raw.items()))


# ---------------------------------------------------------------- how the simulations run (from the spec alone)
SCENARIO_TO_BATCH = {"theta0": "initial.theta", "omega0": "initial.omega", "load_scale": "load_scale"}


def simulation_batch_plan(spec: SweepSpec) -> tuple[bool, str]:
    """Whether the simulations of ``spec`` go through :func:`~ppmc_verify.sim.batch.simulate_batch`.

    Decided from the spec alone (never from a block), so every point of a sweep takes
    the same path.  ``[simulation].batch``: ``"auto"`` (default) batches when every
    axis can be batched -- gain-set keys of ``sim.batch.BATCH_KEYS`` (except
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
        from ppmc_verify.sim.batch import BATCH_KEYS, simulate_batch  # noqa: F401
    except ImportError:
        reason = "simulate_batch is not available"
        if mode is True:
            raise InputError(f"simulation.batch = true: {reason}") from None
        return False, reason
    reason = ""
    if spec.simulation.get("continuous", False):
        reason = "continuous-time runs are not batched"
    for a in spec.axes:
        if a.is_scenario and a.key.split(".", 1)[1] not in SCENARIO_TO_BATCH:
            reason = f"axis {a.key} changes the scenario per point"
        elif a.key.startswith("initial."):
            reason = f"axis {a.key} (the scenario sets the initial state; use scenario.theta0/omega0)"
        elif a.key in ("implementation.delay_samples", "implementation.current_loop", "implementation.current_loop_tau"):
            reason = f"axis {a.key} (fractional delay and current loop are simulated point by point)"
    if reason and mode is True:
        raise InputError(f"simulation.batch = true: {reason}")
    return (not reason), (reason or "all axes batched or grouped")
