"""The `deg` command: one module per subcommand, assembled here."""

from __future__ import annotations

import os

# The engine's arithmetic is elementwise; OpenBLAS's idle threads only cost start-up CPU (about 60 ms
# here). A user's own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import typer  # noqa: E402

from . import cycle, fit, limits, materials, optimize, sweep, uq  # noqa: E402

app = typer.Typer(
    name="deg",
    help="Design dielectric elastomer generator (DEG) cycles: energy per cycle, failure limits, sweeps.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
app.add_typer(cycle.app, name="cycle")
app.command("limits")(limits.limits)
app.add_typer(materials.app, name="materials")
app.add_typer(fit.app, name="fit")
app.command("sweep")(sweep.sweep)
app.command("optimize")(optimize.optimize)
app.command("uq")(uq.uq)


#: exit status of an internal error (a bug), EX_SOFTWARE of sysexits.h
EXIT_INTERNAL = 70


def _version(value: bool):
    if value:
        from .. import __version__

        typer.echo(f"deg {__version__}")
        raise typer.Exit()


@app.callback()
def _options(
    debug: bool = typer.Option(False, "--debug", help="Show the Python traceback of an internal error (or set DEG_DEBUG=1)."),
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print deg's version and exit."),
):
    """Design dielectric elastomer generator (DEG) cycles: energy per cycle, failure limits, sweeps."""


def main(argv: list[str] | None = None):
    """Run ``deg``: bad input exits 1 with one line; an internal error exits 70 with one line saying it is a
    bug and how to reproduce it (the traceback with ``--debug`` or ``DEG_DEBUG=1``)."""
    import shlex
    import sys
    import warnings

    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get("DEG_DEBUG", "") not in ("", "0")
    # numpy's overflow and invalid-value warnings are not for the user: results are checked instead
    warnings.simplefilter("ignore", RuntimeWarning)
    import degcli

    degcli.reuse_freed_memory()  # a batch's arrays reuse what the last one freed (degcli.memory)
    # numpy's RankWarning (ill-conditioned fits are reported in words), without importing numpy for --help
    warnings.filterwarnings("ignore", message=".*poorly conditioned.*")
    try:  # typer vendors click from 0.16 on
        from typer._click import exceptions as click_exceptions
    except ImportError:
        from click import exceptions as click_exceptions

    no_args = getattr(click_exceptions, "NoArgsIsHelpError", ())
    previous = _on_signals()
    from ..errors import Interrupted

    try:
        command = typer.main.get_command(app)
        if os.environ.get("DEG_ENGINE"):  # checked before any work (no numpy, no numba imported for it)
            from .. import engine

            try:
                engine()
            except ValueError as exc:
                typer.echo(f"deg: error: {exc}", err=True)
                raise SystemExit(1) from None
        repeated = _repeated_option(command, args)
        if repeated:
            typer.echo(f"deg: error: {repeated}", err=True)
            raise SystemExit(1)
        code = command(args=args, prog_name="deg", standalone_mode=False)
        if isinstance(code, int) and not isinstance(code, bool):  # typer.Exit(code), returned outside standalone mode
            raise SystemExit(code)
    except typer.Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except no_args as exc:  # `deg` or `deg cycle` alone: the help
        typer.echo(exc.ctx.get_help())
        raise SystemExit(0) from None
    except click_exceptions.UsageError as exc:
        # a mistyped command or option is bad input too: one line, exit 1
        where = f" (see {exc.ctx.command_path} --help)" if exc.ctx is not None else ""
        typer.echo(f"deg: error: {exc.format_message()}{where}", err=True)
        raise SystemExit(1) from None
    except typer.Abort:
        typer.echo("deg: aborted", err=True)
        raise SystemExit(1) from None
    except click_exceptions.ClickException as exc:
        typer.echo(f"deg: error: {exc.format_message()}", err=True)
        raise SystemExit(1) from None
    except SystemExit:
        raise
    except (KeyboardInterrupt, Interrupted) as exc:
        signal_name, code = ("SIGINT", 130) if isinstance(exc, KeyboardInterrupt) else (exc.signal_name, exc.exit_code)
        typer.echo(f"deg: interrupted ({signal_name})", err=True)
        raise SystemExit(code) from None
    except Exception:
        command = "deg " + " ".join(shlex.quote(a) for a in args)
        if debug:
            import traceback

            traceback.print_exc()
        typer.echo(f"deg: internal error (a bug in deg, not in your input): please report it with the command "
                   f"`{command}`" + ("" if debug else "; add --debug for the traceback"), err=True)
        raise SystemExit(EXIT_INTERNAL) from None
    finally:
        if argv is not None:  # run in-process (a test, a notebook): the caller's handlers back
            _restore_signals(previous)


def _repeated_option(command, args: list[str]) -> str | None:
    """What is wrong when an option that takes one value is given more than once (the parser would keep the
    last and drop the others without a word), else None."""
    path = ["deg"]
    i = 0
    while hasattr(command, "commands"):  # a group: its own options, then a subcommand's name
        while i < len(args) and args[i].startswith("-"):
            i += 1
        if i >= len(args) or args[i] not in command.commands:
            return None  # help, or an unknown command: the parser says so
        path.append(args[i])
        command = command.commands[args[i]]
        i += 1
    takes_value = {}
    for param in command.params:
        if getattr(param, "param_type_name", "") == "option" and not param.is_flag and not param.multiple:
            for name in param.opts:
                takes_value[name] = param.opts[0]
    given: dict[str, list[str]] = {}
    while i < len(args):
        token = args[i]
        if token == "--":
            break
        name, eq, value = token.partition("=")
        if name in takes_value:
            if not eq:
                i += 1
                value = args[i] if i < len(args) else ""
            given.setdefault(takes_value[name], []).append(value)
        i += 1
    for name, values in given.items():
        if len(values) > 1:
            hint = " (give each file its case as FILE:CASE)" if name == "--mode" and path[1:2] == ["fit"] else ""
            return (f"{name} given {len(values)} times ({', '.join(map(repr, values))}); {' '.join(path)} takes it "
                    f"once{hint}")
    return None


def _on_signals():
    """SIGINT and SIGTERM (what a batch scheduler and ``timeout`` send) stop a command alike: as
    :class:`~degcli.errors.Interrupted`, which every writer cleans up after, and which the command line reports
    in one line with exit 128 + the signal's number."""
    import signal

    from ..errors import Interrupted

    def stop(signum, frame):
        name = signal.Signals(signum).name
        raise Interrupted(name, 128 + signum)

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, stop)
        except (ValueError, OSError):  # not the main thread (deg called from a thread): left as they are
            pass
    return previous


def _restore_signals(previous: dict):
    """The handlers as they were before :func:`_on_signals` (deg run in-process: a test, a notebook)."""
    import signal

    for sig, handler in previous.items():
        signal.signal(sig, handler)
