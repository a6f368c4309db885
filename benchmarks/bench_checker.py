"""Benchmark of the trusted checker: check time vs state dimension n and digits per entry, up to the
documented limits, side by side with naive references (ratios, no assertions).

Run:  python benchmarks/bench_checker.py [--quick]

Cases (every certificate is *valid*, so the checker does all its work):

* "orthants": n-dimensional PWA system, MAX_MODES modes = the sign orthants of the first
  log2(MAX_MODES) coordinates, MAX_ROWS region rows per mode (the orthant's sign rows plus implied
  combinations), x' = -x, V = |x|^2_T; entries scaled to D digits.  Exercises cover, every pairwise
  face, sliding and the LMIs.
* "ppmc": the paper's PPMC certificate with every variable and margin scaled by 10^(D - 20).

References, in the same run:
* PD test: LDL^T (the checker) vs Sylvester's criterion by exact determinants of all n leading
  minors (Fraction Gaussian elimination per minor).
* polyhedral part: the checker's cover + faces (phase-I simplex with verified certificates) vs
  the same questions asked by Fourier-Motzkin elimination (feasibility of each cone with strict rows).
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import sys
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ppmc_verify.checker import core as ck  # noqa: E402
from ppmc_verify.checker.parse import MAX_DIGITS, MAX_MODES, MAX_N, MAX_ROWS  # noqa: E402

CLOCK = time.process_time


def big(D: int, k: int = 1) -> str:
    """A positive rational with D-digit numerator and denominator (close to 1 + k/10)."""
    den = 10 ** (D - 1) + 7
    return f"{den + k * den // 10}/{den}"


def orthant_cert(n: int, D: int) -> dict:
    k = max(1, min(n, (MAX_MODES - 1).bit_length()))
    modes = []
    q = Fraction(big(D))
    for signs in itertools.product((1, -1), repeat=k):
        rows = [[str(q * s) if c == i else "0" for c in range(n)] for i, s in enumerate(signs)]
        # implied rows (sums of two sign rows) up to MAX_ROWS
        for a, b in itertools.combinations(range(k), 2):
            if len(rows) >= MAX_ROWS:
                break
            rows.append([str(q * signs[a]) if c == a else str(q * signs[b]) if c == b else "0" for c in range(n)])
        modes.append({"name": "o" + "".join("+" if s > 0 else "-" for s in signs), "A": [[str(-q) if i == j else "0"
                      for j in range(n)] for i in range(n)], "F": [[int(i == j) for j in range(n)] for i in range(n)],
                      "E": rows, "S": None})
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": f"orthants-{n}", "n": n, "modes": modes}
    t = Fraction(big(D, 3))
    T = [[str(t) if i == j else "0" for j in range(n)] for i in range(n)]
    variables = {"T": T}
    margins = {}
    for j, m in enumerate(modes):
        r = len(m["E"])
        variables[f"U{j}"] = [["0"] * r for _ in range(r)]
        variables[f"W{j}"] = [["0"] * r for _ in range(r)]
        margins[f"positivity[{m['name']}]"] = str(t / 2)
        margins[f"decrease[{m['name']}]"] = "2"
    return {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": s, "system_sha256": ck.system_sha256(ck.pwa_system(s)), "variant": "nonneg",
            "multipliers": "nonneg", "scaling": None, "variables": variables, "variables_float": {}, "margins": margins,
            "solver": {}, "tool": {}}


def ppmc_cert(D: int) -> dict:
    d = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
    sc = Fraction(10) ** max(0, D - 20)
    d["variables"] = {k: [[str(Fraction(x) * sc) for x in r] for r in M] for k, M in d["variables"].items()}
    d["margins"] = {k: str(Fraction(m) * sc) for k, m in d["margins"].items()}
    return d


def timed(fn, reps: int = 1) -> float:
    best = float("inf")
    for _ in range(reps):
        t0 = CLOCK()
        fn()
        best = min(best, CLOCK() - t0)
    return best


def minors_pd(M) -> bool:
    """Naive reference: every leading principal minor > 0, each by its own exact elimination."""
    for k in range(1, len(M) + 1):
        A = [list(r[:k]) for r in M[:k]]
        det = Fraction(1)
        for c in range(k):
            p = next((i for i in range(c, k) if A[i][c] != 0), None)
            if p is None:
                return False
            if p != c:
                A[c], A[p] = A[p], A[c]
                det = -det
            det *= A[c][c]
            for i in range(c + 1, k):
                f = A[i][c] / A[c][c]
                A[i] = [x - f * y for x, y in zip(A[i], A[c])]
        if det <= 0:
            return False
    return True


def fm_feasible(G, H, n) -> bool:
    """Naive reference: is {G x >= 0, H x > 0} nonempty? Fourier-Motzkin elimination of every variable."""
    rows = [(list(g), False) for g in G] + [(list(h), True) for h in H]
    for v in range(n):
        pos = [r for r in rows if r[0][v] > 0]
        neg = [r for r in rows if r[0][v] < 0]
        rows = [r for r in rows if r[0][v] == 0]
        for (p, sp), (q, sq) in itertools.product(pos, neg):
            a, b = p[v], -q[v]
            rows.append(([b * x + a * y for x, y in zip(p, q)], sp or sq))
        if len(rows) > 200000:
            raise RuntimeError("Fourier-Motzkin blow-up")
    return not any(strict for _, strict in rows)  # all coefficients 0: 0 > 0 is false for strict rows


def edges() -> None:
    """Issue 21: the inputs that hung or crashed, checked in process (CPU s); the sampled certificate is written
    by ``certify --sampled`` (paper gain set, 1 kHz) into a temporary directory first."""
    import subprocess
    import tempfile

    from ppmc_verify.errors import CertificateFormatError

    tmp = Path(tempfile.mkdtemp())
    cert = tmp / "s.json"
    subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "certify", "--sampled", "--no-validate", "-o", str(cert)],
                   check=True, capture_output=True, cwd=tmp, env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    base = json.loads(cert.read_text())

    def run(label: str, data: dict) -> None:
        t0 = CLOCK()
        try:
            out = ck.check_certificate(data).message[:60]
        except CertificateFormatError as exc:
            out = f"refused (exit 2): {str(exc)[:60]}"
        print(f"| {label} | {CLOCK() - t0:.3f} | {out} |", flush=True)

    print("\n| edge input (issue 21) | check (CPU s) | answer |")
    print("|---|---|---|")
    run("sampled, paper gain set, 1 kHz (genuine)", base)
    for label, rate in (("rate_hz = 1/8", "1/8"), ("rate_hz = 100-digit rational (0.075 Hz)",
                                                    "1" + "3" * 98 + "/" + "1" + "7" * 99)):
        d = copy.deepcopy(base)
        d["sampled"]["options"].update(rate_hz=rate, observer_discretisation="exact-hold")
        run(f"sampled, {label}, exact-hold observer", d)
    n = MAX_N
    vals = [1e300, -1e-300, 3e299, 7e-301]
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "floats", "n": n,
         "modes": [{"name": f"m{k}", "A": [[vals[(i + j + k) % 4] for j in range(n)] for i in range(n)],
                    "F": [[float(i == j) for j in range(n)] for i in range(n)],
                    "E": [[vals[(i * j + k) % 4] for j in range(n)] for i in range(MAX_ROWS)]} for k in range(MAX_MODES)]}
    run("PWA at the limits (n = 8, 16 modes x 16 rows), JSON floats 1e+-300",
        orthant_cert(2, 10) | {"system": s, "system_sha256": "x"})
    from ppmc_verify.theory.bundle import FORMAT  # noqa: F401 - only to show the bundle format exists

    def gs_mut(d: dict, dotted: str, v: Any) -> dict:
        d = copy.deepcopy(d)
        node = d["gainset"]
        *path, last = dotted.split(".")
        for k in path:
            node = node[k]
        node[last] = v
        d["gainset_sha256"] = ck.gainset_sha256(d["gainset"])
        return d

    paper = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
    for dotted, v in (("controller.L", 0), ("controller.L", 1e40), ("performance.p1.a", 5e-324)):
        run(f"ppmc certificate, gainset.{dotted} = {v}", gs_mut(paper, dotted, v))
        run(f"sampled certificate, gainset.{dotted} = {v}", gs_mut(base, dotted, v))
    # corners of the gain-set domain: the checker's decider answers (a verdict or not established)
    from ppmc_verify.checker.conditions import check_gainset_conditions

    for dotted, v in (("controller.L", 1e12), ("controller.L", 1e-12), ("performance.p1.a", 1e-12),
                      ("performance.p1.a", 1e12), ("controller.k1", 1e12), ("performance.p1.p0", 1e12),
                      ("disturbance.delta1", 1e12), ("controller.l1", 1e-12)):
        g = gs_mut(paper, dotted, v)["gainset"]
        t0 = CLOCK()
        try:
            c = check_gainset_conditions(g)
            out = ", ".join(f"{r.key} {r.status.value}" for r in c.rows)
        except CertificateFormatError as exc:
            out = f"refused (exit 2): {str(exc)[:60]}"
        print(f"| gain conditions, gainset.{dotted} = {v:g} | {CLOCK() - t0:.3f} | {out[:90]} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--edges", action="store_true", help="only the issue-21 edge inputs")
    args = ap.parse_args()
    if args.edges:
        edges()
        return
    print(f"limits: n <= {MAX_N}, modes <= {MAX_MODES}, rows <= {MAX_ROWS}, digits <= {MAX_DIGITS}")
    ns = [2, 4, MAX_N] if args.quick else [2, 3, 4, 6, MAX_N]
    Ds = [10, MAX_DIGITS] if args.quick else [10, 30, MAX_DIGITS // 2, MAX_DIGITS]
    print("\n| certificate | n | digits | bytes | check (CPU s) | valid |")
    print("|---|---|---|---|---|---|")
    for D in Ds:
        c = ppmc_cert(D)
        t = timed(lambda: ck.check_certificate(c))
        print(f"| ppmc (paper, scaled) | 3 | {D} | {len(json.dumps(c))} | {t:.3f} | {ck.check_certificate(c).success} |")
    for n in ns:
        for D in Ds:
            c = orthant_cert(n, D)
            t0 = CLOCK()
            res = ck.check_certificate(c)
            t = CLOCK() - t0
            print(f"| orthants, {len(c['system']['modes'])} modes x {len(c['system']['modes'][0]['E'])} rows | {n} | {D} "
                  f"| {len(json.dumps(c))} | {t:.3f} | {res.success} |", flush=True)
    print("\n| reference comparison | tool | naive | ratio |")
    print("|---|---|---|---|")
    for n, D in ((MAX_N, 10), (MAX_N, MAX_DIGITS)):
        q = Fraction(big(D))
        M = [[q * (n + 1) if i == j else q / (1 + i + j) for j in range(n)] for i in range(n)]
        t_ldl = timed(lambda: ck.is_positive_definite(M), 3)
        t_min = timed(lambda: minors_pd(M), 3)
        print(f"| PD test {n}x{n}, {D} digits: LDL^T vs all leading minors | {t_ldl * 1e3:.2f} ms | "
              f"{t_min * 1e3:.2f} ms | {t_min / t_ldl:.1f} x |")
    from ppmc_verify.checker.lp import reset_budget
    from ppmc_verify.checker.polyhedra import cone_point
    import random

    rng = random.Random(1)
    for n, m in ((3, 8), (4, 10), (5, 12), (MAX_N, 16)):
        # dense random cone rows (one strict): FM's pairwise combinations grow doubly exponentially
        G = [[Fraction(rng.randint(-9, 9)) for _ in range(n)] for _ in range(m)]
        H = [[Fraction(rng.randint(-9, 9)) for _ in range(n)]]
        reset_budget()
        t_lp = timed(lambda: cone_point(G, H, n), 3)
        try:
            t0 = CLOCK()
            fm_feasible(G, H, n)
            t_fm = CLOCK() - t0
            fm, ratio = f"{t_fm * 1e3:.1f} ms", f"{t_fm / t_lp:.1f} x"
        except RuntimeError:
            fm, ratio = "blow-up (> 2e5 rows)", "> 1"
        print(f"| one cone question, n = {n}, {m} dense rows: simplex + verified certificate vs Fourier-Motzkin | "
              f"{t_lp * 1e3:.1f} ms | {fm} | {ratio} |", flush=True)
    # hostile: many random regions that do not cover R^n -> the exact subtraction until the work limit
    n = MAX_N
    modes = [{"name": f"r{k}", "A": [[-int(i == j) for j in range(n)] for i in range(n)],
              "F": [[int(i == j) for j in range(n)] for i in range(n)],
              "E": [[rng.randint(-9, 9) for _ in range(n)] for _ in range(MAX_ROWS)], "S": None}
             for k in range(MAX_MODES)]
    s = {"format": "ppmc-verify/pwa", "version": 1, "name": "hostile", "n": n, "modes": modes}
    c = orthant_cert(2, 10) | {"system": s, "system_sha256": ck.system_sha256(ck.pwa_system(s))}
    t0 = CLOCK()
    try:
        res = ck.check_certificate(c)
        outcome = f"{res.verdict} ({res.failing})"
    except Exception as exc:  # the work limit: a one-line refusal
        outcome = f"refused: {str(exc)[:60]}"
    print(f"\nhostile: {MAX_MODES} random regions x {MAX_ROWS} rows in R^{n}: {outcome} after {CLOCK() - t0:.1f} s CPU")

if __name__ == "__main__":
    main()
