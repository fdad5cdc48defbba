"""`deg sweep`: 1-D and 2-D design sweeps on the batch engine."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import console, esc, fail, load, out_dir_for, progress_bar, refuse_overwrite, warn
from .cycle import FigureFormat


#: the most designs a --json document holds, and a sweep keeps in memory (tables, figures, --csv)
JSON_LIMIT = 100_000
MEMORY_LIMIT = 2_000_000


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
    method: Annotated[str, typer.Option("--method", help="Sampling of --sample: lhs (Latin hypercube), sobol or random.")] = "lhs",
    seed: Annotated[int, typer.Option("--seed", help="Seed of --sample.")] = 0,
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
    from ..errors import ConfigError
    from ..sweeps import Sample, make_axis, parse_axis_spec

    try:
        params, log_paths = _log_markers(design, params, log)
        axes = []
        for k, spec in enumerate(params):
            name, lo, hi, n_steps, lg = parse_axis_spec(design, spec, steps)
            lg = lg or design.resolve(name) in log_paths
            if k == 0 and lo is None:  # the classic form: the first parameter's range from the options
                lo, hi, lg = start, stop, log and not log_paths
            elif lo is None and k > 0:
                raise ConfigError(f"PARAM: {spec!r}: a second parameter needs its range, NAME=LOW..HIGH[:STEPS]")
            axes.append((name, lo, hi, n_steps, lg))
        if len(params) > 1 and (start is not None or stop is not None) and "=" in params[0]:
            raise ConfigError("--from/--to: give the ranges in NAME=LOW..HIGH form when sweeping several parameters")
        paths = [design.resolve(a[0]) for a in axes]
        dup = next((p for p in paths if paths.count(p) > 1), None)
        if dup:
            raise ConfigError(f"PARAM: {dup} is given twice")
        if param2 is not None:
            axes.append((param2, start2, stop2, steps2 or steps, log2))
            if design.resolve(param2) in paths:
                raise ConfigError(f"--and: {design.resolve(param2)} is already swept")
        elif any(v is not None for v in (start2, stop2, steps2)):
            raise ConfigError("--from2/--to2/--steps2 need a second parameter (--and)")
        # validate every axis (its options named) before any work
        for k, ax in enumerate(axes):
            make_axis(design, *ax, axis=k + 1)
        n = 1
        for ax in axes:
            n *= ax[3]
        plan = None
        if sample is not None:
            grid_axes = [make_axis(design, *ax, axis=k + 1) for k, ax in enumerate(axes)]
            plan = Sample(grid_axes, sample, method, seed)
            n = sample
        if as_json and n > JSON_LIMIT:
            raise ConfigError(f"--json: {n} designs are too many for one JSON document (at most {JSON_LIMIT}); "
                              "stream them with --out-data FILE.parquet")
        in_memory = n <= MEMORY_LIMIT
        if not in_memory and csv_path is not None:
            raise ConfigError(f"--csv: {n} designs are more than a sweep holds in memory ({MEMORY_LIMIT}); stream "
                              "them with --out-data FILE.csv or FILE.parquet")
        sink, left = None, None
        if resume and out_data is None:
            raise ConfigError("--resume: only a sweep streamed with --out-data FILE can go on where it stopped")
        if out_data is not None:
            from ..sinks import FileSink, interrupted_sweep, sweep_identity, work_folder

            # on dask, each worker writes its chunks: a folder of parts
            sink = FileSink(out_data, parts=scheduler is not None, resume=resume,
                            identity={**sweep_identity(design), "envelope": envelope})  # checks suffix, pyarrow
            left = interrupted_sweep(out_data)
            if left is not None and left["running"]:
                raise ConfigError(f"--out-data: another deg is writing the sweep to {out_data} now "
                                  f"({work_folder(out_data)})")
            if left is not None and not resume and not force:
                raise ConfigError(f"--out-data: an interrupted sweep to {out_data} is in {work_folder(out_data)} "
                                  f"({left['done']} designs done); add --resume to go on, or --force to start over")
    except ConfigError as exc:
        fail(exc)
    if csv_path is not None:
        refuse_overwrite(csv_path, force, "--csv")
    if out_data is not None and not (resume and left is not None):  # a resume replaces what its run would have
        refuse_overwrite(out_data, force, "--out-data", folder_ok=sink.parts)

    progress, stop = progress_bar(n, "designs", enabled=not as_json)

    from ..present.tables import subsample
    from ..sinks import sweep_metadata
    from ..sweeps import MemorySink, stream_sweep

    grid = plan.axes if plan is not None else [make_axis(design, *ax, axis=k + 1)
                                               for k, ax in enumerate(axes)]
    target = plan if plan is not None else grid
    memory = MemorySink() if in_memory else None
    sinks = [x for x in (memory, sink) if x is not None]
    from ..errors import Interrupted

    try:
        if sink is not None:
            sink.metadata = sweep_metadata(design, target)
            with sink:
                summary = stream_sweep(design, target, sinks, keep=subsample(n, 21), progress=progress,
                                       scheduler=scheduler, envelope=envelope)
        else:
            summary = stream_sweep(design, target, sinks, keep=subsample(n, 21), progress=progress,
                                   scheduler=scheduler, envelope=envelope)
    except Interrupted as exc:
        stop()
        if sink is None:
            typer.echo(f"deg: interrupted ({exc.signal_name}): the sweep of {n} designs stopped; nothing was "
                       "written", err=True)
            raise typer.Exit(exc.exit_code) from None
        from ..sinks import interrupted_sweep, work_folder

        left = interrupted_sweep(out_data) or {"done": 0}
        typer.echo(f"deg: interrupted ({exc.signal_name}): the sweep to {out_data} stopped with {left['done']} of "
                   f"{n} designs done, kept in {work_folder(out_data)}; run the same command with --resume to go "
                   "on", err=True)
        raise typer.Exit(exc.exit_code) from None
    except ConfigError as exc:
        fail(exc)
    except OSError as exc:
        fail(f"--out-data: cannot write {out_data} ({exc.strerror or exc})")
    finally:
        stop()
    best = summary.best
    cols = memory.columns() if memory is not None else None

    if csv_path is not None:
        try:
            _write_csv(csv_path, cols)
        except OSError as exc:
            fail(f"--csv: cannot write {csv_path} ({exc.strerror or exc})")

    figures = []
    if not no_plot and cols is None:
        warn(f"no figure for {n} designs (more than {MEMORY_LIMIT}): plot them from {out_data}")
    elif not no_plot:  # a map over one or two axes; a sample, or more axes: the harvest against each input
        from ..core.cycles import SHAPES
        from ..present.sweep_figures import save_sweep_figure

        out_dir = out_dir_for(out, design.name)
        try:
            figures.append(str(save_sweep_figure(grid, cols, best, design.name, out_dir, fmt.value,
                                                 SHAPES[design.shape].event_column, sampled=plan is not None)))
        except OSError as exc:
            fail(f"--out: cannot write the figure into {out_dir} ({exc.strerror or exc})")

    if as_json:
        from ..api import SweepResult
        from ..present.report import dumps

        doc = SweepResult(design, grid, cols, best, sampled=plan is not None, plan=plan).to_dict(figures)
        typer.echo(dumps(doc, indent=None))
        return
    from ..present.tables import sweep_table

    con = console()
    shape = (f"{plan.method} sample" if plan is not None else " x ".join(str(a.values.size) for a in grid))
    con.print(f"[bold]{esc(design.name)}[/bold]: sweep of {', '.join(a.path for a in grid)} ({shape} = {n} designs)")
    if cols is not None:
        con.print(sweep_table(grid, cols, best))
    else:
        con.print(sweep_table(grid, summary.kept, best, index=summary.kept_index, total=n, best_row=summary.best_row))
    if best is None:
        con.print("[red]no design of the sweep is within limits[/red]")
    else:
        row = summary.best_row
        where = _where(grid, row)
        from ..core.cycles import SHAPES
        from ..present.report import event_label

        event = SHAPES[design.shape].event_column
        how = f" ({event_label(event)} {row[event]})" if event in row else ""
        con.print(f"[bold green]best[/bold green]: {where} harvests {row['energy_J.harvested']:.6g} J "
                  f"per cycle{how}")
    row = summary.best_power_row  # cycles run in time: the best average power, kept like the best harvest
    if row is not None:
        con.print(f"[bold green]best power[/bold green]: {_where(grid, row)}: {row['power_W'] * 1e3:.6g} mW "
                  f"({row['energy_J.harvested']:.6g} J per cycle, efficiency {row['efficiency']:.4g})")
    if csv_path is not None:
        con.print(f"wrote {esc(csv_path)} ({n} rows)")
    if out_data is not None:
        parts = (f" in {sink.part_count} part{'s' * (sink.part_count != 1)}, each written by its worker"
                 if sink.parts else "")
        again = f"; {sink.resumed_rows} of them from the interrupted run" if sink.resumed_rows else ""
        con.print(f"wrote {esc(out_data)}{'/' if sink.parts else ''} ({n} rows{parts}, {sink.format}{again})")
    for w in design.warnings() + (plan.warnings() if plan is not None else []):
        warn(w)
    for f in figures:
        con.print(f"saved {esc(f)}")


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


def _write_csv(path: Path, cols: dict):
    from ..files import atomic_path

    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        fh.write(",".join(cols) + "\n")
        # numbers at full precision (repr) and event names: no cell needs quoting, so rows are
        # joined directly, in blocks (csv.writer takes ~8 s per million rows of this width)
        n = len(next(iter(cols.values())))
        for start in range(0, n, 100_000):
            texts = [[str(x) for x in a[start:start + 100_000].tolist()] for a in cols.values()]
            fh.write("\n".join(map(",".join, zip(*texts))) + "\n")
