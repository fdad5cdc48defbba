"""Figures: the cycle in the stress-stretch plane (the seed's Fig. 4) and the voltage-charge plane (Fig. 5),
and the allowable-state region.

Each figure function draws into a matplotlib ``ax`` when given one (a notebook, a larger figure)
and otherwise makes its own :class:`matplotlib.figure.Figure`; none touches pyplot or the global
backend. The curves come from the result and ``core.planes``: nothing here evaluates physics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import planes
from ..core.cycles import CycleResult

BREAKDOWN_STYLE = dict(color="red", linestyle=":", linewidth=2.0)
TENSION_STYLE = dict(color="0.35", linestyle="--", linewidth=1.2)
TRANSVERSE_STYLE = dict(color="tab:green", linestyle=(0, (3, 1, 1, 1)), linewidth=1.4)
OUTPUT_STYLE = dict(color="tab:purple", linestyle="-.", linewidth=1.2)
EMI_STYLE = dict(color="tab:orange", linestyle="--", linewidth=1.2)
RUPTURE_STYLE = dict(color="tab:brown", linestyle=(0, (5, 2, 1, 2)), linewidth=1.4)
CYCLE_STYLE = dict(color="tab:blue", linewidth=2.2)
#: where a state's label sits, by label (points from the state)
STATE_OFFSETS = {"stress": {"a": (6, 8), "b": (7, 2), "c": (7, -14), "d'": (-4, 10), "d": (8, -16)},
                 "voltage": {"a, b": (6, 6), "c": (7, -4), "d'": (7, -12)}}


def new_figure(figsize=(7.2, 5.2), ncols: int = 1):
    """A figure outside pyplot (no global state), with ncols axes side by side."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(1, ncols)
    return fig, axes


def stacked_figure(rows: int, figsize, height_ratios=None):
    """A figure outside pyplot with ``rows`` axes stacked on one shared x axis: (figure, axes)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    kw = {} if height_ratios is None else {"gridspec_kw": {"height_ratios": list(height_ratios)}}
    return fig, fig.subplots(rows, 1, sharex=True, **kw)


def _ax(ax, figsize=(7.2, 5.2)):
    if ax is None:
        return new_figure(figsize)[1]
    return ax


def _one(result: CycleResult, i=0):
    """Design i of a batch, as (membrane, spec) batches of one."""
    one = np.array([i])
    return result.membrane.take(one), result.spec.take(one)


# --- limit curves, shared by all figures ---------------------------------------------------


def _safety_suffix(spec):
    s = float(np.ravel(spec.breakdown_safety)[0])
    return "" if s == 1 else f" / {s:g}"


def _finite(*arrays):
    vals = np.concatenate([np.ravel(a) for a in arrays])
    vals = vals[np.isfinite(vals)]
    return vals if vals.size else np.zeros(1)


def _instability_label(membrane) -> str:
    if membrane.port.pressure_driven:
        return "instability under a held pressure, voltage control"
    return "instability (EMI), voltage control"


def _tension_labels(membrane, spec) -> tuple[str, str]:
    """The legend's names of the loss of tension and of the clamped direction's, the same in both planes (a
    figure of both lists each once)."""
    s_min = float(np.ravel(spec.min_stress_Pa)[0]) / 1e3
    s_name = "s" if membrane.loading.symmetric else "s1"
    return f"loss of tension, {s_name} = {s_min:g} kPa", f"clamped direction slack, s2 = {s_min:g} kPa"


def draw_limits_stress(ax, membrane, spec, lam, instability=False, rupture=False):
    """Limit curves in the stress-stretch plane [kPa]: breakdown (red dotted, the seed's eq. 20),
    loss of tension, output voltage; optionally EMI (dashed) and the rupture stretch."""
    curves = planes.limit_curves(membrane, spec, lam, instability)
    ax.plot(lam, curves[planes.BREAKDOWN].nominal_stress_Pa / 1e3,
            label=f"breakdown, E = E_B{_safety_suffix(spec)}", **BREAKDOWN_STYLE)
    tension, transverse = _tension_labels(membrane, spec)
    ax.axhline(float(np.ravel(spec.min_stress_Pa)[0]) / 1e3, label=tension, **TENSION_STYLE)
    if planes.TRANSVERSE_TENSION in curves:
        ax.plot(lam, curves[planes.TRANSVERSE_TENSION].nominal_stress_Pa / 1e3, label=transverse, **TRANSVERSE_STYLE)
    if planes.OUTPUT_VOLTAGE in curves:
        ax.plot(lam, curves[planes.OUTPUT_VOLTAGE].nominal_stress_Pa / 1e3, label="output voltage, phi = phi_out",
                **OUTPUT_STYLE)
    if instability:
        ax.plot(lam, curves[planes.INSTABILITY].nominal_stress_Pa / 1e3, label=_instability_label(membrane),
                **EMI_STYLE)
    lam_r, _ = planes.stretch_limits(membrane)
    if rupture and np.isfinite(lam_r):
        ax.axvline(lam_r, label=f"rupture, stretch {lam_r:g}", **RUPTURE_STYLE)


def draw_limits_voltage(ax, membrane, spec, lam, instability=False, rupture=False):
    """The same limits mapped into the voltage-charge plane [uC, kV]."""
    tension, transverse = _tension_labels(membrane, spec)
    styles = {planes.BREAKDOWN: (BREAKDOWN_STYLE, f"breakdown, E = E_B{_safety_suffix(spec)}"),
              planes.TENSION: (TENSION_STYLE, tension),
              planes.TRANSVERSE_TENSION: (TRANSVERSE_STYLE, transverse),
              planes.INSTABILITY: (EMI_STYLE, _instability_label(membrane))}
    for name, c in planes.limit_curves(membrane, spec, lam, instability).items():
        if name == planes.OUTPUT_VOLTAGE:
            continue
        style, label = styles[name]
        ax.plot(c.charge_C * 1e6, c.voltage_V / 1e3, label=label, **style)
    if not np.isnan(spec.phi_out_V).all():
        ax.axhline(float(np.ravel(spec.phi_out_V)[0]) / 1e3, label="output voltage phi_out", **OUTPUT_STYLE)
    lam_r, _ = planes.stretch_limits(membrane)
    if rupture and np.isfinite(lam_r):
        # the capacitor line at the rupture stretch, phi = Q / C(lam_r)
        c = planes.curve(membrane, np.full(2, lam_r), np.array([0.0, 1e3]) / float(np.ravel(membrane.area_m2)[0]))
        ax.plot(c.charge_C * 1e6, c.voltage_V / 1e3, label=f"rupture, stretch {lam_r:g}", **RUPTURE_STYLE)


def _cycle_curves(result: CycleResult, i, points=400):
    """The legs of design i in both planes, with the stress a rate-dependent state carries besides s(lam, D)."""
    one = np.array([i])
    out = {}
    for k, leg in enumerate(result.legs):
        lam, D = np.broadcast_arrays(*leg.sample(points, one))
        off = np.broadcast_to(leg.sample_stress_offset(points, one), lam.shape)
        c = planes.curve(result.leg_film(k).take(one), lam[:, 0].copy(), D[:, 0].copy())
        out[leg.name] = planes.Curve(c.stretch, c.displacement, c.nominal_stress_Pa + off[:, 0], c.charge_C,
                                     c.voltage_V)
    return out


ELASTIC_STYLE = dict(color="0.55", linewidth=1.6, alpha=0.55, linestyle="-")


def _draw_elastic(ax, result: CycleResult, i, plane: str):
    """A cycle run in time: the same design cycled infinitely slowly, drawn faintly beneath it."""
    slow = getattr(result, "elastic_reference", None)
    if slow is None:
        return
    for k, c in enumerate(_cycle_curves(slow, i).values()):
        x, y = (c.stretch, c.nominal_stress_Pa / 1e3) if plane == "stress" else (c.charge_C * 1e6, c.voltage_V / 1e3)
        ax.plot(x, y, label="infinitely slow (elastic)" if k == 0 else None, zorder=1, **ELASTIC_STYLE)


def _region_stretches(result: CycleResult, i=0):
    """Stretches the region figures span: the cycle's, the breakdown fit's and the rupture stretch's."""
    m, spec = _one(result, i)
    lo = float(np.ravel(spec.lambda_min)[0])
    lam_m = float(np.ravel(spec.lambda_m)[0])
    hi = max(lam_m, min(m.breakdown.stretch_range[1], 2 * lam_m))
    lam_r, top = planes.stretch_limits(m)
    if np.isfinite(lam_r):
        hi = max(hi, 1.05 * lam_r)
    return np.linspace(lo, min(hi, 0.999 * top), 600)


def _draw_region(ax, plane: str, result: CycleResult, i=0, upto: float | None = None):
    """Shade the allowable states of design i in a plane ("stress" or "voltage") and draw every limit
    (upto: only the stretches up to it, the cycles' top); returns the edge curves (charged, uncharged)."""
    m, spec = _one(result, i)
    force_control = bool(np.ravel(spec.force_control)[0])
    lam = _region_stretches(result, i)
    if upto is not None:
        lam = lam[lam <= upto * (1 + 1e-12)]
    edge, free = planes.allowable_edge(m, spec, lam, force_control)
    label = "allowable states" + ((" (pressure control: snap-through included)" if m.port.pressure_driven else
                                   " (force control: EMI included)") if force_control else "")
    if np.isfinite(float(np.ravel(result.frequency_Hz)[i])):  # in time: the elastic region is a reference only
        label = "allowable states of the infinitely slow film (reference)"
    if plane == "stress":
        # between the charged edge and the uncharged curve
        s_free, s_edge = free.nominal_stress_Pa / 1e3, edge.nominal_stress_Pa / 1e3
        ok = s_free >= float(np.ravel(spec.min_stress_Pa)[0]) / 1e3
        ax.fill_between(lam, s_edge, s_free, where=ok, color="tab:green", alpha=0.15, label=label)
        draw_limits_stress(ax, m, spec, lam, instability=True, rupture=True)
    else:
        # star-shaped from the origin to the edge
        q_edge, v_edge = edge.charge_C * 1e6, edge.voltage_V / 1e3
        ax.fill(np.concatenate([[0.0], q_edge, [0.0]]), np.concatenate([[0.0], v_edge, [0.0]]),
                color="tab:green", alpha=0.15, label=label)
        draw_limits_voltage(ax, m, spec, lam, instability=True, rupture=True)
    return edge, free


def _fit_region_axes(ax, plane: str, edge, free, paths, region_only: bool = False,
                     stress_labels=("stretch $\\lambda$ [-]", "nominal stress $s$ [kPa]")):
    """Axis limits that show the region and every path drawn over it (region_only: the region up to the
    cycle's top stretch, with room around it; paths far outside are cut at the frame)."""
    if region_only:
        top = max(float(np.max(c.stretch)) for c in paths)
        inside = edge.stretch <= top * (1 + 1e-12)
        if plane == "stress":
            s_lo = float(np.min(_finite(edge.nominal_stress_Pa[inside]))) / 1e3
            s_hi = float(np.max(_finite(free.nominal_stress_Pa[inside]))) / 1e3
            span = max(s_hi - min(s_lo, 0.0), 1e-9)
            ax.set_ylim(min(s_lo, 0.0) - 0.35 * span, s_hi + 0.1 * span)
            lo = float(np.min(edge.stretch))
            ax.set_xlim(lo - 0.03 * (top - lo), top + 0.06 * (top - lo))
        else:
            q = float(np.max(_finite(edge.charge_C[inside]))) * 1e6
            v = float(np.max(_finite(edge.voltage_V[inside]))) / 1e3
            ax.set_xlim(0, 1.3 * max(q, 1e-9))
            ax.set_ylim(0, 1.4 * max(v, 1e-9))
    elif plane == "stress":
        s_cyc = _finite(*[c.nominal_stress_Pa for c in paths]) / 1e3
        # the region's top, or the cycle's when it is stiffer (in time, its branches' stress)
        s_top = max(float(np.max(_finite(free.nominal_stress_Pa / 1e3))), float(np.max(s_cyc)))
        low = min(float(np.min(s_cyc)), 0.0)
        span = max(s_top - low, 1e-9)
        ax.set_ylim(low - 0.6 * span, s_top + 0.08 * span)
    else:
        q_all = _finite(edge.charge_C * 1e6, *[c.charge_C * 1e6 for c in paths])
        v_all = _finite(edge.voltage_V / 1e3, *[c.voltage_V / 1e3 for c in paths])
        ax.set_xlim(0, 1.05 * max(float(np.max(q_all)), 1e-9))
        ax.set_ylim(0, 1.12 * max(float(np.max(v_all)), 1e-9))
    if plane == "stress":
        ax.set_xlabel(stress_labels[0])
        ax.set_ylabel(stress_labels[1])
    else:
        ax.set_xlabel("charge $Q$ [uC]")
        ax.set_ylabel("voltage $\\phi$ [kV]")
    ax.grid(True, alpha=0.3)


def _plot_path(ax, plane: str, c, **style):
    if plane == "stress":
        return ax.plot(c.stretch, c.nominal_stress_Pa / 1e3, **style)
    return ax.plot(c.charge_C * 1e6, c.voltage_V / 1e3, **style)


def region(result: CycleResult, axes=None, i: int = 0, title: str | None = None):
    """The allowable-state region in both planes, every limit labelled, the cycle over it.

    axes: two matplotlib axes (stress-stretch, voltage-charge), or None for a new figure.
    Returns the figure.
    """
    if axes is None:
        fig, axes = new_figure((13.5, 6.2), ncols=2)
    fig = axes[0].figure
    paths = list(_cycle_curves(result, i).values())
    from ..core.verdict import limits_along_cycle

    along = limits_along_cycle(result, i)  # in time: the limits where the cycle is, with its branches' stress
    for ax, plane in zip(axes, ("stress", "voltage")):
        edge, free = _draw_region(ax, plane, result, i)
        for k, c in enumerate(paths):
            _plot_path(ax, plane, c, label="cycle" if k == 0 else None, **CYCLE_STYLE)
        if along and plane == "stress":
            lam, s = along["breakdown_stress"]
            ax.plot(lam, s / 1e3, color="red", linestyle=":", linewidth=1.2, alpha=0.8, marker=".", markersize=2,
                    label="breakdown along the cycle in time (its branches' stress)")
        elif along:
            q, v = along["tension_charge"]
            ax.plot(q * 1e6, v / 1e3, color="0.35", linestyle="none", marker=".", markersize=2.5,
                    label="loss of tension along the cycle in time (its branches' stress)")
        _fit_region_axes(ax, plane, edge, free, paths, stress_labels=_stress_labels(result))
    seen, handles, labels = set(), [], []
    for ax in axes:  # both planes' entries, each once
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in seen and in_view(ax, h):
                seen.add(lab)
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3), fontsize=9)
    title = _mode_title(result, title, i)
    if title:
        fig.suptitle(title)
    return fig


#: colours of the shapes a comparison draws, in order: none a limit curve's (red, grey, green, purple, orange,
#: brown), so that a cycle is never read as a limit
COMPARE_COLOURS = ("tab:blue", "black", "tab:pink", "tab:olive", "tab:cyan", "darkgoldenrod", "teal")


def compare(results: dict, plane: str = "stress", ax=None, title: str | None = None):
    """Several cycles of one design (shape name -> result) over its allowable region, in one plane
    ("stress": stress-stretch, "voltage": voltage-charge), each path labelled by its shape. Returns the axes."""
    from ..core.verdict import verdict

    ax = _ax(ax, (8.4, 6.0))
    first = next(iter(results.values()))
    top = max(float(np.max(c.stretch)) for r in results.values() for c in _cycle_curves(r, 0).values())
    edge, free = _draw_region(ax, plane, first, upto=top)
    every = []
    for k, (shape, result) in enumerate(results.items()):
        paths = list(_cycle_curves(result, 0).values())
        every += paths
        colour = COMPARE_COLOURS[k % len(COMPARE_COLOURS)]
        violations = verdict(result).violations(0)
        # the envelope runs along the region's edge: drawn under the others, wide and light, so that a path
        # on it stays visible; a cycle that leaves its limits is dashed and says which it violates first
        wide = shape == "envelope"
        style = dict(color=colour, linewidth=4.0 if wide else 1.8, alpha=0.35 if wide else 1.0,
                     zorder=1.5 if wide else 3, linestyle="--" if violations else "-")
        energy = f"{float(result.harvested_J[0]) * 1e3:.4g} mJ"
        label = (f"{shape}: {energy} if the limits held (violates {violations[0].limit})" if violations
                 else f"{shape}: {energy}")
        for j, c in enumerate(paths):
            _plot_path(ax, plane, c, label=label if j == 0 else None, **style)
    _fit_region_axes(ax, plane, edge, free, every, region_only=True)
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left" if plane == "stress" else "upper right", fontsize=8, framealpha=0.9)
    return ax


def save_compare_figures(results: dict, config_name: str, out_dir: Path, fmt: str = "png") -> list[Path]:
    """Save the comparison in both planes into out_dir; returns their paths."""
    title = f"{config_name}: cycle shapes over the allowable region"
    return [save_figure(compare(results, plane, title=title).figure, Path(out_dir) / f"compare_{name}.{fmt}")
            for plane, name in (("stress", "stress_stretch"), ("voltage", "voltage_charge"))]


# --- the cycle figures ---------------------------------------------------------------------


def _arrow_along(ax, x, y, **kw):
    """An arrow head at the middle of a sampled path, pointing along it: the middle by its length (each axis
    scaled by the path's own extent), wherever along it its samples lie."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    there = np.isfinite(x) & np.isfinite(y)
    x, y = x[there], y[there]
    n = len(x)
    if n < 3:
        return
    extent = [float(np.ptp(v)) or 1.0 for v in (x, y)]
    length = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x) / extent[0], np.diff(y) / extent[1]))])
    if not length[-1] > 0:
        return
    i0, i1 = np.searchsorted(length, [0.45 * length[-1], 0.55 * length[-1]])
    i0, i1 = int(min(i0, n - 2)), int(min(max(i1, i0 + 1), n - 1))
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
    """Mark a point outside the axes by an arrow at the edge pointing towards it (the seed's ideal d); nothing for
    a point that is not there (no state)."""
    if not (np.isfinite(x) and np.isfinite(y)):
        return
    ylo, yhi = ax.get_ylim()
    if ylo <= y <= yhi:  # in view: the label beside the point, inside the frame (not over the title)
        ax.plot([x], [y], "o", color="black", markersize=4)
        ax.annotate(text, (x, y), xytext=(-6 if ha == "right" else 6, -4), textcoords="offset points", fontsize=10,
                    ha=ha, va="top")
        return
    edge = ylo if y < ylo else yhi
    span = yhi - ylo
    start = edge + (0.16 * span if y < ylo else -0.16 * span)
    ax.annotate(text, xy=(x, edge), xytext=(x, start), ha=ha, va="center", fontsize=10,
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.2))


def _state_points(result: CycleResult, i, plane):
    """Labelled state points of design i in a plane; states at the same point share one label."""
    pts: dict[str, tuple[float, float]] = {}
    for st in result.states:
        if plane == "stress":
            xy = (float(result.stretch[st.key][i]), float(result.nominal_stress_Pa(st.key)[i]) / 1e3)
        else:
            xy = (float(result.charge_C(st.key)[i]) * 1e6, float(result.voltage_V(st.key)[i]) / 1e3)
        same = next((lab for lab, p in pts.items() if np.allclose(p, xy, rtol=1e-9, atol=1e-12)), None)
        if same is not None:
            pts[f"{same}, {st.label}"] = pts.pop(same)
        else:
            pts[st.label] = xy
    return pts


def _stretch_span(result: CycleResult, i):
    """The smallest and largest stretch of the cycle's states (design i)."""
    lam = [float(result.stretch[st.key][i]) for st in result.states]
    return min(lam), max(lam)


def _stress_labels(result: CycleResult) -> tuple[str, str]:
    """The stress plane's axis labels: lambda and s equal-biaxially, the driven direction's lambda1 and s1
    in another loading mode."""
    if result.membrane.loading.symmetric:
        return "stretch $\\lambda$ [-]", "nominal stress $s$ [kPa]"
    return "stretch $\\lambda_1$ [-]", "nominal stress $s_1$ [kPa]"


def _mode_title(result: CycleResult, title: str | None, i: int = 0) -> str | None:
    """A title with the loading mode of design i named (none for the equal-biaxial film, the default)."""
    L = result.membrane.loading
    if title is None or L.symmetric:
        return title
    extra = "".join(f", $\\lambda_2$ = {float(np.ravel(v)[min(i, np.size(v) - 1)]):g}"
                    for v in L.parameters().values())
    return f"{title}\n{L.label}{extra}"


def in_view(ax, artist) -> bool:
    """Whether a line's data has a point inside the axes' view (a legend lists only what can be seen)."""
    get = getattr(artist, "get_data", None)
    if get is None or artist.get_transform() != ax.transData:  # axhline and the like span the view by design
        return True
    x, y = (np.asarray(v, float) for v in get())
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    return bool(np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))


def _legend(ax, **kw):
    handles, labels = ax.get_legend_handles_labels()
    shown = [(h, lab) for h, lab in zip(handles, labels) if in_view(ax, h)]
    if shown:
        ax.legend(*zip(*shown), **kw)


def _finish(ax, xlabel, ylabel, title, legend_loc):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    # below the plot: over it, a legend covers the states' and the reference states' labels
    n = len(ax.get_legend_handles_labels()[1])
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=min(max(n, 1), 3), fontsize=9,
            framealpha=0.9)
    return ax


def stress_stretch(result: CycleResult, ax=None, i: int = 0, title: str | None = None):
    """Nominal stress [kPa] vs stretch: the cycle, its states, the limit curves and the reference states.

    Draws into ``ax`` (a new figure's when None); returns the axes.
    """
    ax = _ax(ax)
    m, spec = _one(result, i)
    s_all = []
    rate = _rate_label(result, i)
    for k, c in enumerate(_cycle_curves(result, i).values()):
        s = c.nominal_stress_Pa / 1e3
        s_all.append(s)
        ax.plot(c.stretch, s, label=f"cycle{rate}" if k == 0 else None, **CYCLE_STYLE)
        _arrow_along(ax, c.stretch, s)
    _draw_elastic(ax, result, i, "stress")
    lam_lo, lam_hi = _stretch_span(result, i)
    lam_grid = np.linspace(lam_lo, lam_hi * 1.04, 400)
    s_all = _finite(*s_all)
    top = float(np.max(s_all))
    bottom = min(float(np.min(s_all)), float(np.ravel(spec.min_stress_Pa)[0]) / 1e3)
    span = max(top - bottom, 1e-9)
    draw_limits_stress(ax, m, spec, lam_grid)
    ax.set_ylim(bottom - 0.45 * span, top + 0.12 * span)
    ax.set_xlim(lam_grid[0] - 0.05 * (lam_grid[-1] - lam_grid[0]), lam_grid[-1])
    _label_states(ax, _state_points(result, i, "stress"), STATE_OFFSETS["stress"])
    for st in result.reference_states:
        s_ref = float(result.nominal_stress_Pa(st.key)[i] / 1e3)
        _mark_off_axes(ax, float(result.stretch[st.key][i]) + 0.02 * (lam_grid[-1] - lam_grid[0]), s_ref,
                       f" {st.label}: {'s' if m.loading.symmetric else 's1'} = {s_ref:.4g} kPa")
    return _finish(ax, *_stress_labels(result), _mode_title(result, title, i), "upper left")


def voltage_charge(result: CycleResult, ax=None, i: int = 0, title: str | None = None):
    """Voltage [kV] vs charge [uC]: the cycle, its states and the limit curves in that plane.

    Draws into ``ax`` (a new figure's when None); returns the axes.
    """
    ax = _ax(ax)
    m, spec = _one(result, i)
    q_all, v_all = [], []
    rate = _rate_label(result, i)
    for k, c in enumerate(_cycle_curves(result, i).values()):
        q, v = c.charge_C * 1e6, c.voltage_V / 1e3
        q_all.append(q)
        v_all.append(v)
        ax.plot(q, v, label=f"cycle{rate}" if k == 0 else None, **CYCLE_STYLE)
        _arrow_along(ax, q, v)
    _draw_elastic(ax, result, i, "voltage")
    qmax, vmax = float(np.max(_finite(*q_all))), float(np.max(_finite(*v_all)))
    if not np.isnan(spec.phi_out_V).all():
        vmax = max(vmax, float(np.ravel(spec.phi_out_V)[0]) / 1e3)
    lam_lo, lam_hi = _stretch_span(result, i)
    draw_limits_voltage(ax, m, spec, np.linspace(lam_lo, lam_hi, 600))
    if qmax <= 0.0:  # a cycle with no charge on it (no state holds phi_in): the frame of its limits and phi_in
        qmax = float(ax.dataLim.x1) if np.isfinite(ax.dataLim.x1) else 0.0
        vmax = max(vmax, float(ax.dataLim.y1) if np.isfinite(ax.dataLim.y1) else 0.0,
                   float(np.ravel(spec.phi_in_V)[0]) / 1e3)
    qmax, vmax = max(qmax, 1e-9), max(vmax, 1e-9)
    refs = [float(result.voltage_V(st.key)[i] / 1e3) for st in result.reference_states]
    top = 1.35 * vmax
    near = [v for v in refs if top <= v <= 1.6 * vmax]  # just above the frame: raised so that it is drawn, with room
    ax.set_xlim(-0.03 * qmax, 1.45 * qmax)
    ax.set_ylim(-0.03 * vmax, max([top] + [1.12 * v for v in near]))
    _label_states(ax, _state_points(result, i, "voltage"), STATE_OFFSETS["voltage"])
    for st, v_ref in zip(result.reference_states, refs):
        _mark_off_axes(ax, float(result.charge_C(st.key)[i] * 1e6), v_ref, f"{st.label}: {v_ref:.4g} kV ", ha="right")
    return _finish(ax, "charge $Q$ [uC]", "voltage $\\phi$ [kV]", _mode_title(result, title, i), "upper right")


def pressure_volume(result: CycleResult, ax=None, i: int = 0, title: str | None = None):
    """A balloon or a diaphragm: pressure [kPa] against its volume [mL], the cycle, its states, the uncharged
    film's curve with its snap-through (the pressure's limit point), the limits mapped into the plane and
    the locus past which pressure control loses stability. Returns the axes."""
    ax = _ax(ax, (8.4, 6.4))
    m, spec = _one(result, i)
    rate = _rate_label(result, i)
    p_all, v_all = [], []
    for k, c in enumerate(_cycle_curves(result, i).values()):
        V, p = planes.pressure_volume(m, c)
        v_all.append(V * 1e6)
        p_all.append(p / 1e3)
        ax.plot(V * 1e6, p / 1e3, label=f"cycle{rate}" if k == 0 else None, **CYCLE_STYLE)
        _arrow_along(ax, V * 1e6, p / 1e3)
    lam_lo, lam_hi = _stretch_span(result, i)
    lam = np.linspace(lam_lo, lam_lo + 1.25 * (lam_hi - lam_lo), 500)
    V0, p0 = planes.pressure_volume(m, planes.curve(m, lam, np.zeros_like(lam)))
    ax.plot(V0 * 1e6, p0 / 1e3, color="0.35", linewidth=1.2, label="uncharged film", zorder=1)
    styles = {planes.BREAKDOWN: (BREAKDOWN_STYLE, f"breakdown, E = E_B{_safety_suffix(spec)}"),
              planes.TENSION: (TENSION_STYLE, "loss of tension, s = s_min"),
              planes.INSTABILITY: (EMI_STYLE, "stability limit (pressure control, voltage held)")}
    for name, c in planes.limit_curves(m, spec, lam, instability=True).items():
        if name in styles:
            V, p = planes.pressure_volume(m, c)
            style, label = styles[name]
            ax.plot(V * 1e6, p / 1e3, label=label, **style)
    snap = planes.snap_point(m)
    if snap is not None:
        ax.plot([snap[0] * 1e6], [snap[1] / 1e3], "D", color="tab:orange",
                label=f"snap-through, {snap[1] / 1e3:.4g} kPa")
    pts = {}
    for st in result.states:
        xy = (float(np.ravel(result.volume_m3(st.key))[i]) * 1e6, float(np.ravel(result.pressure_Pa(st.key))[i]) / 1e3)
        same = next((lab for lab, q in pts.items() if np.allclose(q, xy, rtol=1e-9, atol=1e-12)), None)
        if same is not None:
            pts[f"{same}, {st.label}"] = pts.pop(same)
        else:
            pts[st.label] = xy
    _label_states(ax, pts, {})
    vmax, pmax = float(np.max(_finite(*v_all))), float(np.max(_finite(*p_all, p0 / 1e3)))
    ax.set_xlim(-0.03 * max(vmax, 1e-9) + float(np.min(_finite(*v_all))) * 0, 1.3 * max(vmax, 1e-9))
    ax.set_ylim(-0.05 * max(pmax, 1e-9), 1.25 * max(pmax, 1e-9))
    return _finish(ax, "volume $V$ [mL]", "pressure $p$ [kPa]", _mode_title(result, title, i), "upper left")


def _rate_label(result: CycleResult, i) -> str:
    f = float(result.frequency_Hz[i])
    return f" at {f:.4g} Hz" if np.isfinite(f) else ""


def time_series(result: CycleResult, axes=None, i: int = 0, title: str | None = None):
    """A cycle run in time, over one cycle from a: stretch, nominal stress [kPa], voltage [kV] and charge
    [uC] against time [s] (the charging at b and the discharge at a are steps). Draws into four stacked
    ``axes`` sharing the time axis (a new figure's when None); returns them."""
    if axes is None:
        axes = stacked_figure(4, (7.2, 8.0))[1]
    ts = result.time_series(i)
    t = ts["time_s"]
    rows = (("stretch", 1.0, "stretch $\\lambda$ [-]"), ("nominal_stress_Pa", 1e-3, "stress $s$ [kPa]"),
            ("voltage_V", 1e-3, "voltage $\\phi$ [kV]"), ("charge_C", 1e6, "charge $Q$ [uC]"))
    for ax, (key, scale, label) in zip(axes, rows):
        ax.plot(t, ts[key] * scale, **CYCLE_STYLE)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[1].axhline(float(np.ravel(result.spec.min_stress_Pa)[min(i, np.size(result.spec.min_stress_Pa) - 1)]) / 1e3,
                    label="loss of tension, s = s_min", **TENSION_STYLE)
    axes[1].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time from a [s]")
    if title:
        axes[0].set_title(title)
    return axes


def save_figure(fig, path: Path) -> Path:
    """Write a figure atomically (``degcli.files``)."""
    from ..files import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, format=path.suffix.lstrip("."))
    return path


def save_cycle_figures(result: CycleResult, config_name: str, out_dir: Path, fmt: str = "png", i: int = 0) -> list[Path]:
    """Save both cycle figures of design i into out_dir; returns their paths."""
    e = float(result.harvested_J[i])
    title = (f"{config_name}: harvested {e * 1e3:.4g} mJ per cycle" if np.isfinite(e) else
             f"{config_name}: no cycle (not every state of it exists; see the verdict)")
    paths = [
        save_figure(stress_stretch(result, i=i, title=title).figure, Path(out_dir) / f"stress_stretch.{fmt}"),
        save_figure(voltage_charge(result, i=i, title=title).figure, Path(out_dir) / f"voltage_charge.{fmt}"),
    ]
    if result.membrane.port.pressure_driven:
        paths.append(save_figure(pressure_volume(result, i=i, title=title).figure,
                                 Path(out_dir) / f"pressure_volume.{fmt}"))
    if hasattr(result, "time_series"):
        f, power = float(result.frequency_Hz[i]), float(result.power_W[i])
        title_t = (f"{config_name}: the periodic steady state at {f:.4g} Hz, {power * 1e3:.4g} mW" if np.isfinite(power)
                   else f"{config_name}: at {f:.4g} Hz, no cycle (not every state of it exists; see the verdict)")
        paths.append(save_figure(time_series(result, i=i, title=title_t)[0].figure, Path(out_dir) / f"time_series.{fmt}"))
    return paths


def pull_in_figure(analysis, ax=None, title: str | None = None):
    """The voltage-stretch curve of the film under voltage control and a dead load (equal-biaxial, or along 1
    of a strip; Zhao & Suo 2007) of a :class:`~degcli.core.analysis.LimitsAnalysis` (``report.analysis``), its
    pull-in (local maximum) and lower fold (local minimum) marked. Returns the figure."""
    ax = _ax(ax, (7.2, 5.0))
    p = analysis.pull_in
    lam, phi, phi_b = analysis.pull_in_curve()
    phi_b = phi_b / 1e3
    dead_stress_Pa = p.dead_stress_Pa
    label = ("free membrane" if dead_stress_Pa == 0 else f"dead load {dead_stress_Pa / 1e3:.4g} kPa")
    if np.isfinite(p.pressure_Pa):
        label = f"held pressure {p.pressure_Pa:.4g} Pa"
    ax.plot(lam, phi / 1e3, color="tab:blue", linewidth=2.0, label=f"equilibrium, {label}")
    if np.isfinite(p.stretch):
        ax.plot([p.stretch], [p.voltage_V / 1e3], "o", color="tab:red",
                label=f"pull-in: stretch {p.stretch:.4g}, {p.voltage_V / 1e3:.4g} kV")
    if np.isfinite(p.snap_stretch):
        ax.plot([p.snap_stretch], [p.snap_voltage_V / 1e3], "s", color="tab:purple",
                label=f"lower fold: stretch {p.snap_stretch:.4g}, {p.snap_voltage_V / 1e3:.4g} kV")
    spec = _one(analysis.result, analysis.index)[1]
    ax.plot(lam, phi_b, label="breakdown, E = E_B" + _safety_suffix(spec), **BREAKDOWN_STYLE)
    ax.set_xlabel("stretch $\\lambda$ [-]")
    ax.set_ylabel("voltage $\\phi$ [kV]")
    # a stiffening film's curve shoots up near locking: keep the folds and breakdown in view, not the climb
    tops = [2.0 * p.voltage_V / 1e3] if np.isfinite(p.voltage_V) else []
    finite_b = phi_b[np.isfinite(phi_b)]
    if finite_b.size:
        tops.append(1.3 * float(np.max(finite_b)))
    ax.set_ylim(0, max(tops)) if tops else ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    _legend(ax, fontsize=9, loc="lower right")
    if title:
        ax.set_title(title)
    return ax.figure
