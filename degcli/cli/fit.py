"""`deg fit`: material parameters from test data, printed as the TOML that deg reads."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import console, esc, fail, load, warn
from .cycle import FigureFormat

app = typer.Typer(help="Fit material parameters from test data (tensile, viscoelastic, breakdown, permittivity).",
                  no_args_is_help=True, rich_markup_mode=None)

DEFAULT_FIT_OUT = Path("deg-out") / "fit"


def model_name(value: str) -> str:
    """A registered hyperelastic model's name, read when the option is parsed (a model registered at
    run time is a choice too)."""
    from ..api import material_models

    if value not in material_models():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(material_models())}")
    return value


class Mode(str, Enum):
    uniaxial = "uniaxial"
    planar = "planar"
    biaxial = "biaxial"


WriteOpt = Annotated[Optional[Path], typer.Option(
    "--write", help="Put the fitted block into this config in place (comments kept, a .bak copy first; "
                    "created from the seed config when missing).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON document (SI units) instead of tables.")]
PlotOpt = Annotated[bool, typer.Option("--plot", help="Save data vs fit with residuals.")]
OutOpt = Annotated[Optional[Path], typer.Option("--out", help="Folder for the figure (default: deg-out/fit/).")]
FmtOpt = Annotated[FigureFormat, typer.Option("--format", help="Figure file format.")]


def _run(fit, as_json: bool, plot: bool, out: Path | None, fmt):
    """Call one fit of the API and print (or write) what it gives: the table and the TOML, or its JSON."""
    from ..errors import ConfigError

    try:
        report = fit()
    except ConfigError as exc:
        fail(exc)
    figures = []
    if plot:
        from ..present.figures import save_figure
        from ..present.fit_figures import fit_figure

        stem = f"fit_{report.kind}" + (f"_{report.fit.model}" if report.kind == "tensile" else "")  # one per model
        path = (out or DEFAULT_FIT_OUT) / f"{stem}.{fmt.value}"
        try:
            figures.append(str(save_figure(fit_figure(report), path)))
        except OSError as exc:
            fail(f"--out: cannot write the figure ({exc.strerror or exc})")
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(report.to_dict(figures)))
        return
    from ..present.tables import fit_report_table

    con = console()
    con.print(fit_report_table(report))
    for w in report.warnings:
        warn(w)
    con.print("TOML for deg (paste into a config, or use --write CONFIG):", style="bold")
    typer.echo(report.toml)
    if report.written is not None:
        written, backup, created = report.written
        con.print(f"created {esc(written)} from the bundled seed config, with the fitted values" if created
                  else f"updated {esc(written)} (previous version kept as {esc(backup)})")
    for f in figures:
        con.print(f"saved {esc(f)}")


@app.command("tensile")
def tensile(
    data: Annotated[list[str], typer.Argument(help="CSV files, each FILE[:CASE[:WEIGHT]] (CASE: uniaxial, biaxial, planar; default --mode): stretch,stress (stress_kPa, stress_MPa), or force-displacement with --columns. Several files are fitted together.")],
    model: Annotated[str, typer.Option("--model", parser=model_name, metavar="MODEL",
                                       help="Hyperelastic model: ogden, neo_hookean, mooney_rivlin, yeoh, gent, "
                                            "arruda_boyce or any registered one.")] = "ogden",
    terms: Annotated[int, typer.Option("--terms", help="Ogden terms.")] = 1,
    mode: Annotated[Mode, typer.Option("--mode", help="Load case of a file given without one.")] = Mode.uniaxial,
    relative: Annotated[bool, typer.Option("--relative", help="Relative residuals (each point weighted by 1/stress).")] = False,
    columns: Annotated[Optional[str], typer.Option("--columns", help="Force-displacement columns, e.g. displacement_mm,force_N.")] = None,
    gauge_length: Annotated[Optional[str], typer.Option("--gauge-length", help="Gauge length, e.g. \"20 mm\".")] = None,
    width: Annotated[Optional[str], typer.Option("--width", help="Specimen width.")] = None,
    thickness: Annotated[Optional[str], typer.Option("--thickness", help="Specimen thickness.")] = None,
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Fit a hyperelastic model to tensile tests: one load case, or several fitted together (one parameter
    set, each case weighted), by bounded least squares from several starts."""
    from ..fitting import fit_tensile

    _run(lambda: fit_tensile(list(data), model, terms, mode.value, relative, columns, gauge_length, width,
                             thickness, write), as_json, plot, out, fmt)


@app.command("viscoelastic")
def viscoelastic(
    data: Annotated[Path, typer.Argument(help="CSV of a relaxation or cyclic test: time (time_s, time_min), stretch, stress (stress_kPa, stress_MPa): the nominal stress.")],
    branches: Annotated[int, typer.Option("--branches", help="Viscoelastic branches to fit (each a shear modulus and a relaxation time).")] = 3,
    mode: Annotated[Mode, typer.Option("--mode", help="Load case of the test.")] = Mode.uniaxial,
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="Config whose material is the equilibrium spring (default: the bundled seed's).")] = None,
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Fit viscoelastic branches (moduli and relaxation times, with standard errors) to a relaxation or cyclic
    tensile test, beside the config's hyperelastic model as the equilibrium spring."""
    from ..fitting import fit_viscoelastic

    design = load(config)
    _run(lambda: fit_viscoelastic(data, branches, mode.value, design, write), as_json, plot, out, fmt)


@app.command("breakdown")
def breakdown(
    data: Annotated[Path, typer.Argument(help="CSV: stretch,field (field_MV_per_m, field_kV_per_mm): the TRUE breakdown field.")],
    degree: Annotated[int, typer.Option("--degree", help="Polynomial degree.")] = 3,
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Fit the true breakdown field as a polynomial in stretch."""
    from ..fitting import fit_breakdown

    _run(lambda: fit_breakdown(data, degree, write), as_json, plot, out, fmt)


@app.command("permittivity")
def permittivity(
    data: Annotated[Path, typer.Argument(help="CSV: capacitance (capacitance_pF, _nF, ...), optionally stretch.")],
    area: Annotated[str, typer.Option("--area", help="Electrode area (reference area with a stretch column), e.g. \"1600 mm^2\".")],
    thickness: Annotated[str, typer.Option("--thickness", help="Film thickness (reference), e.g. \"1 mm\".")],
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Permittivity from capacitance, C = eps lam^4 A0 / L3 (lam = 1 without a stretch column)."""
    from ..fitting import fit_permittivity

    _run(lambda: fit_permittivity(data, area, thickness, write), as_json, plot, out, fmt)
