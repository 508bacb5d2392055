"""Convergence plots of policy-optimization runs (the paper's figure panels).

Every function writes a PNG and returns its path; matplotlib runs with the
non-interactive Agg backend, so no display is needed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .algorithms.records import RunResult  # noqa: E402

if TYPE_CHECKING:
    from .game import ZeroSumLQGame
    from .robust import AttenuationResult

__all__ = ["plot_runs", "plot_costs", "sweep_plot", "UPDATE_LABELS", "METHOD_LABELS"]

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


def sweep_plot(game: ZeroSumLQGame, result: AttenuationResult, path: str | os.PathLike[str],
               *, n: int = 60) -> Path:
    """The Assumption 1 margins and the value against ``gamma`` around the
    bracket, with ``gamma_lo`` and ``gamma_hi`` marked.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    result : AttenuationResult
        From :func:`lqverify.robust.attenuation`.
    path : str or os.PathLike
        The figure (PNG, PDF, SVG ...).
    n : int, default 60
        Points of the sweep (keyword-only).

    Returns
    -------
    pathlib.Path
    """
    from .errors import LQVerifyError
    from .riccati import solve_gare
    from .robust import _bracket_text

    g0 = result.gamma_hi
    gammas = g0 * np.logspace(-0.6, 0.6, n)
    rows = []
    for g in gammas:
        try:
            s = solve_gare(game.replace(Rv=g * g * game.Rv))
            a = s.assumption
            rows.append((g, a.Rv_minus_CtPC_min_eig, a.P_min_eig, 1 - a.spectral_radius,
                         s.value if s.status == "solved" else np.nan))
        except LQVerifyError:
            rows.append((g, np.nan, np.nan, np.nan, np.nan))
    r = np.array(rows)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for k, lab in ((1, r"$\lambda_{\min}(R^v - C^T P^* C)$"), (2, r"$\lambda_{\min}(P^*)$"),
                   (3, r"$1 - \rho(A - BK^* - CL^*)$")):
        ax1.plot(r[:, 0], r[:, k], marker=".", label=lab)
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set_yscale("symlog", linthresh=1e-3)
    ax1.set_ylabel("Assumption 1 (i) margins")
    ax1.legend(fontsize=8)
    ax2.plot(r[:, 0], r[:, 4], marker=".", color="tab:green")
    ax2.set_ylabel(r"value tr$(P^*\Sigma_0)$")
    ax2.set_xscale("log")
    ax2.set_xlabel(r"$\gamma$  ($R^v = \gamma^2 R^v_0$)")
    for ax in (ax1, ax2):
        if result.gamma_lo > 0:
            ax.axvline(result.gamma_lo, color="tab:red", ls="--", lw=1,
                       label=r"$\gamma_{lo}$" if ax is ax2 else None)
        ax.axvline(result.gamma_hi, color="tab:blue", ls=":", lw=1,
                   label=r"$\gamma_{hi}$" if ax is ax2 else None)
    ax2.legend(fontsize=8)
    ax1.set_title(f"{game.name or 'game'}: gamma* in {_bracket_text(result.gamma_lo, result.gamma_hi)}"
                  f" (relative width {result.residual:.2g})")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
