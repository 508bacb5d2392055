"""Certificates: a JSON format for checkable claims about a zero-sum LQ game,
exact rational arithmetic, and an independent checker.

A certificate states one claim (``stabilizing``, ``nash``, ``inner-bound``,
``projection``, ``nonconvexity``) about a game, with the witness matrices
that prove it; :func:`verify` re-derives every inequality exactly over the
rationals.  The format is documented in :mod:`.format`, the mathematics of
each claim in :mod:`.checker`, exact definiteness in :mod:`.exact`.

This package imports only :mod:`.exact`, :mod:`.format` (with its private
``_numbers``, ``_canonical``, ``_schema`` and ``_errors``) and :mod:`.checker`
(standard library + ``flint``): no numpy, scipy or cvxpy.  The checker names
(:func:`verify`, :class:`VerificationReport`, :class:`Check`, :func:`main`)
are loaded on first use, so that ``python -m lqverify.certificates.checker``
does not find its own module already imported (which makes ``runpy`` warn).
"""

from .exact import DefinitenessResult, definiteness, is_pd, is_psd
from .format import (
    CLAIMS,
    DEFAULT_LIMITS,
    FORMAT_NAME,
    FORMAT_VERSION,
    GAME_KEYS,
    Certificate,
    CertificateFormatError,
    CertificateLimitError,
    CheckerLimits,
    canonical_json,
    canonical_number,
    content_fingerprint,
    dumps_certificate,
    encode_matrix,
    encode_number,
    encode_vector,
    game_fingerprint,
    load_certificate,
    parse_certificate,
    seal,
    to_fraction,
)

_CHECKER_NAMES = ("Check", "VerificationReport", "verify", "main")

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CLAIMS",
    "GAME_KEYS",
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
    "game_fingerprint",
    "content_fingerprint",
    "seal",
    "dumps_certificate",
    "parse_certificate",
    "load_certificate",
    "DefinitenessResult",
    "definiteness",
    "is_pd",
    "is_psd",
    *_CHECKER_NAMES,
]


def __getattr__(name: str):
    if name in _CHECKER_NAMES:
        from . import checker

        return getattr(checker, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_CHECKER_NAMES))
