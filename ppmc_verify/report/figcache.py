"""Rendered figures and equations in the results cache, content-addressed (``report --no-cache``: off).

The key of a drawing is the SHA-256 of everything it reads (:func:`_digest` of its arguments: arrays by dtype,
shape and bytes), the matplotlib version and, through :mod:`ppmc_verify.pipeline.cache`, the tool version: a hit
is the same drawing.  Figures are presentation; no verdict reads them.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import re
from collections.abc import Callable
from typing import Any

import matplotlib
import numpy as np

counter = itertools.count()
"""The prefix numbers of SVG ids in this process (every inlined SVG document gets its own)."""
_ID_RE = re.compile(r'\bid="([^"]+)"')


def _fresh_ids(svg: str) -> str:
    """A cached SVG's ids prefixed once more, so that it is unique in this document too."""
    return _uniquify(svg, f"c{next(_counter)}-")


def uniquify(svg: str, prefix: str) -> str:
    """Prefix every id of an SVG document and every reference to it."""
    ids = set(_ID_RE.findall(svg))
    if not ids:
        return svg
    # One pass over '#id' references (url(#id) and xlink:href="#id") and id="..." definitions.
    pattern = re.compile(r'(id="|#)(' + "|".join(re.escape(i) for i in sorted(ids, key=len, reverse=True)) + r')(?=["\)])')
    return pattern.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}", svg)


_DISK = {"on": True}


def disk_cache(enabled: bool) -> None:
    """Take rendered figures and equations from the results cache, and store new ones (``report --no-cache``: off).

    Content-addressed: the key is the SHA-256 of everything the drawing reads (:func:`_digest` of its arguments),
    the matplotlib version and the tool version, so a hit is the same drawing; figures are presentation, no
    verdict reads them."""
    _DISK["on"] = bool(enabled)


def _digest(obj: object, h: Any) -> None:
    """Feed ``obj`` into ``h`` unambiguously (arrays by dtype, shape and bytes); TypeError for an unknown type."""
    import dataclasses
    import enum

    if isinstance(obj, np.ndarray):
        h.update(f"nd{obj.dtype.str}{obj.shape}".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, enum.Enum) or obj is None or isinstance(obj, (bool, int, float, str, complex, np.generic)):
        h.update(f"{type(obj).__name__}:{obj!r};".encode())
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dc{type(obj).__module__}.{type(obj).__qualname__}(".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode() + b"=")
            _digest(getattr(obj, f.name), h)
        h.update(b")")
    elif isinstance(obj, (list, tuple)):
        h.update(f"{type(obj).__name__}{len(obj)}[".encode())
        for x in obj:
            _digest(x, h)
        h.update(b"]")
    elif isinstance(obj, dict):
        h.update(f"dict{len(obj)}{{".encode())
        for k, v in obj.items():
            _digest(k, h)
            _digest(v, h)
        h.update(b"}")
    else:
        raise TypeError(f"{type(obj).__name__} is not digested")


def on_disk(kind: str, n: int, fresh_ids: Callable[[str], str]):  # type: ignore[no-untyped-def]
    """Decorator: the results of a drawing function (``n`` strings, or one when ``n`` is 0; the first an SVG) cached
    on disk by the digest of its arguments; a hit's SVG gets ``fresh_ids`` (unique in this document)."""
    def wrap(fn):  # type: ignore[no-untyped-def]
        @functools.wraps(fn)
        def inner(*args, **kw):  # type: ignore[no-untyped-def]
            import hashlib

            from ppmc_verify.pipeline.cache import ResultsCache

            if not _DISK["on"]:
                return fn(*args, **kw)
            h = hashlib.sha256(kind.encode())
            try:
                _digest((args, sorted(kw.items())), h)
            except TypeError:
                return fn(*args, **kw)
            cache, opts = ResultsCache(), {"kind": kind, "matplotlib": matplotlib.__version__}
            got = cache.load(h.hexdigest(), "figure", opts)
            want = max(n, 1)
            if isinstance(got, list) and len(got) == want and all(isinstance(x, str) for x in got):
                if n == 0:
                    return got[0]
                return (fresh_ids(got[0]), *got[1:])
            out = fn(*args, **kw)
            cache.store(h.hexdigest(), "figure", opts, [out] if n == 0 else list(out))
            return out
        return inner
    return wrap


def fresh_ids(svg: str) -> str:
    """A cached SVG's ids prefixed once more, so that it is unique in this document too."""
    return uniquify(svg, f"c{next(counter)}-")


__all__ = ["counter", "disk_cache", "fresh_ids", "on_disk", "uniquify"]
