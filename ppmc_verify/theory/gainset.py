"""Gain sets: loading, validation and normalisation (docs/gainset-format.md).

A gain set is a TOML file with the tables ``plant``, ``controller``,
``performance``, ``disturbance`` and ``reference`` (all required) and the
optional tables ``initial``, ``ppc`` and ``implementation`` whose defaults are
stated below.  Numbers may be arithmetic strings on ``pi``; they are evaluated
by :mod:`ppmc_verify.safe_expr`, never by ``eval``.  Every violated rule is a
:class:`~ppmc_verify.errors.GainSetError` whose one-line message names the key,
the value and the rule.

The embedded default (:func:`default_gainset`) is the paper's PMSM experiment
of Section IV with Case I's performance functions.
"""

from __future__ import annotations

import hashlib
import json
import re
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from ppmc_verify.names import canonical_option
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, StrictBool, ValidationError, model_validator

from ppmc_verify.errors import ExpressionError, GainSetError
from ppmc_verify.fileio import parse_toml, read_text_file
from ppmc_verify.safe_expr import evaluate_number, parse_expression


#: Magnitudes a number of a gain set may have (nonzero values): the range in which the tool's
#: floating-point arithmetic (products of gains, exponentials of rates) cannot overflow.
MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-12, 1e12
#: Highest DSP rate [Hz]: a simulation allocates sample_rate x duration samples per trace.
MAX_SAMPLE_RATE = 1e6
_RANGE_RULE = f"must lie within {MIN_MAGNITUDE:g} .. {MAX_MAGNITUDE:g} (docs/limits.md)"
_MAX_RULE = f"must be at most {MAX_MAGNITUDE:g} in magnitude (docs/limits.md)"


_WITH_UNIT = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*(?P<unit>[^\W\d][\w/^*.°%-]*)\s*$")


def _number(value: Any) -> Any:
    # Strings are arithmetic; booleans are not numbers (pydantic would coerce them).
    if isinstance(value, bool):
        raise ValueError("must be a number, not a boolean")
    if isinstance(value, str):
        try:
            return evaluate_number(value, where="value")
        except ExpressionError as exc:
            m = _WITH_UNIT.match(value)
            if m and m.group("unit") not in ("pi", "e"):  # "8 A": a number with its unit written after it
                raise ValueError(f"numbers carry no units (write {value[:m.start('unit')].strip()}; each key's unit is "
                                 "in docs/gainset-format.md)") from None
            raise ValueError(str(exc).split(": ", 1)[-1]) from None
    if isinstance(value, int) and abs(value) > MAX_MAGNITUDE:  # before float(): 10**400 overflows it
        raise ValueError(_MAX_RULE)
    return value


def _in_range(value: float) -> float:
    # a positive parameter (gain, inertia, rate) is also divided by: at least 1e-12
    if not MIN_MAGNITUDE <= abs(value) <= MAX_MAGNITUDE:
        raise ValueError(_RANGE_RULE)
    return value


def _below_max(value: float) -> float:
    # A signed quantity (a state, an error) may be arbitrarily close to 0 -- the embedded
    # default's omega(0) is 4.5e-16 from cos/sin rounding -- only its size can overflow.
    if abs(value) > MAX_MAGNITUDE:
        raise ValueError(_MAX_RULE)
    return value


def _spelling(key: str) -> Any:
    """Read an alias of an option value as its canonical spelling (ppmc_verify.names: backward_difference)."""
    return BeforeValidator(lambda v: canonical_option(key, v))


def _strict_int(value: Any) -> Any:
    # true is not 1 and 2500.0 is not an integer count: TOML says what it means
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError("must be an integer (not a boolean, string or float)")
    return value


def _whole(value: float) -> float:
    if not float(value).is_integer():
        raise ValueError("must be a whole number (pole pairs are counted)")
    return value


Num = Annotated[float, BeforeValidator(_number), Field(allow_inf_nan=False), AfterValidator(_below_max)]
Pos = Annotated[float, BeforeValidator(_number), Field(gt=0, allow_inf_nan=False), AfterValidator(_in_range)]
NonNeg = Annotated[float, BeforeValidator(_number), Field(ge=0, allow_inf_nan=False), AfterValidator(_below_max)]

_CONFIG = ConfigDict(extra="forbid", frozen=True, strict=False, allow_inf_nan=False)


class _Section(BaseModel):
    model_config = _CONFIG

    # pydantic's model_copy(update=...) and model_construct() skip validation: a gain set with
    # k1 = -5 would exist.  Both re-validate here, so no public path builds an invalid table.
    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False) -> Any:
        """A copy; with ``update`` the result is validated like a loaded table (GainSetError on a bad value)."""
        if not update:
            return super().model_copy(deep=deep)
        data = {**self.model_dump(mode="python", by_alias=True), **update}
        return _validated(type(self), data, source="model_copy")

    @classmethod
    def model_construct(cls, _fields_set: Any = None, **values: Any) -> Any:
        """Validating constructor (pydantic's model_construct would skip the rules of the gain-set format)."""
        return _validated(cls, values, source="model_construct")


class PmsmPlant(_Section):
    """PMSM (30): J dw/dt = -B w + 1.5 n_p psi_f i_q - T_L [SI units]."""

    model: Literal["pmsm"] = "pmsm"
    J: Pos
    B: NonNeg
    n_p: Annotated[Pos, AfterValidator(_whole)]  # pole pairs are counted: 5 or 5.0, never 4.5 (stays a float: the hash)
    psi_f: Pos
    inertia_error: Annotated[float, BeforeValidator(_number), Field(gt=-1, lt=10, allow_inf_nan=False)] = 0.0
    i_max: Pos

    @property
    def b(self) -> float:
        """Control gain b = 1.5 n_p psi_f / J of (4) [rad/s^2 per A], nominal."""
        return 1.5 * self.n_p * self.psi_f / self.J

    @property
    def friction(self) -> float:
        """Viscous coefficient B/J [1/s]: g(xi1, xi2) = -(B/J) xi2 (nominal)."""
        return self.B / self.J

    @property
    def u_max(self) -> float:
        return self.i_max


class GenericPlant(_Section):
    """Generic plant (4): xi2' = g(xi1, xi2) + b u + d, g a safe expression."""

    model: Literal["generic"]
    b: Pos
    g: str = "0"
    u_max: Pos | None = None

    @model_validator(mode="after")
    def _check_g(self) -> "GenericPlant":
        try:
            parse_expression(self.g, variables=("xi1", "xi2"), where="plant.g")
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        return self


class Controller(_Section):
    """Gains of the baseline (22), the PP-CBFs (13), the observer (8) and the DSP rate."""

    k1: Pos
    k2: Pos
    l1: Pos
    l2: Pos
    L: Pos
    sample_rate: Annotated[Pos, Field(le=MAX_SAMPLE_RATE)] = 1000.0


class PerformanceFunction(_Section):
    """p(t) = p0 exp(-a t) + p_inf, eq. (7), with p0 > p_inf > 0 and a > 0 [rad, 1/s]."""

    p0: Pos
    p_inf: Pos
    a: Pos

    @model_validator(mode="after")
    def _ordered(self) -> "PerformanceFunction":
        if not self.p0 > self.p_inf:
            raise ValueError(f"p0 = {self.p0:g} must be greater than p_inf = {self.p_inf:g} (rule p0 > p_inf > 0 of (7))")
        return self


class Performance(_Section):
    p1: PerformanceFunction
    p2: PerformanceFunction


class Disturbance(_Section):
    """Assumption 1: |d| <= delta0 [rad/s^2], |d'| <= delta1 [rad/s^3]."""

    delta0: Pos
    delta1: NonNeg


class Reference(_Section):
    """theta_d(t) = amplitude cos(omega t) [rad, rad/s]."""

    amplitude: Num
    omega: NonNeg


class Initial(_Section):
    """Initial plant state used by the initial-condition check of Theorem 1."""

    theta: Num = 0.0
    omega: Num = 0.0


class Ppc(_Section):
    """Gains k, lambda of the classic PPC (31); the paper uses 65 and 65."""

    k: Pos = 65.0
    lam: Pos = Field(default=65.0, alias="lambda")

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False)


class Implementation(_Section):
    """The implementation choices the paper leaves open (interpretation 12), with defaults."""

    observer_current: Annotated[Literal["saturated", "commanded"], _spelling("observer_current")] = "saturated"
    observer_discretisation: Annotated[Literal["euler", "exact-hold", "tustin"], _spelling("observer_discretisation")] = "euler"
    """How the DSP discretises the observer (8) (docs/simulation.md); the default is the option whose
    sampled loop is measured closest to the continuous-time loop (``sim.fidelity``)."""
    current_bound_in_qp: StrictBool = False
    delay_samples: Annotated[float, BeforeValidator(_number), Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    """Computation delay as a fraction of the sample period, 0 <= tau <= 1 (exact ZOH with delay)."""
    current_loop: Annotated[Literal["ideal", "first-order"], _spelling("current_loop")] = "ideal"
    """'ideal': i_q = sat(i_q*); 'first-order': i_q' = (sat(i_q*) - i_q) / current_loop_tau."""
    current_loop_tau: Pos = 1e-4
    velocity: Annotated[Literal["exact", "backward-difference", "encoder"], _spelling("velocity")] = "exact"
    """'backward_difference' is accepted for 'backward-difference' (ppmc_verify.names)."""
    encoder_lines: Annotated[int, BeforeValidator(_strict_int), Field(gt=0, le=10**7)] = 2500
    infeasible_fallback: Annotated[Literal["midpoint", "baseline", "c1", "c2"], _spelling("infeasible_fallback")] = "midpoint"


class GainSet(_Section):
    """A complete, validated gain set (frozen)."""

    name: Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")]
    plant: Annotated[Union[PmsmPlant, GenericPlant], Field(discriminator="model")]
    controller: Controller
    performance: Performance
    disturbance: Disturbance
    reference: Reference
    initial: Initial = Initial()
    ppc: Ppc = Ppc()
    implementation: Implementation = Implementation()

    def normalised(self) -> dict[str, Any]:
        """The gain set as plain data with the TOML's keys, numbers evaluated.

        Words are stored in the certificate format's spelling (:data:`ppmc_verify.names.CERTIFICATE_SPELLING`:
        ``backward_difference``): this is what is hashed and embedded in certificates and bundles, which the
        trusted checker reads, so the hash does not depend on how the user spelled an option.
        """
        from ppmc_verify.names import CERTIFICATE_SPELLING

        data = self.model_dump(mode="json", by_alias=True)
        imp = data.get("implementation")
        if isinstance(imp, dict):
            for key, table in CERTIFICATE_SPELLING.items():
                if imp.get(key) in table:
                    imp[key] = table[imp[key]]
        return data

    def sha256(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`normalised` (sorted keys)."""
        return gainset_sha256(self.normalised())

    def with_updates(self, changes: "dict[str, Any] | None" = None, /, **kw: Any) -> "GainSet":
        """A new gain set with dotted-key changes, validated like a loaded file.

        ``gs.with_updates({"controller.k1": 900})`` or ``gs.with_updates(name="tuned")``
        (a dotted key needs the dict form or ``**{...}``).  An unknown key or a value that
        breaks a rule raises :class:`~ppmc_verify.errors.GainSetError` naming key, value, rule.
        """
        data = self.normalised()
        for dotted, value in {**(changes or {}), **kw}.items():
            node = data
            *path, last = str(dotted).split(".")
            for i, key in enumerate(path):
                if not isinstance(node.get(key), dict):
                    where = ".".join(path[: i + 1])
                    raise GainSetError(f"with_updates: unknown table '{where}' in key '{dotted}' (docs/gainset-format.md)")
                node = node[key]
            node[last] = value
        return gainset_from_dict(data, source="with_updates")


def gainset_sha256(normalised: dict[str, Any]) -> str:
    """SHA-256 of canonical JSON (sorted keys, no spaces, floats by repr)."""
    text = json.dumps(normalised, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _model_in(annotation: Any) -> Any:
    """The pydantic model inside an annotation (``M``, ``M | None``, ``list[M]``), or None."""
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        m = _model_in(arg)
        if m is not None:
            return m
    return None


def _allowed_keys(model: Any, loc: tuple[Any, ...]) -> list[str]:
    """The keys a table at ``loc`` (a pydantic error location, tags and list indices included) accepts."""
    plant = GainSet.model_fields["plant"]
    node: Any = model
    for part in loc:
        if isinstance(part, int):
            continue  # an index into an array of tables
        if node is plant:
            if part in ("pmsm", "generic"):
                node = PmsmPlant if part == "pmsm" else GenericPlant
                continue
            return sorted(set(PmsmPlant.model_fields) | set(GenericPlant.model_fields))
        if not (isinstance(node, type) and issubclass(node, BaseModel)):
            return []
        field = node.model_fields.get(part) or next((f for f in node.model_fields.values() if f.alias == part), None)
        if field is None:
            return []
        node = plant if field is plant else _model_in(field.annotation)
    if node is plant:
        return sorted(set(PmsmPlant.model_fields) | set(GenericPlant.model_fields))
    if isinstance(node, type) and issubclass(node, BaseModel):
        return [f.alias or k for k, f in node.model_fields.items()]
    return []


_CONFUSABLE = {frozenset("l1"), frozenset("I1"), frozenset("O0"), frozenset("o0"), frozenset("-_")}


def _distance(a: str, b: str) -> float:
    """Edit distance with transpositions; a look-alike substitution (l/1, O/0, -/_) or a case change costs 0.3."""
    d = [[float(i + j) if i * j == 0 else 0.0 for j in range(len(b) + 1)] for i in range(len(a) + 1)]
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            ca, cb = a[i - 1], b[j - 1]
            if ca == cb:
                sub = 0.0
            elif frozenset((ca, cb)) in _CONFUSABLE or ca.lower() == cb.lower():
                sub = 0.3
            else:
                sub = 1.0
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + sub)
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)  # "mdoes" -> "modes"
    return d[-1][-1]


def did_you_mean(key: str, allowed: list[str] | tuple[str, ...]) -> str:
    """`` did you mean 'k1'?`` for the nearest allowed key (within about a third of its length), or ``""``."""
    if not allowed or len(key) > 200:
        return ""
    best = min(allowed, key=lambda a: (_distance(key, a), a))
    return f" did you mean '{best}'?" if _distance(key, best) <= max(1.0, len(best) / 3) else ""


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:60] + f"...({len(text)} chars)"


def format_validation_error(exc: ValidationError, source: str, model: Any = None, *, fields: dict[str, Any] | None = None) -> str:
    model = model or GainSet
    errors = exc.errors(include_url=False)
    # An unknown key first: a typo ("kl" for k1) also makes the right key "missing", and the
    # typo is what the user must see.
    errors.sort(key=lambda e: 0 if e["type"] == "extra_forbidden" else 1)
    err = errors[0]
    loc_t = tuple(err["loc"])
    loc = ".".join(str(p) for p in loc_t if not (isinstance(p, str) and p in ("pmsm", "generic")))
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    kind = err["type"]
    out = fields if fields is not None else {}
    if kind in ("union_tag_invalid", "union_tag_not_found"):  # the plant's `model` discriminator
        tag_key = f"{loc}.model" if loc else "model"
        given = err.get("input") if isinstance(err.get("input"), dict) else {}
        if kind == "union_tag_not_found":
            known = set(PmsmPlant.model_fields) | set(GenericPlant.model_fields)
            typos = [str(k) for k in given if k not in known and did_you_mean(str(k), ["model"])]
            if typos:  # `mdoel = "pmsm"`: the typo is what the user must see
                bad = f"{loc}.{typos[0]}" if loc else typos[0]
                out.update(key=bad, value=_short(given[typos[0]]), rule="unknown key; did you mean 'model'?")
                return f"{source}: unknown key '{bad}' (value {_short(given[typos[0]])}); did you mean 'model'?"
            out.update(key=tag_key, value=None, rule="missing key")
            return f"{source}: missing key '{tag_key}': must be 'pmsm' or 'generic'"
        tag = given.get("model") if given else None
        out.update(key=tag_key, value=_short(tag), rule="must be 'pmsm' or 'generic'")
        return f"{source}: {tag_key} = {_short(tag)}: must be 'pmsm' or 'generic'"
    out["key"] = loc
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, loc_t[:-1])
        hint = did_you_mean(str(loc_t[-1]), allowed)
        out.update(value=_short(err["input"]), rule="unknown key" + (";" + hint if hint else ""))
        doc = " (docs/gainset-format.md)" if model is GainSet else ""
        return (f"{source}: unknown key '{loc}' (value {_short(err['input'])});{hint or ''} allowed: "
                f"{', '.join(allowed) if allowed else '(none)'}{doc}")
    if kind == "missing":
        # the nearest unknown key given in the same table (a typo of this one)
        parent = loc_t[:-1]
        extras = [str(e["loc"][-1]) for e in errors if e["type"] == "extra_forbidden" and tuple(e["loc"][:-1]) == parent]
        hint = did_you_mean(str(loc_t[-1]), extras)
        hint = hint.replace(" did you mean", " given as") if hint else ""
        out.update(value=None, rule="missing key" + (";" + hint if hint else ""))
        return f"{source}: missing key '{loc}': {msg.lower()}{(';' + hint) if hint else ''}"
    value = err.get("input")
    if isinstance(value, dict):
        out.update(value=None, rule=msg)
        return f"{source}: {loc}: {msg}"
    out.update(value=_short(value), rule=msg)
    return f"{source}: {loc} = {_short(value)}: {msg}"


def _validated(cls: Any, data: dict[str, Any], *, source: str) -> Any:
    """``cls.model_validate(data)`` with the gain-set format's one-line GainSetError."""
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        fields: dict[str, Any] = {}
        err = GainSetError(format_validation_error(exc, source, model=cls, fields=fields))
        err.key, err.value, err.rule = fields.get("key"), fields.get("value"), fields.get("rule")
        raise err from None


def gainset_from_dict(data: dict[str, Any], *, source: str = "gain set") -> GainSet:
    """Validate plain data (as parsed from TOML) into a :class:`GainSet`."""
    if not isinstance(data, dict):
        raise GainSetError(f"{source}: top level must be a table")
    try:
        return GainSet.model_validate(data)
    except ValidationError as exc:
        fields: dict[str, Any] = {}
        err = GainSetError(format_validation_error(exc, source, fields=fields))
        err.key, err.value, err.rule = fields.get("key"), fields.get("value"), fields.get("rule")  # for --json
        raise err from None


def loads_gainset(text: str, *, source: str = "gain set") -> GainSet:
    """Parse TOML text into a validated :class:`GainSet`."""
    return gainset_from_dict(parse_toml(text, source=source, error=GainSetError), source=source)


def load_gainset(path: str | Path | None = None) -> GainSet:
    """Load a gain set from ``path``; ``None`` gives the embedded default."""
    if path is None:
        return default_gainset()
    text = read_text_file(path, what="gain set", error=GainSetError)
    return loads_gainset(text, source=str(path))


def default_gainset_text() -> str:
    """The TOML text of the embedded default (the paper's PMSM experiment)."""
    return resources.files("ppmc_verify").joinpath("data/paper-pmsm.toml").read_text(encoding="utf-8")


def default_gainset() -> GainSet:
    """The paper's PMSM experiment of Section IV with Case I's performance functions."""
    return loads_gainset(default_gainset_text(), source="embedded default")


__all__ = [
    "GainSet",
    "PmsmPlant",
    "GenericPlant",
    "Controller",
    "PerformanceFunction",
    "Performance",
    "Disturbance",
    "Reference",
    "Initial",
    "Ppc",
    "Implementation",
    "load_gainset",
    "loads_gainset",
    "gainset_from_dict",
    "default_gainset",
    "default_gainset_text",
    "gainset_sha256",
]

