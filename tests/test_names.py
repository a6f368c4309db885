"""One spelling for every option value and stage name; the other spelling accepted as an alias and documented (issue 25)."""

from __future__ import annotations

import typing
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.errors import InputError
from ppmc_verify.names import OPTION_VALUES, aliases, canonical_stage
from ppmc_verify.pipeline.run import STAGE_NAMES
from ppmc_verify.theory.gainset import Implementation, default_gainset

ROOT = Path(__file__).resolve().parents[1]


def _norm(s: str) -> str:
    return s.lower().replace("_", " ").replace("-", " ")


def _literal_values(field: str) -> tuple[str, ...]:
    """The values the gain set's [implementation].<field> allows, read from its type (not from names.py)."""
    ann = Implementation.model_fields[field].annotation
    while typing.get_origin(ann) is typing.Annotated:
        ann = typing.get_args(ann)[0]
    assert typing.get_origin(ann) is typing.Literal, field
    return typing.get_args(ann)


def test_every_option_value_has_one_spelling() -> None:
    for key, values in OPTION_VALUES.items():
        assert set(_literal_values(key)) == set(values), key  # the table is what the gain set accepts
        assert len({_norm(v) for v in values}) == len(values), key  # no two values differ only by separator
        for v in values:
            assert "_" not in v and " " not in v, f"{key} = {v!r}: option values are spelled with hyphens"
    # the multi-word values the issue names, in the one style
    assert "backward-difference" in OPTION_VALUES["velocity"] and "exact-hold" in OPTION_VALUES["observer_discretisation"]


@pytest.mark.parametrize("key, value", [(k, v) for k, vs in OPTION_VALUES.items() for v in vs if aliases(v)])
def test_option_alias_is_accepted_and_reads_canonical(key: str, value: str) -> None:
    gs = default_gainset()
    canonical = gs.with_updates(**{f"implementation.{key}": value})
    for alias in (*aliases(value), value.upper()):
        other = gs.with_updates(**{f"implementation.{key}": alias})
        assert getattr(other.implementation, key) == value, alias
        assert other.normalised() == canonical.normalised() and other.sha256() == canonical.sha256()
    with pytest.raises(InputError) as ei:  # an alias is a spelling, not a guess: a different word is refused
        gs.with_updates(**{f"implementation.{key}": value + "x"})
    assert f"implementation.{key}" in str(ei.value)


def test_sampled_options_accept_the_alias_and_certificates_keep_the_checker_spelling() -> None:
    from ppmc_verify.checker.discrete import parse_options
    from ppmc_verify.theory.implementation import SampledOptions, options_for, options_from_dict

    gs = default_gainset()
    o = options_for(gs, velocity="backward_difference", observer_discretisation="exact_hold")
    assert (o.velocity, o.observer_discretisation) == ("backward-difference", "exact-hold")
    assert SampledOptions(rate=1000.0, velocity="backward_difference") == SampledOptions(rate=1000.0, velocity="backward-difference")
    assert options_for(gs.with_updates(**{"implementation.velocity": "encoder"})).velocity == "backward-difference"
    block = o.to_dict()
    # the certificate block is what the trusted checker reads (format 1): old files and new files alike
    assert block["velocity"] == "backward_difference"
    parse_options(block)
    assert options_from_dict(block) == o
    assert options_from_dict({**block, "velocity": "backward-difference"}) == o
    with pytest.raises(InputError):
        SampledOptions(rate=1000.0, velocity="forward_difference")


def test_every_stage_name_has_one_spelling_and_aliases_are_accepted() -> None:
    assert len({_norm(s) for s in STAGE_NAMES}) == len(STAGE_NAMES)
    for st in STAGE_NAMES:
        assert canonical_stage(st, STAGE_NAMES) == st
        for alias in (st.replace(" ", "-"), st.replace(" ", "_"), st.upper()):
            assert canonical_stage(alias, STAGE_NAMES) == st, alias
    with pytest.raises(InputError) as ei:
        canonical_stage("critcal-rates", STAGE_NAMES)
    msg = str(ei.value)
    assert "did you mean 'critical rates'?" in msg and "'sampled verdict'" in msg and "\n" not in msg


def test_cli_skip_and_option_flags_accept_the_alias(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ppmc_verify.fileio as fio
    import ppmc_verify.report as R
    from ppmc_verify.cli import app

    seen: dict = {}

    def stop(*a, **k):  # the arguments were accepted: stop before the pipeline
        seen["ok"] = True
        raise InputError("stop here")

    monkeypatch.setattr(fio, "check_writable", stop)
    res = CliRunner().invoke(app, ["report", "--skip", "critical-rates", "--skip", "sampled_verdict",
                                   "--observer-discretisation", "exact_hold", "--html", str(tmp_path / "r.html")])
    assert seen.get("ok") and "stop here" in res.output, res.output
    res = CliRunner().invoke(app, ["report", "--skip", "critical-ratez", "--html", str(tmp_path / "r.html")])
    assert res.exit_code == 2 and "'critical rates'" in res.output and "Traceback" not in res.output
    # the library call takes the alias too
    called: dict = {}
    monkeypatch.setattr(R, "run_pipeline", lambda *a, **k: called.update(k) or (_ for _ in ()).throw(InputError("stop")))
    with pytest.raises(InputError):
        R.build_report(skip=("critical-rates",))
    assert called["skip"] == ("critical rates",)


def test_docs_and_help_use_the_one_spelling_and_document_the_alias() -> None:
    from ppmc_verify.cli import app

    for cmd in (["report", "--help"], ["simulate", "--help"], ["certify", "--help"]):
        out = CliRunner().invoke(app, cmd, env={"COLUMNS": "200"}).output
        assert "backward_difference" not in out and "exact_hold" not in out, cmd
    spell = (ROOT / "docs" / "gainset-format.md").read_text()
    section = spell[spell.index("### Spellings"):]
    assert "`backward_difference`" in section or '"backward_difference"' in section
    assert "critical-rates" in section and "interchangeable" in section
    for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = p.read_text()
        if p.name in ("gainset-format.md", "certificate-format.md"):  # where the alias is documented
            continue
        assert "backward_difference" not in text, p.name


@pytest.mark.parametrize("spelling", ["backward_difference", "backward-difference", "Backward Difference"])
def test_stored_gainset_keeps_the_certificate_spelling(spelling: str) -> None:
    """What is hashed and embedded in certificates is the certificate format's spelling, which the trusted checker
    reads (its own domain rules): every spelling of an option gives the same SHA-256 and a stored gain set the
    checker accepts -- the alias layer must not turn a valid user file into one the checker refuses."""
    from ppmc_verify.checker.domain import check_gainset

    ref = default_gainset().with_updates(**{"implementation.velocity": "backward_difference"})
    gs = default_gainset().with_updates(**{"implementation.velocity": spelling})
    assert gs.implementation.velocity == "backward-difference"  # the one spelling, in the object and the report
    assert gs.normalised()["implementation"]["velocity"] == "backward_difference"
    assert gs.sha256() == ref.sha256()
    check_gainset(gs.normalised())  # raises on a value outside the checker's domain
