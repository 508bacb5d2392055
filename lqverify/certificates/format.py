r"""The lqverify certificate file format (version 1): numbers, canonical
encodings, fingerprints and structural validation.

A certificate is one JSON object::

    {
      "format": "lqverify-certificate", "version": 1,
      "claim": "stabilizing" | "nash" | "inner-bound" | "projection" | "nonconvexity",
      "statement": "plain-language text (informational, decides nothing)",
      "game": {"A": rows, "B": rows, "C": rows, "Q": rows, "Ru": rows, "Rv": rows,
               "Sigma0": rows, optional "N": rows (d x m1, the cross weight of the stage
               cost x'Qx + 2x'Nu + u'Ru u - v'Rv v; only in the claims
               attenuation, no-attenuation and norm-lower-bound)},
      "game_sha256": "<64 lowercase hex digits>",
      "parameters": {claim-specific inputs},
      "witness": {claim-specific witness},
      "producer": {free-form metadata, must be an object, ignored},
      "content_sha256": "<64 lowercase hex digits>"
    }

The claim-specific fields and the checks are documented in
:mod:`lqverify.certificates.checker`; the shapes are

================  ==========================================  ==========================================
claim             parameters                                  witness
================  ==========================================  ==========================================
stabilizing       ``K (m1,d)``, ``L (m2,d)``                  ``X (d,d)``
nash              ``K``, ``L``, optional scalar ``eps_bound``,  ``P_lower (d,d)``, ``P_upper (d,d)``,
                  optional ``deviations``                     ``X`` iff deviations is ``stabilizing``
inner-bound       ``L (m2,d)``                                ``K (m1,d)``, ``X``, ``P_hat``,
                                                              ``P_L_lower``, ``nash_L (m2,d)``,
                                                              ``P_star_lower`` (``d,d``)
projection        ``L_tilde (m2,d)``, scalar ``zeta``,        ``L_hat (m2,d)``, ``Z_factor (d+m2, r)``,
                  ``kind`` in ``gd|ng|gn``, ``Sigma (d,d)``   ``r >= 0`` (``r = 0``: ``d+m2`` empty
                  iff kind is ``ng|gn``, ``W (m2,m2)`` iff    rows)
                  kind is ``gn``, optional ``eps_sq_bound``
nonconvexity      ``form`` in ``K|L``, ``fixed``: ``L (m2,d)``  ``G1``, ``G2`` (``(m1,d)`` for form K,
                  for form K, ``K (m1,d)`` for form L         ``(m2,d)`` for form L), ``X1``, ``X2``,
                                                              ``Y (d,d)``, vector ``z`` (length ``d``)
attenuation       ``K (m1,d)``, scalar ``gamma``              ``P (d,d)``, optional ``X (d,d)``
no-attenuation    scalar ``gamma``, optional ``method``       ``Z`` (``3d+m2+m1`` square), or for
                                                              ``conjugate-point`` scalar ``horizon`` and
                                                              vector ``w`` (length ``m2``)
norm-lower-bound  ``K (m1,d)``, scalars ``gamma``, ``t``      vectors ``v_re``, ``v_im`` (length ``m2``)
================  ==========================================  ==========================================

Numbers
-------
Every matrix entry and scalar is one of (the full grammar is in
``lqverify.certificates._numbers`` and ``docs/certificates.md``)

* a JSON integer, of any size;
* a JSON float, meaning its **exact binary64 value** ``Fraction(float)``
  (Python's ``json`` yields exactly the float the decimal text rounds to,
  so ``0.1`` means ``3602879701896397/36028797018963968``);
* a string ``"p/q"`` or ``"p"`` (ASCII decimal integers, leading zeros
  allowed, optional leading ``-`` on ``p``, ``q > 0``, no spaces);
* a hex string such as ``"0x1.8p+1"`` (what ``float.hex`` writes; the ``p``
  exponent may be omitted, meaning ``p+0``: ``"0x1.8"`` is 3/2), which must
  be exactly a finite binary64 value: one that would round (more than 53
  significant bits, below the subnormal grid) or lies beyond the float
  range is rejected, so that a number always means exactly what is written.

A leading ``+`` (``"+2"``, ``"+0x1p0"``) is rejected; one leading UTF-8
byte-order mark of the file is ignored.  Booleans, ``null``,
``NaN``/``Infinity`` (and floats that overflow to infinity, such as
``1e400``), decimal strings such as ``"0.5"``, duplicate object keys,
ragged or empty matrices and wrong shapes are rejected with a
:class:`CertificateFormatError` naming the field path
(``"witness.X[1][2]"``).  A matrix is a non-empty list of equally long,
non-empty rows; only ``witness.Z_factor`` may have zero columns.  A vector is
a non-empty list of numbers.

Limits
------
:class:`CheckerLimits` (``max_bytes`` 64 MiB, ``max_dim`` 2000,
``max_digits`` 10^6 characters per JSON integer or number string, all
inclusive) bounds what :func:`parse_certificate` reads; beyond them it
raises :class:`CertificateLimitError` ("beyond the checker's limits (...);
raise with --max-bytes / --max-dim / --max-digits") before doing the work:
a file is read with a single ``read(max_bytes + 1)``, the free dimensions
(``d``, ``m1``, ``m2``, the columns of ``Z_factor``) are checked before any
entry is converted, a number's length before it is converted.

Canonical encoding and fingerprints
-----------------------------------
The canonical number is the reduced ``"p/q"`` string (``"p"`` when
``q == 1``); the canonical matrix is ``{"shape": [r, c], "entries": [...]}``
with canonical numbers row-major; a vector is ``{"shape": [n], "entries":
[...]}``; other strings (``"gd"``, ``"K"``) are kept; canonical JSON is
``json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)``.

* ``game_sha256`` = SHA-256 of the canonical JSON of
  ``{name: canonical matrix}`` over the seven game matrices (eight with
  ``N``: a file without ``N`` hashes as before ``N`` existed);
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

Modules
-------
This module keeps the parsed form (:class:`Certificate`,
:func:`parse_certificate`, :func:`load_certificate`, reading sources) and
re-exports every public name of the format; the rest lives in private
siblings: ``_numbers`` (the number grammar: :func:`to_fraction`,
:func:`canonical_number`, ``encode_*``), ``_canonical`` (canonical JSON,
fingerprints, :func:`seal`, :func:`dumps_certificate`), ``_schema`` (claim
names, keys and the per-claim field and shape table) and ``_errors``
(:class:`CertificateFormatError`).

Import closure
--------------
These modules, :mod:`.exact` and :mod:`.checker` import only the standard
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
import dataclasses
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import compress, repeat
from operator import eq, ne
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ._canonical import (
    Fragment,
    _sha256,
    canonical_json,
    canonical_value,
    content_fingerprint,
    dumps_certificate,
    game_fingerprint,
    matrix_fragment,
    seal,
)
from ._definite import lcm_within_budget
from ._errors import (
    DEFAULT_LIMITS,
    CertificateFormatError,
    CertificateLimitError,
    CheckerLimits,
    _beyond,
    _describe,
    _fail,
    _prefixed,
    _shown,
)
from ._numbers import (
    _SMALL_TEXT,
    _exact,
    _Reject,
    canonical_number,
    encode_matrix,
    encode_number,
    encode_vector,
    to_fraction,
)
from ._schema import (
    _HEX64,
    CLAIMS,
    CROSS_WEIGHT_CLAIMS,
    FORMAT_NAME,
    FORMAT_VERSION,
    GAME_CLAIMS,
    GAME_KEYS,
    GAME_OPTIONAL_KEYS,
    HINF_CLAIMS,
    NONCONVEXITY_FORMS,
    PROJECTION_KINDS,
    TOP_LEVEL_KEYS,
    _check_keys,
    _field_specs,
    _parse_choice,
    _row_width,
)
from .exact import fmpq, fmpq_mat, fmpz, fmpz_mat

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CLAIMS",
    "GAME_CLAIMS",
    "HINF_CLAIMS",
    "GAME_KEYS",
    "GAME_OPTIONAL_KEYS",
    "CROSS_WEIGHT_CLAIMS",
    "TOP_LEVEL_KEYS",
    "PROJECTION_KINDS",
    "NONCONVEXITY_FORMS",
    "CertificateFormatError",
    "CertificateLimitError",
    "CheckerLimits",
    "DEFAULT_LIMITS",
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
    short_denominators : mapping of int to bool
        For each matrix (by ``id``; the matrices are held here), whether its
        entries have a short common denominator, as found while parsing
        (a hint to the checker of how to form derived matrices).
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
    short_denominators: Mapping[int, bool] = field(default_factory=dict, repr=False, compare=False)


_SMALL_INT = 1 << 62  # JSON integers below this in magnitude take the fast path of _parse_matrix
_SEEN_MAX = 1 << 16   # distinct number strings remembered per matrix
_INT_ONLY = {int}


def _reject_constant(name: str) -> Any:
    raise _fail(f"{name} is not allowed in a certificate (numbers must be finite)")


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _fail(f"duplicate key {_shown(key)} in a JSON object")
        out[key] = value
    return out


def _json_int_hook(max_digits: int):
    """``parse_int`` for :func:`json.loads`: the literal's length is checked
    first, and an integer of any size is converted by FLINT (``int(text)``
    refuses more than 4,300 digits and is quadratic).  Float literals keep
    json's own parser: whatever their length, reading one is linear and
    yields a binary64 value, so ``max_digits`` does not apply to them."""

    def parse_int(text: str) -> int:
        if len(text) > max_digits:
            raise _beyond(f"a JSON integer has {len(text)} characters, more than max_digits = {max_digits}",
                          "max_digits")
        return int(text) if len(text) <= _SMALL_TEXT else int(fmpz(text))

    return parse_int


def _parse_json_text(text: str | bytes | bytearray | memoryview, origin: str, limits: CheckerLimits) -> Any:
    if isinstance(text, (bytes, bytearray, memoryview)):
        if len(text) > limits.max_bytes:
            raise _beyond(f"{origin} has more than max_bytes = {limits.max_bytes} bytes", "max_bytes")
        try:
            text = bytes(text).decode("utf-8-sig")  # one leading UTF-8 BOM is ignored
        except UnicodeDecodeError as exc:
            raise _fail(f"{origin} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    else:
        if len(text) > limits.max_bytes or (
            4 * len(text) > limits.max_bytes
            and len(text.encode("utf-8", "surrogatepass")) > limits.max_bytes
        ):
            raise _beyond(f"{origin} has more than max_bytes = {limits.max_bytes} bytes (as UTF-8)",
                          "max_bytes")
        if text.startswith("\ufeff"):
            text = text[1:]  # as for bytes: one leading BOM is ignored
    # Python's own integer reading (in C) when no run of digits is long enough
    # to need the hook (a literal beyond max_digits, or beyond int()'s 4,300
    # digits); the scan is linear and runs in C.
    run = min(limits.max_digits, _SMALL_TEXT)
    hook = _json_int_hook(limits.max_digits) if re.search(f"[0-9]{{{run + 1},}}", text) else None
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicate_keys,
                          parse_int=hook)
    except CertificateFormatError as exc:
        raise _prefixed(exc, origin) from None
    except RecursionError:
        raise _fail(f"{origin} is nested too deeply to be a certificate") from None
    except ValueError as exc:  # JSONDecodeError
        raise _fail(f"{origin} is not valid JSON ({exc})") from None


def _looks_like_json(text: str) -> bool:
    return text.lstrip().lstrip("\ufeff").lstrip()[:1] in ("{", "[")


def _read_source(source: Any, limits: CheckerLimits) -> tuple[Any, str]:
    if isinstance(source, Mapping):
        return source, "certificate"
    if isinstance(source, (bytes, bytearray, memoryview)):
        return _parse_json_text(source, "certificate text", limits), "certificate text"
    if isinstance(source, str) and _looks_like_json(source):
        return _parse_json_text(source, "certificate text", limits), "certificate text"
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        origin = f"certificate file {_shown(str(path), 200)}"
        try:
            with open(path, "rb") as handle:
                data = handle.read(limits.max_bytes + 1)  # never more: /dev/zero ends here
        except OSError as exc:
            raise _fail(f"cannot read certificate file {str(path)!r}: {exc.strerror or exc}") from None
        return _parse_json_text(data, origin, limits), str(path)
    raise TypeError(
        "a certificate must be given as a dict, JSON text (str or bytes) or a path; "
        f"found {type(source).__name__}"
    )


# A parsed field is (value, canonical form): the canonical form is what the
# fingerprints hash (the same as ``canonical_value`` of the raw field), made
# in the same pass so that every number is converted once.


def _free_dim(n: int, what: str, path: str, limits: CheckerLimits) -> None:
    if n > limits.max_dim:
        raise _beyond(f"{path} has {n} {what}, more than max_dim = {limits.max_dim}", "max_dim", path)


def _parse_matrix(
    value: Any,
    path: str,
    shape: tuple[int | None, int | None],
    shape_text: str,
    limits: CheckerLimits,
    *,
    allow_empty_columns: bool = False,
) -> tuple[fmpq_mat, Fragment]:
    if not isinstance(value, (list, tuple)):
        raise _fail(f"{path} must be a matrix (a list of rows); found {_describe(value)}", path)
    if not value:
        raise _fail(f"{path} is an empty matrix; expected shape {shape_text}", path)
    want_r, want_c = shape
    nrows = len(value)
    if want_r is None:
        _free_dim(nrows, "rows", path, limits)
    ncols = _row_width(value, path)
    if ncols == 0 and not allow_empty_columns:
        raise _fail(f"{path} has empty rows; expected shape {shape_text}", path)
    if want_c is None:
        _free_dim(ncols, "columns", path, limits)
    if (want_r is not None and nrows != want_r) or (want_c is not None and ncols != want_c):
        shown = tuple("r" if s is None else s for s in shape)
        raise _fail(
            f"Incompatible dimensions of {path}; expected ({shown[0]}, {shown[1]}) "
            f"[{shape_text}] but found ({nrows}, {ncols})",
            path,
        )
    entries: list = []
    pieces: list[str] = []  # each row's canonical texts, quoted and joined by ","
    dens: set = set()  # the denominators other than 1
    seen: dict[str, tuple] = {}
    max_digits = limits.max_digits
    small = max_digits >= 20  # any |n| < 2^62 has at most 19 digits and a sign
    all_int = True

    def convert(x: Any, i: int, j: int) -> tuple[fmpq, str]:
        """One entry's value and canonical text (a repeated number string
        converted once), its denominator noted."""
        if type(x) is str and x in seen:
            return seen[x]
        try:
            q, text = _exact(x, max_digits)
        except _Reject as exc:
            raise exc.error(f"{path}[{i}][{j}]") from None
        if type(x) is str and len(seen) < _SEEN_MAX:
            seen[x] = (q, text)
        if q.q != 1:
            dens.add(q.q)
        return q, text

    for i, row in enumerate(value):
        if small and row and set(map(type, row)) == _INT_ONLY and (
                max(row) < _SMALL_INT and min(row) > -_SMALL_INT):
            # JSON integers: exact as they are; their canonical texts are
            # their decimal texts (json.dumps writes them as str() does)
            entries.extend(row)
            pieces.append('"' + json.dumps(row, separators=(",", ":"))[1:-1].replace(",", '","') + '"')
            continue
        all_int = False
        types = list(map(type, row))
        if small and int in types:
            # the small JSON integers of a mixed row in bulk (C-level loops),
            # then the other entries one by one
            others = list(compress(range(ncols), map(ne, types, repeat(int))))
            ints = [row[j] for j in compress(range(ncols), map(eq, types, repeat(int)))]
            if max(ints) < _SMALL_INT and min(ints) > -_SMALL_INT:
                row_entries, texts = list(row), list(map(str, row))
                for j in others:
                    row_entries[j], texts[j] = convert(row[j], i, j)
                entries.extend(row_entries)
                pieces.append('"' + '","'.join(texts) + '"')
                continue
        texts = []
        for j, x in enumerate(row):
            kind = type(x)
            if small and kind is int and -_SMALL_INT < x < _SMALL_INT:
                entries.append(x)
                texts.append(str(x))
                continue
            q, text = convert(x, i, j)
            entries.append(q)
            texts.append(text)
        if texts:
            pieces.append('"' + '","'.join(texts) + '"')
    if all_int:  # FLINT converts integers to fmpz_mat faster than to fmpq_mat
        zeros = sum(row.count(0) for row in value)
        if 8 * zeros > 7 * nrows * ncols:  # mostly zero: set only the others
            Z = fmpz_mat(nrows, ncols)
            for i, row in enumerate(value):
                if row.count(0) < ncols:
                    for j in compress(range(ncols), row):
                        Z[i, j] = row[j]
            out = fmpq_mat(Z)
        else:
            out = fmpq_mat(fmpz_mat(nrows, ncols, entries))
    else:
        out = fmpq_mat(nrows, ncols, entries)
    del entries
    fragment = matrix_fragment(pieces, [nrows, ncols])
    fragment.short = lcm_within_budget(dens) is not None
    return out, fragment


def _parse_vector(value: Any, path: str, n: int, shape_text: str,
                  limits: CheckerLimits) -> tuple[fmpq_mat, dict]:
    if not isinstance(value, (list, tuple)):
        raise _fail(f"{path} must be a vector (a list of numbers); found {_describe(value)}", path)
    for i, x in enumerate(value):
        if isinstance(x, (list, tuple, Mapping)):
            raise _fail(f"{path}[{i}]: a vector's entries must be numbers; found {_describe(x)}", path)
    if len(value) != n:
        raise _fail(f"{path} must have length {n} [{shape_text}]; found length {len(value)}", path)
    entries, texts = [], []
    for i, x in enumerate(value):
        try:
            q, text = _exact(x, limits.max_digits)
        except _Reject as exc:
            raise exc.error(f"{path}[{i}]") from None
        entries.append(q)
        texts.append(text)
    return fmpq_mat(n, 1, entries), {"shape": [n], "entries": texts}


def _parse_scalar(value: Any, path: str, limits: CheckerLimits) -> tuple[fmpq, str]:
    if isinstance(value, (list, tuple, Mapping)):
        raise _fail(f"{path} must be a number; found {_describe(value)}", path)
    try:
        return _exact(value, limits.max_digits)
    except _Reject as exc:
        raise exc.error(path) from None


def _parse_field(value: Any, path: str, spec: tuple, limits: CheckerLimits) -> tuple[Any, Any]:
    tag = spec[0]
    if tag == "matrix":
        return _parse_matrix(value, path, (spec[1], spec[2]), spec[3], limits)
    if tag == "factor":
        return _parse_matrix(value, path, (spec[1], None), spec[2], limits, allow_empty_columns=True)
    if tag == "vector":
        return _parse_vector(value, path, spec[1], spec[2], limits)
    if tag == "scalar":
        return _parse_scalar(value, path, limits)
    if tag == "choice":
        choice = _parse_choice(value, path, spec[1])
        return choice, choice  # a choice ("gd", "K") is not a number string: kept as is
    raise AssertionError(tag)  # pragma: no cover


def _validate(obj: Any, origin: str, limits: CheckerLimits, *, consume: bool = False) -> Certificate:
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
        raise _fail(f"{origin}: unexpected field{'s' if len(extra) > 1 else ''} "
                    f"{', '.join(_shown(k) for k in extra)}")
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
    _check_keys(raw_game, "game", required=GAME_KEYS, optional=GAME_OPTIONAL_KEYS,
                context="the game")
    A, canon_A = _parse_matrix(raw_game["A"], "game.A", (None, None), "d x d", limits)
    d = A.nrows()
    if A.ncols() != d:
        raise _fail(f"Incompatible dimensions of game.A; expected a square matrix but found "
                    f"({d}, {A.ncols()})", "game.A")
    B, canon_B = _parse_matrix(raw_game["B"], "game.B", (d, None), "d x m1", limits)
    C, canon_C = _parse_matrix(raw_game["C"], "game.C", (d, None), "d x m2", limits)
    m1, m2 = B.ncols(), C.ncols()
    parsed_game = {"A": (A, canon_A), "B": (B, canon_B), "C": (C, canon_C)}
    for name, shape, text in (("Q", (d, d), "d x d"), ("Ru", (m1, m1), "m1 x m1"),
                              ("Rv", (m2, m2), "m2 x m2"), ("Sigma0", (d, d), "d x d")):
        parsed_game[name] = _parse_matrix(raw_game[name], f"game.{name}", shape, text, limits)
        if consume:  # the JSON rows of a parsed matrix are not needed again
            assert isinstance(raw_game, dict)  # consume: the tree json.loads made here (dicts)
            raw_game[name] = None
    if "N" in raw_game:
        if claim not in CROSS_WEIGHT_CLAIMS:
            raise _fail(f"{origin}: game.N (a cross weight) is allowed only for the claims "
                        f"{', '.join(repr(c) for c in CROSS_WEIGHT_CLAIMS)}; the checks of claim "
                        f"{claim!r} do not model it", "game.N")
        parsed_game["N"] = _parse_matrix(raw_game["N"], "game.N", (d, m1), "d x m1", limits)
        if consume:
            assert isinstance(raw_game, dict)
            raw_game["N"] = None
    game = {name: value for name, (value, _) in parsed_game.items()}

    sections, canon = {}, {}
    parsed_fields: dict[str, list] = {}
    for key in ("parameters", "witness"):
        if not isinstance(obj[key], Mapping):
            raise _fail(f"{origin}: {key} must be an object; found {_describe(obj[key])}", key)
    p_req, p_opt, w_req, w_opt, context = _field_specs(claim, obj["parameters"], d, m1, m2)
    for key, required, optional in (("parameters", p_req, p_opt), ("witness", w_req, w_opt)):
        raw = obj[key]
        _check_keys(raw, key, required=tuple(required), optional=tuple(optional), context=context)
        specs = {**required, **optional}
        parsed = {}
        for name in list(raw):
            parsed[name] = _parse_field(raw[name], f"{key}.{name}", specs[name], limits)
            if consume:
                raw[name] = None
        parsed_fields[key] = list(parsed.values())
        sections[key] = MappingProxyType({name: value for name, (value, _) in parsed.items()})
        canon[key] = {name: form for name, (_, form) in parsed.items()}

    # = game_fingerprint(raw_game) and content_fingerprint(obj), from the
    # canonical forms made while parsing
    game_hash = _sha256({name: form for name, (_, form) in parsed_game.items()})
    if game_hash != obj["game_sha256"]:
        raise _fail(
            f"{origin}: game_sha256 mismatch: the certificate records {obj['game_sha256']} but its "
            f"game hashes to {game_hash} (the game was changed after sealing)",
            "game_sha256",
        )
    content_hash = _sha256(
        {"claim": claim, "game_sha256": game_hash, "parameters": canon["parameters"],
         "witness": canon["witness"]}
    )
    if content_hash != obj["content_sha256"]:
        raise _fail(
            f"{origin}: content_sha256 mismatch: the certificate records {obj['content_sha256']} but "
            f"its claim, parameters and witness hash to {content_hash} (changed after sealing)",
            "content_sha256",
        )
    short = {id(value): form.short for value, form in
             [*parsed_game.values(), *(p for key in ("parameters", "witness") for p in parsed_fields[key])]
             if isinstance(form, Fragment)}
    return Certificate(
        short_denominators=short,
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


def parse_certificate(source: Any, *, limits: CheckerLimits | None = None) -> Certificate:
    """Read, validate and fingerprint-check a certificate, parsing its
    numbers exactly.

    Parameters
    ----------
    source : dict, str, bytes or os.PathLike
        A decoded certificate object, JSON text (a ``str`` whose first
        non-blank character after an optional BOM is ``{`` or ``[``, or
        ``bytes``), or a file path.
    limits : CheckerLimits, optional, keyword-only
        The most bytes, the largest dimension and the longest number read
        (default :data:`DEFAULT_LIMITS`: 64 MiB, 2000, 10^6 characters).

    Returns
    -------
    Certificate

    Raises
    ------
    CertificateLimitError
        If the input is beyond ``limits`` (before the work it would cost).
    CertificateFormatError
        For anything that makes the input not a valid version-1 certificate
        (see the module docstring); the message names the field.
    TypeError
        ``limits`` is not a :class:`CheckerLimits`.
    """
    if limits is None:
        limits = DEFAULT_LIMITS
    elif not isinstance(limits, CheckerLimits):
        raise TypeError(f"limits must be a CheckerLimits; found {type(limits).__name__}")
    obj, origin = _read_source(source, limits)
    return _validate(obj, origin, limits)


def _parse_and_drop(source: Any, *, limits: CheckerLimits | None = None) -> Certificate:
    """:func:`parse_certificate` for the checker alone: each matrix's JSON
    rows are dropped once it is parsed, when the JSON tree was read here
    (never a caller's mapping), and the result's ``raw`` is empty, so that
    the tree does not add to the peak memory."""
    if limits is None:
        limits = DEFAULT_LIMITS
    elif not isinstance(limits, CheckerLimits):
        raise TypeError(f"limits must be a CheckerLimits; found {type(limits).__name__}")
    obj, origin = _read_source(source, limits)
    owned = not isinstance(source, Mapping)
    return dataclasses.replace(_validate(obj, origin, limits, consume=owned), raw={})


def load_certificate(source: Any, *, limits: CheckerLimits | None = None) -> dict[str, Any]:
    """Read a certificate, validate its structure and fingerprints, and
    return the JSON object (a deep copy of the input when given a dict).

    Parameters
    ----------
    source : dict, str, bytes or os.PathLike
        As for :func:`parse_certificate`.
    limits : CheckerLimits or None, default None
        As for :func:`parse_certificate` (keyword-only; ``None`` is
        :data:`DEFAULT_LIMITS`).

    Returns
    -------
    dict
        The certificate as decoded JSON; use :func:`parse_certificate` for
        the exactly parsed form.

    Raises
    ------
    CertificateFormatError
        As for :func:`parse_certificate`.
    TypeError
        ``limits`` is not a :class:`CheckerLimits`.
    """
    cert = parse_certificate(source, limits=limits)
    return copy.deepcopy(dict(cert.raw))
