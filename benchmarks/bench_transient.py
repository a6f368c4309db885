"""The exact transient propagation of "Prescribed performance (DSP rate)" (checker/transient.py), against a reference.

    PYTHONPATH=. python benchmarks/bench_transient.py                 # reference = the module at git rev 96164a4
    PYTHONPATH=. python benchmarks/bench_transient.py --against REV   # any other revision
    PYTHONPATH=. python benchmarks/bench_transient.py --repeat 3

The shipped certificate certificates/paper-pmsm-prescribed-performance.json (the paper's gains at 1 kHz, its own
implementation options, 834 steps, order limit 40) is propagated by the checker's ``propagate`` and, side by side in
the same process, by the reference module (``git show REV:ppmc_verify/checker/transient.py``, loaded under another
name: the naive loops of the first version).  Every record of both runs (centre, generators, envelope room, sigma
sum, cells) must be identical -- the speed-up is a rewrite of the same integer arithmetic, not another enclosure --
and the script exits 1 if any differs.  Prints the CPU time (``time.process_time``) of each and the ratio.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CERT = ROOT / "certificates" / "paper-pmsm-prescribed-performance.json"


def _reference(rev: str):
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:ppmc_verify/checker/transient.py"],
                         capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "transient_reference.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("transient_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(mod, tm, params, R) -> tuple[list[dict], float]:
    N, B, K, T = params
    t = time.process_time()
    recs = list(mod.propagate(tm, N, B, K, R, T))
    return recs, time.process_time() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--against", default="96164a4")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    from ppmc_verify.checker import transient
    from ppmc_verify.checker.period import PeriodMap

    doc = json.loads(CERT.read_text())
    blk = doc["sampled"]
    tm = PeriodMap(doc["gainset"], blk["options"])
    R = [Fraction(x) for x in blk["half_widths"]]
    params = transient.parse_params(blk["transient"], len(tm.states))
    ref = _reference(a.against)
    times: dict[str, list[float]] = {"shipped": [], "reference": []}
    same = True
    for _ in range(a.repeat):
        new, tn = _run(transient, tm, params, R)
        old, to = _run(ref, tm, params, R)
        times["shipped"].append(tn)
        times["reference"].append(to)
        same &= new == old
    print(f"{CERT.name}: {len(new)} records, {params[0]} steps, order limit {params[2]}, {params[1]} bits; "
          f"records identical: {same}")
    for k, v in times.items():
        print(f"  {k:9s} CPU " + " / ".join(f"{x:.2f} s" for x in v))
    print(f"  ratio reference / shipped: {min(times['reference']) / min(times['shipped']):.2f}x "
          f"(reference = git {a.against})")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
