"""Certificates of games with a cross weight ``N`` (stage cost ``x'Qx + 2x'Nu
+ u'Ru u``, a performance output ``z = C1 x + D12 u``): the H-infinity claims
state the game with its ``N`` and the gain in its own coordinates, and the
exact checker verifies them on that game (issue 26, item 2).

The plant is the quarter-car active suspension of :mod:`lqverify.plants`
weighted as in H-infinity suspension design (e.g. Hrovat, "Survey of
advanced suspension developments and related optimal control applications",
Automatica 33, 1997): the body acceleration, which the actuator force drives
directly (``D12 != 0``), with the suspension deflection, the road holding and
the control effort."""

import copy

import control
import numpy as np
import pytest

from lqverify import ZeroSumLQGame, attenuation, cli, load_game, save_game
from lqverify.certificates import CertificateFormatError, seal, to_fraction, verify
from lqverify.hinfnorm import hinf_norm
from lqverify.plants import continuous_model


def quarter_car_acceleration() -> ZeroSumLQGame:
    cp = continuous_model("quarter-car")
    sysd = control.c2d(control.ss(cp.A, np.hstack([cp.Bu, cp.Bv]), np.eye(4), 0), cp.Ts)
    C1 = np.vstack([0.1 * cp.A[1:2], [[1, 0, 0, 0]], [[0, 0, 1, 0]], np.zeros((1, 4))])
    D12 = np.vstack([0.1 * cp.Bu[1:2], [[0.0]], [[0.0]], [[1e-2]]])
    return ZeroSumLQGame.from_statespace(sysd, m1=1, C1=C1, D12=D12, Rv=1.0,
                                         name="quarter-car-acceleration")


GAME = quarter_car_acceleration()


def _matrix(rows):
    return np.array([[float(to_fraction(x)) for x in row] for row in rows])


def _explicit_gain(K, omega):
    """sigma_max of z = (C1 - D12 K)(e^{i omega} I - A_K)^-1 C v, from the
    performance output itself (not from Q, N, Ru)."""
    cp = continuous_model("quarter-car")
    C1 = np.vstack([0.1 * cp.A[1:2], [[1, 0, 0, 0]], [[0, 0, 1, 0]], np.zeros((1, 4))])
    D12 = np.vstack([0.1 * cp.Bu[1:2], [[0.0]], [[0.0]], [[1e-2]]])
    A_K = GAME.A - GAME.B @ K
    T = (C1 - D12 @ K) @ np.linalg.solve(np.exp(1j * omega) * np.eye(GAME.d) - A_K, GAME.C)
    return float(np.linalg.svd(T, compute_uv=False)[0])


def _sweep(K, n=20000):
    """A grid and a bounded refinement around its best point."""
    from scipy.optimize import minimize_scalar

    ws = np.unique(np.concatenate([np.linspace(0.0, np.pi, n), np.geomspace(1e-6, 0.1, n)]))
    gains = np.array([_explicit_gain(K, w) for w in ws])
    k = int(np.argmax(gains))
    lo, hi = ws[max(k - 1, 0)], ws[min(k + 1, len(ws) - 1)]
    res = minimize_scalar(lambda w: -_explicit_gain(K, w), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-14})
    return max(gains[k], -res.fun)


@pytest.fixture(scope="module")
def result():
    return attenuation(GAME, rtol=1e-10, at=1.2)


@pytest.fixture(scope="module")
def without_N():
    return attenuation(GAME.replace(N=None), rtol=1e-8)


def test_gamma_certifies_the_game_with_its_cross_weight(result, without_N):
    r = result
    assert GAME.has_cross_term and r.converged, r.message
    assert r.upper_status == r.lower_status == r.at_status == "certified"
    for cert, K in ((r.upper, r.K), (r.lower, None), (r.at_certificate, r.K_at)):
        c = cert.certificate
        assert verify(c).valid
        assert np.array_equal(_matrix(c["game"]["N"]), GAME.N)     # the user's N, bit for bit
        if K is not None:   # the gain reported is the certificate's, in the game's coordinates
            assert np.array_equal(_matrix(c["parameters"]["K"]), K)
    # Independent: the closed loop of K(gamma_hi) through z = C1 x + D12 u.
    norm = _sweep(r.K)
    assert r.gamma_lo * (1 - 1e-6) <= norm <= r.gamma_hi * (1 + 1e-9), norm
    assert _sweep(r.K_at) <= 1.2 * r.gamma_hi
    # Broken twin: dropping N is another game (gamma* about twice as large).
    assert without_N.gamma_lo > 1.5 * r.gamma_hi


def test_hinfnorm_with_cross_weight_against_the_performance_output(result):
    h = hinf_norm(GAME, result.K_at, rtol=1e-9)
    assert h.converged and h.lower_status == h.upper_status == "certified", h.message
    sweep = _sweep(result.K_at)
    assert h.norm_lo * (1 - 1e-9) <= sweep <= h.norm_hi * (1 + 1e-9)
    low = h.lower.certificate
    assert np.array_equal(_matrix(low["parameters"]["K"]), result.K_at)
    # The checker's gain at the witness's point of the circle is the
    # definition's: sigma_max of (C1 - D12 K)(zI - A_K)^-1 C at z = e^{i omega}.
    t = float(to_fraction(low["parameters"]["t"]))
    report = verify(low)
    gain_sq = float(to_fraction(report.derived["gain_sq"]))
    assert gain_sq == pytest.approx(_explicit_gain(result.K_at, 2 * np.arctan(t)) ** 2, rel=1e-9)


def _resealed(cert, edit):
    c = copy.deepcopy(cert)
    edit(c)
    return seal(c, validate=False)


def _drop_N(c):
    del c["game"]["N"]


def _scale_N(factor):
    def edit(c):
        c["game"]["N"] = [[(factor * to_fraction(x)).__str__() for x in row]
                          for row in c["game"]["N"]]
    return edit


def _add_N(c):
    c["game"]["N"] = GAME.N.tolist()


def test_forged_cross_weights_are_rejected(result, without_N):
    """Re-sealed edits that make the statement false (or its premise): only
    the mathematics can reject them."""
    h0 = hinf_norm(GAME.replace(N=None), result.K_at, rtol=1e-6)
    rows = [
        # gamma_hi of the game with N is far below gamma* of the game without it
        ("attenuation, N dropped", result.upper.certificate, _drop_N, {"bounded_real_lmi"}),
        # a joint weight [[Q, N], [N', Ru]] that is not PSD (and the LMI then fails)
        ("attenuation, N x10", result.upper.certificate, _scale_N(10),
         {"game_weight_psd", "bounded_real_lmi"}),
        # no attenuation below gamma_lo of the game without N: false once N is added
        ("no-attenuation, N added", without_N.lower.certificate, _add_N, {"conjugate_point"}),
        ("no-attenuation, N x10", result.lower.certificate, _scale_N(10),
         {"game_weight_psd", "conjugate_point"}),
        # the closed loop without N has the larger gain: its witness is false with N
        ("norm-lower-bound, N added", h0.lower.certificate, _add_N, {"frequency_gain"}),
    ]
    for name, cert, edit, failing in rows:
        assert verify(cert).valid, name
        report = verify(_resealed(cert, edit))
        assert not report.valid, name
        assert {c.name for c in report.failed_checks()} == failing, name


def test_cross_weight_only_where_the_checks_model_it(result):
    from lqverify.certificates._robust import certify_no_attenuation
    from lqverify import paper_case

    # A Farkas multiplier's LMI has no N: the file is refused by a named check.
    case1 = paper_case(1)
    farkas = certify_no_attenuation(case1, 0.2).certificate
    N = [[0.01], [0.0], [0.0]]
    report = verify(_resealed(farkas, lambda c: c["game"].__setitem__("N", N)))
    assert "no_cross_weight" in {c.name for c in report.failed_checks()}
    # Claims that do not model N refuse it when the file is read.
    from lqverify.certificates.producer import certify_stabilizing

    from lqverify import solve_gare

    sol = solve_gare(case1)
    stab = certify_stabilizing(case1, sol.K, sol.L).certificate
    with pytest.raises(CertificateFormatError, match=r"game\.N .*claim 'stabilizing'"):
        verify(_resealed(stab, lambda c: c["game"].__setitem__("N", N)))
    # A file without N hashes as before N existed.
    c = copy.deepcopy(result.upper.certificate)
    _drop_N(c)
    from lqverify.certificates import game_fingerprint

    assert game_fingerprint(c["game"]) == game_fingerprint(
        {k: v for k, v in c["game"].items() if k != "N"})


def test_cli_certifies_an_engineers_controller_on_a_game_file_with_N(tmp_path, capsys, result):
    path = save_game(GAME, tmp_path / "qcar.json")
    assert load_game(path).N is not None
    import json

    K = json.dumps([[float(x).hex() for x in row] for row in result.K_at])   # exact: hex strings
    out = tmp_path / "attenuation.json"
    g = 1.2 * result.gamma_hi
    code = cli.main(["certify", str(path), "--claim", "attenuation", "--K", K, "--gamma", repr(g),
                     "-o", str(out)])
    assert code == 0, capsys.readouterr()
    assert "N" in json.loads(out.read_text())["game"]
    assert cli.main(["verify", str(out)]) == 0
    capsys.readouterr()
    # below its norm the same K is refused, with a certified norm lower bound
    code = cli.main(["certify", str(path), "--claim", "attenuation", "--K", K, "--gamma",
                     repr(0.5 * result.gamma_lo), "-o", str(tmp_path / "refused.json")])
    text = capsys.readouterr()
    assert code == 1, text
    assert "does not attenuate" in text.out + text.err, text
