r"""Lemma 17 (``lemma:pert_F_L``): for ``L, L'`` in ``Omega``, with
``F_L*(X) = A_cl X A_cl^T`` (``A_cl = A - B K(L) - C L``), ``Delta = L' - L``
and ``dK = K(L') - K(L)``,

.. math::

    \|\mathcal F_{L'}^* - \mathcal F_L^*\| \le 2\|A_{cl}\|(\|B\|\|dK\| + \|C\|\|\Delta\|)
      + \|B\|^2\|dK\|^2 + \|C\|^2\|\Delta\|^2 + 2\|B\|\|C\|\|dK\|\|\Delta\|,

for the induced spectral norm on symmetric matrices.

How it is checked.

* *the identity of the proof*: ``(F_{L'}* - F_L*)(X) = -A_cl X E^T - E X A_cl^T + E X E^T``
  with ``E = B dK + C Delta``, for drawn symmetric ``X`` (relative residual
  ``<= 1e-12``: a few products of small matrices);
* *the bound*, with the operator norm computed.  For the difference
  ``D(X) = A X A^T - A' X A'^T`` of two congruences and ``||u|| = 1``,
  ``sup_{||X|| <= 1} u^T D(X) u = ||a a^T - b b^T||_* = sqrt((|a|^2 + |b|^2)^2 - 4 (a.b)^2)``
  (``a = A^T u``, ``b = A'^T u``, nuclear norm dual to the spectral one, attained
  at ``X = sign(a a^T - b b^T)``), and ``||D(X)||_2 = max_u |u^T D(X) u|``, so
  ``||D|| = max_{||u||=1} sqrt((|a|^2 + |b|^2)^2 - 4 (a.b)^2)
  = max_{||u||=1} |(A - A')^T u| |(A + A')^T u|`` -- a maximization over the
  unit sphere of ``R^d`` (``d <= 4``), done by :func:`F_diff_norm` (BFGS with
  the analytic gradient, on the problem scaled to ``||A - A'|| = ||A + A'|| = 1``,
  from the eigenvectors of both Gram matrices and random starts), in the
  product form (no cancellation for nearby ``L, L'``).  Every value it
  returns is a lower bound of ``||D||`` (the objective at some ``u``), and so
  is ``||D(X*)||_2`` for the explicit feasible ``X*`` it returns; the check
  ``||D(X*)||_2 >= value (1 - 1e-9)`` guards the maximization, and the bound
  is then checked, to ``1e-9`` relative, with the larger of the two
  (:func:`F_diff_lower`), the best rigorous lower bound of the norm at hand.

``L`` and ``L_1`` are drawn in ``Omega``, ``L' = L + s (L_1 - L)`` with ``s``
in ``[2^-20, 1]`` (``Omega`` is convex).  If the two draws coincide
(hypothesis often draws ``L = L_1 = 0``), ``L_1`` is replaced by a boundary
point of ``Omega`` different from ``L``, so that ``L' != L`` and no check
passes trivially with both sides ``0``.

Broken variants, each rejected by the same check as the statement it breaks:

* the expansion without the second-order term ``E X E^T`` (a linearization
  mistaken for the identity), rejected by the identity check;
* the bound with the factor ``2`` of ``2||A_cl||(...)`` replaced by ``1``
  (counting only one of the two cross terms ``A_cl X E^T``, ``E X A_cl^T``),
  rejected by the bound check where the lemma's bound is near-tight.  The
  lemma's bound is often loose by more than that factor, so this variant is
  drawn from one-dimensional games (``d = m1 = m2 = 1``, from
  :func:`lqverify.strategies.games`), where ``||F_{L'}* - F_L*|| = |a'^2 - a^2|``
  and the bound is near-tight whenever ``b dK`` and ``c Delta`` do not
  cancel; draws with ratio ``< 0.9`` or with the quadratic terms dominating
  (``||B|| ||dK|| + ||C|| ||Delta|| > ||A_cl||``, where the factor of the
  linear term is not visible) are rejected with that reason, and on the
  others the broken bound must fail.  A fixed explicit instance
  (:func:`tight_instance`, ``Ru = 1e4`` so that ``dK`` is small, ratio
  ``0.99``) is checked too: the lemma holds there and the broken bound is
  rejected.

:func:`F_diff_norm`, :func:`F_diff_lower` and :func:`F_diff_apply` live in
``property_tests/_operators.py``, shared with the test of Lemma 18.

Not tested: non-symmetric ``X`` (the operator is defined on symmetric ones).
"""

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from lqverify.game import ZeroSumLQGame
from lqverify.projections import default_zeta, omega_margin
from lqverify.riccati import solve_gare, solve_inner
from lqverify.strategies import games, omega_members, grid_arrays

from ._operators import F_diff_lower, boundary_point, distinct_second_member, n2
from ._record import record

RESULT, LABEL = "Lemma 17", "lemma:pert_F_L"

IDENTITY_RTOL = 1e-12
BOUND_RTOL = 1e-9
ATTAIN_RTOL = 1e-9
#: Draws of the broken-bound test count as near-tight from this ratio on.
TIGHT = 0.9
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



@st.composite
def instances(draw, game_strategy=None):
    game, sol = draw(games() if game_strategy is None else game_strategy)
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta))
    L1 = distinct_second_member(game, zeta, L, draw(omega_members(game, zeta=zeta)))
    s = draw(st.floats(2.0**-20, 1.0))
    raw = draw(grid_arrays((3, game.d, game.d)))
    return game, L, L + s * (L1 - L), s, raw


def tight_instance():
    """A one-dimensional game where the bound is near-tight (ratio 0.99).

    ``Ru = 1e4`` makes the minimizer's gain nearly insensitive to ``L``
    (``dK`` small), so ``E = b dK + c Delta`` is close to ``c Delta`` in
    norm; ``L' = -L_bd / 2`` (``L_bd`` the boundary of ``Omega``) increases
    ``|A_cl|``, so the quadratic terms add up too."""
    game = ZeroSumLQGame(A=[[0.9]], B=[[1.0]], C=[[0.1]], Q=[[1.0]], Ru=[[1e4]], Rv=[[1.0]],
                         name="Lemma 17 near-tight")
    zeta = default_zeta(game, solution=solve_gare(game))
    L = np.zeros((1, 1))
    Lp = -0.5 * boundary_point(game, zeta, np.ones((1, 1)))
    assert omega_margin(game, Lp, zeta) > 0
    return game, L, Lp, 0.5, np.array([[[0.5]], [[-1.0]], [[0.25]]])


def _pieces(game, L, Lp):
    inn, inp = solve_inner(game, L), solve_inner(game, Lp)
    A_cl = game.A - game.B @ inn.K - game.C @ L
    A_p = game.A - game.B @ inp.K - game.C @ Lp
    dK, D = inp.K - inn.K, Lp - L
    E = game.B @ dK + game.C @ D
    return A_cl, A_p, dK, D, E


def _identity(A_cl, A_p, E, X, *, second_order=True):
    lhs = A_p @ X @ A_p.T - A_cl @ X @ A_cl.T
    rhs = -A_cl @ X @ E.T - E @ X @ A_cl.T + (E @ X @ E.T if second_order else 0.0)
    scale = n2(A_p @ X @ A_p.T) + n2(A_cl @ X @ A_cl.T) + n2(E @ X @ E.T)
    err = n2(lhs - rhs) / scale if scale > 0 else 0.0
    return err <= IDENTITY_RTOL, err


def _rhs(game, A_cl, dK, D, *, cross=2.0):
    """The lemma's bound; ``cross`` is the factor of ``||A_cl||(...)`` (2 in the lemma)."""
    nA, nB, nC, ndK, nD = n2(A_cl), n2(game.B), n2(game.C), n2(dK), n2(D)
    return (cross * nA * (nB * ndK + nC * nD) + nB**2 * ndK**2 + nC**2 * nD**2
            + 2 * nB * nC * ndK * nD)


def _bound_check(norm, bound):
    """``norm <= bound`` to ``BOUND_RTOL`` relative: ``(ok, norm / bound)``."""
    return norm <= bound * (1 + BOUND_RTOL), (norm / bound if bound > 0 else None)


def _sym_probes(raw):
    return [(R + R.T) / 2.0 for R in raw if np.any(R + R.T)] or [np.eye(raw.shape[1])]


def _where(game, s, D):
    return f"d={game.d} m1={game.m1} m2={game.m2} s={s:.3g} ||L'-L||={n2(D):.3g}"


@given(instances())
@example(tight_instance())
def test_lemma17_holds(inst):
    game, L, Lp, s, raw = inst
    A_cl, A_p, dK, D, E = _pieces(game, L, Lp)
    where = _where(game, s, D)
    errs = [_identity(A_cl, A_p, E, X)[1] for X in _sym_probes(raw) + [np.eye(game.d)]]
    id_ok = max(errs) <= IDENTITY_RTOL
    record(RESULT, LABEL, "(F' - F)(X) = -A X E^T - E X A^T + E X E^T", passed=id_ok,
           margin=IDENTITY_RTOL - max(errs), ratio=max(errs), instance=where)
    norm, value, attained = F_diff_lower(A_p, A_cl, diff=-E)
    att_ok = attained >= value * (1 - ATTAIN_RTOL)
    record(RESULT, LABEL, "computed ||F' - F|| is attained by a feasible X", passed=att_ok,
           ratio=attained / value if value > 0 else None, instance=where)
    ok, ratio = _bound_check(norm, _rhs(game, A_cl, dK, D))
    record(RESULT, LABEL, "||F_{L'}* - F_L*|| <= 2||A||(||B||||dK||+||C||||D||) + quadratic",
           passed=ok, margin=None if ratio is None else 1.0 - ratio, ratio=ratio, instance=where)
    assert id_ok, errs
    assert att_ok, (attained, value)
    assert ok, (norm, ratio)


@BROKEN_SETTINGS
@given(instances())
def test_broken_first_order_identity_is_rejected(inst):
    game, L, Lp, s, raw = inst
    A_cl, A_p, dK, D, E = _pieces(game, L, Lp)
    X = np.eye(game.d)
    # The dropped term must be visible: ||E E^T|| above the identity's tolerance.
    assume(n2(E @ E.T) > 1e3 * IDENTITY_RTOL * (n2(A_p @ A_p.T) + n2(A_cl @ A_cl.T)))
    ok, err = _identity(A_cl, A_p, E, X, second_order=False)
    record(RESULT, LABEL, "broken: identity without the E X E^T term", passed=ok, broken=True,
           margin=IDENTITY_RTOL - err, ratio=err, instance=_where(game, s, D))
    assert not ok


def _broken_bound(inst):
    """The lemma's ratio and the bound check with the cross factor 2 replaced by 1."""
    game, L, Lp, s, raw = inst
    A_cl, A_p, dK, D, E = _pieces(game, L, Lp)
    norm = F_diff_lower(A_p, A_cl, diff=-E)[0]
    _, ratio = _bound_check(norm, _rhs(game, A_cl, dK, D))
    lin = n2(game.B) * n2(dK) + n2(game.C) * n2(D)
    ok, bratio = _bound_check(norm, _rhs(game, A_cl, dK, D, cross=1.0))
    return ratio, lin <= n2(A_cl), ok, bratio, _where(game, s, D)


@BROKEN_SETTINGS
@given(instances(games(d=1, m1=1, m2=1)))
def test_broken_cross_factor_one_is_rejected(inst):
    ratio, linear_dominates, ok, bratio, where = _broken_bound(inst)
    # Only near-tight draws can tell a factor 2 from 1: on a draw where the
    # lemma's bound is loose by 2 or more the broken bound holds as well, and
    # where the quadratic terms dominate the factor of the linear one is not
    # visible.  Those draws say nothing about the broken variant.
    assume(ratio is not None and ratio >= TIGHT and linear_dominates)
    record(RESULT, LABEL, "broken: bound with 1 ||A||(...) instead of 2 ||A||(...)", passed=ok,
           broken=True, margin=1.0 - bratio, ratio=bratio, instance=where)
    assert not ok, (ratio, bratio)


def test_broken_cross_factor_one_rejected_at_explicit_tight_instance():
    inst = tight_instance()
    ratio, linear_dominates, ok, bratio, where = _broken_bound(inst)
    record(RESULT, LABEL, "broken: bound with 1 ||A||(...) instead of 2 ||A||(...) (explicit)",
           passed=ok, broken=True, margin=1.0 - bratio, ratio=bratio, instance=where)
    assert 0.98 <= ratio <= 1.0 and linear_dominates, ratio   # near-tight, as constructed
    assert not ok, bratio
