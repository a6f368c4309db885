"""A small safe evaluator for arithmetic in user files.

Gain sets may write numbers as arithmetic on ``pi`` (``"0.4*pi"``) and scenarios
may write a load torque as an expression of ``t``.  The text is parsed with
:mod:`ast` and only a whitelist of nodes is accepted: numeric literals, the
operators ``+ - * / **``, parentheses, named constants/variables, and calls of
a few elementwise functions.  Nothing is ever passed to ``eval``, ``exec`` or
``sympify``.  The parsed tree is compiled into nested closures that accept
numpy arrays, so a load profile is evaluated vectorised over time.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ppmc_verify.errors import ExpressionError

MAX_LENGTH = 400
MAX_DEPTH = 40
MAX_EXPONENT = 64.0

CONSTANTS: Mapping[str, float] = {"pi": math.pi, "e": math.e}

FUNCTIONS: Mapping[str, Callable[..., object]] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "sqrt": np.sqrt,
    "abs": np.abs,
    "tanh": np.tanh,
    "sign": np.sign,
    "min": np.minimum,
    "max": np.maximum,
}

_BINOPS = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
    ast.Pow: np.power,
}
_UNOPS = {ast.UAdd: np.positive, ast.USub: np.negative}


@dataclass(frozen=True)
class Expression:
    """A parsed, validated expression; call it with its variables as keywords."""

    text: str
    variables: tuple[str, ...]
    _fn: Callable[[Mapping[str, object]], object] = field(repr=False, compare=False)

    def __call__(self, **values: object) -> object:
        missing = [v for v in self.variables if v not in values]
        if missing:
            raise ExpressionError(f"expression {self.text!r}: missing value for {missing[0]!r}")
        with np.errstate(all="ignore"):
            return self._fn(values)


def _fail(text: str, where: str, why: str) -> ExpressionError:
    return ExpressionError(f"{where}: {text!r} is not allowed arithmetic: {why}")


def parse_expression(text: object, *, variables: Iterable[str] = (), where: str = "expression") -> Expression:
    """Parse ``text`` into an :class:`Expression` over ``variables``.

    Parameters
    ----------
    text
        The user's string, e.g. ``"0.1 + 0.05*sin(2*pi*t)"``.
    variables
        Names the expression may use besides the constants ``pi`` and ``e``.
    where
        The key the text came from, used in error messages.

    Raises
    ------
    ExpressionError
        For anything other than whitelisted arithmetic.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"{where}: {text!r} must be a number or an arithmetic string")
    if len(text) > MAX_LENGTH:
        raise _fail(text[:40] + "...", where, f"longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise _fail(text, where, f"syntax error ({exc.msg})") from None
    allowed_vars = tuple(variables)
    fn = _compile(tree.body, text, where, set(allowed_vars), 0)
    return Expression(text=text, variables=allowed_vars, _fn=fn)


def _compile(node: ast.AST, text: str, where: str, names: set[str], depth: int) -> Callable:
    if depth > MAX_DEPTH:
        raise _fail(text, where, "nested too deeply")
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(text, where, f"literal {value!r} is not a real number")
        try:
            v = float(value)
        except OverflowError:  # a 350-digit integer literal
            raise _fail(text, where, "a literal too large for a float (more than about 1e308)") from None
        if not math.isfinite(v):  # 1e400 parses as inf
            raise _fail(text, where, "a literal too large for a float (more than about 1e308)")
        return lambda env: v
    if isinstance(node, ast.Name):
        if node.id in names:
            key = node.id
            return lambda env: env[key]
        if node.id in CONSTANTS:
            c = CONSTANTS[node.id]
            return lambda env: c
        allowed = sorted(set(CONSTANTS) | names)
        raise _fail(text, where, f"unknown name {node.id!r} (allowed: {', '.join(allowed)})")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        op = _BINOPS[type(node.op)]
        left = _compile(node.left, text, where, names, depth + 1)
        right = _compile(node.right, text, where, names, depth + 1)
        if isinstance(node.op, ast.Pow):
            # bound exponents: "9**9**9" must not hang the tool
            def power(env: Mapping[str, object]) -> object:
                exponent = right(env)
                if np.any(np.abs(np.asarray(exponent, dtype=float)) > MAX_EXPONENT):
                    raise _fail(text, where, f"exponent larger than {MAX_EXPONENT:g}")
                return np.power(left(env), exponent)

            return power
        return lambda env: op(left(env), right(env))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        op1 = _UNOPS[type(node.op)]
        inner = _compile(node.operand, text, where, names, depth + 1)
        return lambda env: op1(inner(env))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise _fail(text, where, f"only calls of {', '.join(sorted(FUNCTIONS))} by name are permitted")
        if node.func.id not in FUNCTIONS:
            raise _fail(text, where, f"function {node.func.id!r} is not one of {', '.join(sorted(FUNCTIONS))}")
        if node.keywords:
            raise _fail(text, where, "keyword arguments are not allowed")
        f = FUNCTIONS[node.func.id]
        args = [_compile(a, text, where, names, depth + 1) for a in node.args]
        expected = 2 if node.func.id in ("min", "max") else 1
        if len(args) != expected:
            raise _fail(text, where, f"{node.func.id}() takes {expected} argument(s)")
        return lambda env: f(*(a(env) for a in args))
    raise _fail(text, where, f"{type(node).__name__} is not permitted")


def evaluate_number(value: object, *, where: str = "value") -> float:
    """A finite float from a number or an arithmetic string on ``pi``/``e``.

    Booleans are refused (TOML ``true`` is not a number); NaN and infinities
    are refused with the key named.
    """
    if isinstance(value, bool):
        raise ExpressionError(f"{where} = {value!r}: must be a number, not a boolean")
    if isinstance(value, (int, float)):
        try:
            out = float(value)
        except OverflowError:  # a TOML/JSON integer of hundreds of digits
            raise ExpressionError(f"{where} = {str(value)[:40]}...: too large for a float (more than about 1e308)") from None
    elif isinstance(value, str):
        out = float(parse_expression(value, where=where)())
    else:
        raise ExpressionError(f"{where} = {value!r}: must be a number or an arithmetic string")
    if not math.isfinite(out):
        raise ExpressionError(f"{where} = {value!r}: must be finite (got {out})")
    return out
