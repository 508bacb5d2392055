"""The certificate modules' errors and the checker's limits (private; the
public names are re-exported by :mod:`lqverify.certificates.format`).

:class:`CertificateFormatError` derives from
:class:`lqverify.errors.LQVerifyError` when the modules are loaded as
``lqverify.certificates``; when the directory is loaded as a standalone
package (``python lqverify/certificates/checker.py CERT.json``) the base is
taken from an already imported ``lqverify.errors``, else from
``lqverify/errors.py`` loaded by file path (it imports nothing), else a
local stand-in class.  Standard library only.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

__all__ = ["CertificateFormatError", "CertificateLimitError", "CheckerLimits", "DEFAULT_LIMITS"]


def _resolve_base_error() -> type[Exception]:
    """``lqverify.errors.LQVerifyError`` without importing ``lqverify``'s
    ``__init__`` (which imports numpy and scipy) when loaded standalone."""
    try:
        from ..errors import LQVerifyError as package_error  # loaded as lqverify.certificates
        return package_error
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


if TYPE_CHECKING:  # the class a type checker sees: the package's (the run-time base when loaded as such)
    from ..errors import LQVerifyError as _LQVerifyError
else:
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

    Parameters
    ----------
    message : str
        What is wrong, naming the field.
    path : str or None, default None
        The field path the problem is in (keyword-only).

    Attributes
    ----------
    path : str or None
        The field path the problem is in (``"witness.X[1][2]"``), if any.
    """

    def __init__(self, message: str, *, path: str | None = None):
        super().__init__(message)
        self.path = path


class CertificateLimitError(CertificateFormatError):
    """A certificate is beyond the checker's limits (:class:`CheckerLimits`):
    too many bytes, a dimension above ``max_dim`` or a number longer than
    ``max_digits``.  It is not a judgement of the certificate, which was
    not checked; the message says which limit and how to raise it.  A
    :class:`CertificateFormatError` (exit status 2).

    Parameters
    ----------
    message : str
        Which limit was exceeded and how to raise it.
    limit : str
        The limit's name (keyword-only, required).
    path : str or None, default None
        The field path, if known (keyword-only).

    Attributes
    ----------
    limit : str
        ``"max_bytes"``, ``"max_dim"``, ``"max_digits"`` or ``"max_exact_work"``.
    path : str or None
        The field path, if known.
    """

    def __init__(self, message: str, *, limit: str, path: str | None = None):
        super().__init__(message, path=path)
        self.limit = limit


RAISE_LIMITS_HINT = "raise with --max-bytes / --max-dim / --max-digits / --max-exact-work"


@dataclass(frozen=True, kw_only=True)
class CheckerLimits:
    """What the checker agrees to read; anything beyond is refused with a
    :class:`CertificateLimitError` before the work it would cost is done.

    The defaults admit every certificate lqverify produces up to ``d = 500``
    (a ``d = 500`` *nash* certificate of binary64 witnesses is about 35 MB) with room to spare;
    raise them for larger inputs (``--max-bytes``, ``--max-dim``,
    ``--max-digits`` on the command line).  Keyword-only.

    Attributes
    ----------
    max_bytes : int
        The largest file or text read, in bytes (default 64 MiB =
        67,108,864).  A file is read in one call of at most ``max_bytes + 1``
        bytes, so an endless input (``/dev/zero``) is refused quickly.
    max_dim : int
        The largest free dimension: ``d`` (rows of ``game.A``), ``m1``
        (columns of ``game.B``), ``m2`` (columns of ``game.C``) and the
        number ``r`` of columns of ``witness.Z_factor`` (default 2000); every
        other dimension is fixed by these.
    max_digits : int
        The longest number, in characters of its text (sign included): a
        JSON integer literal or a number string (``"p/q"``, hex); a number
        given in memory (``int``, ``Fraction``, ``fmpq``) is measured by its
        canonical ``"p/q"`` text (default 1,000,000).  JSON float literals
        are not limited: whatever their length, one is read in linear time
        as a binary64 value.
    max_exact_work : int
        The most word operations (estimated before it starts) of one exact
        definiteness decision that neither the rounding-error bound nor a
        refuting vector settles: the rank split of a singular matrix or the
        elimination (default 2,000,000,000, about two seconds of exact
        arithmetic on this project's 2-core machine).  Beyond it the
        certificate is refused (exit 2) naming the check, not judged.
    """

    max_bytes: int = 64 * 1024 * 1024
    max_dim: int = 2000
    max_digits: int = 1_000_000
    max_exact_work: int = 2_000_000_000

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_dim", "max_digits", "max_exact_work"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"CheckerLimits.{name} must be a positive integer; got {value!r}")


DEFAULT_LIMITS = CheckerLimits()


def _beyond(what: str, limit: str, path: str | None = None) -> CertificateLimitError:
    """``beyond the checker's limits (<what>); raise with ...``."""
    return CertificateLimitError(f"beyond the checker's limits ({what}); {RAISE_LIMITS_HINT}",
                                 limit=limit, path=path)


def _prefixed(exc: CertificateFormatError, prefix: str) -> CertificateFormatError:
    """The same error (same class and attributes) with ``prefix: `` in front
    of its message."""
    new = type(exc).__new__(type(exc))
    new.__dict__.update(exc.__dict__)
    new.args = (f"{prefix}: {exc}",)
    return new


def _fail(message: str, path: str | None = None) -> CertificateFormatError:
    return CertificateFormatError(message, path=path)


def _shown(text: str, limit: int = 40) -> str:
    """``repr(text)``, shortened to about ``limit`` characters."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the string {_shown(value)}"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, (list, tuple)):
        return f"a list of length {len(value)}"
    if isinstance(value, int):
        bits = abs(value).bit_length()
        # repr of an int over 4,300 digits raises (int_max_str_digits)
        return f"the number {value!r}" if bits <= 128 else f"an integer of {bits} bits"
    if isinstance(value, float):
        return f"the number {value!r}"
    return f"a {type(value).__name__}"
