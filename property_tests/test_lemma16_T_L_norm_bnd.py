r"""Lemma 16 (``lemma:T_L_norm_bnd``): for any ``L`` in ``Omega`` the operator

.. math:: \mathcal T_L^*(X) = \sum_{t \ge 0} A_{cl}^t X (A_{cl}^t)^T, \qquad
          A_{cl} = A - B K(L) - C L,

on symmetric matrices, with the induced norm
``||T_L*|| = sup_X ||T_L*(X)|| / ||X||`` (spectral norms), satisfies

.. math:: \|\mathcal T_L^*\| \le \frac{\mathcal C(K(L), L)}{\mu \zeta}.

How the norm is computed.  ``T_L*`` is a positive map (it sends positive
semidefinite matrices to positive semidefinite ones), so for ``||X||_2 <= 1``,
i.e. ``-I <= X <= I``, we have ``-T(I) <= T(X) <= T(I)`` and therefore
``||T_L*|| = ||T_L*(I)||_2`` exactly, with ``T_L*(I)`` the solution of
``Y = A_cl Y A_cl^T + I`` (Fazel et al. 2018, whose Lemma 17 the paper's proof
follows).  Two checks make this computation trustworthy:

* *definition*: for drawn symmetric ``X``, ``T_L*(X)`` from the Stein
  equation equals ``vec^{-1}((I - A_cl (x) A_cl)^{-1} vec X)``, the Kronecker
  form of ``T_L* = (I - F_L*)^{-1}`` (``equ:rela_F_Ls_T_Ls``), to ``1e-10``
  relative;
* *the norm is attained at I*: ``||T_L*(X)||_2 <= ||T_L*(I)||_2`` for drawn
  ``X`` with ``||X||_2 = 1`` and for the extreme points ``X = I - 2 v v^T``.

Then the bound is checked as the ratio ``||T_L*|| mu zeta / C~(L) <= 1``, with
the intermediate link of the proof, ``||T_L*|| <= ||Sigma_L*|| / mu``
(``T(I) <= T(Sigma0) / mu``).  ``RTOL = 1e-10`` (Stein solutions at rounding
level, conditioning ``1 / (1 - rho^2)``).

Broken variant, rejected by the same ratio check: the constant with ``mu``
and ``zeta`` replaced by ``2 d lambda_max(Sigma0)`` and
``lambda_max(Q + K(L)^T Ru K(L) - L^T Rv L)`` (the ``sigma_min``/``sigma_max``
mix-up, with a factor ``2 d``): it lies below the lower bound
``||T|| >= ||Sigma|| / lambda_max(Sigma0) >= C / (d lambda_max(Sigma0) lambda_max(Q_KL))``
valid for every stabilizing pair.

:func:`T_apply` and :func:`T_norm` are shared with the test of Lemma 18.

Not tested: the induced norm for other matrix norms (the paper uses the
spectral one).
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members, grid_arrays

from ._operators import T_apply, T_norm, n2
from ._record import record

RESULT, LABEL = "Lemma 16", "lemma:T_L_norm_bnd"

RTOL = 1e-10
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



def _T_kron(A_cl, X):
    d = A_cl.shape[0]
    v = np.linalg.solve(np.eye(d * d) - np.kron(A_cl, A_cl), X.reshape(-1, order="F"))
    return v.reshape((d, d), order="F")


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta))
    raw = draw(grid_arrays((3, game.d, game.d)))
    return game, zeta, L, raw


def _probes(raw, d):
    """Symmetric test matrices of spectral norm 1: the drawn ones and the
    extreme points ``I - 2 v v^T`` of the unit ball (``v`` = basis vectors)."""
    out = []
    for R in raw:
        S = (R + R.T) / 2.0
        if np.any(S):
            out.append(S / n2(S))
    for i in range(d):
        v = np.zeros(d)
        v[i] = 1.0
        out.append(np.eye(d) - 2.0 * np.outer(v, v))
    return out


def _bound(game, zeta, inn, A_cl, *, broken=False):
    c = inn.cost
    if broken:
        K, L = inn.K, inn.L
        Q_KL = game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L
        const = c / (2 * game.d * float(np.linalg.eigvalsh(game.Sigma0)[-1])
                     * float(np.linalg.eigvalsh(Q_KL)[-1]))
    else:
        const = c / (float(np.linalg.eigvalsh(game.Sigma0)[0]) * zeta)
    ratio = T_norm(A_cl) / const
    return ratio <= 1.0 + RTOL, ratio


@given(instances())
def test_lemma16_holds(inst):
    game, zeta, L, raw = inst
    inn = solve_inner(game, L)
    A_cl = game.A - game.B @ inn.K - game.C @ L
    nT = T_norm(A_cl)
    where = (f"d={game.d} m1={game.m1} m2={game.m2} rho={inn.spectral_radius:.3f} "
             f"||T||={nT:.4g}")
    probes = _probes(raw, game.d)
    kron_err = max(n2(T_apply(A_cl, X) - _T_kron(A_cl, X)) / n2(T_apply(A_cl, X)) for X in probes)
    kron_ok = kron_err <= RTOL
    record(RESULT, LABEL, "T(X) from Stein = Kronecker form (I - A (x) A)^{-1}", passed=kron_ok,
           margin=RTOL - kron_err, ratio=kron_err, instance=where)
    worst = max(n2(T_apply(A_cl, X)) for X in probes) / nT
    attained_ok = worst <= 1.0 + RTOL
    record(RESULT, LABEL, "||T(X)|| <= ||T(I)|| for ||X|| = 1 (norm attained at I)",
           passed=attained_ok, margin=1.0 - worst, ratio=worst, instance=where)
    mu = float(np.linalg.eigvalsh(game.Sigma0)[0])
    link = nT * mu / n2(inn.Sigma)
    link_ok = link <= 1.0 + RTOL
    record(RESULT, LABEL, "||T_L*|| <= ||Sigma_L*|| / mu (proof)", passed=link_ok,
           margin=1.0 - link, ratio=link, instance=where)
    ok, ratio = _bound(game, zeta, inn, A_cl)
    record(RESULT, LABEL, "||T_L*|| <= C(K(L),L) / (mu zeta)", passed=ok, margin=1.0 - ratio,
           ratio=ratio, instance=where)
    assert kron_ok, kron_err
    assert attained_ok, worst
    assert link_ok, link
    assert ok, ratio


@BROKEN_SETTINGS
@given(instances())
def test_broken_constant_is_rejected(inst):
    game, zeta, L, raw = inst
    inn = solve_inner(game, L)
    A_cl = game.A - game.B @ inn.K - game.C @ L
    ok, ratio = _bound(game, zeta, inn, A_cl, broken=True)
    record(RESULT, LABEL, "broken: C / (2 d lambda_max(Sigma0) lambda_max(Q_KL))", passed=ok,
           broken=True, margin=1.0 - ratio, ratio=ratio,
           instance=f"d={game.d} m1={game.m1} m2={game.m2}")
    assert not ok
