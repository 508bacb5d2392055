r"""Model-free (zeroth-order) nested-gradient methods (the paper's ``sec:append_alg``).

The algorithms see the game only through simulated trajectories: a policy
pair ``(K, L)`` is rolled out from random initial states and the observed
costs and states are returned.  From these,

* :func:`estimate_gradient_K` -- ``Est(K; L)`` (Algorithm 1,
  ``alg:est_grad_corre``) -- estimates ``nabla_K C(K, L)`` by perturbing ``K``
  on a sphere and ``Sigma_{K,L}`` by averaging ``x_t x_t^T``;
* :func:`model_free_inner` -- ``Inner-NG(L)`` (Algorithm 2,
  ``alg:model_free_inner_NPG``) -- runs ``K <- K - alpha g`` (``pg``) or
  ``K <- K - alpha g Sigma^{-1}`` (``npg``) on the estimates;
* :func:`estimate_nested_gradient_L` -- the estimate inside Algorithm 3
  (``alg:model_free_outer_NPG``) -- perturbs ``L`` on a sphere, finds each
  perturbed ``L_i``'s ``K(L_i)`` with the model-free inner loop and rolls out
  the resulting pairs;
* :func:`model_free_nested` -- Outer-NG (Algorithm 3) -- runs
  ``L <- P_Omega[L + eta g]`` (``pg``) or ``L <- P_Omega[L + eta g Sigma^{-1}]``
  (``npg``) on those estimates.

The zeroth-order estimate
(Fazel et al. 2018; Flaxman et al. 2005) is, with ``U_i`` uniform on the
Frobenius sphere ``||U||_F = r`` in ``R^{m x d}`` and ``d~ = m d``,

.. math::

    \text{paper (one-point):}\quad
    \hat g = \frac{1}{n}\sum_{i=1}^n \frac{\tilde d}{r^2}\,\hat C(K + U_i)\,U_i,
    \qquad
    \text{two-point:}\quad
    \hat g = \frac{1}{n}\sum_{i=1}^n \frac{\tilde d}{2 r^2}
             \big(\hat C(K + U_i) - \hat C(K - U_i)\big)\,U_i .

Both have expectation ``nabla C_r(K)``, the gradient of the ball-smoothed
cost ``C_r(K) = E_{||W||_F <= 1} C(K + r W)``, which differs from
``nabla C(K)`` by ``O(r^2)``; the one-point estimate has a standard
deviation of order ``d~ C(K) / (r sqrt(n))`` (it does not vanish where the
gradient does), the two-point one of order ``sqrt(d~ / n) ||nabla C||`` plus
the initial-state noise, which is why the algorithms default to it.  The two
rollouts of a two-point pair start from the same ``x0`` (common random
numbers), so the initial-state noise largely cancels in the difference.

Initial states ``x0 ~ D`` are Gaussian, ``x0 = chol(Sigma0) z`` with
``z ~ N(0, I)``, so ``E[x0 x0^T] = Sigma0`` and the cost ``C(K, L) =
tr(P_{K,L} Sigma0)`` is the expected infinite-horizon cost under ``D``.

Model knowledge.  The algorithms never use ``P``, ``Sigma`` or gradients of
the model.  They use the model in three documented places only: (1) the
simulator itself (it plays the environment); (2) a *safety check*
:func:`lqverify.policy.is_stabilizing` on each new iterate, so that a step
that leaves the stabilizing set stops the run rather than diverging
(a practitioner would watch for exploding trajectories instead); (3) the
projection onto ``Omega`` (``projection=True``), which, as in the paper,
needs ``Q`` and ``Rv``.  The default initial pair and the ``history`` /
distance diagnostics of :func:`model_free_nested` are computed from the
model, for reporting only.

See ``docs/model_free.md`` for the measured accuracy and run times.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._diagnostics import records_warnings
from ..errors import InnerProblemError, InvalidOptionError, NotStabilizingError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..generators import as_generator
from ..policy import cost as exact_cost
from ..policy import evaluate, is_stabilizing, validate_policy
from ..riccati import GameSolution, solve_inner
from ..validation import check_bool, check_choice, check_int, check_real, omega_margin
from ._runner import Callback, Recorder, exact_solution, initial_pair, omega_start
from .records import RunResult

__all__ = [
    "ESTIMATORS",
    "MODEL_FREE_UPDATES",
    "DEFAULT_ALPHA",
    "DEFAULT_ETA",
    "GradientEstimate",
    "ModelFreeInnerRun",
    "sample_initial_states",
    "simulate",
    "estimate_gradient_K",
    "estimate_nested_gradient_L",
    "model_free_inner",
    "model_free_nested",
]

#: ``"paper"``: the one-point estimate of Algorithms 1 and 3;
#: ``"two-point"``: the antithetic estimate with ``C(K + U) - C(K - U)``.
ESTIMATORS = ("paper", "two-point")

#: Only the gradient and natural-gradient updates have model-free versions
#: (the Gauss-Newton one needs ``Ru + B^T P B``; paper, ``sec:algorithms``).
MODEL_FREE_UPDATES = ("pg", "npg")

#: Default inner step sizes.  The model-free loop cannot compute the exact
#: defaults of :func:`lqverify.algorithms.inner.default_alpha`
#: (``1 / (2 ||Ru + B^T P B||)``, and that over ``||Sigma||`` for ``pg``),
#: so these are fixed numbers, sized for the paper's Section 6 games (where
#: ``||Ru + B^T P B|| ~ 1.9`` and ``Sigma`` has eigenvalues from 0.03 to
#: 0.7).  ``pg``: 0.3, below the exact default 0.38.  ``npg``: 0.1, under
#: half the exact 0.26: the estimate ``g Sigma_hat^{-1}`` amplifies the
#: (isotropic) sampling noise of ``g`` by up to ``cond(Sigma) ~ 22``, and the
#: smaller step averages it over iterations.  Measured on 40 random starts
#: of Case 1 with 80 samples per estimate: 7 of 40 runs left the
#: stabilizing set at 0.25, none at 0.1.  Other games need their own
#: ``alpha``.
DEFAULT_ALPHA = {"pg": 0.3, "npg": 0.1}

#: Default outer step sizes, likewise fixed: ``npg`` at ``1 / (4 ||W_L||)``
#: with ``||W_L|| ~ 1`` on the paper's games (the exact default of
#: :func:`lqverify.algorithms.nested.default_eta_nested`), ``pg`` at that
#: over ``||Sigma|| ~ 0.7``.
DEFAULT_ETA = {"pg": 0.35, "npg": 0.25}


# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------


def _check_estimator(estimator: Any) -> str:
    return check_choice("estimator", estimator, ESTIMATORS)


def _check_update(update: Any) -> str:
    return check_choice("update", update, MODEL_FREE_UPDATES)


def _check_sampling(n_samples: Any, horizon: Any, radius: Any) -> None:
    check_int("n_samples", n_samples)
    check_int("horizon", horizon)
    check_real("radius", radius, gt=0.0)


def _rng(name: str, value: Any) -> np.random.Generator:
    try:
        return as_generator(value)
    except InvalidOptionError:
        raise InvalidOptionError(
            f"{name} must be an int seed or a numpy Generator; got {value!r}"
        ) from None


# ---------------------------------------------------------------------------
# The simulator
# ---------------------------------------------------------------------------


def sample_initial_states(game: ZeroSumLQGame, n: int, *, seed: Any) -> np.ndarray:
    r"""``n`` initial states from ``D = N(0, Sigma0)``, shape ``(n, d)``.

    ``x0 = chol(Sigma0) z`` with ``z ~ N(0, I_d)``, so ``E[x0 x0^T] =
    Sigma0`` (the paper needs only this second moment of ``D``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (its ``Sigma0``).
    n : int
        Number of states, ``>= 1``.
    seed : int or numpy.random.Generator, keyword-only
        The source of randomness (an int seeds a new generator).

    Returns
    -------
    ndarray, shape (n, d)
        One initial state per row.

    Raises
    ------
    InvalidOptionError
        ``n`` is not a positive integer, or ``seed`` is neither a seed nor
        a generator.
    """
    check_int("n", n)
    rng = _rng("seed", seed)
    return _draw_x0(game, rng, (n,))


def _draw_x0(game: ZeroSumLQGame, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    Lc = np.linalg.cholesky(game.Sigma0)
    return rng.standard_normal(shape + (game.d,)) @ Lc.T


def _sphere(rng: np.random.Generator, shape: tuple[int, ...], radius: float) -> np.ndarray:
    """Matrices uniform on the Frobenius sphere of ``radius``; ``shape`` is
    ``batch + (rows, cols)``."""
    G = rng.standard_normal(shape)
    norms = np.sqrt(np.sum(G**2, axis=(-2, -1), keepdims=True))
    return radius * G / norms


#: Rollouts are simulated in chunks of trajectories of at most this many
#: stored numbers, about 32 MB.
_CHUNK_FLOATS = 1 << 22

#: Within a chunk, states are kept for blocks of time steps of about this many
#: numbers (512 kB, half an L2 cache), so that a block is still in cache when
#: its costs and ``x x^T`` sums are taken.  Storing the whole horizon instead
#: (10 MB at ``d = 30``, ``N = 400``, ``horizon = 100``) and reading it back
#: from memory made the rollout 1.5 times as slow there (1.2 at ``d = 10``).
_BLOCK_FLOATS = 1 << 16


def _chunks(N: int, groups: int, per_trajectory: int) -> list[tuple[int, int]]:
    """Chunk bounds ``[lo, hi)`` of the ``N`` trajectories, each at most
    ``_CHUNK_FLOATS // per_trajectory`` long, that either hold whole groups
    or lie inside one group (so a chunk adds to whole rows of ``S``)."""
    size = N // groups
    cap = max(1, _CHUNK_FLOATS // per_trajectory)
    if size <= cap:
        step = (cap // size) * size
        return [(lo, min(N, lo + step)) for lo in range(0, N, step)]
    return [(lo, min(g * size + size, lo + cap))
            for g in range(groups) for lo in range(g * size, g * size + size, cap)]


def _rollout(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, x0: np.ndarray,
             horizon: int, groups: int = 1) -> tuple[np.ndarray, np.ndarray]:
    r"""Simulate ``N`` trajectories for ``t = 0 .. horizon - 1``.

    ``K`` is ``(m1, d)`` (shared) or ``(N, m1, d)``, likewise ``L``;
    ``x0`` is ``(N, d)``.  Trajectory ``n`` plays ``u = -K_n x``,
    ``v = -L_n x``, i.e. ``x_{t+1} = (A - B K_n - C L_n) x_t``.  Returns the
    per-trajectory cost sums ``sum_t c_t`` (shape ``(N,)``) and, with the
    trajectories split into ``groups`` consecutive equal blocks, each
    block's sum over trajectories and times of ``x_t x_t^T`` (shape
    ``(groups, d, d)``).

    A shared gain is folded into one dense matrix, ``A_s = A - B K`` (and/or
    ``- C L``) and ``Q_s = Q + K^T Ru K`` (and/or ``- L^T Rv L``); a
    per-trajectory gain ``F_n`` (the stack of the per-trajectory ``K_n``,
    ``L_n``, with inputs ``G`` among ``B``, ``C``) enters through its
    inputs ``w_n = F_n x`` (``m`` numbers, not ``d``), so one step of all
    trajectories is one batched contraction for the ``w`` and one matrix
    product

    .. math::

        x_{t+1} = \begin{bmatrix} A_s & -G \end{bmatrix}
                  \begin{bmatrix} x_t \\ w_t \end{bmatrix},
        \qquad
        c_t = x_t^T Q_s x_t + w_t^T R w_t,

    with ``R`` block-diagonal from ``Ru`` and ``-Rv`` (the stage cost
    ``x^T Q x + u^T Ru u - v^T Rv v``, exactly).  States are stored as
    ``(time, d + m, N)`` (trajectories last, contiguous), and the costs and
    ``sum x x^T`` of each block of time steps are taken by matrix products
    while the block is in cache.
    """
    d, N = game.d, x0.shape[0]
    A_s, Q_s = game.A, game.Q
    F_parts, G_parts, R_parts = [], [], []
    for F, G, R in ((K, game.B, game.Ru), (L, game.C, -game.Rv)):
        if F.ndim == 2:
            A_s, Q_s = A_s - G @ F, Q_s + F.T @ R @ F
        else:
            F_parts.append(F)
            G_parts.append(G)
            R_parts.append(R)
    m = sum(F.shape[1] for F in F_parts)
    M = np.concatenate([A_s] + [-G for G in G_parts], axis=1)  # (d, d + m)
    if m:
        R_w = np.zeros((m, m))
        k = 0
        for R in R_parts:
            R_w[k:k + len(R), k:k + len(R)] = R
            k += len(R)
        # (m, d, N): trajectories last, like the states.
        F_w = np.concatenate(F_parts, axis=1).transpose(1, 2, 0)
    costs = np.zeros(N)
    S = np.zeros((groups, d, d))
    size = N // groups
    # An unstable perturbed policy can overflow over a long horizon; the
    # resulting inf/nan is detected by the callers, not warned about here.
    with np.errstate(over="ignore", invalid="ignore"):
        for lo, hi in _chunks(N, groups, 2 * (d + m)):
            n = hi - lo
            n_groups = max(1, n // size)
            g0 = lo // size
            block = int(min(horizon, max(1, _BLOCK_FLOATS // ((d + m) * n))))
            Z = np.empty((block + 1, d + m, n))
            Z[0, :d] = x0[lo:hi].T
            if m:
                F_c = np.ascontiguousarray(F_w[:, :, lo:hi])
            for t0 in range(0, horizon, block):
                nb = min(block, horizon - t0)
                for b in range(nb):
                    if m:
                        np.einsum("kjn,jn->kn", F_c, Z[b, :d], out=Z[b, d:])
                    np.matmul(M, Z[b], out=Z[b + 1, :d])
                X = Z[:nb, :d]
                costs[lo:hi] += np.einsum("tin,tin->n", np.matmul(Q_s, X), X)
                if m:
                    W = Z[:nb, d:]
                    costs[lo:hi] += np.einsum("tkn,tkn->n", np.matmul(R_w, W), W)
                # (nb, groups, d, size) is a view of the block, so the Gram
                # matrices (one per time and group, each a symmetric rank-k
                # product) are taken without copying it.
                Y = X.reshape(nb, d, n_groups, n // n_groups).transpose(0, 2, 1, 3)
                S[g0:g0 + n_groups] += np.sum(Y @ Y.transpose(0, 1, 3, 2), axis=0)
                Z[0, :d] = Z[nb, :d]
    return costs, S


def simulate(game: ZeroSumLQGame, K: Any, L: Any, *, x0: Any,
             horizon: int) -> tuple[float, np.ndarray]:
    r"""Roll out ``x_{t+1} = (A - B K - C L) x_t`` and return the empirical
    cost and state correlation.

    For each initial state,

    .. math::

        \hat C = \sum_{t=0}^{R-1} c_t, \quad
        c_t = x_t^T (Q + K^T R^u K - L^T R^v L) x_t, \qquad
        \hat\Sigma = \sum_{t=0}^{R-1} x_t x_t^T,

    averaged over the batch.  The sums start at ``t = 0``: the paper's
    ``Est`` (``alg:est_grad_corre``) writes ``t = 1 .. R``, but
    ``C(K, L) = tr(P_{K,L} Sigma0) = E sum_{t >= 0} c_t`` and
    ``Sigma_{K,L} = sum_{t >= 0} A_cl^t Sigma0 (A_cl^t)^T`` include the
    initial state, so with ``E[x0 x0^T] = Sigma0``

    .. math::

        E\hat C = \operatorname{tr}\big((P_{K,L} - (A_{cl}^R)^T P_{K,L} A_{cl}^R)\Sigma_0\big),
        \qquad
        E\hat\Sigma = \Sigma_{K,L} - A_{cl}^R \Sigma_{K,L} (A_{cl}^R)^T,

    unbiased up to a truncation error that decays like
    ``rho(A_cl)^{2R}``; summing ``t = 1 .. R`` instead would miss
    ``tr((Q + K^T Ru K - L^T Rv L) Sigma0)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (the simulator's dynamics and costs).
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).
    x0 : array_like, shape (d,) or (n, d)
        One initial state or a batch (simulated together, vectorized);
        keyword-only, required.
    horizon : int
        The rollout length ``R >= 1`` (states ``x_0 .. x_{R-1}``);
        keyword-only, required.

    Returns
    -------
    cost : float
        The batch mean of ``sum_t c_t`` (``inf`` or ``nan`` if a rollout
        overflowed).
    Sigma_hat : ndarray, shape (d, d)
        The batch mean of ``sum_t x_t x_t^T``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``horizon`` is not a positive integer, or ``x0`` is not a finite
        array of shape ``(d,)`` or ``(n, d)`` with ``n >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from lqverify import paper_case, solve_gare, cost
    >>> g = paper_case(1); s = solve_gare(g)
    >>> x0 = sample_initial_states(g, 20000, seed=0)
    >>> c, Sig = simulate(g, s.K, s.L, x0=x0, horizon=200)
    >>> bool(abs(c - cost(g, s.K, s.L)) < 0.05 * cost(g, s.K, s.L))
    True
    """
    require_no_cross_term(game, "simulate()")
    K, L = validate_policy(game, K, L)
    check_int("horizon", horizon)
    try:
        X = np.array(x0, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"x0 has non-numeric or ragged entries ({exc})") from None
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != game.d or X.shape[0] == 0:
        raise InvalidOptionError(
            f"x0 must have shape ({game.d},) or (n, {game.d}) with n >= 1; found "
            f"{np.shape(x0)}"
        )
    if not np.all(np.isfinite(X)):
        raise InvalidOptionError("x0 has a non-finite entry")
    costs, S = _rollout(game, K, L, X, horizon)
    n = X.shape[0]
    Sig = S[0] / n
    return float(np.mean(costs)), (Sig + Sig.T) / 2.0


# ---------------------------------------------------------------------------
# Algorithm 1: Est(K; L)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GradientEstimate:
    """A zeroth-order gradient estimate and the state-correlation estimate.

    Attributes
    ----------
    grad : ndarray, shape (m1, d) or (m2, d)
        The estimate of ``nabla_K C(K, L)`` (:func:`estimate_gradient_K`) or
        of the nested gradient ``nabla_L C~(L)``
        (:func:`estimate_nested_gradient_L`).
    Sigma : ndarray, shape (d, d)
        The estimate of ``Sigma_{K,L}`` (resp. ``Sigma_{K(L),L}``): the mean
        of ``sum_t x_t x_t^T`` over all the estimate's final rollouts.
    n_samples : int
        Number of perturbation directions ``U_i`` (resp. ``V_i``).
    horizon : int
        Rollout length ``R``.
    radius : float
        The smoothing radius ``r`` (``||U_i||_F = r``).
    estimator : str
        ``"paper"`` or ``"two-point"``.
    rollouts : int
        Trajectories simulated for this estimate (for the nested estimate,
        including every inner-loop rollout): the sample cost.
    """

    grad: np.ndarray
    Sigma: np.ndarray
    n_samples: int
    horizon: int
    radius: float
    estimator: str
    rollouts: int


def _zeroth_order(costs: np.ndarray, U: np.ndarray, estimator: str, radius: float) -> np.ndarray:
    """The gradient estimate from rollout costs.

    ``U`` is ``(G, n, m, d)``; ``costs`` is ``(G, n)`` for ``"paper"`` and
    ``(G, 2, n)`` (``+U`` then ``-U``) for ``"two-point"``.
    """
    dt = U.shape[-2] * U.shape[-1]
    if estimator == "paper":
        w = (dt / radius**2) * costs
    else:
        w = (dt / (2.0 * radius**2)) * (costs[:, 0] - costs[:, 1])
    return np.mean(w[..., None, None] * U, axis=1)


def _estimate_K_batch(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray,
                      rng: np.random.Generator, n_samples: int, horizon: int,
                      radius: float, estimator: str) -> tuple[np.ndarray, np.ndarray, int]:
    """``Est(K_j; L_j)`` for ``G`` pairs at once: ``K`` is ``(G, m1, d)``,
    ``L`` is ``(G, m2, d)``.  Returns gradients ``(G, m1, d)``, Sigma
    estimates ``(G, d, d)`` and the number of rollouts."""
    G, m1, d = K.shape
    n = n_samples
    U = _sphere(rng, (G, n, m1, d), radius)
    x0 = _draw_x0(game, rng, (G, n))
    if estimator == "paper":
        Kp = (K[:, None] + U).reshape(G * n, m1, d)
        X0 = x0.reshape(G * n, d)
        shape: tuple[int, ...] = (G, n)
    else:
        Kp = np.stack([K[:, None] + U, K[:, None] - U], axis=1).reshape(G * 2 * n, m1, d)
        X0 = np.broadcast_to(x0[:, None], (G, 2, n, d)).reshape(G * 2 * n, d)
        shape = (G, 2, n)
    # One pair's L is shared by all its rollouts, which _rollout then folds
    # into the dense step instead of applying it trajectory by trajectory.
    Lp = L[0] if G == 1 else np.repeat(L, Kp.shape[0] // G, axis=0)
    costs, S = _rollout(game, Kp, Lp, X0, horizon, groups=G)
    per_group = costs.size // G
    Sigma = S / per_group
    Sigma = (Sigma + Sigma.transpose(0, 2, 1)) / 2.0
    return _zeroth_order(costs.reshape(shape), U, estimator, radius), Sigma, costs.size


def estimate_gradient_K(game: ZeroSumLQGame, K: Any, L: Any, *, seed: Any,
                        n_samples: int = 200, horizon: int = 100, radius: float = 0.05,
                        estimator: str = "paper") -> GradientEstimate:
    r"""``Est(K; L)``: zeroth-order estimates of ``nabla_K C(K, L)`` and
    ``Sigma_{K,L}`` (Algorithm 1, ``alg:est_grad_corre``).

    For ``i = 1 .. n``: draw ``U_i`` uniform on ``{U in R^{m1 x d} :
    ||U||_F = r}`` and ``x0 ~ D`` (:func:`sample_initial_states`), roll out
    ``(K + U_i, L)`` for ``R`` steps (:func:`simulate`, sums over
    ``t = 0 .. R-1``) and collect ``C_i``, ``Sigma_i``.  Then, with
    ``d~ = m1 d``,

    .. math::

        \widehat{\nabla_K C} = \frac1n\sum_i \frac{\tilde d}{r^2} C_i U_i
        \quad(\texttt{"paper"}), \qquad
        \widehat{\nabla_K C} = \frac1n\sum_i \frac{\tilde d}{2r^2}
            (C_i^+ - C_i^-) U_i \quad(\texttt{"two-point"}),

    where ``C_i^±`` come from ``(K ± U_i, L)`` started at the same ``x0``;
    ``Sigma_hat`` is the mean of all ``Sigma_i``.  Both estimates are
    unbiased for the gradient of the smoothed cost ``C_r`` (``O(r^2)`` from
    ``nabla C``; up to the truncation error of :func:`simulate`).  The
    one-point estimate is the paper's; its standard deviation per entry is
    about ``sqrt(d~) C(K, L) / (r sqrt(n))``, so it needs ``n`` in the
    hundreds of thousands for a usable gradient.  The two-point one has
    relative error about ``sqrt(d~ / n)`` and is what the algorithms use by
    default.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (the simulator's dynamics and costs).
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).
    seed : int or numpy.random.Generator, keyword-only
        All sampling (``U_i`` and ``x0``) draws from it; an int seeds a new
        generator.  Required: repeated calls with one int draw the same
        samples, so pass a Generator to get fresh ones.
    n_samples : int, default 200
        ``m``, the number of perturbations (``"two-point"`` simulates
        ``2 m`` trajectories).
    horizon : int, default 100
        ``R``.  On the paper's games ``rho(A_cl) ~ 0.95``, so the
        truncation error ``rho^{2R}`` is about ``3e-5`` at ``R = 100``.
    radius : float, default 0.05
        ``r``; ``K ± U`` should stay stabilizing (the paper's requirement on
        ``r``), which is not checked here.
    estimator : {"paper", "two-point"}, default "paper"
        The one-point estimate of the paper or the two-point one.

    Returns
    -------
    GradientEstimate
        ``grad`` estimates ``nabla_K C(K, L)``, ``Sigma`` estimates
        ``Sigma_{K,L}``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        ``n_samples`` or ``horizon`` not a positive integer, ``radius`` not
        positive, unknown ``estimator``, or ``rng`` neither a seed nor a
        generator.

    Examples
    --------
    >>> import numpy as np
    >>> from lqverify import paper_case, solve_gare, evaluate
    >>> g = paper_case(1); s = solve_gare(g)
    >>> K = s.K + np.array([[0.0, 0.3, -0.2]])
    >>> est = estimate_gradient_K(g, K, s.L, seed=0, n_samples=10000, estimator="two-point")
    >>> exact = evaluate(g, K, s.L).grad_K
    >>> bool(np.linalg.norm(est.grad - exact) < 0.1 * np.linalg.norm(exact))
    True
    """
    require_no_cross_term(game, "estimate_gradient_K()")
    K, L = validate_policy(game, K, L)
    _check_sampling(n_samples, horizon, radius)
    estimator = _check_estimator(estimator)
    rng = _rng("seed", seed)
    grad, Sigma, used = _estimate_K_batch(game, K[None], L[None], rng, int(n_samples),
                                          int(horizon), float(radius), estimator)
    return GradientEstimate(grad=grad[0], Sigma=Sigma[0], n_samples=int(n_samples),
                            horizon=int(horizon), radius=float(radius), estimator=estimator,
                            rollouts=used)


# ---------------------------------------------------------------------------
# Algorithm 2: Inner-NG(L)
# ---------------------------------------------------------------------------


def _stabilizing(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray) -> np.ndarray:
    """The safety check for a batch of pairs: the test of
    :func:`lqverify.policy.is_stabilizing`, ``rho(A - B K_j - C L_j) < 1``,
    evaluated for all ``j`` with one batched eigenvalue call."""
    if K.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    A_cl = game.A - game.B @ K - game.C @ L
    return np.max(np.abs(np.linalg.eigvals(A_cl)), axis=-1) < 1.0


def _natural(grad: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """``grad Sigma^{-1}`` for a batch (``Sigma`` symmetric)."""
    return np.linalg.solve(Sigma, grad.transpose(0, 2, 1)).transpose(0, 2, 1)


def _inner_batch(game: ZeroSumLQGame, L: np.ndarray, K: np.ndarray, *,
                 rng: np.random.Generator, update: str, alpha: float, iterations: int,
                 n_samples: int, horizon: int, radius: float, estimator: str,
                 trace: list[np.ndarray] | None = None):
    """Algorithm 2 for ``G`` independent inner problems at once.

    ``L`` is ``(G, m2, d)``, ``K`` the stabilizing starts ``(G, m1, d)``.
    A member whose update is non-finite or not stabilizing is frozen at its
    last good ``K`` (its ``stopped`` entry records the step that failed).
    Returns ``(K, stopped, rollouts)``; ``stopped[j] = -1`` for a member that
    ran all iterations.
    """
    K = K.copy()
    G = K.shape[0]
    stopped = np.full(G, -1)
    used = 0
    for tau in range(iterations):
        idx = np.flatnonzero(stopped < 0)
        if idx.size == 0:
            break
        grad, Sigma, n = _estimate_K_batch(game, K[idx], L[idx], rng, n_samples, horizon,
                                           radius, estimator)
        used += n
        with np.errstate(all="ignore"):
            step = grad if update == "pg" else _natural(grad, Sigma)
            K_new = K[idx] - alpha * step
        finite = np.all(np.isfinite(K_new), axis=(1, 2))
        ok = finite.copy()
        ok[finite] = _stabilizing(game, K_new[finite], L[idx[finite]])
        K[idx[ok]] = K_new[ok]
        stopped[idx[~ok]] = tau
        if trace is not None:
            trace.append(K.copy())
    return K, stopped, used


@dataclass(frozen=True, eq=False)
class ModelFreeInnerRun:
    """Result of :func:`model_free_inner`.

    Attributes
    ----------
    K : ndarray, shape (m1, d)
        The last iterate, or the last stabilizing one if a step left the set.
    converged : bool
        Always ``False``: Algorithm 2 runs a fixed number of iterations and
        has no stopping test (its accuracy is for the caller to measure,
        e.g. against :func:`lqverify.solve_inner`).
    status : str
        ``"max_iterations"`` (ran the whole budget) or
        ``"left_stabilizing_set"``.
    message : str
        A sentence explaining the status.
    iterations : int
        Updates applied (fewer than asked if a step left the set).
    update, estimator : str
        The options the run used (``"pg"``/``"npg"``,
        ``"paper"``/``"two-point"``).
    alpha : float
        The step size used.
    n_samples, horizon : int
        Perturbations per estimate and rollout length used.
    radius : float
        The smoothing radius used.
    rollouts : int
        Trajectories simulated.
    K_history : list of ndarray
        ``K_tau`` for ``tau = 0 .. iterations``.
    """

    K: np.ndarray
    converged: bool
    status: str
    message: str
    iterations: int
    update: str
    estimator: str
    alpha: float
    n_samples: int
    horizon: int
    radius: float
    rollouts: int
    K_history: list[np.ndarray]


def model_free_inner(game: ZeroSumLQGame, L: Any, *, K0: Any, update: str = "npg",
                     alpha: float | None = None, iterations: int = 10,
                     n_samples: int = 80, horizon: int = 100, radius: float = 0.05,
                     seed: Any = 0, estimator: str = "two-point") -> ModelFreeInnerRun:
    r"""``Inner-NG(L)``: model-free policy optimization of ``K`` for a fixed
    ``L`` (Algorithm 2, ``alg:model_free_inner_NPG``).

    For ``tau = 0 .. T-1``: ``[g, Sigma_hat] = Est(K_tau; L)``
    (:func:`estimate_gradient_K`), then

    .. math::

        K_{\tau+1} = K_\tau - \alpha\, g \quad(\texttt{pg}), \qquad
        K_{\tau+1} = K_\tau - \alpha\, g\, \hat\Sigma^{-1} \quad(\texttt{npg}),

    the model-free versions of ``equ:inner_gd`` and ``equ:inner_natural_gd``.
    After each step the safety check :func:`lqverify.policy.is_stabilizing`
    is applied to ``(K_{tau+1}, L)``: if it fails (or the step is not
    finite), the run stops with status ``"left_stabilizing_set"`` and keeps
    ``K_tau``.  This check is the only model information used (the
    simulator aside).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (the simulator).
    L : array_like, shape (m2, d)
        Player 2's fixed gain.
    K0 : array_like, shape (m1, d), keyword-only
        ``(K0, L)`` must be stabilizing.
    update : {"pg", "npg"}, default "npg"
        Gradient or natural-gradient update.
    alpha : float, optional
        Step size; default :data:`DEFAULT_ALPHA` (0.1 for ``npg``, 0.3 for
        ``pg``, sized for the paper's games).
    iterations : int, default 10
        ``T``, the number of updates.
    n_samples : int, default 80
        Perturbations per estimate (``2 n_samples`` trajectories for
        ``"two-point"``).
    horizon : int, default 100
        Rollout length ``R``.
    radius : float, default 0.05
        Smoothing radius ``r``.
    seed : int or numpy.random.Generator, default 0
        Seeds all sampling; the same seed gives the same run.
    estimator : {"paper", "two-point"}, default "two-point"
        See :func:`estimate_gradient_K`; ``"paper"`` needs far more samples.

    Returns
    -------
    ModelFreeInnerRun
        The last stabilizing ``K`` and the run's record (``converged`` is
        always ``False``).

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    NotStabilizingError
        If ``(K0, L)`` is not stabilizing.
    InvalidOptionError
        An option is out of range (the message names it).
    InvalidPolicyError
        ``K0`` or ``L`` has the wrong shape or a non-finite entry.
    """
    require_no_cross_term(game, "model_free_inner()")
    cfg = _inner_config(update, alpha, iterations, n_samples, radius, horizon, estimator,
                        names=("update", "alpha", "iterations", "n_samples", "radius"))
    check_int("horizon", horizon)
    rng = _rng("seed", seed)
    K0, L = validate_policy(game, K0, L)
    if not is_stabilizing(game, K0, L):
        raise NotStabilizingError("model_free_inner needs a stabilizing start: (K0, L) is not "
                                  "stabilizing")
    trace: list[np.ndarray] = []
    K, stopped, used = _inner_batch(game, L[None], K0[None], rng=rng, trace=trace, **cfg)
    done = cfg["iterations"] if stopped[0] < 0 else int(stopped[0])
    history = [K0] + [T[0] for T in trace[:done]]
    if stopped[0] < 0:
        status = "max_iterations"
        message = (f"ran the fixed budget of {done} model-free inner iterations "
                   "(Algorithm 2 has no stopping test)")
    else:
        status = "left_stabilizing_set"
        message = (f"inner step {done + 1} left the stabilizing set (the safety check "
                   f"is_stabilizing failed); kept K_{done}; use a smaller alpha or more "
                   "samples")
    return ModelFreeInnerRun(K=K[0], converged=False, status=status, message=message,
                             iterations=done, update=cfg["update"], estimator=cfg["estimator"],
                             alpha=cfg["alpha"], n_samples=cfg["n_samples"],
                             horizon=cfg["horizon"], radius=cfg["radius"], rollouts=used,
                             K_history=history)


def _inner_config(update: Any, alpha: Any, iterations: Any, n_samples: Any, radius: Any,
                  horizon: Any, estimator: Any, *, names: tuple[str, ...]) -> dict[str, Any]:
    """Validate the options of an inner loop (``names`` are the option names
    the caller exposes, for the messages) and return them with defaults."""
    n_update, n_alpha, n_iter, n_samp, n_rad = names
    check_choice(n_update, update, MODEL_FREE_UPDATES)
    check_real(n_alpha, alpha, gt=0.0, allow_none=True)
    check_int(n_iter, iterations)
    check_int(n_samp, n_samples)
    check_real(n_rad, radius, gt=0.0)
    return dict(update=update, alpha=DEFAULT_ALPHA[update] if alpha is None else float(alpha),
                iterations=int(iterations), n_samples=int(n_samples), horizon=int(horizon),
                radius=float(radius), estimator=_check_estimator(estimator))


# ---------------------------------------------------------------------------
# Algorithm 3: Outer-NG
# ---------------------------------------------------------------------------


def _nested_estimate(game: ZeroSumLQGame, L: np.ndarray, K: np.ndarray,
                     rng: np.random.Generator, *, n_samples: int, horizon: int, radius: float,
                     estimator: str, n_initial_states: int,
                     inner: dict[str, Any]) -> GradientEstimate:
    m2, d = L.shape
    n, b = n_samples, n_initial_states
    V = _sphere(rng, (1, n, m2, d), radius)
    Ls = (L + V[0]) if estimator == "paper" else np.concatenate([L + V[0], L - V[0]])
    Ks = np.repeat(K[None], Ls.shape[0], axis=0)
    bad = ~_stabilizing(game, Ks, Ls)
    if np.any(bad):
        raise NotStabilizingError(
            f"{int(bad.sum())} of the {Ls.shape[0]} perturbed L_i are not stabilized by the "
            "warm-start K (the safety check is_stabilizing failed); use a smaller radius"
        )
    Ks, _, used = _inner_batch(game, Ls, Ks, rng=rng, **inner)
    # b initial states per perturbed pair; the two halves of a two-point pair
    # share them (common random numbers).
    x0 = _draw_x0(game, rng, (n, b))
    X0 = (x0 if estimator == "paper" else np.stack([x0, x0])).reshape(-1, d)
    costs, S = _rollout(game, np.repeat(Ks, b, axis=0), np.repeat(Ls, b, axis=0), X0, horizon)
    used += costs.size
    C_i = costs.reshape(-1, b).mean(axis=1)
    shape = (1, n) if estimator == "paper" else (1, 2, n)
    grad = _zeroth_order(C_i.reshape(shape), V, estimator, radius)[0]
    Sigma = S[0] / X0.shape[0]
    return GradientEstimate(grad=grad, Sigma=(Sigma + Sigma.T) / 2.0, n_samples=n,
                            horizon=horizon, radius=radius, estimator=estimator, rollouts=used)


def estimate_nested_gradient_L(game: ZeroSumLQGame, L: Any, *, K0: Any, seed: Any,
                               n_samples: int = 40, horizon: int = 100, radius: float = 0.05,
                               estimator: str = "paper", n_initial_states: int = 1,
                               inner_update: str = "npg", inner_alpha: float | None = None,
                               inner_iterations: int = 3, inner_n_samples: int = 80,
                               inner_radius: float | None = None) -> GradientEstimate:
    r"""Estimate the nested gradient ``nabla_L C~(L)`` and ``Sigma_{K(L),L}``
    without the model (the estimation step of Algorithm 3,
    ``alg:model_free_outer_NPG``).

    For ``i = 1 .. n``: draw ``V_i`` uniform on ``{V in R^{m2 x d} :
    ||V||_F = r}``; find ``K_hat(L_i)`` for ``L_i = L + V_i`` with the
    model-free inner loop (:func:`model_free_inner`) started from ``K0``
    (all inner loops run as one vectorized batch, each with its own
    samples); roll out ``(K_hat(L_i), L_i)`` from ``x0 ~ D`` to get ``C_i``
    and ``Sigma_i``.  With ``d~ = m2 d``,

    .. math::

        \widehat{\nabla_L \tilde C} = \frac1n\sum_i \frac{\tilde d}{r^2} C_i V_i
        \quad(\texttt{"paper"}), \qquad
        \frac1n\sum_i \frac{\tilde d}{2 r^2}(C_i^+ - C_i^-) V_i
        \quad(\texttt{"two-point"}: L \pm V_i,\ \text{same } x_0),

    and ``Sigma_hat`` is the mean of the ``Sigma_i``.  Since ``K(L)``
    minimizes ``C(., L)``, an inner-loop error ``Delta K`` changes ``C_i`` by
    only ``O(||Delta K||^2)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (the simulator).
    L : array_like, shape (m2, d)
        Player 2's gain at which the nested gradient is estimated.
    K0 : array_like, shape (m1, d), keyword-only
        Warm start of every inner loop (e.g. ``K_hat(L)``); every
        ``(K0, L_i)`` must be stabilizing.
    seed : int or numpy.random.Generator, keyword-only
        All sampling draws from it; an int seeds a new generator (required).
    n_samples : int, default 40
        ``m``, the number of perturbations ``V_i``.
    horizon : int, default 100
        ``R``, for the outer and the inner rollouts.
    radius : float, default 0.05
        ``r`` of the ``V_i``.
    estimator : {"paper", "two-point"}, default "paper"
        Used by the outer and the inner estimates.
    n_initial_states : int, default 1
        Initial states per perturbed pair whose costs are averaged into
        ``C_i`` (the paper uses one trajectory).  Each costs one rollout,
        against ``inner_iterations`` inner estimates for the ``K_hat(L_i)``,
        so several are cheap; they reduce the initial-state noise of ``C_i``.
    inner_update : {"pg", "npg"}, default "npg"
        The update of the inner loops.
    inner_alpha : float, optional
        Inner step size; default :data:`DEFAULT_ALPHA`.
    inner_iterations : int, default 3
        Iterations of each inner loop.
    inner_n_samples : int, default 80
        Perturbations per inner estimate.
    inner_radius : float, optional
        Radius of the inner perturbations ``U``; default ``radius``.

    Returns
    -------
    GradientEstimate
        ``rollouts`` counts the inner-loop trajectories too.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    NotStabilizingError
        If some ``(K0, L_i)`` is not stabilizing (the inner loops cannot
        start).
    InvalidPolicyError
        ``K0`` or ``L`` has the wrong shape or a non-finite entry.
    InvalidOptionError
        An option is out of range (the message names it), or ``rng`` is
        neither a seed nor a generator.
    """
    require_no_cross_term(game, "estimate_nested_gradient_L()")
    K, L = validate_policy(game, K0, L)
    _check_sampling(n_samples, horizon, radius)
    check_int("n_initial_states", n_initial_states)
    inner = _inner_config(inner_update, inner_alpha, inner_iterations, inner_n_samples,
                          radius if inner_radius is None else inner_radius, horizon, estimator,
                          names=("inner_update", "inner_alpha", "inner_iterations",
                                 "inner_n_samples", "inner_radius"))
    rng = _rng("seed", seed)
    return _nested_estimate(game, L, K, rng, n_samples=int(n_samples), horizon=int(horizon),
                            radius=float(radius), estimator=inner["estimator"],
                            n_initial_states=int(n_initial_states), inner=inner)


@records_warnings
def model_free_nested(
    game: ZeroSumLQGame,
    *,
    update: str = "npg",
    eta: float | None = None,
    iterations: int = 10,
    inner_iterations: int = 3,
    n_samples: int = 40,
    horizon: int = 100,
    radius: float = 0.05,
    n_initial_states: int = 20,
    inner_alpha: float | None = None,
    inner_n_samples: int = 80,
    inner_radius: float | None = None,
    projection: bool = False,
    zeta: float | None = None,
    L0: Any = None,
    K0: Any = None,
    seed: Any = 0,
    estimator: str = "two-point",
    callback: Callback | None = None,
    solution: GameSolution | None = None,
) -> RunResult:
    r"""Outer-NG: the model-free (projected) nested-gradient method
    (Algorithm 3, ``alg:model_free_outer_NPG``).

    Starting from ``K_hat_0`` = :func:`model_free_inner` at ``L0`` from
    ``K0``, for ``t = 0 .. T-1``:

    1. ``[g, Sigma_hat] =`` :func:`estimate_nested_gradient_L` at ``L_t``,
       every inner loop warm-started from ``K_hat_t``;
    2. ``L~ = L_t + eta g`` (``pg``, the model-free
       ``equ:algorithm_nested_L``) or ``L~ = L_t + eta g Sigma_hat^{-1}``
       (``npg``, ``equ:algorithm_natural_nested_L``); ``L_{t+1} = L~`` or,
       with ``projection=True``, ``P^GD_Omega[L~]`` (``pg``) or
       ``P^NG_Omega[L~]`` with ``Sigma = Sigma_hat`` (``npg``), by
       :func:`lqverify.projections.project`;
    3. ``K_hat_{t+1} =`` :func:`model_free_inner` at ``L_{t+1}`` from
       ``K_hat_t``.

    The output is ``(K_hat(L_T), L_T)``.  The same ``update`` is used by
    the inner and the outer loop.  The safety check
    :func:`lqverify.policy.is_stabilizing` guards each new pair: if
    ``(K_hat_t, L_{t+1})`` or a perturbed ``(K_hat_t, L_t ± V_i)`` is not
    stabilizing, the run stops with status ``"left_stabilizing_set"`` and
    keeps the last good pair (``failed_at`` holds the offending one).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (the simulator; the model is used only as described
        above).
    update : {"pg", "npg"}, default "npg"
        Gradient or natural-gradient update, outer and inner.
    eta : float, optional
        Outer step size; default :data:`DEFAULT_ETA` (0.25 for ``npg``,
        0.35 for ``pg``, sized for the paper's games).
    iterations : int, default 10
        ``T``, outer iterations.
    inner_iterations : int, default 3
        Iterations of every inner loop.  The loops are warm-started, so the
        inner problem near ``L_t`` has had ``(t + 1) * inner_iterations``
        iterations in all.
    n_samples : int, default 40
        ``m``: perturbations ``V_i`` per outer estimate.
    horizon : int, default 100
        Rollout length ``R`` (outer and inner).
    radius : float, default 0.05
        Smoothing radius ``r`` of the ``V_i``.
    n_initial_states : int, default 20
        Initial states averaged into each outer ``C_i`` (see
        :func:`estimate_nested_gradient_L`; the paper uses 1).
    inner_alpha : float, optional
        Inner step size (as for :func:`lqverify.algorithms.nested_gradient`
        and :func:`estimate_nested_gradient_L`); default :data:`DEFAULT_ALPHA`.
    inner_n_samples : int, default 80
        Perturbations per inner estimate.
    inner_radius : float, optional
        Radius of the inner perturbations; default ``radius``.
    projection : bool, default False
        Project onto ``Omega = {L : Q - L^T Rv L >= zeta I}``.
    zeta : float, optional
        Default :func:`lqverify.projections.default_zeta`; ``L0`` must lie
        in ``Omega`` when the projection is on.
    L0 : array_like, shape (m2, d), or None, default None
        Player 2's initial gain; ``None`` draws the pair with
        :func:`lqverify.generators.random_initial_pair` from ``seed``
        (the same pair as :func:`lqverify.algorithms.nested_gradient` with
        the same integer seed; it is built with the model, as an
        initialization, not as part of the algorithm).
    K0 : array_like, shape (m1, d), or None, default None
        Player 1's initial gain (the start of the first inner loop);
        ``None`` draws it likewise.
    seed : int or numpy.random.Generator, default 0
        Seeds the initial pair (when drawn) and then all sampling.
    estimator : {"paper", "two-point"}, default "two-point"
        See :func:`estimate_gradient_K`.  The paper's one-point estimate
        needs several thousand times more samples for the same accuracy
        (docs/model_free.md).
    callback : callable or None, default None
        ``callback(t, row)`` after each recorded history row.
    solution : GameSolution or None, default None
        The exact solution for the distances; computed if ``None``.

    Returns
    -------
    RunResult
        ``method="model_free_nested"``.  ``status`` is ``"max_iterations"``
        after the fixed budget (``converged`` is ``False``: Algorithm 3 has
        no stopping test), ``"left_stabilizing_set"`` or ``"diverged"``.
        ``history`` has one row per iterate ``L_0 .. L_T``; its columns are
        *diagnostics computed from the model, which the algorithm never
        uses*: ``cost`` is the exact ``C(K_hat_t, L_t)``
        (:func:`lqverify.policy.cost`), ``nested_grad_sq`` the exact
        ``||nabla_L C~(L_t)||^2`` (``nan`` if the inner problem at ``L_t``
        has no solution), ``grad_K_sq`` the exact
        ``||nabla_K C(K_hat_t, L_t)||^2`` (the inner-loop error),
        ``lambda_min_QL``.  ``grad_mapping_sq`` is
        ``||(L_{t+1} - L_t) / (2 eta)||^2`` of the step taken (``nan`` in
        the last row, from which no step is taken); ``inner_iterations`` is
        ``inner_iterations``.  ``options["rollouts"]`` counts the simulated
        trajectories.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        An option is out of range (the message names it), ``projection``
        is not a bool, or ``seed`` is neither a seed nor a generator.
    InvalidPolicyError
        ``K0`` or ``L0`` has the wrong shape or a non-finite entry.
    AlgorithmError
        ``(K0, L0)`` is not stabilizing, no random initial pair exists, or
        with the projection no default ``zeta`` exists or ``L0`` is not in
        ``Omega``.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> r = model_free_nested(paper_case(1), iterations=2, n_samples=10,
    ...                       inner_n_samples=10, n_initial_states=2)
    >>> r.status, len(r.history)
    ('max_iterations', 3)
    """
    require_no_cross_term(game, "model_free_nested()")
    update = _check_update(update)
    check_real("eta", eta, gt=0.0, allow_none=True)
    check_int("iterations", iterations)
    _check_sampling(n_samples, horizon, radius)
    check_int("n_initial_states", n_initial_states)
    check_real("zeta", zeta, gt=0.0, allow_none=True)
    check_bool("projection", projection)
    inner = _inner_config(update, inner_alpha, inner_iterations, inner_n_samples,
                          radius if inner_radius is None else inner_radius, horizon, estimator,
                          names=("update", "inner_alpha", "inner_iterations", "inner_n_samples",
                                 "inner_radius"))
    estimator = inner["estimator"]
    rng = _rng("seed", seed)
    sol = exact_solution(game, solution)
    K0, L0, _ = initial_pair(game, K0, L0, rng)
    step = DEFAULT_ETA[update] if eta is None else float(eta)
    n, R, r, b = int(n_samples), int(horizon), float(radius), int(n_initial_states)

    project = None
    if projection:
        from ..projections import project as _project

        zeta = omega_start(game, L0, zeta, sol)
        project = _project

    options: dict[str, Any] = dict(
        update=update, eta=step, iterations=int(iterations),
        inner_iterations=inner["iterations"], n_samples=n, horizon=R, radius=r,
        n_initial_states=b, inner_alpha=inner["alpha"], inner_n_samples=inner["n_samples"],
        inner_radius=inner["radius"], projection=projection, zeta=zeta,
        seed=seed if seed is None or isinstance(seed, (int, np.integer)) else repr(seed),
        estimator=estimator, K0=K0.tolist(), L0=L0.tolist(), rollouts=0,
    )
    rec = Recorder(game, "model_free_nested", update, sol, callback)

    def row(K: np.ndarray, L: np.ndarray, *, G_sq: float, active: bool) -> None:
        # Diagnostics only: nothing computed here feeds back into the run.
        ev = evaluate(game, K, L)
        try:
            ng = float(np.sum(solve_inner(game, L).grad ** 2))
        except InnerProblemError:
            ng = float("nan")
        rec.record(cost=exact_cost(game, K, L), grad_mapping_sq=G_sq, nested_grad_sq=ng,
                   grad_K_sq=float(np.sum(ev.grad_K ** 2)), lambda_min_QL=omega_margin(game, L),
                   projection_active=bool(active), inner_iterations=inner["iterations"],
                   eta=step)

    def finish(status: str, message: str, t: int, K: np.ndarray, L: np.ndarray,
               failed_at: dict[str, Any] | None = None) -> RunResult:
        return rec.finish(status=status, message=message, iterations=t, ev=evaluate(game, K, L),
                          options=options, failed_at=failed_at)

    Ks, _, used = _inner_batch(game, L0[None], K0[None], rng=rng, **inner)
    options["rollouts"] += used
    K, L = Ks[0], L0
    for t in range(int(iterations)):
        try:
            est = _nested_estimate(game, L, K, rng, n_samples=n, horizon=R, radius=r,
                                   estimator=estimator, n_initial_states=b, inner=inner)
        except NotStabilizingError as exc:
            row(K, L, G_sq=float("nan"), active=False)
            return finish("left_stabilizing_set", f"iteration {t + 1}: {exc}", t, K, L)
        options["rollouts"] += est.rollouts
        with np.errstate(all="ignore"):
            direction = est.grad if update == "pg" else np.linalg.solve(est.Sigma, est.grad.T).T
            L_tilde = L + step * direction
        if not np.all(np.isfinite(L_tilde)):
            row(K, L, G_sq=float("nan"), active=False)
            return finish("diverged", f"iteration {t + 1}: the gradient estimate is not finite "
                          "(a perturbed rollout overflowed; use a smaller radius or horizon)",
                          t, K, L)
        active = False
        if project is not None:
            assert zeta is not None  # set by omega_start with the projection
            pr = project(game, L_tilde, zeta=zeta, kind="gd" if update == "pg" else "ng",
                         Sigma=est.Sigma if update == "npg" else None)
            L_next, active = pr.L, pr.active
        else:
            L_next = L_tilde
        G_sq = float(np.sum(((L_next - L) / (2.0 * step)) ** 2))
        if not is_stabilizing(game, K, L_next):
            row(K, L, G_sq=G_sq, active=active)
            return finish("left_stabilizing_set",
                          f"iteration {t + 1}: the new L_{t + 1} is not stabilized by K_hat_{t} "
                          "(the safety check is_stabilizing failed); use a smaller eta, more "
                          "samples or the projection", t, K, L, failed_at={"K": K, "L": L_next})
        Ks, _, used = _inner_batch(game, L_next[None], K[None], rng=rng, **inner)
        options["rollouts"] += used
        row(K, L, G_sq=G_sq, active=active)
        K, L = Ks[0], L_next
    row(K, L, G_sq=float("nan"), active=False)
    T = int(iterations)
    return finish("max_iterations",
                  f"ran the fixed budget of {T} outer iterations (Algorithm 3 has no stopping "
                  f"test; {options['rollouts']} trajectories of length {R} simulated)",
                  T, K, L)
