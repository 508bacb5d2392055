r"""Lemma 8 (``lemma:proj_prop``), the projections as computed: each solver
that :func:`lqverify.projections.project` uses is checked against the
definition of what it computes, and each path of ``project`` against what
its result says it did.  (``test_lemma08_proj_prop`` checks the lemma
itself -- firm non-expansiveness -- and the independent SDP solve.)

In the coordinates ``N = Rv^{1/2} L V1 D^{-1/2}`` of the solvers the
projection is ``min <N, A N B> - 2 <N, G>`` over the spectral-norm ball
``||N||_2 <= 1``, and ``N*`` is its minimizer exactly when it is a fixed
point of projected gradient for one (every) step ``t > 0``:

.. math::

    N^* = \Pi(N^* - t (A N^* B - G)),
    \qquad \Pi(Y) = U \min(\Sigma, 1) V^T \ \ (Y = U \Sigma V^T),

the nearest point of the ball (a convex set: ``<Y - Pi(Y), X - Pi(Y)> <= 0``
for every ``X`` in it).  Checked here, on drawn ``A``, ``B`` (condition up
to 100, norms from 0.01 to 10; ``B`` diagonal or not, as for ``"gd"`` or
the weighted metrics) and ``G`` putting the unconstrained minimizer inside
or up to 4 times outside the ball:

* ``_ball`` is ``Pi`` (its singular values, the variational inequality)
  and ``_ball_jacobian`` its derivative (central differences, away from
  the kink);
* the dual Newton (``_dual_newton``; its barrier phase forced too), the
  primal semismooth Newton of the polish (``_newton``) and its fallback
  (``_fista``) each return the fixed point to rounding and say so, the
  Newton methods in few steps (quadratic convergence: from ``1e-7`` away
  the polish needs at most 3);
* ``_into_omega`` returns the largest multiple ``t L`` in ``Omega`` (to a
  few ulps of ``t``) with its margin;
* every path of ``project`` (inactive, ``Omega = {0}``, the dual Newton,
  its polish when its point fails the certificate, the SDP when the polish
  cannot help, ``method="sdp"``) returns the fields its docstring states,
  each number equal to the public function that defines it.

Broken inputs, rejected by the same checks: the fixed-point test rejects
``N*`` scaled by ``0.9`` (strictly inside, so not stationary, when the
constraint is active), and the derivative check rejects the identity (the
Jacobian inside the ball) when a singular value is above 1.
"""

from unittest import mock

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify import ZeroSumLQGame
from lqverify.projections import (dual_objective, kkt_residual, omega_margin, project,
                                  projection_objective)
from lqverify.strategies import grid_arrays, spd_matrices

from ._record import record
from .test_lemma08_proj_prop import _kkt_by_docstring, _metric

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
EPS = float(np.finfo(float).eps)

#: Fixed-point residual of a solver's answer, relative to ``1 + ||N||``:
#: the solvers stop at 64 ulps of their scale; conditions up to 1e4 of
#: ``A kron B`` allow a few hundred ulps more.
FIXED_RTOL = 1e-11
#: Most iterations seen (original code, 600 draws) times about 2.
DUAL_MAX_ITS, BARRIER_MAX_ITS, NEWTON_FROM_ZERO_MAX_ITS, NEWTON_NEAR_MAX_ITS = 30, 100, 20, 3
#: Newton steps on the natural map allowed after the barrier phase.
AFTER_BARRIER_MAX_ITS = 6


def _pi(Y):
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)
    return (U * np.minimum(s, 1.0)) @ Vt


def _fixed_point_residual(A, B, G, N, t):
    return float(np.linalg.norm(N - _pi(N - t * (A @ N @ B - G)))) / (1.0 + np.linalg.norm(N))


@st.composite
def quadratics(draw, max_cond=100.0):
    """``(A, B, G, s, cond)``: the solvers' problem with the unconstrained
    minimizer at spectral norm ``s``, ``A`` and ``B`` of condition ``<= cond``."""
    m, r = draw(st.integers(1, 3)), draw(st.integers(1, 4))
    cond = draw(st.sampled_from([1.0, 10.0, max_cond]))
    sa, sb = (10.0 ** draw(st.integers(-2, 1)) for x in "AB")
    A = draw(spd_matrices(m, cond=cond, scale=sa))
    if draw(st.booleans()):
        B = np.diag(np.linspace(sb / cond, sb, r)[::-1] if r > 1 else [sb])
    else:
        B = draw(spd_matrices(r, cond=cond, scale=sb))
    D = draw(grid_arrays((m, r)))
    if not np.linalg.norm(D) > 1e-3:
        D = np.eye(m, r)
    s = draw(st.sampled_from([0.5, 1.5, 4.0]))
    Nu = s * D / np.linalg.norm(D, 2)
    return A, B, A @ Nu @ B, s, cond


def _t(A, B):
    return 1.0 / (float(np.linalg.eigvalsh(A)[-1]) * float(np.linalg.eigvalsh(B)[-1]))


@given(quadratics())
def test_the_solvers_return_the_fixed_point_of_projected_gradient(q):
    A, B, G, s, cond = q
    m, r = G.shape
    t = _t(A, B)
    Nu = np.linalg.solve(A, G) @ np.linalg.inv(B)
    N, its, ok = proj._dual_newton(A, B, G, max_iter=proj.NEWTON_MAX_ITER)
    # (at condition 100 the first run can stall and the barrier phase follow)
    assert N.shape == (m, r) and ok and its <= (DUAL_MAX_ITS if cond <= 10 else 100), (its, ok)
    for step in (t, t / 3.0):  # a fixed point for every step
        assert _fixed_point_residual(A, B, G, N, step) <= FIXED_RTOL
    assert np.linalg.norm(N, 2) <= 1.0 + 1e-12
    if s < 1.0:  # the constraint is inactive: the unconstrained minimizer
        assert np.linalg.norm(N - Nu) <= 1e-10 * (1.0 + np.linalg.norm(Nu))
    else:
        assert abs(np.linalg.norm(N, 2) - 1.0) <= 1e-12  # on the sphere
        # broken: the solution scaled inward is not a fixed point
        assert _fixed_point_residual(A, B, G, 0.9 * N, t) > 1e3 * FIXED_RTOL
    # the barrier phase (forced: no first run of Newton on the natural map);
    # it ends so close that Newton on the natural map needs <= 4 more steps
    # (300 of 300 draws; 3 steps: 297), so a broken barrier shows
    if min(m, r) > 1:
        with mock.patch.object(proj, "NATURAL_FIRST_ITER", 0):
            Nb, its_b, ok_b = proj._dual_newton(A, B, G, max_iter=AFTER_BARRIER_MAX_ITS)
        assert ok_b and its_b <= BARRIER_MAX_ITS, (its_b, ok_b)
        assert _fixed_point_residual(A, B, G, Nb, t) <= FIXED_RTOL
        assert np.linalg.norm(Nb - N) <= 1e-8 * (1.0 + np.linalg.norm(N))
    # the polish: semismooth Newton from 0 and from 1e-7 inside; FISTA from 0
    Nn, its_n, ok_n = proj._newton(A, B, G, np.zeros((m, r)), max_iter=proj.NEWTON_MAX_ITER)
    assert ok_n and its_n <= NEWTON_FROM_ZERO_MAX_ITS, (its_n, ok_n)
    assert _fixed_point_residual(A, B, G, Nn, t) <= FIXED_RTOL
    assert np.linalg.norm(Nn, 2) <= 1.0 + 1e-12
    near = (1.0 - 1e-7) * N  # inside the ball: not the solution, whether active or not
    Nn2, its_n2, ok_n2 = proj._newton(A, B, G, near, max_iter=proj.NEWTON_MAX_ITER)
    assert ok_n2 and 1 <= its_n2 <= NEWTON_NEAR_MAX_ITS, (its_n2, ok_n2)
    Nf, its_f, ok_f = proj._fista(A, B, G, np.zeros((m, r)), max_iter=proj.POLISH_MAX_ITER)
    assert ok_f, its_f  # (its rate is 1 - 1/sqrt(kappa): up to ~4000 steps here)
    assert _fixed_point_residual(A, B, G, Nf, t) <= FIXED_RTOL
    for other in (Nn, Nn2, Nf):
        assert np.linalg.norm(other - N) <= 1e-8 * (1.0 + np.linalg.norm(N))
    record(RESULT, LABEL, "the projection's solvers return the fixed point", passed=True,
           ratio=its, instance=f"m={m} r={r} s={s}")


@given(st.integers(1, 3), st.integers(1, 3), st.data())
def test_the_ball_projection_and_its_jacobian_are_their_definitions(m, r, data):
    k = min(m, r)
    # singular values away from 1 and from each other (the map is smooth there)
    sv = np.array(data.draw(st.lists(st.sampled_from([0.2, 0.5, 1.4, 2.5, 4.0]), min_size=k,
                                     max_size=k, unique=True), label="singular values"))
    U = np.linalg.qr(data.draw(grid_arrays((m, m)), label="U") + 2 * np.eye(m))[0]
    V = np.linalg.qr(data.draw(grid_arrays((r, r)), label="V") + 2 * np.eye(r))[0]
    Y = (U[:, :k] * sv) @ V[:, :k].T
    P = proj._ball(Y)
    assert np.allclose(P, (U[:, :k] * np.minimum(sv, 1.0)) @ V[:, :k].T, rtol=0, atol=1e-13)
    if sv.max() < 1.0:
        assert P is Y  # inside: returned as is
    # the nearest point: <Y - P, X - P> <= 0 for X in the ball
    for X in (np.zeros_like(Y), U[:, :k] @ V[:, :k].T, _pi(data.draw(grid_arrays((m, r)), label="X"))):
        assert float(np.sum((Y - P) * (X - P))) <= 1e-12 * (1.0 + np.linalg.norm(Y))
    # tau: singular values in [1 - tau, 1] are moved onto the sphere
    tau = 0.6
    Pt = proj._ball(Y, tau)
    want = np.where(sv >= 1.0 - tau, 1.0, sv)
    if sv.max() >= 1.0 - tau:
        assert np.allclose(Pt, (U[:, :k] * want) @ V[:, :k].T, rtol=0, atol=1e-13)
    # the Jacobian is the derivative (row-major vec), by central differences
    J = proj._ball_jacobian(Y)
    n = m * r
    h = 1e-6
    fd = np.empty((n, n))
    for j in range(n):
        E = np.zeros(n)
        E[j] = h
        E = E.reshape(m, r)
        fd[:, j] = ((proj._ball(Y + E) - proj._ball(Y - E)) / (2 * h)).ravel()
    assert np.allclose(J, fd, rtol=0, atol=1e-6), np.abs(J - fd).max()
    # tau moves nothing here unless a singular value lies in [1 - tau, 1)
    assert np.allclose(proj._ball_jacobian(Y, 0.05), J, rtol=0, atol=1e-12)
    # broken: the identity (the Jacobian inside the ball) when a singular
    # value is above 1
    if sv.max() > 1.0:
        assert not np.allclose(np.eye(n), fd, rtol=0, atol=1e-6)
    record(RESULT, LABEL, "the ball projection and its Jacobian are their definitions",
           passed=True, instance=f"m={m} r={r}")


def _game(Q, Rv):
    d, m2 = Q.shape[0], Rv.shape[0]
    return ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)), Q=Q,
                         Ru=np.eye(1), Rv=Rv)


@st.composite
def projection_problems(draw):
    d, m2 = draw(st.integers(1, 3)), draw(st.integers(1, 2))
    Q = draw(spd_matrices(d, cond=10.0, scale=2.0))
    Rv = draw(spd_matrices(m2, cond=10.0))
    game = _game(Q, Rv)
    zeta = draw(st.sampled_from([0.25, 0.5, 0.9])) \
        * float(np.linalg.eigvalsh(Q)[0])
    kind = draw(st.sampled_from(["gd", "ng", "gn"]))
    Sigma = draw(spd_matrices(d, cond=10.0))
    W = draw(spd_matrices(m2, cond=10.0))
    D = draw(grid_arrays((m2, d)))
    if not np.linalg.norm(D) > 1e-3:
        D = np.ones((m2, d))
    # s times the boundary point of Omega along D
    w, U = np.linalg.eigh(Q - zeta * np.eye(d))
    Rh = np.linalg.cholesky(Rv).T
    s = draw(st.sampled_from([1.5, 3.0]))
    L_tilde = s * D / np.linalg.norm(Rh @ D @ ((U / np.sqrt(w)) @ U.T), 2)
    kw = dict(kind=kind, Sigma=None if kind == "gd" else Sigma, W=W if kind == "gn" else None)
    return game, zeta, L_tilde, kw


def _assert_fields_are_their_definitions(game, zeta, L_tilde, kw, res, interior=True):
    """Each number of an active result equals the public function defining it
    (and, when ``Omega`` has an interior, ``zeta < lambda_min(Q)``, the KKT
    residual and ``Z`` the formulas of their docstrings)."""
    assert res.active is True and res.kind == kw["kind"] and res.status == "optimal"
    assert omega_margin(game, res.L, zeta) >= 0.0  # in Omega exactly, as computed
    f = projection_objective(game, L_tilde, res.L, **kw)
    f0 = projection_objective(game, L_tilde, np.zeros_like(res.L), **kw)
    assert res.objective == f
    assert res.dual_bound == dual_objective(game, L_tilde, res.Z, zeta=zeta, **kw)
    assert res.gap == max(res.objective - res.dual_bound, 0.0)
    assert abs(res.relative_gap - res.gap / f0) <= 1e-12 * res.relative_gap
    assert res.kkt_residual == kkt_residual(game, L_tilde, res.L, res.Lam, zeta=zeta, **kw)
    assert res.residual == res.kkt_residual
    assert np.all(np.linalg.eigvalsh(res.Lam) >= -1e-12 * np.abs(res.Lam).max())
    if interior:
        M, S = _metric(kw["kind"], kw["Sigma"], kw["W"], game)
        mine = _kkt_by_docstring(game, zeta, M, S, L_tilde, res.L, res.Lam)
        assert abs(res.kkt_residual - mine) <= 1e-8 * mine + 1e-13, (res.kkt_residual, mine)
        T = np.vstack([np.eye(game.d), -game.Rv @ res.L])
        assert np.allclose(res.Z, T @ res.Lam @ T.T, rtol=0,
                           atol=1e-12 * (1 + np.abs(res.Z).max()))
    assert res.converged is bool(res.relative_gap <= proj.GAP_RTOL)
    return f0


@given(projection_problems())
def test_the_dual_newton_path_certifies_and_reports_what_it_did(prob):
    game, zeta, L_tilde, kw = prob
    res = project(game, L_tilde, zeta=zeta, **kw)
    _assert_fields_are_their_definitions(game, zeta, L_tilde, kw, res)
    # No SDP on these well-conditioned problems: the dual Newton point is
    # certified at rounding level, or (seen once in 300 draws: two nearly
    # equal eigenvalues of Q, where the fitted multiplier's KKT residual
    # was 1e-9 at a gap of 0) its polish is.
    assert res.method == "newton" and res.polished is True, res.message
    assert res.solver == "" and res.solve_time == 0.0 and res.converged is True
    if res.message == "":
        assert 1 <= res.polish_iterations <= 100  # (the barrier phase may run)
        assert res.relative_gap <= 1e-13 and res.kkt_residual <= proj.NEWTON_KKT_RTOL
    else:
        event("the dual Newton point was polished")
        assert res.message.startswith("the dual Newton point failed its certificate")
        assert res.message.endswith("; polished"), res.message
    # inactive, on the boundary of Omega and inside: L~ itself, nothing solved
    d = game.d
    q = np.linspace(1.0, 2.0, d)
    diag = _game(np.diag(q), game.Rv)  # lambda_min(Q) = 1 exactly
    for g, z, Lt in ((game, zeta, 0.5 * res.L), (game, zeta, res.L),
                     (diag, 1.0, np.zeros_like(L_tilde))):  # the last: margin exactly 0
        inact = project(g, Lt, zeta=z, **kw)
        assert inact.L is not None and np.array_equal(inact.L, Lt)
        assert (inact.active, inact.status, inact.method, inact.message) == (
            False, "inactive", "", ""), inact
        assert (inact.objective, inact.dual_bound, inact.gap, inact.relative_gap,
                inact.kkt_residual, inact.solve_time) == (0.0,) * 6
        assert inact.Z is None and inact.Lam is None and inact.solver == ""
        assert inact.polished is False and inact.converged is True
        assert inact.polish_iterations == 0
    # Omega = {0}: Q = zeta I; any L~ projects to 0, with nothing to solve
    flat = _game(2.0 * np.eye(d), game.Rv)
    zero = project(flat, L_tilde, zeta=2.0, **kw)
    assert np.array_equal(zero.L, np.zeros_like(L_tilde)) and zero.active is True
    f0 = _assert_fields_are_their_definitions(flat, 2.0, L_tilde, kw, zero, interior=False)
    assert zero.objective == f0 and zero.method == "" and zero.message == ""
    assert zero.solver == "" and zero.solve_time == 0.0 and zero.polished is False
    assert zero.polish_iterations == 0 and zero.converged is True
    record(RESULT, LABEL, "project: the dual Newton path reports what it did", passed=True,
           ratio=res.polish_iterations, instance=f"d={d} m2={game.m2} kind={kw['kind']}")


@settings(max_examples=6)
@given(projection_problems())
def test_each_fallback_of_project_runs_and_says_so(prob):
    game, zeta, L_tilde, kw = prob
    real = proj._dual_newton
    ref = project(game, L_tilde, zeta=zeta, **kw)

    def shrunk(factor):
        def dual_newton(A, B, G, *, max_iter):
            N, its, ok = real(A, B, G, max_iter=max_iter)
            return factor * N, its, ok
        return dual_newton

    def close(res):
        M, S = _metric(kw["kind"], kw["Sigma"], kw["W"], game)
        X = res.L - ref.L
        dist = np.sqrt(max(float(np.trace(M @ X @ S @ X.T)), 0.0))
        return dist <= np.sqrt(res.gap) + np.sqrt(ref.gap) + 1e-9 * (1 + np.linalg.norm(ref.L))

    # a point 1e-7 inside (a relative gap ~1e-7, first order: the constraint
    # is active): failed, polished, no SDP
    with mock.patch.object(proj, "_dual_newton", shrunk(1.0 - 1e-7)):
        pol = project(game, L_tilde, zeta=zeta, **kw)
    _assert_fields_are_their_definitions(game, zeta, L_tilde, kw, pol)
    assert pol.method == "newton" and pol.solver == "" and pol.polished and pol.converged
    assert pol.message.startswith("the dual Newton point failed its certificate (relative gap ")
    assert pol.message.endswith("; polished") and "SDP" not in pol.message, pol.message
    assert pol.polish_iterations > ref.polish_iterations and close(pol)
    # half of it (relative gap far above REFINE_RTOL): the SDP, then its polish
    with mock.patch.object(proj, "_dual_newton", shrunk(0.5)):
        sdp = project(game, L_tilde, zeta=zeta, **kw)
    _assert_fields_are_their_definitions(game, zeta, L_tilde, kw, sdp)
    assert sdp.method == "sdp+newton" and sdp.solver.startswith("CLARABEL"), sdp
    assert sdp.message.startswith("the dual Newton point failed its certificate")
    assert sdp.message.endswith("; the SDP was solved") and "polish" not in sdp.message
    assert sdp.solve_time > 0.0 and sdp.polished and sdp.converged and close(sdp)
    # not finite
    with mock.patch.object(proj, "_dual_newton", shrunk(np.nan)):
        nan = project(game, L_tilde, zeta=zeta, **kw)
    assert nan.message == "the dual Newton point is not finite; the SDP was solved"
    assert nan.method == "sdp+newton" and close(nan)
    # asked for: the SDP, no message
    asked = project(game, L_tilde, zeta=zeta, method="sdp", **kw)
    _assert_fields_are_their_definitions(game, zeta, L_tilde, kw, asked)
    assert asked.method == "sdp+newton" and asked.message == "" and close(asked)
    record(RESULT, LABEL, "project: each fallback runs and says so", passed=True,
           instance=f"d={game.d} m2={game.m2} kind={kw['kind']}")


@given(projection_problems(), st.floats(1.01, 10.0))
def test_into_omega_returns_the_largest_feasible_multiple(prob, grow):
    game, zeta, L_tilde, kw = prob
    res = project(game, L_tilde, zeta=zeta, **kw)
    pb = proj._problem(game, L_tilde, zeta, *_metric(kw["kind"], kw["Sigma"], kw["W"], game))
    # res.L is (a hair inside) the boundary; grow * res.L is outside
    L = grow * res.L
    t_exact = 1.0 / float(np.linalg.norm(proj._to_N(pb, L), 2))
    for on_sphere, X in ((False, L), (True, proj._to_L(pb, proj._into_ball(proj._to_N(pb, L))))):
        out, margin = proj._into_omega(pb, X, on_sphere=on_sphere)
        assert margin == omega_margin(game, out, zeta) and margin >= 0.0
        t = float(np.sum(out * X) / np.sum(X * X))
        assert np.allclose(out, t * X, rtol=0, atol=4 * EPS * np.abs(X).max())
        want = t_exact if not on_sphere else 1.0
        assert want * (1.0 - 1e-12) <= t <= want * (1.0 + 1e-12), (on_sphere, t, want)
    inside = 0.5 * res.L
    out, margin = proj._into_omega(pb, inside)
    assert out is inside and margin == omega_margin(game, inside, zeta)
    record(RESULT, LABEL, "into_omega: the largest feasible multiple", passed=True,
           instance=f"d={game.d} m2={game.m2}")
