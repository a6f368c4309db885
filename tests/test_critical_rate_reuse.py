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
