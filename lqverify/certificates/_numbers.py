"""Certificate numbers (private; re-exported by
:mod:`lqverify.certificates.format`, whose docstring states the grammar):
what a JSON value denotes as an exact rational, and the canonical
``"p/q"`` encoding.  Standard library and ``flint`` only.
"""

from __future__ import annotations

import math
import numbers
import re
from decimal import Decimal
from fractions import Fraction
from typing import Any

from ._errors import _describe, _fail
from .exact import fmpq, fmpz

__all__ = ["to_fraction", "canonical_number", "encode_number", "encode_matrix", "encode_vector"]


_RATIONAL_RE = re.compile(r"(-?[0-9]+)(?:/([0-9]+))?")
_HEX_RE = re.compile(
    r"(-?)0[xX](?=[0-9a-fA-F]|\.[0-9a-fA-F])([0-9a-fA-F]*)(?:\.([0-9a-fA-F]*))?(?:[pP]([+-]?[0-9]+))?"
)


def _parse_number_string(text: str, path: str) -> Fraction:
    m = _RATIONAL_RE.fullmatch(text)
    if m is not None:
        try:
            p = int(m.group(1))
            q = int(m.group(2)) if m.group(2) is not None else 1
        except ValueError as exc:  # more digits than int() allows
            raise _fail(f"{path}: number string is too long ({exc})", path) from None
        if q == 0:
            raise _fail(f"{path}: {text!r} has a zero denominator", path)
        return Fraction(p, q)
    m = _HEX_RE.fullmatch(text)
    if m is not None:
        sign, whole, frac, exp = m.group(1), m.group(2), m.group(3) or "", m.group(4) or "0"
        try:
            exponent = int(exp)
        except ValueError:
            raise _fail(f"{path}: hex float {text!r} has an absurd exponent", path) from None
        mantissa = int((whole + frac) or "0", 16)
        if mantissa == 0:
            return Fraction(0)
        exponent -= 4 * len(frac)
        top = exponent + mantissa.bit_length()  # value lies in [2^(top-1), 2^top)
        if top > 1024:
            raise _fail(f"{path}: hex float {text!r} is larger than any finite binary64 value", path)
        if top < -1074:
            raise _fail(f"{path}: hex float {text!r} is smaller than any non-zero binary64 value", path)
        exact = Fraction(mantissa) * (Fraction(2) ** exponent)
        try:
            as_float = float.fromhex(text)
        except (OverflowError, ValueError):
            raise _fail(f"{path}: hex float {text!r} is not a finite binary64 value", path) from None
        if Fraction(abs(as_float)) != exact:
            raise _fail(
                f"{path}: hex float {text!r} is not exactly a binary64 value "
                f"(float.fromhex would round it)",
                path,
            )
        return -exact if sign else exact
    raise _fail(
        f"{path}: {text!r} is not a number; use a JSON number, an exact rational "
        f"string 'p/q' or 'p', or a hex float string like '0x1.8p+1'",
        path,
    )


def to_fraction(x: Any, *, path: str = "value") -> Fraction:
    """The exact rational a certificate number denotes.

    Parameters
    ----------
    x : int, float, str, Fraction, fmpq, fmpz, Decimal or numbers.Real
        A JSON value (``int``, ``float``, ``str``) or, for the producer, any
        exact or binary number (``numpy.float64`` is a ``float``;
        ``numpy.int64`` and ``numpy.float32`` convert exactly).  A float
        means its exact binary64 value.
    path : str, keyword-only
        The field path used in error messages.

    Returns
    -------
    Fraction

    Raises
    ------
    CertificateFormatError
        For a boolean, ``None``, a non-finite float, a malformed string or
        any other type.

    Examples
    --------
    >>> to_fraction(0.5), to_fraction("-3/6"), to_fraction("0x1.8p+1")
    (Fraction(1, 2), Fraction(-1, 2), Fraction(3, 1))
    """
    if isinstance(x, bool):
        raise _fail(f"{path}: expected a number, found {_describe(x)}", path)
    if isinstance(x, Fraction):
        return x
    if isinstance(x, int):
        return Fraction(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise _fail(f"{path}: expected a finite number, found {x!r}", path)
        return Fraction(x)
    if isinstance(x, str):
        return _parse_number_string(x, path)
    if isinstance(x, fmpq):
        return Fraction(int(x.p), int(x.q))
    if isinstance(x, fmpz):
        return Fraction(int(x))
    if isinstance(x, Decimal):
        if not x.is_finite():
            raise _fail(f"{path}: expected a finite number, found {x!r}", path)
        return Fraction(x)
    if isinstance(x, numbers.Integral):
        return Fraction(int(x))
    if isinstance(x, numbers.Rational):
        return Fraction(int(x.numerator), int(x.denominator))
    if isinstance(x, numbers.Real):
        value = float(x)
        if not math.isfinite(value):
            raise _fail(f"{path}: expected a finite number, found {x!r}", path)
        return Fraction(value)
    raise _fail(f"{path}: expected a number, found {_describe(x)}", path)


def canonical_number(x: Any) -> str:
    """The canonical encoding of a number: reduced ``"p/q"``, or ``"p"``
    when the denominator is 1.

    Examples
    --------
    >>> canonical_number(0.75), canonical_number("6/3"), canonical_number(-0.0)
    ('3/4', '2', '0')
    """
    fr = to_fraction(x)
    return str(fr.numerator) if fr.denominator == 1 else f"{fr.numerator}/{fr.denominator}"


def encode_number(x: Any) -> str:
    """Encode a number for a certificate file, exactly (the canonical
    ``"p/q"`` string).

    A float is encoded as its exact binary64 value, so writing
    ``encode_number(x)`` loses nothing; writing the float itself as a JSON
    number is equally exact and more readable.
    """
    return canonical_number(x)


def encode_matrix(rows: Any) -> list[list[str]]:
    """Encode a matrix (a sequence of rows, or a 2-D array) as rows of
    exact ``"p/q"`` strings.

    Examples
    --------
    >>> encode_matrix([[0.5, 1], [Fraction(1, 3), -2]])
    [['1/2', '1'], ['1/3', '-2']]
    """
    return [[encode_number(x) for x in row] for row in rows]


def encode_vector(entries: Any) -> list[str]:
    """Encode a vector (a sequence or 1-D array) as exact ``"p/q"`` strings."""
    return [encode_number(x) for x in entries]


def _is_number_string(text: str) -> bool:
    return _RATIONAL_RE.fullmatch(text) is not None or _HEX_RE.fullmatch(text) is not None
