"""The one table of file kinds (certificate/kinds.py) against the checker's own dispatch and the real files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ppmc_verify.certificate import bundle
from ppmc_verify.certificate.kinds import BUNDLE_FORMAT, KINDS, kind_of, read_file, writer
from ppmc_verify.checker import dispatch

ROOT = Path(__file__).resolve().parents[1]


def test_the_table_names_the_checkers_kinds_and_the_bundle() -> None:
    """Writer side and trusted side agree on the certificate kinds (the checker imports nothing of certificate/)."""
    certs = {k for k, v in KINDS.items() if v.format == dispatch.CERT_FORMAT}
    assert certs == set(dispatch.KINDS)
    assert {v.version for k, v in KINDS.items() if k in certs} == {dispatch.CERT_VERSION}
    assert KINDS["verdicts"].format == BUNDLE_FORMAT == bundle.FORMAT
    assert KINDS["verdicts"].version == bundle.VERSION


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_writer_resolves(kind: str) -> None:
    assert callable(writer(kind))
    assert (ROOT / KINDS[kind].doc).is_file()


def test_kind_of_reads_the_shipped_certificate_and_refuses_strangers(tmp_path: Path) -> None:
    f = ROOT / "certificates" / "paper-pmsm.json"
    data, kind = read_file(f)
    assert kind is KINDS["ppmc"] and kind.loop == "continuous" and kind.gain_conditions
    assert kind_of({**data, "kind": "sampled"}) is KINDS["sampled"]
    assert kind_of({**data, "kind": "verdicts"}) is None  # a certificate cannot claim to be a bundle
    assert kind_of({**data, "kind": "nonsense"}) is None
    assert kind_of({**data, "format": "ppmc-verify/pwa"}) is None
    assert kind_of({"format": BUNDLE_FORMAT}) is KINDS["verdicts"]
    assert kind_of([1, 2]) is None
    g = tmp_path / "x.json"
    g.write_text(json.dumps({"format": BUNDLE_FORMAT, "version": 1}))
    assert read_file(g)[1] is KINDS["verdicts"]


def test_only_the_table_dispatches_on_kind_strings_in_the_cli_and_pipeline() -> None:
    """check-cert's kind decisions go through the table: no `data.get("kind") ==` left in cli/ or pipeline/recheck."""
    for path in [*sorted((ROOT / "ppmc_verify" / "cli").glob("*.py")), ROOT / "ppmc_verify" / "pipeline" / "recheck.py"]:
        text = path.read_text(encoding="utf-8")
        for needle in ('get("kind") ==', 'get("kind") !=', 'get("format") ==', '"ppmc-verify/verdicts"'):
            assert needle not in text, f"{path.name} dispatches on {needle}"


def test_the_system_comes_from_where_the_table_says() -> None:
    from ppmc_verify.certificate.document import Certificate
    from ppmc_verify.checker import core as ck
    from ppmc_verify.errors import CertificateFormatError

    data, _ = read_file(ROOT / "certificates" / "paper-pmsm.json")
    assert Certificate(data).system() == ck.ppmc_system(data["gainset"], data["variant"])
    with pytest.raises(CertificateFormatError, match="not about a continuous-time"):
        Certificate({**data, "kind": "sampled"}).system()
