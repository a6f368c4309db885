"""The results cache: JSON entries keyed by gain set, stage, options and tool version; never trusted."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import pytest

from ppmc_verify.pipeline import cache as C


@pytest.fixture()
def store(tmp_path):
    return C.ResultsCache(tmp_path)


def test_the_suite_never_uses_the_users_cache():
    assert C.cache_dir() == __import__("pathlib").Path(os.environ[C.CACHE_ENV])
    assert "ppmc-cache" in str(C.cache_dir())


def test_round_trip_and_key_fields(store):
    p = store.store("ab" * 32, "critical rates", {"n": 1}, {"x": [1.5, None, "s"]})
    assert p is not None and p.suffix == ".json"
    assert store.load("ab" * 32, "critical rates", {"n": 1}) == {"x": [1.5, None, "s"]}
    # another gain set, stage or option set is another entry: nothing is found
    assert store.load("cd" * 32, "critical rates", {"n": 1}) is None
    assert store.load("ab" * 32, "critical rates", {"n": 2}) is None
    assert store.load("ab" * 32, "validation", {"n": 1}) is None
    assert json.loads(p.read_text())["tool_version"] == C.tool_version()


def test_a_damaged_entry_is_ignored(store):
    p = store.store("ab" * 32, "s", {}, {"x": 1.0})
    doc = json.loads(p.read_text())
    doc["payload"]["x"] = 2.0  # edited without the payload hash
    p.write_text(json.dumps(doc))
    assert store.load("ab" * 32, "s", {}) is None and store.rejected == ["s"]
    p.write_text("{not json")
    assert store.load("ab" * 32, "s", {}) is None


def test_a_foreign_or_stale_entry_is_ignored(store):
    p = store.store("ab" * 32, "s", {}, {"x": 1.0})
    doc = json.loads(p.read_text())
    for field, value in (("gainset_sha256", "cd" * 32), ("tool_version", "0.0.0+other"), ("stage", "t"),
                         ("format", "something-else/9")):
        bad = dict(doc, **{field: value})
        p.write_text(json.dumps(bad))
        assert store.load("ab" * 32, "s", {}) is None, field


def test_disabled_cache_reads_and_writes_nothing(tmp_path):
    off = C.ResultsCache(tmp_path, enabled=False)
    assert off.store("ab" * 32, "s", {}, {"x": 1}) is None and not list(tmp_path.iterdir())
    on = C.ResultsCache(tmp_path)
    on.store("ab" * 32, "s", {}, {"x": 1})
    assert off.load("ab" * 32, "s", {}) is None


def test_clear_removes_only_cache_entries(tmp_path):
    st = C.ResultsCache(tmp_path)
    st.store("ab" * 32, "s", {}, 1)
    st.store("ab" * 32, "t", {}, 2)
    (tmp_path / "mine.txt").write_text("keep")
    assert C.clear(tmp_path) == 2
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def _rates_run(tmp_path, names):
    from ppmc_verify.theory.gainset import default_gainset

    return SimpleNamespace(gs=default_gainset(), cache=C.ResultsCache(tmp_path)), names


def test_a_tampered_critical_rate_entry_is_recomputed(tmp_path):
    # a payload with a valid hash but not the shape of a bracket (a deliberate edit) is refused by the
    # stage's decoder: the stage recomputes instead of presenting it
    from ppmc_verify.pipeline import run as R

    r, names = _rates_run(tmp_path, ["gain set's own options", "one-sample delay"])
    good = {"certified_from": 1000.0, "refuted_up_to": 841.0, "evaluations": [{"rate_hz": 1000.0}],
            "spectral_threshold_hz": {"baseline": 647.0}, "seconds": 1.0}
    r.cache.store(r.gs.sha256(), "critical rates", R._rates_key(), {n: good for n in names})
    got = R._cached_rates(r, names)
    assert got is not None and got["one-sample delay"].certified_from == 1000.0
    for bad in ({names[0]: good},  # a row missing
                {n: dict(good, certified_from="1000 Hz") for n in names},  # not a number
                {n: dict(good, evaluations="all") for n in names}):
        r.cache.store(r.gs.sha256(), "critical rates", R._rates_key(), bad)
        assert R._cached_rates(r, names) is None
    assert r.cache.rejected.count("critical rates") == 3


def test_cache_clear_cli(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    C.ResultsCache().store("ab" * 32, "s", {}, 1)
    res = CliRunner().invoke(app, ["cache", "clear", "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["removed"] == 1
    assert not list(tmp_path.iterdir())
