"""Assumption 1 of the paper at a GARE solution, with margins
(``assump:invertibility``): (i) ``P* > 0``, ``Rv - C^T P* C > 0`` and a
stabilizing ``(K*, L*)``; (ii) ``Q - L*^T Rv L* > 0``.  :func:`assumption_report`
measures each, :class:`AssumptionReport` carries them and says, for each that
fails, by how much; :func:`lqverify.solve_gare` reports it with every
solution."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._linalg import min_eig
from .._linalg import spectral_radius as _spectral_radius
from ..game import ZeroSumLQGame
from ..validation import omega_margin

__all__ = ["AssumptionReport", "assumption_report"]


@dataclass(frozen=True)
class AssumptionReport:
    """Assumption 1 (``assum:invertibility``) at a GARE solution, with margins.

    (i) holds when ``P* > 0``, ``Rv - C^T P* C > 0`` and ``(K*, L*)`` is
    stabilizing; (ii) when ``Q - L*^T Rv L* > 0``.  Each margin is a
    smallest eigenvalue, so its sign says whether the condition holds and
    its size by how much; stability is the spectral radius itself (it
    holds when ``spectral_radius < 1``).

    Attributes
    ----------
    P_min_eig : float
        ``lambda_min(P*)``.
    Rv_minus_CtPC_min_eig : float
        ``lambda_min(Rv - C^T P* C)``.
    spectral_radius : float
        ``rho(A - B K* - C L*)``.
    Q_minus_LtRvL_min_eig : float
        ``lambda_min(Q - L*^T Rv L*)``.
    Q_positive_definite : bool, default True
        Whether ``Q > 0``: with a singular ``Q`` (accepted when ``(Q, A)``
        is detectable) (ii) cannot hold, and :meth:`failures` says so.
    """

    P_min_eig: float
    Rv_minus_CtPC_min_eig: float
    spectral_radius: float
    Q_minus_LtRvL_min_eig: float
    Q_positive_definite: bool = True

    @property
    def stabilizing(self) -> bool:
        """``rho(A - B K* - C L*) < 1``."""
        return self.spectral_radius < 1.0

    @property
    def i(self) -> bool:
        """Assumption 1 (i)."""
        return self.P_min_eig > 0 and self.Rv_minus_CtPC_min_eig > 0 and self.stabilizing

    @property
    def ii(self) -> bool:
        """Assumption 1 (ii)."""
        return self.Q_minus_LtRvL_min_eig > 0

    def failures(self) -> list[str]:
        """One message per failed condition, saying by how much it fails.

        Returns
        -------
        list of str
            Empty when Assumption 1 (i) and (ii) both hold; the (ii)
            message, when present, is the last.
        """
        out = []
        if not self.P_min_eig > 0:
            out.append(f"Assumption 1 (i) fails: P* is not positive definite "
                       f"(lambda_min(P*) = {self.P_min_eig:.6g})")
        if not self.Rv_minus_CtPC_min_eig > 0:
            out.append(f"Assumption 1 (i) fails: Rv - C^T P* C is not positive definite "
                       f"(lambda_min = {self.Rv_minus_CtPC_min_eig:.6g})")
        if not self.stabilizing:
            out.append(f"Assumption 1 (i) fails: (K*, L*) is not stabilizing "
                       f"(rho = {self.spectral_radius:.6g})")
        if not self.ii:
            why = ("; Q itself is singular (Q >= 0, not Q > 0), so no L has Q - L^T Rv L > 0, "
                   "Omega is empty, and the paper's results that need Q > 0 (Assumption 1 (ii), "
                   "the projected nested gradient methods, the nash and inner-bound "
                   "certificates) do not apply" if not self.Q_positive_definite else "")
            out.append(f"Assumption 1 (ii) fails: Q - L*^T Rv L* is not positive definite "
                       f"(lambda_min = {self.Q_minus_LtRvL_min_eig:.6g}){why}")
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (keys as in ``lqverify solve --json``).

        Returns
        -------
        dict
            ``i``, ``ii``, ``stabilizing`` (bool) and the four margins
            (float).
        """
        return {
            "i": self.i,
            "ii": self.ii,
            "P_min_eig": self.P_min_eig,
            "Rv_minus_CtPC_min_eig": self.Rv_minus_CtPC_min_eig,
            "spectral_radius": self.spectral_radius,
            "stabilizing": self.stabilizing,
            "Q_minus_LtRvL_min_eig": self.Q_minus_LtRvL_min_eig,
            "Q_positive_definite": self.Q_positive_definite,
        }


def assumption_report(game: ZeroSumLQGame, P: np.ndarray, K: np.ndarray, L: np.ndarray, *,
                      spectral_radius: float | None = None) -> AssumptionReport:
    """Evaluate Assumption 1 at ``(P, K, L)``.

    For a game with a cross weight ``N`` the conditions are those of the
    reduced game (:meth:`~lqverify.game.ZeroSumLQGame.without_cross_term`):
    (ii) reads ``Q~ - L^T Rv L > 0`` with ``Q~ = Q - N Ru^{-1} N^T``; the
    other margins are the same in both coordinates (``K`` is given in the
    game's own, ``u = -K x``, and ``A - B K = A~ - B K~``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    P : ndarray, shape (d, d)
        A GARE solution (``P*``).
    K : ndarray, shape (m1, d)
        Player 1's gain (``K*``).
    L : ndarray, shape (m2, d)
        Player 2's gain (``L*``).
    spectral_radius : float or None, default None
        ``rho(A - B K - C L)`` when the caller already has it (it is then
        not recomputed); ``None`` computes it.

    Returns
    -------
    AssumptionReport
        The margins of Assumption 1 (i) and (ii).
    """
    rho = (_spectral_radius(game.A - game.B @ K - game.C @ L) if spectral_radius is None
           else float(spectral_radius))
    reduced = game.without_cross_term()
    return AssumptionReport(
        P_min_eig=min_eig(P),
        Rv_minus_CtPC_min_eig=min_eig(game.Rv - game.C.T @ P @ game.C),
        spectral_radius=rho,
        Q_minus_LtRvL_min_eig=omega_margin(reduced, L),
        Q_positive_definite=reduced.Q_positive_definite,
    )
