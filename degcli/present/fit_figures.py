"""Figures of fits: data vs fitted curve, with the residuals below."""

from __future__ import annotations

import numpy as np

from .figures import _pyplot


def _two_panels(title, xlabel, ylabel, rlabel):
    plt = _pyplot()
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True, layout="constrained",
                                  gridspec_kw={"height_ratios": [3, 1.2]})
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    axr.set_xlabel(xlabel)
    axr.set_ylabel(rlabel)
    for a in (ax, axr):
        a.grid(True, alpha=0.3)
    axr.axhline(0.0, color="0.3", linewidth=0.8)
    return fig, ax, axr


def tensile_figure(fit, title):
    fig, ax, axr = _two_panels(title, "stretch $\\lambda$ [-]", "nominal stress [kPa]", "residual [kPa]")
    grid = np.linspace(min(1.0, fit.stretch.min()), fit.stretch.max(), 400)
    ax.plot(fit.stretch, fit.stress_Pa / 1e3, "o", color="black", markersize=4, label="data")
    ax.plot(grid, fit.predict(grid) / 1e3, color="tab:blue", linewidth=2,
            label=f"{fit.model} fit, R$^2$ = {fit.r2:.4f}")
    axr.plot(fit.stretch, (fit.stress_Pa - fit.predict(fit.stretch)) / 1e3, "o", color="tab:blue", markersize=4,
             label="data - fit")
    ax.legend(loc="upper left", fontsize=9)
    return fig


def breakdown_figure(fit, title):
    fig, ax, axr = _two_panels(title, "stretch $\\lambda$ [-]", "true breakdown field [MV/m]", "residual [MV/m]")
    grid = np.linspace(fit.stretch.min(), fit.stretch.max(), 400)
    ax.plot(fit.stretch, fit.field_V_per_m / 1e6, "o", color="black", markersize=4, label="data")
    ax.plot(grid, fit.predict(grid) / 1e6, color="red", linestyle=":", linewidth=2,
            label=f"polynomial fit, R$^2$ = {fit.r2:.4f}")
    axr.plot(fit.stretch, (fit.field_V_per_m - fit.predict(fit.stretch)) / 1e6, "o", color="red", markersize=4,
             label="data - fit")
    ax.legend(loc="upper left", fontsize=9)
    return fig


def permittivity_figure(fit, title):
    fig, ax, axr = _two_panels(title, "$\\lambda^4 A_0 / L_3$ [m]", "capacitance [pF]", "residual [pF]")
    x = fit.geometric_factor_m
    grid = np.linspace(0.0, x.max() * 1.05, 50)
    ax.plot(x, fit.capacitance_F * 1e12, "o", color="black", markersize=4, label="data")
    ax.plot(grid, fit.permittivity_F_per_m * grid * 1e12, color="tab:green", linewidth=2,
            label=f"C = eps x, eps_r = {fit.relative_permittivity:.4g}")
    axr.plot(x, (fit.capacitance_F - fit.permittivity_F_per_m * x) * 1e12, "o", color="tab:green", markersize=4,
             label="data - fit")
    ax.legend(loc="upper left", fontsize=9)
    return fig
