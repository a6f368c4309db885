"""Hostile inputs through the real CLI: one line, exit 2, no traceback, no hang, no code run.

The cases are generated here, at test time, per input format -- gain set, scenario,
sweep spec, PWA system, certificate -- and for the command-line options, from the
classes of the hostile-input review: every key with a wrong type, out of range,
missing, unknown with a near miss ("did you mean"), numbers that overflow, deep
nesting, oversized files, special files (FIFO, /dev/zero, a directory), code in
arithmetic strings, and usage errors.  Each case runs ``python -m ppmc_verify.cli``
in a subprocess with a timeout and must give

* exit code 2, nothing but one ``error: ...`` line on stderr (at most ~700 characters),
  no ``Traceback`` anywhere, and where the case names one, the key and the hint;
* with ``--json`` (every fifth case): an object ``{"error": {...}}`` on stdout;
* and no file ``PWNED`` (the injected code never ran).

A deterministic sample keeps the default run short (``PPMC_FUZZ_SAMPLE`` cases, default
30; ``PPMC_FUZZ_SEED`` picks another sample); ``pytest --fuzz-full`` runs every case.
"""

from __future__ import annotations

import json
import os
import random
import re
import stat
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import DELETE, edited_at
from ppmc_verify.theory.gainset import default_gainset, default_gainset_text

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 60.0  # per case; far above the ~2 s a refusal takes, far below "hangs"
PWN = "__import__('os').system('touch PWNED')"


@dataclass
class Case:
    """One hostile input: the files to create, the command line, what the error line must contain."""

    name: str
    args: list[str]
    files: dict[str, bytes | str] = field(default_factory=dict)  # name -> content ("<fifo>", "<dir>" special)
    needles: tuple[str, ...] = ()
    json: bool = False


# ------------------------------------------------------------------ generators


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _toml(data: dict) -> str:
    """A TOML writer for the gain-set shapes (tables of scalars and inline tables)."""
    top = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    out = "\n".join(top) + "\n"
    for k, v in data.items():
        if isinstance(v, dict):
            out += f"\n[{k}]\n" + "".join(f"{kk} = {_toml_value(vv)}\n" for kk, vv in v.items())
    return out


def _leaves(d: dict, prefix: str = "") -> Iterator[tuple[str, object]]:
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _rename(d: dict, dotted: str, new_last: str) -> dict:
    out = json.loads(json.dumps(d))
    node = out
    *path, last = dotted.split(".")
    for k in path:
        node = node[k]
    node = {(new_last if k == last else k): v for k, v in node.items()}
    parent = out
    for k in path[:-1]:
        parent = parent[k]
    if path:
        parent[path[-1]] = node
        return out
    return node


def _typo(key: str) -> str:
    """A near miss a person makes: l for 1, swapped letters, a dropped or doubled letter."""
    if "1" in key:
        return key.replace("1", "l", 1)
    if len(key) >= 4:
        return key[0] + key[2] + key[1] + key[3:]
    if len(key) >= 2:
        return key + key[-1]
    return key + "x"


def _special_file_cases(cmd: Callable[[str], list[str]], fmt: str) -> list[Case]:
    return [
        Case(f"{fmt}: a FIFO", cmd("in.fifo"), {"in.fifo": "<fifo>"}, ("not a regular file",)),
        Case(f"{fmt}: /dev/zero", cmd("/dev/zero"), {}, ()),
        Case(f"{fmt}: a directory", cmd("adir.d"), {"adir.d": "<dir>"}, ("directory",)),
        Case(f"{fmt}: missing file", cmd("nope.toml"), {}, ("does not exist",)),
        Case(f"{fmt}: binary junk", cmd("junk.bin"), {"junk.bin": bytes(range(256)) * 4}, ()),
        Case(f"{fmt}: over the size cap", cmd("big.toml"), {"big.toml": "# " + "x" * (17 * 1024 * 1024) + "\n"}, ("limit",)),
    ]


#: Keys with a default (docs/gainset-format.md): leaving them out is not an error.
OPTIONAL = ("initial.", "ppc.", "implementation.", "controller.sample_rate", "plant.inertia_error", "plant.model", "name")
#: Signed quantities: -1 is a legal value of these.
SIGNED = ("reference.amplitude", "initial.theta", "initial.omega")


def gainset_cases() -> list[Case]:
    base = json.loads(json.dumps(default_gainset().normalised()))
    cmd = lambda f: ["check", f, "--no-lmi"]  # noqa: E731
    out: list[Case] = []
    for key, value in _leaves(base):
        short = key.rsplit(".", 1)[-1]
        wrong = [True, "abc", {"x": 1}, [1, 2]] if not isinstance(value, bool) else ["yes", 1]
        if isinstance(value, str):
            wrong = [True, 5, {"x": 1}]
        for w in wrong:
            out.append(Case(f"gainset: {key} = {w!r}", cmd("g.toml"), {"g.toml": _toml(edited_at(base, key, w))}, (key,)))
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            for w in ((1e300, 10**400, "1" + "0" * 350, "1e400", "1/0", PWN) if key in SIGNED else
                      (-1.0, 1e300, 10**400, "1" + "0" * 350, "1e400", "1/0", PWN)):
                out.append(Case(f"gainset: {key} = {str(w)[:20]}", cmd("g.toml"), {"g.toml": _toml(edited_at(base, key, w))},
                                (key,)))
        if not key.startswith(OPTIONAL):
            out.append(Case(f"gainset: missing {key}", cmd("g.toml"), {"g.toml": _toml(edited_at(base, key, DELETE))},
                            (key, "missing")))
        if key not in ("name",):
            typo = _typo(short)
            out.append(Case(f"gainset: {key} as {typo}", cmd("g.toml"), {"g.toml": _toml(_rename(base, key, typo))},
                            (f"did you mean '{short}'",)))
    for table in ("disturbance", "controller", "reference"):
        out.append(Case(f"gainset: [{_typo(table)}]", cmd("g.toml"), {"g.toml": _toml(_rename(base, table, _typo(table)))},
                        (f"did you mean '{table}'",)))
    text = default_gainset_text()
    out += [
        Case("gainset: nested arrays 1000 deep", cmd("g.toml"), {"g.toml": text + "\nx = " + "[" * 1000 + "]" * 1000 + "\n"},
             ("nested",)),
        Case("gainset: nested inline tables 200 deep", cmd("g.toml"),
             {"g.toml": text + "\nx = " + "{a = " * 200 + "1" + "}" * 200 + "\n"}, ()),
        Case("gainset: not TOML", cmd("g.toml"), {"g.toml": "this is [not toml\n"}, ("not valid TOML",)),
        Case("gainset: NUL in name", cmd("g.toml"), {"g.toml": text.replace('name = "paper-pmsm"', 'name = "a\\u0000b"')},
             ("name",)),
        Case("gainset: unknown key with a 600 kB value", cmd("g.toml"),
             {"g.toml": text.replace("[plant]", 'zzz = "' + "v" * 600_000 + '"\n[plant]')}, ("zzz",)),
        Case("gainset: UTF-16", cmd("g.toml"), {"g.toml": text.encode("utf-16")}, ("UTF-8",)),
        Case("gainset: code in plant.g", cmd("g.toml"),
             {"g.toml": text.replace('model = "pmsm"', f'model = "generic"\nb = 1\ng = "{PWN}"').replace("J = 3.2e-5", "")},
             ()),
    ]
    out += _special_file_cases(cmd, "gainset")
    return out


SCENARIO = {"name": "s", "duration": 2.0, "start": 0.0}


def _scenario_text(top: dict, load: list[dict] | None = None, extra: str = "") -> str:
    load = [{"from": 0.0, "torque": "0.1"}] if load is None else load
    body = "".join(f"{k} = {_toml_value(v)}\n" for k, v in top.items())
    for seg in load:
        body += "[[load]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in seg.items())
    return body + extra


def scenario_cases() -> list[Case]:
    cmd = lambda f: ["simulate", "--case", f, "--controller", "ppmc"]  # noqa: E731
    out: list[Case] = []
    for key in SCENARIO:
        for w in (True, "abc", [1], -5.0, 1e300, 10**400):
            if key == "name" and not isinstance(w, (bool, list, int)):
                continue
            out.append(Case(f"scenario: {key} = {str(w)[:20]}", cmd("s.toml"), {"s.toml": _scenario_text({**SCENARIO, key: w})},
                            (key,)))
        out.append(Case(f"scenario: {key} as {_typo(key)}", cmd("s.toml"),
                        {"s.toml": _scenario_text({(_typo(k) if k == key else k): v for k, v in SCENARIO.items()})},
                        (f"did you mean '{key}'",)))
    for torque in (True, "1/0", "1e308*10", PWN, "t" * 500, "sin(" * 100 + "t" + ")" * 100, 10**400, "9**9**9"):
        out.append(Case(f"scenario: torque = {str(torque)[:20]}", cmd("s.toml"),
                        {"s.toml": _scenario_text(SCENARIO, [{"from": 0.0, "torque": torque}])}, ("torque",)))
    out += [
        Case("scenario: torqe", cmd("s.toml"), {"s.toml": _scenario_text(SCENARIO, [{"from": 0.0, "torqe": 1}])},
             ("did you mean 'torque'",)),
        Case("scenario: no load", cmd("s.toml"), {"s.toml": _scenario_text(SCENARIO, [])}, ("load",)),
        Case("scenario: first load not at 0", cmd("s.toml"), {"s.toml": _scenario_text(SCENARIO, [{"from": 1.0, "torque": 0}])},
             ("load",)),
        Case("scenario: 3600 s at 1 kHz (over the sample budget)", cmd("s.toml"),
             {"s.toml": _scenario_text({**SCENARIO, "duration": 3600.0})}, ("samples",)),
        Case("scenario: initial.theta = 'yes'", cmd("s.toml"), {"s.toml": _scenario_text(SCENARIO, extra="[initial]\ntheta = 'yes'\n")},
             ("initial.theta",)),
        Case("scenario: nested 1000 deep", cmd("s.toml"), {"s.toml": _scenario_text(SCENARIO) + "x = " + "[" * 1000 + "]" * 1000},
             ("nested",)),
        Case("scenario: case IV", ["simulate", "--case", "IV"], {}, ("case",)),
    ]
    out += _special_file_cases(cmd, "scenario")
    return out


SWEEP = 'name = "fz"\ncompute = ["conditions"]\n[axes]\nk1 = { linspace = [400, 3200, 3] }\n'


def sweep_cases() -> list[Case]:
    cmd = lambda f: ["sweep", f, "-o", "out.csv", "--workers", "1"]  # noqa: E731
    out = [
        Case(f"sweep: {n}", cmd("s.toml"), {"s.toml": text}, needles)
        for n, text, needles in [
            ("linspace num 1e12", SWEEP.replace("3] }", "1000000000000] }"), ("num",)),
            ("two 1e5 axes", SWEEP.replace("3] }", "100000] }") + 'l1 = { linspace = [500, 8000, 100000] }\n', ("points",)),
            ("samples 1e15", SWEEP.replace("[axes]", "samples = 1000000000000000\n[axes]").replace(
                "k1 = { linspace = [400, 3200, 3] }", "k1 = { uniform = [400, 3200] }"), ("samples",)),
            ("NUL in name", SWEEP.replace('"fz"', '"a\\u0000b"'), ("name",)),
            ("case IV", SWEEP.replace('["conditions"]', '["simulation"]') + '[simulation]\ncase = "IV"\n', ("case",)),
            ("missing scenario file", SWEEP.replace('["conditions"]', '["simulation"]') + '[simulation]\ncase = "nope.toml"\n',
             ("does not exist",)),
            ("controller typo", SWEEP.replace('["conditions"]', '["simulation"]') + '[simulation]\ncontroller = "pmc"\n',
             ("controller",)),
            ("continuous = 'yes'", SWEEP.replace('["conditions"]', '["simulation"]') + '[simulation]\ncontinuous = "yes"\n',
             ("continuous",)),
            ("comptue", SWEEP.replace("compute", "comptue"), ("did you mean 'compute'",)),
            ("axis kl", SWEEP.replace("k1 =", "kl ="), ("did you mean 'k1'",)),
            ("axis kind linespace", SWEEP.replace("linspace", "linespace"), ("did you mean 'linspace'",)),
            ("1e400 in an axis", SWEEP.replace("400,", '"1e400",'), ("linspace",)),
            ("350 digits in an axis", SWEEP.replace("400,", '"1' + "0" * 350 + '",'), ("linspace",)),
            ("code in an axis", SWEEP.replace("400,", json.dumps(PWN) + ","), ("not allowed",)),
            ("lmi variant", SWEEP.replace('["conditions"]', '["lmi"]') + '[lmi]\nvariants = ["x"]\n', ("variants",)),
            ("axes = 5", 'compute = ["conditions"]\naxes = 5\n', ("axes",)),
            ("nested 1000 deep", SWEEP + "[maps]\nx = " + "[" * 1000 + "]" * 1000 + "\n", ("nested",)),
        ]
    ]
    out += [
        Case("sweep: --scheduler tcp://127.0.0.1:notaport", ["sweep", "s.toml", "--scheduler", "tcp://127.0.0.1:notaport"],
             {"s.toml": SWEEP}, ("--scheduler",)),
        Case("sweep: --workers two", ["sweep", "s.toml", "--workers", "two"], {"s.toml": SWEEP}, ("--workers",)),
        Case("sweep: --workers 0", ["sweep", "s.toml", "--workers", "0"], {"s.toml": SWEEP}, ("--workers",)),
        Case("sweep: --max-points 0", ["sweep", "s.toml", "--max-points", "0"], {"s.toml": SWEEP}, ("--max-points",)),
        Case("sweep: output parent is a file", ["sweep", "s.toml", "-o", "afile/out.csv"], {"s.toml": SWEEP, "afile": "x"},
             ("not a directory",)),
    ]
    out += _special_file_cases(cmd, "sweep")
    return out


def _pwa() -> dict:
    return json.loads((ROOT / "examples" / "pwa" / "jr1998-two-half-planes.json").read_text())


def pwa_cases() -> list[Case]:
    cmd = lambda f: ["certify", "--pwa", f, "-o", "c.json"]  # noqa: E731
    out: list[Case] = []

    def case(name: str, mutate: Callable[[dict], None], needles: tuple[str, ...] = ()) -> Case:
        d = _pwa()
        mutate(d)
        return Case(f"pwa: {name}", cmd("p.json"), {"p.json": json.dumps(d)}, needles)

    for entry in ("1/0", "1e400", 10**400, True, [1], None, {"a": 1}, "x" * 100, PWN):
        out.append(case(f"A entry {str(entry)[:16]}", lambda d, e=entry: d["modes"][0]["A"][0].__setitem__(0, e), ("A",)))
    out += [
        case("boundaries = 5", lambda d: d.__setitem__("boundaries", 5), ("boundaries",)),
        case("modes = {}", lambda d: d.__setitem__("modes", {}), ("modes",)),
        case("A = 5", lambda d: d["modes"][0].__setitem__("A", 5), ("A",)),
        case("n = 10**6", lambda d: d.__setitem__("n", 10**6), ("n",)),
        case("n = true", lambda d: d.__setitem__("n", True), ("n",)),
        case("contains_origin = 'yes'", lambda d: d["modes"][0].__setitem__("contains_origin", "yes"), ("contains_origin",)),
        case("mdoes", lambda d: d.__setitem__("mdoes", d.pop("modes")), ("did you mean 'modes'",)),
        case("format", lambda d: d.__setitem__("format", "x"), ("format",)),
        Case("pwa: NaN literal", cmd("p.json"), {"p.json": json.dumps(_pwa()).replace('"n": 2', '"n": NaN')}, ("NaN",)),
        Case("pwa: nested 1000 deep", cmd("p.json"), {"p.json": "[" * 1000 + "]" * 1000}, ("nested",)),
        Case("pwa: not JSON", cmd("p.json"), {"p.json": "{nope"}, ("not valid JSON",)),
    ]
    out += _special_file_cases(cmd, "pwa")
    return out


def certificate_cases() -> list[Case]:
    cmd = lambda f: ["check-cert", f]  # noqa: E731
    return [
        Case("certificate: not JSON", cmd("c.json"), {"c.json": "{nope"}, ()),
        Case("certificate: empty object", cmd("c.json"), {"c.json": "{}"}, ("format",)),
        Case("certificate: NaN", cmd("c.json"), {"c.json": '{"format": "ppmc-verify/certificate", "x": NaN}'}, ()),
        Case("certificate: nested 1000 deep", cmd("c.json"), {"c.json": "[" * 1000 + "]" * 1000}, ()),
        Case("certificate: 1e400", cmd("c.json"), {"c.json": '{"format": "ppmc-verify/certificate", "version": 1e400}'}, ()),
        Case("certificate: a FIFO", cmd("c.fifo"), {"c.fifo": "<fifo>"}, ("not a regular file",)),
        Case("certificate: /dev/zero", cmd("/dev/zero"), {}, ()),
        Case("certificate: a directory", cmd("adir"), {"adir": "<dir>"}, ("directory",)),
    ]


def _stored(path: str) -> dict:
    return json.loads((ROOT / path).read_text())


def _rehash(d: dict) -> dict:
    import hashlib

    def h(gs: dict) -> str:
        return hashlib.sha256(json.dumps(gs, sort_keys=True, separators=(",", ":")).encode()).hexdigest()

    d["gainset_sha256"] = h(d["gainset"])
    if isinstance(d.get("certificate"), dict):
        d["certificate"]["gainset"] = d["gainset"]
        d["certificate"]["gainset_sha256"] = d["gainset_sha256"]
    return d


def checker_cases() -> list[Case]:
    """Issue 21: gain sets outside the domain inside certificates and bundles, and schema errors of the
    certificate and its system -- the checker's own rules, exit 2 naming the field."""
    cmd = lambda f: ["check-cert", f]  # noqa: E731
    out: list[Case] = []
    for src, path in (("ppmc", "certificates/paper-pmsm.json"), ("bundle", "reports/paper-pmsm.verdicts.json")):
        for dotted, value in (("controller.L", 0), ("controller.L", 1e40), ("performance.p1.a", 5e-324),
                              ("plant.n_p", 4.5), ("plant.B", 5e-324), ("controller.k1", True), ("controller.k2", "x"),
                              ("plant.inertia_error", -1), ("implementation.delay_samples", 2),
                              ("implementation.velocity", "psychic"), ("performance.p2.p0", 0.05),
                              ("controller.sample_rate", 1e7), ("controller.l1", [1])):
            d = _stored(path)
            d["gainset"] = edited_at(d["gainset"], dotted, value)
            out.append(Case(f"certificate: {src} gainset {dotted} = {str(value)[:12]}", cmd("c.json"),
                            {"c.json": json.dumps(_rehash(d))}, (dotted,)))
    pwa = "certificates/jr1998-two-half-planes.json"
    for name, mutate, needle in (
        ("boundaries = 5", lambda d: d["system"].__setitem__("boundaries", 5), "boundaries"),
        ("boundaries = [5]", lambda d: d["system"].__setitem__("boundaries", [5]), "boundaries"),
        ("E = 0", lambda d: d["system"]["modes"][0].__setitem__("E", 0), "E"),
        ("E = false", lambda d: d["system"]["modes"][0].__setitem__("E", False), "E"),
        ("A = 5", lambda d: d["system"]["modes"][0].__setitem__("A", 5), "A"),
        ("A entry 1e300", lambda d: d["system"]["modes"][0]["A"][0].__setitem__(0, 1e300), "digits"),
        ("A entry 1e-300", lambda d: d["system"]["modes"][0]["A"][0].__setitem__(0, 1e-300), "digits"),
        ("T entry 5e-324", lambda d: d["variables"]["T"][0].__setitem__(0, 5e-324), "digits"),
        ("variables = []", lambda d: d.__setitem__("variables", []), "variables"),
        ("margins entry [1]", lambda d: d["margins"].__setitem__(next(iter(d["margins"])), [1]), "margins"),
    ):
        d = _stored(pwa)
        mutate(d)
        out.append(Case(f"certificate: pwa {name}", cmd("c.json"), {"c.json": json.dumps(d)}, (needle,)))
    d = _stored("reports/paper-pmsm.verdicts.json")
    d["rows"] = 5
    out.append(Case("certificate: bundle rows = 5", cmd("c.json"), {"c.json": json.dumps(d)}, ("rows",)))
    return out


def option_cases() -> list[Case]:
    return [
        Case("cli: unknown command", ["chek"], {}, ()),
        Case("cli: unknown option", ["check", "--bogus"], {}, ("--bogus",)),
        Case("cli: option typo", ["check", "--no-lmii"], {}, ("--no-lmi",)),
        Case("cli: extra argument", ["check", "a.toml", "b.toml"], {}, ("unexpected extra argument",)),
        Case("cli: bad enum", ["certify", "--variant", "xx"], {}, ("--variant",)),
        Case("cli: missing option value", ["simulate", "--format"], {}, ("--format",)),
        Case("cli: simulate --format xyz", ["simulate", "--format", "xyz"], {}, ("--format",)),
        Case("cli: simulate --controller foo", ["simulate", "--controller", "foo"], {}, ("controller",)),
        Case("cli: simulate --delay 5", ["simulate", "--delay", "5"], {}, ("delay",)),
        Case("cli: simulate --velocity bogus", ["simulate", "--velocity", "bogus"], {}, ("velocity",)),
        Case("cli: report output parent is a file", ["report", "--html", "afile/r.html", "--no-pdf"], {"afile": "x"},
             ("not a directory",)),
        Case("cli: certify -o a directory", ["certify", "-o", "adir", "--no-validate"], {"adir": "<dir>"}, ("directory",)),
        Case("cli: derive to an existing file", ["derive", "--pwa-out", "exists.json"], {"exists.json": "x"}, ("exists",)),
    ]


def all_cases() -> list[Case]:
    cases = gainset_cases() + scenario_cases() + sweep_cases() + pwa_cases() + certificate_cases() + checker_cases() + option_cases()
    for i, c in enumerate(cases):
        c.json = i % 5 == 0 and c.args[0] not in ("chek",)
    return cases


def _class(case: Case) -> tuple[str, str]:
    """(format, class) of a case: wrong value, missing key, near miss, or the case itself (a one-off)."""
    fmt, _, rest = case.name.partition(":")
    rest = rest.strip()
    if " as " in rest or "typo" in rest or "did you mean" in " ".join(case.needles):
        return fmt, "near miss"
    if rest.startswith("missing "):
        return fmt, "missing"
    if " = " in rest and fmt in ("gainset", "scenario"):
        return fmt, "value"
    return fmt, rest


def _sample(cases: list[Case], n: int, seed: int) -> list[Case]:
    """A deterministic sample that spreads over the formats and, within each, over the classes."""
    rng = random.Random(seed)
    strata: dict[tuple[str, str], list[Case]] = {}
    for c in cases:
        strata.setdefault(_class(c), []).append(c)
    by_format: dict[str, list[list[Case]]] = {}
    for (fmt, _), members in strata.items():
        by_format.setdefault(fmt, []).append(members)
    for groups in by_format.values():
        rng.shuffle(groups)
    chosen: list[Case] = []
    while len(chosen) < n and any(by_format.values()):
        for groups in by_format.values():  # round robin over the formats: each gets its share
            if groups and len(chosen) < n:
                chosen.append(rng.choice(groups.pop()))
    return sorted(chosen, key=cases.index)


# ------------------------------------------------------------------ running


def _materialise(case: Case, d: Path) -> None:
    for name, content in case.files.items():
        p = d / name
        if content == "<fifo>":
            os.mkfifo(p)
        elif content == "<dir>":
            p.mkdir()
        else:
            p.write_bytes(content.encode() if isinstance(content, str) else content)


def _run(case: Case, d: Path) -> tuple[Case, subprocess.CompletedProcess[str] | None]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PPMC_VERIFY_DEBUG", None)
    env["COLUMNS"] = "200"
    args = case.args + (["--json"] if case.json and case.args[0] not in ("derive",) else [])
    try:
        proc = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", *args], cwd=d, env=env, capture_output=True,
                              text=True, errors="replace", timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return case, None
    return case, proc


def _check(case: Case, proc: subprocess.CompletedProcess[str] | None, d: Path) -> str | None:
    """None if the case behaved; else what was wrong."""
    if proc is None:
        return f"hung (no answer within {TIMEOUT:.0f} s)"
    if (d / "PWNED").exists():
        return "the injected code ran"
    if "Traceback" in proc.stderr or "Traceback" in proc.stdout:
        return "traceback:\n" + proc.stderr[-1500:]
    if proc.returncode != 2:
        return f"exit {proc.returncode}, expected 2; stderr: {proc.stderr[-400:]!r}"
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    if len(lines) != 1 or not lines[0].startswith("error: "):
        return f"stderr is not one error line: {proc.stderr[:600]!r}"
    if len(lines[0]) > 700:
        return f"the error line has {len(lines[0])} characters"
    for needle in case.needles:
        if needle not in lines[0]:
            return f"{needle!r} not in {lines[0]!r}"
    if case.json and case.args[0] != "derive":
        try:
            doc = json.loads(proc.stdout)
        except ValueError:
            return f"--json: stdout is not JSON: {proc.stdout[:300]!r}"
        err = doc.get("error") if isinstance(doc, dict) else None
        if not (isinstance(err, dict) and {"kind", "key", "value", "rule"} <= set(err) and err.get("exit_code") == 2):
            return f"--json: no error object: {proc.stdout[:300]!r}"
    return None


def _selected(config: pytest.Config) -> list[Case]:
    cases = all_cases()
    only = os.environ.get("PPMC_FUZZ_ONLY")  # a substring of case names (to rerun a failure)
    if only:
        return [c for c in cases if only in c.name]
    if config.getoption("--fuzz-full"):
        return cases
    return _sample(cases, int(os.environ.get("PPMC_FUZZ_SAMPLE", "30")), int(os.environ.get("PPMC_FUZZ_SEED", "0")))


def test_generated_cases_cover_every_format_and_class():
    cases = all_cases()
    formats = {c.name.split(":")[0] for c in cases}
    assert formats == {"gainset", "scenario", "sweep", "pwa", "certificate", "cli"}
    assert len(cases) >= 400
    names = " ".join(c.name for c in cases)
    for cls in ("FIFO", "/dev/zero", "nested", "1e400", "did you mean", "missing", "size cap", "PWNED", "= True"):
        assert cls in names or any(cls in str(c.files) or cls in " ".join(c.needles) for c in cases), cls


def test_hostile_inputs_give_one_line_and_exit_2(request, tmp_path):
    cases = _selected(request.config)
    dirs = []
    for i, case in enumerate(cases):
        d = tmp_path / f"c{i:03d}"
        d.mkdir()
        _materialise(case, d)
        dirs.append(d)
    failures = []
    with ThreadPoolExecutor(max_workers=2) as pool:  # two at a time: the machine is shared
        for (case, proc), d in zip(pool.map(lambda cd: _run(*cd), zip(cases, dirs)), dirs):
            why = _check(case, proc, d)
            if why:
                failures.append(f"{case.name}: {why}")
    assert not failures, f"{len(failures)} of {len(cases)} hostile inputs misbehaved:\n" + "\n".join(failures)


def test_simulate_starts_from_the_gain_sets_initial_state_unless_the_scenario_sets_it(tmp_path):
    """`check` and `simulate` agree on x(0): the gain set's [initial], unless the scenario has its own."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate
    from ppmc_verify.theory.gainset import loads_gainset

    gs = loads_gainset(default_gainset_text() + "\n[initial]\ntheta = 0.25\nomega = -1.5\n")
    res = simulate(gs, "I", "ppmc", duration=0.01)
    assert res.theta[0] == 0.25 and res.omega[0] == -1.5
    assert any("from the gain set's [initial]" in s for s in res.interpretation)
    own = loads_scenario('name = "own"\nduration = 0.01\n[initial]\ntheta = 1.0\nomega = 0.0\n[[load]]\nfrom = 0\ntorque = 0\n')
    res2 = simulate(gs, own, "ppmc")
    assert res2.theta[0] == 1.0 and res2.omega[0] == 0.0
    assert any("from scenario own" in s for s in res2.interpretation)
