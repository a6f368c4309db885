"""Changing a gain set from Python: every public path validates (no k1 = -5 gain set can exist)."""

from __future__ import annotations

import pytest

from ppmc_verify.errors import GainSetError
from ppmc_verify.theory.gainset import Controller, default_gainset


def test_with_updates_dict_and_keyword_forms() -> None:
    gs = default_gainset()
    assert gs.with_updates({"controller.k1": 900}).controller.k1 == 900.0
    assert gs.with_updates(name="tuned").name == "tuned"
    assert gs.with_updates({"performance.p1.p0": "pi"}).performance.p1.p0 == pytest.approx(3.141592653589793)
    assert gs.controller.k1 == 1600.0  # the original is unchanged (frozen)


@pytest.mark.parametrize("changes, needle", [
    ({"controller.k1": -5}, "controller.k1"),
    ({"performance.p1.p_inf": 100.0}, "p0"),  # p0 > p_inf of (7)
    ({"controller.kk": 1.0}, "did you mean 'k1'"),
    ({"nope.k1": 1.0}, "unknown table 'nope'"),
    ({"controller.k1": "__import__('os')"}, "controller.k1"),
])
def test_with_updates_refuses_what_a_file_would(changes, needle) -> None:
    with pytest.raises(GainSetError, match=None) as exc:
        default_gainset().with_updates(changes)
    assert needle in str(exc.value)


def test_model_copy_and_model_construct_validate() -> None:
    gs = default_gainset()
    with pytest.raises(GainSetError, match="k1"):
        gs.controller.model_copy(update={"k1": -5})
    with pytest.raises(GainSetError):
        gs.model_copy(update={"controller": {"k1": -5, "k2": 80, "l1": 2000, "l2": 50, "L": 1200}})
    with pytest.raises(GainSetError, match="k1"):
        Controller.model_construct(k1=-5, k2=80, l1=2000, l2=50, L=1200)
    with pytest.raises(Exception):  # frozen: no attribute assignment
        gs.controller.k1 = -5  # type: ignore[misc]
    # valid updates still work, and a plain copy is equal
    assert gs.model_copy() == gs
    assert gs.model_copy(update={"name": "x"}).name == "x"
