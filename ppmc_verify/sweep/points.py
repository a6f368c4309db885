"""Sweep points: deterministic axis values per point id and the gain set of a point.

Point ``id`` depends on the spec alone (see :mod:`ppmc_verify.sweep.run`, Determinism).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.sweep.spec import SweepSpec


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
    from pydantic import BaseModel, ValidationError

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
        fields = _per_field(section, sub)
        if fields is _INVALID:
            return None
        if fields is not None:
            # every changed field validated on its own (cached) -- the table's rules are per field, so
            # pydantic's plain copy (BaseModel.model_copy, which the gain-set tables override with a
            # full re-validation) gives the same table as validating it whole
            update[table] = BaseModel.model_copy(section, update=fields)
            continue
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
    if all(_independent_fields(type(getattr(base, t))) for t in update):
        # each new table is validated (per field above or whole below) and no rule spans tables
        return BaseModel.model_copy(base, update=update)
    return base.model_copy(update=update)


_INVALID = object()
_FIELD_CACHE: dict[tuple[type, str, type, Any], Any] = {}
_ADAPTERS: dict[tuple[type, str], Any] = {}


def _independent_fields(cls: type) -> bool:
    """A table whose rules are per field only: no model validator, no field validator, flat float/int fields."""
    dec = getattr(cls, "__pydantic_decorators__", None)
    if dec is None or dec.model_validators or dec.field_validators or dec.root_validators or dec.validators:
        return False
    return all(f.annotation in (float, int) for f in cls.model_fields.values())


def _per_field(section: Any, sub: Mapping[str, Any]) -> dict[str, Any] | None | object:
    """The changed fields of ``section`` validated one by one, or None when that is not equivalent.

    Equivalent to validating the whole table when the table's rules are per field
    (:func:`_independent_fields`): then each value is checked by its field's own
    annotated type (constraints, before/after validators, the table's number config),
    once per distinct value -- a grid axis repeats its values over the other axes, so a
    conditions sweep validates ~100 values instead of one table per point.  Returns
    ``_INVALID`` when a value breaks its rule (the caller re-validates to word the error).
    """
    from typing import Annotated

    from pydantic import ConfigDict, TypeAdapter, ValidationError

    cls = type(section)
    if not _independent_fields(cls) or any("." in k or k not in cls.model_fields for k in sub):
        return None
    out: dict[str, Any] = {}
    for name, value in sub.items():
        # repr for floats: -0.0 == 0.0 with the same hash, but they hash differently in the gain set's sha256
        key = (cls, name, type(value), repr(value) if isinstance(value, float) else value)
        hit = _FIELD_CACHE.get(key)
        if hit is None:
            ta = _ADAPTERS.get((cls, name))
            if ta is None:
                fi = cls.model_fields[name]
                conf = {k: cls.model_config[k] for k in ("allow_inf_nan", "strict") if k in cls.model_config}
                ta = _ADAPTERS[(cls, name)] = TypeAdapter(Annotated[fi.annotation, fi], config=ConfigDict(**conf))
            try:
                hit = (ta.validate_python(value),)
            except ValidationError:
                hit = (_INVALID,)
            if len(_FIELD_CACHE) < 100_000:
                _FIELD_CACHE[key] = hit
        if hit[0] is _INVALID:
            return _INVALID
        out[name] = hit[0]
    return out


def scenario_values(spec: SweepSpec, point: Point) -> dict[str, float]:
    """The scenario-axis values of a point, without the ``scenario.`` prefix."""
    return {k.split(".", 1)[1]: v for k, v in zip(spec.keys, point.values) if k.startswith("scenario.")}
