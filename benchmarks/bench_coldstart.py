"""Cold start of every command: a fresh process per run, paired with ``python -c pass``.

Run:  python benchmarks/bench_coldstart.py [--runs N]

For each command the runs alternate with ``python -c pass`` (the interpreter alone) in the
same loop, so both see the same machine load; the table gives the medians, the command's
time less the interpreter's, and the goal (check-cert < 0.2 s, certify < 1 s).  Commands
are run from a scratch directory with ``--force`` where they write.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CERT = ROOT / "certificates" / "paper-pmsm.json"

COMMANDS = [
    ("import ppmc_verify.cli", [sys.executable, "-c", "import ppmc_verify.cli"], None),
    ("ppmc-verify --version", ["--version"], None),
    ("ppmc-verify check-cert certificates/paper-pmsm.json", ["check-cert", str(CERT)], 0.2),
    ("ppmc-verify check --no-lmi", ["check", "--no-lmi"], None),
    ("ppmc-verify check", ["check"], None),
    ("ppmc-verify certify --no-validate", ["certify", "--no-validate", "-o", "c.json", "--force"], 1.0),
    ("ppmc-verify derive", ["derive"], None),
    ("ppmc-verify simulate --case I --controller ppmc", ["simulate", "--case", "I", "--controller", "ppmc"], None),
]


def _run(argv: list[str], cwd: str) -> float:
    cmd = argv if argv[0] == sys.executable else [sys.executable, "-c", "from ppmc_verify.cli import main; main()", *argv]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(f"load average at start: {os.getloadavg()[0]:.1f}")
        print("| command | median (fresh process) | `python -c pass`, same loop | difference | goal | meets |")
        print("|---|---|---|---|---|---|")
        for label, argv, goal in COMMANDS:
            t_cmd, t_pass = [], []
            for _ in range(args.runs):
                t_pass.append(_run([sys.executable, "-c", "pass"], tmp))
                t_cmd.append(_run(argv, tmp))
            mc, mp = statistics.median(t_cmd), statistics.median(t_pass)
            meets = "—" if goal is None else ("yes" if mc <= goal else f"no, by {mc - goal:.2f} s")
            print(f"| `{label}` | {mc:.3f} s | {mp:.3f} s | {mc - mp:.3f} s | "
                  f"{'—' if goal is None else f'< {goal:g} s'} | {meets} |", flush=True)
        print(f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
