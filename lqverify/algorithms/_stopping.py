r"""The stopping rule of the outer algorithms (nested, AG, GDA).

A run stops

* ``"converged"`` when the relative stationarity (:mod:`._steps`) is ``<=
  tol``; or when it has stopped falling (no new best for
  :data:`FLOOR_WINDOW` iterations) at or below the **rounding floor**
  ``FLOOR_FACTOR * eps * cond(P)`` of this game (capped at
  :data:`FLOOR_MAX` = 1e-6): with ``cond(P) = 1.6e7`` the
  computed stationarity cannot go below about ``1e-9``, so a ``tol`` of
  ``1e-11`` is below what rounding allows there, and the message says at
  what level the run stopped;
* ``"stalled"`` when the best relative stationarity has not fallen by
  :data:`PROGRESS` (1%) in :data:`STALL_WINDOW` iterations above that floor
  (the iterates sit still, or wander without approaching a stationary
  point): it stops early, saying so, instead of running to ``max_iter``.

``converged`` is then checked against the exact solution when there is one
(the caller's ``solution``, else ``solve_gare``'s): a run whose gains are
not within :data:`NE_RTOL` (relative) of ``(K*, L*)`` reports
``"not_at_solution"``, never ``converged``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FLOOR_FACTOR", "FLOOR_MAX", "FLOOR_WINDOW", "STALL_WINDOW", "PROGRESS", "NE_RTOL", "Monitor",
           "rounding_floor", "distance_to"]

#: The rounding floor of the relative stationarity: ``FLOOR_FACTOR * eps *
#: cond(P)`` (the Stein solve of ``P`` loses ``cond`` digits' worth).
FLOOR_FACTOR = 10.0
#: The floor is never taken above this: a run stopped at a stationarity
#: above it is not called converged, whatever the conditioning.
FLOOR_MAX = 1e-6
#: Iterations without a new best at or below the floor before a run stops
#: as converged there.
FLOOR_WINDOW = 10
#: Iterations in which the best relative stationarity must fall by the
#: factor :data:`PROGRESS` (above the floor); else the run has stalled.
STALL_WINDOW = 500
#: What counts as progress: the best falls below ``PROGRESS`` times itself.
PROGRESS = 0.99
#: A converged run's ``K`` and ``L`` are within this relative distance of
#: the exact solution's (when one is known).
NE_RTOL = 1e-6


def rounding_floor(P: np.ndarray) -> float:
    """``FLOOR_FACTOR * eps * cond(P)``, at most :data:`FLOOR_MAX`: the least
    relative stationarity that rounding lets a run reach at the value matrix
    ``P`` (an estimate; the check against the exact solution backs it).

    Parameters
    ----------
    P : ndarray, shape (d, d)
        The value matrix of the current pair.

    Returns
    -------
    float
    """
    if not P.size:
        return 0.0
    s = np.linalg.svd(P, compute_uv=False)
    if not s[-1] > 0:
        return FLOOR_MAX
    return float(min(FLOOR_FACTOR * np.finfo(float).eps * s[0] / s[-1], FLOOR_MAX))


def distance_to(K: np.ndarray, L: np.ndarray, K_star: np.ndarray, L_star: np.ndarray) -> float:
    """``max(||K - K*|| / ||K*||, ||L - L*|| / ||L*||)`` (absolute for a zero
    gain of the solution).

    Parameters
    ----------
    K, L : ndarray
        The pair.
    K_star, L_star : ndarray
        The solution's gains.

    Returns
    -------
    float
    """
    def rel(X: np.ndarray, X_star: np.ndarray) -> float:
        n = float(np.linalg.norm(X_star))
        dist = float(np.linalg.norm(X - X_star))
        return dist / n if n > 0 else dist

    return max(rel(K, K_star), rel(L, L_star))


class Monitor:
    """The stopping rule, fed the relative stationarity at each iteration.

    Parameters
    ----------
    tol : float
        The stationarity tolerance.
    """

    def __init__(self, tol: float) -> None:
        self.tol = float(tol)
        self.best = float("inf")
        self.best_t = 0
        self.floor: float | None = None
        self.floor_t = -FLOOR_WINDOW

    def idle(self, t: int) -> int:
        """Iterations since the last new best.

        Parameters
        ----------
        t : int
            The current iteration.

        Returns
        -------
        int
        """
        return t - self.best_t

    def restart(self, t: int) -> None:
        """Count the idle iterations from ``t`` again (after a step-size
        rescale: the new steps get a full window).

        Parameters
        ----------
        t : int
            The current iteration.
        """
        self.best_t = t

    def __call__(self, t: int, res: float, P: np.ndarray) -> tuple[str, str] | None:
        """``None`` to go on, or ``(status, message)`` to stop at iteration ``t``.

        Parameters
        ----------
        t : int
            The iteration.
        res : float
            The relative stationarity there.
        P : ndarray
            The value matrix there (for the rounding floor).

        Returns
        -------
        tuple of (str, str) or None
        """
        if res <= self.tol:
            return ("converged", f"converged in {t} iterations (relative stationarity "
                                 f"{res:.2e} <= tol = {self.tol:g})")
        if res < PROGRESS * self.best:
            self.best, self.best_t = res, t
            return None
        idle = t - self.best_t
        if idle >= FLOOR_WINDOW and t - self.floor_t >= FLOOR_WINDOW:
            self.floor, self.floor_t = rounding_floor(P), t
            if self.best <= self.floor:
                return ("converged",
                        f"converged in {t} iterations at the rounding floor: the relative "
                        f"stationarity stopped falling at {self.best:.2e} <= {self.floor:.2e} = "
                        f"{FLOOR_FACTOR:g} eps cond(P), the least rounding allows here (tol = "
                        f"{self.tol:g} is below it)")
        if idle >= STALL_WINDOW:
            floor = "" if self.floor is None else f", above the rounding floor {self.floor:.2e}"
            return ("stalled",
                    f"stalled at iteration {t}: the relative stationarity has not fallen by "
                    f"{100 * (1 - PROGRESS):g}% in {idle} iterations (best {self.best:.2e}, now "
                    f"{res:.2e}{floor}); smaller steps or another update may help")
        return None
