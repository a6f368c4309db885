"""What the critical-rate bisection (issue 24) reuses or defers, against the plain path it replaces.

References: the eager path of the same function (every box derived first) with the synthesis replaced by a
stand-in whose verdict depends on the box only, so the order of the boxes tried is compared exactly.
"""

from __future__ import annotations

import pytest

import ppmc_verify.lmi.discrete as ld
from ppmc_verify.lmi.discrete import DiscreteSynthesis, synthesize_sampled
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.implementation import options_for


@pytest.fixture(scope="module")
def pwa():
    gs = default_gainset()
    return build_sampled_pwa(gs, options_for(gs, velocity="exact", delay=0.0))


def _stand_in(monkeypatch, good: set[str], inaccurate: set[str] = frozenset()):
    """synthesize_on_box -> holds on the boxes in ``good`` (by the default box's x2 half width: reach boxes are
    smaller), solver status 'optimal_inaccurate' on ``inaccurate``; reached_states counted."""
    tried, reach_calls = [], []
    default = None

    def fake_on_box(p, *, half_widths, solver="CLARABEL", **kw):
        nonlocal default
        default = default or ld.default_half_widths(p)
        label = "default" if half_widths == default else f"reach x{half_widths['x2'] / 1e-3:g}"
        tried.append((label, solver))
        ok = label in good
        return DiscreteSynthesis(status=Status.HOLDS if ok else Status.NOT_ESTABLISHED, message=label, variant="pwq",
                                 half_widths=tuple(half_widths.values()), margin=1.0 if ok else -1.0,
                                 solver_status="optimal_inaccurate" if label in inaccurate else "optimal")

    def fake_reach(p, **kw):
        reach_calls.append(1)
        return {s: 1e-3 for s in p.states}  # every reach box inside the default one, labels by x2 = k * 1e-3

    monkeypatch.setattr(ld, "synthesize_on_box", fake_on_box)
    monkeypatch.setattr(ld, "reached_states", fake_reach)
    return tried, reach_calls


@pytest.mark.parametrize("good,inaccurate", [({"default"}, set()), ({"reach x4"}, set()), (set(), set()),
                                             (set(), {"default", "reach x8"}), ({"reach x2"}, {"default"})])
@pytest.mark.parametrize("prefer", [None, "default"])
def test_lazy_boxes_try_the_same_boxes_in_the_same_order(pwa, monkeypatch, good, inaccurate, prefer):
    tried, reach = _stand_in(monkeypatch, good, inaccurate)
    eager = synthesize_sampled(pwa, gainset=None, phase2=False, prefer_box=prefer)
    eager_tried, eager_reach = list(tried), len(reach)
    tried.clear(), reach.clear()
    lazy = synthesize_sampled(pwa, gainset=None, phase2=False, prefer_box=prefer, lazy_boxes=True)
    assert tried == eager_tried and eager_reach == 1
    assert (lazy.success, lazy.box, lazy.message, lazy.boxes_tried) == (eager.success, eager.box, eager.message,
                                                                         eager.boxes_tried)
    # the reached states only when the default box did not carry the certificate
    assert len(reach) == (0 if "default" in good else 1)
    if not lazy.success:
        assert lazy.interpretation == eager.interpretation


def test_a_preferred_reach_box_derives_the_boxes_first(pwa, monkeypatch):
    tried, reach = _stand_in(monkeypatch, {"reach x8"})
    syn = synthesize_sampled(pwa, gainset=None, phase2=False, prefer_box="reach x8", lazy_boxes=True)
    assert syn.success and syn.box == "reach x8" and tried == [("reach x8", "CLARABEL")] and len(reach) == 1


def test_envelope_profiles_equal_the_plain_loops():
    """The envelope search's sparse slope rows and its rounding of a profile (parsed once per slope, held values
    copied) against the dense matrix and the plain per-knot loop they replace (issue 24)."""
    from fractions import Fraction

    import numpy as np

    from ppmc_verify.sampled.envelope import _lp_profile, _ramp_profile, _rational_profile, _slope_rows

    for N in (1, 2, 7):
        dense = np.zeros((2 * N, N))
        for k in range(N):
            if k > 0:
                dense[2 * k, k - 1], dense[2 * k + 1, k - 1] = -1.0, 1.0
            dense[2 * k, k], dense[2 * k + 1, k] = 1.0, -1.0
        assert np.array_equal(_slope_rows(N).toarray(), dense)

    def plain(a, h, d0, d1):
        out, smax = [Fraction(0)], d1 * h
        for k in range(1, len(a)):
            step = max(-smax, min(smax, Fraction(f"{float(a[k] - a[k - 1]):.7g}")))
            out.append(max(-d0, min(d0, out[-1] + step)))
        return tuple(out)

    h, d0, d1 = Fraction(1, 1000), Fraction(8000), Fraction(12000)
    rng = np.random.default_rng(5)
    phi0 = np.diag([0.9, 0.5, 0.2])
    D = rng.normal(size=(3, 2))
    profiles = [_ramp_profile(40, 1e-3, 8000.0, 12000.0, s) for s in (1, -1)]
    profiles += [_lp_profile(phi0, D, 30, 1e-3, 8000.0, 12000.0, s) for s in (1, -1)]
    profiles += [np.cumsum(rng.choice([-12.0, 0.0, 12.0, 3.3], size=60)) * (rng.uniform() + 0.5) for _ in range(5)]
    profiles += [np.cumsum(rng.normal(0.0, 0.3, size=40)), np.cumsum(rng.choice([0.0, 1e-7, -2e-3], size=40))]
    for a in profiles:
        a = np.concatenate([a, np.full(len(a), a[-1])])  # held, as the search does
        assert _rational_profile(a, h, d0, d1) == plain(a, h, d0, d1)


def test_the_kept_exact_map_is_the_fresh_one_for_its_key_only():
    """The writer's kept re-derivation (one per rate for the verifiers and every box) equals the checker's fresh
    one for the same gain set and options, and a changed gain set or rate is derived anew, never served stale."""
    import copy

    from ppmc_verify.checker.discrete import sampled_map
    from ppmc_verify.lmi.discrete import exact_sampled_map

    def plain(m):
        return [(c.name, c.rows, [[(x.lo, x.hi) for x in r] for r in c.Phibar]) for c in m[1]], m[2]

    gs = default_gainset()
    g, o = gs.normalised(), options_for(gs, velocity="exact", delay=0.0).to_dict()
    first = exact_sampled_map(g, o)
    assert exact_sampled_map(copy.deepcopy(g), dict(o)) is first  # the same content: kept
    assert plain(first) == plain(sampled_map(g, o))
    o2 = dict(o, rate_hz=1234.5)
    assert plain(exact_sampled_map(g, o2)) == plain(sampled_map(g, o2)) != plain(first)
    g2 = copy.deepcopy(g)
    g2["plant"]["B"] = 2.6e-3
    assert plain(exact_sampled_map(g2, o)) == plain(sampled_map(g2, o)) != plain(first)


def test_certificate_numbers_are_on_the_dyadic_grids():
    """The writer's rounding (issue 24): variables and multipliers on 2^-Q_BITS, the stored map on 2^-MAP_BITS where
    its midpoint needs more (small rationals stay exact); each within half a grid step of what it rounds."""
    from fractions import Fraction

    from ppmc_verify.lmi.discrete import MAP_BITS, Q_BITS, to_grid, to_q

    for x in (0.0, 1.0, -0.3, 1e-30, 0.7142857142857143, -2.5e-19, 3.0e-25):
        q = to_q(x)
        assert (1 << Q_BITS) % q.denominator == 0 and abs(q - Fraction(x)) <= Fraction(1, 1 << (Q_BITS + 1))
    assert to_q(0.123456, 10**6) == Fraction(123456, 10**6)  # an explicit denominator bound: the decimal rule
    third = Fraction(1, 3)
    assert to_grid(third) == third  # small denominators stay exact
    big = Fraction(1, 3) + Fraction(1, 7**60)
    g = to_grid(big)
    assert (1 << MAP_BITS) % g.denominator == 0 and abs(g - big) <= Fraction(1, 1 << (MAP_BITS + 1)) and g != big
