"""The results cache's JSON codec on the simulation stage's entry: arrays packed as base64 against lists of floats.

    python benchmarks/bench_codec.py              # the nine Case I-III runs of the paper's gain set, full length
    python benchmarks/bench_codec.py --scale 0.2  # shorter runs (a quick look)
    python benchmarks/bench_codec.py --repeat 3

The rows the simulation stage caches (ppmc_verify/pipeline/run.py, ``_simulate_group`` over ``_SIM_GROUPS``: nine
runs of 16 traces each and the PPC re-derivation report) are computed once, then written and read back by
:mod:`ppmc_verify.jsoncodec` twice, side by side in the same process: with the shipped packing (arrays of
``PACK_AT`` or more elements as base64 of their little-endian bytes) and with packing switched off (every array a
JSON list of floats, the codec's earlier form: the naive reference).  Both decodings must give every trace bit for
bit (the script exits 1 otherwise).  Prints the text size, and the CPU time (``time.process_time``, best of
``--repeat``) of ``json.dumps(encode(rows))`` and of ``decode(json.loads(text))`` for each, and the ratios.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def _traces(rows: list) -> list[bytes]:
    out = []
    for case, ctrl, res, _ in rows:
        if case != "*" and res is not None:
            out += [getattr(res, n).tobytes() if getattr(res, n) is not None else b"-" for n in res.TRACE_NAMES]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scale", type=float, default=1.0, help="duration scale of the runs (0, 1]")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    from ppmc_verify import jsoncodec as J
    from ppmc_verify.pipeline.run import _SIM_GROUPS, _simulate_group
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset()
    t0 = time.perf_counter()
    rows = [row for pairs in _SIM_GROUPS for row in _simulate_group(gs, pairs, a.scale)]
    print(f"{len(rows)} rows computed in {time.perf_counter() - t0:.1f} s (duration scale {a.scale})")
    want = _traces(rows)
    shipped = J.PACK_AT
    res = {}
    for label, pack in (("packed (shipped)", shipped), ("lists (reference)", 10**18)):
        J.PACK_AT = pack
        try:
            te, text = _best(lambda: json.dumps(J.encode(rows)), a.repeat)
            td, back = _best(lambda: J.decode(json.loads(text)), a.repeat)
        finally:
            J.PACK_AT = shipped
        if _traces(back) != want:
            print(f"{label}: the decoded traces differ from the computed ones")
            return 1
        res[label] = (len(text), te, td)
        print(f"{label:18s} {len(text) / 1e6:7.1f} MB   encode {te:6.2f} s   decode {td:6.2f} s")
    (n1, e1, d1), (n0, e0, d0) = res.values()
    print(f"ratio (reference / shipped): text {n0 / n1:.2f}x, encode {e0 / max(e1, 1e-9):.1f}x, "
          f"decode {d0 / max(d1, 1e-9):.1f}x; every trace identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
