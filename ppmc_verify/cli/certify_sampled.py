"""`ppmc-verify certify --sampled`: the sampled-data verdict (issue 12) on the command line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from ._app import console, kv_table, output_stem, print_json, progress, show_progress


def run_sampled(gs: Any, *, output: Path | None, rate: float | None, velocity: str | None, delay: float | None,
                observer_discretisation: str | None, nominal_inertia: bool, critical: bool, force: bool,
                json_output: bool, pwa_out: Path | None = None, gate: list[str] | None = None,
                margins: bool = True) -> None:
    """Analyse, write the certificate (holds) or the replay scenario (fails), print; exit 0 iff every gated claim
    holds (``gate``: design = Prescribed performance (DSP rate), the default; all; or a claim name), else 1."""
    from ppmc_verify.certificate.document import Certificate
    from ppmc_verify.fileio import atomic_write, check_writable
    from ppmc_verify.verdicts import exit_code
    from ppmc_verify.sampled.analysis import analyse_sampled
    from ppmc_verify.sampled.critical_rate import with_critical_rate
    from ppmc_verify.sampled.performance import CLAIM as PERF, analyse_performance
    from ppmc_verify.status import combine
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.verdicts import SAMPLED_STABILITY, resolve_gates

    gates = resolve_gates(gate, (PERF, SAMPLED_STABILITY))
    opts = options_for(gs, rate=rate, velocity=velocity, delay=delay, observer_discretisation=observer_discretisation,
                       inertia_mismatch=False if nominal_inertia else None)
    stem = f"{output_stem(gs.name, gs.sha256())}-sampled"
    cert_path = output if output is not None else Path("certificates") / f"{stem}.json"
    scn_path = cert_path.with_name(cert_path.stem + "-orbit.toml")
    perf_path = cert_path.with_name(cert_path.stem + "-envelope-violation.toml")
    perf_cert_path = cert_path.with_name(cert_path.stem + "-performance.json")
    check_writable([cert_path, scn_path, perf_path, perf_cert_path] + ([pwa_out] if pwa_out is not None else []), force=force)  # before any work
    with progress(show_progress(json_output), "certify --sampled", total=1) as advance:
        advance(0, "map, discrete-time synthesis, counterexample search" + (", critical rate" if critical else ""))
        perf = analyse_performance(gs, opts, toml_name=f"{gs.name}-envelope-violation", margins=margins)
        res = analyse_sampled(gs, opts)
        if critical:
            res = with_critical_rate(gs, opts, res)
        advance(1)
    written = []
    if pwa_out is not None:
        import json

        from ppmc_verify.sampled.pwa import build_sampled_pwa

        written.append(str(atomic_write(pwa_out, json.dumps(build_sampled_pwa(gs, opts).to_pwa_dict(), indent=1),
                                        force=force)))
    if res.certificate is not None:
        written.append(str(Certificate(res.certificate).write(cert_path, force=force)))
    cx = res.counterexample
    if cx is not None and cx.get("replay", {}).get("scenario_toml"):
        changes = cx["replay"]["gainset_changes"]
        head = (f"# replay of a verified {cx['kind']} of the sampled loop (ppmc-verify certify --sampled)\n"
                "# run it with the gain set changed by: " + ", ".join(f"{k} = {v!r}" for k, v in changes.items()) + "\n")
        written.append(str(atomic_write(scn_path, head + cx["replay"]["scenario_toml"], force=force)))
    perf_file = None
    if perf.scenario_toml is not None:
        from ppmc_verify.theory.implementation import gainset_changes

        changes = {k: v for k, v in gainset_changes(opts).items() if k != "reference.amplitude"}
        head = ("# replay of a verified envelope violation of the loop as it runs (ppmc-verify certify --sampled)\n"
                "# the gain set changed by: " + ", ".join(f"{k} = {v!r}" for k, v in changes.items()) + "\n")
        perf_file = str(atomic_write(perf_path, head + perf.scenario_toml, force=force))
        written.append(perf_file)
    perf_cert_file = None
    if perf.certificate_document is not None:  # the checked partial proof (robust invariant set), for check-cert
        perf_cert_file = str(Certificate(perf.certificate_document).write(perf_cert_path, force=force))
        written.append(perf_cert_file)
    from ppmc_verify.verdicts import performance as performance_claim

    perf_status = performance_claim(perf).status  # the claim's rule on the evidence, as the report applies it
    statuses = {PERF: perf_status, SAMPLED_STABILITY: res.status}
    gated = combine([statuses[c] for c in gates])
    if json_output:
        block = res.to_dict()
        if block["critical_rate_hz"] is None:
            block["critical_rate_hz"] = {"certified_from": None, "refuted_up_to": None, "computed": False}
        pblock = {**perf.to_dict(replay_path=perf_file), "verdict": perf_status.value}
        if perf_cert_file is not None:
            pblock["certificate"]["file"] = perf_cert_file
        print_json({"verdict": gated.value, "sampled": {"verdict": pblock["verdict"], "performance": pblock, "stability": block,
                                "options": block["options"], "gate": {"claims": list(gates), "verdict": gated.value}},
                    "files": written})
        raise typer.Exit(exit_code(gated))
    rows = [["options", res.label], ["verdict", res.verdict], ["evidence", res.message]]
    if res.roa_level is not None:
        rows.append(["region of attraction", f"V <= {res.roa_level:.4g} inside the box "
                     + ", ".join(f"|{k}| <= {v:.4g}" for k, v in (res.domain or {}).items())])
    if cx is not None:
        per = "" if cx["period"] is None else f", period {cx['period']}"
        rows.append(["counterexample", f"{cx['kind']}{per}: {' -> '.join(cx['cells'])}"])
        rows.append(["replay in simulate", "reproduced" if cx["replay"].get("replayed") else
                     str(cx["replay"].get("reason", "not reproduced"))])
    for m in res.mode_radii:
        rows.append([f"{m['mode']} mode spectral radius (information)", f"{m['spectral_radius']:.4f}; threshold "
                     + ("none found" if m["critical_rate_hz"] is None else f"{m['critical_rate_hz']:.4g} Hz")])
    if res.critical_rate is not None:
        cr = res.critical_rate
        rows.append(["critical rate", f"certified from {cr.certified_from} Hz, refuted up to {cr.refuted_up_to} Hz "
                     f"({len(cr.evaluations)} evaluations)"])
    kv_table(console, f"{SAMPLED_STABILITY}: {gs.name}", ["item", "value"], rows)
    a = perf.authority
    prow = [["verdict", perf_status.value], ["reason", perf.reason],
            ["actuator authority", f"{'holds' if a.holds else 'fails'}: {a.message}"],
            ["horizon", f"{perf.horizon_s:.4g} s"]]
    if perf.counterexample is not None:
        pc = perf.counterexample
        prow.append(["counterexample", f"load [t, T_L] = {pc['load_profile_exact']}; outside from t* = "
                     f"{pc['t_star']:.6g} s; simulated exit t = {pc['t_exit']} s, e = {pc['e_exit']}"])
    kv_table(console, f"{PERF}: {gs.name}", ["item", "value"], prow)
    for f in written:
        console.print(f"wrote {f}", markup=False)
    console.print(f"{PERF}: {perf_status.value} -- {perf.reason}", markup=False, soft_wrap=True)
    console.print(f"{SAMPLED_STABILITY}: {res.verdict} -- {res.message}", markup=False, soft_wrap=True)
    console.print(f"overall: {gated.value} (gated by: {', '.join(gates)})", markup=False)
    raise typer.Exit(exit_code(gated))
