"""Run records: the per-iteration history and the result of a run."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["History", "RunResult", "HISTORY_FIELDS"]

#: The per-iteration quantities every run records (what the paper plots).
HISTORY_FIELDS = (
    "cost",               # C(K(L_t), L_t) (nested) or C(K_t, L_t) (AG, GDA)
    "grad_mapping_sq",    # ||(L_{t+1} - L_t) / (2 eta)||_F^2 (equ:def_check_G for the update used)
    "nested_grad_sq",     # ||grad_L C~(L_t)||_F^2 (nested) or ||grad_L C(K_t, L_t)||_F^2
    "grad_K_sq",          # ||grad_K C(K_t, L_t)||_F^2 (0 for an exact inner solve)
    "lambda_min_QL",      # lambda_min(Q - L_t^T Rv L_t)
    "projection_active",  # whether the projection moved L
    "inner_iterations",   # inner-loop iterations spent at step t
    "eta",                # the step size used at step t (changes only with backtracking)
    "elapsed",            # seconds since the start of the run
)


@dataclass
class History:
    """Per-iteration lists, appended by the algorithms (one entry per outer
    iteration ``t = 0, 1, ...``; entry ``t`` describes the iterate ``L_t``
    and the step taken from it).

    Attributes
    ----------
    cost : list of float
        ``C(K(L_t), L_t)`` (nested) or ``C(K_t, L_t)`` (AG, GDA).
    grad_mapping_sq : list of float
        ``||(L_{t+1} - L_t) / (2 eta)||_F^2`` (``equ:def_check_G`` for the
        update used).
    nested_grad_sq : list of float
        ``||grad_L C~(L_t)||_F^2`` (nested) or ``||grad_L C(K_t, L_t)||_F^2``.
    grad_K_sq : list of float
        ``||grad_K C(K_t, L_t)||_F^2`` (0 for an exact inner solve).
    lambda_min_QL : list of float
        ``lambda_min(Q - L_t^T Rv L_t)``.
    projection_active : list of bool
        Whether the projection moved ``L``.
    inner_iterations : list of int
        Inner-loop iterations spent at step ``t``.
    eta : list of float
        The step size used at step ``t`` (changes only with backtracking).
    elapsed : list of float
        Seconds since the start of the run.
    """

    cost: list[float] = field(default_factory=list)
    grad_mapping_sq: list[float] = field(default_factory=list)
    nested_grad_sq: list[float] = field(default_factory=list)
    grad_K_sq: list[float] = field(default_factory=list)
    lambda_min_QL: list[float] = field(default_factory=list)
    projection_active: list[bool] = field(default_factory=list)
    inner_iterations: list[int] = field(default_factory=list)
    eta: list[float] = field(default_factory=list)
    elapsed: list[float] = field(default_factory=list)

    def append(self, **row: Any) -> None:
        """Append one iteration; every field must be given.

        Parameters
        ----------
        **row
            One value per name of :data:`HISTORY_FIELDS` (extra keys are
            ignored).

        Raises
        ------
        TypeError
            A field of :data:`HISTORY_FIELDS` is missing.
        """
        missing = set(HISTORY_FIELDS) - set(row)
        if missing:
            raise TypeError(f"history row is missing {sorted(missing)}")
        for key in HISTORY_FIELDS:
            getattr(self, key).append(row[key])

    def __len__(self) -> int:
        return len(self.cost)

    def as_dict(self) -> dict[str, list]:
        """JSON-ready lists.

        Returns
        -------
        dict of str to list
            One list per name of :data:`HISTORY_FIELDS`, with numpy scalars
            converted to Python numbers.
        """
        return {k: [v.item() if isinstance(v, np.generic) else v for v in getattr(self, k)]
                for k in HISTORY_FIELDS}


@dataclass(frozen=True, eq=False)
class RunResult:
    """The result of one policy-optimization run.

    Attributes
    ----------
    method : str
        ``"nested"``, ``"alternating"`` or ``"gda"``.
    update : str
        ``"pg"``, ``"npg"`` or ``"gn"``.
    converged : bool
        The stopping tolerance was met.
    status : str
        ``"converged"``, ``"max_iterations"``, ``"left_stabilizing_set"``
        (AG/GDA: a pair with ``rho >= 1``), ``"inner_problem_failed"``
        (nested: no stabilizing inner solution at the new ``L``),
        ``"diverged"`` (non-finite numbers), or ``"inner_not_converged"``.
    message : str
        A sentence explaining the status, naming the iteration.
    iterations : int
        Outer iterations taken.
    K, L : ndarray
        The final iterate (the last good one if the run failed).
    cost : float
        ``C(K, L)`` at the final iterate.
    residual : float
        Relative stationarity of the final iterate: ``||F|| / (||(-Rv +
        C^T P C) L|| + ||C^T P (A - B K)||)`` (and the same for ``E``,
        whichever is larger).
    distance_K, distance_L : float or None
        ``||K - K*||_F``, ``||L - L*||_F`` when the game has a solution.
    relative_cost_error : float or None
        ``|C(K, L) - C(K*, L*)| / |C(K*, L*)|``.
    failed_at : dict or None
        For a failed run: the iterate ``{"K", "L"}`` that left the set.
    history : History
        The per-iteration record.
    options : dict
        Every option the run used (step sizes, tolerances, seed, ...).
    elapsed : float
        Seconds.
    warnings : tuple of str
        Numerical warnings met during the run (one line per distinct
        message, with its count); empty normally.
    """

    method: str
    update: str
    converged: bool
    status: str
    message: str
    iterations: int
    K: np.ndarray
    L: np.ndarray
    cost: float
    residual: float
    distance_K: float | None
    distance_L: float | None
    relative_cost_error: float | None
    failed_at: dict[str, Any] | None
    history: History
    options: dict[str, Any]
    elapsed: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: the result, its options and its history.

        Returns
        -------
        dict
            Every attribute, with arrays as nested lists and ``history`` as
            :meth:`History.as_dict`.
        """
        return {
            "method": self.method,
            "update": self.update,
            "converged": self.converged,
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
            "K": self.K.tolist(),
            "L": self.L.tolist(),
            "cost": self.cost,
            "residual": self.residual,
            "distance_K": self.distance_K,
            "distance_L": self.distance_L,
            "relative_cost_error": self.relative_cost_error,
            "failed_at": None if self.failed_at is None else {
                k: np.asarray(v).tolist() for k, v in self.failed_at.items()
            },
            "options": self.options,
            "elapsed": self.elapsed,
            "warnings": list(self.warnings),
            "history": self.history.as_dict(),
        }
