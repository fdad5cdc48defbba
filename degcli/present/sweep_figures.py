"""Figures of a sweep: harvest vs one parameter (with margins), or a 2-D harvest map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.legs import EVENT_NAMES, event_names
from .figures import _pyplot, save_figure

EVENT_COLOURS = {"tension": "tab:blue", "breakdown": "tab:red", "output_voltage": "tab:purple",
                 "relaxed": "tab:green"}


def _label(axis) -> str:
    return f"{axis.path} [{axis.unit}]" if axis.unit else axis.path


def sweep_1d_figure(axis, points, best, title):
    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7.2, 6.4), sharex=True, layout="constrained",
                                  gridspec_kw={"height_ratios": [3, 2]})
    x = points[axis.path]
    h = points["harvested_J"]
    ok = points["within_limits"]
    ax.plot(x, h, color="0.7", linewidth=1, zorder=1)
    for k, name in enumerate(EVENT_NAMES):
        code = -1 if name == "relaxed" else k
        sel = (points["event"] == code) & ok
        if sel.any():
            ax.scatter(x[sel], h[sel], s=12, color=EVENT_COLOURS[name], label=f"d' by {name}", zorder=2)
    bad = ~ok
    if bad.any():
        ax.scatter(x[bad], h[bad], s=22, marker="x", color="black", label="infeasible (c beyond a limit)", zorder=3)
    if best is not None:
        ax.scatter([x[best]], [h[best]], s=160, marker="*", color="gold", edgecolor="black", zorder=4,
                   label=f"best: {h[best]:.4g} J")
    ax.set_ylabel("harvested energy per cycle [J]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")

    ax2.plot(x, points["breakdown_margin"], color="red", linestyle=":", linewidth=2, label="breakdown margin at c, E_B/(S E)")
    ax2.axhline(1.0, color="red", linewidth=0.8, alpha=0.5)
    ax2.set_ylabel("breakdown margin at c [-]")
    ax2.set_yscale("log")
    ax3 = ax2.twinx()
    ax3.plot(x, points["tension_margin_Pa"] / 1e3, color="0.3", linestyle="--", label="tension margin at c, s - s_min")
    ax3.axhline(0.0, color="0.3", linewidth=0.8, alpha=0.5)
    ax3.set_ylabel("tension margin at c [kPa]")
    lines = ax2.get_lines()[:1] + ax3.get_lines()[:1]
    ax2.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="best")
    ax2.set_xlabel(_label(axis))
    ax2.grid(True, alpha=0.3)
    if axis.log:
        ax2.set_xscale("log")
    return fig


def sweep_2d_figure(axes, points, best, title):
    plt = _pyplot()
    a1, a2 = axes
    shape = (a1.values.size, a2.values.size)
    h = points["harvested_J"].reshape(shape)
    ok = points["within_limits"].reshape(shape)
    ev = points["event"].reshape(shape).astype(float)
    fig, ax = plt.subplots(figsize=(7.6, 5.8), layout="constrained")
    X, Y = a1.values, a2.values
    masked = np.ma.masked_where(~ok, h)
    mesh = ax.pcolormesh(X, Y, masked.T, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="harvested energy per cycle [J]")
    if (~ok).any():
        ax.contourf(X, Y, (~ok).T.astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(X, Y, (~ok).T.astype(float), levels=[0.5], colors="black", linewidths=1.2)
        ax.plot([], [], color="black", label="edge of the feasible designs (hatched: c beyond a limit)")
    present = [c for c in np.unique(ev[ok])]
    if len(present) > 1:
        for code in present:  # one indicator contour per event: shared edges coincide
            inside = np.where(ok, ev == code, np.nan).astype(float)
            ax.contour(X, Y, inside.T, levels=[0.5], colors="white", linewidths=1.2, linestyles="--")
            i, j = np.nonzero((ev == code) & ok)
            name = event_names(code)
            ax.text(np.median(X[i]), np.median(Y[j]), f"d' by {name}", color="white", fontsize=9,
                    ha="center", va="center", fontweight="bold")
        ax.plot([], [], color="white", linestyle="--", label="boundary between d' events")
    if best is not None:
        i, j = np.unravel_index(best, shape)
        ax.scatter([X[i]], [Y[j]], s=200, marker="*", color="gold", edgecolor="black", zorder=5,
                   label=f"best: {h[i, j]:.4g} J")
    ax.set_xlabel(_label(a1))
    ax.set_ylabel(_label(a2))
    if a1.log:
        ax.set_xscale("log")
    if a2.log:
        ax.set_yscale("log")
    ax.set_title(title)
    leg = ax.legend(fontsize=8, loc="upper left", framealpha=0.85)
    leg.get_frame().set_facecolor("0.9")
    return fig


def save_sweep_figure(axes, points, best, config_name, out_dir, fmt="png") -> Path:
    title = f"{config_name}: sweep of {' and '.join(a.path for a in axes)}"
    if len(axes) == 1:
        fig = sweep_1d_figure(axes[0], points, best, title)
    else:
        fig = sweep_2d_figure(axes, points, best, title)
    stem = "sweep_" + "_".join(a.path.replace(".", "-") for a in axes)
    return save_figure(fig, Path(out_dir) / f"{stem}.{fmt}")
