"""The re-check stage behind ``ppmc-verify check-cert``: a written file judged again, from the file alone.

For a certificate (kinds ppmc, pwa, sampled; :mod:`ppmc_verify.certificate.kinds`):

1. the trusted checker's exact check (:func:`ppmc_verify.checker.dispatch.check_certificate`);
2. with ``gainset_file`` / ``pwa_file``: the binding -- the certificate must be for exactly that
   input (:func:`ppmc_verify.checker.dispatch.bind`, the checker's public entry point);
3. for kind ppmc: the gain conditions (17), (28) decided by the checker itself and the theorem
   rows they give (:mod:`ppmc_verify.checker.conditions`);
4. with ``simulate``: the validation by simulation re-run on the loop the certificate certifies
   (kind ppmc: the continuous loop (27) with the ultimate bound recomputed from the verified
   variables, :func:`verified_for_simulation`; kind sampled: the sampled loop of its own options).

For a verdicts bundle: every stored verdict recomputed by the checker, and the embedded
certificate checked (:func:`recheck_bundle`).

The verdict: valid (exit 0) only when the exact check (and the binding) passed and a re-run
simulation found no contradiction; else invalid (exit 1).  A file that cannot be read, is
malformed or asks for a refused combination raises :class:`~ppmc_verify.errors.PpmcError`
(the command's exit 2).  The command only parses its arguments and renders this result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ppmc_verify.certificate.kinds import KINDS, FileKind, read_file
from ppmc_verify.errors import CertificateFormatError, InputError
from ppmc_verify.status import DISAGREES, Status

__all__ = ["RecheckResult", "recheck", "recheck_bundle", "simulate_certificate", "verified_for_simulation"]


@dataclass(frozen=True, kw_only=True)
class RecheckResult:
    """The outcome of re-checking one file.

    Attributes
    ----------
    verdict : "valid" or "invalid" (the words of the check-cert contract).
    status : HOLDS (valid) or FAILS (invalid).
    message : the verdict line: what was checked (gains or system) and its SHA-256.
    blocks : the ``check-cert --json`` document (``verdict`` at the top level).
    kind : the file's kind (:data:`ppmc_verify.certificate.kinds.KINDS`), None if unknown.
    check : the checker's :class:`~ppmc_verify.checker.result.CheckResult` of the certificate
        (its checks and notes), None for a bundle without one.
    conditions, theorems : the checker's gain-condition decision and theorem rows (kind ppmc, bundles).
    conditions_error : why the gain conditions could not be decided (kind ppmc), else None.
    stored_validation : the file's validation block, labelled "stored, not re-checked".
    rerun : the validation re-run now (``simulate``), without its runs.
    problems : a bundle's mismatches (first one in ``message``).
    """

    verdict: str
    status: Status
    message: str
    blocks: dict[str, Any]
    kind: str | None
    check: Any = None
    conditions: Any = None
    theorems: list[dict[str, Any]] | None = None
    conditions_error: str | None = None
    stored_validation: dict[str, Any] | None = None
    rerun: dict[str, Any] | None = None
    problems: tuple[str, ...] = field(default=())

    @property
    def valid(self) -> bool:
        return self.status is Status.HOLDS

    @property
    def exit_code(self) -> int:
        """0 valid, 1 invalid (bad input never gets here: it raises)."""
        return 0 if self.valid else 1


def _decide(valid: bool) -> tuple[str, Status]:
    return ("valid", Status.HOLDS) if valid else ("invalid", Status.FAILS)


def _load_gainset(path: Path) -> Any:
    from ppmc_verify.theory.gainset import load_gainset

    return load_gainset(path)


def recheck(file: Path, *, gainset_file: Path | None = None, pwa_file: Path | None = None, simulate: bool = False,
            continuous: bool = False) -> RecheckResult:
    """Re-check the certificate or verdicts bundle ``file`` (see the module docstring)."""
    from ppmc_verify.checker.dispatch import bind, check_certificate, system_file_sha256
    from ppmc_verify.checker.parse import safe
    from ppmc_verify.checker.ppmc import gainset_sha256, gains_text
    from ppmc_verify.fileio import require_regular_file

    if gainset_file is not None and pwa_file is not None:
        raise InputError("give --gainset or --pwa, not both")
    require_regular_file(file, what="certificate")  # a FIFO would block the read; /dev/zero never ends
    data, kind = read_file(file)  # the file is read once
    if kind is KINDS["verdicts"]:
        return recheck_bundle(file, data, gainset_file=gainset_file)
    try:
        res = check_certificate(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe(file)}: {exc}") from None
    name = None if kind is None else kind.name
    if continuous and not simulate:
        raise InputError("--continuous: selects the runs of --simulate; give --simulate too")
    if continuous and kind is not None and kind.loop == "sampled":
        raise InputError(f"--continuous: a certificate of kind {name!r} certifies the sampled loop only; its "
                         "validation runs the sampled loop (drop --continuous)")
    if continuous and (kind is None or kind.loop != "continuous"):
        raise InputError(f"--continuous: a certificate of kind {safe(str(data.get('kind')))!r} is not validated by "
                         "simulation (only kinds " + " and ".join(k.name for k in KINDS.values() if k.loop) + " are)")
    if gainset_file is not None:
        norm = _load_gainset(gainset_file).normalised()
        # a gain set binds a certificate about a gain set (ppmc or sampled); any other kind is the mismatch
        as_kind = name if kind is not None and kind.binds == "gainset" else "ppmc"
        res = bind(res, kind=as_kind, sha256=gainset_sha256(norm), what=f"{safe(gainset_file)} ({gains_text(norm)})",
                   gainset=norm)
    elif pwa_file is not None:
        sha, sname = system_file_sha256(pwa_file)
        res = bind(res, kind="pwa", sha256=sha, what=f"{safe(pwa_file)} (system {safe(sname)!r})")
    rerun = simulate_certificate(data, kind) if simulate and res.success else None
    stored = data.get("validation") if isinstance(data.get("validation"), dict) else None
    failed_rerun = rerun is not None and rerun.get("status") == "fails"
    line = f"{res.message} -- {res.subject}, SHA-256 {res.sha256}"
    cond = theorems = cond_error = None
    if kind is not None and kind.gain_conditions:  # the gain conditions too, decided by the checker itself
        from ppmc_verify.checker.bundle import theorem_rows
        from ppmc_verify.checker.conditions import check_gainset_conditions

        try:
            cond = check_gainset_conditions(data["gainset"])
        except CertificateFormatError as exc:
            cond_error = f"the gain conditions could not be decided: {exc}"
        if cond is not None:
            theorems = theorem_rows(cond, Status.HOLDS if res.success else Status.NOT_ESTABLISHED)
    blocks = res.to_dict()
    if cond is not None:
        blocks["conditions"] = cond.to_dict()
        blocks["theorems"] = theorems
    blocks["verdict_line"] = line
    blocks["validation"] = None if stored is None else {k: v for k, v in stored.items() if k != "runs"} | {
        "rechecked": False, "label": "stored, not re-checked"}
    blocks["validation_rerun"] = rerun
    verdict, status = _decide(res.success and not failed_rerun)
    # the certificate's own verdict word stays in blocks["verdict"] (valid / invalid of the exact check);
    # a contradiction found by the re-run makes the command's status and exit code "invalid"
    return RecheckResult(verdict=verdict, status=status, message=line, blocks=blocks, kind=name, check=res,
                         conditions=cond, theorems=theorems, conditions_error=cond_error, stored_validation=stored,
                         rerun=rerun)


def recheck_bundle(file: Path, data: dict[str, Any], *, gainset_file: Path | None = None) -> RecheckResult:
    """A verdicts bundle: every stored verdict recomputed by the checker (and the embedded certificate checked)."""
    from ppmc_verify.checker.bundle import bundle_status, check_bundle, theorem_rows
    from ppmc_verify.checker.dispatch import check_certificate
    from ppmc_verify.checker.parse import safe
    from ppmc_verify.checker.ppmc import gains_text

    try:
        b = check_bundle(data)
        cres = check_certificate(b.certificate) if b.certificate is not None else None
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe(file)}: {exc}") from None
    problems = list(b.mismatches)
    if gainset_file is not None and _load_gainset(gainset_file).sha256() != b.sha256:
        problems.append(f"--gainset: the bundle is not for {safe(gainset_file)}")
    if cres is not None and not cres.success:
        problems.append(f"certificate: {cres.message}")
    theorems = theorem_rows(b.conditions, None if cres is None else (Status.HOLDS if cres.success else Status.NOT_ESTABLISHED))
    try:
        subject = gains_text(data["gainset"])
    except CertificateFormatError:
        subject = "gains (unreadable)"
    verdict, status = _decide(not problems)
    # the status a bundle reports is the theorems' verdict as the checker finds it, never "holds" where one fails
    theorem_status, summary = bundle_status(
        b.conditions, None if cres is None else (Status.HOLDS if cres.success else Status.NOT_ESTABLISHED))
    line = (f"{verdict}: {len(data.get('rows') or [])} stored verdicts re-checked"
            + ("" if not problems else f"; {problems[0]}") + f" -- the checker's theorems: {summary} -- {subject}, "
            f"SHA-256 {b.sha256}")
    blocks = {"valid": not problems, "verdict": verdict, "status": theorem_status.value,
              "kind": "verdicts", "message": line, "mismatches": problems, "sha256": b.sha256,
              "conditions": b.conditions.to_dict(), "theorems": theorems,
              "certificate": None if cres is None else cres.to_dict()}
    return RecheckResult(verdict=verdict, status=status, message=line, blocks=blocks, kind="verdicts", check=cres,
                         conditions=b.conditions, theorems=theorems, problems=tuple(problems))


def simulate_certificate(data: dict[str, Any], kind: FileKind | None) -> dict[str, Any]:
    """``--simulate``: the certificate judged on the loop it certifies (an exactly checked ``data``).

    Loop "continuous" (kind ppmc): continuous-time runs
    (:func:`~ppmc_verify.sim.validate.validate_certificate`, ``continuous=True``) with the ultimate
    bound recomputed from the verified variables.  Loop "sampled": the sampled loop of the
    certificate's own options (:func:`~ppmc_verify.sampled.validate.validate_sampled`).  Returns
    the block without runs, plus the replayable disagreeing runs.
    """
    if kind is not None and kind.loop == "sampled":
        from ppmc_verify.certificate.sampled import sampled_options
        from ppmc_verify.sampled.validate import validate_sampled
        from ppmc_verify.theory.gainset import gainset_from_dict

        gs = gainset_from_dict(data["gainset"], source="certificate gainset")
        block = validate_sampled(gs, sampled_options(data), data).to_dict()
    else:
        from ppmc_verify.sim.validate import validate_certificate

        block = validate_certificate(verified_for_simulation(data), continuous=True).to_dict()
    return {k: v for k, v in block.items() if k != "runs"} | {
        "disagreeing_runs": [{"name": r["name"], "message": r["message"]} for r in block.get("runs", [])
                             if DISAGREES in (r.get("theorem1"), r.get("certificate"), r.get("verdict"))]}


def verified_for_simulation(data: dict[str, Any]) -> Any:
    """The certificate for ``--simulate``: every derived number recomputed from the verified variables.

    Only the exactly verified parts of ``data`` are kept (gain set, variant, variables, margins);
    the ultimate-bound level and eps_inf are recomputed here (eps_inf = delta1 / L of the checked
    gain set), and the stored validation block is dropped -- a file cannot switch the V check
    off by storing a huge level.
    """
    from ppmc_verify.certificate.document import Certificate
    from ppmc_verify.certificate.kinds import kind_of
    from ppmc_verify.certificate.lyapunov import ultimate_bound
    from ppmc_verify.theory.gainset import gainset_from_dict

    keep = {k: data[k] for k in ("format", "version", "kind", "gainset", "gainset_sha256", "variant", "multipliers",
                                 "variables", "margins") if k in data}
    keep["ultimate_bound"] = None
    cert = Certificate(keep)
    k = kind_of(keep)
    if k is not None and k.loop == "continuous":
        gs = gainset_from_dict(keep["gainset"], source="certificate gainset")
        try:
            keep["ultimate_bound"] = ultimate_bound(cert, gs.disturbance.delta1 / gs.controller.L)
        except (ArithmeticError, ValueError) as exc:
            keep["ultimate_bound"] = {"error": f"not computed: {exc}"}
    return cert
