r"""Certificate numbers (private; re-exported by
:mod:`lqverify.certificates.format`): what a JSON value denotes as an exact
rational, and the canonical ``"p/q"`` encoding.  Standard library and
``flint`` only.

The grammar (also in ``docs/certificates.md``, "Numbers").  A number is

* a JSON integer, any size (``-?(0|[1-9][0-9]*)``, JSON's own grammar);
* a JSON float literal, meaning the exact binary64 value it rounds to
  (correctly rounded, as Python's ``float`` reads it): ``0.1`` is
  ``3602879701896397/36028797018963968``; one that overflows to infinity
  (``1e400``) is rejected;
* a decimal rational string ``-?[0-9]+(/[0-9]+)?``: ASCII digits, leading
  zeros allowed, an optional ``-`` on ``p`` only, ``q > 0``;
* a hex string ``-?0[xX](H+(\.H*)?|\.H+)([pP][+-]?[0-9]+)?`` (``H`` a hex
  digit, either case): what ``float.hex`` writes; the ``p`` exponent may be
  omitted (it is then 0: ``"0x1.8"`` is 3/2), as C's ``strtod`` and
  ``float.fromhex`` allow.  Its value ``H.H * 2^p`` must be exactly a finite
  binary64 value: a hex string that would round (more than 53 significant
  bits, or below the subnormal grid) or lies beyond the float range is
  rejected, so a hex number always means exactly what is written.

Rejected: a leading ``+`` anywhere but in a hex exponent (``"+5"``,
``"+0x1p0"``; JSON has no ``+5``), spaces, ``_``, non-ASCII digits, decimal
strings with a point or exponent (``"0.5"``, ``"1e3"``), ``"p/0"``,
booleans, ``null``, ``NaN``/``Infinity``.

Work.  No loop's length depends on a number's magnitude: decimal text is
converted by FLINT (``fmpz(text)``, subquadratic, no Python int-to-str digit
limit), hex text by ``int(text, 16)`` (linear), a hex exponent is range
checked before any power is formed, and canonical text of large integers is
FLINT's.  The length of a number's text is bounded by
``CheckerLimits.max_digits`` (checked before conversion).
"""

from __future__ import annotations

import math
import numbers
import re
from decimal import Decimal
from fractions import Fraction
from typing import Any

from ._errors import _beyond, _describe, _fail, _shown
from .exact import fmpq, fmpz

__all__ = ["to_fraction", "canonical_number", "encode_number", "encode_matrix", "encode_vector"]

_RATIONAL_RE = re.compile(r"(-?[0-9]+)(?:/([0-9]+))?")
_HEX_RE = re.compile(
    r"(-?)0[xX](?=[0-9a-fA-F]|\.[0-9a-fA-F])([0-9a-fA-F]*)(?:\.([0-9a-fA-F]*))?(?:[pP]([+-]?[0-9]+))?"
)
# Python's int <-> decimal str refuses more than 4,300 digits (and is
# quadratic); beyond this many bits FLINT converts instead.
_BIG_BITS = 12_000
_SMALL_TEXT = 1_000  # decimal strings up to this length: Python's int()
_LOG10_2 = math.log10(2)
_ZERO = (fmpq(0), "0")


class _Reject(Exception):
    """A value is not a number (``limit=False``) or its text is longer than
    ``max_digits`` (``limit=True``); :meth:`error` adds the field path."""

    def __init__(self, reason: str, *, limit: bool = False):
        super().__init__(reason)
        self.reason = reason
        self.limit = limit

    def error(self, path: str):
        if self.limit:
            return _beyond(f"{path} {self.reason}", "max_digits", path)
        return _fail(f"{path}: {self.reason}", path)


def _int_text(n: int) -> str:
    return str(n) if n.bit_length() < _BIG_BITS else str(fmpz(n))


def _ratio_text(p: int, q: int) -> str:
    """Canonical text of the reduced ``p/q`` (``q > 0``)."""
    return _int_text(p) if q == 1 else f"{_int_text(p)}/{_int_text(q)}"


def _digits_bounds(n: int | fmpz) -> tuple[int, int]:
    """Bounds on the number of decimal digits of ``|n|`` (``n != 0``)."""
    bits = abs(int(n)).bit_length() if isinstance(n, int) else int(abs(n).bit_length())
    return int((bits - 1) * _LOG10_2) + 1, int(bits * _LOG10_2) + 1


def _check_length(p: int | fmpz, q: int | fmpz, max_digits: int | None) -> None:
    """``len(canonical text of p/q) <= max_digits``, decided from bit lengths
    (the text is formed only in the borderline case)."""
    if max_digits is None or p == 0:
        return
    lo_p, hi_p = _digits_bounds(p)
    lo_q, hi_q = (0, 0) if q == 1 else _digits_bounds(q)
    extra = (p < 0) + (q != 1)  # the sign and the slash
    lo, hi = lo_p + lo_q + extra, hi_p + hi_q + extra
    if hi <= max_digits:
        return
    length = lo if lo > max_digits else len(str(fmpq(fmpz(p), fmpz(q))))
    if length > max_digits:
        raise _Reject(f"has {length} characters, more than max_digits = {max_digits}", limit=True)


def _too_long(text: str, max_digits: int | None) -> None:
    if max_digits is not None and len(text) > max_digits:
        raise _Reject(f"has {len(text)} characters, more than max_digits = {max_digits}", limit=True)


def _parse_hex(text: str, m: re.Match) -> tuple[fmpq, str]:
    sign, whole, frac, exp = m.group(1), m.group(2), m.group(3) or "", m.group(4)
    mantissa = int((whole + frac) or "0", 16)  # base 16: linear, no digit limit
    if mantissa == 0:
        return fmpq(0), "0"
    if exp is None:
        exponent = 0
    else:
        # Leading zeros are dropped before int() (which refuses more than
        # 4,300 digits): the exponent's digits may be any number.
        digits = exp.lstrip("+-").lstrip("0") or "0"
        if len(digits) > 18:
            # |p| >= 10^18: no mantissa that fits in memory brings it into range
            side = "smaller than any non-zero" if exp.startswith("-") else "larger than any finite"
            raise _Reject(f"hex float {_shown(text)} is {side} binary64 value")
        exponent = -int(digits) if exp.startswith("-") else int(digits)
    exponent -= 4 * len(frac)
    top = exponent + mantissa.bit_length()  # the value lies in [2^(top-1), 2^top)
    if top > 1024:
        raise _Reject(f"hex float {_shown(text)} is larger than any finite binary64 value")
    if top <= -1074:
        raise _Reject(f"hex float {_shown(text)} is smaller than any non-zero binary64 value")
    zeros = (mantissa & -mantissa).bit_length() - 1
    odd, e2 = mantissa >> zeros, exponent + zeros  # value = odd * 2^e2, odd odd
    if odd.bit_length() > 53 or e2 < -1074:
        raise _Reject(
            f"hex float {_shown(text)} is not exactly a binary64 value "
            "(it has more than 53 significant bits or lies below the subnormal grid; "
            "float.fromhex would round it)"
        )
    p, q = (odd << e2, 1) if e2 >= 0 else (odd, 1 << -e2)
    if sign:
        p = -p
    return fmpq(p, q), _ratio_text(p, q)


def _parse_string(text: str, max_digits: int | None) -> tuple[fmpq, str]:
    if text[:2] == "0x" or text[:3] == "-0x":
        # Fast path for exactly what float.hex writes (the producer's
        # witnesses): such a text is in the grammar and denotes a finite
        # binary64 value exactly; anything else takes the general path.
        try:
            x = float.fromhex(text)
        except (ValueError, OverflowError):
            pass
        else:
            if x.hex() == text and (max_digits is None or len(text) <= max_digits):
                if x == 0.0:
                    return _ZERO
                p, q = x.as_integer_ratio()
                return fmpq(p, q), (str(p) if q == 1 else f"{p}/{q}")
    m = _RATIONAL_RE.fullmatch(text)
    if m is not None:
        _too_long(text, max_digits)
        p_text, q_text = m.group(1), m.group(2)
        if len(text) <= _SMALL_TEXT:
            p, q = int(p_text), (1 if q_text is None else int(q_text))
            if q == 0:
                raise _Reject(f"{_shown(text)} has a zero denominator")
            g = math.gcd(p, q)
            p, q = p // g, q // g
            return fmpq(p, q), _ratio_text(p, q)
        fp = fmpz(p_text)  # FLINT: subquadratic, no digit limit
        fq = fmpz(1) if q_text is None else fmpz(q_text)
        if fq == 0:
            raise _Reject(f"{_shown(text)} has a zero denominator")
        value = fmpq(fp, fq)
        return value, str(value)
    m = _HEX_RE.fullmatch(text)
    if m is not None:
        _too_long(text, max_digits)
        return _parse_hex(text, m)
    raise _Reject(
        f"{_shown(text)} is not a number; use a JSON number, an exact rational "
        f"string 'p/q' or 'p', or a hex float string like '0x1.8p+1'"
    )


def _exact(x: Any, max_digits: int | None = None) -> tuple[fmpq, str]:
    """``(value, canonical text)`` of a certificate number; raises
    :class:`_Reject`.  ``max_digits`` bounds the length of a string's text
    and the canonical text of an in-memory integer or rational (a JSON
    literal's length is checked when the JSON is parsed)."""
    kind = type(x)
    if kind is float:
        if x == 0.0:  # the bulk of identity and zero matrices (and -0.0)
            return _ZERO
        if x - x != 0.0:  # inf or nan
            raise _Reject(f"expected a finite number, found {x!r}")
        p, q = x.as_integer_ratio()
        return fmpq(p, q), (str(p) if q == 1 else f"{p}/{q}")
    if kind is int:
        _check_length(x, 1, max_digits)
        return fmpq(x), _int_text(x)
    if kind is str:
        return _parse_string(x, max_digits)
    if isinstance(x, bool):
        raise _Reject(f"expected a number, found {_describe(x)}")
    if isinstance(x, fmpq):
        _check_length(x.p, x.q, max_digits)
        return x, str(x)
    if isinstance(x, fmpz):
        _check_length(x, 1, max_digits)
        return fmpq(x), str(x)
    if isinstance(x, Fraction):
        _check_length(x.numerator, x.denominator, max_digits)
        return fmpq(x.numerator, x.denominator), _ratio_text(x.numerator, x.denominator)
    if isinstance(x, int):
        return _exact(int(x), max_digits)
    if isinstance(x, float):  # numpy.float64 and other float subclasses
        return _exact(float(x), max_digits)
    if isinstance(x, str):
        return _parse_string(str(x), max_digits)
    if isinstance(x, Decimal):
        if not x.is_finite():
            raise _Reject(f"expected a finite number, found {x!r}")
        return _exact(Fraction(x), max_digits)
    if isinstance(x, numbers.Integral):
        return _exact(int(x), max_digits)
    if isinstance(x, numbers.Rational):
        return _exact(Fraction(int(x.numerator), int(x.denominator)), max_digits)
    if isinstance(x, numbers.Real):
        value = float(x)
        if not math.isfinite(value):
            raise _Reject(f"expected a finite number, found {x!r}")
        return _exact(value, max_digits)
    raise _Reject(f"expected a number, found {_describe(x)}")


def _to_fmpq(x: Any, *, path: str = "value", max_digits: int | None = None) -> fmpq:
    try:
        return _exact(x, max_digits)[0]
    except _Reject as exc:
        raise exc.error(path) from None


def to_fraction(x: Any, *, path: str = "value") -> Fraction:
    """The exact rational a certificate number denotes.

    Parameters
    ----------
    x : int, float, str, Fraction, fmpq, fmpz, Decimal or numbers.Real
        A JSON value (``int``, ``float``, ``str``) or, for the producer, any
        exact or binary number (``numpy.float64`` is a ``float``;
        ``numpy.int64`` and ``numpy.float32`` convert exactly).  A float
        means its exact binary64 value.  Strings follow the grammar of the
        module docstring.
    path : str, default "value"
        The field path used in error messages (keyword-only).

    Returns
    -------
    Fraction
        The exact value.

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
    if isinstance(x, Fraction):
        return x
    if type(x) is int:
        return Fraction(x)
    if type(x) is float:
        if not math.isfinite(x):
            raise _fail(f"{path}: expected a finite number, found {x!r}", path)
        return Fraction(x)
    value = _to_fmpq(x, path=path)
    return Fraction(int(value.p), int(value.q))


def canonical_number(x: Any) -> str:
    """The canonical encoding of a number: reduced ``"p/q"``, or ``"p"``
    when the denominator is 1 (any size: large integers are written by
    FLINT, without Python's int-to-str digit limit).

    Parameters
    ----------
    x : int, float, str, Fraction, fmpq, fmpz, Decimal or numbers.Real
        A certificate number, as for :func:`to_fraction`.

    Returns
    -------
    str
        The canonical text (``-0.0`` is ``"0"``).

    Raises
    ------
    CertificateFormatError
        For a boolean, ``None``, a non-finite float, a malformed string or
        any other type (the field path in the message is ``"value"``).

    Examples
    --------
    >>> canonical_number(0.75), canonical_number("6/3"), canonical_number(-0.0)
    ('3/4', '2', '0')
    """
    try:
        return _exact(x)[1]
    except _Reject as exc:
        raise exc.error("value") from None


def encode_number(x: Any) -> str:
    """Encode a number for a certificate file, exactly (the canonical
    ``"p/q"`` string).

    A float is encoded as its exact binary64 value, so writing
    ``encode_number(x)`` loses nothing; writing the float itself as a JSON
    number is equally exact and more readable.

    Parameters
    ----------
    x : int, float, str, Fraction, fmpq, fmpz, Decimal or numbers.Real
        A certificate number, as for :func:`to_fraction`.

    Returns
    -------
    str
        :func:`canonical_number` of ``x``.

    Raises
    ------
    CertificateFormatError
        For a boolean, ``None``, a non-finite float, a malformed string or
        any other type (the field path in the message is ``"value"``).
    """
    return canonical_number(x)


def encode_matrix(rows: Any) -> list[list[str]]:
    """Encode a matrix (a sequence of rows, or a 2-D array) as rows of
    exact ``"p/q"`` strings.

    Parameters
    ----------
    rows : sequence of sequence of numbers, or ndarray
        The matrix; each entry is a certificate number (see
        :func:`to_fraction`).

    Returns
    -------
    list of list of str
        :func:`encode_number` of each entry.

    Raises
    ------
    CertificateFormatError
        For a boolean, ``None``, a non-finite float, a malformed string or
        any other type (the field path in the message is ``"value"``).

    Examples
    --------
    >>> encode_matrix([[0.5, 1], [Fraction(1, 3), -2]])
    [['1/2', '1'], ['1/3', '-2']]
    """
    return [[encode_number(x) for x in row] for row in rows]


def encode_vector(entries: Any) -> list[str]:
    """Encode a vector (a sequence or 1-D array) as exact ``"p/q"`` strings.

    Parameters
    ----------
    entries : sequence of numbers, or ndarray
        The entries; each is a certificate number (see :func:`to_fraction`).

    Returns
    -------
    list of str
        :func:`encode_number` of each entry.

    Raises
    ------
    CertificateFormatError
        For a boolean, ``None``, a non-finite float, a malformed string or
        any other type (the field path in the message is ``"value"``).
    """
    return [encode_number(x) for x in entries]


def _is_number_string(text: str) -> bool:
    return _RATIONAL_RE.fullmatch(text) is not None or _HEX_RE.fullmatch(text) is not None
