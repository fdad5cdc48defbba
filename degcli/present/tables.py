"""Rich tables for the results of a cycle."""

from __future__ import annotations

import math

from rich.markup import escape
from rich.table import Table

EVENT_WORDS = {
    "tension": "tension lost (s = s_min)",
    "transverse_tension": "transverse tension lost (s2 = s_min)",
    "breakdown": "breakdown (E = E_B/S)",
    "output_voltage": "phi_out reached",
    "relaxed": "relaxed to lambda_min, no limit met (charge held)",
    "none": "no state: none at c to relax from",
}


def _note(note) -> str:
    kind, data = note
    if kind == "event":
        return EVENT_WORDS.get(data, data)
    if kind == "violates":
        return "[red]violates " + ", ".join(data) + "[/red]"
    if kind == "beyond":
        return f"[red]already beyond the {data} limit[/red]"
    return str(data)


def states_table(result, doc: dict, i: int = 0) -> Table:
    """The states of design i of a cycle result (values from its document, labels from the result)."""
    planar = doc.get("loading", "equibiaxial") != "equibiaxial"  # the transverse direction differs
    title = "States of the cycle" + (f" ({result.membrane.loading.label})" if planar else "")
    if "geometry" in doc:
        title += f" (inflated {doc['geometry']['kind']})"
    t = Table(title=title, title_justify="left")
    cols = [("state", "left"), ("stretch", "right"), ("stress\n[kPa]", "right")]
    if planar:
        cols += [("lambda2", "right"), ("s2\n[kPa]", "right")]
    ported = "geometry" in doc  # a balloon or a diaphragm: its pressure and volume
    if ported:
        cols += [("pressure\n[kPa]", "right"), ("volume\n[mL]", "right")]
    cols += [("charge\n[uC]", "right"), ("voltage\n[kV]", "right"), ("true field\n[MV/m]", "right"),
             ("breakdown\n[MV/m]", "right"), ("note", "left")]
    for col, just in cols:
        t.add_column(escape(col), justify=just, no_wrap=(col != "note"))
    from .report import reference_violations

    notes = result.state_notes(i)
    notes.update({key: ("violates", v) for key, v in reference_violations(result, i).items() if v})
    for key, row in doc["states"].items():
        cells = [result.label(key), _fixed(row['stretch'], 4), _fixed(row['nominal_stress_Pa'] / 1e3, 3)]
        if planar:
            cells += [_fixed(row['transverse_stretch'], 4), _fixed(row['transverse_stress_Pa'] / 1e3, 3)]
        if ported:
            cells += [f"{row['pressure_Pa'] / 1e3:.4g}", f"{row['volume_m3'] * 1e6:.4g}"]
        t.add_row(*cells, _fixed(row['charge_C'] * 1e6, 3), _fixed(row['voltage_V'] / 1e3, 3),
                  _fixed(row['true_field_V_per_m'] / 1e6, 3), _fixed(row['breakdown_field_V_per_m'] / 1e6, 3),
                  _note(notes[key]) if key in notes else "")
    return t


def _fixed(x, places: int) -> str:
    """x with ``places`` decimals, without the sign of a value that rounds to zero (s2 = 0 to rounding is 0.000,
    not -0.000)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):  # (no state there)
        return "n/a"
    text = f"{x:.{places}f}"
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def _num(x, fmt=".6g"):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def energy_table(result, doc: dict) -> Table:
    """The energies of a cycle: the shape's own items, then the harvest per volume and mass."""
    e = doc["energy_J"]
    items = result.energy_items()
    t = Table(title="Energy per cycle", title_justify="left")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("unit")
    for key, (label, _) in items.items():
        if key not in ("harvested", "harvested_ideal"):
            t.add_row(escape(label), _num(e[key]), "J")
    t.add_section()
    if doc.get("within_limits", True):
        t.add_row("[bold]harvested (area enclosed)[/bold]", f"[bold]{_num(e['harvested'])}[/bold]", "J")
    else:  # a cycle that leaves its limits: its energy only so labelled
        t.add_row(f"[bold red]harvested if the limits held[/bold red] (violates {escape(doc['violations'][0])})",
                  f"[red]{_num(e['harvested'])}[/red]", "J")
    if "pressure_volume_work_J" in doc:
        t.add_row("  oint p dV: the pressure's net work on the film", _num(doc["pressure_volume_work_J"]), "J")
    t.add_row("  per reference volume", _num(doc["energy_density"]["J_per_m3"]), "J/m^3")
    per_g = doc["energy_density"]["J_per_g"]
    t.add_row("  per mass", "n/a (no density)" if per_g is None else f"{per_g:.6g}", "J/g")
    if "harvest_to_stretch_work" in doc:
        t.add_row("  harvested / stretching work", _num(doc["harvest_to_stretch_work"], ".4g"), "-")
    if "envelope_J" in doc:
        slow = " (infinitely slow)" if "steady_state" in doc else ""
        t.add_row(f"  envelope: the most a cycle within the limits converts{slow}", _num(doc["envelope_J"]), "J")
        frac = doc["fraction_of_envelope"]
        t.add_row("  fraction of the envelope", "n/a: the cycle leaves its limits" if frac is None and
                  doc.get("fraction_of_envelope_reason") else _num(frac, ".4g"), "-")
    if "frequency_Hz" in doc:
        t.add_section()
        t.add_row(f"[bold]at {doc['frequency_Hz']:.4g} Hz[/bold] (period {doc['period_s']:.4g} s)", "", "")
        t.add_row("  average power (harvested x frequency)", _num(doc["power_W"]), "W")
        t.add_row("  efficiency (electrical out / mechanical in, net)", _num(doc["efficiency"], ".4g"), "-")
        first = doc["first_cycle"]["energy_J"]
        t.add_row("  first cycle from a relaxed film: harvested", _num(first["harvested"]), "J")
        t.add_row("  first cycle: dissipated (viscous + leakage)",
                  _num(first["dissipated_viscous"] + first["dissipated_leakage"]), "J")
        if "steady_state" in doc:
            steady = doc["steady_state"]
            found = "found" if steady["found"] else "[red]NOT found[/red]"
            t.add_row(f"  cycles a relaxed film takes to the steady state ({found})",
                      _num(doc["cycles_to_steady_state"], ".6g"), "cycles")
    if "harvested_ideal" in e:
        t.add_section()
        t.add_row(escape(items["harvested_ideal"][0]), _num(e["harvested_ideal"]), "J")
        viol = ", ".join(doc.get("ideal_violations", [])) or ("none" if e["harvested_ideal"] is not None and
                                                              math.isfinite(e["harvested_ideal"]) else "n/a")
        t.add_row("  limits the ideal d violates", viol, "")
    lost = None
    if e.get("charging_stored") is not None and e.get("charging_from_source") is not None:
        lost = e["charging_from_source"] - e["charging_stored"]
    if lost is not None and math.isfinite(lost):
        t.caption = (f"harvested: the energy converted (mechanical in = electrical out, net). Charging from a "
                     f"source at a fixed voltage draws Q phi and stores Q phi / 2: the other {_num(lost, '.4g')} J "
                     "is lost in the charging circuit, and not counted in it.")
        t.caption_justify = "left"
    return t


def subsample(n: int, rows: int) -> list[int]:
    """The indices a table shows of n rows: every row when few, else rows spread evenly."""
    from ..sweeps import spread_indices

    return spread_indices(n, rows)


SWEEP_EXTRA = (("power_W", "power [mW]", 1e-3, ".5g"), ("efficiency", "efficiency", 1, ".4g"),
               ("fraction_of_envelope", "of envelope", 1, ".4g"),
               ("d_prime_event", "d' event", 1, None), ("states.c.breakdown_margin", "E_B/(S E) at c", 1, ".4g"),
               ("states.c.tension_margin_Pa", "s - s_min at c [kPa]", 1e3, ".4g"),
               ("states.c.transverse_tension_margin_Pa", "s2 - s_min at c [kPa]", 1e3, ".4g"))


def sweep_table(axes, cols: dict, best: int | None, rows: int = 21, index=None, total: int | None = None,
                best_row: dict | None = None, width: int = 96) -> Table:
    """A readable subsample of a sweep (every design when few), the best design marked.

    cols: every design's columns; or, with ``index``, only the rows at those indices of a sweep of
    ``total`` designs (a streamed sweep), the best design's row given as ``best_row``; width: the
    characters it may take (columns of the shape's own beyond it are left out; the JSON and data files
    have them all)."""
    import numpy as np

    if index is not None:  # rows of a streamed sweep: make them look like a whole sweep's columns
        index = list(np.asarray(index).tolist())
        if best is not None and best not in index and best_row is not None:
            pos = int(np.searchsorted(index, best))
            index.insert(pos, best)
            cols = {k: np.insert(np.asarray(v, dtype=object if np.asarray(v).dtype == object else float), pos,
                                 best_row[k]) for k, v in cols.items()}
        lookup = {i: j for j, i in enumerate(index)}
        n = total
        picks = index
        cols = {k: _Indexed(v, lookup) for k, v in cols.items()}
    else:
        n = len(cols["energy_J.harvested"])
        picks = subsample(n, rows)
        if best is not None and best not in picks:
            picks = sorted(picks + [best])
    per_g = bool(np.isfinite(np.asarray(cols["energy_density.J_per_g"][picks[0]], float)).any()) if picks else False
    # the shape's own columns that a table shows, when it has them: (column, header, scale, format)
    extra = [(c, h, f, fmt) for c, h, f, fmt in SWEEP_EXTRA if c in cols]
    headers = [(f"{a.path} [{a.unit}]" if a.unit else a.path, "right") for a in axes]
    headers.append(("harvested [J]", "right"))
    if per_g:
        headers.append(("[J/g]", "right"))
    headers += [(h, "left" if h == "d' event" else "right") for _, h, _, _ in extra]
    headers.append(("within limits", "left"))
    rows, styles = [], []
    for i in picks:
        ok = bool(cols["within_limits"][i])
        row = [f"{cols[a.path][i]:.5g}" for a in axes]
        row.append(f"{cols['energy_J.harvested'][i]:.5g}")
        if per_g:
            row.append(f"{cols['energy_density.J_per_g'][i]:.5g}")
        for c, _, scale, fmt in extra:
            v = cols[c][i]
            row.append(str(v) if fmt is None else format(v / scale, fmt))
        row.append("[green]yes[/green]" if ok else "[red]no[/red]")
        if i == best:
            row[-1] += " [bold green]<- best[/bold green]"
        rows.append(row)
        styles.append("bold" if i == best else None)
    # a number is never cut: each column is at least as wide as its values (the headers wrap); where the
    # columns do not fit in the width, the shape's own columns go, the last first
    def least(k):  # a column's least width: its widest value, and its header's longest word
        word = max(len(w) for w in headers[k][0].split())
        return max([word] + [len(r[k]) for r in rows])

    widths = [least(k) for k in range(len(headers) - 1)] + [len("yes <- best")]
    keep = list(range(len(headers)))
    first_extra = len(headers) - 1 - len(extra)
    for k in range(len(headers) - 2, first_extra - 1, -1):
        if sum(widths[j] + 3 for j in keep) + 1 <= width:
            break
        keep.remove(k)
    gone = [headers[k][0] for k in range(len(headers)) if k not in keep]
    t = Table(title=f"Sweep ({len(picks)} of {n} designs shown)", title_justify="left",
              caption=escape(f"not shown for width (in the JSON document and the data file): {', '.join(gone)}") if gone else None,
              caption_justify="left")
    for k in keep:
        header, justify = headers[k]
        t.add_column(escape(header), justify=justify, min_width=widths[k], no_wrap=False)
    for row, style in zip(rows, styles):
        t.add_row(*[row[k] for k in keep], style=style)
    return t


class _Indexed:
    """Rows of a column at some indices of a sweep, read by their index in the sweep."""

    def __init__(self, values, lookup):
        self.values, self.lookup = values, lookup

    def __getitem__(self, i):
        return self.values[self.lookup[i]]


LIMIT_WORDS = {"breakdown": "breakdown", "tension": "tension", "transverse_tension": "transverse tension",
               "instability": "instability (EMI)", "rupture": "rupture"}


def _kpa(pa):
    """A stress in kPa; rounding-level values on a boundary (under a micropascal) shown as 0; n/a where there
    is none (no state)."""
    if pa is None:
        return "n/a"
    return "0" if abs(pa) < 1e-6 else f"{pa / 1e3:.4g}"


def _ratio(x):
    return "inf" if x is None else f"{x:.4g}"


def _colour(slack, warn, counts=True):
    if slack is None:
        return "green"
    if slack < -1e-9:
        return "red" if counts else "magenta"
    return "yellow" if slack <= warn else "green"


def limits_table(result, doc: dict, warn: float) -> Table:
    """Margins at each state and the worst along each leg, coloured by how close they are."""
    force = doc["instability_counts"]
    t = Table(title="Margins (within the limit: a ratio above 1, the tension's s - s_min above 0)",
              title_justify="left",
              caption="leg rows: the worst of each margin along the leg; stretch: where the binding one is worst. "
                      + ("" if force else "EMI is shown (magenta when beyond) but cannot fail a stretch-controlled design."),
              caption_justify="left")
    transverse = any("transverse_tension_margin_Pa" in v for v in doc["states"].values())
    columns = ["where", "stretch", "breakdown E_B/(S E)", "tension s - s_min [kPa]"]
    if transverse:
        columns.append("transverse s2 - s_min [kPa]")
    for col in columns + ["EMI D_EMI/D", "rupture", "in fit range", "binds"]:
        t.add_column(escape(col), justify="left" if col in ("where", "binds") else "right", no_wrap=col == "where")
    rows = [(result.label(k), v, v["stretch"]) for k, v in doc["states"].items()]
    for k in range(len(result.legs)):
        a, b = result.leg_ends(k)
        v = doc["legs"][result.leg_key(k)]
        rows.append((f"{a.label} -> {b.label} (worst)", v["worst"], v["at_stretch"]))
    for label, r, lam in rows:
        sl = r["slack"]
        cells = [
            f"[{_colour(sl['breakdown'], warn)}]{_ratio(r['breakdown_ratio'])}[/]",
            f"[{_colour(sl['tension'], warn)}]{_kpa(r['tension_margin_Pa'])}[/]",
            *([f"[{_colour(sl['transverse_tension'], warn)}]{_kpa(r['transverse_tension_margin_Pa'])}[/]"]
              if transverse else []),
            f"[{_colour(sl['instability'], warn, counts=force)}]{_ratio(r['emi_ratio'])}[/]",
            f"[{_colour(sl['rupture'], warn)}]{_ratio(r['rupture_ratio'])}[/]",
            "yes" if r["in_fit_range"] else "[yellow]no[/yellow]",
        ]
        b = r["binding"]
        t.add_row(label, f"{lam:.4f}", *cells, f"[{_colour(sl[b], warn)}]{LIMIT_WORDS[b]}[/]")
    return t


def window_table(doc: dict) -> Table:
    w = doc["window"]
    t = Table(title="Operating window at lambda_m (state c)", title_justify="left")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    past = set(w.get("past_instability", ()))

    def at(limit, key):  # a limit the rising charge never reaches (past the runaway of a free width)
        v = w[key]
        if v is None or not math.isfinite(v):
            return "none (never reached)"
        text = f"{v / 1e3:.4g}"
        return f"{text} (past the runaway)" if limit in past else text

    rows = [
        ("largest phi_in before breakdown [kV]", at("breakdown", "phi_in_max_breakdown_V")),
        ("largest phi_in before loss of tension [kV]", at("tension", "phi_in_max_tension_V")),
        *([("largest phi_in before the clamped direction goes slack [kV]",
            f"{w['phi_in_max_transverse_tension_V'] / 1e3:.4g}")] if "phi_in_max_transverse_tension_V" in w else []),
        ("phi_in at the EMI limit (voltage control) [kV]", at("instability", "phi_in_max_instability_V")),
        ("binding limit", LIMIT_WORDS[w["binding"]]),
        ("largest charge Q_m [uC]", f"{w['charge_max_C'] * 1e6:.4g}"),
    ]
    if w["phi_in_V"] is not None:
        charge = "n/a (no state holds it)" if w["charge_C"] is None else f"{w['charge_C'] * 1e6:.4g}"
        rows += [("configured phi_in [kV] / Q_m [uC]", f"{w['phi_in_V'] / 1e3:.4g} / {charge}"),
                 ("configured phi_in as a fraction of the largest",
                  "n/a (no phi_in is allowed)" if w["fraction_used"] is None else f"{w['fraction_used']:.3g}")]
    for r in rows:
        t.add_row(escape(r[0]), r[1])
    return t


def fit_table(title: str, rows, extra) -> Table:
    """Fitted parameters with standard errors, then goodness-of-fit lines."""
    t = Table(title=escape(title), title_justify="left")
    t.add_column("parameter")
    t.add_column("value", justify="right")
    t.add_column("std. error", justify="right")
    t.add_column("rel. error", justify="right")
    t.add_column("unit")
    for name, value, err, unit in rows:
        if err == float("inf"):
            t.add_row(escape(name), f"{value:.6g}", "[red]undetermined[/]", "[red]n/a[/]", escape(unit))
            continue
        rel = abs(err / value) if value else float("inf")
        colour = "red" if rel > 0.5 else ("yellow" if rel > 0.1 else "green")
        t.add_row(escape(name), f"{value:.6g}", f"{err:.3g}", f"[{colour}]{rel:.2%}[/]", escape(unit))
    t.add_section()
    for name, text in extra:
        t.add_row(escape(name), escape(text), "", "", "")
    return t


def fit_report_table(report) -> Table:
    """The table of a fit (``fitting.FitReport``): its parameters with standard errors, then how well it fits."""
    from pathlib import Path

    fit = report.fit
    if report.kind == "tensile":
        units = report.parameter_units
        rows = []
        for name, v in fit.parameters.items():
            vals = v if isinstance(v, list) else [v]
            errs = fit.stderr[name] if isinstance(fit.stderr[name], list) else [fit.stderr[name]]
            unit = units[name]
            rows += [(f"{name}.{k}" if isinstance(v, list) else name, x, e, unit) for k, (x, e) in enumerate(zip(vals, errs))]
        extra = [("R^2", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_Pa:.4g} Pa"),
                 ("small-strain shear modulus", f"{fit.shear_modulus_Pa:.6g} Pa")]
        extra += [(f"{c.case} ({Path(c.source).name}, weight {c.weight:g})",
                   f"{c.points} points, stretch {c.stretch_range[0]:.4g} to {c.stretch_range[1]:.4g}, "
                   f"R^2 {c.r2:.6f}, RMSE {c.rmse_Pa:.4g} Pa") for c in fit.per_case]
        extra.append(("time", f"{fit.seconds:.2f} s"))
        title = f"{fit.model} fit of " + ", ".join(f"{Path(c.source).name} ({c.case})" for c in fit.per_case)
    elif report.kind == "viscoelastic":
        rows = []
        for k, (g, eg, tau, et) in enumerate(zip(fit.shear_moduli_Pa, fit.stderr_shear_moduli_Pa,
                                                 fit.relaxation_times_s, fit.stderr_relaxation_times_s)):
            rows += [(f"shear_moduli.{k}", g, eg, "Pa"), (f"relaxation_times.{k}", tau, et, "s")]
        eq = report.document["equilibrium"]
        extra = [("R^2 of the branches' stress", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_Pa:.4g} Pa"),
                 ("equilibrium spring", f"the {eq['model']} model of {eq['config']}"), ("time", f"{fit.seconds:.2f} s")]
        title = f"viscoelastic fit of {report.sources[0]} ({fit.case})"
    elif report.kind == "breakdown":
        powers = range(len(fit.coefficients_V_per_m) - 1, -1, -1)
        rows = [(f"c{p} (lam^{p})", c / 1e6, e / 1e6, "MV/m")
                for p, c, e in zip(powers, fit.coefficients_V_per_m, fit.stderr_V_per_m)]
        extra = [("R^2", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_V_per_m / 1e6:.4g} MV/m"),
                 ("stretch range of the data", f"{fit.stretch_range[0]:.4g} to {fit.stretch_range[1]:.4g}")]
        title = f"breakdown fit of {report.sources[0]}"
    else:
        rows = [("permittivity", fit.permittivity_F_per_m, fit.stderr_F_per_m, "F/m"),
                ("relative permittivity", fit.relative_permittivity, fit.relative_stderr, "")]
        n = report.document["points"]
        extra = [("data", f"{n} points" + (", with stretch" if report.data.get("stretch") is not None else ", unstretched"))]
        title = f"permittivity fit of {report.sources[0]}"
    return fit_table(title, rows, extra)


def compare_table(doc: dict) -> Table:
    """One row per cycle shape: harvest, densities, fraction of the envelope, verdict."""
    rows = doc["rows"]
    per_g = any(r["J_per_g"] is not None for r in rows)
    t = Table(title=f"Cycle shapes (envelope: {_num(doc['envelope_J'])} J, the most a cycle within the limits "
                    "converts)", title_justify="left")
    t.add_column("shape")
    t.add_column(escape("harvested [J]"), justify="right")
    t.add_column(escape("[J/m^3]"), justify="right")
    if per_g:
        t.add_column(escape("[J/g]"), justify="right")
    t.add_column("of envelope", justify="right")
    t.add_column("verdict")
    for r in rows:
        cells = [r["shape"], f"{r['harvested_J']:.6g}", _num(r["J_per_m3"])]
        if per_g:
            cells.append(_num(r["J_per_g"]))
        frac = r["fraction_of_envelope"]
        cells.append("n/a (violates)" if frac is None and not r["within_limits"] else
                     "n/a" if frac is None else f"{frac:.2%}")
        cells.append("[green]within limits[/green]" if r["within_limits"]
                     else f"[red]violates {escape(r['violation'])}[/red]")
        t.add_row(*cells)
    return t


def _si(x, unit):
    return f"{x:.7g} {unit}".rstrip() if x is not None else "n/a"


def optimum_table(doc: dict, variables, in_time: bool = False) -> Table:
    """The optimum: each varied parameter with its bounds, then the objective and the energies (``in_time``:
    the envelope is the infinitely slow cycle's)."""
    t = Table(title="Optimum", title_justify="left")
    t.add_column("parameter")
    t.add_column("value", justify="right")
    t.add_column("bounds", justify="right")
    for v in variables:
        t.add_row(escape(v.path), escape(_si(doc["best"][v.path], v.unit)),
                  escape(f"{v.lower:.5g} .. {v.upper:.5g} {v.unit}".rstrip()))
    t.add_section()
    t.add_row(f"[bold]{escape(doc['objective_name'])}[/bold]", f"[bold]{escape(_si(doc['objective'], doc['objective_unit']))}[/bold]", "")
    if doc["objective_name"] != "harvested":
        t.add_row("harvested per cycle", escape(_si(doc["energy_J"]["harvested"], "J")), "")
    t.add_row("envelope over the same stretches" + (" (infinitely slow)" if in_time else ""),
              escape(_si(doc["envelope_J"], "J")), "")
    frac = doc["fraction_of_envelope"]
    t.add_row("fraction of the envelope", "n/a" if frac is None else f"{frac:.4%}", "")
    return t


def pareto_table(doc: dict, variables) -> Table:
    """The best objective at each value of the traced margin."""
    unit = doc["margin_unit"]
    t = Table(title=f"Best {doc['objective_name']} against the {doc['margin']} margin", title_justify="left")
    t.add_column(escape(f"{doc['margin']} margin" + (f" [{unit}]" if unit else "")), justify="right")
    t.add_column(escape(f"{doc['objective_name']} [{doc['objective_unit']}]"), justify="right")
    for v in variables:
        t.add_column(escape(f"{v.path} [{v.unit}]" if v.unit else v.path), justify="right")
    t.add_column("binding")
    for r in doc["points"]:
        obj = "[red]infeasible[/red]" if r["objective"] is None else f"{r['objective']:.6g}"
        t.add_row(f"{r['margin']:.4g}", obj, *[f"{r[v.path]:.6g}" for v in variables], escape(", ".join(r["binding"])))
    return t


def uq_tables(doc: dict) -> list[Table]:
    """The tables of ``deg uq``: the inputs, the spread of each output, the limits violated, the Sobol
    indices."""
    inputs = Table(title="Uncertain inputs", title_justify="left")
    for c in ("parameter", "design value", "unit", "distribution"):
        inputs.add_column(c, justify="right" if c == "design value" else "left")
    for x in doc["inputs"]:
        inputs.add_row(x["parameter"], f"{x['design_value']:.6g}", x["unit"] or "-", escape(x["description"]))
    out = [inputs]
    spread = Table(title="Spread over the valid samples (Monte-Carlo standard error in brackets)",
                   title_justify="left")
    for c in ("output", "mean", "sd", "p05", "p50", "p95"):
        spread.add_column(c, justify="left" if c == "output" else "right")
    units = {"harvested_J": "harvested [J]", "power_W": "power [W]", "efficiency": "efficiency [-]"}
    for key, label in units.items():
        st = doc.get(key)
        if st is None:
            continue

        def cell(name):
            v, e = st[name], st[f"{name}_stderr"]
            return "n/a" if v is None else f"{v:.5g} ({e:.2g})" if e is not None else f"{v:.5g}"

        spread.add_row(label, *(cell(n) for n in ("mean", "sd", "p05", "p50", "p95")))
    out.append(spread)
    if doc["violations"]:
        viol = Table(title="The limit each violating sample meets first", title_justify="left")
        viol.add_column("limit")
        viol.add_column("samples", justify="right")
        viol.add_column("share", justify="right")
        for k, v in sorted(doc["violations"].items(), key=lambda kv: -kv[1]):
            viol.add_row(k, str(v), f"{100.0 * v / max(doc['samples'] - doc['invalid_samples'], 1):.2f} %")
        out.append(viol)
    for name, label in (("harvested_J", "the harvest"), ("within_limits", "staying within limits")):
        rows = doc["sensitivity"].get(name)
        if not rows:
            continue
        t = Table(title=f"Sobol indices of {label} (95 % interval)", title_justify="left")
        for c in ("input", "first order", "total"):
            t.add_column(c, justify="left" if c == "input" else "right")
        for p, r in rows.items():
            def idx(v, iv):
                return "n/a" if v is None else f"{v:.3f} [{_num(iv[0], '.3f')}, {_num(iv[1], '.3f')}]"

            t.add_row(p, idx(r["first_order"], r["first_order_interval"]), idx(r["total"], r["total_interval"]))
        out.append(t)
    return out
