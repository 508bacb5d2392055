r"""Lemma 2 (``lemma:nonconvex_nonconcave``): there is an ``L`` in
``Omega_`` (``equ:def_Omega_underline``) for which ``min_K C(K, L)`` is a
nonconvex problem, and a ``K`` for which ``max_{L in Omega_} C(K, L)`` is
nonconcave.  The proof (after Fazel et al. 2018) exhibits two stabilizing
gains whose midpoint is not stabilizing; on ``Omega_`` the cost is finite
exactly on stabilizing pairs, so neither the domain nor the cost is convex.

How it is checked.

* The canonical certificates (``certify_nonconvexity(form="K")`` and
  ``form="L"``: ``A = B = C = I`` in dimension 3, ``G1``, ``G2`` of the
  proof, fixed gain 0) verify with the exact rational checker
  (:func:`lqverify.certificates.verify`).
* Along the canonical segment ``G(lam) = lam G1 + (1 - lam) G2``,
  ``I - G(lam)`` has characteristic polynomial ``s^3 - 20 lam (1 - lam) s``,
  so ``rho = sqrt(20 lam (1 - lam))``: the endpoints are nilpotent, the
  midpoint has ``rho = sqrt(5)``, and ``G(lam)`` is stabilizing exactly for
  ``20 lam (1 - lam) < 1``.  Hypothesis draws ``lam`` and checks the
  computed spectral radius against this closed form (relative ``RHO_RTOL``)
  and the classification.
* Hypothesis draws similarity transforms ``T`` (:func:`spd_matrices`, so
  ``cond(T) <= 4``) and certifies ``T G_i T^{-1}`` (closed loops similar to
  the canonical ones, ``Q`` scaled so the form-L gains lie in ``Omega_``);
  every certificate must verify exactly.

Broken inputs, rejected by the same checks: the canonical certificate with
``G2 := G1`` (midpoint = ``G1``, stabilizing), re-sealed so that only the
mathematics can reject it; and the nonconvexity test on a scalar game, where
the stabilizing set is an interval and every convex combination of two
stabilizing gains is stabilizing.

Not tested: nonconvexity of the cost beyond its domain (the cost
restricted to a convex subset of stabilizing gains), which the lemma does
not claim separately.
"""

import copy
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from lqverify import ZeroSumLQGame
from lqverify.certificates import seal, verify
from lqverify.certificates.producer import (
    CANONICAL_G1,
    CANONICAL_G2,
    canonical_nonconvexity_game,
    certify_nonconvexity,
)
from lqverify.strategies import spd_matrices

from ._certs import assert_checks_named
from ._record import record

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"

G1, G2 = np.array(CANONICAL_G1), np.array(CANONICAL_G2)
#: The eigenvalues of this 3x3 matrix (entries <= 10) come out within a
#: few ulps of the closed form: a scan of lam over [1e-300, 1] gave a worst
#: relative error of 4e-16, even next to the nilpotent endpoints, where a
#: generic perturbation of a 3x3 Jordan block could move them by
#: eps^(1/3).  1e-10 relative to max(rho, 1e-10) leaves wide headroom.
RHO_RTOL = 1e-10


def _rho(M):
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def segment_is_nonconvex(game, form, Ga, Gb, fixed):
    """The nonconvexity test on two gains: both stabilizing (rho < 1) and
    the midpoint not (rho >= 1).  Returns ``(passed, rho_a, rho_b, rho_mid)``."""
    def closed(G):
        if form == "K":
            return game.A - game.B @ G - game.C @ fixed
        return game.A - game.B @ fixed - game.C @ G

    ra, rb, rm = _rho(closed(Ga)), _rho(closed(Gb)), _rho(closed((Ga + Gb) / 2))
    return (ra < 1 and rb < 1 and rm >= 1), ra, rb, rm


@pytest.mark.parametrize("form", ["K", "L"])
def test_canonical_certificates_verify_exactly(form):
    cert = certify_nonconvexity(form=form)
    report = verify(cert)
    game = canonical_nonconvexity_game(form)
    ok, ra, rb, rm = segment_is_nonconvex(game, form, G1, G2, np.zeros((3, 3)))
    record(RESULT, LABEL, f"canonical certificate (form {form}) verifies exactly",
           passed=report.valid and ok, margin=rm - 1, instance=f"canonical form {form}")
    assert report.valid, [c.name for c in report.failed_checks()]
    assert_checks_named(report)
    assert ok and rm == pytest.approx(np.sqrt(5), rel=1e-12)


@given(st.floats(0.0, 1.0))
def test_canonical_segment_spectral_radius(lam):
    G = lam * G1 + (1 - lam) * G2
    rho = _rho(np.eye(3) - G)
    q = 20 * lam * (1 - lam)
    exact = np.sqrt(q)
    err = abs(rho - exact) / max(exact, RHO_RTOL)
    # The classification is asserted only clear of the boundary q = 1,
    # where rounding of rho could flip it.
    decided = abs(q - 1) > 1e-9
    classified = (not decided) or ((rho < 1) == (q < 1))
    passed = err <= RHO_RTOL and classified
    record(RESULT, LABEL, "rho(I - G(lam)) = sqrt(20 lam (1 - lam)) on the canonical segment",
           passed=passed, margin=abs(q - 1), ratio=err, instance=f"lam={lam:.6g}")
    assert err <= RHO_RTOL, (lam, rho, exact)
    assert classified, (lam, rho)


@given(spd_matrices(3, cond=4.0), st.sampled_from(["K", "L"]))
def test_similar_instances_certify_exactly(T, form):
    Ti = np.linalg.inv(T)
    Ga, Gb = T @ G1 @ Ti, T @ G2 @ Ti
    game = canonical_nonconvexity_game(form)
    if form == "L":
        # Omega_ = {G : Q - G^T G > 0}: scale Q above ||G||_2^2 of G1, G2, midpoint.
        s = max(np.linalg.norm(G, 2) for G in (Ga, Gb, (Ga + Gb) / 2)) ** 2
        game = game.replace(Q=2.0 * s * np.eye(3))
    ok, ra, rb, rm = segment_is_nonconvex(game, form, Ga, Gb, np.zeros((3, 3)))
    cert = certify_nonconvexity(game, form=form, fixed=np.zeros((3, 3)), G1=Ga, G2=Gb)
    report = verify(cert)
    record(RESULT, LABEL, f"similarity-transformed certificate (form {form}) verifies exactly",
           passed=report.valid and ok, margin=rm - 1,
           instance=f"form {form}, cond(T)={np.linalg.cond(T):.3g}")
    assert ok, (ra, rb, rm)
    assert report.valid, [c.name for c in report.failed_checks()]


@given(st.lists(st.integers(-3, 3), min_size=9, max_size=9), st.sampled_from([2.0, 0.5]),
       st.sampled_from(["K", "L"]))
def test_certificates_with_a_nonzero_fixed_gain_and_unequal_inputs(entries, c, form):
    """The canonical segment moved to a game where the fixed gain F0 is not
    zero and the varying player's input matrix is c I (not the other's I):
    A' = I + (other input) F0 and G -> G / c give the same closed loops, so
    the certificate verifies; the checker must form A - B G - C F0 (form
    K) or A - B F0 - C G (form L) exactly, with the right player on each."""
    F0 = np.array(entries, dtype=float).reshape(3, 3) / 10
    I = np.eye(3)
    game = canonical_nonconvexity_game(form)
    if form == "K":
        game = game.replace(A=I + I @ F0, B=c * I)      # C = I carries the fixed L = F0
    Ga, Gb = G1 / c, G2 / c
    if form == "L":
        game = game.replace(A=I + I @ F0, C=c * I)      # B = I carries the fixed K = F0
        # Omega_ = {G : Q - G^T G > 0}: Q above ||G||_2^2 of G1, G2, midpoint.
        s2 = max(np.linalg.norm(G, 2) for G in (Ga, Gb, (Ga + Gb) / 2)) ** 2
        game = game.replace(Q=2.0 * s2 * I)
    ok, ra, rb, rm = segment_is_nonconvex(game, form, Ga, Gb, F0)
    cert = certify_nonconvexity(game, form=form, fixed=F0, G1=Ga, G2=Gb)
    report = verify(cert)
    record(RESULT, LABEL, f"certificate with a nonzero fixed gain (form {form}) verifies",
           passed=report.valid and ok, margin=rm - 1, instance=f"form {form}, c={c}")
    assert ok and rm == pytest.approx(np.sqrt(5), rel=1e-9), (ra, rb, rm)
    assert report.valid, [c.name for c in report.failed_checks()]
    assert_checks_named(report)
    # What each check is: its name, the closed loop it states, its margin.
    checks = {c.name: c for c in report.checks}
    names = {"X1_symmetric", "X1_pd", "stein_X1", "X2_symmetric", "X2_pd", "stein_X2",
             "Y_symmetric", "stein_Y_midpoint",
             "z_Y_negative"}
    names |= ({"G1_in_Omega_underline", "G2_in_Omega_underline", "Gm_in_Omega_underline"}
              if form == "L" else {"fixed_L_in_Omega_underline"})
    assert set(checks) == names, sorted(checks)
    loop = "A - B G - C L" if form == "K" else "A - B K - C G"
    assert all(loop in checks[f"stein_X{i}"].description for i in (1, 2))
    zYz = float(report.derived["zYz_float"])
    assert zYz < 0 and checks["z_Y_negative"].margin_float == -zYz
    w = cert.certificate["witness"]

    def edited(part, key, value):
        c2 = copy.deepcopy(cert.certificate)
        c2[part][key] = value
        return verify(seal(c2))

    # z = 0: z^T Y z = 0 is not < 0.
    rep = edited("witness", "z", [float.hex(0.0)] * 3)
    assert "z_Y_negative" in {c.name for c in rep.failed_checks()}
    # X1 = I certifies nothing when ||A1||_2 >= 1 (I - A1 A1^T is not > 0).
    A1 = (game.A - game.B @ Ga - game.C @ F0) if form == "K" else (game.A - game.B @ F0 - game.C @ Ga)
    if np.linalg.norm(A1, 2) >= 1.001:
        rep = edited("witness", "X1", [[float.hex(float(i == j)) for j in range(3)] for i in range(3)])
        assert "stein_X1" in {c.name for c in rep.failed_checks()}
    # A tiny Q: the L-form gains leave Omega_underline (a failure); for the
    # K form the fixed L's membership is informational (the claim stands).
    rep = edited("game", "Q", [[float.hex(1e-6 * (i == j)) for j in range(3)] for i in range(3)])
    failed = {c.name for c in rep.failed_checks()}
    if form == "L":
        assert {"G1_in_Omega_underline", "G2_in_Omega_underline"} <= failed and not rep.valid
    else:
        fixed = {c.name: c for c in rep.checks}["fixed_L_in_Omega_underline"]
        assert fixed.informational and rep.valid and not failed
        assert fixed.passed == bool(np.all(np.linalg.eigvalsh(1e-6 * I - F0.T @ F0) > 0))
    # Broken twin: G2 := G1 makes the midpoint G1, which is stabilizing, so
    # no Y, z can show it is not (Stein: Y - Am Y Am^T > 0 with Am stable
    # forces Y > 0).
    bad = copy.deepcopy(cert.certificate)
    bad["witness"]["G2"] = copy.deepcopy(bad["witness"]["G1"])
    failed = {c.name for c in verify(seal(bad)).failed_checks()}
    assert failed & {"z_Y_negative", "stein_Y_midpoint"}, failed


@pytest.mark.parametrize("form", ["K", "L"])
def test_broken_tampered_certificate_is_rejected(form):
    cert = copy.deepcopy(certify_nonconvexity(form=form).certificate)
    cert["witness"]["G2"] = copy.deepcopy(cert["witness"]["G1"])  # midpoint := G1, stabilizing
    bad = seal(cert)  # fresh fingerprints: only the mathematics can reject it
    report = verify(bad)
    record(RESULT, LABEL, f"broken: certificate with G2 := G1 (form {form}), re-sealed",
           passed=report.valid, broken=True, instance=f"canonical form {form}")
    assert not report.valid
    assert "z_Y_negative" in {c.name for c in report.failed_checks()} or \
        "stein_Y_midpoint" in {c.name for c in report.failed_checks()}


@given(st.floats(0.01, 1.99), st.floats(0.01, 1.99))
def test_broken_scalar_game_has_convex_stabilizing_set(ka, kb):
    """For A = B = 1 the stabilizing K form the interval (0, 2): the
    nonconvexity test must reject every pair of stabilizing gains."""
    game = ZeroSumLQGame(A=[[1.0]], B=[[1.0]], C=[[0.1]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]],
                         name="scalar")
    ok, ra, rb, rm = segment_is_nonconvex(game, "K", np.array([[ka]]), np.array([[kb]]),
                                          np.zeros((1, 1)))
    record(RESULT, LABEL, "broken: nonconvexity claimed on a scalar game", passed=ok, broken=True,
           margin=rm - 1, instance=f"K1={ka:.3g} K2={kb:.3g}")
    assert not ok


# --- The checker's exact PSD test, at a zero pivot ---------------------------
#
# Every Lemma 2 certificate (and every other) rests on the exact
# definiteness test.  Its elimination decides M >= 0 by "no negative pivot,
# and every zero pivot has an all-zero remaining column".  M = L diag(D, S) L^T
# with L = [[L11, 0], [L21, I]] unit lower triangular meets the pivots of D
# (positive), then S itself: with S = [[0, c], [c, e]] and c != 0 the zero
# pivot has a nonzero column and M is indefinite (congruent to S, whose
# determinant is -c^2 < 0); with c = 0 and e >= 0 it is semidefinite.  An
# elimination that skipped every zero pivot would call both PSD.

@st.composite
def _zero_pivot_matrices(draw):
    k = draw(st.integers(0, 3))
    n = k + 2
    small = st.integers(-4, 4)
    rows = []
    for i in range(n):
        row = []
        for j in range(n):
            if j == i:
                row.append(Fraction(1))
            elif j < i and not (i >= k and j >= k):
                row.append(Fraction(draw(small), draw(st.integers(1, 3))))
            else:
                row.append(Fraction(0))
        rows.append(row)
    D = [Fraction(draw(st.integers(1, 5)), draw(st.integers(1, 3))) for _ in range(k)]
    c = Fraction(draw(st.integers(1, 5)), draw(st.integers(1, 3))) * draw(st.sampled_from([1, -1]))
    e = Fraction(draw(st.integers(0, 5)), draw(st.integers(1, 3)))
    return rows, D, c, e


@given(_zero_pivot_matrices())
def test_exact_psd_rejects_a_zero_pivot_with_a_nonzero_column(args):
    from lqverify.certificates.exact import definiteness, matrix

    rows, D, c, e = args
    n = len(rows)
    k = n - 2
    Lm = matrix(rows)

    def congruent(S):
        mid = [[Fraction(0)] * n for _ in range(n)]
        for i, di in enumerate(D):
            mid[i][i] = di
        for i in range(2):
            for j in range(2):
                mid[k + i][k + j] = S[i][j]
        return Lm * matrix(mid) * Lm.transpose()

    indefinite = congruent([[Fraction(0), c], [c, e]])
    semidefinite = congruent([[Fraction(0), Fraction(0)], [Fraction(0), e]])
    for method in ("ldl", "auto"):
        assert not definiteness(indefinite, "psd", method=method).holds, method
        assert definiteness(semidefinite, "psd", method=method).holds, method
        assert not definiteness(semidefinite, "pd", method=method).holds, method
    record(RESULT, LABEL, "exact PSD test at a zero pivot", passed=True, instance=f"n={n}")


# --- The checker's exact arithmetic: inertia, and the helpers ------------------
#
# Sylvester's law of inertia: M = P L diag(D) L^T P^T with L unit lower
# triangular and P a permutation has as many positive, zero and negative
# eigenvalues as D has entries of each sign.  So the truth of every kind is
# known from D, whatever route (the rounding bound, the elimination, the
# diagonal shortcut) `definiteness` takes; "bound" alone may be inconclusive
# but never wrong.  The helpers every claim builds its matrices with are
# checked against Fraction arithmetic, their definition.

@st.composite
def _inertia_matrices(draw):
    n = draw(st.integers(1, 6))
    signs = draw(st.lists(st.sampled_from([-1, 0, 1, 1, 1]), min_size=n, max_size=n))
    D = [Fraction(s * draw(st.integers(1, 9)), draw(st.integers(1, 4))) for s in signs]
    dense = draw(st.booleans())  # False: L = I, a diagonal matrix (the shortcut)
    Lrows = [[Fraction(1) if i == j else
              (Fraction(draw(st.integers(-4, 4)), draw(st.integers(1, 3))) if dense and j < i
               else Fraction(0)) for j in range(n)] for i in range(n)]
    perm = draw(st.permutations(range(n)))
    return Lrows, D, perm


def _expected(D, kind):
    return {"pd": all(x > 0 for x in D), "psd": all(x >= 0 for x in D),
            "nd": all(x < 0 for x in D), "nsd": all(x <= 0 for x in D)}[kind]


@given(_inertia_matrices())
def test_exact_definiteness_is_the_inertia_of_a_congruent_diagonal(args):
    from lqverify.certificates.exact import asymmetry, definiteness, is_pd, is_psd, matrix

    Lrows, D, perm = args
    n = len(D)
    Pm = matrix([[Fraction(int(perm[i] == j)) for j in range(n)] for i in range(n)])
    Lm = matrix(Lrows)
    Dm = matrix([[D[i] if i == j else Fraction(0) for j in range(n)] for i in range(n)])
    M = Pm * Lm * Dm * Lm.transpose() * Pm.transpose()
    assert asymmetry(M) is None
    for kind in ("pd", "psd", "nd", "nsd"):
        truth = _expected(D, kind)
        for method in ("auto", "ldl"):
            r = definiteness(M, kind, method=method)
            assert r.holds == truth, (kind, method, D, r.detail)
            assert r.symmetric and r.kind == kind
        bound = definiteness(M, kind, method="bound")
        assert not bound.holds or truth, (kind, D, bound.detail)  # sound, maybe inconclusive
    assert is_pd(M) == _expected(D, "pd") and is_psd(M) == _expected(D, "psd")
    record(RESULT, LABEL, "exact definiteness = inertia (Sylvester)", passed=True,
           instance=f"n={n} signs={''.join('+0-'[1 - (x > 0) + (x < 0)] for x in D)}")


@given(_inertia_matrices(), st.data())
def test_broken_asymmetric_matrix_fails_every_kind(args, data):
    """Broken twin: one entry moved off symmetry.  The quadratic form only
    sees the symmetric part, so a certificate resting on such a matrix is
    malformed; every kind must fail and name the entry."""
    from lqverify.certificates.exact import asymmetry, definiteness, fmpq, matrix

    Lrows, D, perm = args
    n = len(D)
    assume(n >= 2)
    i = data.draw(st.integers(1, n - 1))
    j = data.draw(st.integers(0, i - 1))
    M = matrix(Lrows) * matrix([[D[a] if a == b else Fraction(0) for b in range(n)]
                                for a in range(n)]) * matrix(Lrows).transpose()
    M[i, j] = M[i, j] + fmpq(1, 7)
    where = asymmetry(M)
    assert where is not None and sorted(where) == [j, i]
    for kind in ("pd", "psd", "nd", "nsd"):
        for method in ("auto", "ldl", "bound"):
            r = definiteness(M, kind, method=method)
            assert not r.holds and not r.symmetric, (kind, method)
    record(RESULT, LABEL, "broken: asymmetric matrix", passed=False, broken=True, instance=f"n={n}")


_rationals = st.fractions(min_value=-50, max_value=50, max_denominator=60)


@given(st.lists(_rationals, min_size=1, max_size=5), st.integers(1, 4), st.data())
def test_exact_helpers_are_fraction_arithmetic(entries, c, data):
    from lqverify.certificates.exact import (block, column, fmpq_to_fraction, identity, matrix,
                                             to_fmpq, trace, trace_product, zeros)

    r = len(entries)
    col = column(entries)
    assert (col.nrows(), col.ncols()) == (r, 1)
    assert [fmpq_to_fraction(col[i, 0]) for i in range(r)] == entries
    for x in entries:
        q = fmpq_to_fraction(to_fmpq(x))
        assert isinstance(q, Fraction) and q == x
    Z = zeros(r, c)
    assert (Z.nrows(), Z.ncols()) == (r, c)
    assert all(Z[i, j] == 0 for i in range(r) for j in range(c))
    A = [[data.draw(_rationals) for _ in range(r)] for _ in range(r)]
    B = [[data.draw(_rationals) for _ in range(r)] for _ in range(r)]
    assert fmpq_to_fraction(trace(matrix(A))) == sum(A[i][i] for i in range(r))
    assert fmpq_to_fraction(trace_product(matrix(A), matrix(B))) == sum(
        A[i][k] * B[k][i] for i in range(r) for k in range(r))
    I = identity(r)
    assert all(I[i, j] == int(i == j) for i in range(r) for j in range(r))
    M = block(matrix(A), col, col.transpose(), matrix([[entries[0]]]))
    assert (M.nrows(), M.ncols()) == (r + 1, r + 1)
    F = fmpq_to_fraction
    assert all(F(M[i, j]) == A[i][j] for i in range(r) for j in range(r))
    assert all(F(M[i, r]) == entries[i] and F(M[r, i]) == entries[i] for i in range(r))
    assert F(M[r, r]) == entries[0]
