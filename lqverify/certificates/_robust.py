r"""Producers of the robust-control claims (private; used by
:mod:`lqverify.robust` and :mod:`lqverify.hinfnorm`).

* **attenuation** at ``gamma``: the storage ``P`` of player 2's best response
  against ``K`` in the game with ``Rv = gamma^2 Rv0`` (``Rv0`` the game's
  own ``Rv``), backed off along its Stein direction so that the
  bounded-real LMI holds with a margin that survives rounding (as the
  nash claim's ``P_upper``), and the Stein witness ``X`` of ``A - B K``;
  refined beyond binary64 when rounding eats the margin, and
  (:func:`certify_attenuation_central`) the central controller itself
  refined within about ``1e-10`` of ``gamma*``.
* **no-attenuation** at ``gamma``, method ``conjugate-point``
  (:func:`certify_no_attenuation_conjugate`): the horizon ``N`` at which the
  finite-horizon game's Riccati iterates break down and the direction ``w``,
  found by doubling on FLINT balls; the checker recomputes ``X_N`` the same
  way.  The older Farkas form (:func:`certify_no_attenuation`, ``Q > 0``):
  a multiplier ``Z`` of the synthesis LMI ``F_gamma(X, Y) < 0`` from the
  dual SDP solved by Clarabel through cvxpy, mixed with the dual's most
  interior point, rounded to rationals and projected exactly onto the
  dual's linear constraints.
* **norm-lower-bound** (:func:`certify_norm_lower_bound`): a frequency
  witness ``(t, v)`` of the closed loop of a given ``K``.

Where a witness cannot be made to verify, :class:`NotCertifiedError` says
why: such an end is numerical, never certified.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import NoStabilizingSolutionError, NotCertifiedError
from ..game import ZeroSumLQGame
from ..riccati import best_response_L
from . import _hinf, exact
from .producer import (
    Certified,
    _certified,
    _finish,
    _game_block,
    _hex,
    _m_upper,
    _stein_primal,
    stability_witness,
)

#: Rows of the synthesis LMI: (x, v, x+, Q, Ru) with sizes (d, m2, d, d, m1).
ROWS = ("x", "v", "x+", "Q", "Ru")


def _gamma_str(gamma: float) -> str:
    return float(gamma).hex()


def lift_cross_term(game: ZeroSumLQGame, certified: Certified, K: np.ndarray | None = None
                    ) -> Certified:
    """A certificate of ``game.without_cross_term()`` restated for ``game``,
    which has a cross weight ``N``: the file carries ``game`` (with ``N``)
    and the gain in its coordinates, the witnesses unchanged (the closed
    loop, the stage cost and the finite-horizon game are the same after the
    change of input ``u = u~ - Ru^-1 N' x``); the checker verifies it on
    ``game`` exactly.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game with the cross weight.
    certified : Certified
        An attenuation, conjugate-point no-attenuation or norm-lower-bound
        certificate of ``game.without_cross_term()``.
    K : ndarray or None, default None
        The gain to write, in ``game``'s coordinates (binary64; ``K~ +
        Ru^-1 N'`` rounded, or the user's own ``K``), for the claims that
        have one.  (Refined witnesses, whose margins do not survive this
        rounding, are computed in ``game``'s exact coordinates instead.)

    Returns
    -------
    Certified

    Raises
    ------
    NotCertifiedError
        A Farkas no-attenuation certificate (its LMI does not model ``N``),
        or the restated file does not verify (rounding of the reduced
        game's matrices ate the margin).
    """
    from .checker import verify
    from .format import seal

    cert: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v)
                            for k, v in certified.certificate.items()}
    if cert["claim"] == "no-attenuation" and cert["parameters"].get("method") != "conjugate-point":
        raise NotCertifiedError("the Farkas no-attenuation method does not model a cross weight N "
                                "(the conjugate-point method does)")
    cert["game"] = _game_block(game, cert["claim"])
    assert ("K" in cert["parameters"]) == (K is not None), "K: the gain of the claims with one"
    if K is not None:
        cert["parameters"]["K"] = _hex(K)
    cert["producer"]["cross_weight"] = ("witnesses of game.without_cross_term() (u = u~ - Ru^-1 "
                                        "N' x); the file states the game with N")
    cert = seal(cert, validate=False)
    report = verify(cert)
    if not report.valid:
        failed = ", ".join(c.name for c in report.failed_checks())
        raise NotCertifiedError(f"restated for the game with its cross weight N, the exact "
                                f"checker rejects the witness (failing: {failed}); could not "
                                "certify at this precision")
    return Certified(cert, report, certified.margin, certified.verifications + 1)


def _exact_reduced(game: ZeroSumLQGame) -> tuple:
    """``A, B, C, Q, Ru, Rv`` as exact rationals and, with a cross weight,
    those of the game without it, exactly: ``A - B F``, ``Q - N F`` with
    ``F = Ru^-1 N'`` (returned last; None without ``N``)."""
    from . import _refine as mp

    A, B, C, Q, Ru, Rv = (mp.to_exact(M) for M in (game.A, game.B, game.C, game.Q, game.Ru,
                                                   game.Rv))
    if not game.has_cross_term:
        return A, B, C, Q, Ru, Rv, None
    assert game.N is not None
    N = mp.to_exact(game.N)
    F = Ru.solve(N.transpose())
    return A - B * F, B, C, Q - N * F, Ru, Rv, F


def _reduced(game: ZeroSumLQGame) -> ZeroSumLQGame | None:
    """``game.without_cross_term()`` when ``game`` has a cross weight, else None."""
    return game.without_cross_term() if game.has_cross_term else None


#: Digits of the refined attenuation witnesses tried, in turn, when the
#: binary64 ones do not survive rounding (a bracket within 1e-10 of gamma*).
ATTENUATION_DIGITS = (24, 48)


def _fixed_k_riccati(g_gamma: ZeroSumLQGame, K: np.ndarray, gamma: float):
    try:
        return best_response_L(g_gamma, K)
    except NoStabilizingSolutionError as exc:
        raise NotCertifiedError(f"u = -K x does not achieve attenuation gamma = {gamma:.9g}: "
                                f"{exc}") from None


def _stability_witness(game: ZeroSumLQGame, K: np.ndarray) -> np.ndarray:
    """``X`` with ``X - A_K X A_K^T = I`` (the Stein witness of ``A - B K``)."""
    A_K = game.A - game.B @ K
    if not np.max(np.abs(np.linalg.eigvals(A_K))) < 1.0:
        raise NotCertifiedError("A - B K is not stable: u = -K x achieves no attenuation")
    return stability_witness(A_K)


def certify_attenuation(game: ZeroSumLQGame, K: np.ndarray, gamma: float, *,
                        refine: bool = True) -> Certified:
    """The attenuation certificate of ``u = -K x`` at ``gamma`` (see the
    module docstring): binary64 witnesses first, then witnesses refined to
    :data:`ATTENUATION_DIGITS` digits (player 2's Riccati equation against
    ``K`` solved by Newton's method with exact residuals), for a ``gamma``
    so close to the closed loop's norm that binary64 rounding eats the
    margin; ``refine=False`` (keyword-only) stops after binary64 (where
    the caller has a better fallback, as :func:`certify_attenuation_central`
    for a binary64 ``K*`` that may itself miss ``gamma``).  The Stein
    witness ``X`` of ``A - B K`` proves stability, so ``Q`` may be singular.

    Raises
    ------
    NotCertifiedError
        ``A - B K`` is not stable, player 2 gains without bound against
        ``K`` at ``gamma`` (``K`` does not achieve it), or no margin
        survives rounding at any of the digits tried.
    """
    if (red := _reduced(game)) is not None:
        # binary64 witnesses of the game without cross term, restated; the
        # refined ones are computed in this game's exact coordinates
        K = np.asarray(K, dtype=float)
        K_t = K - game.K_offset
        try:
            return lift_cross_term(game, certify_attenuation(red, K_t, gamma, refine=False), K)
        except NotCertifiedError as exc:
            first = exc
        br = _fixed_k_riccati(red.replace(Rv=(gamma * gamma) * red.Rv), K_t, gamma)
        X_stab = _stability_witness(game, K)
        for digits in ATTENUATION_DIGITS if refine else ():
            try:
                return _certify_attenuation_digits(game, K, gamma, br.P, X_stab, digits)
            except NotCertifiedError as exc:
                first = NotCertifiedError(f"{first}; refined to {digits} digits: {exc}")
        raise first
    g_gamma = game.replace(Rv=(gamma * gamma) * game.Rv)
    X_stab = _stability_witness(game, K)
    br = _fixed_k_riccati(g_gamma, K, gamma)
    P0, X = br.P, _stein_primal(br.stein)
    scale = max(float(np.linalg.norm(P0, 2)), 1.0) / np.linalg.norm(X, 2)

    def witness(tau: float) -> np.ndarray:
        return (P0 + tau * scale * X + (P0 + tau * scale * X).T) / 2

    def slack(tau: float) -> list[np.ndarray]:
        return [-_m_upper(g_gamma, witness(tau), K)]

    def build(tau: float) -> dict:
        return _attenuation_file(game, K, gamma, {"P": _hex(witness(tau)), "X": _hex(X_stab)},
                                 {"method": "player 2's Riccati solution against K backed off "
                                            "along its Stein direction",
                                  "value_float": float(np.trace(witness(tau) @ game.Sigma0))})

    try:
        return _certified(build, f"attenuation at gamma = {gamma:.9g}", slack=slack)
    except NotCertifiedError as exc:
        first = exc
    for digits in ATTENUATION_DIGITS if refine else ():
        try:
            return _certify_attenuation_digits(game, K, gamma, P0, X_stab, digits)
        except NotCertifiedError as exc:
            first = NotCertifiedError(f"{first}; refined to {digits} digits: {exc}")
    raise first


def certify_attenuation_central(game: ZeroSumLQGame, gamma: float, *,
                                digits: int = ATTENUATION_DIGITS[0]) -> Certified:
    """The attenuation certificate at ``gamma`` of the central controller
    ``K*(gamma)``, both refined to ``digits``: the game's GARE at ``gamma``
    is solved by Newton's method with exact residuals, ``K`` is its gain
    rounded to about ``digits + 14`` digits (a rational, not a binary64
    number), and the storage is its solution ``P*(gamma)`` (player 2's best
    response to ``K*`` is ``L*``) backed off along the Stein direction of
    the closed loop.  For a ``gamma`` within about ``1e-10`` of ``gamma*``,
    where the binary64 ``K*`` itself may not achieve ``gamma``.

    Raises
    ------
    NotCertifiedError
        The GARE has no stabilizing solution at ``gamma``, the refinement
        stalls, or no margin survives rounding.
    """
    from ..riccati import solve_gare
    from . import _refine as mp

    g_gamma = game.replace(Rv=(gamma * gamma) * game.Rv)
    try:
        sol = solve_gare(g_gamma)
    except NoStabilizingSolutionError as exc:
        raise NotCertifiedError(f"no central controller at gamma = {gamma:.9g}: {exc}") from None
    m1, m2 = game.m1, game.m2
    gq = exact.to_fmpq(Fraction(gamma))
    A, B, C, Q, Ru, Rv0, F_N = _exact_reduced(game)
    Rv = Rv0 * (gq * gq)
    BB = mp.to_exact(np.hstack([game.B, game.C]))
    RR = exact.block(Ru, exact.zeros(m1, m2), exact.zeros(m2, m1), -Rv)
    fine = mp.grid_bits(digits, 14, game.A, game.B, game.C)
    P, F, res = mp.refine_dare(A, BB, Q, RR, sol.P, rtol=Fraction(1, 10 ** (digits + 12)),
                               what="the GARE at gamma (central controller)")
    Kq = mp.round_to(exact.matrix(F.tolist()[:m1]), fine)
    # player 2's equation against the rounded K: P is its solution up to the rounding of K
    P_K, Xd, s_u, fine, res_u = _refined_storage(
        A - B * Kq, C, Q + Kq.transpose() * Ru * Kq, Rv, P, digits,
        "player 2's Riccati equation against the central K")
    if F_N is not None:  # the gain in the game's own coordinates, exactly: K = K~ + Ru^-1 N'
        Kq = Kq + F_N
    K_f = mp.to_float(Kq)
    X_stab = _stability_witness(game, K_f)

    def build(tau: float) -> dict:
        Pw = mp.round_to(P_K + Xd * (exact.to_fmpq(Fraction(tau)) * s_u), fine)
        return _finish(
            game, "attenuation", _ATTENUATION_STATEMENT,
            {"K": mp.rational_strings(Kq), "gamma": _gamma_str(gamma)},
            {"P": mp.rational_strings(Pw), "X": _hex(X_stab)},
            {"method": "central controller K*(gamma) and P*(gamma), refined by Newton's method "
                       "with exact residuals, backed off along the Stein direction",
             "digits": digits, "residual": float(res_u)})

    return _certified(build, f"attenuation at gamma = {gamma:.9g} (central, digits={digits})",
                      taus=tuple(10.0 ** -(digits + k) for k in (4, 3, 2)))


_ATTENUATION_STATEMENT = (
    "u = -K x stabilizes A - B K and achieves attenuation gamma (closed-loop H-infinity "
    "norm at most gamma, so gamma* <= gamma): sum (x'Qx + u'Ru u) <= gamma^2 sum v'Rv v "
    "+ x0'P x0 for every disturbance v (Rv the certificate's Rv).")


def _attenuation_file(game: ZeroSumLQGame, K: np.ndarray, gamma: float, witness: dict,
                      producer: dict) -> dict:
    return _finish(game, "attenuation", _ATTENUATION_STATEMENT,
                   {"K": _hex(K), "gamma": _gamma_str(gamma)}, witness, producer)


def _refined_storage(A_K: Any, C: Any, Q_K: Any, Rv: Any, P0: Any, digits: int, what: str):
    """Player 2's Riccati solution against a fixed ``K`` (closed loop
    ``A_K``, weight ``Q_K``), refined to ``digits`` by Newton's method with
    exact residuals; its Stein back-off direction and scale, the rounding
    grid (bits) and the residual."""
    from ..riccati import SteinSolver
    from . import _refine as mp

    P_K, F_u, res = mp.refine_dare(A_K, C, Q_K, -Rv, P0, rtol=Fraction(1, 10 ** (digits + 12)),
                                   what=what)
    Xd = mp.to_exact(_stein_primal(SteinSolver(mp.to_float(A_K - C * F_u))))
    scale = max(mp.max_abs(P_K), exact.fmpq(1)) / mp.max_abs(Xd)
    return P_K, Xd, scale, mp.grid_bits(digits, 14, A_K, C), res


def _certify_attenuation_digits(game: ZeroSumLQGame, K: np.ndarray, gamma: float,
                                P0: np.ndarray, X_stab: np.ndarray, digits: int) -> Certified:
    """The attenuation certificate with a witness refined to ``digits``."""
    from . import _refine as mp

    gq = exact.to_fmpq(Fraction(gamma))
    A, B, C, Q, Ru, Rv0 = (mp.to_exact(M) for M in (game.A, game.B, game.C, game.Q, game.Ru,
                                                     game.Rv))
    Kq = mp.to_exact(K)
    Q_K = Q + Kq.transpose() * Ru * Kq
    if game.has_cross_term:  # the stage cost x'(Q - N K - K'N' + K'Ru K)x, exactly
        assert game.N is not None
        NK = mp.to_exact(game.N) * Kq
        Q_K = Q_K - NK - NK.transpose()
    P_K, Xd, s_u, fine, res = _refined_storage(
        A - B * Kq, C, Q_K, Rv0 * (gq * gq), P0, digits, "player 2's Riccati equation against K")

    def build(tau: float) -> dict:
        P = mp.round_to(P_K + Xd * (exact.to_fmpq(Fraction(tau)) * s_u), fine)
        return _attenuation_file(game, K, gamma, {"P": mp.rational_strings(P), "X": _hex(X_stab)},
                                 {"method": "player 2's Riccati solution against K refined by "
                                            "Newton's method with exact residuals, backed off "
                                            "along its Stein direction", "digits": digits,
                                  "residual": float(res)})

    return _certified(build, f"attenuation at gamma = {gamma:.9g} (digits={digits})",
                      taus=tuple(10.0 ** -(digits + k) for k in (4, 3, 2)))


# ---------------------------------------------------------------- conjugate point

#: Doubling levels tried before concluding that the finite-horizon iterates
#: do not break down (``2^62`` stages).
MAX_LEVELS = 62


#: Relative tolerance of the search's tests ``X >= 0`` and ``X_next >= X``
#: (midpoints of balls whose radii grow near the conjugate point: the tests
#: only steer the search; the checker decides).
SEARCH_RTOL = 1e-6


def _concave(X: np.ndarray, C: np.ndarray, Rv: np.ndarray) -> bool:
    """Whether the stage at ``X`` is well posed in floats: ``X`` finite and
    ``>= 0``, ``Rv - C'XC > 0``."""
    if not np.all(np.isfinite(X)):
        return False
    scale = max(1.0, float(np.max(np.abs(X))))
    return (np.linalg.eigvalsh((X + X.T) / 2)[0] >= -SEARCH_RTOL * scale
            and np.linalg.eigvalsh(Rv - C.T @ X @ C)[0] > 0)


def _mid(X: Any) -> np.ndarray:
    """The midpoints of a ball matrix as floats."""
    n, m = X.nrows(), X.ncols()
    return np.array([[float(X[i, j].mid()) for j in range(m)] for i in range(n)])


def conjugate_point(game: ZeroSumLQGame, gamma: float) -> tuple[int, np.ndarray, np.ndarray]:
    """:func:`_conjugate_point` at the checker's first precision, then at its
    second when an inverse cannot be proven at the first (badly scaled
    data)."""
    first = _hinf.DOUBLING_PRECISIONS[0]
    try:
        return _conjugate_point(game, gamma, first)
    except NotCertifiedError as exc:
        if "no inverse" not in str(exc):
            raise
        return _conjugate_point(game, gamma, _hinf.DOUBLING_PRECISIONS[-1])


def _conjugate_point(game: ZeroSumLQGame, gamma: float, prec: int
                     ) -> tuple[int, np.ndarray, np.ndarray]:
    """The horizon ``N`` at which the finite-horizon game at ``gamma`` breaks
    down (``w'(C'X_N C - gamma^2 Rv0) w > 0``), found by doubling on the
    exact data in ball arithmetic (the checker's precision; binary64
    doubling drifts over the ``1e7`` stages a bracket of ``1e-10`` can
    need when the closed loop becomes marginal at ``gamma*``): ``(N, w,
    X_N)``.

    Raises
    ------
    NotCertifiedError
        The iterates stay well posed for ``2^62`` stages (``gamma`` may be
        attainable).
    """
    from . import _refine as mp

    gq = exact.to_fmpq(Fraction(gamma))
    A, B, C, Q, Ru, Rv0 = (mp.to_exact(M) for M in (game.A, game.B, game.C, game.Q, game.Ru,
                                                     game.Rv))
    Rv_q = Rv0 * (gq * gq)
    G = _hinf.riccati_g(B, C, Ru, Rv_q)
    Cf, Rv = game.C, (gamma * gamma) * game.Rv

    def grows(X: np.ndarray, Y: np.ndarray) -> bool:
        """``Y >= X``: the true iterates increase until the breakdown, so a
        step that lands below its start has passed a pole of the Riccati map
        (its algebraic continuation is not the game)."""
        D = (Y - X + (Y - X).T) / 2
        return np.linalg.eigvalsh(D)[0] >= -SEARCH_RTOL * max(1.0, float(np.max(np.abs(Y))))

    previous: list[np.ndarray] = []

    def stop(H: Any) -> bool:
        Hf = _mid(H)
        bad = not _concave(Hf, Cf, Rv) or (bool(previous) and not grows(previous[-1], Hf))
        previous.append(Hf)
        return bool(bad)

    levels = _hinf.doubling_levels(A, G, Q, MAX_LEVELS + 2, prec, stop=stop)
    if len(levels) > MAX_LEVELS and _concave(_mid(levels[-1][2]), Cf, Rv):
        raise NotCertifiedError(
            f"the finite-horizon game at gamma = {gamma:.9g} stays well posed for 2^{MAX_LEVELS} "
            "stages: no conjugate point (gamma may be attainable)")
    X, Xf, N = None, np.zeros((game.d, game.d)), 0
    for k in range(len(levels) - 2, -1, -1):  # the largest N with X_N well posed
        Xn = _hinf.apply_level(levels[k], X, prec)
        if Xn is None:
            continue
        Xnf = _mid(Xn)
        if _concave(Xnf, Cf, Rv) and grows(Xf, Xnf):
            X, Xf, N = Xn, Xnf, N + 2 ** k
    # The stage after N should break down.  Near the conjugate point the
    # balls are least accurate, and most so along a path of single steps:
    # each candidate horizon after N is composed afresh from the levels of
    # its binary digits (as the checker computes it).
    for N1 in range(N + 1, N + 1 + MAX_SINGLE_STEPS):
        X_N1 = None
        for k in range(N1.bit_length()):
            if N1 >> k & 1:
                X_N1 = _hinf.apply_level(levels[k], X_N1, prec)
                if X_N1 is None:
                    break
        if X_N1 is None or N1.bit_length() > len(levels):
            continue
        lam, V = np.linalg.eigh(Cf.T @ _mid(X_N1) @ Cf - Rv)
        if lam[-1] > 0:
            w = V[:, -1] / np.max(np.abs(V[:, -1]))
            return N1, w, _mid(X_N1)
    raise NotCertifiedError(f"no conjugate point found at gamma = {gamma:.9g} (the stages "
                            f"after {N} well-posed ones have no inverse or are still concave)")


#: Horizons tried past the doubling search's (see :func:`_conjugate_point`).
MAX_SINGLE_STEPS = 8


def certify_no_attenuation_conjugate(game: ZeroSumLQGame, gamma: float) -> Certified:
    """The conjugate-point no-attenuation certificate at ``gamma``: the
    horizon and direction of :func:`conjugate_point`, decided by the checker
    in ball arithmetic (see :mod:`lqverify.certificates._hinf`)."""
    if (red := _reduced(game)) is not None:
        return lift_cross_term(game, certify_no_attenuation_conjugate(red, gamma))
    N, w, X_N = conjugate_point(game, gamma)

    def build(tau: float) -> dict:
        return _finish(
            game, "no-attenuation",
            "No causal state-feedback controller achieves an attenuation below gamma (relative to "
            "the certificate's Rv), so gamma <= gamma*: the finite-horizon game at gamma has a "
            "conjugate point (its upper value is unbounded) at the certified horizon.",
            {"gamma": _gamma_str(gamma), "method": "conjugate-point"},
            {"horizon": str(N), "w": [float(x).hex() for x in w]},
            {"method": "finite-horizon Riccati iterates by doubling (floats) to the first "
                       "stage that is not strictly concave",
             "margin_float": float(w @ (game.C.T @ X_N @ game.C - gamma * gamma * game.Rv) @ w)})

    return _certified(build, f"no-attenuation at gamma = {gamma:.9g} (conjugate point)",
                      uses_margin=False)


# ---------------------------------------------------------------- frequency witness


def certify_norm_lower_bound(game: ZeroSumLQGame, K: np.ndarray, t: float, v: np.ndarray,
                             gamma: float) -> Certified:
    """The norm-lower-bound certificate: at ``z = ((1 - t^2) + 2ti)/(1 + t^2)``
    the closed loop of ``u = -K x`` has gain at least ``gamma`` in the
    direction ``v`` (complex, length ``m2``)."""
    if (red := _reduced(game)) is not None:
        K = np.asarray(K, dtype=float)
        return lift_cross_term(game, certify_norm_lower_bound(red, K - game.K_offset, t, v, gamma),
                               K)

    def build(tau: float) -> dict:
        return _finish(
            game, "norm-lower-bound",
            "The closed-loop H-infinity norm of u = -K x (from Rv^(1/2) v to (Q^(1/2) x, "
            "Ru^(1/2) u), Rv the certificate's Rv) is at least gamma (infinite if A - B K is not "
            "stable): sigma_max(T(z)) >= gamma at the point z of the unit circle given by t.",
            {"K": _hex(K), "gamma": _gamma_str(gamma), "t": float(t).hex()},
            {"v_re": [float(x).hex() for x in np.real(v)],
             "v_im": [float(x).hex() for x in np.imag(v)]},
            {"method": "frequency sweep and golden-section refinement of sigma_max",
             "frequency": float(2 * np.arctan(t))})

    return _certified(build, f"norm lower bound gamma = {gamma:.9g}", uses_margin=False)


def _blocks(d: int, m1: int, m2: int) -> list[slice]:
    sizes = (d, m2, d, d, m1)
    starts = np.cumsum((0,) + sizes)
    return [slice(int(starts[k]), int(starts[k + 1])) for k in range(5)]


def _adjoint(Z: Any, A: np.ndarray, B: np.ndarray, s: list[slice]) -> tuple[Any, Any]:
    """The linear part of ``tr(Z F(X, Y))``: ``(sym M_X, N_Y)`` (zero for a
    multiplier); works on numpy arrays and on cvxpy expressions."""
    M = -Z[s[0], s[0]] - Z[s[2], s[2]] + 2 * Z[s[0], s[2]] @ A + 2 * Z[s[0], s[3]]
    return M + M.T, Z[s[0], s[4]] - Z[s[0], s[2]] @ B


def _dual_value(Z: Any, game: ZeroSumLQGame, gamma: float, s: list[slice]) -> Any:
    import cvxpy as cp

    tr = cp.trace if isinstance(Z, cp.Expression) else np.trace
    Qi, Ri = np.linalg.inv(game.Q), np.linalg.inv(game.Ru)
    return (-(gamma ** 2) * tr(Z[s[1], s[1]] @ game.Rv) + 2 * tr(Z[s[1], s[2]] @ game.C)
            - tr(Z[s[3], s[3]] @ Qi) - tr(Z[s[4], s[4]] @ Ri))


def _solve_dual(game: ZeroSumLQGame, gamma: float, *, interior: bool = False):
    """``max tr(Z F0)`` over the normalized multipliers, or (``interior``)
    the one with the largest smallest eigenvalue."""
    import cvxpy as cp

    d, m1, m2 = game.d, game.m1, game.m2
    n = 3 * d + m1 + m2
    s = _blocks(d, m1, m2)
    Z = cp.Variable((n, n), symmetric=True)
    sym_X, N_Y = _adjoint(Z, game.A, game.B, s)
    cons = [Z >> 0, sym_X == 0, N_Y == 0, cp.trace(Z) == 1]
    value = _dual_value(Z, game, gamma, s)
    if not interior:
        prob = cp.Problem(cp.Maximize(value), cons)
    else:
        t = cp.Variable()
        prob = cp.Problem(cp.Maximize(t), cons + [Z - t * np.eye(n) >> 0])
    import warnings

    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate": the status says so, and is checked below
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12,
                       max_iter=500)
    except cp.error.SolverError as exc:
        return "solver_error", None, str(exc)
    if prob.status not in ("optimal", "optimal_inaccurate") or Z.value is None:
        return prob.status, None, ""
    return prob.status, np.asarray(Z.value), float(value.value)


def _exact_multiplier(game: ZeroSumLQGame, Zf: np.ndarray):
    """Round ``Zf`` to rationals and project it exactly onto the dual's
    linear constraints (``sym M_X = 0``, ``N_Y = 0``), in the coordinates of
    its upper triangle."""
    d, m1, m2 = game.d, game.m1, game.m2
    n = Zf.shape[0]
    s = _blocks(d, m1, m2)
    idx = [(i, j) for i in range(n) for j in range(i, n)]
    A, B = (exact.matrix([[Fraction(float(v)) for v in row] for row in M]) for M in (game.A, game.B))

    # The constraints as rows over the upper-triangular entries, by linearity:
    # the adjoint of each symmetric basis matrix (exact rationals).
    cols = []
    for (i, j) in idx:
        Zb = exact.fmpq_mat(n, n, [1 if (r, c) in ((i, j), (j, i)) else 0
                                    for r in range(n) for c in range(n)])
        cols.append(_adjoint_exact(Zb, A, B, s))
    n_eq = len(cols[0])
    M = exact.fmpq_mat(n_eq, len(idx), [cols[k][r] for r in range(n_eq) for k in range(len(idx))])
    z = exact.fmpq_mat(len(idx), 1, [exact.to_fmpq(Fraction(float(Zf[i, j]))) for (i, j) in idx])
    r = M * z
    MMt = M * M.transpose()
    try:
        lam = MMt.solve(r)
    except ZeroDivisionError:
        # dependent constraints: solve the normal equations in least squares
        raise NotCertifiedError("the dual's constraints are dependent; no exact projection") from None
    z = z - M.transpose() * lam
    vals = [[exact.fmpq(0)] * n for _ in range(n)]
    for k, (i, j) in enumerate(idx):
        vals[i][j] = vals[j][i] = z[k, 0]
    return exact.fmpq_mat(n, n, [x for row in vals for x in row])


def _adjoint_exact(Z, A, B, s) -> list:
    """The entries of ``(sym M_X, N_Y)`` of an exact ``Z`` (upper triangle of
    ``sym M_X``, then ``N_Y`` row by row)."""
    def blk(a: slice, b: slice):
        rows = Z.tolist()
        return exact.fmpq_mat(a.stop - a.start, b.stop - b.start,
                              [rows[i][j] for i in range(a.start, a.stop)
                               for j in range(b.start, b.stop)])

    M = -blk(s[0], s[0]) - blk(s[2], s[2]) + blk(s[0], s[2]) * A * 2 + blk(s[0], s[3]) * 2
    S = M + M.transpose()
    N = blk(s[0], s[4]) - blk(s[0], s[2]) * B
    d = S.nrows()
    out = [S[i, j] for i in range(d) for j in range(i, d)]
    out += [N[i, j] for i in range(N.nrows()) for j in range(N.ncols())]
    return out


def certify_no_attenuation(game: ZeroSumLQGame, gamma: float) -> Certified:
    """The no-attenuation certificate at ``gamma`` (see the module docstring).

    Raises
    ------
    NotCertifiedError
        The dual SDP has no positive value (``gamma`` may be attainable),
        the solver fails, or the rounded multiplier cannot be made exactly
        feasible, or the game has a cross weight (the LMI does not model
        it); the message says which.
    """
    if game.has_cross_term:
        raise NotCertifiedError("the Farkas no-attenuation method does not model a cross weight N "
                                "(the conjugate-point method does)")
    status, Z_opt, best = _solve_dual(game, gamma)
    if Z_opt is None:
        raise NotCertifiedError(f"the dual SDP at gamma = {gamma:.9g} ended with status "
                                f"{status!r}; no multiplier")
    if not best > 0:
        raise NotCertifiedError(f"the dual SDP's value at gamma = {gamma:.9g} is {best:.3g} <= 0: "
                                "no multiplier proves that gamma is not attainable")
    # The optimum lies on a low-rank face (its zero eigenvalues come out as
    # -1e-13); mix in the most interior multiplier, as much as keeps half
    # the optimal value: Z = (1 - th) Z_opt + th Z_int.
    _, Z_int, v_int = _solve_dual(game, gamma, interior=True)
    if Z_int is not None and v_int < best:
        th = min(0.5, (best / 2) / (best - v_int))
        Zf = (1 - th) * Z_opt + th * Z_int
        center = f"optimum mixed with the most interior multiplier (weight {th:.3g})"
    else:
        Zf, center = Z_opt, "optimum"
    Zq = _exact_multiplier(game, (Zf + Zf.T) / 2)
    witness = {"Z": [[exact.rational_str(Zq[i, j]) for j in range(Zq.ncols())]
                     for i in range(Zq.nrows())]}

    def build(tau: float) -> dict:
        return _finish(
            game, "no-attenuation",
            "No static state feedback u = -K x achieves an attenuation strictly below gamma "
            "(relative to the certificate's Rv), so gamma <= gamma*: the strict synthesis LMI in "
            "X = P^-1, Y = K X is infeasible.",
            {"gamma": _gamma_str(gamma)}, witness,
            {"method": "Farkas multiplier: dual SDP (Clarabel), analytic center, rounded and "
                       "projected exactly", "dual_value_float": best,
             "center": center})

    try:
        return _certified(build, f"no-attenuation at gamma = {gamma:.9g}", uses_margin=False)
    except NotCertifiedError as exc:
        raise NotCertifiedError(
            f"{exc} (the dual's value {best:.3g} at gamma = {gamma:.9g} is below what its "
            "rounded, exactly projected multiplier keeps: a low-rank optimal face this close "
            "to the optimal attenuation)") from None
