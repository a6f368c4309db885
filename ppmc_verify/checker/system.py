"""The systems a certificate is about, built exactly: the PPMC loop re-derived from the gains,
or a PWA system parsed from its JSON (``ppmc-verify/pwa`` version 1) within the limits.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from ppmc_verify.checker.exact import ONE, ZERO, Matrix, eye, rank
from ppmc_verify.checker.parse import MAX_MODES, MAX_N, MAX_ROWS, fmatrix, frac, name, safe
from ppmc_verify.errors import CertificateFormatError

PWA_FORMAT = "ppmc-verify/pwa"
PWA_KEYS = {"format", "version", "name", "n", "description", "modes", "boundaries", "constant_coordinate"}
MODE_KEYS = {"name", "A", "F", "E", "S", "contains_origin"}


@dataclass(frozen=True)
class ExactMode:
    name: str
    A: Matrix
    F: Matrix
    E: Matrix  # [] when the mode holds on the whole space
    S: Matrix | None = None

    @property
    def basis(self) -> Matrix:
        return eye(len(self.A)) if self.S is None else self.S


@dataclass(frozen=True)
class ExactSystem:
    name: str
    modes: tuple[ExactMode, ...]
    boundaries: tuple[tuple[int, int, list[Fraction]], ...] = ()
    jump_coordinate: int | None = None  # PPMC: index of xbar_3, which jumps at a switch
    constant_coordinate: int | None = None  # PWA: the coordinate that is identically 1 (affine terms)

    @property
    def n(self) -> int:
        return len(self.modes[0].A)


# ---------------------------------------------------------------- the PPMC loop (27)
def ppmc_matrices(gainset: dict[str, Any]) -> dict[str, Any]:
    """The matrices of (26)-(27) and Theorem 2, re-derived in Fractions from the gains.

    A, G (26); A_bar, G_bar (27); F0, F1 = F2 with l^T = [l1 l2, l1 + l2]
    (the typo of l^T in the printed F_i fixed); E1 = [l1 l2 - k1, l1 + l2 - k2] = -E2 (25);
    E_bar_i of Theorem 2.
    """
    try:
        c = gainset["controller"]
        k1, k2, l1, l2 = (frac(c[k], f"gainset.controller.{k}") for k in ("k1", "k2", "l1", "l2"))
    except (KeyError, TypeError):
        raise CertificateFormatError("gainset: needs controller.k1, k2, l1, l2") from None
    o, z = ONE, ZERO
    a, b = l1 * l2, l1 + l2
    E1 = [a - k1, b - k2]
    E2 = [-E1[0], -E1[1]]
    return {
        "A": [[z, o], [-k1, -k2]],
        "G": [[z, o], [-a, -b]],
        "A_bar": [[z, o, z], [-k1, -k2, z], [z, z, z]],
        "G_bar": [[z, o, z], [-a, -b, o], [z, z, z]],
        "F0": [[-k1, -k2, z], [o, z, z], [z, o, z]],
        "F1": [[-a, -b, o], [o, z, z], [z, o, z]],
        "F2": [[-a, -b, o], [o, z, z], [z, o, z]],
        "E1": E1,
        "E2": E2,
        "E_bar1": [[-E1[0], -E1[1], o], [z, z, -o]],
        "E_bar2": [[-E2[0], -E2[1], -o], [z, z, o]],
    }


def ppmc_system(gainset: dict[str, Any], variant: str) -> ExactSystem:
    """The PPMC closed loop (27) as a PWA system for ``variant``.

    xbar = [x1, x2, s] with s = -sigma_1 in Omega_1, s = sigma_2 in Omega_2 and
    s = 0 in Omega_0; the boundaries are E_1^T x + sigma_1 = 0 (h = [E_1, -1])
    and E_2^T x + sigma_2 = 0 (h = [E_2, 1]).  "literal": Omega_0 in R^3 as
    printed; otherwise Omega_0 restricted to R^2 x {0}.  "common": one
    quadratic form in x for all modes (F_j = [I_2 0]: the coordinates every mode keeps).
    """
    m = ppmc_matrices(gainset)
    o, z = ONE, ZERO
    S0 = None if variant == "literal" else [[o, z], [z, o], [z, z]]
    if variant == "common":
        F0 = F1 = F2 = [[o, z, z], [z, o, z]]
    else:
        F0, F1, F2 = m["F0"], m["F1"], m["F2"]
    E1, E2 = m["E1"], m["E2"]
    return ExactSystem(
        name="ppmc",
        modes=(
            ExactMode("Omega0", m["A_bar"], F0, [], S0),
            ExactMode("Omega1", m["G_bar"], F1, m["E_bar1"]),
            ExactMode("Omega2", m["G_bar"], F2, m["E_bar2"]),
        ),
        boundaries=((0, 1, [E1[0], E1[1], -o]), (0, 2, [E2[0], E2[1], o])),
        jump_coordinate=2,
    )


# ---------------------------------------------------------------- PWA systems from JSON
def kept_coordinates(md: ExactMode, n: int) -> list[int]:
    """Coordinates k with e_k in range S_j (all of them for an unrestricted mode)."""
    if md.S is None:
        return list(range(n))
    r = rank(md.S)
    return [k for k in range(n) if rank([row + [ONE if i == k else ZERO] for i, row in enumerate(md.S)]) == r]


def common_factor(modes: list[ExactMode] | tuple[ExactMode, ...], n: int) -> Matrix:
    """F of the ``common`` variant: the selection of the coordinates that *every* mode keeps.

    A restricted mode does not see the coordinates its S_j drops (e.g. the constant 1 in an
    origin cell), so a V shared by all modes may only use what all of them keep.
    """
    keep = set(range(n))
    for md in modes:
        keep &= set(kept_coordinates(md, n))
    if not keep:
        raise CertificateFormatError("variant common: no coordinate is kept by every mode (no common V)")
    return [[ONE if c == k else ZERO for c in range(n)] for k in sorted(keep)]


def pwa_system(data: Any, *, common: bool = False) -> ExactSystem:
    """A PWA system from its stored JSON form (ppmc-verify/pwa, version 1), exactly, within the limits.

    ``boundaries`` are read (for their shape) but carry no weight: the checker derives every
    common face from the regions itself.
    """
    if not isinstance(data, dict) or data.get("format") != PWA_FORMAT or type(data.get("version")) is not int \
            or data.get("version") != 1:
        raise CertificateFormatError("system: must be a 'ppmc-verify/pwa' version 1 object")
    unknown = sorted(set(data) - PWA_KEYS)
    if unknown:
        raise CertificateFormatError(f"system: unknown key {safe(unknown[0], 40)!r} (allowed: {sorted(PWA_KEYS)})")
    n = data.get("n")
    modes_raw = data.get("modes")
    if type(n) is not int or not 1 <= n <= MAX_N:
        raise CertificateFormatError(f"system.n = {safe(repr(n), 20)}: must be an integer 1..{MAX_N} (limit)")
    if not isinstance(modes_raw, list) or not 1 <= len(modes_raw) <= MAX_MODES:
        raise CertificateFormatError(f"system.modes: must be a list of 1..{MAX_MODES} modes (limit)")
    const = data.get("constant_coordinate")
    if const is not None and (type(const) is not int or not 0 <= const < n):
        raise CertificateFormatError(f"system.constant_coordinate = {safe(repr(const), 20)}: must be a coordinate "
                                     f"index 0..{n - 1} or absent")
    sysname = name(data.get("name", "pwa"), "system.name")
    modes: list[ExactMode] = []
    seen: dict[str, int] = {}
    for k, md in enumerate(modes_raw):
        w = f"system.modes[{k}]"
        if not isinstance(md, dict) or "A" not in md or "F" not in md:
            raise CertificateFormatError(f"{w}: needs 'A' and 'F'")
        bad = sorted(set(md) - MODE_KEYS)
        if bad:
            raise CertificateFormatError(f"{w}: unknown key {safe(bad[0], 40)!r}")
        mname = name(md.get("name", f"mode{k}"), f"{w}.name")
        if mname in seen:
            raise CertificateFormatError(f"{w}.name = {safe(mname)!r}: the same name as system.modes[{seen[mname]}] "
                                         "(mode names must be unique)")
        seen[mname] = k
        A = fmatrix(md["A"], f"{w}.A", max_rows=n, max_cols=n)
        F = fmatrix(md["F"], f"{w}.F", max_rows=MAX_ROWS, max_cols=n)
        E = [] if md.get("E") is None else fmatrix(md["E"], f"{w}.E", max_rows=MAX_ROWS, max_cols=n)
        S = None if md.get("S") is None else fmatrix(md["S"], f"{w}.S", max_rows=n, max_cols=n)
        if len(A) != n or any(len(r) != n for r in A) or any(len(r) != n for r in F + E):
            raise CertificateFormatError(f"{w}: matrix sizes do not match n = {n}")
        if S is not None and (len(S) != n or not S[0] or rank(S) != len(S[0])):
            raise CertificateFormatError(f"{w}.S: must be an n x k matrix of full column rank")
        if not F or (modes and len(F) != len(modes[0].F)):
            raise CertificateFormatError(f"{w}.F: every mode needs the same (nonzero) number of rows (T is shared)")
        if "contains_origin" in md and not isinstance(md["contains_origin"], bool):
            raise CertificateFormatError(f"{w}.contains_origin: must be true or false")
        modes.append(ExactMode(mname, A, F, E, S))
    bounds = data.get("boundaries")
    if bounds is not None and (not isinstance(bounds, list) or len(bounds) > MAX_MODES * MAX_MODES):
        raise CertificateFormatError(f"system.boundaries = {safe(repr(bounds), 40)}: must be a list of at most "
                                     f"{MAX_MODES * MAX_MODES} boundaries, or absent")
    for k, b in enumerate(bounds or []):
        if not isinstance(b, dict) or not isinstance(b.get("modes"), list) or len(b["modes"]) != 2:
            raise CertificateFormatError(f"system.boundaries[{k}]: needs 'modes' (two indices) and 'h'")
        i, j = b["modes"]
        if not all(type(q) is int and 0 <= q < len(modes) for q in (i, j)) or i == j:
            raise CertificateFormatError(f"system.boundaries[{k}].modes = {safe(repr(b['modes']), 40)}: "
                                         "not two distinct mode indices")
        h = fmatrix([b.get("h")], f"system.boundaries[{k}].h", max_cols=n)[0]
        if len(h) != n:
            raise CertificateFormatError(f"system.boundaries[{k}]: h needs {n} entries")
    if common:
        F = common_factor(modes, n)
        modes = [ExactMode(m.name, m.A, F, m.E, m.S) for m in modes]
    return ExactSystem(sysname, tuple(modes), (), None, const)


def system_sha256(system: ExactSystem) -> str:
    """SHA-256 of the canonical form of a PWA system: what the checker proved things about.

    Canonical JSON (sorted keys, ``(",", ":")`` separators) of the name, n, the constant
    coordinate and, per mode, the name and A, F, E, S with every entry as a reduced ``"p/q"``
    string (``str`` of the Fraction: an integer is ``"p"``) -- so ``0.5``, ``"1/2"`` and ``"2/4"``
    hash alike, and the free-text description, ``contains_origin`` and the ``boundaries`` hints
    do not count.
    """
    def m(M: Matrix | None) -> Any:
        return None if M is None else [[str(x) for x in r] for r in M]

    doc = {"name": system.name, "n": system.n, "constant_coordinate": system.constant_coordinate,
           "modes": [{"name": md.name, "A": m(md.A), "F": m(md.F), "E": m(md.E), "S": m(md.S)} for md in system.modes]}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode("utf-8")).hexdigest()
