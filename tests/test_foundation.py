"""Foundation: the safe evaluator, the embedded default, the exponential sums."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ppmc_verify.errors import ExpressionError, GainSetError
from ppmc_verify.theory.gainset import default_gainset, default_gainset_text, load_gainset, loads_gainset
from ppmc_verify.theory.model import ExpSum, build_model
from ppmc_verify.safe_expr import evaluate_number, parse_expression

ROOT = Path(__file__).resolve().parents[1]


def test_example_equals_embedded_default() -> None:
    assert load_gainset(ROOT / "examples" / "paper-pmsm.toml") == default_gainset()
    assert (ROOT / "examples" / "paper-pmsm.toml").read_text() == default_gainset_text()


def test_paper_values() -> None:
    gs = default_gainset()
    # Section IV: psi_f = 1.2e-2, J = 3.2e-5, n_p = 5 -> b = 1.5 * 5 * 0.012 / 3.2e-5
    assert gs.plant.b == pytest.approx(2812.5)
    assert gs.performance.p1.p0 == pytest.approx(2 * math.pi)
    assert gs.performance.p2.p0 == pytest.approx(0.4 * math.pi)
    assert gs.reference.amplitude == pytest.approx(1.5 * math.pi)


@pytest.mark.parametrize(
    "text",
    ["__import__('os').system('true')", "().__class__", "open('x')", "lambda: 1", "[1]", "1 if 1 else 2", "9**9**9", "x"],
)
def test_safe_evaluator_refuses_code(text: str) -> None:
    with pytest.raises(ExpressionError):
        evaluate_number(text, where="k1")


@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))
def test_safe_evaluator_arithmetic(a: float, b: float) -> None:
    assert evaluate_number(f"({a!r}) + ({b!r})*pi") == pytest.approx(a + b * math.pi, rel=1e-12, abs=1e-9)


def test_expression_vectorised_in_t() -> None:
    e = parse_expression("0.1 + 0.05*sin(2*pi*t)", variables=("t",))
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(e(t=t), 0.1 + 0.05 * np.sin(2 * np.pi * t))


def test_expsum_derivative_matches_finite_difference() -> None:
    f = ExpSum(((2.0, 6.0), (0.1, 0.0), (-3.0, 1200.0)))
    t = np.linspace(0.0, 2.0, 401)
    h = 1e-6
    fd = (f(t + h) - f(t - h)) / (2 * h)
    np.testing.assert_allclose(f.derivative()(t), fd, rtol=1e-5, atol=1e-6)


def test_sigma_against_hand_formula() -> None:
    m = build_model(default_gainset())
    p0, pinf, a = 2 * math.pi, 0.1, 6.0
    l1, l2, L, d0, d1 = 2000.0, 50.0, 1200.0, 8000.0, 12000.0
    for t in (0.0, 0.01, 0.5, 3.0):
        p = p0 * math.exp(-a * t) + pinf
        dp = -a * p0 * math.exp(-a * t)
        ddp = a * a * p0 * math.exp(-a * t)
        eps = (d0 - d1 / L) * math.exp(-L * t) + d1 / L
        assert m.sigma1(t) == pytest.approx(l1 * l2 * p + (l1 + l2) * dp + ddp - eps, rel=1e-12)


def test_bad_toml_is_one_line_error() -> None:
    with pytest.raises(GainSetError) as exc:
        loads_gainset("name = [", source="f.toml")
    assert "\n" not in str(exc.value) and "f.toml" in str(exc.value)


def test_atomic_write_refuses_then_replaces_with_umask_permissions(tmp_path: Path) -> None:
    import os
    import stat

    from ppmc_verify.errors import OutputExistsError
    from ppmc_verify.fileio import atomic_write

    f = tmp_path / "out.txt"
    atomic_write(f, "one")
    with pytest.raises(OutputExistsError):
        atomic_write(f, "two")
    assert f.read_text() == "one"  # nothing lost
    atomic_write(f, "two", force=True)
    assert f.read_text() == "two"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temporary left behind
