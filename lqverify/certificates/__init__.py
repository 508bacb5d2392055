"""Certificates: a JSON format for checkable claims about a zero-sum LQ game,
exact rational arithmetic, and an independent checker.

A certificate states one claim (the registry ``CLAIMS``: ``stabilizing``,
``nash``, ``inner-bound``, ``projection``, ``nonconvexity`` about the paper's
game, and the H-infinity ``attenuation``, ``no-attenuation``,
``norm-lower-bound``) about a game, with the witness matrices
that prove it; :func:`verify` re-derives every inequality exactly over the
rationals.  The format is documented in :mod:`.format`, the mathematics of
each claim in :mod:`.checker`, exact definiteness in :mod:`.exact`.

This package imports only :mod:`.exact`, :mod:`.format` (with its private
``_numbers``, ``_canonical``, ``_schema`` and ``_errors``) and :mod:`.checker`
(standard library + ``flint``): no numpy, scipy or cvxpy.  Every name is loaded
on first use: the checker's, so that ``python -m lqverify.certificates.checker``
does not find its own module already imported (which makes ``runpy`` warn),
and the rest so that importing the claims registry (``_schema``, the
standard library only) does not load FLINT.
"""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the names, for type checkers; at run time they load on first use
    from .checker import Check, VerificationReport, main, verify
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

_EXACT_NAMES = ("DefinitenessResult", "definiteness", "is_pd", "is_psd")
_FORMAT_NAMES = ("CLAIMS", "DEFAULT_LIMITS", "FORMAT_NAME", "FORMAT_VERSION", "GAME_KEYS",
                 "Certificate", "CertificateFormatError", "CertificateLimitError", "CheckerLimits",
                 "canonical_json", "canonical_number", "content_fingerprint", "dumps_certificate",
                 "encode_matrix", "encode_number", "encode_vector", "game_fingerprint",
                 "load_certificate", "parse_certificate", "seal", "to_fraction")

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
    "Check",
    "VerificationReport",
    "verify",
    "main",
]


_HOME = {**dict.fromkeys(_EXACT_NAMES, "exact"), **dict.fromkeys(_FORMAT_NAMES, "format"),
         **dict.fromkeys(_CHECKER_NAMES, "checker")}


def __getattr__(name: str) -> Any:
    # Every name loads its module (and FLINT) on first use: the registry of
    # claims (``_schema``, standard library only) is imported by the CLI at
    # start-up, which must not pay for FLINT.
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))
