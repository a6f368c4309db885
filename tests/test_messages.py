"""Messages a new user reads (issue 25): units in a number, the JSON rule of an unknown key, no doubled phrase."""

from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from ppmc_verify.errors import GainSetError
from ppmc_verify.theory.gainset import default_gainset, loads_gainset


def _toml_with(old: str, new: str) -> str:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "examples" / "paper-pmsm.toml").read_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("given", ["8 A", "0.5ms", "1000 Hz", "-2.5e-3 rad", "40 rad/s"])
def test_a_number_with_a_unit_says_numbers_carry_no_units(given: str) -> None:
    with pytest.raises(GainSetError) as ei:
        loads_gainset(_toml_with("i_max = 10.0", f'i_max = "{given}"'), source="g.toml")
    msg = str(ei.value)
    assert "plant.i_max" in msg and repr(given) in msg
    assert "numbers carry no units" in msg and "docs/gainset-format.md" in msg
    assert "\n" not in msg


def test_arithmetic_and_constants_are_not_taken_for_units() -> None:
    assert default_gainset().with_updates(**{"plant.i_max": "2*pi"}).plant.i_max == pytest.approx(6.283185307)
    with pytest.raises(GainSetError) as ei:  # a plain syntax error keeps its own rule
        default_gainset().with_updates(**{"plant.i_max": "8 +"})
    assert "no units" not in str(ei.value)


def test_json_rule_of_an_unknown_key_reads_as_a_sentence(tmp_path) -> None:
    from ppmc_verify.cli import app

    f = tmp_path / "g.toml"
    f.write_text(_toml_with("k2 = ", "kk2 = "))
    res = CliRunner().invoke(app, ["check", str(f), "--json"])
    assert res.exit_code == 2
    rule = json.loads(res.stdout)["error"]["rule"]
    assert rule == "unknown key; did you mean 'k2'?"
    f.write_text(_toml_with('model = "pmsm"', 'mdoel = "pmsm"'))
    rule = json.loads(CliRunner().invoke(app, ["check", str(f), "--json"]).stdout)["error"]["rule"]
    assert rule == "unknown key; did you mean 'model'?"
    for r in (rule,):
        assert not re.search(r"key did you", r)


def test_unstable_equilibrium_message_says_it_once() -> None:
    """sampled/analysis.py builds the message from the counterexample's own, which already names the finding."""
    import inspect

    from ppmc_verify.sampled import analysis

    src = inspect.getsource(analysis)
    assert "the equilibrium is unstable: {cx['message']}" not in src
    from ppmc_verify.sampled.analysis import _finding_message

    cx = {"message": "the equilibrium is unstable: |tr(Phi_0^3)| - enclosure > n", "replay": {"note": "replayed"}}
    msg = _finding_message("the equilibrium is unstable", cx)
    assert msg.count("the equilibrium is unstable") == 1 and "replayed" in msg
    cx = {"message": "|tr(Phi_0^3)| - enclosure > n", "replay": {"note": "replayed"}}
    assert _finding_message("the equilibrium is unstable", cx).startswith("the equilibrium is unstable: |tr")


def test_mat_readme_has_no_stray_separator() -> None:
    from ppmc_verify.certificate import matlab

    src = inspect_readme(matlab)
    assert "; . " not in src and ";. " not in src and " . LMIs" not in src


def inspect_readme(matlab) -> str:  # type: ignore[no-untyped-def]
    """The readme text of both kinds, with a stand-in certificate (only .kind, .variant and .data are read)."""

    class Cert:
        kind, variant, data = "ppmc", "restricted-jr", {"multipliers": "nonneg"}

    return matlab._readme(Cert(), ["Omega0", "Omega1", "Omega2"], True) + matlab._readme(Cert(), ["m0", "m1"], False)
