r"""Lemma 5 (``lemma:convex_Omega``): ``Omega = {L : Q - L^T Rv L >= zeta I}``
(``equ:def_Omega``) is convex and compact.

How it is checked, with ``zeta = f lambda_min(Q)``, ``f`` drawn in
``[0.05, 0.95]``, and members of ``Omega`` from
:func:`lqverify.strategies.omega_members` (``max_fill = 1``, so boundary
points are drawn too).

* Convexity.  For ``L_lam = lam L1 + (1 - lam) L2`` the proof's computation
  is the exact identity
  ``Q - zeta I - L_lam^T Rv L_lam = lam M1 + (1 - lam) M2
  + lam (1 - lam) (L1 - L2)^T Rv (L1 - L2)`` with ``Mi = Q - zeta I - Li^T Rv Li``,
  so the margin ``m(L) = lambda_min(Q - L^T Rv L) - zeta``
  (:func:`lqverify.projections.omega_margin`) satisfies ``m(L_lam) >= 0`` and
  even ``m(L_lam) >= lam m(L1) + (1 - lam) m(L2)``.  Both are checked up to
  ``MARGIN_ULPS`` ulps of ``d (||Q|| + ||Rv|| ||L||^2)``, the rounding of the
  computed eigenvalue (boundary members have ``m = 0`` up to rounding).
* Boundedness.  ``L^T Rv L <= Q - zeta I`` gives
  ``lambda_min(Rv) ||L x||^2 <= (lambda_max(Q) - zeta) ||x||^2``, i.e.
  ``sigma_max(L)^2 <= (lambda_max(Q) - zeta) / lambda_min(Rv)``; the ratio of
  the two sides is recorded and must be ``<= 1`` up to rounding.

Broken inputs, rejected by the same checks: the extrapolation
``(1 + t) L_b`` of a boundary member ``L_b`` beyond the segment ``[0, L_b]``
(``t`` in ``[0.01, 1]``; its margin is ``<= -(2t + t^2)(lambda_min(Q) - zeta)``),
and a rank-one ``L`` with ``sigma_max(L)^2`` twice the bound.

Not tested: closedness (the margin is continuous in ``L``; nothing to
sample), and compactness as such beyond the explicit bound.
"""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from lqverify.projections import omega_margin
from lqverify.strategies import games, omega_members

from ._record import record

RESULT, LABEL = "Lemma 5", "lemma:convex_Omega"



EPS = float(np.finfo(float).eps)
#: An eigenvalue of the symmetric Q - L^T Rv L is computed to within
#: ~d eps ||Q - L^T Rv L|| (Weyl + backward stable eigh), and forming
#: L^T Rv L adds ~d eps ||Rv|| ||L||^2; 100 ulps of that sum is generous.
MARGIN_ULPS = 100.0


def _tol(game, *Ls):
    big = max(np.linalg.norm(L, 2) for L in Ls)
    return MARGIN_ULPS * game.d * EPS * (np.linalg.norm(game.Q, 2)
                                         + np.linalg.norm(game.Rv, 2) * big**2)


def combination_check(game, zeta, L1, L2, lam):
    """Convexity check at ``lam L1 + (1 - lam) L2``: returns
    ``(passed, margin, concavity_slack)`` with ``margin = m(L_lam)`` and
    ``concavity_slack = m(L_lam) - lam m(L1) - (1 - lam) m(L2)``."""
    L = lam * L1 + (1 - lam) * L2
    tol = _tol(game, L1, L2, L)
    m = omega_margin(game, L, zeta)
    slack = m - lam * omega_margin(game, L1, zeta) - (1 - lam) * omega_margin(game, L2, zeta)
    return bool(m >= -tol and slack >= -tol), m, slack


def bound_check(game, zeta, L):
    """Boundedness check: ``(passed, ratio)`` with
    ``ratio = sigma_max(L)^2 lambda_min(Rv) / (lambda_max(Q) - zeta)``."""
    bound = (np.linalg.eigvalsh(game.Q)[-1] - zeta) / np.linalg.eigvalsh(game.Rv)[0]
    ratio = np.linalg.norm(L, 2) ** 2 / bound
    # sigma_max^2 is computed to ~d eps relative; 1e-12 covers it.
    return bool(ratio <= 1 + 1e-12), float(ratio)


@st.composite
def omega_instances(draw, n_members=2):
    game, _ = draw(games())
    f = draw(st.floats(0.05, 0.95))
    zeta = f * float(np.linalg.eigvalsh(game.Q)[0])
    Ls = [draw(omega_members(game, zeta=zeta, max_fill=1.0)) for _ in range(n_members)]
    return game, zeta, Ls


def _desc(game, zeta):
    return f"d={game.d} m2={game.m2} zeta/lambda_min(Q)={zeta / np.linalg.eigvalsh(game.Q)[0]:.3g}"


@given(omega_instances(), st.floats(0.0, 1.0))
def test_convex_combinations_stay_in_omega(inst, lam):
    game, zeta, (L1, L2) = inst
    passed, m, slack = combination_check(game, zeta, L1, L2, lam)
    lam_q = float(np.linalg.eigvalsh(game.Q)[0])
    record(RESULT, LABEL, "lam L1 + (1-lam) L2 in Omega; margin concave", passed=passed,
           margin=min(m, slack) / lam_q, instance=_desc(game, zeta))
    assert passed, (m, slack, _tol(game, L1, L2))


@given(omega_instances(n_members=1))
def test_omega_is_bounded(inst):
    game, zeta, (L,) = inst
    passed, ratio = bound_check(game, zeta, L)
    record(RESULT, LABEL, "sigma_max(L)^2 <= (lambda_max(Q) - zeta) / lambda_min(Rv)",
           passed=passed, margin=1 - ratio, ratio=ratio, instance=_desc(game, zeta))
    assert passed, ratio


def _boundary_member(game, zeta, L):
    """Scale ``L`` (a fixed direction if 0) onto the boundary of Omega:
    ``||Rv^{1/2} L (Q - zeta I)^{-1/2}||_2 = 1``."""
    big = float(np.max(np.abs(L)))
    L = L / big if big > 0 else np.eye(game.m2, game.d)  # rescale first: L may be ~1e-300
    w, U = np.linalg.eigh(game.Q - zeta * np.eye(game.d))
    S_ihalf = (U / np.sqrt(w)) @ U.T
    Rv_half = np.linalg.cholesky(game.Rv).T
    return L / np.linalg.norm(Rv_half @ L @ S_ihalf, 2)


@given(omega_instances(n_members=1), st.floats(0.01, 1.0))
def test_broken_extrapolation_beyond_the_segment_leaves_omega(inst, t):
    game, zeta, (L,) = inst
    Lb = _boundary_member(game, zeta, L)
    passed, m, slack = combination_check(game, zeta, Lb, np.zeros_like(Lb), 1.0 + t)
    lam_q = float(np.linalg.eigvalsh(game.Q)[0])
    record(RESULT, LABEL, "broken: (1+t) L_b beyond the segment [0, L_b]", passed=passed,
           broken=True, margin=m / lam_q, instance=_desc(game, zeta) + f" t={t:.3g}")
    assert not passed
    # The predicted violation: at least (2t + t^2)(lambda_min(Q) - zeta), up to rounding.
    assert m <= -(2 * t + t * t) * (lam_q - zeta) + _tol(game, Lb, (1 + t) * Lb)


@given(omega_instances(n_members=0))
def test_broken_beyond_the_bound_is_rejected(inst):
    game, zeta, _ = inst
    bound = (np.linalg.eigvalsh(game.Q)[-1] - zeta) / np.linalg.eigvalsh(game.Rv)[0]
    L = np.zeros((game.m2, game.d))
    L[0, 0] = np.sqrt(2 * bound)  # rank one, sigma_max^2 = 2 bound
    passed, ratio = bound_check(game, zeta, L)
    record(RESULT, LABEL, "broken: L with sigma_max^2 = 2 x bound", passed=passed, broken=True,
           ratio=ratio, instance=_desc(game, zeta))
    assert not passed
    assert omega_margin(game, L, zeta) < 0  # and indeed it is not in Omega
