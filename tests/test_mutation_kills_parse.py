"""Mutation testing of checker/parse.py (issue 20): every limit at its boundary (the limit itself accepted, one
more refused), every refusal's one line written out by hand, and the terminal-safe text of hostile names."""

from __future__ import annotations

import json
from fractions import Fraction as Q

import pytest

from ppmc_verify.checker import parse as P
from ppmc_verify.errors import CertificateFormatError


def refused(fn, *args, **kw) -> str:
    with pytest.raises(CertificateFormatError) as e:
        fn(*args, **kw)
    return str(e.value)


def test_limits_by_hand() -> None:
    assert (P.MAX_FILE_BYTES, P.MAX_N, P.MAX_MODES, P.MAX_ROWS, P.MAX_DIGITS, P.MAX_NAME) == (1_000_000, 8, 16, 16, 100, 64)
    assert P.LIMITS == {"file_bytes": 1_000_000, "n": 8, "modes": 16, "rows": 16, "digits": 100, "name_chars": 64}


def test_safe_escapes_and_cuts() -> None:
    assert P.safe("plain name") == "plain name"
    assert P.safe("a\\b") == "a\\\\b"  # a backslash is doubled, so an escape in the output is always ours
    assert P.safe("\x1b[2Jvalid") == "\\x1b[2Jvalid" and P.safe("tab\there") == "tab\\there"
    assert P.safe("é") == "é"  # printable non-ASCII stays
    assert P.safe("x" * 80) == "x" * 80 and P.safe("x" * 81) == "x" * 80 + "..."
    assert P.safe("abcdef", 3) == "abc..." and P.safe("abc", 3) == "abc"
    assert P.safe(12) == "12"


@pytest.mark.parametrize("text, value", [
    ("1/3", Q(1, 3)), (" -2.5 ", Q(-5, 2)), ("+7", Q(7)), ("0.125", Q(1, 8)), ("-3/6", Q(-1, 2)),
    ("9" * 100, Q(10 ** 100 - 1)), ("1." + "0" * 99 + "1", Q(10 ** 100 + 1, 10 ** 100)), ("1/" + "9" * 100, Q(1, 10 ** 100 - 1)),
])
def test_rational_strings(text, value) -> None:
    assert P.frac(text) == value


@pytest.mark.parametrize("x, message", [
    ("1e3", "v = '1e3': not a rational 'p/q' string"),
    ("10.5/3", "v = '10.5/3': not a rational 'p/q' string"),  # neither "p/q" nor "d.ddd" (was: "not a finite rational")
    ("1/0", "v = '1/0': zero denominator"),
    ("1/00", "v = '1/00': zero denominator"),
    ("", "v = '': not a rational 'p/q' string"),
    ("0x10", "v = '0x10': not a rational 'p/q' string"),
    ("9" * 101, "v: more than 100 digits (limit)"),
    ("1." + "0" * 101, "v: more than 100 digits (limit)"),
    ("1/" + "1" * 101, "v: more than 100 digits (limit)"),
    (True, "v = True: must be a number or a 'p/q' string"),
    (None, "v = None: must be a number or a 'p/q' string"),
    ([1], "v = [1]: must be a number or a 'p/q' string"),
    (10 ** 100, "v: more than 100 digits (limit)"),
    (-(10 ** 100), "v: more than 100 digits (limit)"),
    (float("nan"), "v = nan: not a finite rational ('p/q')"),
    (float("inf"), "v = inf: not a finite rational ('p/q')"),
    (1e100, "v = 1e+100: as an exact rational this float has more than 100 digits (limit; |x| about 1e-84 .. 1e100, or write 'p/q')"),
    (1e-85, "v = 1e-85: as an exact rational this float has more than 100 digits (limit; |x| about 1e-84 .. 1e100, or write 'p/q')"),
])
def test_refused_numbers(x, message) -> None:
    assert refused(P.frac, x, "v") == message


def test_numbers_at_the_limit_are_read_exactly() -> None:
    assert P.frac(10 ** 100 - 1) == 10 ** 100 - 1 and P.frac(-(10 ** 100 - 1)) == -(10 ** 100 - 1)
    assert P.frac(9.999999999999999e99) == Q(9.999999999999999e99)  # the exact binary64 value, 100 digits
    assert P.frac(0.1) == Q(3602879701896397, 36028797018963968)  # binary64, not the decimal 1/10
    assert P.frac(1e-80) == Q(1e-80) and P.frac(-0.0) == 0
    assert refused(P.frac, "x") == "value = 'x': not a rational 'p/q' string"  # the default place name


def test_fmatrix_shapes_and_limits() -> None:
    assert P.fmatrix([[1, "1/2"], [0, -3]], "M") == [[Q(1), Q(1, 2)], [Q(0), Q(-3)]]
    assert P.fmatrix([], "M") == []
    assert refused(P.fmatrix, 5, "M") == "M: must be a matrix (list of rows)"
    assert refused(P.fmatrix, [[1], 2], "M") == "M: must be a matrix (list of rows)"
    assert refused(P.fmatrix, [[1, 2], [3]], "M") == "M: rows of unequal length"
    assert len(P.fmatrix([[1]] * 4, "M", max_rows=4)) == 4
    assert refused(P.fmatrix, [[1]] * 5, "M", max_rows=4) == "M: 5 rows, more than the limit 4"
    assert P.fmatrix([[1, 2, 3]], "M", max_cols=3) == [[1, 2, 3]]
    assert refused(P.fmatrix, [[1, 2, 3, 4]], "M", max_cols=3) == "M: 4 columns, more than the limit 3"
    assert refused(P.fmatrix, [[1, 2], [3, "e"]], "M") == "M[1][0] = 'e': not a rational 'p/q' string".replace("[1][0]", "[1][1]")


def test_names() -> None:
    assert P.name("n" * 64, "w") == "n" * 64 and P.name("mode 1", "w") == "mode 1"
    rule = "must be a non-empty printable string of at most 64 characters"
    assert refused(P.name, "n" * 65, "w") == f"w = '{'n' * 39}...: {rule}"
    assert refused(P.name, "", "w") == f"w = '': {rule}"
    assert refused(P.name, "a\nb", "w") == f"w = 'a\\\\nb': {rule}"
    assert refused(P.name, 3, "w") == f"w = 3: {rule}"


def test_json_numbers_and_keys() -> None:
    assert P.parse_json('{"a": 1, "b": [1.5, -2]}') == {"a": 1, "b": [1.5, -2]}
    assert P.parse_json("-" + "9" * 100) == -(10 ** 100 - 1)
    assert refused(P.parse_json, "9" * 101) == "a JSON integer has more than 100 digits (limit)"
    assert refused(P.parse_json, "-" + "9" * 101) == "a JSON integer has more than 100 digits (limit)"
    f108 = "0." + "1" * 106  # 108 characters: the float limit is MAX_DIGITS + 8
    assert P.parse_json(f108) == float(f108)
    assert refused(P.parse_json, f108 + "1") == "a JSON number has more than 100 digits (limit)"
    assert refused(P.parse_json, "1e999") == "JSON number 1e999 is outside the binary64 range"
    assert refused(P.parse_json, "-1e999") == "JSON number -1e999 is outside the binary64 range"
    assert refused(P.parse_json, "1e-999") == "JSON number 1e-999 underflows to 0 in binary64"
    assert refused(P.parse_json, "5E-999") == "JSON number 5E-999 underflows to 0 in binary64"
    assert P.parse_json("0.0e-999") == 0.0 and P.parse_json("0e5") == 0.0  # a true zero is no underflow
    assert refused(P.parse_json, '{"a": 1, "a": 2}') == "duplicate key 'a' in one JSON object"
    for c in ("NaN", "Infinity", "-Infinity"):
        assert refused(P.parse_json, f"[{c}]") == f"JSON constant {c} is not allowed (numbers must be finite)"


def test_json_text_limits_and_errors() -> None:
    big = b"[" + b" " * (P.MAX_FILE_BYTES - 2) + b"]"
    assert len(big) == P.MAX_FILE_BYTES and P.parse_json(big) == []
    assert refused(P.parse_json, big + b" ") == f"certificate: {P.MAX_FILE_BYTES + 1} bytes, more than the limit {P.MAX_FILE_BYTES}"
    assert P.parse_json(big.decode()) == []
    assert refused(P.parse_json, big.decode() + " ", "system") == f"system: more than the limit of {P.MAX_FILE_BYTES} bytes"
    assert refused(P.parse_json, "[1,\n 2", "doc") == "doc: not valid JSON (Expecting ',' delimiter at line 2)"
    assert refused(P.parse_json, b"\xff\xfe") == "certificate: not UTF-8 text"
    assert refused(P.parse_json, "[" * 100_000 + "]" * 100_000) == "certificate: JSON nested too deeply"
    assert P.parse_json("[1]".encode()) == [1]


def test_read_json(tmp_path) -> None:
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"k": "1/3"}))
    assert P.read_json(f) == {"k": "1/3"}
    assert refused(P.read_json, tmp_path / "none.json", "system") == f"system '{tmp_path / 'none.json'}' does not exist"
    assert refused(P.read_json, tmp_path) == f"certificate '{tmp_path}' cannot be read (Is a directory)"
    f.write_bytes(b" " * (P.MAX_FILE_BYTES + 1))
    assert refused(P.read_json, f) == f"certificate '{f}': larger than the limit of {P.MAX_FILE_BYTES} bytes"
    f.write_text('{"a": 1, "a": 1}')
    assert refused(P.read_json, f, "pwa") == f"{f}: duplicate key 'a' in one JSON object"


def test_messages_show_the_first_40_characters_of_a_long_value() -> None:
    v = "a" * 60
    cut = repr(v)[:40] + "..."  # safe(repr(x), 40): the quote and 39 characters
    d = "1" * 60 + "/0"
    assert refused(P.frac, d, "v") == f"v = {repr(d)[:40]}...: zero denominator"
    assert refused(P.frac, v, "v") == f"v = {cut}: not a rational 'p/q' string"
    assert refused(P.frac, [v], "v") == f"v = {repr([v])[:40]}...: must be a number or a 'p/q' string"
    assert refused(P.parse_json, '{"%s": 1, "%s": 2}' % (v, v)) == f"duplicate key {cut} in one JSON object"
    big, small = "9" * 50 + "e999", "9" * 50 + "e-999"
    assert refused(P.parse_json, big) == f"JSON number {big[:40]}... is outside the binary64 range"
    assert refused(P.parse_json, small) == f"JSON number {small[:40]}... underflows to 0 in binary64"
    with pytest.raises(CertificateFormatError) as e:  # Fraction refuses a 41-character non-finite text: cut too
        P.frac(float("nan"), "w")
    assert str(e.value) == "w = nan: not a finite rational ('p/q')"


def test_an_upper_case_exponent_of_a_true_zero_is_no_underflow() -> None:
    assert P.parse_json("0E-999") == 0.0 and P.parse_json("0.000E-400") == 0.0
    assert refused(P.parse_json, "1E-999") == "JSON number 1E-999 underflows to 0 in binary64"


def test_read_json_at_the_file_limit_and_its_place_name(tmp_path) -> None:
    deep = tmp_path / ("d" * 90)  # a path longer than a name's 80-character cut: shown whole, file name included
    deep.mkdir()
    f = deep / "c.json"
    assert len(str(f)) > 100
    f.write_bytes(b"[" + b" " * (P.MAX_FILE_BYTES - 2) + b"]")  # exactly the limit: read
    assert P.read_json(f) == []
    f.write_text("[1,")
    assert refused(P.read_json, f, "pwa") == f"{f}: pwa: not valid JSON (Expecting value at line 1)"
    assert refused(P.read_json, f) == f"{f}: certificate: not valid JSON (Expecting value at line 1)"
