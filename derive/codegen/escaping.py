"""Escaping: every value a template emits from a model passes through one of these filters.

Names used in code are identifiers (``ident``, ``cprefix``); text goes into a Python
string literal (``pyrepr``), a Python docstring or comment (``pydoc``, ``oneline``), a
C comment (``ccomment``) or a C string literal (``cstr``); numbers through ``cfloat``.
tests/derive/test_model_injection.py checks that no template emits model data otherwise.
"""
from __future__ import annotations

import math
import re

__all__ = ["C_PREFIX", "FILTERS", "IDENTIFIER", "ccomment", "cfloat", "cint", "cprefix", "cstr", "ident", "oneline",
           "pydoc", "pyrepr"]

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
C_PREFIX = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z|\Z")
_LITERAL_TYPES = (str, int, float, bool, type(None))


def ident(value) -> str:
    """A name used in code: ``[A-Za-z][A-Za-z0-9_]*`` without ``__``.

    Parameters
    ----------
    value : str
        The candidate name (a model's joint, a kernel, a module).

    Returns
    -------
    str
        ``value`` itself.

    Raises
    ------
    ValueError
        If ``value`` is not such a string.

    Examples
    --------
    >>> from fopid.derive.codegen import ident
    >>> ident("theta_1")
    'theta_1'
    """
    if not isinstance(value, str) or not IDENTIFIER.match(value) or "__" in value:
        raise ValueError(f"generated code: {value!r:.80} is not an identifier")
    return value


def cprefix(value) -> str:
    """The prefix of C names (``fopid_``; may be empty or start with ``_``).

    Parameters
    ----------
    value : str
        The candidate prefix.

    Returns
    -------
    str
        ``value`` itself.

    Raises
    ------
    ValueError
        If ``value`` is not empty and not a C identifier.

    Examples
    --------
    >>> from fopid.derive.codegen import cprefix
    >>> cprefix("")
    ''
    """
    if not isinstance(value, str) or not C_PREFIX.match(value):
        raise ValueError(f"generated code: {value!r:.80} is not a C identifier prefix")
    return value


def _literal(x) -> bool:
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, _LITERAL_TYPES):
        return True
    if isinstance(x, (list, tuple)):
        return all(_literal(v) for v in x)
    if isinstance(x, dict):
        return all(_literal(k) and _literal(v) for k, v in x.items())
    return False


def pyrepr(x) -> str:
    """A Python literal of a string, number, bool, None or a list/tuple/dict of them.

    Parameters
    ----------
    x : object
        The value; floats must be finite.

    Returns
    -------
    str
        Its ``repr``, which Python reads back as the same value.

    Raises
    ------
    ValueError
        If ``x`` (or an element of it) is of another type or not finite.

    Examples
    --------
    >>> from fopid.derive.codegen import pyrepr
    >>> pyrepr({"a": [1, 2.5]})
    "{'a': [1, 2.5]}"
    """
    if not _literal(x):
        raise ValueError(f"generated code: {type(x).__name__} is not a Python literal")
    return repr(x)


def oneline(text) -> str:
    """One line of printable text (each other character, newlines and U+2028 included, becomes a space).

    Parameters
    ----------
    text : object
        The text (converted with ``str``).

    Returns
    -------
    str
        The text on one line.

    Examples
    --------
    >>> from fopid.derive.codegen import oneline
    >>> oneline("a" + chr(10) + "b")
    'a b'
    """
    return "".join(ch if ch.isprintable() else " " for ch in str(text))


def pydoc(text) -> str:
    """Text inside a ``\"\"\"`` docstring: one printable line, backslashes and quotes escaped.

    The docstring's value is the text.

    Parameters
    ----------
    text : object
        The text (converted with ``str``).

    Returns
    -------
    str
        The escaped line.

    Examples
    --------
    >>> from fopid.derive.codegen import pydoc
    >>> print(pydoc('say "hi"'))
    say \\"hi\\"
    """
    return oneline(text).replace("\\", "\\\\").replace('"', '\\"')


def ccomment(text) -> str:
    """Text inside a C ``/* */`` comment.

    Printable ASCII only (others become ``?``), no ``/*``, ``*/`` or trigraph ``??``.

    Parameters
    ----------
    text : object
        The text (converted with ``str``).

    Returns
    -------
    str
        The text, safe between ``/*`` and ``*/``.

    Examples
    --------
    >>> from fopid.derive.codegen import ccomment
    >>> ccomment("a */ b")
    'a * / b'
    """
    out = "".join(ch if " " <= ch <= "~" else "?" for ch in str(text))
    while "*/" in out or "/*" in out or "??" in out:
        out = out.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
    return out


def cstr(text) -> str:
    """A C string literal of the text (quotes included).

    Printable ASCII stands as itself except ``\\``, ``"`` and ``?`` (escaped); everything else becomes
    octal escapes of its UTF-8 bytes.

    Parameters
    ----------
    text : object
        The text (converted with ``str``).

    Returns
    -------
    str
        The C literal, quotes included.

    Examples
    --------
    >>> from fopid.derive.codegen import cstr
    >>> print(cstr("rad/s?"))
    "rad/s\\?"
    """
    out = []
    for byte in str(text).encode("utf-8"):
        ch = chr(byte)
        if ch in '\\"?':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def cint(x) -> str:
    """An integer (a count: a length, a size) as a Python/C integer literal.

    Parameters
    ----------
    x : int
        The count; a bool, a float or a string is refused.

    Returns
    -------
    str
        Its decimal literal.

    Raises
    ------
    TypeError
        ``x`` is not an integer.
    """
    if isinstance(x, bool) or not isinstance(x, int):
        raise TypeError(f"cint: {x!r} is not an integer")
    return str(int(x))


def cfloat(x) -> str:
    """A finite number as a Python/C double literal.

    Parameters
    ----------
    x : float
        The number (anything ``float`` accepts).

    Returns
    -------
    str
        Its shortest round-trip ``repr``.

    Raises
    ------
    ValueError
        If the number is not finite.

    Examples
    --------
    >>> from fopid.derive.codegen import cfloat
    >>> cfloat(0.1)
    '0.1'
    """
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"generated code: {v!r} is not a finite number")
    return repr(v)


FILTERS = {"ident": ident, "cprefix": cprefix, "pyrepr": pyrepr, "oneline": oneline, "pydoc": pydoc,
           "ccomment": ccomment, "cstr": cstr, "cfloat": cfloat, "cint": cint}
