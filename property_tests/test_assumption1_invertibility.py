r"""Assumption 1 (``assum:invertibility``): i) the GARE ``equ:P_GARE`` has a
minimal positive definite solution ``P*`` with ``Rv - C^T P* C > 0`` (and,
as Lemma 1 adds, ``(K*, L*)`` is stabilizing); ii) ``Q - L*^T Rv L* > 0``.

How it is checked.  :func:`lqverify.riccati.solve_gare` reports the
assumption as four margins (smallest eigenvalues, ``1 - rho``).  For every
instance the check recomputes, from the game and ``P*`` alone,

* the GARE residual in the paper's block form ``equ:P_GARE`` (relative
  ``<= RES_RTOL``),
* ``K*`` and ``L*`` from the Schur-complement formulas ``equ:K_GARE`` and
  ``equ:L_GARE`` (relative agreement with the reported gains ``<= GAIN_RTOL``),
* the four margins by direct eigenvalue computations (agreement
  ``<= EIG_ULPS`` ulps of the norm of the matrix whose eigenvalue it is),
  and the sign of each definiteness margin once more by a Cholesky
  factorization whenever the margin is clear of rounding,

and then reads (i)/(ii) off the recomputed margins.  ``games()`` must pass
(i) and (ii) with at least the margins the strategy promises;
``games_failing_ii()`` must pass (i) and fail (ii).

Broken inputs, rejected by the same check: Case 1 with ``Rv = 1e-5``, and
random games with ``Rv`` scaled to ``theta * s Rv``, ``theta < 1``, where
``s = lambda_max(Rv^{-1/2} C^T Q C Rv^{-1/2})``.  For such a game (i)
cannot hold: if it did, ``P*`` would be the value matrix, so ``P* >= Q``
(player 2 can play ``v = 0``), and ``Rv - C^T P* C <= Rv - C^T Q C`` has a
negative eigenvalue by the choice of ``s``.

Not tested: that the stabilizing solution found is the *minimal* positive
definite one (the paper's wording; it is the standard identification under
(i), Basar & Bernhard 2008, and is not re-proved here).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lqverify import ZeroSumLQGame, paper_case
from lqverify.errors import NoStabilizingSolutionError
from lqverify.generators import shrink_C_until_assumption_1
from lqverify.riccati import solve_gare
from lqverify.strategies import games, games_failing_ii

from ._record import record

RESULT, LABEL = "Assumption 1", "assum:invertibility"

EPS = float(np.finfo(float).eps)
#: Relative GARE residual allowed.  The solution is Newton-polished to a
#: residual of a few ulps times cond(R + G^T P G) (<= ~1e3 for these
#: well-scaled games); 1e-10 leaves two orders of headroom.
RES_RTOL = 1e-10
#: Relative agreement of the gains: they are linear solves with matrices
#: of condition <= ~1e3, so rounding gives ~1e-13; 1e-9 leaves headroom.
GAIN_RTOL = 1e-9
#: Two eigenvalue computations of the same symmetric matrix agree to a few
#: ulps of its 2-norm (Weyl); the closed loop's spectral radius (non-normal
#: matrix) is allowed the same in units of ||A_cl||.
EIG_ULPS = 1e3

#: games_failing_ii() re-solves the GARE up to 24 times per draw (C doubled,
#: Q halved), so that test runs a quarter of the profile's examples.
FEW = settings(max_examples=max(3, settings().max_examples // 4))


def _block_gare(game, P):
    """Residual of equ:P_GARE written with the 2x2 block matrix, and the
    gains of equ:K_GARE, equ:L_GARE."""
    A, B, C, Q, Ru, Rv = game.A, game.B, game.C, game.Q, game.Ru, game.Rv
    H = np.block([[Ru + B.T @ P @ B, B.T @ P @ C], [C.T @ P @ B, -Rv + C.T @ P @ C]])
    G = np.vstack([B.T @ P @ A, C.T @ P @ A])
    corr = G.T @ np.linalg.solve(H, G)
    AtPA = A.T @ P @ A
    R = AtPA + Q - corr - P
    scale = sum(np.linalg.norm(X) for X in (AtPA, Q, corr, P))
    res = float(np.linalg.norm(R) / scale)
    # equ:K_GARE / equ:L_GARE: Schur complements of the two diagonal blocks.
    Mv = -Rv + C.T @ P @ C
    Mu = Ru + B.T @ P @ B
    K = np.linalg.solve(Mu - B.T @ P @ C @ np.linalg.solve(Mv, C.T @ P @ B),
                        B.T @ P @ A - B.T @ P @ C @ np.linalg.solve(Mv, C.T @ P @ A))
    L = np.linalg.solve(Mv - C.T @ P @ B @ np.linalg.solve(Mu, B.T @ P @ C),
                        C.T @ P @ A - C.T @ P @ B @ np.linalg.solve(Mu, B.T @ P @ A))
    return res, K, L


def _rel(X, Y):
    return float(np.linalg.norm(X - Y) / max(np.linalg.norm(Y), np.finfo(float).tiny))


def _cholesky_pd(M):
    try:
        np.linalg.cholesky((M + M.T) / 2)
        return True
    except np.linalg.LinAlgError:
        return False


def check_assumption_1(game):
    """Solve the GARE, recompute everything independently and return
    ``(result, sol)``.

    ``result`` has ``is_solution`` (the reported ``P*`` solves the GARE and
    the reported gains are equ:K_GARE/equ:L_GARE of it), ``report_matches``
    (the report's margins and (i)/(ii) flags equal the recomputed ones),
    ``i`` and ``ii`` (read off the recomputed margins; (i) also needs a GARE
    solution and ``status == "solved"``), the margins and the worst
    discrepancy in units of its tolerance.  A game without a stabilizing
    GARE solution fails (i)."""
    try:
        sol = solve_gare(game)
    except NoStabilizingSolutionError as exc:
        return {"i": False, "ii": False, "is_solution": False, "report_matches": True,
                "margins": None, "why": f"no stabilizing GARE solution: {exc}"}, None
    P, K, L = sol.P, sol.K, sol.L
    res, K_f, L_f = _block_gare(game, P)
    is_solution = res <= RES_RTOL and _rel(K, K_f) <= GAIN_RTOL and _rel(L, L_f) <= GAIN_RTOL
    mats = {
        "P_min_eig": P,
        "Rv_minus_CtPC_min_eig": game.Rv - game.C.T @ P @ game.C,
        "Q_minus_LtRvL_min_eig": game.Q - L.T @ game.Rv @ L,
    }
    margins, worst, chol_ok = {}, 0.0, True
    rep = sol.assumption
    for key, M in mats.items():
        lam = float(np.linalg.eigvalsh((M + M.T) / 2)[0])
        tol = EIG_ULPS * EPS * np.linalg.norm(M, 2)
        worst = max(worst, abs(lam - getattr(rep, key)) / tol)
        if abs(lam) > tol:  # clear of rounding: the Cholesky test must agree
            chol_ok &= _cholesky_pd(M) == (lam > 0)
        margins[key] = lam
    A_cl = game.A - game.B @ K - game.C @ L
    rho = float(np.max(np.abs(np.linalg.eigvals(A_cl))))
    worst = max(worst, abs(rho - rep.spectral_radius) / (EIG_ULPS * EPS * np.linalg.norm(A_cl, 2)))
    margins["stability"] = 1.0 - rho
    i = bool(margins["P_min_eig"] > 0 and margins["Rv_minus_CtPC_min_eig"] > 0 and rho < 1)
    ii = bool(margins["Q_minus_LtRvL_min_eig"] > 0)
    report_matches = bool(worst <= 1.0 and chol_ok and rep.i == i and rep.ii == ii
                          and (sol.status == "solved") == i)
    return {"i": bool(i and is_solution and sol.status == "solved"), "ii": ii,
            "is_solution": bool(is_solution), "report_matches": report_matches,
            "margins": margins, "worst": worst, "residual": res, "why": sol.message}, sol


def _desc(game):
    return f"{game.name or 'game'} d={game.d} m1={game.m1} m2={game.m2}"


@given(st.data())
def test_games_satisfy_assumption_1_with_their_margins(data):
    game, sol0 = data.draw(games(), label="game")
    assert sol0.converged, sol0.riccati_residual
    out, sol = check_assumption_1(game)
    m = out["margins"]
    # games() promises lambda_min(Rv - C^T P C) >= 0.1 lambda_min(Rv) and
    # lambda_min(Q - L^T Rv L) >= 0.1 lambda_min(Q) (margin_i = margin_ii = 0.1).
    rel_i = m["Rv_minus_CtPC_min_eig"] / np.linalg.eigvalsh(game.Rv)[0]
    rel_ii = m["Q_minus_LtRvL_min_eig"] / np.linalg.eigvalsh(game.Q)[0]
    passed = out["i"] and out["ii"] and out["report_matches"] and rel_i >= 0.1 and rel_ii >= 0.1
    record(RESULT, LABEL, "games() satisfy (i) and (ii); report == direct eigenvalues",
           passed=passed, margin=min(rel_i, rel_ii, m["stability"], m["P_min_eig"]),
           ratio=out["worst"], instance=_desc(game))
    assert out["is_solution"] and out["report_matches"], out
    assert out["i"] and out["ii"], out
    assert rel_i >= 0.1 and rel_ii >= 0.1, (rel_i, rel_ii)


@FEW
@given(st.data())
def test_games_failing_ii_report_ii_failing(data):
    game, _ = data.draw(games_failing_ii(), label="game")
    out, sol = check_assumption_1(game)
    m = out["margins"]
    passed = out["i"] and not out["ii"] and out["report_matches"] and out["is_solution"]
    record(RESULT, LABEL, "games_failing_ii(): (i) holds, (ii) fails, report == direct",
           passed=passed, margin=-m["Q_minus_LtRvL_min_eig"], ratio=out["worst"],
           instance=_desc(game))
    assert out["is_solution"] and out["report_matches"], out
    assert out["i"], out
    assert not out["ii"], out
    assert not sol.assumption.ii and "(ii) fails" in sol.message


def test_paper_cases_report_as_in_the_paper():
    """Section 6: Case 1 satisfies (i) and (ii) with lambda_min(Q - L*^T Rv L*)
    = 0.8739, Case 2 fails (ii) with -0.0011 (4 printed digits)."""
    for n, ii, target in ((1, True, 0.8739), (2, False, -0.0011)):
        out, _ = check_assumption_1(paper_case(n))
        lam = out["margins"]["Q_minus_LtRvL_min_eig"]
        passed = out["report_matches"] and out["is_solution"] and out["i"] and out["ii"] == ii and abs(lam - target) < 5e-5
        # The margin of this check is how close lambda_min(Q - L*^T Rv L*) is
        # to the paper's printed value (the value itself is in the instance).
        record(RESULT, LABEL, f"paper Case {n} margins", passed=passed,
               margin=5e-5 - abs(lam - target), instance=f"case{n} (ii) margin {lam:.6g}")
        assert passed, (n, out)


def test_broken_case1_with_tiny_Rv_fails_i():
    game = paper_case(1).replace(Rv=[[1e-5]], name="case1-Rv=1e-5")
    out, sol = check_assumption_1(game)
    margin = None if out["margins"] is None else out["margins"]["Rv_minus_CtPC_min_eig"]
    record(RESULT, LABEL, "broken: Case 1 with Rv = 1e-5", passed=out["i"], broken=True,
           margin=margin, instance=_desc(game))
    assert out["report_matches"], out
    assert not out["i"], out
    if sol is not None:
        assert sol.status == "assumption_i_fails" and "Rv - C^T P* C" in sol.message


@given(st.data(), st.floats(0.05, 0.9))
def test_broken_scaled_down_Rv_fails_i(data, theta):
    game, _ = data.draw(games(), label="game")
    C = game.C
    if not np.linalg.norm(C) >= 1e-3 * np.linalg.norm(game.B):
        # C ~ 0 (a shrunk draw, down to 1e-255) makes (i) hold for every
        # representable Rv; give player 2 a real input instead.
        C = 0.1 * np.eye(game.d, game.m2)
    w, U = np.linalg.eigh(game.Rv)
    Rv_ihalf = (U / np.sqrt(w)) @ U.T
    s = float(np.linalg.eigvalsh(Rv_ihalf @ C.T @ game.Q @ C @ Rv_ihalf)[-1])
    bad = game.replace(C=C, Rv=theta * s * game.Rv, name="Rv-scaled")
    out, _ = check_assumption_1(bad)
    margin = None if out["margins"] is None else out["margins"]["Rv_minus_CtPC_min_eig"]
    record(RESULT, LABEL, "broken: Rv scaled below C^T Q C", passed=out["i"], broken=True,
           margin=margin, instance=f"{_desc(bad)} theta={theta:.3g}")
    assert out["report_matches"], out
    assert not out["i"], out


@pytest.mark.parametrize("n", [1, 2])
def test_check_rejects_a_wrong_report(n):
    """The consistency part of the check can fail: a report whose P* is
    perturbed (a non-solution) has a large GARE residual."""
    game = paper_case(n)
    sol = solve_gare(game)
    res, _, _ = _block_gare(game, sol.P * (1 + 1e-6))
    record(RESULT, LABEL, "broken: perturbed P* has GARE residual", passed=res <= RES_RTOL,
           broken=True, ratio=res, instance=f"case{n}")
    assert res > RES_RTOL


#: Counterexamples hypothesis found -- to lqverify, not to the paper -- kept
#: as explicit examples.  Scalar games whose GARE has no real solution (the
#: quadratic s P^2 + (1 - Q s - a^2) P - Q = 0 with
#: s = b^2/Ru - c^T Rv^{-1} c < 0 has a negative discriminant).  solve_gare
#: used to return a "P*" with relative GARE residual ~0.3 for them -- for the
#: first, found in games() (d=1, m1=1, m2=2), with status "solved"; the
#: second came from the broken variant above.  It now raises.
NO_SOLUTION_GAMES = [
    dict(A=[[0.8125]], B=[[1.0]], C=[[0.453125, 0.34375]], Q=[[0.31622777]], Ru=[[0.45315836]],
         Rv=np.diag([0.1154782, 0.13335214]), Sigma0=[[1.0]]),
    dict(A=[[1.0]], B=[[1.0]], C=[[0.1]], Q=[[1.0]], Ru=[[1.0]], Rv=[[0.005]], Sigma0=[[1.0]]),
]


@pytest.mark.parametrize("data", NO_SOLUTION_GAMES, ids=["games()-find", "Rv-scaled-find"])
def test_found_games_without_a_GARE_solution_fail_i(data):
    game = ZeroSumLQGame(**data, name="no-GARE-solution")
    a, b, Q, Ru = game.A[0, 0], game.B[0, 0], game.Q[0, 0], game.Ru[0, 0]
    s = b * b / Ru - float((game.C @ np.linalg.solve(game.Rv, game.C.T))[0, 0])
    assert (1 - Q * s - a * a) ** 2 + 4 * s * Q < 0  # no real GARE solution exists
    with pytest.raises(NoStabilizingSolutionError, match="found no solution"):
        solve_gare(game)
    out, _ = check_assumption_1(game)
    record(RESULT, LABEL, "found example: no GARE solution => (i) fails", passed=not out["i"],
           instance=_desc(game))
    assert not out["i"] and not out["is_solution"], out


def test_found_badly_scaled_draw_is_solved_by_doubling_and_refused_by_qz():
    """Raw data hypothesis once drew for games(): the raw B cancelled the
    strategy's lift ``B + I[:, :m1]``, leaving ``B = [1.1e-16; 1.8e-274]``.
    scipy's QZ returns entries ~1e241 there; solve_gare used to report them
    with a NaN residual, then refused (NoStabilizingSolutionError) at every
    halving of C.  The game is well posed (A = 0.917 I is stable), and the
    doubling solver, which never forms the badly scaled pencil, solves it:
    the solution is checked against its definitions (GARE residual,
    P* = P_{K*,L*} by policy evaluation, the independent Newton solve).
    Forced to QZ, the solver still refuses rather than report garbage.  The
    strategies now draw raw entries on a 2^-20 grid, where this
    cancellation cannot happen."""
    from lqverify import evaluate

    A = 0.9174254746505179 * np.eye(2)
    B = np.array([[1.1102230246251565e-16], [1.7599550986332289e-274]])
    C = np.array([[-0.11869551394563158, 0.0], [0.0, 0.0]])
    Q = np.array([[1.0, -2.4344042346229172e-17], [-2.4344042346229172e-17, 1.0]])
    game, _ = shrink_C_until_assumption_1(A, B, C, Q, np.eye(1), np.eye(2), np.eye(2),
                                          max_halvings=3)
    sol = solve_gare(game, cross_check=True)
    assert sol.status == "solved" and sol.method.startswith("sda")
    assert sol.riccati_residual <= 1e-14
    np.testing.assert_allclose(evaluate(game, sol.K, sol.L).P, sol.P, rtol=1e-13, atol=0)
    assert sol.cross_check.converged and sol.cross_check.relative_difference <= 1e-13
    with np.errstate(all="ignore"), pytest.raises(NoStabilizingSolutionError):
        solve_gare(game, method="qz")


# --- What games() promises, where the promise binds ---------------------------
#
# At the default margins (0.1) most raw draws already meet them, so a
# generator that ignored one margin would pass the test above on its 15
# derandomized draws.  With one margin 0.9 and the other 0 the raw draws
# rarely meet it, and the halving of C is driven by that one margin alone
# (with both at 0.9, the (i) margin forces C so small that (ii) holds by
# itself, and a disabled (ii) test went unseen): a disabled margin shows.

@pytest.mark.parametrize("margin_i, margin_ii", [(0.9, 0.0), (0.0, 0.9)])
@settings(max_examples=max(40, settings().max_examples))
@given(data=st.data())
def test_games_keep_their_margins_where_the_margins_bind(margin_i, margin_ii, data):
    game, _ = data.draw(games(margin_i=margin_i, margin_ii=margin_ii), label="game")
    out, _ = check_assumption_1(game)
    m = out["margins"]
    rel_i = m["Rv_minus_CtPC_min_eig"] / np.linalg.eigvalsh(game.Rv)[0]
    rel_ii = m["Q_minus_LtRvL_min_eig"] / np.linalg.eigvalsh(game.Q)[0]
    record(RESULT, LABEL, f"games(margin_i={margin_i}, margin_ii={margin_ii}) keep both margins",
           passed=bool(rel_i >= margin_i and rel_ii >= margin_ii),
           margin=min(rel_i - margin_i, rel_ii - margin_ii), instance=_desc(game))
    assert rel_i >= margin_i * (1 - 1e-12) and rel_ii >= margin_ii * (1 - 1e-12), (rel_i, rel_ii)
