r"""The lqverify certificate file format (version 1): numbers, canonical
encodings, fingerprints and structural validation.

A certificate is one JSON object::

    {
      "format": "lqverify-certificate", "version": 1,
      "claim": "stabilizing" | "nash" | "inner-bound" | "projection" | "nonconvexity",
      "statement": "plain-language text (informational, decides nothing)",
      "game": {"A": rows, "B": rows, "C": rows, "Q": rows, "Ru": rows, "Rv": rows,
               "Sigma0": rows},
      "game_sha256": "<64 lowercase hex digits>",
      "parameters": {claim-specific inputs},
      "witness": {claim-specific witness},
      "producer": {free-form metadata, must be an object, ignored},
      "content_sha256": "<64 lowercase hex digits>"
    }

The claim-specific fields and the checks are documented in
:mod:`lqverify.certificates.checker`; the shapes are

============  =====================================================  ===========================================
claim         parameters                                             witness
============  =====================================================  ===========================================
stabilizing   ``K (m1,d)``, ``L (m2,d)``                             ``X (d,d)``
nash          ``K``, ``L``, optional scalar ``eps_bound``            ``P_lower (d,d)``, ``P_upper (d,d)``
inner-bound   ``L (m2,d)``                                           ``K (m1,d)``, ``X``, ``P_hat``, ``P_L_lower``,
                                                                     ``nash_L (m2,d)``, ``P_star_lower`` (``d,d``)
projection    ``L_tilde (m2,d)``, scalar ``zeta``, ``kind`` in       ``L_hat (m2,d)``, ``Z_factor (d+m2, r)``,
              ``gd|ng|gn``, ``Sigma (d,d)`` iff kind is ``ng|gn``,   ``r >= 0`` (``r = 0``: ``d+m2`` empty rows)
              ``W (m2,m2)`` iff kind is ``gn``, optional scalar
              ``eps_sq_bound``
nonconvexity  ``form`` in ``K|L``, ``fixed``: ``L (m2,d)`` for form   ``G1``, ``G2`` (``(m1,d)`` for form K,
              K, ``K (m1,d)`` for form L                             ``(m2,d)`` for form L), ``X1``, ``X2``,
                                                                     ``Y (d,d)``, vector ``z`` (length ``d``)
============  =====================================================  ===========================================

Numbers
-------
Every matrix entry and scalar is one of

* a JSON integer (any size);
* a JSON float, meaning its **exact binary64 value** ``Fraction(float)``
  (Python's ``json`` yields exactly the float the decimal text denotes, so
  ``0.1`` means ``3602879701896397/36028797018963968``);
* a string ``"p/q"`` or ``"p"`` (ASCII decimal integers, optional leading
  ``-`` on ``p``, ``q > 0``, no spaces);
* a string C99 hex float such as ``"0x1.8p+1"`` (what ``float.hex`` writes),
  which must be exactly a finite binary64 value (it is read with
  ``float.fromhex``; a hex string that would round is rejected, so that a
  number always means exactly what is written).

Booleans, ``null``, ``NaN``/``Infinity`` (and floats that overflow to
infinity, such as ``1e400``), decimal strings such as ``"0.5"``, duplicate
object keys, ragged or empty matrices and wrong shapes are rejected with a
:class:`CertificateFormatError` naming the field path
(``"witness.X[1][2]"``).  A matrix is a non-empty list of equally long,
non-empty rows; only ``witness.Z_factor`` may have zero columns.  A vector is
a non-empty list of numbers.

Canonical encoding and fingerprints
-----------------------------------
The canonical number is the reduced ``"p/q"`` string (``"p"`` when
``q == 1``); the canonical matrix is ``{"shape": [r, c], "entries": [...]}``
with canonical numbers row-major; a vector is ``{"shape": [n], "entries":
[...]}``; other strings (``"gd"``, ``"K"``) are kept; canonical JSON is
``json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)``.

* ``game_sha256`` = SHA-256 of the canonical JSON of
  ``{name: canonical matrix}`` over the seven game matrices;
* ``content_sha256`` = SHA-256 of the canonical JSON of ``{"claim": claim,
  "game_sha256": <the game fingerprint>, "parameters": canon(parameters),
  "witness": canon(witness)}``.

Both are recomputed by the checker, and a mismatch is a
:class:`CertificateFormatError` saying which.  ``statement`` and
``producer`` are deliberately *not* covered: they decide nothing (the
checker prints its own conclusion, derived from ``claim``).  The fingerprints
detect accidental corruption and editing after sealing; they are not a
signature (anyone can re-seal), and they need not be, since a re-sealed
certificate is still verified from scratch.

Import closure
--------------
This module, :mod:`.exact` and :mod:`.checker` import only the standard
library, ``flint`` and each other (relatively), so the checker can run
without numpy, scipy or cvxpy.  :class:`CertificateFormatError` derives from
:class:`lqverify.errors.LQVerifyError` when the modules are loaded as
``lqverify.certificates``; when the directory is loaded as a standalone
package (``python lqverify/certificates/checker.py CERT.json``) the base is
taken from an already imported ``lqverify.errors``, else from
``lqverify/errors.py`` loaded by file path (it imports nothing), else a
local stand-in class.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import numbers
import os
import re
import sys
from dataclasses import dataclass, field
from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from .exact import fmpq, fmpq_mat, fmpz, to_fmpq

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CLAIMS",
    "GAME_KEYS",
    "TOP_LEVEL_KEYS",
    "PROJECTION_KINDS",
    "NONCONVEXITY_FORMS",
    "CertificateFormatError",
    "Certificate",
    "to_fraction",
    "canonical_number",
    "encode_number",
    "encode_matrix",
    "encode_vector",
    "canonical_json",
    "canonical_value",
    "game_fingerprint",
    "content_fingerprint",
    "seal",
    "dumps_certificate",
    "parse_certificate",
    "load_certificate",
]

FORMAT_NAME = "lqverify-certificate"
FORMAT_VERSION = 1
CLAIMS = ("stabilizing", "nash", "inner-bound", "projection", "nonconvexity")
GAME_KEYS = ("A", "B", "C", "Q", "Ru", "Rv", "Sigma0")
TOP_LEVEL_KEYS = (
    "format",
    "version",
    "claim",
    "statement",
    "game",
    "game_sha256",
    "parameters",
    "witness",
    "producer",
    "content_sha256",
)
PROJECTION_KINDS = ("gd", "ng", "gn")
NONCONVEXITY_FORMS = ("K", "L")


# ---------------------------------------------------------------- errors


def _resolve_base_error() -> type[Exception]:
    """``lqverify.errors.LQVerifyError`` without importing ``lqverify``'s
    ``__init__`` (which imports numpy and scipy) when loaded standalone."""
    try:
        from ..errors import LQVerifyError  # loaded as lqverify.certificates
        return LQVerifyError
    except ImportError:  # loaded as a top-level standalone package
        pass
    loaded = sys.modules.get("lqverify.errors")
    if loaded is not None and hasattr(loaded, "LQVerifyError"):
        return loaded.LQVerifyError
    path = Path(__file__).resolve().parent.parent / "errors.py"
    try:
        import importlib.util

        spec = importlib.util.spec_from_file_location("_lqverify_errors_standalone", path)
        if spec is not None and spec.loader is not None and path.is_file():
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module.LQVerifyError
    except Exception:  # noqa: BLE001 - any failure just means "use the stand-in"
        pass

    class LQVerifyError(Exception):
        """Stand-in for :class:`lqverify.errors.LQVerifyError` when the
        checker runs without the lqverify package."""

    return LQVerifyError


_LQVerifyError = _resolve_base_error()


class CertificateFormatError(_LQVerifyError, ValueError):
    """A certificate cannot be read as a valid version-1 certificate.

    Raised for an unreadable or non-JSON file, an unknown ``format`` or
    ``version``, missing or unexpected fields, a bad number or shape, and a
    fingerprint (``game_sha256`` / ``content_sha256``) that does not match
    the content.  The CLI maps it to exit status 2; a certificate that is
    well formed but whose mathematics fails is *not* an error (it yields a
    :class:`~lqverify.certificates.checker.VerificationReport` with
    ``valid=False``, exit 1).

    Attributes
    ----------
    path : str or None
        The field path the problem is in (``"witness.X[1][2]"``), if any.
    """

    def __init__(self, message: str, *, path: str | None = None):
        super().__init__(message)
        self.path = path


def _fail(message: str, path: str | None = None) -> CertificateFormatError:
    return CertificateFormatError(message, path=path)


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {shown!r}"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, (list, tuple)):
        return f"a list of length {len(value)}"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    return f"a {type(value).__name__}"


# ---------------------------------------------------------------- numbers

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


# ---------------------------------------------------------------- canonical form


def _is_number_string(text: str) -> bool:
    return _RATIONAL_RE.fullmatch(text) is not None or _HEX_RE.fullmatch(text) is not None


def _canonical_matrix(rows: Any, path: str, *, allow_empty_columns: bool) -> dict:
    if not isinstance(rows, (list, tuple)):
        raise _fail(f"{path} must be a matrix (a list of rows); found {_describe(rows)}", path)
    if not rows:
        raise _fail(f"{path} is an empty matrix; it needs at least one row", path)
    ncols = None
    entries = []
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)):
            raise _fail(f"{path}[{i}] must be a row (a list of numbers); found {_describe(row)}", path)
        if ncols is None:
            ncols = len(row)
        elif len(row) != ncols:
            raise _fail(
                f"{path} is not rectangular: row {i} has {len(row)} entries but row 0 has {ncols}",
                path,
            )
        for j, x in enumerate(row):
            entries.append(canonical_number(to_fraction(x, path=f"{path}[{i}][{j}]")))
    if ncols == 0 and not allow_empty_columns:
        raise _fail(f"{path} has empty rows; a matrix needs at least one column", path)
    return {"shape": [len(rows), ncols], "entries": entries}


def canonical_value(value: Any, path: str = "value") -> Any:
    """The canonical form of a parameters/witness value, recursively.

    Lists of lists become canonical matrices, lists of numbers canonical
    vectors, numbers (including number strings) canonical number strings,
    other strings stay, objects are mapped key by key.
    """
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise _fail(f"{path}: object keys must be strings; found {key!r}", path)
            out[key] = canonical_value(item, f"{path}.{key}")
        return out
    if isinstance(value, (list, tuple)):
        if not value:
            raise _fail(f"{path} is an empty list", path)
        if all(isinstance(row, (list, tuple)) for row in value):
            return _canonical_matrix(value, path, allow_empty_columns=True)
        for i, item in enumerate(value):
            if isinstance(item, (list, tuple, Mapping)):
                raise _fail(f"{path}[{i}]: a vector's entries must be numbers; found {_describe(item)}", path)
        return {
            "shape": [len(value)],
            "entries": [canonical_number(to_fraction(x, path=f"{path}[{i}]")) for i, x in enumerate(value)],
        }
    if isinstance(value, str) and not _is_number_string(value):
        return value
    return canonical_number(to_fraction(value, path=path))


def canonical_json(obj: Any) -> str:
    """``json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)``."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _sha256(obj: Any) -> str:
    return hashlib.sha256(canonical_json(obj).encode("ascii")).hexdigest()


def game_fingerprint(game: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of the seven game matrices.

    Parameters
    ----------
    game : mapping
        Exactly the keys ``A, B, C, Q, Ru, Rv, Sigma0``, each a matrix (list
        of rows) of numbers.

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    if not isinstance(game, Mapping):
        raise _fail(f"game must be an object; found {_describe(game)}", "game")
    _check_keys(game, "game", required=GAME_KEYS, optional=(), context="the game")
    return _sha256(
        {k: _canonical_matrix(game[k], f"game.{k}", allow_empty_columns=False) for k in GAME_KEYS}
    )


def content_fingerprint(cert: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``{"claim", "game_sha256",
    "parameters", "witness"}`` of a certificate.

    The ``game_sha256`` entry is recomputed from ``cert["game"]`` (not read
    from the certificate), so this needs only ``claim``, ``game``,
    ``parameters`` and ``witness``.
    """
    claim = cert.get("claim")
    if not isinstance(claim, str):
        raise _fail(f"claim must be a string; found {_describe(claim)}", "claim")
    for key in ("parameters", "witness"):
        if not isinstance(cert.get(key), Mapping):
            raise _fail(f"{key} must be an object; found {_describe(cert.get(key))}", key)
    return _sha256(
        {
            "claim": claim,
            "game_sha256": game_fingerprint(cert.get("game")),
            "parameters": canonical_value(cert["parameters"], "parameters"),
            "witness": canonical_value(cert["witness"], "witness"),
        }
    )


def seal(cert: Mapping[str, Any]) -> dict[str, Any]:
    """Fill in ``game_sha256`` and ``content_sha256`` and validate.

    Parameters
    ----------
    cert : mapping
        A certificate without (or with stale) fingerprints: ``format``,
        ``version``, ``claim``, ``statement``, ``game``, ``parameters``,
        ``witness``, ``producer``.

    Returns
    -------
    dict
        A new dict (keys in the documented order) with both fingerprints,
        which passes :func:`parse_certificate`.  Its values are the ones
        given (use :func:`encode_matrix` or floats so that it serializes;
        :func:`dumps_certificate` also converts ``Fraction``/``fmpq``).

    Raises
    ------
    CertificateFormatError
        If the sealed certificate is not structurally valid, so a producer
        never writes a file the checker rejects as malformed.
    """
    if not isinstance(cert, Mapping):
        raise _fail(f"certificate must be an object; found {_describe(cert)}")
    sealed = dict(cert)
    sealed["game_sha256"] = game_fingerprint(cert.get("game"))
    sealed["content_sha256"] = content_fingerprint(cert)
    ordered = {k: sealed[k] for k in TOP_LEVEL_KEYS if k in sealed}
    ordered.update({k: v for k, v in sealed.items() if k not in ordered})
    parse_certificate(ordered)
    return ordered


def _json_default(value: Any) -> Any:
    if isinstance(value, (Fraction, fmpq, fmpz, Decimal)):
        return encode_number(value)
    if hasattr(value, "tolist"):  # numpy arrays and scalars, without importing numpy
        return value.tolist()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    raise TypeError(f"cannot encode a {type(value).__name__} in a certificate")


def dumps_certificate(cert: Mapping[str, Any], *, indent: int | None = 1) -> str:
    """Validate a (sealed) certificate and serialize it as JSON text.

    ``Fraction``/``fmpq``/``fmpz``/``Decimal`` values become exact ``"p/q"``
    strings and numpy values plain lists/numbers; floats stay JSON floats
    (exact: ``json`` writes ``repr``, which round-trips).
    """
    parse_certificate(cert)
    return json.dumps(cert, indent=indent, allow_nan=False, default=_json_default) + "\n"


# ---------------------------------------------------------------- parsed form


@dataclass(frozen=True)
class Certificate:
    """A structurally valid certificate with its numbers parsed exactly.

    Attributes
    ----------
    claim : str
        One of :data:`CLAIMS`.
    statement : str
        The producer's plain-language statement (informational).
    game : mapping of str to fmpq_mat
        ``A (d,d), B (d,m1), C (d,m2), Q (d,d), Ru (m1,m1), Rv (m2,m2),
        Sigma0 (d,d)``.
    parameters, witness : mapping of str to fmpq_mat, fmpq or str
        Matrices as ``fmpq_mat`` (vectors as ``n x 1`` columns), scalars as
        ``fmpq``, enumerations (``kind``, ``form``) as ``str``.
    producer : mapping
        The free-form producer metadata.
    game_sha256, content_sha256 : str
        The fingerprints (verified to match).
    d, m1, m2 : int
        State and input dimensions.
    raw : mapping
        The JSON object as read.
    """

    claim: str
    statement: str
    game: Mapping[str, fmpq_mat]
    parameters: Mapping[str, Any]
    witness: Mapping[str, Any]
    producer: Mapping[str, Any]
    game_sha256: str
    content_sha256: str
    d: int
    m1: int
    m2: int
    raw: Mapping[str, Any] = field(repr=False, compare=False)


def _reject_constant(name: str) -> Any:
    raise _fail(f"{name} is not allowed in a certificate (numbers must be finite)")


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _fail(f"duplicate key {key!r} in a JSON object")
        out[key] = value
    return out


def _parse_json_text(text: str | bytes, origin: str) -> Any:
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise _fail(f"{origin} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicate_keys)
    except CertificateFormatError as exc:
        raise _fail(f"{origin}: {exc}") from None
    except RecursionError:
        raise _fail(f"{origin} is nested too deeply to be a certificate") from None
    except ValueError as exc:  # JSONDecodeError, or an integer with too many digits
        raise _fail(f"{origin} is not valid JSON ({exc})") from None


def _read_source(source: Any) -> tuple[Any, str]:
    if isinstance(source, Mapping):
        return source, "certificate"
    if isinstance(source, (bytes, bytearray)):
        return _parse_json_text(source, "certificate text"), "certificate text"
    if isinstance(source, str) and source.lstrip()[:1] in ("{", "["):
        return _parse_json_text(source, "certificate text"), "certificate text"
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise _fail(f"cannot read certificate file {str(path)!r}: {exc.strerror or exc}") from None
        return _parse_json_text(data, f"certificate file {str(path)!r}"), str(path)
    raise TypeError(
        "a certificate must be given as a dict, JSON text (str or bytes) or a path; "
        f"found {type(source).__name__}"
    )


def _check_keys(obj: Mapping[str, Any], path: str, *, required, optional, context: str) -> None:
    missing = [k for k in required if k not in obj]
    if missing:
        names = ", ".join(f"{path}.{k}" for k in missing)
        raise _fail(f"missing field{'s' if len(missing) > 1 else ''} {names} (required for {context})", path)
    allowed = set(required) | set(optional)
    extra = sorted(str(k) for k in obj if k not in allowed)
    if extra:
        raise _fail(
            f"{path} has unexpected field{'s' if len(extra) > 1 else ''} "
            f"{', '.join(repr(k) for k in extra)}; {context} allows: {', '.join(sorted(allowed))}",
            path,
        )


def _parse_matrix(
    value: Any,
    path: str,
    shape: tuple[int | None, int | None],
    shape_text: str,
    *,
    allow_empty_columns: bool = False,
) -> fmpq_mat:
    if not isinstance(value, (list, tuple)):
        raise _fail(f"{path} must be a matrix (a list of rows); found {_describe(value)}", path)
    if not value:
        raise _fail(f"{path} is an empty matrix; expected shape {shape_text}", path)
    ncols = None
    for i, row in enumerate(value):
        if not isinstance(row, (list, tuple)):
            raise _fail(f"{path}[{i}] must be a row (a list of numbers); found {_describe(row)}", path)
        if ncols is None:
            ncols = len(row)
        elif len(row) != ncols:
            raise _fail(
                f"{path} is not rectangular: row {i} has {len(row)} entries but row 0 has {ncols}",
                path,
            )
    nrows = len(value)
    if ncols == 0 and not allow_empty_columns:
        raise _fail(f"{path} has empty rows; expected shape {shape_text}", path)
    want_r, want_c = shape
    if (want_r is not None and nrows != want_r) or (want_c is not None and ncols != want_c):
        shown = tuple("r" if s is None else s for s in shape)
        raise _fail(
            f"Incompatible dimensions of {path}; expected ({shown[0]}, {shown[1]}) "
            f"[{shape_text}] but found ({nrows}, {ncols})",
            path,
        )
    entries = [
        to_fmpq(to_fraction(x, path=f"{path}[{i}][{j}]"))
        for i, row in enumerate(value)
        for j, x in enumerate(row)
    ]
    return fmpq_mat(nrows, ncols, entries)


def _parse_vector(value: Any, path: str, n: int, shape_text: str) -> fmpq_mat:
    if not isinstance(value, (list, tuple)):
        raise _fail(f"{path} must be a vector (a list of numbers); found {_describe(value)}", path)
    for i, x in enumerate(value):
        if isinstance(x, (list, tuple, Mapping)):
            raise _fail(f"{path}[{i}]: a vector's entries must be numbers; found {_describe(x)}", path)
    if len(value) != n:
        raise _fail(f"{path} must have length {n} [{shape_text}]; found length {len(value)}", path)
    return fmpq_mat(n, 1, [to_fmpq(to_fraction(x, path=f"{path}[{i}]")) for i, x in enumerate(value)])


def _parse_scalar(value: Any, path: str) -> fmpq:
    if isinstance(value, (list, tuple, Mapping)):
        raise _fail(f"{path} must be a number; found {_describe(value)}", path)
    return to_fmpq(to_fraction(value, path=path))


def _parse_choice(value: Any, path: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise _fail(
            f"{path} must be one of {', '.join(repr(c) for c in choices)}; found {_describe(value)}",
            path,
        )
    return value


# Field specifications: ("matrix", rows, cols, text) | ("factor", rows, text)
# | ("vector", n, text) | ("scalar",) | ("choice", choices).
def _field_specs(claim: str, params: Mapping[str, Any], d: int, m1: int, m2: int):
    """Required and optional fields of ``parameters`` and ``witness``.

    Returns ``(param_required, param_optional, witness_required, context)``
    where each is a dict name -> spec; the choice fields (``kind``,
    ``form``) are parsed first because other fields depend on them.
    """
    sq = ("matrix", d, d, "d x d")
    gain_K = ("matrix", m1, d, "m1 x d")
    gain_L = ("matrix", m2, d, "m2 x d")
    scalar = ("scalar",)
    context = f"claim {claim!r}"
    if claim == "stabilizing":
        return {"K": gain_K, "L": gain_L}, {}, {"X": sq}, context
    if claim == "nash":
        return (
            {"K": gain_K, "L": gain_L},
            {"eps_bound": scalar},
            {"P_lower": sq, "P_upper": sq},
            context,
        )
    if claim == "inner-bound":
        return (
            {"L": gain_L},
            {},
            {"K": gain_K, "X": sq, "P_hat": sq, "P_L_lower": sq, "nash_L": gain_L, "P_star_lower": sq},
            context,
        )
    if claim == "projection":
        if "kind" not in params:
            raise _fail(f"missing field parameters.kind (required for {context})", "parameters")
        kind = _parse_choice(params["kind"], "parameters.kind", PROJECTION_KINDS)
        required = {"L_tilde": gain_L, "zeta": scalar, "kind": ("choice", PROJECTION_KINDS)}
        if kind in ("ng", "gn"):
            required["Sigma"] = sq
        if kind == "gn":
            required["W"] = ("matrix", m2, m2, "m2 x m2")
        witness = {"L_hat": gain_L, "Z_factor": ("factor", d + m2, "(d+m2) x r, r >= 0")}
        return required, {"eps_sq_bound": scalar}, witness, f"{context} with kind {kind!r}"
    if claim == "nonconvexity":
        if "form" not in params:
            raise _fail(f"missing field parameters.form (required for {context})", "parameters")
        form = _parse_choice(params["form"], "parameters.form", NONCONVEXITY_FORMS)
        fixed, varying = (gain_L, gain_K) if form == "K" else (gain_K, gain_L)
        return (
            {"form": ("choice", NONCONVEXITY_FORMS), "fixed": fixed},
            {},
            {"G1": varying, "G2": varying, "X1": sq, "X2": sq, "Y": sq, "z": ("vector", d, "d")},
            f"{context} with form {form!r}",
        )
    raise AssertionError(claim)  # pragma: no cover - claim validated before


def _parse_field(value: Any, path: str, spec: tuple) -> Any:
    tag = spec[0]
    if tag == "matrix":
        return _parse_matrix(value, path, (spec[1], spec[2]), spec[3])
    if tag == "factor":
        return _parse_matrix(value, path, (spec[1], None), spec[2], allow_empty_columns=True)
    if tag == "vector":
        return _parse_vector(value, path, spec[1], spec[2])
    if tag == "scalar":
        return _parse_scalar(value, path)
    if tag == "choice":
        return _parse_choice(value, path, spec[1])
    raise AssertionError(tag)  # pragma: no cover


_HEX64 = re.compile(r"[0-9a-f]{64}")


def _validate(obj: Any, origin: str) -> Certificate:
    if not isinstance(obj, Mapping):
        raise _fail(f"{origin}: a certificate must be a JSON object; found {_describe(obj)}")
    if "format" not in obj:
        raise _fail(f"{origin}: missing field 'format' (expected {FORMAT_NAME!r})", "format")
    if obj["format"] != FORMAT_NAME:
        raise _fail(
            f"{origin}: unknown certificate format {_describe(obj['format'])}; expected {FORMAT_NAME!r}",
            "format",
        )
    if "version" not in obj:
        raise _fail(f"{origin}: missing field 'version'", "version")
    version = obj["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version != FORMAT_VERSION:
        raise _fail(
            f"{origin}: unsupported certificate version {_describe(version)}; "
            f"this checker reads version {FORMAT_VERSION}",
            "version",
        )
    missing = [k for k in TOP_LEVEL_KEYS if k not in obj]
    if missing:
        raise _fail(f"{origin}: missing field{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    extra = sorted(str(k) for k in obj if k not in TOP_LEVEL_KEYS)
    if extra:
        raise _fail(f"{origin}: unexpected field{'s' if len(extra) > 1 else ''} {', '.join(repr(k) for k in extra)}")
    claim = obj["claim"]
    if not isinstance(claim, str) or claim not in CLAIMS:
        raise _fail(
            f"{origin}: claim must be one of {', '.join(repr(c) for c in CLAIMS)}; found {_describe(claim)}",
            "claim",
        )
    if not isinstance(obj["statement"], str):
        raise _fail(f"{origin}: statement must be a string; found {_describe(obj['statement'])}", "statement")
    if not isinstance(obj["producer"], Mapping):
        raise _fail(f"{origin}: producer must be an object; found {_describe(obj['producer'])}", "producer")
    for key in ("game_sha256", "content_sha256"):
        value = obj[key]
        if not isinstance(value, str) or _HEX64.fullmatch(value) is None:
            raise _fail(f"{origin}: {key} must be 64 lowercase hex digits; found {_describe(value)}", key)

    raw_game = obj["game"]
    if not isinstance(raw_game, Mapping):
        raise _fail(f"{origin}: game must be an object; found {_describe(raw_game)}", "game")
    _check_keys(raw_game, "game", required=GAME_KEYS, optional=(), context="the game")
    A = _parse_matrix(raw_game["A"], "game.A", (None, None), "d x d")
    d = A.nrows()
    if A.ncols() != d:
        raise _fail(f"Incompatible dimensions of game.A; expected a square matrix but found ({d}, {A.ncols()})", "game.A")
    B = _parse_matrix(raw_game["B"], "game.B", (d, None), "d x m1")
    C = _parse_matrix(raw_game["C"], "game.C", (d, None), "d x m2")
    m1, m2 = B.ncols(), C.ncols()
    game = {
        "A": A,
        "B": B,
        "C": C,
        "Q": _parse_matrix(raw_game["Q"], "game.Q", (d, d), "d x d"),
        "Ru": _parse_matrix(raw_game["Ru"], "game.Ru", (m1, m1), "m1 x m1"),
        "Rv": _parse_matrix(raw_game["Rv"], "game.Rv", (m2, m2), "m2 x m2"),
        "Sigma0": _parse_matrix(raw_game["Sigma0"], "game.Sigma0", (d, d), "d x d"),
    }

    sections = {}
    for key in ("parameters", "witness"):
        if not isinstance(obj[key], Mapping):
            raise _fail(f"{origin}: {key} must be an object; found {_describe(obj[key])}", key)
    p_req, p_opt, w_req, context = _field_specs(claim, obj["parameters"], d, m1, m2)
    for key, required, optional in (("parameters", p_req, p_opt), ("witness", w_req, {})):
        raw = obj[key]
        _check_keys(raw, key, required=tuple(required), optional=tuple(optional), context=context)
        specs = {**required, **optional}
        sections[key] = MappingProxyType(
            {name: _parse_field(raw[name], f"{key}.{name}", specs[name]) for name in raw}
        )

    game_hash = game_fingerprint(raw_game)
    if game_hash != obj["game_sha256"]:
        raise _fail(
            f"{origin}: game_sha256 mismatch: the certificate records {obj['game_sha256']} but its "
            f"game hashes to {game_hash} (the game was changed after sealing)",
            "game_sha256",
        )
    content_hash = content_fingerprint(obj)
    if content_hash != obj["content_sha256"]:
        raise _fail(
            f"{origin}: content_sha256 mismatch: the certificate records {obj['content_sha256']} but "
            f"its claim, parameters and witness hash to {content_hash} (changed after sealing)",
            "content_sha256",
        )
    return Certificate(
        claim=claim,
        statement=obj["statement"],
        game=MappingProxyType(game),
        parameters=sections["parameters"],
        witness=sections["witness"],
        producer=MappingProxyType(dict(obj["producer"])),
        game_sha256=game_hash,
        content_sha256=content_hash,
        d=d,
        m1=m1,
        m2=m2,
        raw=obj,
    )


def parse_certificate(source: Any) -> Certificate:
    """Read, validate and fingerprint-check a certificate, parsing its
    numbers exactly.

    Parameters
    ----------
    source : dict, str, bytes or os.PathLike
        A decoded certificate object, JSON text (a ``str`` whose first
        non-blank character is ``{`` or ``[``, or ``bytes``), or a file path.

    Returns
    -------
    Certificate

    Raises
    ------
    CertificateFormatError
        For anything that makes the input not a valid version-1 certificate
        (see the module docstring); the message names the field.
    """
    obj, origin = _read_source(source)
    return _validate(obj, origin)


def load_certificate(source: Any) -> dict[str, Any]:
    """Read a certificate, validate its structure and fingerprints, and
    return the JSON object (a deep copy of the input when given a dict).

    Parameters
    ----------
    source : dict, str, bytes or os.PathLike
        As for :func:`parse_certificate`.

    Returns
    -------
    dict
        The certificate as decoded JSON; use :func:`parse_certificate` for
        the exactly parsed form.

    Raises
    ------
    CertificateFormatError
        As for :func:`parse_certificate`.
    """
    cert = parse_certificate(source)
    return copy.deepcopy(dict(cert.raw))
