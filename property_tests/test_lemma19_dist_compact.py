r"""Lemma 19 (``lemma:dist_compact``): if ``A`` is compact, ``B`` closed and
``A, B`` are disjoint (subsets of ``R^{m x n}``), there is ``omega > 0`` with
``||a - b|| >= omega`` for all ``a`` in ``A``, ``b`` in ``B``.

A topological fact.  We test it on two pairs of sets where ``omega`` has a
closed-form (or computable) lower bound, and check that bound against points
of both sets.  Neither pair is literally one the paper applies the lemma to
(see "Not tested").

1. ``A = Omega = {L : Q - L^T Rv L >= zeta I}`` (compact, Lemma 5) and
   ``B = complement of Omega_ = {L : lambda_min(Q - L^T Rv L) <= 0}`` (closed).
   The paper does not use this pair; it is chosen because the distance is
   known exactly.  For ``a`` in ``A``, ``b`` in ``B`` pick a unit ``x`` with
   ``x^T Q x <= |Rv^{1/2} b x|^2``; since ``|Rv^{1/2} a x|^2 <= x^T Q x - zeta``,
   ``||Rv^{1/2}(b - a)|| >= sqrt(x^T Q x) - sqrt(x^T Q x - zeta)``, which is
   smallest at ``x^T Q x = lambda_max(Q)``:

   .. math:: \omega = \frac{\sqrt{\lambda_{\max}(Q)} - \sqrt{\lambda_{\max}(Q) - \zeta}}
                            {\sqrt{\lambda_{\max}(R^v)}} > 0

   (spectral norm).  Checks of ``||a - b|| >= omega``:

   * drawn points: ``a`` from :func:`lqverify.strategies.omega_members`
     (boundary included), ``b = (u / n) G`` with ``n = ||Rv^{1/2} G Q^{-1/2}||_2``
     and ``u >= 1`` (so ``Q - b^T Rv b`` is not positive definite).  These point
     in unrelated directions and are far apart (``||a - b|| / omega`` above 2
     in the draws), so they could not detect a moderately overstated ``omega``;
   * the pair of boundary points along the drawn ``G``: ``a_G`` on the boundary
     of ``Omega`` and ``b_G = (1 / n) G`` on that of ``Omega_``;
   * *the tight pair*: the same construction along
     ``G* = v x^T`` (``v``, ``x`` unit top eigenvectors of ``Rv`` and ``Q``),
     where ``||a_G* - b_G*|| = omega`` exactly.  Both points are moved by a
     relative ``1e-12`` (``a`` inwards, ``b`` outwards) so that their
     membership holds as computed (:func:`lqverify.projections.omega_margin`
     ``>= 0`` for ``zeta``, ``<= 0`` for ``zeta = 0``); then
     ``||a - b|| / omega`` must be in ``[1 - 1e-9, 1 + 1e-8]``: the upper
     tolerance covers that move and the rounding of the two points, amplified
     by the cancellation ``||a|| / omega <= 2 lambda_max(Q) / zeta`` (a few
     hundred for these games), so about ``1e-9``.  This shows ``omega`` is the
     distance, not just a lower bound of it;
   * in one dimension (``d = m2 = 1``) the same from the scalar closed form:
     ``a = sqrt((q - zeta)/r)`` and ``b = sqrt(q/r)`` (moved as above), each
     checked to lie in its set, with ``|a - b| / omega`` in the same interval;
   * the set where the inner problem fails (``solve_inner`` raises) is
     contained in ``B`` (Lemma 7: the inner problem is solvable on ``Omega_``):
     along a ray from ``a`` the first failure found by bisection is at least
     ``omega`` away.
2. ``A = {K(L)}`` (compact) and ``B = {K' : rho(A - C L - B K') >= 1}``
   (closed).  In the proof of Proposition 1 the paper takes for ``A`` the set
   ``Omega_K`` (gains within ``alpha Upper_K`` of the current iterate ``K``
   with ``rho(A_L - B K')`` bounded below 1), which contains ``K``; we test
   only a singleton, for the particular stabilizing gain ``K = K(L)``, so a
   positive distance here is implied by, but does not imply, the paper's.
   ``omega`` is
   at least the complex stability radius
   ``1 / max_theta ||(e^{i theta} I - A_cl)^{-1} B||`` (a real perturbation
   ``B dK`` of smaller norm keeps ``A_cl - B dK`` stable), computed on a fine
   grid refined by bounded scalar optimization; unstable ``K'`` are found by
   bisection along drawn directions.

Broken variants, rejected by the same check ``||a - b|| >= omega (1 - 1e-9)``:

* an overstated ``omega`` (``1.01`` times the closed form), rejected at the
  tight pair (the drawn pairs alone would accept it);
* ``B`` = the complement of ``Omega`` (disjoint from ``Omega`` but not
  closed): points ``b = (1 + 1e-6) a`` for ``a`` on the boundary of ``Omega``
  come closer than any positive ``omega``, in particular than the one above.

Not tested: the abstract lemma beyond these sets; the paper's two uses of it:
in Theorem 2's proof, the upper-level set ``{L : C~(L) >= C~(L_t)}`` against
``{L : lambda_max(L^T Rv L - Q + zeta I) >= 0}`` (its compactness relies on
``L_t`` close enough to ``L*``, not computable a priori), and in
Proposition 1's, ``Omega_K`` itself (only its member ``K`` is used, above).
"""

import numpy as np
import scipy.optimize
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lqverify.errors import InnerProblemError
from lqverify.game import ZeroSumLQGame
from lqverify.projections import default_zeta, omega_margin
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members, grid_arrays

from ._operators import n2
from ._record import record

RESULT, LABEL = "Lemma 19", "lemma:dist_compact"

#: Distances are compared with omega up to rounding of the norms.
RTOL = 1e-9
#: At the tight pair ``||a - b|| / omega`` must not exceed ``1 + TIGHT_RTOL``
#: (see the module docstring for the error budget, about 1e-9).
TIGHT_RTOL = 1e-8
#: Relative move of the boundary points into their sets.
NUDGE = 1e-12
#: The broken variant's overstatement of omega.
OVERSTATE = 1.01
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



def omega_to_complement(game, zeta):
    """The closed-form lower bound on ``dist(Omega, complement of Omega_)``."""
    q = float(np.linalg.eigvalsh(game.Q)[-1])
    return (np.sqrt(q) - np.sqrt(q - zeta)) / np.sqrt(float(np.linalg.eigvalsh(game.Rv)[-1]))


def _sqrtm_inv(M):
    w, U = np.linalg.eigh(M)
    return (U / np.sqrt(w)) @ U.T


def _outside(game, G, u):
    """``b = (u / n) G`` with ``u >= 1``: ``lambda_min(Q - b^T Rv b) <= 0``."""
    n = n2(np.linalg.cholesky(game.Rv).T @ G @ _sqrtm_inv(game.Q))
    return (u / n) * G


def _boundary_pair(game, zeta, G):
    """``(a, b)``: the boundary points of ``Omega`` and ``Omega_`` along ``G``,
    moved by a relative ``NUDGE`` into ``Omega`` and into ``B`` respectively."""
    Qz_ih = _sqrtm_inv(game.Q - zeta * np.eye(game.d))
    a = G / n2(np.linalg.cholesky(game.Rv).T @ G @ Qz_ih)
    return (1.0 - NUDGE) * a, (1.0 + NUDGE) * _outside(game, G, 1.0)


def tight_direction(game):
    """``G* = v x^T`` with ``v``, ``x`` unit top eigenvectors of ``Rv`` and ``Q``."""
    return np.outer(np.linalg.eigh(game.Rv)[1][:, -1], np.linalg.eigh(game.Q)[1][:, -1])


def _in_sets(game, zeta, a, b):
    """``a`` in ``Omega`` and ``b`` in the complement of ``Omega_``, as computed."""
    return omega_margin(game, a, zeta) >= 0.0 and omega_margin(game, b, 0.0) <= 0.0


def _tight_check(game, zeta, a, b, omega):
    """Membership, the lemma's ``||a - b|| >= omega`` and
    ``||a - b|| <= omega (1 + TIGHT_RTOL)``."""
    ok, ratio = _check(n2(a - b), omega)
    return _in_sets(game, zeta, a, b) and ok and ratio <= 1.0 + TIGHT_RTOL, ratio


def complex_stability_radius(A_cl, B):
    """``1 / max_theta ||(e^{i theta} I - A_cl)^{-1} B||_2`` (``inf`` for
    ``B = 0``: no ``B dK`` moves the closed loop)."""
    d = A_cl.shape[0]

    def gain(th):
        return n2(np.linalg.solve(np.exp(1j * th) * np.eye(d) - A_cl, B))

    grid = np.linspace(0.0, 2 * np.pi, 721)
    # The grid in one batch: (e^{i theta} I - A_cl)^{-1} B for all theta, then
    # the largest singular value of each.
    M = np.exp(1j * grid)[:, None, None] * np.eye(d) - A_cl
    vals = np.linalg.svd(np.linalg.solve(M, np.broadcast_to(B, (grid.size, *B.shape))),
                         compute_uv=False)[:, 0]
    best = float(vals.max())
    h = grid[1] - grid[0]
    for i in np.argsort(vals)[-3:]:
        res = scipy.optimize.minimize_scalar(lambda t: -gain(t), bounds=(grid[i] - h, grid[i] + h),
                                             method="bounded", options={"xatol": 1e-12})
        best = max(best, -float(res.fun))
    return 1.0 / best if best > 0 else np.inf


def _first_failure(game, L, D, s_max=1e3):
    """Smallest ``s`` (to bisection accuracy) with the inner problem failing at
    ``L + s D``, or ``None`` if it does not fail up to ``s_max``."""
    def fails(s):
        try:
            solve_inner(game, L + s * D)
        except (InnerProblemError, np.linalg.LinAlgError):
            # A singular Stein system inside solve_inner (seen far outside
            # Omega_, where the inner Riccati solver returns garbage) is a
            # failure too; were it raised inside Omega_ the check would flag it.
            return True
        return False

    s = 1.0
    while not fails(s):
        s *= 2.0
        if s > s_max:
            return None
    # ``hi`` always fails, so ``L + hi D`` is a point of the failure set
    # whatever the accuracy; 12 halvings bring it within 2.5e-4 of the first.
    lo, hi = 0.0, s
    for _ in range(12):
        mid = (lo + hi) / 2.0
        lo, hi = (lo, mid) if fails(mid) else (mid, hi)
    return hi


def _first_unstable(A_L, B, K, DK):
    rho = lambda s: max(abs(np.linalg.eigvals(A_L - B @ (K + s * DK))))  # noqa: E731
    s = 1.0
    while rho(s) < 1.0:
        s *= 2.0
        if s > 1e6:
            return None
    lo, hi = 0.0, s                     # K + hi DK is always unstable
    for _ in range(40):
        mid = (lo + hi) / 2.0
        lo, hi = (lo, mid) if rho(mid) >= 1.0 else (mid, hi)
    return hi


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    a = draw(omega_members(game, zeta=zeta))
    G = _direction(draw(grid_arrays(a.shape)))
    u = draw(st.floats(1.0, 3.0))
    DK = _direction(draw(grid_arrays((game.m1, game.d))))
    return game, zeta, a, G, u, DK


def _direction(M):
    """``M / max |M_ij|`` (only the direction is used; hypothesis draws entries
    like ``5e-324``, whose norms underflow), or all ones for ``M = 0``."""
    top = float(np.max(np.abs(M)))
    return M / top if top > 0 else np.ones_like(M)


def _check(dist, omega):
    return dist >= omega * (1 - RTOL), dist / omega


#: Found by the thorough profile: ``games()`` can draw ``B = 0`` (a drawn
#: ``-1`` cancels the lift ``I[:, :m1]``; ``A`` is then scaled to be
#: stable), where the stability radius is infinite and no gain destabilizes.
_B_ZERO_GAME = ZeroSumLQGame(A=np.array([[0.9]]), B=np.zeros((1, 1)), C=np.zeros((1, 1)),
                             Q=np.eye(1), Ru=np.eye(1), Rv=np.eye(1), Sigma0=np.eye(1))


@given(instances())
@example(inst=(_B_ZERO_GAME, 0.5, np.zeros((1, 1)), np.ones((1, 1)), 1.0, np.ones((1, 1))))
def test_lemma19_holds(inst):
    game, zeta, a, G, u, DK = inst
    where = f"d={game.d} m1={game.m1} m2={game.m2} zeta={zeta:.3g}"
    omega = omega_to_complement(game, zeta)
    assert omega > 0
    checks = {}
    b = _outside(game, G, u)
    checks["Omega vs complement of Omega_: ||a - b|| >= omega"] = _check(n2(a - b), omega)
    a_G, b_G = _boundary_pair(game, zeta, G)
    ok, ratio = _check(n2(a_G - b_G), omega)
    checks["boundary points along drawn G: ||a_G - b_G|| >= omega"] = (
        _in_sets(game, zeta, a_G, b_G) and ok, ratio)
    checks["tight pair along G*: omega <= ||a - b|| <= omega (1 + 1e-8), both in their sets"] = \
        _tight_check(game, zeta, *_boundary_pair(game, zeta, tight_direction(game)), omega)
    if game.d == 1 and game.m2 == 1:
        # Exact distance in one dimension: the points sqrt((q - zeta)/r) of
        # Omega and sqrt(q/r) of the complement of Omega_ are omega apart.
        q, r = float(game.Q[0, 0]), float(game.Rv[0, 0])
        a1 = np.full((1, 1), (1.0 - NUDGE) * np.sqrt((q - zeta) / r))
        b1 = np.full((1, 1), (1.0 + NUDGE) * np.sqrt(q / r))
        checks["1-D: sqrt((q-zeta)/r), sqrt(q/r) in their sets, omega apart"] = \
            _tight_check(game, zeta, a1, b1, omega)
    s = _first_failure(game, a, G / n2(G))
    if s is not None:
        checks["Omega vs inner-problem failure set: distance >= omega"] = _check(s, omega)
    inn = solve_inner(game, a)
    A_L = game.A - game.C @ a
    r_c = complex_stability_radius(A_L - game.B @ inn.K, game.B)
    s_k = _first_unstable(A_L, game.B, inn.K, DK / n2(DK))
    if s_k is not None:
        checks["{K(L)} vs unstable gains: ||K' - K(L)|| >= complex stability radius"] = \
            _check(s_k, r_c)
    for name, (ok, ratio) in checks.items():
        record(RESULT, LABEL, name, passed=ok, margin=ratio - 1.0, ratio=ratio, instance=where)
    assert all(ok for ok, _ in checks.values()), checks


@BROKEN_SETTINGS
@given(instances())
def test_broken_overstated_omega_is_rejected(inst):
    game, zeta, a, G, u, DK = inst
    omega = omega_to_complement(game, zeta)
    a_t, b_t = _boundary_pair(game, zeta, tight_direction(game))
    assert _in_sets(game, zeta, a_t, b_t)
    ok, ratio = _check(n2(a_t - b_t), OVERSTATE * omega)
    record(RESULT, LABEL, "broken: omega overstated by 1% (tight pair)", passed=ok,
           broken=True, margin=ratio - 1.0, ratio=ratio,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} zeta={zeta:.3g}")
    assert not ok


@BROKEN_SETTINGS
@given(instances())
def test_broken_not_closed_set_is_rejected(inst):
    game, zeta, a, G, u, DK = inst
    omega = omega_to_complement(game, zeta)
    # A point of Omega's boundary in direction G, and b just outside Omega:
    # b is in the (open) complement of Omega, disjoint from Omega but not closed.
    Qz_ih = _sqrtm_inv(game.Q - zeta * np.eye(game.d))
    a_bd = G / n2(np.linalg.cholesky(game.Rv).T @ G @ Qz_ih)
    b = (1.0 + 1e-6) * a_bd
    assert omega_margin(game, b, zeta) < 0 <= omega_margin(game, a_bd, zeta) + 1e-12
    ok, ratio = _check(n2(a_bd - b), omega)
    record(RESULT, LABEL, "broken: B = complement of Omega (not closed)", passed=ok,
           broken=True, margin=ratio - 1.0, ratio=ratio,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} zeta={zeta:.3g}")
    assert not ok
