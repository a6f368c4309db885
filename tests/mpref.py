"""An independent high-precision reference for "f(t) >= 0 for all t >= 0", f a sum of exponentials.

mpmath at 60 digits: f' evaluated densely (geometric and linear grids spanning every time scale
of the rates), each sign change bracketed and solved with mpmath's findroot (Illinois), the
infimum the least of f(0), f at those roots, and the exact limit.  Shares no code with the
package.  Resolution: a margin whose size is below RESOLUTION times the size of the terms is
treated as undecided by the reference.
"""

from __future__ import annotations

from fractions import Fraction

import mpmath

DPS = 60
RESOLUTION = mpmath.mpf(10) ** -40


def mpq(q: Fraction) -> mpmath.mpf:
    return mpmath.mpf(q.numerator) / q.denominator


def merged(terms: list[tuple[Fraction, Fraction]]) -> list[tuple[Fraction, Fraction]]:
    out: dict[Fraction, Fraction] = {}
    for c, r in terms:
        out[Fraction(r)] = out.get(Fraction(r), Fraction(0)) + Fraction(c)
    return [(c, r) for r, c in sorted(out.items()) if c != 0]


def reference_infimum(terms: list[tuple[Fraction, Fraction]]) -> dict:
    key = tuple(merged(terms))
    if key not in _CACHE:
        _CACHE[key] = _reference_infimum(list(key))
    return _CACHE[key]


_CACHE: dict = {}


def _reference_infimum(terms: list[tuple[Fraction, Fraction]]) -> dict:
    """{'inf': mpf, 't': mpf or None (limit), 'scale': mpf, 'limit': Fraction, 'lead': Fraction}."""
    with mpmath.workdps(DPS):
        t = merged(terms)
        scale = sum(abs(mpq(c)) for c, _ in t) or mpmath.mpf(1)
        limit = sum((c for c, r in t if r == 0), Fraction(0))
        lead = t[0][0] if t else Fraction(0)  # coefficient of the slowest exponential: the sign at infinity
        cs = [(mpq(c), mpq(r)) for c, r in t]

        def f(x):
            return mpmath.fsum(c * mpmath.exp(-r * x) for c, r in cs)

        def fp(x):
            return mpmath.fsum(-r * c * mpmath.exp(-r * x) for c, r in cs)

        rates = [r for _, r in cs if r > 0]
        best, best_t = f(mpmath.mpf(0)), mpmath.mpf(0)
        if rates:
            lo, hi = mpmath.mpf("1e-6") / max(rates), mpmath.mpf(80) / min(rates)
            n = 360
            grid = [mpmath.mpf(0)] + [lo * (hi / lo) ** (mpmath.mpf(k) / n) for k in range(n + 1)]
            grid += [hi * k / 120 for k in range(1, 120)]
            grid = sorted(set(grid))
            vals = [fp(x) for x in grid]
            for a, b, va, vb in zip(grid, grid[1:], vals, vals[1:]):
                if va == 0:
                    cand = [a]
                elif va * vb < 0:
                    cand = [mpmath.findroot(fp, (a, b), solver="illinois", tol=mpmath.mpf(10) ** (-DPS + 5))]
                else:
                    continue
                for x in cand:
                    v = f(x)
                    if v < best:
                        best, best_t = v, x
        lim = mpq(limit)
        if lim < best:
            return {"inf": lim, "t": None, "scale": scale, "limit": limit, "lead": lead}
        return {"inf": best, "t": best_t, "scale": scale, "limit": limit, "lead": lead}


def reference_decision(terms: list[tuple[Fraction, Fraction]], strict: bool) -> str | None:
    """'holds' / 'fails' when the reference resolves it, None inside its resolution."""
    r = reference_infimum(terms)
    inf, scale = r["inf"], r["scale"]
    if r["t"] is None and r["limit"] == 0 and inf == 0:
        # the infimum is the exact limit 0 approached from above (every finite candidate is larger)
        return "holds"
    if inf > RESOLUTION * scale:
        return "holds"
    if inf < -RESOLUTION * scale:
        return "fails"
    return None
