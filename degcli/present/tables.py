"""Rich tables for the results of a cycle."""

from __future__ import annotations

from rich.markup import escape
from rich.table import Table

EVENT_WORDS = {
    "tension": "tension lost (s = s_min)",
    "breakdown": "breakdown (E = E_B/S)",
    "output_voltage": "phi_out reached",
    "relaxed": "relaxed, no limit met",
}
STATE_LABELS = {"a": "a", "b": "b", "c": "c", "d_prime": "d'", "d_ideal": "d (ideal)"}


def states_table(doc: dict) -> Table:
    t = Table(title="States of the cycle", title_justify="left")
    for col, just in (("state", "left"), ("stretch", "right"), ("stress\n[kPa]", "right"),
                      ("charge\n[uC]", "right"), ("voltage\n[kV]", "right"), ("true field\n[MV/m]", "right"),
                      ("breakdown\n[MV/m]", "right"), ("note", "left")):
        t.add_column(escape(col), justify=just, no_wrap=(col != "note"))
    for key, row in doc["states"].items():
        note = ""
        if key == "d_prime":
            note = EVENT_WORDS[doc["d_prime_event"]]
        elif key == "d_ideal" and doc["ideal_violations"]:
            note = "[red]violates " + ", ".join(doc["ideal_violations"]) + "[/red]"
        elif key == "c" and doc["infeasible"]:
            note = f"[red]already beyond the {doc['d_prime_event']} limit[/red]"
        t.add_row(
            STATE_LABELS[key], f"{row['stretch']:.4f}", f"{row['nominal_stress_Pa'] / 1e3:.3f}",
            f"{row['charge_C'] * 1e6:.3f}", f"{row['voltage_V'] / 1e3:.3f}",
            f"{row['true_field_V_per_m'] / 1e6:.3f}", f"{row['breakdown_field_V_per_m'] / 1e6:.3f}", note,
        )
    return t


def energy_table(doc: dict) -> Table:
    e = doc["energy_J"]
    t = Table(title="Energy per cycle", title_justify="left")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("unit")
    rows = [
        ("mechanical work a -> b (stretching)", e["stretch_work"], "J"),
        ("stored by charging b -> c (Q_m phi_in / 2)", e["charging_stored"], "J"),
        ("drawn from the source (Q_m phi_in)", e["charging_from_source"], "J"),
        ("mechanical work c -> d' (on the film)", e["relax_work_c_to_d"], "J"),
        ("mechanical work d' -> a (on the film)", e["mechanical_work_d_to_a"], "J"),
        ("electrical energy out d' -> a", e["electrical_out_d_to_a"], "J"),
    ]
    for name, value, unit in rows:
        t.add_row(name, f"{value:.6g}", unit)
    t.add_section()
    t.add_row("[bold]harvested (area enclosed)[/bold]", f"[bold]{e['harvested']:.6g}[/bold]", "J")
    t.add_row("  per reference volume", f"{doc['energy_density']['J_per_m3']:.6g}", "J/m^3")
    per_g = doc["energy_density"]["J_per_g"]
    t.add_row("  per mass", "n/a (no density)" if per_g is None else f"{per_g:.6g}", "J/g")
    t.add_row("  harvested / stretching work", f"{doc['harvest_to_stretch_work']:.4g}", "-")
    t.add_section()
    viol = ", ".join(doc["ideal_violations"]) or "none"
    t.add_row("ideal cycle a-b-c-d harvest", f"{e['harvested_ideal']:.6g}", "J")
    t.add_row("  limits the ideal d violates", viol, "")
    return t


def _subsample(n: int, rows: int) -> list[int]:
    if n <= rows:
        return list(range(n))
    import numpy as np

    return sorted(set(np.linspace(0, n - 1, rows).round().astype(int).tolist()))


def sweep_table(axes, cols: dict, best: int | None, rows: int = 21) -> Table:
    """A readable subsample of a sweep (every design when few), the best design marked."""
    n = len(cols["energy_J.harvested"])
    picks = _subsample(n, rows)
    if best is not None and best not in picks:
        picks = sorted(picks + [best])
    t = Table(title=f"Sweep ({len(picks)} of {n} designs shown)", title_justify="left")
    for a in axes:
        t.add_column(escape(f"{a.path} [{a.unit}]" if a.unit else a.path), justify="right")
    per_g = any(v == v for v in cols["energy_density.J_per_g"][:1])  # not nan
    t.add_column(escape("harvested [J]"), justify="right")
    if per_g:
        t.add_column(escape("[J/g]"), justify="right")
    t.add_column("d' event", min_width=14, no_wrap=True)
    t.add_column(escape("E_B/(S E) at c"), justify="right")
    t.add_column(escape("s - s_min at c [kPa]"), justify="right")
    t.add_column("within limits")
    for i in picks:
        ok = bool(cols["within_limits"][i])
        row = [f"{cols[a.path][i]:.5g}" for a in axes]
        row.append(f"{cols['energy_J.harvested'][i]:.5g}")
        if per_g:
            row.append(f"{cols['energy_density.J_per_g'][i]:.5g}")
        row += [str(cols["d_prime_event"][i]), f"{cols['states.c.breakdown_margin'][i]:.4g}",
                f"{cols['states.c.tension_margin_Pa'][i] / 1e3:.4g}", "[green]yes[/green]" if ok else "[red]no[/red]"]
        style = "bold" if i == best else None
        if i == best:
            row[-1] += " [bold green]<- best[/bold green]"
        t.add_row(*row, style=style)
    return t


LIMIT_WORDS = {"breakdown": "breakdown", "tension": "tension", "instability": "instability (EMI)",
               "rupture": "rupture"}


def _kpa(pa):
    """A stress in kPa; rounding-level values on a boundary (under a micropascal) shown as 0."""
    return "0" if abs(pa) < 1e-6 else f"{pa / 1e3:.4g}"


def _ratio(x):
    return "inf" if x is None else f"{x:.4g}"


def _colour(slack, warn, counts=True):
    if slack is None:
        return "green"
    if slack < -1e-9:
        return "red" if counts else "magenta"
    return "yellow" if slack <= warn else "green"


def limits_table(doc: dict, warn: float) -> Table:
    """Margins at each state and the worst along each leg, coloured by how close they are."""
    force = doc["mechanical_control"] == "force"
    t = Table(title="Margins (ratios: above 1 is within the limit)", title_justify="left",
              caption="leg rows: the worst of each margin along the leg; stretch: where the binding one is worst. "
                      + ("" if force else "EMI is shown (magenta when beyond) but cannot fail a stretch-controlled design."),
              caption_justify="left")
    for col in ("where", "stretch", "breakdown E_B/(S E)", "tension s - s_min [kPa]", "EMI D_EMI/D",
                "rupture", "in fit range", "binds"):
        t.add_column(escape(col), justify="left" if col in ("where", "binds") else "right", no_wrap=col == "where")
    rows = [(STATE_LABELS[k], v, v["stretch"]) for k, v in doc["states"].items()]
    leg_labels = {"a_b": "a -> b", "b_c": "b -> c", "c_d_prime": "c -> d'", "d_prime_a": "d' -> a"}
    rows += [(f"{leg_labels[k]} (worst)", v["worst"], v["at_stretch"]) for k, v in doc["legs"].items()]
    for label, r, lam in rows:
        sl = r["slack"]
        cells = [
            f"[{_colour(sl['breakdown'], warn)}]{_ratio(r['breakdown_ratio'])}[/]",
            f"[{_colour(sl['tension'], warn)}]{_kpa(r['tension_margin_Pa'])}[/]",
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
    rows = [
        ("largest phi_in before breakdown [kV]", f"{w['phi_in_max_breakdown_V'] / 1e3:.4g}"),
        ("largest phi_in before loss of tension [kV]", f"{w['phi_in_max_tension_V'] / 1e3:.4g}"),
        ("phi_in at the EMI limit (voltage control) [kV]", f"{w['phi_in_max_instability_V'] / 1e3:.4g}"),
        ("binding limit", LIMIT_WORDS[w["binding"]]),
        ("largest charge Q_m [uC]", f"{w['charge_max_C'] * 1e6:.4g}"),
        ("configured phi_in [kV] / Q_m [uC]", f"{w['phi_in_V'] / 1e3:.4g} / {w['charge_C'] * 1e6:.4g}"),
        ("configured phi_in as a fraction of the largest", f"{w['fraction_used']:.3g}"),
    ]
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
        rel = abs(err / value) if value else float("inf")
        colour = "red" if rel > 0.5 else ("yellow" if rel > 0.1 else "green")
        t.add_row(escape(name), f"{value:.6g}", f"{err:.3g}", f"[{colour}]{rel:.2%}[/]", escape(unit))
    t.add_section()
    for name, text in extra:
        t.add_row(escape(name), escape(text), "", "", "")
    return t
