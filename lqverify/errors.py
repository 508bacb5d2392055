"""The exceptions lqverify raises.

Every exception derives from :class:`LQVerifyError`, and each specific one
also derives from the builtin a caller would naturally catch (``ValueError``
for bad input, ``ArithmeticError`` for a mathematical condition that fails),
as ``hypothesis.errors.InvalidArgument`` does.  A Riccati equation without a
stabilizing solution is also a ``numpy.linalg.LinAlgError``, which is what
``scipy.linalg.solve_discrete_are`` and ``control.dare`` raise, so code
written against them keeps working (the CLI still reports it as a failed
condition, exit 1, not as bad input).  The CLI turns each into one
line and an exit code (see :mod:`lqverify.cli`).
"""

from __future__ import annotations

if __name__.startswith("lqverify"):  # the package: numpy is one of its dependencies
    from numpy.linalg import LinAlgError as _LinAlgError
else:  # loaded by file path by the standalone certificate checker, which imports no numpy

    class _LinAlgError(ValueError):  # type: ignore[no-redef]
        """Stand-in for ``numpy.linalg.LinAlgError`` (a ``ValueError``)."""

__all__ = [
    "LQVerifyError",
    "InvalidGameError",
    "GameFileError",
    "InvalidPolicyError",
    "InvalidOptionError",
    "NotStabilizingError",
    "NoStabilizingSolutionError",
    "InnerProblemError",
    "AssumptionError",
    "ProjectionError",
    "AlgorithmError",
    "NotCertifiedError",
    "NumericalWarning",
]


class LQVerifyError(Exception):
    """Base class of every error raised by lqverify."""


class InvalidGameError(LQVerifyError, ValueError):
    """The game data are malformed: a shape, a non-finite entry, a matrix
    that is not symmetric or not positive definite."""


class GameFileError(InvalidGameError):
    """A game file cannot be read: missing, empty, not JSON, missing keys,
    non-numeric entries, or an unknown built-in name."""


class InvalidPolicyError(LQVerifyError, ValueError):
    """A policy pair ``(K, L)`` has the wrong shape or non-finite entries."""


class InvalidOptionError(LQVerifyError, ValueError):
    """A keyword option is outside its documented range or set of values."""


class NotStabilizingError(LQVerifyError, ArithmeticError):
    """The closed loop ``A - B K - C L`` has spectral radius ``>= 1``, so the
    cost ``C(K, L)`` is infinite and ``P_{K,L}``, ``Sigma_{K,L}`` do not
    exist.

    Parameters
    ----------
    message : str
        What is not stabilizing, and by how much.
    spectral_radius : float or None, default None
        ``rho(A - B K - C L)`` when known (keyword-only).

    Attributes
    ----------
    spectral_radius : float or None
        The spectral radius given, or ``None``.
    """

    def __init__(self, message: str, *, spectral_radius: float | None = None):
        super().__init__(message)
        self.spectral_radius = spectral_radius


class NoStabilizingSolutionError(LQVerifyError, ArithmeticError, _LinAlgError):
    """A Riccati equation has no stabilizing solution (or none could be
    computed to the required accuracy).

    Also a ``numpy.linalg.LinAlgError`` (hence a ``ValueError``), as the
    errors of ``scipy.linalg.solve_discrete_are`` and ``control.dare`` are.
    """


class InnerProblemError(NoStabilizingSolutionError):
    """The inner LQR problem for a given ``L`` (``equ:Inner_Riccati``) has
    no stabilizing solution with ``Ru + B^T P B > 0``."""


class AssumptionError(LQVerifyError, ArithmeticError):
    """The game fails a part of Assumption 1 (``assum:invertibility``) that
    the requested operation needs."""


class ProjectionError(LQVerifyError, ArithmeticError):
    """A projection onto ``Omega`` (``equ:def_proj_GD``, ``_NG``, ``_GN``)
    could not be computed reliably: the SDP solver did not report an
    optimal status, or the result fails its optimality check."""


class AlgorithmError(LQVerifyError, ArithmeticError):
    """A policy-optimization run cannot start (e.g. its initial pair is not
    stabilizing or its initial ``L`` is not in ``Omega``)."""


class NotCertifiedError(LQVerifyError, ArithmeticError):
    """The producer could not build a certificate that passes the exact
    checker (a claim that does not hold, or holds with too little margin to
    survive rounding); the message says which check and why."""


class NumericalWarning(RuntimeWarning):
    """Numerical warnings (scipy's ``LinAlgWarning``, numpy's overflow ...)
    met during one lqverify call, summarized as one warning.

    The call's result keeps them all in its ``warnings`` attribute
    (:class:`~lqverify.GameSolution`, :class:`~lqverify.algorithms.RunResult`);
    the results were checked as usual (residuals, stability, margins), so
    the warning says where to look, not that the result is wrong.
    """
