"""`deg optimize`: the design that converts the most, within every limit and the required margins."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import CONFIG_HELP, asking_to_replace, console, esc, fail, load, out_dir_for, progress_bar, warn
from .cycle import FigureFormat
from .limits import EXIT_VIOLATION


def optimize(
    config: Annotated[Optional[Path], typer.Argument(help=CONFIG_HELP, show_default=False)] = None,
    vary: Annotated[Optional[list[str]], typer.Option("--vary", help="A parameter to vary, NAME or NAME=LOW..HIGH (units allowed: \"L3=0.2 mm..2 mm\"); repeat for more. Without bounds: the sweep's default range.")] = None,
    objective: Annotated[str, typer.Option("--objective", help="harvested (J), per_volume (J/m^3) or per_mass (J/g), per cycle; power (W) or efficiency (-) of a cycle run at a frequency ([cycle.timing]).")] = "harvested",
    min_margin: Annotated[Optional[list[str]], typer.Option("--min-margin", help="A required margin, LIMIT=VALUE: breakdown=1.2 (E <= E_B/(1.2 S)), tension=2kPa (s >= s_min + 2 kPa), rupture=1.1; repeat for more.")] = None,
    shape: Annotated[Optional[str], typer.Option("--shape", help="Cycle shape to optimise (default: the config's).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the search (the result is deterministic for a seed).")] = 0,
    reliability: Annotated[Optional[float], typer.Option("--reliability", help="The least probability of staying within limits, under the config's [[uncertainty]] (e.g. 0.99): the best design that reaches it.")] = None,
    reliability_samples: Annotated[int, typer.Option("--reliability-samples", help="Samples per design that estimate --reliability (common random numbers across designs).")] = 1000,
    pareto: Annotated[Optional[str], typer.Option("--pareto", help="Trace the best objective against one margin, LIMIT=LOW..HIGH (e.g. breakdown=1..2).")] = None,
    steps: Annotated[int, typer.Option("--steps", help="Margin values of --pareto.")] = 11,
    write: Annotated[Optional[Path], typer.Option("--write", help="Save the optimised config here (comments kept; an existing file is backed up as .bak first).")] = None,
    csv_path: Annotated[Optional[Path], typer.Option("--csv", help="Write the --pareto table to this CSV file (SI units).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --csv file.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document (SI units).")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the --pareto figure (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Skip the --pareto figure.")] = False,
):
    """Maximise the energy per cycle over the --vary parameters, subject to every limit and the margins.

    Exit status: 0 an optimum within the limits, 3 when no design in the bounds meets them, 1 for bad input.
    """
    design = load(config)
    from .. import api
    from ..errors import ConfigError

    try:
        if pareto is not None and write is not None:
            raise ConfigError("--write: saves one optimum; it cannot be combined with --pareto")
        if pareto is None and csv_path is not None:
            raise ConfigError("--csv: writes the --pareto table; give --pareto")
        if pareto is not None and reliability is not None:
            raise ConfigError("--reliability: not with --pareto (one optimum at a stated reliability)")
        if pareto is not None:
            progress, stop = progress_bar(steps, "optimisations", enabled=not as_json)
            try:
                trace = asking_to_replace(
                    lambda f: api.pareto(design, vary or [], pareto, steps, objective, min_margin or [], shape, seed,
                                         progress=progress, csv=csv_path, force=f),
                    force, [(csv_path, "--csv", False)])
            finally:
                stop()
            _show_pareto(trace, csv_path, out, fmt, no_plot, as_json)
            return
        progress, stop = progress_bar(300, "generations", enabled=not as_json)
        try:
            opt = api.optimize(design, vary or [], objective, min_margin or [], shape, seed, reliability,
                               reliability_samples, progress=progress, write=write)
        finally:
            stop()
    except ConfigError as exc:
        fail(exc)
    design, variables, margins = opt.problem.design, opt.problem.variables, opt.problem.margins
    doc = opt.to_dict()
    if write is not None and opt.feasible and not opt.unique:
        warn(f"--write: nothing written to {write}: the optimum is not unique (another design converts the same); "
             "fix one of the varied parameters and optimise again")
    code = 0 if doc["within_limits"] else EXIT_VIOLATION
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        raise typer.Exit(code)

    from ..present.tables import optimum_table

    con = console()
    con.print(f"[bold]{esc(design.name)}[/bold]: maximise {opt.objective_name} of the {design.shape} cycle over "
              + ", ".join(v.path for v in variables)
              + (f", with margins {', '.join(m.describe() for m in margins)}" if margins else ""))
    in_time = opt.problem.design.runs_in_time
    con.print(optimum_table(doc, opt.problem.variables, in_time))
    if not doc["within_limits"]:
        fail_msg = "no design within the bounds meets every limit" + (" and margin" if margins else "")
        con.print(f"[bold red]infeasible: {fail_msg}[/bold red]; the closest violates "
                  + "; ".join(doc["violations"]))
        slack_uncharged = [v for v in doc["violation_details"] if v["limit"] == "tension" and v["kind"] == "state"
                           and v["charge_C"] == 0]
        if slack_uncharged:
            v = slack_uncharged[0]
            con.print(f"the uncharged film at stretch {v['stretch']:.4g} ({v['where']}) already pulls less than the "
                      "loss-of-tension stress: prestretch it (raise cycle.lambda_min, or --vary lambda_min)")
        if write is not None:
            warn(f"--write: nothing written to {write} (no feasible design)")
        raise typer.Exit(code)
    frac = doc["fraction_of_envelope"]
    con.print(f"[bold green]optimum[/bold green]: {doc['objective']:.7g} {opt.objective_unit}"
              + (" per cycle, " if opt.objective_per_cycle else ", ")
              + ("" if frac is None else f"{frac:.4%} of the {'infinitely slow ' * in_time}envelope; ")
              + f"binding: {', '.join(doc['binding']) or 'nothing'}")
    if not opt.unique:
        other = ", ".join(f"{k} = {v:.6g}" for k, v in opt.alternative.items())
        con.print(f"[bold yellow]not unique[/bold yellow]: another search found {other} with the same "
                  f"{opt.objective_name} (within {1e-6:g}): the objective is flat along a family of designs through "
                  "both; fix one of the varied parameters to pick one")
    if "reliability" in doc:
        r = doc["reliability"]
        con.print(f"probability of staying within limits: {r['probability_within_limits']:.4f} (required "
                  f"{r['required']:g}; {r['samples']} samples of the " + esc("[[uncertainty]]") + " entries per design)")
    con.print(f"{doc['evaluations']} designs in {doc['generations']} generations and a polish, {doc['seconds']:.2f} s")
    if opt.written is not None:
        con.print(f"wrote {esc(opt.written)}" + ("" if opt.backup is None else f" (previous version kept as {esc(opt.backup)})"))


def _show_pareto(trace, csv_path, out, fmt, no_plot, as_json):
    design, objective = trace.design, trace.objective
    figures = []
    rows = trace.rows()
    if not no_plot:
        from ..present.figures import save_figure
        from ..present.optimize_figures import pareto_figure

        out_dir = out_dir_for(out, design.name)
        fig = pareto_figure(trace.margin, trace.margin_unit, [r["margin"] for r in rows], [r["objective"] for r in rows],
                            trace.objective_label, title=f"{design.name}: best {objective} against the {trace.margin} margin")
        try:
            figures.append(str(save_figure(fig, out_dir / f"pareto_{trace.margin}.{fmt.value}")))
        except OSError as exc:
            fail(f"--out: cannot write the figure into {out_dir} ({exc.strerror or exc})")
    doc = trace.to_dict(figures)
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        raise typer.Exit(0 if trace.feasible else EXIT_VIOLATION)
    from ..present.tables import pareto_table

    con = console()
    con.print(f"[bold]{esc(design.name)}[/bold]: best {objective} of the {design.shape} cycle against the "
              f"{trace.margin} margin")
    con.print(pareto_table(doc, trace.variables))
    if csv_path is not None:
        con.print(f"wrote {esc(csv_path)} ({len(rows)} rows)")
    for f in figures:
        con.print(f"saved {esc(f)}")
    if not trace.feasible:
        con.print("[bold red]infeasible: no margin value of the range admits a design within the limits[/bold red]")
        raise typer.Exit(EXIT_VIOLATION)
