"""Translate SymPy expressions into CasADi SX graphs.

A small structural translator (Add, Mul, Pow, the elementary functions): each
distinct SymPy sub-expression becomes one SX node, so shared terms are computed
once in the generated C. Traversal follows SymPy's canonical argument order,
which keeps code generation deterministic.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

__all__ = ["SympyToCasadi"]

_FUNCS = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.atan: ca.atan,
    sp.asin: ca.asin, sp.acos: ca.acos, sp.Abs: ca.fabs, sp.sign: ca.sign,
}


class SympyToCasadi:
    """Map SymPy symbols to SX symbols, then convert expressions with a shared memo.

    Calling the instance on a SymPy expression (or matrix) returns its CasADi SX; each distinct
    sub-expression becomes one node, shared by every expression converted by the same instance.

    Parameters
    ----------
    mapping : dict of sympy.Symbol to casadi.SX
        The SX counterpart of every symbol the expressions may contain.

    Raises
    ------
    KeyError
        (On a call) an expression contains a symbol ``mapping`` lacks.
    NotImplementedError
        (On a call) a function or condition with no CasADi translation.

    Examples
    --------
    >>> from fopid.derive.codegen import SympyToCasadi
    >>> import casadi as ca, sympy as sp
    >>> x, X = sp.Symbol("x"), ca.SX.sym("x")
    >>> conv = SympyToCasadi({x: X})
    >>> ca.Function("f", [X], [conv(x ** 2 + 1)])(3.0).full().item()
    10.0
    """

    def __init__(self, mapping: dict[sp.Symbol, ca.SX]):
        self._memo: dict[sp.Basic, ca.SX] = dict(mapping)

    def __call__(self, expr) -> ca.SX:
        if isinstance(expr, sp.MatrixBase):
            rows = [[self(expr[i, j]) for j in range(expr.shape[1])] for i in range(expr.shape[0])]
            return ca.vertcat(*[ca.horzcat(*r) for r in rows])
        return self._convert(sp.sympify(expr))

    def _convert(self, e: sp.Basic) -> ca.SX:
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            out = ca.SX(float(e))
        elif e.is_Symbol:
            raise KeyError(f"symbol {e} has no CasADi counterpart")
        elif e.is_Add:
            args = [self._convert(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out + a
        elif e.is_Mul:
            args = [self._convert(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out * a
        elif e.is_Pow:
            base, ex = e.args
            b = self._convert(base)
            if ex == sp.Rational(1, 2):
                out = ca.sqrt(b)
            elif ex == -1:
                out = 1 / b
            elif ex.is_Integer and ex < 0:
                out = 1 / ca.constpow(b, float(-ex))
            elif ex.is_Number:
                out = ca.constpow(b, float(ex))
            else:
                out = b ** self._convert(ex)
        elif e.func in _FUNCS:
            out = _FUNCS[e.func](*[self._convert(a) for a in e.args])
        elif isinstance(e, sp.Piecewise):
            out = self._piecewise(e)
        else:
            raise NotImplementedError(f"no CasADi translation for {e.func.__name__}")
        self._memo[e] = out
        return out

    def _piecewise(self, e: sp.Piecewise) -> ca.SX:
        out = None
        for val, cond in reversed(e.args):
            v = self._convert(val)
            if cond is sp.true:
                out = v
                continue
            c = self._condition(cond)
            out = ca.if_else(c, v, out if out is not None else ca.SX(float("nan")))
        return out

    def _condition(self, c) -> ca.SX:
        ops = {sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
               sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b}
        if type(c) in ops:
            return ops[type(c)](self._convert(c.lhs), self._convert(c.rhs))
        raise NotImplementedError(f"no CasADi translation for condition {c}")
