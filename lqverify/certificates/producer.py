"""The (untrusted) producer of certificates.

Each ``certify_*`` function computes a witness in floating point (Riccati
and Stein solutions, the projection's multiplier), backs it off into the
interior of its cone by a margin ``tau`` that rounding cannot undo, writes
every number as an exact hex float, seals the certificate (``game_sha256``,
``content_sha256``) and runs the exact checker on it once before returning
it as a :class:`Certified` (the certificate and the checker's report).

The margin is chosen from the float slack, not by trial: the claim's
matrices are formed in floating point at a few candidate margins and the
smallest ``tau`` whose matrices have a scaled smallest eigenvalue well above
the checker's rounding-error floor (:func:`_slack_target`) is used; only if
the exact check still rejects it is ``tau`` raised (at most
``len(MARGIN_RETRIES)`` more verifications).  If the checker rejects every
try, the result is :class:`lqverify.errors.NotCertifiedError` -- never a
weaker claim under the same name.

The value-bound SDPs of the nash claim are a cross-check on request
(``sdp_check=True``, CLI ``--sdp-check``): their outcome is recorded beside
the certificate and never blocks one the exact check accepts.

The checker (:mod:`lqverify.certificates.checker`) recomputes everything
from the game and the witness in exact rational arithmetic; nothing the
producer computed is trusted.  The mathematics of each claim is in
``docs/certificates.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import __version__
from .._linalg import spectral_radius, symmetrize
from .._threads import limit_blas_by_size
from ..errors import InvalidOptionError, NoStabilizingSolutionError, NotCertifiedError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..generators import as_generator
from ..policy import validate_policy
from ..riccati import GameSolution, SteinSolver, best_response_L, solve_gare, solve_inner
from ..validation import Q_L, check_choice, check_int, omega_margin, validate_gain
from . import exact
from .checker import VerificationReport, verify
from .format import CROSS_WEIGHT_CLAIMS, FORMAT_NAME, FORMAT_VERSION, GAME_CLAIMS, seal

__all__ = [
    "CLAIMS",
    "Certified",
    "certify_stabilizing",
    "certify_nash",
    "certify_inner_bound",
    "certify_projection",
    "certify_nonconvexity",
    "canonical_nonconvexity_game",
    "search_nonconvexity",
    "certify_claim",
    "CANONICAL_G1",
    "CANONICAL_G2",
]

#: The claims :func:`certify_claim` makes (the registry's ``GAME_CLAIMS``).
CLAIMS = GAME_CLAIMS

#: Candidate back-off margins, relative to the scale of the witness, three
#: per decade: the smallest whose float slack clears :func:`_slack_target`
#: is tried first.
MARGINS = tuple(float(f"{10.0 ** (k / 3):.3g}") for k in range(-36, -17))

#: Up to this order the exact elimination is cheap (milliseconds), so the
#: margin need not clear the rounding-error bound's floor.
SMALL_ORDER = 32

#: Factors by which ``tau`` is raised when the exact check rejects it anyway.
MARGIN_RETRIES = (10.0, 100.0)


@dataclass(frozen=True, eq=False)
class Certified:
    """A certificate and the exact checker's report on it.

    Attributes
    ----------
    certificate : dict
        The sealed certificate (``json.dump`` it to write the file).
    report : VerificationReport
        :func:`lqverify.certificates.verify` of it (``report.valid`` is
        True: an invalid certificate is never returned).
    margin : float or None
        The back-off margin ``tau`` used (None where the witness needs none).
    verifications : int
        How many times the exact checker ran (1 unless the float slack
        misjudged the margin).
    sdp_check : dict or None
        The nash claim's value-bound SDP cross-check when asked for
        (``status``: ``"agrees"``, ``"disagrees"`` or ``"failed"``, with
        the objectives and the message); None otherwise.
    """

    certificate: dict
    report: VerificationReport
    margin: float | None = None
    verifications: int = 1
    sdp_check: dict | None = None

    @property
    def claim(self) -> str:
        """The certificate's claim."""
        return self.certificate["claim"]

    def dumps(self, *, indent: int | None = 1) -> str:
        """The certificate as JSON text (what ``lqverify certify`` writes).

        Parameters
        ----------
        indent : int or None, default 1
            Passed to :func:`json.dumps` (``None``: one line).

        Returns
        -------
        str
            The JSON text, ending with a newline.
        """
        import json

        return json.dumps(self.certificate, indent=indent) + "\n"

# Fazel et al. (2018), as in the proof of Lemma 2 (subsec:proof_nonconvex_nonconcave):
# with A = I, B = C = I the closed loops I - G_i are nilpotent, while the
# midpoint's has spectral radius sqrt(5).
CANONICAL_G1 = [[1.0, 0.0, -10.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
CANONICAL_G2 = [[1.0, -10.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]]


def _hex(M: np.ndarray) -> list[list[str]]:
    return [[float(x).hex() for x in row] for row in np.atleast_2d(np.asarray(M, dtype=float))]


def _game_block(game: ZeroSumLQGame, claim: str) -> dict[str, Any]:
    # A cross weight N is written for the claims whose checks model it
    # (the H-infinity ones); the others refuse it.
    block = {k: v.tolist() for k, v in game.matrices().items() if k != "N"}
    if game.has_cross_term and claim in CROSS_WEIGHT_CLAIMS:
        assert game.N is not None
        return {**block, "N": game.N.tolist()}
    require_no_cross_term(game, f"a {claim} certificate")
    return block


def _finish(game: ZeroSumLQGame, claim: str, statement: str, parameters: dict, witness: dict,
            producer: dict) -> dict:
    cert = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "claim": claim,
        "statement": statement,
        "game": _game_block(game, claim),
        "game_sha256": "",
        "parameters": parameters,
        "witness": witness,
        # No timing: a certificate is the same bytes wherever and however
        # fast it is produced (batches compare them across worker counts).
        "producer": {"lqverify": __version__,
                     **{k: v for k, v in producer.items() if k != "time"}},
        "content_sha256": "",
    }
    return cert  # sealed by _certified, once, after the margin is recorded


def _slack_target(n: int) -> float:
    """The scaled smallest eigenvalue a checked matrix of order ``n`` should
    have: 4 times the first shift ``(n + 8) 2^-44`` of the checker's
    rounding-error bound (:mod:`lqverify.certificates.exact`), so that the
    bound decides it with one factorization instead of the exact
    elimination (the rounding error of that factorization is about
    ``sqrt(n) 2^-53``, far below the shift)."""
    return 4.0 * (n + 8) * 2.0**-44


def _scaled_lambda_min(M: np.ndarray) -> float:
    """``lambda_min(D M D)`` with ``D = diag(m_ii)^(-1/2)``, the scaling the
    checker applies (up to powers of two); ``-inf`` for a non-positive
    diagonal."""
    M = symmetrize(np.atleast_2d(M))
    diag = np.diag(M)
    if not np.all(diag > 0):
        return -np.inf
    D = 1.0 / np.sqrt(diag)
    return float(np.linalg.eigvalsh(M * D[:, None] * D[None, :])[0])


def _enough_slack(matrices: Sequence[np.ndarray]) -> bool:
    return all(_scaled_lambda_min(M) >= _slack_target(M.shape[0]) for M in matrices)


def _first_margin(slack: Callable[[float], Sequence[np.ndarray]] | None) -> float:
    """The smallest of :data:`MARGINS` at which every matrix ``slack(tau)``
    returns (the claim's ``> 0`` / ``>= 0`` matrices, in float, negated
    for ``<= 0``) clears :func:`_slack_target`; the largest if none does.

    Matrices of order at most :data:`SMALL_ORDER` are decided cheaply by
    the exact elimination whatever their slack, so there the smallest
    margin is tried first (a tighter eps); the retries cover rounding."""
    if slack is None:
        return MARGINS[0]
    matrices = slack(MARGINS[0])
    if max(M.shape[0] for M in matrices) <= SMALL_ORDER:
        return MARGINS[0]
    for tau in MARGINS:
        if _enough_slack(slack(tau)):
            return tau
    return MARGINS[-1]


def _certified(build: Callable[[float], dict], what: str, *,
               slack: Callable[[float], Sequence[np.ndarray]] | None = None,
               uses_margin: bool = True, sdp_check: dict | None = None,
               taus: Sequence[float] | None = None) -> Certified:
    """Build at the margin the float slack asks for and verify once; raise
    the margin (at most ``len(MARGIN_RETRIES)`` times) only if the exact
    checker rejects it.  ``taus`` gives the margins to try instead."""
    if taus is not None:
        taus = list(taus)
    else:
        tau0 = _first_margin(slack) if uses_margin else MARGINS[0]
        taus = [tau0] + ([tau0 * f for f in MARGIN_RETRIES] if uses_margin else [])
    last = None
    for count, tau in enumerate(taus, start=1):
        cert = build(tau)
        if uses_margin:
            cert["producer"]["margin_used"] = tau
        # verify() parses it next, so seal() need not validate it as well
        cert = seal(cert, validate=False)
        report = verify(cert)
        if report.valid:
            return Certified(cert, report, tau if uses_margin else None, count, sdp_check)
        last = report
    failed = ", ".join(c.name for c in last.failed_checks()) if last is not None else "?"
    tried = (f"the witness at margins {', '.join(f'{t:g}' for t in taus)}" if uses_margin
             else "its witness")
    # a rejected rounded witness proves nothing false about the claim itself
    raise NotCertifiedError(
        f"{what}: the exact checker rejects {tried} (failing: {failed}); could not certify at "
        "this precision (binary64 witnesses; more digits, where the claim offers them, may)"
    )


def _require_omega_underline(game: ZeroSumLQGame, L: np.ndarray, consequence: str) -> None:
    """``Q - L^T Rv L > 0`` in floats, else :class:`NotCertifiedError` saying
    why (and that a singular ``Q`` rules it out for every ``L``)."""
    margin = omega_margin(game, L)
    if margin > 0:
        return
    why = ("; Q itself is singular, so no L has Q - L^T Rv L > 0 (the claims built on "
           "Omega_ need Q > 0)" if not game.Q_positive_definite else "")
    raise NotCertifiedError(f"Q - L^T Rv L is not positive definite (lambda_min = "
                            f"{margin:.6g}): {consequence}{why}")


def _m_lower(game: ZeroSumLQGame, P: np.ndarray, L: np.ndarray) -> np.ndarray:
    """The checker's lower LMI matrix in floats (``checker._m_lower``)."""
    A_L = game.A - game.C @ L
    PA, PB = P @ A_L, P @ game.B
    return np.block([[A_L.T @ PA - P + Q_L(game, L), A_L.T @ PB],
                     [game.B.T @ PA, game.Ru + game.B.T @ PB]])


def _m_upper(game: ZeroSumLQGame, P: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The checker's upper LMI matrix in floats (``checker._m_upper``)."""
    A_K = game.A - game.B @ K
    PA, PC = P @ A_K, P @ game.C
    return np.block([[A_K.T @ PA - P + game.Q + K.T @ game.Ru @ K, A_K.T @ PC],
                     [game.C.T @ PA, game.C.T @ PC - game.Rv]])


def _stein_dual(stein: SteinSolver) -> np.ndarray:
    """X with ``X - A_cl X A_cl^T = I`` (``stein`` factors ``A_cl``)."""
    return stein.solve(np.eye(stein.n))


def stability_witness(A_cl: np.ndarray) -> np.ndarray:
    """The Stein witness ``X`` of a stable ``A_cl`` (``X - A_cl X A_cl^T =
    D^2``), solved in balanced coordinates: ``A_b = D^-1 A_cl D`` with the
    power-of-two diagonal ``D`` of ``scipy.linalg.matrix_balance``, ``X_b -
    A_b X_b A_b^T = I``, ``X = D X_b D`` (exact scaling).  On a badly scaled
    state (``cond(D) ~ 1e6``) the unbalanced ``X`` lost its margin ``I`` to
    the rounding of ``A X A^T``; balanced, each row keeps its own scale,
    which the checker's diagonal scaling sees."""
    from scipy.linalg import matrix_balance

    A_b, T = matrix_balance(A_cl, permute=False)
    D = np.diag(T)
    return _stein_dual(SteinSolver(A_b)) * D[:, None] * D[None, :]


def _stein_primal(stein: SteinSolver) -> np.ndarray:
    """A back-off direction ``Z``: ``Z - A_cl^T Z A_cl = D^-2 > 0``
    (``stein`` factors ``A_cl``), in the balanced coordinates of
    :func:`stability_witness` (``D = I`` for a balanced ``A_cl``: then
    ``stein`` itself is used).  A badly scaled state made the unbalanced
    direction's margin ``I`` vanish in the rounding of the LMIs."""
    from scipy.linalg import matrix_balance

    A_b, T = matrix_balance(stein.F, permute=False)
    D = np.diag(T)
    if np.all(D == 1.0):
        return stein.solve_transposed(np.eye(stein.n))
    return SteinSolver(A_b).solve_transposed(np.eye(stein.n)) / D[:, None] / D[None, :]


# ---------------------------------------------------------------------------
# stabilizing
# ---------------------------------------------------------------------------


@limit_blas_by_size
def certify_stabilizing(game: ZeroSumLQGame, K: Any, L: Any) -> Certified:
    """Certificate that ``(K, L)`` is stabilizing (Stein witness ``X``).

    ``X - A_cl X A_cl^T = I`` in floats, so both checked matrices are
    about as definite as ``I`` and no back-off is needed.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain.
    L : array_like, shape (m2, d)
        Player 2's gain.

    Returns
    -------
    Certified
        The ``stabilizing`` certificate and the checker's report on it.

    Raises
    ------
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    NotCertifiedError
        If ``rho(A - B K - C L) >= 1`` or the margin is too thin.
    """
    K, L = validate_policy(game, K, L)
    A_cl = game.A - game.B @ K - game.C @ L
    rho = spectral_radius(A_cl)
    if not rho < 1.0:
        raise NotCertifiedError(f"(K, L) is not stabilizing: rho(A - B K - C L) = {rho:.6g} >= 1")
    t0 = time.perf_counter()
    X = stability_witness(A_cl)

    def build(tau: float) -> dict:
        return _finish(
            game, "stabilizing",
            "The closed loop A - B K - C L of the given pair (K, L) is Schur stable: all its "
            "eigenvalues lie strictly inside the unit circle.",
            {"K": _hex(K), "L": _hex(L)}, {"X": _hex(X)},
            {"method": "Stein equation X - A_cl X A_cl^T = I", "spectral_radius": rho,
             "time": time.perf_counter() - t0})

    return _certified(build, "stabilizing", uses_margin=False)


# ---------------------------------------------------------------------------
# nash
# ---------------------------------------------------------------------------


def _upper_riccati(game: ZeroSumLQGame, K: np.ndarray):
    """Player 2's best response to ``K`` (``P_K*``, ``L(K)``), or why no
    upper value bound exists."""
    try:
        return best_response_L(game, K)
    except NoStabilizingSolutionError as exc:
        raise NotCertifiedError(f"{exc}: no upper value bound exists") from None


def _nash_witness(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray):
    """Riccati bases and their back-off directions for P_lower, P_upper, and
    the deviation class: ``"all-causal"`` when ``Q - L^T Rv L > 0``
    (Assumption 1 (ii)), else ``"stabilizing"`` with the Stein witness of
    ``(K, L)`` (Assumption 1 (i) alone)."""
    margin = omega_margin(game, L)
    X_stab = None
    if not margin > 0:
        rho = float(np.max(np.abs(np.linalg.eigvals(game.A - game.B @ K - game.C @ L))))
        if not rho < 1:
            raise NotCertifiedError(
                f"Q - L^T Rv L is not positive definite (lambda_min = {margin:.6g}) and (K, L) is "
                f"not stabilizing (rho = {rho:.6g}): no nash certificate exists for this pair")
        X_stab = stability_witness(game.A - game.B @ K - game.C @ L)
    try:
        inner = solve_inner(game, L)
    except NoStabilizingSolutionError as exc:
        raise NotCertifiedError(f"{exc}: no lower value bound exists for this L") from None
    X_l = _stein_primal(inner.stein)
    upper = _upper_riccati(game, K)
    X_u = _stein_primal(upper.stein)
    return inner.P, X_l, upper.P, X_u, margin, X_stab


@limit_blas_by_size
def certify_nash(game: ZeroSumLQGame, K: Any = None, L: Any = None, *,
                 solution: GameSolution | None = None, sdp_check: bool = False,
                 digits: int | None = None) -> Certified:
    """Certificate that ``(K, L)`` (default ``(K*, L*)``) is an eps-Nash
    equilibrium and that the game's lower and upper values lie in
    ``[tr(P_lower Sigma0), tr(P_upper Sigma0)]``.

    ``P_lower`` is the inner Riccati solution ``P_L*`` (the optimum of the
    SDP ``max tr(P Sigma0)`` under the lower LMI) minus ``delta X`` with
    ``X - A_cl^T X A_cl = I``; ``P_upper`` is player 2's Riccati solution
    against ``K`` (the optimum of ``min tr(P Sigma0)`` under the upper LMI)
    plus ``delta Y``.  With ``sdp_check`` the two SDPs are also solved by
    Clarabel and compared with the Riccati optima (``1e-6`` relative); the
    outcome is ``Certified.sdp_check`` (and the ``producer`` block), and a
    failed or disagreeing SDP does not block the certificate: the exact
    check decides.

    With ``digits = N`` the witnesses are exact rationals beyond binary64
    (:mod:`lqverify.certificates._refine`): the saddle gains (when ``K``,
    ``L`` are not given) and both Riccati solutions are refined by Newton's
    method with exactly computed residuals, the back-off is ``10^-(N+4)``
    relative, and the certificate carries ``eps_bound = 10^-N
    tr(P_upper Sigma0)``, which the checker verifies: ``eps / value <=
    10^-N``, and ``P_lower <= P* <= P_upper`` that narrow.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d), or None, default None
        Player 1's gain; ``None`` uses ``K*`` of ``solution``.
    L : array_like, shape (m2, d), or None, default None
        Player 2's gain; ``None`` uses ``L*`` of ``solution``.
    solution : GameSolution or None, default None
        The GARE solution, used only when ``K`` or ``L`` is ``None``
        (computed then if ``None``).
    sdp_check : bool, default False
        Also solve the two value-bound SDPs and record their agreement
        (never blocks a certificate).
    digits : int or None, default None
        ``N`` in ``1 .. 10000``: exact rational witnesses with
        ``eps <= 10^-N`` of the value; ``None``: binary64 witnesses.

    Returns
    -------
    Certified
        The ``nash`` certificate, the checker's report and, with
        ``sdp_check``, the SDP outcome.

    Raises
    ------
    InvalidOptionError
        ``digits`` is not an integer from 1 to 10000.
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    NoStabilizingSolutionError
        ``K`` or ``L`` is ``None``, no ``solution`` is given and the GARE
        has no stabilizing solution; or (binary64 witnesses) the inner
        problem at ``L`` has none (:class:`InnerProblemError`).
    NotCertifiedError
        ``Q - L^T Rv L`` is not positive definite (e.g. Case 2, where
        Assumption 1 (ii) fails), player 2's problem against ``K`` is
        unbounded, no margin works, or (with ``digits``) the refinement
        stalls or the given gains are too far from the saddle point for
        ``eps <= 10^-N`` of the value.
    """
    t0 = time.perf_counter()
    if digits is not None:
        check_int("digits", digits, high=10_000)
    given = K is not None and L is not None
    sol = None
    if K is None or L is None:
        sol = solve_gare(game) if solution is None else solution
        K = sol.K if K is None else K
        L = sol.L if L is None else L
    K, L = validate_policy(game, K, L)
    if digits is not None:
        return _certify_nash_digits(game, K, L, digits, refine_saddle=not given,
                                    P_star=None if sol is None else sol.P, t0=t0)
    P_lo, X_l, P_up, X_u, margin_ii, X_stab = _nash_witness(game, K, L)
    producer: dict[str, Any] = {"method": "Riccati optima backed off along Stein directions",
                                "lambda_min_Q_minus_LtRvL": margin_ii}
    deviations = ({} if X_stab is None else {"deviations": "stabilizing"})
    extra = ({} if X_stab is None else {"X": _hex(X_stab)})
    sdp = _sdp_cross_check(game, K, L, P_lo, P_up) if sdp_check else None
    if sdp is not None:
        producer["sdp_check"] = sdp
    scale_l = np.linalg.norm(P_lo, 2) / np.linalg.norm(X_l, 2)
    scale_u = max(float(np.linalg.norm(P_up, 2)), 1.0) / np.linalg.norm(X_u, 2)

    def witnesses(tau: float) -> tuple[np.ndarray, np.ndarray]:
        return (symmetrize(P_lo - tau * scale_l * X_l), symmetrize(P_up + tau * scale_u * X_u))

    def slack(tau: float) -> list[np.ndarray]:
        P_lower, P_upper = witnesses(tau)
        return [_m_lower(game, P_lower, L), -_m_upper(game, P_upper, K)]

    def build(tau: float) -> dict:
        P_lower, P_upper = witnesses(tau)
        eps = float(np.trace((P_upper - P_lower) @ game.Sigma0))
        producer["time"] = time.perf_counter() - t0
        producer["eps_float"] = eps
        return _finish(
            game, "nash", _NASH_STATEMENT if X_stab is None else _NASH_STABILIZING_STATEMENT,
            {"K": _hex(K), "L": _hex(L), **deviations},
            {"P_lower": _hex(P_lower), "P_upper": _hex(P_upper), **extra}, dict(producer))

    try:
        return _certified(build, "nash", slack=slack, sdp_check=sdp)
    except NotCertifiedError as exc:
        if given:  # a user's gains: eps_bound = 10^-N of the value would not hold
            raise
        binary64 = exc
    # the saddle gains: refined witnesses (as --digits N), when binary64 rounding eats the margin
    for digits in NASH_FALLBACK_DIGITS:
        try:
            return _certify_nash_digits(game, K, L, digits, refine_saddle=True,
                                        P_star=None if sol is None else sol.P, t0=t0)
        except NotCertifiedError as exc:
            binary64 = NotCertifiedError(f"{binary64}; refined to {digits} digits: {exc}")
    raise binary64


#: Digits of the refined saddle-point witnesses tried when binary64 ones do
#: not survive rounding (``certify_nash`` without ``digits``, default gains).
NASH_FALLBACK_DIGITS = (12, 24)


_NASH_STATEMENT = (
    "(K, L) is an eps-Nash equilibrium of the zero-sum LQ game with E[x0 x0^T] = "
    "Sigma0, against all causal policies of the opponent: no policy of player 1 "
    "lowers the expected cost below tr(P_lower Sigma0) when player 2 plays v = -L x, "
    "no policy of player 2 raises it above tr(P_upper Sigma0) when player 1 plays "
    "u = -K x; the lower and upper values of the game lie in [tr(P_lower Sigma0), "
    "tr(P_upper Sigma0)] and eps = tr((P_upper - P_lower) Sigma0).")


_NASH_STABILIZING_STATEMENT = (
    "(K, L) is a stabilizing eps-Nash equilibrium of the zero-sum LQ game with E[x0 x0^T] = "
    "Sigma0 over the paper's policy class (Assumption 1 (i); Q - L^T Rv L need not be positive "
    "definite): no policy of player 1 under which the state tends to 0 against v = -L x (every "
    "K' with (K', L) stabilizing) lowers the expected cost below tr(P_lower Sigma0), no causal "
    "policy of player 2 raises it above tr(P_upper Sigma0) when player 1 plays u = -K x; the "
    "lower and upper values of the game over stabilizing policies lie in [tr(P_lower Sigma0), "
    "tr(P_upper Sigma0)] and eps = tr((P_upper - P_lower) Sigma0).")


def _certify_nash_digits(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, digits: int, *,
                         refine_saddle: bool, P_star: np.ndarray | None, t0: float) -> Certified:
    """The nash certificate with exact rational witnesses (``digits``)."""
    from fractions import Fraction

    from . import _refine as mp

    A, B, C, Q, Ru, Rv = (mp.to_exact(M) for M in (game.A, game.B, game.C, game.Q, game.Ru,
                                                    game.Rv))
    m1 = game.m1
    grid = mp.grid_bits(digits, 12, game.A, game.B, game.C)
    res_tol = Fraction(1, 10 ** (digits + 12))
    if refine_saddle:
        BB = mp.to_exact(np.hstack([game.B, game.C]))
        RR = mp.to_exact(np.block([[game.Ru, np.zeros((m1, game.m2))],
                                   [np.zeros((game.m2, m1)), -game.Rv]]))
        P0 = solve_gare(game).P if P_star is None else P_star
        _, F, _ = mp.refine_dare(A, BB, Q, RR, P0, rtol=Fraction(1, 10 ** (digits + 8)),
                                 what="the GARE (saddle gains)")
        rows = F.tolist()
        Kq = mp.round_to(exact.matrix(rows[:m1]), grid)
        Lq = mp.round_to(exact.matrix(rows[m1:]), grid)
    else:
        Kq, Lq = mp.to_exact(K), mp.to_exact(L)
    K_f, L_f = mp.to_float(Kq), mp.to_float(Lq)
    # the deviation class, as in binary64 (_nash_witness): all causal with
    # Q - L'Rv L > 0, else the stabilizing deviations with a Stein witness
    X_stab = None
    if not omega_margin(game, L_f) > 0:
        if not spectral_radius(game.A - game.B @ K_f - game.C @ L_f) < 1:
            raise NotCertifiedError("Q - L^T Rv L is not positive definite and (K, L) is not "
                                    "stabilizing: no nash certificate exists for this pair")
        X_stab = stability_witness(game.A - game.B @ K_f - game.C @ L_f)
    deviations = {} if X_stab is None else {"deviations": "stabilizing"}
    extra = {} if X_stab is None else {"X": _hex(X_stab)}
    inner = solve_inner(game, L_f)
    upper = _upper_riccati(game, K_f)
    A_L, Q_Lq = A - C * Lq, Q - Lq.transpose() * Rv * Lq
    A_K, Q_K = A - B * Kq, Q + Kq.transpose() * Ru * Kq
    P_L, F_l, res_l = mp.refine_dare(A_L, B, Q_Lq, Ru, inner.P, rtol=res_tol,
                                     what="player 1's Riccati equation against L")
    P_K, F_u, res_u = mp.refine_dare(A_K, C, Q_K, -Rv, upper.P, rtol=res_tol,
                                     what="player 2's Riccati equation against K")
    X_l = mp.to_exact(_stein_primal(SteinSolver(mp.to_float(A_L - B * F_l))))
    X_u = mp.to_exact(_stein_primal(SteinSolver(mp.to_float(A_K - C * F_u))))
    s_l = mp.max_abs(P_L) / mp.max_abs(X_l)
    s_u = max(mp.max_abs(P_K), exact.fmpq(1)) / mp.max_abs(X_u)
    fine = mp.grid_bits(digits, 14, game.A, game.B, game.C)
    sigma0 = mp.to_exact(game.Sigma0)

    def build(tau: float) -> dict:
        t = exact.to_fmpq(Fraction(tau))
        P_lower = mp.round_to(P_L - X_l * (t * s_l), fine)
        P_upper = mp.round_to(P_K + X_u * (t * s_u), fine)
        upper_value = exact.trace_product(P_upper, sigma0)
        eps_bound = upper_value * exact.to_fmpq(Fraction(1, 10 ** digits))
        eps = exact.trace_product(P_upper - P_lower, sigma0)
        producer = {"method": "Riccati solutions refined by Newton's method with exact residuals, "
                              "backed off along Stein directions (exact rational witnesses)",
                    "digits": digits, "refined_saddle_gains": refine_saddle,
                    "residual_lower": float(res_l), "residual_upper": float(res_u),
                    "eps_float": float(eps), "time": time.perf_counter() - t0}
        return _finish(game, "nash",
                       _NASH_STATEMENT if X_stab is None else _NASH_STABILIZING_STATEMENT,
                       {"K": mp.rational_strings(Kq), "L": mp.rational_strings(Lq),
                        "eps_bound": exact.rational_str(eps_bound), **deviations},
                       {"P_lower": mp.rational_strings(P_lower),
                        "P_upper": mp.rational_strings(P_upper), **extra}, producer)

    taus = tuple(10.0 ** -(digits + k) for k in (4, 3, 2))
    return _certified(build, f"nash (digits={digits})", taus=taus)


def _sdp_cross_check(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, P_lo: np.ndarray,
                     P_up: np.ndarray) -> dict:
    """The value-bound SDPs (cvxpy + Clarabel) against the Riccati optima:
    an independent float cross-check, reported, never deciding."""
    from ._lmi_sdp import value_bound_sdp

    out: dict[str, Any] = {"status": "agrees", "rtol": 1e-6}
    riccati = {"lower": float(np.trace(P_lo @ game.Sigma0)),
               "upper": float(np.trace(P_up @ game.Sigma0))}
    for side, gain in (("lower", L), ("upper", K)):
        try:
            res = value_bound_sdp(game, gain, side=side)
        except Exception as exc:  # noqa: BLE001 - a cross-check's failure is reported
            out[side] = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
            out["status"] = "failed"
            continue
        v = riccati[side]
        entry = {"status": res["status"], "objective": res["objective"], "riccati": v,
                 "time": res["time"], "solver": res["solver"]}
        obj = res["objective"]
        if not (isinstance(obj, float) and np.isfinite(obj)) or res["status"] != "optimal":
            entry["message"] = f"the SDP ended with status {res['status']!r}"
            out["status"] = "failed"
        elif abs(obj - v) > 1e-6 * max(abs(v), 1.0):
            entry["message"] = f"the SDP optimum {obj:.12g} differs from the Riccati one {v:.12g}"
            if out["status"] == "agrees":
                out["status"] = "disagrees"
        out[side] = entry
    return out


# ---------------------------------------------------------------------------
# inner-bound
# ---------------------------------------------------------------------------


@limit_blas_by_size
def certify_inner_bound(game: ZeroSumLQGame, L: Any, *, solution: GameSolution | None = None,
                        digits: int | None = None) -> Certified:
    """Certificate of Lemma 7 (``lemma:optim_of_KL``) at ``L``:
    ``Q - L^T Rv L <= P_L* <= P*``.

    Witness: ``K = K(L)`` with its Stein witness, ``P_hat >= P_{K,L}``
    (so ``P_hat >= P_L*``), ``P_L_lower <= P_L*`` from the inner LMI, and a
    lower bound ``P_star_lower <= P*`` from the lower half of a nash
    certificate at ``L*``.

    The binary64 witnesses are tried first; when they cannot resolve
    ``lambda_min(P* - P_L*)`` (the order ``P_star_lower >= P_hat`` fails at
    every margin), or when ``digits`` is given, the witnesses are exact
    rationals refined beyond binary64 (:mod:`._refine`): ``P_L*`` and
    ``P*``'s lower bound by Newton's method with exact residuals, ``K(L)``
    and ``L*`` as refined rationals, back-offs of ``10^-(digits+4)``
    (``digits`` runs through :data:`INNER_BOUND_DIGITS` in that fallback).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L : array_like, shape (m2, d)
        Player 2's gain, in ``Omega_``.
    solution : GameSolution or None, default None
        The GARE solution (``P*``, ``L*``); computed if ``None``.
    digits : int or None, default None
        ``1 .. 10000``: use exact rational witnesses with that many digits
        at once; ``None``: binary64 first, refined only if needed.

    Returns
    -------
    Certified
        The ``inner-bound`` certificate and the checker's report on it.

    Raises
    ------
    InvalidOptionError
        ``digits`` is not an integer from 1 to 10000.
    InvalidPolicyError
        ``L`` has the wrong shape or a non-finite entry.
    NoStabilizingSolutionError
        ``solution`` is ``None`` and the GARE has no stabilizing solution.
    NotCertifiedError
        ``L`` is not in ``Omega_``, ``L*`` is not (Assumption 1 (ii)
        fails), or ``L`` is too close to ``L*`` for the margin
        ``P* - P_L*`` to be resolved even by the refined witnesses ("not
        certified").
    """
    t0 = time.perf_counter()
    if digits is not None:
        check_int("digits", digits, high=10_000)
    L = validate_gain(game, L, "L")
    _require_omega_underline(game, L, "L is not in Omega_; Lemma 7 needs it")
    sol = solve_gare(game) if solution is None else solution
    margin_star = omega_margin(game, sol.L)
    if not margin_star > 0:
        raise NotCertifiedError(
            f"Q - L*^T Rv L* is not positive definite (lambda_min = {margin_star:.6g}): the lower "
            "bound P_star_lower <= P* comes from player 1's problem against L*, which needs L* in "
            "Omega_ (Assumption 1 (ii)); no inner-bound certificate exists for this game")
    if digits is not None:
        return _certify_inner_bound_digits(game, L, sol, digits, t0=t0, fallback=False)
    try:
        return _certify_inner_bound_binary64(game, L, sol, t0=t0)
    except _UnresolvedGap as exc:
        first = str(exc)
    last: NotCertifiedError | None = None
    for digits in INNER_BOUND_DIGITS:
        try:
            return _certify_inner_bound_digits(game, L, sol, digits, t0=t0, fallback=True)
        except NotCertifiedError as exc:
            last = exc
    raise NotCertifiedError(f"{first}; with exact rational witnesses ({INNER_BOUND_DIGITS[-1]} "
                            f"digits): {last}") from None


class _UnresolvedGap(NotCertifiedError):
    """Binary64 witnesses cannot resolve ``lambda_min(P* - P_L*)``."""


#: Digits of the refined witnesses tried, in turn, when binary64 ones cannot
#: resolve the margins (``lambda_min(P* - P_L*)``, or ``P_L* - Q_L`` nearly
#: singular as in DAREX 13, where its smallest pivot is 3e-27).
INNER_BOUND_DIGITS = (30, 60)


def _certify_inner_bound_digits(game: ZeroSumLQGame, L: np.ndarray, sol: GameSolution,
                                digits: int, *, t0: float, fallback: bool) -> Certified:
    """Lemma 7's certificate with exact rational witnesses."""
    from fractions import Fraction

    from . import _refine as mp

    A, B, C, Q, Ru, Rv = (mp.to_exact(M) for M in (game.A, game.B, game.C, game.Q, game.Ru,
                                                    game.Rv))
    m1 = game.m1
    grid = mp.grid_bits(digits, 12, game.A, game.B, game.C)
    fine = mp.grid_bits(digits, 14, game.A, game.B, game.C)
    res_tol = Fraction(1, 10 ** (digits + 12))
    Lq = mp.to_exact(L)
    # player 1's Riccati equation against L: P_L* and K(L), refined
    A_L, Q_Lq = A - C * Lq, Q - Lq.transpose() * Rv * Lq
    inner = solve_inner(game, L)
    P_L, F, res_l = mp.refine_dare(A_L, B, Q_Lq, Ru, inner.P, rtol=res_tol,
                                   what="player 1's Riccati equation against L")
    Kq = mp.round_to(F, grid)
    A_cl = mp.to_float(A_L - B * Kq)
    stein = SteinSolver(A_cl)
    X = mp.to_exact(_stein_dual(stein))
    Z = mp.to_exact(_stein_primal(stein))
    # L*, refined from the GARE, and player 1's Riccati solution against it
    BB = mp.to_exact(np.hstack([game.B, game.C]))
    RR = mp.to_exact(np.block([[game.Ru, np.zeros((m1, game.m2))],
                               [np.zeros((game.m2, m1)), -game.Rv]]))
    _, F_star, _ = mp.refine_dare(A, BB, Q, RR, sol.P, rtol=Fraction(1, 10 ** (digits + 8)),
                                  what="the GARE (L*)")
    L_star = mp.round_to(exact.matrix(F_star.tolist()[m1:]), grid)
    A_s, Q_s = A - C * L_star, Q - L_star.transpose() * Rv * L_star
    P_s, F_s, res_s = mp.refine_dare(A_s, B, Q_s, Ru, sol.P, rtol=res_tol,
                                     what="player 1's Riccati equation against L*")
    X_s = mp.to_exact(_stein_primal(SteinSolver(mp.to_float(A_s - B * F_s))))
    sc = mp.max_abs(P_L) / mp.max_abs(Z)
    sc_s = mp.max_abs(P_s) / mp.max_abs(X_s)
    gap = float(np.linalg.eigvalsh(mp.to_float(P_s - P_L))[0])

    def build(tau: float) -> dict:
        t = exact.to_fmpq(Fraction(tau))
        P_hat = mp.round_to(P_L + Z * (t * sc), fine)
        P_L_lower = mp.round_to(P_L - Z * (t * sc), fine)
        P_star_lower = mp.round_to(P_s - X_s * (t * sc_s), fine)
        return _finish(
            game, "inner-bound", _INNER_BOUND_STATEMENT,
            {"L": _hex(L)},
            {"K": mp.rational_strings(Kq), "X": mp.rational_strings(X),
             "P_hat": mp.rational_strings(P_hat), "P_L_lower": mp.rational_strings(P_L_lower),
             "nash_L": mp.rational_strings(L_star),
             "P_star_lower": mp.rational_strings(P_star_lower)},
            {"method": "Riccati solutions refined by Newton's method with exact residuals "
                       "(exact rational witnesses)" + (" after binary64 ones could not resolve "
                                                       "lambda_min(P* - P_L*)" if fallback else ""),
             "digits": digits, "residuals": [float(res_l), float(res_s)],
             "lambda_min_Pstar_minus_PL_float": gap, "time": time.perf_counter() - t0})

    taus = tuple(10.0 ** -(digits + k) for k in (4, 3, 2))
    return _certified(build, f"inner-bound (digits={digits})", taus=taus)


_INNER_BOUND_STATEMENT = (
    "Lemma 7 (lemma:optim_of_KL) at the given L: Q - L^T Rv L <= P_L* <= P*, where "
    "x0^T P_L* x0 is the optimal cost of player 1 against v = -L x and x0^T P* x0 is "
    "the lower value of the game from x0.")


def _certify_inner_bound_binary64(game: ZeroSumLQGame, L: np.ndarray, sol: GameSolution, *,
                                  t0: float) -> Certified:
    """Lemma 7's certificate with binary64 witnesses."""
    inner = solve_inner(game, L)
    K = inner.K
    X = _stein_dual(inner.stein)
    Z = _stein_primal(inner.stein)
    P_KL_ = inner.P
    inner_star = solve_inner(game, sol.L)
    Ps_lo, X_s = inner_star.P, _stein_primal(inner_star.stein)
    sc = np.linalg.norm(P_KL_, 2) / np.linalg.norm(Z, 2)
    sc_s = np.linalg.norm(Ps_lo, 2) / np.linalg.norm(X_s, 2)
    gap = float(np.linalg.eigvalsh(Ps_lo - P_KL_)[0])
    A_cl = game.A - game.B @ K - game.C @ L
    Q_KL = game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L
    Q_L_ = Q_L(game, L)

    def witnesses(tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (symmetrize(P_KL_ + tau * sc * Z), symmetrize(P_KL_ - tau * sc * Z),
                symmetrize(Ps_lo - tau * sc_s * X_s))

    def slack(tau: float) -> list[np.ndarray]:
        # (not P_star_lower - P_hat: it shrinks as tau grows; checked below)
        P_hat, P_L_lower, P_star_lower = witnesses(tau)
        return [P_hat - A_cl.T @ P_hat @ A_cl - Q_KL, _m_lower(game, P_L_lower, L),
                P_L_lower - Q_L_, _m_lower(game, P_star_lower, sol.L)]

    tau = _first_margin(slack)
    P_hat, _, P_star_lower = witnesses(tau)
    resolved = _scaled_lambda_min(P_star_lower - P_hat) >= _slack_target(game.d)
    if not resolved:
        raise _UnresolvedGap(
            f"inner-bound: binary64 witnesses cannot resolve lambda_min(P* - P_L*) = {gap:.3g} "
            f"(at the margin {tau:g} the order P_star_lower >= P_hat is below rounding)")

    def build(tau: float) -> dict:
        P_hat, P_L_lower, P_star_lower = witnesses(tau)
        return _finish(
            game, "inner-bound", _INNER_BOUND_STATEMENT,
            {"L": _hex(L)},
            {"K": _hex(K), "X": _hex(X), "P_hat": _hex(P_hat), "P_L_lower": _hex(P_L_lower),
             "nash_L": _hex(sol.L), "P_star_lower": _hex(P_star_lower)},
            {"lambda_min_Pstar_minus_PL_float": gap, "time": time.perf_counter() - t0})

    try:
        return _certified(build, "inner-bound", taus=[tau] + [tau * f for f in MARGIN_RETRIES])
    except NotCertifiedError as exc:
        if "P_star_lower_above_P_hat" in str(exc):
            raise _UnresolvedGap(str(exc)) from None
        raise


# ---------------------------------------------------------------------------
# projection
# ---------------------------------------------------------------------------


@limit_blas_by_size
def certify_projection(game: ZeroSumLQGame, L_tilde: Any, *, zeta: float,
                       kind: Literal["gd", "ng", "gn"] = "gd", Sigma: Any = None,
                       W: Any = None) -> Certified:
    """Certificate that ``L_hat`` is within ``eps`` of ``P_Omega(L_tilde)``
    in the projection's metric (``equ:def_proj_GD``, ``_NG``, ``_GN``).

    The SDP projection (with polish) gives ``L_hat`` and the multiplier
    ``Z = Y Y^T`` of the LMI; ``L_hat`` is scaled towards 0 by ``1 - tau``
    (``Omega`` is convex and contains 0) so that it lies in ``Omega``
    exactly despite rounding.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L_tilde : array_like, shape (m2, d)
        The point projected.
    zeta : float
        The ``zeta`` of ``equ:def_Omega``, ``0 < zeta <= lambda_min(Q)``
        (keyword-only, required).
    kind : {"gd", "ng", "gn"}, default "gd"
        The projection's metric, as for :func:`lqverify.projections.project`.
    Sigma : array_like, shape (d, d), or None, default None
        Required for ``"ng"`` and ``"gn"`` (symmetric positive definite).
    W : array_like, shape (m2, m2), or None, default None
        Required for ``"gn"`` (symmetric positive definite).

    Returns
    -------
    Certified
        The ``projection`` certificate and the checker's report on it.

    Raises
    ------
    InvalidPolicyError
        ``L_tilde`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``zeta``, ``kind``, ``Sigma`` or ``W`` is invalid (see
        :func:`lqverify.projections.project`).
    ProjectionError
        The projection could not be computed reliably.
    NotCertifiedError
        The exact checker rejects the witness at every margin tried.
    """
    from ..projections import project

    t0 = time.perf_counter()
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    L_t = validate_gain(game, L_tilde, "L")
    n = game.d + game.m2
    if res.Z is None or not res.active:
        Y = np.zeros((n, 0))
    else:
        w, V = np.linalg.eigh(symmetrize(res.Z))
        keep = w > 1e-14 * max(w.max(), 1e-300)
        Y = V[:, keep] * np.sqrt(w[keep])
    params: dict[str, Any] = {"L_tilde": _hex(L_t), "zeta": float(zeta).hex(), "kind": kind}
    if kind in ("ng", "gn"):
        params["Sigma"] = _hex(symmetrize(np.asarray(Sigma, dtype=float)))
    if kind == "gn":
        params["W"] = _hex(symmetrize(np.asarray(W, dtype=float)))

    def L_hat_at(tau: float) -> np.ndarray:
        return res.L if not res.active else (1.0 - tau) * res.L

    def slack(tau: float) -> list[np.ndarray]:
        L_hat = L_hat_at(tau)
        return [Q_L(game, L_hat) - zeta * np.eye(game.d)]

    def build(tau: float) -> dict:
        L_hat = L_hat_at(tau)
        witness = {"L_hat": _hex(L_hat), "Z_factor": [[float(x).hex() for x in row] for row in Y]}
        return _finish(
            game, "projection",
            f"L_hat lies in Omega = {{L : Q - L^T Rv L >= zeta I}} and its squared distance, "
            f"in the metric of the {kind.upper()} projection, to the exact projection "
            "P_Omega(L_tilde) is at most the duality gap f(L_hat) - g(Z).",
            dict(params), witness,
            {"active": res.active, "method": res.method, "solver": res.solver, "status": res.status,
             "relative_gap_float": res.relative_gap, "time": time.perf_counter() - t0})

    return _certified(build, "projection", slack=slack if res.active else None,
                      uses_margin=bool(res.active))


# ---------------------------------------------------------------------------
# nonconvexity (Lemma 2)
# ---------------------------------------------------------------------------


def canonical_nonconvexity_game(form: str = "K") -> ZeroSumLQGame:
    """The 3-state game of Lemma 2's proof: ``A = I``, ``B = C = I``,
    ``Ru = Rv = Sigma0 = I``; ``Q = I`` for the ``K`` form and ``Q = 200 I``
    for the ``L`` form (so that ``G_1``, ``G_2`` lie in ``Omega_``).

    Parameters
    ----------
    form : {"K", "L"}, default "K"
        Which player's gain set is shown non-convex.

    Returns
    -------
    ZeroSumLQGame
        The game, named ``"lemma2-K"`` or ``"lemma2-L"``.

    Raises
    ------
    InvalidOptionError
        ``form`` is neither ``"K"`` nor ``"L"``.
    """
    check_choice("form", form, ("K", "L"))
    I = np.eye(3)
    return ZeroSumLQGame(A=I, B=I, C=I, Q=I if form == "K" else 200 * I, Ru=I, Rv=I,
                         Sigma0=I, name=f"lemma2-{form}")


def _closed_loop(game: ZeroSumLQGame, form: str, G: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    if form == "K":
        return game.A - game.B @ G - game.C @ fixed
    return game.A - game.B @ fixed - game.C @ G


def _inertia_witness(A_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Y with ``Y - A_m Y A_m^T = I`` and ``z`` with ``z^T Y z < 0``."""
    Y = SteinSolver(A_m).solve(np.eye(A_m.shape[0]))
    w, V = np.linalg.eigh(Y)
    return Y, V[:, 0]


def certify_nonconvexity(game: ZeroSumLQGame | None = None, *, form: str = "K",
                         fixed: Any = None, G1: Any = None, G2: Any = None) -> Certified:
    """Certificate of Lemma 2 (``lemma:nonconvex_nonconcave``): two
    stabilizing gains whose midpoint is not stabilizing.

    Without arguments: the canonical construction of the paper's proof.
    For a user's game, pass ``G1``, ``G2`` (e.g. from
    :func:`search_nonconvexity`) and the fixed gain.

    Parameters
    ----------
    game : ZeroSumLQGame or None, default None
        The game; ``None`` uses :func:`canonical_nonconvexity_game` of
        ``form`` with :data:`CANONICAL_G1`, :data:`CANONICAL_G2` and a zero
        fixed gain (``fixed``, ``G1`` and ``G2`` are then ignored).
    form : {"K", "L"}, default "K"
        ``"K"``: ``G1``, ``G2`` are player 1's gains for the fixed ``L``;
        ``"L"``: player 2's for the fixed ``K``.
    fixed : array_like or None, default None
        The other player's fixed gain; ``None`` is zero.
    G1 : array_like or None, default None
        The first stabilizing gain (required with a ``game``).
    G2 : array_like or None, default None
        The second stabilizing gain (required with a ``game``).

    Returns
    -------
    Certified
        The ``nonconvexity`` certificate and the checker's report on it.

    Raises
    ------
    InvalidOptionError
        ``form`` is neither ``"K"`` nor ``"L"``, or a ``game`` is given
        without ``G1`` and ``G2``.
    NotCertifiedError
        ``G1`` or ``G2`` is not stabilizing, the midpoint has spectral
        radius ``<= 1``, or the exact checker rejects the witness.
    """
    check_choice("form", form, ("K", "L"))
    t0 = time.perf_counter()
    if game is None:
        if G1 is not None or G2 is not None or fixed is not None:
            raise InvalidOptionError("G1, G2 and fixed are the witness on a given game; without "
                                     "a game the canonical construction uses its own")
        game = canonical_nonconvexity_game(form)
        G1, G2 = CANONICAL_G1, CANONICAL_G2
        fixed = np.zeros((3, 3))
    if G1 is None or G2 is None:
        raise InvalidOptionError("pass G1 and G2 (or no game, for the canonical construction)")
    m_var = game.m1 if form == "K" else game.m2
    m_fix = game.m2 if form == "K" else game.m1
    fixed = np.zeros((m_fix, game.d)) if fixed is None else np.asarray(fixed, dtype=float)
    G1, G2 = (np.asarray(G, dtype=float).reshape(m_var, game.d) for G in (G1, G2))
    A1, A2 = (_closed_loop(game, form, G, fixed) for G in (G1, G2))
    A_m = _closed_loop(game, form, (G1 + G2) / 2, fixed)
    for name, A_i in (("G1", A1), ("G2", A2)):
        if not spectral_radius(A_i) < 1:
            raise NotCertifiedError(f"{name} is not stabilizing (rho = {spectral_radius(A_i):.6g})")
    if not spectral_radius(A_m) > 1:
        raise NotCertifiedError(
            f"the midpoint is stabilizing or on the boundary (rho = {spectral_radius(A_m):.6g})")
    X1, X2 = _stein_dual(SteinSolver(A1)), _stein_dual(SteinSolver(A2))
    Y, z = _inertia_witness(A_m)
    what = "K for the fixed L" if form == "K" else "L in Omega_ for the fixed K"

    def build(tau: float) -> dict:
        return _finish(
            game, "nonconvexity",
            f"Lemma 2 (lemma:nonconvex_nonconcave): the set of stabilizing gains {what} is "
            "not convex: G1 and G2 are stabilizing and their midpoint is not.",
            {"form": form, "fixed": _hex(fixed)},
            {"G1": _hex(G1), "G2": _hex(G2), "X1": _hex(X1), "X2": _hex(X2), "Y": _hex(Y),
             "z": [float(x).hex() for x in z]},
            {"midpoint_spectral_radius": spectral_radius(A_m), "time": time.perf_counter() - t0})

    return _certified(build, "nonconvexity", uses_margin=False)


def search_nonconvexity(game: ZeroSumLQGame, *, form: str = "K", fixed: Any = None,
                        seed: int | None = 0, budget: int = 2000) -> dict[str, Any]:
    """Seeded random search for a Lemma 2 witness on a user's game.

    Draws pairs of Gaussian gains around ``K*`` (``K`` form) or ``L*``
    (``L`` form) at random scales, against the fixed gain (default ``L*``
    for the ``K`` form, ``K*`` for the ``L`` form).  Not finding one within
    the budget proves nothing (when ``m = d = 1`` the set is an interval
    and none exists).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    form : {"K", "L"}, default "K"
        Whose gain set is searched.
    fixed : array_like or None, default None
        The other player's fixed gain; ``None`` uses ``L*`` (``K`` form)
        or ``K*`` (``L`` form).
    seed : int or None, default 0
        Seed of the search.
    budget : int, default 2000
        The most pairs drawn.

    Returns
    -------
    dict
        ``{"found": bool, "trials": n, "budget": budget, "G1", "G2",
        "fixed", "form"}``; ``G1`` and ``G2`` are ``None`` when nothing was
        found (``trials`` is then ``budget``).

    Raises
    ------
    InvalidOptionError
        ``form`` is neither ``"K"`` nor ``"L"``, ``budget`` is not a
        positive integer, or ``seed`` is not a seed.
    NoStabilizingSolutionError
        The game's GARE has no stabilizing solution.
    """
    check_choice("form", form, ("K", "L"))
    check_int("budget", budget)
    rng = as_generator(seed)
    sol = solve_gare(game)
    fixed = (sol.L if form == "K" else sol.K) if fixed is None else np.asarray(fixed, dtype=float)
    center = sol.K if form == "K" else sol.L
    Q_ok = (lambda G: True) if form == "K" else (
        lambda G: np.linalg.eigvalsh(game.Q - G.T @ game.Rv @ G)[0] > 0)
    scale = max(1.0, float(np.linalg.norm(center)))
    for trial in range(1, budget + 1):
        s = scale * 10 ** rng.uniform(-1, 1.5)
        G1 = center + s * rng.standard_normal(center.shape)
        G2 = center + s * rng.standard_normal(center.shape)
        if not (Q_ok(G1) and Q_ok(G2)):
            continue
        r1 = spectral_radius(_closed_loop(game, form, G1, fixed))
        r2 = spectral_radius(_closed_loop(game, form, G2, fixed))
        if r1 < 1 and r2 < 1 and spectral_radius(_closed_loop(game, form, (G1 + G2) / 2, fixed)) > 1:
            return {"found": True, "trials": trial, "budget": budget, "G1": G1, "G2": G2,
                    "fixed": fixed, "form": form}
    return {"found": False, "trials": budget, "budget": budget, "G1": None, "G2": None,
            "fixed": fixed, "form": form}




def certify_claim(game: ZeroSumLQGame, claim: str, *, K: Any = None, L: Any = None,
                  L_tilde: Any = None, zeta: float | None = None,
                  kind: Literal["gd", "ng", "gn"] = "gd",
                  digits: int | None = None, sdp_check: bool = False, form: str = "K",
                  seed: int = 0, budget: int = 2000) -> Certified:
    """Certify ``claim`` on ``game`` with the defaults of ``lqverify certify``.

    The one place that fills in a claim's default witnesses' parameters, for
    the CLI and for batches (:mod:`lqverify.batch`).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    claim : {"stabilizing", "nash", "inner-bound", "projection", "nonconvexity"}
        What to certify.  ``nonconvexity`` searches ``game`` for a witness
        (:func:`search_nonconvexity`); the canonical construction, which
        ignores the game, is :func:`certify_nonconvexity` ``(None)``.
    K : array_like or None, default None
        Player 1's gain (stabilizing, nash); ``None`` is ``K*``.
    L : array_like or None, default None
        Player 2's gain; ``None`` is ``L*`` (``L*/2`` for inner-bound; for a
        projection with ``kind`` ng or gn, the gain whose ``Sigma``, ``W``
        define the metric).
    L_tilde : array_like or None, default None
        The point to project; ``None`` is ``3 L*``.
    zeta : float or None, default None
        Omega's margin; ``None`` is :func:`lqverify.projections.default_zeta`.
    kind : {"gd", "ng", "gn"}, default "gd"
        The projection's metric.
    digits : int or None, default None
        Multiprecision witnesses (nash, inner-bound).
    sdp_check : bool, default False
        The nash claim's SDP cross-check.
    form : {"K", "L"}, default "K"
        The nonconvexity form.
    seed : int, default 0
        The nonconvexity search's seed.
    budget : int, default 2000
        The nonconvexity search's trials.

    Returns
    -------
    Certified

    Raises
    ------
    NotCertifiedError
        The claim could not be certified (including a nonconvexity search
        that found no witness within the budget, which proves nothing).
    NoStabilizingSolutionError
        A default needs the GARE solution and there is none.
    InvalidOptionError
        An unknown claim or option.
    """
    check_choice("claim", claim, CLAIMS)
    if claim == "stabilizing":
        if K is None or L is None:
            sol = solve_gare(game)
            K = sol.K if K is None else K
            L = sol.L if L is None else L
        return certify_stabilizing(game, K, L)
    if claim == "nash":
        return certify_nash(game, K, L, sdp_check=sdp_check, digits=digits)
    if claim == "inner-bound":
        return certify_inner_bound(game, 0.5 * solve_gare(game).L if L is None else L,
                                   digits=digits)
    if claim == "projection":
        from ..projections import default_zeta

        sol = solve_gare(game)
        L_tilde = 3.0 * sol.L if L_tilde is None else L_tilde
        zeta = default_zeta(game, solution=sol) if zeta is None else zeta
        Sigma = W = None
        if kind in ("ng", "gn"):
            inner = solve_inner(game, sol.L if L is None else L)
            Sigma, W = inner.Sigma, inner.W
        return certify_projection(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma,
                                  W=W if kind == "gn" else None)
    found = search_nonconvexity(game, form=form, seed=seed, budget=budget)
    if not found["found"]:
        raise NotCertifiedError(
            f"no nonconvexity witness found within the budget of {budget} trials "
            "(this proves nothing about the game)")
    return certify_nonconvexity(game, form=form, fixed=found["fixed"], G1=found["G1"],
                                G2=found["G2"])
