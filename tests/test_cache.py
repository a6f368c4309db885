"""The results cache: JSON entries keyed by gain set, stage, options and tool version; never trusted."""

from __future__ import annotations

import json
import os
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


class _Gs:
    """What the stage cache reads of a gain set: its SHA-256."""

    def sha256(self):
        return "ab" * 32


def test_a_tampered_critical_rate_entry_is_recomputed(tmp_path):
    # a payload with a valid hash but not the shape of a bracket (a deliberate edit) is refused by the
    # stage's decoder: the stage recomputes instead of presenting it
    from ppmc_verify.pipeline import stagecache as S
    from ppmc_verify.sampled.analysis import CriticalRate

    cache, gs, key = C.ResultsCache(tmp_path), _Gs(), {"options": {"rate_hz": 10000.0}}
    good = CriticalRate(certified_from=1000.0, refuted_up_to=841.0, evaluations=({"rate_hz": 1000.0},),
                        spectral_threshold_hz={"baseline": 647.0}, seconds=1.0)
    S.store(cache, gs, "critical rates", key, good)
    got = S.load(cache, gs, "critical rates", key, CriticalRate)
    assert got == good and got.certified_from == 1000.0
    payload = cache.load(gs.sha256(), "critical rates", key)
    for field, value in (("certified_from", "1000 Hz"),  # not a number
                         ("evaluations", "all"),  # not the evaluations
                         ("refuted_up_to", {"$f": "1e400"})):  # not a tag of the codec
        bad = json.loads(json.dumps(payload))
        bad["f"][field] = value
        cache.store(gs.sha256(), "critical rates", key, bad)
        assert S.load(cache, gs, "critical rates", key, CriticalRate) is None, field
    # another result type in the entry (a foreign payload with a valid hash)
    S.store(cache, gs, "critical rates", key, C.__name__)
    assert S.load(cache, gs, "critical rates", key, CriticalRate) is None
    assert cache.rejected.count("critical rates") == 4


def test_a_bracket_with_non_finite_numbers_is_stored(tmp_path):
    # the warm report used to miss: a bracket whose evaluations hold inf was not JSON (allow_nan=False) and was
    # silently not stored; the codec writes non-finite floats as tags
    from ppmc_verify.pipeline import stagecache as S
    from ppmc_verify.sampled.analysis import CriticalRate

    cache, gs = C.ResultsCache(tmp_path), _Gs()
    cr = CriticalRate(certified_from=None, refuted_up_to=841.0, evaluations=({"rate_hz": 1000.0, "margin": float("inf"),
                      "radius": float("nan")},), spectral_threshold_hz={"baseline": None}, reason="no certificate")
    S.store(cache, gs, "critical rates", {}, cr)
    back = S.load(cache, gs, "critical rates", {}, CriticalRate)
    assert back is not None and back.evaluations[0]["margin"] == float("inf") and back.reason == "no certificate"
    assert back.evaluations[0]["radius"] != back.evaluations[0]["radius"]  # NaN


def test_cache_clear_cli(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    C.ResultsCache().store("ab" * 32, "s", {}, 1)
    res = CliRunner().invoke(app, ["cache", "clear", "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["removed"] == 1
    assert not list(tmp_path.iterdir())
