"""`deg cycle run` and `deg cycle compare`: one cycle end to end, or every shape side by side."""

from __future__ import annotations

import math

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import CONFIG_HELP, SLACK_WITHOUT_CHARGE, console, esc, fail, load, loading_phrase, out_dir_for, warn

app = typer.Typer(help="Compute a DEG cycle.", no_args_is_help=True, rich_markup_mode=None)


class FigureFormat(str, Enum):
    png = "png"
    svg = "svg"
    pdf = "pdf"


@app.command("run")
def run(
    config: Annotated[Optional[Path], typer.Argument(help=CONFIG_HELP, show_default=False)] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the figures (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Skip the figures (matplotlib is not imported).")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document (SI units) instead of tables.")] = False,
):
    """Compute every stage of the cycle: states, energy per cycle and the two figures."""
    design = load(config)
    from ..api import run_cycle

    run = run_cycle(design)
    figures: list[str] = []
    if not no_plot:
        from ..present.figures import save_cycle_figures

        out_dir = out_dir_for(out, design.name)
        try:
            figures = [str(p) for p in save_cycle_figures(run.result, design.name, out_dir, fmt.value)]
        except OSError as exc:
            fail(f"--out: cannot write figures into {out_dir} ({exc.strerror or exc})")

    doc = run.to_dict(figures)
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        return
    from ..present.tables import energy_table, states_table

    con = console()
    con.print(f"[bold]{esc(design.name)}[/bold]: {esc(design.material_name)}, {design.model} model"
              + ("" if design.shape == "seed" else f", {design.shape} cycle") + loading_phrase(doc))
    # the verdict first: a cycle that leaves its limits is not the success its energies alone would say
    if doc["within_limits"]:
        con.print("[bold green]verdict: within all limits[/bold green]")
    else:
        con.print("[bold red]verdict: violates " + "; ".join(map(esc, doc["violations"]))
                  + "[/bold red] (its energies below hold only if the limits did; deg limits for every margin)")
    con.print(states_table(run.result, doc))
    con.print(energy_table(run.result, doc))
    p = doc["peak"]
    if p["voltage_V"] is None:  # a leg without states: no peak to size the insulation from
        con.print("peak voltage and true field: n/a (not every state of the cycle exists)")
    else:
        con.print(f"peak voltage {p['voltage_V'] / 1e3:.4g} kV on {esc(p['voltage_leg'])} (stretch "
                  f"{p['voltage_stretch']:.4g}); peak true field {p['true_field_V_per_m'] / 1e6:.4g} MV/m on "
                  f"{esc(p['true_field_leg'])} (stretch {p['true_field_stretch']:.4g})")
    resid = doc["balance_residual"]
    timed = "steady_state" in doc
    terms = "mechanical + electrical - dissipated - stored" if timed else "mechanical net + electrical net"
    if resid is None or not math.isfinite(resid):
        con.print(f"energy balance residual ({terms}, relative): n/a (no cycle to close)")
    else:
        colour = "green" if abs(resid) < (1e-6 if timed else 1e-9) else "red"
        con.print(f"energy balance residual ({terms}, relative): [{colour}]{resid:.2e}[/{colour}]")
    if timed and not doc["steady_state"]["found"]:
        con.print(f"[red]the periodic steady state was not found (change over a cycle "
                  f"{doc['steady_state']['change']:.2e} after {doc['steady_state']['iterations']} iterations): the "
                  "figures are of the last cycle computed[/red]")
    if doc.get("slack_without_charge"):
        con.print(f"[yellow]{SLACK_WITHOUT_CHARGE}[/yellow]")
    if doc.get("infeasible"):
        con.print(f"[red]infeasible design: state c is already beyond the {doc['d_prime_event']} limit; "
                  "it is discharged at once to the edge of the allowable region[/red]")
    for w in doc["warnings"]:
        warn(w)
    for f in figures:
        con.print(f"saved {esc(f)}")


@app.command("compare")
def compare(
    config: Annotated[Optional[Path], typer.Argument(help=CONFIG_HELP, show_default=False)] = None,
    shapes: Annotated[Optional[str], typer.Option("--shapes", help="Comma-separated cycle shapes (default: every shape).")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the figures (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Skip the figures.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the rows as one JSON document (SI units).")] = False,
):
    """Run the design as several cycle shapes: harvest, fraction of the envelope and verdict of each, and
    every path over the allowable region in both planes."""
    design = load(config)
    from ..api import compare as run_compare
    from ..errors import ConfigError

    names = None if shapes is None else [x.strip() for x in shapes.split(",") if x.strip()]
    try:
        comparison = run_compare(design, names)
    except ConfigError as exc:
        fail(exc)
    figures: list[str] = []
    if not no_plot:
        from ..present.figures import save_compare_figures

        out_dir = out_dir_for(out, design.name)
        results = {name: run.result for name, run in comparison.runs.items()}
        try:
            figures = [str(p) for p in save_compare_figures(results, design.name, out_dir, fmt.value)]
        except OSError as exc:
            fail(f"--out: cannot write figures into {out_dir} ({exc.strerror or exc})")
    doc = comparison.to_dict(figures)
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        return
    from ..present.tables import compare_table

    con = console()
    c = design.config.cycle
    con.print(f"[bold]{esc(design.name)}[/bold]: {esc(design.material_name)}, stretch {c.lambda_min:g} -> {c.lambda_m:g}")
    ok = [r["shape"] for r in doc["rows"] if r["within_limits"]]
    con.print(f"verdict: {len(ok)} of {len(doc['rows'])} shapes within limits"
              + (f" ({', '.join(ok)})" if ok else "") + "; a violating shape's energy is not a fraction of the envelope")
    con.print(compare_table(doc))
    for name, why in doc["skipped"].items():
        warn(f"{name} cycle not run: {why}")
    for f in figures:
        con.print(f"saved {esc(f)}")
