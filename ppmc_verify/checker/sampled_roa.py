"""Check the region of attraction of a ``kind = "sampled"`` certificate: the escape-set level (issue 23).

The base check (:func:`ppmc_verify.checker.discrete.check`) proves, on the box ``|z_i| <= R_i``,
V_c' (z+) < V_c(z) along every transition (with a margin ~ |z/R|^2) and V_c >= q |z/R|^2 on
every cell.  Its own region of attraction {V <= q} lies in the Euclidean unit ball of z/R.  The
block ``sampled.roa`` claims a larger one:

* **escape level** gamma: V_c(z) > gamma on every *escape set* X_{c,k,s} = {z in cell c, z in the
  box, s (Phi_c zbar)_k > R_k for some Phi within the enclosure} -- the box points of cell c whose
  image leaves the box through face (k, s).  With zhat = z / R, |(Phi - Phitilde)^ zhatbar|_k <=
  rho_k = sum_j rhat_kj on the box, so X lies in {g >= 0}, g = s Phitilde^_k zhatbar - (1 - rho_k).
  Proved by an S-procedure ``P_c - gamma e e^T - G^T U G > 0`` (exact LDL^T), U >= 0 entrywise,
  G = [Ehat_c; the 2n box rows 1 -+ zhat_j; g] (so V_c - gamma >= (G zbar)^T U (G zbar) >= 0 on X), or
  by Farkas multipliers lambda >= 0 with ``w_n + sum_j |w_j| < 0`` for w = lambda^T G (X is empty);
* **inner box** ``|z_i| <= b_i`` (b_i <= R_i): V_c(z) < gamma on the inner box in cell c, for every
  cell: ``gamma e e^T - P_c - G^T U G > 0`` with G = [Ehat_c; b_j/R_j -+ zhat_j], or Farkas
  (``w_n + sum_j (b_j/R_j) |w_j| < 0``: the inner box misses cell c).

Conclusion: S = {z in the box : V_c(z) <= gamma for a cell c containing z} is positively
invariant (no point of S escapes, by the level; its image decreases V, by the base check) and
every trajectory from S converges to z = 0 (V decreases by at least a multiple of |z/R|^2 and is
>= 0); the inner box lies in S.  Only the standard library; imports only checker modules.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from ppmc_verify.checker.discrete import check as check_base
from ppmc_verify.checker.discrete import sampled_map
from ppmc_verify.checker.exact import ONE, ZERO, Matrix, fmt, is_positive_definite, mat_t
from ppmc_verify.checker.parse import fmatrix, frac
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.errors import CertificateFormatError

COVERS_ROA = ("every state of the box with V <= roa.level (in particular every state of roa.inner_box) stays in the "
              "box and converges to the origin (the sampled loop on the asymptotic envelope, reference at rest, no load)")


def _mm(a: Matrix, b: Matrix) -> Matrix:
    bt = mat_t(b)
    return [[sum((x * y for x, y in zip(r, c)), ZERO) for c in bt] for r in a]


def _vec(raw: Any, where: str, size: int) -> list[Fraction]:
    if not isinstance(raw, list) or len(raw) != size:
        raise CertificateFormatError(f"{where}: must be a list of {size} numbers")
    return [frac(x, f"{where}[{i}]") for i, x in enumerate(raw)]


def _sq(raw: Any, where: str, size: int) -> Matrix:
    m = fmatrix(raw, where, max_rows=64, max_cols=64)
    if len(m) != size or any(len(r) != size for r in m):
        raise CertificateFormatError(f"{where}: must be {size} x {size}")
    return m


def _s_procedure(rec: Recorder, label: str, entry: dict[str, Any], base: Matrix, G: Matrix, beta: list[Fraction],
                 what: str) -> None:
    """``base - G^T U G > 0`` (kind lmi) or the Farkas emptiness of {G zbar >= 0, |zhat_j| <= beta_j} (infeasible)."""
    n = len(beta)
    if entry.get("kind") == "infeasible":
        lam = _vec(entry.get("lambda"), f"{label} lambda", len(G))
        w = [sum((lam[a] * G[a][c] for a in range(len(G))), ZERO) for c in range(n + 1)]
        bound = w[n] + sum((beta[j] * abs(w[j]) for j in range(n)), ZERO)
        ok = all(x >= 0 for x in lam) and bound < 0
        rec(label, ok, f"empty: Farkas bound {float(bound):.4g} < 0" if ok else
            f"Farkas bound {float(bound):.4g} (must be < 0, multipliers >= 0)")
        return
    if entry.get("kind") != "lmi":
        raise CertificateFormatError(f"{label}: kind must be 'lmi' or 'infeasible'")
    U = _sq(entry.get("U"), f"{label} U", len(G))
    if not (all(U[i][j] == U[j][i] for i in range(len(U)) for j in range(len(U))) and all(x >= 0 for r in U for x in r)):
        rec(label, False, "U must be symmetric with entries >= 0")
        return
    GUG = _mm(_mm(mat_t(G), U), G)
    M = [[base[i][j] - GUG[i][j] for j in range(n + 1)] for i in range(n + 1)]
    pd = is_positive_definite(M)
    rec(label, pd.ok, what if pd.ok else f"pivot {pd.pivot} = {float(pd.value):.4g} <= 0", None,
        None if pd.ok else [fmt(x) for x in pd.witness])


def escape_row(Phibar: Matrix, radius: Fraction, S: list[Fraction], k: int, s: int) -> list[Fraction]:
    """The row g of the escape set X_{c,k,s} in zhatbar = (z/R, 1): ``g = s Phitilde^_k - (1 - rho_k) e_n``, with
    Phitilde^ = D^-1 Phitilde D (D = diag(R, 1) = diag(``S``)) and rho_k = sum_j radius S_j / S_k, the bound of the
    enclosure's spread in row k on the box (module docstring): X lies in {g zhatbar >= 0}."""
    n = len(S) - 1
    g = [s * Phibar[k][j] * S[j] / S[k] for j in range(n + 1)]
    g[n] -= ONE - sum((radius * S[j] / S[k] for j in range(n + 1)), ZERO)
    return g


def check_roa(cert: dict[str, Any], variables: dict[str, Matrix], margins: dict[str, Fraction]) -> CheckResult:
    """The base check, then every hypothesis of the ``sampled.roa`` claim (module docstring), exactly."""
    base = check_base(cert, variables, margins)
    rec = Recorder()
    for c in base.checks:
        rec(c.name, c.passed, c.detail)
    blk = cert["sampled"]
    roa = blk.get("roa")
    if not isinstance(roa, dict):
        raise CertificateFormatError("certificate: sampled.roa must be an object (level, escape, inner_box)")
    names, cells, _ = sampled_map(cert["gainset"], blk["options"])
    n, N = len(names), len(names) + 1
    R = _vec(blk.get("half_widths"), "sampled.half_widths", n)
    S = R + [ONE]
    gamma = frac(roa.get("level"), "sampled.roa.level")
    rec("roa level > 0", gamma > 0, f"gamma = {float(gamma):.4g}")
    Ehat = [[[row[j] * S[j] for j in range(N)] for row in cell.rows] for cell in cells]
    box = [[(-ONE if c == m else ZERO) for c in range(n)] + [ONE] for m in range(n)] + \
        [[(ONE if c == m else ZERO) for c in range(n)] + [ONE] for m in range(n)]
    eN = [[(ONE if i == j == n else ZERO) for j in range(N)] for i in range(N)]
    P = [variables[f"P{c}"] for c in range(len(cells))]
    ones = [ONE] * n
    # escape sets: every (cell, coordinate, side) needs a proof
    esc = roa.get("escape")
    if not isinstance(esc, list):
        raise CertificateFormatError("certificate: sampled.roa.escape must be a list")
    seen: dict[tuple[int, int, int], dict[str, Any]] = {}
    for k, e in enumerate(esc):
        key = (e.get("cell"), e.get("coord"), e.get("side")) if isinstance(e, dict) else None
        if key is None or not (isinstance(key[0], int) and 0 <= key[0] < len(cells) and isinstance(key[1], int) and
                               0 <= key[1] < n and key[2] in (1, -1)) or key in seen:
            raise CertificateFormatError(f"certificate: sampled.roa.escape[{k}]: needs integer cell, coord and side "
                                         "+1 or -1, each triple once")
        seen[key] = e
    missing = [(c, k, s) for c in range(len(cells)) for k in range(n) for s in (1, -1) if (c, k, s) not in seen]
    rec("escape sets listed", not missing, "every (cell, coordinate, side) has a proof" if not missing else
        f"escape set {missing[0]} has none")
    for (c, k, s), e in sorted(seen.items()):
        M = fmatrix(blk["cells"][c]["Phibar"], f"sampled.cells[{c}].Phibar", max_rows=32, max_cols=32)
        r = frac(blk["cells"][c]["radius"], f"sampled.cells[{c}].radius")
        G = Ehat[c] + box + [escape_row(M, r, S, k, s)]
        lhs = [[P[c][i][j] - gamma * eN[i][j] for j in range(N)] for i in range(N)]
        _s_procedure(rec, f"escape[{cells[c].name}, {names[k]} {'+' if s > 0 else '-'}]", e, lhs, G, ones,
                     f"V > gamma where the image leaves |{names[k]}| <= R")
    # inner box
    ib = roa.get("inner_box")
    if not isinstance(ib, dict):
        raise CertificateFormatError("certificate: sampled.roa.inner_box must be an object")
    b = _vec(ib.get("half_widths"), "sampled.roa.inner_box.half_widths", n)
    beta = [b[j] / R[j] for j in range(n)]
    rec("inner box in the box", all(0 < x <= 1 for x in beta), "0 < b_i <= R_i")
    per = ib.get("cells")
    if not isinstance(per, list) or len(per) != len(cells):
        raise CertificateFormatError(f"certificate: sampled.roa.inner_box.cells must list the {len(cells)} cells")
    inner = [[(-ONE if c == m else ZERO) for c in range(n)] + [beta[m]] for m in range(n)] + \
        [[(ONE if c == m else ZERO) for c in range(n)] + [beta[m]] for m in range(n)]
    for c, e in enumerate(per):
        if not isinstance(e, dict):
            raise CertificateFormatError(f"certificate: sampled.roa.inner_box.cells[{c}] must be an object")
        lhs = [[gamma * eN[i][j] - P[c][i][j] for j in range(N)] for i in range(N)]
        _s_procedure(rec, f"inner[{cells[c].name}]", e, lhs, Ehat[c] + inner, beta, "V < gamma on the inner box")
    return rec.result(kind="sampled", subject=base.subject, sha256=base.sha256, covers=COVERS_ROA,
                      notes=base.notes + (f"roa.level gamma = {float(gamma):.4g}", "inner box: " + ", ".join(
                          f"|{names[j]}| <= {float(b[j]):.4g}" for j in range(n))))


__all__ = ["check_roa", "COVERS_ROA"]
