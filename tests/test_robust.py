"""The optimal attenuation gamma* bracketed by certificates (issue 13)."""

import copy
import json
from fractions import Fraction

import numpy as np
import pytest

from lqverify import AssumptionError, ZeroSumLQGame, attenuation, paper_case, solve_gare
from lqverify import cli
from lqverify.certificates import CertificateFormatError, seal, verify
from lqverify.generators import random_game
from lqverify.robust import has_value

GAMES = [("case1", paper_case(1)), ("case2", paper_case(2))] + [
    (f"random{i}", random_game(i, d=2 + i % 3, m1=1 + i % 2, m2=1 + (i // 2) % 2)[0])
    for i in range(10)]


@pytest.fixture(scope="module")
def results():
    return {name: (game, attenuation(game)) for name, game in GAMES}


@pytest.fixture(scope="module")
def farkas(results):
    """A Farkas-multiplier no-attenuation certificate (the method the
    conjugate point replaced as the default; files in that form still verify)."""
    from lqverify.certificates._robust import certify_no_attenuation

    game, r = results["case1"]
    return certify_no_attenuation(game, r.gamma_lo / (1 + 1e-5)).certificate


def test_bracket_width_and_both_ends_on_twelve_games(results):
    for name, (game, r) in results.items():
        assert r.converged and r.gamma_hi / r.gamma_lo - 1 <= 1e-6, name
        # The ends mean what they say, by the GARE test itself:
        assert has_value(game, r.gamma_hi) and not has_value(game, r.gamma_lo), name
        # The upper certificate verifies in the independent checker ...
        assert r.upper_status == "certified" and verify(r.upper.certificate).valid, name
        up = r.upper.certificate
        assert Fraction(float.fromhex(up["parameters"]["gamma"])) == Fraction(r.gamma_hi)
        # ... and the lower one too: the conjugate point needs no interior-point solve
        # (the Farkas multiplier missed case 2's lower end, docs/robust.md).
        assert r.lower_status == "certified" and verify(r.lower.certificate).valid, name
        low = r.lower.certificate
        assert low["parameters"]["method"] == "conjugate-point", name
        assert Fraction(float.fromhex(low["parameters"]["gamma"])) == Fraction(r.gamma_lo)


def _hinf_norm(game, K, *, n=4000):
    """||T_{v -> z}||_inf of the closed loop x+ = (A - BK) x + C v,
    z = (Q^1/2 x, Ru^1/2 u), v weighted by Rv0^1/2: a frequency sweep with
    a local refinement (independent of the Riccati equations)."""
    from scipy.linalg import sqrtm
    from scipy.optimize import minimize_scalar

    A_K = game.A - game.B @ K
    Cz = np.vstack([np.real(sqrtm(game.Q)), np.real(sqrtm(game.Ru)) @ K])
    Bw = game.C @ np.linalg.inv(np.real(sqrtm(game.Rv)))
    d = game.d

    def gain(w):
        T = Cz @ np.linalg.solve(np.exp(1j * w) * np.eye(d) - A_K, Bw)
        return np.linalg.svd(T, compute_uv=False)[0]

    ws = np.linspace(0.0, np.pi, n)
    g = np.array([gain(w) for w in ws])
    k = int(np.argmax(g))
    lo, hi = ws[max(k - 1, 0)], ws[min(k + 1, n - 1)]
    res = minimize_scalar(lambda w: -gain(w), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12})
    return max(g[k], -res.fun)


@pytest.mark.parametrize("name", ["case1", "random3", "random7"])
def test_gamma_star_agrees_with_the_hinf_norm_of_the_closed_loop(name, results):
    """An independent route: K(gamma_hi) achieves ||T||_inf <= gamma_hi, and
    no controller does better than gamma*, so gamma_lo <= ||T||_inf <=
    gamma_hi: the norm approaches gamma* as the tolerance shrinks."""
    game, r = results[name]
    prev = None
    for rtol in (1e-2, 1e-4, 1e-6):
        rr = attenuation(game, rtol=rtol, certify=False)
        norm = _hinf_norm(game, rr.K)
        assert rr.gamma_lo * (1 - 1e-9) <= norm <= rr.gamma_hi * (1 + 1e-9), (rtol, norm)
        if prev is not None:
            assert abs(norm - r.gamma_hi) <= abs(prev - r.gamma_hi) + 1e-12
        prev = norm
    assert abs(prev / r.gamma_hi - 1) <= 1e-6


def _forge(cert, edit):
    c = copy.deepcopy(cert)
    edit(c)
    return seal(c)


def _negate(rows):
    return [["-" + x if not x.startswith("-") else x[1:] for x in row] for row in rows]


@pytest.mark.parametrize("side, edit, failing", [
    ("upper", lambda c: c["parameters"].update(gamma=(0.999 * float.fromhex(
        c["parameters"]["gamma"])).hex()), "bounded_real_lmi"),
    ("upper", lambda c: c["witness"]["P"][0].__setitem__(0, "0"), "bounded_real_lmi"),
    ("upper", lambda c: c["parameters"].update(gamma="0"), "gamma_positive"),
    ("upper", lambda c: c["witness"].update(X=_negate(c["witness"]["X"])), "X_pd"),
    # without the Stein witness, stability rests on Q > 0 (as in the first files)
    ("upper", lambda c: (c["witness"].pop("X"), c["game"].update(
        Q=[[0.0] * len(c["game"]["Q"])] * len(c["game"]["Q"]))), "game_Q_pd"),
    ("lower", lambda c: c["parameters"].update(gamma=(1.001 * float.fromhex(
        c["parameters"]["gamma"])).hex()), "conjugate_point"),
    ("lower", lambda c: c["witness"].update(w=["0"] * len(c["witness"]["w"])), "conjugate_point"),
    ("lower", lambda c: c["witness"].update(horizon=str(int(c["witness"]["horizon"]) // 2)),
     "conjugate_point"),
    ("lower", lambda c: c["witness"].update(horizon="1/2"), "horizon_integer"),
    ("lower", lambda c: c["game"].update(Rv=[[-1.0]]), "game_Rv_pd"),
    ("farkas", lambda c: c["parameters"].update(gamma=(1.001 * float.fromhex(
        c["parameters"]["gamma"])).hex()), "sign"),
    ("farkas", lambda c: c["witness"]["Z"][0].__setitem__(1, "1/3"), "Z"),
    ("farkas", lambda c: c["witness"].update(Z=_negate(c["witness"]["Z"])), "Z_psd"),
    ("farkas", lambda c: c["witness"].update(Z=[["0"] * len(c["witness"]["Z"])] *
                                             len(c["witness"]["Z"])), "Z_nonzero"),
])
def test_forged_certificates_are_rejected(results, farkas, side, edit, failing):
    _, r = results["case1"]
    cert = {"upper": lambda: r.upper.certificate, "lower": lambda: r.lower.certificate,
            "farkas": lambda: farkas}[side]()
    assert verify(cert).valid
    report = verify(_forge(cert, edit))
    assert not report.valid
    assert any(c.name.startswith(failing) for c in report.failed_checks()), \
        [c.name for c in report.failed_checks()]


def test_an_edited_dual_that_breaks_an_equality_is_named(farkas):
    cert = farkas
    # Change Z15 (x-row, Ru-column) but keep Z symmetric: the Y-equality fails.
    d, m2 = 3, 1
    i, j = 0, 3 * d + m2
    forged = copy.deepcopy(cert)
    Z = forged["witness"]["Z"]
    new = str(Fraction(Z[i][j]) + Fraction(1, 10**16))
    Z[i][j] = Z[j][i] = new.replace(" ", "")
    report = verify(seal(forged))
    failed = [c.name for c in report.failed_checks()]
    assert "adjoint_Y_zero" in failed and "adjoint_X_zero" not in failed and "sign" not in failed


def test_unsealed_edits_are_format_errors(results):
    _, r = results["case1"]
    forged = copy.deepcopy(r.upper.certificate)
    forged["parameters"]["gamma"] = "1/10"
    with pytest.raises(CertificateFormatError, match="content_sha256"):
        verify(forged)


def test_not_stabilizable_exits_1_naming_it(tmp_path, capsys):
    game = {"A": [[1.5, 0], [0, 0.5]], "B": [[0], [1]], "C": [[1], [1]], "Q": [[1, 0], [0, 1]],
            "Ru": 1, "Rv": 1}
    (tmp_path / "g.json").write_text(json.dumps(game))
    assert cli.main(["gamma", str(tmp_path / "g.json"), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "(A, B) is not stabilizable" in err[0] and "the mode 1.5 of A" in err[0]
    assert "+0j" not in err[0]   # a real mode is printed as a real number (issue 26, item 7)
    assert not (tmp_path / "out").exists()
    with pytest.raises(AssumptionError, match="not stabilizable"):
        attenuation(ZeroSumLQGame(**game))


def test_cli_gamma_json_and_files(tmp_path, capsys):
    assert cli.main(["gamma", "case1", "--json", "-o", str(tmp_path / "g")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["gamma_hi"] / out["gamma_lo"] - 1 <= 1e-6 and len(out["K"]) == 1
    assert out["upper_certificate"].endswith("attenuation.json")
    assert out["lower_certificate"].endswith("no-attenuation.json")
    for key in ("upper_certificate", "lower_certificate"):
        assert cli.main(["verify", out[key]]) == 0
    assert (tmp_path / "g" / "gamma.png").stat().st_size > 10_000
    capsys.readouterr()
    # Nothing is overwritten unasked, and options are checked before work:
    assert cli.main(["gamma", "case1", "-o", str(tmp_path / "g")]) == 2
    assert cli.main(["gamma", "case1", "--rtol", "2"]) == 2
    # K(gamma_hi) is the GARE's saddle gain at gamma_hi.
    g = paper_case(1)
    sol = solve_gare(g.replace(Rv=out["gamma_hi"] ** 2 * g.Rv))
    np.testing.assert_allclose(out["K"], sol.K, rtol=1e-9)


def test_mode_text_is_real_for_real_modes_and_complex_otherwise():
    from lqverify.robust import _mode_text

    assert _mode_text(1.5 + 0j) == "1.5" and _mode_text(-2.0) == "-2"
    assert _mode_text(0.5 + 0.866j) == "0.5+0.866j"   # a complex mode keeps its imaginary part


def test_bracket_text_shows_two_different_ends():
    """A tight bracket printed at 6 digits showed two equal ends (issue 26, item 7)."""
    from lqverify.robust import _bracket_text

    assert _bracket_text(1.5, 2.0) == "[1.5, 2]"
    lo, hi = 1.234567891, 1.234567899
    text = _bracket_text(lo, hi)
    a, b = text.strip("[]").split(", ")
    assert a != b and float(a) <= hi and float(b) >= lo, text
    assert f"{lo:.6g}" == f"{hi:.6g}"   # broken twin: the old 6-digit title had equal ends


def test_has_value_judges_P_semidefinite_relative_to_its_own_diagonal():
    """On a badly scaled state lambda_min(P*) = -0.03 is -3e-11 of ||P*|| and was
    taken for rounding (a gamma below gamma* called attainable, whose K* left
    A - B K unstable); relative to P's own diagonal it is not semidefinite."""
    from lqverify.robust import _semidefinite

    T = np.diag([1e-3, 1.0, 1e3])
    P0 = np.array([[1.0, 0.9, 0.0], [0.9, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert _semidefinite(T @ P0 @ T)                       # PD, however scaled
    bad = T @ np.array([[1.0, 1.01, 0.0], [1.01, 1.0, 0.0], [0.0, 0.0, 1.0]]) @ T
    assert np.linalg.eigvalsh(bad)[0] >= -1e-10 * np.linalg.norm(bad, 2)   # the old test's pass
    assert not _semidefinite(bad)                           # indefinite by 1% of its scale
    singular = np.diag([0.0, 1.0, 1e6])                     # a kernel (stable unobservable mode)
    assert _semidefinite(singular)


def test_a_misjudging_float_test_is_corrected_by_bisecting_on_the_certificates(monkeypatch):
    """The binary64 GARE test can call a gamma attainable that no controller
    attains (the F-16 plant: 1e-7 below gamma*).  Simulated here by a test
    that answers as if gamma were 1e-6 larger: the upper end must step out,
    and the bisection decided by the certificates brings the bracket back
    within rtol, around the true gamma*."""
    import lqverify.robust as robust

    game = paper_case(1)
    true = attenuation(game, rtol=1e-9, certify=False)
    honest = robust.has_value
    monkeypatch.setattr(robust, "has_value", lambda g, gamma: honest(g, gamma * (1 + 1e-6)))
    r = attenuation(game, rtol=1e-8)
    assert r.converged and r.gamma_hi / r.gamma_lo - 1 <= 1e-8
    assert "decided by the certificates" in r.message
    assert r.gamma_lo <= true.gamma_hi and true.gamma_lo <= r.gamma_hi
    assert verify(r.upper.certificate).valid and verify(r.lower.certificate).valid
    assert Fraction(float.fromhex(r.upper.certificate["parameters"]["gamma"])) == Fraction(r.gamma_hi)
    assert np.allclose(r.K, solve_gare(game.replace(Rv=r.gamma_hi ** 2 * game.Rv)).K, rtol=1e-4)
    # broken twin: without that bisection the bracket stays as wide as the step out
    monkeypatch.setattr(robust, "TIGHTEN_STEPS", 0)
    wide = attenuation(game, rtol=1e-8)
    assert not wide.converged and wide.gamma_hi / wide.gamma_lo - 1 > 1e-6
    assert wide.gamma_lo <= true.gamma_hi and true.gamma_lo <= wide.gamma_hi


def test_the_f16_plant_is_certified_to_1e_10():
    """Its binary64 test misjudged gamma* by 1e-7 (issue 26: 1e-7 wide)."""
    from lqverify.plants import plant

    r = attenuation(plant("f16-longitudinal"), rtol=1e-10)
    assert r.converged and r.upper_status == r.lower_status == "certified", r.message
    assert verify(r.upper.certificate).valid and verify(r.lower.certificate).valid
