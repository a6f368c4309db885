"""`ppmc-verify certify` (synthesise and export a certificate of (29)) and `ppmc-verify check-cert` (exact check)."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from ._app import (EXIT_FAIL, EXIT_INPUT, EXIT_OK, FORCE_OPT, GAINSET_ARG, JSON_OPT, app, console, edge, kv_table, load,
                   output_stem, print_json, progress, show_progress)


class CertVariant(str, Enum):
    auto = "auto"
    restricted_jr = "restricted-jr"
    restricted_pd = "restricted-pd"
    literal = "literal"
    common = "common"
    nonneg = "nonneg"
    pd = "pd"


def _default_output(name: str, sha256: str) -> Path:
    # certificates/<name>-<hash>.json: never a certificate the repository ships, never another gain set's
    return Path("certificates") / f"{output_stem(name, sha256)}.json"


@app.command()
@edge
def certify(
    gainset: Path | None = GAINSET_ARG,
    output: Path | None = typer.Option(None, "-o", "--output", help="Certificate file; default certificates/<name>-<hash>.json (hash: 8 hex digits of the "
                                          "gain set's SHA-256); the .mat goes beside it."),
    variant: CertVariant = typer.Option(
        CertVariant.auto, "--variant",
        help="restricted-jr | restricted-pd | literal | common | auto (first certified of restricted-jr, "
        "restricted-pd, literal, common); with --pwa: nonneg | pd | common | auto.",
    ),
    pwa: Path | None = typer.Option(None, "--pwa", help="Certify a PWA system from a ppmc-verify/pwa JSON file instead."),
    mat: bool = typer.Option(False, "--mat", help="Also write FILE.mat for MATLAB/Octave: the LMI matrices under the paper's names, original and "
                             "scaled coordinates, gain set, margins, a readme; check it with the shipped ppmc_check_cert.m."),
    validate: bool = typer.Option(
        True, "--validate/--no-validate",
        help="Validate the certificate by simulating the PMSM (Cases I-III and an initial-state spread) and "
        "record the outcome in its 'validation' block.",
    ),
    sampled: bool = typer.Option(
        False, "--sampled", help="Certify the sampled-data loop as it runs at the DSP rate (discrete-time PWQ "
        "certificate checked exactly, or a verified counterexample); see docs/sampled-data.md."),
    rate: float | None = typer.Option(None, "--rate", help="--sampled: sample rate [Hz] (default: the gain set's).",
                                      show_default=False),
    velocity: str | None = typer.Option(None, "--velocity", help="--sampled: exact | backward-difference (default: "
                                        "the gain set's; encoder counts as backward-difference).", show_default=False),
    delay: float | None = typer.Option(None, "--delay", help="--sampled: computation delay as a fraction of a "
                                       "sample, 0..1 (default: the gain set's).", show_default=False),
    observer_discretisation: str | None = typer.Option(
        None, "--observer-discretisation", help="--sampled: euler | exact-hold | tustin (default: the gain set's).",
        show_default=False),
    nominal_inertia: bool = typer.Option(False, "--nominal-inertia", help="--sampled: simulate the plant with the "
                                         "nominal inertia (inertia mismatch off)."),
    critical: bool = typer.Option(False, "--critical-rate", help="--sampled: also bracket the critical sample rate by "
                                  "bisection (certified_from, refuted_up_to; about a minute)."),
    pwa_out: Path | None = typer.Option(None, "--pwa-out", help="--sampled: also write the sampled loop's discrete "
                                        "PWA map (ppmc-verify/pwa with time = discrete).", show_default=False),
    gate: list[str] = typer.Option([], "--gate", metavar="CLAIM", help="--sampled: exit 0 iff every gated claim holds "
                                   "(repeatable): design (default: Prescribed performance (DSP rate)), all (with "
                                   "Sampled stability (at rest)) or a claim name."),
    margins: bool = typer.Option(True, "--margins/--no-margins", help="--sampled: bracket the design verdict's "
                                 "margins (rate, disturbance scale, delay; the slowest part); --no-margins leaves "
                                 "them out (JSON margins {})."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Neither read nor write the results cache (the "
                                  "validation by simulation is run afresh; `ppmc-verify cache clear` empties it)."),
    force: bool = FORCE_OPT,
    json_output: bool = JSON_OPT,
) -> None:
    """Synthesise a piecewise quadratic Lyapunov function (29), export it, and check it exactly.

    With --sampled: the sampled-data loop at the DSP rate instead: the design verdict "Prescribed
    performance (DSP rate)" (docs/prescribed-performance.md) and "Sampled stability (at rest)"
    (holds: a discrete-time certificate passed the exact check; fails: a verified counterexample,
    replayable in simulate; else not established); the exit code follows --gate (default design).

    Every PPMC certificate is then validated by simulation on the loop it certifies, the
    continuous-time loop (27) (unless --no-validate; every sample judged or counted outside
    its hypotheses, see docs/simulation.md); the outcome is stored in the file and shown, but
    does not change the exit code, which certifies the LMIs only.  Exit 0: certified (found and passed the exact check);
    1: not certified; 2: bad input.
    """
    from ppmc_verify.certificate.matlab import write_mat
    from ppmc_verify.fileio import check_writable
    from ppmc_verify.theory.pwa import load_pwa
    from ppmc_verify.pipeline.certify import certify as run
    from ppmc_verify.verdicts import ADMISSIBLE
    from ppmc_verify.verdicts import certificate as certificate_verdict, exit_code

    if pwa is not None and gainset is not None:
        raise typer.BadParameter("give either a GAINSET or --pwa, not both")
    if sampled:
        if pwa is not None:
            raise typer.BadParameter("--sampled certifies the PMSM loop of a gain set, not a --pwa system")
        from ppmc_verify.cli.certify_sampled import run_sampled

        run_sampled(load(gainset), output=output, rate=rate, velocity=velocity, delay=delay,
                    observer_discretisation=observer_discretisation, nominal_inertia=nominal_inertia,
                    critical=critical, force=force, json_output=json_output, pwa_out=pwa_out, gate=gate,
                    margins=margins)  # exits
    elif any(v is not None for v in (rate, velocity, delay, observer_discretisation, pwa_out)) or nominal_inertia \
            or critical or gate:
        raise typer.BadParameter("--rate, --velocity, --delay, --observer-discretisation, --nominal-inertia, "
                                 "--critical-rate, --pwa-out and --gate need --sampled")
    system = load_pwa(pwa) if pwa is not None else None
    gs = None if system is not None else load(gainset)
    name = system.name if system is not None else gs.name
    if output is None:
        import hashlib

        sha = gs.sha256() if gs is not None else hashlib.sha256(pwa.read_bytes()).hexdigest()
        out = _default_output(name, sha)
    else:
        out = output
    mat_path = out.with_suffix(".mat")
    check_writable([out] + ([mat_path] if mat else []), force=force)  # refuse before any work
    stages = ["LMI synthesis (29) and exact check"] + (["validation by simulation"] if validate and system is None else [])
    stages += ["writing"]
    written = []
    validation = None
    with progress(show_progress(json_output), "certify", total=len(stages)) as advance:
        advance(0, stages[0])
        outcome = run(gs, variant=variant.value, pwa=system)
        # the Certificate verdict (ppmc_verify.verdicts): for a gain set only an admissible variant of (29) counts
        verdict = certificate_verdict(outcome, admissible=None if system is not None else ADMISSIBLE)
        if outcome.certificate is not None and outcome.success:
            certificate = outcome.certificate
            if validate and system is None:
                advance(1, "validation by simulation")
                from ppmc_verify.pipeline.run import validate_continuous

                # the loop (27) it certifies, in two workers; a previous run's validation of this very certificate
                # (the report's too) is taken from the results cache
                validation = validate_continuous(certificate, gs, cache=not no_cache)
                certificate = certificate.with_validation(validation.to_dict())
            advance(1, "writing")
            written.append(str(certificate.write(out, force=force)))
            if mat:
                written.append(str(write_mat(certificate, mat_path, force=force)))
        advance(1)
    if json_output:
        print_json({
            "certified": verdict.holds,
            "verdict": verdict.to_dict(),
            "status": outcome.status.value,
            "message": outcome.message,
            "variant": outcome.variant,
            "files": written,
            "variants": {v: {"status": r.status.value, "message": r.message, "margin": r.margin,
                             "structural_direction": r.structural_direction,
                             "dual_certificate": None if r.infeasibility is None else {
                                 "float_residual": r.infeasibility.get("residual"),
                                 "exact": bool((r.infeasibility.get("exact") or {}).get("verified"))}}
                         for v, r in outcome.results.items()},
            "check": outcome.check.to_dict() if outcome.check is not None else None,
            "ultimate_bound": None if outcome.certificate is None else outcome.certificate.data.get("ultimate_bound"),
            "condition_28": None if outcome.certificate is None else outcome.certificate.data.get("condition_28"),
            "validation": None if validation is None else {
                k: v for k, v in validation.to_dict().items() if k != "runs"},
        })
        raise typer.Exit(exit_code(verdict))
    kv_table(console, f"LMI (29) synthesis for {name}", ["variant", "status", "margin", "detail"],
             [[v, r.status.value, "-" if r.margin is None else f"{r.margin:.3g}", r.message]
              for v, r in outcome.results.items()])
    console.print(outcome.message, markup=False)
    console.print(f"Certificate: {verdict.status.value} -- {verdict.reason}", markup=False, soft_wrap=True)
    if outcome.certificate is not None and outcome.success:
        ub = outcome.certificate.data.get("ultimate_bound") or {}
        if "e_bound_rad" in ub:
            console.print(f"ultimate bound |e| <= {ub['e_bound_rad']:.4g} rad (Appendix's own bound: "
                          f"{ub['appendix_e_bound_rad']:.4g} rad) for eps_inf = {ub['eps_inf']:.4g} rad/s^2", markup=False)
        c28 = outcome.certificate.data.get("condition_28") or {}
        if c28.get("evaluated"):
            console.print(f"condition (28): {'holds' if c28['holds'] else 'FAILS'} -- the certificate covers (29) only; "
                          "Theorem 2 also needs (28)", markup=False)
        if validation is not None:
            _print_validation(validation.to_dict())
        for f in written:
            console.print(f"wrote {f}", markup=False)
        if mat:
            from ppmc_verify.certificate.matlab import check_script_path

            console.print(f"MATLAB/Octave check of the .mat: ppmc_check_cert('{mat_path.name}') with {check_script_path()}",
                          markup=False)
    raise typer.Exit(exit_code(verdict))


def _print_validation(block: dict) -> None:
    frac, mini = block.get("judged_fraction"), block.get("min_judged_fraction")
    counts = "" if frac is None else (
        f", {block.get('judged')} samples judged, {block.get('samples_outside_hypotheses')} outside the hypotheses, "
        f"judged fraction {frac:.1%} (minimum {mini:.0%})" if isinstance(frac, (int, float)) and
        isinstance(mini, (int, float)) else "")
    loop = f"{block['loop']} loop, " if isinstance(block.get("loop"), str) else ""
    console.print(
        f"validation by simulation: {block.get('status')} -- {block.get('message')} "
        f"({loop}{block.get('n_runs')} runs, {block.get('n_disagreements')} disagreements{counts})",
        markup=False, soft_wrap=True,
    )


@app.command("check-cert")
def check_cert(
    file: Path = typer.Argument(..., help="Certificate JSON file, or a verdicts bundle (<name>.verdicts.json).",
                                show_default=False),
    gainset_file: Path | None = typer.Option(
        None, "--gainset", help="Require the certificate to be for exactly this gain set (TOML); else exit 1.",
        show_default=False),
    pwa_file: Path | None = typer.Option(
        None, "--pwa", help="Require the certificate to be for exactly this PWA system (JSON); else exit 1.",
        show_default=False),
    simulate: bool = typer.Option(
        False, "--simulate", help="Also re-run the validation by simulation: every sample judged against this "
        "certificate or counted as outside its hypotheses; a contradiction (replayable run) makes the exit code 1. "
        "It uses the ultimate bound recomputed from the verified variables, never the stored one."
    ),
    continuous: bool = typer.Option(
        False, "--continuous", help="--simulate: continuous-time runs. The default is the loop the certificate "
        "certifies: continuous time for a PPMC certificate (kind ppmc, LMIs (29)), so --continuous only states it; "
        "the sampled loop of its options for a discrete-time certificate (kind sampled), for which --continuous is "
        "refused (exit 2): that certificate says nothing about the continuous loop."
    ),
    json_output: bool = JSON_OPT,
) -> None:
    """Exact, independent check of a certificate (no solver; matrices re-derived from the file).

    The verdict line names what was checked: the gains (or the system) and the SHA-256.  With
    --gainset / --pwa the certificate must be for exactly that input.  The stored validation
    block (simulation evidence) is shown labelled "stored, not re-checked"; with --simulate the
    certificate is judged on the loop it certifies (kind ppmc: continuous time; kind sampled:
    its options' sampled loop) and a contradiction (a replayable run) makes the exit code 1.  Exit 0: valid; 1: invalid
    (names the first failing check); 2: unreadable, malformed or beyond the documented limits.
    """
    from ppmc_verify.errors import PpmcError
    from ppmc_verify.pipeline.recheck import recheck

    if gainset_file is not None and pwa_file is not None:
        raise typer.BadParameter("give --gainset or --pwa, not both")
    try:
        out = recheck(file, gainset_file=gainset_file, pwa_file=pwa_file, simulate=simulate, continuous=continuous)
    except PpmcError as exc:
        from ._app import err_console, error_object, shorten

        line = shorten(str(exc))
        if json_output:
            print_json({"valid": False, "verdict": "malformed", "status": "not established", "message": str(exc),
                        **error_object(exc, line, EXIT_INPUT)})
        err_console.print(f"error: {line}", markup=False, soft_wrap=True)  # the one line, as every command
        raise typer.Exit(EXIT_INPUT) from None
    code = EXIT_OK if out.valid else EXIT_FAIL
    if json_output:
        print_json(out.blocks)
        raise typer.Exit(code)
    if out.kind == "verdicts":
        _print_conditions(out.conditions, out.theorems)
        for p in out.problems:
            console.print(f"FAIL {p}", markup=False, soft_wrap=True)
        console.print(out.message, markup=False, soft_wrap=True)
        raise typer.Exit(code)
    res = out.check
    if out.conditions_error is not None:
        console.print(out.conditions_error, markup=False)
    for c in res.checks:
        mark = "ok  " if c.passed else "FAIL"
        console.print(f"{mark} {c.name}: {c.detail}", markup=False, soft_wrap=True)
    for note in res.notes:
        console.print(f"note: {note}", markup=False, soft_wrap=True)
    if res.success:
        console.print(f"valid covers: {res.covers}", markup=False, soft_wrap=True)
    if out.stored_validation is not None:
        console.print("validation by simulation (stored, not re-checked):", markup=False)
        _print_validation(out.stored_validation)
    elif res.success:
        console.print("no validation block stored (certify --no-validate, or a PWA certificate)", markup=False)
    if out.rerun is not None:
        console.print("validation by simulation, re-run now:", markup=False)
        _print_validation(out.rerun)
    if out.conditions is not None and out.theorems is not None:
        _print_conditions(out.conditions, out.theorems)
    console.print(out.message, markup=False, soft_wrap=True)  # the verdict is the last line
    raise typer.Exit(code)


def _print_conditions(cond, theorems) -> None:  # noqa: ANN001 - checker types, imported lazily
    console.print("gain conditions, decided by the checker (exact rationals, enclosed exponentials):", markup=False)
    for r in cond.rows:
        console.print(f"  {r.proof:<15} {r.key}: {r.name} -- {r.detail}", markup=False, soft_wrap=True)
    for t in theorems:
        console.print(f"  {t['proof']:<15} {t['claim']}", markup=False, soft_wrap=True)
