r"""Producers of the robust-control claims (private; used by
:mod:`lqverify.robust`).

* **attenuation** at ``gamma``: the storage ``P`` of player 2's best response
  against ``K`` in the game with ``Rv = gamma^2 Rv0`` (``Rv0`` the game's
  own ``Rv``), backed off along its Stein direction so that the
  bounded-real LMI holds with a margin that survives rounding (as the
  nash claim's ``P_upper``).
* **no-attenuation** at ``gamma``: a Farkas multiplier ``Z`` of the
  synthesis LMI ``F_gamma(X, Y) < 0`` (in ``X = P^-1``, ``Y = K X``),
  from the dual SDP solved by Clarabel through cvxpy, mixed with the dual's
  most interior point (its optimum lies on a low-rank face), rounded to rationals and projected
  *exactly* onto the dual's linear constraints; the checker then decides
  ``Z >= 0``, ``Z != 0``, the equalities and the sign exactly.  When the
  rounded multiplier cannot be made exactly feasible (the dual's optimal
  face is low-rank and its margin is below the solver's accuracy, as it is
  close to the optimal attenuation), :class:`NotCertifiedError` says so:
  such a lower end is numerical, never certified.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import NoStabilizingSolutionError, NotCertifiedError
from ..game import ZeroSumLQGame
from ..riccati import best_response_L
from . import exact
from .producer import Certified, _certified, _finish, _hex, _m_upper, _stein_primal

#: Rows of the synthesis LMI: (x, v, x+, Q, Ru) with sizes (d, m2, d, d, m1).
ROWS = ("x", "v", "x+", "Q", "Ru")


def _gamma_str(gamma: float) -> str:
    return float(gamma).hex()


def certify_attenuation(game: ZeroSumLQGame, K: np.ndarray, gamma: float) -> Certified:
    """The attenuation certificate of ``u = -K x`` at ``gamma`` (see the
    module docstring).

    Raises
    ------
    NotCertifiedError
        ``A - B K`` is not stable, player 2 gains without bound against
        ``K`` at ``gamma`` (``K`` does not achieve it), or no margin
        survives rounding.
    """
    g_gamma = game.replace(Rv=(gamma * gamma) * game.Rv)
    try:
        br = best_response_L(g_gamma, K)
    except NoStabilizingSolutionError as exc:
        raise NotCertifiedError(f"u = -K x does not achieve attenuation gamma = {gamma:.9g}: "
                                f"{exc}") from None
    P0, X = br.P, _stein_primal(br.stein)
    scale = max(np.linalg.norm(P0, 2), 1.0) / np.linalg.norm(X, 2)

    def witness(tau: float) -> np.ndarray:
        return (P0 + tau * scale * X + (P0 + tau * scale * X).T) / 2

    def slack(tau: float) -> list[np.ndarray]:
        return [-_m_upper(g_gamma, witness(tau), K)]

    def build(tau: float) -> dict:
        return _finish(
            game, "attenuation",
            "u = -K x stabilizes A - B K and achieves attenuation gamma (closed-loop H-infinity "
            "norm at most gamma, so gamma* <= gamma): sum (x'Qx + u'Ru u) <= gamma^2 sum v'Rv v "
            "+ x0'P x0 for every disturbance v (Rv the certificate's Rv).",
            {"K": _hex(K), "gamma": _gamma_str(gamma)}, {"P": _hex(witness(tau))},
            {"method": "player 2's Riccati solution against K backed off along its Stein "
                       "direction", "value_float": float(np.trace(witness(tau) @ game.Sigma0))})

    return _certified(build, f"attenuation at gamma = {gamma:.9g}", slack=slack)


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
        raise NotCertifiedError("the dual's constraints are dependent; no exact projection")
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
        feasible; the message says which.
    """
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
