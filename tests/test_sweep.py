"""Sweeps: spec validation, deterministic points, executors, resumable output, maps, CLI.

The machinery tests use a cheap arithmetic evaluator (``_toy``) whose result is
a closed-form function of the point's gain set, so every expected value is
computed independently here.  The stage tests (conditions, lmi, simulation)
compare the sweep table with the stage APIs called point by point.
"""

from __future__ import annotations

import csv
import os
import math
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ppmc_verify import sweep as S
from ppmc_verify.sweep import evaluators as EV, journal as SJ, maps as SM, points as SP, run as R
from ppmc_verify.cli import app
from ppmc_verify.errors import GainSetError, InputError
from ppmc_verify.sweep.executors import LocalExecutor, SerialExecutor
from ppmc_verify.theory.gainset import default_gainset

GRID_SPEC = """
name = "toy"
compute = ["conditions"]
chunk_size = 3
[axes]
k1 = { linspace = [400, 3200, 5] }
l1 = { logspace = [500, 8000, 3] }
"performance.p1.p_inf" = { list = [0.1, 7.0] }
[maps]
x = "k1"
y = "l1"
"""

RANDOM_SPEC = """
name = "toy-random"
compute = ["conditions"]
seed = 11
samples = 4
chunk_size = 5
[axes]
l2 = { list = [30, 50] }
"plant.inertia_error" = { uniform = [-0.3, 0.3] }
"performance.p1.a" = { loguniform = [1, 20] }
velocity = { choice = ["exact", "encoder", "backward_difference"] }
"""

CALLS: list[int] = []


def _toy_value(gs) -> tuple[float, bool]:
    c = gs.controller
    m = c.l1 * c.l2 - c.k1 + 1e3 * gs.plant.inertia_error + gs.performance.p1.a
    return m, m > 0


def _toy(spec: S.SweepSpec) -> S.Evaluator:
    def evaluate(gainsets, spec, points):
        CALLS.extend(p.id for p in points)
        return [dict(zip(("toy.margin", "toy.holds"), _toy_value(g))) for g in gainsets]

    return S.Evaluator("conditions", ("toy.margin", "toy.holds"), evaluate, (("toy.margin", "margin"), ("toy.holds", "flag")))


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setitem(S.EVALUATORS, "conditions", _toy)
    # get_evaluator fills the registry lazily; make sure the other entries exist too.
    for k, f in EV._evaluator_factories().items():
        if k != "conditions":
            monkeypatch.setitem(S.EVALUATORS, k, f)
    CALLS.clear()
    yield CALLS


def _rows(path: Path) -> list[list[str]]:
    """Columns and rows of a table or journal (comment lines -- the header, block digests -- left out)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# ppmc-verify/sweep ")
    return list(csv.reader([ln for ln in lines[1:] if not ln.startswith("#")]))


# ------------------------------------------------------------------ spec validation


@pytest.mark.parametrize(
    "text, needle",
    [
        ("compute = ['conditions']\n[axes]\nk9 = { linspace = [1, 2, 3] }", "axes.k9"),
        ("compute = ['conditions']\n[axes]\nk1 = { linspace = [1, 2] }", "[start, stop, num]"),
        ("compute = ['conditions']\n[axes]\nk1 = { linspace = [1, 2, 0] }", "integer >= 1"),
        ("compute = ['conditions']\n[axes]\nk1 = { logspace = [0, 2, 3] }", "start > 0"),
        ("compute = ['conditions']\n[axes]\nk1 = { uniform = [5, 1] }", "low < high"),
        ("compute = ['conditions']\n[axes]\nk1 = { uniform = [1, 5] }", "samples: missing"),
        ("compute = ['conditions']\n[axes]\nk1 = { gauss = [1, 5] }", "unknown axis kind 'gauss'"),
        ("compute = ['conditions']\n[axes]\nk1 = { list = [1, 'nan'] }", "axes.k1.list[1]"),
        ("compute = ['conditions']\n[axes]\nk1 = { list = ['__import__(\"os\")'] }", "axes.k1.list[0]"),
        ("compute = ['certify']\n[axes]\nk1 = { list = [1] }", "'certify' is not one of"),
        ("compute = ['conditions']\nbogus = 1\n[axes]\nk1 = { list = [1] }", "unknown key 'bogus'"),
        ("compute = ['conditions']\n[axes]\nvelocity = { linspace = [1, 2, 3] }", "takes str values"),
        ("compute = ['conditions']\n[axes]\n'scenario.load_amplitude' = { list = [1] }", "add \"simulation\""),
        ("compute = ['conditions']\n[axes]\nk1 = { list = [1, 2] }\n[maps]\nx = 'k1'\ny = 'l2'", "maps.y = 'l2'"),
        ("compute = ['conditions']\nseed = -1\n[axes]\nk1 = { list = [1] }", "seed = -1"),
        ("compute = ['conditions']\n[axes]\nk1 = { list = [1] }\nk2 = 3", "axes.k2 = 3"),
        ("compute = ['conditions'\n", "not valid TOML"),
    ],
)
def test_bad_spec_one_line_error(text, needle):
    with pytest.raises(InputError) as exc:
        S.loads_sweep_spec(text, source="spec.toml")
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg and msg.startswith("spec.toml")


def test_aliases_and_values():
    spec = S.loads_sweep_spec(GRID_SPEC)
    assert spec.keys == ("controller.k1", "controller.l1", "performance.p1.p_inf")
    # logspace takes values (geometric spacing), not numpy's exponents
    assert spec.axes[1].values == pytest.approx((500.0, 2000.0, 8000.0))
    assert spec.n_points == 5 * 3 * 2
    assert S.loads_sweep_spec('compute="conditions"\n[axes]\nk1 = { list = ["2*pi"] }').axes[0].values == (2 * math.pi,)


# ------------------------------------------------------------------ points


def test_grid_points_are_the_cartesian_product():
    spec = S.loads_sweep_spec(GRID_SPEC)
    import itertools

    expected = list(itertools.product(*(a.values for a in spec.axes)))
    assert [p.values for p in S.generate_points(spec)] == expected


def test_random_points_depend_only_on_seed_and_id():
    spec = S.loads_sweep_spec(RANDOM_SPEC)
    pts = S.generate_points(spec)
    assert len(pts) == 2 * 4
    # independent of how many points there are: a larger sample keeps the first ids' draws
    bigger = S.loads_sweep_spec(RANDOM_SPEC.replace("samples = 4", "samples = 9"))
    # (ids map to grid points differently with another sample count; compare the same id/grid point)
    assert S.point_values(bigger, 0) == pts[0].values
    for p in pts:
        rng = np.random.default_rng(np.random.SeedSequence(11, spawn_key=(p.id,)))
        ie = rng.uniform(-0.3, 0.3)
        a = math.exp(rng.uniform(math.log(1), math.log(20)))
        vel = ("exact", "encoder", "backward_difference")[int(rng.integers(3))]
        assert p.values == ((30.0, 50.0)[p.id // 4], ie, a, vel)
    other = S.loads_sweep_spec(RANDOM_SPEC.replace("seed = 11", "seed = 12"))
    assert S.point_values(other, 3) != pts[3].values


# ------------------------------------------------------------------ run, executors, resume


def _expected_toy_rows(spec):
    gs = default_gainset()
    out = {}
    for p in S.generate_points(spec):
        try:
            g = S.point_gainset(gs, spec, p)
        except Exception:
            out[p.id] = ("invalid", None, None)
            continue
        m, h = _toy_value(g)
        out[p.id] = ("ok", m, h)
    return out


def test_serial_run_matches_independent_computation(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    res = S.run_sweep(spec, out=tmp_path / "t.csv")
    assert res.complete and res.n_computed == spec.n_points
    assert sorted(toy) == list(range(0, 30, 2))  # the 15 valid points, each once
    exp = _expected_toy_rows(spec)
    for row in res.table.as_dicts():
        st, m, h = exp[row["point_id"]]
        assert row["status"] == st
        if st == "ok":
            assert row["toy.margin"] == m and row["toy.holds"] is h  # repr round-trips exactly
    assert res.n_invalid == 15  # p_inf = 7 > p0 = 2 pi breaks (7)
    assert "p0" in res.table.as_dicts()[1]["message"]


def test_local_process_pool_equals_serial(toy, tmp_path):
    spec = S.loads_sweep_spec(RANDOM_SPEC)
    S.run_sweep(spec, out=tmp_path / "a.csv")
    with LocalExecutor(2) as ex:
        S.run_sweep(spec, out=tmp_path / "b.csv", executor=ex)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_dask_local_cluster_equals_local_run(toy, tmp_path):
    distributed = pytest.importorskip("distributed")
    from ppmc_verify.sweep.executors import DaskExecutor

    spec = S.loads_sweep_spec(RANDOM_SPEC)
    S.run_sweep(spec, out=tmp_path / "local.csv", executor=SerialExecutor())
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, host="127.0.0.1", protocol="tcp", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        with DaskExecutor(cluster.scheduler_address) as ex:
            assert ex.workers == 2
            S.run_sweep(spec, out=tmp_path / "dask.csv", executor=ex)
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()


class _Stop(Exception):
    pass


def test_interrupted_sweep_resumes_without_recomputing(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    ref = tmp_path / "ref.csv"
    S.run_sweep(spec, out=ref)
    toy.clear()

    out = tmp_path / "run.csv"

    def stop_after_4_blocks(done, total):
        if done >= 12:
            raise _Stop

    with pytest.raises(_Stop):
        S.run_sweep(spec, out=out, on_block=stop_after_4_blocks)
    first = sorted(toy)
    partial = _rows(out)[1:]
    on_disk = sorted(int(r[0]) for r in partial)
    assert on_disk == list(range(12))  # every finished block is on disk ...
    assert first == [i for i in on_disk if i % 2 == 0]  # ... and every evaluated point in it
    # (the odd ids have p_inf = 7 > p0: invalid, never evaluated)
    assert S.count_done(spec, None, out) == 12  # what the progress bar leaves out of its ETA
    assert S.count_done(S.loads_sweep_spec(GRID_SPEC.replace("5] }", "6] }")), None, out) == 0  # not ours
    toy.clear()
    res = S.run_sweep(spec, out=out)
    assert res.complete and res.n_resumed == 12 and res.n_computed == spec.n_points - 12
    assert not set(toy) & set(first)  # nothing computed twice
    assert out.read_bytes() == ref.read_bytes()
    # a third run has nothing left to do and leaves the file as it is
    toy.clear()
    res3 = S.run_sweep(spec, out=out)
    assert toy == [] and res3.n_computed == 0 and out.read_bytes() == ref.read_bytes()


def test_torn_last_line_is_dropped_and_recomputed(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    ref = tmp_path / "ref.csv"
    S.run_sweep(spec, out=ref)
    out = tmp_path / "torn.csv"

    def stop(done, total):
        if done >= 6:
            raise _Stop

    with pytest.raises(_Stop):
        S.run_sweep(spec, out=out, on_block=stop)
    # half of the next block's first line (a kill in the middle of a write): no digest vouches for it
    out.write_bytes(out.read_bytes() + b"6,400.0,5")
    res = S.run_sweep(spec, out=out)
    assert res.n_resumed == 6 and out.read_bytes() == ref.read_bytes()


def test_corrupted_journal_rows_are_recomputed_and_said_so(toy, tmp_path):
    """A row changed on disk but with the right field count is not kept silently (its block's digest fails)."""
    spec = S.loads_sweep_spec(GRID_SPEC)
    ref = tmp_path / "ref.csv"
    S.run_sweep(spec, out=ref)
    out = tmp_path / "j.csv"

    def stop(done, total):
        if done >= 9:
            raise _Stop

    with pytest.raises(_Stop):
        S.run_sweep(spec, out=out, on_block=stop)
    lines = out.read_text().splitlines(keepends=True)
    j = next(i for i, ln in enumerate(lines) if ln.startswith("4,"))  # a row of the second block (ids 3..5)
    fields = lines[j].rstrip("\n").split(",")
    fields[-2] = "123.0" if fields[-2] != "123.0" else "124.0"  # a result changed, field count intact
    lines[j] = ",".join(fields) + "\n"
    out.write_text("".join(lines))
    toy.clear()
    res = S.run_sweep(spec, out=out)
    assert res.n_rejected == 3 and res.n_resumed == 6  # the whole block of the bad row
    assert sorted(set(toy) & {3, 4, 5}) == [4]  # recomputed (3 and 5 are invalid gain sets: never evaluated)
    assert "failed validation" in res.message
    assert out.read_bytes() == ref.read_bytes()


def test_edited_finished_table_is_recomputed(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    out = tmp_path / "t.csv"
    S.run_sweep(spec, out=out)
    ref = out.read_bytes()
    lines = out.read_text().splitlines(keepends=True)
    lines[4] = lines[4].replace("true", "false") if "true" in lines[4] else lines[4].replace("false", "true")
    out.write_text("".join(lines))
    res = S.run_sweep(spec, out=out)
    assert res.n_rejected == spec.n_points and res.n_resumed == 0
    assert out.read_bytes() == ref


def test_journal_row_with_wrong_axis_values_is_rejected(tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    cols = S.columns_of(spec)
    row = ["0"] + [SJ.format_cell(v) for v in SP.point_values(spec, 0)] + ["ok", ""] + [""] * (len(cols) - 3 - len(spec.keys))
    assert SJ.row_is_valid(spec, cols, row)
    bad = list(row)
    bad[1] = SJ.format_cell(SP.point_values(spec, spec.n_points - 1)[0])  # the k1 of another point
    assert not SJ.row_is_valid(spec, cols, bad)
    bad = list(row)
    bad[cols.index("status")] = "okay"
    assert not SJ.row_is_valid(spec, cols, bad)
    bad = list(row)
    bad[0] = str(spec.n_points)
    assert not SJ.row_is_valid(spec, cols, bad)


def test_killed_subprocess_resumes(tmp_path):
    """SIGKILL a sweep in another process mid-run; the resumed run loses and repeats nothing."""
    out = tmp_path / "killed.csv"
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(GRID_SPEC.replace("chunk_size = 3", "chunk_size = 1"))
    script = textwrap.dedent(
        f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import test_sweep as T
        from ppmc_verify import sweep as S
        from ppmc_verify.sweep import evaluators as EV
        def slow(spec):
            ev = T._toy(spec)
            def evaluate(g, s, p):
                time.sleep(0.05)
                return ev.evaluate(g, s, p)
            return S.Evaluator(ev.name, ev.columns, evaluate, ev.map_columns)
        S.EVALUATORS.update(EV._evaluator_factories()); S.EVALUATORS["conditions"] = slow
        S.run_sweep(S.load_sweep_spec({str(spec_path)!r}), out={str(out)!r})
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.time() + 30
    while time.time() < deadline:
        if out.exists() and out.read_text().count("# block ") >= 8:  # 8 blocks of one point on disk
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    ids_before = set(SJ._read_existing(out).rows)  # complete lines only (a torn one is dropped)
    assert 8 <= len(ids_before) < 30
    import test_sweep as T  # the same module object the fixture patches

    S.EVALUATORS.update(EV._evaluator_factories())
    saved = S.EVALUATORS["conditions"]
    S.EVALUATORS["conditions"] = T._toy
    T.CALLS.clear()
    try:
        spec = S.load_sweep_spec(spec_path)
        res = S.run_sweep(spec, out=out)
        recomputed = set(T.CALLS)
        S.run_sweep(spec, out=tmp_path / "ref.csv")  # the uninterrupted reference
    finally:
        S.EVALUATORS["conditions"] = saved
    assert res.complete and res.n_resumed == len(ids_before) and not recomputed & ids_before
    assert out.read_bytes() == (tmp_path / "ref.csv").read_bytes()


def test_other_spec_is_refused_and_force_restarts(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    out = tmp_path / "t.csv"
    S.run_sweep(spec, out=out)
    other = S.loads_sweep_spec(GRID_SPEC.replace("[400, 3200, 5]", "[400, 3200, 4]"))
    with pytest.raises(InputError, match="another spec"):
        S.run_sweep(other, out=out)
    with pytest.raises(InputError, match="another spec"):  # another base gain set too
        S.run_sweep(spec, default_gainset().with_updates(**{"controller.k2": 81}), out=out)
    res = S.run_sweep(other, out=out, force=True)
    assert res.n_resumed == 0 and res.n_points == 4 * 3 * 2
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="not a ppmc-verify sweep table"):
        S.run_sweep(spec, out=tmp_path / "junk.csv")


def test_maps_written(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    res = S.run_sweep(spec, out=tmp_path / "t.csv")
    paths = S.write_maps(res.table, spec, tmp_path / "maps", formats=["png", "svg"])
    assert {p.name for p in paths} == {"toy-toy_margin.png", "toy-toy_margin.svg", "toy-toy_holds.png", "toy-toy_holds.svg"}
    assert all(p.stat().st_size > 1000 for p in paths)
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InputError, match="exists"):
        S.write_maps(res.table, spec, tmp_path / "maps", formats=["png"])
    # the map's cell is the worst case over the other axis (p_inf): here only p_inf = 0.1 is valid
    xs, ys, z = SM._map_grid(res.table, spec, "toy.margin", "margin")
    gs = default_gainset()
    for i, k1 in enumerate(xs):
        for j, l1 in enumerate(ys):
            g = gs.with_updates(**{"controller.k1": k1, "controller.l1": l1})
            assert z[j, i] == _toy_value(g)[0]


# ------------------------------------------------------------------ CLI


def test_cli_bad_spec_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("compute = ['conditions']\n[axes]\nk1 = { linspace = [1, 2] }\n")
    r = CliRunner().invoke(app, ["sweep", str(bad), "--out", str(tmp_path / "o.csv")])
    assert r.exit_code == 2
    assert r.stderr.count("\n") == 1 and "axes.k1.linspace" in r.stderr
    r = CliRunner().invoke(app, ["sweep", str(tmp_path / "missing.toml")])
    assert r.exit_code == 2 and "does not exist" in r.stderr
    r = CliRunner().invoke(app, ["sweep"])
    assert r.exit_code == 2 and "SPEC: missing" in r.stderr
    r = CliRunner().invoke(app, ["sweep", str(bad), "--workers", "0"])
    assert r.exit_code == 2


def test_cli_run_resume_and_json(toy, tmp_path):
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(GRID_SPEC)
    out = tmp_path / "o.csv"
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--json", "--maps", str(tmp_path / "m")])
    assert r.exit_code == 0, r.stderr
    import json

    data = json.loads(r.stdout)
    assert data["n_points"] == 30 and data["n_computed"] == 30 and data["status"] == "complete"
    assert len(data["maps"]) == 2
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["n_resumed"] == 30
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--maps", str(tmp_path / "m")])
    assert r.exit_code == 2 and "exists; pass --force" in r.stderr  # maps are outputs too
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--no-resume"])
    assert r.exit_code == 2 and "--resume" in r.stderr




# ------------------------------------------------------------------ the stages, point by point

STAGE_GRID = """
name = "stage"
compute = ["conditions"]
[axes]
k1 = { list = [400, 1600, 2500] }
l1 = { logspace = [500, 8000, 3] }
delta0 = { list = [100, 8000] }
"performance.p2.a" = { list = [1.0, 6.0] }
"initial.theta" = { list = [0.0, 9.0] }
"""


def test_conditions_sweep_equals_check_conditions(tmp_path):
    import ppmc_verify.theory.conditions as conditions
    from ppmc_verify.status import Status

    spec = S.loads_sweep_spec(STAGE_GRID)
    res = S.run_sweep(spec, out=tmp_path / "c.csv")
    assert res.complete and res.n_ok == spec.n_points == 72
    gs = default_gainset()
    word = {Status.HOLDS: "holds", Status.FAILS: "fails", Status.NOT_ESTABLISHED: "not established"}
    n_hold = {"holds": 0, "fails": 0}
    for row in res.table.as_dicts():
        p = S.Point(row["point_id"], tuple(row[k] for k in spec.keys))
        rep = conditions.check_conditions(S.point_gainset(gs, spec, p), fixes=False)  # the scalar, root-isolation path
        assert row["cond.m"] == pytest.approx(rep.m, rel=1e-12)
        for c, (eq, i) in EV._COND_EQ.items():
            r = rep.row(eq, i)
            assert row[f"cond.status_{c}"] == word[r.status], (row["point_id"], c)
            assert row[f"cond.margin_{c}"] == pytest.approx(r.margin, rel=1e-9, abs=1e-9 * abs(r.required or 1.0))
            n_hold["holds" if r.holds else "fails"] += 1
        in_verdict = [r for r in rep.rows if r.in_verdict]
        assert row["cond.holds"] is all(r.holds for r in in_verdict)
        assert row["cond.x0_in_C_bar"] is rep.x0_in_C_bar
    assert n_hold["holds"] > 0 and n_hold["fails"] > 0  # the grid crosses the boundary
    assert {r["cond.x0_in_C_bar"] for r in res.table.as_dicts()} == {True, False}


def test_conditions_block_size_does_not_change_results(tmp_path):
    a = S.loads_sweep_spec(STAGE_GRID)
    b = S.loads_sweep_spec(STAGE_GRID + "\n")
    object.__setattr__(b, "chunk_size", 1)  # one point per numpy pass
    ra = S.run_sweep(a, out=None)
    rb = S.run_sweep(b, out=None)
    assert ra.table == rb.table


LMI_GRID = """
name = "lmi"
compute = ["conditions", "lmi"]
chunk_size = 2
[axes]
k1 = { list = [900, 1600] }
l2 = { list = [30, 50] }
[lmi]
variants = ["restricted-jr", "restricted-pd", "common"]
"""


def test_lmi_sweep_equals_synthesize_per_point_and_dask_equals_local(tmp_path):
    from ppmc_verify import lmi
    distributed = pytest.importorskip("distributed")
    import warnings

    from ppmc_verify.sweep.executors import DaskExecutor
    from ppmc_verify.theory.model import build_model

    spec = S.loads_sweep_spec(LMI_GRID)
    with LocalExecutor(2) as ex:
        res = S.run_sweep(spec, out=tmp_path / "local.csv", executor=ex)
    assert res.complete and res.n_error == 0
    gs = default_gainset()
    for row in res.table.as_dicts():
        p = S.Point(row["point_id"], tuple(row[k] for k in spec.keys))
        model = build_model(S.point_gainset(gs, spec, p))
        first = ""
        for v in ("restricted-jr", "restricted-pd", "common"):
            lmi.synthesis._CACHE.clear()  # a fresh compiled problem: the reference shares nothing with the sweep
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ref = lmi.synthesize_ppmc(model, v, diagnose=False)
            assert row[f"lmi.status_{v}"] == ref.status.value, (row["point_id"], v)
            if ref.success:  # the certificate's stated margin, exactly checked by the stage
                assert row[f"lmi.margin_{v}"] == pytest.approx(ref.margin, rel=1e-9)
            else:
                assert row[f"lmi.margin_{v}"] is None
            mm = ref.solver.get("max_margin_scaled")
            assert row[f"lmi.max_margin_scaled_{v}"] == (None if mm is None else pytest.approx(mm, rel=1e-6))
            if ref.success and not first:
                first = v
        assert row["lmi.certified"] is bool(first) and row["lmi.variant"] == (first or None)
    assert any(r["lmi.certified"] for r in res.table.as_dicts())
    # the same sweep on a 2-worker Dask cluster on loopback (threads share one process: the lock holds)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, host="127.0.0.1", protocol="tcp", dashboard_address=None
    ) as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            S.run_sweep(spec, out=tmp_path / "dask.csv", executor=ex)
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()


SIM_GRID = """
name = "sim"
compute = ["simulation"]
[axes]
"plant.inertia_error" = { list = [-0.3, 0.3] }
"scenario.load_amplitude" = { list = [0.05, 0.6] }
[simulation]
case = "I"
duration = 1.0
"""


def test_simulation_sweep_equals_simulate_per_point(tmp_path):
    import ppmc_verify.sim.simulate as simulate_mod
    from ppmc_verify.sim.scenarios import BUILTIN_CASES, LoadProfile
    import dataclasses

    spec = S.loads_sweep_spec(SIM_GRID)
    res = S.run_sweep(spec, out=tmp_path / "s.csv")
    assert res.complete and res.n_ok == 4
    gs = default_gainset()
    for row in res.table.as_dicts():
        g = gs.with_updates(**{"plant.inertia_error": row["plant.inertia_error"]})
        A = row["scenario.load_amplitude"]
        scn = dataclasses.replace(BUILTIN_CASES["I"], load=LoadProfile(starts=(0.0,), texts=(f"0.1 + {A}*sin(2*pi*t)",)))
        ref = simulate_mod.simulate(g, scn, "ppmc", duration=1.0).metrics
        for m in ("violation_fraction", "max_violation", "max_current", "max_abs_d", "rms_error_ss"):
            assert row[f"sim.{m}"] == pytest.approx(getattr(ref, m), rel=1e-12, abs=1e-15), m
        assert row["sim.diverged"] is ref.diverged


def test_real_conditions_sweep_interrupted_and_resumed(monkeypatch, tmp_path):
    calls: list[int] = []

    def counting(spec):
        ev = EV.conditions_evaluator(spec)

        def evaluate(g, s, p):
            calls.extend(q.id for q in p)
            return ev.evaluate(g, s, p)

        return S.Evaluator(ev.name, ev.columns, evaluate, ev.map_columns)

    monkeypatch.setitem(S.EVALUATORS, "conditions", counting)
    spec = S.loads_sweep_spec(STAGE_GRID.replace('compute = ["conditions"]', 'compute = ["conditions"]\nchunk_size = 5'))
    ref = S.run_sweep(spec, out=tmp_path / "ref.csv")
    calls.clear()

    def stop(done, total):
        if done >= 15:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        S.run_sweep(spec, out=tmp_path / "run.csv", on_block=stop)
    assert sorted(calls) == list(range(15))
    calls.clear()
    res = S.run_sweep(spec, out=tmp_path / "run.csv")
    assert sorted(calls) == list(range(15, 72)) and res.n_resumed == 15
    assert (tmp_path / "run.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    assert res.table == ref.table


BATCH_SIM = """
name = "simb"
compute = ["simulation"]
seed = 4
samples = 3
[axes]
velocity = { list = ["encoder", "backward_difference"] }
"plant.inertia_error" = { uniform = [-0.4, 0.4] }
"scenario.load_scale" = { uniform = [0.5, 8.0] }
"scenario.theta0" = { uniform = [3.0, 5.0] }
[simulation]
case = "I"
duration = 1.2
"""


def test_batched_simulation_sweep_matches_single_variant_batches_and_simulate(tmp_path):
    import dataclasses

    import ppmc_verify.sim.simulate as sim
    from ppmc_verify.sim.batch import simulate_batch

    from ppmc_verify.sim.scenarios import BUILTIN_CASES, LoadProfile

    spec = S.loads_sweep_spec(BATCH_SIM)
    assert EV.simulation_batch_plan(spec)[0] and spec.block_size == 64
    res = S.run_sweep(spec, out=tmp_path / "b.csv")
    assert res.complete and res.n_ok == 6
    gs = default_gainset()
    case = BUILTIN_CASES["I"]
    for row in res.table.as_dicts():
        vel, ie, ls, th0 = (row[k] for k in spec.keys)
        g = gs.with_updates(**{"implementation.velocity": vel})
        # the same point alone in its batch: the block's other points must not matter
        one = simulate_batch(g, case, "ppmc", {"plant.inertia_error": [ie], "load_scale": [ls], "initial.theta": [th0],
                                                   "initial.omega": [0.0]}, duration=1.2)
        assert row["sim.max_violation"] == (None if not np.isfinite(one.max_violation[0]) else float(one.max_violation[0]))
        assert row["sim.rms_error_ss"] == float(one.rms_error_ss[0])
        # and the single-run simulator agrees to rounding
        scn = dataclasses.replace(case, theta0=th0, load=LoadProfile(starts=(0.0,), texts=(f"{ls!r}*(0.1 + 0.05*sin(2*pi*t))",)))
        ref = sim.simulate(g.with_updates(**{"plant.inertia_error": ie}), scn, "ppmc", duration=1.2)
        assert row["sim.rms_error_ss"] == pytest.approx(ref.metrics.rms_error_ss, rel=1e-6)
        assert row["sim.max_current"] == pytest.approx(ref.metrics.max_current, rel=1e-6)
        assert row["sim.min_envelope_margin"] == pytest.approx(EV.min_envelope_margin(ref.e, ref.p1, ref.p2), rel=1e-6, abs=1e-9)
    with pytest.raises(InputError, match="simulation.batch = true: axis scenario.load_amplitude"):
        EV.simulation_batch_plan(S.loads_sweep_spec(SIM_GRID.replace('duration = 1.0', 'duration = 1.0\nbatch = true')))


def test_cli_scheduler_on_a_2_process_dask_cluster_equals_local(tmp_path):
    """Real worker processes (the spec, the tasks and the rows cross process boundaries)."""
    distributed = pytest.importorskip("distributed")
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(STAGE_GRID.replace('compute = ["conditions"]', 'compute = ["conditions"]\nchunk_size = 7'))
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(tmp_path / "local.csv"), "--workers", "2"])
    assert r.exit_code == 0, r.stderr
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", protocol="tcp", dashboard_address=None
    ) as cluster:
        r = CliRunner().invoke(app, ["sweep", str(spec_path), "--out", str(tmp_path / "dask.csv"), "--scheduler", cluster.scheduler_address, "--json"])
        assert r.exit_code == 0, r.stderr
        import json

        assert json.loads(r.stdout)["executor"].startswith(f"dask {cluster.scheduler_address} (2 workers)")
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
    r = CliRunner().invoke(app, ["sweep", str(spec_path), "--scheduler", "localhost:8786"])
    assert r.exit_code == 2 and "tcp://HOST:PORT" in r.stderr
    from ppmc_verify.sweep.executors import DaskExecutor

    with pytest.raises(InputError, match="cannot connect"):
        DaskExecutor("tcp://127.0.0.1:1", timeout=1.0)


def test_fast_table_updates_keep_the_sign_of_zero():
    """-0.0 after 0.0 (equal, same hash) must not reuse 0.0's validated value: the sha256 differs."""
    gs = default_gainset()
    for value in (0.0, -0.0, 0.0):
        ref = gs.with_updates({"disturbance.delta1": value})
        fast = SP._updated_sections(gs, {"disturbance.delta1": value})
        assert fast.sha256() == ref.sha256(), value


def test_fast_table_updates_equal_with_updates():
    from hypothesis import given, settings, strategies as st

    gs = default_gainset()
    keys = ["controller.k1", "controller.L", "performance.p1.p_inf", "performance.p2.a", "disturbance.delta1",
            "plant.inertia_error", "plant.J", "implementation.velocity", "reference.omega"]

    @settings(max_examples=150, deadline=None)
    @given(st.dictionaries(st.sampled_from(keys), st.one_of(st.floats(-3, 1e4, allow_nan=False), st.sampled_from(["exact", "encoder"])), min_size=1))
    def check(changes):
        try:
            ref = gs.with_updates(**changes)
        except GainSetError:
            assert SP._updated_sections(gs, changes) is None  # invalid: the caller falls back and words the error
            return
        fast = SP._updated_sections(gs, changes)
        assert fast == ref and fast.normalised() == ref.normalised() and fast.sha256() == ref.sha256()

    check()


def test_maps_do_not_change_the_hash_and_parquet_needs_pyarrow(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    out = tmp_path / "t.csv"
    S.run_sweep(spec, out=out)
    other_maps = S.loads_sweep_spec(GRID_SPEC.replace('x = "k1"', 'x = "performance.p1.p_inf"'))
    res = S.run_sweep(other_maps, out=out)  # redrawing maps over other axes recomputes nothing
    assert res.n_resumed == spec.n_points and res.n_computed == 0
    try:
        import pyarrow.parquet as pq
    except ImportError:
        with pytest.raises(InputError, match="Parquet output needs pyarrow"):
            S.run_sweep(spec, out=tmp_path / "t.parquet")
        return
    S.run_sweep(spec, out=tmp_path / "t.parquet")
    assert not (tmp_path / "t.parquet.partial.csv").exists()  # the journal is gone once the table is written
    table = pq.read_table(tmp_path / "t.parquet").to_pydict()
    ref = S.read_sweep_table(out)
    assert list(table) == list(ref.columns)
    for c in ref.columns:
        assert table[c] == ref.column(c), c


def _suicide(spec):
    def evaluate(gainsets, spec, points):
        if any(p.id >= 6 for p in points):
            os._exit(3)  # a worker dies (OOM killer, segfault): not an evaluator error
        return [{"x": 1.0} for _ in gainsets]

    return S.Evaluator("conditions", ("x",), evaluate)


def test_dead_worker_is_an_executor_error_and_the_sweep_resumes(monkeypatch, tmp_path):
    from ppmc_verify.sweep.executors import ExecutorError

    monkeypatch.setitem(S.EVALUATORS, "conditions", _suicide)
    spec = S.loads_sweep_spec('compute = "conditions"\nchunk_size = 2\n[axes]\nk1 = { linspace = [100, 200, 10] }')
    out = tmp_path / "d.csv"
    with pytest.raises(ExecutorError, match="run again to resume"):
        with LocalExecutor(2, max_in_flight=1) as ex:
            S.run_sweep(spec, out=out, executor=ex)
    kept = S.count_done(spec, None, out)
    assert 2 <= kept <= 6  # the first block at least (run in the parent), never a point that died
    monkeypatch.setitem(S.EVALUATORS, "conditions", _toy_x)
    res = S.run_sweep(spec, out=out)
    assert res.complete and res.n_resumed == kept


def _toy_x(spec):
    return S.Evaluator("conditions", ("x",), lambda g, s, p: [{"x": 1.0} for _ in g])


def test_a_second_sweep_on_the_same_output_is_refused(toy, tmp_path):
    pytest.importorskip("fcntl")
    spec = S.loads_sweep_spec(GRID_SPEC)
    out = tmp_path / "t.csv"
    out.touch()
    # another process holds the journal's lock (as a running sweep does)
    holder = subprocess.Popen(
        [sys.executable, "-c", f"import fcntl, sys, time; f = open({str(out)!r}, 'a+b'); "
         "fcntl.lockf(f.fileno(), fcntl.LOCK_EX); print('locked', flush=True); time.sleep(30)"],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(InputError, match="being written by another running sweep"):
            S.run_sweep(spec, out=out)
    finally:
        holder.kill()
        holder.wait()
    assert S.run_sweep(spec, out=out).complete  # once it is gone, the sweep runs


def test_a_reused_pool_does_not_keep_the_journal_locked(toy, tmp_path):
    spec = S.loads_sweep_spec(GRID_SPEC)
    out = tmp_path / "t.csv"

    def stop(done, total):
        if done >= 12:
            raise _Stop

    with LocalExecutor(2) as ex:
        with pytest.raises(_Stop):
            S.run_sweep(spec, out=out, executor=ex, on_block=stop)
        res = S.run_sweep(spec, out=out, executor=ex)  # same (still running) workers
    assert res.complete and res.n_resumed >= 12
