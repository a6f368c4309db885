"""Figures of the section "Prescribed performance (DSP rate)" (issue 22): they draw the stage's float views
(:attr:`~ppmc_verify.sampled.performance.PerformanceResult.plot_data`) and compute nothing of the claim.

* :func:`enclosure_figure` -- the transient's enclosure of e at the samples against the envelope -p1(t), p2(t)
  on [0, t_N], log time (the start) and linear time (the end), with one simulated load in W;
* :func:`invariant_figure` -- the invariant ellipsoid E projected on (e, e'), the envelope lines e = -p1,inf,
  p2,inf and the last enclosure's box;
* :func:`replay_figure` -- the counterexample's replay run e(t) against the envelope.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppmc_verify.report import figures as F

ENV = "#444444"
ENC = "#9467bd"
RUN = F.COLOURS["ppmc"]


def _envelope(ax: Any, t: np.ndarray, p1: np.ndarray, p2: np.ndarray, label: bool = True) -> None:
    ax.plot(t, p2, color=ENV, lw=1.0, label=r"envelope $-p_1(t),\ p_2(t)$" if label else None)
    ax.plot(t, -p1, color=ENV, lw=1.0)


def enclosure_figure(enc: dict[str, Any], run: dict[str, Any] | None) -> tuple[str, str]:
    """(svg, png) of the enclosure [e_lo, e_hi] per sample, the envelope and the simulated run over [0, t_N]."""
    t = np.asarray(enc["t"], float)
    lo, hi = np.asarray(enc["e_lo"], float), np.asarray(enc["e_hi"], float)
    p1, p2 = np.asarray(enc["p1"], float), np.asarray(enc["p2"], float)
    tN = float(t[-1])
    fig = F.new_figure(7.0, 3.3)
    ax_log, ax_lin = fig.subplots(1, 2)
    rt = re = None
    if run and run.get("t"):
        rt, re = np.asarray(run["t"], float), np.asarray(run["e"], float)
        keep = rt <= tN
        rt, re = rt[keep], re[keep]
    pos = t > 0
    for ax, log in ((ax_log, True), (ax_lin, False)):
        m = pos if log else np.ones_like(pos)
        ax.fill_between(t[m], lo[m], hi[m], color=ENC, alpha=0.35, lw=0, step="mid")
        ax.plot(t[m], lo[m], color=ENC, lw=1.6, label="enclosure of e (all loads in W)" if log else None)
        ax.plot(t[m], hi[m], color=ENC, lw=1.6)
        _envelope(ax, t[m], p1[m], p2[m], label=log)
        if rt is not None and rt.size:
            rm = rt > 0 if log else np.ones(rt.size, bool)
            ax.plot(rt[rm], re[rm], color=RUN, lw=0.8, ls="--", label="simulated: ramp load in W" if log else None)
        ax.set_xlabel("t [s]" + (" (log)" if log else ""))
    ax_log.set_xscale("log")
    ax_log.set_ylabel("e [rad]")
    ax_log.set_title("from the start (log time)")
    # the end: linear time over the last half, y zoomed to the asymptotic envelope
    t_a = tN / 2
    ax_lin.set_xlim(t_a, tN)
    ax_lin.set_ylim(-1.5 * float(p1[-1]), 1.5 * float(p2[-1]))
    ax_lin.set_title(r"the end, to $t_N$ (zoomed)")
    fig.legend(loc="outside lower center", ncols=2)
    return F.figure_outputs(fig)


def invariant_figure(ell: dict[str, Any], box: list[list[float]] | None) -> tuple[str, str]:
    """(svg, png) of E's projection on (e, e'), the lines e = -p1,inf and e = p2,inf, the last enclosure's box."""
    S = np.asarray(ell["shape"], float)
    L = np.linalg.cholesky(S)  # drawing only: y = L [cos s, sin s] traces {y : y^T S^-1 y = 1}
    s = np.linspace(0.0, 2 * np.pi, 400)
    y = L @ np.vstack([np.cos(s), np.sin(s)])
    p1, p2 = float(ell["p1_inf"]), float(ell["p2_inf"])
    fig = F.new_figure(7.0, 3.2)
    ax = fig.subplots(1, 1)
    ax.fill(y[0], y[1], color=ENC, alpha=0.2, lw=0)
    ax.plot(y[0], y[1], color=ENC, lw=1.2, label=r"invariant ellipsoid $E$ (projection on $(e, e')$)")
    ax.axvline(-p1, color=ENV, lw=1.0, label=r"envelope $e = -p_{1,\infty}$, $e = p_{2,\infty}$")
    ax.axvline(p2, color=ENV, lw=1.0)
    if box is not None:
        (a, b), (c, d) = box
        ax.plot([a, b, b, a, a], [c, c, d, d, c], color=RUN, lw=1.2, label=r"box of the enclosure at $t_N$")
    ymax = float(np.max(np.abs(y[1])))
    ax.set_xlim(-1.3 * p1, 1.3 * p2)
    ax.set_ylim(-1.2 * ymax, 1.2 * ymax)
    ax.set_xlabel("e [rad]")
    ax.set_ylabel("e' [rad/s]")
    fig.legend(loc="outside right center")
    return F.figure_outputs(fig)


def replay_figure(rp: dict[str, Any]) -> tuple[str, str]:
    """(svg, png) of the counterexample's replay: e(t) against -p1(t), p2(t), the exit and t*."""
    t, e = np.asarray(rp["t"], float), np.asarray(rp["e"], float)
    p1, p2 = np.asarray(rp["p1"], float), np.asarray(rp["p2"], float)
    fig = F.new_figure(7.0, 3.4)
    ax_e, ax_z = fig.subplots(1, 2)
    for ax, zoom in ((ax_e, False), (ax_z, True)):
        _envelope(ax, t, p1, p2, label=not zoom)
        ax.plot(t, e, color=RUN, lw=1.0, label="simulated e(t) under the counterexample's load" if not zoom else None)
        if rp.get("t_exit") is not None:
            ax.axvline(float(rp["t_exit"]), color="#ff7f0e", lw=0.9, ls="--",
                       label="first exit (simulated)" if not zoom else None)
        if rp.get("t_star") is not None:
            ax.axvline(float(rp["t_star"]), color="#2ca02c", lw=0.9, ls=":",
                       label=r"$t^*$: proved outside from here" if not zoom else None)
        ax.set_xlabel("t [s]")
    ax_e.set_ylabel("e [rad]")
    ax_e.set_title("the whole run")
    if rp.get("t_exit") is not None:
        te = float(rp["t_exit"])
        i = int(np.searchsorted(t, te))
        i = min(i, t.size - 1)
        scale = 4.0 * float(max(p1[i], p2[i]))
        ax_z.set_ylim(-scale, scale)
        ax_z.set_xlim(max(0.0, te - 0.1), te + 0.1)
    ax_z.set_title("near the first exit")
    fig.legend(loc="outside lower center", ncols=2)
    return F.figure_outputs(fig)


__all__ = ["enclosure_figure", "invariant_figure", "replay_figure"]
