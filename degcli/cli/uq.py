"""`deg uq`: the spread of a design's harvest, its probability of staying within limits, and which
uncertain input matters."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import CONFIG_HELP, console, esc, fail, load, out_dir_for, warn
from .cycle import FigureFormat


def uq(
    config: Annotated[Optional[Path], typer.Argument(help=CONFIG_HELP, show_default=False)] = None,
    samples: Annotated[int, typer.Option("--samples", help="Designs drawn from the [[uncertainty]] entries.")] = 1000,
    method: Annotated[str, typer.Option("--method", help="Sampling: lhs (Latin hypercube), sobol or random.")] = "lhs",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the samples (the same seed, the same numbers).")] = 0,
    sensitivity: Annotated[bool, typer.Option("--sensitivity", help="Sobol indices (first order, total) of the harvest and of staying within limits, for every uncertain input.")] = False,
    sensitivity_samples: Annotated[Optional[int], typer.Option("--sensitivity-samples", help="Base sample of the Sobol indices, a power of 2 (runs base x (inputs + 2) designs; default: the power of 2 nearest --samples).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document (SI units) instead of tables.")] = False,
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the figures (default: deg-out/<config name>/).")] = None,
    fmt: Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")] = FigureFormat.png,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="Skip the figures.")] = False,
):
    """Propagate the config's [[uncertainty]] entries through its cycle: the spread of the harvest (and of
    power and efficiency in time), the probability of staying within all limits, which limit fails how
    often, and with --sensitivity which input dominates the spread."""
    design = load(config)
    from ..api import uq as run
    from ..errors import ConfigError

    try:
        result = run(design, samples=samples, method=method, seed=seed, sensitivity=sensitivity,
                     sensitivity_samples=sensitivity_samples)
    except ConfigError as exc:
        fail(exc)
    figures = []
    if not no_plot and result.columns:
        from ..present.figures import save_figure
        from ..present.uq_figures import harvest_histogram, sensitivity_bars

        out_dir = out_dir_for(out, design.name)
        try:
            figures.append(str(save_figure(harvest_histogram(result, f"{design.name}: harvest of {result.size} "
                                                                     f"sampled designs ({result.method})"),
                                           out_dir / f"uq_harvest.{fmt.value}")))
            if result.sensitivity:
                figures.append(str(save_figure(sensitivity_bars(result, f"{design.name}: Sobol indices "
                                                                        f"({result.sensitivity_samples} base samples)"),
                                               out_dir / f"uq_sensitivity.{fmt.value}")))
        except OSError as exc:
            fail(f"--out: cannot write the figures into {out_dir} ({exc.strerror or exc})")
    from ..present.report import dumps

    doc = result.to_dict(figures)
    if as_json:
        typer.echo(dumps(doc))
        return
    from ..present.tables import uq_tables

    con = console()
    p = doc["probability_within_limits"]
    con.print(f"[bold]{esc(design.name)}[/bold]: {result.size} sampled designs ({result.method}, seed {result.seed})")
    con.print(f"probability of staying within all limits: [bold]{p:.4f}[/bold] "
              f"(+/- {doc['probability_within_limits_stderr']:.2g})" if p is not None else
              "probability of staying within all limits: n/a (no valid sample)")
    for table in uq_tables(doc):
        con.print(table)
    if result.invalid_samples:
        warn(f"{result.invalid_samples} of {result.size} samples fell outside their parameters' valid ranges; "
             "they were not run (the statistics are of the others)")
    if method == "sobol" and samples & (samples - 1):
        warn(f"--samples {samples}: a Sobol sample is balanced only at a power of 2")
    for w in design.warnings():
        warn(w)
    con.print(f"{doc['seconds']:.2f} s")
    for f in figures:
        con.print(f"saved {esc(f)}")
