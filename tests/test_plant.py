"""Plant (30): RK4 substep composition, convergence under step halving, the lumped disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.sim.plant import PmsmPlantParameters, rk4_reference_loop, sample_plant
from ppmc_verify.sim.scenarios import LoadProfile, builtin_case

H = 1e-3


@pytest.fixture(scope="module")
def params() -> PmsmPlantParameters:
    return PmsmPlantParameters.from_gainset(default_gainset())


def _run(sp, x0, currents):
    x = np.array(x0, float)
    out = [x.copy()]
    for k, i in enumerate(currents):
        x = sp.Phi @ x + sp.Gamma * i + sp.F[k]
        out.append(x.copy())
    return np.array(out)


def test_composed_map_equals_literal_rk4_loop(params) -> None:
    # Case III's load, including the switch at t = 10 s which falls on a sample instant
    load = builtin_case("III").load
    t = 9.9 + np.arange(200) * H
    rng = np.random.default_rng(1)
    currents = rng.uniform(-10, 10, size=len(t))
    sp = sample_plant(params, load, t, H, 4)
    fast = _run(sp, (0.3, -2.0), currents)
    slow = rk4_reference_loop(params, load, (0.3, -2.0), lambda k, x: currents[k], t, H, 4)
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12)


def test_converges_to_exact_zoh_under_step_halving(params) -> None:
    # constant load: the exact sampled map is expm of the augmented matrix with inputs [i, T_L]
    load = LoadProfile(starts=(0.0,), texts=("0.1",))
    A, Bi, BT = params.matrices()
    aug = np.zeros((4, 4))
    aug[:2, :2], aug[:2, 2], aug[:2, 3] = A * H, Bi * H, BT * H
    E = scipy.linalg.expm(aug)
    t = np.arange(500) * H
    currents = 3.0 * np.sin(7 * t) + 1.0
    x = np.array([0.2, 1.0])
    exact = [x.copy()]
    for i in currents:
        x = E[:2, :2] @ x + E[:2, 2] * i + E[:2, 3] * 0.1
        exact.append(x.copy())
    exact = np.array(exact)
    errs = []
    for S in (1, 2, 4, 8):
        sim = _run(sample_plant(params, load, t, H, S), (0.2, 1.0), currents)
        errs.append(np.max(np.abs(sim - exact)))
    assert errs[-1] < 1e-9
    # fourth order: halving the step divides the error by ~16
    ratios = [errs[i] / errs[i + 1] for i in range(len(errs) - 1)]
    assert all(12 < r < 20 for r in ratios), (errs, ratios)


def test_time_varying_load_converges_at_fourth_order(params) -> None:
    load = builtin_case("I").load
    t = np.arange(300) * H
    currents = np.full(len(t), 1.2)
    sims = [_run(sample_plant(params, load, t, H, S), (0.0, 0.0), currents) for S in (1, 2, 4, 8)]
    diffs = [np.max(np.abs(sims[i] - sims[i + 1])) for i in range(3)]
    assert diffs[0] / diffs[1] > 10 and diffs[1] / diffs[2] > 10, diffs


def test_lumped_disturbance_is_the_nominal_model_residual(params) -> None:
    # d = x2' - f - b u with the true plant's acceleration, f = -(B/J) w - theta_d''
    A, Bi, BT = params.matrices()
    rng = np.random.default_rng(0)
    for _ in range(20):
        w, i, TL = rng.uniform(-50, 50), rng.uniform(-10, 10), rng.uniform(-0.3, 0.3)
        acc_true = A[1, 1] * w + Bi[1] * i + BT[1] * TL
        d = acc_true - (-(params.B / params.J) * w) - params.b * i
        assert params.lumped_disturbance(w, i, TL) == pytest.approx(d, rel=1e-12, abs=1e-9)


def test_paper_values_of_the_mismatch(params) -> None:
    gs = default_gainset()
    assert params.J_true == pytest.approx(0.9 * 3.2e-5)
    # 10 % less inertia: b_true - b = b (1/0.9 - 1) = 312.5 rad/s^2 per A
    assert params.b_true - params.b == pytest.approx(2812.5 / 9, rel=1e-12)
    d0, d1 = params.disturbance_bound(T_max=0.15, dT_max=0.3, w_max=10.0, dw_max=20.0)
    fr = gs.plant.B / gs.plant.J * (1 / 0.9 - 1)
    assert d0 == pytest.approx(0.15 / (0.9 * 3.2e-5) + 312.5 * 10 + fr * 10)
    assert d1 == pytest.approx(0.3 / (0.9 * 3.2e-5) + fr * 20)
    assert math.isfinite(d0)
