"""python-control interop: the modes, the sampled loops and a plant, against python-control's own computations."""

from __future__ import annotations

import control
import numpy as np
import pytest

from ppmc_verify.errors import InputError
from ppmc_verify.interop import gainset_from_statespace, plant_from_statespace
from ppmc_verify.safe_expr import parse_expression
from ppmc_verify.sampled.modes import LoopSpec, loop_matrix, loop_statespace, sampled_loop_statespace
from ppmc_verify.theory.closedloop import closed_loop
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model


@pytest.fixture(scope="module")
def cl():
    return closed_loop(build_model(default_gainset()))


def test_mode_poles_are_the_closed_loop_eigenvalues(cl) -> None:
    c = default_gainset().controller
    # independent references: the characteristic polynomials of (26), and 0 for the third state of (27)
    expected = {0: np.roots([1.0, c.k2, c.k1]), 1: np.array([-c.l1, -c.l2]), 2: np.array([-c.l1, -c.l2])}
    for mode in (0, 1, 2):
        ss = cl.mode_statespace(mode)
        assert ss.dt == 0 and ss.nstates == 3 and ss.ninputs == 2
        poles = np.sort_complex(control.poles(ss))
        want = np.sort_complex(np.append(expected[mode], 0.0))
        np.testing.assert_allclose(poles, want, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(cl.mode_matrix(mode))), poles, rtol=1e-9, atol=1e-9)
    with pytest.raises(InputError, match="mode = 3"):
        cl.mode_statespace(3)


def test_mode_statespace_is_usable_with_python_control(cl) -> None:
    # e_d enters the e'' row: a constant observer error e_d gives e -> e_d / k1 in Omega0 (DC gain of 1/(s^2+k2 s+k1))
    ss = cl.mode_statespace(0)
    k1 = default_gainset().controller.k1
    # frequency response near 0 (the third state's pole at 0 is not reached from e_d)
    assert abs(ss[0, 0](1e-6j)) == pytest.approx(1.0 / k1, rel=1e-6)
    resp = control.step_response(ss[0, 0], T=np.linspace(0, 1.0, 2001))
    assert resp.outputs[-1] == pytest.approx(1.0 / k1, rel=1e-3)


def test_discrete_loop_equals_c2d_of_the_continuous_plant_closed_by_the_sampled_law() -> None:
    # pmsm-nominal configuration: exact velocity, no observer, no delay -> u_k = -(K1 x1 + K2 x2 - beta x2)/b at each sample.
    # Reference: python-control's c2d (ZOH) of the plant (30), closed in discrete time by that static law.
    gs = default_gainset()
    c = gs.controller
    K1, K2 = c.l1 * c.l2, c.l1 + c.l2
    sd = sampled_loop_statespace(gs, "active", "pmsm-nominal")
    h = 1.0 / c.sample_rate
    assert sd.dt == h
    from ppmc_verify.sim.plant import PmsmPlantParameters

    p = PmsmPlantParameters.from_gainset(gs)
    beta, b = p.friction, p.b
    # inputs: u [A] and d [rad/s^2]
    plant = control.ss([[0.0, 1.0], [0.0, -beta]], [[0.0, 0.0], [b, 1.0]], np.eye(2), np.zeros((2, 2)))
    pd = control.c2d(plant, h, method="zoh")
    K = np.array([[K1, K2 - beta]]) / b
    Acl = pd.A - pd.B[:, :1] @ K
    ref = control.ss(Acl, pd.B[:, 1:], np.array([[1.0, 0.0]]), 0.0, dt=h)
    # same poles (the extra states of the 7-state loop are delayed copies: poles at 0) ...
    p_sd = np.sort_complex(control.poles(sd))
    nonzero = p_sd[np.abs(p_sd) > 1e-9]
    np.testing.assert_allclose(np.sort_complex(nonzero), np.sort_complex(control.poles(ref)), rtol=1e-7)
    # ... and the same response of e to a disturbance sequence
    rng = np.random.default_rng(0)
    T = np.arange(300) * h
    d = rng.normal(size=T.size) * 100.0
    y_sd = control.forced_response(sd[0, 0], T, d).outputs
    y_ref = control.forced_response(ref, T, d).outputs
    np.testing.assert_allclose(y_sd, y_ref, rtol=1e-7, atol=1e-12 * np.abs(y_ref).max())


def test_full_loop_statespace_matrix_is_the_analysis_matrix() -> None:
    spec = LoopSpec(K1=1600.0, K2=80.0, b=30.0, beta=0.5, b_true=25.0, beta_true=0.4, L=300.0,
                    velocity="backward_difference", delay=1)
    ss = loop_statespace(spec, 1e-3)
    np.testing.assert_array_equal(ss.A, loop_matrix(spec, 1e-3))
    rho = np.max(np.abs(control.poles(ss)))
    assert rho == pytest.approx(np.max(np.abs(np.linalg.eigvals(loop_matrix(spec, 1e-3)))))


def test_gainset_from_statespace_any_realisation() -> None:
    gs0 = default_gainset()
    from ppmc_verify.sim.plant import PmsmPlantParameters

    p = PmsmPlantParameters.from_gainset(gs0)
    beta, b = p.friction, p.b
    sys = control.ss([[0.0, 1.0], [0.0, -beta]], [[0.0], [b]], [[1.0, 0.0]], 0.0)
    T = np.array([[2.0, 0.3], [-0.7, 1.1]])  # another realisation of the same plant
    other = control.similarity_transform(sys, T)
    assert not np.allclose(other.A, sys.A)
    for s in (sys, other, control.ss(control.tf([b], [1.0, beta, 0.0]))):
        g1, g2, bb = plant_from_statespace(s)
        assert bb == pytest.approx(b, rel=1e-9) and g2 == pytest.approx(-beta, rel=1e-7)
        assert abs(g1) < 1e-7 * beta
    gs = gainset_from_statespace(other, name="my-plant", u_max=10.0)
    assert gs.plant.model == "generic" and gs.name == "my-plant" and gs.plant.b == pytest.approx(b)
    g = parse_expression(gs.plant.g, variables=("xi1", "xi2"))
    assert float(g(xi1=0.3, xi2=2.0)) == pytest.approx(-beta * 2.0, rel=1e-7)
    assert gs.controller == gs0.controller  # the gains come from the base gain set


@pytest.mark.parametrize("sys,match", [
    (control.ss(control.tf([1.0, 1.0], [1.0, 3.0, 2.0])), "C B"),  # a zero: relative degree 1
    (control.ss([[0.0, 1.0], [0.0, -1.0]], [[0.0], [-5.0]], [[1.0, 0.0]], 0.0), "must be > 0"),
    (control.ss([[0.0, 1.0], [0.0, -1.0]], [[0.0], [5.0]], [[1.0, 0.0]], 0.0, dt=0.001), "dt"),
    (control.ss([[-1.0]], [[1.0]], [[1.0]], 0.0), "2 states"),
    (control.ss([[0.0, 1.0], [0.0, -1.0]], [[0.0], [5.0]], [[1.0, 0.0]], 1.0), "plant.D"),
    (control.ss([[-1.0, 0.0], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0), "observable"),
])
def test_gainset_from_statespace_refuses_other_plants(sys, match: str) -> None:
    with pytest.raises(InputError, match=match):
        plant_from_statespace(sys)


def test_gainset_from_a_transfer_function() -> None:
    """Issue 25: a TransferFunction is converted (control.ss); b/(s^2 + beta s) gives b and g = -beta xi2."""
    b, beta = 340.0, 2.5
    tf = control.tf([b], [1.0, beta, 0.0])
    g1, g2, bb = plant_from_statespace(tf)
    assert bb == pytest.approx(b, rel=1e-9) and g2 == pytest.approx(-beta, rel=1e-9) and abs(g1) < 1e-9
    gs = gainset_from_statespace(tf, u_max=5.0)
    assert gs.plant.model == "generic" and gs.plant.b == pytest.approx(b) and gs.name == "statespace-plant"
    g = parse_expression(gs.plant.g, variables=("xi1", "xi2"))
    assert float(g(xi1=1.0, xi2=2.0)) == pytest.approx(-beta * 2.0, rel=1e-9)
    named = control.tf([b], [1.0, beta, 0.0], name="my-axis")
    assert gainset_from_statespace(named).name == "my-axis"
    with pytest.raises(InputError, match="C B"):  # a zero: relative degree 1, refused as for a StateSpace
        gainset_from_statespace(control.tf([1.0, 1.0], [1.0, 3.0, 2.0]))


def test_sampled_loop_statespace_is_named_with_named_signals() -> None:
    gs = default_gainset()
    sd = sampled_loop_statespace(gs, "active", "full")
    assert sd.name.startswith(f"{gs.name} active mode, ") and "Hz" in sd.name
    assert not sd.name.startswith("sys[")
    assert sd.input_labels == ["d"] and sd.output_labels == ["e", "i_applied"]
    assert sd.state_labels[:2] == ["x1", "x2"] and len(sd.state_labels) == sd.nstates
    # signals addressable by name, as python-control users do
    assert control.poles(sd["e", "d"]).size == sd.nstates
