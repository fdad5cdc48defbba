"""Figures of a sweep: harvest vs one parameter (with margins), or a 2-D harvest map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import new_figure, save_figure, stacked_figure
from .report import event_label

EVENT_COLOURS = {"tension": "tab:blue", "breakdown": "tab:red", "output_voltage": "tab:purple",
                 "relaxed": "tab:green", "none": "0.4"}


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
        ax.scatter([X[i]], [Y[j]], s=200, marker="*", color="gold", edgecolor="black", zorder=5, clip_on=False,
                   label=f"best: {h[i, j]:.4g} J")
    ax.set_xlabel(_label(a1))
    ax.set_ylabel(_label(a2))
    if a1.log:
        ax.set_xscale("log")
    if a2.log:
        ax.set_yscale("log")
    if title:
        ax.set_title(title)
    # below the map, not over it: the hatched designs and the best one are near its edges
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3), fontsize=8)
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
    unit = f" {axis.unit}" if axis.unit else ""
    words = {"energy_J.harvested": ("most harvested", "mJ"), "power_W": ("best power", "mW"),
             "efficiency": ("most efficient", "")}
    for ax, (key, scale, label, colour) in zip(axes, rows):
        y = points[key] * scale
        ax.plot(x, y, color=colour, linewidth=1.8, label="within limits" if ok.all() else "cycle")
        if (~ok).any():
            ax.scatter(x[~ok], y[~ok], s=14, marker="x", color="black", label="beyond a limit", zorder=3)
        k = best_index(points, key) if key != "power_W" else best  # each panel's own best, within limits
        if k is not None:
            what, u = words[key]
            ax.axvline(x[k], color="gold", linewidth=1.2, zorder=0)
            ax.scatter([x[k]], [y[k]], s=150, marker="*", color="gold", edgecolor="black", zorder=4, clip_on=False,
                       label=f"{what}: {y[k]:.4g}{' ' + u if u else ''} at {x[k]:.4g}{unit}")
        positive = y[np.isfinite(y)]
        if axis.log and key == "power_W" and positive.size and np.all(positive > 0):
            ax.set_yscale("log")  # a power that grows with frequency: on a linear axis all below 1 Hz reads 0
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    if axis.log:
        axes[-1].set_xscale("log")
    axes[-1].set_xlabel(_label(axis))
    if title:
        axes[0].set_title(title)
    return fig


def sweep_scatter(axes, points, best, title=None, sampled: bool = False):
    """The harvest of every design against each swept (or sampled) input, one panel per input: designs
    within limits dotted, those beyond a limit crossed, the best starred. What a sample or a sweep of more
    than two parameters is drawn as. Returns the figure."""
    k = len(axes)
    fig, panels = new_figure((min(4.2 * k, 16.0), 4.2), ncols=k)
    panels = np.atleast_1d(panels)
    h = np.asarray(points["energy_J.harvested"], float)
    ok = np.asarray(points["within_limits"], bool)
    for ax, a in zip(panels, axes):
        x = np.asarray(points[a.path], float)
        ax.scatter(x[ok], h[ok], s=6, color="tab:blue", alpha=0.6, label="within limits")
        if (~ok).any():
            ax.scatter(x[~ok], h[~ok], s=8, marker="x", color="0.5", alpha=0.6, label="beyond a limit")
        if best is not None:
            ax.scatter([x[best]], [h[best]], s=180, marker="*", color="gold", edgecolor="black", zorder=5,
                       clip_on=False, label=f"best: {h[best]:.4g} J")
        if a.log:
            ax.set_xscale("log")
        ax.set_xlabel(_label(a))
        ax.grid(True, alpha=0.3)
    panels[0].set_ylabel("harvested energy per cycle [J]")
    handles, labels = panels[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    if title:
        fig.suptitle(title + (f" ({h.size} sampled designs)" if sampled else ""))
    return fig


def save_sweep_figure(result, out_dir, fmt="png") -> Path:
    """Save the figure of a :class:`~degcli.sweeping.SweepResult`: a map over one or two axes; a sample, or
    more axes: the harvest against each input."""
    axes, points, best, sampled = result.axes, result.columns, result.best, result.sampled
    event_column = result.event_column
    title = f"{result.design.name}: {'sample' if sampled else 'sweep'} of {' and '.join(a.path for a in axes)}"
    if sampled or len(axes) > 2:
        fig = sweep_scatter(axes, points, best, title, sampled)
    elif len(axes) == 1 and "power_W" in points:
        fig = sweep_rate_1d(axes[0], points, title)
    elif len(axes) == 1:
        fig = sweep_1d(axes[0], points, best, title, event_column)
    else:
        fig = sweep_2d(axes, points, best, title, event_column)
    stem = ("sample_" if sampled else "sweep_") + "_".join(a.path.replace(".", "-") for a in axes)
    return save_figure(fig, Path(out_dir) / f"{stem}.{fmt}")
