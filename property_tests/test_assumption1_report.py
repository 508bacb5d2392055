r"""Assumption 1 (``assum:invertibility``) as reported, and the checker's
record of what it checked.

Assumption 1 (i) is ``P* > 0``, ``Rv - C^T P* C > 0`` and ``(K*, L*)``
stabilizing; (ii) is ``Q - L*^T Rv L* > 0``.  An
:class:`~lqverify.riccati.gare.AssumptionReport` carries each margin (a
smallest eigenvalue, or the spectral radius); checked here on drawn margins,
zero included (every condition is strict):

* ``i``, ``ii``, ``stabilizing`` are those strict inequalities, and
  ``failures()`` has one message per failed condition, in order, with its
  number (and, for a singular ``Q``, why (ii) cannot hold);
  ``require_assumption`` raises exactly the (i) failures, and the (ii) ones
  when asked;
* ``assumption_report`` computes each margin from its definition, and uses a
  spectral radius given to it;
* the paper's two cases (Section 6) are what the paper says: Case 1
  satisfies (i) and (ii), Case 2 (i) only;
* the GARE cross-check reports a failed independent solve as such;
* the certificate checker's report: each check's margin is the number
  checked (``gamma`` for ``gamma > 0``, ``tr Z`` for ``Z != 0``, ``tr(Z F0)``
  computed here from ``Z`` for the no-attenuation claim), its symmetric and
  definite checks carry the exact entry and the definiteness verdict, and a
  failed certificate's conclusion names exactly the failed checks.

Broken inputs: a margin of exactly 0 fails its condition; ``gamma = 0`` and
``Z = 0`` fail their checks.
"""

import copy
import dataclasses
from fractions import Fraction
from unittest import mock

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lqverify import paper_case, solve_gare
from lqverify.certificates import seal, verify
from lqverify.certificates.checker import _Checks
from lqverify.certificates.exact import definiteness, matrix, rational_str, to_float
from lqverify.errors import AssumptionError, InvalidGameError
from lqverify.riccati import gare
from lqverify.riccati.gare import AssumptionReport, assumption_report

from ._record import record

RESULT, LABEL = "Assumption 1", "assum:invertibility"

_margin = st.sampled_from([-0.5, -1e-9, 0.0, 1e-9, 0.25])


@given(_margin, _margin, st.sampled_from([0.5, 1.0 - 1e-12, 1.0, 1.5]), _margin, st.booleans())
def test_the_report_states_each_strict_condition_and_its_number(p, rv, rho, q, q_pd):
    r = AssumptionReport(P_min_eig=p, Rv_minus_CtPC_min_eig=rv, spectral_radius=rho,
                         Q_minus_LtRvL_min_eig=q, Q_positive_definite=q_pd)
    assert r.stabilizing is (rho < 1.0) and r.ii is (q > 0)
    assert r.i is (p > 0 and rv > 0 and rho < 1.0)
    want = []
    if not p > 0:
        want.append(f"Assumption 1 (i) fails: P* is not positive definite (lambda_min(P*) = {p:.6g})")
    if not rv > 0:
        want.append(f"Assumption 1 (i) fails: Rv - C^T P* C is not positive definite "
                    f"(lambda_min = {rv:.6g})")
    if not rho < 1.0:
        want.append(f"Assumption 1 (i) fails: (K*, L*) is not stabilizing (rho = {rho:.6g})")
    if not q > 0:
        why = ("; Q itself is singular (Q >= 0, not Q > 0), so no L has Q - L^T Rv L > 0, "
               "Omega is empty, and the paper's results that need Q > 0 (Assumption 1 (ii), "
               "the projected nested gradient methods, the nash and inner-bound "
               "certificates) do not apply" if not q_pd else "")
        want.append(f"Assumption 1 (ii) fails: Q - L*^T Rv L* is not positive definite "
                    f"(lambda_min = {q:.6g}){why}")
    assert r.failures() == want
    assert r.as_dict() == {"i": r.i, "ii": r.ii, "P_min_eig": p, "Rv_minus_CtPC_min_eig": rv,
                           "spectral_radius": rho, "stabilizing": r.stabilizing,
                           "Q_minus_LtRvL_min_eig": q, "Q_positive_definite": q_pd}
    # require_assumption: the (i) failures, and the (ii) one when asked
    sol = dataclasses.replace(_CASE1, assumption=r)
    for ii in (False, True):
        fails = [f for f in want if ii or "(ii)" not in f]
        if fails:
            with pytest.raises(AssumptionError) as info:
                sol.require_assumption(ii=ii)
            assert str(info.value) == "; ".join(fails)
        else:
            assert sol.require_assumption(ii=ii) is sol
    record(RESULT, LABEL, "the assumption report states each strict condition", passed=True,
           instance=f"p={p} rv={rv} rho={rho} q={q}")


_CASE1 = solve_gare(paper_case(1))


def test_the_papers_cases_and_the_margins_of_the_report():
    for n, ii in ((1, True), (2, False)):
        g = paper_case(n)
        assert g.name == f"case{n}" and np.array_equal(g.Sigma0, 0.03 * np.eye(3))
        assert np.array_equal(g.Ru, np.eye(1)) and np.array_equal(g.Rv, np.eye(1))
        assert np.array_equal(g.Q, (1.0 if n == 1 else 0.01) * np.eye(3))
        sol = solve_gare(g)
        a = sol.assumption
        assert a.i is True and a.ii is ii, (n, a)
        # each margin is its definition
        P, K, L = sol.P, sol.K, sol.L
        assert a.P_min_eig == pytest.approx(np.linalg.eigvalsh(P)[0], rel=1e-12)
        assert a.Rv_minus_CtPC_min_eig == pytest.approx(
            np.linalg.eigvalsh(g.Rv - g.C.T @ P @ g.C)[0], rel=1e-12)
        assert a.Q_minus_LtRvL_min_eig == pytest.approx(
            np.linalg.eigvalsh(g.Q - L.T @ g.Rv @ L)[0], rel=1e-9, abs=1e-14)
        rho = max(abs(np.linalg.eigvals(g.A - g.B @ K - g.C @ L)))
        again = assumption_report(g, P, K, L)
        assert again.spectral_radius == pytest.approx(rho, rel=1e-12) and again.Q_positive_definite
        assert assumption_report(g, P, K, L, spectral_radius=0.125).spectral_radius == 0.125
    with pytest.raises(InvalidGameError) as info:
        paper_case(3)
    assert str(info.value) == "the paper has Case 1 and Case 2; got case 3"


def test_the_cross_check_reports_a_failed_solve_as_failed():
    g = paper_case(1)
    sol = solve_gare(g, cross_check=True)
    cc = sol.cross_check
    assert cc.converged and cc.relative_difference <= 1e-10
    # P given twice as large: the difference is relative to it
    twice = gare._cross_check(g, 2.0 * sol.P, max_iter=50)
    assert twice.relative_difference == pytest.approx(0.5, rel=1e-9)
    method = "Newton on the GARE from the LQR solution of (A, B, Q, Ru)"
    import scipy.linalg

    with mock.patch.object(scipy.linalg, "solve_discrete_are",
                           side_effect=ValueError("no LQR solution")):
        bad = gare._cross_check(g, sol.P, max_iter=50)
    assert bad == gare.CrossCheck(method, False, 0, float("inf"), float("inf"))
    # a Newton point that is no solution, or does not stabilize, is not confirmed
    with mock.patch.object(gare, "newton_polish",
                           return_value=(sol.P + np.eye(3), 1e-3, 7)):
        far = gare._cross_check(g, sol.P, max_iter=50)
    assert far.method == method and far.converged is False and far.iterations == 7
    assert far.residual == 1e-3
    with mock.patch.object(gare, "newton_polish", return_value=(sol.P, 1e-20, 3)), \
            mock.patch.object(gare, "_spectral_radius", return_value=1.0):
        unstable = gare._cross_check(g, sol.P, max_iter=50)
    assert unstable.converged is False and unstable.relative_difference == 0.0
    with mock.patch.object(gare, "newton_polish",
                           return_value=(sol.P, gare.NON_SOLUTION_RESIDUAL, 2)):
        edge = gare._cross_check(g, sol.P, max_iter=50)
    assert edge.converged is True  # (a residual at the threshold is accepted)


@given(st.integers(1, 3), st.data())
def test_each_check_records_what_it_checked(n, data):
    rows = [[Fraction(data.draw(st.integers(-5, 5)), data.draw(st.integers(1, 3)))
             for _ in range(n)] for _ in range(n)]
    sym = [[rows[i][j] + rows[j][i] for j in range(n)] for i in range(n)]
    M = matrix(sym)
    for method in ("auto", "ldl"):
        out = _Checks(method)
        for kind in ("pd", "psd", "nsd"):
            res = definiteness(M, kind, method=method)
            ok = out.definite(f"M_{kind}", "M", M, kind, informational=(kind == "nsd"))
            c = out.items[-1]
            assert ok is res.holds and c.passed is res.holds and c.name == f"M_{kind}"
            assert c.margin_exact == (None if res.margin is None else rational_str(res.margin))
            assert c.margin_float == (None if res.margin is None else to_float(res.margin))
            assert c.detail == res.detail and c.method == res.method
            assert c.informational is (kind == "nsd")
        assert out.symmetric("M", M) is True and out.items[-1].name == "M_symmetric"
        assert out.items[-1].detail == "" and out.items[-1].description == "M is exactly symmetric"
        if n > 1:
            skew = matrix(sym)
            skew[0, 1] = skew[0, 1] + 1
            assert out.symmetric("S", skew) is False
            assert out.items[-1].detail == (f"S[0][1] = {rational_str(skew[0, 1])} but S[1][0] = "
                                            f"{rational_str(skew[1, 0])}")
        x = Fraction(data.draw(st.integers(-9, 9)), 7)
        assert out.add("x", "x >= 0", x >= 0, x, detail="d", method="m") is (x >= 0)
        c = out.items[-1]
        assert (c.passed, c.margin_exact, c.margin_float, c.detail, c.method) == (
            x >= 0, rational_str(x), to_float(x), "d", "m")
        out.add("y", "y", 1)  # a truthy number is recorded as True, no margin
        assert out.items[-1].passed is True and out.items[-1].margin_exact is None


def test_the_no_attenuation_checks_record_their_numbers_and_failures_are_named():
    from lqverify import ZeroSumLQGame
    from lqverify.certificates._robust import certify_no_attenuation
    from ._certs import to_float as rows_to_float, to_hex

    g = ZeroSumLQGame(A=[[0.5]], B=[[1.0]], C=[[1.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]])
    res = certify_no_attenuation(g, 0.05)
    cert = res.certificate
    rep = verify(cert)
    assert rep.valid, [c.name for c in rep.failed_checks()]
    checks = {c.name: c for c in rep.checks}
    Z = [[Fraction(x) for x in row] for row in cert["witness"]["Z"]]
    gamma = Fraction(float.fromhex(cert["parameters"]["gamma"]))
    assert checks["gamma_positive"].margin_exact == rational_str(gamma)
    assert checks["Z_nonzero"].margin_exact == rational_str(sum(Z[i][i] for i in range(len(Z))))
    # tr(Z F0), F0 the constant part of the LMI (rows x, v, x+, Q, Ru; d = m1 = m2 = 1)
    F0 = [[0, 0, 0, 0, 0], [0, -gamma * gamma, 1, 0, 0], [0, 1, 0, 0, 0], [0, 0, 0, -1, 0],
          [0, 0, 0, 0, -1]]
    value = sum(Z[i][j] * F0[j][i] for i in range(5) for j in range(5))
    assert checks["sign"].margin_exact == rational_str(value) and value > 0
    assert rep.derived["gamma"] == rational_str(gamma) and rep.derived["dual_value"] == \
        rational_str(value)
    assert rep.claim == "no-attenuation" and rep.statement == cert["statement"]
    assert rep.game_sha256 == cert["game_sha256"]
    assert rep.content_sha256 == cert["content_sha256"]
    # broken: gamma = 0 (the strict check's boundary) and Z = 0
    b = copy.deepcopy(cert)
    b["parameters"]["gamma"] = (0.0).hex()
    rb = verify(seal(b))
    assert not rb.valid and "gamma_positive" in [c.name for c in rb.failed_checks()]
    zero = copy.deepcopy(cert)
    zero["witness"]["Z"] = to_hex(0.0 * rows_to_float(cert["witness"]["Z"]))
    rz = verify(seal(zero))
    failed = [c.name for c in rz.checks if not c.passed and not c.informational]
    assert "Z_nonzero" in failed and not rz.valid
    assert rz.conclusion == (f"NOT CERTIFIED (failed: {', '.join(failed)}). A valid certificate "
                             f"of this claim would show: {rep.conclusion}")
    with pytest.raises(ValueError) as info:
        verify(cert, method="chol")
    assert str(info.value) == "method must be 'auto', 'bound' or 'ldl'; got 'chol'"
