"""Figures: the cycle in the stress-stretch plane (the seed's Fig. 4) and the voltage-charge plane (Fig. 5).

matplotlib is imported here only, with the Agg backend; the limit curves are drawn by
one set of functions used by every figure that shows them.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..core import limits
from ..core.cycle import CycleResult, sample_legs
from ..core.membrane import Membrane

BREAKDOWN_STYLE = dict(color="red", linestyle=":", linewidth=2.0)
TENSION_STYLE = dict(color="0.35", linestyle="--", linewidth=1.2)
OUTPUT_STYLE = dict(color="tab:purple", linestyle="-.", linewidth=1.2)
EMI_STYLE = dict(color="tab:orange", linestyle="--", linewidth=1.2)
RUPTURE_STYLE = dict(color="tab:brown", linestyle=(0, (5, 2, 1, 2)), linewidth=1.4)
CYCLE_STYLE = dict(color="tab:blue", linewidth=2.2)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _scalar(membrane: Membrane, spec, i=0):
    """Design i of a batch, as a batch of one."""
    return membrane.take(np.array([i])), spec.take(np.array([i]))


# --- limit curves, shared by all figures ---------------------------------------------------


def limit_curves(membrane: Membrane, spec, lam) -> dict[str, np.ndarray]:
    """Boundary displacements D(lam) [C/m^2] of each limit on the stretches lam (one design)."""
    out = {
        limits.BREAKDOWN: np.sqrt(limits.breakdown_boundary_sq(membrane, lam, spec.breakdown_safety)),
        limits.TENSION: np.sqrt(np.maximum(limits.tension_boundary_sq(membrane, lam, spec.min_stress_Pa), 0.0)),
    }
    if not np.isnan(spec.phi_out_V).all():
        out[limits.OUTPUT_VOLTAGE] = membrane.displacement_at_voltage(lam, spec.phi_out_V)
    return out


def _safety_suffix(spec):
    s = float(np.ravel(spec.breakdown_safety)[0])
    return "" if s == 1 else f" / {s:g}"


def draw_limits_stress(ax, membrane: Membrane, spec, lam, instability=False, rupture=False):
    """Limit curves in the stress-stretch plane [kPa]: breakdown (red dotted, the seed's eq. 20),
    loss of tension, output voltage; optionally EMI (dashed) and the rupture stretch."""
    s_b = limits.breakdown_stress(membrane, lam, spec.breakdown_safety)
    ax.plot(lam, s_b / 1e3, label=f"breakdown, E = E_B{_safety_suffix(spec)}", **BREAKDOWN_STYLE)
    s_min = float(np.ravel(spec.min_stress_Pa)[0])
    ax.axhline(s_min / 1e3, label=f"loss of tension, s = {s_min / 1e3:g} kPa", **TENSION_STYLE)
    if not np.isnan(spec.phi_out_V).all():
        D = membrane.displacement_at_voltage(lam, spec.phi_out_V)
        ax.plot(lam, membrane.nominal_stress(lam, D) / 1e3, label="output voltage, phi = phi_out", **OUTPUT_STYLE)
    if instability:
        D = np.sqrt(np.maximum(limits.emi_boundary_sq(membrane, lam), 0.0))
        ax.plot(lam, membrane.nominal_stress(lam, D) / 1e3, label="instability (EMI), voltage control", **EMI_STYLE)
    lam_r = float(np.ravel(membrane.rupture_stretch)[0])
    if rupture and np.isfinite(lam_r):
        ax.axvline(lam_r, label=f"rupture, stretch {lam_r:g}", **RUPTURE_STYLE)


def draw_limits_voltage(ax, membrane: Membrane, spec, lam, instability=False, rupture=False):
    """The same limits mapped into the voltage-charge plane [uC, kV]."""
    styles = {limits.BREAKDOWN: (BREAKDOWN_STYLE, f"breakdown, E = E_B{_safety_suffix(spec)}"),
              limits.TENSION: (TENSION_STYLE, "loss of tension")}
    curves = limit_curves(membrane, spec, lam)
    if instability:
        curves[limits.INSTABILITY] = np.sqrt(np.maximum(limits.emi_boundary_sq(membrane, lam), 0.0))
        styles[limits.INSTABILITY] = (EMI_STYLE, "instability (EMI), voltage control")
    for name, D in curves.items():
        if name == limits.OUTPUT_VOLTAGE:
            continue
        style, label = styles[name]
        ax.plot(membrane.charge(D) * 1e6, membrane.voltage(lam, D) / 1e3, label=label, **style)
    if not np.isnan(spec.phi_out_V).all():
        ax.axhline(float(np.ravel(spec.phi_out_V)[0]) / 1e3, label="output voltage phi_out", **OUTPUT_STYLE)
    lam_r = float(np.ravel(membrane.rupture_stretch)[0])
    if rupture and np.isfinite(lam_r):
        q = np.array([0.0, 1e3])  # the capacitor line at the rupture stretch, phi = Q / C(lam_r)
        ax.plot(q, q * 1e-6 / float(membrane.capacitance(lam_r)[0]) / 1e3, label=f"rupture, stretch {lam_r:g}",
                **RUPTURE_STYLE)


def allowable_displacement(membrane: Membrane, spec, lam, force_control=False):
    """The largest allowable D at each stretch [C/m^2] (0 where even no charge is allowed)."""
    D2 = np.minimum(limits.tension_boundary_sq(membrane, lam, spec.min_stress_Pa),
                    limits.breakdown_boundary_sq(membrane, lam, spec.breakdown_safety))
    D2 = np.minimum(D2, limits.output_voltage_boundary_sq(membrane, lam, spec.phi_out_V))
    if force_control:
        D2 = np.minimum(D2, limits.emi_boundary_sq(membrane, lam))
    D = np.sqrt(np.maximum(D2, 0.0))
    return np.where(lam <= np.ravel(membrane.rupture_stretch)[0], D, 0.0)


def region_figure(result: CycleResult, title: str, force_control=False, i: int = 0):
    """The allowable-state region in both planes, every limit labelled, the cycle over it."""
    plt = _pyplot()
    m, spec = _scalar(result.membrane, result.spec, i)
    lo = float(spec.lambda_min[0])
    hi = max(float(spec.lambda_m[0]), min(m.breakdown.stretch_range[1], 2 * float(spec.lambda_m[0])))
    lam_r = float(np.ravel(m.rupture_stretch)[0])
    if np.isfinite(lam_r):
        hi = max(hi, 1.05 * lam_r)
    top = float(np.ravel(m.material.max_stretch())[0])
    hi = min(hi, 0.999 * top)
    lam = np.linspace(lo, hi, 600)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13.5, 6.2), layout="constrained")
    D_allow = allowable_displacement(m, spec, lam, force_control)
    region = "allowable states" + (" (force control: EMI included)" if force_control else "")
    # stress-stretch plane: between the charged edge and the uncharged curve
    s_free = m.material.stress(lam) / 1e3
    s_edge = m.nominal_stress(lam, D_allow) / 1e3
    ok = s_free >= float(spec.min_stress_Pa[0]) / 1e3
    ax1.fill_between(lam, s_edge, s_free, where=ok, color="tab:green", alpha=0.15, label=region)
    draw_limits_stress(ax1, m, spec, lam, instability=True, rupture=True)
    # voltage-charge plane: star-shaped from the origin to the edge
    q_edge, v_edge = m.charge(D_allow) * 1e6, m.voltage(lam, D_allow) / 1e3
    ax2.fill(np.concatenate([[0.0], q_edge, [0.0]]), np.concatenate([[0.0], v_edge, [0.0]]),
             color="tab:green", alpha=0.15, label=region)
    draw_limits_voltage(ax2, m, spec, lam, instability=True, rupture=True)
    path = sample_legs(result, i)
    for k, (lam_p, D_p) in enumerate(path.values()):
        ax1.plot(lam_p, m.nominal_stress(lam_p, D_p) / 1e3, label="cycle" if k == 0 else None, **CYCLE_STYLE)
        ax2.plot(m.charge(D_p) * 1e6, m.voltage(lam_p, D_p) / 1e3, label="cycle" if k == 0 else None, **CYCLE_STYLE)
    s_cyc = np.concatenate([m.nominal_stress(a, b) for a, b in path.values()]) / 1e3
    span = float(np.max(s_free) - min(np.min(s_cyc), 0.0))
    ax1.set_ylim(min(np.min(s_cyc), 0.0) - 0.6 * span, float(np.max(s_free)) + 0.08 * span)
    q_all = np.concatenate([q_edge] + [m.charge(b) * 1e6 for _, b in path.values()])
    v_all = np.concatenate([v_edge] + [m.voltage(a, b) / 1e3 for a, b in path.values()])
    ax2.set_xlim(0, 1.05 * float(np.max(q_all)))
    ax2.set_ylim(0, 1.12 * float(np.max(v_all)))
    ax1.set_xlabel("stretch $\\lambda$ [-]")
    ax1.set_ylabel("nominal stress $s$ [kPa]")
    ax2.set_xlabel("charge $Q$ [uC]")
    ax2.set_ylabel("voltage $\\phi$ [kV]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    handles, labels = ax1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 4), fontsize=9)
    fig.suptitle(title)
    return fig


# --- the cycle figures ---------------------------------------------------------------------


def _arrow_along(ax, x, y, **kw):
    """An arrow head at the middle of a sampled path, pointing along it."""
    n = len(x)
    if n < 3:
        return
    i0, i1 = int(n * 0.45), int(n * 0.55)
    if x[i0] == x[i1] and y[i0] == y[i1]:
        return
    ax.annotate("", xy=(x[i1], y[i1]), xytext=(x[i0], y[i0]),
                arrowprops=dict(arrowstyle="-|>", color=kw.get("color", "tab:blue"), lw=1.5, mutation_scale=16))


def _label_states(ax, pts: dict[str, tuple[float, float]], offsets: dict[str, tuple[float, float]]):
    for name, (x, y) in pts.items():
        ax.plot([x], [y], "o", color="black", markersize=4, zorder=5)
        ax.annotate(name, (x, y), xytext=offsets.get(name, (6, 6)), textcoords="offset points",
                    fontsize=12, fontweight="bold", zorder=6)


def _mark_off_axes(ax, x, y, text, ha="left"):
    """Mark a point outside the axes by an arrow at the edge pointing towards it (the seed's ideal d)."""
    ylo, yhi = ax.get_ylim()
    if ylo <= y <= yhi:
        ax.plot([x], [y], "o", color="black", markersize=4)
        ax.annotate(text, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=10)
        return
    edge = ylo if y < ylo else yhi
    span = yhi - ylo
    start = edge + (0.16 * span if y < ylo else -0.16 * span)
    ax.annotate(text, xy=(x, edge), xytext=(x, start), ha=ha, va="center", fontsize=10,
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.2))


def stress_stretch_figure(result: CycleResult, title: str, i: int = 0):
    """Nominal stress [kPa] vs stretch: the cycle, its states, the limit curves and the ideal d."""
    plt = _pyplot()
    m, spec = _scalar(result.membrane, result.spec, i)
    path = sample_legs(result, i)
    fig, ax = plt.subplots(figsize=(7.2, 5.2), layout="constrained")
    s_all = []
    for k, (lam, D) in enumerate(path.values()):
        s = m.nominal_stress(lam, D) / 1e3
        s_all.append(s)
        ax.plot(lam, s, label="cycle" if k == 0 else None, **CYCLE_STYLE)
        _arrow_along(ax, lam, s)
    lam_grid = np.linspace(float(spec.lambda_min[0]), float(spec.lambda_m[0]) * 1.04, 400)
    s_all = np.concatenate(s_all)
    top = float(np.max(s_all))
    bottom = min(float(np.min(s_all)), float(spec.min_stress_Pa[0]) / 1e3)
    span = max(top - bottom, 1e-9)
    draw_limits_stress(ax, m, spec, lam_grid)
    ax.set_ylim(bottom - 0.45 * span, top + 0.12 * span)
    ax.set_xlim(lam_grid[0] - 0.05 * (lam_grid[-1] - lam_grid[0]), lam_grid[-1])

    pts = {
        "a": (result.stretch["a"][i], result.nominal_stress_Pa("a")[i] / 1e3),
        "b": (result.stretch["b"][i], result.nominal_stress_Pa("b")[i] / 1e3),
        "c": (result.stretch["c"][i], result.nominal_stress_Pa("c")[i] / 1e3),
        "d'": (result.stretch["d_prime"][i], result.nominal_stress_Pa("d_prime")[i] / 1e3),
    }
    _label_states(ax, pts, {"a": (6, 8), "b": (7, 2), "c": (7, -14), "d'": (-4, 10)})
    d_s = float(result.nominal_stress_Pa("d_ideal")[i] / 1e3)
    _mark_off_axes(ax, float(result.stretch["d_ideal"][i]) + 0.02 * (lam_grid[-1] - lam_grid[0]), d_s,
                   f" d (ideal): s = {d_s:.4g} kPa")
    ax.set_xlabel("stretch $\\lambda$ [-]")
    ax.set_ylabel("nominal stress $s$ [kPa]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=9, framealpha=0.9)
    return fig


def voltage_charge_figure(result: CycleResult, title: str, i: int = 0):
    """Voltage [kV] vs charge [uC]: the cycle, its states and the limit curves in that plane."""
    plt = _pyplot()
    m, spec = _scalar(result.membrane, result.spec, i)
    path = sample_legs(result, i)
    fig, ax = plt.subplots(figsize=(7.2, 5.2), layout="constrained")
    q_all, v_all = [], []
    for k, (lam, D) in enumerate(path.values()):
        q, v = m.charge(D) * 1e6, m.voltage(lam, D) / 1e3
        q_all.append(q)
        v_all.append(v)
        ax.plot(q, v, label="cycle" if k == 0 else None, **CYCLE_STYLE)
        _arrow_along(ax, q, v)
    q_all, v_all = np.concatenate(q_all), np.concatenate(v_all)
    qmax, vmax = float(np.max(q_all)), float(np.max(v_all))
    if not np.isnan(spec.phi_out_V).all():
        vmax = max(vmax, float(spec.phi_out_V[0]) / 1e3)
    lam_grid = np.linspace(float(spec.lambda_min[0]), float(spec.lambda_m[0]), 600)
    draw_limits_voltage(ax, m, spec, lam_grid)
    ax.set_xlim(-0.03 * qmax, 1.45 * qmax)
    ax.set_ylim(-0.03 * vmax, 1.35 * vmax)
    pts = {s_lab: (result.charge_C(s)[i] * 1e6, result.voltage_V(s)[i] / 1e3)
           for s_lab, s in (("a, b", "a"), ("c", "c"), ("d'", "d_prime"))}
    _label_states(ax, pts, {"a, b": (6, 6), "c": (7, -4), "d'": (7, -12)})
    d_v = float(result.voltage_V("d_ideal")[i] / 1e3)
    _mark_off_axes(ax, float(result.charge_C("d_ideal")[i] * 1e6), d_v, f"d (ideal): {d_v:.4g} kV ", ha="right")
    ax.set_xlabel("charge $Q$ [uC]")
    ax.set_ylabel("voltage $\\phi$ [kV]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9, framealpha=0.9)
    return fig


def save_figure(fig, path: Path) -> Path:
    """Write a figure atomically: to a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=150, format=path.suffix.lstrip("."))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        _pyplot().close(fig)
    return path


def save_cycle_figures(result: CycleResult, config_name: str, out_dir: Path, fmt: str = "png") -> list[Path]:
    """Save both cycle figures into out_dir; returns their paths."""
    e = float(result.harvested_J[0])
    title = f"{config_name}: harvested {e * 1e3:.4g} mJ per cycle"
    return [
        save_figure(stress_stretch_figure(result, title), Path(out_dir) / f"stress_stretch.{fmt}"),
        save_figure(voltage_charge_figure(result, title), Path(out_dir) / f"voltage_charge.{fmt}"),
    ]
