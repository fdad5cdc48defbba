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


#: exit status of an internal error (a bug), EX_SOFTWARE of sysexits.h
EXIT_INTERNAL = 70


@app.callback()
def _options(
    debug: bool = typer.Option(False, "--debug", help="Show the Python traceback of an internal error (or set DEG_DEBUG=1)."),
):
    """Design dielectric elastomer generator (DEG) cycles: energy per cycle, failure limits, sweeps."""


def main(argv: list[str] | None = None):
    """Run ``deg``: bad input exits 1 with one line; an internal error exits 70 with one line saying it is a
    bug and how to reproduce it (the traceback with ``--debug`` or ``DEG_DEBUG=1``)."""
    import os
    import shlex
    import sys
    import warnings

    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get("DEG_DEBUG", "") not in ("", "0")
    # numpy's overflow and invalid-value warnings are not for the user: results are checked instead
    warnings.simplefilter("ignore", RuntimeWarning)
    # numpy's RankWarning (ill-conditioned fits are reported in words), without importing numpy for --help
    warnings.filterwarnings("ignore", message=".*poorly conditioned.*")
    try:
        app(args=args, prog_name="deg")
    except SystemExit:
        raise
    except KeyboardInterrupt:
        typer.echo("deg: interrupted", err=True)
        raise SystemExit(130) from None
    except Exception:
        if debug:
            raise
        command = "deg " + " ".join(shlex.quote(a) for a in args)
        typer.echo(f"deg: internal error (a bug in deg, not in your input): please report it with the command "
                   f"`{command}`; add --debug for the traceback", err=True)
        raise SystemExit(EXIT_INTERNAL) from None
