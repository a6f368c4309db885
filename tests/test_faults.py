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
