"""`deg sweep`: 1-D and 2-D design sweeps on the batch engine."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import asking_to_replace, console, esc, fail, load, out_dir_for, progress_bar, warn
from .cycle import FigureFormat


#: the most designs a --json document holds
JSON_LIMIT = 100_000


def sweep(
    params: Annotated[list[str], typer.Argument(metavar="PARAM", help="A TOML config first, as for every command (or --config; default: the bundled seed config), then the parameters to sweep: NAME (lambda_m, phi_in, L3, mu, ... or a dotted path such as cycle.lambda_m) with --from/--to, or NAME=LOW..HIGH[:STEPS[:log]] each (lambda_m=1.5..5:200 \"L3=0.2 mm..2 mm:50\"): an N-dimensional grid.")],
    start: Annotated[Optional[str], typer.Option("--from", help="First value (units allowed: \"0.5 kV\").")] = None,
    stop: Annotated[Optional[str], typer.Option("--to", help="Last value.")] = None,
    steps: Annotated[int, typer.Option("--steps", help="Points per axis.")] = 100,
    log: Annotated[bool, typer.Option("--log", help="Logarithmic spacing: of the first parameter (NAME with --from/--to), or of each parameter named after it (--log phi_in, with phi_in=LOW..HIGH among the PARAMs; the same as :log in its spec).")] = False,
    param2: Annotated[Optional[str], typer.Option("--and", help="Second parameter: a 2-D grid.")] = None,
    start2: Annotated[Optional[str], typer.Option("--from2", help="First value of the second parameter.")] = None,
    stop2: Annotated[Optional[str], typer.Option("--to2", help="Last value of the second parameter.")] = None,
    steps2: Annotated[Optional[int], typer.Option("--steps2", help="Points on the second axis (default: --steps).")] = None,
    log2: Annotated[bool, typer.Option("--log2", help="Logarithmic spacing on the second axis.")] = False,
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML config (default: the bundled seed config).")] = None,
    csv_path: Annotated[Optional[Path], typer.Option("--csv", help="Write every design to this CSV file (SI units).")] = None,
    out_data: Annotated[Optional[Path], typer.Option("--out-data", help="Stream every design to this .parquet (or .csv) file as it is computed, in bounded memory; with --scheduler, a folder of that name with one part per chunk, each written by its worker. Needs pyarrow (the [scale] extra).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --csv or --out-data file (and start an interrupted --out-data sweep over).")] = False,
    resume: Annotated[bool, typer.Option("--resume", help="Go on with an interrupted --out-data sweep (SIGINT, SIGTERM, SIGKILL, a lost machine) from its last finished chunk: the same command with --resume. The file is the same as an uninterrupted run's; a changed config, grid or deg version is refused.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print every design as JSON instead of tables.")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the figure (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Skip the figure.")] = False,
    sample: Annotated[Optional[int], typer.Option("--sample", help="Instead of the grid, this many designs sampled in its box (sensitivity studies).")] = None,
    method: Annotated[Optional[str], typer.Option("--method", help="Sampling of --sample: lhs (Latin hypercube, the default), sobol or random.")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed of --sample (default 0).")] = None,
    envelope: Annotated[bool, typer.Option("--envelope", help="Also each design's envelope (the most a cycle within its limits converts) and the fraction of it harvested: a second run of every design.")] = False,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Run the chunks on dask: \"dask\" (threads on this machine) or a dask.distributed scheduler address, tcp://HOST:8786 (the [scale] extra).")] = None,
):
    """Sweep parameters over a grid (one, two with --and, or N as NAME=LOW..HIGH:STEPS), or --sample a box:
    harvest, events and margins for every design."""
    if params and (params[0].lower().endswith(".toml") or Path(params[0]).is_file()):
        if config is not None:
            fail(f"CONFIG: given twice ({params[0]} and --config {config})")
        config, params = Path(params[0]), params[1:]
        if not params:
            fail("PARAM: missing; name a parameter to sweep after the config (e.g. lambda_m=1.5..5:50)")
    design = load(config)
    from ..api import sweep as run_sweep
    from ..errors import ConfigError
    from ..sweeping import MEMORY_LIMIT, SweepInterrupted, TooManyDesigns

    try:
        axes = _axes(design, params, start, stop, steps, log, param2, start2, stop2, steps2, log2)
        if sample is None and (method is not None or seed is not None):
            raise ConfigError(f"{'--method' if method is not None else '--seed'}: sets how --sample draws its designs; "
                              "give --sample N (a grid has neither)")
    except ConfigError as exc:
        fail(exc)
    method, seed = "lhs" if method is None else method, 0 if seed is None else seed
    progress, stop_bar = progress_bar(0, "designs", enabled=not as_json)
    # a --json document holds every row; a table or a figure alone can do with the summary of a huge sweep
    call = dict(sample=sample, method=method, seed=seed, out_data=out_data, scheduler=scheduler, resume=resume,
                envelope=envelope, max_designs=min(JSON_LIMIT, MEMORY_LIMIT) if as_json else None, csv=csv_path,
                summary_beyond_memory=not as_json, progress=progress)
    try:  # a resume replaces what its run would have (and refuses a file with nothing to resume): not asked about
        result = asking_to_replace(lambda f: run_sweep(design, axes, force=f, **call), force,
                                   [(None if resume else out_data, "--out-data", True), (csv_path, "--csv", False)])
    except TooManyDesigns as exc:
        if exc.parameter == "max_designs":
            fail(f"--json: {exc.designs} designs are too many for one JSON document (at most "
                 f"{min(JSON_LIMIT, MEMORY_LIMIT)}); stream them with --out-data FILE.parquet")
        fail(exc)
    except SweepInterrupted as exc:
        stop_bar()
        if exc.out_data is None:
            typer.echo(f"deg: interrupted ({exc.signal_name}): the sweep of {exc.designs} designs stopped; nothing "
                       "was written", err=True)
        else:
            typer.echo(f"deg: interrupted ({exc.signal_name}): the sweep to {exc.out_data} stopped with {exc.done} "
                       f"of {exc.designs} designs done, kept in {exc.work_folder}; run the same command with "
                       "--resume to go on", err=True)
        raise typer.Exit(exc.exit_code) from None
    except ConfigError as exc:
        fail(exc)
    finally:
        stop_bar()
    n = len(result)

    figures = []
    if not no_plot and result.columns is None:
        warn(f"no figure for {n} designs (more than {MEMORY_LIMIT}): " + (
            f"plot them from {out_data}" if out_data is not None else "stream them with --out-data FILE to plot them"))
    elif not no_plot:  # a map over one or two axes; a sample, or more axes: the harvest against each input
        from ..present.sweep_figures import save_sweep_figure

        out_dir = out_dir_for(out, design.name)
        try:
            figures.append(str(save_sweep_figure(result, out_dir, fmt.value)))
        except OSError as exc:
            fail(f"--out: cannot write the figure into {out_dir} ({exc.strerror or exc})")

    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(result.to_dict(figures), indent=None))
        return
    from ..present.tables import sweep_table

    con = console()
    grid, plan = result.axes, result.plan
    shape = (f"{plan.method} sample" if plan is not None else " x ".join(str(a.values.size) for a in grid))
    con.print(f"[bold]{esc(design.name)}[/bold]: sweep of {', '.join(a.path for a in grid)} ({shape} = {n} designs)")
    if result.columns is not None:
        con.print(sweep_table(grid, result.columns, result.best))
    else:
        s = result.summary
        con.print(sweep_table(grid, s.kept, s.best, index=s.kept_index, total=n, best_row=s.best_row))
    row = result.best_row
    if row is None:
        con.print("[red]no design of the sweep is within limits[/red]")
    else:
        from ..present.report import event_label

        event = result.event_column
        how = f" ({event_label(event)} {row[event]})" if event in row else ""
        con.print(f"[bold green]best[/bold green]: {_where(grid, row)} harvests {row['energy_J.harvested']:.6g} J "
                  f"per cycle{how}")
    row = result.best_power_row  # cycles run in time: the best average power, kept like the best harvest
    if row is not None:
        con.print(f"[bold green]best power[/bold green]: {_where(grid, row)}: {row['power_W'] * 1e3:.6g} mW "
                  f"({row['energy_J.harvested']:.6g} J per cycle, efficiency {row['efficiency']:.4g})")
    if csv_path is not None:
        con.print(f"wrote {esc(csv_path)} ({n} rows)")
    if result.out_data is not None:
        k = result.out_parts
        parts = f" in {k} part{'s' * (k != 1)}, each written by its worker" if k else ""
        again = f"; {result.resumed_designs} of them from the interrupted run" if result.resumed_designs else ""
        con.print(f"wrote {esc(result.out_data)}{'/' if scheduler is not None else ''} ({n} rows{parts}, "
                  f"{result.out_format}{again})")
    for w in result.warnings():
        warn(w)
    for f in figures:
        con.print(f"saved {esc(f)}")


def _axes(design, params, start, stop, steps, log, param2, start2, stop2, steps2, log2) -> list:
    """The PARAMs and the options of the classic form as the API's axis tuples (name, low, high, steps, log)."""
    from ..api import parse_axis_spec
    from ..errors import ConfigError

    params, log_paths = _log_markers(design, params, log)
    axes = []
    for k, spec in enumerate(params):
        name, lo, hi, n_steps, lg = parse_axis_spec(design, spec, steps)
        lg = lg or design.resolve(name) in log_paths
        if k == 0 and lo is None:  # the classic form: the first parameter's range from the options
            lo, hi, lg = start, stop, log and not log_paths
        elif lo is None and k > 0:
            raise ConfigError(f"PARAM: {spec!r}: a second parameter needs its range, NAME=LOW..HIGH[:STEPS]")
        axes.append((name, lo, hi, n_steps, lg, spec if "=" in spec else None))
    if len(params) > 1 and (start is not None or stop is not None) and "=" in params[0]:
        raise ConfigError("--from/--to: give the ranges in NAME=LOW..HIGH form when sweeping several parameters")
    if param2 is not None:
        if design.resolve(param2) in [design.resolve(a[0]) for a in axes]:
            raise ConfigError(f"--and: {design.resolve(param2)} is already swept")
        axes.append((param2, start2, stop2, steps if steps2 is None else steps2, log2))
    elif any(v is not None for v in (start2, stop2, steps2)) or log2:
        raise ConfigError("--from2/--to2/--steps2/--log2 need a second parameter (--and)")
    return axes


def _where(grid, row) -> str:
    """A design's swept values, as "path = value unit, ..."."""
    return ", ".join(f"{a.path} = {row[a.path]:.6g}{(' ' + a.unit) if a.unit else ''}" for a in grid)


def _log_markers(design, params: list[str], log: bool):
    """Split ``--log NAME`` out of the PARAMs: with --log, a bare NAME that is also given as
    NAME=LOW..HIGH marks that axis logarithmic. Returns (the axis specs, the marked paths)."""
    from ..errors import ConfigError

    ranged = {design.resolve(p.partition("=")[0].strip()) for p in params if "=" in p}
    if not log or not ranged:
        return params, set()
    markers = [p for p in params if "=" not in p and design.resolve(p.strip()) in ranged]
    stray = [p for p in params[1:] if "=" not in p and p not in markers]
    if stray:
        raise ConfigError(f"--log {stray[0]}: {design.resolve(stray[0].strip())} is not swept; give its range "
                          f"as {stray[0]}=LOW..HIGH[:STEPS]")
    if not markers and "=" in params[0]:
        raise ConfigError("--log: name the parameter to space logarithmically (--log NAME), or end its "
                          "range with :log (NAME=LOW..HIGH:STEPS:log)")
    return [p for p in params if p not in markers], {design.resolve(p.strip()) for p in markers}
