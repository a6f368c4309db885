"""The sweep's per-point gain sets: the cached per-field validation equals a full re-validation.

Adversarial inputs first: values that break a rule (0, negatives, inf, nan, booleans,
strings, out-of-range magnitudes, p0 <= p_inf across a table) must be refused exactly
when ``GainSet.with_updates`` refuses them, and accepted ones must give the same gain set.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppmc_verify.errors import GainSetError
from ppmc_verify.sweep.points import Point, point_gainset
from ppmc_verify.theory.gainset import default_gainset

BAD = [0.0, -1.0, math.inf, -math.inf, math.nan, True, "12", 1e300, 1e-300, None]
GOOD = [1.0, 2.5, 1600.0, 1e5, np.float64(80.0), 7, np.int64(3)]


class _Spec:
    def __init__(self, keys):
        self.keys = tuple(keys)


def _both(base, keys, values):
    spec = _Spec(keys)
    try:
        fast = point_gainset(base, spec, Point(0, tuple(values))).normalised()
    except GainSetError:
        fast = "refused"
    try:
        full = base.with_updates(**dict(zip(keys, values))).normalised()
    except (GainSetError, TypeError, ValueError):
        full = "refused"
    return fast, full


@pytest.mark.parametrize("key", ["controller.k1", "controller.L", "controller.sample_rate", "disturbance.delta0",
                                 "disturbance.delta1"])
def test_single_field_matches_full_validation(key: str) -> None:
    base = default_gainset()
    for v in BAD + GOOD + [2e6]:
        for _ in range(2):  # the second time from the cache
            fast, full = _both(base, [key], [v])
            assert fast == full, (key, v)


def test_two_fields_and_cross_field_rules() -> None:
    base = default_gainset()
    rng = np.random.default_rng(5)
    pool = BAD + GOOD
    for _ in range(60):
        a, b = pool[rng.integers(len(pool))], pool[rng.integers(len(pool))]
        fast, full = _both(base, ["controller.k1", "controller.k2"], [a, b])
        assert fast == full, (a, b)
    # p0 > p_inf is a rule across two fields of one table: never decided field by field
    assert _both(base, ["performance.p1.p0"], [0.05]) == ("refused", "refused")
    fast, full = _both(base, ["performance.p1.p0", "performance.p1.p_inf"], [0.3, 0.2])
    assert fast == full != "refused"
