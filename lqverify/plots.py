"""Convergence plots of policy-optimization runs (the paper's figure panels).

Every function writes a PNG and returns its path; matplotlib runs with the
non-interactive Agg backend, so no display is needed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .algorithms.records import RunResult  # noqa: E402

__all__ = ["plot_runs", "plot_costs", "UPDATE_LABELS", "METHOD_LABELS"]

UPDATE_LABELS = {"pg": "policy gradient", "npg": "natural PG", "gn": "Gauss-Newton"}
METHOD_LABELS = {"nested": "nested-gradient (NG)", "alternating": "alternating-gradient (AG)",
                 "gda": "gradient-descent-ascent (GDA)"}
_STYLE = {"pg": dict(color="tab:blue", ls="-"), "npg": dict(color="tab:orange", ls="--"),
          "gn": dict(color="tab:green", ls="-.")}


def _x(run: RunResult) -> np.ndarray:
    return np.arange(1, len(run.history) + 1)


def _label(run: RunResult) -> str:
    return f"{UPDATE_LABELS.get(run.update, run.update)} ({run.iterations} it.)"


def _cost_panel(ax, runs: Sequence[RunResult], value: float | None, ylabel: str) -> None:
    for r in runs:
        ax.plot(_x(r), r.history.cost, label=_label(r), lw=1.8, **_STYLE.get(r.update, {}))
    if value is not None:
        ax.axhline(value, color="black", lw=0.9, ls=":", label=r"$\mathcal{C}(K^*,L^*)$")
    ax.set_xscale("log")
    ax.set_xlabel("iteration t + 1 (log scale)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def plot_runs(runs: Sequence[RunResult], path: str | os.PathLike[str], *, title: str,
              value: float | None = None, cost_label: str = r"$\mathcal{C}(K(L_t),L_t)$") -> Path:
    """Three panels, as in the paper's Figure 1 and Appendix C figures:
    (a) the cost, (b) the gradient-mapping norm squared (log scale),
    (c) ``lambda_min(Q - L_t^T Rv L_t)``.

    Parameters
    ----------
    runs : sequence of RunResult
        The runs drawn, one curve each (styled by their ``update``).
    path : str or os.PathLike
        The PNG file written (overwritten if it exists).
    title : str
        The figure title (keyword-only, required).
    value : float or None, default None
        The value of the game, drawn as a dotted line in panel (a);
        ``None`` draws none.
    cost_label : str, default ``C(K(L_t), L_t)`` in LaTeX
        The y-axis label of panel (a) (matplotlib mathtext).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    _cost_panel(axes[0], runs, value, cost_label)
    axes[0].set_title("(a) cost")
    for r in runs:
        g = np.asarray(r.history.grad_mapping_sq, dtype=float)
        g = np.where(g > 0, g, np.nan)  # exact zeros cannot be drawn on a log axis
        axes[1].plot(_x(r), g, label=_label(r), lw=1.8, **_STYLE.get(r.update, {}))
        axes[2].plot(_x(r), r.history.lambda_min_QL, label=_label(r), lw=1.8,
                     **_STYLE.get(r.update, {}))
    axes[1].set_yscale("log")
    axes[1].set_title("(b) gradient-mapping norm squared")
    axes[1].set_ylabel(r"$\|G_{L_t}\|_F^2$")
    axes[2].axhline(0.0, color="black", lw=0.9, ls=":")
    axes[2].set_title(r"(c) $\lambda_{\min}(Q - L_t^\top R^v L_t)$")
    axes[2].set_ylabel(r"$\lambda_{\min}(\tilde Q_{L_t})$")
    for ax in axes[1:]:
        ax.set_xscale("log")
        ax.set_xlabel("iteration t + 1 (log scale)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_costs(groups: Sequence[tuple[str, Sequence[RunResult]]], path: str | os.PathLike[str], *,
               title: str, value: float | None = None) -> Path:
    """One cost panel per group (the paper's Figure 2: NG, AG, GDA on Case 2).

    Parameters
    ----------
    groups : sequence of (str, sequence of RunResult)
        ``(name, runs)`` per panel (only the first eight are drawn); the
        y-axis label is ``C(K(L_t), L_t)`` when the group's first run is
        nested and ``C(K_t, L_t)`` otherwise.
    path : str or os.PathLike
        The PNG file written (overwritten if it exists).
    title : str
        The figure title (keyword-only, required).
    value : float or None, default None
        The value of the game, drawn as a dotted line in every panel;
        ``None`` draws none.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 4.2),
                             constrained_layout=True, squeeze=False)
    for ax, (name, runs), letter in zip(axes[0], groups, "abcdefgh", strict=False):
        method = runs[0].method if runs else ""
        ylabel = r"$\mathcal{C}(K(L_t),L_t)$" if method == "nested" else r"$\mathcal{C}(K_t,L_t)$"
        _cost_panel(ax, runs, value, ylabel)
        ax.set_title(f"({letter}) {name}")
    fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
