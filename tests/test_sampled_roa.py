"""The region of attraction of a sampled-data certificate (issue 23): escape-set level and inner box.

Adversarial first: a raised level, an enlarged inner box, a missing escape set and a false emptiness
claim must be rejected by the exact check (checker/sampled_roa.py).  Independent reference: the float map
iterated from dense random samples of the claimed sets (they must stay in the box and converge).
"""

from __future__ import annotations

import copy
from fractions import Fraction

import numpy as np
import pytest

from ppmc_verify.checker.dispatch import validate_schema
from ppmc_verify.checker.sampled_roa import check_roa
from ppmc_verify.lmi.discrete import reached_states, synthesize_sampled
from ppmc_verify.lmi.discrete_roa import region_of_attraction
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.implementation import options_for


@pytest.fixture(scope="module")
def own():
    gs = default_gainset()
    P = build_sampled_pwa(gs, options_for(gs))
    syn = synthesize_sampled(P, gainset=gs, phase2=False)
    assert syn.success, syn.message
    shape = dict(reached_states(P), x1=gs.performance.p1.p_inf)
    roa, cert = region_of_attraction(syn.certificate, P, shape)
    assert roa.success and cert is not None, roa.message
    return gs, P, roa, cert


def _check(cert):
    v, m = validate_schema(cert)
    return check_roa(cert, v, m)


def test_own_options_region_of_attraction_covers_the_envelope(own):
    """Issue 23's goal: the checked region contains |e| <= p_inf with the velocities and observer states the loop
    reaches there (was 2.8 % of the envelope)."""
    gs, P, roa, cert = own
    assert _check(copy.deepcopy(cert)).success
    assert roa.envelope_fraction == 1.0 and roa.scale >= 1.0
    assert roa.inner_box["x1"] >= gs.performance.p1.p_inf
    for s, v in reached_states(P).items():
        assert roa.inner_box[s] >= v


def test_raised_level_is_rejected(own):
    cert = copy.deepcopy(own[3])
    cert["sampled"]["roa"]["level"] = str(Fraction(cert["sampled"]["roa"]["level"]) * 4)
    res = _check(cert)
    assert not res.success and res.failing.startswith("escape[")


def test_inner_box_outside_the_box_is_rejected(own):
    cert = copy.deepcopy(own[3])
    R = cert["sampled"]["half_widths"]
    cert["sampled"]["roa"]["inner_box"]["half_widths"][1] = str(Fraction(R[1]) * 2)
    res = _check(cert)
    assert not res.success and res.failing == "inner box in the box"


def test_inner_box_beyond_the_level_is_rejected(own):
    """The inner box grown 3x in the velocity (still inside the box): V exceeds the level there."""
    cert = copy.deepcopy(own[3])
    ib = cert["sampled"]["roa"]["inner_box"]["half_widths"]
    R = [Fraction(r) for r in cert["sampled"]["half_widths"]]
    ib[1] = str(min(R[1], Fraction(ib[1]) * 30))
    res = _check(cert)
    assert not res.success and res.failing.startswith("inner["), res.message


def test_missing_escape_set_and_false_emptiness_are_rejected(own):
    cert = copy.deepcopy(own[3])
    esc = cert["sampled"]["roa"]["escape"]
    k = next(i for i, e in enumerate(esc) if e["kind"] == "lmi")
    dropped = copy.deepcopy(cert)
    del dropped["sampled"]["roa"]["escape"][k]
    res = _check(dropped)
    assert not res.success and res.failing == "escape sets listed"
    fake = copy.deepcopy(cert)
    e = fake["sampled"]["roa"]["escape"][k]
    nrows = len(e["U"])
    fake["sampled"]["roa"]["escape"][k] = {"cell": e["cell"], "coord": e["coord"], "side": e["side"],
                                           "kind": "infeasible", "lambda": ["1"] * nrows}
    res = _check(fake)
    assert not res.success and res.failing.startswith("escape[")


def test_claimed_sets_against_the_float_map(own):
    """Dense random samples: the inner box lies in {V <= level}; every sample of the box with V <= level maps into
    the box; trajectories from the inner box stay in the box and converge."""
    gs, P, roa, cert = own
    blk = cert["sampled"]
    R = np.array([float(Fraction(x)) for x in blk["half_widths"]])
    b = np.array([roa.inner_box[s] for s in blk["states"]])
    Pc = [np.array([[float(Fraction(x)) for x in r] for r in cert["variables"][f"P{c}"]]) for c in range(9)]
    lvl = float(Fraction(blk["roa"]["level"]))
    rng = np.random.default_rng(7)

    def V(Z):
        C = P.cells_of(Z)
        Zb = np.hstack([Z / R, np.ones((len(Z), 1))])
        return np.einsum("ni,nij,nj->n", Zb, np.stack(Pc)[C], Zb)

    Zi = rng.uniform(-1, 1, (4000, len(R))) * b
    assert np.all(V(Zi) <= lvl)
    Zb = rng.uniform(-1, 1, (20000, len(R))) * R
    inside = Zb[V(Zb) <= lvl]
    assert len(inside) > 100
    img = np.array([P.step(z)[0] for z in inside[:2000]])
    assert np.all(np.abs(img) <= R)
    Z, _ = P.iterate_batch(Zi[:200], 3000)
    assert np.all(np.abs(Z) <= R[None, None, :] * (1 + 1e-12))
    assert np.max(np.abs(Z[:, -1])) < 1e-6


def test_check_cert_rechecks_the_region_of_attraction(own, tmp_path):
    """``check-cert FILE`` (the dispatch, not only the tool) re-checks a claimed region of attraction: a file
    whose level was raised is invalid, the file as written is valid."""
    import json

    from ppmc_verify.checker.dispatch import check_certificate

    cert = copy.deepcopy(own[3])
    assert check_certificate(json.loads(json.dumps(cert))).success
    cert["sampled"]["roa"]["level"] = str(Fraction(cert["sampled"]["roa"]["level"]) * 4)
    res = check_certificate(json.loads(json.dumps(cert)))
    assert not res.success and res.failing.startswith("escape[")
