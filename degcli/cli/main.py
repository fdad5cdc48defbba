"""The `deg` command: one module per subcommand, assembled here."""

from __future__ import annotations

import typer

from . import cycle, fit, limits, materials, optimize, sweep

app = typer.Typer(
    name="deg",
    help="Design dielectric elastomer generator (DEG) cycles: energy per cycle, failure limits, sweeps.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(cycle.app, name="cycle")
app.command("limits")(limits.limits)
app.add_typer(materials.app, name="materials")
app.add_typer(fit.app, name="fit")
app.command("sweep")(sweep.sweep)
app.command("optimize")(optimize.optimize)


def main():
    app()
