r"""Lemma 8 (``lemma:proj_prop``): the projections ``P^GD``, ``P^NG``,
``P^GN`` onto ``Omega`` (``equ:def_proj_GD``, ``_NG``, ``_GN``) are firmly
non-expansive in their own metrics: for all ``L1``, ``L2``,

.. math::

    \langle L_1 - L_2, P(L_1) - P(L_2)\rangle_{M,S} \ge \|P(L_1) - P(L_2)\|_{M,S}^2,
    \qquad \langle X, Y\rangle_{M,S} = \operatorname{tr}(M X S Y^T),

with ``(M, S) = (I, I)``, ``(I, Sigma)``, ``(W, Sigma)`` (the paper writes the
GN metric as ``tr(W^{1/2} X Sigma Y^T W^{1/2})``, the same number).

How it is checked.  Games from :func:`lqverify.strategies.games`,
``zeta = f lambda_min(Q)`` with ``f`` in ``[0.1, 0.9]``, ``Sigma`` and ``W``
from :func:`lqverify.strategies.spd_matrices` (condition ``<= 10``; the
lemma holds for any SPD weights, not only ``Sigma_{K(L),L}``, ``W_L``), and
``L1``, ``L2`` drawn at up to three times the boundary of ``Omega`` (so the
projection is active or not).  The check on a projection map ``P``: both
``P(Li)`` lie in ``Omega`` (margin ``>= 0`` up to rounding of the
eigenvalue) and the inequality holds up to ``tol``, where ``tol`` is what
the certified inexactness of the computed projections can explain: each
:func:`lqverify.projections.project` result carries a duality gap with
``||P_computed - P_exact||_{M,S} <= delta = sqrt(gap)``, which moves the two
sides by at most ``(delta1 + delta2)(||L1 - L2|| + 2 ||P1 - P2|| + delta1 + delta2)``;
a rounding floor of ``FLOOR_ULPS`` ulps of the products is added.

Broken inputs, rejected by the same check: the projection onto the wrong
set (``zeta / 2`` instead of ``zeta``; with ``L~`` outside that larger set
its result lies on its boundary, where the ``Omega`` margin is
``-zeta / 2``), and the plain scaling ``L -> 2 L`` (the inequality reads
``2 ||L1 - L2||^2 >= 4 ||L1 - L2||^2``).

Nothing of the "there exists a constant" kind here.
"""

import copy

import numpy as np
from hypothesis import event, given, reject
from hypothesis import strategies as st

from lqverify.certificates import seal, verify
from lqverify.projections import omega_margin, project
from lqverify.strategies import games, spd_matrices, grid_arrays

from ._certs import assert_checks_named, failed_checks, to_float, to_hex
from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"



EPS = float(np.finfo(float).eps)
#: Rounding of the traces tr(M X S Y^T) (d, m2 <= 4): ~d^2 eps relative to
#: ||X|| ||Y|| in the metric; 1e3 ulps is generous.
FLOOR_ULPS = 1e3
#: Eigenvalue rounding for the membership test, as in Lemma 5.
MARGIN_ULPS = 100.0


def _ip(M, S, X, Y):
    return float(np.sum((M @ X @ S) * Y))


def _norm(M, S, X):
    return float(np.sqrt(max(_ip(M, S, X, X), 0.0)))


def firm_nonexpansive_check(game, zeta, M, S, L1, L2, P1, P2, delta1=0.0, delta2=0.0):
    """Membership of ``P1``, ``P2`` in Omega and the firm non-expansiveness
    inequality.  Returns ``(passed, slack, membership_margin)``; ``slack`` is
    ``<L1-L2, P1-P2> - ||P1-P2||^2`` plus ``tol`` (>= 0 passes)."""
    dL, dP = L1 - L2, P1 - P2
    lhs, rhs = _ip(M, S, dL, dP), _ip(M, S, dP, dP)
    nL, nP, dd = _norm(M, S, dL), _norm(M, S, dP), delta1 + delta2
    tol = dd * (nL + 2 * nP + dd) + FLOOR_ULPS * EPS * (nL * nP + nP * nP)
    slack = lhs - rhs + tol
    member = min(omega_margin(game, P, zeta) for P in (P1, P2))
    big = max(np.linalg.norm(P, 2) for P in (P1, P2))
    m_tol = MARGIN_ULPS * game.d * EPS * (np.linalg.norm(game.Q, 2) + np.linalg.norm(game.Rv, 2) * big**2)
    return bool(slack >= 0 and member >= -m_tol), float(slack), float(member)


def _metric(kind, Sigma, W, game):
    M = W if kind == "gn" else np.eye(game.m2)
    S = Sigma if kind in ("ng", "gn") else np.eye(game.d)
    return M, S


def _scale_to(game, zeta, G, s):
    """``s`` times the boundary point of ``Omega(zeta)`` in the direction ``G``."""
    w, U = np.linalg.eigh(game.Q - zeta * np.eye(game.d))
    S_ihalf = (U / np.sqrt(w)) @ U.T
    Rv_half = np.linalg.cholesky(game.Rv).T
    return s * G / np.linalg.norm(Rv_half @ G @ S_ihalf, 2)


@st.composite
def instances(draw, s_range=(0.0, 3.0), zeta_factor=1.0):
    game, sol = draw(games())
    zeta = draw(st.floats(0.1, 0.9)) * float(np.linalg.eigvalsh(game.Q)[0])
    kind = draw(st.sampled_from(["gd", "ng", "gn"]))
    Sigma = draw(spd_matrices(game.d))
    W = draw(spd_matrices(game.m2))
    E = np.eye(game.m2, game.d)
    Ls = []
    for i in range(2):
        G = draw(grid_arrays((game.m2, game.d)))
        if not np.linalg.norm(G) > 1e-6:
            G = E if i == 0 else -np.ones_like(E)  # distinct fixed directions
        Ls.append(_scale_to(game, zeta_factor * zeta, G, draw(st.floats(*s_range))))
    L1, L2 = Ls
    if np.array_equal(L1, L2):
        L2 = L1 + _scale_to(game, zeta, E, 0.5)
    return game, zeta, kind, Sigma, W, L1, L2


def _desc(game, kind, r1, r2):
    return f"d={game.d} m2={game.m2} kind={kind} active=({r1.active},{r2.active})"


@given(instances())
def test_projections_are_firmly_nonexpansive(inst):
    game, zeta, kind, Sigma, W, L1, L2 = inst
    M, S = _metric(kind, Sigma, W, game)
    r1 = project(game, L1, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    r2 = project(game, L2, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    d1, d2 = np.sqrt(r1.gap), np.sqrt(r2.gap)
    passed, slack, member = firm_nonexpansive_check(game, zeta, M, S, L1, L2, r1.L, r2.L, d1, d2)
    scale = max(_norm(M, S, L1 - L2) ** 2, np.finfo(float).tiny)
    record(RESULT, LABEL, f"firm non-expansiveness of P^{kind.upper()}", passed=passed,
           margin=slack / scale, ratio=max(d1, d2), instance=_desc(game, kind, r1, r2))
    assert passed, (slack, member, d1, d2)


@given(instances(s_range=(1.5, 3.0), zeta_factor=0.5))
def test_broken_projection_onto_the_wrong_set_is_rejected(inst):
    game, zeta, kind, Sigma, W, L1, L2 = inst
    M, S = _metric(kind, Sigma, W, game)
    r1 = project(game, L1, zeta=zeta / 2, kind=kind, Sigma=Sigma, W=W)
    r2 = project(game, L2, zeta=zeta / 2, kind=kind, Sigma=Sigma, W=W)
    passed, slack, member = firm_nonexpansive_check(game, zeta, M, S, L1, L2, r1.L, r2.L,
                                                    np.sqrt(r1.gap), np.sqrt(r2.gap))
    record(RESULT, LABEL, "broken: projection onto Omega(zeta/2) instead of Omega(zeta)",
           passed=passed, broken=True, margin=member / zeta, instance=_desc(game, kind, r1, r2))
    assert not passed
    assert member <= -zeta / 2 * (1 - 1e-6)  # on the boundary of Omega(zeta/2)


@given(instances())
def test_broken_scaling_map_is_rejected(inst):
    game, zeta, kind, Sigma, W, L1, L2 = inst
    M, S = _metric(kind, Sigma, W, game)
    if not _ip(M, S, L1 - L2, L1 - L2) > 1e3 * np.finfo(float).tiny:
        # (Nearly) equal points: both sides vanish, or underflow, for every
        # map (the thorough profile drew L1 = 0, L2 = -3.5e-293); the broken
        # map cannot be told apart there.
        event("rejected: ||L1 - L2||^2 is 0 in floating point")
        reject()
    passed, slack, member = firm_nonexpansive_check(game, zeta, M, S, L1, L2, 2 * L1, 2 * L2)
    scale = max(_norm(M, S, L1 - L2) ** 2, np.finfo(float).tiny)
    record(RESULT, LABEL, "broken: 'projection' L -> 2 L", passed=passed, broken=True,
           margin=slack / scale, instance=f"d={game.d} m2={game.m2} kind={kind}")
    assert not passed
    assert slack < 0  # the inequality itself fails, not only membership


# --- Each projection against an independent solve in its own metric -------
#
# Firm non-expansiveness and membership hold in *any* metric, and the
# projection's own optimality check uses the metric the code chose: neither
# sees a projection computed in the wrong metric.  So the projection is
# compared with an independent cvxpy solve of its definition,
#   min tr(M (L - L~) S (L - L~)^T)  s.t.  [[Q - zeta I, L^T], [L, Rv^-1]] >= 0,
# (equ:def_proj_GD, _NG, _GN): lqverify's point must be feasible and its
# objective, in the metric of its kind, must not exceed the SDP's.

def _sdp_projection(game, L_tilde, zeta, M, S):
    import cvxpy as cp

    d, m2 = game.d, game.m2
    L = cp.Variable((m2, d))
    Mh = np.linalg.cholesky(M).T
    Sh = np.linalg.cholesky(S)
    schur = cp.bmat([[game.Q - zeta * np.eye(d), L.T], [L, np.linalg.inv(game.Rv)]])
    prob = cp.Problem(cp.Minimize(cp.sum_squares(Mh @ (L - L_tilde) @ Sh)),
                      [(schur + schur.T) / 2 >> 0])
    prob.solve(solver="CLARABEL")
    return prob.value


@given(games(d=st.integers(1, 3), m1=st.just(1), m2=st.integers(1, 2)), st.data())
def test_each_projection_matches_an_independent_solve_in_its_metric(drawn, data):
    game, sol = drawn
    zeta = 0.5 * float(np.linalg.eigvalsh(game.Q)[0])
    G = data.draw(grid_arrays((game.m2, game.d)))
    L_tilde = 3.0 * (G + sol.L)
    S = data.draw(spd_matrices(game.d, cond=10.0))
    W = data.draw(spd_matrices(game.m2, cond=10.0))
    for kind, M, Sm in (("gd", np.eye(game.m2), np.eye(game.d)), ("ng", np.eye(game.m2), S),
                        ("gn", W, S)):
        res = project(game, L_tilde, zeta=zeta, kind=kind,
                      Sigma=None if kind == "gd" else S, W=W if kind == "gn" else None)
        assert omega_margin(game, res.L, zeta) >= 0.0
        D = res.L - L_tilde
        f_ours = float(np.trace(M @ D @ Sm @ D.T))
        f_sdp = _sdp_projection(game, L_tilde, zeta, M, Sm)
        scale = float(np.trace(M @ L_tilde @ Sm @ L_tilde.T)) + 1.0
        assert f_ours <= f_sdp + 1e-6 * scale, (kind, f_ours, f_sdp)
        record(RESULT, LABEL, f"{kind} projection vs an independent SDP", passed=True,
               margin=(f_sdp - f_ours) / scale, instance=f"d={game.d}")


# --- the checker's projection claim (issue 14) ------------------------------------
# Certificates of each projection verify, their gap f(L_hat) - g(Z) is small
# and f(L_hat) - gap is at most the true squared distance from the
# independent cvxpy solve.  Weak duality makes every dual factor a valid
# bound, so a drawn (not optimal) Z_factor must still give gap >= f(L_hat) -
# dist^2 (a wrong dual formula in the checker would not); L_hat outside Omega
# must fail L_hat_in_Omega.

@given(games(d=st.integers(1, 3), m1=st.just(1), m2=st.integers(1, 2)), st.data())
def test_projection_certificates_bound_the_true_distance_for_any_dual(drawn, data):
    from lqverify.certificates.producer import certify_projection
    from lqverify.strategies import spd_matrices

    game, sol = drawn
    zeta = 0.5 * float(np.linalg.eigvalsh(game.Q)[0])
    L_tilde = 3.0 * (data.draw(grid_arrays((game.m2, game.d)), label="G") + sol.L)
    S = data.draw(spd_matrices(game.d, cond=10.0), label="Sigma")
    W = data.draw(spd_matrices(game.m2, cond=10.0), label="W")
    for kind, M, Sm in (("gd", np.eye(game.m2), np.eye(game.d)), ("ng", np.eye(game.m2), S),
                        ("gn", W, S)):
        res = certify_projection(game, L_tilde, zeta=zeta, kind=kind,
                                 Sigma=None if kind == "gd" else S, W=W if kind == "gn" else None)
        report = verify(res.certificate)
        assert report.valid, (kind, [c.name for c in report.failed_checks()])
        assert_checks_named(report)
        L_hat = to_float(res.certificate["witness"]["L_hat"])
        D = L_hat - L_tilde
        scale = float(np.trace(M @ L_tilde @ Sm @ L_tilde.T)) + 1.0
        # the gap bounds ||L_hat - P||^2 <= f(L_hat) - dist^2 ... so
        # f(L_hat) - gap <= dist^2 = f(P), with f(P) from the independent solve
        f_hat = float(np.trace(M @ D @ Sm @ D.T))
        dist2 = _sdp_projection(game, L_tilde, zeta, M, Sm)
        gap = float(report.derived["gap_float"])
        assert gap <= 1e-6 * scale and f_hat - gap <= dist2 + 1e-6 * scale, (kind, gap, f_hat, dist2)
        # Each number the checker reports is its definition: zeta's margin is
        # zeta, the gap check's margin the derived gap, sqrt(gap) rounded up;
        # the conclusion names the metric and the bound.
        checks = {c.name: c for c in report.checks}
        zeta_c = float.fromhex(res.certificate["parameters"]["zeta"])
        assert checks["zeta_positive"].margin_float == zeta_c
        assert checks["duality_gap_nonnegative"].margin_float == gap
        assert checks["duality_gap_nonnegative"].detail == ""
        eps_up = report.derived["eps_upper_float"]
        assert np.sqrt(gap) <= eps_up <= np.sqrt(gap) * (1 + 1e-12) + 1e-300
        metric = {"gd": "M = I, S = I", "ng": "M = I, S = Sigma", "gn": "M = W, S = Sigma"}[kind]
        assert metric in report.conclusion and f"<= {eps_up!r} (sqrt(gap) rounded up)" in \
            report.conclusion and "None" not in report.conclusion, report.conclusion
        # With a stated bound on the gap: it holds at twice the gap, fails at half
        # (unless the gap is exactly 0, as for an exact projection).
        for factor, holds in ((2.0, True), (0.5, gap == 0)):
            bounded = copy.deepcopy(res.certificate)
            bounded["parameters"]["eps_sq_bound"] = float.hex(factor * gap)
            rep_b = verify(seal(bounded))
            gb = {c.name: c for c in rep_b.checks}["gap_bound"]
            assert rep_b.valid is holds and gb.passed is holds, (kind, factor, gb)
            assert abs(gb.margin_float - (factor - 1.0) * gap) <= 1e-9 * gap
            assert rep_b.derived["eps_sq_bound_float"] == factor * gap
        # zeta = 0: Omega's margin must be positive.
        flat = copy.deepcopy(res.certificate)
        flat["parameters"]["zeta"] = float.hex(0.0)
        assert "zeta_positive" in failed_checks(flat)
        # L_hat := L_tilde outside Omega: f = 0 below the dual's value, a
        # negative gap, which the detail names (and no distance is derived).
        inside = copy.deepcopy(res.certificate)
        inside["witness"]["L_hat"] = res.certificate["parameters"]["L_tilde"]
        rep_n = verify(seal(inside))
        if float(rep_n.derived["gap_float"]) < 0:
            event("L_hat := L_tilde gives a negative gap")
            dg = {c.name: c for c in rep_n.checks}["duality_gap_nonnegative"]
            assert not dg.passed and dg.detail.startswith("a negative gap contradicts weak duality")
            assert "eps_upper_float" not in rep_n.derived
            assert "sqrt(gap)" not in rep_n.conclusion and "None" not in rep_n.conclusion
        # any other dual factor still bounds (weak duality), never below f_hat - dist^2
        broken = copy.deepcopy(res.certificate)
        Y = to_float(broken["witness"]["Z_factor"]) if broken["witness"]["Z_factor"] else None
        if Y is not None and Y.size:
            Y2 = Y * data.draw(st.floats(0.25, 4.0), label="scale") + 0.1 * data.draw(
                grid_arrays(Y.shape), label="dY")
            broken["witness"]["Z_factor"] = to_hex(Y2)
            rep2 = verify(seal(broken))
            gap2 = float(rep2.derived["gap_float"])
            assert gap2 >= f_hat - dist2 - 1e-6 * scale, (kind, gap2, f_hat - dist2)
        # L_hat outside Omega: the claim's hypothesis fails
        broken = copy.deepcopy(res.certificate)
        far = L_hat + 10.0 * (1.0 + np.abs(L_hat).max()) * np.ones_like(L_hat)
        broken["witness"]["L_hat"] = to_hex(far)
        assert "L_hat_in_Omega" in failed_checks(broken)
        # A metric or Rv that is not positive definite: the dual cannot be
        # evaluated, and the gap checks fail as "not evaluated", whichever
        # of the three it is.
        edited = []
        for where, key in (("game", "Rv"), ("parameters", "Sigma"), ("parameters", "W")):
            if key not in broken[where]:
                continue
            edited.append(key)
            broken = copy.deepcopy(res.certificate)
            broken[where][key] = to_hex(-to_float(broken[where][key]))
            broken["parameters"]["eps_sq_bound"] = float.hex(2 * gap + 1.0)
            rep3 = verify(seal(broken))
            pd_check = {"Rv": "game_Rv_pd", "Sigma": "Sigma_pd", "W": "W_pd"}[key]
            failed = {c.name: c for c in rep3.failed_checks()}
            assert not rep3.valid and pd_check in failed, (kind, key, list(failed))
            gap_checks = ["duality_gap_nonnegative", "gap_bound"]
            assert all(n in failed for n in gap_checks), (kind, key, list(failed))
            for n in gap_checks:
                assert failed[n].detail.startswith("not evaluated: Rv, Sigma and W must be "
                                                   "positive definite"), failed[n].detail
                assert failed[n].passed is False and not failed[n].informational
            assert_checks_named(rep3)
        assert len(edited) == {"gd": 1, "ng": 2, "gn": 3}[kind], (kind, edited)
    record(RESULT, LABEL, "projection: valid, gap bounds the true distance for any dual",
           passed=True, instance=f"d={game.d}")


# --- the public duality functions are their definitions (issue 14) ---------------
# projection_objective, dual_objective, kkt_residual, certify and in_omega are
# what the projections' optimality rests on (and what users call to check
# their own projections); each is compared here with the formula of its
# docstring, written out independently, and the dual with the Lagrangian it
# is the minimum of:  g(Z) = min_L f(L) - <Z, Phi(L)>,
# Phi(L) = [[Q - zeta I, L^T], [L, Rv^{-1}]]  (Phi(L) >= 0 iff L in Omega).

def _phi(game, zeta, L):
    return np.block([[game.Q - zeta * np.eye(game.d), L.T], [L, np.linalg.inv(game.Rv)]])


def _kkt_by_docstring(game, zeta, M, S, L_tilde, L, Lam):
    Qz = game.Q - zeta * np.eye(game.d)
    MLS, MLtS, RLL = M @ L @ S, M @ L_tilde @ S, game.Rv @ L @ Lam
    terms = sum(np.linalg.norm(t) for t in (MLS, MLtS, RLL))
    stationarity = np.linalg.norm(MLS - MLtS + RLL) / terms if terms else 0.0
    LRL = L.T @ game.Rv @ L
    lam = np.linalg.eigvalsh((Lam + Lam.T) / 2)
    scale_C = np.linalg.norm(Qz) + np.linalg.norm(LRL)
    compl = (np.linalg.norm((Qz - LRL) @ Lam) / (scale_C * np.linalg.norm(Lam))
             if np.linalg.norm(Lam) > 0 else 0.0)
    margin = np.linalg.eigvalsh(Qz - LRL)[0]
    primal = max(0.0, -margin) / (np.linalg.norm(game.Q, 2) + np.linalg.norm(LRL, 2) + zeta)
    spec = max(abs(lam[0]), abs(lam[-1]))
    dual = max(0.0, -lam[0]) / spec if spec > 0 else 0.0
    return max(stationarity, compl, primal, dual)


@given(games(d=st.integers(1, 3), m1=st.just(1), m2=st.integers(1, 2)), st.data())
def test_the_duality_functions_are_their_definitions(drawn, data):
    from lqverify.projections import (certify, dual_objective, in_omega, kkt_residual,
                                      projection_objective)

    game, sol = drawn
    d, m2 = game.d, game.m2
    lam_Q = float(np.linalg.eigvalsh(game.Q)[0])
    zeta = data.draw(st.floats(0.1, 0.9), label="zeta/lambda_min(Q)") * lam_Q
    kind = data.draw(st.sampled_from(["gd", "ng", "gn"]), label="kind")
    Sigma = data.draw(spd_matrices(d, cond=10.0), label="Sigma")
    W = data.draw(spd_matrices(m2, cond=10.0), label="W")
    M, S = _metric(kind, Sigma, W, game)
    kw = dict(kind=kind, Sigma=None if kind == "gd" else Sigma, W=W if kind == "gn" else None)
    L_tilde = 3.0 * (data.draw(grid_arrays((m2, d)), label="G") + sol.L)
    L = data.draw(grid_arrays((m2, d)), label="L")

    def f(X):
        return float(np.trace(M @ (X - L_tilde) @ S @ (X - L_tilde).T))

    scale = f(np.zeros_like(L)) + f(L) + 1.0
    assert abs(projection_objective(game, L_tilde, L, **kw) - f(L)) <= 1e-12 * scale

    # g(Z) at a drawn PSD Z: the Lagrangian's value at its minimizer
    # L~ + M^{-1} Z21 S^{-1}, and no more than the Lagrangian anywhere else.
    Y = data.draw(grid_arrays((d + m2, d + m2)), label="Y")
    Z = Y @ Y.T
    g = dual_objective(game, L_tilde, Z, zeta=zeta, **kw)
    L_min = L_tilde + np.linalg.solve(M, Z[d:, :d]) @ np.linalg.inv(S)

    def lagrangian(X):
        return f(X) - float(np.sum(Z * _phi(game, zeta, X)))

    big = scale + np.linalg.norm(Z) * (np.linalg.norm(_phi(game, zeta, L_min)) + 1.0)
    assert abs(g - lagrangian(L_min)) <= 1e-9 * big, (g, lagrangian(L_min))
    assert lagrangian(L) >= g - 1e-9 * big
    # weak duality at the (feasible) projection
    res = project(game, L_tilde, zeta=zeta, **kw)
    assert g <= f(res.L) + 1e-9 * big

    # in_omega is lambda_min(Q - L^T Rv L) >= zeta, decided away from ties;
    # on its boundary (L = 0, zeta = lambda_min(Q): margin exactly 0) it holds.
    for X in (L, res.L, L_tilde):
        m = float(np.linalg.eigvalsh(game.Q - X.T @ game.Rv @ X)[0]) - zeta
        if abs(m) > 1e-9 * (np.linalg.norm(game.Q, 2) + zeta):
            assert in_omega(game, X, zeta) is (m > 0), (m, in_omega(game, X, zeta))
    assert in_omega(game, np.zeros((m2, d)), lam_Q) is True
    assert omega_margin(game, np.zeros((m2, d)), lam_Q) == 0.0

    # kkt_residual: the four residuals of its docstring, at the projection with
    # its multiplier, at a drawn L with a drawn (indefinite) multiplier.
    Lams = [res.Lam] if res.Lam is not None else []
    Lams.append(data.draw(grid_arrays((d, d)), label="Lam"))
    for X, Lam in ((res.L, Lams[0]), (L, Lams[-1])):
        Lam = (Lam + Lam.T) / 2
        mine = _kkt_by_docstring(game, zeta, M, S, L_tilde, X, Lam)
        ours = kkt_residual(game, L_tilde, X, Lam, zeta=zeta, **kw)
        # (both are relative residuals, dimensionless: rounding of ~1e-14 absolute)
        assert abs(ours - mine) <= 1e-8 * mine + 1e-13, (ours, mine)

    # certify: each field is its definition, at the projection and at L.
    for X in (res.L, L):
        cert = certify(game, L_tilde, X, zeta=zeta, **kw)
        margin = omega_margin(game, X, zeta)
        assert cert.margin == margin
        assert abs(cert.objective - f(X)) <= 1e-12 * scale
        assert cert.dual_bound == dual_objective(game, L_tilde, cert.Z, zeta=zeta, **kw)
        if margin >= 0:
            assert cert.gap == max(cert.objective - cert.dual_bound, 0.0)
        else:
            assert cert.gap == float("inf")
        f0 = f(np.zeros_like(X))
        rel = cert.gap / f0 if f0 > 0 else (0.0 if cert.gap == 0 else np.inf)
        assert cert.relative_gap == rel or abs(cert.relative_gap - rel) <= 1e-12 * rel, (cert, rel)
        assert cert.kkt_residual == kkt_residual(game, L_tilde, X, cert.Lam, zeta=zeta, **kw)
        # Z is built from Lam as [I; -Rv X] Lam [I; -Rv X]^T (no V0 part: zeta < lambda_min(Q))
        T = np.vstack([np.eye(d), -game.Rv @ X])
        assert np.allclose(cert.Z, T @ cert.Lam @ T.T, rtol=1e-12, atol=1e-12 * np.linalg.norm(cert.Z))
    record(RESULT, LABEL, "duality functions are their definitions", passed=True,
           instance=f"d={d} m2={m2} kind={kind}")


# --- the SDP path agrees with the dual Newton, and its polish is Newton -----------
# The two ways project() computes a projection are independent solves of
# equ:def_proj_*: the dual Newton from L~ (method "newton"), and the SDP
# (Clarabel) whose point, accurate to ~1e-8, is polished by semismooth
# Newton on the projection's fixed-point equation (method "sdp+newton").
# Both must give the projection within their certified distances, and the
# polish, a Newton method started this close, must reach rounding level in
# a few steps (seen: 2 in 150 random draws; POLISH_NEWTON_STEPS allows 5x):
# a wrong Jacobian or step makes it linear at best, and the slow FISTA
# fallback would take over.

#: Most semismooth Newton steps the polish may take from the SDP's point.
POLISH_NEWTON_STEPS = 10


@given(instances(s_range=(1.2, 3.0)))
def test_the_sdp_path_agrees_with_the_dual_newton_and_polishes_in_a_few_newton_steps(inst):
    game, zeta, kind, Sigma, W, L1, _ = inst
    M, S = _metric(kind, Sigma, W, game)
    kw = dict(kind=kind, Sigma=None if kind == "gd" else Sigma, W=W if kind == "gn" else None)
    a = project(game, L1, zeta=zeta, **kw)
    b = project(game, L1, zeta=zeta, method="sdp", **kw)
    assert a.active and b.active and a.kind == b.kind == kind
    assert a.method == "newton" and a.polished and a.solver == "" and a.converged, a.message
    assert b.method == "sdp+newton" and b.polished and b.converged, b.message
    assert b.solver.startswith("CLARABEL") and b.status == "optimal"
    assert 1 <= b.polish_iterations <= POLISH_NEWTON_STEPS, b.polish_iterations
    dist = _norm(M, S, a.L - b.L)
    bound = np.sqrt(a.gap) + np.sqrt(b.gap) + 1e3 * EPS * (1.0 + _norm(M, S, a.L))
    assert dist <= bound, (dist, bound)
    # polish=False: the SDP's own point, certified to about 1e-6
    c = project(game, L1, zeta=zeta, polish=False, **kw)
    assert c.method == "sdp" and not c.polished and c.polish_iterations == 0
    assert _norm(M, S, c.L - a.L) <= np.sqrt(c.gap) + np.sqrt(a.gap) + 1e3 * EPS * (1.0 + _norm(M, S, a.L))
    record(RESULT, LABEL, f"{kind} projection: the SDP path agrees with the dual Newton",
           passed=True, margin=(bound - dist) / max(bound, EPS), ratio=b.polish_iterations,
           instance=f"d={game.d} m2={game.m2}")
