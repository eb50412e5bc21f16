"""The restricted expression grammar of model files.

A model file may write a number as an expression such as ``"0.5*L_a"`` or
``"sqrt(J1/m1)"``. It is parsed with Python's ``ast`` module (which parses and never
evaluates) and only these nodes are accepted: numbers (read exactly: ``0.89`` is
89/100), the declared parameter names, ``+ - * / **``, unary minus, parentheses, the
functions :data:`FUNCTIONS` and the constant ``pi``. Anything else (attributes, calls
of other names, subscripts, comparisons, strings, lambdas, ...) is an error naming the
key and what is allowed: a model file never executes code.
"""
from __future__ import annotations

import ast

import sympy as sp

FUNCTIONS = {"sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp}
CONSTANTS = {"pi": sp.pi}
_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b}
MAX_LENGTH = 500
ALLOWED = ("numbers, the names declared in [parameters], + - * / **, parentheses, "
           + ", ".join(FUNCTIONS) + " and pi")


class ExpressionError(ValueError):
    """An expression of a model file is malformed or uses something outside the grammar."""


def exact_number(v) -> sp.Rational:
    """A TOML number or decimal string as an exact rational (0.1 -> 1/10, not the nearest double)."""
    if isinstance(v, sp.Rational):
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ExpressionError(f"expected a number, got {v!r}")
    try:
        out = sp.Rational(str(v).strip())
    except (TypeError, ValueError, SyntaxError):
        raise ExpressionError(f"{v!r} is not a number") from None
    if not out.is_finite:
        raise ExpressionError(f"{v!r} is not a finite number")
    return out


def parse(value, symbols: dict[str, sp.Symbol], where: str) -> sp.Expr:
    """A TOML number or expression string -> SymPy expression in ``symbols``; errors name ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ExpressionError(f"{where}: expected a number or an expression string, got {value!r}")
    if isinstance(value, (int, float)):
        if value != value or value in (float("inf"), float("-inf")):
            raise ExpressionError(f"{where}: {value!r} is not a finite number")
        return sp.Rational(str(value))
    if len(value) > MAX_LENGTH:
        raise ExpressionError(f"{where}: expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"{where}: {value!r} is not an expression ({exc.msg} at column {exc.offset}); "
                              f"allowed: {ALLOWED}") from None
    return _node(tree.body, symbols, where, value)


def _node(n, symbols, where, text):
    if isinstance(n, ast.Constant) and isinstance(n.value, (int, float)) and not isinstance(n.value, bool):
        return sp.Rational(str(n.value))
    if isinstance(n, ast.Name):
        if n.id in symbols:
            return symbols[n.id]
        if n.id in CONSTANTS:
            return CONSTANTS[n.id]
        raise ExpressionError(f"{where}: {n.id!r} in {text!r} is not a declared parameter; allowed: {ALLOWED}")
    if isinstance(n, ast.BinOp) and type(n.op) in _BINOPS:
        return _BINOPS[type(n.op)](_node(n.left, symbols, where, text), _node(n.right, symbols, where, text))
    if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
        v = _node(n.operand, symbols, where, text)
        return -v if isinstance(n.op, ast.USub) else v
    if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in FUNCTIONS
            and len(n.args) == 1 and not n.keywords):
        return FUNCTIONS[n.func.id](_node(n.args[0], symbols, where, text))
    what = type(n).__name__
    if isinstance(n, ast.Call):
        what = f"call of {ast.unparse(n.func)!r}"
    raise ExpressionError(f"{where}: {what} in {text!r} is not allowed; allowed: {ALLOWED}")
