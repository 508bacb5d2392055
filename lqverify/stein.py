r"""Stein (discrete Lyapunov) equations, with one factorization per matrix.

.. math::

    X = F X F^T + W \qquad\text{and}\qquad X = F^T X F + W.

Policy evaluation needs both for the same closed loop ``F = A_cl``:
``Sigma_{K,L}`` solves the first with ``W = Sigma0`` and ``P_{K,L}`` the
second with ``W = Q + K^T Ru K - L^T Rv L`` (``equ:P_KL_Sol``).  A
:class:`SteinSolver` factors ``F`` once and solves either equation for
any right-hand side, so the two cost one factorization, not two.

Method (chosen by the order ``n`` of ``F``, as scipy's
``solve_discrete_lyapunov`` chooses):

* ``n <= KRONECKER_MAX``: the Kronecker form ``(I - F (x) F) vec X =
  vec W``, LU-factored once; the transposed equation is the transposed
  system ``(I - F (x) F)^T``, solved with the same LU.
* larger ``n``: the Cayley (bilinear) transform ``S = (F + I)^{-1}(F - I)``
  turns the Stein equation into the Lyapunov equation

  .. math:: S X + X S^T = -2 (F + I)^{-1} W (F + I)^{-T}

  (and ``S^T X + X S = -2 (F + I)^{-T} W (F + I)^{-1}`` for the transposed
  one).  ``S`` is reduced to real Schur form ``S = U T U^T`` once; each
  solve is one call of LAPACK's ``trsyl`` on ``T`` with the transposition
  flags of the equation, plus four matrix products.

Both need only that no two eigenvalues of ``F`` multiply to 1 (and, for
the Cayley form, that ``-1`` is not an eigenvalue), so unstable ``F``
are solved too (the Lemma 2 inertia witness needs one).  A solution whose
relative residual is above :data:`STEIN_REFINE` is refined once with the
same factorization.  Eigenvalues of ``F`` come for free from the Schur
form of ``S`` (``lambda = (1 + mu) / (1 - mu)``).

For a *stable* ``F`` where these routes fail or lose accuracy (an
eigenvalue within rounding of ``-1`` makes ``(F + I)^{-1}`` undefined or
ruinous: residuals of 1e-4 to 0.9 on such closed loops), :class:`SmithSolver`
sums the series ``sum_k F^k W (F^k)^T`` by repeated squaring, with no
inverse; policy evaluation falls back to it.
"""

from __future__ import annotations

import functools

import numpy as np

from ._linalg import relative_residual, symmetrize

__all__ = ["SteinSolver", "SmithSolver", "solve_stein", "KRONECKER_MAX", "STEIN_REFINE",
           "SMITH_MAX_DOUBLINGS"]

#: Largest order solved through the Kronecker form (scipy's choice: n < 10).
KRONECKER_MAX = 9
#: Relative residual above which a solution is refined once.
STEIN_REFINE = 10.0 * float(np.finfo(float).eps)
#: Most squarings of :class:`SmithSolver` (``2^64`` terms of the series).
SMITH_MAX_DOUBLINGS = 64



@functools.cache
def _lapack():
    """scipy's LAPACK wrappers and ``schur``, imported on first use: importing
    scipy.linalg costs 0.3-1 s of start-up that ``lqverify solve`` (whose
    doubling solver needs only numpy) should not pay."""
    import scipy.linalg
    from scipy.linalg.lapack import get_lapack_funcs

    getrf, getrs, trsyl = get_lapack_funcs(("getrf", "getrs", "trsyl"), dtype=np.float64)
    return getrf, getrs, trsyl, scipy.linalg.schur


class SteinSolver:
    r"""Factor ``F`` once; solve ``X = F X F^T + W`` and ``X = F^T X F + W``.

    Parameters
    ----------
    F : ndarray, shape (n, n)
        No two eigenvalues with product 1; for ``n > KRONECKER_MAX`` also
        not ``-1`` as an eigenvalue.

    Raises
    ------
    numpy.linalg.LinAlgError
        The equation is singular for this ``F`` (an eigenvalue pair with
        product 1, or ``-1`` in the Cayley form).

    Examples
    --------
    >>> import numpy as np
    >>> F = np.array([[0.5, 1.0], [0.0, -0.3]])
    >>> s = SteinSolver(F)
    >>> X = s.solve(np.eye(2))
    >>> bool(np.allclose(X, F @ X @ F.T + np.eye(2)))
    True
    >>> Y = s.solve_transposed(np.eye(2))
    >>> bool(np.allclose(Y, F.T @ Y @ F + np.eye(2)))
    True
    """

    def __init__(self, F: np.ndarray) -> None:
        F = np.asarray(F, dtype=float)
        n = F.shape[0]
        self.F, self.n = F, n
        self.method = "kronecker" if n <= KRONECKER_MAX else "cayley-schur"
        self._eigenvalues: np.ndarray | None = None
        if n == 0:
            return
        _getrf, _, _, schur = _lapack()
        if self.method == "kronecker":
            lu, piv, info = _getrf(np.eye(n * n) - np.kron(F, F))
            if info != 0 or not np.all(np.isfinite(lu)):
                raise np.linalg.LinAlgError(
                    "the Stein equation is singular: two eigenvalues of F multiply to 1")
            self._lu, self._piv = lu, piv
        else:
            lu, piv, info = _getrf(F + np.eye(n))
            if info != 0:
                raise np.linalg.LinAlgError("F has the eigenvalue -1 (Cayley transform undefined)")
            self._lu, self._piv = lu, piv
            S = self._solve_plus(F - np.eye(n))
            T, U = schur(S, output="real", check_finite=False)
            self._T, self._U = T, U

    # -- the Cayley form ---------------------------------------------------

    def _solve_plus(self, M: np.ndarray, trans: int = 0) -> np.ndarray:
        """``(F + I)^{-1} M`` (``trans=1``: ``(F + I)^{-T} M``)."""
        x, info = _lapack()[1](self._lu, self._piv, M, trans=trans)
        return x

    def _cayley(self, W: np.ndarray, transposed: bool) -> np.ndarray:
        t = 1 if transposed else 0
        Y = self._solve_plus(W, trans=t)            # (F+I)^{-1} W
        C = -2.0 * self._solve_plus(Y.T, trans=t).T  # (F+I)^{-1} W (F+I)^{-T}
        U, T = self._U, self._T
        Ct = U.T @ C @ U
        Y, scale, info = _lapack()[2](T, T, Ct, trana="T" if transposed else "N",
                                tranb="N" if transposed else "T")
        if info < 0 or not np.all(np.isfinite(Y)):  # pragma: no cover - LAPACK argument error
            raise np.linalg.LinAlgError("trsyl failed on the Schur form of the Cayley transform")
        return U @ (Y / scale) @ U.T

    # -- public --------------------------------------------------------------

    def _solve(self, W: np.ndarray, transposed: bool) -> np.ndarray:
        if self.n == 0:
            return np.zeros((0, 0))
        if self.method == "kronecker":
            x, info = _lapack()[1](self._lu, self._piv, W.reshape(-1),
                                   trans=1 if transposed else 0)
            return x.reshape(W.shape)
        return self._cayley(W, transposed)

    def _refined(self, W: np.ndarray, transposed: bool) -> np.ndarray:
        W = np.asarray(W, dtype=float)
        X = symmetrize(self._solve(W, transposed))
        F = self.F.T if transposed else self.F
        FXF = F @ X @ F.T
        R = FXF + W - X
        if relative_residual(R, FXF, W, X) > STEIN_REFINE:
            X = X + symmetrize(self._solve(symmetrize(R), transposed))
        return symmetrize(X)

    def solve(self, W: np.ndarray) -> np.ndarray:
        """``X`` with ``X = F X F^T + W`` (``W`` symmetric), symmetrized.

        Parameters
        ----------
        W : ndarray, shape (n, n)
            The right-hand side, symmetric.

        Returns
        -------
        X : ndarray, shape (n, n)
            The symmetrized solution, refined once when its relative
            residual is above :data:`STEIN_REFINE`.
        """
        return self._refined(W, False)

    def solve_transposed(self, W: np.ndarray) -> np.ndarray:
        """``X`` with ``X = F^T X F + W`` (``W`` symmetric), symmetrized.

        Parameters
        ----------
        W : ndarray, shape (n, n)
            The right-hand side, symmetric.

        Returns
        -------
        X : ndarray, shape (n, n)
            The symmetrized solution, refined once when its relative
            residual is above :data:`STEIN_REFINE`.
        """
        return self._refined(W, True)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``F`` (from the Schur form of ``S`` when there is one)."""
        if self._eigenvalues is None:
            if self.method == "kronecker" or self.n == 0:
                self._eigenvalues = np.linalg.eigvals(self.F) if self.n else np.zeros(0)
            else:
                mu = _quasi_triangular_eigenvalues(self._T)
                self._eigenvalues = (1.0 + mu) / (1.0 - mu)
        return self._eigenvalues

    @property
    def spectral_radius(self) -> float:
        """``rho(F)``."""
        ev = self.eigenvalues
        return float(np.max(np.abs(ev))) if ev.size else 0.0


class SmithSolver(SteinSolver):
    r"""The Stein equations of a *stable* ``F`` by the squared Smith
    iteration: ``X = sum_k F^k W (F^k)^T`` summed by doubling,

    .. math:: X_{j+1} = X_j + F^{2^j} X_j (F^{2^j})^T, \qquad X_0 = W,

    with the powers ``F^{2^j}`` formed once (until they vanish to rounding)
    and reused for every right-hand side and for the transposed equation.
    The fallback of policy evaluation where the Kronecker or Cayley route
    fails or loses accuracy: an eigenvalue of ``F`` at or within rounding of
    ``-1`` (the Cayley transform is undefined or ill-conditioned there) or a
    badly conditioned ``F``.  No inverse is taken; about ``log2(1 / (1 -
    rho(F)))`` squarings.

    Parameters
    ----------
    F : ndarray, shape (n, n)
        Stable (``rho(F) < 1``).

    Raises
    ------
    numpy.linalg.LinAlgError
        The powers of ``F`` do not vanish within :data:`SMITH_MAX_DOUBLINGS`
        squarings (``F`` is not stable, or too close to the unit circle).

    Examples
    --------
    >>> import numpy as np
    >>> F = np.array([[-1.0 + 1e-13, 1.0], [0.0, 0.5]])
    >>> s = SmithSolver(F)
    >>> X = s.solve(np.eye(2))
    >>> bool(np.allclose(X, F @ X @ F.T + np.eye(2), rtol=1e-9, atol=0))
    True
    """

    def __init__(self, F: np.ndarray) -> None:
        F = np.asarray(F, dtype=float)
        n = F.shape[0]
        self.F, self.n, self.method = F, n, "smith"
        self._eigenvalues = None
        powers, G = [], F
        eps = float(np.finfo(float).eps)
        for _ in range(SMITH_MAX_DOUBLINGS):
            if not np.all(np.isfinite(G)):
                break
            powers.append(G)
            if np.linalg.norm(G, 1) <= eps * 1e-3:
                self._powers = powers
                return
            G = G @ G
        raise np.linalg.LinAlgError(
            f"the powers of F do not vanish in {SMITH_MAX_DOUBLINGS} squarings: F is not "
            "stable (or too close to the unit circle for the Smith iteration)")

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``F``."""
        if self._eigenvalues is None:
            self._eigenvalues = np.linalg.eigvals(self.F) if self.n else np.zeros(0)
        return self._eigenvalues

    def _solve(self, W: np.ndarray, transposed: bool) -> np.ndarray:
        X = np.array(W, dtype=float)
        for G in self._powers:
            X = X + (G.T @ X @ G if transposed else G @ X @ G.T)
        return X


def _quasi_triangular_eigenvalues(T: np.ndarray) -> np.ndarray:
    """Eigenvalues of a real Schur form: its 1x1 diagonal entries and the
    complex pairs of its 2x2 blocks (nonzero subdiagonal entries)."""
    mu = np.diag(T).astype(complex)
    sub = np.flatnonzero(np.diag(T, -1))
    if sub.size:
        a, dd = T[sub, sub], T[sub + 1, sub + 1]
        bc = T[sub, sub + 1] * T[sub + 1, sub]
        mean, disc = (a + dd) / 2.0, ((a - dd) / 2.0) ** 2 + bc
        root = np.sqrt(disc.astype(complex))
        mu[sub], mu[sub + 1] = mean + root, mean - root
    return mu


def solve_stein(F: np.ndarray, W: np.ndarray) -> np.ndarray:
    r"""Solve the Stein (discrete Lyapunov) equation :math:`X = F X F^T + W`.

    To solve with the same ``F`` more than once (or the transposed
    equation), build one :class:`SteinSolver` instead.

    Parameters
    ----------
    F : ndarray, shape (n, n)
        No two eigenvalues with product 1; for ``n > KRONECKER_MAX`` also
        not ``-1`` as an eigenvalue (see :class:`SteinSolver`).
    W : ndarray, shape (n, n)
        The right-hand side, symmetric.

    Returns
    -------
    X : ndarray, shape (n, n)
        The solution, symmetrized and refined once when its relative
        residual is above :data:`STEIN_REFINE`.

    Raises
    ------
    numpy.linalg.LinAlgError
        The equation is singular for this ``F``.
    """
    return SteinSolver(F).solve(W)
