r"""The projections onto ``Omega`` of the projected nested-gradient methods.

The set (``equ:def_Omega``, convex and compact by ``lemma:convex_Omega``) is

.. math::

    \Omega = \{L \in \mathbb{R}^{m_2\times d} :
               Q - L^T R^v L \succeq \zeta I\}, \qquad \zeta > 0,

non-empty exactly when ``zeta <= lambda_min(Q)`` (``L = 0`` is in it).  Under
Assumption 1 (ii) any ``0 < zeta < lambda_min(Q - L*^T Rv L*)`` keeps the
Nash gain ``L*`` inside (see :func:`default_zeta`).  The three projections
(``equ:def_proj_GD``, ``equ:def_proj_NG``, ``equ:def_proj_GN``) are

.. math::

    P(\tilde L) = \arg\min_{L\in\Omega} f(L), \qquad
    f(L) = \operatorname{tr}\big(M (L-\tilde L) S (L-\tilde L)^T\big),

with ``(M, S) = (I, I)`` for ``kind="gd"``, ``(I, Sigma)`` for ``"ng"`` and
``(W, Sigma)`` for ``"gn"`` (``Sigma = Sigma_{K(L),L}``, ``W = W_L`` given by
the caller).  ``f`` is the squared norm of ``L - L~`` in the metric
``<X, Y> = tr(M X S Y^T)``.

How it is computed.

1. *Dual Newton* (the default, ``project(method="auto")``): in the
   variable ``N = Rv^{1/2} L V1 D^{-1/2}`` (``Q - zeta I = V1 D V1^T`` on
   its range) the set ``Omega`` is the unit ball of the spectral norm,
   ``N N^T <= I``, and the projection is a quadratic over it.  Its dual
   has the ``m2 x m2`` (or ``d x d``, whichever is smaller) multiplier
   ``Gamma`` of ``N N^T <= I`` as its only unknown; for a given ``Gamma``
   the primal minimizer costs one small eigendecomposition.  Newton on the
   natural map of the dual (after a log-barrier phase when that alone
   does not converge) gives ``N`` to rounding level from ``L~`` itself,
   in about ten steps, with no SDP.  For ``m2 = 1`` the dual is the
   secular equation of a trust-region step.  The point is mapped back to
   ``L``, scaled towards 0 until the computed margin is non-negative, and
   kept only if its certificate (step 4) has ``relative_gap <= GAP_RTOL``
   and a KKT residual ``<= NEWTON_KKT_RTOL``; a near miss is first given
   to the polish (step 3).  Otherwise, or with ``method="sdp"``:
2. *SDP* (:mod:`lqverify._projection_sdp`): the Schur-complement LMI
   ``[[Q - zeta I, L^T], [L, Rv^{-1}]] >= 0`` and the quadratic objective,
   solved by Clarabel.  A status other than optimal raises
   :class:`ProjectionError`.
3. *Polish*: an interior-point solution is accurate to about 1e-6 in ``L``
   even when its objective is right to 1e-10.  In the variable ``N`` the
   Euclidean projection onto ``Omega`` is exact (clip the singular values
   at 1).  Warm-started at the SDP solution, semismooth Newton on the
   fixed-point equation of projected gradient converges in a few steps
   (accelerated projected gradient, FISTA, is the fallback); the last
   iterate is a projected-gradient point, inside the ball.  Mapped back to
   ``L`` and, if rounding put it a hair outside ``Omega``, scaled towards
   0 until the computed margin is non-negative, it replaces the SDP point
   unless its objective is worse.
4. *Certificate* (:func:`certify`), recomputed from the data and ``L`` only:
   a multiplier ``Lam`` fitted by least squares to the stationarity
   condition on the kernel of ``Q - zeta I - L^T Rv L``, the dual matrix
   ``Z`` it defines, the dual bound ``g(Z) <= f(P(L~))`` and the gap.  The
   same check for every path; the result says which path ran
   (``ProjectionResult.method``).

The SDP casting lives in :mod:`lqverify._projection_sdp`; this module holds
the meaning: the set, the metrics, the optimality check, the dual Newton
and the polish.
See ``docs/projections.md``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from functools import cache, cached_property
from typing import Any, Literal

import numpy as np

from ._linalg import min_eig, relative_residual, symmetrize
from .errors import AssumptionError, InvalidOptionError, ProjectionError
from .game import ZeroSumLQGame, require_no_cross_term
from .validation import (
    check_bool,
    check_choice,
    check_real,
    check_spd,
    margin_of,
    omega_margin,
    validate_gain,
)

__all__ = [
    "KINDS",
    "GAP_RTOL",
    "REJECT_RTOL",
    "omega_margin",
    "in_omega",
    "default_zeta",
    "projection_objective",
    "dual_objective",
    "kkt_residual",
    "ProjectionCertificate",
    "certify",
    "ProjectionResult",
    "METHODS",
    "project",
]

#: The projections: ``equ:def_proj_GD``, ``equ:def_proj_NG``, ``equ:def_proj_GN``.
KINDS = ("gd", "ng", "gn")

#: ``converged`` requires ``relative_gap <= GAP_RTOL``, which certifies that
#: the metric distance of the result to the exact projection is at most
#: ``sqrt(GAP_RTOL) = 1e-5`` times ``||L~||`` in the metric.  A polished
#: projection reaches about 1e-15.
GAP_RTOL = 1e-10

#: Above this relative gap the result fails its optimality check and
#: :func:`project` raises :class:`ProjectionError` rather than return it
#: (the certified distance would exceed 1e-3 of ``||L~||``).
REJECT_RTOL = 1e-6

#: Eigenvalues of ``Q - zeta I`` up to this many ulps of ``||Q||_2`` (times
#: ``d``) are treated as zero: they are rounding of ``zeta = lambda_min(Q)``.
KERNEL_ULPS = 16.0

#: The polish stops when a step changes ``N`` by at most this many ulps of
#: its scale (the size of the point the proximal step is taken from).
POLISH_STOP_ULPS = 64.0

#: Cap on the Newton iterations of the polish (it converges quadratically
#: from the SDP solution, typically in 2 to 5 steps) and of the dual Newton
#: of the fast path (from ``L~``, typically 5 to 12 steps).
NEWTON_MAX_ITER = 50

#: The dual Newton's point (``project(method="auto")``) is returned only if
#: its certificate has ``relative_gap <= GAP_RTOL`` and a KKT residual at
#: most this: rounding level (about 4500 ulps), as the polished SDP
#: solution reaches on well-conditioned data (measured: 1e-16 to 1e-13);
#: otherwise it is polished (see :data:`REFINE_RTOL`) or the SDP is solved.
NEWTON_KKT_RTOL = 1e-12

#: A dual Newton point that fails that check but has ``relative_gap`` at
#: most this (distance to the projection below 1e-3 of ``||L~||``) is
#: polished (:func:`_polish`) before the SDP is tried: the SDP would only
#: supply a start of that quality.
REFINE_RTOL = 1e-6

#: Newton treats singular values of ``N`` within ``ACTIVE_FACTOR`` times
#: the current residual of 1 (at most ``ACTIVE_TAU_MAX``) as active.
ACTIVE_FACTOR = 100.0
ACTIVE_TAU_MAX = 1e-2

#: Smallest step of the Newton line search before falling back to FISTA.
NEWTON_MIN_STEP = 2.0**-10

#: Cap on the iterations of the fallback (:func:`_fista`), which runs only
#: when Newton stalls (seen only for ``kappa`` beyond 1e9).  Its linear
#: rate is about ``1 - 1/sqrt(kappa)`` (``kappa`` the condition number of
#: ``f`` in ``N``), so from the SDP's 1e-6 this allows ``kappa`` up to
#: about 1e5.
POLISH_MAX_ITER = 10000

#: The polished point is kept when its objective exceeds the SDP point's
#: by at most this many ulps per entry of ``L`` (the rounding of ``f``).
OBJECTIVE_ULPS = 16.0

_EPS = float(np.finfo(float).eps)


# ---------------------------------------------------------------------------
# Validation and the data of one projection problem
# ---------------------------------------------------------------------------


def _require_Q_definite(game: ZeroSumLQGame) -> None:
    if not game.Q_positive_definite:
        raise AssumptionError(
            f"Q is singular (lambda_min(Q) = {min_eig(game.Q):.3g}): Omega = {{L : Q - L^T Rv L "
            ">= zeta I}} is empty for every zeta > 0, so the projections and the projected "
            "methods need Q > 0")


def _check_zeta(game: ZeroSumLQGame, zeta: Any) -> float:
    if isinstance(zeta, bool) or not isinstance(zeta, numbers.Real):
        raise InvalidOptionError(f"zeta must be a real number; got {zeta!r}")
    zeta = float(zeta)
    if not np.isfinite(zeta) or not zeta > 0:
        raise InvalidOptionError(f"zeta must be positive (equ:def_Omega needs zeta > 0); got {zeta!r}")
    _require_Q_definite(game)
    lam_q = min_eig(game.Q)
    if zeta > lam_q:
        raise InvalidOptionError(
            f"zeta = {zeta!r} exceeds lambda_min(Q) = {lam_q!r}: Omega would be empty "
            "(zeta must satisfy 0 < zeta <= lambda_min(Q))"
        )
    return zeta


def _check_spd_option(name: str, value: Any, n: int, kind: str) -> np.ndarray:
    if value is None:
        raise InvalidOptionError(f"kind={kind!r} requires {name}, a symmetric positive "
                                 f"definite ({n}, {n}) matrix; got None")
    try:
        X = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"{name} has non-numeric or ragged entries ({exc})") from None
    if X.shape != (n, n):
        raise InvalidOptionError(
            f"Incompatible dimensions of {name} matrix; expected {(n, n)} but found {X.shape}"
        )
    if not np.all(np.isfinite(X)):
        raise InvalidOptionError(f"{name} has a non-finite entry")
    return check_spd(name, X)


def _weights(game: ZeroSumLQGame, kind: Any, Sigma: Any, W: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(M, S)`` of the metric of ``kind``; ``Sigma``/``W`` are checked
    (and required) only where the kind uses them."""
    kind = check_choice("kind", kind, KINDS)
    M, S = np.eye(game.m2), np.eye(game.d)
    if kind in ("ng", "gn"):
        S = _check_spd_option("Sigma", Sigma, game.d, kind)
    if kind == "gn":
        M = _check_spd_option("W", W, game.m2, kind)
    return M, S


#: From this order on, symmetric eigenproblems with eigenvectors go to
#: :func:`scipy.linalg.eigh` rather than :func:`numpy.linalg.eigh`: for
#: ``d = 60`` the latter was measured 2 to 10 times slower (numpy ships its
#: own OpenBLAS, whose threaded divide-and-conquer stalls on a loaded
#: machine), while below it scipy's argument handling costs more than the
#: decomposition.
_SCIPY_EIGH_MIN = 24


def _eigh(X: np.ndarray, subset: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors of the symmetric ``X``;
    with ``subset = k`` only the ``k`` smallest (when fewer than all)."""
    n = X.shape[0]
    if n < _SCIPY_EIGH_MIN:
        w, U = np.linalg.eigh(X)
        return (w, U) if subset is None else (w[:subset], U[:, :subset])
    import scipy.linalg

    if subset is not None and subset < n:
        return scipy.linalg.eigh(X, subset_by_index=(0, subset - 1), driver="evr",
                                 check_finite=False)
    return scipy.linalg.eigh(X, driver="evd", check_finite=False)


def _spd_powers(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``X^{1/2}``, ``X^{-1/2}``, ``X^{-1}`` of a symmetric positive definite ``X``."""
    if X.shape == (1, 1):
        x = float(X[0, 0])
        return np.array([[np.sqrt(x)]]), np.array([[1.0 / np.sqrt(x)]]), np.array([[1.0 / x]])
    w, U = _eigh(X)
    half = symmetrize((U * np.sqrt(w)) @ U.T)
    ihalf = symmetrize((U / np.sqrt(w)) @ U.T)
    inv = symmetrize((U / w) @ U.T)
    return half, ihalf, inv


def _spd_inverse(X: np.ndarray) -> np.ndarray:
    """``X^{-1}`` of a symmetric positive definite ``X`` (by LU, one
    factorization instead of an eigendecomposition; ``I`` is returned as is)."""
    if np.array_equal(X, np.eye(X.shape[0])):
        return X
    if X.shape == (1, 1):
        return 1.0 / X
    return symmetrize(np.linalg.inv(X))


@dataclass(frozen=True, eq=False)
class _Problem:
    """Everything about one projection that does not depend on the answer."""

    Q: np.ndarray
    Rv: np.ndarray
    zeta: float
    L_tilde: np.ndarray
    M: np.ndarray
    S: np.ndarray
    M_inv: np.ndarray
    S_inv: np.ndarray
    Qz: np.ndarray  # Q - zeta I
    q1: np.ndarray  # positive eigenvalues of Qz
    V1: np.ndarray  # their eigenvectors, (d, r)
    V0: np.ndarray  # the rest (rounding-level eigenvalues), (d, d - r)
    Rv_half: np.ndarray
    Rv_ihalf: np.ndarray
    Rv_inv: np.ndarray
    f0: float  # f(0) = ||L~||^2 in the metric
    Q_norm2: float  # ||Q||_2, from the eigenvalues of Q - zeta I

    @property
    def d(self) -> int:
        return int(self.Q.shape[0])

    @property
    def m2(self) -> int:
        return int(self.Rv.shape[0])

    @property
    def nullity(self) -> int:
        return int(self.V0.shape[1])

    # The square roots of the metric enter only the SDP's objective, so the
    # Newton path does not pay for their eigendecompositions.
    @cached_property
    def M_half(self) -> np.ndarray:
        return _spd_powers(self.M)[0]

    @cached_property
    def S_half(self) -> np.ndarray:
        return _spd_powers(self.S)[0]


def _problem(game: ZeroSumLQGame, L_tilde: np.ndarray, zeta: float,
             M: np.ndarray, S: np.ndarray) -> _Problem:
    d = game.d
    Qz = symmetrize(game.Q - zeta * np.eye(d))
    q, V = _eigh(Qz)
    # ||Q||_2 = lambda_max(Q) (Q > 0), read off the decomposition just made
    # rather than paid for with an SVD; it only scales tolerances.
    Q_norm2 = float(q[-1]) + zeta
    floor = KERNEL_ULPS * d * float(np.spacing(Q_norm2))
    keep = q > floor
    Rv = symmetrize(game.Rv)
    Rv_half, Rv_ihalf, Rv_inv = _spd_powers(Rv)
    return _Problem(
        Q=game.Q, Rv=game.Rv, zeta=zeta, L_tilde=L_tilde, M=M, S=S,
        M_inv=_spd_inverse(M), S_inv=_spd_inverse(S),
        Qz=Qz, q1=q[keep], V1=V[:, keep], V0=V[:, ~keep],
        Rv_half=Rv_half, Rv_ihalf=Rv_ihalf, Rv_inv=Rv_inv,
        f0=_f(M, S, L_tilde), Q_norm2=Q_norm2,
    )


def _setup(game: ZeroSumLQGame, L_tilde: Any, zeta: Any, kind: Any, Sigma: Any, W: Any,
           L: Any = None):
    """Validate the common arguments; return the problem (and ``L`` if given)."""
    L_tilde = validate_gain(game, L_tilde, "L")
    zeta = _check_zeta(game, zeta)
    M, S = _weights(game, kind, Sigma, W)
    prob = _problem(game, L_tilde, zeta, M, S)
    if L is None:
        return prob
    return prob, validate_gain(game, L, "L")


# ---------------------------------------------------------------------------
# The set Omega and the metrics
# ---------------------------------------------------------------------------


def _margin(Q: np.ndarray, Rv: np.ndarray, L: np.ndarray, zeta: float) -> float:
    # Q - 0 is Q bit for bit, so L = 0 has margin exactly lambda_min(Q) - zeta,
    # the same number _check_zeta compares with: 0 is always in Omega.
    return margin_of(Q, Rv, L, zeta)


def in_omega(game: ZeroSumLQGame, L: Any, zeta: float) -> bool:
    """Whether ``Q - L^T Rv L >= zeta I`` (``equ:def_Omega``), i.e.
    :func:`omega_margin` ``>= 0``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L : array_like, shape (m2, d)
        Player 2's gain.
    zeta : float
        The ``zeta`` of ``equ:def_Omega`` (not range-checked here).

    Returns
    -------
    bool
        ``omega_margin(game, L, zeta) >= 0``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L`` has the wrong shape or a non-finite entry.
    """
    require_no_cross_term(game, "in_omega()")
    return bool(omega_margin(game, L, zeta) >= 0.0)


def default_zeta(game: ZeroSumLQGame, *, solution: Any = None, fraction: float = 0.5) -> float:
    r"""A ``zeta`` that keeps the Nash gain ``L*`` well inside ``Omega``.

    Returns ``fraction * lambda_min(Q - L*^T Rv L*)``, the margin of
    Assumption 1 (ii) scaled down.  The paper needs
    ``0 < zeta < lambda_min(Q - L*^T Rv L*)`` (``equ:def_Omega``) so that
    the projection does not exclude the Nash equilibrium; the midpoint
    (default) leaves ``L*`` with margin ``zeta`` both to the boundary of
    ``Omega`` and to the loss of (ii).  Since ``Q - L*^T Rv L* <= Q`` the
    result is also below ``lambda_min(Q)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    solution : GameSolution or None, default None
        ``solve_gare(game)``, computed here if ``None``.
    fraction : float, default 0.5
        In the open interval (0, 1).

    Returns
    -------
    float
        ``fraction * lambda_min(Q - L*^T Rv L*)``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    AssumptionError
        If Assumption 1 (ii) fails (then no ``zeta`` keeps ``L*`` in ``Omega``).
    InvalidOptionError
        If ``fraction`` is not in (0, 1).
    NoStabilizingSolutionError
        ``solution`` is ``None`` and the GARE has no stabilizing solution.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> round(default_zeta(paper_case(1)), 4)
    0.4369
    """
    require_no_cross_term(game, "default_zeta()")
    check_real("fraction", fraction, gt=0.0, lt=1.0)
    _require_Q_definite(game)
    if solution is None:
        from .riccati import solve_gare

        solution = solve_gare(game)
    margin = solution.assumption.Q_minus_LtRvL_min_eig
    if not margin > 0:
        raise AssumptionError(
            f"Assumption 1 (ii) fails: lambda_min(Q - L*^T Rv L*) = {margin:.6g} <= 0, "
            "so no zeta > 0 keeps L* in Omega"
        )
    return float(fraction * margin)


def _f(M: np.ndarray, S: np.ndarray, E: np.ndarray) -> float:
    """``tr(M E S E^T)``, the squared metric norm of ``E``."""
    return float(np.sum((M @ E @ S) * E))


def projection_objective(
    game: ZeroSumLQGame, L_tilde: Any, L: Any, *,
    kind: Literal["gd", "ng", "gn"] = "gd", Sigma: Any = None, W: Any = None,
) -> float:
    r"""``f(L) = tr(M (L - L~) S (L - L~)^T)``, the objective of the projection.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L_tilde : array_like, shape (m2, d)
        The point projected, ``L~``.
    L : array_like, shape (m2, d)
        The candidate ``L``.
    kind : {"gd", "ng", "gn"}, default "gd"
        The metric: ``(M, S) = (I, I)``, ``(I, Sigma)`` or ``(W, Sigma)``.
    Sigma : array_like, shape (d, d), or None, default None
        Required for ``"ng"`` and ``"gn"`` (symmetric positive definite);
        ignored by ``"gd"``.
    W : array_like, shape (m2, m2), or None, default None
        Required for ``"gn"`` (symmetric positive definite); ignored
        otherwise.

    Returns
    -------
    float
        ``f(L)``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L_tilde`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        Unknown ``kind``; ``Sigma`` or ``W`` missing where ``kind`` needs
        it, or not symmetric positive definite of the right shape.
    """
    require_no_cross_term(game, "projection_objective()")
    L_tilde = validate_gain(game, L_tilde, "L")
    L = validate_gain(game, L, "L")
    M, S = _weights(game, kind, Sigma, W)
    return _f(M, S, L - L_tilde)


# ---------------------------------------------------------------------------
# Duality and the optimality check
# ---------------------------------------------------------------------------


def _g(prob: _Problem, Z: np.ndarray) -> float:
    d = prob.d
    Z = symmetrize(Z)
    Z11, Z21, Z22 = Z[:d, :d], Z[d:, :d], Z[d:, d:]
    return float(
        -np.sum((prob.M_inv @ Z21 @ prob.S_inv) * Z21)
        - 2.0 * np.sum(Z21 * prob.L_tilde)
        - np.sum(Z11 * prob.Qz)
        - np.sum(Z22 * prob.Rv_inv)
    )


def dual_objective(
    game: ZeroSumLQGame, L_tilde: Any, Z: Any, *, zeta: float,
    kind: Literal["gd", "ng", "gn"] = "gd", Sigma: Any = None, W: Any = None,
) -> float:
    r"""The Lagrange dual function of the projection at ``Z``.

    With ``Z = [[Z11, Z21^T], [Z21, Z22]]`` partitioned as ``Phi(L)``
    (``Z11`` of shape (d, d), ``Z21`` of shape (m2, d)),

    .. math::

        g(Z) = \min_L f(L) - \langle Z, \Phi(L)\rangle
             = -\operatorname{tr}(M^{-1} Z_{21} S^{-1} Z_{21}^T)
               - 2\langle Z_{21}, \tilde L\rangle
               - \operatorname{tr}(Z_{11}(Q - \zeta I))
               - \operatorname{tr}(Z_{22} R_v^{-1}),

    the minimum being attained at ``L = L~ + M^{-1} Z21 S^{-1}``.  For every
    positive semidefinite ``Z`` (not checked here), ``g(Z) <= f(L)`` for
    every ``L`` in ``Omega`` (weak duality).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L_tilde : array_like, shape (m2, d)
        The point projected, ``L~``.
    Z : array_like, shape (d + m2, d + m2)
        The dual matrix (symmetrized here; its semidefiniteness is not
        checked).
    zeta : float
        The ``zeta`` of ``equ:def_Omega``, ``0 < zeta <= lambda_min(Q)``
        (keyword-only, required).
    kind : {"gd", "ng", "gn"}, default "gd"
        The metric: ``(M, S) = (I, I)``, ``(I, Sigma)`` or ``(W, Sigma)``.
    Sigma : array_like, shape (d, d), or None, default None
        Required for ``"ng"`` and ``"gn"`` (symmetric positive definite);
        ignored by ``"gd"``.
    W : array_like, shape (m2, m2), or None, default None
        Required for ``"gn"`` (symmetric positive definite); ignored
        otherwise.

    Returns
    -------
    float
        ``g(Z)``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L_tilde`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``zeta`` is not in ``(0, lambda_min(Q)]``; unknown ``kind``;
        ``Sigma`` or ``W`` missing where ``kind`` needs it, or not
        symmetric positive definite of the right shape, or ``Z`` has the wrong shape.
    """
    require_no_cross_term(game, "dual_objective()")
    prob = _setup(game, L_tilde, zeta, kind, Sigma, W)
    Z = np.asarray(Z, dtype=float)
    n = game.d + game.m2
    if Z.shape != (n, n):
        raise InvalidOptionError(
            f"Incompatible dimensions of Z matrix; expected {(n, n)} but found {Z.shape}"
        )
    return _g(prob, Z)


def _Z_from_Lam(prob: _Problem, L: np.ndarray, Lam: np.ndarray) -> np.ndarray:
    """``Z = [I; -Rv L] Lam [I; -Rv L]^T``, the form of the optimal multiplier."""
    T = np.vstack([np.eye(prob.d), -prob.Rv @ L])
    return symmetrize(T @ Lam @ T.T)


def _kkt(prob: _Problem, L: np.ndarray, Lam: np.ndarray, margin: float | None = None) -> float:
    # ``margin`` is _margin(L) when the caller has it already (the same number).
    # Columns along V0 (zero eigenvalues of Q - zeta I) are constrained by
    # L V0 = 0, whose multiplier absorbs that part of stationarity.
    MLS = prob.M @ L @ prob.S
    MLtS = prob.M @ prob.L_tilde @ prob.S
    RLL = prob.Rv @ L @ Lam
    if prob.nullity:
        MLS, MLtS, RLL = MLS @ prob.V1, MLtS @ prob.V1, RLL @ prob.V1
    stationarity = relative_residual(MLS - MLtS + RLL, MLS, MLtS, RLL)
    LRL = symmetrize(L.T @ (prob.Rv @ L))
    C = prob.Qz - LRL
    scale_C = float(np.linalg.norm(prob.Qz) + np.linalg.norm(LRL))
    # One symmetric eigenvalue problem gives both lambda_min(Lam) and
    # ||Lam||_2 = max |lambda_i(Lam)|.
    lam = np.linalg.eigvalsh(Lam)
    lam_norm = float(np.linalg.norm(Lam))
    complementarity = (
        float(np.linalg.norm(C @ Lam)) / (scale_C * lam_norm) if lam_norm > 0 and scale_C > 0 else 0.0
    )
    if margin is None:
        margin = _margin(prob.Q, prob.Rv, L, prob.zeta)
    primal = max(0.0, -margin) / (prob.Q_norm2 + _gram_norm2(prob.Rv_half @ L) + prob.zeta)
    if prob.nullity and np.any(L):
        primal = max(primal, float(np.linalg.norm(L @ prob.V0) / np.linalg.norm(L)))
    dual = max(0.0, -float(lam[0])) / float(max(-lam[0], lam[-1])) if lam_norm > 0 else 0.0
    return max(stationarity, complementarity, primal, dual)


def _gram_norm2(X: np.ndarray) -> float:
    """``||X^T X||_2 = ||X||_2^2`` from the smaller Gram matrix (for
    ``X = Rv^{1/2} L`` this is ``||L^T Rv L||_2`` at the cost of an
    ``m2 x m2`` eigenvalue problem instead of a ``d x d`` SVD)."""
    gram = X @ X.T if X.shape[0] <= X.shape[1] else X.T @ X
    if gram.shape == (1, 1):
        return float(gram[0, 0])
    return float(np.linalg.eigvalsh(symmetrize(gram))[-1]) if gram.size else 0.0


def kkt_residual(
    game: ZeroSumLQGame, L_tilde: Any, L: Any, Lam: Any, *, zeta: float,
    kind: Literal["gd", "ng", "gn"] = "gd", Sigma: Any = None, W: Any = None,
) -> float:
    r"""Relative first-order optimality residual of ``(L, Lam)`` for the projection.

    ``L`` is the projection of ``L~`` exactly when some ``Lam >= 0`` (d, d) gives

    * stationarity: ``M (L - L~) S + Rv L Lam = 0``,
    * complementarity: ``(Q - zeta I - L^T Rv L) Lam = 0``,
    * feasibility: ``L`` in ``Omega``.

    (Then ``Z = [I; -Rv L] Lam [I; -Rv L]^T`` is the optimal multiplier of
    ``Phi(L) >= 0`` and ``g(Z) = f(L)``.)  The residual is the largest of:
    ``||M (L - L~) S + Rv L Lam||_F`` divided by the sum of the norms of
    its three terms (a backward error, as :func:`lqverify._linalg.relative_residual`);
    ``||C Lam||_F / ((||Q - zeta I||_F + ||L^T Rv L||_F) ||Lam||_F)`` with
    ``C = Q - zeta I - L^T Rv L``; the infeasibility ``max(0, -omega_margin)``
    divided by ``||Q||_2 + ||L^T Rv L||_2 + zeta``; and
    ``max(0, -lambda_min(Lam)) / ||Lam||_2``.

    When ``Q - zeta I`` has a kernel (``zeta = lambda_min(Q)``; its
    eigenvectors ``V0``, the rest ``V1``), ``Omega`` also asks ``L V0 = 0``,
    whose multiplier absorbs stationarity along ``V0``: stationarity is
    measured on the columns ``V1`` only (each term times ``V1``), and the
    infeasibility is at least ``||L V0||_F / ||L||_F``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L_tilde : array_like, shape (m2, d)
        The point projected, ``L~``.
    L : array_like, shape (m2, d)
        The candidate projection.
    Lam : array_like, shape (d, d)
        The multiplier of ``Q - zeta I - L^T Rv L >= 0`` (symmetrized here).
    zeta : float
        The ``zeta`` of ``equ:def_Omega``, ``0 < zeta <= lambda_min(Q)``
        (keyword-only, required).
    kind : {"gd", "ng", "gn"}, default "gd"
        The metric: ``(M, S) = (I, I)``, ``(I, Sigma)`` or ``(W, Sigma)``.
    Sigma : array_like, shape (d, d), or None, default None
        Required for ``"ng"`` and ``"gn"`` (symmetric positive definite);
        ignored by ``"gd"``.
    W : array_like, shape (m2, m2), or None, default None
        Required for ``"gn"`` (symmetric positive definite); ignored
        otherwise.

    Returns
    -------
    float
        The largest of the four relative residuals above.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L_tilde`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``zeta`` is not in ``(0, lambda_min(Q)]``; unknown ``kind``;
        ``Sigma`` or ``W`` missing where ``kind`` needs it, or not
        symmetric positive definite of the right shape, or ``Lam`` has the wrong shape.
    """
    require_no_cross_term(game, "kkt_residual()")
    prob, L = _setup(game, L_tilde, zeta, kind, Sigma, W, L)
    Lam = np.asarray(Lam, dtype=float)
    if Lam.shape != (game.d, game.d):
        raise InvalidOptionError(
            f"Incompatible dimensions of Lam matrix; expected {(game.d, game.d)} but found {Lam.shape}"
        )
    return _kkt(prob, L, symmetrize(Lam))


@cache
def _sym_basis(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The basis ``E_ij = e_i e_j^T + e_j e_i^T`` (``i <= j``, ``E_ii = e_i e_i^T``)
    of the symmetric ``k x k`` matrices, as ``(i, j, D)``: the index arrays
    (row-major upper triangle) and the duplication matrix ``D`` of shape
    ``(k*k, k(k+1)/2)`` with ``vec(E_ij)`` (row-major) as columns.  Cached
    read-only: the same ``k`` recurs in every projection."""
    i, j = np.triu_indices(k)
    D = np.zeros((k * k, i.size))
    cols = np.arange(i.size)
    D[i * k + j, cols] = 1.0
    D[j * k + i, cols] = 1.0
    for a in (i, j, D):
        a.flags.writeable = False
    return i, j, D


def _fit_multipliers(prob: _Problem, L: np.ndarray):
    """Candidate ``Lam``: for each ``k``, least squares for the stationarity
    condition with ``Lam = X_k G X_k^T`` supported on the eigenvectors
    ``X_k`` of the ``k`` smallest eigenvalues of ``Q - zeta I - L^T Rv L``
    (the numerical kernel for the right ``k``), ``G`` symmetric, clipped to
    PSD.  Trying every ``k`` avoids a rank threshold: weak duality holds for
    every candidate, and the best bound is kept by the caller."""
    C = symmetrize(prob.Qz - L.T @ (prob.Rv @ L))
    # Within the range V1 of Q - zeta I (all of R^d unless zeta is
    # lambda_min(Q)), C is positive definite minus a rank-m2 term, so its
    # kernel has dimension at most m2.
    kmax = min(prob.V1.shape[1], prob.m2)
    # Only the eigenvectors of the kmax smallest eigenvalues are used.
    _, X1 = _eigh(symmetrize(prob.V1.T @ C @ prob.V1), subset=kmax)
    X = prob.V1 @ X1
    R0 = prob.M @ (L - prob.L_tilde) @ prob.S
    RvL = prob.Rv @ L
    cands = [np.zeros((prob.d, prob.d))]
    for k in range(1, kmax + 1):
        Xk = X[:, :k]
        Y = RvL @ Xk
        if k == 1:
            # One unknown: y^T (-R0 x_1) / y^T y (0 for y = 0), clipped at 0.
            y, rhs = Y.ravel(), -(R0 @ Xk).ravel()
            yy = float(y @ y)
            g = max(float(y @ rhs) / yy, 0.0) if yy > 0 else 0.0
            cands.append(symmetrize(g * (Xk @ Xk.T)))
            continue
        # Least squares over symmetric G: with the thin SVD Y = U diag(s) V^T
        # and G' = V^T G V, ||Y G - C||^2 = ||diag(s) G' - U^T C V||^2 + const,
        # minimized entrywise: G'_ij = (s_i C'_ij + s_j C'_ji) / (s_i^2 + s_j^2).
        # This is the lstsq solution in closed form (k SVDs of m2 x k instead of
        # lstsq on the (m2 k) x k(k+1)/2 matrix of vec(Y E_ij)); singular values
        # below lstsq's default relative cutoff, eps max(rows, columns), count
        # as 0, and directions with s_i = s_j = 0 get 0 (the minimum norm).
        C = -(R0 @ Xk)
        U, sv, Vt = np.linalg.svd(Y, full_matrices=False)
        sv = np.where(sv > _EPS * max(Y.shape[0] * k, k * (k + 1) // 2) * sv[0], sv, 0.0)
        Cp = U.T @ C @ Vt.T
        num = sv[:, None] * Cp + sv[None, :] * Cp.T
        den = sv[:, None] ** 2 + sv[None, :] ** 2
        Gp = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
        w, U = np.linalg.eigh(symmetrize(Gp))
        G = Vt.T @ ((U * np.maximum(w, 0.0)) @ U.T) @ Vt
        cands.append(symmetrize(Xk @ G @ Xk.T))
    return cands


def _fold(prob: _Problem, L: np.ndarray, Z: np.ndarray) -> np.ndarray:
    r"""Add the multiplier ``Y`` of ``L V0 = 0`` to ``Z21`` (no-op unless
    ``Q - zeta I`` has zero eigenvalues, i.e. ``zeta = lambda_min(Q)``).

    There ``Omega`` has no interior and the dual of the LMI is not attained
    (its sup needs ``Z11 -> infinity`` along ``V0``); the problem with the
    constraint ``L V0 = 0`` made explicit has the dual
    ``g(Z) with Z21 -> Z21 + Y V0^T``, ``Y`` free.  ``Y`` is chosen to
    satisfy the ``V0`` columns of stationarity, ``M (L - L~) S = Z21``.
    """
    if not prob.nullity:
        return Z
    d, V0 = prob.d, prob.V0
    Z = Z.copy()
    R0 = prob.M @ (L - prob.L_tilde) @ prob.S
    Z21 = Z[d:, :d]
    Z21 = Z21 + ((R0 - Z21) @ V0) @ V0.T
    Z[d:, :d] = Z21
    Z[:d, d:] = Z21.T
    return Z


def _psd_part(Z: np.ndarray) -> np.ndarray:
    w, U = _eigh(symmetrize(Z))
    return symmetrize((U * np.maximum(w, 0.0)) @ U.T)


@dataclass(frozen=True, eq=False)
class ProjectionCertificate:
    """The optimality check of a candidate projection (see :func:`certify`).

    Attributes
    ----------
    objective : float
        ``f(L)``.
    dual_bound : float
        ``g(Z) <= f(P(L~))``.
    gap : float
        ``f(L) - g(Z)`` (clipped at 0; a negative difference is rounding),
        or ``inf`` when ``L`` is not in ``Omega``.  By strong convexity the
        metric distance of ``L`` to the exact projection is at most
        ``sqrt(gap)``.
    relative_gap : float
        ``gap / f(0)``, with ``f(0) = ||L~||^2`` in the metric (the
        objective of the feasible point ``L = 0``, so ``f(P(L~)) <= f(0)``);
        ``sqrt(relative_gap)`` bounds the metric distance to the projection
        relative to ``||L~||``.  ``0`` when ``L~ = 0``.
    Lam : ndarray, shape (d, d)
        The multiplier of ``Q - zeta I - L^T Rv L >= 0``.
    Z : ndarray, shape (d + m2, d + m2)
        The dual matrix giving ``dual_bound = dual_objective(Z)``; positive
        semidefinite, except when ``zeta = lambda_min(Q)`` (see below).
    kkt_residual : float
        :func:`kkt_residual` of ``(L, Lam)``.
    margin : float
        :func:`omega_margin` of ``L``.

    Notes
    -----
    When ``zeta = lambda_min(Q)`` (eigenvalues of ``Q - zeta I`` within
    rounding of zero) ``Omega`` has no interior, its members satisfy
    ``L V0 = 0`` for the eigenvectors ``V0`` of those eigenvalues, and the
    LMI dual is not attained.  The certificate is then that of the problem
    with ``L V0 = 0`` explicit and those eigenvalues taken as exact zeros:
    ``Z21`` includes its multiplier, so ``Z`` need not be semidefinite.
    """

    objective: float
    dual_bound: float
    gap: float
    relative_gap: float
    Lam: np.ndarray
    Z: np.ndarray
    kkt_residual: float
    margin: float


def _certify(prob: _Problem, L: np.ndarray, extra_Z: np.ndarray | None = None,
             margin: float | None = None) -> ProjectionCertificate:
    """:func:`certify` on a prepared problem; ``margin`` is ``_margin(L)``
    when the caller has computed it already (the same number, not recomputed)."""
    f = _f(prob.M, prob.S, L - prob.L_tilde)
    # The candidates are ranked by g(Z) evaluated block by block, all at
    # once -- Z11 = Lam, Z21 = -Rv L Lam (plus the fold), <Z22, Rv^{-1}> =
    # <Lam, (Rv L)^T Rv^{-1} (Rv L)> -- without assembling each
    # (d + m2) x (d + m2) matrix Z; the chosen one is assembled and its
    # g recomputed by _g, the number reported.
    RvL = prob.Rv @ L
    Lams = np.stack(_fit_multipliers(prob, L))  # (candidates, d, d)
    Z21 = -(RvL @ Lams)
    if prob.nullity:
        R0 = prob.M @ (L - prob.L_tilde) @ prob.S
        Z21 = Z21 + ((R0 - Z21) @ prob.V0) @ prob.V0.T
    g_all = (-np.sum((prob.M_inv @ Z21 @ prob.S_inv) * Z21, axis=(1, 2))
             - 2.0 * np.sum(Z21 * prob.L_tilde, axis=(1, 2))
             - np.sum(Lams * (prob.Qz + RvL.T @ prob.Rv_inv @ RvL), axis=(1, 2)))
    # The first of the largest (as a loop keeping strict improvements would).
    best_Lam = Lams[int(np.argmax(np.where(np.isnan(g_all), -np.inf, g_all)))].copy()
    Z = _fold(prob, L, _Z_from_Lam(prob, L, best_Lam))
    best = (_g(prob, Z), best_Lam, Z)
    if extra_Z is not None and np.all(np.isfinite(extra_Z)):
        Z = _fold(prob, L, _psd_part(extra_Z))
        g = _g(prob, Z)
        if g > best[0]:
            best = (g, symmetrize(Z[: prob.d, : prob.d]), Z)
    g, Lam, Z = best
    if margin is None:
        margin = _margin(prob.Q, prob.Rv, L, prob.zeta)
    gap = max(f - g, 0.0) if margin >= 0 else float("inf")
    rel = gap / prob.f0 if prob.f0 > 0 else (0.0 if gap == 0 else float("inf"))
    return ProjectionCertificate(
        objective=f, dual_bound=g, gap=gap, relative_gap=rel, Lam=Lam, Z=Z,
        kkt_residual=_kkt(prob, L, Lam, margin), margin=margin,
    )


def certify(
    game: ZeroSumLQGame, L_tilde: Any, L: Any, *, zeta: float,
    kind: Literal["gd", "ng", "gn"] = "gd", Sigma: Any = None, W: Any = None,
) -> ProjectionCertificate:
    r"""Check independently whether ``L`` is the projection of ``L~`` onto ``Omega``.

    Only the data and ``L`` are used.  A multiplier ``Lam >= 0`` is fitted
    by least squares to ``M (L - L~) S + Rv L Lam = 0`` on the numerical
    kernel of ``Q - zeta I - L^T Rv L`` (complementary slackness); it gives
    the positive semidefinite ``Z = [I; -Rv L] Lam [I; -Rv L]^T`` and, by
    weak duality, ``g(Z) <= f(P(L~)) <= f(L)`` for ``L`` in ``Omega``
    (:func:`dual_objective`).  A wrong ``L`` has a large gap and KKT
    residual.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L_tilde : array_like, shape (m2, d)
        The point projected, ``L~``.
    L : array_like, shape (m2, d)
        The candidate projection.
    zeta : float
        The ``zeta`` of ``equ:def_Omega``, ``0 < zeta <= lambda_min(Q)``
        (keyword-only, required).
    kind : {"gd", "ng", "gn"}, default "gd"
        The metric: ``(M, S) = (I, I)``, ``(I, Sigma)`` or ``(W, Sigma)``.
    Sigma : array_like, shape (d, d), or None, default None
        Required for ``"ng"`` and ``"gn"`` (symmetric positive definite);
        ignored by ``"gd"``.
    W : array_like, shape (m2, m2), or None, default None
        Required for ``"gn"`` (symmetric positive definite); ignored
        otherwise.

    Returns
    -------
    ProjectionCertificate
        The objective, the dual bound, the gap (``inf`` when ``L`` is not
        in ``Omega``), the multiplier and the KKT residual.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L_tilde`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``zeta`` is not in ``(0, lambda_min(Q)]``; unknown ``kind``;
        ``Sigma`` or ``W`` missing where ``kind`` needs it, or not
        symmetric positive definite of the right shape.
    """
    require_no_cross_term(game, "certify()")
    prob, L = _setup(game, L_tilde, zeta, kind, Sigma, W, L)
    return _certify(prob, L)


# ---------------------------------------------------------------------------
# Feasibility and the polish
# ---------------------------------------------------------------------------


def _into_omega(prob: _Problem, L: np.ndarray, *,
                on_sphere: bool = False) -> tuple[np.ndarray, float]:
    """``L`` itself if it is in ``Omega``, else ``t L`` for (nearly) the
    largest ``t`` in [0, 1) that is; with its :func:`_margin` (``>= 0``).

    The exact factor is ``1 / ||N||_2`` in the coordinates of the polish;
    rounding may leave ``t L`` a hair outside, so ``t`` is then reduced by
    ``1 - 2^j eps`` (``j = 0, 1, ...``) until the computed margin is
    non-negative, and refined by bisection.  ``Omega`` is star-shaped about
    0 (convex, containing 0), so feasibility of ``t L`` is monotone in ``t``
    up to rounding, and ``t = 0`` is always feasible (see :func:`_margin`).
    The margin is returned so that the certificate need not recompute it.
    ``on_sphere``: ``L`` comes from an ``N`` with ``||N||_2 = 1`` already
    (:func:`_into_ball`), so the factor ``1 / ||N||_2`` is skipped, and the
    search is the ladder ``1 - 4^j eps`` alone (see the comment there)."""
    def margin(t: float) -> float:
        return _margin(prob.Q, prob.Rv, t * L, prob.zeta)

    m1 = margin(1.0)
    if m1 >= 0.0:
        return L, m1
    hi = 1.0
    if prob.q1.size and not on_sphere:
        norm = float(np.linalg.norm(_to_N(prob, L), 2))
        if np.isfinite(norm) and norm > 1.0:
            hi = 1.0 / norm
            m_hi = margin(hi)
            if m_hi >= 0.0:
                return hi * L, m_hi
    lo, delta = None, _EPS
    while delta < 1.0:
        t = hi * (1.0 - delta)
        m_t = margin(t)
        if m_t >= 0.0:
            lo, m_lo = t, m_t
            break
        # On the sphere the shrink needed is rounding, a few ulps: steps of
        # 4 find it in fewer margins, and the bisection below would win
        # back at most that factor of a few ulps, so it is skipped.
        hi, delta = t, (4.0 if on_sphere else 2.0) * delta
    if lo is None:
        return np.zeros_like(L), margin(0.0)
    if on_sphere:
        return lo * L, m_lo
    for _ in range(60):  # bisection between the feasible lo and infeasible hi
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        m_mid = margin(mid)
        if m_mid >= 0.0:
            lo, m_lo = mid, m_mid
        else:
            hi = mid
    return lo * L, m_lo


# The polish works in N = Rv^{1/2} L V1 D^{-1/2} (Q - zeta I = V1 D V1^T on
# its range), where Omega is the unit ball of the spectral norm and
# f = <N, A N B> - 2 <N, G> + f(0), A = Rv^{-1/2} M Rv^{-1/2},
# B = D^{1/2} V1^T S V1 D^{1/2}, G = Rv^{-1/2} M L~ S V1 D^{1/2}.


def _into_ball(N: np.ndarray) -> np.ndarray:
    """``N / ||N||_2`` if ``||N||_2 > 1``: a Newton point outside the
    ball by rounding is put on the sphere, so that the search of
    :func:`_into_omega` starts within rounding of the boundary (measured:
    half as many margins for ``m2 = 1``)."""
    if min(N.shape) == 1:
        s = float(np.sqrt(np.sum(N * N)))
    else:
        s = float(np.linalg.svd(N, compute_uv=False)[0])
    return N / s if s > 1.0 else N


def _to_N(prob: _Problem, L: np.ndarray) -> np.ndarray:
    return (prob.Rv_half @ L @ prob.V1) / np.sqrt(prob.q1)[None, :]


def _to_L(prob: _Problem, N: np.ndarray) -> np.ndarray:
    return prob.Rv_ihalf @ (N * np.sqrt(prob.q1)[None, :]) @ prob.V1.T


def _quadratic(prob: _Problem):
    Dh = np.sqrt(prob.q1)
    A = symmetrize(prob.Rv_ihalf @ prob.M @ prob.Rv_ihalf)
    B = symmetrize((Dh[:, None] * (prob.V1.T @ prob.S @ prob.V1)) * Dh[None, :])
    G = (prob.Rv_ihalf @ prob.M @ prob.L_tilde @ prob.S @ prob.V1) * Dh[None, :]
    return A, B, G


def _ball(Y: np.ndarray, tau: float = 0.0) -> np.ndarray:
    """Euclidean projection onto ``{N : ||N||_2 <= 1}``: clip singular values at 1.

    With ``tau > 0`` singular values in ``[1 - tau, 1]`` are also moved to
    1 (the Newton step's guess that they are active)."""
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)
    if s.size == 0 or s[0] < 1.0 - tau:
        return Y
    clipped = np.minimum(s, 1.0)
    if tau > 0:
        clipped[s >= 1.0 - tau] = 1.0
    return (U * clipped) @ Vt


def _ball_jacobian(Y: np.ndarray, tau: float = 0.0) -> np.ndarray:
    r"""An element of the (B-)Jacobian of :func:`_ball` at ``Y``, acting on
    row-major ``vec``.

    ``_ball(Y) = h(Y Y^T) Y`` with the matrix function
    ``h(lam) = min(1, lam^{-1/2})``, so by the Daleckii-Krein formula
    ``D[E] = h(YY^T) E + U (H o (U^T (E Y^T + Y E^T) U)) U^T Y`` with
    ``YY^T = U diag(lam) U^T`` and ``H`` the first divided differences of
    ``h``.  Singular values ``>= 1 - tau`` are treated as on the sphere
    (the derivative from above, ``h'(1+) = -1/2``, at the kink and just
    below it); with ``tau = 0`` this is the B-Jacobian element of the
    side ``lam <= 1``.
    """
    m, r = Y.shape
    lam, U = np.linalg.eigh(Y @ Y.T)
    lam = np.maximum(lam, 0.0)
    h = np.where(lam > 1.0, 1.0 / np.sqrt(np.maximum(lam, 1.0)), 1.0)
    on_sphere = (lam > 1.0) | (lam >= (1.0 - tau) ** 2 if tau > 0 else False)
    dh = np.where(on_sphere, -0.5 * np.maximum(lam, 1.0) ** -1.5, 0.0)
    dl = lam[:, None] - lam[None, :]
    close = np.abs(dl) <= np.sqrt(_EPS) * max(float(lam[-1]), 1.0)
    H = np.where(close, 0.5 * (dh[:, None] + dh[None, :]),
                 (h[:, None] - h[None, :]) / np.where(close, 1.0, dl))
    n = m * r
    Ep = U.T @ np.eye(n).reshape(n, m, r)
    Yp = U.T @ Y
    Sp = Ep @ Yp.T + Yp @ Ep.transpose(0, 2, 1)
    out = U @ (h[:, None] * Ep + (H * Sp) @ Yp)
    return out.reshape(n, n).T


def _newton(A, B, G, N0, *, max_iter: int):
    r"""Semismooth Newton on the fixed-point equation of projected gradient,
    ``R(N) = N - ball(N - t (A N B - G)) = 0`` with ``t = 1/(||A|| ||B||)``.

    Why Newton here rather than only accelerated projected gradient (the
    fallback, :func:`_fista`): the latter needs about
    ``sqrt(kappa) log(1/eps)`` steps (``kappa = cond(A) cond(B)``, easily
    1e4 to 1e6 for ``Sigma_{K,L}``-weighted metrics), Newton a handful.
    Working on ``R`` instead of the KKT system with the SDP's active set
    needs neither the rank of the active constraint nor strict
    complementarity: every generalized Jacobian ``I - V (I - t H)``
    (``V`` the Jacobian of the ball projection, symmetric with spectrum in
    [0, 1]; ``t H`` the scaled Hessian, spectrum in [1/kappa, 1]) is
    nonsingular, and ``ball`` is strongly semismooth, so convergence is
    locally quadratic.  A backtracking line search on ``||R||`` guards the
    start.

    Returns ``(N, iterations, converged)``; ``N`` is the last projected
    point ``ball(...)``, inside the ball.
    """
    m, r = N0.shape
    n = m * r
    t = 1.0 / (float(np.linalg.eigvalsh(A)[-1]) * float(np.linalg.eigvalsh(B)[-1]))
    DZ = np.eye(n) - t * np.kron(A, B)  # B is symmetric, so B^T = B

    def residual(N: np.ndarray, tau: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Zm = N - t * (A @ N @ B - G)
        P = _ball(Zm, tau)
        return Zm, P, N - P

    N = _ball(N0)
    Zm, P, R = residual(N)
    rn = float(np.linalg.norm(R))
    for it in range(1, max_iter + 1):
        scale = float(np.linalg.norm(Zm)) + float(np.linalg.norm(N))
        if rn <= POLISH_STOP_ULPS * _EPS * scale:
            return P, it - 1, True
        # A singular value of Zm within about the current error of 1 may
        # belong on the sphere: the SDP's 1e-6 error can leave an active one
        # a hair below 1, where the exact Jacobian (inactive side) has an
        # eigenvalue 1/kappa and the step either creeps or flies off.  So
        # the step is first computed as if such singular values were on the
        # sphere (residual and Jacobian alike), then, if the line search
        # rejects it, from the exact B-Jacobian.
        step: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float] | None = None  # (N, Zm, P, R, rn)
        for tau in (min(ACTIVE_FACTOR * rn, ACTIVE_TAU_MAX), 0.0):
            R_tau = R if tau == 0.0 else residual(N, tau)[2]
            J = np.eye(n) - _ball_jacobian(Zm, tau) @ DZ
            try:
                dN = np.linalg.solve(J, -R_tau.ravel()).reshape(m, r)
            except np.linalg.LinAlgError:
                continue
            alpha = 1.0
            while alpha >= NEWTON_MIN_STEP:
                trial = residual(N + alpha * dN)
                r_try = float(np.linalg.norm(trial[2]))
                if r_try < (1.0 - 1e-4 * alpha) * rn:
                    step = (N + alpha * dN, *trial, r_try)
                    break
                alpha *= 0.5
            if step is not None:
                break
        if step is None:
            return P, it, False
        N, Zm, P, R, rn = step
    scale = float(np.linalg.norm(Zm)) + float(np.linalg.norm(N))
    return P, max_iter, bool(rn <= POLISH_STOP_ULPS * _EPS * scale)


def _fista(A, B, G, N0, *, max_iter: int):
    r"""Accelerated projected gradient on ``<N, A N B> - 2 <N, G>`` over the ball.

    The constant-momentum scheme for strongly convex functions,
    ``beta = (sqrt(kappa) - 1)/(sqrt(kappa) + 1)``, ``kappa = cond(A) cond(B)``,
    converging linearly at rate about ``1 - 1/sqrt(kappa)``, with the
    gradient restart of O'Donoghue & Candes (2015) against overshoot.  It
    is the fallback of :func:`_newton`: slower, but every step is a
    contraction towards the projection.

    Returns ``(N, iterations, converged)``.
    """
    la, lb = np.linalg.eigvalsh(A), np.linalg.eigvalsh(B)
    lip, mu = la[-1] * lb[-1], la[0] * lb[0]
    step = 1.0 / lip
    root = np.sqrt(lip / mu)
    beta = (root - 1.0) / (root + 1.0)
    Gs = step * G
    x = _ball(N0)
    y = x
    for it in range(1, max_iter + 1):
        z = y - step * (A @ y @ B) + Gs
        x_new = _ball(z)
        dx = x_new - x
        scale = float(np.linalg.norm(z)) + float(np.linalg.norm(x_new))
        if float(np.linalg.norm(dx)) <= POLISH_STOP_ULPS * _EPS * scale:
            return x_new, it, True
        if np.sum((y - x_new) * dx) > 0.0:
            y = x_new  # restart: the momentum pointed uphill
        else:
            y = x_new + beta * dx
        x = x_new
    return x, max_iter, False


def _polish(prob: _Problem, L0: np.ndarray):
    """Polish the SDP solution ``L0``: :func:`_newton`, then :func:`_fista`
    from its result if Newton did not reach rounding level.

    Returns ``(L, iterations, converged)`` (iterations of both together)."""
    A, B, G = _quadratic(prob)
    N, its, ok = _newton(A, B, G, _to_N(prob, L0), max_iter=NEWTON_MAX_ITER)
    if not ok:
        N, more, ok = _fista(A, B, G, N, max_iter=POLISH_MAX_ITER)
        its += more
    return _to_L(prob, N), its, ok


# ---------------------------------------------------------------------------
# The fast path: Newton on the dual
# ---------------------------------------------------------------------------
#
# In the coordinates N of the polish the projection is
#     min <N, A N B> - 2 <N, G>   s.t.   N N^T <= I   (||N||_2 <= 1),
# N of shape (p, r) with p <= r (else transpose: swap A and B, G -> G^T).
# The Lagrangian with the multiplier Gamma >= 0 (p x p) of I - N N^T >= 0
# is minimized at the N(Gamma) solving A N B + Gamma N = G.  With
# B = U diag(b) U^T, the columns of N U are n_j = (b_j A + Gamma)^{-1} g_j
# (g_j the columns of G U), and with A^{-1/2} Gamma A^{-1/2} = V diag(mu) V^T,
# P = A^{-1/2} V, (b_j A + Gamma)^{-1} = P diag(1 / (b_j + mu)) P^T: one
# p x p eigenproblem gives all r solves.  The dual function
#     phi(Gamma) = -<G, N(Gamma)> - tr Gamma
# is concave, with gradient N N^T - I and Hessian
#     <D', H[D]> = -2 sum_j (D' n_j)^T (b_j A + Gamma)^{-1} (D n_j).
# Newton on it has p (p + 1) / 2 unknowns (55 for m2 = 10) where the primal
# Newton of the polish has p r (600 for m2 x d = 10 x 60), and it needs no
# starting point from an SDP.
#
# Semismooth Newton on the natural map
#     F(Gamma) = Gamma - proj_PSD(Gamma + c grad phi(Gamma))
# from a diagonal guess (_dual_start) converges in about ten steps on
# well-conditioned metrics, to rounding level, with complementarity exact.
# From far away on ill-conditioned ones it can stall (phi is rational in
# Gamma; its Hessian changes by orders of magnitude along the way).  Then
# a barrier phase follows the central path of
#     max phi(Gamma) + mu log det Gamma,
# whose maximizer has N N^T = I - mu Gamma^{-1} < I (a strictly feasible
# primal point, duality gap p mu): damped Newton with a backtracking line
# search that keeps Gamma > 0, mu shrunk by BARRIER_SHRINK whenever the
# Newton decrement says the point is centred, down to BARRIER_END mu_0;
# Newton on the natural map, from there, takes the last digits.

#: First barrier parameter, relative to ``||Gamma_0||_2``; the end of the
#: barrier phase, relative to the first; and the shrink factor per centring.
BARRIER_MU0 = 0.1
BARRIER_END = 1e-8
BARRIER_SHRINK = 0.1

#: Cap on the first run of Newton on the natural map, from the start
#: (:func:`_dual_start`); seen: 5 to 25 steps when it converges.
NATURAL_FIRST_ITER = 30

#: Cap on the damped Newton steps of the barrier phase (seen: 10 to 50, the
#: most for condition numbers of ``A kron B`` near 1e8).
BARRIER_MAX_ITER = 100


class _DualNewton:
    r"""The dual of the projection in ``N`` for ``p = m > 1`` rows (the
    comment above), in the eigenbasis ``B = U_B diag(b) U_B^T`` (``Gt = G
    U_B``, columns ``g_j``): its pieces, each a formula of its own, and the
    two Newton phases of :func:`_dual_newton`.

    Symmetric ``p x p`` matrices are held in the orthonormal coordinates of
    ``Bs`` (columns: the vectorized ``E_ii`` and ``(E_ij + E_ji) / sqrt 2``,
    ``i < j``), so ``||D||_F`` is the 2-norm of its coordinates and a
    symmetric operator has a symmetric matrix.

    Attributes
    ----------
    sol0 : tuple
        :meth:`minimizer` at ``Gamma = 0``.
    c0 : float
        ``1 / ||H(0)||_2`` (``H`` the Hessian of ``phi``, see
        :meth:`hessian`), or 1 when ``H(0)`` is not negative definite
        somewhere (``H(0) = 0`` when ``G = 0``): the weight of the gradient
        in the first natural-map step.
    """

    def __init__(self, A: np.ndarray, b: np.ndarray, Gt: np.ndarray):
        self.p = p = A.shape[0]
        self.b, self.Gt = b, Gt
        self.eye = np.eye(p)
        iu, ju, D = _sym_basis(p)
        self.Bs = D * np.where(iu == ju, 1.0, np.sqrt(0.5))
        self.ns = iu.size
        self.a, Ua = np.linalg.eigh(A)
        self.A_ihalf = (Ua / np.sqrt(self.a)) @ Ua.T
        self.b_min = float(np.min(b))
        self.sol0 = self.minimizer(np.zeros((p, p)))
        c0 = -float(np.linalg.eigvalsh(self.hessian(self.sol0))[0])
        self.c0 = 1.0 / c0 if np.isfinite(c0) and c0 > 0 else 1.0

    def minimizer(self, Gam):
        r"""The Lagrangian's minimizer ``n_j = (b_j A + Gamma)^{-1} g_j``
        as ``(P, inv, N U_B)``: ``A^{-1/2} Gamma A^{-1/2} = V diag(mu)
        V^T``, ``P = A^{-1/2} V`` (so ``b_j A + Gamma = P^{-T} diag(b_j +
        mu) P^{-1}``) and ``inv[k, j] = 1 / (b_j + mu_k)``.

        ``None`` unless ``mu_min > -b_min / 2``: every ``b_j A + Gamma`` is
        then positive definite with a margin of half of ``b_min A`` (the
        Lagrangian is not convex in ``N`` below ``-b_min``, and near it the
        solves lose the digits the line searches compare)."""
        mu, V = np.linalg.eigh(symmetrize(self.A_ihalf @ Gam @ self.A_ihalf))
        if not mu[0] > -0.5 * self.b_min:
            return None
        P = self.A_ihalf @ V
        inv = 1.0 / (self.b[None, :] + mu[:, None])
        return P, inv, P @ (inv * (P.T @ self.Gt))

    def hessian(self, sol):
        r"""The Hessian of ``phi`` at ``sol`` (a :meth:`minimizer`), in the
        coordinates ``Bs``: ``H[D] = -sum_j (K_j^{-1} D n_j n_j^T + n_j
        n_j^T D K_j^{-1})`` with ``K_j = b_j A + Gamma``, the derivative of
        ``grad phi = N N^T - I``."""
        # sum_j Kinv_j[c, a] n_j[d] n_j[b] = sum_k P[c, k] P[a, k] T_k[d, b],
        # T_k = sum_j n_j n_j^T / (b_j + mu_k); as the matrix ((c, d), (a, b)).
        p = self.p
        P, inv, Nu = sol
        Tk = (Nu[None, :, :] * inv[:, None, :]) @ Nu.T
        PP = P[:, None, :] * P[None, :, :]
        T = (PP.reshape(p * p, p) @ Tk.reshape(p, p * p)).reshape(p, p, p, p)
        return -2.0 * (self.Bs.T @ T.transpose(0, 2, 1, 3).reshape(p * p, p * p) @ self.Bs)

    def kron_sym(self, X):
        r"""The matrix of ``D -> X D X`` (``X`` symmetric) in the
        coordinates ``Bs``: ``Bs^T (X kron X) Bs``."""
        p = self.p
        return self.Bs.T @ (X[:, None, :, None] * X[None, :, None, :]).reshape(p * p, p * p) @ self.Bs

    def natural_map(self, Gam, Nu, c):
        r"""``F = Gamma - proj_PSD(Y)``, ``Y = Gamma + c (N N^T - I)``, with
        the eigendecomposition ``Y = U diag(lam) U^T``: ``(F, lam, U, Y)``."""
        Y = symmetrize(Gam + c * (Nu @ Nu.T - self.eye))
        lam, U = np.linalg.eigh(Y)
        return Gam - (U * np.maximum(lam, 0.0)) @ U.T, lam, U, Y

    def psd_jacobian(self, lam, U):
        r"""An element of the B-subdifferential of ``proj_PSD`` at ``Y = U
        diag(lam) U^T`` in the coordinates ``Bs`` (Daleckii-Krein): ``D ->
        U (Hd o (U^T D U)) U^T`` with ``Hd[i, k]`` the divided difference
        ``(h(lam_i) - h(lam_k)) / (lam_i - lam_k)`` of ``h = max(., 0)``,
        and, for ``|lam_i - lam_k| <= sqrt(eps) max(max |lam|, eps)``, the
        mean ``(h'(lam_i) + h'(lam_k)) / 2`` with ``h'(l) = [l > 0]`` (0
        at a zero eigenvalue: the element of the inactive side)."""
        p = self.p
        h = np.maximum(lam, 0.0)
        dh = (lam > 0.0).astype(float)
        dl = lam[:, None] - lam[None, :]
        close = np.abs(dl) <= np.sqrt(_EPS) * max(float(np.max(np.abs(lam))), _EPS)
        Hd = np.where(close, 0.5 * (dh[:, None] + dh[None, :]),
                      (h[:, None] - h[None, :]) / np.where(close, 1.0, dl))
        W1 = self.Bs.T @ (U[:, None, :, None] * U[None, :, None, :]).reshape(p * p, p * p)
        return (W1 * Hd.ravel()) @ W1.T

    def psi(self, Nu, w, mu):
        r"""The barrier function ``phi(Gamma) + mu log det Gamma`` from the
        minimizer's ``N U_B`` and the eigenvalues ``w`` of ``Gamma``:
        ``-<Gt, N U_B> - sum(w) + mu sum(log w)``."""
        return -float(np.sum(self.Gt.T * Nu.T)) - float(np.sum(w)) + mu * float(np.sum(np.log(w)))

    def natural(self, Gam, sol, n_iter, c=None):
        r"""Semismooth Newton on the natural map from ``Gam``; returns
        ``(Gam, sol, iterations, converged)``.

        Step ``it``: the weight ``c_it`` is ``c`` if given, else ``c0`` for
        the first step and then ``max(c0, ||Gamma||_2)``: with ``c`` much
        below ``||Gamma||`` an error ``delta`` in ``N N^T - I`` changes
        ``F`` by ``c delta`` only, hidden under the rounding ``eps
        ||Gamma||`` of ``Gamma`` itself.  For the same reason the stopping
        test is made with a weight of at least half of ``||Gamma||_2`` (the
        natural map recomputed with ``c = ||Gamma||_2`` when ``c_it`` is
        below that): ``||F||_F <= POLISH_STOP_ULPS eps (||Gamma||_F +
        ||Y||_F + c sqrt p)``; with the first step's ``1/||H(0)||`` far
        below it (tiny ``A`` and ``B``, a large multiplier) the test passed
        at a point with ``||N||_2 = 1.05``.  The first time it holds one
        more step is taken (near the solution it is quadratic and cheap,
        and takes ``N`` from a few hundred ulps to rounding); the second
        time, the point is returned, converged, with ``it - 1`` iterations.
        The Newton direction solves ``J dG = -F`` with ``J = I - V (I + c_it
        H)`` (:meth:`psd_jacobian` at ``Y``, :meth:`hessian`); the step
        ``alpha`` is the first of ``1, 1/2, ...`` (down to
        ``NEWTON_MIN_STEP``) at which ``Gamma + alpha dG`` has a
        :meth:`minimizer` and ``||F||`` decreases by the factor ``1 - 1e-4
        alpha`` (with the same ``c_it``).  No such step, or a singular
        ``J``: the point so far, converged if the stopping test held
        once."""

        def stops(F, Y, c_w):
            scale = float(np.linalg.norm(Gam)) + float(np.linalg.norm(Y)) + c_w * np.sqrt(self.p)
            return float(np.linalg.norm(F)) <= POLISH_STOP_ULPS * _EPS * scale

        Bs, p = self.Bs, self.p
        at_tol = False
        for it in range(1, n_iter + 1):
            g_norm = _sym_norm2(Gam)
            c_it = c if c is not None else (self.c0 if it == 1 else max(self.c0, g_norm))
            F, lam, U, Y = self.natural_map(Gam, sol[2], c_it)
            rn = float(np.linalg.norm(F))
            if c_it >= 0.5 * g_norm:
                done = stops(F, Y, c_it)
            else:
                F_w, _, _, Y_w = self.natural_map(Gam, sol[2], g_norm)
                done = stops(F_w, Y_w, g_norm)
            if done:
                if at_tol:
                    return Gam, sol, it - 1, True
                at_tol = True
            J = np.eye(self.ns) - self.psd_jacobian(lam, U) @ (np.eye(self.ns) + c_it * self.hessian(sol))
            try:
                dG = symmetrize((Bs @ np.linalg.solve(J, -(Bs.T @ F.ravel()))).reshape(p, p))
            except np.linalg.LinAlgError:
                return Gam, sol, it, at_tol
            alpha, step = 1.0, None
            while alpha >= NEWTON_MIN_STEP:
                trial = Gam + alpha * dG
                sol_t = self.minimizer(trial)
                if sol_t is not None:
                    r_t = float(np.linalg.norm(self.natural_map(trial, sol_t[2], c_it)[0]))
                    if r_t < (1.0 - 1e-4 * alpha) * rn:
                        step = (trial, sol_t)
                        break
                alpha *= 0.5
            if step is None:
                return Gam, sol, it, at_tol
            Gam, sol = step
        return Gam, sol, n_iter, False

    def barrier_start(self, Gam0):
        r"""Where the barrier phase starts: ``Gamma_0 + t I`` with ``t =
        1e-2 ||Gamma_0||_2``, or ``t = 1e-3 median(b) mean(eig A)`` when
        ``Gamma_0 = 0`` (strictly inside ``Gamma > 0``)."""
        g_norm = _sym_norm2(Gam0)
        t = 1e-2 * g_norm if g_norm > 0 else 1e-3 * float(np.median(self.b) * np.mean(self.a))
        return Gam0 + t * self.eye

    def barrier(self, Gam, sol, *, max_iter=None):
        r"""The central path of ``psi_mu = phi + mu log det Gamma`` from
        ``Gam > 0``; returns ``(Gam, sol, mu, iterations)``.

        ``mu`` starts at ``BARRIER_MU0 ||Gamma||_2`` and ends at
        ``BARRIER_END`` times that.  Step ``it`` (at most ``max_iter``,
        default ``BARRIER_MAX_ITER``): the gradient ``g = N N^T - I + mu
        Gamma^{-1}`` and the Newton step ``s = (mu Gamma^{-1} kron
        Gamma^{-1} - H)^{-1} g`` (:meth:`kron_sym`, :meth:`hessian`), the
        decrement ``delta = g . s``; the point is centred when ``delta <=
        mu / 2``, and returned when also ``mu <= mu_end``.  The line search
        starts at ``alpha = min(1, 0.99 / -l)`` for ``l < 0`` the least
        eigenvalue of ``Gamma^{-1/2} dG Gamma^{-1/2}`` (0.99 of the step to
        the boundary of ``Gamma > 0``; ``alpha = 1`` when ``l >= 0``) and
        halves it (down to ``NEWTON_MIN_STEP ** 2``) until ``Gamma + alpha
        dG > 0`` has a :meth:`minimizer` and ``psi_mu`` increases by at
        least ``1e-4 alpha delta`` (Armijo).  After a step from a centred
        point ``mu`` shrinks by ``BARRIER_SHRINK``.  No step or a singular
        system: the point so far."""
        if max_iter is None:
            max_iter = BARRIER_MAX_ITER
        Bs, p = self.Bs, self.p
        mu = BARRIER_MU0 * _sym_norm2(Gam)
        mu_end = BARRIER_END * mu
        psi = self.psi(sol[2], np.linalg.eigvalsh(Gam), mu)
        for it in range(1, max_iter + 1):
            w, U = np.linalg.eigh(Gam)
            Gi = (U / w) @ U.T
            Nu = sol[2]
            grad = Bs.T @ (Nu @ Nu.T - self.eye + mu * Gi).ravel()
            try:
                step = np.linalg.solve(mu * self.kron_sym(Gi) - self.hessian(sol), grad)
            except np.linalg.LinAlgError:
                return Gam, sol, mu, it
            decrement = float(grad @ step)  # the Newton decrement squared of psi
            centred = decrement <= 0.5 * mu  # ... of the self-concordant psi / mu
            if centred and mu <= mu_end:
                return Gam, sol, mu, it
            dG = symmetrize((Bs @ step).reshape(p, p))
            # Start the line search at 0.99 of the step to the boundary of
            # Gamma > 0 (after mu shrinks, the full step would send the
            # small multipliers of the inactive directions negative).
            Gh = (U / np.sqrt(w)) @ U.T
            lo = float(np.linalg.eigvalsh(symmetrize(Gh @ dG @ Gh))[0])
            alpha, moved = (min(1.0, 0.99 / -lo) if lo < 0 else 1.0), False
            while alpha >= NEWTON_MIN_STEP ** 2:
                trial = Gam + alpha * dG
                w_t = np.linalg.eigvalsh(trial)
                sol_t = self.minimizer(trial) if w_t[0] > 0 else None
                if sol_t is not None:
                    psi_t = self.psi(sol_t[2], w_t, mu)
                    if psi_t >= psi + 1e-4 * alpha * decrement:
                        moved = True
                        break
                alpha *= 0.5
            if not moved:
                return Gam, sol, mu, it
            Gam, sol, psi = trial, sol_t, psi_t
            if centred:
                mu *= BARRIER_SHRINK
                psi = self.psi(sol[2], w_t, mu)
        return Gam, sol, mu, max_iter


def _dual_newton(A: np.ndarray, B: np.ndarray, G: np.ndarray, *, max_iter: int):
    r"""Maximize the dual of the projection in ``N`` (see the comment above)
    and return the primal point ``N(Gamma)``.

    For ``p = 1`` (``m2 = 1`` or ``r = 1``) the constraint is a Euclidean
    ball and the dual is the secular equation of a trust-region step,
    solved by :func:`_secular_newton`.  For ``p > 1`` (:class:`_DualNewton`):
    semismooth Newton on the natural map from :func:`_dual_start` (at most
    :data:`NATURAL_FIRST_ITER` steps); if that does not converge, the
    barrier phase from the same start, moved inside (at most
    :data:`BARRIER_MAX_ITER` steps), and Newton on the natural map again
    (at most ``max_iter``, with the weight ``max(c0, ||Gamma||_2)``).
    The generalized Jacobian ``I - V (I + c H)`` (``V`` the Daleckii-Krein
    derivative of the PSD projection, ``H`` the Hessian of ``phi``) is
    nonsingular when ``phi`` is strictly concave, as the primal polish's
    is.

    The result is not trusted here: :func:`project` certifies it
    (:func:`_certify`) and falls back when the certificate fails.

    Returns ``(N, iterations, converged)``; ``converged`` means the natural
    map reached rounding level.
    """
    if A.shape[0] > B.shape[0]:
        N, its, ok = _dual_newton(B, A, G.T, max_iter=max_iter)
        return N.T, its, ok
    p = A.shape[0]
    if np.count_nonzero(B - np.diag(np.diagonal(B))) == 0:
        b, UB = np.diagonal(B).copy(), np.eye(B.shape[0])  # "gd": B = diag(q1)
    else:
        b, UB = _eigh(B)
    Gt = G @ UB
    if p == 1:
        n, its, ok = _secular_newton(float(A[0, 0]) * b, Gt[0], max_iter=max_iter)
        return (n @ UB.T)[None, :], its, ok
    dual = _DualNewton(A, b, Gt)
    Gam0 = _dual_start(A, b, Gt, dual.sol0[2])
    # Newton on the natural map from the start converges in about ten steps
    # on well-conditioned metrics; when it does not, the barrier phase
    # brings Gamma close enough for it to converge.
    Gam, sol, its, ok = dual.natural(Gam0, dual.minimizer(Gam0), NATURAL_FIRST_ITER)
    if ok:
        return sol[2] @ UB.T, its, True
    Gam = dual.barrier_start(Gam0)
    Gam, sol, _, its_b = dual.barrier(Gam, dual.minimizer(Gam))
    Gam, sol, its_n, ok = dual.natural(Gam, sol, max_iter, c=max(dual.c0, _sym_norm2(Gam)))
    return sol[2] @ UB.T, its + its_b + its_n, ok


def _sym_norm2(X: np.ndarray) -> float:
    """``||X||_2`` of a symmetric ``X``: its largest ``|eigenvalue|``."""
    w = np.linalg.eigvalsh(X)
    return float(max(-w[0], w[-1]))


def _dual_start(A: np.ndarray, b: np.ndarray, Gt: np.ndarray, N0: np.ndarray) -> np.ndarray:
    """A first multiplier: ``Gamma_0 = U diag(gamma) U^T`` with ``U`` the
    eigenvectors of ``N0 N0^T`` (``N0 = N(0)``, the unconstrained minimizer)
    and ``gamma_i`` the root of the secular equation of direction ``i`` alone,
    ``sum_j (u_i^T g_j)^2 / (a_i b_j + gamma)^2 = 1`` (``a_i = u_i^T A u_i``;
    ``gamma_i = 0`` for the directions already inside).  Exact when ``A``
    and ``B`` are multiples of ``I``; otherwise a start for the barrier
    phase, solved only to 1e-3 (a few vectorized Newton steps)."""
    s2, U0 = np.linalg.eigh(symmetrize(N0 @ N0.T))
    a = np.sum(U0 * (A @ U0), axis=0)
    g = U0.T @ Gt
    out = s2 > 1.0
    # Only the directions outside (n_i = N0's i-th component has ||n_i|| > 1,
    # so the Newton denominators are positive); the others keep gamma_i = 0
    # (a direction with g_i = 0 would make the step 0 / 0).
    k = a[out, None] * b[None, :]
    g_out = g[out]
    gam_out = np.zeros(k.shape[0])
    for _ in range(30):
        n = g_out / (k + gam_out[:, None])
        nn = np.sqrt(np.sum(n * n, axis=1))
        step = nn * nn * (nn - 1.0) / np.sum(n * n / (k + gam_out[:, None]), axis=1)
        gam_out = gam_out + step
        if np.all(np.abs(step) <= 1e-3 * gam_out):
            break
    gam = np.zeros(a.size)
    gam[out] = gam_out
    return symmetrize((U0 * gam) @ U0.T)


def _secular_newton(k: np.ndarray, g: np.ndarray, *, max_iter: int):
    r"""``min sum_j k_j n_j^2 - 2 g_j n_j`` over ``||n|| <= 1`` (``k > 0``).

    The minimizer is ``n_j = g_j / (k_j + gamma)`` with the ``gamma >= 0``
    at which ``||n|| = 1`` (``gamma = 0`` if ``||n(0)|| <= 1``).  Newton on
    ``psi(gamma) = 1/||n(gamma)|| - 1``, which is concave and increasing
    (More & Sorensen 1983, trust-region steps), converges monotonically and
    quadratically from ``gamma = 0``:
    ``gamma <- gamma + ||n||^2 (||n|| - 1) / sum_j n_j^2 / (k_j + gamma)``.

    Returns ``(n, iterations, converged)``.
    """
    gamma = 0.0
    n = g / k
    nn = float(np.sqrt(n @ n))
    if nn <= 1.0:
        return n, 0, True
    for it in range(1, max_iter + 1):
        step = nn * nn * (nn - 1.0) / float(n @ (n / (k + gamma)))
        gamma = gamma + step
        n = g / (k + gamma)
        nn = float(np.sqrt(n @ n))
        # Also stop when gamma no longer moves: then ||n|| is 1 to the
        # rounding of its own computation.
        if abs(nn - 1.0) <= POLISH_STOP_ULPS * _EPS or abs(step) <= POLISH_STOP_ULPS * _EPS * gamma:
            return n, it, True
    return n, max_iter, False


# ---------------------------------------------------------------------------
# The projection
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ProjectionResult:
    r"""A projection onto ``Omega`` with its certificate.

    Attributes
    ----------
    L : ndarray, shape (m2, d)
        The projection; in ``Omega`` exactly (``omega_margin(L) >= 0`` as
        computed).  When ``L~`` is already in ``Omega`` it is ``L~``
        unchanged.
    active : bool
        Whether ``L~`` was outside ``Omega`` (the constraint is active).
    kind : str
        ``"gd"``, ``"ng"`` or ``"gn"``.
    status : str
        The solver's status (``"optimal"``), or ``"inactive"``.  When no
        SDP solver runs for an active projection -- the dual Newton's point
        was certified (``method="newton"``), or ``Q = zeta I`` up to
        rounding so that ``Omega = {0}`` -- it is ``"optimal"`` with
        ``solver = ""``.
    objective : float
        ``f(L)``.
    dual_bound : float
        ``g(Z)``, a lower bound on the optimal value.
    gap, relative_gap : float
        ``f(L) - g(Z)`` and ``gap / f(0)`` (see :class:`ProjectionCertificate`).
    Z : ndarray or None
        The dual matrix, shape (d + m2, d + m2); ``None`` when inactive.
        It is the better (larger ``g``) of the one built from the fitted
        ``Lam`` and (after an SDP solve) the solver's multiplier clipped to
        PSD, each evaluated by :func:`dual_objective` here, never by the
        solver.
    Lam : ndarray or None
        The multiplier of ``Q - zeta I - L^T Rv L >= 0``, shape (d, d).
    kkt_residual : float
        :func:`kkt_residual` of ``(L, Lam)``.
    polished : bool
        Whether ``L`` is a Newton point (the dual Newton's, or the polish
        of the SDP solution) rather than the SDP's interior point.
    solver : str
        E.g. ``"CLARABEL 0.11.1"``; ``""`` when no SDP solver ran.
    solve_time : float
        Wall-clock seconds of the SDP solve (0 when none ran).
    converged : bool
        ``relative_gap <= GAP_RTOL`` and the polish, if asked for, reached
        rounding level.
    polish_iterations : int
        Iterations of the Newton method that produced ``L`` (the dual
        Newton, or the polish of the SDP solution); 0 if none ran.
    method : str
        Which path produced ``L``: ``"newton"`` (the dual Newton from
        ``L~``, certified; no SDP), ``"sdp+newton"`` (the SDP, then the
        polish), ``"sdp"`` (the SDP's point: ``polish=False``, or the
        polished point was worse), or ``""`` (nothing to solve: inactive,
        or ``Omega = {0}``).
    message : str
        ``""`` when the first candidate was certified; else what failed
        (the dual Newton point's certificate) and what was done instead
        (its polish, the SDP).
    """

    L: np.ndarray
    active: bool
    kind: str
    status: str
    objective: float
    dual_bound: float
    gap: float
    relative_gap: float
    Z: np.ndarray | None
    Lam: np.ndarray | None
    kkt_residual: float
    polished: bool
    solver: str
    solve_time: float
    converged: bool
    polish_iterations: int = 0
    method: str = ""
    message: str = ""

    @property
    def residual(self) -> float:
        """Alias of :attr:`kkt_residual`."""
        return self.kkt_residual


#: The values of ``project(method=...)``.
METHODS = ("auto", "sdp")


def project(
    game: ZeroSumLQGame,
    L_tilde: Any,
    *,
    zeta: float,
    kind: Literal["gd", "ng", "gn"] = "gd",
    Sigma: Any = None,
    W: Any = None,
    polish: bool = True,
    method: Literal["auto", "sdp"] = "auto",
) -> ProjectionResult:
    r"""Project ``L~`` onto ``Omega`` (``equ:def_proj_GD``, ``_NG``, ``_GN``).

    .. math::

        P(\tilde L) = \arg\min_{Q - L^T R^v L \succeq \zeta I}
            \operatorname{tr}\big(M (L - \tilde L) S (L - \tilde L)^T\big)

    with ``(M, S) = (I, I)`` (``"gd"``), ``(I, Sigma)`` (``"ng"``) or
    ``(W, Sigma)`` (``"gn"``).  By default Newton on the dual
    (:func:`_dual_newton`, from ``L~`` itself) gives the projection to
    rounding level and the independent certificate (:func:`certify`) is
    computed for it; only if that certificate fails (relative gap above
    ``GAP_RTOL`` or KKT residual above ``NEWTON_KKT_RTOL``) is the SDP
    (Clarabel) solved and its solution polished, as with ``method="sdp"``.
    The result says which path ran (``method``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Q``, ``Rv`` define ``Omega``).
    L_tilde : array_like, shape (m2, d)
        The point to project (e.g. ``L + eta * grad``).
    zeta : float
        ``0 < zeta <= lambda_min(Q)``; see :func:`default_zeta`.
    kind : {"gd", "ng", "gn"}, default "gd"
        Which projection.
    Sigma : array_like, shape (d, d), or None, default None
        ``Sigma_{K(L),L}``; required for ``"ng"`` and ``"gn"``, ignored by
        ``"gd"``.  Symmetric positive definite.
    W : array_like, shape (m2, m2), or None, default None
        ``W_L`` (``eq:define_wll``); required for ``"gn"``, ignored
        otherwise.  Symmetric positive definite.
    polish : bool, default True
        Polish the SDP solution (without it ``L`` is accurate to about
        1e-6).  ``polish=False`` asks for the SDP's own point, so it
        implies ``method="sdp"``.
    method : {"auto", "sdp"}, default "auto"
        ``"auto"``: the certified dual Newton, the SDP as its fallback;
        ``"sdp"``: always the SDP (then the polish), e.g. to cross-check.

    Returns
    -------
    ProjectionResult
        If ``L~`` is in ``Omega``: ``L~`` unchanged, ``active=False``,
        ``status="inactive"``, gap 0, and nothing is solved.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``L_tilde`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        Unknown ``kind`` or ``method``; ``polish`` not a bool; ``Sigma`` or
        ``W`` missing or not symmetric positive definite of the right
        shape; ``zeta <= 0`` or ``zeta > lambda_min(Q)`` (``Omega`` empty).
    ProjectionError
        The SDP solver status is not optimal (e.g. ``optimal_inaccurate``),
        or the result fails its optimality check
        (``relative_gap > REJECT_RTOL``).

    Examples
    --------
    >>> import numpy as np
    >>> from lqverify import paper_case
    >>> g = paper_case(1)                       # Q = I, Rv = 1
    >>> res = project(g, [[2.0, 0.0, 0.0]], zeta=0.75)
    >>> bool(np.allclose(res.L, [[0.5, 0.0, 0.0]], rtol=0, atol=1e-12)), res.converged
    (True, True)
    >>> res.method, res.kkt_residual <= 1e-12
    ('newton', True)
    """
    require_no_cross_term(game, "project()")
    L_tilde = validate_gain(game, L_tilde, "L")
    zeta = _check_zeta(game, zeta)
    M, S = _weights(game, kind, Sigma, W)
    check_bool("polish", polish)
    check_choice("method", method, METHODS)
    if _margin(game.Q, game.Rv, L_tilde, zeta) >= 0.0:
        return ProjectionResult(
            L=L_tilde, active=False, kind=kind, status="inactive", objective=0.0,
            dual_bound=0.0, gap=0.0, relative_gap=0.0, Z=None, Lam=None,
            kkt_residual=0.0, polished=False, solver="", solve_time=0.0, converged=True,
        )
    prob = _problem(game, L_tilde, zeta, M, S)
    message = ""
    if prob.q1.size == 0:
        # Q = zeta I up to rounding: Omega = {0}, the projection needs no solver.
        L, margin = _into_omega(prob, np.zeros_like(L_tilde))
        cert = _certify(prob, L, None, margin)
        return _result(kind, L, cert, status="optimal", solver="", solve_time=0.0,
                       polished=False, its=0, polish_ok=True, method="")
    if method == "auto" and polish:
        N, its, _ = _dual_newton(*_quadratic(prob), max_iter=NEWTON_MAX_ITER)
        if np.all(np.isfinite(N)):
            L, margin = _into_omega(prob, _to_L(prob, _into_ball(N)), on_sphere=True)
            cert = _certify(prob, L, None, margin)
            # Accepted on its certificate alone (whatever the iteration's
            # own stopping test said), and only at the accuracy the polished
            # SDP solution has.
            if cert.relative_gap <= GAP_RTOL and cert.kkt_residual <= NEWTON_KKT_RTOL:
                return _result(kind, L, cert, status="optimal", solver="", solve_time=0.0,
                               polished=True, its=its, polish_ok=True, method="newton")
            message = (f"the dual Newton point failed its certificate (relative gap "
                       f"{cert.relative_gap:.3g}, KKT residual {cert.kkt_residual:.3g} after "
                       f"{its} iterations)")
            if cert.relative_gap <= REFINE_RTOL:
                # Close enough for the primal polish, which converges from
                # here as from the SDP's point; accepted as the SDP path's
                # result would be (rounding level, relative gap <= GAP_RTOL).
                L_pol, more, polish_ok = _polish(prob, L)
                L_pol, margin = _into_omega(prob, L_pol)
                cert = _certify(prob, L_pol, None, margin)
                if polish_ok and cert.relative_gap <= GAP_RTOL:
                    return _result(kind, L_pol, cert, status="optimal", solver="",
                                   solve_time=0.0, polished=True, its=its + more,
                                   polish_ok=True, method="newton",
                                   message=message + "; polished")
                message += (f"; its polish did not certify either (relative gap "
                            f"{cert.relative_gap:.3g})")
        else:
            message = "the dual Newton point is not finite"
        message += "; the SDP was solved"
    return _project_sdp(prob, kind, polish, message)


def _project_sdp(prob: _Problem, kind: str, polish: bool, message: str) -> ProjectionResult:
    """The SDP path of :func:`project`: solve, polish, certify."""
    # Imported here so that the rest of this module (omega_margin, certify,
    # the Newton path) does not pay for importing cvxpy.
    from . import _projection_sdp

    L_tilde, M, S = prob.L_tilde, prob.M, prob.S
    sdp = _projection_sdp.solve_projection_sdp(
        prob.q1, prob.V1, prob.Rv_inv, prob.M_half, prob.S_half, L_tilde, scale=prob.f0
    )
    status, solver, elapsed, sdp_Z = sdp.status, sdp.solver, sdp.solve_time, sdp.Z
    if status != _projection_sdp.OPTIMAL or sdp.L is None or not np.all(np.isfinite(sdp.L)):
        tried = ", ".join(map(repr, sdp.attempts or (status,)))
        raise ProjectionError(
            f"the {kind!r} projection SDP was not solved reliably: {sdp.solver} returned "
            f"status {status!r} (attempts: {tried}; only {_projection_sdp.OPTIMAL!r} "
            "is accepted)"
        )
    L, margin = _into_omega(prob, sdp.L)
    polished, its, polish_ok = False, 0, True
    if polish:
        L_pol, its, polish_ok = _polish(prob, sdp.L)
        L_pol, margin_pol = _into_omega(prob, L_pol)
        f_pol, f_sdp = _f(M, S, L_pol - L_tilde), _f(M, S, L - L_tilde)
        # "Not worse" up to the rounding of f itself: at the optimum the
        # SDP's point can tie with the polished one in f while being
        # 1e-6 away from it in L.
        if f_pol - f_sdp <= OBJECTIVE_ULPS * L.size * _EPS * max(f_pol, f_sdp):
            L, margin, polished = L_pol, margin_pol, True
    cert = _certify(prob, L, sdp_Z, margin)
    return _result(kind, L, cert, status=status, solver=solver, solve_time=elapsed,
                   polished=polished, its=its, polish_ok=polish_ok,
                   method="sdp+newton" if polished else "sdp", message=message)


def _result(kind: str, L: np.ndarray, cert: ProjectionCertificate, *,
            status: str, solver: str, solve_time: float, polished: bool, its: int,
            polish_ok: bool, method: str, message: str = "") -> ProjectionResult:
    if not cert.relative_gap <= REJECT_RTOL:
        raise ProjectionError(
            f"the {kind!r} projection fails its optimality check: relative duality gap "
            f"{cert.relative_gap:.3g} > {REJECT_RTOL:g} (KKT residual {cert.kkt_residual:.3g}, "
            f"solver status {status!r})"
        )
    return ProjectionResult(
        L=L, active=True, kind=kind, status=status, objective=cert.objective,
        dual_bound=cert.dual_bound, gap=cert.gap, relative_gap=cert.relative_gap,
        Z=cert.Z, Lam=cert.Lam, kkt_residual=cert.kkt_residual, polished=polished,
        solver=solver, solve_time=solve_time,
        converged=bool(cert.relative_gap <= GAP_RTOL and polish_ok),
        polish_iterations=its, method=method, message=message,
    )
