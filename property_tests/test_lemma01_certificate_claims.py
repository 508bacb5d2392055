r"""Lemma 1 (``lemma:saddle_point_formal``) and Lemma 8 (``lemma:proj_prop``)
as certified: hand-built exact certificates whose validity is known in
closed form, at the boundaries of the inequalities the checker decides.

* **attenuation** (``A = 1/2``, ``B = 1``, ``C = 1/8``, ``Q = Ru = Rv0 =
  1``, ``K = 0``, ``P = 2``): the bounded-real LMI at ``gamma`` is ``[[-1/2,
  1/8], [1/8, 1/32 - gamma^2]] <= 0``, i.e. ``gamma >= 1/4``, which is the
  H-infinity norm ``C / (1 - A)`` of ``x+ = x/2 + v/8``: the certificate is
  valid exactly for ``gamma >= 1/4`` (``gamma < 1`` included), and then the
  dissipation inequality ``sum x_t^2 <= gamma^2 sum v_t^2 + 2 x0^2`` holds
  along drawn exact trajectories.
* **no-attenuation** (``A = 0``, ``B = C = Q = Ru = Rv0 = 1``, ``gamma =
  2/3``; ``Z = w w^T``, ``w = (1, w2, 1, 1, 1)`` in the LMI's rows ``x, v,
  x+, Q, Ru``): the adjoint conditions hold, ``tr(Z F0) = -4/9 w2^2 + 2 w2 -
  2``, zero at ``w2 = 3/2`` and ``3`` (a valid Farkas certificate: the
  check is ``>= 0``); valid exactly when it is ``>= 0``.  The same in
  dimension 2 (two copies, ``m1 = m2 = 2``).  An asymmetric ``Z`` fails
  ``Z_symmetric`` with the entry named.  The block map is the LMI's row
  order ``(d, m2, d, d, m1)``.
* **nash** (``A = 1/2``, ``B = 1``, ``C = 1/4``, ``Q = Ru = Rv = Sigma0 =
  1``, ``K = L = 0``, ``P_lower = 0``, ``P_upper = p``): valid exactly when
  ``[[1 - 3p/4, p/8], [p/8, p/16 - 1]] <= 0`` (decided here by the signs of
  its entries and determinant); then ``p >= 4/3 = C(0, 0)``; the
  informational ``Rv - C^T P_upper C > 0`` is ``1 - p/16 > 0`` with that
  margin; ``eps_bound`` holds iff ``eps = p <= eps_bound`` and says so in its
  description.
* **projection** (``Q = 2``, ``Rv = 1``, ``zeta = 1``: ``Omega = [-1, 1]``;
  ``L_tilde = 1 + a^2``, ``Z_factor = (a, -a)``, the optimal multiplier):
  ``gap = (L_hat - L_tilde)^2 - (L_tilde - 1)^2 >= (L_hat - 1)^2 =
  ||L_hat - P_Omega(L_tilde)||^2`` for ``L_hat in Omega``; ``gap_bound`` holds
  iff ``gap <= eps_sq_bound`` and says so in its description.
* a parsed :class:`~lqverify.certificates.format.Certificate` verifies as
  its JSON object does.

Broken inputs, rejected: ``gamma < 1/4``, ``w2`` outside ``[3/2, 3]``, an
asymmetric ``Z``, ``p`` with a non-definite upper LMI, ``L_hat`` outside
``Omega``, bounds below the value they bound, and the block map with ``m1``
and ``m2`` swapped.
"""

import copy
from fractions import Fraction

import pytest
from flint import fmpq_mat
from hypothesis import example, given
from hypothesis import strategies as st

from lqverify.certificates import seal, verify
from lqverify.certificates.checker import _no_attenuation_blocks
from lqverify.certificates.format import CertificateFormatError, parse_certificate

from ._certs import assert_checks_named
from ._record import record

RESULT, LABEL = "Lemma 1", "lemma:saddle_point_formal"
RESULT_PROJ, LABEL_PROJ = "Lemma 8", "lemma:proj_prop"


def _num(x):
    x = Fraction(x)
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


def _mat(rows):
    return [[_num(x) for x in row] for row in rows]


def _eye(n, c=1):
    return [[c if i == j else 0 for j in range(n)] for i in range(n)]


def _cert(claim, game, parameters, witness):
    full = {"A": [[0]], "B": [[1]], "C": [[1]], "Q": [[1]], "Ru": [[1]], "Rv": [[1]],
            "Sigma0": [[1]]}
    full.update(game)
    return seal({
        "format": "lqverify-certificate", "version": 1, "claim": claim,
        "statement": f"a hand-built {claim} certificate",
        "game": {k: _mat(v) for k, v in full.items()},
        "parameters": {k: v if isinstance(v, str) else _mat(v) if isinstance(v, list) else _num(v)
                       for k, v in parameters.items()},
        "witness": {k: _mat(v) for k, v in witness.items()},
        "producer": {},
    })


def _checks(report):
    return {c.name: c for c in report.checks}


fractions = st.fractions(min_value=0, max_value=2, max_denominator=64)


# ------------------------------------------------------------- attenuation

@given(st.fractions(min_value=Fraction(1, 64), max_value=1, max_denominator=64),
       st.lists(st.integers(-4, 4), min_size=7, max_size=7))
@example(Fraction(1, 4), [1, 0, 0, 0, 0, 0, 0])   # the H-infinity norm itself
@example(Fraction(3, 4), [0, 1, -1, 2, 0, 0, 1])  # below 1: attained
@example(Fraction(15, 64), [0, 1, 1, 1, 1, 1, 1])  # just below 1/4: not attained
def test_attenuation_is_certified_exactly_from_the_h_infinity_norm(gamma, seq):
    A, C, P = Fraction(1, 2), Fraction(1, 8), Fraction(2)
    cert = _cert("attenuation", {"A": [[A]], "C": [[C]]}, {"K": [[0]], "gamma": gamma},
                 {"P": [[P]]})
    report = verify(cert)
    assert_checks_named(report)
    failed = [c.name for c in report.failed_checks()]
    assert report.valid is (gamma >= Fraction(1, 4)), (gamma, failed)
    if report.valid:
        # the conclusion along an exact trajectory: sum x'Qx <= gamma^2 sum v^2 + x0'P x0
        x0, vs = Fraction(seq[0]), [Fraction(v, 3) for v in seq[1:]]
        x, total = x0, Fraction(0)
        for v in vs:
            total += x * x
            x = A * x + C * v
        assert total <= gamma ** 2 * sum(v * v for v in vs) + P * x0 * x0
    else:  # broken: below the norm, the (2, 2) block's Schur complement is positive
        assert failed == ["bounded_real_lmi"]
    record(RESULT, LABEL, "attenuation certified exactly from the H-infinity norm",
           passed=report.valid, broken=gamma < Fraction(1, 4), instance=f"gamma={gamma}")


# ---------------------------------------------------------- no-attenuation

def _farkas(ws, d):
    """``Z = sum w w^T`` for ``d`` copies of the scalar game, each ``w`` in
    the rows ``(x, v, x+, Q, Ru)`` of copy ``c`` (coordinate ``c`` of each block)."""
    n = 5 * d
    Z = [[Fraction(0)] * n for _ in range(n)]
    for c, w2 in enumerate(ws):
        w = [Fraction(0)] * n
        for block, value in enumerate((1, w2, 1, 1, 1)):
            w[block * d + c] = Fraction(value)
        for i in range(n):
            for j in range(n):
                Z[i][j] += w[i] * w[j]
    return Z


def _value(w2, gamma=Fraction(2, 3)):
    # tr(Z F0) for w = (1, w2, 1, 1, 1): -gamma^2 w2^2 + 2 w2 C - 1/Q - 1/Ru
    return -gamma ** 2 * w2 ** 2 + 2 * w2 - 2


@given(st.lists(st.fractions(min_value=0, max_value=4, max_denominator=8), min_size=1, max_size=2))
@example([Fraction(3)])           # tr(Z F0) = 0: still a Farkas certificate
@example([Fraction(3, 2), Fraction(2)])
@example([Fraction(4)])           # tr(Z F0) < 0
def test_no_attenuation_farkas_certificates_at_the_sign_boundary(ws):
    d = len(ws)
    game = {"A": _eye(d, 0), "B": _eye(d), "C": _eye(d), "Q": _eye(d), "Ru": _eye(d),
            "Rv": _eye(d), "Sigma0": _eye(d)}
    cert = _cert("no-attenuation", game, {"gamma": Fraction(2, 3)}, {"Z": _farkas(ws, d)})
    report = verify(cert)
    names = assert_checks_named(report)
    assert names == ["gamma_positive", "game_Q_pd", "game_Ru_pd", "game_Rv_pd", "Z_symmetric", "Z_psd",
                     "Z_nonzero", "adjoint_X_zero", "adjoint_Y_zero", "sign"]
    checks = _checks(report)
    value = sum(_value(w2) for w2 in ws)
    assert checks["adjoint_X_zero"].passed and checks["adjoint_Y_zero"].passed
    assert Fraction(report.derived["dual_value"]) == value
    assert report.valid is (value >= 0) and checks["sign"].passed is (value >= 0), (ws, value)
    # broken: Z with one off-diagonal entry changed is not symmetric, and says where
    Z = _farkas(ws, d)
    Z[0][1] += 1
    bad = verify(_cert("no-attenuation", game, {"gamma": Fraction(2, 3)}, {"Z": Z}))
    sym = _checks(bad)["Z_symmetric"]
    assert not bad.valid and not sym.passed
    assert sym.detail == f"Z[0][1] = {_num(Z[0][1])} but Z[1][0] = {_num(Z[1][0])}", sym.detail
    record(RESULT, LABEL, "no-attenuation Farkas certificates at the sign boundary",
           passed=report.valid, broken=value < 0, instance=f"w2={[str(w) for w in ws]}")


@given(st.integers(1, 3), st.integers(1, 3), st.integers(1, 3), st.data())
def test_the_no_attenuation_blocks_are_the_lmi_rows(d, m1, m2, data):
    sizes = (d, m2, d, d, m1)  # rows x, v, x+, Q, Ru
    n = sum(sizes)
    rows = [[data.draw(st.integers(-9, 9)) for _ in range(n)] for _ in range(n)]
    blocks = _no_attenuation_blocks(fmpq_mat(n, n, [x for r in rows for x in r]), d, m1, m2)
    starts = [sum(sizes[:k]) for k in range(5)]
    assert sorted(blocks) == [(a, b) for a in range(5) for b in range(5)]
    for (a, b), blk in blocks.items():
        want = [r[starts[b]:starts[b] + sizes[b]] for r in rows[starts[a]:starts[a] + sizes[a]]]
        assert blk.tolist() == want, (a, b)
    # broken: the blocks of the order (d, m1, d, d, m2) are not these when
    # m1 != m2 (the comparison above rejects them)
    if m1 != m2:
        wrong = (d, m1, d, d, m2)
        ws = [sum(wrong[:k]) for k in range(5)]
        other = [r[ws[1]:ws[1] + wrong[1]] for r in rows[ws[1]:ws[1] + wrong[1]]]
        assert blocks[1, 1].tolist() != other
    record(RESULT, LABEL, "the no-attenuation blocks are the LMI rows", passed=True,
           instance=f"d={d} m1={m1} m2={m2}")


# -------------------------------------------------------------------- nash

def _nsd2(a, b, c):
    """Whether ``[[a, b], [b, c]] <= 0`` (exact: signs of the entries and determinant)."""
    return a <= 0 and c <= 0 and a * c - b * b >= 0


@given(st.fractions(min_value=1, max_value=20, max_denominator=16), fractions)
@example(Fraction(2), Fraction(3))
@example(Fraction(16), Fraction(16))  # Rv - C^T P_upper C = 0
@example(Fraction(4, 3), Fraction(4, 3))  # P_upper = P_{0,0}: the upper LMI's (1, 1) entry is 0
def test_nash_certificates_decide_the_upper_lmi_and_the_informational_margin(p, extra):
    A, C = Fraction(1, 2), Fraction(1, 4)
    bound = p + extra - Fraction(1, 2)  # eps = p; the bound is on either side of it
    cert = _cert("nash", {"A": [[A]], "C": [[C]]},
                 {"K": [[0]], "L": [[0]], "eps_bound": bound},
                 {"P_lower": [[0]], "P_upper": [[p]]})
    report = verify(cert)
    names = assert_checks_named(report)
    assert names[-2:] == ["eps_bound", "Rv_minus_CPuC_pd"]
    checks = _checks(report)
    upper_ok = _nsd2(A * A * p - p + 1, A * p * C, C * C * p - 1)
    assert checks["upper_lmi"].passed is upper_ok
    # eps = tr(P_upper Sigma0) - tr(P_lower Sigma0) = p, and the bound's check says so
    assert Fraction(report.derived["eps"]) == p
    eb = checks["eps_bound"]
    assert eb.passed is (p <= bound) and Fraction(eb.margin_exact) == bound - p
    assert eb.description.startswith("eps <= eps_bound")
    assert f"{float(bound):.6g}" in eb.description
    assert report.valid is (upper_ok and p <= bound)
    if upper_ok:  # the enclosure contains C(0, 0) = Q / (1 - A^2) = 4/3
        assert Fraction(0) <= Fraction(4, 3) <= p
    # the informational consequence: Rv - C^T P_upper C = 1 - p/16, with that margin
    info = checks["Rv_minus_CPuC_pd"]
    assert info.informational and info.passed is (1 - C * C * p > 0)
    assert Fraction(info.margin_exact) == 1 - C * C * p
    # broken: below P_{0,0} = 4/3 the upper LMI fails (the enclosure would miss the cost)
    low = verify(_cert("nash", {"A": [[A]], "C": [[C]]}, {"K": [[0]], "L": [[0]]},
                       {"P_lower": [[0]], "P_upper": [[Fraction(4, 3) * p / (p + 1)]]}))
    assert "upper_lmi" in [c.name for c in low.failed_checks()]
    record(RESULT, LABEL, "nash: the upper LMI and the informational margin", passed=report.valid,
           broken=not (upper_ok and p <= bound), instance=f"p={p}")


# -------------------------------------------------------------- projection

@given(st.fractions(min_value=Fraction(1, 8), max_value=2, max_denominator=8),
       st.fractions(min_value=-1, max_value=1, max_denominator=16), fractions)
@example(Fraction(1), Fraction(1), Fraction(0))   # L_hat = P_Omega(L_tilde): gap 0
@example(Fraction(1, 2), Fraction(-1, 2), Fraction(1, 4))
def test_projection_gap_bounds_the_distance_to_the_projection(a, L_hat, bound):
    L_tilde = 1 + a * a  # outside Omega = [-1, 1]; P_Omega(L_tilde) = 1
    game = {"A": [[Fraction(1, 2)]], "Q": [[2]]}
    params = {"L_tilde": [[L_tilde]], "zeta": 1, "kind": "gd", "eps_sq_bound": bound}
    cert = _cert("projection", game, params, {"L_hat": [[L_hat]], "Z_factor": [[a], [-a]]})
    report = verify(cert)
    assert_checks_named(report)
    checks = _checks(report)
    dual = -a ** 4 + 2 * a * a * L_tilde - 2 * a * a  # g(Z) of the module docstring
    gap = (L_hat - L_tilde) ** 2 - dual
    assert dual == (L_tilde - 1) ** 2  # the optimal multiplier: no duality gap
    assert Fraction(report.derived["gap"]) == gap
    assert (L_hat - 1) ** 2 <= gap  # the claim, at the exact projection
    gb = checks["gap_bound"]
    assert gb.passed is (gap <= bound) and Fraction(gb.margin_exact) == bound - gap
    assert gb.description.startswith("gap <= eps_sq_bound")
    assert f"{float(bound):.6g}" in gb.description
    assert report.valid is (gap <= bound)
    # broken: L_hat outside Omega fails L_hat_in_Omega
    out = verify(_cert("projection", game, params, {"L_hat": [[L_tilde]], "Z_factor": [[a], [-a]]}))
    assert "L_hat_in_Omega" in [c.name for c in out.failed_checks()]
    record(RESULT_PROJ, LABEL_PROJ, "the gap bounds the distance to the projection",
           passed=report.valid, broken=gap > bound, instance=f"a={a} L_hat={L_hat}")


# ------------------------------------------------------- parsed certificates

@given(st.sampled_from(["attenuation", "no-attenuation"]))
def test_a_parsed_certificate_verifies_as_its_object(claim):
    if claim == "attenuation":
        cert = _cert("attenuation", {"A": [[Fraction(1, 2)]], "C": [[Fraction(1, 8)]]},
                     {"K": [[0]], "gamma": Fraction(1, 2)}, {"P": [[2]]})
    else:
        cert = _cert("no-attenuation", {}, {"gamma": Fraction(2, 3)}, {"Z": _farkas([2], 1)})
    want = verify(cert)
    got = verify(parse_certificate(cert))
    assert want.valid and got.to_dict() == want.to_dict()
    # broken: a stale fingerprint is refused before any check
    stale = copy.deepcopy(cert)
    stale["witness"] = copy.deepcopy(stale["witness"])
    key = next(iter(stale["witness"]))
    stale["witness"][key][0][0] = "7"
    with pytest.raises(CertificateFormatError, match="sha256"):
        verify(stale)
    record(RESULT, LABEL, "a parsed certificate verifies as its object", passed=True,
           instance=claim)
