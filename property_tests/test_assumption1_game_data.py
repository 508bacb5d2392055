r"""The game of Section 2, as data: ``x+ = A x + B u + C v`` with the cost
``x^T Q x + u^T Ru u - v^T Rv v``, ``Q >= 0`` (Assumption 1 (ii) makes it
``> 0``), ``Ru > 0``, ``Rv > 0``, and ``E[x0 x0^T] = Sigma0 > 0``.  The
validators accept exactly these data, and refuse everything else naming
what is wrong; the detectability of ``(Q, A)``, which ``solve_gare``
needs when ``Q`` is singular, is the PBH test.

Checked on drawn games (``d, m1, m2 <= 3``; ``Q`` possibly singular):

* a valid game is accepted, its matrices are the data as read-only float
  arrays (a scalar is ``1 x 1``; a 1-D ``B`` or ``C`` is one column);
* each broken twin -- a matrix of the wrong shape, with a non-finite entry,
  ragged, a python-control system, not symmetric, ``Q`` with a negative
  eigenvalue, ``Ru``/``Rv``/``Sigma0`` singular -- is refused with
  :class:`~lqverify.errors.InvalidGameError` and the message naming it;
  the definiteness boundary is exact: an eigenvalue ``0`` is accepted in
  ``Q`` and refused in ``Ru``;
* the gains (``validate_gain``) and the keyword options (``check_real``,
  ``check_int``, ``check_choice``, ``check_spd``, ``is_positive_definite``)
  decide their bounds as documented (strict vs inclusive at the bound
  itself), with their messages;
* ``undetectable_modes`` is the set of eigenvalues ``|lambda| >= 1`` of
  ``A`` whose eigenvectors ``Q`` does not see (``A = U diag(a) U^T``,
  ``Q = U diag(q) U^T``: the ``a_i`` with ``q_i = 0``), its rank decision
  relative to ``max(1, ||A||_2, ||Q||_2)``.
"""

import re

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lqverify import ZeroSumLQGame
from lqverify.errors import InvalidGameError, InvalidOptionError, InvalidPolicyError
from lqverify.game import DETECT_RTOL, validate_game
from lqverify.strategies import grid_arrays, spd_matrices
from lqverify.validation import (PD_ULPS, check_choice, check_int, check_real, check_spd,
                                 is_positive_definite, validate_gain)

from ._record import record

RESULT, LABEL = "Assumption 1", "assum:invertibility"
KEYS = ("A", "B", "C", "Q", "Ru", "Rv", "Sigma0")


@st.composite
def game_data(draw):
    d, m1, m2 = (draw(st.integers(1, 3)) for k in ("d", "m1", "m2"))
    A = draw(grid_arrays((d, d)))
    B = draw(grid_arrays((d, m1)))
    C = draw(grid_arrays((d, m2)))
    H = draw(grid_arrays((draw(st.integers(1, d)), d)))
    Q = H.T @ H  # possibly singular
    Q = (Q + Q.T) / 2
    Ru = draw(spd_matrices(m1))
    Rv = draw(spd_matrices(m2))
    Sigma0 = draw(spd_matrices(d))
    return dict(A=A, B=B, C=C, Q=Q, Ru=Ru, Rv=Rv, Sigma0=Sigma0)


def _refused(data, message, error=InvalidGameError):
    with pytest.raises(error) as info:
        ZeroSumLQGame(**data)
    assert isinstance(info.value, ValueError)
    if isinstance(message, str):
        assert str(info.value) == message, str(info.value)
    else:
        assert message.fullmatch(str(info.value)), str(info.value)


@given(game_data(), st.data())
def test_the_validators_accept_exactly_the_games_of_the_definition(data, draw):
    g = ZeroSumLQGame(**data)
    d, m1, m2 = data["B"].shape[0], data["B"].shape[1], data["C"].shape[1]
    assert (g.d, g.m1, g.m2) == (d, m1, m2)
    for k in KEYS:
        M = getattr(g, k)
        assert M.dtype == np.float64 and not M.flags.writeable, k
        want = (data[k] + data[k].T) / 2 if k in ("Q", "Ru", "Rv", "Sigma0") else data[k]
        assert np.array_equal(M, data[k]) or np.array_equal(M, want), k
    assert tuple(a.shape for a in validate_game(*(data[k] for k in KEYS))) == tuple(
        data[k].shape for k in KEYS)
    # Sigma0 defaults to the identity; an integer array is converted
    no_sigma = {k: v for k, v in data.items() if k != "Sigma0"}
    assert np.array_equal(ZeroSumLQGame(**no_sigma).Sigma0, np.eye(d))
    ints = dict(data, Ru=np.eye(m1, dtype=int), Rv=np.eye(m2, dtype=np.int32))
    assert ZeroSumLQGame(**ints).Ru.dtype == np.float64
    # scalars and flat vectors: a scalar is 1 x 1, a flat B or C one column
    if m1 == 1:
        flat = dict(data, B=data["B"].ravel(), Ru=float(data["Ru"][0, 0]))
        g1 = ZeroSumLQGame(**flat)
        assert g1.B.shape == (d, 1) and g1.Ru.shape == (1, 1)
        assert np.array_equal(g1.B, data["B"]) and g1.Ru[0, 0] == data["Ru"][0, 0]
        one = dict(data, Ru=np.array([data["Ru"][0, 0]]))
        assert ZeroSumLQGame(**one).Ru.shape == (1, 1)
    if d == 1:
        assert ZeroSumLQGame(**dict(data, A=float(data["A"][0, 0]))).A.shape == (1, 1)
        assert ZeroSumLQGame(**dict(data, A=[float(data["A"][0, 0])])).A.shape == (1, 1)

    # --- broken twins, each refused naming the matrix -------------------------
    for k in KEYS:
        ragged = [[1.0, 2.0], [3.0]]
        _refused(dict(data, **{k: ragged}),
                 re.compile(re.escape(f"{k} has non-numeric or ragged entries (") + ".*\\)"))
        bad = np.array(data[k], dtype=float)
        i, j = draw.draw(st.integers(0, bad.shape[0] - 1)), draw.draw(
            st.integers(0, bad.shape[1] - 1))
        value = draw.draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        bad[i, j] = value
        n_bad = 1
        if k in ("Q", "Ru", "Rv", "Sigma0") and i != j:
            bad[j, i] = value  # both triangles: 2 entries
            n_bad = 2
        first = (min(i, j), max(i, j)) if n_bad == 2 else (i, j)
        _refused(dict(data, **{k: bad}),
                 f"{k} has a non-finite entry: {k}[{first[0]}, {first[1]}] = {value!r} "
                 f"({n_bad} non-finite entr{'y' if n_bad == 1 else 'ies'} in all)")
    # shapes
    _refused(dict(data, A=np.zeros((d, d + 1))),
             f"Incompatible dimensions of A matrix; expected a square matrix but found "
             f"{(d, d + 1)}")
    _refused(dict(data, A=np.zeros((0, 0))), "A must have at least one row (state dimension d >= 1)")
    _refused(dict(data, A=np.zeros((d, d, 1))), f"A must be a 2-D matrix; found an array of shape "
                                                f"{(d, d, 1)}")
    _refused(dict(data, A=np.zeros(d + 1)),
             f"A must be a 2-D matrix; found an array of shape {(d + 1,)} (a 1-D array is "
             f"accepted only for B and C, as one input column, or with one entry)")
    for k, m in (("B", m1), ("C", m2)):
        _refused(dict(data, **{k: np.zeros((d + 1, m))}),
                 f"Incompatible dimensions of {k} matrix; expected {(d, m)} but found {(d + 1, m)}")
        _refused(dict(data, **{k: np.zeros((d, 0))}), f"{k} must have at least one column")
    for k, n in (("Q", d), ("Ru", m1), ("Rv", m2), ("Sigma0", d)):
        _refused(dict(data, **{k: np.eye(n + 1)}),
                 f"Incompatible dimensions of {k} matrix; expected {(n, n)} but found "
                 f"{(n + 1, n + 1)}")
    # symmetry and definiteness, at the boundary
    for k, n in (("Q", d), ("Ru", m1), ("Rv", m2), ("Sigma0", d)):
        if n > 1:
            skew = np.array(data[k], dtype=float)
            skew[0, 1] += 1.0
            _refused(dict(data, **{k: skew}),
                     re.compile(re.escape(f"{k} is not symmetric: ||{k} - {k}^T||_1 = ")
                                + r"\S+ exceeds the relative tolerance \S+"))
        neg = np.diag(np.r_[-1e-3, np.ones(n - 1)])
        what = "semidefinite" if k == "Q" else "definite"
        _refused(dict(data, **{k: neg}),
                 f"{k} must be positive {what}; its smallest eigenvalue is -0.001")
        singular = np.diag(np.r_[0.0, np.ones(n - 1)])
        if k == "Q":
            assert np.array_equal(ZeroSumLQGame(**dict(data, Q=singular)).Q, singular)
        else:
            _refused(dict(data, **{k: singular}),
                     f"{k} must be positive definite; its smallest eigenvalue is 0")
    # a python-control system where a matrix belongs
    sys = control.ss(np.eye(d), np.ones((d, 1)), np.ones((1, d)), 0, dt=True)
    _refused(dict(data, A=sys), "A is a python-control StateSpace; build the game with "
                                "ZeroSumLQGame.from_statespace(sys, m1=..., Q=..., Ru=..., Rv=...)")
    record(RESULT, LABEL, "the validators accept exactly the games of the definition",
           passed=True, instance=f"d={d} m1={m1} m2={m2}")


@given(game_data(), st.data())
def test_gains_are_validated_by_shape_and_finiteness(data, draw):
    g = ZeroSumLQGame(**data)
    for player, m in (("K", g.m1), ("L", g.m2)):
        G = draw.draw(grid_arrays((m, g.d)), label=player)
        out = validate_gain(g, G, player)
        assert out.dtype == np.float64 and np.array_equal(out, G) and out is not G
        assert np.array_equal(validate_gain(g, G.tolist(), player), G)
        if m == 1:
            assert validate_gain(g, G.ravel(), player).shape == (1, g.d)
        with pytest.raises(InvalidPolicyError) as info:
            validate_gain(g, np.zeros((m, g.d + 1)), player)
        assert str(info.value) == (f"Incompatible dimensions of {player} matrix; expected "
                                   f"{(m, g.d)} but found {(m, g.d + 1)}")
        bad = G.copy()
        bad[m - 1, g.d - 1] = np.nan
        with pytest.raises(InvalidPolicyError) as info:
            validate_gain(g, bad, player)
        assert str(info.value) == f"{player} has a non-finite entry: {player}[{m - 1}, {g.d - 1}] = nan"
        with pytest.raises(InvalidPolicyError) as info:
            validate_gain(g, [[1.0], [2.0, 3.0]], player)
        assert str(info.value).startswith(f"{player} has non-numeric or ragged entries (")
    with pytest.raises(InvalidOptionError) as info:
        validate_gain(g, np.zeros((1, g.d)), "M")
    assert str(info.value) == "player must be 'K' or 'L'; got 'M'"


@given(st.floats(-4.0, 4.0, allow_nan=False), st.sampled_from(["gt", "ge", "lt", "le"]))
def test_real_and_integer_options_decide_their_bounds_as_documented(b, which):
    inclusive = which in ("ge", "le")
    sign = 1.0 if which in ("gt", "ge") else -1.0
    assert check_real("x", b + sign * 0.5, **{which: b}) == b + sign * 0.5  # inside
    ops = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    if inclusive:
        assert check_real("x", b, **{which: b}) == b
    else:
        with pytest.raises(InvalidOptionError) as info:
            check_real("x", b, **{which: b})
        assert str(info.value) == f"x must be a finite number {ops[which]} {b:g}; got {b!r}"
    with pytest.raises(InvalidOptionError) as info:
        check_real("x", b - sign * 0.5, **{which: b})
    assert str(info.value) == f"x must be a finite number {ops[which]} {b:g}; got {b - sign * 0.5!r}"
    # two bounds: both must hold, and the message lists both
    with pytest.raises(InvalidOptionError) as info:
        check_real("x", b + 2.0, gt=b, le=b + 1.0)
    assert str(info.value) == f"x must be a finite number > {b:g} and <= {b + 1.0:g}; got {b + 2.0!r}"
    with pytest.raises(InvalidOptionError):
        check_real("x", b - 1.0, ge=b, lt=b + 1.0)
    assert check_real("x", b, ge=b, lt=b + 1.0) == b
    for bad in (np.nan, np.inf, True, "1", None):
        with pytest.raises(InvalidOptionError) as info:
            check_real("x", bad)
        assert str(info.value) == f"x must be a finite number; got {bad!r}"
    assert check_real("x", None, allow_none=True) is None and check_real("x", 3) == 3.0
    # integers: inclusive bounds, bool refused, numpy integers accepted
    k = int(round(b))
    assert check_int("n", k, low=k) == k and check_int("n", np.int64(k), low=k, high=k) == k
    for value, low, high, what in ((k - 1, k, None, "a positive integer" if k == 1 else
                                    f"an integer >= {k}"),
                                   (k + 1, k, k, f"an integer from {k} to {k}"),
                                   (True, 0, None, "an integer >= 0"),
                                   (float(k), k, None, "a positive integer" if k == 1 else
                                    f"an integer >= {k}")):
        with pytest.raises(InvalidOptionError) as info:
            check_int("n", value, low=low, high=high)
        assert str(info.value) == f"n must be {what}; got {value!r}"
    with pytest.raises(InvalidOptionError) as info:
        check_int("n", 0)
    assert str(info.value) == "n must be a positive integer; got 0"
    # choices: strings of the list only
    assert check_choice("kind", "ng", ("gd", "ng")) == "ng"
    for bad in ("GD", 1, None):
        with pytest.raises(InvalidOptionError) as info:
            check_choice("kind", bad, ("gd", "ng"))
        assert str(info.value) == f"kind must be one of 'gd', 'ng'; got {bad!r}"


@given(st.integers(1, 4), st.floats(0.5, 8.0), st.data())
def test_definiteness_decides_at_its_floor(n, top, data):
    """``M > 0`` iff ``lambda_min > PD_ULPS n spacing(||M||_2)``, ``M >= 0``
    iff ``lambda_min >= -`` that floor, ``||M||_2 = max |lambda_i|``."""
    U = np.linalg.qr(data.draw(grid_arrays((n, n)), label="U") + 2 * np.eye(n))[0]
    lams = np.r_[0.0, np.full(n - 1, top)] if n > 1 else np.array([0.0])
    norm2 = top if n > 1 else 0.0
    floor = PD_ULPS * n * float(np.spacing(norm2))
    for factor, pd, psd in ((2.0, True, True), (0.5, False, True), (-0.5, False, True),
                            (-2.0, False, False)):
        w = lams.copy()
        w[0] = factor * floor
        M = np.diag(w)  # diagonal: eigvalsh returns w exactly
        assert is_positive_definite(M) is pd, (n, factor, w)
        assert is_positive_definite(M, psd=True) is psd, (n, factor, w)
        if pd:
            assert np.array_equal(check_spd("M", M), M)
        else:
            with pytest.raises(InvalidOptionError) as info:
                check_spd("M", M)
            assert str(info.value) == (f"M must be positive definite; its smallest "
                                       f"eigenvalue is {w[0]:.6g}")
        if psd:
            check_spd("M", M, psd=True)
        else:
            with pytest.raises(InvalidGameError) as info:
                check_spd("M", M, psd=True, error=InvalidGameError)
            assert str(info.value) == (f"M must be positive semidefinite; its smallest "
                                       f"eigenvalue is {w[0]:.6g}")
    # a rotated matrix is decided the same way away from the floor
    R = U @ np.diag(np.linspace(1.0, top, n)) @ U.T
    assert is_positive_definite(R) and is_positive_definite(-R, psd=True) is False
    assert is_positive_definite(R - 2 * max(1.0, top) * np.eye(n), psd=True) is False
    # the negative side sets the norm too: diag(-top, eps) is not PD for a
    # floor from top, though eps exceeds the floor from eps alone
    if n > 1:
        w = np.r_[-top, np.full(n - 1, 1.0)]
        assert not is_positive_definite(np.diag(w), psd=True)
        tiny = np.r_[5.0 * PD_ULPS * n * float(np.spacing(1.0)), np.full(n - 1, -top)]
        assert not is_positive_definite(-np.diag(tiny))
    assert is_positive_definite(np.zeros((0, 0))) is True
    # symmetry: a defect of exactly SYMMETRY_ULPS spacings of ||M||_1 passes,
    # twice that is refused, with the numbers
    from lqverify._linalg import SYMMETRY_ULPS, symmetry_defect

    if n > 1:
        defect = SYMMETRY_ULPS * float(np.spacing(2.0))
        E = 2.0 * np.eye(n)
        E[1, 0] = defect
        assert symmetry_defect(E) == (defect, defect)  # ||E||_1 = 2 + defect, same spacing
        assert np.array_equal(check_spd("E", E), (E + E.T) / 2)
        E[1, 0] = 2 * defect
        with pytest.raises(InvalidOptionError):
            check_spd("E", E)
        S = np.eye(n)
        S[0, 1] = 1e-3
        with pytest.raises(InvalidOptionError) as info:
            check_spd("S", S)
        assert re.fullmatch(r"S is not symmetric: \|\|S - S\^T\|\|_1 = 0\.001 exceeds the "
                            r"relative tolerance \S+", str(info.value)), str(info.value)


@given(st.integers(1, 4), st.data())
def test_undetectable_modes_are_the_pbh_test(d, data):
    U = np.linalg.qr(data.draw(grid_arrays((d, d)), label="U") + 2 * np.eye(d))[0]
    a = np.array(data.draw(st.lists(st.sampled_from([-1.5, -1.0, -0.5, 0.3, 0.9, 1.0, 1.2, 2.0]),
                                    min_size=d, max_size=d, unique=True), label="eigenvalues"))
    seen = np.array(data.draw(st.lists(st.booleans(), min_size=d, max_size=d), label="seen"))
    A = U @ np.diag(a) @ U.T
    q = np.where(seen, 1.0, 0.0)
    Q = U @ np.diag(q) @ U.T
    Q = (Q + Q.T) / 2
    Q[np.abs(Q) < 1e-15] = 0.0
    game = ZeroSumLQGame(A=A, B=np.ones((d, 1)), C=np.ones((d, 1)), Q=Q,
                         Ru=1.0, Rv=1.0)
    want = sorted((x for x, s in zip(a, seen) if abs(x) >= 1.0 and not s), key=abs, reverse=True)
    got = game.undetectable_modes()
    assert got.dtype == np.complex128 and got.ndim == 1
    assert len(got) == len(want) and np.all(np.diff(np.abs(got)) <= 1e-9), (got, want)
    # (ties in modulus, 1 and -1, in either order)
    assert np.allclose(np.sort(got.real), np.sort(want), atol=1e-9), (got, want)
    assert np.allclose(got.imag, 0.0, atol=1e-9)
    # Q > 0 sees everything
    full = ZeroSumLQGame(A=A, B=np.ones((d, 1)), C=np.ones((d, 1)), Q=np.eye(d), Ru=1.0, Rv=1.0)
    assert full.undetectable_modes().dtype == np.complex128 and full.undetectable_modes().size == 0
    # the rank decision is relative to max(1, ||A||_2, ||Q||_2) (3 here, from
    # A or from Q): a weight of DETECT_RTOL / 2 of it on the unstable mode
    # does not see the mode, 4 DETECT_RTOL does (Q singular: the third mode)
    c, lam = 3.0, 1.5
    for big in ("A", "Q"):
        A2 = np.diag([lam, c if big == "A" else 0.5, 0.5])
        for w, undetectable in ((0.5 * DETECT_RTOL * c, True), (4 * DETECT_RTOL * c, False)):
            Q2 = np.diag([w, c if big == "Q" else 1.0, 0.0])
            g2 = ZeroSumLQGame(A=A2, B=np.ones((3, 1)), C=np.ones((3, 1)), Q=Q2, Ru=1.0, Rv=1.0)
            modes = g2.undetectable_modes()
            found = bool(modes.size == 1 and abs(modes[0] - lam) < 1e-12)
            assert found is undetectable, (big, w, modes)
    record(RESULT, LABEL, "undetectable modes are the PBH test", passed=True,
           instance=f"d={d} seen={seen.astype(int).tolist()}")
