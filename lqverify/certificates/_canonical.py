"""Canonical encoding and fingerprints (private; re-exported by
:mod:`lqverify.certificates.format`, whose docstring specifies them):
canonical values and JSON, ``game_sha256``/``content_sha256``, sealing and
serializing a certificate.  Standard library and ``flint`` only.
"""

from __future__ import annotations

import hashlib
import json
import numbers
from collections.abc import Mapping
from decimal import Decimal
from fractions import Fraction
from typing import Any

from ._errors import CheckerLimits, _describe, _fail
from ._numbers import _BIG_BITS, _exact, _int_text, _is_number_string, _Reject, encode_number
from ._schema import GAME_KEYS, GAME_OPTIONAL_KEYS, TOP_LEVEL_KEYS, _check_keys, _row_width
from .exact import fmpq, fmpz

__all__ = [
    "canonical_json",
    "canonical_value",
    "game_fingerprint",
    "content_fingerprint",
    "seal",
    "dumps_certificate",
]


def _text(x: Any, path: str) -> str:
    """The canonical text of a number (no digit limit: the parser has
    applied the limits before a fingerprint is computed)."""
    try:
        return _exact(x)[1]
    except _Reject as exc:
        raise exc.error(path) from None


def _canonical_matrix(rows: Any, path: str, *, allow_empty_columns: bool) -> dict:
    if not isinstance(rows, (list, tuple)):
        raise _fail(f"{path} must be a matrix (a list of rows); found {_describe(rows)}", path)
    if not rows:
        raise _fail(f"{path} is an empty matrix; it needs at least one row", path)
    ncols = _row_width(rows, path)
    entries = []
    for i, row in enumerate(rows):
        for j, x in enumerate(row):
            try:
                entries.append(_exact(x)[1])
            except _Reject as exc:
                raise exc.error(f"{path}[{i}][{j}]") from None
    if ncols == 0 and not allow_empty_columns:
        raise _fail(f"{path} has empty rows; a matrix needs at least one column", path)
    return {"shape": [len(rows), ncols], "entries": entries}


def canonical_value(value: Any, path: str = "value") -> Any:
    """The canonical form of a parameters/witness value, recursively.

    Lists of lists become canonical matrices, lists of numbers canonical
    vectors, numbers (including number strings) canonical number strings,
    other strings stay, objects are mapped key by key.

    Parameters
    ----------
    value : object
        A JSON-like value (mapping, list, number or string).
    path : str, default "value"
        Its field path, used in error messages.

    Returns
    -------
    object
        Its canonical form: ``{"shape": [r, c], "entries": [...]}`` for a
        matrix, ``{"shape": [n], "entries": [...]}`` for a vector, a
        canonical number string, a plain string, or a dict of those.

    Raises
    ------
    CertificateFormatError
        A non-string object key, an empty list, ragged rows, a vector with
        non-number entries, or an entry that is not a certificate number.
    """
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise _fail(f"{path}: object keys must be strings; found {_describe(key)}", path)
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
            "entries": [_text(x, f"{path}[{i}]") for i, x in enumerate(value)],
        }
    if isinstance(value, str) and not _is_number_string(value):
        return value
    return _text(value, path)


def canonical_json(obj: Any) -> str:
    """``json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)``.

    Also with ``allow_nan=False``.

    Parameters
    ----------
    obj : object
        A JSON-serializable value (normally a canonical value).

    Returns
    -------
    str
        The canonical JSON text (ASCII, sorted keys, no spaces).

    Raises
    ------
    ValueError
        ``obj`` contains a NaN or an infinity.
    TypeError
        ``obj`` contains a value ``json`` cannot serialize.
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


class Fragment(str):
    """Canonical JSON text already rendered (a matrix's ``{"entries": [...],
    "shape": [r, c]}``), spliced in as is by :func:`_sha256`: the parser
    renders each matrix once and keeps one string, not a list of ``r c``
    number strings.  ``short`` (set by the parser) says whether the matrix's
    entries have a short common denominator (:mod:`._definite`)."""

    __slots__ = ("short",)
    short: bool


def matrix_fragment(pieces: list[str], shape: list[int]) -> Fragment:
    """The canonical JSON of ``{"shape": shape, "entries": texts}``, as
    :func:`canonical_json` writes it, from ``pieces``: the texts (canonical
    numbers: ASCII, nothing to escape) of consecutive rows, each row's
    quoted and joined by commas (``'"1","1/2"'``; empty rows left out)."""
    entries = "[" + ",".join(pieces) + "]"
    return Fragment('{"entries":' + entries + ',"shape":' + json.dumps(shape, separators=(",", ":")) + "}")


def _has_fragment(obj: Any) -> bool:
    if isinstance(obj, Fragment):
        return True
    if isinstance(obj, Mapping):
        return any(map(_has_fragment, obj.values()))
    if isinstance(obj, (list, tuple)):
        return any(map(_has_fragment, obj))
    return False


def _render(obj: Any) -> str:
    """:func:`canonical_json` of ``obj``, with :class:`Fragment` values of
    its objects spliced in unchanged (everything else in one ``json.dumps``
    call each)."""
    if isinstance(obj, Fragment):
        return str(obj)
    if isinstance(obj, Mapping) and _has_fragment(obj):
        return "{" + ",".join(canonical_json(str(k)) + ":" + _render(obj[k]) for k in sorted(obj)) + "}"
    if isinstance(obj, (list, tuple)) and _has_fragment(obj):
        return "[" + ",".join(map(_render, obj)) + "]"
    return canonical_json(obj)


def _sha256(obj: Any) -> str:
    return hashlib.sha256(_render(obj).encode("ascii")).hexdigest()


def game_fingerprint(game: object) -> str:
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

    Raises
    ------
    CertificateFormatError
        ``game`` is not an object with exactly those keys, or a matrix is
        malformed.
    """
    if not isinstance(game, Mapping):
        raise _fail(f"game must be an object; found {_describe(game)}", "game")
    _check_keys(game, "game", required=GAME_KEYS, optional=GAME_OPTIONAL_KEYS, context="the game")
    return _sha256(
        {k: _canonical_matrix(game[k], f"game.{k}", allow_empty_columns=False)
         for k in GAME_KEYS + GAME_OPTIONAL_KEYS if k in game}
    )


def content_fingerprint(cert: Mapping[str, Any], *, game_sha256: str | None = None) -> str:
    """SHA-256 of the canonical JSON of ``{"claim", "game_sha256",
    "parameters", "witness"}`` of a certificate.

    The ``game_sha256`` entry is recomputed from ``cert["game"]`` (not read
    from the certificate), so this needs only ``claim``, ``game``,
    ``parameters`` and ``witness``; a caller that has just computed it
    passes it as ``game_sha256``.

    Parameters
    ----------
    cert : mapping
        The certificate (``claim``, ``game``, ``parameters``, ``witness``
        are read).
    game_sha256 : str or None, default None
        The game's fingerprint when the caller has it; ``None`` computes
        it with :func:`game_fingerprint`.

    Returns
    -------
    str
        64 lowercase hex digits.

    Raises
    ------
    CertificateFormatError
        ``claim`` is not a string, ``parameters`` or ``witness`` is not an
        object, or the game or a value is malformed.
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
            "game_sha256": game_fingerprint(cert.get("game")) if game_sha256 is None else game_sha256,
            "parameters": canonical_value(cert["parameters"], "parameters"),
            "witness": canonical_value(cert["witness"], "witness"),
        }
    )


def seal(cert: Mapping[str, Any], *, limits: CheckerLimits | None = None,
         validate: bool = True) -> dict[str, Any]:
    """Fill in ``game_sha256`` and ``content_sha256`` and validate.

    Parameters
    ----------
    cert : mapping
        A certificate without (or with stale) fingerprints: ``format``,
        ``version``, ``claim``, ``statement``, ``game``, ``parameters``,
        ``witness``, ``producer``.
    limits : CheckerLimits, optional, keyword-only
        The limits the validation applies (default :data:`DEFAULT_LIMITS`,
        the checker's).
    validate : bool, keyword-only
        Parse the sealed certificate before returning it (default).  The
        producer, which verifies every certificate right after sealing it,
        passes False so as not to parse it twice.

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
        never writes a file the checker rejects as malformed
        (:class:`CertificateLimitError` if it is beyond ``limits``).
    """
    if not isinstance(cert, Mapping):
        raise _fail(f"certificate must be an object; found {_describe(cert)}")
    sealed = dict(cert)
    sealed["game_sha256"] = game_fingerprint(cert.get("game"))
    sealed["content_sha256"] = content_fingerprint(cert, game_sha256=sealed["game_sha256"])
    ordered = {k: sealed[k] for k in TOP_LEVEL_KEYS if k in sealed}
    ordered.update({k: v for k, v in sealed.items() if k not in ordered})
    if validate:
        from .format import parse_certificate  # format imports this module

        parse_certificate(ordered, limits=limits)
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


def _json_ready(value: Any) -> Any:
    """``value`` with every integer too long for Python's int-to-str
    conversion replaced by its exact decimal string (same number, same
    canonical form, so the fingerprints do not change)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return _int_text(value) if value.bit_length() >= _BIG_BITS else value
    if isinstance(value, Mapping):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    return value


def dumps_certificate(cert: Mapping[str, Any], *, indent: int | None = 1,
                      limits: CheckerLimits | None = None) -> str:
    """Validate a (sealed) certificate and serialize it as JSON text.

    ``Fraction``/``fmpq``/``fmpz``/``Decimal`` values become exact ``"p/q"``
    strings and numpy values plain lists/numbers; floats stay JSON floats
    (exact: ``json`` writes ``repr``, which round-trips); an integer over
    Python's int-to-str limit (4,300 digits) becomes its exact decimal
    string.

    Parameters
    ----------
    cert : mapping
        A sealed certificate (see :func:`seal`).
    indent : int or None, default 1
        Passed to :func:`json.dumps` (``None``: one line).
    limits : CheckerLimits or None, default None
        The limits the validation applies, as for :func:`seal`; ``None``
        is :data:`DEFAULT_LIMITS`.

    Returns
    -------
    str
        The JSON text, ending with a newline.

    Raises
    ------
    CertificateFormatError
        The certificate does not parse (:class:`CertificateLimitError` if
        it is beyond ``limits``).
    TypeError
        A value of a type that cannot be encoded.
    """
    from .format import parse_certificate  # format imports this module

    parse_certificate(cert, limits=limits)
    try:
        text = json.dumps(cert, indent=indent, allow_nan=False, default=_json_default)
    except ValueError as exc:  # an int beyond sys.get_int_max_str_digits()
        if "digits" not in str(exc):
            raise
        text = json.dumps(_json_ready(cert), indent=indent, allow_nan=False,
                          default=lambda v: _json_ready(_json_default(v)))
    return text + "\n"
