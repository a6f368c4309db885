"""The continuous loop's affine path between samples (sim/affine_steps.py) against the step-by-step RK4.

Independent reference: the step-by-step RK4 of ``continuous_loop`` (``run_continuous(..., affine=False)``), which
evaluates the law (24)-(25) at every node of (27).  The node modes, saturation and delegation are recorded from
that reference run (a wrapper around the law), not from the affine path.  Adversarial first: a wrong affine map
and a margin that accepts every sample must be caught by the same comparison that the genuine path passes.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

import ppmc_verify.sim.affine_steps as affine_steps
import ppmc_verify.sim.continuous as continuous
import ppmc_verify.sim.simulate as simulate_mod
from ppmc_verify.sim.controllers import Ppmc
from ppmc_verify.sim.scenarios import BUILTIN_CASES, LoadProfile, Scenario
from ppmc_verify.sim.simulate import model_for, simulate
from ppmc_verify.theory.gainset import default_gainset

S = 10  # the default substeps
TRACES = ("theta", "omega", "u_cmd", "u_applied", "d_hat")


def _run(mp: pytest.MonkeyPatch, gs, scn, affine: bool, record: dict | None = None, **kw):
    """simulate() on the continuous loop with the affine path on or off; ``record`` (reference runs): per sample,
    the (mode, u, delegated) of every node evaluation of the law."""
    seen: dict = {}
    orig = continuous.run_continuous

    def wrapped(*a, **k):
        raw = orig(*a, affine=affine, **k)
        seen["raw"] = raw
        return raw

    mp.setattr(simulate_mod, "run_continuous", wrapped)
    if record is not None:
        law_of = Ppmc.node_law

        def node_law(self, terms):
            law = law_of(self, terms)
            if len(terms[0]) == 1 + record["n"]:  # the sample-start law: not a node of the integrator
                return law

            def rec(t, x1, x2, f, dh, i):
                d0 = self.delegated
                out = law(t, x1, x2, f, dh, i)
                record["nodes"][i // S].append((out[1], out[0], self.delegated != d0))
                return out

            return rec

        mp.setattr(Ppmc, "node_law", node_law)
    try:
        res = simulate(gs, scn, "ppmc", continuous=True, **kw)
    finally:
        mp.undo()
    return res, seen["raw"]


def _scenarios():
    gs = default_gainset()
    big = gs.with_updates(**{"plant.i_max": 45.0})
    m = model_for(gs, BUILTIN_CASES["I"])
    p2, th0, w0 = float(m.p2.p(0.0)), float(m.reference(0.0)), float(m.reference(0.0, 1))
    load = Scenario(name="large load, x(0) outside C-bar", duration=0.3, theta0=th0 + 1.5 * p2, omega0=w0,
                    load=LoadProfile(starts=(0.0,), texts=("0.1 + 4*sin(20*pi*t)",)), description="test")
    return {"case II": (gs, BUILTIN_CASES["II"], {"duration": 0.3}),
            "large load": (big, load, {}),
            "large load, bound in the QP": (big, load, {"current_bound_in_qp": True})}


def _mismatch(ref, ref_raw, got, got_raw, must_fall_back=()) -> list[str]:
    """What differs between a reference run and a run on the affine path (empty: the same run)."""
    bad = []
    for name in TRACES:
        a, b = getattr(ref, name), getattr(got, name)
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            bad.append(f"{name}: NaN pattern")
            continue
        scale = np.nanmax(np.abs(a))
        if np.nanmax(np.abs(a - b)) > 1e-12 * scale:
            bad.append(f"{name}: {np.nanmax(np.abs(a - b)) / scale:.3g} relative")
    da, db = ref_raw["dense_theta"], got_raw["dense_theta"]
    if not np.nanmax(np.abs(da - db)) <= 1e-12 * np.nanmax(np.abs(da)):
        bad.append("dense_theta")
    for name in ("mode", "feasible"):
        if not np.array_equal(getattr(ref, name), getattr(got, name)):
            bad.append(name)
    missed = set(must_fall_back) - set(got_raw["affine"]["fallback_at"])
    if missed:
        bad.append(f"{len(missed)} samples with a mode change, saturation or delegation inside taken as one map")
    return bad


def _must_fall_back(nodes: dict, i_max: float) -> tuple[set[int], set[int]]:
    """Samples whose nodes (reference run) change mode, saturate or are delegated; and those that only change mode."""
    must, changes = set(), set()
    for k, ev in nodes.items():
        modes = {m for m, _, _ in ev}
        other = any(abs(u) >= i_max or d for _, u, d in ev)
        if len(modes) > 1 or other:
            must.add(k)
        if len(modes) > 1 and not other:
            changes.add(k)
    return must, changes


@pytest.fixture(scope="module")
def references():
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        for name, (gs, scn, kw) in _scenarios().items():
            n = round(kw.get("duration", scn.duration) * gs.controller.sample_rate)
            record = {"n": n, "nodes": defaultdict(list)}
            ref, raw = _run(mp, gs, scn, False, record, **kw)
            assert raw["affine"] is None and len(record["nodes"]) == n
            out[name] = (gs, scn, kw, ref, raw, _must_fall_back(record["nodes"], float(gs.plant.i_max)))
    return out


def test_a_wrong_affine_map_is_caught(references, monkeypatch) -> None:
    gs, scn, kw, ref, raw, (must, _) = references["large load"]
    matrices = affine_steps.AffineSteps._matrices

    def wrong(self, mode, size):
        A, G = matrices(self, mode, size)
        if not size:
            A = A.copy()
            A[1, 0] *= 1.0 + 1e-6  # a 1e-6 error in one coefficient of omega'
        return A, G

    monkeypatch.setattr(affine_steps.AffineSteps, "_matrices", wrong)
    got, got_raw = _run(pytest.MonkeyPatch(), gs, scn, True, **kw)
    assert got_raw["affine"]["accepted"] > 100
    assert any(b.startswith("theta") for b in _mismatch(ref, raw, got, got_raw, must))


def test_a_margin_that_accepts_every_sample_is_caught(references, monkeypatch) -> None:
    gs, scn, kw, ref, raw, (must, _) = references["large load"]
    monkeypatch.setattr(affine_steps, "MARGIN", -1.0)  # every test row passes: mode changes and saturation ignored
    got, got_raw = _run(pytest.MonkeyPatch(), gs, scn, True, **kw)
    bad = _mismatch(ref, raw, got, got_raw, must)
    assert any("taken as one map" in b for b in bad) and any(b.startswith("theta") for b in bad)


@pytest.mark.parametrize("name", list(_scenarios()))
def test_affine_path_equals_the_step_by_step_path(references, name) -> None:
    gs, scn, kw, ref, raw, (must, changes) = references[name]
    got, got_raw = _run(pytest.MonkeyPatch(), gs, scn, True, **kw)
    assert _mismatch(ref, raw, got, got_raw, must) == []
    counts = got_raw["affine"]
    assert counts["accepted"] + counts["fallbacks"] == len(ref.t) - 1
    assert counts["accepted"] > 0.5 * (len(ref.t) - 1)
    assert len(must) > 0  # each run crosses modes or saturates inside some sample
    if name != "case II":
        assert changes  # a mode change inside a sample, neither saturated nor delegated, took the fallback
    if name == "large load":  # every mode on the affine path, and saturation
        accepted = set(range(len(ref.t) - 1)) - set(counts["fallback_at"])
        assert {int(ref.mode[k]) for k in accepted} == {0, 1, 2}
        assert np.sum(np.abs(ref.u_cmd) > gs.plant.i_max) > 10
    if "bound in the QP" in name:
        assert np.sum(~ref.feasible) >= 5  # |u| >= u_bound: delegated to the exact law


def test_offset_blocks_change_inside_a_run(references, monkeypatch) -> None:
    gs, scn, kw, ref, raw, (must, _) = references["large load"]
    monkeypatch.setattr(affine_steps, "CHUNK", 64)  # 300 samples: 5 blocks per mode
    got, got_raw = _run(pytest.MonkeyPatch(), gs, scn, True, **kw)
    assert _mismatch(ref, raw, got, got_raw, must) == []


@pytest.mark.parametrize("controller, kw", [("baseline", {}), ("ppc", {}), ("ppmc", {"exact_law": True})])
def test_nothing_changes_without_node_terms(controller, kw, monkeypatch) -> None:
    gs = default_gainset()
    out = []
    for affine in (True, False):
        seen: dict = {}
        orig = continuous.run_continuous

        def wrapped(*a, _affine=affine, **k):
            seen["raw"] = orig(*a, affine=_affine, **k)
            return seen["raw"]

        monkeypatch.setattr(simulate_mod, "run_continuous", wrapped)
        res = simulate(gs, BUILTIN_CASES["II"], controller, continuous=True, duration=0.05, **kw)
        assert seen["raw"]["affine"] is None
        out.append(res)
    for name in TRACES + ("mode", "feasible"):
        assert np.array_equal(getattr(out[0], name), getattr(out[1], name), equal_nan=name not in ("mode", "feasible"))
