"""The LMIs of J&R Theorem 1 / the paper's (29), decided exactly.

For every mode j with basis S_j (``xbar = S_j z``) and ``P_j = F_j^T T F_j``:

* ``positivity[j]``:  S_j^T (P_j - E_j^T W_j E_j) S_j - m I > 0,
* ``decrease[j]``:   -S_j^T (A_j^T P_j + P_j A_j + E_j^T U_j E_j) S_j - m I > 0,
* multiplier signs: entries >= 0 ("nonneg", J&R) or ``U_j - m I > 0`` and ``W_j - m I > 0``
  ("pd", as printed in (29b)); symmetry of T, U_j, W_j; invariance of range S_j under A_j.

Positive definiteness is decided exactly by LDL^T without pivoting (all pivots > 0 <=> all
leading principal minors > 0 <=> positive definite); a failing pivot d_k gives an exact
witness v with v^T M v = d_k <= 0.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.exact import (Matrix, congruence, eye, fmt, is_positive_definite, is_symmetric, mat_add,
                                       mat_mul, mat_t, min_eigenvalue, rank)
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.checker.system import ExactSystem
from ppmc_verify.errors import CertificateFormatError


def _unique_names(system: ExactSystem) -> None:
    names = [md.name for md in system.modes]
    if len(set(names)) != len(names):
        dup = next(x for x in names if names.count(x) > 1)
        raise CertificateFormatError(f"mode name {dup!r} is used twice (checks are per mode: names must be unique)")


def lmi_matrices(system: ExactSystem, T: Matrix, U: dict[int, Matrix], W: dict[int, Matrix]) -> dict[str, Matrix]:
    """Every LMI of J&R Theorem 1 / (29) as a matrix that must be positive definite (before the margin)."""
    _unique_names(system)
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


def check_lmis(system: ExactSystem, variables: dict[str, Matrix], margins: dict[str, Fraction],
               multipliers: str, record: Recorder) -> None:
    """Record every LMI check of ``system`` (and the PPMC's structural identities) into ``record``."""
    _unique_names(system)
    need = variable_names(system)
    missing = [v for v in need if v not in variables]
    if missing:
        record("variables present", False, f"missing variable(s) {missing} for this system")
        return
    p = len(system.modes[0].F)
    sizes = {"T": p} | {f"{x}{j}": len(md.E) for j, md in enumerate(system.modes) if md.E for x in "UW"}
    for name in need:
        v = variables[name]
        ok = len(v) == sizes[name] and is_symmetric(v)
        record(f"symmetric {name}", ok, f"{name} is a symmetric {sizes[name]}x{sizes[name]} matrix" if ok
               else f"{name} must be a symmetric {sizes[name]}x{sizes[name]} matrix")
    if record.failed:
        return
    T = variables["T"]
    U = {j: variables[f"U{j}"] for j, md in enumerate(system.modes) if md.E}
    W = {j: variables[f"W{j}"] for j, md in enumerate(system.modes) if md.E}
    lmis = lmi_matrices(system, T, U, W)
    for j in U:  # multiplier sign conditions (the S-procedure is valid only with them)
        for name, M in ((f"U{j}", U[j]), (f"W{j}", W[j])):
            if multipliers == "nonneg":
                neg = [(a, b) for a in range(len(M)) for b in range(len(M)) if M[a][b] < 0]
                record(f"nonneg {name}", not neg, f"{name} has nonnegative entries" if not neg
                       else f"{name}[{neg[0][0]}][{neg[0][1]}] = {fmt(M[neg[0][0]][neg[0][1]])} < 0")
            else:
                lmis[f"pd[{name}]"] = M
    for i, j, h in system.boundaries:  # PPMC: the boundaries are derived from the gains, not read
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
            record(name, False, f"stated margin {fmt(m)} is not positive (strict inequality needs a margin > 0)")
            continue
        shifted = mat_add(M, eye(len(M)), -m)
        res = is_positive_definite(shifted)
        if res.ok:
            record(name, True, f"exact: M - {fmt(m)} I > 0 (all LDL^T pivots positive)")
        else:
            lam = min_eigenvalue(shifted)
            wit = [str(x) for x in res.witness or []]
            record(name, False, f"M - {fmt(m)} I is not positive definite: pivot {res.pivot} = "
                   f"{fmt(res.value or 0)}, smallest eigenvalue {'n/a' if lam is None else f'{lam:.6g}'}, witness v = "
                   f"[{', '.join(fmt(Fraction(x)) for x in wit)}] with v^T (M - m I) v = {fmt(res.value or 0)}",
                   lam, wit)


def check_system(system: ExactSystem, variables: dict[str, Matrix], margins: dict[str, Fraction],
                 multipliers: str) -> CheckResult:
    """Verify the LMIs of ``system`` exactly; the first failing inequality is named.

    This is the LMI layer only (used by the synthesis for its own exact re-check); a certificate
    file is checked by :func:`ppmc_verify.checker.check_certificate`, which adds every
    hypothesis about the system itself.
    """
    rec = Recorder()
    check_lmis(system, variables, margins, multipliers, rec)
    return rec.result()


