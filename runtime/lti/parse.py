"""The expression grammar of FOTF strings (a small recursive-descent parser, no ``eval``),
and the text forms of an FOTF (``str``, ``repr``, LaTeX).

Grammar (whitespace is ignored; ``^`` and ``**`` are the same operator)::

    expr     := term (("+" | "-") term)*
    term     := unary (("*" | "/")? unary)*        juxtaposition multiplies: 0.8s^2.2, 2(s+1)
    unary    := ("+" | "-") unary | power
    power    := atom (("^" | "**") exponent)?
    exponent := ("+" | "-")* (NUMBER | "(" expr ")")  a constant
    atom     := NUMBER | "s" | "(" expr ")" | "exp" "(" expr ")"
    NUMBER   := digits ["." digits] [("e" | "E") ["+" | "-"] digits]   (also ".5")

``s^a`` (and any monomial ``c s^a``, c > 0) takes any real exponent; other groups take
integer exponents only;
``exp(...)`` takes ``-T s`` (T >= 0 [s]) only: a delay. ``"-s^2"`` is ``-(s^2)``.

Errors are :class:`ExpressionError` (a ``ValueError``, one line) naming the argument, what is
wrong, the 1-based character position (also in ``.position``) and the text.
"""
from __future__ import annotations

import math
import re

from .fotf import DIGITS, FOTF, constant_poly, term_key, sorted_terms, exp_delay

__all__ = ["MAX_LENGTH", "MAX_DEPTH", "ExpressionError", "parse", "format_poly", "format_fotf",
           "latex_fotf"]

#: Longest expression accepted [characters], and deepest nesting of parentheses.
MAX_LENGTH = 10_000
MAX_DEPTH = 100

_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_]\w*)"
                    r"|(?P<op>\*\*|[-+*/^()]))")


class ExpressionError(ValueError):
    """A malformed FOTF expression; ``position`` is the 1-based character index.

    Parameters
    ----------
    argname : str
        The argument's name in the message.
    text : str
        The expression.
    pos : int
        The 0-based index of the problem in ``text``.
    what : str
        What is wrong there.
    """

    def __init__(self, argname: str, text: str, pos: int, what: str):
        self.position = pos + 1
        super().__init__(f"{argname}: {what} at character {pos + 1} of {text!r}")


class _Parser:
    def __init__(self, text: str, argname: str):
        self.text, self.argname = text, argname
        self.tokens = []  # (kind, value, position)
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                if text[pos:].strip() == "":
                    break
                bad = pos + (len(text[pos:]) - len(text[pos:].lstrip()))
                raise self.error(bad, f"unexpected character {text[bad]!r}")
            kind = m.lastgroup
            start = m.start(kind)
            self.tokens.append((kind, m.group(kind), start))
            pos = m.end()
        self.tokens.append(("end", "", len(text.rstrip()) if text.strip() else 0))
        self.i = 0
        self.depth = 0

    def error(self, pos: int, what: str) -> ExpressionError:
        # an algebra error's own prefix (num:, den:, power:, ...) is replaced by the argument's name
        what = re.sub(r"^(num|den|power|operand|divisor|delay): ", "", what)
        return ExpressionError(self.argname, self.text, pos, what)

    def peek(self):
        return self.tokens[self.i]

    def take(self):
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expect(self, value: str):
        kind, v, pos = self.take()
        if v != value or kind != "op":
            raise self.error(pos, f"expected {value!r}, found {_describe(kind, v)}")

    def parse(self) -> FOTF:
        if self.peek()[0] == "end":
            raise self.error(0, "empty expression")
        g = self.expr()
        kind, v, pos = self.peek()
        if kind != "end":
            raise self.error(pos, f"unexpected {_describe(kind, v)}")
        return g

    def expr(self) -> FOTF:
        g = self.term()
        while self.peek()[1] in ("+", "-") and self.peek()[0] == "op":
            op = self.take()[1]
            h = self.term()
            g = g + h if op == "+" else g - h
        return g

    def term(self) -> FOTF:
        g = self.unary()
        while True:
            kind, v, pos = self.peek()
            if kind == "op" and v in ("*", "/"):
                self.take()
                h = self.unary()
                if v == "*":
                    g = g * h
                else:
                    if h.is_zero:
                        raise self.error(pos, "division by zero")
                    g = g / h
            elif kind in ("num", "name") or (kind == "op" and v == "("):
                prev = self.tokens[self.i - 1]
                if kind == "num" and prev[0] == "num":
                    raise self.error(pos, "two numbers in a row (a missing operator?)")
                g = g * self.unary()  # juxtaposition: 0.8s^2.2, 2(s + 1), (s + 1)(s + 2)
            else:
                return g

    def unary(self) -> FOTF:
        kind, v, pos = self.peek()
        if kind == "op" and v in ("+", "-"):
            self.take()
            g = self.unary()
            return -g if v == "-" else g
        return self.power()

    def power(self) -> FOTF:
        start = self.peek()[2]
        base, _ = self.atom()
        kind, v, pos = self.peek()
        if kind == "op" and v in ("^", "**"):
            self.take()
            e = self.exponent()
            try:
                return base ** e
            except (ValueError, ZeroDivisionError) as exc:
                raise self.error(start, str(exc)) from None
        return base

    def exponent(self) -> float:
        sign = 1.0
        while self.peek()[0] == "op" and self.peek()[1] in ("+", "-"):
            if self.take()[1] == "-":
                sign = -sign
        kind, v, pos = self.peek()
        if kind == "num":
            self.take()
            return sign * self.number(v, pos)
        if kind == "op" and v == "(":
            self.take()
            self.enter(pos)
            g = self.expr()
            self.expect(")")
            self.depth -= 1
            c = _constant(g)
            if c is None:
                raise self.error(pos, "an exponent must be a constant")
            return sign * c
        raise self.error(pos, f"expected an exponent (a number), found {_describe(kind, v)}")

    def number(self, v: str, pos: int) -> float:
        x = float(v)
        if not math.isfinite(x):
            raise self.error(pos, f"number {v} is not finite")
        return x

    def enter(self, pos: int):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(pos, f"parentheses nested deeper than {MAX_DEPTH}")

    def atom(self) -> tuple[FOTF, bool]:
        kind, v, pos = self.take()
        if kind == "num":
            return FOTF._make(constant_poly(self.number(v, pos)), constant_poly(1.0)), False
        if kind == "name":
            if v == "s":
                return FOTF._make({(1.0, 0.0): 1.0}, constant_poly(1.0)), True
            if v == "exp":
                k2, v2, p2 = self.peek()
                if not (k2 == "op" and v2 == "("):
                    raise self.error(p2, "expected '(' after exp")
                self.take()
                self.enter(p2)
                g = self.expr()
                self.expect(")")
                self.depth -= 1
                return self.delay(g, p2), False
            raise self.error(pos, f"unknown name {v!r} (only s and exp(-T s) are known)")
        if kind == "op" and v == "(":
            self.enter(pos)
            g = self.expr()
            self.expect(")")
            self.depth -= 1
            return g, False
        raise self.error(pos, f"expected a number, s, exp( or '(', found {_describe(kind, v)}")

    def delay(self, g: FOTF, pos: int) -> FOTF:
        c = _constant(g)
        if c == 0.0:
            return FOTF._make(constant_poly(1.0), constant_poly(1.0))
        mono = None if g.is_zero or len(g._num) != 1 or len(g._den) != 1 else (g.num_terms[0], g.den_terms[0])
        if mono and mono[0][1] - mono[1][1] == 1.0 and mono[0][2] == mono[1][2] == 0.0:
            T = -mono[0][0] / mono[1][0]
            if T >= 0:
                try:
                    return exp_delay(T)
                except ValueError as exc:
                    raise self.error(pos, str(exc)) from None
        raise self.error(pos, "exp() takes -T s with T >= 0 (a delay of T seconds) only")


def _constant(g: FOTF) -> float | None:
    if g.is_zero:
        return 0.0
    if len(g._num) == 1 and len(g._den) == 1:
        (an, tn), cn = next(iter(g._num.items()))
        (ad, td), cd = next(iter(g._den.items()))
        if an == ad and tn == td:
            return cn / cd
    return None


def _describe(kind: str, v: str) -> str:
    return "the end of the expression" if kind == "end" else repr(v)


def parse(text: str, argname: str = "expression") -> FOTF:
    """Parse an FOTF expression (grammar in the module docstring).

    Parameters
    ----------
    text : str
        E.g. ``"1/(0.8s^2.2+0.5s^0.9+1)"``, ``"-2s^0.63-4"``, ``"(s+1)^2/(s^1.5+1)*exp(-0.1s)"``.
    argname : str
        The name used in error messages.

    Returns
    -------
    FOTF

    Raises
    ------
    ExpressionError
        With the 1-based character position of the problem.
    """
    if not isinstance(text, str):
        raise ValueError(f"{argname}: expected a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ValueError(f"{argname}: {len(text)} characters; allowed: at most {MAX_LENGTH}")
    p = _Parser(text, argname)
    try:
        return p.parse()
    except ExpressionError:
        raise
    except (ValueError, ZeroDivisionError) as exc:
        # an algebra error (exponent out of range, non-causal delay, zero divisor) at the current token
        pos = p.tokens[max(p.i - 1, 0)][2]
        raise p.error(pos, str(exc)) from None


# --- text forms -----------------------------------------------------------------------------------

def _num_text(x: float, exact: bool) -> str:
    if exact:
        r = repr(float(x))
        return r[:-2] if r.endswith(".0") else r
    return f"{x:.{DIGITS}g}"


def _term_text(c: float, a: float, t: float, exact: bool, latex: bool = False) -> tuple[str, bool]:
    """(text of |c| s^a e^{-t s}, negative?)."""
    neg = c < 0
    c = abs(c)
    parts = []
    ctext = _num_text(c, exact)
    if (a == 0.0 and not t) or ctext != "1":
        parts.append(ctext)
    if a != 0.0:
        if a == 1.0:
            parts.append("s")
        elif latex:
            parts.append(f"s^{{{_num_text(a, exact)}}}")
        else:
            parts.append(f"s^{_num_text(a, exact)}")
    if t:
        parts.append(f"e^{{-{_num_text(t, exact)}s}}" if latex else f"exp(-{_num_text(t, exact)}s)")
    sep = " " if latex else ("*" if t else "")
    if t and not latex:
        # 0.5s^0.9*exp(-0.2s): the delay factor needs an explicit product
        text = "".join(parts[:-1]) + ("*" if len(parts) > 1 else "") + parts[-1]
    else:
        text = sep.join(parts) if latex else "".join(parts)
    return text, neg


def format_poly(p: dict, exact: bool = False, latex: bool = False) -> str:
    """A quasi-polynomial as FOMCON text, highest exponent first: ``0.8s^2.2 + 0.5s^0.9 + 1``."""
    if not p:
        return "0"
    out = ""
    for i, ((a, t), c) in enumerate(sorted_terms(p)):
        text, neg = _term_text(c, a, t, exact, latex)
        if i == 0:
            out = ("-" if neg else "") + text
        else:
            out += (" - " if neg else " + ") + text
    return out


def _split_delay(g: FOTF) -> tuple[dict, dict, float]:
    if g.has_internal_delay:
        return g._num, g._den, 0.0
    d = g.delay
    return {term_key(a, t - d): c for (a, t), c in g._num.items()}, g._den, d


def format_fotf(g: FOTF) -> str:
    """``str(G)``: ``1 / (0.8s^2.2 + 0.5s^0.9 + 1)``, ``(s + 1) / s^1.5 * exp(-0.1s)``; parseable by :func:`parse`."""
    num, den, d = _split_delay(g)
    n = format_poly(num)
    if len(num) > 1 and (den != constant_poly(1.0) or d):
        n = f"({n})"
    out = n
    if den != constant_poly(1.0):
        dt = format_poly(den)
        out += f" / ({dt})" if len(den) > 1 or dt.startswith("-") or "*" in dt else f" / {dt}"
    if d:
        out += f" * exp(-{_num_text(d, False)}s)"
    return out


def latex_fotf(g: FOTF) -> str:
    num, den, d = _split_delay(g)
    n = format_poly(num, latex=True)
    tail = f" e^{{-{_num_text(d, False)}s}}" if d else ""
    if den == constant_poly(1.0):
        return (f"\\left({n}\\right)" if tail and len(num) > 1 else n) + tail
    return f"\\frac{{{n}}}{{{format_poly(den, latex=True)}}}{tail}"
