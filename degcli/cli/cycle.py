"""`deg cycle run`: the seed's cycle, end to end."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import CONFIG_HELP, console, out_dir_for, fail, load, warn

app = typer.Typer(help="Compute a DEG cycle.", no_args_is_help=True)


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
    """Compute every stage of the cycle: states, d', energy per cycle and the two figures."""
    cfg, name = load(config)
    from ..config import build_design
    from ..core.cycle import run_seed_cycle
    from ..present.report import cycle_document

    membrane, spec = build_design(cfg)
    result = run_seed_cycle(membrane, spec)

    figures: list[str] = []
    if not no_plot:
        from ..present.figures import save_cycle_figures

        out_dir = out_dir_for(out, name)
        try:
            figures = [str(p) for p in save_cycle_figures(result, name, out_dir, fmt.value)]
        except OSError as exc:
            fail(f"--out: cannot write figures into {out_dir} ({exc.strerror or exc})")

    doc = cycle_document(result, name, cfg.material.name, figures)
    if as_json:
        typer.echo(json.dumps(doc, indent=2))
        return
    from ..present.tables import energy_table, states_table

    con = console()
    con.print(f"[bold]{name}[/bold]: {cfg.material.name}, {cfg.material.model} model")
    con.print(states_table(doc))
    con.print(energy_table(doc))
    resid = doc["balance_residual"]
    colour = "green" if abs(resid) < 1e-9 else "red"
    con.print(f"energy balance residual (mechanical net + electrical net, relative): [{colour}]{resid:.2e}[/{colour}]")
    if doc["infeasible"]:
        con.print(f"[red]infeasible design: state c is already beyond the {doc['d_prime_event']} limit; "
                  "it is discharged at once to the edge of the allowable region[/red]")
    for w in doc["warnings"]:
        warn(w)
    for f in figures:
        con.print(f"saved {f}")
