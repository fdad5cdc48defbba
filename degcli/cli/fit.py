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
#: the most terms a fit takes (each more term multiplies the starts; published fits use up to 3 or 4)
MAX_TERMS = 6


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
    from ..units import range_problem

    try:
        v = parse_quantity(value, dim)
    except UnitError as exc:
        fail(f"{option}: {exc}")
    if not v > 0:
        fail(f"{option}: must be positive, got {value!r}")
    problem = range_problem(v, dim)
    if problem:
        fail(f"{option}: {problem}")
    return v


def _finish(doc: dict, as_json: bool, table, toml_text: str, write: Path | None, write_args, figure, extra=()):
    from ..config import ConfigError
    from ..fit.toml_block import block_problem, write_into_config

    problem = block_problem(*write_args, extra=extra)
    if problem:
        fail(f"the fit's result is outside what deg accepts, so it is neither printed as TOML nor written: {problem}")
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
            backup, created = write_into_config(write, *write_args, extra=extra)
        except ConfigError as exc:
            fail(exc)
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
        con.print(f"created {esc(write)} from the bundled seed config, with the fitted values" if created
                  else f"updated {esc(write)} (previous version kept as {esc(backup)})")
    for f in figures:
        con.print(f"saved {esc(f)}")


def _column_scale(column, option_unit: str, dimension: str) -> float:
    """The factor to SI of a column read without a unit in its header, from the unit --columns gives."""
    from ..units import UnitError, parse_quantity

    if column.unit or not option_unit:
        return 1.0
    try:
        return parse_quantity(f"1 {option_unit}", dimension)
    except UnitError:
        fail(f"--columns: {option_unit!r} is not a unit of {dimension}")


def _load_case_spec(entry: str, default_case: str):
    """FILE, FILE:CASE or FILE:CASE:WEIGHT -> (path, case, weight)."""
    from ..config import ConfigError
    from ..core.materials import LOAD_CASES

    parts = entry.rsplit(":", 2)
    weight = 1.0
    if len(parts) == 3 and parts[1] in LOAD_CASES:
        try:
            weight = float(parts[2])
        except ValueError:
            raise ConfigError(f"{entry}: the weight {parts[2]!r} is not a number") from None
        if not (weight > 0 and weight < 1e6):
            raise ConfigError(f"{entry}: the weight must be a positive number, got {parts[2]!r}")
        return Path(parts[0]), parts[1], weight
    parts = entry.rsplit(":", 1)
    if len(parts) == 2 and parts[1] in LOAD_CASES:
        return Path(parts[0]), parts[1], weight
    if len(parts) == 2 and not Path(entry).exists() and parts[1] and "/" not in parts[1]:
        raise ConfigError(f"{entry}: {parts[1]!r} is not a load case ({', '.join(LOAD_CASES)})")
    return Path(entry), default_case, weight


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
    import numpy as np

    from ..config import ConfigError
    from ..core.materials import MODELS
    from ..fit.data import read_columns, require_points, require_spread, split_header
    from ..fit.tensile import LoadCase, fit_load_cases, parameter_count
    from ..fit.toml_block import block_text, covariance_updates, hyperelastic_remove, material_updates, provenance_updates
    from ..present.report import json_value
    from ..units import SI_UNITS

    if not 1 <= terms <= MAX_TERMS:
        fail(f"--terms: need 1 to {MAX_TERMS} terms, got {terms}")
    if terms != 1 and not MODELS[model].has_terms:
        fail(f"--terms: the {model} model has no terms (got --terms {terms})")
    cases = []
    try:
        if columns is not None:
            names = [c.strip() for c in columns.split(",")]
            if len(names) != 2:
                fail(f"--columns: give two columns, displacement then force (got {columns!r})")
            (disp, disp_unit), (force, force_unit) = split_header(names[0]), split_header(names[1])
            L0 = _quantity(gauge_length, "length", "--gauge-length")
            w = _quantity(width, "length", "--width")
            t = _quantity(thickness, "length", "--thickness")
            if None in (L0, w, t):
                fail("--columns: force-displacement data needs --gauge-length, --width and --thickness")
        for entry in data:
            path, case, weight = _load_case_spec(entry, mode.value)
            if columns is not None:
                cols, line_no = read_columns(path, {disp: "length", force: "force"})
                # a unit in --columns holds for a header cell that gives none
                d_vals = cols[disp].values * _column_scale(cols[disp], disp_unit, "length")
                f_vals = cols[force].values * _column_scale(cols[force], force_unit, "force")
                stretch = 1.0 + d_vals / L0
                stress = f_vals / (w * t)
            else:
                cols, line_no = read_columns(path, {"stretch": "dimensionless", "stress": "pressure"})
                stretch, stress = cols["stretch"].values, cols["stress"].values
            below = stretch < 1.0
            if below.any():
                k = int(below.argmax())
                fail(f"{path}: line {line_no[k]}: stretch {stretch[k]:.6g} is below 1 (a {case} tension test)")
            cases.append(LoadCase(case, stretch, stress, weight, str(path)))
        total = sum(c.stretch.size for c in cases)
        where = ", ".join(str(c.source) for c in cases)
        require_points(where, total, parameter_count(model, terms), f"the {model} model")
        require_spread(where, np.concatenate([c.stretch for c in cases]), "stretch")
        fit = fit_load_cases(cases, model, terms, relative)
    except ConfigError as exc:
        fail(exc)

    updates = material_updates(fit.model, fit.parameters)
    updates.update(provenance_updates(fit))
    toml_text = block_text("material", updates)
    doc = {"model": fit.model, "parameters": fit.parameters, "stderr": fit.stderr, "r2": json_value(fit.r2),
           "rmse_Pa": fit.rmse_Pa, "shear_modulus_Pa": fit.shear_modulus_Pa, "load_case": fit.case,
           "points": int(sum(c.stretch.size for c in cases)),
           "cases": [{"case": c.case, "file": c.source, "points": c.points, "weight": c.weight, "r2": json_value(c.r2),
                      "rmse_Pa": c.rmse_Pa, "stretch_range": list(c.stretch_range)} for c in fit.per_case],
           "undetermined": fit.undetermined,
           "fewer_terms": None if fit.fewer_terms is None else {
               "terms": fit.fewer_terms.terms, "parameters": fit.fewer_terms.parameters,
               "rmse_Pa": fit.fewer_terms.rmse_Pa, "r2": json_value(fit.fewer_terms.r2)},
           "seconds": fit.seconds, "warnings": fit.warnings}
    from ..present.tables import fit_table

    rows = []
    for name, v in fit.parameters.items():
        vals = v if isinstance(v, list) else [v]
        errs = fit.stderr[name] if isinstance(fit.stderr[name], list) else [fit.stderr[name]]
        for k, (x, e) in enumerate(zip(vals, errs)):
            unit = SI_UNITS[MODELS[fit.model].parameter(name).dimension]
            rows.append((f"{name}.{k}" if isinstance(v, list) else name, x, e, unit))
    extra = [("R^2", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_Pa:.4g} Pa"),
             ("small-strain shear modulus", f"{fit.shear_modulus_Pa:.6g} Pa")]
    for c in fit.per_case:
        extra.append((f"{c.case} ({Path(c.source).name}, weight {c.weight:g})",
                      f"{c.points} points, stretch {c.stretch_range[0]:.4g} to {c.stretch_range[1]:.4g}, "
                      f"R^2 {c.r2:.6f}, RMSE {c.rmse_Pa:.4g} Pa"))
    extra.append(("time", f"{fit.seconds:.2f} s"))
    title = f"{fit.model} fit of " + ", ".join(f"{Path(c.source).name} ({c.case})" for c in cases)
    table = fit_table(title, rows, extra)
    figure = None
    if plot:
        from ..present.fit_figures import tensile_figure

        figure = (lambda: tensile_figure(fit, f"{fit.model} fit: " + ", ".join(c.case for c in cases)),
                  (out or DEFAULT_FIT_OUT) / f"fit_tensile_{fit.model}.{fmt.value}")
    extra = ()
    if fit.covariance is not None:  # what a distribution = "fit" uncertainty draws from (deg uq)
        cov = covariance_updates([f"material.{n}" for n in fit.covariance_names], fit.covariance)
        extra = (("material.fit.tensile", cov),)
        toml_text += "\n" + block_text("material.fit.tensile", cov)
    _finish(doc, as_json, table, toml_text, write, ("material", updates, hyperelastic_remove(fit.model)), figure,
            extra)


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
    from ..config import ConfigError
    from ..core.materials import Hyperelastic
    from ..fit.data import read_columns
    from ..fit.toml_block import block_text, viscoelastic_updates
    from ..fit.viscoelastic import fit_branches
    from ..present.report import json_value

    design = load(config)
    m = design.config.material
    if write is not None and write.is_file():  # a config that cannot take branches: said before the fit, not after
        import tomllib

        try:
            cycle = tomllib.loads(write.read_text(encoding="utf-8")).get("cycle", {})
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            cycle = None  # the writer says what is wrong with it, as for every block
        if isinstance(cycle, dict) and "timing" not in cycle:
            fail(f"--write: {write}: cycle.timing: missing; [material.viscoelastic] needs the cycle's timing "
                 "([cycle.timing] frequency = \"0.5 Hz\" or period = \"2 s\"): nothing fitted, nothing written")
    try:
        cols, line_no = read_columns(data, {"time": "time", "stretch": "dimensionless", "stress": "pressure"})
        t, lam, s = cols["time"].values, cols["stretch"].values, cols["stress"].values
        bad = lam <= 0
        if bad.any():
            fail(f"{data}: line {line_no[int(bad.argmax())]}: stretch {lam[int(bad.argmax())]:.6g} is not positive")
        fit = fit_branches(t, lam, s, Hyperelastic(m.model, m.parameters), mode.value, branches, source=str(data))
    except ConfigError as exc:
        fail(exc)
    source = (f"fitted by deg fit viscoelastic to {data.name} ({fit.case}, {fit.points} points, RMSE "
              f"{fit.rmse_Pa:.3g} Pa) beside the {m.model} model of {design.name}")
    updates = viscoelastic_updates(fit, source)
    doc = {"load_case": fit.case, "branches": len(fit.shear_moduli_Pa), "shear_moduli_Pa": fit.shear_moduli_Pa,
           "relaxation_times_s": fit.relaxation_times_s, "stderr": {"shear_moduli_Pa": fit.stderr_shear_moduli_Pa,
                                                                    "relaxation_times_s": fit.stderr_relaxation_times_s},
           "rmse_Pa": fit.rmse_Pa, "r2": json_value(fit.r2), "points": fit.points,
           "equilibrium": {"config": design.name, "model": m.model}, "seconds": fit.seconds, "warnings": fit.warnings}
    from ..present.tables import fit_table

    rows = []
    for k, (g, eg, tau, et) in enumerate(zip(fit.shear_moduli_Pa, fit.stderr_shear_moduli_Pa, fit.relaxation_times_s,
                                             fit.stderr_relaxation_times_s)):
        rows += [(f"shear_moduli.{k}", g, eg, "Pa"), (f"relaxation_times.{k}", tau, et, "s")]
    extra = [("R^2 of the branches' stress", f"{fit.r2:.6f}"), ("RMSE", f"{fit.rmse_Pa:.4g} Pa"),
             ("equilibrium spring", f"the {m.model} model of {design.name}"), ("time", f"{fit.seconds:.2f} s")]
    figure = None
    if plot:
        from ..present.fit_figures import viscoelastic_figure

        figure = (lambda: viscoelastic_figure(t, lam, s, fit, f"{data.name}: {len(fit.shear_moduli_Pa)} branches"),
                  (out or DEFAULT_FIT_OUT) / f"fit_viscoelastic.{fmt.value}")
    _finish(doc, as_json, fit_table(f"viscoelastic fit of {data} ({fit.case})", rows, extra),
            block_text("material.viscoelastic", updates), write, ("material.viscoelastic", updates), figure)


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
    from ..fit.toml_block import block_text, breakdown_updates, covariance_updates
    from ..present.report import json_value

    if degree < 0:
        fail(f"--degree: must not be negative, got {degree}")
    try:
        cols, line_no = read_columns(data, {"stretch": "dimensionless", "field": "electric field"})
        require_points(data, cols["stretch"].values.size, degree + 1, f"a degree-{degree} polynomial")
        if degree > 0:
            require_spread(data, cols["stretch"].values, "stretch")
    except ConfigError as exc:
        fail(exc)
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
           "points": int(lam.size), "aicc": {str(k): v for k, v in fit.aicc.items()}, "best_degree": fit.best_degree,
           "warnings": fit.warnings}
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
    import numpy as np

    cov = covariance_updates([f"material.breakdown.coefficients.{k}" for k in range(degree + 1)],
                             np.asarray(fit.covariance) / 1e12)  # in MV/m, the unit the coefficients are written in
    toml_text += "\n" + block_text("material.fit.breakdown", cov)
    _finish(doc, as_json, fit_table(f"breakdown fit of {data}", rows, extra), toml_text, write,
            ("material.breakdown", updates), figure, (("material.fit.breakdown", cov),))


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
    from ..fit.toml_block import block_text, covariance_updates, permittivity_updates
    from ..present.report import json_value

    A = _quantity(area, "area", "--area")
    L3 = _quantity(thickness, "length", "--thickness")
    try:
        cols, line_no = read_columns(data, {"capacitance": "capacitance"}, optional={"stretch": "dimensionless"})
        require_points(data, cols["capacitance"].values.size, 1, "the permittivity")
    except ConfigError as exc:
        fail(exc)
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
    cov = covariance_updates(["material.permittivity"], [[fit.stderr_F_per_m**2]])
    toml_text += "\n" + block_text("material.fit.permittivity", cov)
    _finish(doc, as_json, fit_table(f"permittivity fit of {data}", rows, extra), toml_text, write,
            ("material", updates, ("relative_permittivity",)), figure, (("material.fit.permittivity", cov),))
