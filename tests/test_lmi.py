"""LMI synthesis (29): the three PPMC variants, scaling identities, status table, DPP reuse."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ppmc_verify import lmi
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model
from ppmc_verify.status import Status

warnings.filterwarnings("ignore", message="Solution may be inaccurate")


@pytest.fixture(scope="module")
def model():
    return build_model(default_gainset())


@pytest.fixture(scope="module")
def results(model):
    return lmi.certify_variants(model)


def test_literal_is_structurally_infeasible_along_e3(model, results) -> None:
    r = results["literal"]
    assert r.status is Status.FAILS
    sd = r.structural_direction
    assert sd is not None and sd["mode"] == "Omega0"
    v = np.array([float(eval_frac(x)) for x in sd["xbar"]])
    # independent: F0 v = 0 for the derivation's F0, and v is e3 up to scale
    F0 = lmi.ppmc_pwa(model, "literal").modes[0].F
    assert np.allclose(F0 @ v, 0.0)
    assert np.allclose(np.cross(v, [0, 0, 1]), 0.0) and v[2] != 0


def test_restricted_pd_is_structurally_infeasible_along_kernel_of_G_bar(model, results) -> None:
    r = results["restricted-pd"]
    assert r.status is Status.FAILS
    sd = r.structural_direction
    assert sd["lmi"].startswith("decrease[Omega")
    v = np.array([float(eval_frac(x)) for x in sd["xbar"]])
    G_bar = lmi.ppmc_pwa(model, "restricted-pd").modes[1].A
    assert np.allclose(G_bar @ v, 0.0, atol=1e-9 * np.abs(v).max())
    r_expected = np.array([1.0, 0.0, model.l1 * model.l2])  # hand-derived kernel of G_bar
    assert np.allclose(np.cross(v / np.abs(v).max(), r_expected / np.abs(r_expected).max()), 0.0)


def eval_frac(s: str):
    from fractions import Fraction

    return Fraction(s)


def _region_samples(E: np.ndarray, n: int, rng: np.random.Generator, count: int = 4000) -> np.ndarray:
    x = rng.normal(size=(count * 4, n)) * rng.choice([1e-3, 1.0, 1e3, 1e5], size=(count * 4, 1))
    if E.size:
        x = x[np.all(x @ E.T >= 0, axis=1)]
    return x[:count]


@pytest.mark.parametrize("variant", ["restricted-jr", "common"])
def test_certificate_holds_on_samples(model, results, variant) -> None:
    """Independent reference: V > 0 and dV/dt < 0 at random points of every region (float)."""
    r = results[variant]
    assert r.status is Status.HOLDS, r.message
    assert r.solver["status"] == "optimal"
    pwa = r.system
    T = r.variables["T"]
    rng = np.random.default_rng(0)
    for m in pwa.modes:
        xs = _region_samples(m.E, m.basis.shape[1], rng) if m.S is not None else _region_samples(m.E, pwa.n, rng)
        xbar = xs @ m.basis.T if m.S is not None else xs
        fx = xbar @ m.F.T
        V = np.einsum("ij,jk,ik->i", fx, T, fx)
        Vdot = 2 * np.einsum("ij,jk,ik->i", fx, T, (xbar @ m.A.T) @ m.F.T)
        scale = np.einsum("ij,ij->i", xbar, xbar)
        assert np.all(V > 0), m.name
        assert np.all(Vdot < 0), m.name
        assert np.all(V / scale > 0)


def test_jr_needs_the_off_diagonal_multiplier(model, results) -> None:
    """E_bar_1 r = [k1, -l1 l2] (hand-derived): only an off-diagonal entry can make (E r)^T U (E r) < 0."""
    r = results["restricted-jr"]
    U1 = r.variables["U1"]
    Er = np.array([model.k1, -model.l1 * model.l2])
    assert Er @ U1 @ Er < 0
    assert U1[0, 1] > 0


def test_scaling_is_a_congruence(model) -> None:
    """The scaled decrease LMI equals D (A^T P + P A) D / w exactly for any T (identity test)."""
    pwa = lmi.ppmc_pwa(model, "restricted-jr")
    sc = lmi.choose_scaling(pwa)
    smodes, _ = lmi.scaling.scaled_modes(pwa, sc)
    rng = np.random.default_rng(1)
    Tt = rng.normal(size=(3, 3))
    Tt = Tt + Tt.T
    R = np.diag(2.0 ** np.array(sc.F_rows))
    D = np.diag(2.0 ** np.array(sc.state))
    w = 2.0**sc.time
    T = R @ Tt @ R
    m, s = pwa.modes[1], smodes[1]
    P, Ps = m.F.T @ T @ m.F, s["F"].T @ Tt @ s["F"]
    assert np.allclose(Ps, D @ P @ D, rtol=1e-12, atol=1e-12 * np.abs(Ps).max())
    lhs = s["A"].T @ Ps + Ps @ s["A"]
    rhs = D @ (m.A.T @ P + P @ m.A) @ D / w
    assert np.allclose(lhs, rhs, rtol=1e-10, atol=1e-10 * np.abs(lhs).max())
    # and the scaled problem is well conditioned: entries within 2^-8 .. 2^8
    nz = np.concatenate([np.abs(x[x != 0]) for md in smodes for x in (md["A"], md["F"])])
    assert nz.max() / nz.min() < 2**12


def test_unscaled_problem_is_worse_or_fails(model) -> None:
    """Without scaling the paper's gains (1e5 next to 1) do not give a certified 'optimal' point."""
    r = lmi.synthesize_ppmc(model, "restricted-jr", scale=False)
    scaled = lmi.synthesize_ppmc(model, "restricted-jr")
    assert scaled.status is Status.HOLDS
    assert r.status is not Status.HOLDS or r.solver["max_margin_scaled"] < scaled.solver["max_margin_scaled"]


def test_status_table_only_optimal_is_usable() -> None:
    usable = [k for k, (ok, _) in lmi.SOLVER_STATUS.items() if ok]
    assert usable == ["optimal"]
    assert lmi.SOLVER_STATUS["optimal_inaccurate"][0] is False


@pytest.mark.parametrize("faked", [*lmi.SOLVER_STATUS, "some_new_status"])
def test_synthesis_refuses_every_non_optimal_status(model, monkeypatch, faked: str) -> None:
    """The solver returns its real point but reports ``faked``: only 'optimal' may certify.

    A non-optimal status ('optimal_inaccurate' with a point that would pass the exact check is
    the dangerous case) must give 'not established' -- neither a certificate nor a refutation.
    The 'optimal' run is the control: the same patched path, the same point, certifies.
    """
    import cvxpy as cp

    real = cp.Problem.solve

    def solve_then_report(self, *a, **k):
        out = real(self, *a, **k)
        if self._status == "optimal":
            self._status = faked
        return out

    monkeypatch.setattr(cp.Problem, "solve", solve_then_report)
    r = lmi.synthesize_ppmc(model, "restricted-jr")
    if faked == "optimal":
        assert r.status is Status.HOLDS, r.message
    else:
        assert r.status is Status.NOT_ESTABLISHED, (faked, r.status, r.message)
        assert not r.variables and not r.exact_variables and faked in r.message


def test_dpp_problem_is_reused(model) -> None:
    lmi.synthesize_ppmc(model, "restricted-jr")
    n_before = len(lmi.synthesis._CACHE)
    gs2 = default_gainset().with_updates(**{"controller.k1": 900.0, "controller.k2": 60.0})
    r2 = lmi.synthesize_ppmc(build_model(gs2), "restricted-jr")
    assert len(lmi.synthesis._CACHE) == n_before  # same structure -> same compiled problem
    assert all(p.p1.is_dpp() and p.p2.is_dpp() for p in lmi.synthesis._CACHE.values())
    assert r2.solver["status"] in lmi.SOLVER_STATUS  # a real solve of the reused problem happened


def test_piecewise_form_needed_for_some_gains_farkas_checked() -> None:
    """l1 = 5, l2 = 3: restricted-jr certifies, the common quadratic form is infeasible (dual checked)."""
    m = build_model(default_gainset().with_updates(**{"controller.l1": 5.0, "controller.l2": 3.0}))
    jr = lmi.synthesize_ppmc(m, "restricted-jr")
    common = lmi.synthesize_ppmc(m, "common")
    assert jr.status is Status.HOLDS, jr.message
    assert common.status is Status.FAILS and common.infeasibility["verified"]
    # independent reading of the Farkas certificate: sum_k <Z_k, B_k(y)> <= 0 for admissible y,
    # although B_k(y) > 0 for all k would make it positive (sum tr Z_k = 1)
    Z = {k: np.array(v) for k, v in common.infeasibility["Z"].items()}
    assert sum(np.trace(z) for z in Z.values()) == pytest.approx(1.0, abs=1e-7)
    assert all(np.linalg.eigvalsh(z)[0] > -1e-8 for z in Z.values())
    pwa = lmi.synthesis.common_pwa(lmi.ppmc_pwa(m, "common"), np.array([[1.0, 0, 0], [0, 1.0, 0]]))
    smodes, _ = lmi.scaling.scaled_modes(pwa, lmi.synthesis.replace(common.scaling))
    layout = lmi.structure.Layout.of(pwa)
    rng = np.random.default_rng(2)
    for _ in range(200):
        y = rng.normal(size=layout.ny)
        y[layout.offsets[1]:] = np.abs(y[layout.offsets[1]:])  # multipliers: nonnegative entries
        V = {k: np.array(v) for k, v in layout.matrices(y).items()}
        B = lmi.structure.blocks_float(smodes, V, "nonneg", [md.name for md in pwa.modes])
        assert sum(np.sum(Z[k] * B[k]) for k in Z) <= 1e-6 * max(1.0, float(np.abs(y).max()))


@pytest.mark.parametrize("seed", range(6))
def test_random_gain_sets_get_a_verdict(seed) -> None:
    """restricted-jr on random positive gains: certified or refuted, never 'not established'."""
    rng = np.random.default_rng(100 + seed)
    f = np.exp(rng.uniform(-3, 3, size=4))
    gs = default_gainset().with_updates(**{"controller.k1": 1600 * f[0], "controller.k2": 80 * f[1],
                                           "controller.l1": 2000 * f[2], "controller.l2": 50 * f[3]})
    r = lmi.synthesize_ppmc(build_model(gs), "restricted-jr")
    assert r.status in (Status.HOLDS, Status.FAILS), r.message
    pd = lmi.synthesize_ppmc(build_model(gs), "restricted-pd")
    assert pd.status is Status.FAILS and pd.structural_direction is not None


def test_result_is_independent_of_solve_order(model) -> None:
    """warm_start off: the certificate of a gain set does not depend on what was solved before."""
    other = build_model(default_gainset().with_updates(**{"controller.k1": 3000.0, "controller.l2": 20.0}))
    a = lmi.synthesize_ppmc(model, "restricted-jr")
    lmi.synthesize_ppmc(other, "restricted-jr")
    lmi.synthesize_ppmc(model, "common")
    b = lmi.synthesize_ppmc(model, "restricted-jr")
    assert a.exact_variables == b.exact_variables and a.margins == b.margins


@pytest.mark.parametrize("multipliers", ["nonneg", "pd"])
def test_unstable_spiral_refuted_by_an_exact_dual_certificate(multipliers) -> None:
    """The solver's Farkas certificate is made exact; read it independently with float blocks."""
    from pathlib import Path

    from ppmc_verify.checker import core as ck
    from ppmc_verify.theory.pwa import load_pwa

    pwa = load_pwa(Path(__file__).resolve().parents[1] / "examples" / "pwa" / "spiral-quadrants-unstable.json")
    r = lmi.synthesize(pwa, multipliers=multipliers)
    assert r.status is Status.FAILS and "verified exactly" in r.message
    Zs = {k: ck.fmatrix(v, k) for k, v in r.infeasibility["exact"]["Z_exact"].items()}
    assert all(ck.is_positive_definite(z).ok for z in Zs.values())  # Z_k > 0 exactly (here full rank)
    Z = {k: np.array([[float(x) for x in row] for row in z]) for k, z in Zs.items()}
    smodes, _ = lmi.scaling.scaled_modes(pwa, r.scaling)
    layout = lmi.structure.Layout.of(pwa)
    rng = np.random.default_rng(4)
    nn = layout.offsets[1] if multipliers == "nonneg" else layout.ny
    for _ in range(200):
        y = rng.normal(size=layout.ny)
        y[nn:] = np.abs(y[nn:])
        B = lmi.structure.blocks_float(smodes, {k: np.array(v) for k, v in layout.matrices(y).items()}, multipliers,
                              [m.name for m in pwa.modes])
        assert sum(np.sum(Z[k] * B[k]) for k in Z) <= 1e-9 * max(1.0, float(np.abs(y).max()))
