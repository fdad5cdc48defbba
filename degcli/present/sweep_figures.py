"""Figures of a sweep: harvest vs one parameter (with margins), or a 2-D harvest map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import new_figure, save_figure, stacked_figure
from .report import event_label

EVENT_COLOURS = {"tension": "tab:blue", "breakdown": "tab:red", "output_voltage": "tab:purple",
                 "relaxed": "tab:green"}


def _label(axis) -> str:
    return f"{axis.path} [{axis.unit}]" if axis.unit else axis.path


def sweep_1d(axis, points, best, title=None, event_column=None, axes=None):
    """Harvest against one swept parameter (coloured by the shape's event, designs beyond a limit
    crossed), with the margins at the loaded state below when the shape reports them.

    axes: two matplotlib axes (harvest, margins) or None for a new figure. Returns the figure.
    """
    if axes is None:
        fig, (ax, ax2) = stacked_figure(2, (7.2, 6.4), (3, 2))
    else:
        ax, ax2 = axes
        fig = ax.figure
    x = points[axis.path]
    h = points["energy_J.harvested"]
    ok = points["within_limits"]
    ax.plot(x, h, color="0.7", linewidth=1, zorder=1)
    if event_column in points:
        for name, colour in EVENT_COLOURS.items():
            sel = (points[event_column] == name) & ok
            if sel.any():
                ax.scatter(x[sel], h[sel], s=12, color=colour, label=f"{event_label(event_column)} {name}", zorder=2)
    else:
        ax.scatter(x[ok], h[ok], s=12, color="tab:blue", label="within limits", zorder=2)
    bad = ~ok
    if bad.any():
        ax.scatter(x[bad], h[bad], s=22, marker="x", color="black", label="beyond a limit", zorder=3)
    if best is not None:
        ax.scatter([x[best]], [h[best]], s=160, marker="*", color="gold", edgecolor="black", zorder=4,
                   label=f"best: {h[best]:.4g} J")
    ax.set_ylabel("harvested energy per cycle [J]")
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax2.set_xlabel(_label(axis))
    ax2.grid(True, alpha=0.3)
    if axis.log:
        ax2.set_xscale("log")
    if "states.c.breakdown_margin" not in points:
        return fig
    ax2.plot(x, points["states.c.breakdown_margin"], color="red", linestyle=":", linewidth=2, label="breakdown margin at c, E_B/(S E)")
    ax2.axhline(1.0, color="red", linewidth=0.8, alpha=0.5)
    ax2.set_ylabel("breakdown margin at c [-]")
    ax2.set_yscale("log")
    ax3 = ax2.twinx()
    t = points["states.c.tension_margin_Pa"] / 1e3
    ax3.plot(x, t, color="0.3", linestyle="--", label="tension margin at c, s - s_min")
    ax3.axhline(0.0, color="0.3", linewidth=0.8, alpha=0.5)
    finite = t[np.isfinite(t)]
    if finite.size and np.max(np.abs(finite)) < 1e-9:  # c on the tension boundary (rounding noise): show 0
        ax3.set_ylim(-1.0, 1.0)
    ax3.set_ylabel("tension margin at c [kPa]")
    lines = ax2.get_lines()[:1] + ax3.get_lines()[:1]
    ax2.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="best")
    return fig


def sweep_2d(axes, points, best, title=None, event_column=None, ax=None):
    """A harvest map over two swept parameters: designs beyond a limit hatched, the shape's event
    regions outlined, the best design starred. Returns the figure."""
    a1, a2 = axes
    shape = (a1.values.size, a2.values.size)
    h = np.asarray(points["energy_J.harvested"], float).reshape(shape)
    ok = points["within_limits"].reshape(shape)
    if event_column in points:
        names = np.asarray(points[event_column]).reshape(shape)
        kinds = sorted(set(names[ok].tolist()))
        ev = np.vectorize(lambda v: kinds.index(v) if v in kinds else -1, otypes=[float])(names)
    else:
        kinds, ev = [], np.zeros(shape)
    if ax is None:
        fig, ax = new_figure((7.6, 5.8))
    fig = ax.figure
    X, Y = a1.values, a2.values
    masked = np.ma.masked_where(~ok, h)
    mesh = ax.pcolormesh(X, Y, masked.T, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="harvested energy per cycle [J]")
    if (~ok).any():
        ax.contourf(X, Y, (~ok).T.astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(X, Y, (~ok).T.astype(float), levels=[0.5], colors="black", linewidths=1.2)
        ax.plot([], [], color="black", label="edge of the designs within limits (hatched: beyond a limit)")
    if len(kinds) > 1:
        for code, name in enumerate(kinds):  # one indicator contour per event: shared edges coincide
            inside = np.where(ok, ev == code, np.nan).astype(float)
            ax.contour(X, Y, inside.T, levels=[0.5], colors="white", linewidths=1.2, linestyles="--")
            i, j = np.nonzero((ev == code) & ok)
            ax.text(np.median(X[i]), np.median(Y[j]), f"{event_label(event_column)} {name}", color="white",
                    fontsize=9, ha="center", va="center", fontweight="bold")
        ax.plot([], [], color="white", linestyle="--", label="boundary between events")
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
    if title:
        ax.set_title(title)
    leg = ax.legend(fontsize=8, loc="upper left", framealpha=0.85)
    leg.get_frame().set_facecolor("0.9")
    return fig


def sweep_rate_1d(axis, points, title=None, axes=None):
    """A sweep of cycles run in time against one parameter (typically the frequency): energy per cycle,
    average power and efficiency, the best-power design marked, designs beyond a limit crossed.

    axes: three matplotlib axes, or None for a new figure. Returns the figure."""
    if axes is None:
        axes = stacked_figure(3, (7.2, 8.0))[1]
    fig = axes[0].figure
    x = points[axis.path]
    ok = points["within_limits"]
    from ..sweeps import best_index

    best = best_index(points, "power_W")
    rows = (("energy_J.harvested", 1e3, "harvested per cycle [mJ]", "tab:blue"),
            ("power_W", 1e3, "average power [mW]", "tab:green"),
            ("efficiency", 1.0, "efficiency [-]", "tab:orange"))
    for ax, (key, scale, label, colour) in zip(axes, rows):
        y = points[key] * scale
        ax.plot(x, y, color=colour, linewidth=1.8, label="within limits" if ok.all() else "cycle")
        if (~ok).any():
            ax.scatter(x[~ok], y[~ok], s=14, marker="x", color="black", label="beyond a limit", zorder=3)
        if best is not None:
            ax.axvline(x[best], color="gold", linewidth=1.2, zorder=0)
            ax.scatter([x[best]], [y[best]], s=150, marker="*", color="gold", edgecolor="black", zorder=4)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    if best is not None:
        unit = f" {axis.unit}" if axis.unit else ""
        axes[1].scatter([], [], s=150, marker="*", color="gold", edgecolor="black",
                        label=f"best power: {points['power_W'][best] * 1e3:.4g} mW at {x[best]:.4g}{unit}")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    if axis.log:
        axes[-1].set_xscale("log")
    axes[-1].set_xlabel(_label(axis))
    if title:
        axes[0].set_title(title)
    return fig


def save_sweep_figure(axes, points, best, config_name, out_dir, fmt="png", event_column=None) -> Path:
    title = f"{config_name}: sweep of {' and '.join(a.path for a in axes)}"
    if len(axes) == 1 and "power_W" in points:
        fig = sweep_rate_1d(axes[0], points, title)
    elif len(axes) == 1:
        fig = sweep_1d(axes[0], points, best, title, event_column)
    else:
        fig = sweep_2d(axes, points, best, title, event_column)
    stem = "sweep_" + "_".join(a.path.replace(".", "-") for a in axes)
    return save_figure(fig, Path(out_dir) / f"{stem}.{fmt}")
