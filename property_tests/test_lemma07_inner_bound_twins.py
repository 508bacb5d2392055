r"""Lemma 7 (``lemma:optim_of_KL``), the checker's inner-bound claim against
witnesses that satisfy a *wrong form* of one of its checks but not the
claim's own (issue 14: the checker's claims exercised with generated-broken
witnesses).

A valid certificate of ``Q_L <= P_L_lower <= P_L* <= P_hat <=
P_star_lower <= P*`` (``certify_inner_bound`` at a drawn ``L`` in
``Omega_underline``) is taken apart, one witness replaced and the
certificate re-sealed, so that only the mathematics rejects it:

* a destabilizing ``K`` fails ``stein_X`` (``X - Acl X Acl^T > 0``; the
  wrong sign, ``X + Acl X Acl^T > 0``, holds for every ``X > 0``);
* ``P_hat`` solving ``P - Acl^T P Acl = Q - K^T Ru K - L^T Rv L + eps I``
  fails ``P_hat_lyapunov`` by ``-2 K^T Ru K + eps I`` (the wrong sign of
  ``K^T Ru K`` in ``Q_KL`` would accept it);
* ``P_hat`` solving ``P + Acl^T P Acl = Q_KL + eps I`` fails it by
  ``eps I - 2 Acl^T P_hat Acl`` (a wrong sign of the ``Acl^T P Acl`` term
  would accept it).

The valid certificate itself verifies (the same check passes on the right
witness), so each twin is rejected for the change alone.
"""

import copy

import numpy as np
from hypothesis import event, given, reject, settings
from hypothesis import strategies as st

from lqverify.certificates import verify
from lqverify.policy import closed_loop_spectral_radius
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_underline_members

from ._certs import failed_checks, to_float, to_hex
from ._record import record

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"


@settings(max_examples=8)
@given(games(d=st.integers(1, 3), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_inner_bound_twins_of_the_lyapunov_and_stein_checks_fail(drawn, data):
    from lqverify.certificates.producer import certify_inner_bound

    game, sol = drawn
    L = data.draw(omega_underline_members(game, max_fill=0.8), label="L")
    gap = float(np.linalg.eigvalsh(sol.P - solve_inner(game, L).P)[0])
    if not gap > 1e-9 * float(np.abs(sol.P).max()):
        event("P_L* = P* in some direction: no certificate with a margin")
        reject()
    cert = certify_inner_bound(game, L, solution=sol).certificate
    assert verify(cert).valid
    _twins(game, cert, L)
    record(RESULT, LABEL, "inner-bound: wrong-form twins fail", passed=True,
           instance=f"d={game.d}")


def _twins(game, cert, L):
    """Witnesses that satisfy a wrong form of a check but not the claim's:
    a destabilizing K fails stein_X (X + Acl X Acl^T > 0 always holds);
    P_hat solving P - Acl^T P Acl = Q - K^T Ru K - L^T Rv L + eps I fails
    P_hat_lyapunov by -2 K^T Ru K + eps I; P_hat solving
    P + Acl^T P Acl = Q_KL + eps I fails it by eps I - 2 Acl^T P_hat Acl."""
    import scipy.linalg

    w = cert["witness"]
    K = to_float(w["K"])
    d = game.d
    D = np.ones_like(K) if not np.any(game.B) else game.B.T / np.linalg.norm(game.B)
    t = 1.0
    while closed_loop_spectral_radius(game, K + t * D, L) < 1.0 and t < 1e12:
        t *= 2.0
    if t < 1e12:
        broken = copy.deepcopy(cert)
        broken["witness"]["K"] = to_hex(K + t * D)
        assert "stein_X" in failed_checks(broken)
    else:
        event("no destabilizing direction for the stein_X twin")
    Acl = game.A - game.B @ K - game.C @ L
    KRK, LRL = K.T @ game.Ru @ K, L.T @ game.Rv @ L
    Q_KL = game.Q + KRK - LRL
    eps = 1e-9 * np.linalg.norm(game.Q, 2)
    P1 = scipy.linalg.solve_discrete_lyapunov(Acl.T, game.Q - KRK - LRL + eps * np.eye(d))
    P2 = np.linalg.solve(np.eye(d * d) + np.kron(Acl.T, Acl.T),
                         (Q_KL + eps * np.eye(d)).ravel()).reshape(d, d)
    for P_hat, fails in ((P1, np.linalg.eigvalsh(KRK)[-1] > eps),
                         (P2, np.linalg.eigvalsh(Acl.T @ P2 @ Acl)[-1] > eps)):
        if not fails:
            event("the P_hat twin satisfies the Lyapunov check (K = 0 or Acl^T P_hat Acl <= 0)")
            continue
        broken = copy.deepcopy(cert)
        broken["witness"]["P_hat"] = to_hex((P_hat + P_hat.T) / 2)
        assert "P_hat_lyapunov" in failed_checks(broken)


