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
  for the restriction of Omega_0 to R^2 x {0} (design.md note 4);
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


class PwaFormatError(InputError):
    """A PWA description that is malformed (the CLI exits with 2)."""


def _matrix(value: Any, where: str, *, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    try:
        arr = np.array([[_entry(x, where) for x in row] for row in value], dtype=float)
    except (TypeError, ValueError) as exc:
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
    if isinstance(x, bool):
        raise ValueError("booleans are not numbers")
    if isinstance(x, str):
        return float(Fraction(x))  # exact rational strings "p/q"; Fraction never evaluates code
    return float(x)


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
    allowed = {"format", "version", "name", "n", "description", "modes", "boundaries", "constant_coordinate"}
    extra = set(data) - allowed
    if extra:
        raise PwaFormatError(f"{source}: unknown key {sorted(extra)[0]!r}")
    n = data.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise PwaFormatError(f"{source}: n = {n!r}: must be a positive integer")
    modes_raw = data.get("modes")
    if not isinstance(modes_raw, list) or not modes_raw:
        raise PwaFormatError(f"{source}: modes must be a non-empty list")
    modes = []
    for k, m in enumerate(modes_raw):
        where = f"{source}: modes[{k}]"
        if not isinstance(m, dict):
            raise PwaFormatError(f"{where}: must be an object")
        extra = set(m) - {"name", "A", "F", "E", "S", "contains_origin"}
        if extra:
            raise PwaFormatError(f"{where}: unknown key {sorted(extra)[0]!r}")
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
    for k, b in enumerate(data.get("boundaries") or []):
        where = f"{source}: boundaries[{k}]"
        if not isinstance(b, dict) or "modes" not in b or "h" not in b:
            raise PwaFormatError(f"{where}: must be an object with 'modes' and 'h'")
        pair = b["modes"]
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(i, int) for i in pair)):
            raise PwaFormatError(f"{where}.modes = {pair!r}: must be two mode indices")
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


def load_pwa(path: str | Path) -> PWASystem:
    """Load a PWA description from a JSON file (see the module docstring)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PwaFormatError(f"PWA file '{p}' does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PwaFormatError(f"PWA file '{p}' cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise PwaFormatError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return pwa_from_dict(data, source=str(p))
