"""Figures of ``deg uq``: the harvest's histogram and the Sobol indices."""

from __future__ import annotations

import numpy as np


def harvest_histogram(result, title: str):
    """The harvest of the valid samples: within limits and violating stacked, the nominal design marked,
    the share within limits in the legend."""
    from .figures import new_figure

    fig, ax = new_figure()
    h = result.columns["energy_J.harvested"]
    ok = result.columns["within_limits"].astype(bool)
    finite = np.isfinite(h)
    bins = np.histogram_bin_edges(h[finite], bins=min(60, max(10, int(np.sqrt(finite.sum())))))
    share = 100.0 * result.probability_within_limits
    ax.hist([h[finite & ok], h[finite & ~ok]], bins=bins, stacked=True, color=["tab:green", "tab:red"],
            label=[f"within limits ({share:.1f} %)", f"violating ({100 - share:.1f} %)"])
    nominal = result.nominal["energy_J.harvested"]
    ax.axvline(nominal, color="k", lw=1.5, ls="--", label=f"the design itself ({nominal:.4g} J)")
    ax.set_xlabel("harvested energy per cycle [J]")
    ax.set_ylabel("samples")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def sensitivity_bars(result, title: str):
    """First-order and total Sobol indices of the harvest and of staying within limits, per input, with
    their 95 % intervals."""
    from .figures import new_figure

    fig, axes = new_figure(ncols=2, figsize=(10.5, 4.2))
    paths = result.factors
    y = np.arange(len(paths))
    for ax, (name, label) in zip(axes, (("harvested_J", "the harvest"), ("within_limits", "staying within limits"))):
        s = result.sensitivity[name]
        for k, (attr, interval, colour, off) in enumerate((("first_order", "first_order_interval", "tab:blue", -0.2),
                                                           ("total", "total_interval", "tab:orange", 0.2))):
            v = np.array([getattr(s, attr)[p] for p in paths])
            lo = np.array([getattr(s, interval)[p][0] for p in paths])
            hi = np.array([getattr(s, interval)[p][1] for p in paths])
            err = np.clip(np.vstack([v - lo, hi - v]), 0.0, None)
            ax.barh(y + off, np.nan_to_num(v), height=0.4, color=colour, xerr=np.nan_to_num(err), capsize=2,
                    label="first order" if k == 0 else "total")
        ax.set_yticks(y, paths if ax is axes[0] else [""] * len(paths), fontsize=8)
        ax.set_xlim(0.0, 1.05)
        ax.set_xlabel(f"Sobol index of {label}")
        ax.invert_yaxis()
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    return fig
