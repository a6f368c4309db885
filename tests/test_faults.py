"""Faults injected into the writers: SIGKILL mid-write, files appearing meanwhile, two processes on one output.

Every writer of the tool goes through :mod:`ppmc_verify.fileio`; these tests kill a
subprocess at the worst moments of each path (temporary file written, set half placed)
and check what the issue promises: the target is absent or intact, no temporary file
survives the next run, a set is all or none, and nothing replaces a file that appeared.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ppmc_verify import fileio
from ppmc_verify.errors import InputError, OutputExistsError

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _spawn_and_kill(script: str, marker: Path, timeout: float = 30.0) -> None:
    """Run ``script`` in a subprocess; SIGKILL it as soon as it creates ``marker``."""
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(script)], env=_env())
    deadline = time.time() + timeout
    while not marker.exists():
        if proc.poll() is not None:
            raise AssertionError(f"the writer exited ({proc.returncode}) before the injection point")
        if time.time() > deadline:
            proc.kill()
            raise AssertionError("the writer never reached the injection point")
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def _leftovers(d: Path) -> list[str]:
    return sorted(n for n in os.listdir(d) if n.startswith("."))


# ------------------------------------------------------------------ single files


def test_write_never_replaces_a_file_that_appeared_meanwhile(tmp_path, monkeypatch):
    target = tmp_path / "cert.json"
    real = fileio._write_temp

    def racing(path, payload):  # another process creates the target after our existence check
        tmp = real(path, payload)
        target.write_text("theirs")
        return tmp

    monkeypatch.setattr(fileio, "_write_temp", racing)
    with pytest.raises(OutputExistsError, match="appeared while it was being written"):
        fileio.atomic_write(target, "ours")
    assert target.read_text() == "theirs"
    assert _leftovers(tmp_path) == []  # our temporary file and lock are gone


def test_force_replaces_and_no_force_refuses(tmp_path):
    target = tmp_path / "x.txt"
    fileio.atomic_write(target, "one")
    with pytest.raises(OutputExistsError):
        fileio.atomic_write(target, "two")
    fileio.atomic_write(target, "two", force=True)
    assert target.read_text() == "two" and _leftovers(tmp_path) == []


@pytest.mark.parametrize("existing", [False, True])
def test_sigkill_during_a_write_leaves_target_absent_or_intact_and_the_next_run_cleans(tmp_path, existing):
    target = tmp_path / "out.json"
    if existing:
        target.write_text("previous")
    marker = tmp_path / "marker"
    _spawn_and_kill(
        f"""
        import os, time
        from ppmc_verify import fileio
        real = os.fsync
        def stall(fd):
            real(fd)
            open({str(marker)!r}, "w").close()
            time.sleep(60)
        os.fsync = stall
        fileio.atomic_write({str(target)!r}, "new" * 1000, force={existing})
        """,
        marker,
    )
    assert [n for n in _leftovers(tmp_path) if n.endswith(".tmp")], "the kill should have left its temporary file"
    if existing:
        assert target.read_text() == "previous"
    else:
        assert not target.exists()
    fileio.atomic_write(tmp_path / "other.json", "x")  # the next run of the tool in that directory
    assert _leftovers(tmp_path) == []
    if existing:
        assert target.read_text() == "previous"


# ------------------------------------------------------------------ sets (the report)


def test_set_is_all_or_none_when_placing_fails_midway(tmp_path, monkeypatch):
    a, b, c = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "r.certificate.json"
    real = fileio._place
    calls = []

    def failing(tmp, path, *, force):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real(tmp, path, force=force)

    monkeypatch.setattr(fileio, "_place", failing)
    with pytest.raises(OSError):
        fileio.atomic_write_set([(a, "html"), (b, b"%PDF"), (c, "{}")])
    assert not a.exists() and not b.exists() and not c.exists()
    assert _leftovers(tmp_path) == []


def test_set_failure_under_force_restores_the_previous_versions(tmp_path, monkeypatch):
    a, b = tmp_path / "r.html", tmp_path / "r.pdf"
    a.write_text("old html")
    b.write_text("old pdf")
    real = fileio._place
    calls = []

    def failing(tmp, path, *, force):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(5, "I/O error")
        real(tmp, path, force=force)

    monkeypatch.setattr(fileio, "_place", failing)
    with pytest.raises(OSError):
        fileio.atomic_write_set([(a, "new html"), (b, "new pdf")], force=True)
    assert a.read_text() == "old html" and b.read_text() == "old pdf"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("force", [False, True])
def test_sigkill_between_the_files_of_a_set_is_rolled_back_by_the_next_run(tmp_path, force):
    a, b, c = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "r.certificate.json"
    if force:
        for p in (a, b, c):
            p.write_text("old " + p.suffix)
    marker = tmp_path / "marker"
    _spawn_and_kill(
        f"""
        import time
        from pathlib import Path
        from ppmc_verify import fileio
        real = fileio._place
        n = []
        def slow(tmp, path, *, force):
            real(tmp, path, force=force)
            n.append(path)
            if len(n) == 1:  # the HTML is in place, the PDF and the certificate not yet
                open({str(marker)!r}, "w").close()
                time.sleep(60)
        fileio._place = slow
        fileio.atomic_write_set([(Path({str(a)!r}), "new html"), (Path({str(b)!r}), b"%PDF new"),
                                 (Path({str(c)!r}), "new cert")], force={force})
        """,
        marker,
    )
    # the worst moment: the set is half placed until the next run of the tool
    assert a.read_text() == "new html"
    fileio.atomic_write(tmp_path / "unrelated.txt", "x")  # the next run: rolls the set back
    if force:
        assert [p.read_text() for p in (a, b, c)] == ["old .html", "old .pdf", "old .json"]
    else:
        assert not a.exists() and not b.exists() and not c.exists()
    assert _leftovers(tmp_path) == []


def test_write_report_writes_the_set_through_atomic_write_set(tmp_path, monkeypatch):
    """The report's three files go through one atomic_write_set call (all-or-none)."""
    import ppmc_verify.report as R

    class Model:
        certificate_json = "{}"

    seen = []
    monkeypatch.setattr(R, "render_html", lambda m: "<html></html>")
    monkeypatch.setattr(R, "render_pdf", lambda m: b"%PDF-1.4")
    monkeypatch.setattr(fileio, "atomic_write_set", lambda items, force=False: seen.append([str(p) for p, _ in items]))
    R.write_report(Model(), html=tmp_path / "a.html", pdf=tmp_path / "a.pdf", certificate=tmp_path / "a.json")
    assert seen == [[str(tmp_path / "a.html"), str(tmp_path / "a.pdf"), str(tmp_path / "a.json")]]


# ------------------------------------------------------------------ checks before the work


def test_outputs_are_checked_before_the_work(tmp_path):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match="is a file, not a directory"):
        fileio.check_writable([tmp_path / "afile" / "out.json"], force=False)
    with pytest.raises(InputError, match="is a directory"):
        fileio.check_writable([tmp_path], force=False)
    with pytest.raises(InputError, match="NUL"):
        fileio.check_writable([str(tmp_path / "a\x00b")], force=False)
    if os.geteuid() != 0:  # root may write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(InputError, match="not writable"):
                fileio.check_writable([ro / "out.json"], force=False)
        finally:
            ro.chmod(0o700)


def test_a_second_process_is_refused_before_its_work(tmp_path):
    """Two writers of one output: the second is refused at the check, not at write time."""
    target = tmp_path / "same.json"
    marker = tmp_path / "marker"
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import time
        from ppmc_verify import fileio
        fileio.check_writable([{str(target)!r}], force=False)   # claimed: the first certify's check
        open({str(marker)!r}, "w").close()
        time.sleep(60)
        """)], env=_env())
    try:
        deadline = time.time() + 30
        while not marker.exists() and time.time() < deadline:
            time.sleep(0.01)
        with pytest.raises(InputError, match="being written by another running ppmc-verify"):
            fileio.check_writable([target], force=False)
    finally:
        proc.kill()
        proc.wait()
    fileio.check_writable([target], force=False)  # the holder is gone: the lock is free again
    fileio.release(target)
    assert _leftovers(tmp_path) == []


def test_two_certify_on_one_output_the_second_is_refused_before_the_work(tmp_path):
    out = tmp_path / "same.json"
    cmd = [sys.executable, "-m", "ppmc_verify.cli", "certify", "--no-validate", "-o", str(out)]
    first = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        lock = tmp_path / ".same.json.lock"
        deadline = time.time() + 60
        while not lock.exists() and time.time() < deadline and first.poll() is None:
            time.sleep(0.02)
        if first.poll() is not None:
            pytest.skip("the first certify finished before the second could start (machine too fast to race)")
        second = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=60)
        # refused by the output check, which runs before the synthesis (not at write time)
        assert second.returncode == 2, second.stderr
        assert "being written by another running ppmc-verify" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
    finally:
        first.wait(timeout=120)
    assert first.returncode == 0 and out.exists()
    assert _leftovers(tmp_path) == []


# ------------------------------------------------------------------ sweeps: pool workers, Dask


SLOW_SWEEP = """
import sys, time
from ppmc_verify import sweep as S
from ppmc_verify.sweep import evaluators as EV
real = EV.conditions_evaluator
def slow(spec):
    ev = real(spec)
    def evaluate(g, s, p, **kw):
        time.sleep({delay})
        return ev.evaluate(g, s, p, **kw)
    return EV.Evaluator(ev.name, ev.columns, evaluate, ev.map_columns, ev.wants_base)
EV.EVALUATORS.update(EV._evaluator_factories())
EV.EVALUATORS["conditions"] = slow
"""

SPEC_40 = """
name = "faults"
compute = ["conditions"]
chunk_size = 1
[axes]
k1 = {{ linspace = [800, 3200, {n}] }}
l1 = {{ list = [1500, 2500] }}
"""


def _children(pid: int) -> set[int]:
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            if ppid == pid:
                out.add(int(d))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the worker processes")
def test_pool_workers_die_with_a_killed_parent(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC_40.format(n=20))
    out = tmp_path / "j.csv"
    script = SLOW_SWEEP.format(delay=0.3) + f"""
from ppmc_verify.sweep.executors import LocalExecutor
S.run_sweep(S.load_sweep_spec({str(spec)!r}), out={str(out)!r}, executor=LocalExecutor(2))
"""
    proc = subprocess.Popen([sys.executable, "-c", script], env=_env())
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (out.exists() and out.read_text().count("# block ") >= 3):
            time.sleep(0.05)
        workers = _children(proc.pid)
        assert len(workers) >= 2, "the pool should be running"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 10  # the watch thread polls every second; PDEATHSIG is immediate
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if _alive(w)], "pool workers outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()


def test_scheduler_address_is_validated_before_a_client_is_made():
    from ppmc_verify.sweep.executors import DaskExecutor, parse_scheduler_address

    t0 = time.monotonic()
    for bad in ("tcp://127.0.0.1:notaport", "tcp://127.0.0.1:70000", "127.0.0.1:8786", "tcp://:8786", "tcp://a b:1", "x" * 400):
        with pytest.raises(InputError, match="--scheduler"):
            DaskExecutor(bad)
    assert time.monotonic() - t0 < 5  # no connection attempt (each would wait for its 10 s timeout)
    assert parse_scheduler_address("tcp://127.0.0.1:8786") == ("tcp", "127.0.0.1", 8786)


def test_dask_without_workers_stops_with_the_message(tmp_path):
    distributed = pytest.importorskip("distributed")
    from ppmc_verify import sweep as S
    from ppmc_verify.sweep.executors import DaskExecutor, ExecutorError

    spec = S.loads_sweep_spec(SPEC_40.format(n=3))
    with distributed.LocalCluster(n_workers=0, processes=False, host="127.0.0.1", protocol="tcp",
                                  dashboard_address="127.0.0.1:0") as cluster:
        with DaskExecutor(cluster.scheduler_address, no_worker_timeout=1.0) as ex:
            t0 = time.monotonic()
            with pytest.raises(ExecutorError, match="no Dask worker for 1 s"):
                S.run_sweep(spec, out=tmp_path / "j.csv", executor=ex)
            assert time.monotonic() - t0 < 20
    assert (tmp_path / "j.csv").exists()  # the journal (header) is there to resume


def test_dask_worker_killed_mid_sweep_exits_with_the_message_and_resume_is_byte_identical(tmp_path):
    """A Dask cluster on loopback (scheduler + one worker process); the worker is SIGKILLed mid-sweep."""
    distributed = pytest.importorskip("distributed")
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC_40.format(n=20))
    preload = tmp_path / "slow_preload.py"  # the worker's evaluator sleeps: the kill lands mid-sweep
    preload.write_text(SLOW_SWEEP.format(delay=0.15))
    out, ref = tmp_path / "dask.csv", tmp_path / "ref.csv"
    r = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "sweep", str(spec), "-o", str(ref), "--workers", "1"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with distributed.LocalCluster(n_workers=0, processes=False, host="127.0.0.1", protocol="tcp",
                                  dashboard_address="127.0.0.1:0") as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--preload", str(preload)],
                                  env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        sweep = None
        try:
            deadline = time.time() + 60
            while not cluster.scheduler.workers and time.time() < deadline:
                time.sleep(0.1)
            assert cluster.scheduler.workers, "the worker did not join"
            sweep = subprocess.Popen([sys.executable, "-m", "ppmc_verify.cli", "sweep", str(spec), "-o", str(out),
                                      "--scheduler", address, "--worker-timeout", "3"],
                                     env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            deadline = time.time() + 60
            while time.time() < deadline and not (out.exists() and out.read_text().count("# block ") >= 4):
                time.sleep(0.05)
            assert sweep.poll() is None, "the sweep finished before the worker could be killed"
            worker.send_signal(signal.SIGKILL)
            worker.wait()
            t_kill = time.monotonic()
            stdout, stderr = sweep.communicate(timeout=60)
            waited = time.monotonic() - t_kill
        finally:
            for p in (worker, sweep):
                if p is not None and p.poll() is None:
                    p.kill()
                    p.wait()
    assert sweep.returncode == 2, (stdout, stderr)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no Dask worker for 3 s" in lines[0] and "resume" in lines[0], stderr
    assert "Traceback" not in stderr and waited < 3 + 30  # the timeout, plus process exit on a loaded machine
    # resume on another executor: only the missing points are computed, the table is byte-identical
    r = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "sweep", str(spec), "-o", str(out), "--workers", "1"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "0 from the existing file" not in r.stdout
    assert out.read_bytes() == ref.read_bytes()
