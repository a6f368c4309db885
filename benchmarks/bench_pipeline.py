"""Benchmark (issue 24): ``ppmc-verify report`` cold and warm (results cache), with its per-stage lines.

Each run is a fresh process (imports, sympy derivations, cvxpy compilation included) writing the HTML, the
PDF and the certificate into a temporary directory; the cache is a temporary directory too
(``PPMC_VERIFY_CACHE_DIR``): "cold" starts with it empty, "warm" re-runs the same gain set with the
entries the cold run wrote.  stderr is a pipe, so the report prints one line per stage
(``[3/13] critical rates … 12.4 s``: the wall time since the previous line); they are printed as they
are.  Usage: ``python benchmarks/bench_pipeline.py [--repeat N]``.  Prints the load average before and
after, the cores, and the wall and CPU (user + sys of the children) time of each run.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def run(cache: str, out: str) -> tuple[float, float, str]:
    env = dict(os.environ, PPMC_VERIFY_CACHE_DIR=cache)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ppmc_verify.cli", "report", "--html", os.path.join(out, "r.html"),
                        "--force"], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if p.returncode not in (0, 1):
        raise SystemExit(p.stderr)
    return wall, cpu, p.stderr


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}; cores: {os.cpu_count()}")
    for i in range(args.repeat):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            for label in ("cold", "warm"):
                wall, cpu, err = run(cache, out)
                print(f"\n## run {i + 1}, {label}: wall {wall:.1f} s, CPU (user+sys, all processes) {cpu:.1f} s, "
                      f"load average {os.getloadavg()[0]:.2f}")
                print(err.strip())
    print(f"\nload average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
