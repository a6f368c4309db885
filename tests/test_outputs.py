"""Output defaults and the cold-start fast path of check-cert.

One rule for every command: an output not given goes beside the first one given; default
names carry the gain set's name and short hash; outputs are checked before the work.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.cli import app
from ppmc_verify.cli._app import beside_first, output_stem
from ppmc_verify.theory.gainset import default_gainset

ROOT = Path(__file__).resolve().parents[1]


def test_output_stem_carries_name_and_hash() -> None:
    gs = default_gainset()
    stem = output_stem(gs.name, gs.sha256())
    assert stem == f"paper-pmsm-{gs.sha256()[:8]}"
    other = gs.with_updates(**{"controller.k1": 1700.0})
    assert output_stem(other.name, other.sha256()) != stem  # same name, other gains: no collision
    assert "/" not in output_stem("../../etc/x y", "ab" * 32)


def test_beside_first_rule() -> None:
    d = ["a.html", "a.pdf", "a.cert.json"]
    assert beside_first([None, None, None], d, Path("reports")) == [Path("reports/a.html"), Path("reports/a.pdf"),
                                                                    Path("reports/a.cert.json")]
    # the first output given anchors the others, whichever it is, and gives them its stem (issue 25)
    assert beside_first([Path("out/x.html"), None, None], d, Path("reports")) == [
        Path("out/x.html"), Path("out/x.pdf"), Path("out/x.cert.json")]
    assert beside_first([None, Path("p/y.pdf"), None], d, Path("reports"))[0] == Path("p/y.html")
    assert beside_first([None, None, Path("c/z.cert.json")], d, Path("reports"))[:2] == [Path("c/z.html"), Path("c/z.pdf")]
    # a name without the slot's suffix gives its plain stem; dots inside a stem survive
    assert beside_first([None, None, Path("c/z.json")], d, Path("reports"))[:2] == [Path("c/z.html"), Path("c/z.pdf")]
    assert beside_first([Path("o/run.v2.html"), None], ["g.1-ab.html", "g.1-ab.pdf"], Path("r")) == [
        Path("o/run.v2.html"), Path("o/run.v2.pdf")]


def test_no_shipped_file_at_a_default_output() -> None:
    """What the repository *ships* (tracks): the README's main command writes these very files in a checkout, after
    which the README's test command must still pass; outside a git checkout every file present counts."""
    gs = default_gainset()
    stem = output_stem(gs.name, gs.sha256())
    names = [f"certificates/{stem}.json", f"reports/{stem}.html", f"reports/{stem}.pdf"]
    git = subprocess.run(["git", "-C", str(ROOT), "ls-files", "--", *names], capture_output=True, text=True)
    shipped = git.stdout.split() if git.returncode == 0 else [n for n in names if (ROOT / n).exists()]
    assert not shipped, f"the repository ships {shipped}, a command's default output"


def test_simulate_refuses_an_existing_trace_before_simulating(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ppmc_verify.sim.simulate as S

    (tmp_path / "case-I_ppmc.csv").write_text("old\n")
    called = []
    monkeypatch.setattr(S, "run_cases", lambda *a, **k: called.append(1))
    res = CliRunner().invoke(app, ["simulate", "--case", "I", "--controller", "ppmc", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--force" in res.output
    assert called == []  # refused before any run
    assert (tmp_path / "case-I_ppmc.csv").read_text() == "old\n"


def test_report_outputs_beside_the_first_given(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # the paths are decided and checked before the pipeline: stop the pipeline and look at what was checked
    import ppmc_verify.fileio as fio

    seen = {}

    def fake_check(paths, force=False):
        seen["paths"] = [Path(p) for p in paths]
        raise fio.InputError("stop here") if hasattr(fio, "InputError") else SystemExit(2)

    monkeypatch.setattr(fio, "check_writable", fake_check)
    CliRunner().invoke(app, ["report", "--pdf", str(tmp_path / "sub" / "r.pdf")])
    # the HTML and the certificate and verdicts bundle go beside the PDF, the first output named, with its stem
    assert seen["paths"] == [tmp_path / "sub" / "r.html", tmp_path / "sub" / "r.pdf",
                             tmp_path / "sub" / "r.certificate.json", tmp_path / "sub" / "r.verdicts.json"]
    # issue 25: `report --html ../r2/r.html` writes ../r2/r.pdf, not <name>-<hash>.pdf
    CliRunner().invoke(app, ["report", "--html", str(tmp_path / "r2" / "r.html")])
    assert seen["paths"] == [tmp_path / "r2" / "r.html", tmp_path / "r2" / "r.pdf",
                             tmp_path / "r2" / "r.certificate.json", tmp_path / "r2" / "r.verdicts.json"]
    # with nothing given, the defaults carry the gain set's name and hash in reports/
    CliRunner().invoke(app, ["report"])
    stem = output_stem(default_gainset().name, default_gainset().sha256())
    assert seen["paths"][:2] == [Path("reports") / f"{stem}.html", Path("reports") / f"{stem}.pdf"]


def _cli(*args: str) -> subprocess.CompletedProcess:
    import os

    env = {**os.environ, "COLUMNS": ""}  # unbounded width, as CliRunner below
    return subprocess.run([sys.executable, "-c", "from ppmc_verify.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)


def test_check_cert_fast_path_equals_the_full_app(tmp_path: Path) -> None:
    cert = ROOT / "certificates" / "paper-pmsm.json"
    bad = tmp_path / "bad.json"
    bad.write_text(cert.read_text().replace('"format"', '"formatx"', 1))
    for args in ([str(cert)], [str(cert), "--json"], [str(bad)], [str(bad), "--json"], [str(tmp_path / "none.json")]):
        fast = _cli("check-cert", *args)
        full = CliRunner().invoke(app, ["check-cert", *args], env={"COLUMNS": ""})
        assert fast.returncode == full.exit_code, (args, fast.stderr)
        assert fast.stdout == full.stdout, args
    # the fast path imports neither pydantic (Typer's coercion) nor numpy nor rich
    probe = ("import sys\nsys.argv = ['ppmc-verify', 'check-cert', %r]\nfrom ppmc_verify.cli import main\n"
             "try:\n    main()\nexcept SystemExit:\n    pass\n"
             "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'pydantic', 'rich', 'scipy', 'sympy'}),"
             " file=sys.stderr)") % str(cert)
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.stderr.strip().splitlines()[-1] == "[]"
    # forms it does not know go to the full app (its help, its usage errors)
    assert "Usage" in _cli("check-cert", "--help").stdout
    assert _cli("check-cert", "--nonsense", str(cert)).returncode == 2


def test_progress_is_silent_when_not_a_tty() -> None:
    res = CliRunner().invoke(app, ["check-cert", str(ROOT / "certificates" / "paper-pmsm.json")])
    assert "━" not in res.output and "\r" not in res.output


def test_sweep_default_output_carries_the_gain_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('name = "tiny"\ncompute = ["conditions"]\n[axes]\nk1 = { list = [1600, 1700] }\n')
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["sweep", str(spec), "--workers", "1"])
    assert res.exit_code == 0, res.output
    gs = default_gainset()
    assert (tmp_path / f"tiny_{output_stem(gs.name, gs.sha256())}.csv").is_file()
    assert not (tmp_path / "tiny.csv").exists()
