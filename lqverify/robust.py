r"""Robust control: the optimal H∞ attenuation ``gamma*`` of a game,
bracketed by certificates on both sides.

With ``Rv = gamma^2 Rv0`` (``Rv0`` the game's own ``Rv``, so ``gamma = 1``
is the game as given), the zero-sum LQ game is the state-feedback H∞
problem: player 1's saddle gain ``K*`` guarantees

.. math:: \sum_t (x_t^T Q x_t + u_t^T R^u u_t) \le \gamma^2 \sum_t v_t^T R^{v}_0 v_t
          + x_0^T \bar P x_0

for every disturbance ``v``, and the game has a value (Assumption 1 (i))
exactly when ``gamma`` exceeds the optimal attenuation ``gamma*``.
:func:`attenuation` finds ``gamma*`` by bisection (in ``log gamma``) on the
H-infinity test :func:`has_value` (Assumption 1 (i) with ``P* >= 0``, so a
singular ``Q = C1^T C1`` is allowed), to a relative tolerance, and certifies
both ends:

* ``gamma_hi`` (has a value): the **attenuation** claim, "``u = -K x``
  stabilizes ``A - B K`` and achieves attenuation ``gamma_hi``" with ``K =
  K*(gamma_hi)`` (refined beyond binary64 near ``gamma*``), checked exactly
  (a Stein witness of ``A - B K``, storage ``P >= 0`` and the bounded-real
  LMI ``<= 0``; docs/certificates.md gives the dissipation argument);
* ``gamma_lo`` (no value): the **no-attenuation** claim by its
  conjugate-point method, "no causal controller achieves an attenuation
  below ``gamma_lo``": the finite-horizon game at ``gamma_lo`` has no finite
  upper value, its Riccati iterates computed by doubling on balls
  (:mod:`lqverify.certificates._hinf`).  The Farkas multiplier of the
  synthesis LMI (``Q > 0``) is the fallback.  An end that does not certify is
  reported with the reason (``upper_status``, ``lower_status``), never as
  certified.

Where the binary64 test misjudges ``gamma*`` (it can call a ``gamma``
attainable that no controller attains; the F-16 plant by ``1e-7``), the
upper end steps out (:data:`WIDER_STEPS`) and the bracket is then bisected
with the certificates as the test (:func:`_tighten`): every end kept is a
verified certificate, whatever the floats said.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import AssumptionError, LQVerifyError, NotCertifiedError
from .game import ZeroSumLQGame
from .validation import check_bool, check_real

__all__ = ["AttenuationResult", "attenuation", "has_value", "stabilizable_modes", "write_certificates"]


#: Outward steps (in units of rtol) at which a certificate is tried when the
#: bracket's own end does not certify: at most 3/8 on each side, so the
#: certified bracket stays within rtol of the bisection's (rtol/8).
RETRY_STEPS = (0.0, 0.125, 0.25, 0.375)

#: Further outward steps (in units of rtol) of the upper end when none of
#: :data:`RETRY_STEPS` certifies; the result is then not ``converged``.
WIDER_STEPS = (4.0, 16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0)


def _mode_text(lam: complex) -> str:
    """An eigenvalue for a message: ``1.5`` for a real one (not ``1.5+0j``),
    ``0.5+0.866j`` otherwise."""
    lam = complex(lam)
    return f"{lam.real:.6g}" if lam.imag == 0 else f"{lam:.6g}"


def _bracket_text(lo: float, hi: float) -> str:
    """``[lo, hi]`` with as many significant digits (6 to 17) as it takes
    for the two ends to read differently (a tight bracket printed at 6 digits
    showed two equal ends)."""
    for digits in range(6, 18):
        a, b = f"{lo:.{digits}g}", f"{hi:.{digits}g}"
        if a != b:
            return f"[{a}, {b}]"
    return f"[{lo:.17g}, {hi:.17g}]"


def stabilizable_modes(game: ZeroSumLQGame) -> np.ndarray:
    """The eigenvalues ``lambda`` of ``A`` with ``|lambda| >= 1`` that ``B``
    cannot move (PBH: ``[A - lambda I, B]`` rank deficient); ``(A, B)`` is
    stabilizable exactly when there are none.  Kept for callers of this
    name: it is :meth:`~lqverify.game.ZeroSumLQGame.unstabilizable_modes`
    (``players="u"``), which the package itself calls.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.

    Returns
    -------
    ndarray of complex
        Possibly empty.
    """
    return game.unstabilizable_modes(players="u")


#: Relative tolerance of ``P* >= 0`` in :func:`has_value` (with a singular
#: ``Q`` the stable modes that ``Q`` does not see give ``P*`` a kernel).
PSD_RTOL = 1e-10


def has_value(game: ZeroSumLQGame, gamma: float) -> bool:
    """Whether the H-infinity problem at ``gamma`` is solvable: the game with
    ``Rv = gamma^2 Rv0`` has a stabilizing GARE solution ``P* >= 0`` with
    ``Rv - C'P*C > 0`` (Assumption 1 (i), with ``P* >= 0`` in place of ``P*
    > 0`` so that a singular, detectable ``Q`` is allowed).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (its ``Rv`` is ``Rv0``).
    gamma : float
        The attenuation level, ``> 0``.

    Returns
    -------
    bool
    """
    from .riccati import solve_gare

    try:
        sol = solve_gare(game.replace(Rv=(gamma * gamma) * game.Rv))
    except LQVerifyError:
        return False
    a = sol.assumption
    return bool(a.stabilizing and a.Rv_minus_CtPC_min_eig > 0 and _semidefinite(sol.P))


def _semidefinite(P: np.ndarray) -> bool:
    """``P >= 0`` to :data:`PSD_RTOL`, relative to its own diagonal (``D P D``
    with ``D = diag(P)^-1/2``): on a badly scaled state a ``lambda_min(P)``
    of -0.03 is -3e-11 of ``||P||`` and was taken for rounding, while the
    scaled matrix shows it is not semidefinite (no value there)."""
    diag = np.diag(P)
    if np.any(diag < -PSD_RTOL * max(1.0, float(np.max(np.abs(diag))))):
        return False
    dd = np.sqrt(np.maximum(diag, np.finfo(float).tiny * max(1.0, float(np.max(diag)))))
    S = P / dd[:, None] / dd[None, :]
    return bool(np.linalg.eigvalsh((S + S.T) / 2)[0] >= -PSD_RTOL * len(diag))


@dataclass(frozen=True)
class AttenuationResult:
    """The bracket ``[gamma_lo, gamma_hi]`` of the optimal attenuation.

    Attributes
    ----------
    gamma_lo, gamma_hi : float
        No value at ``gamma_lo``, a value at ``gamma_hi``; ``gamma_hi /
        gamma_lo - 1 <= rtol`` when ``converged``.  ``gamma_lo = 0`` when the
        game has a value at every ``gamma`` tried (no lower end).
    K : ndarray, shape (m1, d)
        ``K*(gamma_hi)``: a controller that achieves attenuation ``gamma_hi``.
    P : ndarray, shape (d, d)
        ``P*(gamma_hi)``.
    upper : Certified or None
        The attenuation certificate at ``gamma_hi`` (None if not asked for
        or not obtained).
    lower : Certified or None
        The no-attenuation certificate at ``gamma_lo``.
    upper_status, lower_status : str
        ``"certified"``, ``"not requested"``, or why not (for the lower end:
        ``"numerical: ..."``).
    at : float or None
        ``F`` of ``--at F``: the deployed controller is ``K(F gamma_hi)``.
    K_at : ndarray or None
        ``K*(F gamma_hi)``.
    at_certificate : Certified or None
        Its attenuation certificate at ``F gamma_hi``.
    at_status : str
        ``"certified"``, ``"not requested"`` or why not.
    iterations : int
        GARE solves of the bracketing and the bisection.
    rtol : float
        The requested relative tolerance.
    converged : bool
        The bracket is within ``rtol``.
    status : str
        ``"bracketed"`` or ``"no_lower_end"``.
    message : str
        One sentence.
    """

    gamma_lo: float
    gamma_hi: float
    K: np.ndarray
    P: np.ndarray
    upper: Any
    lower: Any
    upper_status: str
    lower_status: str
    iterations: int
    rtol: float
    converged: bool
    status: str
    message: str
    at: float | None = None
    K_at: np.ndarray | None = None
    at_certificate: Any = None
    at_status: str = "not requested"

    @property
    def residual(self) -> float:
        """``gamma_hi / gamma_lo - 1`` (``inf`` without a lower end)."""
        return self.gamma_hi / self.gamma_lo - 1.0 if self.gamma_lo > 0 else math.inf

    def as_dict(self, *, upper_path: str | None = None, lower_path: str | None = None,
                at_path: str | None = None) -> dict:
        """JSON-ready form (what ``lqverify gamma --json`` prints).

        Parameters
        ----------
        upper_path, lower_path, at_path : str or None, default None
            Where the certificates were written (keyword-only).

        Returns
        -------
        dict
        """
        return {"gamma_lo": self.gamma_lo, "gamma_hi": self.gamma_hi,
                "relative_gap": self.residual, "rtol": self.rtol, "converged": self.converged,
                "status": self.status, "message": self.message, "K": self.K.tolist(),
                "upper_certificate": upper_path if self.upper is not None else None,
                "upper_status": self.upper_status,
                "lower_certificate": lower_path if self.lower is not None else None,
                "lower_status": self.lower_status, "iterations": self.iterations,
                **({} if self.at is None else {
                    "at": self.at, "gamma_at": self.at * self.gamma_hi,
                    "K_at": None if self.K_at is None else self.K_at.tolist(),
                    "at_certificate": at_path if self.at_certificate is not None else None,
                    "at_status": self.at_status})}


def attenuation(game: ZeroSumLQGame, *, rtol: float = 1e-6, certify: bool = True,
                gamma_max: float = 1e12, at: float | None = None) -> AttenuationResult:
    r"""The optimal attenuation ``gamma*`` of ``game``'s ``Rv`` direction,
    bracketed, with certificates at both ends (see the module docstring).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game; ``Rv = gamma^2 Rv0`` with ``Rv0`` its ``Rv``.  ``Q >= 0``
        may be singular (``Q = C1^T C1``); needs ``(A, B)`` stabilizable and
        ``(Q, A)`` detectable.
    rtol : float, default 1e-6
        Stop when ``gamma_hi / gamma_lo - 1 <= rtol`` (keyword-only), in
        ``(0, 1)``.
    certify : bool, default True
        Produce the two certificates (keyword-only).
    gamma_max : float, default 1e12
        Give up above this ``gamma`` (keyword-only).
    at : float or None, default None
        ``F > 1``: also return the controller ``K*(F gamma_hi)`` that an
        engineer deploys, with its attenuation certificate at ``F
        gamma_hi`` (keyword-only).

    Returns
    -------
    AttenuationResult

    Raises
    ------
    AssumptionError
        ``(A, B)`` is not stabilizable (no controller achieves any
        attenuation), ``(Q, A)`` is not detectable, or there is no value
        below ``gamma_max``.
    InvalidOptionError
        A bad option.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> r = attenuation(paper_case(1), rtol=1e-4, certify=False)
    >>> round(r.gamma_hi, 3), r.gamma_hi / r.gamma_lo - 1 <= 1e-4
    (0.216, True)
    """
    from .riccati import solve_gare

    check_real("rtol", rtol, gt=0.0, lt=1.0)
    check_bool("certify", certify)
    check_real("gamma_max", gamma_max, gt=1.0)
    if at is not None:
        check_real("at", at, gt=1.0)
    # A cross weight N: the floats (stabilizability, detectability, the
    # bisection's test) run on the game without it (u = u~ - Ru^-1 N' x);
    # solve_gare and the certificates take this game, in its coordinates
    work = game.without_cross_term()
    modes = work.unstabilizable_modes(players="u")
    if modes.size and not has_value(work, gamma_max):  # a stabilizing GARE solution decides
        raise AssumptionError(
            f"(A, B) is not stabilizable: the mode {_mode_text(modes[0])} of A (|lambda| = "
            f"{abs(modes[0]):.6g} >= 1) cannot be moved by u, so no controller achieves any "
            "attenuation")
    hidden = work.undetectable_modes()
    if hidden.size:
        raise AssumptionError(
            f"(Q, A) is not detectable: the mode {_mode_text(hidden[0])} of A (|lambda| = "
            f"{abs(hidden[0]):.6g} >= 1) is not seen by Q, so the attenuation of z = (Q^1/2 x, "
            "Ru^1/2 u) says nothing about it (penalize it in Q)")
    count = 0

    def test(g: float) -> bool:
        nonlocal count
        count += 1
        return has_value(work, g)

    lo, hi = None, None
    g = 1.0
    if test(g):
        hi = g
        for _ in range(200):
            g /= 2.0
            if not test(g):
                lo = g
                break
            hi = g
    else:
        lo = g
        while hi is None:
            g *= 2.0
            if g > gamma_max:
                raise AssumptionError(f"the game has no value (Assumption 1 (i)) for any "
                                      f"gamma <= gamma_max = {gamma_max:g}")
            if test(g):
                hi = g
            else:
                lo = g
    if lo is None:
        sol = solve_gare(game.replace(Rv=hi * hi * game.Rv))
        return AttenuationResult(0.0, hi, sol.K, sol.P, None, None, "not requested",
                                 "no lower end", count, float(rtol), False, "no_lower_end",
                                 f"the game has a value at every gamma tried, down to {hi:.3g}")
    # Bisect to rtol/8: the certificates may need to step outwards by up to
    # 3 rtol/8 on each side (RETRY_STEPS), and the certified bracket must
    # still be within rtol.
    while hi / lo - 1.0 > rtol / 8:
        mid = math.sqrt(lo * hi)
        if not lo < mid < hi:
            break  # the float grid: lo and hi are adjacent
        if test(mid):
            hi = mid
        else:
            lo = mid
    sol = solve_gare(game.replace(Rv=hi * hi * game.Rv))
    K_hi = sol.K
    upper = lower = None
    upper_status = lower_status = "not requested"
    tightened = 0
    if certify:
        upper, hi, upper_status, K_hi = _certify_upper(game, sol.K, hi, rtol)
        lower, lo, lower_status = _certify_lower(game, lo, rtol)
        if upper is not None and lower is not None and hi / lo - 1.0 > rtol:
            # the binary64 test misjudged gamma* (the upper end had to step
            # out): bisect on the certificates themselves
            upper, hi, K_hi, lower, lo, tightened = _tighten(game, upper, hi, K_hi, lower, lo,
                                                             rtol)
            if tightened:
                try:
                    sol = solve_gare(game.replace(Rv=hi * hi * game.Rv))
                except LQVerifyError:
                    pass  # P stays the bisection's (the certified K is K_hi)
    K_at, at_cert, at_status = None, None, "not requested"
    if at is not None:
        g_at = at * hi
        K_at = solve_gare(game.replace(Rv=g_at * g_at * game.Rv)).K
        if certify:
            from .certificates._robust import certify_attenuation

            try:
                at_cert, at_status = certify_attenuation(game, K_at, g_at), "certified"
            except NotCertifiedError as exc:
                at_status = f"not certified: {exc}"
    ends = [name for name, st in (("upper", upper_status), ("lower", lower_status))
            if certify and st != "certified"]
    note = ""
    if ends:
        note = (f"; the {' and '.join(ends)} end{'s are' if len(ends) > 1 else ' is'} not "
                "certified (see upper_status / lower_status; a looser --rtol leaves more margin)")
    elif certify and hi / lo - 1.0 > rtol:
        note = (f"; wider than rtol = {rtol:.2g}: no controller could be certified at the "
                "bisection's gamma_hi (the binary64 GARE test is not reliable this close to "
                "gamma* here), and the bisection on the certificates stopped at this width "
                "(neither end certifies between them)")
    elif tightened:
        note = (f"; the binary64 GARE test misjudged gamma* here, so the last {tightened} "
                "bisection steps were decided by the certificates")
    return AttenuationResult(
        lo, hi, K_hi, sol.P, upper, lower, upper_status, lower_status, count, float(rtol),
        hi / lo - 1.0 <= rtol, "bracketed",
        f"gamma* in {_bracket_text(lo, hi)} (relative width {hi / lo - 1:.2g}) after {count} "
        f"GARE solves{note}", at, K_at, at_cert, at_status)


def _certify_upper(game: ZeroSumLQGame, K: np.ndarray, hi: float, rtol: float
                   ) -> tuple[Any, float, str, np.ndarray]:
    """The attenuation certificate of ``K*(gamma_hi)`` at ``gamma_hi``, or a
    little above it (:data:`RETRY_STEPS`): binary64 witnesses first, then
    the central controller and its storage refined beyond binary64 (within
    about ``1e-10`` of ``gamma*`` the binary64 ``K*`` may itself miss
    ``gamma_hi``).  Returns the certificate, its ``gamma``, the status and
    the certified ``K``."""
    status = "not certified"
    # within rtol first; then outwards in factors of 4 of rtol (the bracket is then
    # wider than asked, and says so): this close to gamma* the binary64 GARE
    # test can call a gamma attainable that no controller attains
    for step in RETRY_STEPS + WIDER_STEPS:
        g_up = hi * (1.0 + step * rtol)
        try:
            cert, K_c = _upper_at(game, K, g_up)
            return cert, g_up, "certified", K_c
        except NotCertifiedError as exc:
            status = f"not certified: {exc}"
    return None, hi, status, K


#: Most bisection steps decided by the certificates (:func:`_tighten`):
#: from the widest :data:`WIDER_STEPS` to ``rtol`` takes 17.
TIGHTEN_STEPS = 24


def _tighten(game: ZeroSumLQGame, upper: Any, hi: float, K_hi: np.ndarray, lower: Any,
             lo: float, rtol: float) -> tuple[Any, float, np.ndarray, Any, float, int]:
    """Bisect ``[lo, hi]`` (both ends certified) with the certificates as the
    test, when the binary64 GARE test put ``gamma_hi`` below ``gamma*``: at
    the midpoint a conjugate point proves it a lower end, an attenuation
    certificate an upper end; neither stops the bisection.  Sound whatever
    the floats do, since every end kept is a verified certificate.  Returns
    the new ends, their certificates, ``K`` and the number of steps."""
    from .certificates._robust import certify_no_attenuation_conjugate
    from .riccati import solve_gare

    steps = 0
    while hi / lo - 1.0 > rtol and steps < TIGHTEN_STEPS:
        mid = math.sqrt(lo * hi)
        if not lo < mid < hi:
            break
        try:
            lower, lo = certify_no_attenuation_conjugate(game, mid), mid
            steps += 1
            continue
        except NotCertifiedError:
            pass
        try:
            K = solve_gare(game.replace(Rv=mid * mid * game.Rv)).K
        except LQVerifyError:
            K = K_hi
        try:
            upper, K_hi = _upper_at(game, K, mid)
        except NotCertifiedError:
            break
        hi = mid
        steps += 1
    return upper, hi, K_hi, lower, lo, steps


def _upper_at(game: ZeroSumLQGame, K: np.ndarray, gamma: float) -> tuple[Any, np.ndarray]:
    """The attenuation certificate at ``gamma``: of ``K`` with binary64
    witnesses, else of the central controller refined beyond binary64.
    Returns it and its ``K``; raises :class:`NotCertifiedError` naming both
    failures."""
    from .certificates._numbers import to_fraction
    from .certificates._robust import certify_attenuation, certify_attenuation_central

    try:
        return certify_attenuation(game, K, gamma, refine=False), K
    except NotCertifiedError as exc:
        first = str(exc)
    try:
        cert = certify_attenuation_central(game, gamma)
    except NotCertifiedError as exc:
        raise NotCertifiedError(f"{first}; central controller refined: {exc}") from None
    return cert, np.array([[float(to_fraction(x)) for x in row]
                           for row in cert.certificate["parameters"]["K"]])


def _certify_lower(game: ZeroSumLQGame, lo: float, rtol: float) -> tuple[Any, float, str]:
    """The no-attenuation certificate at ``gamma_lo`` or a little below:
    the conjugate point of the finite-horizon game first; the Farkas
    multiplier of the synthesis LMI (``Q > 0`` only) if that fails."""
    from .certificates._robust import certify_no_attenuation, certify_no_attenuation_conjugate

    status = "numerical"
    producers = [("conjugate point", certify_no_attenuation_conjugate)]
    if game.Q_positive_definite and not game.has_cross_term:  # the LMI uses Q^-1, has no N
        producers.append(("Farkas multiplier", certify_no_attenuation))
    for name, produce in producers:
        for step in RETRY_STEPS:
            g_lo = lo / (1.0 + step * rtol)
            try:
                return produce(game, g_lo), g_lo, "certified"
            except NotCertifiedError as exc:
                status = (f"numerical: {exc}" if name == "conjugate point"
                          else f"{status}; {name}: {exc}")
            except ImportError as exc:  # cvxpy/Clarabel are dependencies; say so if broken
                return None, lo, f"{status}; the dual SDP needs cvxpy with Clarabel ({exc})"
    return None, lo, status


def write_certificates(result: AttenuationResult, outdir: str | os.PathLike[str], *,
                       overwrite: bool = False) -> tuple[str | None, str | None]:
    """Write ``attenuation.json`` and ``no-attenuation.json`` (those that
    exist) into ``outdir``.

    Parameters
    ----------
    result : AttenuationResult
        From :func:`attenuation`.
    outdir : str or os.PathLike
        An existing folder.
    overwrite : bool, default False
        Replace existing files (keyword-only).

    Returns
    -------
    upper_path, lower_path : str or None

    Raises
    ------
    FileExistsError
        A file exists and ``overwrite`` is false.
    """
    out = Path(outdir)
    paths: list[str | None] = []
    for cert, name in ((result.upper, "attenuation.json"), (result.lower, "no-attenuation.json")):
        if cert is None:
            paths.append(None)
            continue
        path = out / name
        if path.exists() and not overwrite:
            raise FileExistsError(f"refusing to overwrite {str(path)!r} (use --force)")
        path.write_text(cert.dumps() if hasattr(cert, "dumps") else json.dumps(cert))
        paths.append(str(path))
    return paths[0], paths[1]
