"""The games control engineers meet, seeded: a singular ``Q = C1^T C1``, bad
scaling, marginal modes, a tiny disturbance, a weight just above the value
boundary, more inputs than states (:func:`engineer_game`), and the same
families weighted so that the paper's Assumption 1 holds
(:func:`assumption_game`).

Their properties are built in, and only the ones a construction cannot
promise (a finite ``gamma*``, Assumption 1) are checked, with a bounded
number of redraws from the same generator, so the same seed gives the same
game.  None of them is drawn by :func:`lqverify.generators.random_game`:
they are the games the project's own generators do not draw
(``benchmarks/engineer_games.py``, ``benchmarks/algorithm_defaults.py``).
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidGameError, InvalidOptionError, LQVerifyError, NoStabilizingSolutionError
from .game import ZeroSumLQGame
from .generators import as_generator, random_spd
from .riccati import solve_gare
from .validation import check_choice, check_int

__all__ = ["ENGINEER_FAMILIES", "engineer_game", "assumption_game"]


#: The families of :func:`engineer_game`.
ENGINEER_FAMILIES: tuple[str, ...] = ("low-rank-q", "badly-scaled", "marginal", "tiny-c",
                                      "near-boundary", "wide-input")
#: Draws :func:`engineer_game` tries (from the same generator, so the same
#: seed gives the same game) before it gives up.
ENGINEER_DRAWS = 100
#: The ``gamma`` at which every engineer game must have a value: its
#: ``gamma*`` is finite (the H-infinity problem is solvable).
ENGINEER_GAMMA_MAX = 1e6
#: ``sigma_min([A - lambda I; C1]) >= OBSERVABILITY_RTOL * max(1, ||A||,
#: ||C1||)`` at every eigenvalue of ``A``, for a ``low-rank-q`` game: far
#: above :data:`lqverify.game.DETECT_RTOL`, so ``(Q, A)`` is detectable by any
#: reasonable test, and observable, so ``P* > 0`` can hold.
OBSERVABILITY_RTOL = 1e-6


def _plain_draw(rng: np.random.Generator, d: int, m1: int, m2: int) -> dict:  # ZeroSumLQGame's kwargs
    """A generic game: Gaussian ``A`` scaled to a spectral radius in ``[0.5,
    1.5]``, Gaussian ``B``, ``C`` (columns of norm about 1), ``Q``, ``Ru``,
    ``Rv`` with condition numbers ``<= 10``, ``Sigma0 = I``."""
    A = rng.standard_normal((d, d))
    A *= rng.uniform(0.5, 1.5) / max(float(np.max(np.abs(np.linalg.eigvals(A)))), 1e-300)
    return {"A": A, "B": rng.standard_normal((d, m1)) / np.sqrt(d),
            "C": rng.standard_normal((d, m2)) / np.sqrt(d), "Q": random_spd(rng, d),
            "Ru": random_spd(rng, m1), "Rv": random_spd(rng, m2), "Sigma0": np.eye(d)}


def _observable(A: np.ndarray, C1: np.ndarray) -> bool:
    """PBH with the margin :data:`OBSERVABILITY_RTOL` at every eigenvalue."""
    d = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(C1, 2)))
    return all(
        np.linalg.svd(np.vstack([A - lam * np.eye(d), C1.astype(complex)]),
                      compute_uv=False)[-1] >= OBSERVABILITY_RTOL * scale
        for lam in np.linalg.eigvals(A))


def _low_rank_q(rng: np.random.Generator, d: int, m1: int, m2: int) -> dict | None:
    mats = _plain_draw(rng, d, m1, m2)
    r = int(rng.integers(1, d))
    # C1 on the grid 2^-bits with |entries| < 8: every product and sum of
    # C1^T C1 is exact in binary64, so Q is exactly PSD and symmetric (a
    # rounded C1^T C1 can be indefinite in exact arithmetic, which the
    # certificate checker rejects as Q not PSD).
    bits = min(20, (50 - int(np.ceil(np.log2(r + 1)))) // 2 - 3)
    C1 = np.round(np.clip(rng.standard_normal((r, d)), -7.0, 7.0) * 2.0 ** bits) / 2.0 ** bits
    if not _observable(mats["A"], C1):
        return None
    mats["Q"] = C1.T @ C1
    return mats


def _badly_scaled(rng: np.random.Generator, d: int, m1: int, m2: int) -> dict | None:

    mats = _plain_draw(rng, d, m1, m2)
    # Stabilizability is a property of the coordinates-free system: decided
    # here, where the data are well scaled (the PBH test's tolerance, relative
    # to ||A||, is not invariant under T and can fail on the scaled data).
    if ZeroSumLQGame(**mats).unstabilizable_modes().size:
        return None
    e = rng.uniform(-3.0, 3.0, d)
    if d > 1:  # pin both ends, so cond(T) = 1e6 is attained
        i, j = rng.choice(d, size=2, replace=False)
        e[i], e[j] = -3.0, 3.0
    t = 10.0 ** e
    # x = T x~: A~ = T^-1 A T, B~ = T^-1 B, C~ = T^-1 C, Q~ = T Q T.
    Q = t[:, None] * mats["Q"] * t[None, :]
    mats.update(A=mats["A"] * t[None, :] / t[:, None], B=mats["B"] / t[:, None],
                C=mats["C"] / t[:, None], Q=(Q + Q.T) / 2.0,
                Ru=mats["Ru"] * 10.0 ** rng.uniform(-4.0, 4.0),
                Rv=mats["Rv"] * 10.0 ** rng.uniform(-4.0, 4.0))
    return mats


def _marginal(rng: np.random.Generator, d: int, m1: int, m2: int) -> dict:
    mats = _plain_draw(rng, d, m1, m2)
    J = np.zeros((d, d))
    # An odd d starts with an integrator; then 2 x 2 blocks.  At most m1
    # blocks sit at lambda = 1 (more would give it a geometric multiplicity
    # that m1 inputs cannot move), and no real pole is placed near 1 (a
    # pair 1, 1 - 1e-9 is as good as repeated: not stabilizable to rounding).
    k = units = d % 2
    J[0, 0] = 1.0 if k else 0.0
    while k < d:
        if units < m1 and rng.integers(2):  # a double integrator, sampling time h
            J[k:k + 2, k:k + 2] = [[1.0, rng.uniform(0.1, 1.0)], [0.0, 1.0]]
            units += 1
        else:  # a lightly damped oscillator, |lambda| = 1 - delta
            r = 1.0 - 10.0 ** rng.uniform(-9.0, -6.0)
            th = rng.uniform(0.05, np.pi - 0.05)
            J[k:k + 2, k:k + 2] = r * np.array([[np.cos(th), -np.sin(th)],
                                                [np.sin(th), np.cos(th)]])
        k += 2
    # An orthogonal change of coordinates keeps the moduli to rounding.
    U, R = np.linalg.qr(rng.standard_normal((d, d)))
    U = U * np.sign(np.diag(R))
    mats["A"] = U @ J @ U.T
    return mats


def _tiny_c(rng: np.random.Generator, d: int, m1: int, m2: int) -> dict:
    mats = _plain_draw(rng, d, m1, m2)
    mats["C"] = mats["C"] * 10.0 ** rng.uniform(-8.0, -4.0)
    return mats


def _wide_sizes(rng: np.random.Generator, d: int, m1: int, m2: int) -> tuple[int, int]:
    if m1 > d or m2 > d:
        return m1, m2
    pattern = int(rng.integers(3))  # 0: u wide, 1: v wide, 2: both
    if pattern != 1:
        m1 = d + int(rng.integers(1, d + 1))
    if pattern != 0:
        m2 = d + int(rng.integers(1, d + 1))
    return m1, m2


_ENGINEER_DRAW = {"low-rank-q": _low_rank_q, "badly-scaled": _badly_scaled,
                  "marginal": _marginal, "tiny-c": _tiny_c, "near-boundary": _plain_draw,
                  "wide-input": _plain_draw}


def _gamma_star(game: ZeroSumLQGame, *, rtol: float = 1e-10) -> tuple[float, float]:
    """``(gamma_lo, gamma_hi)`` around ``gamma*`` (``Rv = gamma^2 Rv0``) by
    bisection in ``log gamma`` on :func:`lqverify.robust.has_value`,
    uncertified; the game has a value at :data:`ENGINEER_GAMMA_MAX`.
    ``gamma_lo = 0`` when it has one at every ``gamma`` down to ``2^-200``."""
    from .robust import has_value

    g = 1.0
    if has_value(game, g):
        lo, hi = 0.0, g
        for _ in range(200):
            g /= 2.0
            if not has_value(game, g):
                lo = g
                break
            hi = g
        if lo == 0.0:
            return 0.0, hi
    else:
        lo, hi = g, ENGINEER_GAMMA_MAX
        while 2.0 * g < ENGINEER_GAMMA_MAX:
            g *= 2.0
            if has_value(game, g):
                hi = g
                break
            lo = g
    while hi / lo - 1.0 > rtol:
        mid = float(np.sqrt(lo * hi))
        if not lo < mid < hi:
            break  # adjacent floats
        if has_value(game, mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


def engineer_game(seed: int | np.random.Generator | None, *, family: str, d: int = 4,
                  m1: int = 1, m2: int = 1) -> ZeroSumLQGame:
    r"""A seeded random game of a kind control engineers meet, built to be a
    hard but well-posed state-feedback H-infinity problem.

    Every family's game has ``(A, B)`` stabilizable (no mode ``|lambda| >=
    1`` that ``B`` cannot move, :meth:`~lqverify.game.ZeroSumLQGame.unstabilizable_modes`),
    ``Ru``, ``Rv0`` positive definite, ``Sigma0 = I``, and a finite optimal
    attenuation ``gamma*`` of its ``Rv`` direction: it has a value at
    ``gamma = 1e6`` (:func:`lqverify.robust.has_value`).  A draw without
    these (or the family's own property) is redrawn from the same generator,
    so the same seed gives the same game.

    ================  =====================================================
    family            what it promises
    ================  =====================================================
    ``low-rank-q``    ``Q = C1^T C1``, ``C1`` Gaussian of rank ``1 .. d-1``
                      (drawn uniformly) on a dyadic grid so that ``Q`` is
                      computed exactly (exactly PSD), ``(C1, A)`` observable
                      by PBH with the margin :data:`OBSERVABILITY_RTOL` (so
                      ``(Q, A)`` is detectable); needs ``d >= 2``
    ``badly-scaled``  a generic game in the coordinates ``x = T x~``, ``T =
                      diag(10^e)``, ``e`` uniform in ``[-3, 3]`` with both
                      ends attained (``cond(T) = 1e6`` for ``d >= 2``);
                      ``Ru`` and ``Rv`` each multiplied by ``10^U(-4, 4)``
    ``marginal``      ``A = U J U^T`` (``U`` orthogonal), ``J`` of an
                      integrator (``1``, odd ``d``), double integrators
                      (``[[1, h], [0, 1]]``, at most ``m1`` blocks at 1 in
                      all) and lightly damped oscillators (``|lambda| = 1 -
                      10^U(-9, -6)``): every eigenvalue on or within 1e-6
                      of the unit circle
    ``tiny-c``        ``C`` of a generic game times ``10^U(-8, -4)``, so
                      ``gamma*`` is tiny
    ``near-boundary`` a generic game with ``Rv = (gamma* (1 + delta))^2
                      Rv0``, ``delta = 10^U(-6, -2)``: it has a value, and
                      loses it when ``Rv`` shrinks by the factor ``(1 +
                      delta)^2`` (``gamma*`` by
                      bisection on ``has_value`` to 1e-10)
    ``wide-input``    ``m1 > d`` and/or ``m2 > d``
    ================  =====================================================

    A generic game: ``A`` Gaussian scaled to a spectral radius uniform in
    ``[0.5, 1.5]``, ``B`` and ``C`` Gaussian divided by ``sqrt(d)``, ``Q``,
    ``Ru``, ``Rv`` from :func:`random_spd` with condition number 10.

    Parameters
    ----------
    seed : int, numpy.random.Generator or None
        Seed of the random draws (see :func:`as_generator`).
    family : str
        One of :data:`ENGINEER_FAMILIES` (keyword-only, as are the rest).
    d : int, default 4
        The state dimension, ``>= 1`` (``>= 2`` for ``low-rank-q``).
    m1 : int, default 1
        Player 1's input dimension, ``>= 1``.  For ``wide-input`` the sizes
        are used as given when ``m1 > d`` or ``m2 > d``; otherwise the
        game's pattern (``u`` wide, ``v`` wide, or both) and the wide sizes
        (in ``d + 1 .. 2 d``) are drawn from the seed.
    m2 : int, default 1
        Player 2's input dimension, ``>= 1`` (see ``m1``).

    Returns
    -------
    ZeroSumLQGame
        Named ``f"{family}-{seed}"`` for an integer seed, else ``family``.

    Raises
    ------
    InvalidOptionError
        An unknown family (the message lists them), ``d``, ``m1`` or ``m2``
        not a positive integer, ``d < 2`` for ``low-rank-q``, or a bad
        seed.
    NoStabilizingSolutionError
        No draw of :data:`ENGINEER_DRAWS` has the promised properties
        (not seen for ``d <= 50``).

    Examples
    --------
    >>> import numpy as np
    >>> g = engineer_game(3, family="low-rank-q")
    >>> g.name, int(np.linalg.matrix_rank(g.Q)) < g.d, g.undetectable_modes().size
    ('low-rank-q-3', True, 0)
    >>> engineer_game(3, family="low-rank-q") == g
    True
    """
    from .robust import has_value

    check_choice("family", family, ENGINEER_FAMILIES)
    d, m1, m2 = check_int("d", d), check_int("m1", m1), check_int("m2", m2)
    if family == "low-rank-q" and d < 2:
        raise InvalidOptionError(f"family 'low-rank-q' needs d >= 2 (Q of rank 1 .. d-1); "
                                 f"got d = {d}")
    rng = as_generator(seed)
    name = (f"{family}-{int(seed)}" if isinstance(seed, (int, np.integer)) else family)
    if family == "wide-input":
        m1, m2 = _wide_sizes(rng, d, m1, m2)
    for _ in range(ENGINEER_DRAWS):
        mats = _ENGINEER_DRAW[family](rng, d, m1, m2)
        if mats is None:
            continue
        try:
            game = ZeroSumLQGame(**mats, name=name)
        except InvalidGameError:  # e.g. a badly scaled Q that rounding made indefinite
            continue
        if family != "badly-scaled" and game.unstabilizable_modes().size:
            continue  # (badly-scaled: decided before scaling)
        if not has_value(game, ENGINEER_GAMMA_MAX):
            continue
        if family == "near-boundary":
            delta = 10.0 ** rng.uniform(-6.0, -2.0)
            lo, hi = _gamma_star(game)
            if lo == 0.0:
                continue
            game = game.replace(Rv=(hi * (1.0 + delta)) ** 2 * game.Rv)
            if not has_value(game, 1.0):
                continue
        return game
    raise NoStabilizingSolutionError(
        f"engineer_game: no {family} game with d = {d}, m1 = {m1}, m2 = {m2} in "
        f"{ENGINEER_DRAWS} draws had (A, B) stabilizable and a value at gamma = "
        f"{ENGINEER_GAMMA_MAX:g}")


#: The factor range ``F`` of :func:`assumption_game`: ``Rv = (F gamma*)^2 Rv0``
#: (``near-boundary`` keeps its own ``1 + delta``).
ASSUMPTION_MARGINS = (1.1, 4.0)
#: ``log10 delta`` of a ``near-boundary`` game in :func:`assumption_game`:
#: ``F = 1 + delta`` above the least ``gamma`` at which Assumption 1 holds.
NEAR_BOUNDARY_DELTA = (-3.0, -1.0)
#: The ridge of a ``low-rank-q`` game in :func:`assumption_game`:
#: ``Q + r lambda_max(Q) I`` with ``r = 10^U(-4, -2)`` (Assumption 1 (ii)
#: needs ``Q > 0``; the low-rank part still dominates).
ASSUMPTION_RIDGE = (-4.0, -2.0)


def _gamma_assumption(game: ZeroSumLQGame, *, rtol: float = 1e-8) -> float | None:
    """The least ``gamma`` (``Rv = gamma^2 Rv0``) at which Assumption 1 (i)
    and (ii) hold, to ``rtol``, by bisection in ``log gamma`` between
    ``gamma*`` and the first power of 2 above it where they hold (None if
    none up to :data:`ENGINEER_GAMMA_MAX`)."""
    def holds(g: float) -> bool:
        try:
            a = solve_gare(game.replace(Rv=g * g * game.Rv)).assumption
        except LQVerifyError:
            return False
        return a.i and a.ii

    lo, hi = _gamma_star(game)
    lo = max(lo, hi / 2.0)
    while not holds(hi):
        lo, hi = hi, 2.0 * hi
        if hi > ENGINEER_GAMMA_MAX:
            return None
    while hi / lo - 1.0 > rtol:
        mid = float(np.sqrt(lo * hi))
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def assumption_game(seed: int | np.random.Generator | None, *, family: str, d: int = 4,
                    m1: int = 1, m2: int = 1) -> ZeroSumLQGame:
    r"""A game of an :func:`engineer_game` family on which the paper's
    algorithms are defined: Assumption 1 (i) and (ii) hold at its own ``Rv``.

    The engineer game (same family) is weighted at ``Rv = (F gamma*)^2 Rv0``
    with ``F = 10^U(log10 1.1, log10 4)`` (:data:`ASSUMPTION_MARGINS`;
    ``near-boundary``: ``Rv = ((1 + delta) gamma_1)^2 Rv0`` with ``gamma_1``
    the least ``gamma`` at which Assumption 1 holds, by bisection, and
    ``delta = 10^U(-3, -1)``, :data:`NEAR_BOUNDARY_DELTA`), a ``low-rank-q``
    weight gets the ridge ``r lambda_max(Q) I``
    (:data:`ASSUMPTION_RIDGE`), and draws where ``solve_gare`` finds
    Assumption 1 (i) or (ii) failing are redrawn from the same generator.
    Used by ``benchmarks/algorithm_defaults.py`` for the defaults table of
    docs/algorithms.md: games the project's own :func:`random_game` does not
    draw (badly scaled, nearly singular ``Q``, marginal ``A``, tiny ``C``, near
    ``gamma*``, ``m > d``).

    Parameters
    ----------
    seed : int, numpy.random.Generator or None
        The seed (see :func:`as_generator`).
    family : str
        One of :data:`ENGINEER_FAMILIES` (keyword-only, as are the rest).
    d, m1, m2 : int, default 4, 1, 1
        As in :func:`engineer_game`.

    Returns
    -------
    ZeroSumLQGame
        Named ``f"{family}-{seed}"`` for an integer seed, else ``family``.

    Raises
    ------
    InvalidOptionError
        As :func:`engineer_game`.
    NoStabilizingSolutionError
        No draw of :data:`ENGINEER_DRAWS` satisfies Assumption 1.

    Examples
    --------
    >>> from lqverify import solve_gare
    >>> g = assumption_game(0, family="marginal")
    >>> a = solve_gare(g).assumption
    >>> g.name, a.i, a.ii
    ('marginal-0', True, True)
    """
    rng = as_generator(seed)
    name = (f"{family}-{int(seed)}" if isinstance(seed, (int, np.integer)) else family)
    for _ in range(ENGINEER_DRAWS):
        game = engineer_game(rng, family=family, d=d, m1=m1, m2=m2)
        if family == "low-rank-q":
            ridge = 10.0 ** rng.uniform(*ASSUMPTION_RIDGE)
            game = game.replace(Q=game.Q + ridge * float(np.linalg.eigvalsh(game.Q)[-1])
                                * np.eye(game.d))
        if family == "near-boundary":
            # just above the least gamma at which Assumption 1 holds
            hi = _gamma_assumption(game)
            if hi is None:
                continue
            F = 1.0 + 10.0 ** rng.uniform(*NEAR_BOUNDARY_DELTA)
        else:
            _, hi = _gamma_star(game)
            F = 10.0 ** rng.uniform(*np.log10(ASSUMPTION_MARGINS))
        game = game.replace(Rv=(F * hi) ** 2 * game.Rv)
        try:
            a = solve_gare(game).assumption
        except LQVerifyError:
            continue
        if a.i and a.ii:
            return game.replace(name=name)
    raise NoStabilizingSolutionError(
        f"assumption_game: no {family} game with d = {d}, m1 = {m1}, m2 = {m2} in "
        f"{ENGINEER_DRAWS} draws satisfied Assumption 1")
