"""The exact, independent certificate checker -- the trusted core of ppmc-verify.

Trust boundary
--------------
This module trusts only: the Python standard library (``fractions``, ``json``,
``hashlib``, ``re``), :mod:`numpy` for *messages only* (the float smallest eigenvalue
shown next to a rejection), and :mod:`ppmc_verify.errors` / :mod:`ppmc_verify.status`
(exception classes and the status enum; standard library only).
It does **not** import cvxpy, Clarabel, sympy, the derivation, the LMI layer or
the certificate writer, and it never uses a matrix stored in a certificate for
a verdict: every LMI matrix is re-derived here, in rational arithmetic,

* for a PPMC certificate from the gain-set numbers in the file (the gains
  ``k1 k2 l1 l2`` of (22), (13)) via the closed loop (26)-(27) and the
  matrices ``A_bar G_bar F0 F_i E_bar_i`` of Theorem 2 (with the typo of
  l^T fixed, design.md note 5), and
* for a ``--pwa`` certificate from the system data stored in it.

Everything else in ppmc-verify (solver, scaling, rounding, the writer) is
untrusted: a certificate it produces is believed only if :func:`check_certificate`
accepts it.

What is verified (Johansson & Rantzer 1998, Theorem 1; the paper's (29) with
M_i = U_i, N_i = W_i), for every mode j with basis S_j (``xbar = S_j z``) and
``P_j = F_j^T T F_j``:

* ``positivity[j]``:  S_j^T (P_j - E_j^T W_j E_j) S_j - m I  > 0,
* ``decrease[j]``:   -S_j^T (A_j^T P_j + P_j A_j + E_j^T U_j E_j) S_j - m I > 0,
* multiplier signs: entries >= 0 ("nonneg", J&R) or ``U_j - m I > 0`` and
  ``W_j - m I > 0`` ("pd", as printed in (29b)),
* symmetry of T, U_j, W_j; continuity of V on every boundary ``h^T xbar = 0``
  (every row of F_i - F_j is a multiple of h^T); invariance of range S_j
  under A_j; for the PPMC also F_0 e_3 = 0 (V in Omega_0 does not see the
  augmented coordinate, so its jump at a switch keeps V continuous) and the
  gain-set SHA-256.

Positive definiteness is decided exactly by an LDL^T factorisation without
pivoting (all pivots > 0 <=> all leading principal minors > 0 <=> positive
definite); a failing pivot d_k gives an exact witness v with v^T M v = d_k <= 0.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

CERT_FORMAT = "ppmc-verify/certificate"
CERT_VERSION = 1
PPMC_VARIANTS = ("literal", "restricted-pd", "restricted-jr", "common")
PWA_VARIANTS = ("nonneg", "pd", "common")
REQUIRED_KEYS = ("format", "version", "kind", "gainset", "gainset_sha256", "variant", "multipliers",
                 "scaling", "variables", "variables_float", "margins", "solver", "tool")

Matrix = list[list[Fraction]]


# ---------------------------------------------------------------- exact linear algebra
_RATIONAL = re.compile(r"[+-]?\d{1,600}(\.\d{1,600})?(/\d{1,600})?")


def frac(x: Any, where: str = "value") -> Fraction:
    """An exact rational from a JSON number or a ``"p/q"`` string (never evaluated as code).

    Strings must be ``[+-]digits[.digits][/digits]`` (no exponents: "1e999999999" would be a
    denial of service through a huge integer).
    """
    if isinstance(x, bool) or not isinstance(x, (int, float, str)):
        raise CertificateFormatError(f"{where} = {x!r}: must be a number or a 'p/q' string")
    if isinstance(x, str) and not _RATIONAL.fullmatch(x.strip()):
        raise CertificateFormatError(f"{where} = {x[:40]!r}: not a rational 'p/q' string")
    try:
        return Fraction(x)
    except (ValueError, ZeroDivisionError, OverflowError):
        raise CertificateFormatError(f"{where} = {x!r}: not a finite rational ('p/q')") from None


def fmatrix(rows: Any, where: str) -> Matrix:
    if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
        raise CertificateFormatError(f"{where}: must be a matrix (list of rows)")
    if rows and len({len(r) for r in rows}) != 1:
        raise CertificateFormatError(f"{where}: rows of unequal length")
    return [[frac(x, f"{where}[{i}][{j}]") for j, x in enumerate(r)] for i, r in enumerate(rows)]


def mat_t(a: Matrix) -> Matrix:
    return [list(c) for c in zip(*a)] if a else []


def mat_mul(a: Matrix, b: Matrix) -> Matrix:
    bt = mat_t(b)
    return [[sum((x * y for x, y in zip(r, c)), Fraction(0)) for c in bt] for r in a]


def mat_add(a: Matrix, b: Matrix, s: Fraction | int = 1) -> Matrix:
    return [[x + s * y for x, y in zip(r, q)] for r, q in zip(a, b)]


def eye(n: int) -> Matrix:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def zeros(n: int, m: int) -> Matrix:
    return [[Fraction(0)] * m for _ in range(n)]


def congruence(x: Matrix, s: Matrix) -> Matrix:
    """S^T X S."""
    return mat_mul(mat_t(s), mat_mul(x, s))


def rank(a: Matrix) -> int:
    """Exact rank by Gaussian elimination."""
    m = [r[:] for r in a]
    rk, cols = 0, len(m[0]) if m else 0
    for c in range(cols):
        piv = next((i for i in range(rk, len(m)) if m[i][c] != 0), None)
        if piv is None:
            continue
        m[rk], m[piv] = m[piv], m[rk]
        for i in range(len(m)):
            if i != rk and m[i][c] != 0:
                f = m[i][c] / m[rk][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[rk])]
        rk += 1
    return rk


def nullspace(a: Matrix, ncols: int | None = None) -> list[list[Fraction]]:
    """An exact basis of {v : a v = 0} (reduced row echelon form)."""
    n = ncols if ncols is not None else (len(a[0]) if a else 0)
    m = [r[:] for r in a]
    pivots: list[int] = []
    rk = 0
    for c in range(n):
        piv = next((i for i in range(rk, len(m)) if m[i][c] != 0), None)
        if piv is None:
            continue
        m[rk], m[piv] = m[piv], m[rk]
        m[rk] = [x / m[rk][c] for x in m[rk]]
        for i in range(len(m)):
            if i != rk and m[i][c] != 0:
                f = m[i][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[rk])]
        pivots.append(c)
        rk += 1
    basis = []
    for free in (c for c in range(n) if c not in pivots):
        v = [Fraction(0)] * n
        v[free] = Fraction(1)
        for r, pc in enumerate(pivots):
            v[pc] = -m[r][free]
        basis.append(v)
    return basis


@dataclass(frozen=True)
class PdResult:
    """Outcome of the exact positive-definiteness test of one symmetric matrix."""

    ok: bool
    pivot: int | None = None  # index of the first pivot <= 0
    value: Fraction | None = None  # that pivot d_k = v^T M v
    witness: list[Fraction] | None = None


def is_positive_definite(m: Matrix) -> PdResult:
    """LDL^T without pivoting; M > 0 iff every pivot is > 0 (Sylvester's criterion).

    If pivot k is <= 0, v = L_k^{-T} e_k (leading (k+1) block, zero-padded)
    satisfies v^T M v = d_k exactly: the witness.
    """
    n = len(m)
    lower = eye(n)
    d: list[Fraction] = []
    for k in range(n):
        dk = m[k][k] - sum((lower[k][j] ** 2 * d[j] for j in range(k)), Fraction(0))
        if dk <= 0:
            v = [Fraction(0)] * n
            v[k] = Fraction(1)
            for i in range(k - 1, -1, -1):  # back-substitution of L^T v = e_k
                v[i] = -sum((lower[j][i] * v[j] for j in range(i + 1, k + 1)), Fraction(0))
            return PdResult(False, k, dk, v)
        d.append(dk)
        for i in range(k + 1, n):
            s = m[i][k] - sum((lower[i][j] * lower[k][j] * d[j] for j in range(k)), Fraction(0))
            lower[i][k] = s / dk
    return PdResult(True)


def min_eigenvalue(m: Matrix) -> float:
    """Float smallest eigenvalue (for messages only; verdicts are exact)."""
    import numpy as np

    return float(np.linalg.eigvalsh(np.array([[float(x) for x in r] for r in m]))[0]) if m else float("nan")


# ---------------------------------------------------------------- systems (exact)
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


def ppmc_matrices(gainset: dict[str, Any]) -> dict[str, Any]:
    """The matrices of (26)-(27) and Theorem 2, re-derived in Fractions from the gains.

    A, G (26); A_bar, G_bar (27); F0, F1 = F2 with l^T = [l1 l2, l1 + l2]
    (note 5); E1 = [l1 l2 - k1, l1 + l2 - k2] = -E2 (25); E_bar_i of Theorem 2.
    """
    try:
        c = gainset["controller"]
        k1, k2, l1, l2 = (frac(c[k], f"gainset.controller.{k}") for k in ("k1", "k2", "l1", "l2"))
    except (KeyError, TypeError):
        raise CertificateFormatError("gainset: needs controller.k1, k2, l1, l2") from None
    o, z = Fraction(1), Fraction(0)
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
    """The PPMC closed loop (27) as a PWA system for ``variant`` (design notes 4, 6).

    xbar = [x1, x2, s] with s = -sigma_1 in Omega_1, s = sigma_2 in Omega_2 and
    s = 0 in Omega_0; the boundaries are E_1^T x + sigma_1 = 0 (h = [E_1, -1])
    and E_2^T x + sigma_2 = 0 (h = [E_2, 1]).  "literal": Omega_0 in R^3 as
    printed; otherwise Omega_0 restricted to R^2 x {0}.  "common": one
    quadratic form in x for all modes (F_j = [I_2 0]).
    """
    m = ppmc_matrices(gainset)
    o, z = Fraction(1), Fraction(0)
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


def pwa_system(data: Any, *, common: bool = False) -> ExactSystem:
    """A PWA system from its stored JSON form (ppmc-verify/pwa, version 1), exactly."""
    if not isinstance(data, dict) or data.get("format") != "ppmc-verify/pwa" or data.get("version") != 1:
        raise CertificateFormatError("system: must be a 'ppmc-verify/pwa' version 1 object")
    n = data.get("n")
    modes_raw = data.get("modes")
    if not isinstance(n, int) or not isinstance(modes_raw, list) or not modes_raw:
        raise CertificateFormatError("system: needs an integer 'n' and a non-empty 'modes' list")
    modes: list[ExactMode] = []
    for k, md in enumerate(modes_raw):
        w = f"system.modes[{k}]"
        if not isinstance(md, dict) or "A" not in md or "F" not in md:
            raise CertificateFormatError(f"{w}: needs 'A' and 'F'")
        A, F = fmatrix(md["A"], f"{w}.A"), fmatrix(md["F"], f"{w}.F")
        E = fmatrix(md.get("E") or [], f"{w}.E")
        S = None if md.get("S") is None else fmatrix(md["S"], f"{w}.S")
        if len(A) != n or any(len(r) != n for r in A) or any(len(r) != n for r in F + E):
            raise CertificateFormatError(f"{w}: matrix sizes do not match n = {n}")
        if S is not None and (len(S) != n or not S[0] or rank(S) != len(S[0])):
            raise CertificateFormatError(f"{w}.S: must be an n x k matrix of full column rank")
        if common:
            F = eye(n)
        if not F or (modes and len(F) != len(modes[0].F)):
            raise CertificateFormatError(f"{w}.F: every mode needs the same (nonzero) number of rows (T is shared)")
        modes.append(ExactMode(str(md.get("name", f"mode{k}")), A, F, E, S))
    bounds = []
    for k, b in enumerate(data.get("boundaries") or []):
        if not isinstance(b, dict) or not isinstance(b.get("modes"), list) or len(b["modes"]) != 2:
            raise CertificateFormatError(f"system.boundaries[{k}]: needs 'modes' (two indices) and 'h'")
        i, j = b["modes"]
        if not all(isinstance(q, int) and 0 <= q < len(modes) for q in (i, j)):
            raise CertificateFormatError(f"system.boundaries[{k}].modes = {b['modes']!r}: not mode indices")
        h = fmatrix([b.get("h")], f"system.boundaries[{k}].h")[0]
        if len(h) != n or i == j:
            raise CertificateFormatError(f"system.boundaries[{k}]: h needs {n} entries and two distinct modes")
        bounds.append((i, j, h))
    return ExactSystem(str(data.get("name", "pwa")), tuple(modes), tuple(bounds))


# ---------------------------------------------------------------- the LMIs
def lmi_matrices(system: ExactSystem, T: Matrix, U: dict[int, Matrix], W: dict[int, Matrix]) -> dict[str, Matrix]:
    """Every LMI of J&R Theorem 1 / (29) as a matrix that must be positive definite (before the margin)."""
    out: dict[str, Matrix] = {}
    for j, md in enumerate(system.modes):
        S = md.basis
        P = congruence(T, md.F)
        pos, dec = P, mat_add(mat_mul(mat_t(md.A), P), mat_mul(P, md.A))
        if md.E:
            pos = mat_add(pos, congruence(W[j], md.E), -1)
            dec = mat_add(dec, congruence(U[j], md.E))
        out[f"positivity[{md.name}]"] = congruence(pos, S)
        out[f"decrease[{md.name}]"] = [[-x for x in r] for r in congruence(dec, S)]
    return out


def variable_names(system: ExactSystem) -> list[str]:
    names = ["T"]
    for j, md in enumerate(system.modes):
        if md.E:
            names += [f"U{j}", f"W{j}"]
    return names


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class CheckResult:
    """Verdict of :func:`check_certificate`: ``status`` HOLDS (valid) or FAILS (invalid)."""

    status: Status
    checks: list[Check] = field(default_factory=list)
    message: str = ""
    failing: str | None = None
    min_eigenvalue: float | None = None
    witness: list[str] | None = None
    notes: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    @property
    def verdict(self) -> str:
        """"valid" or "invalid"."""
        return "valid" if self.success else "invalid"

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status.value, "verdict": self.verdict, "valid": self.success, "message": self.message, "failing": self.failing,
                "min_eigenvalue": self.min_eigenvalue, "witness": self.witness, "notes": list(self.notes),
                "checks": [{"name": c.name, "passed": c.passed, "detail": c.detail} for c in self.checks]}


def _is_symmetric(m: Matrix) -> bool:
    return all(len(r) == len(m) for r in m) and all(m[i][j] == m[j][i] for i in range(len(m)) for j in range(i))


def check_system(system: ExactSystem, variables: dict[str, Matrix], margins: dict[str, Fraction],
                 multipliers: str) -> CheckResult:
    """Verify a certificate of ``system`` exactly; the first failing inequality is named."""
    checks: list[Check] = []
    first: list[Any] = []

    def record(name: str, ok: bool, detail: str, extra: tuple[float | None, list[str] | None] = (None, None)) -> None:
        checks.append(Check(name, ok, detail))
        if not ok and not first:
            first.append((name, detail, extra))

    need = variable_names(system)
    missing = [v for v in need if v not in variables]
    if missing:
        record("variables present", False, f"missing variable(s) {missing} for this system")
        return _finish(checks, first)
    p = len(system.modes[0].F)
    sizes = {"T": p} | {f"{x}{j}": len(md.E) for j, md in enumerate(system.modes) if md.E for x in "UW"}
    for name in need:
        v = variables[name]
        ok = len(v) == sizes[name] and _is_symmetric(v)
        record(f"symmetric {name}", ok, f"{name} is a symmetric {sizes[name]}x{sizes[name]} matrix" if ok
               else f"{name} must be a symmetric {sizes[name]}x{sizes[name]} matrix")
    if first:
        return _finish(checks, first)
    T = variables["T"]
    U = {j: variables[f"U{j}"] for j, md in enumerate(system.modes) if md.E}
    W = {j: variables[f"W{j}"] for j, md in enumerate(system.modes) if md.E}
    # multiplier sign conditions (the S-procedure is valid only with them)
    lmis = lmi_matrices(system, T, U, W)
    for j in U:
        for name, M in ((f"U{j}", U[j]), (f"W{j}", W[j])):
            if multipliers == "nonneg":
                neg = [(a, b) for a in range(len(M)) for b in range(len(M)) if M[a][b] < 0]
                record(f"nonneg {name}", not neg, f"{name} has nonnegative entries" if not neg
                       else f"{name}[{neg[0][0]}][{neg[0][1]}] = {M[neg[0][0]][neg[0][1]]} < 0")
            else:
                lmis[f"pd[{name}]"] = M
    # continuity of V on each boundary: rows of F_i - F_j are multiples of h
    for i, j, h in system.boundaries:
        D = mat_add(system.modes[i].F, system.modes[j].F, -1)
        ok = all(rank([h, row]) <= 1 for row in D) and any(x != 0 for x in h)
        record(f"continuity[{system.modes[i].name}|{system.modes[j].name}]", ok,
               "F_i - F_j vanishes on h^T xbar = 0" if ok else "a row of F_i - F_j is not a multiple of h^T")
    if system.jump_coordinate is not None:
        c = system.jump_coordinate
        ok = all(r[c] == 0 for r in system.modes[0].F)
        record("F0 e3 = 0", ok, "V in Omega0 does not depend on xbar_3 (which jumps at a switch)" if ok
               else "F0 e3 != 0: V is discontinuous at the switch of xbar_3")
    for md in system.modes:
        if md.S is not None:
            ok = rank(md.S) == len(md.S[0]) and rank([a + b for a, b in zip(md.S, mat_mul(md.A, md.S))]) == rank(md.S)
            record(f"invariance[{md.name}]", ok, "range S is A-invariant, S of full column rank" if ok
                   else "range S is not invariant under A (or S is rank deficient)")
    for name, M in lmis.items():
        if name not in margins:
            record(name, False, "no margin stated for this inequality")
            continue
        m = margins[name]
        if m <= 0:
            record(name, False, f"stated margin {m} is not positive (strict inequality needs a margin > 0)")
            continue
        shifted = mat_add(M, eye(len(M)), -m)
        res = is_positive_definite(shifted)
        if res.ok:
            record(name, True, f"exact: M - {float(m):.6g} I > 0 (all LDL^T pivots positive)")
        else:
            lam = min_eigenvalue(shifted)
            wit = [str(x) for x in res.witness or []]
            record(name, False, f"M - {float(m):.6g} I is not positive definite: pivot {res.pivot} = "
                   f"{float(res.value or 0):.6g}, smallest eigenvalue {lam:.6g}, witness v = "
                   f"[{', '.join(f'{float(Fraction(x)):.6g}' for x in wit)}] with v^T (M - m I) v = "
                   f"{float(res.value or 0):.6g}", (lam, wit))
    return _finish(checks, first)


def _finish(checks: list[Check], first: list[Any]) -> CheckResult:
    if first:
        name, detail, (lam, wit) = first[0]
        return CheckResult(Status.FAILS, checks, f"invalid: {name}: {detail}", name, lam, wit)
    return CheckResult(Status.HOLDS, checks, f"valid: all {len(checks)} checks passed exactly")


# ---------------------------------------------------------------- certificate files
def gainset_sha256(normalised: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of the normalised gain set (same rule as gainset.py)."""
    text = json.dumps(normalised, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def validate_schema(cert: Any) -> None:
    """Raise :class:`CertificateFormatError` unless ``cert`` has the version-1 layout."""
    if not isinstance(cert, dict):
        raise CertificateFormatError("certificate: top level must be a JSON object")
    if cert.get("format") != CERT_FORMAT:
        raise CertificateFormatError(f"certificate: format = {cert.get('format')!r}: must be {CERT_FORMAT!r}")
    if cert.get("version") != CERT_VERSION:
        raise CertificateFormatError(f"certificate: version = {cert.get('version')!r}: this checker reads version {CERT_VERSION}")
    for key in REQUIRED_KEYS:
        if key not in cert:
            raise CertificateFormatError(f"certificate: missing key {key!r}")
    kind = cert["kind"]
    if kind not in ("ppmc", "pwa"):
        raise CertificateFormatError(f"certificate: kind = {kind!r}: must be 'ppmc' or 'pwa'")
    allowed = PPMC_VARIANTS if kind == "ppmc" else PWA_VARIANTS
    if cert["variant"] not in allowed:
        raise CertificateFormatError(f"certificate: variant = {cert['variant']!r}: must be one of {list(allowed)} for kind {kind!r}")
    if cert["multipliers"] not in ("nonneg", "pd"):
        raise CertificateFormatError(f"certificate: multipliers = {cert['multipliers']!r}: must be 'nonneg' or 'pd'")
    if kind == "ppmc" and not isinstance(cert["gainset"], dict):
        raise CertificateFormatError("certificate: gainset must be an object for a PPMC certificate")
    if kind == "pwa" and not isinstance(cert.get("system"), dict):
        raise CertificateFormatError("certificate: a 'pwa' certificate needs the 'system' object")
    for key in ("variables", "margins"):
        if not isinstance(cert[key], dict) or not cert[key]:
            raise CertificateFormatError(f"certificate: {key} must be a non-empty object")
    for name, rows in cert["variables"].items():
        fmatrix(rows, f"variables.{name}")
    for name, m in cert["margins"].items():
        frac(m, f"margins.{name}")


def check_certificate(cert: dict[str, Any]) -> CheckResult:
    """Check a parsed certificate; raises :class:`CertificateFormatError` if it is malformed."""
    validate_schema(cert)
    pre: list[Check] = []
    if cert["kind"] == "ppmc":
        stored, actual = cert["gainset_sha256"], gainset_sha256(cert["gainset"])
        ok = stored == actual
        pre.append(Check("gainset_sha256", ok, "SHA-256 of the gain set matches" if ok
                         else f"stale hash: stored {str(stored)[:12]}..., gain set hashes to {actual[:12]}..."))
        system = ppmc_system(cert["gainset"], cert["variant"])
    else:
        system = pwa_system(cert["system"], common=cert["variant"] == "common")
    expect = "pd" if cert["variant"] in ("literal", "restricted-pd", "pd") else "nonneg"
    ok = cert["multipliers"] == expect
    pre.append(Check("multiplier type", ok, f"variant {cert['variant']} uses {expect} multipliers" if ok
                     else f"variant {cert['variant']} needs {expect} multipliers, file says {cert['multipliers']}"))
    variables = {k: fmatrix(v, f"variables.{k}") for k, v in cert["variables"].items()}
    margins = {k: frac(v, f"margins.{k}") for k, v in cert["margins"].items()}
    res = check_system(system, variables, margins, cert["multipliers"])
    checks = pre + res.checks
    notes: list[str] = ["Only the LMIs (29) and their structural identities are checked; witness vectors are in "
                        "the mode's basis coordinates z (xbar = S_j z)."]
    if cert["kind"] == "ppmc":
        notes.append("Not checked here: condition (28) and sigma_i(t) >= 0 for all t (condition (17)); the "
                     "nonnegative (J&R) multipliers are a valid S-procedure only where sigma_i >= 0. "
                     "`ppmc-verify check` decides both; the certificate's condition_28 block records them.")
    bad = next((c for c in pre if not c.passed), None)
    if bad is not None:
        return CheckResult(Status.FAILS, checks, f"invalid: {bad.name}: {bad.detail}", bad.name, notes=tuple(notes))
    return CheckResult(res.status, checks, res.message, res.failing, res.min_eigenvalue, res.witness, tuple(notes))


def load_json(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CertificateFormatError(f"certificate '{p}' does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CertificateFormatError(f"certificate '{p}' cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise CertificateFormatError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return data


def check_file(path: str | Path) -> CheckResult:
    """Load and check a certificate file (malformed -> :class:`CertificateFormatError`)."""
    data = load_json(path)
    try:
        return check_certificate(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{path}: {exc}") from None
