"""The checker's edges (issue 21): what a certificate is bound to, gain sets outside the domain, work limits
that one encoding slipped past, witnesses in failures.  Every case runs the real command line: the console entry
point (``ppmc_verify.cli.main``, with check-cert's fast path) in this process (``conftest.cli_in_process``), and the
cases with a time limit in a subprocess (``python -m ppmc_verify.cli``, this worktree first on the path) with a
timeout, so that a hang is killed.  The two sampled certificates the cases read are made by ``certify --sampled``,
its analyses shared within the session (``conftest.shared_sampled_analyses``): what is tested is check-cert's answer
to them.

Expected outputs are written here from the issue's rules, never taken from the code under test:
the binding names the field and both values; a bundle must carry every theorem row; a gain set
the gain-set format refuses is refused by the checker too (exit 2, one line naming the field);
the slow inputs end within the documented time (docs/limits.md); a failed positivity check names
a rational vector on which the inequality fails, and the test verifies that it does.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import re
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER_TOML = (ROOT / "examples" / "paper-pmsm.toml").read_text()
TIME_LIMIT = 60.0  # docs/limits.md: every check-cert run at the limits ends well within this (measured ~s)


def cli(*args: str, cwd: Path) -> tuple[subprocess.CompletedProcess[str], float]:
    """The command in this process (the entry point; see the module docstring) and its wall time."""
    from conftest import cli_in_process

    t0 = time.perf_counter()
    p = cli_in_process(*args, cwd=cwd, env={"PPMC_VERIFY_DEBUG": None, "COLUMNS": None})  # a pipe: lines stay whole
    return p, time.perf_counter() - t0


def cli_process(*args: str, cwd: Path, timeout: float = TIME_LIMIT) -> tuple[subprocess.CompletedProcess[str], float]:
    """The command in a fresh interpreter, killed after ``timeout`` s (for the cases with a time limit)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PPMC_VERIFY_DEBUG", None)
    env.pop("COLUMNS", None)  # a pipe: lines stay whole
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", *args], cwd=cwd, env=env, capture_output=True,
                       text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    return p, time.perf_counter() - t0


def last_line(p: subprocess.CompletedProcess[str]) -> str:
    lines = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def sha(gs: dict) -> str:  # the documented rule: canonical JSON, sorted keys, (",", ":")
    return hashlib.sha256(json.dumps(gs, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def one_line_exit_2(p: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert p.returncode == 2, (p.returncode, p.stdout[-2000:], p.stderr[-2000:])
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in p.stderr + p.stdout, p.stderr
    for n in needles:
        assert n in err[0], err[0]
    return err[0]


def certify_here(*args: str) -> None:
    """``ppmc-verify certify ...`` (see the module docstring); it must succeed."""
    from conftest import shared_sampled_analyses

    with shared_sampled_analyses():
        p, _ = cli(*args, cwd=Path.cwd())
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("edges")


@pytest.fixture(scope="module")
def delay1_toml(work) -> Path:
    f = work / "delay1.toml"
    f.write_text(PAPER_TOML + "\n[implementation]\ndelay_samples = 1\n")
    return f


@pytest.fixture(scope="module")
def swapped_cert(work, delay1_toml) -> Path:
    """certify --sampled with --delay 0 for a gain set whose [implementation] says delay_samples = 1."""
    out = work / "delay0.json"
    certify_here("certify", "--sampled", str(delay1_toml), "--delay", "0", "--no-validate", "--no-margins", "-o", str(out),
                 "--gate", "Sampled stability (at rest)")  # the at-rest certificate decides
    assert out.exists()
    return out


@pytest.fixture(scope="module")
def own_cert(work) -> tuple[Path, Path]:
    g = work / "paper.toml"
    g.write_text(PAPER_TOML)
    out = work / "own.json"
    certify_here("certify", "--sampled", str(g), "--no-validate", "--no-margins", "-o", str(out), "--gate", "Sampled stability (at rest)")
    assert out.exists()
    return out, g


# ---------------------------------------------------------------- binding of the options
def test_options_binding_swap_is_invalid(work, swapped_cert, delay1_toml) -> None:
    p, _ = cli("check-cert", str(swapped_cert), "--gainset", str(delay1_toml), cwd=work)
    assert p.returncode == 1, p.stdout[-2000:]
    line = last_line(p)
    assert line.startswith("invalid: binding: delay_samples: certificate 0, gain set 1"), line
    p, _ = cli("check-cert", str(swapped_cert), "--gainset", str(delay1_toml), "--json", cwd=work)
    out = json.loads(p.stdout)
    assert p.returncode == 1 and out["failing"] == "binding" and not out["valid"]


def test_verdict_line_prints_the_options(work, swapped_cert) -> None:
    p, _ = cli("check-cert", str(swapped_cert), cwd=work)
    assert p.returncode == 0, p.stdout[-2000:]  # valid for the loop it is about: the delay-free one
    line = last_line(p)
    for needle in ("1000 Hz", "velocity exact", "delay 0", "observer euler", "fed saturated", "inertia"):
        assert needle in line, line


def test_own_options_bind(work, own_cert) -> None:
    cert, g = own_cert
    p, _ = cli("check-cert", str(cert), "--gainset", str(g), cwd=work)
    assert p.returncode == 0, p.stdout[-2000:]
    assert "ok   binding" in p.stdout or "ok  binding" in p.stdout


@pytest.mark.parametrize("field, value, needle", [
    ("controller.sample_rate", 2000.0, "rate_hz: certificate 1000, gain set 2000"),
    ("implementation.observer_discretisation", "tustin", "observer_discretisation: certificate euler, gain set tustin"),
    ("implementation.observer_current", "commanded", "observer_current: certificate saturated, gain set commanded"),
    ("implementation.velocity", "encoder", "velocity: certificate exact, gain set encoder"),
    ("implementation.current_loop", "first-order", "current_loop: certificate ideal, gain set first-order"),
])
def test_every_option_is_bound(work, own_cert, field, value, needle) -> None:
    cert, _ = own_cert
    table, key = field.split(".")
    g = work / f"other-{key}.toml"
    text = PAPER_TOML
    if table == "controller":
        text = text.replace("sample_rate = 1000", f"sample_rate = {value}")
    else:
        text += f'\n[implementation]\n{key} = "{value}"\n'
    g.write_text(text)
    p, _ = cli("check-cert", str(cert), "--gainset", str(g), cwd=work)
    assert p.returncode == 1 and last_line(p).startswith(f"invalid: binding: {needle}"), last_line(p)


# ---------------------------------------------------------------- bundles say all, or are invalid
@pytest.fixture(scope="module")
def bundle() -> dict:
    return json.loads((ROOT / "reports" / "paper-pmsm.verdicts.json").read_text())


def _check_bundle(work: Path, data: dict, name: str, *extra: str) -> subprocess.CompletedProcess[str]:
    f = work / name
    f.write_text(json.dumps(data))
    return cli("check-cert", str(f), *extra, cwd=work)[0]


def test_genuine_bundle_is_valid_and_prints_the_theorems_verdict(work, bundle) -> None:
    p = _check_bundle(work, bundle, "b.verdicts.json", "--json")
    out = json.loads(p.stdout)
    assert p.returncode == 0 and out["valid"] is True
    assert out["status"] == "fails"  # the paper's (28) fails: Theorem 2 fails, so the bundle's status is never holds


@pytest.mark.parametrize("drop", [["28_1", "28_2"], ["28_1"], ["x0"]])
def test_truncated_bundle_is_incomplete(work, bundle, drop) -> None:
    d = copy.deepcopy(bundle)
    d["rows"] = [r for r in d["rows"] if r["key"] not in drop]
    p = _check_bundle(work, d, "t.verdicts.json")
    assert p.returncode == 1, p.stdout[-2000:]
    want = {"28_1": "incomplete: row (28), i = 1 missing", "x0": "incomplete: row x(0) in C-bar missing"}[drop[0]]
    assert want in last_line(p), last_line(p)
    p = _check_bundle(work, d, "t.verdicts.json", "--json")
    out = json.loads(p.stdout)
    assert p.returncode == 1 and out["valid"] is False and out["status"] == "fails"


def test_added_and_altered_rows_are_invalid(work, bundle) -> None:
    d = copy.deepcopy(bundle)
    d["rows"].append(copy.deepcopy(d["rows"][0]))
    p = _check_bundle(work, d, "a.verdicts.json")
    assert p.returncode == 1 and "row (17), i = 1 listed twice" in last_line(p), last_line(p)
    d = copy.deepcopy(bundle)
    for r in d["rows"]:
        if r["key"] == "28_1":
            r["status"], r["proof"] = "holds", "proved"
    p = _check_bundle(work, d, "c.verdicts.json", "--json")
    out = json.loads(p.stdout)
    assert p.returncode == 1 and out["status"] == "fails" and "28_1" in out["message"]
    d = copy.deepcopy(bundle)
    for r in d["rows"]:
        if r["key"] == "28_1":
            r["equation"] = "(17)"
    p = _check_bundle(work, d, "e.verdicts.json")
    assert p.returncode == 1, last_line(p)


# ---------------------------------------------------------------- gain sets outside the domain
CRASH = [("controller.L", 0, "controller.L"), ("controller.L", 1e40, "controller.L"),
         ("performance.p1.a", 5e-324, "performance.p1.a"), ("plant.n_p", 4.5, "plant.n_p")]


def _mutated(data: dict, dotted: str, value) -> dict:
    d = copy.deepcopy(data)
    for gs in [d["gainset"]] + ([d["certificate"]["gainset"]] if isinstance(d.get("certificate"), dict) else []):
        node = gs
        *path, last = dotted.split(".")
        for k in path:
            node = node[k]
        node[last] = value
    d["gainset_sha256"] = sha(d["gainset"])
    if isinstance(d.get("certificate"), dict):
        d["certificate"]["gainset_sha256"] = d["gainset_sha256"]
    return d


@pytest.mark.parametrize("dotted, value, needle", CRASH)
@pytest.mark.parametrize("which", ["ppmc", "sampled", "bundle"])
def test_gain_sets_outside_the_domain_exit_2(work, swapped_cert, bundle, which, dotted, value, needle) -> None:
    src = {"ppmc": lambda: json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text()),
           "sampled": lambda: json.loads(swapped_cert.read_text()), "bundle": lambda: bundle}[which]()
    f = work / f"crash-{which}.json"
    f.write_text(json.dumps(_mutated(src, dotted, value)))
    p, _ = cli("check-cert", str(f), cwd=work)
    one_line_exit_2(p, needle)


def test_gainset_format_refuses_fractional_pole_pairs(work) -> None:
    g = work / "np.toml"
    g.write_text(PAPER_TOML.replace("n_p = 5", "n_p = 4.5"))
    p, _ = cli("check", str(g), "--no-lmi", cwd=work)
    one_line_exit_2(p, "plant.n_p", "4.5")


# ---------------------------------------------------------------- schema errors are exit 2
def _pwa_cert() -> dict:
    return json.loads((ROOT / "certificates" / "jr1998-two-half-planes.json").read_text())


@pytest.mark.parametrize("mutate, needle", [
    (lambda d: d["system"].__setitem__("boundaries", 5), "boundaries"),
    (lambda d: d["system"].__setitem__("boundaries", [5]), "boundaries"),
    (lambda d: d["system"]["modes"][0].__setitem__("E", 0), "E"),
    (lambda d: d["system"]["modes"][0].__setitem__("S", 5), "S"),
])
def test_pwa_schema_errors_exit_2(work, mutate, needle) -> None:
    d = _pwa_cert()
    mutate(d)
    f = work / "schema-pwa.json"
    f.write_text(json.dumps(d))
    p, _ = cli("check-cert", str(f), cwd=work)
    one_line_exit_2(p, needle)


@pytest.mark.parametrize("mutate, needle", [
    (lambda s: s.__setitem__("transitions", 5), "transitions"),
    (lambda s: s.__setitem__("cells", 5), "cells"),
    (lambda s: s.__setitem__("half_widths", 5), "half_widths"),
    (lambda s: s.__setitem__("W", [1]), "W"),
    (lambda s: s["transitions"][0].__setitem__("from", True), "transitions"),
    (lambda s: s["transitions"][0].__setitem__("U", 5), "U"),
    (lambda s: s["cells"][0].__setitem__("Phibar", 5), "Phibar"),
    (lambda s: s["options"].__setitem__("rate_hz", [1000]), "rate_hz"),
    (lambda s: s["options"].__setitem__("velocity", ["exact"]), "velocity"),
])
def test_sampled_schema_errors_exit_2(work, swapped_cert, mutate, needle) -> None:
    d = json.loads(swapped_cert.read_text())
    mutate(d["sampled"])
    f = work / "schema-sampled.json"
    f.write_text(json.dumps(d))
    p, _ = cli("check-cert", str(f), cwd=work)
    one_line_exit_2(p, needle)


# ---------------------------------------------------------------- slow inputs end within the documented time
@pytest.mark.parametrize("rate", ["1/8", "1" + "3" * 98 + "/" + "1" + "7" * 99])  # 1/8 Hz; a 100-digit 0.075 Hz
def test_slow_sampled_rates_end_in_time(work, swapped_cert, rate) -> None:
    d = json.loads(swapped_cert.read_text())
    d["sampled"]["options"]["rate_hz"] = rate
    d["sampled"]["options"]["observer_discretisation"] = "exact-hold"
    f = work / "slow.json"
    f.write_text(json.dumps(d))
    p, dt = cli_process("check-cert", str(f), cwd=work, timeout=TIME_LIMIT)
    assert p.returncode in (1, 2), p.stdout[-1000:] + p.stderr[-1000:]
    assert "Traceback" not in p.stderr and dt < 20.0, dt  # docs/limits.md: at most 20 s
    if p.returncode == 1:  # the stored map is the 1 kHz one: its enclosure check fails
        assert last_line(p).startswith("invalid: enclosure["), last_line(p)


def test_pwa_at_the_limits_with_extreme_floats_ends_in_time(work) -> None:
    n, modes, rows = 8, 16, 16
    big = [1e300, -1e-300, 3e299, 7e-301]
    sysd = {"format": "ppmc-verify/pwa", "version": 1, "name": "floats", "n": n,
            "modes": [{"name": f"m{k}", "A": [[big[(i + j + k) % 4] for j in range(n)] for i in range(n)],
                       "F": [[float(i == j) for j in range(n)] for i in range(n)],
                       "E": [[big[(i * j + k) % 4] for j in range(n)] for i in range(rows)]} for k in range(modes)]}
    cert = {"format": "ppmc-verify/certificate", "version": 1, "kind": "pwa", "gainset": None, "gainset_sha256": None,
            "system": sysd, "system_sha256": "x", "variant": "nonneg", "multipliers": "nonneg", "scaling": None,
            "variables": {"T": [[float(i == j) for j in range(n)] for i in range(n)]}, "variables_float": {},
            "margins": {"positivity[m0]": 0.5}, "solver": {}, "tool": {}}
    f = work / "floats.json"
    f.write_text(json.dumps(cert))
    p, dt = cli_process("check-cert", str(f), cwd=work, timeout=TIME_LIMIT)
    assert dt < 20.0, dt
    one_line_exit_2(p, "digits")


# ---------------------------------------------------------------- witnesses in failures
def test_failed_positivity_names_a_rational_witness(work, own_cert) -> None:
    cert, _ = own_cert
    d = json.loads(cert.read_text())
    P0 = d["variables"]["P0"]
    P0[1][1] = "-1"  # V on the origin cell is no longer positive definite
    f = work / "wit.json"
    f.write_text(json.dumps(d))
    p, _ = cli("check-cert", str(f), cwd=work)
    line = last_line(p)
    assert p.returncode == 1 and line.startswith("invalid: positivity[Omega0/unsat]"), line
    m = re.search(r"witness (?:z|v|vector)?\s*=?\s*\[([^\]]*)\]", line)
    assert m, line
    v = [Fraction(x.strip()) for x in m.group(1).split(",")]
    n = len(d["sampled"]["states"])
    assert len(v) == n and any(v)
    q = Fraction(d["sampled"]["roa_level"])
    M = [[Fraction(P0[i][j]) - (q if i == j else 0) for j in range(n)] for i in range(n)]
    assert sum(v[i] * M[i][j] * v[j] for i in range(n) for j in range(n)) <= 0  # the inequality fails at v


def test_failed_decrease_names_a_witness(work, own_cert) -> None:
    cert, _ = own_cert
    d = json.loads(cert.read_text())
    d["variables"]["P0"] = [[str(Fraction(x) * 1000) if i == j == 0 else x for j, x in enumerate(r)]
                            for i, r in enumerate(d["variables"]["P0"])]
    f = work / "wit2.json"
    f.write_text(json.dumps(d))
    p, _ = cli("check-cert", str(f), cwd=work)
    line = last_line(p)
    assert p.returncode == 1 and line.startswith("invalid: decrease["), line
    assert re.search(r"witness .*\[[-0-9/, ]+\]", line), line
