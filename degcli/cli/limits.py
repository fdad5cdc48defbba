"""`deg limits`: the failure envelope of a design and every margin."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import CONFIG_HELP, SLACK_WITHOUT_CHARGE, console, esc, fail, load, loading_phrase, out_dir_for, warn
from .cycle import FigureFormat

EXIT_VIOLATION = 3


def limits(
    config: Annotated[Optional[Path], typer.Argument(help=CONFIG_HELP, show_default=False)] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document (SI units; null = infinite).")] = False,
    plot: Annotated[bool, typer.Option("--plot", help="Save the allowable-state region with the cycle over it.")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the figure (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    warn_margin: Annotated[float, typer.Option("--warn-margin", help="Slack (ratio - 1) under which a margin shows yellow.")] = 0.1,
    dead_load: Annotated[Optional[str], typer.Option("--dead-load", help="Pull-in under a dead load (on both in-plane directions of an equal-biaxial film, along 1 of a strip): a force per edge (\"2 N\") or a nominal stress (\"10 kPa\").")] = None,
    pressure: Annotated[Optional[str], typer.Option("--pressure", help="A balloon or a diaphragm: pull-in under this held pressure (\"500 Pa\"), with voltage control.")] = None,
):
    """Breakdown, tension, instability and rupture margins of the configured cycle.

    Exit status: 0 within all limits, 3 when the cycle violates a limit, 1 for bad input.
    """
    design = load(config)
    if not 0 <= warn_margin < 1e6:
        fail(f"--warn-margin: must be a finite slack of at least 0, got {warn_margin:g}")
    from ..api import check_limits
    from ..errors import ConfigError

    try:
        report = check_limits(design, dead_load, pressure)
    except ConfigError as exc:
        fail(exc)
    figures = []
    if plot:
        from ..present.figures import region, save_figure

        out_dir = out_dir_for(out, design.name)
        control = design.config.cycle.mechanical_control
        title = f"{design.name}: allowable states ({control} control) and the cycle"
        try:
            figures.append(str(save_figure(region(report.result, title=title), out_dir / f"limits_region.{fmt.value}")))
            if dead_load is not None or pressure is not None:
                from ..present.figures import pull_in_figure

                a = report.analysis
                held = (f"a held pressure of {a.pull_in.pressure_Pa:.4g} Pa" if pressure is not None else
                        f"{a.dead_load_N_per_edge:.4g} N per edge ({a.pull_in.dead_stress_Pa / 1e3:.4g} kPa)")
                fig = pull_in_figure(a, title=f"{design.name}: voltage-stretch curve under {held}")
                figures.append(str(save_figure(fig, out_dir / f"pull_in.{fmt.value}")))
        except OSError as exc:
            fail(f"--out: cannot write the figure into {out_dir} ({exc.strerror or exc})")
    doc = report.to_dict(figures)
    code = 0 if report.within_limits else EXIT_VIOLATION
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        raise typer.Exit(code)

    from ..present.tables import limits_table, window_table

    name, cfg = design.name, design.config
    con = console()
    control = ("force control: the driver imposes the force, so electromechanical instability fails a design"
               if doc["mechanical_control"] == "force" else "pressure control: the chamber holds the pressure, so "
               "past the pressure's limit point (snap-through) instability fails a design"
               if doc["mechanical_control"] == "pressure" else "stretch control: the driver imposes the stretch, but "
               "nothing holds the width, so instability (EMI) fails a design" if doc["instability_counts"] else
               "stretch control: the driver imposes the stretch, so instability (EMI) is "
               "reported but does not fail a design")
    con.print(f"[bold]{esc(name)}[/bold]: {esc(cfg.material.name)}{loading_phrase(doc)}; {control}")
    con.print(limits_table(report.result, doc, warn_margin))
    con.print(window_table(doc))
    w = doc["window"]
    if w["phi_in_V"] is None:
        con.print(f"At lambda_m = {cfg.cycle.lambda_m:g} the {design.shape} cycle charges the film to the edge: "
                  f"{w['charge_max_C'] * 1e6:.4g} uC ({w['phi_in_max_V'] / 1e3:.4g} kV), bounded by {w['binding'].replace('_', ' ')}.")
    elif w["charge_C"] is None:  # a free width at a voltage it cannot hold
        con.print(f"At lambda_m = {cfg.cycle.lambda_m:g} no state holds phi_in = {w['phi_in_V'] / 1e3:.4g} kV: the "
                  f"strip runs away at {w['phi_in_max_V'] / 1e3:.4g} kV ({w['charge_max_C'] * 1e6:.4g} uC).")
    else:
        con.print(f"At lambda_m = {cfg.cycle.lambda_m:g}, phi_in = {w['phi_in_V'] / 1e3:.4g} kV loads "
                  f"Q_m = {w['charge_C'] * 1e6:.4g} uC; the film can take up to {w['charge_max_C'] * 1e6:.4g} uC "
                  f"({w['phi_in_max_V'] / 1e3:.4g} kV) before {w['binding'].replace('_', ' ')}.")
    if doc["envelope_J"] is not None:
        share = (f"this cycle converts {doc['fraction_of_envelope']:.2%} of it" if doc["fraction_of_envelope"] is not None
                 else "this cycle leaves the limits, so it is no fraction of it")
        con.print(f"The allowable region between stretch {cfg.cycle.lambda_min:g} and {cfg.cycle.lambda_m:g} holds "
                  f"{doc['envelope_J']:.6g} J per cycle; {share}.")
    p = doc["pull_in"]
    loaded = p["dead_load_Pa"] > 0 or p.get("pressure_Pa", 0) > 0
    resting = "the film" if p["start_stretch"] is None else f"resting at stretch {p['start_stretch']:.4f} uncharged,"
    who = (f"under a held pressure of {p['pressure_Pa']:.4g} Pa (voltage control), " + resting if "pressure_Pa" in p
           else f"under a dead load of {p['dead_load_N_per_edge']:.4g} N per edge ({p['dead_load_Pa'] / 1e3:.4g} "
           "kPa), " + resting if loaded else "free membrane (s = 0, voltage control):")
    if loaded and p["start_stretch"] is None:
        con.print(f"{who} is pulled beyond the stretches searched: the load alone is more than the film holds")
    elif p["stretch"] is None:
        con.print(f"{who} no pull-in in the stretch range searched")
    else:
        msg = (f"{who} pull-in at stretch {p['stretch']:.4f}, "
               f"{p['voltage_V'] / 1e3:.4g} kV")
        if p["snap_stretch"] is not None:
            msg += (f"; it stiffens again: lower fold (local minimum) at stretch "
                    f"{p['snap_stretch']:.4f}, {p['snap_voltage_V'] / 1e3:.4g} kV")
        con.print(msg)
    snap = doc.get("snap_through")
    if snap is not None:
        kind = doc["geometry"]["kind"]
        if snap["stretch"] is None:
            con.print(f"the uncharged {kind}'s pressure rises over the stretches searched: no snap-through")
        else:
            msg = (f"uncharged {kind}: the pressure peaks at {snap['pressure_Pa'] / 1e3:.4g} kPa (stretch "
                   f"{snap['stretch']:.4f}), where it snaps through under pressure control")
            if snap["lower_stretch"] is not None:
                msg += (f"; it stiffens again: lower fold at stretch {snap['lower_stretch']:.4f}, "
                        f"{snap['lower_pressure_Pa'] / 1e3:.4g} kPa")
            con.print(msg)
    for wmsg in doc["warnings"]:
        warn(wmsg)
    if "frequency_Hz" in doc:
        con.print(f"limits along the cycle run in time at {doc['frequency_Hz']:.4g} Hz (its periodic steady state), "
                  "with the stress of the viscoelastic branches in the tension limit")
    if doc.get("slack_without_charge"):
        con.print(f"[yellow]{SLACK_WITHOUT_CHARGE}[/yellow]")
    if doc["within_limits"]:
        con.print("[bold green]verdict: the cycle is within all limits[/bold green]")
    else:
        con.print(f"[bold red]verdict: the cycle violates {doc['violations'][0]}[/bold red]"
                  + (f" (and {len(doc['violations']) - 1} more: " + "; ".join(doc["violations"][1:]) + ")"
                     if len(doc["violations"]) > 1 else ""))
    for f in figures:
        con.print(f"saved {esc(f)}")
    raise typer.Exit(code)
