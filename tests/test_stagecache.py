"""Stage results in the results cache: the JSON codec, the round trip of every cached result type, and the exact
re-check of cached certificates (a tampered one is rejected and recomputed)."""

from __future__ import annotations

import copy
import json
from fractions import Fraction

import numpy as np
import pytest

from ppmc_verify import jsoncodec as J
from ppmc_verify.pipeline import cache as C
from ppmc_verify.pipeline import stagecache as S
from ppmc_verify.status import Status


def _same(a, b) -> bool:
    # NaN-safe equality of two to_dict() values (NaN == NaN as text)
    return json.dumps(a, sort_keys=True, default=repr) == json.dumps(b, sort_keys=True, default=repr)


def test_codec_round_trips_what_json_cannot_say():
    from ppmc_verify.sampled.analysis import CriticalRate

    value = {"t": (1, 2.5, None), (1, "a"): "tuple key", "$k": "a dollar key", "q": Fraction(-3, 7),
             "f": [float("inf"), float("-inf")], "a": np.arange(6, dtype=float).reshape(2, 3),
             "b": np.array([True, False]), "n": np.float64(1.5), "i": np.int64(3), "s": Status.NOT_ESTABLISHED,
             "fs": frozenset({2, 1}), "c": complex(1, -2),
             "dc": CriticalRate(certified_from=None, refuted_up_to=1.0, evaluations=({"x": 1},))}
    back = J.loads(J.dumps(value))
    assert back["t"] == (1, 2.5, None) and back[(1, "a")] == "tuple key" and back["$k"] == "a dollar key"
    assert back["q"] == Fraction(-3, 7) and back["f"] == [float("inf"), float("-inf")]
    assert back["a"].shape == (2, 3) and back["a"].dtype == float and np.array_equal(back["a"], value["a"])
    assert back["b"].dtype == bool and list(back["b"]) == [True, False]
    assert type(back["n"]) is np.float64 and type(back["i"]) is np.int64 and back["s"] is Status.NOT_ESTABLISHED
    assert back["fs"] == frozenset({1, 2}) and back["c"] == complex(1, -2) and back["dc"] == value["dc"]
    assert json.loads(J.dumps(value))  # plain JSON: no NaN literal, nothing else
    with pytest.raises(J.CodecError):
        J.dumps(object())


@pytest.mark.parametrize("text", [
    '{"$dc": "os:system", "f": {}}',  # not this package
    '{"$dc": "ppmc_verify.pipeline.cache:ResultsCache", "f": {}}',  # this package, not a dataclass
    '{"$dc": "ppmc_verify.sampled.analysis:CriticalRate", "f": {"certified_from": 1.0}}',  # a field missing
    '{"$dc": "ppmc_verify.sampled.analysis:CriticalRate", "f": {"certified_from": "1 kHz", "refuted_up_to": null}}',
    '{"$dc": "ppmc_verify.sampled.analysis:CriticalRate.width", "f": {}}',
    '{"$dc": "ppmc_verify..x:Y", "f": {}}',
    '{"$nd": "<f8", "shape": [2, 2], "data": [1.0, 2.0]}',  # shape and data disagree
    '{"$nd": "|O", "shape": [1], "data": [1]}',  # object array
    '{"$e": "ppmc_verify.status:Status", "v": "probably"}',
    '{"$f": "1e999"}', '{"$t": 3}', '{"$zz": 1}', '[NaN]',
])
def test_codec_refuses_what_it_did_not_write(text):
    with pytest.raises(J.CodecError):
        J.loads(text)


def test_large_arrays_are_packed_and_round_trip_bit_for_bit():
    # traces (a simulation run: 16 arrays of ~10k samples) are written as base64 of their little-endian bytes: exact,
    # non-finite values included, in about a quarter of the text of a list of floats
    rng = np.random.default_rng(7)
    f = np.concatenate([rng.standard_normal(996), [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1e308]])
    arrays = [f, f.reshape(3, -1), np.where(np.abs(f) > 1e38, np.inf, f).astype(np.float32), f.astype(">f8"), np.arange(-500, 500, dtype=np.int64) * 2**52,
              rng.integers(0, 2, 300).astype(bool), np.arange(300, dtype=np.uint8), np.zeros((0, 3))]
    for a in arrays:
        enc = J.encode(a)
        back = J.loads(J.dumps(a))
        assert back.shape == a.shape and back.dtype == a.dtype.newbyteorder("<"), a.dtype
        assert back.astype(a.dtype).tobytes() == a.tobytes(), a.dtype
        back[...] = back  # writable, not a view of the decoded text
        if a.size >= J.PACK_AT:
            assert set(enc) == {"$nd", "shape", "b64"}, a.dtype
    packed, listed = len(J.dumps(f)), len(json.dumps(f.tolist()))
    assert packed < 0.75 * listed, (packed, listed)
    small = J.encode(np.arange(3.0))
    assert small["data"] == [0.0, 1.0, 2.0]  # a short array stays readable


@pytest.mark.parametrize("value", [
    {"$nd": "<f8", "shape": [2], "b64": "AAAAAAAA8D8="},  # one float for a shape of two
    {"$nd": "<f8", "shape": [1], "b64": "AAAAAAAA8D8"},  # bad padding
    {"$nd": "<f8", "shape": [1], "b64": "AAAAAAAA!D8="},  # not base64
    {"$nd": "<f8", "shape": [1], "b64": 7},
    {"$nd": ">f8", "shape": [1], "b64": "AAAAAAAA8D8="},  # the writer only writes little-endian
    {"$nd": "|b1", "shape": [3], "b64": "AAIB"},  # a boolean byte 2 (between a 0 and a 1)
    {"$nd": "<f8", "shape": [1], "b64": "AAAAAAAA8D8=", "data": [1.0]},  # both forms
    {"$nd": "|O", "shape": [1], "b64": "AAAAAAAA8D8="},
    {"$nd": "<f8", "shape": [-1], "b64": ""},
])
def test_codec_refuses_a_packed_array_it_did_not_write(value):
    with pytest.raises(J.CodecError):
        J.decode(value)


def test_every_cached_result_type_round_trips(paper_run):
    from ppmc_verify.certificate.outcome import CertifyOutcome
    from ppmc_verify.sampled.analysis import SampledResult
    from ppmc_verify.sampled.performance import PerformanceResult
    from ppmc_verify.sampled.validate import SampledValidation
    from ppmc_verify.sim.fidelity import FidelityStudies
    from ppmc_verify.sim.validate import ValidationResult

    r = paper_run
    cases = [(CertifyOutcome, r.certify), (SampledResult, r.sampled_verdicts[0][1]), (PerformanceResult, r.performance),
             (ValidationResult, r.validation), (SampledValidation, r.sampled_validation), (FidelityStudies, r.fidelity)]
    for cls, obj in cases:
        assert isinstance(obj, cls), cls
        text = obj.to_json()
        back = cls.from_json(text)
        assert type(back) is cls and back.to_json() == text, cls
        if cls is CertifyOutcome:  # to_dict of the parts (the outcome has none of its own)
            assert back.certificate.to_json() == obj.certificate.to_json()
            assert back.check.to_dict() == obj.check.to_dict() and back.status is obj.status
        else:
            assert _same(back.to_dict(), obj.to_dict()), cls
        with pytest.raises(J.CodecError):  # a result of another type is not this one
            (ValidationResult if cls is not ValidationResult else FidelityStudies).from_json(text)


def _tamper_P(doc: dict) -> None:
    """A deliberate edit: the first entry of the Lyapunov matrix of the certificate's exact variables (P, P0, ...;
    for kind ppmc T, with P_i = F_i^T T F_i), its sign flipped."""
    name = next(k for k in sorted(doc["variables"]) if k.startswith("P") or k == "T")
    doc["variables"][name][0][0] = "-" + str(doc["variables"][name][0][0]).lstrip("-")


def _untimed(text: str) -> dict:
    d = json.loads(text)
    d["solver"].pop("time")
    return d


def _restamp(cache: C.ResultsCache, gs, stage: str, options, payload) -> None:
    """Write ``payload`` as a well-formed entry (the payload hash recomputed, as a deliberate edit would)."""
    cache.store(gs.sha256(), stage, options, payload)


def _counted(monkeypatch, module, name: str) -> list:
    """Replace ``module.name`` by a wrapper that appends to the returned list on every call (and then calls it)."""
    calls: list = []
    real = getattr(module, name)
    monkeypatch.setattr(module, name, lambda *a, **k: calls.append(1) or real(*a, **k))
    return calls


def test_a_tampered_cached_certificate_is_rechecked_rejected_and_recomputed(tmp_path, monkeypatch):
    from ppmc_verify.pipeline import certify as certify_mod
    from ppmc_verify.pipeline.run import STAGE_NAMES, run_pipeline
    from ppmc_verify.theory.gainset import default_gainset

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    calls = _counted(monkeypatch, certify_mod, "certify")
    skip = tuple(n for n in STAGE_NAMES if n != "certificate")
    cold = run_pipeline(skip=skip, workers=0)
    assert len(calls) == 1 and cold.certify.success
    warm = run_pipeline(skip=skip, workers=0)
    assert len(calls) == 1, "the warm run took the certificate from the cache"
    assert warm.certificate_json == cold.certificate_json and warm.verdicts()["Certificate"].status is \
        cold.verdicts()["Certificate"].status

    gs, cache = default_gainset(), C.ResultsCache(tmp_path)
    key = {"variant": "auto"}
    payload = cache.load(gs.sha256(), "certificate", key)
    cert = payload["f"]["certificate"]["f"]["data"]
    _tamper_P(cert)
    _restamp(cache, gs, "certificate", key, payload)
    assert cache.load(gs.sha256(), "certificate", key) is not None  # the entry itself is well formed
    from ppmc_verify.certificate.outcome import CertifyOutcome

    assert S.load(cache, gs, "certificate", key, CertifyOutcome, S.recheck_certify) is None
    assert cache.rejected == ["certificate"]
    again = run_pipeline(skip=skip, workers=0)
    assert len(calls) == 2, "the tampered certificate was recomputed"
    assert _untimed(again.certificate_json) == _untimed(cold.certificate_json)  # recomputed: equal but for solver time
    assert S.load(cache, gs, "certificate", key, CertifyOutcome, S.recheck_certify) is not None  # overwritten


def test_a_certificate_of_another_gain_set_is_not_taken(paper_run, tmp_path):
    from ppmc_verify.certificate.outcome import CertifyOutcome

    gs = paper_run.gainset
    other = gs.with_updates(**{"controller.k1": gs.controller.k1 * 1.01})
    cache = C.ResultsCache(tmp_path)
    S.store(cache, other, "certificate", {}, paper_run.certify)  # filed under the other gain set's hash
    assert S.load(cache, other, "certificate", {}, CertifyOutcome, S.recheck_certify) is None
    assert S.load(cache, gs, "certificate", {}, CertifyOutcome, S.recheck_certify) is None  # not found
    S.store(cache, gs, "certificate", {}, paper_run.certify)
    assert S.load(cache, gs, "certificate", {}, CertifyOutcome, S.recheck_certify) is not None


def test_tampered_sampled_and_performance_certificates_are_rejected(paper_run, tmp_path):
    from ppmc_verify.sampled.analysis import SampledResult
    from ppmc_verify.sampled.performance import PerformanceResult

    gs, cache = paper_run.gainset, C.ResultsCache(tmp_path)
    rows = [res for _, res in paper_run.sampled_verdicts if res.certificate is not None]
    perf = paper_run.performance
    cases = ([("sampled verdict", SampledResult, S.recheck_sampled, rows[0], ("certificate",))] if rows else []) + \
        ([("prescribed performance", PerformanceResult, S.recheck_performance, perf, ("certificate_document",))]
         if perf.certificate_document is not None else [])
    assert cases, "the paper's run carries no sampled certificate to re-check"
    for stage, cls, recheck, obj, path in cases:
        S.store(cache, gs, stage, {}, obj)
        assert S.load(cache, gs, stage, {}, cls, recheck) is not None, stage
        payload = cache.load(gs.sha256(), stage, {})
        _tamper_P(payload["f"][path[0]])
        _restamp(cache, gs, stage, {}, payload)
        assert S.load(cache, gs, stage, {}, cls, recheck) is None, stage
        assert cache.rejected[-1] == stage


def test_certify_validation_is_taken_from_the_cache(paper_run, tmp_path, monkeypatch):
    # the report's entry (the session run's validation, stored as the report stage stores it) serves certify's
    # validate_continuous: the key is the certificate without its solver block, so two runs that find the same
    # certificate in different solve times share it
    import copy

    from ppmc_verify.pipeline import run as R

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    gs, cert = paper_run.gainset, paper_run.certify.certificate
    spread = 3.0 * paper_run.duration_scale
    S.store(C.ResultsCache(), gs, "validation", R._validation_key(cert.data, spread), paper_run.validation)
    other = copy.deepcopy(cert.data)
    other["solver"]["time"] = 123.0

    def boom(*a, **k):
        raise AssertionError("validation recomputed")

    monkeypatch.setattr(R, "_validate_task", boom)
    warm = R.validate_continuous(other, gs, spread_duration=spread, workers=0, cache=True)
    assert warm.to_json() == paper_run.validation.to_json()
    with pytest.raises(AssertionError, match="recomputed"):  # --no-cache: not read
        R.validate_continuous(cert, gs, spread_duration=spread, workers=0, cache=False)
    with pytest.raises(AssertionError, match="recomputed"):  # another run length is another entry
        R.validate_continuous(cert, gs, spread_duration=2 * spread, workers=0, cache=True)
    changed = copy.deepcopy(cert.data)
    changed["variables"]["T"][0][0] = "1"
    with pytest.raises(AssertionError, match="recomputed"):  # another certificate is another entry
        R.validate_continuous(changed, gs, spread_duration=spread, workers=0, cache=True)


def test_certify_and_report_have_no_cache(monkeypatch):
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    for cmd in ("certify", "report"):
        out = CliRunner().invoke(app, [cmd, "--help"], env={"COLUMNS": "200"})
        assert out.exit_code == 0 and "--no-cache" in out.stdout, cmd


def test_the_sampled_worker_tasks_take_rechecked_results_from_the_cache(paper_run, tmp_path, monkeypatch):
    # the worker tasks of the sampled verdict and critical rate: a stored result is taken (its certificate re-checked
    # in the worker), a tampered one makes the task compute again
    from dataclasses import replace

    from ppmc_verify.pipeline import run as R
    from ppmc_verify.sampled import analysis
    from ppmc_verify.sampled.analysis import CriticalRate
    from ppmc_verify.theory.implementation import options_for

    gs, cache = paper_run.gainset, C.ResultsCache(tmp_path)
    res = paper_run.sampled_verdicts[0][1]  # the own options' verdict
    o = options_for(gs)
    S.store(cache, gs, "sampled verdict", R._sampled_key(o), res)

    def boom(*a, **k):
        raise AssertionError("recomputed")

    monkeypatch.setattr(analysis, "analyse_sampled", boom)
    got, _ = R._analyse_set(gs, o, cache)
    assert got.to_json() == res.to_json()
    cr = CriticalRate(certified_from=1000.0, refuted_up_to=990.0, seconds=2.0)
    S.store(cache, gs, "critical rates", R._sampled_key(o), cr)
    rated, _ = R._rate_set((got, 0.0), gs, "gain set's own options", None, cache)
    assert rated.critical_rate == cr and rated.seconds == got.seconds + 2.0
    assert rated.to_json() == replace(res, critical_rate=cr, seconds=res.seconds + 2.0).to_json()
    if res.certificate is not None:  # a tampered certificate: recomputed (here: the patched analysis is called)
        payload = cache.load(gs.sha256(), "sampled verdict", R._sampled_key(o))
        _tamper_P(payload["f"]["certificate"])
        _restamp(cache, gs, "sampled verdict", R._sampled_key(o), payload)
        with pytest.raises(AssertionError, match="recomputed"):
            R._analyse_set(gs, o, cache)
    with pytest.raises(AssertionError, match="recomputed"):  # --no-cache
        R._analyse_set(gs, o, None)


def test_rendered_equations_and_figures_are_cached_by_content(tmp_path, monkeypatch):
    import re

    from ppmc_verify.report import figcache as FC
    from ppmc_verify.report import figures as F
    from ppmc_verify.report import sampled_section as SS

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    disk = F._math_svg_cached.__wrapped__  # below the in-process lru_cache: the disk layer
    a = disk(r"x_1^2 + \sigma_1", 11.0, 400.0)
    assert len(list(tmp_path.glob("figure-*"))) == 1

    def boom(*a, **k):
        raise AssertionError("drawn")

    monkeypatch.setattr(F, "wrap_math", boom)  # drawing anything now fails
    assert disk(r"x_1^2 + \sigma_1", 11.0, 400.0) == a  # the same content: from the cache
    with pytest.raises(AssertionError, match="drawn"):  # other content (here: font size) is drawn
        disk(r"x_1^2 + \sigma_1", 12.0, 400.0)
    FC.disk_cache(False)
    try:
        with pytest.raises(AssertionError, match="drawn"):  # report --no-cache
            disk(r"x_1^2 + \sigma_1", 11.0, 400.0)
    finally:
        FC.disk_cache(True)
    monkeypatch.undo()
    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    tr = {"e": [0.1, -0.1, 0.05], "omega": [1.0, -1.0, 0.5], "current": [0.5, -0.5, 0.2]}
    svg1, png1 = SS._orbit_figure(tr, 10000.0, "x")
    monkeypatch.setattr(F, "new_figure", boom)
    svg2, png2 = SS._orbit_figure(tr, 10000.0, "x")
    assert png2 == png1
    ids1, ids2 = set(re.findall(r'id="([^"]+)"', svg1)), set(re.findall(r'id="([^"]+)"', svg2))
    assert ids1 and len(ids2) == len(ids1) and not ids1 & ids2  # fresh ids: both can sit in one HTML page
    assert re.sub(r'(id="|#)c\d+-', r"\1", svg2) == svg1  # otherwise the same drawing
    with pytest.raises(AssertionError, match="drawn"):
        SS._orbit_figure(dict(tr, e=[0.1, -0.1, 0.06]), 10000.0, "x")


def test_an_option_sets_cached_design_verdict_is_rechecked_for_its_own_options(paper_run, tmp_path):
    """The backward-difference row of the design verdict is cached with its certificate: re-checked against the gain
    set as run with those options; the same entry presented as the own options' result, or tampered, is refused."""
    from ppmc_verify.sampled.performance import PerformanceResult

    rows = {name: res for name, res in (paper_run.performance_sets or ())}
    name = next((n for n, r in rows.items() if "backward" in n and r.certificate_document is not None), None)
    if name is None:
        pytest.skip("no certified backward-difference design verdict in this run")
    from ppmc_verify.pipeline.sampled import PERFORMANCE_OPTION_SETS
    from ppmc_verify.theory.implementation import options_for

    gs, cache = paper_run.gainset, C.ResultsCache(tmp_path)
    o = options_for(gs, **dict(PERFORMANCE_OPTION_SETS)["backward-difference velocity"])
    S.store(cache, gs, "prescribed performance", {"k": 1}, rows[name])
    assert S.load(cache, gs, "prescribed performance", {"k": 1}, PerformanceResult, S.performance_recheck(o)) is not None
    # the own options' re-check: the certificate is about other options (and another gain set as run)
    assert S.load(cache, gs, "prescribed performance", {"k": 1}, PerformanceResult, S.recheck_performance) is None
    payload = cache.load(gs.sha256(), "prescribed performance", {"k": 1})
    _tamper_P(payload["f"]["certificate_document"])
    _restamp(cache, gs, "prescribed performance", {"k": 1}, payload)
    assert S.load(cache, gs, "prescribed performance", {"k": 1}, PerformanceResult, S.performance_recheck(o)) is None


def _sim_runs(run) -> dict:
    return {(case, ctrl): res for case, cr in run.simulation.items() for ctrl, res in cr.runs.items()}


def test_the_simulation_stage_is_taken_from_the_cache_and_a_wrong_entry_is_recomputed(tmp_path, monkeypatch):
    from ppmc_verify.pipeline.run import _SIM_GROUPS, STAGE_NAMES, run_pipeline
    from ppmc_verify.sim import simulate as sim_mod
    from ppmc_verify.theory.gainset import default_gainset

    monkeypatch.setenv(C.CACHE_ENV, str(tmp_path))
    calls = _counted(monkeypatch, sim_mod, "simulate")
    skip = tuple(n for n in STAGE_NAMES if n != "simulation")
    n_runs = sum(len(g) for g in _SIM_GROUPS)
    cold = run_pipeline(skip=skip, workers=0, duration_scale=0.05)
    assert len(calls) == n_runs
    warm = run_pipeline(skip=skip, workers=0, duration_scale=0.05)
    assert len(calls) == n_runs, "the warm run took the simulation from the cache"
    a, b = _sim_runs(cold), _sim_runs(warm)
    assert a.keys() == b.keys() and len(a) == n_runs
    for k in a:  # the very traces, bit for bit, and the same metrics
        for name in a[k].TRACE_NAMES:
            x, y = getattr(a[k], name), getattr(b[k], name)
            assert (x is None and y is None) or x.tobytes() == y.tobytes(), (k, name)
        assert J.dumps(a[k].metrics) == J.dumps(b[k].metrics), k  # NaN where a run has no steady state
    assert warm.verdicts()["Simulation"].to_dict() == cold.verdicts()["Simulation"].to_dict()
    other = run_pipeline(skip=skip, workers=0, duration_scale=0.06)  # another duration: its own entry
    assert len(calls) == 2 * n_runs and other.simulation["I"].runs["ppmc"].t[-1] > cold.simulation["I"].runs["ppmc"].t[-1]

    gs, cache = default_gainset(), C.ResultsCache(tmp_path)
    key = {"duration_scale": 0.05, "groups": _SIM_GROUPS}
    rows = cache.load(gs.sha256(), "simulation", key)  # a list of {"$t": [case, controller, result, error]}
    i = next(j for j, row in enumerate(rows) if row["$t"][1] == "ppmc")

    def swapped_controller(rs):  # a PPMC run filed as the baseline's (the result keeps its own controller name)
        row = copy.deepcopy(rs[i])
        row["$t"][1] = "baseline"
        return [row if j == i else r for j, r in enumerate(rs)]

    no_derivation = [r for r in rows if r["$t"][0] != "*"]
    assert len(no_derivation) == len(rows) - 1
    for bad in (rows[:-2], rows + rows[:1], swapped_controller(rows), no_derivation):
        _restamp(cache, gs, "simulation", key, bad)
        before = len(calls)
        again = run_pipeline(skip=skip, workers=0, duration_scale=0.05)
        assert len(calls) == before + n_runs, "the wrong entry was refused and the runs recomputed"
        assert _sim_runs(again).keys() == a.keys()
