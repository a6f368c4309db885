"""Robustness campaigns: binomial intervals, the summary of a table, a small real campaign, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from scipy.stats import beta, norm
from typer.testing import CliRunner

from ppmc_verify.sweep import campaign as C
from ppmc_verify import sweep as S
from ppmc_verify.sweep import evaluators as EV
from ppmc_verify.cli import app
from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import default_gainset


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (17, 400), (1, 1)])
def test_clopper_pearson_matches_beta_quantiles(k, n):
    lo, hi = C.proportion_interval(k, n, confidence=0.95, method="exact")
    # Clopper-Pearson: the alpha/2 and 1 - alpha/2 quantiles of Beta(k, n-k+1) and Beta(k+1, n-k)
    ref_lo = 0.0 if k == 0 else beta.ppf(0.025, k, n - k + 1)
    ref_hi = 1.0 if k == n else beta.ppf(0.975, k + 1, n - k)
    assert lo == pytest.approx(ref_lo, abs=1e-12) and hi == pytest.approx(ref_hi, abs=1e-12)


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (17, 400)])
def test_wilson_matches_formula(k, n):
    lo, hi = C.proportion_interval(k, n, confidence=0.9, method="wilson")
    z = norm.ppf(0.95)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert lo == pytest.approx(centre - half, abs=1e-12) and hi == pytest.approx(centre + half, abs=1e-12)


CAMPAIGN = """
name = "camp"
compute = ["simulation"]
seed = 5
samples = 3
[axes]
velocity = { list = ["encoder", "backward_difference"] }
"plant.inertia_error" = { uniform = [-0.5, 0.5] }
"scenario.load_amplitude" = { uniform = [0.0, 1.2] }
"scenario.load_frequency" = { loguniform = [0.5, 5] }
"scenario.theta0" = { uniform = [3.5, 5.5] }
[simulation]
case = "I"
duration = 1.5
[campaign]
metric = "max_violation"
confidence = 0.9
"""


def _table(rows, spec):
    cols = S.columns_of(spec)
    return S.SweepTable(cols, tuple(tuple(r.get(c) for c in cols) for r in rows))


def test_summary_of_a_constructed_table():
    spec = S.loads_sweep_spec(CAMPAIGN)
    vals = [0.0, 0.2, 0.0, 0.0, 0.0, 0.7]
    rows = []
    for pid, v in enumerate(vals):
        p = S.point_values(spec, pid)
        r = {"point_id": pid, "status": "ok", "message": "", "sim.max_violation": v, **dict(zip(spec.keys, p))}
        rows.append(r)
    rows.append({**rows[0], "point_id": 6, "status": "invalid", "sim.max_violation": None})
    res = C.summarise_campaign(_table(rows, spec), spec)
    assert (res.overall.k, res.overall.n) == (2, 6) and res.overall.probability == pytest.approx(2 / 6)
    assert (res.overall.low, res.overall.high) == C.proportion_interval(2, 6, confidence=0.9)
    assert [(g.group["implementation.velocity"], g.k, g.n) for g in res.groups] == [
        ("backward_difference", 1, 3),
        ("encoder", 1, 3),
    ]
    assert res.worst["point_id"] == 5 and res.worst["value"] == 0.7
    assert res.worst["parameters"] == dict(zip(spec.keys, S.point_values(spec, 5)))
    assert res.n_invalid == 1 and not res.success and "2/6" in res.message


def test_small_campaign_counts_equal_direct_simulations(tmp_path):
    from ppmc_verify.sim.scenarios import BUILTIN_CASES, LoadProfile
    from ppmc_verify.sim.simulate import simulate

    spec = S.loads_sweep_spec(CAMPAIGN)
    res = S.run_sweep(spec, out=tmp_path / "c.csv")
    assert res.complete and res.n_ok == 6
    summary = C.summarise_campaign(res.table, spec)
    gs = default_gainset()
    k, worst = 0, (-1.0, None)
    for pid in range(spec.n_points):
        vel, ie, A, f, th0 = S.point_values(spec, pid)
        g = gs.with_updates(**{"implementation.velocity": vel, "plant.inertia_error": ie})
        scn = dataclasses.replace(
            BUILTIN_CASES["I"], load=LoadProfile(starts=(0.0,), texts=(f"0.1 + {A!r}*sin(2*pi*{f!r}*t)",)), theta0=th0
        )
        mv = simulate(g, scn, "ppmc", duration=1.5).metrics.max_violation
        k += mv > 0
        if mv > worst[0]:
            worst = (mv, pid)
    assert summary.overall.k == k and summary.overall.n == 6
    assert summary.worst["point_id"] == worst[1] and summary.worst["value"] == pytest.approx(worst[0], rel=1e-12)


def test_campaign_spec_errors():
    with pytest.raises(InputError, match="campaign.confidence = 1.5"):
        S.loads_sweep_spec(CAMPAIGN.replace("confidence = 0.9", "confidence = 1.5"))
    with pytest.raises(InputError, match="campaign.method"):
        S.loads_sweep_spec(CAMPAIGN + 'method = "bayes"\n')
    with pytest.raises(InputError, match="needs \"simulation\""):
        S.loads_sweep_spec(CAMPAIGN.replace('compute = ["simulation"]', 'compute = ["conditions"]').replace('"scenario.', '#'))
    spec = S.loads_sweep_spec(CAMPAIGN.replace('metric = "max_violation"', 'metric = "nope"'))
    with pytest.raises(InputError, match="campaign.metric = 'nope'"):
        C.summarise_campaign(_table([], spec), spec)


def test_default_campaign_spec_is_inside_the_envelope():
    gs = default_gainset()
    spec = C.default_campaign_spec(gs, samples=4)
    assert spec.n_points == 8 and spec.campaign is not None
    th = next(a for a in spec.axes if a.key == "scenario.theta0")
    # theta_d(0) = 1.5 pi; e(0) in [-p1(0)/2, p2(0)/2] with p1(0) = 2 pi + 0.1, p2(0) = 0.4 pi + 0.1
    assert th.low == pytest.approx(1.5 * math.pi - (2 * math.pi + 0.1) / 2)
    assert th.high == pytest.approx(1.5 * math.pi + (0.4 * math.pi + 0.1) / 2)


def test_cli_default_campaign_json(tmp_path):
    out = tmp_path / "camp.csv"
    r = CliRunner().invoke(app, ["sweep", "--campaign", "--samples", "2", "--out", str(out), "--workers", "1", "--json"])
    assert r.exit_code == 0, r.stderr
    data = json.loads(r.stdout)
    c = data["campaign"]
    assert data["n_points"] == 4 and c["overall"]["n"] + c["n_error"] + c["n_invalid"] == 4
    assert 0.0 <= c["overall"]["ci_low"] <= c["overall"]["ci_high"] <= 1.0
    assert {g["group"]["implementation.velocity"] for g in c["groups"]} == {"encoder", "backward-difference"}
    r = CliRunner().invoke(app, ["sweep", "--campaign", "--samples", "0"])
    assert r.exit_code == 2 and "--samples = 0" in r.stderr


def test_min_envelope_margin_by_hand():
    import numpy as np

    p1 = np.full(5, 1.0)
    p2 = np.full(5, 0.5)
    # starts outside (e = -2 < -p1), enters at k = 1; the margins afterwards are 0.5, 0.1, 0.3, 0.4
    e = np.array([-2.0, -0.5, 0.4, -0.7, 0.1])
    assert EV.min_envelope_margin(e, p1, p2) == pytest.approx(0.1)
    e2 = np.array([0.0, 0.0, 0.7, 0.0, np.nan])  # leaves by 0.2 at k = 2; a diverged tail is ignored
    assert EV.min_envelope_margin(e2, p1, p2) == pytest.approx(-0.2)


def test_cli_campaign_spec_text_output(tmp_path):
    spec = tmp_path / "camp.toml"
    spec.write_text(CAMPAIGN)
    r = CliRunner().invoke(app, ["sweep", str(spec), "--out", str(tmp_path / "c.csv"), "--workers", "1"])
    assert r.exit_code == 0, r.stderr
    assert "Clopper-Pearson interval" in r.stdout and "worst case: point" in r.stdout
    assert "implementation.velocity=encoder:" in r.stdout
    r = CliRunner().invoke(app, ["sweep", str(spec), "--campaign", "--samples", "3"])
    assert r.exit_code == 2 and "--samples/--seed only apply" in r.stderr
