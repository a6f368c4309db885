"""Benchmark: the full report of the paper's configuration (issue 6; target < 30 s on 2 cores).

Each measurement runs in a fresh interpreter (cold: imports, sympy derivations, cvxpy
compilation included), like ``ppmc-verify report``.  Side by side:

* tool: ``build_report()`` (default: stages in sequence), ``render_pdf`` of the print HTML
  with raster (PNG) figures;
* naive reference: the same, but the PDF rendered from the screen HTML with its inline-SVG
  figures (what a plain ``HTML(string=html).write_pdf()`` does);
* alternative: ``build_report(parallel=True)`` (simulations and validation in two forked
  workers overlapping the other stages).

Usage: ``python benchmarks/bench_report.py [--repeat N]``.  Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from ppmc_verify.report import build_report, render_html, render_pdf
t_import = time.perf_counter() - t0
parallel = sys.argv[1] == "parallel"
svg_pdf = sys.argv[2] == "svg"
t = time.perf_counter(); m = build_report(parallel=parallel); t_build = time.perf_counter() - t
t = time.perf_counter(); html = render_html(m); t_html = time.perf_counter() - t
t = time.perf_counter()
if svg_pdf:
    pdf = render_pdf(m, html)      # the screen HTML with inline SVG figures
else:
    pdf = render_pdf(m)            # the print HTML with PNG figures
t_pdf = time.perf_counter() - t
print(json.dumps({"import": t_import, "build": t_build, "html": t_html, "pdf": t_pdf,
                  "total": time.perf_counter() - t0, "stages": [[s.name, s.outcome, s.seconds] for s in m.stages],
                  "verdicts": [[v.name, v.status.value] for v in m.verdicts], "html_bytes": len(html), "pdf_bytes": len(pdf)}))
"""


def run(mode: str, pdf: str) -> dict:
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, mode, pdf], capture_output=True, text=True, check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["wall"] = time.perf_counter() - t
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    configs = {"tool": ("serial", "png"), "naive": ("serial", "svg"), "parallel": ("parallel", "png")}
    rows: dict[str, list[dict]] = {k: [] for k in configs}
    for _ in range(args.repeat):
        for k, (mode, pdf) in configs.items():  # interleaved, so load changes hit all alike
            rows[k].append(run(mode, pdf))
    fields = ("wall", "import", "build", "html", "pdf")
    med = {k: {f: statistics.median(r[f] for r in v) for f in fields} for k, v in rows.items()}
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"load average at the end: {load:.2f}; cores: {os.cpu_count()}; repeats: {args.repeat} (medians)\n")
    print("| what | tool (serial stages, PNG figures in the PDF) | naive: PDF with inline-SVG figures | ratio | parallel=True | ratio |")
    print("|---|---|---|---|---|---|")
    for f, label in (("wall", "whole report, fresh process (wall)"), ("import", "imports"), ("build", "build_report (all stages)"),
                     ("html", "render_html"), ("pdf", "render_pdf")):
        a, b, c = med["tool"][f], med["naive"][f], med["parallel"][f]
        print(f"| {label} | {a:.2f} s | {b:.2f} s | {b / a:.2f} x | {c:.2f} s | {c / a:.2f} x |")
    print("\nStage times of the tool (median over repeats):\n")
    print("| stage | seconds |")
    print("|---|---|")
    names = [s[0] for s in rows["tool"][0]["stages"]]
    for j, name in enumerate(names):
        print(f"| {name} | {statistics.median(r['stages'][j][2] for r in rows['tool']):.2f} |")
    print("\nverdicts:", rows["tool"][-1]["verdicts"])
    print("verdicts equal across configurations:", all(r["verdicts"] == rows["tool"][-1]["verdicts"] for v in rows.values() for r in v))
    print(f"HTML {rows['tool'][-1]['html_bytes'] / 1e6:.2f} MB, PDF {rows['tool'][-1]['pdf_bytes'] / 1e6:.2f} MB "
          f"(naive PDF {rows['naive'][-1]['pdf_bytes'] / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
