"""A generic description of piecewise-affine (PWA) systems for Lyapunov analysis.

This is the contract between the derivation stage (which writes the PPMC
closed loop (26)-(27) in it) and the LMI layer and checker (which read it).
Any other PWA system -- e.g. the examples of Johansson & Rantzer (1998) -- can
be written in the same form and loaded from JSON.

The form (Johansson & Rantzer 1998, "Computation of piecewise quadratic
Lyapunov functions for hybrid systems", IEEE TAC 43(4)):

* one augmented state ``xbar`` in R^n for all modes; affine terms are carried
  by a coordinate with zero dynamics (the constant "1" of J&R, or the
  ``-sigma_1`` / ``sigma_2`` coordinate of the paper's (27));
* mode ``j``: dynamics ``d/dt xbar = A_j xbar`` while ``E_j xbar >= 0``
  componentwise (``E_j`` empty: the mode holds on the whole space);
* optionally the mode's state is confined to the subspace ``xbar = S_j z``
  (``S_j`` with full column rank and ``A_j S_j`` inside range ``S_j``) -- used
  for the restriction of Omega_0 to R^2 x {0} (interpretation 4);
* the Lyapunov function is ``V = xbar^T F_j^T T F_j xbar`` in mode ``j`` with
  one symmetric ``T`` shared by all modes (the P_j = F_j^T T F_j of (29));
* ``boundaries`` list the switching surfaces ``{xbar : h^T xbar = 0}``
  between mode pairs, on which ``F_i xbar = F_j xbar`` must hold (continuity
  of V).

JSON layout (``format = "ppmc-verify/pwa"``, ``version = 1``)::

    {"format": "ppmc-verify/pwa", "version": 1, "name": "...", "n": 3,
     "description": "...",
     "modes": [{"name": "Omega0", "A": [[...]], "F": [[...]],
                "E": [[...]] | [], "S": [[...]] | null,
                "contains_origin": true}, ...],
     "boundaries": [{"modes": [0, 1], "h": [...]}]}

Matrix entries are numbers or exact rational strings ``"p/q"``.

Limits (docs/limits.md): the file at most 16 MiB and 32 levels deep; ``n`` <= :data:`MAX_DIM`,
at most :data:`MAX_MODES` modes and :data:`MAX_BOUNDARIES` boundaries, each matrix at most
:data:`MAX_DIM` rows, each entry of magnitude at most :data:`MAX_ENTRY`, written in at most :data:`MAX_ENTRY_CHARS` characters.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError

PWA_FORMAT = "ppmc-verify/pwa"
PWA_VERSION = 1

#: Largest state dimension n (and number of rows of any matrix).
MAX_DIM = 64
#: Most modes and boundaries of one system.
MAX_MODES = 256
MAX_BOUNDARIES = 4096
#: Longest text of one matrix entry (a rational string "p/q").
MAX_ENTRY_CHARS = 64
#: Largest magnitude of an entry: products in the LMI layer stay far from float overflow.
MAX_ENTRY = 1e30


class PwaFormatError(InputError):
    """A PWA description that is malformed (the CLI exits with 2)."""


def _matrix(value: Any, where: str, *, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise PwaFormatError(f"{where}: must be a matrix (a list of rows, each a list of numbers)")
    if len(value) > MAX_DIM or any(len(row) > MAX_DIM for row in value):
        raise PwaFormatError(f"{where}: more than {MAX_DIM} rows or columns (the limit; docs/limits.md)")
    try:
        arr = np.array([[_entry(x, f"{where}[{i}][{j}]") for j, x in enumerate(row)] for i, row in enumerate(value)],
                       dtype=float)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, PwaFormatError):
            raise
        raise PwaFormatError(f"{where}: must be a matrix (list of rows of numbers): {exc}") from None
    if arr.ndim != 2 and arr.size == 0:
        arr = arr.reshape(0, cols or 0)
    if arr.ndim != 2:
        raise PwaFormatError(f"{where}: must be a matrix (list of equal-length rows)")
    if rows is not None and arr.shape[0] != rows:
        raise PwaFormatError(f"{where}: has {arr.shape[0]} rows, expected {rows}")
    if cols is not None and arr.shape[1] != cols:
        raise PwaFormatError(f"{where}: has {arr.shape[1]} columns, expected {cols}")
    if not np.all(np.isfinite(arr)):
        raise PwaFormatError(f"{where}: entries must be finite")
    return arr


def _entry(x: Any, where: str) -> float:
    """A finite entry: a number or an exact rational string "p/q" (``Fraction`` parses, never evaluates)."""
    if isinstance(x, bool) or not isinstance(x, (int, float, str)):
        raise PwaFormatError(f"{where} = {str(x)[:40]!r}: must be a number or a rational string 'p/q', not {type(x).__name__}")
    if isinstance(x, str):
        if len(x) > MAX_ENTRY_CHARS:
            raise PwaFormatError(f"{where} = {x[:40]!r}...: longer than {MAX_ENTRY_CHARS} characters")
        try:
            q = Fraction(x)
        except ZeroDivisionError:
            raise PwaFormatError(f"{where} = {x!r}: division by zero") from None
        except ValueError:
            raise PwaFormatError(f"{where} = {x!r}: not a number or a rational string 'p/q'") from None
    elif isinstance(x, int):
        q = Fraction(x)
    else:
        if not np.isfinite(x):
            raise PwaFormatError(f"{where} = {x!r}: must be finite")
        q = Fraction(x)
    if abs(q) > MAX_ENTRY:
        raise PwaFormatError(f"{where} = {str(x)[:40]}: magnitude above {MAX_ENTRY:g} (the limit; docs/limits.md)")
    return float(q)


@dataclass(frozen=True, kw_only=True)
class Mode:
    """One mode: ``xbar' = A xbar`` on ``{E xbar >= 0}`` (within ``range S``), ``V = |F xbar|_T^2``."""

    name: str
    A: np.ndarray
    F: np.ndarray
    E: np.ndarray
    S: np.ndarray | None = None
    contains_origin: bool = True

    def __post_init__(self) -> None:
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise PwaFormatError(f"mode {self.name}: A must be square, got {self.A.shape}")
        if self.F.ndim != 2 or self.F.shape[1] != n:
            raise PwaFormatError(f"mode {self.name}: F must have {n} columns, got {self.F.shape}")
        if self.E.ndim != 2 or (self.E.size and self.E.shape[1] != n):
            raise PwaFormatError(f"mode {self.name}: E must have {n} columns, got {self.E.shape}")
        if self.S is not None:
            if self.S.ndim != 2 or self.S.shape[0] != n or np.linalg.matrix_rank(self.S) != self.S.shape[1]:
                raise PwaFormatError(f"mode {self.name}: S must be an n x k matrix of full column rank")
            # A S must lie in range S, else the restriction is not invariant.
            resid = self.A @ self.S - self.S @ np.linalg.lstsq(self.S, self.A @ self.S, rcond=None)[0]
            if np.linalg.norm(resid) > 1e-9 * (1 + np.linalg.norm(self.A)):
                raise PwaFormatError(f"mode {self.name}: range(S) is not invariant under A")

    @property
    def basis(self) -> np.ndarray:
        """S, or the identity when the mode is not restricted."""
        return np.eye(self.A.shape[0]) if self.S is None else self.S


@dataclass(frozen=True, kw_only=True)
class Boundary:
    """Switching surface ``{xbar : h^T xbar = 0}`` between ``modes[0]`` and ``modes[1]``."""

    modes: tuple[int, int]
    h: np.ndarray


@dataclass(frozen=True, kw_only=True)
class PWASystem:
    """A piecewise-affine system in the augmented form of Johansson & Rantzer (1998)."""

    name: str
    modes: tuple[Mode, ...]
    boundaries: tuple[Boundary, ...] = ()
    description: str = ""
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    constant_coordinate: int | None = None
    """Index of the coordinate that is identically 1 (affine terms, J&R's xbar = [x; 1]); None: linear."""

    def __post_init__(self) -> None:
        if not self.modes:
            raise PwaFormatError("a PWA system needs at least one mode")
        n = self.n
        for m in self.modes:
            if m.A.shape[0] != n:
                raise PwaFormatError(f"mode {m.name}: state dimension {m.A.shape[0]} differs from {n}")
        p = self.modes[0].F.shape[0]
        for m in self.modes:
            if m.F.shape[0] != p:
                raise PwaFormatError(f"mode {m.name}: F has {m.F.shape[0]} rows; every F needs {p} (T is shared)")
        for b in self.boundaries:
            i, j = b.modes
            if not (0 <= i < len(self.modes) and 0 <= j < len(self.modes)) or i == j:
                raise PwaFormatError(f"boundary {b.modes}: mode indices must be two distinct modes")
            if b.h.shape != (n,):
                raise PwaFormatError(f"boundary {b.modes}: h must have {n} entries")
        c = self.constant_coordinate
        if c is not None and (isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < n):
            raise PwaFormatError(f"constant_coordinate = {c!r}: must be a coordinate index 0..{n - 1}")

    @property
    def n(self) -> int:
        return self.modes[0].A.shape[0]

    @property
    def t_size(self) -> int:
        """Size of the shared symmetric matrix T."""
        return self.modes[0].F.shape[0]

    def to_dict(self) -> dict[str, Any]:
        def mat(a: np.ndarray | None) -> Any:
            return None if a is None else a.tolist()

        return {
            "format": PWA_FORMAT,
            "version": PWA_VERSION,
            "name": self.name,
            "n": self.n,
            "description": self.description,
            "modes": [
                {
                    "name": m.name,
                    "A": mat(m.A),
                    "F": mat(m.F),
                    "E": mat(m.E),
                    "S": mat(m.S),
                    "contains_origin": m.contains_origin,
                }
                for m in self.modes
            ],
            "boundaries": [{"modes": list(b.modes), "h": b.h.tolist()} for b in self.boundaries],
        } | ({} if self.constant_coordinate is None else {"constant_coordinate": self.constant_coordinate})

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)


def pwa_from_dict(data: Any, *, source: str = "PWA system") -> PWASystem:
    """Validate and build a :class:`PWASystem` from its JSON form."""
    if not isinstance(data, dict):
        raise PwaFormatError(f"{source}: top level must be a JSON object")
    if data.get("format") != PWA_FORMAT:
        raise PwaFormatError(f"{source}: format = {data.get('format')!r}: must be {PWA_FORMAT!r}")
    if data.get("version") != PWA_VERSION:
        raise PwaFormatError(f"{source}: version = {data.get('version')!r}: must be {PWA_VERSION}")
    allowed = {"format", "version", "name", "n", "description", "modes", "boundaries", "constant_coordinate", "time",
               "sample_time"}
    extra = set(data) - allowed
    if extra:
        k = sorted(extra)[0]
        raise PwaFormatError(f"{source}: unknown key {k!r};{_hint(k, sorted(allowed))} allowed: {', '.join(sorted(allowed))}")
    if data.get("time", "continuous") != "continuous":
        # a discrete-time map (the sampled loop, ``certify --sampled --pwa-out``) is data for other tools: the
        # continuous-time LMIs (29) / J&R Theorem 1 do not apply to it
        raise PwaFormatError(f"{source}: time = {str(data.get('time'))[:20]!r}: this reader takes continuous-time "
                             "systems only (a 'discrete' map is certified by certify --sampled, not by --pwa)")
    n = data.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_DIM:
        raise PwaFormatError(f"{source}: n = {str(n)[:40]}: must be an integer in 1..{MAX_DIM}")
    for key in ("name", "description"):
        if key in data and not (isinstance(data[key], str) and len(data[key]) <= 10_000):
            raise PwaFormatError(f"{source}: {key} = {str(data[key])[:40]!r}: must be a string of at most 10000 characters")
    modes_raw = data.get("modes")
    if not isinstance(modes_raw, list) or not modes_raw:
        raise PwaFormatError(f"{source}: modes must be a non-empty list")
    if len(modes_raw) > MAX_MODES:
        raise PwaFormatError(f"{source}: {len(modes_raw)} modes: more than {MAX_MODES} (the limit; docs/limits.md)")
    bounds_raw = data.get("boundaries") or []
    if not isinstance(bounds_raw, list):
        raise PwaFormatError(f"{source}: boundaries = {str(bounds_raw)[:40]}: must be a list of objects")
    if len(bounds_raw) > MAX_BOUNDARIES:
        raise PwaFormatError(f"{source}: {len(bounds_raw)} boundaries: more than {MAX_BOUNDARIES} (the limit)")
    modes = []
    for k, m in enumerate(modes_raw):
        where = f"{source}: modes[{k}]"
        if not isinstance(m, dict):
            raise PwaFormatError(f"{where}: must be an object")
        extra = set(m) - {"name", "A", "F", "E", "S", "contains_origin"}
        if extra:
            raise PwaFormatError(f"{where}: unknown key {sorted(extra)[0]!r};{_hint(sorted(extra)[0], ('name', 'A', 'F', 'E', 'S', 'contains_origin'))} "
                                 "allowed: name, A, F, E, S, contains_origin")
        if "contains_origin" in m and not isinstance(m["contains_origin"], bool):
            raise PwaFormatError(f"{where}.contains_origin = {str(m['contains_origin'])[:40]!r}: must be true or false")
        if "name" in m and not (isinstance(m["name"], str) and len(m["name"]) <= 200):
            raise PwaFormatError(f"{where}.name: must be a string of at most 200 characters")
        for key in ("A", "F"):
            if key not in m:
                raise PwaFormatError(f"{where}: missing key {key!r}")
        E_raw = m.get("E") or []
        modes.append(
            Mode(
                name=str(m.get("name", f"mode{k}")),
                A=_matrix(m["A"], f"{where}.A", rows=n, cols=n),
                F=_matrix(m["F"], f"{where}.F", cols=n),
                E=_matrix(E_raw, f"{where}.E", cols=n) if E_raw else np.zeros((0, n)),
                S=None if m.get("S") is None else _matrix(m["S"], f"{where}.S", rows=n),
                contains_origin=bool(m.get("contains_origin", True)),
            )
        )
    bounds = []
    for k, b in enumerate(bounds_raw):
        where = f"{source}: boundaries[{k}]"
        if not isinstance(b, dict) or "modes" not in b or "h" not in b:
            raise PwaFormatError(f"{where}: must be an object with 'modes' and 'h'")
        pair = b["modes"]
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(i, int) and not isinstance(i, bool) for i in pair)):
            raise PwaFormatError(f"{where}.modes = {pair!r}: must be two mode indices")
        if not isinstance(b["h"], list):
            raise PwaFormatError(f"{where}.h: must be a list of {n} numbers")
        h = _matrix([b["h"]], f"{where}.h", cols=n)[0]
        bounds.append(Boundary(modes=(pair[0], pair[1]), h=h))
    return PWASystem(
        name=str(data.get("name", "pwa")),
        modes=tuple(modes),
        boundaries=tuple(bounds),
        description=str(data.get("description", "")),
        constant_coordinate=data.get("constant_coordinate"),
        meta={"source": data},  # the exact entries as written ("1/10" stays 1/10 in a certificate)
    )


def _hint(key: str, allowed: Any) -> str:
    from ppmc_verify.theory.gainset import did_you_mean

    return did_you_mean(str(key), list(allowed))


def load_pwa(path: str | Path) -> PWASystem:
    """Load a PWA description from a JSON file (see the module docstring; limits: docs/limits.md)."""
    from ppmc_verify.fileio import parse_json, read_text_file

    p = Path(path)
    text = read_text_file(p, what="PWA", error=PwaFormatError)
    return pwa_from_dict(parse_json(text, source=str(p), error=PwaFormatError), source=str(p))
