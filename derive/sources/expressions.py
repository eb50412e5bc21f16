"""The restricted expression grammar of model files, evaluated within bounds.

A model file may write a number as an expression such as ``"0.5*L_a"`` or
``"sqrt(J1/m1)"``. It is parsed with Python's ``ast`` module (which parses and never
evaluates) and only these nodes are accepted: numbers (read exactly from their text:
``0.89`` is 89/100), the declared parameter names, ``+ - * / **``, unary minus,
parentheses, the functions :data:`FUNCTIONS` and the constant ``pi``. Anything else
(attributes, calls of other names, subscripts, comparisons, strings, lambdas, ...) is an
error naming the key and what is allowed: a model file never executes code.

Bounds. Every node is also evaluated in double precision at the model's parameter values
*before* its exact (SymPy) form is built, so that no input can make the derivation hang
or exhaust memory (``9**9**9**9``) and no value can overflow, underflow or turn complex
later:

- every number, every parameter value and every intermediate result is 0 or has a
  magnitude in [:data:`MIN_MAGNITUDE`, :data:`MAX_MAGNITUDE`] = [1e-150, 1e150], so
  that the product or quotient of two values is a normal double;
- in ``a ** b`` the exponent's magnitude is at most :data:`MAX_EXPONENT` (100), and the
  exact rationals SymPy would build have at most :data:`MAX_BITS` bits (checked on an
  upper bound before they are built);
- no division by zero (``m/0``, ``0/0``, ``0**-1``), no square root of a negative
  number, no negative base to a non-integer power, no pole (``tan(pi/2)``).

Each error names the key, the offending part and the allowed range.
"""
from __future__ import annotations

import ast
import math
import re

import sympy as sp

__all__ = ["ALLOWED", "CONSTANTS", "ExpressionError", "FUNCTIONS", "MAX_BITS", "MAX_EXPONENT", "MAX_LENGTH",
           "MAX_MAGNITUDE", "MAX_ROOT_BITS", "MIN_MAGNITUDE", "RANGE", "brief", "cut", "evaluate", "exact_number",
           "in_range", "key_text", "parse"]

FUNCTIONS = {"sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp}
CONSTANTS = {"pi": sp.pi}
MAX_LENGTH = 500
#: Magnitudes of every number and intermediate value: 0 or within [MIN_MAGNITUDE, MAX_MAGNITUDE].
MAX_MAGNITUDE = 1e150
MIN_MAGNITUDE = 1e-150
#: Largest |b| in a ** b.
MAX_EXPONENT = 100
#: Largest size of an exact rational of an expression (numerator and denominator bits).
MAX_BITS = 8192
#: Root of exact numbers (SymPy factors them): bits of the base times the exponent's numerator or
#: denominator, at most (an integer base: its bits, at most MAX_ROOT_BITS / 2).
MAX_ROOT_BITS = 2048
ALLOWED = ("numbers, the names declared in [parameters], + - * / **, parentheses, "
           + ", ".join(FUNCTIONS) + " and pi")
RANGE = f"0 or a magnitude within [{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]"
_LOG_MAX, _LOG_MIN = math.log10(MAX_MAGNITUDE), math.log10(MIN_MAGNITUDE)
_MAX_EXACT, _MIN_EXACT = sp.Integer(10) ** round(_LOG_MAX), sp.Rational(1, 10 ** round(-_LOG_MIN))
_DECIMAL = re.compile(r"(?P<sign>[+-]?)(?P<int>[0-9]*)(?:\.(?P<frac>[0-9]*))?(?:[eE](?P<exp>[+-]?[0-9]+))?")


class ExpressionError(ValueError):
    """An expression of a model file is malformed, uses something outside the grammar or
    leaves the allowed range."""


def brief(value, limit: int = 80) -> str:
    """``repr(value)``, cut to about ``limit`` characters: errors never echo a whole bad value.

    Parameters
    ----------
    value : object
        The value to show.
    limit : int
        The most characters kept.

    Returns
    -------
    str
        The ``repr``, or its first characters, ``...`` and the string's length.

    Examples
    --------
    >>> from fopid.derive.sources.expressions import brief
    >>> brief("x" * 100, 20)
    "'xxxxxxxxxxxxxxxx... (100 characters)"
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    size = f" ({len(value)} characters)" if isinstance(value, str) else ""
    return text[: limit - 3] + "..." + size


def cut(text: str, limit: int = 160) -> str:
    """A message (not a value) cut to about ``limit`` characters.

    Parameters
    ----------
    text : str
        The message.
    limit : int
        The most characters kept (the cut ends in ``...``).

    Returns
    -------
    str
        The message, at most ``limit`` characters.
    """
    return text if len(text) <= limit else text[: limit - 3] + "..."


def key_text(name, limit: int = 60) -> str:
    """A key of a model file as part of an error path: itself if plain, else its cut ``repr``.

    Parameters
    ----------
    name : object
        The key.
    limit : int
        The most characters shown.

    Returns
    -------
    str
        The key, or its :func:`brief`.

    Examples
    --------
    >>> from fopid.derive.sources.expressions import key_text
    >>> key_text("J_m"), key_text("a b")
    ('J_m', "'a b'")
    """
    if isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_]{1,%d}" % limit, name):
        return name
    return brief(name, limit)


def in_range(v: float) -> bool:
    """0 or a finite magnitude within [MIN_MAGNITUDE, MAX_MAGNITUDE].

    Parameters
    ----------
    v : float
        The number [any unit].

    Returns
    -------
    bool
        Whether it is in the allowed :data:`RANGE`.

    Examples
    --------
    >>> from fopid.derive.sources.expressions import in_range
    >>> in_range(0.0), in_range(1e-200), in_range(float("inf"))
    (True, False, False)
    """
    return v == 0 or (math.isfinite(v) and MIN_MAGNITUDE <= abs(v) <= MAX_MAGNITUDE)


def _bits(r: sp.Rational) -> int:
    return int(r.p).bit_length() + int(r.q).bit_length()


def _decimal(text: str):
    """An exact rational from a decimal literal (``-1.5e-3``), its magnitude checked *before*
    any power of ten is formed; ``None`` if the text is not a decimal literal."""
    m = _DECIMAL.fullmatch(text)
    if m is None or not (m["int"] or m["frac"]):
        return None
    frac = m["frac"] or ""
    digits = (m["int"] + frac).lstrip("0")
    if not digits:
        return sp.Integer(0)
    exp = int(m["exp"] or 0) - len(frac)
    log10 = len(digits) - 1 + exp  # floor(log10 |v|)
    if log10 > _LOG_MAX or log10 < _LOG_MIN - 1:
        raise ExpressionError(f"{brief(text)} is out of range; allowed: {RANGE}")
    value = sp.Rational(int(digits) * 10 ** max(exp, 0), 10 ** max(-exp, 0))
    if not _MIN_EXACT <= value <= _MAX_EXACT:
        raise ExpressionError(f"{brief(text)} is out of range; allowed: {RANGE}")
    return -value if m["sign"] == "-" else value


def exact_number(v) -> sp.Rational:
    """A TOML number or a number string as an exact rational (0.1 -> 1/10, not the nearest double).

    A string is a decimal or a fraction ``p/q`` of decimals; the magnitude is checked before any
    power of ten is formed.

    Parameters
    ----------
    v : int, float, str or sympy.Rational
        The number [any unit].

    Returns
    -------
    sympy.Rational
        Its exact value, within :data:`RANGE`.

    Raises
    ------
    ExpressionError
        If ``v`` is not such a number, divides by zero, is too long or out of range.

    Examples
    --------
    >>> from fopid.derive.sources.expressions import exact_number
    >>> exact_number(0.1), exact_number("3/4"), exact_number("1.5e-3")
    (1/10, 3/4, 3/2000)
    """
    if isinstance(v, sp.Rational):
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ExpressionError(f"expected a number, got {brief(v)}")
    if isinstance(v, int):
        if abs(v) > MAX_MAGNITUDE:
            raise ExpressionError(f"an integer above {MAX_MAGNITUDE:g} is out of range; allowed: {RANGE}")
        return sp.Integer(v)
    if isinstance(v, float) and not math.isfinite(v):
        raise ExpressionError(f"{v!r} is not a finite number; allowed: {RANGE}")
    text = repr(v) if isinstance(v, float) else v.strip()
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"number longer than {MAX_LENGTH} characters")
    parts = text.split("/")
    if len(parts) > 2:
        raise ExpressionError(f"{brief(v)} is not a number; allowed: a decimal number or a fraction p/q")
    values = [_decimal(p.strip()) for p in parts]
    if any(x is None for x in values):
        raise ExpressionError(f"{brief(v)} is not a number; allowed: a decimal number or a fraction p/q")
    if len(values) == 2:
        if values[1] == 0:
            raise ExpressionError(f"{brief(v)} divides by zero")
        values = [values[0] / values[1]]
        if not in_range(float(values[0])):
            raise ExpressionError(f"{brief(v)} is out of range; allowed: {RANGE}")
    return values[0]


def parse(value, symbols: dict[str, sp.Symbol], where: str, values: dict[str, float] | None = None) -> sp.Expr:
    """A TOML number or expression string as a SymPy expression in ``symbols``.

    Parameters
    ----------
    value : int, float or str
        The number or expression (grammar: :data:`ALLOWED`).
    symbols : dict of str to sympy.Symbol
        The names an expression may use.
    where : str
        The key it was read from, which every error names.
    values : dict of str to float, optional
        The parameters' values (by name) at which the bounds of every intermediate value are checked
        (default 1 for each).

    Returns
    -------
    sympy.Expr
        The expression, numbers exact.

    Raises
    ------
    ExpressionError
        Naming ``where``: not an expression, outside the grammar, too long or deep, or out of range.

    Examples
    --------
    >>> from fopid.derive.sources.expressions import parse
    >>> import sympy as sp
    >>> m = sp.Symbol("m")
    >>> parse("0.5 * m * 9.81", {"m": m}, "joints[0].link.mass")
    981*m/200
    """
    return evaluate(value, symbols, where, values)[0]


def evaluate(value, symbols: dict[str, sp.Symbol], where: str,
             values: dict[str, float] | None = None) -> tuple[sp.Expr, float]:
    """Like :func:`parse`, with the expression's double value at the parameters' ``values``.

    Parameters
    ----------
    value : int, float or str
        The number or expression (grammar: :data:`ALLOWED`).
    symbols : dict of str to sympy.Symbol
        The names an expression may use.
    where : str
        The key it was read from, which every error names.
    values : dict of str to float, optional
        The parameters' values by name (default 1 for each).

    Returns
    -------
    expr : sympy.Expr
        The expression, numbers exact.
    value : float
        Its value at ``values``.

    Raises
    ------
    ExpressionError
        As :func:`parse`.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ExpressionError(f"{where}: expected a number or an expression string, got {brief(value)}")
    if isinstance(value, (int, float)):
        try:
            r = exact_number(value)
        except ExpressionError as exc:
            raise ExpressionError(f"{where}: {exc}") from None
        return r, float(r)
    if len(value) > MAX_LENGTH:
        raise ExpressionError(f"{where}: expression longer than {MAX_LENGTH} characters")
    text = value.strip()
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        at = f" at column {exc.offset}" if exc.offset else ""
        raise ExpressionError(f"{where}: {brief(value)} is not an expression ({exc.msg}{at}); "
                              f"allowed: {ALLOWED}") from None
    except (ValueError, RecursionError, MemoryError):  # NUL bytes; nesting beyond the parser's limits
        raise ExpressionError(f"{where}: {brief(value)} is not an expression; allowed: {ALLOWED}") from None
    ev = _Evaluator(symbols, values or {}, where, text)
    try:
        expr, v, _ = ev.node(tree.body)
    except RecursionError:
        raise ExpressionError(f"{where}: {brief(value)} is nested too deeply") from None
    return expr, v


_BAD = (sp.zoo, sp.oo, -sp.oo, sp.nan, sp.I)


class _Evaluator:
    """Each node -> (SymPy expression, double value, bound on the bits of its exact rationals)."""

    def __init__(self, symbols, values, where, text):
        self.symbols, self.values, self.where, self.text = symbols, values, where, text

    def fail(self, n, what: str, allowed: str):
        part = ast.get_source_segment(self.text, n) or ast.unparse(n)
        at = "" if part == self.text else f" in {brief(self.text)}"
        raise ExpressionError(f"{self.where}: {brief(part)}{at} {what}; allowed: {allowed}")

    def checked(self, n, expr, v, bits):
        if isinstance(expr, sp.Rational) and expr != 0 and not _MIN_EXACT <= abs(expr) <= _MAX_EXACT:
            self.fail(n, f"is out of range ({float(expr):.3g})", RANGE)  # exact: a cancellation below the range
        if not in_range(v):
            self.fail(n, "is out of range" + (f" ({v:.3g})" if math.isfinite(v) else ""), RANGE)
        if bits > MAX_BITS:
            self.fail(n, f"needs exact numbers of more than {MAX_BITS} bits", "smaller exponents or shorter numbers")
        if expr.has(*_BAD):
            self.fail(n, "is not a finite real number", RANGE)
        return expr, v, bits

    def node(self, n):
        if isinstance(n, ast.Constant) and isinstance(n.value, (int, float)) and not isinstance(n.value, bool):
            if isinstance(n.value, int):
                if abs(n.value) > MAX_MAGNITUDE:
                    self.fail(n, "is out of range", RANGE)
                r = sp.Integer(n.value)
            else:
                literal = ast.get_source_segment(self.text, n) or repr(n.value)
                try:
                    r = _decimal(literal.replace("_", ""))
                except ExpressionError:
                    r = None
                if r is None or not in_range(float(r)):
                    self.fail(n, "is out of range", RANGE)
            return self.checked(n, r, float(r), _bits(r))
        if isinstance(n, ast.Name):
            if n.id in self.symbols:
                v = float(self.values.get(n.id, 1.0))
                return self.checked(n, self.symbols[n.id], v, 0)
            if n.id in CONSTANTS:
                return CONSTANTS[n.id], math.pi, 0
            raise ExpressionError(f"{self.where}: {brief(n.id)} in {brief(self.text)} is not a declared parameter; "
                                  f"allowed: {ALLOWED}")
        if isinstance(n, ast.BinOp) and isinstance(n.op, (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)):
            a, va, ba = self.node(n.left)
            b, vb, bb = self.node(n.right)
            if isinstance(n.op, ast.Add):
                return self.checked(n, a + b, va + vb, ba + bb + 1)
            if isinstance(n.op, ast.Sub):
                return self.checked(n, a - b, va - vb, ba + bb + 1)
            if isinstance(n.op, ast.Mult):
                return self.checked(n, a * b, va * vb, ba + bb)
            if isinstance(n.op, ast.Div):
                if vb == 0 or b.is_zero:
                    self.fail(n, "divides by zero", "a non-zero divisor")
                return self.checked(n, a / b, va / vb, ba + bb)
            return self.power(n, a, va, ba, b, vb, bb)
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
            e, v, bits = self.node(n.operand)
            return (-e, -v, bits) if isinstance(n.op, ast.USub) else (e, v, bits)
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in FUNCTIONS
                and len(n.args) == 1 and not n.keywords):
            a, va, ba = self.node(n.args[0])
            name = n.func.id
            if name == "sqrt":
                if va < 0:
                    self.fail(n, f"is the square root of a negative number ({va:.3g})", "a non-negative argument")
                self.root_cost(n, a, ba, sp.Rational(1, 2))
                v = math.sqrt(va)
            elif name == "exp":
                if va * math.log10(math.e) > _LOG_MAX or va * math.log10(math.e) < _LOG_MIN:
                    self.fail(n, f"is out of range (exp of {va:.3g})", RANGE)
                v = math.exp(va)
            else:
                v = getattr(math, name)(va)
            return self.checked(n, FUNCTIONS[name](a), v, ba)
        what = type(n).__name__
        if isinstance(n, ast.Call):
            what = f"call of {brief(ast.unparse(n.func))}"
        raise ExpressionError(f"{self.where}: {what} in {brief(self.text)} is not allowed; allowed: {ALLOWED}")

    def power(self, n, a, va, ba, b, vb, bb):
        """a ** b, bounded before SymPy forms it (SymPy evaluates rational powers exactly)."""
        if abs(vb) > MAX_EXPONENT:
            self.fail(n, f"has an exponent of magnitude {abs(vb):.3g}", f"|exponent| <= {MAX_EXPONENT}")
        exact_b = b if isinstance(b, sp.Rational) else None
        if va == 0:
            if vb < 0:
                self.fail(n, "raises 0 to a negative power (a division by zero)", "a positive exponent for base 0")
            v = 0.0 if vb > 0 else 1.0
        else:
            integer = exact_b.q == 1 if exact_b is not None else float(vb).is_integer()
            if va < 0 and not integer:
                self.fail(n, "raises a negative number to a non-integer power (a complex number)",
                          "a non-negative base, or an integer exponent")
            log10 = vb * math.log10(abs(va))
            if log10 > _LOG_MAX or log10 < _LOG_MIN:
                self.fail(n, f"is out of range (about 1e{log10:.0f})", RANGE)
            v = math.copysign(abs(va) ** vb, va if integer and int(vb) % 2 else 1.0)
        if exact_b is not None and exact_b.q != 1:
            self.root_cost(n, a, ba, exact_b)
        bits = ba * max(1, abs(int(exact_b.p))) + bb if exact_b is not None else ba + bb
        if bits > MAX_BITS:
            self.fail(n, f"needs exact numbers of more than {MAX_BITS} bits", "smaller exponents or shorter numbers")
        return self.checked(n, a ** b, v, bits)

    def root_cost(self, n, a, ba, e: sp.Rational):
        """SymPy looks for perfect powers in the exact numbers of a root: bound their size first."""
        cost = ba * 2 if isinstance(a, sp.Integer) else ba * max(abs(int(e.p)), int(e.q))
        if cost > MAX_ROOT_BITS:
            self.fail(n, f"is a root of exact numbers of about {ba} bits (exponent {e})",
                      f"bits times the exponent's numerator or denominator <= {MAX_ROOT_BITS} "
                      "(fewer digits in the numbers or the exponent)")
