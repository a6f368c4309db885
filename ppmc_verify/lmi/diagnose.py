"""Infeasibility evidence for the LMIs (29): structural directions and exact Farkas certificates.

When the synthesis finds no positive margin, "infeasible" is a claim that needs
evidence (docs/interpretations.md, strict LMIs and numerics):

* a *structural direction* v -- from the kernels of F_j S_j and A_j S_j, the
  common kernel of an LMI's coefficient matrices, or a real eigenvector of the
  restricted dynamics -- such that ``v v^T`` (plus ``a a^T``, a = E_j S_j v, on
  the positive-definite-multiplier LMIs) is a rank-1 Farkas certificate,
  verified in Fractions; or
* the solver's Farkas certificate (the dual of the margin problem), made exact:
  Z_k = V_k M_k V_k^T on the solver's eigenvectors, M_k corrected exactly so the
  linear conditions hold, M_k > 0 decided by LDL^T.

Either is a refutation (FAILS) only when verified exactly; a dual certificate that
holds only to a float residual is reported as NOT_ESTABLISHED, its residual shown
as float evidence.

Not trusted: the evidence is exact arithmetic on the synthesis side
(:mod:`ppmc_verify.lmi.exact`), reported with how it was verified.
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.lmi import exact as rx
from ppmc_verify.lmi.scaling import Scaling
from ppmc_verify.lmi.structure import CLARABEL_OPTIONS, Layout, SynthesisResult, exact_blocks
from ppmc_verify.status import Status
from ppmc_verify.theory.pwa import PWASystem


# ---------------------------------------------------------------- infeasibility evidence
def _candidates(md: rx.ExactMode) -> list[tuple[str, list[Fraction]]]:
    S = md.basis
    out: list[tuple[str, list[Fraction]]] = []
    for label, M in (("ker F_j S_j", rx.mat_mul(md.F, S)), ("ker A_j S_j", rx.mat_mul(md.A, S))):
        out += [(label, v) for v in rx.nullspace(M, len(S[0]))]
    # real eigenvectors of the restricted dynamics (rationalised; the exact test decides)
    Sf = np.array([[float(x) for x in r] for r in S])
    Af = np.array([[float(x) for x in r] for r in md.A])
    Ar = np.linalg.lstsq(Sf, Af @ Sf, rcond=None)[0]
    lam, vec = np.linalg.eig(Ar)
    for k in range(len(lam)):
        if abs(lam[k].imag) < 1e-12:
            v = np.real(vec[:, k])
            v = v / v[np.argmax(np.abs(v))]
            out.append((f"eigenvector (lambda = {lam[k].real:.4g})", [Fraction(float(x)).limit_denominator(10**6) for x in v]))
    return out


def diagnose_infeasible(pwa: PWASystem, exact: rx.ExactSystem, layout: Layout, multipliers: str,
              smodes: list[dict[str, np.ndarray]], Lscaled: dict[str, np.ndarray], nonneg: tuple[int, ...],
              t_star: float | None, common: dict[str, Any], cols: list[np.ndarray]) -> SynthesisResult:
    """No positive margin: find an exact structural direction (rank-1 Farkas certificate) or the solver's dual."""
    nn = set(nonneg)
    found: list[dict[str, Any]] = []
    units = []
    for i in range(layout.ny):
        e = [Fraction(0)] * layout.ny
        e[i] = Fraction(1)
        units.append(exact_blocks(exact, layout.matrices(e, Fraction(0)), multipliers))
    for j, md in enumerate(exact.modes):
        S = md.basis
        for key in (f"positivity[{md.name}]", f"decrease[{md.name}]"):
            # the common kernel of the block's coefficient matrices is a candidate too
            stacked = [row for u in units for row in u[key]]
            cands = _candidates(md) + [("common kernel of the LMI's coefficient matrices", v)
                                       for v in rx.nullspace(stacked, len(S[0]))]
            for label, v in cands:
                if all(x == 0 for x in v):
                    continue
                Z = {key: [[a * b for b in v] for a in v]}
                a_vec = [sum((r[c] * v[c] for c in range(len(v))), Fraction(0)) for r in rx.mat_mul(md.E, S)] if md.E else []
                if multipliers == "pd" and md.E and any(x != 0 for x in a_vec):
                    Z[f"pd[{'W' if key.startswith('pos') else 'U'}{j}]"] = [[a * b for b in a_vec] for a in a_vec]
                g = [sum((sum((Zk[r][c] * u[k][r][c] for r in range(len(Zk)) for c in range(len(Zk))), Fraction(0))
                          for k, Zk in Z.items()), Fraction(0)) for u in units]
                if all((gi <= 0) if i in nn else (gi == 0) for i, gi in enumerate(g)):
                    va = [str(x) for x in v]
                    xbar = [str(sum((S[r][c] * v[c] for c in range(len(v))), Fraction(0))) for r in range(len(S))]
                    if all(gi == 0 for gi in g):
                        why = ("v^T M(y) v = 0 for every value of the variables (each coefficient matrix L_k "
                               "satisfies v^T L_k v = 0" + (", the pd-multiplier terms cancelling against their own "
                                                           "LMI" if len(Z) > 1 else "") + "), but the strict LMI needs "
                               "v^T M v >= m |v|^2 > 0")
                    else:
                        why = ("v^T M(y) v <= 0 for every admissible value: the free variables do not enter and "
                               "the sign-constrained multipliers only lower it")
                    if multipliers == "pd" and md.E:
                        why += ("; positive definite multipliers can only tighten an LMI (the S-procedure with them "
                                "is valid but makes the LMI global)")
                    found.append({"lmi": key, "mode": md.name, "v": va, "xbar": xbar, "found_as": label,
                                  "pd_multiplier_direction": [str(x) for x in a_vec] if len(Z) > 1 else None,
                                  "explanation": why, "verified": "exactly (Fractions): rank-1 Farkas certificate"})
                    break  # one direction per LMI is enough
    if found:
        sd = dict(found[0])
        sd["all"] = [{"lmi": f["lmi"], "xbar": f["xbar"], "found_as": f["found_as"]} for f in found]
        return SynthesisResult(status=Status.FAILS, margin=t_star, structural_direction=sd,
                               message=f"infeasible (structural): along xbar = [{', '.join(sd['xbar'])}] in "
                               f"{sd['lmi']}, {sd['explanation']}"
                               + (f" (also in {', '.join(f['lmi'] for f in found[1:])})" if len(found) > 1 else ""),
                               **common)
    far = _farkas(Lscaled, nonneg)
    if far is not None and far["verified"]:
        ex = _exact_farkas(far, _exact_scaled(exact, common["scaling"], cols), layout, multipliers, nn)
        far["exact"] = ex
        if ex.get("verified"):
            return SynthesisResult(status=Status.FAILS, margin=t_star, infeasibility=far,
                                   message="infeasible: the solver's Farkas certificate (dual) was verified exactly "
                                   "(Fractions) after rationalising it on the range of its eigenvectors; no structural "
                                   "direction found", **common)
        # a float residual is evidence, not a refutation: only an exactly verified certificate refutes
        return SynthesisResult(status=Status.NOT_ESTABLISHED, margin=t_star, infeasibility=far,
                               message=f"no positive margin (max {t_star}); float evidence only, not a proof: the "
                               f"solver's Farkas certificate has float residual {far['residual']:.2g}, but its exact "
                               f"repair failed ({ex.get('reason')})", **common)
    return SynthesisResult(status=Status.NOT_ESTABLISHED, margin=t_star, infeasibility=far,
                           message=f"no positive margin (max {t_star}) and no verified infeasibility certificate", **common)


def _exact_scaled(exact: rx.ExactSystem, sc: Scaling, cols: list[np.ndarray]) -> rx.ExactSystem:
    """The scaled system in Fractions (powers of two): A~ = D^-1 A D / w, F~ = R F D, E~ = Q E D, S~ = D^-1 S C."""
    two = Fraction(2)
    d = [two**k for k in sc.state]
    w = two**sc.time
    R = [two**k for k in sc.F_rows]
    modes = []
    for j, m in enumerate(exact.modes):
        Q = [two**k for k in sc.E_rows[j]]
        C = [Fraction(float(c)) for c in cols[j]]
        n = len(m.A)
        A = [[m.A[i][k] * d[k] / d[i] / w for k in range(n)] for i in range(n)]
        F = [[R[r] * m.F[r][k] * d[k] for k in range(n)] for r in range(len(m.F))]
        E = [[Q[r] * m.E[r][k] * d[k] for k in range(n)] for r in range(len(m.E))]
        S = [[m.basis[i][c] / d[i] * C[c] for c in range(len(C))] for i in range(n)]
        modes.append(rx.ExactMode(m.name, A, F, E, S))
    return rx.ExactSystem(exact.name, tuple(modes), exact.boundaries, exact.jump_coordinate)


def _independent_rows(rows: list[list[Fraction]]) -> list[int]:
    keep: list[int] = []
    for i in range(len(rows)):
        if rx.rank([rows[k] for k in keep + [i]]) == len(keep) + 1:
            keep.append(i)
    return keep


def _solve_exact(M: list[list[Fraction]], b: list[Fraction]) -> list[Fraction] | None:
    """Exact solution of a square system by fraction-free (Bareiss) elimination; None if singular.

    Rows are scaled to integers first: Python integers are much faster than Fractions here (no gcd
    per operation), which matters for the ~50-unknown dual repairs.
    """
    n = len(M)
    a: list[list[int]] = []
    for i in range(n):
        r = M[i] + [b[i]]
        den = 1
        for x in r:
            den = den * x.denominator // math.gcd(den, x.denominator)
        a.append([int(x * den) for x in r])
    prev = 1
    for k in range(n):
        piv = next((i for i in range(k, n) if a[i][k] != 0), None)
        if piv is None:
            return None
        a[k], a[piv] = a[piv], a[k]
        for i in range(k + 1, n):
            aik, akk = a[i][k], a[k][k]
            a[i] = [(a[i][j] * akk - aik * a[k][j]) // prev if j > k else 0 for j in range(n + 1)]
        prev = a[k][k]
    x = [Fraction(0)] * n
    for i in range(n - 1, -1, -1):
        s = Fraction(a[i][n]) - sum((a[i][j] * x[j] for j in range(i + 1, n)), Fraction(0))
        x[i] = s / a[i][i]
    return x


def _exact_farkas(far: dict[str, Any], exact_scaled: rx.ExactSystem, layout: Layout, multipliers: str,
                  nn: set[int]) -> dict[str, Any]:
    """Turn the solver's float Farkas certificate into an exact one, or say why not.

    Z_k = V_k M_k V_k^T with V_k the (rationalised) eigenvectors of the solver's Z_k for its
    non-negligible eigenvalues; M_k = Lambda_k + Delta_k with the least-norm exact Delta that
    makes sum_k <Z_k, L_k,i> = 0 for every free variable (and every nearly active sign-constrained
    one).  Valid iff every M_k is positive definite and the remaining sign conditions hold --
    all decided in Fractions.  (Then Z_k >= 0, sum tr Z_k > 0: the strict LMIs are infeasible.)
    """
    Zf = {k: np.array(v) for k, v in far["Z"].items()}
    top = max(float(np.linalg.eigvalsh(z)[-1]) for z in Zf.values())
    Vs: dict[str, list[list[Fraction]]] = {}
    lam0: dict[str, list[Fraction]] = {}
    for k, z in Zf.items():
        lam, vec = np.linalg.eigh(z)
        keep = lam > 1e-6 * top
        if keep.any():
            # short rationals keep the exact elimination fast; the repair absorbs the rounding
            Vs[k] = [[Fraction(round(float(x) * 2**20), 2**20) for x in col] for col in vec[:, keep].T]
            lam0[k] = [Fraction(round(float(x) / top * 2**30), 2**30) for x in lam[keep]]
    units = []
    for i in range(layout.ny):
        e = [Fraction(0)] * layout.ny
        e[i] = Fraction(1)
        units.append(exact_blocks(exact_scaled, layout.matrices(e, Fraction(0)), multipliers))
    unknowns = [(k, a, b) for k in Vs for a in range(len(Vs[k])) for b in range(a, len(Vs[k]))]

    def bil(u: list[Fraction], M: rx.Matrix, v: list[Fraction]) -> Fraction:
        return sum((u[r] * M[r][c] * v[c] for r in range(len(u)) for c in range(len(v))), Fraction(0))

    rows = [[(1 if a == b else 2) * bil(Vs[k][a], u[k], Vs[k][b]) for (k, a, b) in unknowns] for u in units]
    m0 = [lam0[k][a] if a == b else Fraction(0) for (k, a, b) in unknowns]
    g0 = [sum((c * m for c, m in zip(r, m0)), Fraction(0)) for r in rows]
    size = max((abs(float(x)) for x in g0), default=0.0) + max(abs(float(c)) for r in rows for c in r) * float(max(m0))
    eq = [i for i in range(len(rows)) if i not in nn or float(g0[i]) > -1e-6 * size]
    ind = _independent_rows([rows[i] for i in eq])
    A = [rows[eq[i]] for i in ind]
    rhs = [-g0[eq[i]] for i in ind]
    delta = [Fraction(0)] * len(unknowns)
    if A:
        # correct only a well-conditioned square subset of the unknowns (QR with column pivoting)
        from scipy.linalg import qr

        _, _, piv = qr(np.array([[float(c) for c in r] for r in A]), pivoting=True, mode="economic")
        cols_sel = sorted(int(c) for c in piv[: len(A)])
        x = _solve_exact([[r[c] for c in cols_sel] for r in A], rhs)
        if x is None:
            return {"verified": False, "reason": "singular correction system"}
        for c, v in zip(cols_sel, x):
            delta[c] = v
    m = [p + q for p, q in zip(m0, delta)]
    g = [sum((c * v for c, v in zip(r, m)), Fraction(0)) for r in rows]
    bad_free = [i for i in range(len(g)) if i not in nn and g[i] != 0]
    bad_nn = [i for i in nn if g[i] > 0]
    if bad_free or bad_nn:
        return {"verified": False, "reason": f"linear conditions not met exactly (free {bad_free}, signed {bad_nn})"}
    ranks: dict[str, int] = {}
    Z_exact: dict[str, list[list[str]]] = {}
    for k in Vs:
        r = len(Vs[k])
        Mk = [[Fraction(0)] * r for _ in range(r)]
        for (kk, a, b), v in zip(unknowns, m):
            if kk == k:
                Mk[a][b] = Mk[b][a] = v
        if not rx.is_positive_definite(Mk).ok:
            return {"verified": False, "reason": f"the repaired M of {k} is not positive definite"}
        ranks[k] = r
        V = [[Vs[k][c][row] for c in range(r)] for row in range(len(Vs[k][0]))]  # columns -> matrix
        Z_exact[k] = [[str(x) for x in row] for row in rx.mat_mul(V, rx.mat_mul(Mk, rx.mat_t(V)))]
    return {"verified": True, "ranks": ranks, "blocks": sorted(ranks), "Z_exact": Z_exact,
            "note": "Z_k = V_k M_k V_k^T with M_k > 0 exactly; sum_k <Z_k, L_k,i> = 0 (free i), <= 0 (signed i), "
            "on the exactly scaled system (a congruence of the original)"}


def _farkas(L: dict[str, np.ndarray], nonneg: tuple[int, ...]) -> dict[str, Any] | None:
    """Z_k >= 0, sum tr Z_k = 1, sum_k <Z_k, L_k,i> = 0 (free i), <= 0 (sign-constrained i)."""
    import cvxpy as cp

    dims = {k: int(round(math.sqrt(v.shape[0]))) for k, v in L.items()}
    Z = {k: cp.Variable((d, d), symmetric=True) for k, d in dims.items()}
    g = sum(L[k].T @ cp.vec(Z[k], order="F") for k in L)
    free = [i for i in range(next(iter(L.values())).shape[1]) if i not in set(nonneg)]
    cons = [Z[k] >> 0 for k in Z] + [sum(cp.trace(Z[k]) for k in Z) == 1]
    if free:
        cons.append(g[free] == 0)
    if nonneg:
        cons.append(g[list(nonneg)] <= 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver="CLARABEL", **CLARABEL_OPTIONS)
    except Exception:  # noqa: BLE001 - a failed dual solve is just "no evidence"
        return None
    if prob.status != "optimal":
        return {"status": prob.status, "verified": False}
    Zv = {k: np.array(z.value) for k, z in Z.items()}
    gv = sum(L[k].T @ Zv[k].reshape(-1, order="F") for k in L)
    res_free = float(np.max(np.abs(gv[free]))) if free else 0.0
    res_nn = float(max(0.0, np.max(gv[list(nonneg)]))) if nonneg else 0.0
    min_eig = min(float(np.linalg.eigvalsh(z)[0]) for z in Zv.values())
    residual = max(res_free, res_nn, max(0.0, -min_eig))
    return {"status": "optimal", "verified": residual < 1e-7, "residual": residual,
            "Z": {k: z.tolist() for k, z in Zv.items()}, "note": "on the scaled system (congruent)"}
