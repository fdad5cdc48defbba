"""The figure of a Pareto trace: the best objective against one required margin."""

from __future__ import annotations

import numpy as np

from .figures import new_figure


def pareto_figure(limit: str, unit: str, margins, objectives, objective_label: str, title: str | None = None,
                  ax=None):
    """Best objective (None: no feasible design) against the margin on ``limit``; returns the figure."""
    if ax is None:
        _, ax = new_figure((7.2, 5.0))
    x = np.asarray(margins, float)
    y = np.array([np.nan if v is None else v for v in objectives], float)
    ok = np.isfinite(y)
    scale = 1e3 if unit == "Pa" else 1.0
    xlabel = f"required {limit} margin" + (" [kPa]" if unit == "Pa" else " (ratio)")
    ax.plot(x[ok] / scale, y[ok], "o-", color="tab:blue", label="best within the limits")
    if (~ok).any():
        ax.plot(x[~ok] / scale, np.zeros((~ok).sum()), "x", color="tab:red", markersize=9, label="infeasible")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(objective_label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=9)
    if title:
        ax.set_title(title)
    return ax.figure
