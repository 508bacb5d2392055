r"""The closed-loop H-infinity norm of a given controller, bracketed by
certificates on both sides (``lqverify hinfnorm``).

For ``u = -K x`` the closed loop is ``x+ = (A - B K) x + C v`` with the
performance output ``z = (Q^(1/2) x, Ru^(1/2) u)`` and the disturbance
weighted by ``Rv^(1/2)`` (the game's own ``Rv`` is ``Rv0``):

.. math:: \|T_K\|_\infty = \sup_{|z| = 1} \sigma_{\max}\big(
          W_z (z I - A_K)^{-1} C R_v^{-1/2}\big).

* **Lower end** ``norm_lo``: a frequency witness.  A point of the unit
  circle ``z = ((1 - t^2) + 2 t i) / (1 + t^2)`` with rational ``t`` makes
  ``T_K(z)`` a matrix over ``Q(i)``; a rational direction ``v`` with
  ``x^*(Q + K^T Ru K) x >= norm_lo^2 v^* Rv v`` (``x = (zI - A_K)^-1 C v``)
  is decided exactly (claim ``norm-lower-bound``).
* **Upper end** ``norm_hi``: the bounded-real certificate (claim
  ``attenuation`` at ``gamma = norm_hi``, with a Stein witness of
  ``A - B K``).

The peak is found by a sweep over the unit circle (with points at the
angles of the closed-loop poles) and a bounded scalar refinement, as
SLICOT's AB13DD and MATLAB's ``hinfnorm`` are used to being checked; the
certificates then decide, not the sweep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import AssumptionError, NoStabilizingSolutionError, NotCertifiedError
from .game import ZeroSumLQGame
from .policy import validate_policy
from .validation import check_bool, check_real

__all__ = ["HinfNormResult", "hinf_norm", "frequency_gain"]


def frequency_gain(game: ZeroSumLQGame, K: np.ndarray, omega: float
                   ) -> tuple[float, np.ndarray]:
    """``sigma_max`` of the weighted closed-loop transfer matrix at
    ``e^{i omega}`` and its worst disturbance direction ``v`` (``v^* Rv v =
    1``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``Rv`` weights the disturbance; a cross weight ``N``
        enters the stage cost).
    K : ndarray, shape (m1, d)
        The controller ``u = -K x``.
    omega : float
        The frequency (radians per sample).

    Returns
    -------
    gain : float
    v : ndarray of complex, shape (m2,)
    """
    from scipy.linalg import eigh

    A_K = game.A - game.B @ K
    M = game.Q + K.T @ game.Ru @ K
    if game.N is not None:  # the stage cost x'Qx + 2x'Nu + u'Ru u with u = -K x
        M = M - game.N @ K - K.T @ game.N.T
    T = np.linalg.solve(np.exp(1j * omega) * np.eye(game.d) - A_K, game.C.astype(complex))
    H = T.conj().T @ M @ T
    H = (H + H.conj().T) / 2
    lam, V = eigh(H, game.Rv.astype(complex))
    return math.sqrt(max(float(lam[-1]), 0.0)), V[:, -1]


def _peak(game: ZeroSumLQGame, K: np.ndarray, *, n: int = 2000) -> tuple[float, float]:
    """The frequency of the largest gain and the gain: a grid (with the
    angles of the closed-loop poles) and a bounded refinement around the
    best few grid points."""
    from scipy.optimize import minimize_scalar

    poles = np.linalg.eigvals(game.A - game.B @ K)
    grid = np.unique(np.concatenate([np.linspace(0.0, np.pi, n),
                                     np.clip(np.abs(np.angle(poles)), 0.0, np.pi)]))
    gains = np.array([frequency_gain(game, K, w)[0] for w in grid])
    best_w, best = float(grid[int(np.argmax(gains))]), float(np.max(gains))
    for k in np.argsort(gains)[-5:]:
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        res = minimize_scalar(lambda w: -frequency_gain(game, K, w)[0], bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-14})
        if -res.fun > best:
            best_w, best = float(res.x), float(-res.fun)
    return best_w, best


@dataclass(frozen=True)
class HinfNormResult:
    """A certified bracket ``[norm_lo, norm_hi]`` of ``||T_K||_inf``.

    Attributes
    ----------
    norm_lo, norm_hi : float
        The bracket; ``norm_hi / norm_lo - 1 <= rtol`` when ``converged``.
    frequency : float
        The frequency of the lower end's witness (radians per sample).
    lower, upper : Certified or None
        The norm-lower-bound and attenuation certificates.
    lower_status, upper_status : str
        ``"certified"``, ``"not requested"`` or why not.
    rtol : float
        The requested relative width.
    converged : bool
        The bracket is within ``rtol``.
    status : str
        ``"bracketed"``.
    message : str
        One sentence.
    """

    norm_lo: float
    norm_hi: float
    frequency: float
    lower: Any
    upper: Any
    lower_status: str
    upper_status: str
    rtol: float
    converged: bool
    status: str
    message: str

    @property
    def residual(self) -> float:
        """``norm_hi / norm_lo - 1``."""
        return self.norm_hi / self.norm_lo - 1.0 if self.norm_lo > 0 else math.inf

    def as_dict(self, *, upper_path: str | None = None, lower_path: str | None = None) -> dict:
        """JSON-ready form (``lqverify hinfnorm --json``).

        Parameters
        ----------
        upper_path, lower_path : str or None, default None
            Where the certificates were written (keyword-only).

        Returns
        -------
        dict
        """
        return {"norm_lo": self.norm_lo, "norm_hi": self.norm_hi,
                "relative_gap": self.residual, "frequency": self.frequency, "rtol": self.rtol,
                "converged": self.converged, "status": self.status, "message": self.message,
                "upper_certificate": upper_path if self.upper is not None else None,
                "upper_status": self.upper_status,
                "lower_certificate": lower_path if self.lower is not None else None,
                "lower_status": self.lower_status}


#: Factors by which the lower end is lowered, in turn, until its exact check
#: passes (the float ratio is rounded; the witness is exact).
LOWER_BACKOFFS = (1e-13, 1e-11, 1e-9)


def hinf_norm(game: ZeroSumLQGame, K: Any, *, rtol: float = 1e-9, certify: bool = True
              ) -> HinfNormResult:
    """A certified bracket of the closed-loop H-infinity norm of ``u = -K x``
    (see the module docstring).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game; ``Rv`` weights the disturbance.
    K : array_like, shape (m1, d)
        The controller.
    rtol : float, default 1e-9
        Relative width of the bracket (keyword-only), in ``(0, 1)``.
    certify : bool, default True
        Produce the two certificates (keyword-only).

    Returns
    -------
    HinfNormResult

    Raises
    ------
    AssumptionError
        ``A - B K`` is not stable (the norm is infinite).
    InvalidPolicyError
        ``K`` has the wrong shape or a non-finite entry.
    """
    from .certificates._robust import certify_attenuation, certify_norm_lower_bound
    from .riccati import best_response_L

    check_real("rtol", rtol, gt=0.0, lt=1.0)
    check_bool("certify", certify)
    K, _ = validate_policy(game, K, np.zeros((game.m2, game.d)))
    # z'z = x'Qx + 2x'Nu + u'Ru u is x'Q~x + u~'Ru u~ of the game without cross
    # term, with u~ = u + Ru^-1 N' x = -(K - Ru^-1 N') x, and A - B K is
    # unchanged: the fixed-K Riccati test runs there, the rest on this game
    work = game.without_cross_term()
    K_w = K - game.K_offset if game.has_cross_term else K
    rho = float(np.max(np.abs(np.linalg.eigvals(game.A - game.B @ K))))
    if not rho < 1:
        raise AssumptionError(f"A - B K is not stable (spectral radius {rho:.6g} >= 1): the "
                              "closed loop's H-infinity norm is infinite")
    omega, peak = _peak(game, K)
    t = math.tan(omega / 2)
    omega = 2 * math.atan(t)  # the witness's own point of the circle
    gain, v = frequency_gain(game, K, omega)
    v = v / np.max(np.abs(v))
    lower, lower_status, norm_lo = None, "not requested", gain * (1 - LOWER_BACKOFFS[0])
    if certify:
        lower_status = "not certified"
        for back in LOWER_BACKOFFS:
            norm_lo = gain * (1 - back)
            try:
                lower, lower_status = certify_norm_lower_bound(game, K, t, v, norm_lo), "certified"
                break
            except NotCertifiedError as exc:
                lower_status = f"not certified: {exc}"
    # the upper end: the sweep's peak, unless the fixed-K Riccati test says
    # the norm is larger (a peak the sweep missed), then bisect on that test
    def attains(g: float) -> bool:
        try:
            best_response_L(work.replace(Rv=g * g * work.Rv), K_w)
            return True
        except NoStabilizingSolutionError:  # player 2 gains without bound: not attained
            return False

    hi = norm_lo * (1 + rtol / 2)
    if not attains(hi):
        lo_b, hi_b = hi, 2 * hi
        while not attains(hi_b):
            lo_b, hi_b = hi_b, 2 * hi_b
        while hi_b / lo_b - 1 > rtol / 8:
            mid = math.sqrt(lo_b * hi_b)
            lo_b, hi_b = (lo_b, mid) if attains(mid) else (mid, hi_b)
        hi = hi_b
    upper, upper_status = None, "not requested"
    if certify:
        upper_status = "not certified"
        for step in (0.0, 0.25, 0.5):
            g_up = hi * (1 + step * rtol)
            try:
                upper, upper_status, hi = certify_attenuation(game, K, g_up), "certified", g_up
                break
            except NotCertifiedError as exc:
                upper_status = f"not certified: {exc}"
    converged = hi / norm_lo - 1 <= rtol
    from .robust import _bracket_text

    return HinfNormResult(
        norm_lo, hi, omega, lower, upper, lower_status, upper_status, float(rtol), converged,
        "bracketed", f"||T_K||_inf in {_bracket_text(norm_lo, hi)} (relative width "
        f"{hi / norm_lo - 1:.2g}), peak at omega = {omega:.9g} rad/sample")
