"""The certificate modules' error class (private; the public names are
re-exported by :mod:`lqverify.certificates.format`).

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
from pathlib import Path
from typing import Any, Mapping

__all__ = ["CertificateFormatError"]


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
