"""A JSON codec for the tool's frozen result dataclasses: JSON only, never pickle (the results cache's format).

:func:`encode` turns a result -- frozen dataclasses of this package, enums, tuples, dicts with any keys,
numpy arrays and scalars, fractions, non-finite floats -- into plain JSON values; :func:`decode` rebuilds
it.  A numpy array of :data:`PACK_AT` or more elements is written as the base64 text of its little-endian bytes
(``{"$nd": dtype, "shape": [...], "b64": ...}``: exact, non-finite values included; for the simulation stage's nine
runs of 16 traces, 29 MB of text instead of 47 MB and 0.1 s to decode instead of 1.9 s, benchmarks/README.md); a shorter
one as a list (``"data"``), readable.  A dataclass is written as ``{"$dc": "module:QualName", "f": {field: value}}`` with *every* field
(so a field added to a result type round-trips without a codec change), and rebuilt only when

* the module is one of this package's (``ppmc_verify.``) and the name is a dataclass or enum defined there
  -- nothing else is ever imported or constructed, so a hostile entry can at most build a wrong result of
  one of the tool's own types (which the caller re-checks where a verdict rests on it);
* every field without a default is present (fields the type no longer has are ignored, fields it gained
  take their defaults).

Anything else (an object of another type, a malformed tag) raises :class:`CodecError`.
:class:`JsonResult` gives a dataclass ``to_json()`` and ``from_json(text)``.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import base64
import enum
import importlib
import json
import math
import types
import typing
from fractions import Fraction
from typing import Any, TypeVar

__all__ = ["CodecError", "JsonResult", "PACK_AT", "decode", "encode", "dumps", "loads"]

_PACKAGE = "ppmc_verify."
MAX_DEPTH = 200
PACK_AT = 64
"""Arrays of this many elements or more are written as base64 bytes, shorter ones as a JSON list."""


class CodecError(ValueError):
    """A value that this codec does not write, or a JSON value that is not one it wrote."""


def _float(x: float) -> Any:
    return x if math.isfinite(x) else {"$f": repr(x)}


def encode(obj: Any, _depth: int = 0) -> Any:
    """``obj`` as a JSON value (module docstring); :class:`CodecError` for a type this codec does not write."""
    if _depth > MAX_DEPTH:
        raise CodecError("nested too deeply")
    d = _depth + 1
    if isinstance(obj, enum.Enum):  # before str: a str-valued enum (Status) is a str too
        return {"$e": _name(type(obj)), "v": encode(obj.value, d)}
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int) and type(obj) is int:
        return obj
    if type(obj) is float:
        return _float(obj)
    if isinstance(obj, Fraction):
        return {"$q": str(obj)}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"$dc": _name(type(obj)), "f": {f.name: encode(getattr(obj, f.name), d) for f in dataclasses.fields(obj)}}
    if isinstance(obj, list):
        return [encode(x, d) for x in obj]
    if isinstance(obj, tuple):
        return {"$t": [encode(x, d) for x in obj]}
    if isinstance(obj, (set, frozenset)):
        items = sorted((encode(x, d) for x in obj), key=lambda v: json.dumps(v, sort_keys=True))
        return {"$fs" if isinstance(obj, frozenset) else "$set": items}
    if isinstance(obj, dict):
        if all(isinstance(k, str) and not k.startswith("$") for k in obj):
            return {k: encode(v, d) for k, v in obj.items()}
        return {"$d": [[encode(k, d), encode(v, d)] for k, v in obj.items()]}
    if isinstance(obj, complex):
        return {"$c": [_float(obj.real), _float(obj.imag)]}
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        np = None
    if np is not None:
        if isinstance(obj, np.ndarray):
            if obj.dtype.kind not in "biuf":
                raise CodecError(f"numpy array of dtype {obj.dtype} is not written")
            if obj.size >= PACK_AT:
                le = np.ascontiguousarray(obj, dtype=obj.dtype.newbyteorder("<"))
                return {"$nd": le.dtype.str, "shape": list(obj.shape), "b64": base64.b64encode(le.tobytes()).decode()}
            flat = [encode(x.item(), d) for x in obj.ravel()] if obj.dtype.kind == "f" else obj.ravel().tolist()
            return {"$nd": obj.dtype.str, "shape": list(obj.shape), "data": flat}
        if isinstance(obj, np.generic) and obj.dtype.kind in "biuf":
            return {"$np": obj.dtype.str, "v": encode(obj.item(), d)}
    if isinstance(obj, float):  # a float subclass other than numpy's
        return _float(float(obj))
    if isinstance(obj, int):
        return int(obj)
    raise CodecError(f"{type(obj).__module__}.{type(obj).__qualname__} is not written")


def _name(cls: type) -> str:
    if not cls.__module__.startswith(_PACKAGE):
        raise CodecError(f"{cls.__module__}.{cls.__qualname__}: only this package's types are written")
    return f"{cls.__module__}:{cls.__qualname__}"


def _type(name: Any) -> type:
    if not isinstance(name, str) or name.count(":") != 1:
        raise CodecError(f"type name {name!r}")
    mod, qual = name.split(":")
    if not mod.startswith(_PACKAGE) or not all(p.isidentifier() for p in mod.split(".") + qual.split(".")):
        raise CodecError(f"type {name!r} is not this package's")
    try:
        obj: Any = importlib.import_module(mod)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        raise CodecError(f"type {name!r} does not exist") from None
    if not isinstance(obj, type) or obj.__module__ != mod or not (dataclasses.is_dataclass(obj)
                                                                   or issubclass(obj, enum.Enum)):
        raise CodecError(f"{name!r} is not a dataclass or enum of this package")
    return obj


def _fits(v: Any, hint: Any) -> bool:
    """``v`` is of the annotated type, as far as a plain annotation says (Any, unresolved or generic: yes)."""
    origin = typing.get_origin(hint)
    if hint is Any or isinstance(hint, (str, typing.TypeVar)):
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_fits(v, a) for a in typing.get_args(hint))
    if hint is type(None) or hint is None:
        return v is None
    if hint is float:
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if hint is int:
        return isinstance(v, int) and not isinstance(v, bool)
    if origin is not None:
        base = {collections.abc.Mapping: dict, collections.abc.Sequence: (list, tuple)}.get(origin, origin)
        return not isinstance(base, type | tuple) or isinstance(v, base)
    if isinstance(hint, type):
        return isinstance(v, hint)
    return True


def _check_fields(cls: type, values: dict[str, Any]) -> None:
    """Refuse a field whose value is not of its annotated type (a payload edited into another shape)."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # an annotation that names a type only imported for type checking: not checked
        return
    for k, v in values.items():
        if k in hints and not _fits(v, hints[k]):
            raise CodecError(f"{cls.__name__}.{k}: {type(v).__name__} is not {hints[k]}")


def _num(v: Any) -> Any:
    if isinstance(v, dict) and set(v) == {"$f"} and v["$f"] in ("nan", "inf", "-inf"):
        return float(v["$f"])
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CodecError(f"{v!r} is not a number")
    return v


def decode(value: Any, _depth: int = 0) -> Any:
    """The object :func:`encode` wrote as ``value``; :class:`CodecError` for anything it did not write."""
    if _depth > MAX_DEPTH:
        raise CodecError("nested too deeply")
    d = _depth + 1
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise CodecError("a bare non-finite float")
        return value
    if isinstance(value, list):
        return [decode(x, d) for x in value]
    if not isinstance(value, dict):
        raise CodecError(f"{type(value).__name__} is not a JSON value")
    tags = [k for k in value if k.startswith("$")]
    if not tags:
        return {k: decode(v, d) for k, v in value.items()}
    tag = tags[0]
    body = value[tag]
    try:
        if tag == "$dc" and set(value) == {"$dc", "f"} and isinstance(value["f"], dict):
            cls = _type(body)
            if not dataclasses.is_dataclass(cls):
                raise CodecError(f"{body!r} is not a dataclass")
            got = value["f"]
            kw, late = {}, {}
            for f in dataclasses.fields(cls):
                if f.name in got:
                    (kw if f.init else late)[f.name] = decode(got[f.name], d)
                elif f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    raise CodecError(f"{body}: field {f.name!r} missing")
            _check_fields(cls, {**kw, **late})
            obj = cls(**kw)
            for k, v in late.items():
                object.__setattr__(obj, k, v)
            return obj
        if tag == "$e" and set(value) == {"$e", "v"}:
            cls = _type(body)
            if not issubclass(cls, enum.Enum):
                raise CodecError(f"{body!r} is not an enum")
            return cls(decode(value["v"], d))
        if len(value) == 1 and tag == "$f":
            return _num(value)
        if len(value) == 1 and tag == "$q" and isinstance(body, str):
            return Fraction(body)
        if len(value) == 1 and tag == "$t" and isinstance(body, list):
            return tuple(decode(x, d) for x in body)
        if len(value) == 1 and tag in ("$fs", "$set") and isinstance(body, list):
            items = [decode(x, d) for x in body]
            return frozenset(items) if tag == "$fs" else set(items)
        if len(value) == 1 and tag == "$d" and isinstance(body, list):
            out = {}
            for pair in body:
                if not (isinstance(pair, list) and len(pair) == 2):
                    raise CodecError("$d entry")
                out[decode(pair[0], d)] = decode(pair[1], d)
            return out
        if len(value) == 1 and tag == "$c" and isinstance(body, list) and len(body) == 2:
            return complex(_num(body[0]), _num(body[1]))
        if tag in ("$nd", "$np"):
            import numpy as np

            dt = np.dtype(body)
            if dt.kind not in "biuf":
                raise CodecError(f"dtype {body!r}")
            if tag == "$np" and set(value) == {"$np", "v"}:
                return dt.type(_num(value["v"]))
            shape_ok = isinstance(value.get("shape"), list) and all(type(s) is int and s >= 0 for s in value["shape"])
            if set(value) == {"$nd", "shape", "b64"} and isinstance(value["b64"], str) and shape_ok:
                if body[:1] not in ("<", "|"):  # what encode writes: little-endian, or no byte order
                    raise CodecError(f"dtype {body!r} is not little-endian")
                raw = base64.b64decode(value["b64"].encode("ascii"), validate=True)
                if len(raw) != math.prod(value["shape"]) * dt.itemsize:
                    raise CodecError("array shape and data disagree")
                if dt.kind == "b" and raw.translate(None, b"\x00\x01"):  # a boolean is the byte 0 or 1
                    raise CodecError("a boolean array with other values")
                return np.frombuffer(raw, dtype=dt).reshape(value["shape"]).copy()
            if set(value) == {"$nd", "shape", "data"} and isinstance(value["data"], list) and shape_ok:
                data = [x if dt.kind == "b" and isinstance(x, bool) else _num(x) for x in value["data"]]
                if dt.kind == "b" and not all(isinstance(x, bool) for x in data):
                    raise CodecError("a boolean array with other values")
                if math.prod(value["shape"]) != len(data):
                    raise CodecError("array shape and data disagree")
                return np.array(data, dtype=dt).reshape(value["shape"])
    except CodecError:
        raise
    except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:  # a constructor refused the fields
        raise CodecError(f"{tag} {str(body)[:60]!r}: {type(exc).__name__}: {exc}") from None
    raise CodecError(f"malformed {tag} value")


def dumps(obj: Any) -> str:
    """``obj`` as JSON text (:func:`encode`; no NaN literals)."""
    return json.dumps(encode(obj), allow_nan=False, separators=(",", ":"))


def loads(text: str) -> Any:
    """The object of :func:`dumps` text; :class:`CodecError` for text it did not write."""
    try:
        value = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise CodecError(f"not JSON: {exc}") from None
    return decode(value)


T = TypeVar("T", bound="JsonResult")


class JsonResult:
    """Mixin of a frozen result dataclass: ``to_json()`` / ``from_json(text)`` through this codec (round trip)."""

    def to_json(self) -> str:
        """This result as JSON text (every field, nested results included)."""
        return dumps(self)

    @classmethod
    def from_json(cls: type[T], text: str) -> T:
        """The result of :meth:`to_json` text; :class:`CodecError` when the text is not one of this type."""
        obj = loads(text)
        if not isinstance(obj, cls):
            raise CodecError(f"the JSON is a {type(obj).__name__}, not a {cls.__name__}")
        return obj
