"""Shared machinery of the perturbation results (Proposition 2, Lemmas 13
and 15): the constants of the proofs, local Lipschitz profiles along a
direction, and instances ``(game, zeta, L, D)`` with ``L`` in ``Omega``.

See ``test_prop2_P_L_perturb`` for how the profiles are read.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from hypothesis import assume, settings
from hypothesis import strategies as st

from lqverify.game import ZeroSumLQGame
from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members, grid_arrays

from ._operators import n2
from ._record import record

__all__ = ["T_FRACTIONS", "REF", "GROWTH", "NOISE_REL", "LIMIT_RTOL", "CURV_FACTOR",
           "BOUND_RTOL", "BROKEN_SETTINGS", "Profile", "Comparison", "n2", "paper_constants",
           "direction", "omega_radius", "lipschitz_profile", "bounded", "against_constant",
           "instances", "describe", "sign_change_instance", "not_checked_reason",
           "record_comparison", "broken_scaling_decidable",
           "constant_not_finite_reason", "zero_B_instance", "LipschitzCheck",
           "lipschitz_check", "assert_lipschitz", "check_broken_scaling",
           "check_broken_zero_constant", "DER_RTOL", "central_difference_allowance"]

T_FRACTIONS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
REF = 2            # t_ref = r 1e-4
#: Quotients of a C^1 map below t_ref stay within a factor 2 of the largest
#: quotient at t >= t_ref (see :func:`bounded`); 2 is generous.
GROWTH = 2.0
#: Relative rounding error allowed in one evaluation of P_L*, K(L), Sigma_L*
#: (Riccati/Stein residuals at rounding level, condition numbers <= 1e3).
NOISE_REL = 1e-11
#: Limit comparison with a constant, made at t_ref = r 1e-4 (not at
#: t_min = r 1e-6, where the rounding allowance 2 NOISE_REL scale / t is 100
#: times larger).  There q(t_ref) = q(0) + e with |e| <= ||M(t_ref) - f'(L)D||,
#: M(t) = (f(L + tD) - f(L)) / t the difference-quotient *matrix*; and
#: M(t) = f'(L)D + t a_2 + t^2 a_3 + ..., so e = t_ref ||a_2|| + O(t_ref^2).
#: A fixed relative tolerance cannot cover e: when C and L are (near) zero
#: q(0) and the constants vanish (linearly in ||C|| + ||L||; exactly at
#: C = 0, L = 0, where f(L + tD) - f(L) = O(t^2)) while e does not.  Measured
#: on 150 draws (P, K, Sigma): e / q(0) has 90% quantiles 1e-3 to 7e-3 but reaches
#: 1.2 at draws with tiny C and L: a relative 1e-3 would not cover e on ~10%
#: of draws, and at C = 0, L = 0 (constant 0, q(t_ref) = O(t_ref) > 0) it
#: fails with nothing wrong.  So e gets its own allowance, CURV_FACTOR times
#: its estimate from the profile, curv = ||M(10 t_ref) - M(t_ref)|| / 9
#: = t_ref ||a_2|| + 11 t_ref^2 ||a_3|| + ... (matrices, not norms, so a sign
#: change of ||M|| cannot hide it); on the same draws e <= 0.5 (2 curv + noise),
#: i.e. the estimate is accurate and the factor 2 is pure margin for the
#: O(t_ref^2) remainder.  LIMIT_RTOL itself then only covers rounding in the
#: constant (SVDs and solves, conditioning <= 1e3: ~1e-12 relative); 1e-6 is
#: generous.  (On 200 draws the constants of Prop. 2 and Lemma 15 exceed
#: q(0) by factors >= 5 and >= 12 when nonzero.)
LIMIT_RTOL = 1e-6
CURV_FACTOR = 2.0
#: Finite-t comparison (the bound is claimed exactly there): rounding only.
BOUND_RTOL = 1e-9
#: Tolerance of a central difference against an analytic directional
#: derivative (Lemmas 9 and 10), relative, before the allowances of
#: :func:`central_difference_allowance`.
DER_RTOL = 1e-4

#: The broken variant needs fewer examples than the property (a third of
#: the profile's, at least 5).
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



def _commutation(n: int) -> np.ndarray:
    """``Pi`` with ``Pi vec(X) = vec(X^T)`` for ``(n, n)`` ``X`` (column-major vec)."""
    Pi = np.zeros((n * n, n * n))
    for i in range(n):
        for j in range(n):
            Pi[i * n + j, j * n + i] = 1.0
    return Pi


def _safe_div(num: float, den: float) -> float:
    """``num / den``, with ``x / 0 = +inf`` for ``x > 0`` and ``0 / 0 = 0``
    (a radius ``0 / 0`` thus switches the finite-``t`` check off; the tests
    record that as *not checked*, see :func:`not_checked_reason`)."""
    if den == 0.0:
        return np.inf if num > 0 else 0.0
    return num / den


def paper_constants(game, L, inn=None) -> dict:
    """The quantities of the proofs of Proposition 2, Lemma 15 and Lemma 13 at ``L``.

    Returns a dict with Sun's ``f, g, phi, theta, psi, ell, p``; ``B_P``
    (``equ:P_L_pert_final_trash``); ``r_L``, the minimum of the radii of
    ``equ:P_pert_final_trash_1_final``, ``_2_final``, ``_3_and_4_final`` at
    ``L``; ``B_K`` and its extra radius (``equ:lemma_L_bnd``); ``B_Sigma`` and
    its extra radius (``equ:pert_Sigma_cond_bnd``).
    """
    inn = solve_inner(game, L) if inn is None else inn
    A, B, C, Ru, Rv = game.A, game.B, game.C, game.Ru, game.Rv
    d = game.d
    P = inn.P
    A_L = A - C @ L
    G = B @ np.linalg.solve(Ru, B.T)
    Minv = np.linalg.inv(np.eye(d) + G @ P)
    A_cl = Minv @ A_L                                     # = A - B K(L) - C L
    f, g, phi, psi = n2(Minv), n2(G), n2(A_cl), n2(P @ Minv)
    T = np.eye(d * d) - np.kron(A_cl.T, A_cl.T)
    ell = float(np.linalg.svd(T, compute_uv=False)[-1])
    theta = ell / (phi + np.sqrt(phi**2 + ell))
    H = P @ A_cl
    p = n2(np.linalg.solve(T, np.kron(np.eye(d), H.T) + np.kron(H.T, np.eye(d)) @ _commutation(d)))
    nC, nRvL, nRv, nAL = n2(C), n2(Rv @ L), n2(Rv), n2(A_L)
    B_P = _safe_div(nC, (phi + theta) * g) + 16.0 * nRvL / ell + 8.0 * p * nC
    a = 2.0 * nRvL / ell + p * nC
    radii = [
        _safe_div(nC + 4 * (phi + theta) * g * a, 4 * (phi + theta) * g * (nRv / ell + psi * nC**2 / ell)),
        _safe_div(theta, 2 * f * nC + 8 * f * (phi + theta) * g * a),
        _safe_div(2 * (phi + ell), f * nC),
        _safe_div(ell, 8 * f * (phi + ell) * nC),
        1.0,
        _safe_div(2 * nRvL + (p + 1) * ell * nC, nRv + psi * nC**2),
        _safe_div(ell, 16 * f * g * (ell + 2 * f * (nAL + nC)) * (nRvL / ell + 2 * (p + 1) * nC)),
    ]
    nB, lam_Ru = n2(B), float(np.linalg.eigvalsh(Ru)[0])
    inner = B_P * phi + n2(P) * nC
    B_K = 2.0 * nB * inner / lam_Ru
    r_K = _safe_div(nB * inner, B_P * nB * nC)
    lin = 2.0 * (phi + 1.0) * (B_K * nB + nC)
    quad = B_K**2 * nB**2 + nC**2 + 2.0 * B_K * nB * nC
    return dict(f=f, g=g, phi=phi, theta=theta, psi=psi, ell=ell, p=p, B_P=B_P,
                r_L=float(min(radii)), B_K=B_K, r_K=r_K, B_Sigma=2.0 * lin,
                r_Sigma=_safe_div(lin, quad))


def central_difference_allowance(dX, nX, t, r):
    """Error allowed to a central difference with step ``t`` against the
    analytic derivative ``dX`` of a map ``X`` (``nX = ||X||``): relative
    ``DER_RTOL``, plus truncation ``(t^2 / 6) ||X^(3)||`` with ``X`` varying on
    the scale ``r`` (``||X^(3)|| <~ 60 ||X|| / r^3``, so ``<= 10 (t / r)^2 ||X|| / r``;
    this term matters where the directional derivative vanishes, e.g. at a
    stationary point), plus rounding ``2 NOISE_REL ||X|| / t``."""
    return (DER_RTOL * n2(dX) + 10.0 * (t / r) ** 2 * nX / r + 2.0 * NOISE_REL * nX / t)


def direction(raw):
    """``raw`` scaled to spectral norm 1 (``e_11`` if ``raw`` is zero)."""
    if not np.any(raw):
        raw = np.zeros_like(raw)
        raw[0, 0] = 1.0
    return raw / n2(raw)


def omega_radius(game, L, zeta):
    """Largest ``t <= 1`` with ``L + t D`` in ``Omega`` for every ``||D||_2 = 1``:
    ``lambda_min(Q - L'^T Rv L') >= lambda_min(Q - L^T Rv L) - ||Rv|| (2 ||L|| t + t^2)``."""
    m = float(np.linalg.eigvalsh(game.Q - L.T @ game.Rv @ L)[0]) - zeta
    nL, nR = n2(L), n2(game.Rv)
    return min(1.0, -nL + np.sqrt(nL**2 + max(m, 0.0) / nR))


class Profile(NamedTuple):
    """A Lipschitz profile: ``ts = r T_FRACTIONS``, quotients ``q``,
    ``scale = ||f(L)||_2`` and ``curv``, the estimate
    ``||M(10 t_ref) - M(t_ref)||_2 / 9`` of the ``O(t)`` term of
    ``M(t_ref)`` (see ``LIMIT_RTOL``)."""
    ts: np.ndarray
    q: np.ndarray
    scale: float
    curv: float


def lipschitz_profile(f, L, D, r, *, wrong_scale=False) -> Profile:
    """Quotients ``||f(L + h D) - f(L)||_2 / t`` for ``t = r T_FRACTIONS``,
    with ``h = t`` (or ``h = sqrt(t r)`` for the broken scaling)."""
    f0 = f(L)
    ts = r * np.array(T_FRACTIONS)
    hs = np.sqrt(ts * r) if wrong_scale else ts
    M = [(f(L + h * D) - f0) / t for h, t in zip(hs, ts)]
    q = np.array([n2(X) for X in M])
    return Profile(ts, q, n2(f0), n2(M[REF - 1] - M[REF]) / 9.0)


def bounded(prof: Profile):
    """Local Lipschitz reading: ``q(t) <= GROWTH max_{s >= t_ref} q(s) + 2 NOISE_REL scale / t``
    for every ``t <= t_ref``.

    The reference is the largest quotient at ``t >= t_ref``, not ``q(t_ref)``
    alone: for a smooth map ``q(t) = ||a + b t + O(t^2)||`` can pass near zero at
    ``t_ref`` when the first- and second-order terms cancel (a sign change in
    ``d = 1``, see :func:`sign_change_instance`), and then ``q`` at smaller ``t``
    legitimately exceeds ``2 q(t_ref)``.  A quotient growing without bound
    (like ``t^{-1/2}`` for the broken scaling: a factor 10 over two decades
    below ``t_ref``) still exceeds it.

    Returns ``(passed, worst relative margin, q(t_min) / reference)``."""
    ts, q, scale = prof.ts, prof.q, prof.scale
    ref = float(np.max(q[:REF + 1]))
    allow = GROWTH * ref + 2.0 * NOISE_REL * scale / ts[REF:]
    margins = (allow - q[REF:]) / np.maximum(allow, np.finfo(float).tiny)
    growth = q[-1] / ref if ref > 0 else float("nan")
    return bool(np.all(margins >= 0)), float(np.min(margins)), growth


class Comparison(NamedTuple):
    """Outcome of :func:`against_constant`.  ``finite_ok`` and
    ``finite_margin`` are ``None`` when no ``t`` of the profile lies within
    the radius (the finite-``t`` check was not made); everything is ``None``
    when the constant is not finite (nothing was checked)."""
    limit_ok: bool | None
    limit_margin: float | None
    finite_ok: bool | None
    finite_margin: float | None
    ratio: float | None           # q(t_ref) / const


def against_constant(prof: Profile, const, radius) -> Comparison:
    """A constant ``const`` claimed for ``||f(L') - f(L)|| <= const ||L' - L||``:

    * in the limit, read at ``t_ref``:
      ``q(t_ref) <= const (1 + LIMIT_RTOL) + CURV_FACTOR curv + 2 NOISE_REL scale / t_ref``
      (``curv`` the measured ``O(t)`` term, see ``LIMIT_RTOL``);
    * at every ``t <= radius`` of the profile:
      ``q(t) <= const (1 + BOUND_RTOL) + 2 NOISE_REL scale / t``.

    A constant that is not finite (``B = 0``: the proof's ``B^P`` divides by
    ``g = ||B Ru^-1 B^T|| = 0``) is not compared with anything.
    """
    if not np.isfinite(const):
        return Comparison(None, None, None, None, None)
    ts, q, scale = prof.ts, prof.q, prof.scale
    noise = 2.0 * NOISE_REL * scale / ts
    lim_allow = const * (1.0 + LIMIT_RTOL) + CURV_FACTOR * prof.curv + noise[REF]
    lim_margin = float((lim_allow - q[REF]) / lim_allow) if lim_allow > 0 else (
        0.0 if q[REF] == 0 else -np.inf)
    inside = ts <= radius
    if np.any(inside):
        allow = const * (1.0 + BOUND_RTOL) + noise[inside]
        fin_margin = float(np.min((allow - q[inside]) / allow))
        fin_ok = fin_margin >= 0
    else:
        fin_margin = fin_ok = None
    return Comparison(bool(lim_margin >= 0), lim_margin, fin_ok, fin_margin,
                      q[REF] / const if const > 0 else None)


def not_checked_reason(game, L, radius, ts) -> str:
    """Why the finite-``t`` check was not made (``radius < t_min``)."""
    if n2(game.C) == 0.0 and n2(L) == 0.0:
        return "C = 0 and L = 0: the radius is 0/0, read as 0"
    return f"radius {radius:.2e} below t_min = {ts[-1]:.2e}"


def constant_not_finite_reason(game, const) -> str:
    """Why a constant could not be compared (see :func:`against_constant`)."""
    if n2(game.B) == 0.0:
        return (f"constant {const}: B = 0, so g = ||B Ru^-1 B^T|| = 0 and "
                "B^P = ||C|| / ((phi + theta) g) + ... is not finite")
    return f"constant {const} not finite"


@st.composite
def instances(draw, *, sigma0_scale=False):
    """``(game, zeta, L, D)``: ``L`` in ``Omega`` (not on its boundary, so that
    ``L + t D`` stays in ``Omega`` for small ``t``), ``||D||_2 = 1``.  With
    ``sigma0_scale`` the game's ``Sigma0`` is multiplied by ``s = 10^u``,
    ``u`` uniform in ``[-2, 4]`` (``P_L*``, ``K(L)`` and ``Omega`` do not depend on
    ``Sigma0``; ``Sigma_L*`` is linear in it)."""
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta, max_fill=0.95))
    D = direction(draw(grid_arrays(L.shape)))
    if sigma0_scale:
        game = game.replace(Sigma0=10.0 ** draw(st.floats(-2.0, 4.0)) * game.Sigma0)
    return game, zeta, L, D


def sign_change_instance():
    """A replayed database case (formerly failing Lemma 13's local Lipschitz
    check with the old reference ``q(t_ref)``): ``d = 1``, ``A = 1.1875``,
    ``B = 1``, ``C = -68 / 2^20 ~ -6.485e-5``, ``Q = 0.1``,
    ``Ru = Rv = Sigma0 = 1``, ``L = 0``, ``D = 1``.  With ``C`` tiny and
    ``L = 0`` the first-order term of ``f(tD) - f(0)`` is ``O(||C||)`` and the
    second-order one cancels it near ``t ~ 1.7e-5``: ``||Sigma_{tD}* - Sigma_0*|| / t``
    goes ``1.2e-2, 1.1e-3, 2.9e-5, 7.7e-5, 8.8e-5`` for ``t = r 10^-2 .. r 10^-6``."""
    M = lambda x: np.array([[float(x)]])  # noqa: E731
    game = ZeroSumLQGame(A=M(1.1875), B=M(1.0), C=M(-68.0 / 2**20), Q=M(0.1), Ru=M(1.0),
                         Rv=M(1.0), Sigma0=M(1.0), name="sign-change regression")
    return game, default_zeta(game), np.zeros((1, 1)), np.ones((1, 1))


def describe(game, L, r, const, radius):
    return (f"d={game.d} m1={game.m1} m2={game.m2} ||L||={n2(L):.3g} "
            f"||Sigma0||={n2(game.Sigma0):.3g} r={r:.2e} const={const:.3g} radius={radius:.2e}")


def record_comparison(result, label, name, cmp: Comparison, *, game, L, radius, ts, where,
                      const=None, counterexample=False):
    """Record the two readings of :func:`against_constant` for the constant
    called ``name``: the limit, and the finite-``t`` check -- or, when no ``t``
    lies within the radius, a row ``"... not checked (reason)"`` with
    ``checked=False``: that instance did not test the pointwise claim, and the
    report counts it as not checked (neither a pass nor a failure).  A
    constant that is not finite gives one such row for both."""
    if cmp.limit_ok is None:
        record(result, label, f"quotient <= {name}: not checked "
               f"({constant_not_finite_reason(game, const)})", passed=False, checked=False,
               instance=where)
        return
    record(result, label, f"limit quotient <= {name}", passed=cmp.limit_ok,
           margin=cmp.limit_margin, ratio=cmp.ratio, counterexample=counterexample,
           instance=where)
    if cmp.finite_ok is None:
        record(result, label, f"quotient <= {name} within the proof's radius: not checked "
               f"({not_checked_reason(game, L, radius, ts)})", passed=False, checked=False,
               instance=where)
    else:
        record(result, label, f"quotient <= {name} within the proof's radius",
               passed=cmp.finite_ok, margin=cmp.finite_margin, ratio=cmp.ratio,
               counterexample=counterexample, instance=where)


def broken_scaling_decidable(prof: Profile) -> bool:
    """Whether the broken scaling (``h = sqrt(t r)``, ``h`` from ``0.1 r`` down to
    ``1e-3 r``) can be told apart at this instance, judged on the *correct*
    profile: the derivative along ``D`` is visible above rounding at ``t_ref``
    (``q(t_ref) t_ref > 1e3 NOISE_REL scale``; it vanishes, e.g., at ``L = 0``
    when ``C = 0``), and ``f`` is first-order linear up to ``h = r 1e-2``
    (``|q(r 1e-2) - q(t_ref)| <= q(t_ref) / 2``).  Without the latter -- e.g.
    ``L = 0`` and ``||C|| ~ 1e-4``, where the first-order term is ``O(||C||)`` and
    the second-order one dominates for ``h >~ ||C||`` -- the broken quotients
    ``||f(L + hD) - f(L)|| / t ~ ||f''|| h^2 / t = ||f''|| r`` stay flat, and
    rejecting them is not expected of any check."""
    q, ts = prof.q, prof.ts
    return bool(q[REF] * ts[REF] > 1e3 * NOISE_REL * prof.scale
                and abs(q[0] - q[REF]) <= 0.5 * q[REF])


def zero_B_instance():
    """A shrunk database case: ``B = 0`` (the strategy's ``B = raw + I`` with
    ``raw = -1``), ``A = 0.9`` (stable, so Assumption 1 holds), ``C = 2^-20``,
    ``Q = Ru = Rv = Sigma0 = 1``, ``L = 0``, ``D = 1``: ``g = 0``, so the proof's
    ``B^P`` is ``+inf`` and ``B^K = 0 * inf`` is undefined (not checked)."""
    M = lambda x: np.array([[float(x)]])  # noqa: E731
    game = ZeroSumLQGame(A=M(0.9), B=M(0.0), C=M(2.0**-20), Q=M(1.0), Ru=M(1.0), Rv=M(1.0),
                         Sigma0=M(1.0), name="B = 0 regression")
    return game, default_zeta(game), np.zeros((1, 1)), np.ones((1, 1))


class LipschitzCheck(NamedTuple):
    """What :func:`lipschitz_check` measured: the profile, ``Omega``'s radius
    ``r`` at ``L``, the local reading (:func:`bounded`), the comparison with the
    constant and the instance description."""
    prof: Profile
    r: float
    ok: bool
    cmp: Comparison
    where: str


def lipschitz_check(result, label, f, game, zeta, L, D, *, quantity, const, radius,
                    constant_name) -> LipschitzCheck:
    """The shared property check of the perturbation results: the profile of
    ``f`` at ``L`` along ``D``, its local reading (recorded as ``"{quantity}
    bounded as t -> 0"``) and its comparison with ``const`` within ``radius``
    (recorded by :func:`record_comparison` under ``constant_name``).  Asserts
    nothing: :func:`assert_lipschitz` does, so a caller can record more first."""
    r = omega_radius(game, L, zeta)
    where = describe(game, L, r, const, radius)
    prof = lipschitz_profile(f, L, D, r)
    ok, margin, growth = bounded(prof)
    record(result, label, f"{quantity} bounded as t -> 0", passed=ok, margin=margin,
           ratio=growth, instance=where)
    cmp = against_constant(prof, const, radius)
    record_comparison(result, label, constant_name, cmp, game=game, L=L, radius=radius,
                      ts=prof.ts, where=where, const=const)
    return LipschitzCheck(prof, r, ok, cmp, where)


def assert_lipschitz(chk: LipschitzCheck, constants) -> None:
    """The local reading passed and neither comparison failed (a comparison
    that could not be made, ``None``, is recorded as not checked)."""
    assert chk.ok, chk.prof
    assert chk.cmp.limit_ok is not False, (chk.prof, constants)
    assert chk.cmp.finite_ok is not False, (chk.prof, constants)


def check_broken_scaling(result, label, f, game, zeta, L, D) -> None:
    """The broken variant shared by the perturbation results: the perturbation
    ``sqrt(t r) D`` divided by ``t`` (a quotient growing like ``t^-1/2``), on
    draws where that is decidable (:func:`broken_scaling_decidable`); the
    local reading must reject it."""
    r = omega_radius(game, L, zeta)
    prof = lipschitz_profile(f, L, D, r)
    # Only where the broken scaling is decidable: derivative visible above
    # rounding, f first-order linear up to h = r 1e-2 (see the helper).
    assume(broken_scaling_decidable(prof))
    prof = lipschitz_profile(f, L, D, r, wrong_scale=True)
    ok, margin, growth = bounded(prof)
    record(result, label, "broken: perturbation sqrt(t r) D divided by t", passed=ok,
           broken=True, margin=margin, ratio=growth,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} r={r:.2e}")
    assert not ok


def check_broken_zero_constant(result, label, f, game, zeta, D, *, name) -> None:
    """The broken constant ``0`` (a constant without its ``||C||`` terms, which
    is ``0`` at ``L = 0``), at ``L = 0``: the limit comparison must reject it.
    The caller restricts to draws where the first-order term is sizable."""
    L = np.zeros((game.m2, game.d))
    r = omega_radius(game, L, zeta)
    prof = lipschitz_profile(f, L, D, r)
    cmp = against_constant(prof, 0.0, 0.0)
    record(result, label, name, passed=cmp.limit_ok, broken=True, margin=cmp.limit_margin,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} ||C D||={n2(game.C @ D):.3g}")
    assert not cmp.limit_ok, prof
