"""Check a ``kind = "pwa"`` certificate: every hypothesis of J&R 1998 Theorem 1, from the data.

The system ``xbar' = A_j xbar`` on the region ``R_j = {xbar : E_j xbar >= 0}`` (within the
domain: all of R^n, or ``xbar_c > 0`` when ``constant_coordinate = c`` carries the affine
terms, the physical states being the slice ``xbar_c = 1``).  Proved here, in exact arithmetic,
before the LMIs are looked at (names as in the check list):

* ``constant coordinate``: row c of every A_j is zero (xbar_c stays 1);
* ``cover``: the regions cover the domain (else an exact point in no region);
* ``confinement[j]`` for a restricted mode (basis S_j): either the region lies in range S_j
  (its linear hull, from the E rows, is inside range S_j), or the mode ignores exactly the
  constant coordinate (A_j, F_j vanish on e_c, range S_j + span e_c = R^n, and the
  multipliers of every E_j row that uses xbar_c are zero, since such a row is not a
  constraint on z) -- else an exact point of the region outside range S_j;
* ``continuity[i|j]`` for *every* pair whose regions meet in the domain (the common face is
  derived from the E rows; the listed ``boundaries`` are ignored): V_i = V_j on R_i ∩ R_j,
  i.e. ``B^T (P_i - P_j) B = 0`` for a basis B of the linear hull of R_i ∩ R_j (a quadratic
  form that vanishes on a cone vanishes on its hull) -- else an exact point where V jumps;
* ``sliding[i|j]`` for every pair of full-dimensional regions meeting in a common facet
  (dimension n - 1, normal h oriented from R_i to R_j): no point of the facet where A_i xbar
  points into R_j and A_j xbar points into R_i (J&R's theorem excludes sliding motion) --
  else the exact point.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.exact import (ONE, ZERO, Matrix, Vector, congruence, dot, fmt, mat_add, mat_t, mat_vec,
                                       nullspace, rank)
from ppmc_verify.checker.lmis import check_lmis
from ppmc_verify.checker.polyhedra import Hull, cone_point, hull, point_off_kernel, uncovered_point
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.checker.system import ExactSystem, pwa_system, system_sha256
from ppmc_verify.checker.parse import safe

VARIANTS = ("nonneg", "pd", "common")
COVERS = ("V is a piecewise quadratic Lyapunov function of this PWA system (J&R 1998, Theorem 1): the regions "
          "cover the domain, V is continuous on every common face, no sliding on a common facet, and the LMIs "
          "hold exactly; hence every solution that does not slide on a lower-dimensional set converges "
          "exponentially to the origin")


def _vec(x: Vector) -> list[str]:
    return [str(v) for v in x]


def _show(x: Vector, const: int | None) -> str:
    if const is not None and x[const] > 0:  # the physical point: scale to xbar_c = 1
        x = [v / x[const] for v in x]
    return "[" + ", ".join(fmt(v) for v in x) + "]"


def _physical(x: Vector, const: int | None) -> list[str]:
    if const is not None and x[const] > 0:
        x = [v / x[const] for v in x]
    return _vec(x)


def _quad_witness(h: Hull, G: Matrix, D: Matrix) -> Vector | None:
    """A point x of C = {G x >= 0} with x^T D x != 0, or None if the form vanishes on C's hull.

    The form vanishes on span B iff its polar form u^T D v + v^T D u does on B x B (D need not be
    symmetric: T is checked for symmetry only later, by the LMI layer).
    """
    B = h.basis
    if not B or all(dot(u, mat_vec(D, v)) + dot(v, mat_vec(D, u)) == 0 for u in B for v in B):
        return None
    p = h.interior
    free = [k for k in range(len(G)) if k not in h.implicit]

    def q(x: Vector) -> Fraction:
        return dot(x, mat_vec(D, x))

    cands = []
    for a in range(len(B)):
        cands.append(B[a])
        for b in range(a + 1, len(B)):
            cands.append([u + v for u, v in zip(B[a], B[b])])
    for d in cands:
        big = max([abs(dot(G[k], d)) for k in free] + [ZERO])
        eps = ONE / (2 * (1 + big))  # keeps G_k (p + t d) > 0 for t <= 2 eps
        for x in (p, [pi + eps * di for pi, di in zip(p, d)], [pi + 2 * eps * di for pi, di in zip(p, d)]):
            if q(x) != 0:
                return x
    raise AssertionError("a quadratic form nonzero on the hull vanished at every probe")


def _uses_rows(M: Matrix | None, rows: list[int]) -> bool:
    """Whether multiplier M has a nonzero entry in a row or column listed (malformed M: True)."""
    if not rows or M is None:
        return False
    if any(len(r) != len(M) for r in M) or max(rows) >= len(M):
        return True
    return any(M[k][l] != 0 or M[l][k] != 0 for k in rows for l in range(len(M)))


def check_structure(system: ExactSystem, variables: dict[str, Matrix], record: Recorder) -> None:
    """Record the system hypotheses of J&R Theorem 1 (module docstring) into ``record``."""
    n, c = system.n, system.constant_coordinate
    modes = system.modes
    e_c = [ONE if k == c else ZERO for k in range(n)] if c is not None else None
    dom: Matrix = [e_c] if e_c else []
    strict: Matrix = [e_c] if e_c else []
    if c is not None:
        bad = [md.name for md in modes if any(x != 0 for x in md.A[c])]
        record("constant coordinate", not bad, f"xbar_{c} has zero dynamics in every mode (stays 1)" if not bad
               else f"mode {safe(bad[0])!r}: row {c} of A is not zero, so xbar_{c} does not stay 1")
    # cover
    x = uncovered_point(dom, strict, [list(md.E) for md in modes], n)
    if x is None:
        record("cover", True, "the regions cover the " + ("domain xbar_%d > 0" % c if c is not None else "whole space")
               + " (exact subtraction, each empty piece proved by a Farkas certificate)")
    else:
        record("cover", False, f"the point xbar = {_show(x, c)} lies in no region", None, _physical(x, c))
    G = [list(md.E) + dom for md in modes]
    hulls = [hull(G[j], n, strict) for j in range(len(modes))]
    # confinement of restricted modes
    for j, md in enumerate(modes):
        if md.S is None:
            continue
        h = hulls[j]
        label = f"confinement[{md.name}]"
        rS = rank(md.S)
        if h is None or all(rank([row + [v[i]] for i, row in enumerate(md.S)]) == rS for v in h.basis):
            record(label, True, "the region lies in range S (its linear hull, derived from E, is inside range S)"
                   if h is not None else "the region has no point in the domain")
            continue
        ignores = (c is not None and len(md.S[0]) == n - 1 and rank([row + [e_c[i]] for i, row in enumerate(md.S)]) == n
                   and all(r[c] == 0 for r in md.A) and all(r[c] == 0 for r in md.F))
        if ignores:
            uses = [k for k, r in enumerate(md.E) if r[c] != 0]
            bad_mult = [f"{X}{j}" for X in "UW" if _uses_rows(variables.get(f"{X}{j}"), uses)]
            if not bad_mult:
                record(label, True, f"the mode ignores the constant coordinate xbar_{c} (A, F vanish on it; "
                       f"{'no E row uses it' if not uses else f'the multipliers of E rows {uses}, which use it, are zero'})")
                continue
            record(label, False, f"E rows {uses} use xbar_{c}, which S drops: their multipliers in "
                   f"{bad_mult[0]} must be zero (the S-procedure on z would use a constraint that does not hold)")
            continue
        left = nullspace(mat_t(md.S), n)  # rows vanishing exactly on range S
        w = point_off_kernel(h, G[j], left)
        record(label, False, f"the point xbar = {_show(w, c)} of the region is outside range S, and the mode "
               "does not just ignore a constant coordinate: the LMIs checked on range S say nothing there",
               None, _physical(w, c))
    # continuity and sliding on every pair, from the regions themselves
    T = variables.get("T")
    T_ok = T is not None and len(T) == len(modes[0].F) and all(len(r) == len(T) for r in T)
    P = [congruence(T, md.F) if T_ok else None for md in modes]
    for i in range(len(modes)):
        for j in range(i + 1, len(modes)):
            h = hull(G[i] + G[j], n, strict)
            if h is None:
                continue
            pair = f"{modes[i].name}|{modes[j].name}"
            if P[i] is not None and P[j] is not None:
                D = mat_add(P[i], P[j], -1)
                w = _quad_witness(h, G[i] + G[j], D)
                if w is None:
                    record(f"continuity[{pair}]", True, f"V_i = V_j on the common {h.dim}-dimensional face "
                           "(derived from E)")
                else:
                    jump = dot(w, mat_vec(D, w))
                    if c is not None and w[c] > 0:
                        jump /= w[c] ** 2
                    record(f"continuity[{pair}]", False, f"V jumps by {fmt(jump)} at xbar = {_show(w, c)}, a point "
                           "of both regions", None, _physical(w, c))
            hi, hj = hulls[i], hulls[j]
            if h.dim == n - 1 and hi is not None and hj is not None and hi.dim == n and hj.dim == n:
                normal = nullspace(h.basis, n)[0]
                if dot(normal, hi.interior) > 0:
                    normal = [-v for v in normal]
                out_i = [dot(normal, col) for col in mat_t(modes[i].A)]  # h^T A_i
                in_j = [-dot(normal, col) for col in mat_t(modes[j].A)]  # -h^T A_j
                s = cone_point(G[i] + G[j], [out_i, in_j] + strict, n)
                if s is None:
                    record(f"sliding[{pair}]", True, "no point of the common facet where both vector fields point "
                           "into the other region (Farkas certificate)")
                else:
                    record(f"sliding[{pair}]", False, f"at xbar = {_show(s, c)} on the common facet, A_i xbar points "
                           "into the other region and A_j xbar back: sliding motion, which J&R's theorem excludes",
                           None, _physical(s, c))


def check(cert: dict[str, Any], variables: dict[str, Matrix], margins: dict[str, Fraction]) -> CheckResult:
    """The whole check of a PWA certificate (schema already validated)."""
    plain = pwa_system(cert["system"])
    sha = system_sha256(plain)
    system = pwa_system(cert["system"], common=True) if cert["variant"] == "common" else plain
    rec = Recorder()
    stored = cert.get("system_sha256")
    ok = stored == sha
    rec("system_sha256", ok, "SHA-256 of the system matches" if ok else
        f"stored {safe(stored, 16)}, the system hashes to {sha[:16]}...")  # safe() marks a cut
    expect = "pd" if cert["variant"] == "pd" else "nonneg"
    rec("multiplier type", cert["multipliers"] == expect, f"variant {cert['variant']} uses {expect} multipliers"
        if cert["multipliers"] == expect else f"variant {cert['variant']} needs {expect} multipliers, file says "
        f"{safe(cert['multipliers'])}")
    if not rec.failed:
        check_structure(system, variables, rec)
        check_lmis(system, variables, margins, cert["multipliers"], rec)
    notes = ("Witness points are physical states (xbar_c = 1 when there is a constant coordinate); LMI witness "
             "vectors are in the mode's basis coordinates z (xbar = S_j z).",
             "Sliding is excluded on common facets; sets of dimension <= n - 2 where regions meet are not analysed "
             "(for n = 2 that is the origin only).")
    return rec.result(notes=notes, kind="pwa", subject=f"system {safe(plain.name)!r}", sha256=sha, covers=COVERS)
