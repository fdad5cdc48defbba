"""`deg fit`: material parameters from test data, printed as the TOML that deg reads."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import console, fail, warn
from .cycle import FigureFormat

app = typer.Typer(help="Fit material parameters from test data (tensile, breakdown, permittivity).",
                  no_args_is_help=True)

DEFAULT_FIT_OUT = Path("deg-out") / "fit"


def model_name(value: str) -> str:
    """A registered hyperelastic model's name, read when the option is parsed (a model registered at
    run time is a choice too)."""
    from ..config import model_names

    if value not in model_names():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(model_names())}")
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


def _quantity(value: str | None, dim: str, option: str) -> float | None:
    from ..units import UnitError, parse_quantity

    if value is None:
        return None
    try:
        v = parse_quantity(value, dim)
    except UnitError as exc:
        fail(f"{option}: {exc}")
    if not v > 0:
        fail(f"{option}: must be positive, got {value!r}")
    return v


def _finish(doc: dict, as_json: bool, table, toml_text: str, write: Path | None, write_args, figure):
    from ..config import ConfigError
    from ..fit.toml_block import write_into_config

    figures = []
    if figure is not None:
        from ..present.figures import save_figure

        fig, path = figure
        try:
            figures.append(str(save_figure(fig(), path)))
        except OSError as exc:
            fail(f"--out: cannot write the figure ({exc.strerror or exc})")
    written = None
    if write is not None:
        try:
            backup, created = write_into_config(write, *write_args)
        except ConfigError as exc:
            fail(str(exc))
        except OSError as exc:
            fail(f"--write: cannot write {write} ({exc.strerror or exc})")
        written = (backup, created)
    doc["toml"] = toml_text
    doc["figures"] = figures
    if as_json:
        from ..present.report import dumps

        typer.echo(dumps(doc))
        return
    con = console()
    con.print(table)
    for w in doc.get("warnings", []):
        warn(w)
    con.print("TOML for deg (paste into a config, or use --write CONFIG):", style="bold")
    typer.echo(toml_text)
    if written is not None:
        backup, created = written
        con.print(f"created {write} from the bundled seed config, with the fitted values" if created
                  else f"updated {write} (previous version kept as {backup})")
    for f in figures:
        con.print(f"saved {f}")


@app.command("tensile")
def tensile(
    data: Annotated[Path, typer.Argument(help="CSV: stretch,stress (stress_kPa, stress_MPa), or force-displacement with --columns.")],
    model: Annotated[str, typer.Option("--model", parser=model_name, metavar="MODEL",
                                       help="Hyperelastic model: ogden, neo_hookean, mooney_rivlin, yeoh, gent "
                                            "or any registered one.")] = "ogden",
    terms: Annotated[int, typer.Option("--terms", help="Ogden terms.")] = 1,
    mode: Annotated[Mode, typer.Option("--mode", help="Load case of the test.")] = Mode.uniaxial,
    relative: Annotated[bool, typer.Option("--relative", help="Relative residuals (each point weighted by 1/stress).")] = False,
    columns: Annotated[Optional[str], typer.Option("--columns", help="Force-displacement columns, e.g. displacement_mm,force_N.")] = None,
    gauge_length: Annotated[Optional[str], typer.Option("--gauge-length", help="Gauge length, e.g. \"20 mm\".")] = None,
    width: Annotated[Optional[str], typer.Option("--width", help="Specimen width.")] = None,
    thickness: Annotated[Optional[str], typer.Option("--thickness", help="Specimen thickness.")] = None,
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Fit a hyperelastic model to a tensile test (bounded least squares, several starts)."""
    from ..config import ConfigError
    from ..core.materials import MODELS
    from ..fit.data import read_columns, require_points, require_spread
    from ..fit.tensile import fit_tensile, parameter_count
    from ..units import SI_UNITS
    from ..fit.toml_block import block_text, hyperelastic_remove, material_updates
    from ..present.report import json_value

    if terms < 1:
        fail(f"--terms: need at least 1, got {terms}")
    if terms != 1 and not MODELS[model].has_terms:
        fail(f"--terms: the {model} model has no terms (got --terms {terms})")
    try:
        if columns is not None:
            names = [c.strip() for c in columns.split(",")]
            if len(names) != 2:
                fail(f"--columns: give two columns, displacement then force (got {columns!r})")
            from ..fit.data import split_header

            (disp, _), (force, _) = split_header(names[0]), split_header(names[1])
            L0 = _quantity(gauge_length, "length", "--gauge-length")
            w = _quantity(width, "length", "--width")
            t = _quantity(thickness, "length", "--thickness")
            if None in (L0, w, t):
                fail("--columns: force-displacement data needs --gauge-length, --width and --thickness")
            cols, line_no = read_columns(data, {disp: "length", force: "force"})
            stretch = 1.0 + cols[disp].values / L0
            stress = cols[force].values / (w * t)
        else:
            cols, line_no = read_columns(data, {"stretch": "dimensionless", "stress": "pressure"})
            stretch, stress = cols["stretch"].values, cols["stress"].values
        below = stretch < 1.0
        if below.any():
            k = int(below.argmax())
            fail(f"{data}: line {line_no[k]}: stretch {stretch[k]:.6g} is below 1 (a {mode.value} tension test)")
        require_points(data, stretch.size, parameter_count(model, terms), f"the {model} model")
        require_spread(data, stretch, "stretch")
        fit = fit_tensile(stretch, stress, model, terms, mode.value, relative)
    except ConfigError as exc:
        fail(str(exc))

    updates = material_updates(fit.model, fit.parameters)
    toml_text = block_text("material", updates)
    doc = {"model": fit.model, "parameters": fit.parameters, "stderr": fit.stderr, "r2": json_value(fit.r2),
           "rmse_Pa": fit.rmse_Pa, "shear_modulus_Pa": fit.shear_modulus_Pa, "load_case": fit.case,
           "points": int(stretch.size), "warnings": fit.warnings}
    from ..present.tables import fit_table

    rows = []
    for name, v in fit.parameters.items():
        vals = v if isinstance(v, list) else [v]
        errs = fit.stderr[name] if isinstance(fit.stderr[name], list) else [fit.stderr[name]]
        for k, (x, e) in enumerate(zip(vals, errs)):
            unit = SI_UNITS[MODELS[fit.model].parameter(name).dimension]
            rows.append((f"{name}.{k}" if isinstance(v, list) else name, x, e, unit))
    extra = [("R^2", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_Pa:.4g} Pa"),
             ("small-strain shear modulus", f"{fit.shear_modulus_Pa:.6g} Pa"),
             ("data", f"{stretch.size} points, {mode.value}, stretch {stretch.min():.4g} to {stretch.max():.4g}")]
    table = fit_table(f"{fit.model} fit of {data}", rows, extra)
    figure = None
    if plot:
        from ..present.fit_figures import tensile_figure

        figure = (lambda: tensile_figure(fit, f"{data.name}: {fit.model} fit ({mode.value})"),
                  (out or DEFAULT_FIT_OUT) / f"fit_tensile_{fit.model}.{fmt.value}")
    _finish(doc, as_json, table, toml_text, write, ("material", updates, hyperelastic_remove(fit.model)), figure)


@app.command("breakdown")
def breakdown(
    data: Annotated[Path, typer.Argument(help="CSV: stretch,field (field_MV_per_m, field_kV_per_mm): the TRUE breakdown field.")],
    degree: Annotated[int, typer.Option("--degree", help="Polynomial degree.")] = 3,
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Fit the true breakdown field as a polynomial in stretch."""
    from ..config import ConfigError
    from ..fit.data import read_columns, require_points, require_spread
    from ..fit.dielectric import fit_breakdown
    from ..fit.toml_block import block_text, breakdown_updates
    from ..present.report import json_value

    if degree < 0:
        fail(f"--degree: must not be negative, got {degree}")
    try:
        cols, line_no = read_columns(data, {"stretch": "dimensionless", "field": "electric field"})
        require_points(data, cols["stretch"].values.size, degree + 1, f"a degree-{degree} polynomial")
        if degree > 0:
            require_spread(data, cols["stretch"].values, "stretch")
    except ConfigError as exc:
        fail(str(exc))
    lam, E = cols["stretch"].values, cols["field"].values
    bad = lam <= 0
    if bad.any():
        fail(f"{data}: line {line_no[int(bad.argmax())]}: stretch {lam[int(bad.argmax())]:.6g} is not positive")
    fit = fit_breakdown(lam, E, degree)
    updates = breakdown_updates(fit.coefficients_V_per_m, fit.stretch_range)
    toml_text = block_text("material.breakdown", updates)
    doc = {"model": "breakdown_polynomial",
           "parameters": {"coefficients": fit.coefficients_V_per_m, "stretch_range": list(fit.stretch_range)},
           "stderr": {"coefficients": fit.stderr_V_per_m}, "r2": json_value(fit.r2), "rmse_V_per_m": fit.rmse_V_per_m,
           "points": int(lam.size), "warnings": fit.warnings}
    from ..present.tables import fit_table

    powers = range(degree, -1, -1)
    rows = [(f"c{p} (lam^{p})", c / 1e6, e / 1e6, "MV/m") for p, c, e in zip(powers, fit.coefficients_V_per_m,
                                                                            fit.stderr_V_per_m)]
    extra = [("R^2", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_V_per_m / 1e6:.4g} MV/m"),
             ("stretch range of the data", f"{fit.stretch_range[0]:.4g} to {fit.stretch_range[1]:.4g}")]
    figure = None
    if plot:
        from ..present.fit_figures import breakdown_figure

        figure = (lambda: breakdown_figure(fit, f"{data.name}: breakdown field, degree {degree}"),
                  (out or DEFAULT_FIT_OUT) / f"fit_breakdown.{fmt.value}")
    _finish(doc, as_json, fit_table(f"breakdown fit of {data}", rows, extra), toml_text, write,
            ("material.breakdown", updates), figure)


@app.command("permittivity")
def permittivity(
    data: Annotated[Path, typer.Argument(help="CSV: capacitance (capacitance_pF, _nF, ...), optionally stretch.")],
    area: Annotated[str, typer.Option("--area", help="Electrode area (reference area with a stretch column), e.g. \"1600 mm^2\".")],
    thickness: Annotated[str, typer.Option("--thickness", help="Film thickness (reference), e.g. \"1 mm\".")],
    as_json: JsonOpt = False, plot: PlotOpt = False, out: OutOpt = None, fmt: FmtOpt = FigureFormat.png,
    write: WriteOpt = None,
):
    """Permittivity from capacitance, C = eps lam^4 A0 / L3 (lam = 1 without a stretch column)."""
    from ..config import ConfigError
    from ..fit.data import read_columns, require_points
    from ..fit.dielectric import fit_permittivity
    from ..fit.toml_block import block_text, permittivity_updates
    from ..present.report import json_value

    A = _quantity(area, "area", "--area")
    L3 = _quantity(thickness, "length", "--thickness")
    try:
        cols, line_no = read_columns(data, {"capacitance": "capacitance"}, optional={"stretch": "dimensionless"})
        require_points(data, cols["capacitance"].values.size, 1, "the permittivity")
    except ConfigError as exc:
        fail(str(exc))
    C = cols["capacitance"].values
    lam = cols["stretch"].values if "stretch" in cols else None
    for arr, what in ((C, "capacitance"), (lam, "stretch")):
        if arr is not None and (arr <= 0).any():
            k = int((arr <= 0).argmax())
            fail(f"{data}: line {line_no[k]}: {what} {arr[k]:.6g} is not positive")
    fit = fit_permittivity(C, A, L3, lam)
    updates = permittivity_updates(fit.permittivity_F_per_m)
    toml_text = block_text("material", updates)
    warnings = []
    if fit.permittivity_F_per_m and fit.stderr_F_per_m / fit.permittivity_F_per_m > 0.5:
        warnings.append("the permittivity is poorly determined: standard error over 50% of its value")
    doc = {"model": "permittivity",
           "parameters": {"permittivity": fit.permittivity_F_per_m, "relative_permittivity": fit.relative_permittivity},
           "stderr": {"permittivity": fit.stderr_F_per_m, "relative_permittivity": fit.relative_stderr},
           "r2": json_value(fit.r2) if lam is not None else None, "rmse_F": fit.rmse_F, "points": int(C.size),
           "warnings": warnings}
    from ..present.tables import fit_table

    rows = [("permittivity", fit.permittivity_F_per_m, fit.stderr_F_per_m, "F/m"),
            ("relative permittivity", fit.relative_permittivity, fit.relative_stderr, "")]
    extra = [("data", f"{C.size} points" + (", with stretch" if lam is not None else ", unstretched"))]
    figure = None
    if plot:
        from ..present.fit_figures import permittivity_figure

        figure = (lambda: permittivity_figure(fit, f"{data.name}: permittivity"),
                  (out or DEFAULT_FIT_OUT) / f"fit_permittivity.{fmt.value}")
    _finish(doc, as_json, fit_table(f"permittivity fit of {data}", rows, extra), toml_text, write,
            ("material", updates, ("relative_permittivity",)), figure)
